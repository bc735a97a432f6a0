//! The typed IR of small missions: SI values, dimensions, tables in SI, defaults, the phase
//! graph with continuity and jumps, constraints and outputs. Expected numbers are hand
//! conversions (1 km = 1000 m, 1 deg = pi/180, 1 kN = 1000 N, 1 h = 3600 s).

use ocp::ir::{self, Dim, ExprKind, LinkKind, PhasePoint, PhaseVar};
use std::path::Path;

fn program(text: &str) -> ir::Program {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    match session
        .check_source(Path::new("ir_test.ocp"), text)
        .map(|m| m.program)
    {
        Ok(p) => p,
        Err(d) => panic!("{}", session.render(&d)),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn constants_are_si_with_dimensions() {
    let p = program(
        "const r = 6378.135 [km]\nconst a = 91.5 [deg]\nconst f = 2 [kN]\nconst mu = 3.986e14 [m^3/s^2]\n\
         const v = sqrt(mu / r)\nconst day_s = 1 [day] / 1 [h]\nfn sq(x [m]) -> [m^2] = x * x\nconst area = sq(3 [m])\n",
    );
    let c = |n: &str| p.consts.iter().find(|c| c.name == n).expect(n);
    assert!(close(c("r").value, 6_378_135.0));
    assert_eq!(c("r").dim, Dim::LENGTH);
    assert!(close(c("a").value, 91.5 * std::f64::consts::PI / 180.0));
    assert_eq!(c("a").dim, Dim::NONE);
    assert!(close(c("f").value, 2000.0));
    assert_eq!(c("f").dim, Dim([1, 1, -2, 0, 0, 0, 0]));
    assert!(close(c("v").value, (3.986e14f64 / 6_378_135.0).sqrt()));
    assert_eq!(c("v").dim, Dim([1, 0, -1, 0, 0, 0, 0]));
    assert!(close(c("day_s").value, 24.0));
    assert!(close(c("area").value, 9.0));
    assert_eq!(c("area").dim, Dim([2, 0, 0, 0, 0, 0, 0]));
}

#[test]
fn tables_are_converted_to_si() {
    let p = program(
        "table thrust(t [min]) -> [kN] linear clamp { 0: 1, 1: 2, 2: 4 }\n\
         table lift(mach, alpha [deg]) -> [1] pchip extrapolate {\n  alpha: [0, 90]\n  0.5: [0, 1]\n  2.0: [0, 2]\n}\n",
    );
    let t = &p.tables[0];
    assert_eq!(t.axes[0].values, vec![0.0, 60.0, 120.0]);
    assert_eq!(t.values, vec![1000.0, 2000.0, 4000.0]);
    assert_eq!(t.result_dim, Dim([1, 1, -2, 0, 0, 0, 0]));
    let l = &p.tables[1];
    assert_eq!(l.axes[0].values, vec![0.5, 2.0]);
    assert!(close(l.axes[1].values[1], std::f64::consts::FRAC_PI_2));
    assert_eq!(l.values, vec![0.0, 1.0, 0.0, 2.0]);
    assert_eq!(
        (l.method, l.outside),
        (ir::Interpolation::Pchip, ir::Outside::Extrapolate)
    );
}

const TWO_PHASES: &str = "
model ascent(thrust [N]) {
  state h [m] nominal 1e4 in [0, inf]
  state m [kg] in [1, 3000]
  control u [1] in [0, 1]
  let acc = thrust * u / m
  der h = acc * 1 [s]
  der m = -thrust * u / 3000 [m/s]
}
model drop {
  state h [m]
  state q [J]
  der h = -1 [m/s]
  der q = 1 [W]
}
param load [kg] in [0, 100] guess 10
phase boost: ascent(thrust = 2 [kN]) {
  end = 10
  initial { h = 0 [m]; m = 2000 [kg] + load }
  final { top: h >= 1 [km] }
  nodes 4
  control u: fixed 1 until 2 [s] then linear 3
}
phase coast: ascent(thrust = 0 [N]) after boost {
  jump { m -= 100 [kg] }
  end free guess 20 [s]
}
branch fall: drop from boost.end {
  jump { q = 0 [J] }
  end in [20 [s], 1 [h]] guess 100 [s]
}
maximize coast.end.m + load
output h_km = boost.end.h [km]
";

#[test]
fn phases_links_and_defaults() {
    let p = program(TWO_PHASES);
    assert_eq!(p.phases.len(), 3);
    let boost = &p.phases[0];
    assert!(matches!(&boost.end, Some(ir::TimeSpec::Fixed(e)) if e.kind == ExprKind::Number(10.0)));
    assert_eq!(boost.nodes.points, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
    assert_eq!(boost.initial_fixed.len(), 2);
    let final_event = boost.events.last().expect("final event");
    assert_eq!(final_event.tau, 1.0);
    assert_eq!(final_event.constraints[0].name.as_deref(), Some("top"));
    assert!(
        matches!(final_event.constraints[0].lower.as_ref().map(|e| &e.kind), Some(ExprKind::Number(v)) if *v == 1000.0)
    );
    let u = &boost.controls[0];
    assert_eq!(u.kind, ir::ControlKind::Linear);
    assert_eq!(u.grid.points.len(), 4);
    assert_eq!(u.fixed.len(), 1);
    assert!(matches!(boost.args[0].kind, ExprKind::Number(v) if v == 2000.0));
    // coast: `after`, m jumps, h continuous; the default control grid is the shooting grid.
    let coast = &p.phases[1];
    let link = coast.link.as_ref().expect("linked");
    assert_eq!((link.predecessor, link.kind), (0, LinkKind::After));
    assert_eq!(
        link.continuous,
        vec![(0, 0)],
        "m is set by its jump, not continuous"
    );
    assert_eq!(link.jumps.len(), 1);
    assert_eq!(link.jumps[0].op, ir::JumpOp::Sub);
    assert_eq!(coast.nodes.points.len(), 21);
    assert_eq!(coast.controls[0].grid.points, coast.nodes.points);
    // fall: a branch into another model; h maps by name, q is set by the jump.
    let fall = &p.phases[2];
    let link = fall.link.as_ref().expect("linked");
    assert_eq!((link.predecessor, link.kind), (0, LinkKind::Branch));
    assert_eq!(link.continuous, vec![(0, 0)]);
    assert!(
        matches!(&fall.end, Some(ir::TimeSpec::Bounded { bounds, .. }) if bounds.upper.kind == ExprKind::Number(3600.0))
    );
    assert_eq!(p.phase_order(), vec![0, 1, 2]);
    // Model: the let and the state bounds with `inf`.
    let m = &p.models[0];
    assert_eq!(m.lets[0].value.dim, Dim([1, 0, -2, 0, 0, 0, 0]));
    let hb = m.states[0].bounds.as_ref().expect("bounds");
    assert_eq!(hb.upper.kind, ExprKind::Number(f64::INFINITY));
    // Objective and output.
    let obj = p.objective.as_ref().expect("objective");
    assert_eq!(obj.sense, ir::Sense::Maximize);
    assert_eq!(obj.expr.dim, Dim::MASS);
    let out = &p.outputs[0];
    assert_eq!((out.unit_text.as_str(), out.si_factor), ("km", 1000.0));
    assert!(matches!(
        out.expr.kind,
        ExprKind::PhaseValue {
            phase: 0,
            point: PhasePoint::End,
            var: PhaseVar::State(0)
        }
    ));
}
