//! Shared by the tape tests and `benches/tape_delta3.rs`: the Goddard (COPS) and Delta III
//! dynamics built with the graph API, the same equations hand-written in Rust with
//! hand-derived Jacobians, and the derivative checks (AD modes against each other and against
//! central finite differences).
#![allow(dead_code)]

use ocp::tape::{compile, Function, Graph, JacobianStrategy, Op, TapeWorkspace};

// ---------------------------------------------------------------------------------------
// Goddard rocket, COPS version (Dolan, Moré & Munson, COPS 3.0, problem "rocket";
// docs/sources.md, "Goddard rocket (COPS)"). Inputs (h, v, m, T).

pub const GODDARD_H0: f64 = 1.0;
pub const GODDARD_G0: f64 = 1.0;
pub const GODDARD_HC: f64 = 500.0;
pub const GODDARD_C: f64 = 0.5;
pub const GODDARD_DC: f64 = 310.0;

pub fn goddard_graph() -> (Graph, Vec<ocp::tape::NodeId>) {
    let mut g = Graph::new(4);
    let h = g.named_input(0, "h");
    let v = g.named_input(1, "v");
    let m = g.named_input(2, "m");
    let thrust = g.named_input(3, "T");
    let (h0, g0, hc, c, dc) = (
        g.constant(GODDARD_H0),
        g.constant(GODDARD_G0),
        g.constant(GODDARD_HC),
        g.constant(GODDARD_C),
        g.constant(GODDARD_DC),
    );
    // D = Dc v^2 exp(-hc (h - h0) / h0)
    let v2 = g.powi(v, 2);
    let dh = g.sub(h, h0);
    let hc_dh = g.mul(hc, dh);
    let scaled = g.div(hc_dh, h0);
    let expo = g.neg(scaled);
    let e = g.exp(expo);
    let dc_v2 = g.mul(dc, v2);
    let drag = g.mul(dc_v2, e);
    // g = g0 (h0 / h)^2
    let ratio = g.div(h0, h);
    let ratio2 = g.powi(ratio, 2);
    let grav = g.mul(g0, ratio2);
    // v' = (T - D - m g) / m
    let t_minus_d = g.sub(thrust, drag);
    let mg = g.mul(m, grav);
    let num = g.sub(t_minus_d, mg);
    let v_dot = g.div(num, m);
    let t_over_c = g.div(thrust, c);
    let m_dot = g.neg(t_over_c);
    (g, vec![v, v_dot, m_dot])
}

pub fn goddard_tape() -> Function {
    let (g, outs) = goddard_graph();
    compile(&g, &outs)
        .expect("outputs belong to the graph")
        .with_output_names(&["der_h", "der_v", "der_m"])
}

/// Hand-derived: f and df/d(h, v, m, T), row-major 3 x 4.
pub fn goddard_hand(x: &[f64; 4]) -> ([f64; 3], [f64; 12]) {
    let [h, v, m, thrust] = *x;
    let e = (-GODDARD_HC * (h - GODDARD_H0) / GODDARD_H0).exp();
    let drag = GODDARD_DC * v * v * e;
    let grav = GODDARD_G0 * (GODDARD_H0 / h).powi(2);
    let f = [v, (thrust - drag - m * grav) / m, -thrust / GODDARD_C];
    let d_drag_dh = -drag * GODDARD_HC / GODDARD_H0;
    let d_drag_dv = 2.0 * GODDARD_DC * v * e;
    let d_grav_dh = -2.0 * GODDARD_G0 * GODDARD_H0 * GODDARD_H0 / (h * h * h);
    let jac = [
        0.0,
        1.0,
        0.0,
        0.0,
        -d_drag_dh / m - d_grav_dh,
        -d_drag_dv / m,
        -(thrust - drag) / (m * m),
        1.0 / m,
        0.0,
        0.0,
        0.0,
        -1.0 / GODDARD_C,
    ];
    (f, jac)
}

// ---------------------------------------------------------------------------------------
// Delta III, phase 1 (the GPOPS manual example as in PSOPT examples/launch/launch.cxx;
// docs/sources.md, "Delta III"). Inputs (rx, ry, rz, vx, vy, vz, m, ux, uy, uz).

