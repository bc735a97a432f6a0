//! (module transcribe: to be written; see docs/architecture.md)
