//! Shared by `lower_point.rs` and `lower_mission.rs`: loading the missions of `models/`, the
//! list of everything a transcription puts into phase point tapes and into the mission tape
//! (built here the way the IR defines each expression's context), random evaluation points
//! near the models' nominal values, and a central finite-difference check of tape Jacobians.
#![allow(dead_code)]

use ocp::builtins::BuiltinLibrary;
use ocp::diag::SourceMap;
use ocp::ir::{self, eval_const, EvalEnv, PhaseId, Program, TimeSpec};
use ocp::lower::{constraint_function, MissionInput, MissionItem, PointInputs};
use ocp::tape::{Function, TapeWorkspace};
use ocp::Session;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// models/classic/*.ocp and models/ariane5/case1.ocp, sorted.
pub fn mission_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("models/classic"))
        .expect("models/classic exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ocp"))
        .collect();
    files.sort();
    files.push(root.join("models/ariane5/case1.ocp"));
    assert!(files.len() >= 9, "the models are {files:?}");
    files
}

pub fn load(path: &Path) -> Program {
    let mut session = Session::from_env();
    match session.check(path) {
        Ok(mission) => mission.program,
        Err(d) => panic!("{} does not check:\n{}", path.display(), session.render(&d)),
    }
}

pub fn load_model(relative: &str) -> Program {
    load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(relative))
}

/// A mission given as text (imports resolve beside the tests), with its sources.
pub fn load_text_with_sources(text: &str) -> (Program, SourceMap) {
    let mut session = Session::from_env();
    // Relative (tests run in the package root), so that rendered paths are the same anywhere.
    let path = Path::new("tests/inline.ocp");
    match session.check_source(path, text) {
        Ok(mission) => (mission.program, session.sources().clone()),
        Err(d) => panic!("the inline mission does not check:\n{}", session.render(&d)),
    }
}

pub fn load_text(text: &str) -> Program {
    load_text_with_sources(text).0
}

/// The codes of the checker's diagnostics for a mission given as text (empty if it checks).
pub fn check_codes(text: &str) -> Vec<&'static str> {
    // Relative (tests run in the package root), so that rendered paths are the same anywhere.
    let path = Path::new("tests/inline.ocp");
    match Session::from_env().check_source(path, text) {
        Ok(_) => Vec::new(),
        Err(d) => d.iter().map(|d| d.code).collect(),
    }
}

/// Every builtin, with the shipped coast field.
pub fn library() -> BuiltinLibrary {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib/data/coast_field.bin");
    let bytes = std::fs::read(path).expect("the coast field ships in stdlib/data");
    BuiltinLibrary::new(Some(&bytes)).expect("the shipped field decodes")
}

pub fn phase_id(program: &Program, name: &str) -> PhaseId {
    program
        .phases
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| panic!("no phase `{name}`"))
}

pub fn param_id(program: &Program, name: &str) -> usize {
    program
        .params
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| panic!("no parameter `{name}`"))
}

pub fn state_index(program: &Program, phase: PhaseId, name: &str) -> usize {
    let model = &program.models[program.phases[phase].model];
    model
        .states
        .iter()
        .position(|s| s.name == name)
        .unwrap_or_else(|| panic!("no state `{name}` in `{}`", model.name))
}

pub fn let_index(program: &Program, phase: PhaseId, name: &str) -> usize {
    let model = &program.models[program.phases[phase].model];
    model
        .lets
        .iter()
        .position(|l| l.name == name)
        .unwrap_or_else(|| panic!("no let `{name}` in `{}`", model.name))
}

pub fn constant(program: &Program, name: &str) -> f64 {
    program
        .consts
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no constant `{name}`"))
        .value
}

/// One output of the mission tape with its constant bounds (`None` for the objective and
/// outputs, which are not constrained).
pub struct Entry<'a> {
    pub expr: Cow<'a, ir::Expr>,
    pub at: Option<(PhaseId, f64)>,
    pub name: String,
    pub bounds: Option<(f64, f64)>,
}

