//! The mission tape (`lower_mission`): one tape per mission of `models/` holds the objective,
//! the mission constraints, outputs, event constraints, jump values and non-constant initial
//! values; its inputs are created on first use and mean what the IR means (event constraints
//! at the event, jumps at the predecessor's end in its model, initial values at the start);
//! values agree with hand computations from the mission files and the stdlib, `P.end.<let>`
//! with the phase point tape of the let; Jacobians match central finite differences; plain
//! names and `t` at mission level are E1003, a two-sided constraint with a varying bound
//! E1008.

mod lower_common;

use lower_common::*;
use ocp::diag::{render_plain, Span};
use ocp::ir::{self, Dim, ExprKind, Local, PhasePoint, PhaseVar};
use ocp::lower::{
    constraint_function, lower_mission, lower_phase_functions, MissionInput, MissionItem,
    MissionTape,
};

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

fn position(mission: &MissionTape, input: MissionInput) -> usize {
    mission
        .inputs
        .iter()
        .position(|i| *i == input)
        .unwrap_or_else(|| panic!("no input {input:?} in {:?}", mission.inputs))
}

fn item<'a>(expr: &'a ir::Expr, at: Option<(usize, f64)>, name: &str) -> MissionItem<'a> {
    MissionItem {
        expr,
        at,
        name: name.into(),
    }
}

fn lower_one(program: &ir::Program, item: MissionItem) -> MissionTape {
    lower_mission(program, &[item], &library()).expect("lowers")
}

#[test]
fn every_mission_lowers_into_one_mission_tape() {
    let library = library();
    for path in mission_files() {
        let program = load(&path);
        let entries = mission_entries(&program);
        let mission = lower_mission(&program, &items(&entries), &library)
            .unwrap_or_else(|d| panic!("{}: {d:?}", path.display()));
        assert_eq!(mission.tape.n_outputs(), entries.len());
        assert_eq!(mission.tape.n_inputs(), mission.inputs.len());
        for (k, a) in mission.inputs.iter().enumerate() {
            assert!(
                !mission.inputs[..k].contains(a),
                "{}: input {a:?} twice",
                path.display()
            );
            match *a {
                MissionInput::Time { phase, tau }
                | MissionInput::State { phase, tau, .. }
                | MissionInput::Control { phase, tau, .. } => {
                    let events = &program.phases[phase].events;
                    assert!(
                        tau == 0.0 || tau == 1.0 || events.iter().any(|e| e.tau == tau),
                        "{a:?}"
                    );
                }
                MissionInput::Integral { phase, integrand } => {
                    assert_eq!(mission.integrands[integrand].0, phase)
                }
                MissionInput::Param(_) | MissionInput::Duration(_) => {}
            }
        }
    }
    // What case 1 holds: the objective, 2 mission constraints (propellant left, the parking
    // radius), 12 outputs, 4 + 4 + 2 + 1 event constraints, 4 jumps and the lift-off mass (the
    // only non-constant initial value).
    let program = load_model("models/ariane5/case1.ocp");
    let entries = mission_entries(&program);
    assert_eq!(entries.len(), 1 + 2 + 12 + 11 + 4 + 1);
}

#[test]
fn goddard_objective_is_the_final_altitude() {
    let program = load_model("models/classic/goddard.ocp");
    let objective = &program
        .objective
        .as_ref()
        .expect("maximize ascent.end.h")
        .expr;
    let mission = lower_one(&program, item(objective, None, "objective"));
    assert_eq!(
        mission.inputs,
        [MissionInput::State {
            phase: 0,
            tau: 1.0,
            index: 0
        }],
        "only h at the end of `ascent`"
    );
    assert_eq!(eval(&mission.tape, &[1.01283]), [1.01283]);
    // The whole Goddard mission adds m at the end (`final { m == m_final }`); the initial
    // values are constants and stay out of the tape.
    let entries = mission_entries(&program);
    let mission = lower_mission(&program, &items(&entries), &library()).expect("lowers");
    let end = |index| MissionInput::State {
        phase: 0,
        tau: 1.0,
        index,
    };
    assert_eq!(mission.inputs, [end(0), end(2)]);
    assert_eq!(entries[1].bounds, Some((0.6, 0.6)));
}

