//! Lowering of the classic models' dynamics from their `.ocp` files: the lowered tape's values
//! and Jacobians equal the hand-derived ones of `tape_common` (Goddard exactly as written;
//! Delta III up to the file's `eps_v = 1e-3 m/s` smoothing of |v_rel|, a relative 1e-12
//! effect at these speeds), and the lowered derivatives pass the finite-difference checks.

mod tape_common;

use ocp::lower::lower_model_rhs;
use ocp::tape::TapeWorkspace;
use std::path::Path;
use tape_common::*;

fn program(path: &str) -> ocp::ir::Program {
    let mut session = ocp::Session::new(ocp::FsWorld::default());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    match session.check(&root).map(|m| m.program) {
        Ok(program) => program,
        Err(diagnostics) => panic!("{path} does not check: {diagnostics:?}"),
    }
}

/// The atmosphere builtins only: the classic models call no coast distance.
fn no_data_builtins() -> ocp::builtins::BuiltinLibrary {
    ocp::builtins::BuiltinLibrary::new(None).expect("no data to load")
}

/// Every builtin, with the shipped coast field.
fn all_builtins() -> ocp::builtins::BuiltinLibrary {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib/data/coast_field.bin");
    let bytes = std::fs::read(path).expect("the coast field ships in stdlib/data");
    ocp::builtins::BuiltinLibrary::new(Some(&bytes)).expect("the shipped field decodes")
}

#[test]
fn every_model_of_the_ariane_mission_lowers_with_the_rust_builtins() {
    let program = program("models/ariane5/case1.ocp");
    let library = all_builtins();
    assert!(!program.models.is_empty());
    for id in 0..program.models.len() {
        let lowered = lower_model_rhs(&program, id, &library);
        assert!(
            lowered.is_ok(),
            "model {} does not lower: {:?}",
            program.models[id].name,
            lowered.err()
        );
    }
    // Without the field, a model calling the atmosphere still lowers: only coast_distance needs data.
    let bare = no_data_builtins();
    assert!(bare.get("us76_density").is_ok() && bare.get("coast_distance").is_err());
}

fn model_id(program: &ocp::ir::Program, name: &str) -> usize {
    program
        .models
        .iter()
        .position(|m| m.name == name)
        .expect("the model exists")
}

#[test]
fn lowered_goddard_matches_the_hand_derived_jacobian() {
    let program = program("models/classic/goddard.ocp");
    let (tape, layout) =
        lower_model_rhs(&program, model_id(&program, "goddard"), &no_data_builtins())
            .expect("lowers");
    assert_eq!(
        (layout.n_states, layout.n_controls, layout.n_args),
        (3, 1, 0)
    );
    let mut ws = TapeWorkspace::new(&tape);
    let n = tape.n_inputs();
    for x in [
        [1.0, 0.0, 1.0, 3.5],
        [1.005, 0.08, 0.85, 2.0],
        [1.01, 0.05, 0.62, 0.3],
    ] {
        let mut inputs = vec![0.0; n];
        inputs[layout.time()] = 0.1;
        for i in 0..3 {
            inputs[layout.state(i)] = x[i];
        }
        inputs[layout.control(0)] = x[3];
        let (f_hand, j_hand) = goddard_hand(&x);
        let mut f = vec![0.0; 3];
        let mut jac = vec![0.0; 3 * n];
        tape.jacobian(&mut ws, &inputs, &mut f, &mut jac)
            .expect("finite");
        for r in 0..3 {
            assert!(
                close(f[r], f_hand[r], 1e-14, 1e-300),
                "f[{r}] {} vs {}",
                f[r],
                f_hand[r]
            );
            assert_eq!(jac[r * n + layout.time()], 0.0, "autonomous");
            let cols = [
                layout.state(0),
                layout.state(1),
                layout.state(2),
                layout.control(0),
            ];
            for (c, &col) in cols.iter().enumerate() {
                let (a, b) = (jac[r * n + col], j_hand[r * 4 + c]);
                assert!(close(a, b, 1e-13, 1e-12), "J[{r}, {c}] {a} vs {b}");
            }
        }
        check_derivatives(&tape, &inputs, &[0.3, -1.0, 2.0], 1e-5).expect("derivatives agree");
    }
}

#[test]
fn lowered_delta3_matches_the_hand_derived_jacobian() {
    let program = program("models/classic/delta3.ocp");
    let (tape, layout) =
        lower_model_rhs(&program, model_id(&program, "delta3"), &no_data_builtins())
            .expect("lowers");
    assert_eq!(
        (layout.n_states, layout.n_controls, layout.n_args),
        (7, 3, 2)
    );
    let mut ws = TapeWorkspace::new(&tape);
    let n = tape.n_inputs();
    let x = delta3_point();
    let mut inputs = vec![0.0; n];
    for i in 0..7 {
        inputs[layout.state(i)] = x[i];
    }
    for i in 0..3 {
        inputs[layout.control(i)] = x[7 + i];
    }
    inputs[layout.arg(0)] = THRUST;
    inputs[layout.arg(1)] = MDOT;
    let mut f_hand = [0.0; 7];
    let mut j_hand = [0.0; 70];
    delta3_rhs_jacobian(&x, &mut f_hand, &mut j_hand);
    let mut f = vec![0.0; 7];
    let mut jac = vec![0.0; 7 * n];
    tape.jacobian(&mut ws, &inputs, &mut f, &mut jac)
        .expect("finite");
    let scale = j_hand.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for r in 0..7 {
        assert!(
            close(f[r], f_hand[r], 1e-10, 1e-9),
            "f[{r}] {} vs {}",
            f[r],
            f_hand[r]
        );
        for c in 0..10 {
            let col = if c < 7 {
                layout.state(c)
            } else {
                layout.control(c - 7)
            };
            let (a, b) = (jac[r * n + col], j_hand[r * 10 + c]);
            assert!(close(a, b, 1e-9, 1e-3 * scale), "J[{r}, {c}] {a} vs {b}");
        }
    }
    // The mass rate is -mass_flow: its only derivative is with respect to that argument.
    assert_eq!(tape.jacobian_pattern().row(6), &[layout.arg(1)]);
    check_derivatives(&tape, &inputs, &[0.1, -0.2, 0.3, 1.0, -1.0, 0.5, 2.0], 1e-5)
        .expect("derivatives agree");
}

#[test]
fn lowered_goddard_tape_printout() {
    let program = program("models/classic/goddard.ocp");
    let (tape, _) = lower_model_rhs(&program, model_id(&program, "goddard"), &no_data_builtins())
        .expect("lowers");
    insta::assert_snapshot!(tape.to_string());
}
