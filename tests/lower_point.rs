//! Phase point tapes (`lower_phase_functions`): every phase of every mission in `models/`
//! lowers its right-hand side with integrands, path constraints, node bounds and guesses; the
//! inlined phase arguments give the same right-hand side as the model tape fed with the
//! arguments' values by hand; lets and arguments of `t` and parameters have the hand-computed
//! values and derivatives; Jacobians match central finite differences; phase values are
//! rejected with E1003 on their span.

mod lower_common;

use lower_common::*;
use ocp::diag::{FileId, Span};
use ocp::ir::{self, Dim, ExprKind, Local, PhasePoint, PhaseVar};
use ocp::lower::{lower_mission, lower_model_rhs, lower_phase_functions};
use ocp::tape::TapeWorkspace;

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn every_phase_of_every_mission_lowers_its_point_functions() {
    let library = library();
    for path in mission_files() {
        let program = load(&path);
        let entries = mission_entries(&program);
        let mission = lower_mission(&program, &items(&entries), &library)
            .unwrap_or_else(|d| panic!("{}: mission tape: {d:?}", path.display()));
        for phase in 0..program.phases.len() {
            let (exprs, names) = phase_functions(&program, phase, &mission.integrands);
            let refs: Vec<&ir::Expr> = exprs.iter().map(|e| e.as_ref()).collect();
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            let (tape, layout) = lower_phase_functions(&program, phase, &refs, &names, &library)
                .unwrap_or_else(|d| {
                    panic!(
                        "{} phase `{}`: {d:?}",
                        path.display(),
                        program.phases[phase].name
                    )
                });
            let model = &program.models[program.phases[phase].model];
            assert_eq!(tape.n_outputs(), refs.len());
            assert_eq!(tape.n_inputs(), layout.len());
            assert_eq!(
                (layout.n_states, layout.n_controls, layout.n_params),
                (
                    model.states.len(),
                    model.controls.len(),
                    program.params.len()
                )
            );
        }
    }
}

#[test]
fn point_tapes_have_the_jacobian_of_finite_differences() {
    let library = library();
    let mut rng = Rng::new(20240611);
    for path in mission_files() {
        let program = load(&path);
        let entries = mission_entries(&program);
        let mission = lower_mission(&program, &items(&entries), &library).expect("lowers");
        for phase in 0..program.phases.len() {
            let (exprs, names) = phase_functions(&program, phase, &mission.integrands);
            let refs: Vec<&ir::Expr> = exprs.iter().map(|e| e.as_ref()).collect();
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            let (tape, layout) =
                lower_phase_functions(&program, phase, &refs, &names, &library).expect("lowers");
            for _ in 0..2 {
                let x = random_point(&program, phase, &layout, &mut rng);
                if let Err(e) = check_jacobian(&tape, &x, 1e-5) {
                    panic!(
                        "{} phase `{}` at {x:?}: {e}",
                        path.display(),
                        program.phases[phase].name
                    );
                }
            }
        }
    }
}

/// The right-hand side of a point tape (arguments inlined) against the model tape with the
/// argument inputs set to values computed here from the mission's data.
fn assert_rhs_matches_model_tape(program: &ir::Program, phase: usize, args: &[f64], seed: u64) {
    let library = library();
    let model_id = program.phases[phase].model;
    let model = &program.models[model_id];
    let ders: Vec<&ir::Expr> = model.ders.iter().collect();
    let names: Vec<String> = (0..ders.len()).map(|i| format!("der{i}")).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let (point, pl) =
        lower_phase_functions(program, phase, &ders, &names, &library).expect("point tape");
    let (rhs, ml) = lower_model_rhs(program, model_id, &library).expect("model tape");
    assert_eq!(ml.n_args, args.len());
    let mut rng = Rng::new(seed);
    for _ in 0..3 {
        let x = random_point(program, phase, &pl, &mut rng);
        let mut y = vec![0.0; ml.len()];
        y[ml.time()] = x[pl.time()];
        for i in 0..pl.n_states {
            y[ml.state(i)] = x[pl.state(i)];
        }
        for i in 0..pl.n_controls {
            y[ml.control(i)] = x[pl.control(i)];
        }
        for (i, a) in args.iter().enumerate() {
            y[ml.arg(i)] = *a;
        }
        for k in 0..pl.n_params {
            y[ml.param(k)] = x[pl.param(k)];
        }
        let (a, b) = (eval(&point, &x), eval(&rhs, &y));
        for (i, (a, b)) in a.iter().zip(&b).enumerate() {
            assert!(
                close(*a, *b, 1e-13),
                "phase `{}` der {i}: point tape {a}, model tape {b}",
                program.phases[phase].name
            );
        }
    }
}

