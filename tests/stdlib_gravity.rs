//! The stdlib's Earth physics, integrated through the real pipeline (check → lower → tape →
//! `transcribe::ModelRhs` → DOPRI5), against independent derivations written here with the
//! paper's Table 2 constants (not read from the stdlib):
//! (a) a drag-free coast of the `ballistic` model conserves ½|V|² + U_J2(R, δ) over one
//!     revolution (this needs the corrected latitude term g_δ = −3 μ/R² J2 (R_E/R)² sin δ cos δ;
//!     the printed one, without the 3, is not a gradient and drifts: docs/physics.md);
//! (b) the same coast agrees with a hand-written inertial Cartesian RK4 of point-mass + J2
//!     gravity, after converting between the rotating local frame and inertial axes;
//! (c) with drag on, the exact sensitivities of a 100 s integration w.r.t. the initial state
//!     (and the model args) match central finite differences of the frozen step map;
//! (d) with J2 set to 0 in a copy of the stdlib, the coast conserves the inertial point-mass
//!     energy and the inertial angular momentum vector, which the J2 coast does not.

mod integrate_support;

use integrate_support::{frozen_finite_differences, max_scaled_relative_difference};
use ocp::builtins::BuiltinLibrary;
use ocp::integrate::{
    Dopri5Settings, Integrator, IntervalRequest, Method, OdeRhs, SensitivityMode,
};
use ocp::lower::{lower_model_rhs, ModelInputs};
use ocp::transcribe::model_rhs::ModelRhs;
use ocp::world::StdlibSource;
use ocp::{FsWorld, Session};
use std::path::{Path, PathBuf};

// Paper Table 2.
const MU: f64 = 3.98602e14;
const R_E: f64 = 6378.135e3;
const J2: f64 = 1.08263e-3;
const OMEGA_E: f64 = 7.29246e-5;

/// The state names of `ballistic`, in the order the tests build states.
const STATE_NAMES: [&str; 7] = ["R", "lon", "lat", "VR", "Vlam", "Vdel", "m"];
const STATE_NOMINAL: [f64; 7] = [6.4e6, 1.0, 1.0, 1e3, 7e3, 1e3, 1e4];

struct Ballistic {
    rhs: ModelRhs,
    layout: ModelInputs,
    /// Position of each of `STATE_NAMES` in the model's state vector.
    state_index: [usize; 7],
    /// Position of the args `cd` and `area` in the ODE parameters.
    cd_param: usize,
    area_param: usize,
}

fn ballistic() -> Ballistic {
    ballistic_with(FsWorld::default())
}

/// The ballistic model of case 1, checked against the stdlib of `world`.
fn ballistic_with(world: FsWorld) -> Ballistic {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/ariane5/case1.ocp");
    let program = match Session::new(world).check(&path) {
        Ok(mission) => mission.program,
        Err(diagnostics) => panic!("case1 does not check: {diagnostics:?}"),
    };
    let library = BuiltinLibrary::new(None).expect("the atmosphere needs no data");
    let model_id = program
        .models
        .iter()
        .position(|m| m.name == "ballistic")
        .expect("ballistic");
    let model = &program.models[model_id];
    let (tape, layout) = lower_model_rhs(&program, model_id, &library).expect("ballistic lowers");
    assert_eq!(model.states.len(), 7);
    let state_index = STATE_NAMES.map(|name| {
        model
            .states
            .iter()
            .position(|s| s.name == name)
            .expect("state")
    });
    // ODE parameters are [controls, args, params]; ballistic has no controls.
    assert_eq!(layout.n_controls, 0);
    let arg = |name: &str| {
        layout.n_controls + model.args.iter().position(|a| a.name == name).expect("arg")
    };
    let (cd_param, area_param) = (arg("cd"), arg("area"));
    let rhs = ModelRhs::new(tape, &layout).expect("the layout is the tape's");
    Ballistic {
        rhs,
        layout,
        state_index,
        cd_param,
        area_param,
    }
}

