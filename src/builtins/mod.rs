//! (module builtins: to be written; see docs/architecture.md)
