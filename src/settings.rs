//! The one table of setting keys: each key's kind of value, default, unit and meaning. The
//! checker validates a mission's `settings` block and the solve steps' `set` lines against it,
//! `ocp explain KEY` prints an entry, and the tests hold docs/solver.md's table and
//! docs/language.md's key list to it. What a key *does* is applied where it belongs
//! (`sqp::SqpSettings::set` for `sqp.*`, `solve::SolveConfig::set` for the others); this module
//! knows nothing of either.

/// What a key takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A positive number (dimensionless).
    Number,
    /// A whole number.
    Integer,
    /// A time: a plain number of seconds, or a number with a time unit.
    Seconds,
    Bool,
    /// One of these strings.
    Choice(&'static [&'static str]),
}

impl Kind {
    /// The kind in words, for messages and `ocp explain`.
    pub fn describe(self) -> String {
        match self {
            Kind::Number => "a number".into(),
            Kind::Integer => "a whole number".into(),
            Kind::Seconds => "a time (seconds, or a number with [s], [min] or [h])".into(),
            Kind::Bool => "`true` or `false`".into(),
            Kind::Choice(c) => format!(
                "one of {}",
                c.iter()
                    .map(|v| format!("\"{v}\""))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
}

/// One setting key.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    pub key: &'static str,
    pub kind: Kind,
    /// The default as written in a settings block (docs/solver.md's table shows it).
    pub default: &'static str,
    pub doc: &'static str,
}

/// Every setting key, in the order of docs/language.md's list.
pub const KEYS: &[Key] = &[
    Key {
        key: "sqp.tolerance",
        kind: Kind::Number,
        default: "1e-6",
        doc: "stationarity tolerance: scaled (divided by s_d) and unscaled (relative to each equation's terms)",
    },
    Key {
        key: "sqp.feasibility_tolerance",
        kind: Kind::Number,
        default: "1e-8",
        doc: "largest constraint violation, scaled and relative to each row's size",
    },
    Key {
        key: "sqp.complementarity_tolerance",
        kind: Kind::Number,
        default: "1e-6",
        doc: "largest multiplier x distance to its bound",
    },
    Key {
        key: "sqp.max_iterations",
        kind: Kind::Integer,
        default: "500",
        doc: "SQP iterations (restoration and second-order steps included)",
    },
    Key {
        key: "sqp.time_limit",
        kind: Kind::Seconds,
        default: "inf",
        doc: "wall time of one solve step",
    },
    Key {
        key: "sqp.hessian",
        kind: Kind::Choice(&["block_sr1", "block_bfgs", "dense_bfgs", "exact"]),
        default: "\"exact\"",
        doc: "the QP Hessian: the exact Hessian of the tapes, block SR1 with damped BFGS fallback, or block or dense damped BFGS",
    },
    Key {
        key: "sqp.scaling",
        kind: Kind::Bool,
        default: "true",
        doc: "scale variables, objective and rows",
    },
    Key {
        key: "sqp.elastic_penalty",
        kind: Kind::Number,
        default: "1e3",
        doc: "initial slack weight of the elastic QP",
    },
    Key {
        key: "sqp.print_level",
        kind: Kind::Integer,
        default: "1",
        doc: "0 silent, 1 iteration table, 2 details",
    },
    Key {
        key: "sqp.qp_max_iterations",
        kind: Kind::Integer,
        default: "200",
        doc: "Clarabel's interior-point iterations per QP",
    },
    Key {
        key: "sqp.hessian_augmentation",
        kind: Kind::Bool,
        default: "true",
        doc: "with \"exact\": the normal QP gets H + rho A_E'A_E instead of clipped blocks",
    },
    Key {
        key: "sqp.start_multipliers",
        kind: Kind::Bool,
        default: "true",
        doc: "on a cold start, the multipliers that stationarity fixes from the integrals the cost reads",
    },
    Key {
        key: "sqp.least_norm_multipliers",
        kind: Kind::Bool,
        default: "true",
        doc: "the normal QP's multipliers of linearly dependent active rows replaced by the least-norm ones",
    },
    Key {
        key: "sqp.qp_prediction",
        kind: Kind::Bool,
        default: "true",
        doc: "with \"exact\": each normal QP first solved on the last QP's active set",
    },
    Key {
        key: "integrator.method",
        kind: Kind::Choice(&["dopri5", "rk4"]),
        default: "\"dopri5\"",
        doc: "adaptive Dormand-Prince 5(4) or fixed-step RK4",
    },
    Key {
        key: "integrator.rtol",
        kind: Kind::Number,
        default: "min(1e-2 x sqp.tolerance, 1e-8)",
        doc: "relative tolerance of the adaptive integrator",
    },
    Key {
        key: "integrator.atol",
        kind: Kind::Number,
        default: "rtol",
        doc: "absolute tolerance of the adaptive integrator, relative to each state's nominal",
    },
    Key {
        key: "integrator.max_steps",
        kind: Kind::Integer,
        default: "100000",
        doc: "steps per shooting interval before a step-size failure",
    },
    Key {
        key: "integrator.rk4_steps",
        kind: Kind::Integer,
        default: "10",
        doc: "RK4 steps per shooting interval",
    },
    Key {
        key: "transcription.separable",
        kind: Kind::Bool,
        default: "true",
        doc: "local copies of shared quantities keep the Hessian block-diagonal",
    },
    Key {
        key: "verify.tolerance",
        kind: Kind::Number,
        default: "1e-6",
        doc: "largest violation the verification's re-integration may show, relative to each row's scale",
    },
    Key {
        key: "mesh.refine",
        kind: Kind::Bool,
        default: "true",
        doc: "refine the shooting and control grids after the solve until every interval's error estimate is within mesh.tolerance (default true for a mission with phases)",
    },
    Key {
        key: "mesh.tolerance",
        kind: Kind::Number,
        default: "1e-6",
        doc: "the local error target of an interval, relative to each state's nominal (and each integral's size)",
    },
    Key {
        key: "mesh.max_rounds",
        kind: Kind::Integer,
        default: "10",
        doc: "refinement rounds after the first solve",
    },
    Key {
        key: "mesh.max_nodes",
        kind: Kind::Integer,
        default: "1000",
        doc: "the most shooting nodes the refinement gives one phase",
    },
];

/// The entry of `key`.
pub fn find(key: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.key == key)
}

/// `ocp explain KEY`: the entry as text.
pub fn explain(key: &str) -> Option<String> {
    let k = find(key)?;
    Some(format!(
        "{}: {}\n\ntakes {}; default {}\n",
        k.key,
        k.doc,
        k.kind.describe(),
        k.default
    ))
}

/// The integrator of the shooting intervals (`integrator.method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorMethod {
    Dopri5,
    Rk4,
}