/// Everything of the mission evaluated at phase points or across phases, in this order: the
/// objective, mission constraints, outputs, then per phase its event constraints (at the
/// event's tau), jump values (at the predecessor's end) and non-constant initial values (at
/// the phase start).
pub fn mission_entries(program: &Program) -> Vec<Entry<'_>> {
    let mut out = Vec::new();
    if let Some(o) = &program.objective {
        out.push(Entry {
            expr: Cow::Borrowed(&o.expr),
            at: None,
            name: "objective".into(),
            bounds: None,
        });
    }
    for (k, c) in program.constraints.iter().enumerate() {
        let f = constraint_function(program, c).expect("mission constraints have usable bounds");
        out.push(Entry {
            expr: f.expr,
            at: None,
            name: c.name.clone().unwrap_or_else(|| format!("constraint{k}")),
            bounds: Some((f.lower, f.upper)),
        });
    }
    for o in &program.outputs {
        out.push(Entry {
            expr: Cow::Borrowed(&o.expr),
            at: None,
            name: o.name.clone(),
            bounds: None,
        });
    }
    for (p, phase) in program.phases.iter().enumerate() {
        for event in &phase.events {
            for (k, c) in event.constraints.iter().enumerate() {
                let f = constraint_function(program, c).expect("event bounds are usable");
                out.push(Entry {
                    expr: f.expr,
                    at: Some((p, event.tau)),
                    name: format!(
                        "{}@{}.{}",
                        phase.name,
                        event.tau,
                        c.name.clone().unwrap_or_else(|| k.to_string())
                    ),
                    bounds: Some((f.lower, f.upper)),
                });
            }
        }
        if let Some(link) = &phase.link {
            for j in &link.jumps {
                out.push(Entry {
                    expr: Cow::Borrowed(&j.value),
                    at: Some((link.predecessor, 1.0)),
                    name: format!("{}.jump.{}", phase.name, j.state),
                    bounds: None,
                });
            }
        }
        for (state, value) in &phase.initial_fixed {
            if eval_const(program, value, &EvalEnv::default()).is_none() {
                out.push(Entry {
                    expr: Cow::Borrowed(value),
                    at: Some((p, 0.0)),
                    name: format!("{}.initial.{state}", phase.name),
                    bounds: None,
                });
            }
        }
    }
    out
}

pub fn items<'a>(entries: &'a [Entry<'a>]) -> Vec<MissionItem<'a>> {
    entries
        .iter()
        .map(|e| MissionItem {
            expr: &e.expr,
            at: e.at,
            name: e.name.clone(),
        })
        .collect()
}

/// The point functions of a phase, in this order: the model's derivatives, the integrands of
/// this phase (from the mission tape), path constraints, node bounds, guesses.
pub fn phase_functions<'a>(
    program: &'a Program,
    phase: PhaseId,
    integrands: &'a [(PhaseId, ir::Expr)],
) -> (Vec<Cow<'a, ir::Expr>>, Vec<String>) {
    let ph = &program.phases[phase];
    let model = &program.models[ph.model];
    let mut exprs: Vec<Cow<ir::Expr>> = Vec::new();
    let mut names = Vec::new();
    for (d, s) in model.ders.iter().zip(&model.states) {
        exprs.push(Cow::Borrowed(d));
        names.push(format!("der_{}", s.name));
    }
    for (k, (p, e)) in integrands.iter().enumerate() {
        if *p == phase {
            exprs.push(Cow::Borrowed(e));
            names.push(format!("integrand{k}"));
        }
    }
    for (k, c) in ph.path.iter().chain(&ph.node_bounds).enumerate() {
        let f = constraint_function(program, c).expect("path bounds are usable");
        exprs.push(f.expr);
        names.push(c.name.clone().unwrap_or_else(|| format!("path{k}")));
    }
    for (k, g) in ph.guesses.iter().enumerate() {
        exprs.push(Cow::Borrowed(&g.value));
        names.push(format!("guess{k}"));
    }
    (exprs, names)
}

/// A deterministic xorshift generator: uniform numbers in [0, 1).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.max(1))
    }
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn between(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
}

fn value_of(program: &Program, e: &Option<ir::Expr>) -> Option<f64> {
    e.as_ref()
        .and_then(|e| eval_const(program, e, &EvalEnv::default()))
}

/// A random value of a state near its nominal value. A radius about the Earth (`R` or `r`
/// with a nominal value in thousands of kilometres) is put 40-120 km above it, where the
/// atmosphere models are defined and not astronomically dense.
pub fn random_state(program: &Program, phase: PhaseId, index: usize, rng: &mut Rng) -> f64 {
    let state = &program.models[program.phases[phase].model].states[index];
    let nominal = value_of(program, &state.nominal).unwrap_or(1.0);
    if (state.name == "R" || state.name == "r") && nominal > 1e6 {
        return 6378.137e3 + rng.between(40e3, 120e3);
    }
    nominal * rng.between(0.95, 1.05)
}

/// A random value of a control inside its bounds (or near 1 without bounds).
pub fn random_control(program: &Program, phase: PhaseId, index: usize, rng: &mut Rng) -> f64 {
    let control = &program.models[program.phases[phase].model].controls[index];
    let bounds = control.bounds.as_ref().map(|b| {
        (
            eval_const(program, &b.lower, &EvalEnv::default()),
            eval_const(program, &b.upper, &EvalEnv::default()),
        )
    });
    match bounds {
        Some((Some(lo), Some(hi))) if lo.is_finite() && hi.is_finite() => {
            rng.between(lo + 0.2 * (hi - lo), lo + 0.8 * (hi - lo))
        }
        _ => rng.between(0.9, 1.1),
    }
}

