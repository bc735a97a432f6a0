//! (module integrate: to be written; see docs/architecture.md)
