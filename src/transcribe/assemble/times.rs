//! The globals stages of the `Assembler`: the parameters' variables, then every phase's start
//! time and duration as affine functions of duration (and free start) variables, with the
//! `end time` rows of phases whose end is bounded but whose start is not constant.
//!
//! Allocates in the globals block only; reads phase time specifications, never node values.

use super::{
    bounds_of, constant, default_in, error, label, nominal_of, unit_of, Affine, Assembler,
};
use crate::diag::Diagnostic;
use crate::ir::{eval_const, EvalEnv, PhaseId, Program, TimeSpec};
use crate::transcribe::layout::{Nominal, RowKind, VarMeaning};

/// Every program phase's start time and duration, affine in the variables.
pub(super) struct Times {
    pub(super) t0: Vec<Affine>,
    pub(super) duration: Vec<Affine>,
}

/// A phase time specification read off.
struct TimeValue {
    /// The value when the time is fixed.
    fixed: Option<f64>,
    bounds: (f64, f64),
    guess: Option<f64>,
}

fn time_value(program: &Program, spec: &TimeSpec) -> Result<TimeValue, Diagnostic> {
    Ok(match spec {
        TimeSpec::Fixed(e) => {
            let v = constant(program, e, "a phase time")?;
            TimeValue {
                fixed: Some(v),
                bounds: (v, v),
                guess: Some(v),
            }
        }
        TimeSpec::Bounded { bounds, guess } => {
            let lo = constant(program, &bounds.lower, "a phase time bound")?;
            let hi = constant(program, &bounds.upper, "a phase time bound")?;
            let guess = match guess {
                Some(g) => Some(constant(program, g, "a phase time guess")?),
                None => None,
            };
            TimeValue {
                fixed: None,
                bounds: (lo, hi),
                guess,
            }
        }
        TimeSpec::Free { guess } => TimeValue {
            fixed: None,
            bounds: (f64::NEG_INFINITY, f64::INFINITY),
            guess: Some(constant(program, guess, "a phase time guess")?),
        },
    })
}