impl IntegratorMethod {
    pub fn parse(text: &str) -> Option<IntegratorMethod> {
        match text {
            "dopri5" => Some(IntegratorMethod::Dopri5),
            "rk4" => Some(IntegratorMethod::Rk4),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            IntegratorMethod::Dopri5 => "dopri5",
            IntegratorMethod::Rk4 => "rk4",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_unique_and_choices_parse() {
        for (i, k) in KEYS.iter().enumerate() {
            assert!(KEYS[..i].iter().all(|o| o.key != k.key), "{} twice", k.key);
        }
        let Some(Key {
            kind: Kind::Choice(methods),
            ..
        }) = find("integrator.method")
        else {
            panic!("integrator.method is a choice")
        };
        for m in *methods {
            assert_eq!(
                IntegratorMethod::parse(m).map(IntegratorMethod::name),
                Some(*m)
            );
        }
    }

    /// docs/language.md lists every key, and docs/solver.md gives each `sqp.*` key's default.
    #[test]
    fn the_docs_list_every_key() {
        let language = include_str!("../docs/language.md");
        let solver = include_str!("../docs/solver.md");
        for k in KEYS {
            assert!(
                language.contains(&format!("`{}`", k.key)),
                "{} missing from docs/language.md",
                k.key
            );
            if k.key.starts_with("sqp.") {
                let row = solver
                    .lines()
                    .find(|l| l.starts_with(&format!("| `{}` |", k.key)))
                    .unwrap_or_else(|| panic!("{} has no row in docs/solver.md", k.key));
                let last = row.trim_end().trim_end_matches('|').rsplit('|').next();
                let default = last.map(|c| c.trim().trim_matches('`'));
                assert_eq!(
                    default,
                    Some(k.default),
                    "docs/solver.md gives {} another default: {row}",
                    k.key
                );
            }
        }
    }
}