pub fn random_param(program: &Program, k: usize, rng: &mut Rng) -> f64 {
    value_of(program, &program.params[k].guess).unwrap_or(1.0) * rng.between(0.9, 1.1)
}

/// A guess of the phase's end time (its fixed end, its guess, or 1 s).
pub fn end_time_guess(program: &Program, phase: PhaseId) -> f64 {
    let ph = &program.phases[phase];
    let spec = ph.end.as_ref().or(ph.duration.as_ref());
    let value = match spec {
        Some(TimeSpec::Fixed(e)) => eval_const(program, e, &EvalEnv::default()),
        Some(TimeSpec::Bounded { guess: Some(g), .. }) | Some(TimeSpec::Free { guess: g }) => {
            eval_const(program, g, &EvalEnv::default())
        }
        _ => None,
    };
    value.unwrap_or(1.0)
}

pub fn random_point(
    program: &Program,
    phase: PhaseId,
    layout: &PointInputs,
    rng: &mut Rng,
) -> Vec<f64> {
    let mut x = vec![0.0; layout.len()];
    x[layout.time()] = end_time_guess(program, phase) * rng.between(0.2, 0.8);
    for i in 0..layout.n_states {
        x[layout.state(i)] = random_state(program, phase, i, rng);
    }
    for i in 0..layout.n_controls {
        x[layout.control(i)] = random_control(program, phase, i, rng);
    }
    for k in 0..layout.n_params {
        x[layout.param(k)] = random_param(program, k, rng);
    }
    x
}

pub fn random_mission_point(program: &Program, inputs: &[MissionInput], rng: &mut Rng) -> Vec<f64> {
    inputs
        .iter()
        .map(|input| match *input {
            MissionInput::Param(k) => random_param(program, k, rng),
            MissionInput::Time { phase, .. } => {
                end_time_guess(program, phase) * rng.between(0.9, 1.0)
            }
            MissionInput::State { phase, index, .. } => random_state(program, phase, index, rng),
            MissionInput::Control { phase, index, .. } => {
                random_control(program, phase, index, rng)
            }
            MissionInput::Duration(phase) => end_time_guess(program, phase) * rng.between(0.2, 0.5),
            MissionInput::Integral { .. } => rng.between(0.5, 2.0),
        })
        .collect()
}

pub fn eval(tape: &Function, x: &[f64]) -> Vec<f64> {
    let mut ws = TapeWorkspace::new(tape);
    let mut out = vec![0.0; tape.n_outputs()];
    if let Err(e) = tape.eval(&mut ws, x, &mut out) {
        panic!("evaluation fails at {x:?}: {}", e.message);
    }
    out
}

/// The tape's Jacobian against central differences with steps `1e-6 (1 + |x_i|)`. Entry
/// (r, i) is compared as the change of output r for a relative change of input i, against
/// `rel` times the largest such change of row r plus |f_r| (rows mix inputs of very
/// different sizes: metres of radius and radians of latitude).
pub fn check_jacobian(tape: &Function, x: &[f64], rel: f64) -> Result<(), String> {
    let (n, m) = (tape.n_inputs(), tape.n_outputs());
    let mut ws = TapeWorkspace::new(tape);
    let mut f = vec![0.0; m];
    let mut jac = vec![0.0; m * n];
    tape.jacobian(&mut ws, x, &mut f, &mut jac)
        .map_err(|e| e.message)?;
    let mut fd = vec![0.0; m * n];
    for i in 0..n {
        let h = 1e-6 * (1.0 + x[i].abs());
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[i] += h;
        xm[i] -= h;
        let (fp, fm) = (eval(tape, &xp), eval(tape, &xm));
        for r in 0..m {
            fd[r * n + i] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    for r in 0..m {
        let scaled = |j: &[f64], i: usize| j[r * n + i] * (1.0 + x[i].abs());
        let row_scale = (0..n).fold(f[r].abs(), |a, i| a.max(scaled(&jac, i).abs()));
        for i in 0..n {
            let (a, b) = (scaled(&jac, i), scaled(&fd, i));
            if (a - b).abs() > rel * row_scale + 1e-300 {
                return Err(format!(
                    "output {r}, input {i}: tape {} vs finite differences {} (row scale {row_scale})",
                    jac[r * n + i],
                    fd[r * n + i]
                ));
            }
        }
    }
    Ok(())
}
