//! (module syntax: to be written; see docs/architecture.md)