impl Ballistic {
    /// Model state vector from values in `STATE_NAMES` order.
    fn state(&self, named: [f64; 7]) -> Vec<f64> {
        let mut x = vec![0.0; 7];
        for (k, value) in named.iter().enumerate() {
            x[self.state_index[k]] = *value;
        }
        x
    }
    fn named(&self, x: &[f64]) -> [f64; 7] {
        self.state_index.map(|i| x[i])
    }
    fn nominal(&self) -> Vec<f64> {
        self.state(STATE_NOMINAL)
    }
    /// ODE parameters: drag coefficient, area 22 m² (the model's default), mission params 1
    /// (the model does not read them).
    fn params(&self, cd: f64) -> Vec<f64> {
        let mut p = vec![1.0; self.rhs.n_params()];
        assert_eq!(p.len(), self.layout.n_args + self.layout.n_params);
        p[self.cd_param] = cd;
        p[self.area_param] = 22.0;
        p
    }
}

/// U_J2 = −μ/R [1 − J2 (R_E/R)² (3 sin²δ − 1)/2].
fn potential_j2(r: f64, delta: f64) -> f64 {
    -MU / r * (1.0 - J2 * (R_E / r).powi(2) * (3.0 * delta.sin().powi(2) - 1.0) / 2.0)
}

fn energy(named: &[f64; 7]) -> f64 {
    let [r, _, delta, vr, vlam, vdel, _] = *named;
    0.5 * (vr * vr + vlam * vlam + vdel * vdel) + potential_j2(r, delta)
}