#[test]
fn inlined_phase_arguments_give_the_model_tape_right_hand_side() {
    // Delta III (models/classic/delta3.ocp): SRB and first-stage data of the file header.
    let program = load_model("models/classic/delta3.ocp");
    let (t_srb, t_first, t_second) = (628_500.0, 1_083_100.0, 110_094.0);
    let (md_srb, md_first, md_second) = (17_010.0 / 75.2, 95_550.0 / 261.0, 16_820.0 / 700.0);
    let stages = [
        ("stage1", [6.0 * t_srb + t_first, 6.0 * md_srb + md_first]),
        ("stage2", [3.0 * t_srb + t_first, 3.0 * md_srb + md_first]),
        ("stage3", [t_first, md_first]),
        ("stage4", [t_second, md_second]),
    ];
    for (k, (name, args)) in stages.iter().enumerate() {
        assert_rhs_matches_model_tape(&program, phase_id(&program, name), args, 7 + k as u64);
    }
    // Ariane 5 case 1: engines chosen by the phase's arguments (boosters, core, upper).
    let program = load_model("models/ariane5/case1.ocp");
    for (name, args) in [
        ("boost", [2.0, 1.0, 0.0]),
        ("fairing", [0.0, 1.0, 0.0]),
        ("burn1", [0.0, 0.0, 1.0]),
    ] {
        assert_rhs_matches_model_tape(&program, phase_id(&program, name), &args, 3);
    }
    let coast_cd = 0.3026 * constant(&program, "area_core") / constant(&program, "S_ref");
    let s_ref = constant(&program, "S_ref");
    assert_rhs_matches_model_tape(&program, phase_id(&program, "coast"), &[coast_cd, s_ref], 5);
    assert_rhs_matches_model_tape(&program, phase_id(&program, "reentry"), &[1.0, s_ref], 6);
}

const PUSH: &str = "
param k [N] in [1, 10] guess 2
model push(thrust [N]) {
  state x [m] nominal 1
  state v [m/s] nominal 1
  state m [kg] nominal 1
  control u [1] in [0, 1]
  let accel = u * thrust / m
  der x = v
  der v = accel
  der m = -thrust / (1000 [m/s])
}
phase go: push(thrust = k * (1 + t / 1 [s])) {
  start = 0 [s]
  end = 1 [s]
  initial { x = 0 [m]; v = 0 [m/s]; m = 2 [kg] }
  guess { u = 0.5 + t / 4 [s] }
}
minimize go.end.m
";

#[test]
fn arguments_and_lets_of_time_and_parameters_have_the_hand_values_and_derivatives() {
    let program = load_text(PUSH);
    let library = library();
    let model = &program.models[0];
    let exprs = [
        &model.ders[1],
        &model.ders[2],
        &program.phases[0].guesses[0].value,
    ];
    let (tape, l) = lower_phase_functions(
        &program,
        0,
        &exprs,
        &["der_v", "der_m", "guess_u"],
        &library,
    )
    .expect("lowers");
    let (t, m, u, k) = (0.5, 2.0, 0.3, 3.0);
    let mut x = vec![0.0; l.len()];
    x[l.time()] = t;
    x[l.state(2)] = m;
    x[l.control(0)] = u;
    x[l.param(0)] = k;
    let thrust = k * (1.0 + t);
    let mut ws = TapeWorkspace::new(&tape);
    let mut f = vec![0.0; 3];
    let mut jac = vec![0.0; 3 * l.len()];
    tape.jacobian(&mut ws, &x, &mut f, &mut jac)
        .expect("finite");
    let n = l.len();
    assert!(close(f[0], u * thrust / m, 1e-15), "der v = {}", f[0]);
    assert!(close(f[1], -thrust / 1000.0, 1e-15), "der m = {}", f[1]);
    assert!(close(f[2], 0.5 + t / 4.0, 1e-15), "guess u = {}", f[2]);
    // d(der v)/dt = u k / m, d/dk = u (1 + t) / m, d/dm = -u thrust / m^2, d/du = thrust / m.
    assert!(close(jac[l.time()], u * k / m, 1e-15));
    assert!(close(jac[l.param(0)], u * (1.0 + t) / m, 1e-15));
    assert!(close(jac[l.state(2)], -u * thrust / (m * m), 1e-15));
    assert!(close(jac[l.control(0)], thrust / m, 1e-15));
    assert!(close(jac[n + l.time()], -k / 1000.0, 1e-15));
    assert!(close(jac[2 * n + l.time()], 0.25, 1e-15));
    assert_eq!(jac[2 * n + l.param(0)], 0.0);
}

#[test]
fn a_let_of_time_and_a_guess_law_of_time() {
    // orbit_raising.ocp: `let mass = m0 - mass_flow * t` with m0 = 1 kg, mass_flow = 0.0749 kg/s,
    // thrust 0.1405 N, mu = 1; der vr = vt^2/r - mu/r^2 + thrust sin(phi) / mass.
    let program = load_model("models/classic/orbit_raising.ocp");
    let library = library();
    let model = &program.models[0];
    let (tape, l) = lower_phase_functions(&program, 0, &[&model.ders[2]], &["der_vr"], &library)
        .expect("lowers");
    let (t, r, vt, phi): (f64, f64, f64, f64) = (2.0, 1.3, 0.8, 0.4);
    let mut x = vec![0.0; l.len()];
    x[l.time()] = t;
    x[l.state(0)] = r;
    x[l.state(3)] = vt;
    x[l.control(0)] = phi;
    let mass = 1.0 - 0.0749 * t;
    let hand = vt * vt / r - 1.0 / (r * r) + 0.1405 * phi.sin() / mass;
    let f = eval(&tape, &x);
    assert!(close(f[0], hand, 1e-14), "{} vs {hand}", f[0]);

    // ascent2d.ocp: guess { u = 1.2 [rad] * (1 - t / 230 [s]) }.
    let program = load_model("models/classic/ascent2d.ocp");
    let guess = &program.phases[0].guesses[0].value;
    let (tape, l) = lower_phase_functions(&program, 0, &[guess], &["u"], &library).expect("lowers");
    let mut x = vec![0.0; l.len()];
    x[l.time()] = 100.0;
    assert!(close(
        eval(&tape, &x)[0],
        1.2 * (1.0 - 100.0 / 230.0),
        1e-15
    ));
}