#[test]
fn case1_mass_budget_jumps_and_liftoff_mass_have_the_stdlib_values() {
    let program = load_model("models/ariane5/case1.ocp");
    // Paper Table 2 (as in stdlib/ariane5.ocp): H155 170 000 kg of which 155 000 kg propellant
    // burnt in 570 s, P230 275 000 kg loaded and 39 000 kg dry, L9.7 3 800 kg dry; payload 1
    // 3 000 kg; a booster leaves with 22.3 kg of propellant; stage separation at 568 s.
    let (h155_total, h155_mdot) = (170_000.0, 155_000.0 / 570.0);
    let (p230_total, p230_sep) = (275_000.0, 39_000.0 + 22.3);
    let (l97_dry, payload1) = (3800.0, 3000.0);
    let h155_at_sep = h155_total - h155_mdot * 568.0;
    let (burn2, reentry) = (phase_id(&program, "burn2"), phase_id(&program, "reentry"));
    let (payload2, l97_prop) = (
        param_id(&program, "payload2"),
        param_id(&program, "l97_prop"),
    );

    // propellant_left: burn2.end.m - l97_dry - payload2 >= 0 [kg]
    let c = &program.constraints[0];
    assert_eq!(c.name.as_deref(), Some("propellant_left"));
    let f = constraint_function(&program, c).expect("constant bound");
    assert_eq!((f.lower, f.upper), (0.0, f64::INFINITY));
    let mission = lower_one(&program, item(&f.expr, None, "propellant_left"));
    let m_end = MissionInput::State {
        phase: burn2,
        tau: 1.0,
        index: state_index(&program, burn2, "m"),
    };
    assert_eq!(mission.inputs.len(), 2);
    let mut x = vec![0.0; 2];
    x[position(&mission, m_end)] = 9100.0;
    x[position(&mission, MissionInput::Param(payload2))] = 2020.0;
    let value = eval(&mission.tape, &x)[0];
    assert!(close(value, 9100.0 - l97_dry - 2020.0, 1e-15), "{value}");

    // The jumps, each in the predecessor's end context; all are constants.
    let jump = |name: &str| {
        let p = phase_id(&program, name);
        let link = program.phases[p].link.as_ref().expect("linked");
        (&link.jumps[0].value, link.predecessor)
    };
    for (name, expected) in [
        ("fairing", 2.0 * p230_sep),
        ("burn1", h155_at_sep),
        ("coast", payload1),
        ("reentry", h155_at_sep),
    ] {
        let (value, predecessor) = jump(name);
        let mission = lower_one(&program, item(value, Some((predecessor, 1.0)), name));
        assert!(mission.inputs.is_empty(), "{name}: {:?}", mission.inputs);
        let v = eval(&mission.tape, &[])[0];
        assert!(close(v, expected, 1e-15), "{name}: jump {v} vs {expected}");
    }
    assert_eq!(
        program.phases[reentry].link.as_ref().map(|l| l.predecessor),
        Some(phase_id(&program, "core"))
    );

    // initial { m = liftoff_mass(payload1 + payload2, l97_prop) } at the start of `boost`.
    let boost = phase_id(&program, "boost");
    let m = state_index(&program, boost, "m");
    let (_, value) = program.phases[boost]
        .initial_fixed
        .iter()
        .find(|(s, _)| *s == m)
        .expect("m is fixed");
    let mission = lower_one(&program, item(value, Some((boost, 0.0)), "m0"));
    let mut x = vec![0.0; 2];
    x[position(&mission, MissionInput::Param(payload2))] = 2020.0;
    x[position(&mission, MissionInput::Param(l97_prop))] = 9000.0;
    let v = eval(&mission.tape, &x)[0];
    let hand = h155_total + 2.0 * p230_total + l97_dry + payload1 + 2020.0 + 9000.0;
    assert!(close(v, hand, 1e-15), "lift-off mass {v} vs {hand}");
}

