//! (module check: to be written; see docs/architecture.md)