impl Assembler<'_> {
    /// One variable per parameter (fixed ones with equal bounds).
    pub(super) fn params(&mut self) {
        let program = self.program;
        for (k, p) in program.params.iter().enumerate() {
            let fixed = self
                .options
                .fixed_params
                .iter()
                .find(|(i, _)| *i == k)
                .map(|f| f.1);
            let bounds = fixed.map_or_else(|| bounds_of(program, &p.bounds), |v| (v, v));
            let guess = p
                .guess
                .as_ref()
                .and_then(|g| eval_const(program, g, &EvalEnv::default()))
                .unwrap_or_else(|| default_in(bounds));
            let nominal = p
                .nominal
                .as_ref()
                .and_then(|g| eval_const(program, g, &EvalEnv::default()))
                .map_or_else(|| nominal_of(bounds, guess, p.unit.factor), Nominal::given);
            let var = self.vars.add(
                bounds,
                guess,
                nominal,
                label("", None, p.name.clone(), Some(p.span), unit_of(p.dim)),
                VarMeaning::Param { index: k },
            );
            self.param_vars.push(var);
        }
    }

    /// Phase start times and durations, predecessors first (a linked phase starts where its
    /// predecessor ends).
    pub(super) fn phase_times(&mut self) -> Result<Times, Diagnostic> {
        let n = self.program.phases.len();
        let mut times = Times {
            t0: vec![Affine::constant(0.0); n],
            duration: vec![Affine::constant(0.0); n],
        };
        let mut guess_t0 = vec![0.0; n];
        for &pid in self.order {
            let (start, start_guess) = self.phase_start(pid, &times, &guess_t0)?;
            let duration = self.phase_duration(pid, &start, start_guess)?;
            times.t0[pid] = start;
            guess_t0[pid] = start_guess;
            times.duration[pid] = duration;
        }
        Ok(times)
    }

    /// Phase `pid`'s start time and its guess.
    fn phase_start(
        &mut self,
        pid: PhaseId,
        times: &Times,
        guess_t0: &[f64],
    ) -> Result<(Affine, f64), Diagnostic> {
        let program = self.program;
        let phase = &program.phases[pid];
        if let Some(link) = &phase.link {
            let p = link.predecessor;
            return Ok((
                times.t0[p].add_scaled(&times.duration[p], 1.0),
                guess_t0[p] + times.duration[p].eval(&self.vars.guess),
            ));
        }
        let Some(spec) = &phase.start else {
            return Ok((Affine::constant(0.0), 0.0));
        };
        Ok(match time_value(program, spec)? {
            TimeValue { fixed: Some(v), .. } => (Affine::constant(v), v),
            TimeValue {
                bounds: b,
                guess: g,
                ..
            } => {
                let g = g.unwrap_or_else(|| default_in(b));
                let v = self.vars.add(
                    b,
                    g,
                    nominal_of(b, g, 1.0),
                    label(
                        &phase.name,
                        None,
                        "start time".into(),
                        Some(phase.span),
                        "s".into(),
                    ),
                    VarMeaning::PhaseStart { phase: pid },
                );
                (Affine::var(v), g)
            }
        })
    }

    /// Phase `pid`'s duration: given, or its end minus its `start`.
    fn phase_duration(
        &mut self,
        pid: PhaseId,
        start: &Affine,
        start_guess: f64,
    ) -> Result<Affine, Diagnostic> {
        let program = self.program;
        let phase = &program.phases[pid];
        if let Some(spec) = &phase.duration {
            return Ok(match time_value(program, spec)? {
                TimeValue { fixed: Some(v), .. } => Affine::constant(v),
                TimeValue {
                    bounds: b,
                    guess: g,
                    ..
                } => {
                    let b = (b.0.max(0.0), b.1);
                    let g = g.unwrap_or_else(|| default_in(b));
                    Affine::var(self.duration_var(pid, b, g))
                }
            });
        }
        let Some(spec) = &phase.end else {
            return Err(error(
                "E1106",
                phase.span,
                format!("phase `{}` has neither `end` nor `duration`", phase.name),
                "no end time",
            )
            .with_help("add `end = ...`, `end in [a, b] guess g` or `duration = ...`"));
        };
        Ok(match time_value(program, spec)? {
            TimeValue { fixed: Some(v), .. } => Affine::constant(v).add_scaled(start, -1.0),
            TimeValue {
                bounds: b,
                guess: g,
                ..
            } => {
                let end_guess = g.unwrap_or_else(|| default_in(b));
                let g = (end_guess - start_guess).max(0.0);
                match start.as_constant() {
                    Some(s) => {
                        let db = ((b.0 - s).max(0.0), b.1 - s);
                        Affine::var(self.duration_var(pid, db, g))
                    }
                    None => {
                        let duration = Affine::var(self.duration_var(pid, (0.0, f64::INFINITY), g));
                        self.end_time_row(pid, start, &duration, b);
                        duration
                    }
                }
            }
        })
    }

    fn duration_var(&mut self, pid: PhaseId, bounds: (f64, f64), guess: f64) -> usize {
        let phase = &self.program.phases[pid];
        self.vars.add(
            bounds,
            guess,
            nominal_of(bounds, guess, 1.0),
            label(
                &phase.name,
                None,
                "duration".into(),
                Some(phase.span),
                "s".into(),
            ),
            VarMeaning::Duration { phase: pid },
        )
    }

    /// `start + duration` within `bounds`, when the start is not constant.
    fn end_time_row(
        &mut self,
        pid: PhaseId,
        start: &Affine,
        duration: &Affine,
        bounds: (f64, f64),
    ) {
        let phase = &self.program.phases[pid];
        let end = start.add_scaled(duration, 1.0);
        let row = self.rows.add(
            RowKind::Time,
            bounds,
            None,
            label(
                &phase.name,
                None,
                "end time".into(),
                Some(phase.span),
                "s".into(),
            ),
        );
        for &(var, w) in &end.terms {
            self.rows.add_linear(row, var, w);
        }
        self.rows.constant[row] = end.constant;
    }
}