/// Unit vectors radial, east, north at inertial longitude `lambda`, latitude `delta`.
fn local_axes(lambda: f64, delta: f64) -> [[f64; 3]; 3] {
    let (sl, cl, sd, cd) = (lambda.sin(), lambda.cos(), delta.sin(), delta.cos());
    [
        [cd * cl, cd * sl, sd],
        [-sl, cl, 0.0],
        [-sd * cl, -sd * sl, cd],
    ]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Local state (R, lon, lat, VR, Vlam, Vdel) at time t → inertial position and velocity. The
/// inertial x axis is Greenwich at t = 0, so the inertial longitude is lon + Ω_E t.
fn local_to_inertial(named: &[f64; 7], t: f64) -> ([f64; 3], [f64; 3]) {
    let [r, lon, delta, vr, vlam, vdel, _] = *named;
    let [e_r, e_east, e_north] = local_axes(lon + OMEGA_E * t, delta);
    let position = e_r.map(|c| r * c);
    let velocity = [0, 1, 2].map(|k| vr * e_r[k] + vlam * e_east[k] + vdel * e_north[k]);
    (position, velocity)
}

/// Inverse of `local_to_inertial` at t = 0 (mass 1).
fn inertial_to_local(position: &[f64; 3], velocity: &[f64; 3]) -> [f64; 7] {
    let r = dot(position, position).sqrt();
    let delta = (position[2] / r).asin();
    let lambda = position[1].atan2(position[0]);
    let [e_r, e_east, e_north] = local_axes(lambda, delta);
    [
        r,
        lambda,
        delta,
        dot(velocity, &e_r),
        dot(velocity, &e_east),
        dot(velocity, &e_north),
        1.0,
    ]
}

/// Point-mass + J2 acceleration in inertial Cartesian axes (z the polar axis), the gradient of
/// U_J2 with sin δ = z/r written out by hand.
fn cartesian_gravity(p: &[f64; 3], j2_coefficient: f64) -> [f64; 3] {
    let r2 = dot(p, p);
    let r = r2.sqrt();
    let z2_r2 = p[2] * p[2] / r2;
    let point = -MU / (r2 * r);
    let j2 = -1.5 * j2_coefficient * MU * R_E * R_E / (r2 * r2 * r);
    [
        point * p[0] + j2 * p[0] * (1.0 - 5.0 * z2_r2),
        point * p[1] + j2 * p[1] * (1.0 - 5.0 * z2_r2),
        point * p[2] + j2 * p[2] * (3.0 - 5.0 * z2_r2),
    ]
}

/// Classical RK4 of (position, velocity) over `n_steps` equal steps of `h`.
fn cartesian_rk4(
    position: [f64; 3],
    velocity: [f64; 3],
    j2_coefficient: f64,
    h: f64,
    n_steps: usize,
) -> [f64; 6] {
    let deriv = |y: &[f64; 6]| -> [f64; 6] {
        let a = cartesian_gravity(&[y[0], y[1], y[2]], j2_coefficient);
        [y[3], y[4], y[5], a[0], a[1], a[2]]
    };
    let axpy = |y: &[f64; 6], s: f64, k: &[f64; 6]| -> [f64; 6] {
        [0, 1, 2, 3, 4, 5].map(|i| y[i] + s * k[i])
    };
    let mut y = [
        position[0],
        position[1],
        position[2],
        velocity[0],
        velocity[1],
        velocity[2],
    ];
    for _ in 0..n_steps {
        let k1 = deriv(&y);
        let k2 = deriv(&axpy(&y, h / 2.0, &k1));
        let k3 = deriv(&axpy(&y, h / 2.0, &k2));
        let k4 = deriv(&axpy(&y, h, &k3));
        y = [0, 1, 2, 3, 4, 5]
            .map(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    y
}

/// Perigee of a 400 x 1000 km orbit (altitudes above R_E) inclined 7 deg, node at 40 deg
/// inertial longitude, perigee 30 deg past the node (so the start is off the equator).
/// Returns the inertial state and the Keplerian period.
fn orbit_start() -> ([f64; 3], [f64; 3], f64) {
    let (r_p, r_a) = (R_E + 400e3, R_E + 1000e3);
    let a = (r_p + r_a) / 2.0;
    let v_p = (MU * (2.0 / r_p - 1.0 / a)).sqrt();
    let (node, incl, arg) = (40f64.to_radians(), 7f64.to_radians(), 30f64.to_radians());
    // Perifocal P (to perigee) and Q (along the perigee velocity) in inertial axes.
    let (so, co, si, ci, sw, cw) = (
        node.sin(),
        node.cos(),
        incl.sin(),
        incl.cos(),
        arg.sin(),
        arg.cos(),
    );
    let p_axis = [co * cw - so * sw * ci, so * cw + co * sw * ci, sw * si];
    let q_axis = [-co * sw - so * cw * ci, -so * sw + co * cw * ci, cw * si];
    let period = 2.0 * std::f64::consts::PI * (a * a * a / MU).sqrt();
    (p_axis.map(|c| r_p * c), q_axis.map(|c| v_p * c), period)
}

/// One revolution of the drag-free ballistic model with DOPRI5 at rtol = atol = 1e-11.
fn coast_one_revolution(model: &mut Ballistic) -> ([f64; 7], [f64; 7], f64) {
    let (position, velocity, period) = orbit_start();
    let mut start = inertial_to_local(&position, &velocity);
    start[6] = 10_000.0;
    let x0 = model.state(start);
    let params = model.params(0.0);
    let method = Method::Dopri5(Dopri5Settings::with_tolerances(1e-11, 1e-11));
    let mut integrator = Integrator::new(method, 7, params.len(), &model.nominal()).unwrap();
    let mut out = integrator.new_output();
    let request = IntervalRequest {
        t_start: 0.0,
        t_end: period,
        x_start: &x0,
        params: &params,
        forced_step_ends: &[],
        output_times: &[],
        sensitivities: SensitivityMode::StatesOnly,
    };
    integrator
        .integrate(&mut model.rhs, &request, &mut out)
        .expect("the coast integrates");
    eprintln!(
        "coast: {} steps over {period:.1} s",
        out.stats.steps_accepted
    );
    (start, model.named(out.x_end()), period)
}

#[test]
fn drag_free_coast_conserves_the_j2_energy_over_one_revolution() {
    let mut model = ballistic();
    let (start, end, _) = coast_one_revolution(&mut model);
    let (e0, e1) = (energy(&start), energy(&end));
    let relative_drift = ((e1 - e0) / e0).abs();
    eprintln!("energy {e0:.6} -> {e1:.6} J/kg, relative drift {relative_drift:e}");
    // DOPRI5 at rtol 1e-11 over ~210 steps (measured drift 1.1e-12): up to 1e-10 per
    // revolution is integrator error; on this orbit the printed latitude term drifts by 7e-7
    // relative (the last test), 7000 times this bound.
    assert!(
        relative_drift < 1e-10,
        "relative energy drift {relative_drift:e}"
    );
    // The orbit did not degenerate: still a 400 x 1000 km orbit, back near perigee.
    assert!(
        (end[0] - start[0]).abs() < 50e3,
        "radius {} vs {}",
        end[0],
        start[0]
    );
}

#[test]
fn drag_free_coast_matches_an_inertial_cartesian_integration() {
    let mut model = ballistic();
    let (start, end, period) = coast_one_revolution(&mut model);
    let (position0, velocity0) = local_to_inertial(&start, 0.0);
    // RK4 at ~0.5 s steps: global error ~ N h^5 |r| ω^5 < 1 mm over one revolution.
    let n_steps = 12_000;
    let h = period / n_steps as f64;
    let y = cartesian_rk4(position0, velocity0, J2, h, n_steps);
    let (position1, velocity1) = local_to_inertial(&end, period);
    let position_error = [0, 1, 2]
        .map(|k| position1[k] - y[k])
        .iter()
        .map(|d| d * d)
        .sum::<f64>()
        .sqrt();
    let velocity_error = [0, 1, 2]
        .map(|k| velocity1[k] - y[3 + k])
        .iter()
        .map(|d| d * d)
        .sum::<f64>()
        .sqrt();
    eprintln!("after one revolution: position error {position_error:e} m, velocity error {velocity_error:e} m/s");
    assert!(position_error < 1.0, "position error {position_error} m");
    assert!(velocity_error < 1e-3, "velocity error {velocity_error} m/s");
    // The comparison is sensitive to the J2 terms: without them the orbit ends far away.
    let point_mass = cartesian_rk4(position0, velocity0, 0.0, h, n_steps);
    let j2_effect = [0, 1, 2]
        .map(|k| point_mass[k] - y[k])
        .iter()
        .map(|d| d * d)
        .sum::<f64>()
        .sqrt();
    eprintln!("J2 displaces the end point by {j2_effect:.0} m");
    assert!(
        j2_effect > 1000.0,
        "J2 moves the end point by only {j2_effect} m"
    );
}

#[test]
fn sensitivities_with_drag_match_frozen_finite_differences() {
    let mut model = ballistic();
    // Near-horizontal flight at 80 km, 7.5 km/s inertial east and 0.5 km/s north, 15 t (the
    // empty H155): drag decelerates by ~1 m/s^2, so the drag terms matter.
    let start = model.state([R_E + 80e3, -0.9, 0.09, 0.0, 7500.0, 500.0, 15_000.0]);
    let params = model.params(1.0);
    let method = Method::Dopri5(Dopri5Settings::with_tolerances(1e-9, 1e-9));
    let n = 7;
    let mut integrator = Integrator::new(method, n, params.len(), &model.nominal()).unwrap();
    let mut out = integrator.new_output();
    let request = IntervalRequest {
        t_start: 0.0,
        t_end: 100.0,
        x_start: &start,
        params: &params,
        forced_step_ends: &[],
        output_times: &[],
        sensitivities: SensitivityMode::WithSensitivities,
    };
    integrator
        .integrate(&mut model.rhs, &request, &mut out)
        .expect("the drag arc integrates");
    let end = model.named(out.x_end());
    let v0 = (7500f64.powi(2) + 500f64.powi(2)).sqrt();
    let v1 = (end[3].powi(2) + end[4].powi(2) + end[5].powi(2)).sqrt();
    eprintln!(
        "drag arc: speed {v0:.1} -> {v1:.1} m/s, altitude {:.0} m",
        end[0] - R_E
    );
    assert!(v0 - v1 > 10.0, "drag must act: speed {v0} -> {v1}");

    let steps = out.steps.clone();
    let mut input_nominal = model.nominal();
    input_nominal.extend(params.iter().map(|p| p.abs().max(1.0)));
    let differences = frozen_finite_differences(
        &mut integrator,
        &mut model.rhs,
        &request,
        &steps,
        1e-6,
        &input_nominal,
    );
    let exact = out.sensitivity_end().expect("sensitivities requested");
    let worst =
        max_scaled_relative_difference(exact, &differences[0], &input_nominal[..n], &input_nominal);
    eprintln!("largest scaled relative difference to frozen finite differences: {worst:e}");
    // Central differences with a 1e-6 relative step: truncation ~1e-12 and rounding
    // ~1e-16/1e-6 relative, amplified by the sensitivities' growth (measured 1.4e-7); a wrong
    // Jacobian entry shows as O(1e-2) or more.
    assert!(worst < 1e-6, "sensitivities differ by {worst:e}");
}

/// Eqs. (1)-(2) of the paper without thrust and drag, hand-written in the local frame, with the
/// latitude gravity g_δ = −k μ/R² J2 (R_E/R)² sin δ cos δ: k = 3 is the gradient of U_J2, k = 1
/// the printed Eq. (10). States (R, lon, δ, VR, Vlam, Vdel).
fn local_frame_derivative(y: &[f64; 6], latitude_factor: f64) -> [f64; 6] {
    let [r, _, delta, vr, vlam, vdel] = *y;
    let ratio = (R_E / r).powi(2);
    let (s, c) = (delta.sin(), delta.cos());
    let g_r = -MU / (r * r) * (1.0 + 1.5 * J2 * ratio * (1.0 - 3.0 * s * s));
    let g_delta = -latitude_factor * MU / (r * r) * J2 * ratio * s * c;
    [
        vr,
        vlam / (r * c) - OMEGA_E,
        vdel / r,
        (vlam * vlam + vdel * vdel) / r + g_r,
        vlam * (vdel * delta.tan() - vr) / r,
        (-vlam * vlam * delta.tan() - vr * vdel) / r + g_delta,
    ]
}

fn local_frame_rk4(start: &[f64; 7], latitude_factor: f64, h: f64, n_steps: usize) -> [f64; 7] {
    let mut y = [start[0], start[1], start[2], start[3], start[4], start[5]];
    let axpy = |y: &[f64; 6], s: f64, k: &[f64; 6]| -> [f64; 6] {
        [0, 1, 2, 3, 4, 5].map(|i| y[i] + s * k[i])
    };
    for _ in 0..n_steps {
        let k1 = local_frame_derivative(&y, latitude_factor);
        let k2 = local_frame_derivative(&axpy(&y, h / 2.0, &k1), latitude_factor);
        let k3 = local_frame_derivative(&axpy(&y, h / 2.0, &k2), latitude_factor);
        let k4 = local_frame_derivative(&axpy(&y, h, &k3), latitude_factor);
        y = [0, 1, 2, 3, 4, 5]
            .map(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    [y[0], y[1], y[2], y[3], y[4], y[5], start[6]]
}

#[test]
fn the_printed_latitude_term_does_not_conserve_energy_and_the_corrected_one_does() {
    // Why the stdlib deviates from the printed Eq. (10): the same orbit, hand-integrated in the
    // local frame, conserves ½|V|² + U_J2 with the factor 3 and drifts without it.
    let (position, velocity, period) = orbit_start();
    let start = inertial_to_local(&position, &velocity);
    let n_steps = 12_000;
    let h = period / n_steps as f64;
    let e0 = energy(&start);
    let corrected = ((energy(&local_frame_rk4(&start, 3.0, h, n_steps)) - e0) / e0).abs();
    let printed = ((energy(&local_frame_rk4(&start, 1.0, h, n_steps)) - e0) / e0).abs();
    eprintln!(
        "relative energy drift over one revolution: corrected {corrected:e}, printed {printed:e}"
    );
    // RK4 at 0.5 s steps: integrator error well under 1e-10 (measured 1e-15); the printed
    // term's drift is a modelling error (measured 7.4e-7, about 21 J/kg, at 7 deg inclination).
    assert!(corrected < 1e-10, "corrected term drifts by {corrected:e}");
    assert!(printed > 1e-8, "printed term drifts by only {printed:e}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("create the stdlib copy");
    for entry in std::fs::read_dir(from).expect("read the stdlib") {
        let entry = entry.expect("stdlib entry");
        let target = to.join(entry.file_name());
        if entry.file_type().expect("file type").is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).expect("copy a stdlib file");
        }
    }
}

/// A copy of the repository's stdlib in a fresh temporary directory, with J2 = 0 in earth.ocp.
fn stdlib_without_j2() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ocp-stdlib-no-j2-{}", std::process::id()));
    // A stale copy from an earlier run with the same pid would otherwise mix in old files.
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(&Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib"), &dir);
    let earth = dir.join("earth.ocp");
    let text = std::fs::read_to_string(&earth).expect("read earth.ocp");
    let line = "const J2 = 1.08263e-3";
    assert_eq!(
        text.matches(line).count(),
        1,
        "earth.ocp must define J2 once"
    );
    std::fs::write(&earth, text.replace(line, "const J2 = 0")).expect("write earth.ocp");
    dir
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Inertial point-mass energy v²/2 − μ/r and angular momentum r × v of a local state at t.
fn inertial_invariants(named: &[f64; 7], t: f64) -> (f64, [f64; 3]) {
    let (position, velocity) = local_to_inertial(named, t);
    let energy = 0.5 * dot(&velocity, &velocity) - MU / dot(&position, &position).sqrt();
    (energy, cross(&position, &velocity))
}

/// Relative change of energy and of the angular momentum vector (|Δh| / |h|) over a coast.
fn invariant_drifts(start: &[f64; 7], end: &[f64; 7], period: f64) -> (f64, f64) {
    let (e0, h0) = inertial_invariants(start, 0.0);
    let (e1, h1) = inertial_invariants(end, period);
    let dh = [0, 1, 2].map(|k| h1[k] - h0[k]);
    (
        ((e1 - e0) / e0).abs(),
        (dot(&dh, &dh) / dot(&h0, &h0)).sqrt(),
    )
}

#[test]
fn without_j2_the_coast_conserves_inertial_energy_and_angular_momentum() {
    let dir = stdlib_without_j2();
    let mut point_mass = ballistic_with(FsWorld::new(StdlibSource::Dir(dir.clone())));
    let (start, end, period) = coast_one_revolution(&mut point_mass);
    let _ = std::fs::remove_dir_all(&dir);
    let (energy_drift, momentum_drift) = invariant_drifts(&start, &end, period);
    eprintln!(
        "J2 = 0: relative drift of v^2/2 - mu/r {energy_drift:e}, of r x v {momentum_drift:e}"
    );
    // DOPRI5 keeps each of the ~210 steps' local error under 1e-11 of the state, so even if
    // every step's error added up in the invariants they would drift by 2e-9 at most; 1e-9
    // is thus above the expected sum of errors of mixed sign (measured 1.1e-12 for the energy,
    // 6.9e-12 for r x v) yet far below J2's effect.
    assert!(energy_drift < 1e-9, "energy drifts by {energy_drift:e}");
    assert!(momentum_drift < 1e-9, "r x v drifts by {momentum_drift:e}");

    // The check can fail: with the real stdlib, J2 turns the orbit plane (the node regresses
    // by 3π J2 (R_E/p)² cos i ≈ 8e-3 rad per revolution, tilting h by about sin 7° times
    // that, ~1e-3 of |h|; measured 1.0e-3), while the point-mass energy picks up J2's
    // potential (measured 1.0e-6, not asserted: it depends on where the revolution ends).
    let mut with_j2 = ballistic();
    let (start, end, period) = coast_one_revolution(&mut with_j2);
    let (energy_j2, momentum_j2) = invariant_drifts(&start, &end, period);
    eprintln!("with J2: relative drift of v^2/2 - mu/r {energy_j2:e}, of r x v {momentum_j2:e}");
    assert!(momentum_j2 > 1e-4, "J2 moves r x v by only {momentum_j2:e}");
}