/// A `P.end.<let>` of the mission tape against the let lowered as a phase point function,
/// at the same states, controls, time and parameters.
fn assert_end_let_matches_point_tape(program: &ir::Program, expr: &ir::Expr, phase: usize) {
    let ExprKind::PhaseValue {
        var: PhaseVar::ModelLet(i),
        ..
    } = expr.kind
    else {
        panic!("not a let: {expr:?}")
    };
    let library = library();
    let mission = lower_mission(program, &[item(expr, None, "let")], &library).expect("lowers");
    let let_expr = ir::Expr {
        kind: ExprKind::Local(Local::ModelLet(i)),
        dim: expr.dim,
        span: Span::DUMMY,
    };
    let (point, l) =
        lower_phase_functions(program, phase, &[&let_expr], &["let"], &library).expect("lowers");
    let mut rng = Rng::new(99);
    for _ in 0..3 {
        let x = random_point(program, phase, &l, &mut rng);
        let y: Vec<f64> = mission
            .inputs
            .iter()
            .map(|input| match *input {
                MissionInput::State {
                    phase: p,
                    tau,
                    index,
                } if p == phase && tau == 1.0 => x[l.state(index)],
                MissionInput::Control {
                    phase: p,
                    tau,
                    index,
                } if p == phase && tau == 1.0 => x[l.control(index)],
                MissionInput::Time { phase: p, tau } if p == phase && tau == 1.0 => x[l.time()],
                MissionInput::Param(k) => x[l.param(k)],
                other => panic!("{other:?} is not at the end of phase {phase}"),
            })
            .collect();
        let (a, b) = (eval(&mission.tape, &y)[0], eval(&point, &x)[0]);
        assert!(close(a, b, 1e-14), "mission tape {a}, point tape {b}");
    }
}

#[test]
fn a_let_at_a_phase_end_is_the_let_of_that_point() {
    let program = load_model("models/ariane5/case1.ocp");
    let reentry = phase_id(&program, "reentry");
    // output splash_lat_deg = reentry.end.lat_geodetic [deg]: a function of `lat` only.
    let output = program
        .outputs
        .iter()
        .find(|o| o.name == "splash_lat_deg")
        .expect("output");
    assert_end_let_matches_point_tape(&program, &output.expr, reentry);
    let mission = lower_one(&program, item(&output.expr, None, "lat"));
    let lat = state_index(&program, reentry, "lat");
    assert_eq!(
        mission.inputs,
        [MissionInput::State {
            phase: reentry,
            tau: 1.0,
            index: lat
        }]
    );
    // geodetic latitude atan2(sin d, (1 - f)^2 cos d), WGS-84 f = 1 / 298.257223563.
    let (d, f): (f64, f64) = (0.1, 1.0 / 298.257223563);
    let hand = d.sin().atan2((1.0 - f).powi(2) * d.cos());
    assert!(close(eval(&mission.tape, &[d])[0], hand, 1e-14));

    // `boost.end.thrust`: P230 table of t, atmosphere of the end state, the phase's arguments.
    let boost = phase_id(&program, "boost");
    let thrust = ir::Expr {
        kind: ExprKind::PhaseValue {
            phase: boost,
            point: PhasePoint::End,
            var: PhaseVar::ModelLet(let_index(&program, boost, "thrust")),
        },
        dim: Dim::NONE,
        span: Span::DUMMY,
    };
    assert_end_let_matches_point_tape(&program, &thrust, boost);
    let mission = lower_one(&program, item(&thrust, None, "thrust"));
    assert!(mission.inputs.contains(&MissionInput::Time {
        phase: boost,
        tau: 1.0
    }));
}

const TWO_PHASES: &str = "
param p [m] in [0, 10] guess 1
param q [m] in [0, 10] guess 2
model one {
  state x [m] nominal 1
  state y [m] nominal 1
  control u [m/s] in [-1, 1]
  let s = x + 2 * y
  der x = u
  der y = -u
}
model two(k = 1) {
  state y [m] nominal 1
  state x [m] nominal 1
  control w [m/s] in [-1, 1]
  der y = w * k
  der x = w
}
phase a: one {
  start = 0 [s]
  end = 1 [s]
  initial { x = p; y = 0 [m] }
  at tau = 0.5 { mid: x <= q }
  final { late: t >= 1 [s]; fin: s == p }
}
phase b: two(k = 2) after a {
  jump { x = y + 1 [m] }
  end in [1, 5] guess 2 [s]
  final { same: x == a.end.x }
}
minimize a.integral(u^2)
constraints { short: b.duration <= 3 [s] }
output energy = a.integral(u^2) [m^2/s]
output area = a.integral(x) [m*s]
";

