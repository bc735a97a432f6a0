//! (module lower: to be written; see docs/architecture.md)
