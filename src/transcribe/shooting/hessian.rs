//! The exact Lagrangian Hessian of the shooting NLP (`Nlp::eval_hessian`): the second
//! derivatives of `obj_factor · f + λᵀ g` with the step sequences the Jacobian at the same `x`
//! differentiates (the frozen ones when frozen, otherwise those the integrator chooses at `x`).
//!
//! Per group (shooting interval) in its local columns `L = [x_node, p]`: a forward integration
//! with sensitivities (as `evaluate_group`) records each sub-interval's start, `dX/dL` there and
//! its steps; the point tapes' λ-weighted Hessians enter through `dz/dL`, their state gradients
//! become adjoint seeds at the output times; a backward pass over the sub-intervals runs the
//! integrator's second-order adjoint (`integrate::SecondOrder`) with the continuity and
//! quadrature multipliers on the end state, chaining `dX/dL` of each sub-interval's start. The
//! local Hessian goes to the variables through the affine maps of the local columns. The
//! mission tape's weighted Hessian goes through its inputs' affine maps. Linear rows have none.
//!
//! Owns the Hessian's buffers (`HessianWork`, `MissionHessian`, sized at construction; step
//! sequences grow to the longest and are reused) and its pattern emission. Must emit entries in
//! the same order for the pattern and for the values.

use super::{
    chain, integrate_error, point_error, point_state, sub_request, PhaseWork, Shooting, Sink,
};
use crate::integrate::{Method, SecondOrder, SensitivityMode, StepSequence};
use crate::nlp::EvalError;
use crate::tape::Function;
use crate::transcribe::plan::{Group, Plan};

/// The buffers of one phase's group Hessians, sized for its largest group.
pub(super) struct HessianWork {
    second: SecondOrder,
    /// Per sub-interval: its start state (n), `dX/dL` at its start (n × n_l), its steps and
    /// the adjoint seeds at its output times (n per output, `max_outputs` slots).
    sub_state: Vec<f64>,
    sub_acc: Vec<f64>,
    sub_steps: Vec<StepSequence>,
    seeds: Vec<f64>,
    max_outputs: usize,
    end_adjoint: Vec<f64>,
    /// The group's Hessian in its local columns, n_l × n_l.
    local: Vec<f64>,
    /// `H M` or `H_point dz` scratch.
    product: Vec<f64>,
    point_weights: Vec<f64>,
    point_gradient: Vec<f64>,
    point_hessian: Vec<f64>,
    /// `dz/dL` of a point tape's inputs, n_z × n_l column-major.
    dz: Vec<f64>,
}

impl HessianWork {
    pub(super) fn new(
        plan: &Plan,
        plan_index: usize,
        method: &Method,
        rhs_params: usize,
    ) -> HessianWork {
        let p = &plan.phases[plan_index];
        let n = p.n_states + p.n_quadratures;
        let groups = plan.groups.iter().filter(|g| g.plan == plan_index);
        let np = groups.clone().map(|g| g.params.len()).max().unwrap_or(0);
        let subs = groups.clone().map(|g| g.subs.len()).max().unwrap_or(0);
        let max_outputs = groups
            .flat_map(|g| g.subs.iter().map(|s| s.outputs.len()))
            .max()
            .unwrap_or(0);
        let n_l = p.n_states + np;
        let (n_z, n_out) = p
            .point_tape
            .as_ref()
            .map_or((0, 0), |t| (t.n_inputs(), t.n_outputs()));
        let m = n + rhs_params;
        HessianWork {
            second: SecondOrder::new(method, n, rhs_params),
            sub_state: vec![0.0; subs * n],
            sub_acc: vec![0.0; subs * n * n_l],
            sub_steps: vec![StepSequence::default(); subs],
            seeds: vec![0.0; subs * max_outputs * n],
            max_outputs,
            end_adjoint: vec![0.0; n],
            local: vec![0.0; n_l * n_l],
            product: vec![0.0; m.max(n_z) * n_l],
            point_weights: vec![0.0; n_out],
            point_gradient: vec![0.0; n_z],
            point_hessian: vec![0.0; n_z * n_z],
            dz: vec![0.0; n_z * n_l],
        }
    }
}

/// The mission tape's Hessian buffers.
pub(super) struct MissionHessian {
    weights: Vec<f64>,
    gradient: Vec<f64>,
    hessian: Vec<f64>,
}

