//! "Did you mean" suggestions for the checker: the language-agnostic edit distance of
//! `diag::suggest` (a transposition counts as one edit), re-exported for the checker's
//! modules.

pub use crate::diag::suggest::{closest, closest_or_prefix};