pub const MU: f64 = 3.986012e14;
pub const RE: f64 = 6378145.0;
pub const OMEGA_E: f64 = 7.29211585e-5;
pub const RHO0: f64 = 1.225;
pub const H_SCALE: f64 = 7200.0;
pub const CD: f64 = 0.5;
pub const AREA: f64 = 4.0 * std::f64::consts::PI;
pub const THRUST: f64 = 4854100.0;
pub const MDOT: f64 = 1723.272805;

pub fn delta3_graph() -> (Graph, Vec<ocp::tape::NodeId>) {
    let names = ["rx", "ry", "rz", "vx", "vy", "vz", "m", "ux", "uy", "uz"];
    let mut g = Graph::new(10);
    let x: Vec<_> = names
        .iter()
        .enumerate()
        .map(|(i, n)| g.named_input(i, n))
        .collect();
    let (r, v, m, u) = (
        [x[0], x[1], x[2]],
        [x[3], x[4], x[5]],
        x[6],
        [x[7], x[8], x[9]],
    );
    let rx2 = g.mul(r[0], r[0]);
    let ry2 = g.mul(r[1], r[1]);
    let rz2 = g.mul(r[2], r[2]);
    let s1 = g.add(rx2, ry2);
    let r2 = g.add(s1, rz2);
    let rad = g.sqrt(r2);
    let r3 = g.mul(r2, rad);
    let mu = g.constant(MU);
    let mu_over_r3 = g.div(mu, r3);
    // rho = rho0 exp(-(|r| - Re) / H)
    let re = g.constant(RE);
    let alt = g.sub(rad, re);
    let h_scale = g.constant(H_SCALE);
    let alt_h = g.div(alt, h_scale);
    let neg_alt_h = g.neg(alt_h);
    let e = g.exp(neg_alt_h);
    let rho0 = g.constant(RHO0);
    let rho = g.mul(rho0, e);
    // v_rel = v - omega x r = (vx + w ry, vy - w rx, vz)
    let w = g.constant(OMEGA_E);
    let w_ry = g.mul(w, r[1]);
    let w_rx = g.mul(w, r[0]);
    let vr = [g.add(v[0], w_ry), g.sub(v[1], w_rx), v[2]];
    let vr0 = g.mul(vr[0], vr[0]);
    let vr1 = g.mul(vr[1], vr[1]);
    let vr2 = g.mul(vr[2], vr[2]);
    let t1 = g.add(vr0, vr1);
    let vr_sq = g.add(t1, vr2);
    let vr_norm = g.sqrt(vr_sq);
    // D = -1/2 Cd S rho |v_rel| v_rel; the tape gets -(1/2 Cd S) folded into one constant.
    let half = g.constant(0.5);
    let cd = g.constant(CD);
    let area = g.constant(AREA);
    let k1 = g.mul(half, cd);
    let k = g.mul(k1, area);
    let neg_k = g.neg(k);
    let k_rho = g.mul(neg_k, rho);
    let drag_factor = g.mul(k_rho, vr_norm);
    let thrust = g.constant(THRUST);
    let t_over_m = g.div(thrust, m);
    let mut outs = vec![v[0], v[1], v[2]];
    for j in 0..3 {
        let grav = g.mul(mu_over_r3, r[j]);
        let neg_grav = g.neg(grav);
        let thrust_acc = g.mul(t_over_m, u[j]);
        let drag = g.mul(drag_factor, vr[j]);
        let drag_acc = g.div(drag, m);
        let a1 = g.add(neg_grav, thrust_acc);
        outs.push(g.add(a1, drag_acc));
    }
    let mdot = g.constant(-MDOT);
    outs.push(mdot);
    (g, outs)
}

pub fn delta3_tape() -> Function {
    let (g, outs) = delta3_graph();
    compile(&g, &outs).expect("outputs belong to the graph")
}

/// A state in phase 1 of an ascent: 20 km up, 600 m/s, u not normalised (the tape does not care).
pub fn delta3_point() -> [f64; 10] {
    let lat: f64 = 28.5f64.to_radians();
    let rad = RE + 20_000.0;
    [
        rad * lat.cos(),
        1500.0,
        rad * lat.sin(),
        250.0,
        700.0,
        300.0,
        250_000.0,
        0.6,
        0.7,
        0.38,
    ]
}

