//! (module report: to be written; see docs/architecture.md)