#[test]
fn each_item_is_evaluated_where_the_ir_places_it() {
    let program = load_text(TWO_PHASES);
    let entries = mission_entries(&program);
    let names: Vec<&str> = entries.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "objective",
            "short",
            "energy",
            "area",
            "a@0.5.mid",
            "a@1.late",
            "a@1.fin",
            "a.initial.0",
            "b@1.same",
            "b.jump.1"
        ]
    );
    let mission = lower_mission(&program, &items(&entries), &library()).expect("lowers");
    use MissionInput as I;
    let st = |phase, tau, index| I::State { phase, tau, index };
    // In order of first use; the two integrals of u^2 are one.
    assert_eq!(
        mission.inputs,
        [
            I::Integral {
                phase: 0,
                integrand: 0
            },
            I::Duration(1),
            I::Integral {
                phase: 0,
                integrand: 1
            },
            st(0, 0.5, 0),
            I::Param(1),
            I::Time { phase: 0, tau: 1.0 },
            st(0, 1.0, 0),
            st(0, 1.0, 1),
            I::Param(0),
            st(1, 1.0, 1),
        ]
    );
    assert_eq!(mission.integrands.len(), 2);
    assert_eq!(
        mission.integrands[1].1.kind,
        ExprKind::Local(Local::State(0))
    );
    let link = program.phases[1].link.as_ref().expect("b follows a");
    assert_eq!(link.jumps[0].state, 1, "the jump sets `two`'s x");
    assert_eq!(link.continuous, [(0, 1)], "y of `two` continues y of `one`");
    // The jump `x = y + 1` of `b` reads `y` of `a`'s model: index 1 there (0 in `two`).
    let jump = lower_one(&program, item(&link.jumps[0].value, Some((0, 1.0)), "jump"));
    assert_eq!(jump.inputs, [st(0, 1.0, 1)]);

    let mut x = vec![0.0; mission.inputs.len()];
    let values = [
        (
            I::Integral {
                phase: 0,
                integrand: 0,
            },
            0.7,
        ),
        (I::Duration(1), 2.5),
        (
            I::Integral {
                phase: 0,
                integrand: 1,
            },
            0.4,
        ),
        (st(0, 0.5, 0), 1.5),
        (I::Param(1), 2.0),
        (I::Time { phase: 0, tau: 1.0 }, 1.0),
        (st(0, 1.0, 0), 0.8),
        (st(0, 1.0, 1), 0.3),
        (I::Param(0), 1.1),
        (st(1, 1.0, 1), 1.9),
    ];
    for (input, v) in values {
        x[position(&mission, input)] = v;
    }
    let f = eval(&mission.tape, &x);
    let bounds: Vec<Option<(f64, f64)>> = entries.iter().map(|e| e.bounds).collect();
    let inf = f64::INFINITY;
    let expected = [
        (0.7, None),
        (2.5, Some((-inf, 3.0))),
        (0.7, None),
        (0.4, None),
        (1.5 - 2.0, Some((-inf, 0.0))), // mid: x(0.5) - q <= 0
        (1.0, Some((1.0, inf))),        // late: t(end) >= 1 s
        (0.8 + 2.0 * 0.3 - 1.1, Some((0.0, 0.0))), // fin: s(end) - p == 0
        (1.1, None),                    // initial x = p
        (1.9 - 0.8, Some((0.0, 0.0))),  // same: b.x(end) - a.x(end) == 0
        (0.3 + 1.0, None),              // jump: a.y(end) + 1 m
    ];
    for (k, (value, b)) in expected.iter().enumerate() {
        assert!(
            close(f[k], *value, 1e-15),
            "{}: {} vs {value}",
            names[k],
            f[k]
        );
        assert_eq!(bounds[k], *b, "{}", names[k]);
    }
}