fn span(start: usize) -> Span {
    Span::new(FileId(0), start..start + 3)
}

fn expr(kind: ExprKind, start: usize) -> ir::Expr {
    ir::Expr {
        kind,
        dim: Dim::LENGTH,
        span: span(start),
    }
}

#[test]
fn phase_values_durations_and_integrals_are_rejected_on_their_span() {
    // The checker already refuses them in path constraints, bounds and guesses (E0209),
    let text = "model f { state h [m]\n der h = 1 [m/s] }\n\
                phase a: f { start = 0 [s]\n end = 1 [s]\n path { h <= a.end.h } }\n\
                minimize a.end.h\n";
    assert_eq!(check_codes(text), ["E0209"]);

    // so the lowering is tested with expressions built here: h - ascent.end.h in Goddard.
    let program = load_model("models/classic/goddard.ocp");
    let library = library();
    let end_h = ExprKind::PhaseValue {
        phase: 0,
        point: PhasePoint::End,
        var: PhaseVar::State(0),
    };
    let integral = ExprKind::PhaseIntegral(0, Box::new(expr(ExprKind::Local(Local::State(0)), 40)));
    for (kind, text) in [
        (end_h, "`ascent.end.h`"),
        (ExprKind::PhaseDuration(0), "`ascent.duration`"),
        (integral, "`ascent.integral(...)`"),
    ] {
        let difference = expr(
            ExprKind::Sum(vec![
                (false, expr(ExprKind::Local(Local::State(0)), 0)),
                (true, expr(kind, 10)),
            ]),
            0,
        );
        let err = lower_phase_functions(&program, 0, &[&difference], &["path"], &library)
            .expect_err("a phase quantity at a point");
        assert_eq!(err.code, "E1003");
        assert_eq!(
            err.message,
            format!("{text} cannot be used here: this expression is evaluated at every point of a phase")
        );
        assert_eq!(err.labels[0].span, span(10), "on the phase quantity itself");
        assert!(err
            .help
            .as_deref()
            .unwrap_or("")
            .contains("event constraints"));
    }
}

#[test]
fn a_name_per_expression_and_indices_that_exist() {
    let program = load_model("models/classic/goddard.ocp");
    let library = library();
    let der = &program.models[0].ders[0];
    let err = lower_phase_functions(&program, 0, &[der], &[], &library).expect_err("no name");
    assert_eq!(err.code, "E1002");
    let err = lower_phase_functions(&program, 5, &[der], &["x"], &library).expect_err("no phase");
    assert_eq!(err.code, "E1001");
    // A state index beyond the model is an error, not a silently added input.
    let bad = expr(ExprKind::Local(Local::State(7)), 0);
    let err = lower_phase_functions(&program, 0, &[&bad], &["x"], &library).expect_err("no state");
    assert_eq!(err.code, "E1001");
}

#[test]
fn long_let_chains_are_lowered_once_per_point() {
    // l_k = l_(k-1) + l_(k-1): inlined at every use, 60 lets would take 2^60 steps.
    let mut text = String::from("model chain {\n  state x [m] nominal 1\n  let l0 = x\n");
    for k in 1..=60 {
        text.push_str(&format!("  let l{k} = l{} + l{}\n", k - 1, k - 1));
    }
    text.push_str(
        "  der x = l60 / 1 [s]\n}\nphase a: chain {\n  start = 0 [s]\n  end = 1 [s]\n}\n\
         minimize a.end.l60 + a.start.l60\n",
    );
    let program = load_text(&text);
    let library = library();
    let der = &program.models[0].ders[0];
    let (tape, l) =
        lower_phase_functions(&program, 0, &[der], &["der_x"], &library).expect("lowers");
    let mut x = vec![0.0; l.len()];
    x[l.state(0)] = 1.5;
    assert_eq!(eval(&tape, &x), [1.5 * 2f64.powi(60)]);
    let objective = &program.objective.as_ref().expect("objective").expr;
    let items = [ocp::lower::MissionItem {
        expr: objective,
        at: None,
        name: "objective".into(),
    }];
    let mission = lower_mission(&program, &items, &library).expect("lowers");
    assert_eq!(mission.inputs.len(), 2, "x at the start and at the end");
    assert_eq!(eval(&mission.tape, &[1.0, 2.0]), [3.0 * 2f64.powi(60)]);
}