impl MissionHessian {
    pub(super) fn new(tape: &Function) -> MissionHessian {
        let (mi, mo) = (tape.n_inputs(), tape.n_outputs());
        MissionHessian {
            weights: vec![0.0; mo],
            gradient: vec![0.0; mi],
            hessian: vec![0.0; mi * mi],
        }
    }
}

/// `f(variable, weight)` for each variable local column `l` of group `g` stands for.
fn for_terms(g: &Group, nx: usize, l: usize, mut f: impl FnMut(usize, f64)) {
    if l < nx {
        f(g.x_var + l, 1.0);
    } else {
        for &(v, w) in &g.params[l - nx].terms {
            f(v, w);
        }
    }
}

/// The lower triangle of `Mᵀ H M`, `M` the map from variables to the local columns: every
/// ordered pair of local columns, every pair of their variables with row >= column.
fn emit_local(g: &Group, nx: usize, n_l: usize, h: &[f64], sink: &mut Sink) {
    for l2 in 0..n_l {
        for l1 in 0..n_l {
            let value = h[l1 + l2 * n_l];
            for_terms(g, nx, l1, |v1, w1| {
                for_terms(g, nx, l2, |v2, w2| {
                    if v1 >= v2 {
                        sink.push(v1, v2, value * w1 * w2);
                    }
                })
            });
        }
    }
}

impl Shooting {
    /// The (row >= column) entries of the Hessian pattern, in evaluation order.
    pub(super) fn emit_hessian_structure(&self, entries: &mut Vec<(usize, usize)>) {
        let mut sink = Sink::Structure(entries);
        for g in &self.plan.groups {
            let nx = self.plan.phases[g.plan].n_states;
            let n_l = nx + g.params.len();
            emit_local(g, nx, n_l, &vec![0.0; n_l * n_l], &mut sink);
        }
        let m = &self.plan.mission;
        let mi = m.input_affine.len();
        self.emit_mission(&vec![0.0; mi * mi], &mut sink);
    }

    fn emit_mission(&self, h: &[f64], sink: &mut Sink) {
        let a = &self.plan.mission.input_affine;
        let mi = a.len();
        for l2 in 0..mi {
            for l1 in 0..mi {
                let value = h[l1 * mi + l2];
                for &(v1, w1) in &a[l1].terms {
                    for &(v2, w2) in &a[l2].terms {
                        if v1 >= v2 {
                            sink.push(v1, v2, value * w1 * w2);
                        }
                    }
                }
            }
        }
    }

