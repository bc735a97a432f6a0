//! (module ir: to be written; see docs/architecture.md)