#[test]
fn mission_tapes_have_the_jacobian_of_finite_differences() {
    let library = library();
    let mut rng = Rng::new(777);
    for path in mission_files() {
        let program = load(&path);
        let entries = mission_entries(&program);
        let mission = lower_mission(&program, &items(&entries), &library).expect("lowers");
        for _ in 0..3 {
            let x = random_mission_point(&program, &mission.inputs, &mut rng);
            if let Err(e) = check_jacobian(&mission.tape, &x, 1e-5) {
                panic!(
                    "{} at {x:?}: {e}\ninputs {:?}",
                    path.display(),
                    mission.inputs
                );
            }
        }
    }
}

#[test]
fn plain_names_and_time_at_mission_level_are_errors() {
    // The checker refuses `t` and plain model names in mission expressions (E0209, E0201),
    let base = "model f { state h [m]\n der h = 1 [m/s] }\n\
                phase a: f { start = 0 [s]\n end = 1 [s] }\nminimize a.end.h\n";
    assert_eq!(
        check_codes(&format!("{base}output when = t [s]\n")),
        ["E0209"]
    );
    assert!(!check_codes(&format!("{base}output height = h [m]\n")).is_empty());

    // so the lowering is tested with expressions built here.
    let program = load_model("models/classic/goddard.ocp");
    let library = library();
    let span = Span::new(ocp::diag::FileId(0), 3..4);
    let time = ir::Expr {
        kind: ExprKind::Time,
        dim: Dim::TIME,
        span,
    };
    let err = lower_mission(&program, &[item(&time, None, "t")], &library).expect_err("no t");
    assert_eq!(err.code, "E1003");
    assert!(
        err.message.starts_with("absolute time `t` has no meaning"),
        "{}",
        err.message
    );
    assert!(err.help.as_deref().unwrap_or("").contains("P.end.t"));
    assert_eq!(err.primary_span(), Some(span));
    // With a place, `t` is that point's time.
    let mission = lower_one(&program, item(&time, Some((0, 0.25)), "t"));
    assert_eq!(
        mission.inputs,
        [MissionInput::Time {
            phase: 0,
            tau: 0.25
        }]
    );

    let state = ir::Expr {
        kind: ExprKind::Local(Local::State(0)),
        dim: Dim::LENGTH,
        span,
    };
    let err = lower_mission(&program, &[item(&state, None, "h")], &library).expect_err("no h");
    assert_eq!(err.code, "E1003");
    assert_eq!(err.primary_span(), Some(span));
    let err = lower_mission(&program, &[item(&state, Some((0, 1.5)), "h")], &library)
        .expect_err("tau outside [0, 1]");
    assert_eq!(err.code, "E1001");
}

const WINDOW: &str = "param cap [kg] in [0, 10] guess 5
model tank {
  state m [kg] nominal 1
  der m = -1 [kg/s]
}
phase burn: tank {
  start = 0 [s]
  end = 1 [s]
  initial { m = 5 [kg] }
  final { above: m >= cap }
}
constraints { window: 0 [kg] <= burn.end.m <= cap }
minimize burn.end.m
";

#[test]
fn a_varying_bound_moves_into_the_expression_unless_both_sides_are_given() {
    let (program, sources) = load_text_with_sources(WINDOW);
    // final { above: m >= cap } is m - cap in [0, inf].
    let above = &program.phases[0].events[0].constraints[0];
    let f = constraint_function(&program, above).expect("one side moves");
    assert_eq!((f.lower, f.upper), (0.0, f64::INFINITY));
    let mission = lower_one(&program, item(&f.expr, Some((0, 1.0)), "above"));
    let mut x = vec![0.0; 2];
    x[position(&mission, MissionInput::Param(0))] = 4.0;
    x[position(
        &mission,
        MissionInput::State {
            phase: 0,
            tau: 1.0,
            index: 0,
        },
    )] = 4.5;
    assert_eq!(eval(&mission.tape, &x), [0.5]);

    let window = &program.constraints[0];
    let err = constraint_function(&program, window).expect_err("two sides, one varying");
    assert_eq!(err.code, "E1008");
    insta::assert_snapshot!("two_sided_varying_bound", render_plain(&sources, &[err]));
}