/// Hand-written right-hand side.
#[inline]
pub fn delta3_rhs(x: &[f64; 10], f: &mut [f64; 7]) {
    let (r, v, m, u) = (
        [x[0], x[1], x[2]],
        [x[3], x[4], x[5]],
        x[6],
        [x[7], x[8], x[9]],
    );
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let rad = r2.sqrt();
    let mu_r3 = MU / (r2 * rad);
    let rho = RHO0 * (-(rad - RE) / H_SCALE).exp();
    let vr = [v[0] + OMEGA_E * r[1], v[1] - OMEGA_E * r[0], v[2]];
    let vr_norm = (vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2]).sqrt();
    let drag_factor = -0.5 * CD * AREA * rho * vr_norm;
    let t_m = THRUST / m;
    for j in 0..3 {
        f[j] = v[j];
        f[3 + j] = -mu_r3 * r[j] + t_m * u[j] + drag_factor * vr[j] / m;
    }
    f[6] = -MDOT;
}

/// Hand-written right-hand side and hand-derived Jacobian (row-major 7 x 10).
#[inline]
pub fn delta3_rhs_jacobian(x: &[f64; 10], f: &mut [f64; 7], jac: &mut [f64; 70]) {
    let (r, v, m, u) = (
        [x[0], x[1], x[2]],
        [x[3], x[4], x[5]],
        x[6],
        [x[7], x[8], x[9]],
    );
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let rad = r2.sqrt();
    let mu_r3 = MU / (r2 * rad);
    let mu_r5_3 = 3.0 * mu_r3 / r2;
    let rho = RHO0 * (-(rad - RE) / H_SCALE).exp();
    let vr = [v[0] + OMEGA_E * r[1], v[1] - OMEGA_E * r[0], v[2]];
    let vr_norm = (vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2]).sqrt();
    let k = 0.5 * CD * AREA;
    let drag_factor = -k * rho * vr_norm;
    let inv_m = 1.0 / m;
    let t_m = THRUST * inv_m;
    let drag = [
        drag_factor * vr[0],
        drag_factor * vr[1],
        drag_factor * vr[2],
    ];
    // dD/dv_rel = -k rho (|vr| I + vr vr^T / |vr|); dD/drho = -k |vr| vr; drho/dr = -rho r / (H |r|).
    let mut dd_dvr = [[0.0; 3]; 3];
    for (a, row) in dd_dvr.iter_mut().enumerate() {
        for (b, entry) in row.iter_mut().enumerate() {
            let identity = if a == b { vr_norm } else { 0.0 };
            *entry = -k * rho * (identity + vr[a] * vr[b] / vr_norm);
        }
    }
    let drho_coeff = -rho / (H_SCALE * rad);
    jac.fill(0.0);
    for j in 0..3 {
        f[j] = v[j];
        f[3 + j] = -mu_r3 * r[j] + t_m * u[j] + drag[j] * inv_m;
        jac[j * 10 + 3 + j] = 1.0;
        let row = (3 + j) * 10;
        // d/dr: gravity, density, and v_rel = v + (w ry, -w rx, 0).
        let dd_drho = -k * vr_norm * vr[j];
        for c in 0..3 {
            let grav = -mu_r3 * if j == c { 1.0 } else { 0.0 } + mu_r5_3 * r[j] * r[c];
            let density = dd_drho * drho_coeff * r[c];
            let rotation = match c {
                0 => -OMEGA_E * dd_dvr[j][1],
                1 => OMEGA_E * dd_dvr[j][0],
                _ => 0.0,
            };
            jac[row + c] = grav + (density + rotation) * inv_m;
            jac[row + 3 + c] = dd_dvr[j][c] * inv_m;
        }
        jac[row + 6] = -(t_m * u[j] + drag[j] * inv_m) * inv_m;
        jac[row + 7 + j] = t_m;
    }
    f[6] = -MDOT;
}

// ---------------------------------------------------------------------------------------
// Derivative checks.

/// Evaluates all outputs at `x`.
pub fn values(tape: &Function, ws: &mut TapeWorkspace, x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; tape.n_outputs()];
    tape.eval(ws, x, &mut out).expect("evaluation succeeds");
    out
}

/// Whether `a` and `b` agree to `rel` relative to `scale` (and to themselves).
pub fn close(a: f64, b: f64, rel: f64, scale: f64) -> bool {
    (a - b).abs() <= rel * (scale + a.abs().max(b.abs()))
}

