//! (module tape: to be written; see docs/architecture.md)
