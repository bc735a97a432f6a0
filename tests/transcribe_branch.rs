//! The branching mission `models/examples/flyback.ocp` (one phase end with an `after`
//! successor and two branches into other models, mass drops that depend on a parameter, a
//! mission constraint across phases): its NLP Jacobian against finite differences with frozen
//! steps, its Hessian blocks and labels, the rows that start each linked phase, the simulated
//! guess, and a solve whose result is checked against closed forms of the mission's physics
//! (flat Earth, uniform gravity, no atmosphere: rocket-equation vertical rise, parabolic falls)
//! rather than against the program's own output.

mod transcribe_support;

use ocp::ir::{LinkKind, Program};
use ocp::nlp::Nlp;
use ocp::solve::verify::verify;
use ocp::solve::{solve_mission, MissionOutcome, SolveConfig};
use ocp::sqp::SqpStatus;
use ocp::transcribe::{transcribe, IntegratorChoice, Plan, TranscribeOptions};
use std::path::Path;
use transcribe_support::{check_mission, library, program, shooting_of};

const PATH: &str = "models/examples/flyback.ocp";

// The mission's data (models/examples/flyback.ocp), in SI.
const G: f64 = 9.81;
const VE: f64 = 3000.0;
const THRUST_BOOST: f64 = 300e3 + 60e3;
const THRUST_UPPER: f64 = 60e3;
const THRUST_FLYBACK: f64 = 100e3;
const T_SEP: f64 = 60.0;
const M_LIFTOFF_WITHOUT_RESERVE: f64 = 6000.0 + 200.0 + 2000.0 + 6000.0;
const M_BOOSTER_DRY: f64 = 2000.0;
const M_FAIRING: f64 = 200.0;
const M_UPPER_SEP: f64 = 6000.0 - THRUST_UPPER / VE * T_SEP;
const LANDING_RADIUS: f64 = 10e3;
const DROP_ZONE: (f64, f64) = (150e3, 300e3);

/// The plan index of phase `name`.
fn plan_index(plan: &Plan, name: &str) -> usize {
    plan.phases
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| panic!("no phase `{name}`"))
}

/// State `state` of phase `phase` at node `node` (`None`: the last node) in `x`.
fn state(plan: &Plan, x: &[f64], phase: &str, node: Option<usize>, state: &str) -> f64 {
    let p = &plan.phases[plan_index(plan, phase)];
    let j = node.unwrap_or(p.node_var.len() - 1);
    let i = p
        .state_names
        .iter()
        .position(|s| s == state)
        .unwrap_or_else(|| panic!("phase `{phase}` has no state `{state}`"));
    x[p.node_var[j] + i]
}

fn duration(plan: &Plan, x: &[f64], phase: &str) -> f64 {
    plan.phases[plan_index(plan, phase)].duration.eval(x)
}

fn reserve(plan: &Plan, x: &[f64]) -> f64 {
    let k = plan
        .param_names
        .iter()
        .position(|n| n == "reserve")
        .expect("the mission has `reserve`");
    x[plan.param_vars[k]]
}

fn close(what: &str, value: f64, expected: f64, tolerance: f64) {
    assert!(
        (value - expected).abs() <= tolerance,
        "{what}: {value} but expected {expected} (tolerance {tolerance})"
    );
}

/// Altitude and vertical speed of a vertical rise from rest at full thrust, t seconds after
/// lift-off from mass m0 (rocket equation in uniform gravity, integrated in closed form):
/// v = -ve ln(1 - k t) - g t, h = ve/k ((1 - k t) ln(1 - k t) + k t) - g t^2 / 2, k = mdot / m0.
fn vertical_rise(m0: f64, t: f64) -> (f64, f64) {
    let k = THRUST_BOOST / VE / m0;
    let l = (1.0 - k * t).ln();
    let v = -VE * l - G * t;
    let h = VE / k * ((1.0 - k * t) * l + k * t) - G * t * t / 2.0;
    (h, v)
}

