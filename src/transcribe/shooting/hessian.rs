//! The exact Lagrangian Hessian of the shooting NLP (`Nlp::eval_hessian`): the second
//! derivatives of `obj_factor · f + λᵀ g` with the step sequences the Jacobian at the same `x`
//! differentiates (the frozen ones when frozen, otherwise those the integrator chooses at `x`).
//!
//! Per group (shooting interval) in its local columns `L = [x_node, p]`: the forward
//! integration with sensitivities `evaluate_group` runs (`integrate_group`) records each
//! sub-interval's start, `dX/dL` there and its steps; the point tapes' λ-weighted Hessians enter through `dz/dL`, their state gradients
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
    fill_point_inputs, integrate_error, integrate_group, point_error, point_state, sub_request,
    GroupAt, GroupBuffers, PhaseWork, Shooting, Sink, SubStep,
};
use crate::integrate::{Method, SecondOrder, SensitivityMode, StepSequence};
use crate::nlp::EvalError;
use crate::tape::{Function, TapeWorkspace};
use crate::transcribe::phase_rhs::PhaseRhs;
use crate::transcribe::plan::{Group, Plan, PointEval};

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

    /// Group `gi`'s Hessian of `λᵀ g` in its local columns, through `sink`: the forward pass
    /// (recording each sub-interval's start and steps), the points' curvature and adjoint
    /// seeds, the backward second-order pass.
    fn hessian_group(
        &mut self,
        gi: usize,
        x: &[f64],
        lambda: &[f64],
        sink: &mut Sink,
    ) -> Result<(), EvalError> {
        let at = GroupAt::new(&self.plan, gi, x);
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
        } = &mut self.work[at.group.plan];
        b.start(at.group, x, at.nx, at.n);
        hw.local[..at.n_l * at.n_l].fill(0.0);
        let seed_stride = hw.max_outputs * at.n;
        hw.seeds[..at.group.subs.len() * seed_stride].fill(0.0);
        // Forward: states, dX/dL at every sub-interval start and at the points, the steps.
        if !at.group.terminal {
            let frozen = self.frozen.as_ref().map(|f| &f[gi][..]);
            let mode = SensitivityMode::WithSensitivities;
            let integrations = &mut self.integrations;
            let record = |step: SubStep| hw.record(step, at.n, at.n_l);
            integrate_group(
                (rhs, integrator, output),
                b,
                &at,
                frozen,
                mode,
                integrations,
                record,
            )?;
        }
        // Points: their own curvature through dz/dL, and seeds on the states they read.
        if let (Some(tape), Some(ws)) = (&at.p.point_tape, point_ws.as_mut()) {
            let tape_work = (tape, ws, point_inputs, point_values);
            point_curvature(tape_work, hw, b, &at, lambda)?;
        }
        // Backward over the sub-intervals: the integrator's second-order adjoint.
        if !at.group.terminal {
            backward(rhs, hw, &b.params[..at.np], &at, lambda)?;
        }
        emit_local(at.group, at.nx, at.n_l, &hw.local[..at.n_l * at.n_l], sink);
        Ok(())
    }
}

impl HessianWork {
    /// Keeps what the backward pass needs of a forward sub-interval: its start state and
    /// `dX/dL` there, its steps.
    fn record(&mut self, step: SubStep, n: usize, n_l: usize) {
        match step {
            SubStep::Start { sub, state, acc } => {
                self.sub_state[sub * n..(sub + 1) * n].copy_from_slice(state);
                self.sub_acc[sub * n * n_l..(sub + 1) * n * n_l].copy_from_slice(acc);
            }
            SubStep::Done { sub, output } => {
                self.sub_steps[sub].times.clone_from(&output.steps.times);
            }
        }
    }
}

/// The point tape and its buffers: workspace, inputs, values.
type TapeWork<'a> = (
    &'a Function,
    &'a mut TapeWorkspace,
    &'a mut Vec<f64>,
    &'a mut Vec<f64>,
);