    /// Hessian values of `obj_factor f + λᵀ g` through `sink` (`Sink::Values`).
    pub(super) fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda: &[f64],
        sink: &mut Sink,
    ) -> Result<(), EvalError> {
        if let Some(v) = x.iter().position(|v| !v.is_finite()) {
            return Err(EvalError {
                instruction: None,
                message: format!("variable {v} is not finite"),
                span: self.plan.vars.labels[v].span,
            });
        }
        for gi in 0..self.plan.groups.len() {
            self.hessian_group(gi, x, lambda, sink)?;
        }
        let m = &self.plan.mission;
        for (z, a) in self.mission_inputs.iter_mut().zip(&m.input_affine) {
            *z = a.eval(x);
        }
        let mh = &mut self.mission_hessian;
        mh.weights.fill(0.0);
        for &(k, row, w) in &m.rows {
            mh.weights[k] += w * lambda[row];
        }
        if let Some((k, sign)) = m.objective {
            mh.weights[k] += sign * obj_factor;
        }
        m.tape.hessian(
            &mut self.mission_ws,
            &self.mission_inputs,
            &mh.weights,
            &mut self.mission_values,
            &mut mh.gradient,
            &mut mh.hessian,
        )?;
        let h = std::mem::take(&mut self.mission_hessian.hessian);
        self.emit_mission(&h, sink);
        self.mission_hessian.hessian = h;
        Ok(())
    }

    fn hessian_group(
        &mut self,
        gi: usize,
        x: &[f64],
        lambda: &[f64],
        sink: &mut Sink,
    ) -> Result<(), EvalError> {
        let group = &self.plan.groups[gi];
        let p = &self.plan.phases[group.plan];
        let PhaseWork {
            rhs,
            integrator,
            output,
            point_ws,
            point_inputs,
            point_values,
            group: b,
            hess: hw,
            ..
        } = &mut self.work[group.plan];
        let nx = p.n_states;
        let n = nx + p.n_quadratures;
        let np = group.params.len();
        let n_l = nx + np;
        let m = n + np;
        b.start(group, x, nx, n);
        let params = &b.params[..np];
        let state = &mut b.state[..n];
        let acc = &mut b.acc[..n * n_l];
        let reached = &mut b.point_reached[..group.points.len()];
        let local = &mut hw.local[..n_l * n_l];
        local.fill(0.0);
        let seed_stride = hw.max_outputs * n;
        hw.seeds[..group.subs.len() * seed_stride].fill(0.0);
        // Forward: states, dX/dL at every sub-interval start and at the points, the steps.
        if !group.terminal {
            let mode = SensitivityMode::WithSensitivities;
            for (s, sub) in group.subs.iter().enumerate() {
                hw.sub_state[s * n..(s + 1) * n].copy_from_slice(state);
                hw.sub_acc[s * n * n_l..(s + 1) * n * n_l].copy_from_slice(acc);
                rhs.set_controls(&sub.laws);
                let request = sub_request(sub, state, params, &sub.outputs, mode);
                let result = match &self.frozen {
                    Some(frozen) => {
                        integrator.integrate_frozen(rhs, &request, &frozen[gi][s], output)
                    }
                    None => integrator.integrate(rhs, &request, output),
                };
                self.integrations += 1;
                result.map_err(|e| integrate_error(&self.plan, group, x, e))?;
                hw.sub_steps[s].times.clone_from(&output.steps.times);
                for k in 0..sub.outputs.len() {
                    let Some(pi) = group.points.iter().position(|pt| pt.source == Some((s, k)))
                    else {
                        continue;
                    };
                    let Some(xs) = output.output_state(k) else {
                        continue;
                    };
                    reached[pi] = true;
                    b.point_state[pi * n..(pi + 1) * n].copy_from_slice(xs);
                    let d = &mut b.point_d[pi * n * n_l..(pi + 1) * n * n_l];
                    match (output.output_s_x(k), output.output_s_p(k)) {
                        (Some(sx), Some(sp)) => chain(d, sx, sp, acc, n, nx),
                        _ => d.fill(0.0),
                    }
                }
                if let (Some(sx), Some(sp)) = (output.s_x_end(), output.s_p_end()) {
                    let chained = &mut b.chained[..n * n_l];
                    chain(chained, sx, sp, acc, n, nx);
                    acc.copy_from_slice(chained);
                }
                state.copy_from_slice(output.x_end());
            }
        }
        // Points: their own curvature through dz/dL, and seeds on the states they read.
        if let (Some(tape), Some(ws)) = (&p.point_tape, point_ws.as_mut()) {
            let nu = p.n_controls;
            let n_z = tape.n_inputs();
            let start = &x[group.x_var..group.x_var + nx];
            for (pi, pt) in group.points.iter().enumerate() {
                let Some((xs, dxs)) = point_state(
                    pt,
                    reached[pi],
                    pi,
                    start,
                    (&b.point_state, &b.point_d),
                    n,
                    n_l,
                ) else {
                    continue;
                };
                hw.point_weights.fill(0.0);
                for &(out, row) in &pt.rows {
                    hw.point_weights[out] += lambda[row];
                }
                if hw.point_weights.iter().all(|&w| w == 0.0) {
                    continue;
                }
                let laws = &group.subs[pt.sub].laws;
                let (t0, dur) = (params[p.n_q], params[p.n_q + 1]);
                point_inputs[0] = t0 + pt.tau * dur;
                point_inputs[1..1 + nx].copy_from_slice(&xs[..nx]);
                for (c, law) in laws.iter().enumerate() {
                    point_inputs[1 + nx + c] = law.eval(pt.tau, &params[..p.n_q]).0;
                }
                point_inputs[1 + nx + nu..].copy_from_slice(&params[p.n_q + 2..]);
                tape.hessian(
                    ws,
                    point_inputs,
                    &hw.point_weights,
                    point_values,
                    &mut hw.point_gradient,
                    &mut hw.point_hessian,
                )
                .map_err(|e| point_error(&self.plan, group, e))?;
                let dz = &mut hw.dz[..n_z * n_l];
                dz.fill(0.0);
                dz[(nx + p.n_q) * n_z] = 1.0;
                dz[(nx + p.n_q + 1) * n_z] = pt.tau;
                for i in 0..nx {
                    match dxs {
                        None => dz[1 + i + i * n_z] = 1.0,
                        Some(d) => {
                            for l in 0..n_l {
                                dz[1 + i + l * n_z] = d[i + l * n];
                            }
                        }
                    }
                }
                for (c, law) in laws.iter().enumerate() {
                    let (_, weights, count) = law.eval(pt.tau, &params[..p.n_q]);
                    for &(slot, wt) in &weights[..count] {
                        dz[1 + nx + c + (nx + slot) * n_z] += wt;
                    }
                }
                for k in 0..(n_z - 1 - nx - nu) {
                    dz[1 + nx + nu + k + (nx + p.n_q + 2 + k) * n_z] = 1.0;
                }
                // local += dzᵀ H dz
                let product = &mut hw.product[..n_z * n_l];
                for l in 0..n_l {
                    for zi in 0..n_z {
                        product[zi + l * n_z] = (0..n_z)
                            .map(|zj| hw.point_hessian[zi * n_z + zj] * dz[zj + l * n_z])
                            .sum();
                    }
                }
                for l2 in 0..n_l {
                    for l1 in 0..n_l {
                        local[l1 + l2 * n_l] += (0..n_z)
                            .map(|zi| dz[zi + l1 * n_z] * product[zi + l2 * n_z])
                            .sum::<f64>();
                    }
                }
                if let Some((s, k)) = pt.source {
                    let seeds = &mut hw.seeds[s * seed_stride + k * n..][..nx];
                    for (seed, g) in seeds.iter_mut().zip(&hw.point_gradient[1..1 + nx]) {
                        *seed += g;
                    }
                }
            }
        }
        // Backward over the sub-intervals: the integrator's second-order adjoint.
        if !group.terminal {
            let r = group.continuity_row.unwrap_or(0);
            hw.end_adjoint[..nx].copy_from_slice(&lambda[r..r + nx]);
            for (k, &row) in group.quadrature_rows.iter().enumerate() {
                hw.end_adjoint[nx + k] = -lambda[row];
            }
            for (s, sub) in group.subs.iter().enumerate().rev() {
                rhs.set_controls(&sub.laws);
                let start = &hw.sub_state[s * n..(s + 1) * n];
                let request = sub_request(
                    sub,
                    start,
                    params,
                    &sub.outputs,
                    SensitivityMode::StatesOnly,
                );
                let seeds = &hw.seeds[s * seed_stride..][..sub.outputs.len() * n];
                hw.second
                    .run(rhs, &request, &hw.sub_steps[s], &hw.end_adjoint, seeds)
                    .map_err(|e| integrate_error(&self.plan, group, x, e))?;
                let h = hw.second.hessian();
                let acc_s = &hw.sub_acc[s * n * n_l..(s + 1) * n * n_l];
                // product = H M (m × n_l), M = [acc_s; 0 I]; local += Mᵀ product.
                let product = &mut hw.product[..m * n_l];
                for l in 0..n_l {
                    let column = &mut product[l * m..(l + 1) * m];
                    if l >= nx {
                        column.copy_from_slice(&h[(n + l - nx) * m..(n + l - nx + 1) * m]);
                    } else {
                        column.fill(0.0);
                    }
                    for bb in 0..n {
                        let a = acc_s[bb + l * n];
                        if a != 0.0 {
                            for (c, hv) in column.iter_mut().zip(&h[bb * m..(bb + 1) * m]) {
                                *c += a * hv;
                            }
                        }
                    }
                }
                for l2 in 0..n_l {
                    let column = &product[l2 * m..(l2 + 1) * m];
                    for l1 in 0..n_l {
                        let mut sum: f64 = acc_s[l1 * n..(l1 + 1) * n]
                            .iter()
                            .zip(&column[..n])
                            .map(|(a, c)| a * c)
                            .sum();
                        if l1 >= nx {
                            sum += column[n + l1 - nx];
                        }
                        local[l1 + l2 * n_l] += sum;
                    }
                }
                hw.end_adjoint.copy_from_slice(hw.second.x_adjoint());
            }
        }
        emit_local(group, nx, n_l, local, sink);
        Ok(())
    }
}
