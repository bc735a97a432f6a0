//! The Ariane 5 `ascent` model of the stdlib at lift-off from Kourou: its right-hand side and
//! Jacobian are finite (air speed zero, so angle of attack is 0/0 unless the aerodynamics are
//! written to stay finite), and the vertical acceleration equals an independent derivation from
//! the reference data (paper Table 2; decisions 2, 3, 7 and 9 of the Ariane 5 baseline model,
//! docs/sources.md).

use ocp::builtins::BuiltinLibrary;
use ocp::lower::lower_model_rhs;
use ocp::tape::TapeWorkspace;
use std::path::Path;

fn program() -> ocp::ir::Program {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/ariane5/case1.ocp");
    match session.check(&path).map(|m| m.program) {
        Ok(program) => program,
        Err(diagnostics) => panic!("case1 does not check: {diagnostics:?}"),
    }
}

fn constant(program: &ocp::ir::Program, name: &str) -> f64 {
    program
        .consts
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no constant `{name}`"))
        .value
}

#[test]
fn ascent_rhs_at_liftoff_is_finite_and_matches_the_thrust_budget() {
    let program = program();
    let library = BuiltinLibrary::new(None).expect("the atmosphere needs no data");
    let model_id = program
        .models
        .iter()
        .position(|m| m.name == "ascent")
        .expect("ascent");
    let model = &program.models[model_id];
    let (tape, layout) = lower_model_rhs(&program, model_id, &library).expect("ascent lowers");

    // Independent data (not read from the stdlib): paper Table 2 and the Ariane 5 baseline
    // model (docs/sources.md, "The paper" and "Ariane 5 baseline model").
    let mu = 3.98602e14;
    let r_e = 6378.135e3;
    let j2 = 1.08263e-3;
    let g0 = 9.7983;
    let p0 = 101_325.0; // US76 sea-level pressure
    let payloads = 3000.0 + 2000.0;
    let l97_prop = 9300.0;
    let m0 = 170_000.0 + 2.0 * 275_000.0 + 3800.0 + payloads + l97_prop;
    let h155_vac = 155_000.0 / 570.0 * 431.0 * g0; // decision 3
    let p230_vac = 6088.0e3; // data/p230_thrust_vacuum_kN.csv at t = 0
    let thrust = (h155_vac - 2.43 * p0) + 2.0 * (p230_vac - 7.0 * p0); // decision 9

    let r = constant(&program, "kourou_R");
    let lat = constant(&program, "kourou_lat");
    let v_lam = constant(&program, "kourou_Vlam");
    let mut x = vec![0.0; layout.len()];
    let values = [
        ("R", r),
        ("lon", constant(&program, "kourou_lon")),
        ("lat", lat),
        ("VR", 0.0),
        ("Vlam", v_lam),
        ("Vdel", 0.0),
        ("m", m0),
    ];
    for (name, value) in values {
        let i = model
            .states
            .iter()
            .position(|s| s.name == name)
            .expect("state");
        x[layout.state(i)] = value;
    }
    for (i, c) in model.controls.iter().enumerate() {
        // Pitch 90 deg (vertical) and yaw 90 deg (east), as on the pad.
        assert!(c.name == "pitch" || c.name == "yaw");
        x[layout.control(i)] = std::f64::consts::FRAC_PI_2;
    }
    for (i, a) in model.args.iter().enumerate() {
        x[layout.arg(i)] = match a.name.as_str() {
            "boosters" => 2.0,
            "core" => 1.0,
            _ => 0.0,
        };
    }
    for (i, p) in program.params.iter().enumerate() {
        x[layout.param(i)] = if p.name == "payload2" {
            2000.0
        } else {
            l97_prop
        };
    }

    let mut ws = TapeWorkspace::new(&tape);
    let mut f = vec![0.0; tape.n_outputs()];
    let mut jac = vec![0.0; tape.n_outputs() * tape.n_inputs()];
    tape.jacobian(&mut ws, &x, &mut f, &mut jac)
        .expect("evaluates at lift-off");
    assert!(f.iter().all(|v| v.is_finite()), "rhs at lift-off: {f:?}");
    assert!(
        jac.iter().all(|v| v.is_finite()),
        "a Jacobian entry at lift-off is not finite"
    );

    // Vertical: thrust/m - radial J2 gravity + centripetal term; aerodynamics vanish at V_a = 0.
    let g_r = mu / (r * r) * (1.0 + 1.5 * j2 * (r_e / r).powi(2) * (1.0 - 3.0 * lat.sin().powi(2)));
    let expected = thrust / m0 - g_r + v_lam * v_lam / r;
    let vr = model
        .states
        .iter()
        .position(|s| s.name == "VR")
        .expect("VR");
    let got = f[vr];
    // Tolerance: the stdlib's ellipsoidal altitude of the pad is an approximation good to a few
    // metres (earth.ocp), and the pressure thrust moves by about 200 N per metre of altitude
    // (16.4 m^2 of exit area times 12 Pa/m): 2e-4 of the acceleration is about 900 N or 4.5 m.
    assert!(
        (got - expected).abs() < 2e-4 * expected.abs(),
        "dVR/dt at lift-off: {got} m/s^2, expected {expected} m/s^2 (lift-off thrust {thrust} N)"
    );
    // The lift-off thrust against the published 12.5 MN (A5prop.pdf): recorded in docs/results.md.
    assert!(
        (thrust / 12.5e6 - 1.0).abs() < 0.08,
        "lift-off thrust {thrust} N"
    );
}