/// The points' λ-weighted curvature `dzᵀ H dz` into the local Hessian, and their state
/// gradients as adjoint seeds at the output times that reached them.
fn point_curvature(
    (tape, ws, point_inputs, point_values): TapeWork,
    hw: &mut HessianWork,
    b: &GroupBuffers,
    at: &GroupAt,
    lambda: &[f64],
) -> Result<(), EvalError> {
    let (group, nx, n, n_l) = (at.group, at.nx, at.n, at.n_l);
    let params = &b.params[..at.np];
    let n_z = tape.n_inputs();
    let start = &at.x[group.x_var..group.x_var + nx];
    let seed_stride = hw.max_outputs * n;
    for (pi, pt) in group.points.iter().enumerate() {
        let stored = (&b.point_state[..], &b.point_d[..]);
        let reached = b.point_reached[pi];
        let Some((xs, dxs)) = point_state(pt, reached, pi, start, stored, n, n_l) else {
            continue;
        };
        hw.point_weights.fill(0.0);
        for &(out, row) in &pt.rows {
            hw.point_weights[out] += lambda[row];
        }
        if hw.point_weights.iter().all(|&w| w == 0.0) {
            continue;
        }
        fill_point_inputs(point_inputs, at, pt, xs, params);
        tape.hessian(
            ws,
            point_inputs,
            &hw.point_weights,
            point_values,
            &mut hw.point_gradient,
            &mut hw.point_hessian,
        )
        .map_err(|e| point_error(at.plan, group, e))?;
        let dz = &mut hw.dz[..n_z * n_l];
        point_dz(dz, at, pt, dxs, params);
        add_congruence(
            &mut hw.local[..n_l * n_l],
            &mut hw.product[..n_z * n_l],
            &hw.point_hessian,
            dz,
            n_z,
        );
        if let Some((s, k)) = pt.source {
            let seeds = &mut hw.seeds[s * seed_stride + k * n..][..nx];
            for (seed, g) in seeds.iter_mut().zip(&hw.point_gradient[1..1 + nx]) {
                *seed += g;
            }
        }
    }
    Ok(())
}

/// `dz/dL` of point `pt`'s tape inputs `z = [t, x, u, params]` (n_z × n_l, column-major):
/// `t = t0 + τ T`, the state through `dxs` (the identity at the node), the controls through
/// their laws' q-slot weights, the parameters.
fn point_dz(dz: &mut [f64], at: &GroupAt, pt: &PointEval, dxs: Option<&[f64]>, params: &[f64]) {
    let (p, nx, n, n_l) = (at.p, at.nx, at.n, at.n_l);
    let nu = p.n_controls;
    let n_z = dz.len() / n_l;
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
    for (c, law) in at.group.subs[pt.sub].laws.iter().enumerate() {
        let (_, weights, count) = law.eval(pt.tau, &params[..p.n_q]);
        for &(slot, wt) in &weights[..count] {
            dz[1 + nx + c + (nx + slot) * n_z] += wt;
        }
    }
    for k in 0..(n_z - 1 - nx - nu) {
        dz[1 + nx + nu + k + (nx + p.n_q + 2 + k) * n_z] = 1.0;
    }
}

/// `local += dzᵀ H dz` (H n_z × n_z, dz n_z × n_l), `product = H dz` as scratch.
fn add_congruence(local: &mut [f64], product: &mut [f64], h: &[f64], dz: &[f64], n_z: usize) {
    let n_l = dz.len() / n_z;
    for l in 0..n_l {
        for zi in 0..n_z {
            product[zi + l * n_z] = (0..n_z).map(|zj| h[zi * n_z + zj] * dz[zj + l * n_z]).sum();
        }
    }
    for l2 in 0..n_l {
        for l1 in 0..n_l {
            local[l1 + l2 * n_l] += (0..n_z)
                .map(|zi| dz[zi + l1 * n_z] * product[zi + l2 * n_z])
                .sum::<f64>();
        }
    }
}

/// The backward pass over the group's sub-intervals, last first: the integrator's
/// second-order adjoint from the continuity and quadrature multipliers on the end state (and
/// the points' seeds), each sub-interval's Hessian chained through `dX/dL` at its start.
fn backward(
    rhs: &mut PhaseRhs,
    hw: &mut HessianWork,
    params: &[f64],
    at: &GroupAt,
    lambda: &[f64],
) -> Result<(), EvalError> {
    let (group, nx, n, n_l) = (at.group, at.nx, at.n, at.n_l);
    let seed_stride = hw.max_outputs * n;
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
            .map_err(|e| integrate_error(at.plan, group, at.x, e))?;
        let acc_s = &hw.sub_acc[s * n * n_l..(s + 1) * n * n_l];
        let m = n + at.np;
        add_sub_hessian(
            &mut hw.local[..n_l * n_l],
            &mut hw.product[..m * n_l],
            hw.second.hessian(),
            acc_s,
            (n, nx),
        );
        hw.end_adjoint.copy_from_slice(hw.second.x_adjoint());
    }
    Ok(())
}

/// `local += Mᵀ H M` for a sub-interval's Hessian `H` (m × m over its start state and the
/// group's parameters), `M = [acc_s; 0 I]` the map from the local columns (`acc_s`, n × n_l,
/// is `dX/dL` at the sub-interval's start); `product = H M` as scratch.
fn add_sub_hessian(
    local: &mut [f64],
    product: &mut [f64],
    h: &[f64],
    acc_s: &[f64],
    (n, nx): (usize, usize),
) {
    let n_l = acc_s.len() / n;
    let m = product.len() / n_l;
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
}
