//! Transcription: turns lowered model tapes into what the integrators and the NLP consume.
//!
//! Owns the adapters between tapes and the integrators (`model_rhs`: a model's right-hand side
//! as an `integrate::OdeRhs`). Knows nothing of syntax: it takes already lowered tapes and their
//! input layouts, and never reaches back into the front end.

pub mod model_rhs;