/// Time to fall to h = 0 from altitude h with vertical speed vh, and the horizontal distance
/// covered at horizontal speed vx (vacuum parabola).
fn fall(h: f64, vh: f64, vx: f64) -> (f64, f64) {
    let t = (vh + (vh * vh + 2.0 * G * h).sqrt()) / G;
    (t, vx * t)
}

/// How a start state follows from the predecessor's end: a state of the same name, that state
/// minus an amount, or a value.
enum Start {
    Continuous(&'static str),
    Subtract(&'static str, f64),
    Set(f64),
}

/// A linked phase, its predecessor, and how each of its states starts.
type LinkedStart = (&'static str, &'static str, Vec<(&'static str, Start)>);

/// How each linked phase of the mission starts, given the reserve (the mission text).
fn start_rules(reserve: f64) -> Vec<LinkedStart> {
    use Start::*;
    let flight = |s: &'static str| (s, Continuous(s));
    vec![
        (
            "upper",
            "boost",
            vec![
                flight("x"),
                flight("h"),
                flight("vx"),
                flight("vh"),
                ("m", Subtract("m", M_BOOSTER_DRY + reserve + M_FAIRING)),
            ],
        ),
        (
            "boostback",
            "boost",
            vec![
                ("m", Subtract("m", M_UPPER_SEP + M_FAIRING)),
                flight("x"),
                flight("h"),
                flight("vx"),
                flight("vh"),
            ],
        ),
        (
            "fairing",
            "boost",
            vec![
                flight("h"),
                flight("vh"),
                ("m", Set(M_FAIRING)),
                flight("x"),
                flight("vx"),
            ],
        ),
        (
            "descent",
            "boostback",
            vec![
                flight("h"),
                flight("vh"),
                flight("m"),
                flight("x"),
                flight("vx"),
            ],
        ),
    ]
}

/// Every linked phase starts where the mission text says: its predecessor's end state, mapped
/// by name (the three models order their states differently), with the jumps applied.
fn check_starts(plan: &Plan, x: &[f64], tolerance: f64) {
    for (phase, pred, rules) in start_rules(reserve(plan, x)) {
        for (name, rule) in rules {
            let value = state(plan, x, phase, Some(0), name);
            let expected = match rule {
                Start::Continuous(s) => state(plan, x, pred, None, s),
                Start::Subtract(s, dm) => state(plan, x, pred, None, s) - dm,
                Start::Set(v) => v,
            };
            let scale = 1.0 + expected.abs();
            close(
                &format!("{phase}.start.{name} from {pred}.end"),
                value,
                expected,
                tolerance * scale,
            );
        }
    }
}

#[test]
fn one_phase_end_has_an_after_successor_and_two_branches_into_other_models() {
    let program: Program = program(PATH);
    let id = |name: &str| {
        program
            .phases
            .iter()
            .position(|p| p.name == name)
            .expect("phase")
    };
    let boost = id("boost");
    let mut kinds: Vec<(String, LinkKind)> = program
        .successors(boost)
        .map(|s| {
            let link = program.phases[s].link.as_ref().expect("linked");
            (program.phases[s].name.clone(), link.kind)
        })
        .collect();
    kinds.sort_by(|a, b| a.0.cmp(&b.0));
    assert_eq!(
        kinds,
        [
            ("boostback".to_string(), LinkKind::Branch),
            ("fairing".to_string(), LinkKind::Branch),
            ("upper".to_string(), LinkKind::After),
        ]
    );
    let model = |name: &str| program.models[program.phases[id(name)].model].name.clone();
    assert_eq!(
        [model("boost"), model("boostback"), model("fairing")],
        ["stack", "flyback", "ballistic"]
    );
    assert!(program.models[program.phases[id("fairing")].model]
        .controls
        .is_empty());
}

#[test]
fn flyback_jacobian_matches_finite_differences() {
    check_mission(PATH);
}

/// Each start state of a linked phase has exactly one row (a link or a jump), and it reads the
/// predecessor's state of the same name.
#[test]
fn every_linked_start_state_has_one_row_reading_the_same_state_by_name() {
    let program = program(PATH);
    for separable in [true, false] {
        let nlp = shooting_of(&program, separable);
        let plan = nlp.plan();
        let labels = nlp.con_labels();
        for (phase, pred, rules) in start_rules(0.0) {
            let p = &plan.phases[plan_index(plan, phase)];
            let q = &plan.phases[plan_index(plan, pred)];
            let end = q.node_var[q.node_var.len() - 1];
            for (name, rule) in rules {
                let si = p.state_names.iter().position(|s| s == name).expect("state");
                let start_var = p.node_var[0] + si;
                let rows: Vec<usize> = (0..labels.len())
                    .filter(|&r| {
                        labels[r].phase == phase
                            && labels[r].node == Some(0)
                            && (labels[r].name == format!("link of {name} from {pred}")
                                || labels[r].name == format!("jump of {name}"))
                    })
                    .collect();
                assert_eq!(
                    rows.len(),
                    1,
                    "{phase}.start.{name}: rows {:?}",
                    rows.iter().map(|&r| &labels[r].name).collect::<Vec<_>>()
                );
                let mut terms = plan.rows.linear[rows[0]].clone();
                terms.sort_by_key(|t| t.0);
                let mut expected = vec![(start_var, 1.0)];
                match rule {
                    Start::Continuous(s) | Start::Subtract(s, _) => {
                        let pi = q.state_names.iter().position(|n| n == s).expect("state");
                        expected.push((end + pi, -1.0));
                    }
                    Start::Set(_) => {}
                }
                expected.sort_by_key(|t| t.0);
                assert_eq!(terms, expected, "{phase}.start.{name}");
            }
        }
    }
}

/// The guess simulates the phase graph: branches start from the simulated end of `boost`
/// with the jumps applied, the vertical rise follows the rocket equation and the falls are
/// parabolas.
#[test]
fn the_guess_starts_every_branch_from_its_predecessor_and_follows_the_physics() {
    let program = program(PATH);
    let mut nlp = shooting_of(&program, true);
    let x = nlp.initial_point();
    let plan = nlp.plan();
    close("reserve guess", reserve(plan, &x), 650.0, 0.0);
    check_starts(plan, &x, 1e-12);
    // Node 1 of `boost` is at 7.5 s, inside the fixed vertical segment (10 s).
    let m0 = M_LIFTOFF_WITHOUT_RESERVE + 650.0;
    let (h, vh) = vertical_rise(m0, 7.5);
    close(
        "boost h at 7.5 s",
        state(plan, &x, "boost", Some(1), "h"),
        h,
        1e-6 * h,
    );
    close(
        "boost vh at 7.5 s",
        state(plan, &x, "boost", Some(1), "vh"),
        vh,
        1e-6 * vh,
    );
    close(
        "boost x at 7.5 s",
        state(plan, &x, "boost", Some(1), "x"),
        0.0,
        1e-9,
    );
    close(
        "boost end mass",
        state(plan, &x, "boost", None, "m"),
        m0 - THRUST_BOOST / VE * T_SEP,
        1e-6,
    );
    // The fairing's guessed duration (317 s - 60 s) is not its fall time: compare the
    // parabola at that duration.
    let t = duration(plan, &x, "fairing");
    close("fairing guessed duration", t, 257.0, 1e-9);
    let (h0, vh0, x0, vx0) = (
        state(plan, &x, "boost", None, "h"),
        state(plan, &x, "boost", None, "vh"),
        state(plan, &x, "boost", None, "x"),
        state(plan, &x, "boost", None, "vx"),
    );
    let h_end = h0 + vh0 * t - G * t * t / 2.0;
    close(
        "fairing guess h",
        state(plan, &x, "fairing", None, "h"),
        h_end,
        1e-6 * h0,
    );
    close(
        "fairing guess x",
        state(plan, &x, "fairing", None, "x"),
        x0 + vx0 * t,
        1e-6 * x0,
    );
    // Phase times along the graph: branches start at separation, descent after boostback.
    let start = |name: &str| plan.phases[plan_index(plan, name)].t0.eval(&x);
    close("boostback start", start("boostback"), T_SEP, 0.0);
    close("fairing start", start("fairing"), T_SEP, 0.0);
    close("descent start", start("descent"), T_SEP + 19.5, 1e-12);
    // The guess satisfies every link and jump row exactly.
    let mut g = vec![0.0; nlp.n_cons()];
    nlp.eval_functions(&x, &mut g).expect("the guess evaluates");
    let labels = nlp.con_labels();
    for (r, l) in labels.iter().enumerate() {
        if l.name.starts_with("link of") || l.name.starts_with("jump of") {
            assert!(g[r].abs() <= 1e-9, "{} {}: {}", l.phase, l.name, g[r]);
        }
    }
}

/// Solves `program` with its own settings; the solve must converge and pass verification.
fn solve(program: &Program) -> MissionOutcome {
    let mut config = SolveConfig::from_program(program).expect("the settings are valid");
    // These tests read the solution on the mission's own layout (and compare optima of
    // neighbouring missions): the grid stays as written.
    config.mesh.refine = false;
    let mut log = Vec::new();
    let outcome = solve_mission(program, &library(), &config, None, &mut log)
        .unwrap_or_else(|d| panic!("the solve could not start: {d:?}"));
    let log = String::from_utf8_lossy(&log);
    assert_eq!(outcome.result.status, SqpStatus::Converged, "{log}");
    assert!(
        outcome.verification.passed,
        "verification: {}",
        outcome.verification.message
    );
    outcome
}

/// The mission with another landing radius (the text of the file with one constant changed).
fn program_with_landing_radius(km: f64) -> Program {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(PATH);
    let text = std::fs::read_to_string(&path).expect("the mission file reads");
    let line = "const landing_radius = 10 [km]";
    assert!(text.contains(line));
    let text = text.replace(line, &format!("const landing_radius = {km} [km]"));
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    session
        .check_source(&path, &text)
        .map(|m| m.program)
        .unwrap_or_else(|d| panic!("the changed mission does not check: {d:?}"))
}

/// The solve converges and passes verification, and its result satisfies relations derived
/// from the mission's physics, not from earlier output: branch starts from boost's end with the
/// mass drops, the mass budget of every burn, the rocket equation in the vertical rise,
/// parabolic falls to the landing and impact points, the landing and drop-zone constraints,
/// and the linear tangent law of the upper stage's steering.
#[test]
fn flyback_solves_and_its_solution_obeys_the_physics() {
    let program = program(PATH);
    let guess_objective = {
        let nlp = shooting_of(&program, true);
        let x = nlp.initial_point();
        state(nlp.plan(), &x, "upper", None, "m")
    };
    let outcome = solve(&program);
    let x = &outcome.result.x;
    let plan = outcome.shooting.plan();
    let r = reserve(plan, x);
    eprintln!(
        "flyback: {} iterations, upper final mass {:.4} kg (guess {guess_objective:.1} kg), reserve {r:.4} kg",
        outcome.iterations, outcome.objective
    );
    // The objective is the upper stage's final mass, and the solve improved on the guess.
    close(
        "objective",
        outcome.objective,
        state(plan, x, "upper", None, "m"),
        1e-9,
    );
    assert!(outcome.objective > guess_objective + 100.0);

    // Links and jumps: every branch starts from boost's end, mapped by name, masses dropped.
    check_starts(plan, x, 1e-7);

    // Masses: constant mass flow in every burn; what separates from the upper stage is the
    // booster's dry mass with its reserve, and the fairing.
    let m0 = M_LIFTOFF_WITHOUT_RESERVE + r;
    close(
        "booster mass at separation",
        state(plan, x, "boostback", Some(0), "m"),
        M_BOOSTER_DRY + r,
        1e-6,
    );
    close(
        "lift-off mass",
        state(plan, x, "boost", Some(0), "m"),
        m0,
        1e-9,
    );
    close(
        "separation mass",
        state(plan, x, "boost", None, "m"),
        m0 - THRUST_BOOST / VE * T_SEP,
        1e-6,
    );
    let upper_time = duration(plan, x, "upper");
    close(
        "upper final mass",
        state(plan, x, "upper", None, "m"),
        state(plan, x, "upper", Some(0), "m") - THRUST_UPPER / VE * upper_time,
        1e-5,
    );
    // The booster burns its whole reserve: any left over would have been carried for nothing.
    let burn = duration(plan, x, "boostback");
    assert!(r > 10.0 && burn > 1.0, "reserve {r} kg, burn {burn} s");
    close(
        "booster mass after the burn",
        state(plan, x, "boostback", None, "m"),
        M_BOOSTER_DRY,
        1e-5,
    );
    close("reserve burnt", THRUST_FLYBACK / VE * burn, r, 1e-5);

    // The vertical rise (node 1 at 7.5 s) with the solution's lift-off mass.
    let (h, vh) = vertical_rise(m0, 7.5);
    close(
        "h at 7.5 s",
        state(plan, x, "boost", Some(1), "h"),
        h,
        1e-6 * h,
    );
    close(
        "vh at 7.5 s",
        state(plan, x, "boost", Some(1), "vh"),
        vh,
        1e-6 * vh,
    );
    close(
        "x at 7.5 s",
        state(plan, x, "boost", Some(1), "x"),
        0.0,
        1e-6,
    );

    // The upper stage's target.
    close("upper h", state(plan, x, "upper", None, "h"), 120e3, 1e-3);
    close("upper vh", state(plan, x, "upper", None, "vh"), 0.0, 1e-5);
    close(
        "upper vx",
        state(plan, x, "upper", None, "vx"),
        3200.0,
        1e-5,
    );
    // Optimality of the upper stage's steering (Pontryagin, flat Earth, uniform gravity, no
    // drag): the velocity costates are constant (x) and linear in t (h), so tan(theta) is
    // linear in t (the linear tangent law). The piecewise-linear pitch on 10 intervals follows
    // a straight line in tan(theta) to a fraction of a percent of its span.
    let p = &plan.phases[plan_index(plan, "upper")];
    let theta = &p.controls[0];
    let t0 = p.t0.eval(x);
    let points: Vec<(f64, f64)> = theta
        .knots
        .iter()
        .zip(&theta.knot_vars)
        .map(|(tau, &v)| (t0 + tau * upper_time, x[v].tan()))
        .collect();
    let n = points.len() as f64;
    let (st, sy) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mt, my) = (st / n, sy / n);
    let slope = points.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum::<f64>()
        / points.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    let span = points[0].1 - points[points.len() - 1].1;
    let worst = points
        .iter()
        .map(|p| (p.1 - my - slope * (p.0 - mt)).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "linear tangent law: slope {slope:e} 1/s, largest deviation {worst:e} of span {span}"
    );
    assert!(
        slope < 0.0 && worst < 2e-3 * span.abs(),
        "tan(theta) deviates {worst} from a line"
    );

    // The falls are parabolas: fall times and impact points from the start states.
    for (phase, from) in [("fairing", "boost"), ("descent", "boostback")] {
        let s = |n: &str| state(plan, x, from, None, n);
        let (t, dx) = fall(s("h"), s("vh"), s("vx"));
        close(
            &format!("{phase} fall time"),
            duration(plan, x, phase),
            t,
            1e-6 * t,
        );
        close(
            &format!("{phase} impact point"),
            state(plan, x, phase, None, "x"),
            s("x") + dx,
            1e-6 * dx.abs().max(1e3),
        );
        close(
            &format!("{phase} final h"),
            state(plan, x, phase, None, "h"),
            0.0,
            1e-3,
        );
    }
    // The mission constraint couples the launch site and the landing: the booster lands within
    // the landing radius (at its edge: a shorter return costs less reserve).
    let landing = state(plan, x, "descent", None, "x") - state(plan, x, "boost", Some(0), "x");
    assert!(
        landing.abs() <= LANDING_RADIUS + 1e-3,
        "the booster lands {landing} m from the launch site"
    );
    let impact = state(plan, x, "fairing", None, "x");
    assert!(
        impact >= DROP_ZONE.0 - 1e-3 && impact <= DROP_ZONE.1 + 1e-3,
        "the fairing falls at {impact} m"
    );
    let outputs: Vec<(&str, f64)> = outcome
        .outputs
        .iter()
        .map(|o| (o.name.as_str(), o.value))
        .collect();
    close(
        "output landing_km",
        outputs
            .iter()
            .find(|o| o.0 == "landing_km")
            .expect("output")
            .1,
        state(plan, x, "descent", None, "x") / 1e3,
        1e-12,
    );
}

/// The multiplier of the active landing constraint is the sensitivity of the upper stage's
/// final mass to the landing radius (kg per metre): compared with a central difference of the
/// optima of two missions with the radius 0.5 km smaller and larger.
#[test]
fn the_landing_multiplier_is_the_sensitivity_of_the_final_mass_to_the_radius() {
    let outcome = solve(&program(PATH));
    let labels = outcome.shooting.con_labels();
    let row = labels
        .iter()
        .position(|l| l.name == "rtls")
        .expect("the rtls row");
    assert_eq!(labels[row].unit, "m");
    // The NLP minimises -m: relaxing the upper bound by db changes m by +lambda db.
    let lambda = outcome.result.constraint_multipliers[row];
    let wider = solve(&program_with_landing_radius(10.5)).objective;
    let narrower = solve(&program_with_landing_radius(9.5)).objective;
    let sensitivity = (wider - narrower) / 1000.0;
    eprintln!("rtls: multiplier {lambda:e} kg/m, optima differ by {sensitivity:e} kg/m");
    assert!(lambda > 0.0, "the upper side of rtls is active");
    close("d m / d radius", sensitivity, lambda, 1e-2 * lambda);
}

/// Verification re-integrates the solution and evaluates every row on the re-integrated
/// trajectory, events and mission constraints included: with one pitch knot of the upper stage
/// changed after the solve, the final conditions of `upper` show the miss.
#[test]
fn verification_evaluates_events_on_the_reintegrated_trajectory() {
    let program = program(PATH);
    let outcome = solve(&program);
    let mut x = outcome.result.x.clone();
    let plan = outcome.shooting.plan();
    let theta = &plan.phases[plan_index(plan, "upper")].controls[0];
    // The last knot and its local copies (the shooting intervals read the copies).
    let knot = theta.knot_vars[theta.knot_vars.len() - 1];
    for (v, value) in x.iter_mut().enumerate() {
        if v == knot || plan.vars.copy_of[v] == Some(knot) {
            *value += 0.02;
        }
    }
    let mut tight = shooting_of(&program, true);
    let (reintegrated, _) = tight.reintegrate(&x).expect("the changed point integrates");
    let vh = state(tight.plan(), &reintegrated, "upper", None, "vh");
    assert!(
        vh.abs() > 1.0,
        "the pitch change moves the final vh ({vh} m/s)"
    );
    let report = verify(&mut tight, &x, 1e-6);
    assert!(!report.passed);
    let event = report
        .worst
        .iter()
        .find(|v| v.label.phase == "upper" && v.label.name == "final constraint 2")
        .unwrap_or_else(|| panic!("vh == 0 of upper is not reported: {:#?}", report.worst));
    close(
        "reported miss of vh",
        event.value,
        vh.abs(),
        1e-9 * vh.abs(),
    );
}

/// `without NAME` leaves out every constraint of that name, node bounds included (the
/// checker accepts a node bound's name in `without`).
#[test]
fn a_named_node_bound_can_be_left_out() {
    let program = program(PATH);
    let rows_named = |without: Vec<String>| {
        let options = TranscribeOptions {
            without,
            ..TranscribeOptions::default()
        };
        let (nlp, _) = transcribe(&program, &library(), &options, &IntegratorChoice::default())
            .expect("the mission transcribes");
        nlp.con_labels()
            .iter()
            .filter(|l| l.name == "upper_dry")
            .count()
    };
    // One row per node of `upper` (11 nodes).
    assert_eq!(rows_named(Vec::new()), 11);
    assert_eq!(rows_named(vec!["upper_dry".to_string()]), 0);
}