/// A finite-difference step for the coordinate value `xi`.
pub fn fd_step(xi: f64) -> f64 {
    1e-6 * (1.0 + xi.abs())
}

/// Central finite differences of the outputs: row-major n_outputs x n_inputs.
pub fn fd_jacobian(tape: &Function, ws: &mut TapeWorkspace, x: &[f64]) -> Vec<f64> {
    let (n, m) = (tape.n_inputs(), tape.n_outputs());
    let mut jac = vec![0.0; m * n];
    for i in 0..n {
        let h = fd_step(x[i]);
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[i] += h;
        xm[i] -= h;
        let (fp, fm) = (values(tape, ws, &xp), values(tape, ws, &xm));
        for r in 0..m {
            jac[r * n + i] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    jac
}

/// The gradient of `w^T f` by reverse mode.
pub fn gradient(tape: &Function, ws: &mut TapeWorkspace, x: &[f64], w: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; tape.n_outputs()];
    let mut grad = vec![0.0; tape.n_inputs()];
    tape.reverse(ws, x, w, 1, &mut out, &mut grad)
        .expect("reverse succeeds");
    grad
}

/// Whether the tape is near a kink at `x` (a comparison, min, max or abs with arguments
/// within `margin` of switching), where finite differences are meaningless.
pub fn near_kink(tape: &Function, ws: &mut TapeWorkspace, x: &[f64], margin: f64) -> bool {
    values(tape, ws, x);
    let slots = ws.slot_values();
    tape.instructions().iter().any(|instr| {
        let args: Vec<f64> = tape
            .args_of(instr)
            .iter()
            .map(|&a| slots[a as usize])
            .collect();
        match instr.op {
            Op::Lt | Op::Le | Op::Min | Op::Max => {
                (args[0] - args[1]).abs() < margin * (1.0 + args[0].abs())
            }
            Op::Abs => args[0].abs() < margin,
            _ => false,
        }
    })
}

/// Checks, at `x` with output weights `w`: the Jacobian by every strategy, forward mode with
/// random-free identity seeds, reverse mode per output, and the sparse values all agree
/// (relative 1e-12) and match central finite differences (to `fd_rel` times the largest
/// entry plus the entry itself); entries
/// outside the Jacobian pattern are exactly zero; the Hessian of `w^T f` by
/// forward-over-reverse is symmetric, matches finite differences of the reverse gradient,
/// is zero outside its pattern, and Hessian–vector products match `H v`.
/// Returns a description of the first disagreement.
pub fn check_derivatives(tape: &Function, x: &[f64], w: &[f64], fd_rel: f64) -> Result<(), String> {
    let (n, m) = (tape.n_inputs(), tape.n_outputs());
    let mut ws = TapeWorkspace::new(tape);
    let mut out = vec![0.0; m];
    // Jacobians.
    let mut jacs = Vec::new();
    for strategy in [
        JacobianStrategy::SparseForward,
        JacobianStrategy::DenseForward,
        JacobianStrategy::Reverse,
    ] {
        let mut jac = vec![0.0; m * n];
        tape.jacobian_with(strategy, &mut ws, x, &mut out, &mut jac)
            .map_err(|e| e.message)?;
        jacs.push((format!("{strategy:?}"), jac));
    }
    let mut seeds = vec![0.0; n * n];
    for i in 0..n {
        seeds[i * n + i] = 1.0;
    }
    let mut tangents = vec![0.0; m * n];
    tape.forward(&mut ws, x, &seeds, n, &mut out, &mut tangents)
        .map_err(|e| e.message)?;
    jacs.push(("forward".to_string(), tangents));
    let mut rev = vec![0.0; m * n];
    for r in 0..m {
        let mut e = vec![0.0; m];
        e[r] = 1.0;
        let g = gradient(tape, &mut ws, x, &e);
        rev[r * n..(r + 1) * n].copy_from_slice(&g);
    }
    jacs.push(("reverse per output".to_string(), rev));
    let pattern = tape.jacobian_pattern();
    let mut sparse = vec![0.0; pattern.nnz()];
    tape.jacobian_sparse(&mut ws, x, &mut out, &mut sparse)
        .map_err(|e| e.message)?;
    let mut from_sparse = vec![0.0; m * n];
    for (k, (r, c)) in pattern.entries().into_iter().enumerate() {
        from_sparse[r * n + c] = sparse[k];
    }
    jacs.push(("sparse values".to_string(), from_sparse));
    let fd = fd_jacobian(tape, &mut ws, x);
    let reference = jacs[0].1.clone();
    for (name, jac) in &jacs {
        for k in 0..m * n {
            if !close(jac[k], reference[k], 1e-12, 1e-300) && (jac[k] - reference[k]).abs() > 1e-14
            {
                return Err(format!(
                    "jacobian {name} [{}, {}] = {} vs {}",
                    k / n,
                    k % n,
                    jac[k],
                    reference[k]
                ));
            }
        }
    }
    let scale = reference.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    for k in 0..m * n {
        let (r, c) = (k / n, k % n);
        if !pattern.contains(r, c) && reference[k] != 0.0 {
            return Err(format!(
                "jacobian [{r}, {c}] = {} outside the pattern",
                reference[k]
            ));
        }
        if !close(reference[k], fd[k], fd_rel, scale) {
            return Err(format!(
                "jacobian [{r}, {c}] = {} but finite differences give {}",
                reference[k], fd[k]
            ));
        }
    }
    // Hessian of w^T f.
    let mut grad = vec![0.0; n];
    let mut hess = vec![0.0; n * n];
    tape.hessian(&mut ws, x, w, &mut out, &mut grad, &mut hess)
        .map_err(|e| e.message)?;
    let g_rev = gradient(tape, &mut ws, x, w);
    for i in 0..n {
        if !close(grad[i], g_rev[i], 1e-12, 1e-300) && (grad[i] - g_rev[i]).abs() > 1e-14 {
            return Err(format!(
                "second-order gradient [{i}] = {} vs reverse {}",
                grad[i], g_rev[i]
            ));
        }
    }
    let h_pattern = tape.hessian_pattern();
    let h_scale = hess.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    for j in 0..n {
        let h = fd_step(x[j]);
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[j] += h;
        xm[j] -= h;
        let (gp, gm) = (
            gradient(tape, &mut ws, &xp, w),
            gradient(tape, &mut ws, &xm, w),
        );
        for i in 0..n {
            let fd_h = (gp[i] - gm[i]) / (2.0 * h);
            let (a, b) = (hess[i * n + j], hess[j * n + i]);
            if !close(a, b, 1e-10, h_scale * 1e-6) {
                return Err(format!("hessian not symmetric at [{i}, {j}]: {a} vs {b}"));
            }
            if !close(a, fd_h, fd_rel, h_scale) {
                return Err(format!(
                    "hessian [{i}, {j}] = {a} but finite differences give {fd_h}"
                ));
            }
            let (r, c) = if i >= j { (i, j) } else { (j, i) };
            if !h_pattern.contains(r, c) && a != 0.0 {
                return Err(format!("hessian [{i}, {j}] = {a} outside the pattern"));
            }
        }
    }
    // Hessian-vector products along two directions at once.
    let dirs: Vec<f64> = (0..n * 2).map(|k| ((k * 7 + 3) % 5) as f64 - 2.0).collect();
    let mut hv = vec![0.0; n * 2];
    tape.hessian_vector(&mut ws, x, w, &dirs, 2, &mut out, &mut grad, &mut hv)
        .map_err(|e| e.message)?;
    for i in 0..n {
        for q in 0..2 {
            let expected: f64 = (0..n).map(|j| hess[i * n + j] * dirs[j * 2 + q]).sum();
            // Rounding in the sum is bounded by the sum of magnitudes of its terms: with
            // cancellation `expected` itself can be ~1e-16 and no relative test on it holds.
            // Both sides also carry the tape's own rounding, a few ulps of the Hessian's scale
            // (an entry that cancels to 1e-16 in one sweep and to 7e-16 in the other).
            let magnitude: f64 = (0..n)
                .map(|j| (hess[i * n + j] * dirs[j * 2 + q]).abs())
                .sum();
            let rounding = 64.0 * f64::EPSILON * h_scale;
            if !close(hv[i * 2 + q], expected, 1e-10, magnitude)
                && (hv[i * 2 + q] - expected).abs() > rounding
            {
                return Err(format!(
                    "hessian-vector [{i}, {q}] = {} vs H v = {expected}",
                    hv[i * 2 + q]
                ));
            }
        }
    }
    Ok(())
}
