//! (module sqp: to be written; see docs/architecture.md)
