"""Ariane 5 single-payload problem (seed paper Table 6; models/ariane5/single_common.ocp) with
CasADi + IPOPT, multiple shooting on OUR grid, for the issue-8 bench (docs/performance.md,
"Ariane 5 single-payload"). Written in the style of ocp_common.py, but standalone: the problem
has five phases, a branch, two parameters, a fixed vertical rise and control grids that are not
the shooting grids, which ocp_common's Phase does not describe. The models, the integrator and
the NLP plumbing are shared with ariane_dual.py in ariane_common.py.

Same problem as `ocp solve models/ariane5/single_free.ocp` / `single_a.ocp`:
- models `ascent` and `ballistic` of stdlib/ariane5.ocp, Earth and target forms of
  stdlib/earth.ocp and stdlib/orbit.ocp, ported line by line (SI units, angles in rad);
- US 1976 atmosphere: OUR implementation (src/builtins/us76.rs) tabulated every 25 m by
  `cargo bench --bench ariane_single -- --us76-table FILE`, ln rho, ln p and a interpolated
  by cubic B-splines (CasADi 'bspline') on the 50 m points; `--check-atmosphere` reports the
  error at the 25 m midpoints;
- P230 thrust and c_D0 tables of stdlib/data, linear and clamped (as `linear clamp`);
- phases, nodes, controls (piecewise linear on each control's grid, the 5 s vertical rise
  fixed at 90 deg in boost, its first free knot free), path-constraint points, mass drops,
  heat-flux event and bounds, target orbit, reentry to ellipsoidal altitude 0, splash
  longitude (single_a: 54 deg), payload and L9.7 propellant parameters, the propellant row;
- RK4 with OUR step sequence (docs/integrators.md, src/transcribe/shooting.rs): max step in tau
  = smallest node interval / 200; every stretch between required step ends (nodes, control
  knots, the 1 s thrust-table knots in the boost phase (fixed start and duration), interior
  path points) cut into the fewest equal steps no longer than that (18 643 steps). One step is
  an SX Function, `--chunk` (20) steps are unrolled into one SX Function, each stretch is a
  mapaccum of those (the whole NLP unrolled into SX was not attempted: some 19 000 steps of
  a few hundred nodes each, before differentiation), the NLP is an MX graph, so IPOPT's exact
  Hessian is CasADi's AD through the loops.
- `--check-at SOLUTION.json` evaluates every row at our solution; `--start-at` starts there.
- Start: OUR guess simulation (`ocp simulate FILE --out DIR`, CSVs per phase), states at the
  nodes and controls at the knots interpolated from it, payload 15 000 kg, L9.7 9 300 kg,
  the guessed end times of the files. single_a: like our solve sequence, first without the
  splash condition, then with it, warm-started (primal and multipliers).

Run (after `cargo bench --bench ariane_single -- --us76-table /tmp/us76.csv` and
`./target/release/ocp simulate models/ariane5/single_free.ocp --out /tmp/sim`):
  OMP_NUM_THREADS=1 ./venv/bin/python ariane_single.py --mission single_free \
      --us76 /tmp/us76.csv --sim /tmp/sim [--hessian exact|lbfgs] [--validate]
"""
import argparse
import json
import math
import os
import time

import casadi as ca
import numpy as np

import ariane_common as ac
from ariane_common import (DEG, LOWER_STAGES, NOM, NOM_BALLISTIC, REENTRY_NODES, Nlp, Tables,
                           ascent_rhs,
                           azimuth_max, ballistic_rhs, chunk_of, ellipsoid_radius,
                           h155_mass_at, heat_flux_max, kourou_R, kourou_Vlam,
                           kourou_lat, kourou_lon, l97_dry, l97_prop_max, liftoff_mass, mu_E,
                           nodes_and_knots, p230_sep_mass, phase_variables, rk4_step, rows_at,
                           shoot_phase, solve_steps, start_and_options, uniform,
                           write_result, R_E)


# ---- the grid (single_common.ocp) --------------------------------------------------------
PHASES = LOWER_STAGES + [
    dict(name='burn', model=(0, 0, 1), nodes=uniform(10), n_ctrl=10, fixed_end=0.0,
         path_points=1),
    dict(name='reentry', model=None,
         nodes=REENTRY_NODES, n_ctrl=0,
         fixed_end=0.0, path_points=1),
]


def nom_of(ph):
    return NOM_BALLISTIC if ph['name'] == 'reentry' else NOM


def rhs_of(tab, ph):
    return ascent_rhs(tab, *ph['model']) if ph['model'] else ballistic_rhs(tab)


def build(tab, mission, sim):
    """The NLP as MX: variables, bounds, guess, constraints with bounds, objective."""
    nlp = Nlp()
    var, con = nlp.var, nlp.con
    payload = var('payload', 1, 0, 3, 1.5) * 1e4
    l97 = var('l97', 1, 0, l97_prop_max / 1e4, 0.93) * 1e4
    tf_fair = var('tf_fairing', 1, 1.30, 3.00, 1.50) * 100
    tf_burn = var('tf_burn', 1, 5.68, 20.0, (568 + 1020) / 100) * 100
    tf_re = var('tf_reentry', 1, 5.68, 100.0, 17.50) * 100
    times = {'boost': (0.0, 129.0), 'fairing': (129.0, tf_fair - 129.0),
             'core': (tf_fair, 568.0 - tf_fair), 'burn': (568.0, tf_burn - 568.0),
             'reentry': (568.0, tf_re - 568.0)}
    X, info = {}, {}
    for ph in PHASES:
        name = ph['name']
        nom = nom_of(ph)
        f = rhs_of(tab, ph)
        step = rk4_step(f, name, nom)
        chunk = chunk_of(step, ac.CHUNK)
        mlo = 1000.0 if name != 'reentry' else 1.0
        Z, U = phase_variables(nlp, ph, sim, nom, (mlo, 800000.0))
        t0, T = times[name]
        pts_states = shoot_phase(nlp, ph, tab, step, chunk, Z, U, t0, T, nom)
        # path constraints at the nodes and the interior points (states only: azimuth, heat flux)
        path_x = [(tau, Z[j] * nom) for j, tau in enumerate(ph['nodes'])] + pts_states
        for tau, xx in path_x:
            _, heat, azim = f(t0 + tau * T, xx, ca.DM([0, 0]))
            if name == 'boost':
                con('chi_max', azim, -np.inf, azimuth_max)
            elif name == 'core':
                con('heat_core', heat / heat_flux_max, -np.inf, 1 + 1e-3)
            elif name == 'burn':
                con('heat_burn', heat / heat_flux_max, -np.inf, 1.0)
        X[name] = [zz * nom for zz in Z]
        info[name] = f
    # initial state and links
    x_start = ca.vertcat(kourou_R, kourou_lon, kourou_lat, 0, kourou_Vlam, 0,
                         liftoff_mass(payload, l97))
    con('initial', (X['boost'][0] - x_start) / NOM, 0, 0)
    xb = X['boost'][-1]
    con('link_fairing', (X['fairing'][0] - ca.vertcat(xb[:6], xb[6] - 2 * p230_sep_mass)) / NOM, 0, 0)
    con('link_core', (X['core'][0] - X['fairing'][-1]) / NOM, 0, 0)
    xc = X['core'][-1]
    con('link_burn', (X['burn'][0] - ca.vertcat(xc[:6], xc[6] - h155_mass_at(568.0))) / NOM, 0, 0)
    con('link_reentry', (X['reentry'][0] - ca.vertcat(xc[:6], h155_mass_at(568.0)))
        / np.array(list(NOM[:6]) + [1e4]), 0, 0)
    # fairing jettison event
    xf = X['fairing'][-1]
    _, heat, _ = info['fairing'](tf_fair, xf, ca.DM([0, 0]))
    con('jettison', heat / heat_flux_max - 1, 0, 0)
    # target orbit (orbit.ocp smooth forms)
    r_t = R_E + 600e3
    R, lat, VR, Vlam, Vdel = [X['burn'][-1][i] for i in (0, 2, 3, 4, 5)]
    con('orbit_r', (R - r_t) / r_t, 0, 0)
    con('orbit_rv', VR / math.sqrt(mu_E / r_t), 0, 0)
    con('orbit_v', (VR ** 2 + Vlam ** 2 + Vdel ** 2) / (mu_E / r_t) - 1, 0, 0)
    con('orbit_i', Vlam * ca.cos(lat) / ca.sqrt(Vlam ** 2 + Vdel ** 2) - math.cos(7 * DEG), 0, 0)
    con('propellant_left', (X['burn'][-1][6] - l97_dry - payload) / 1e4, 0, np.inf)
    xr = X['reentry'][-1]
    con('splash_altitude', (xr[0] - ellipsoid_radius(xr[2])) / 1e3, 0, 0)
    lon_targets = {'single_a': 54, 'single_b': 85, 'single_c': 162, 'single_d': -100}
    splash = None
    if mission in lon_targets:
        splash = con('splash', xr[1], lon_targets[mission] * DEG, lon_targets[mission] * DEG)
    return nlp.problem(-payload / 1e4,
                       [payload, l97, tf_fair, tf_burn, tf_re, xr[1] / DEG, X['boost'][0][6]],
                       ['payload_kg', 'l97_prop_kg', 'fairing_end_s', 'burn_end_s',
                        'reentry_end_s', 'splash_lon_deg_unwrapped', 'takeoff_kg'],
                       splash=splash, X=X)


def point_from_solution(path):
    """Our solution (`ocp solve FILE --out DIR`, DIR/solution.json) as this NLP's variables."""
    d = json.load(open(path))
    P = d['phases']
    w = [d['parameters']['payload'] / 1e4, d['parameters']['l97_prop'] / 1e4,
         P['fairing']['t_end'] / 100, P['burn']['t_end'] / 100, P['reentry']['t_end'] / 100]
    w += nodes_and_knots(d, PHASES, nom_of)
    return np.array(w), d


def check_at(prob, path):
    """Both sides at a common point: this NLP's constraints at OUR optimum, by row group."""
    w, d = point_from_solution(path)
    out = {'ours_payload_kg': d['parameters']['payload']}
    out.update(rows_at(prob, w)[0])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--mission', default='single_free')
    ac.add_common_args(ap)
    a = ap.parse_args()
    ac.CHUNK = a.chunk
    t_start = time.perf_counter()
    tab = Tables(a.us76)
    res = {'mission': a.mission, 'hessian': a.hessian, 'chunk': ac.CHUNK, 'casadi': ca.__version__,
           'load_avg': open('/proc/loadavg').read().strip()}
    if a.validate:
        res['atmosphere_check'] = tab.check()
        res['validation'] = ac.validate(tab, a.sim, PHASES, lambda ph: rhs_of(tab, ph), nom_of)
        print(json.dumps({k: res[k] for k in ('atmosphere_check', 'validation')}, indent=1))
    t0 = time.perf_counter()
    prob = build(tab, a.mission, a.sim)
    res['t_build_graph'] = time.perf_counter() - t0
    res['nx'], res['ng'], res['rk4_steps'] = int(prob['w'].numel()), int(prob['g'].numel()), prob['n_steps']
    if a.check_at:
        res['check_at_ours'] = check_at(prob, a.check_at)
        print(json.dumps(res['check_at_ours'], indent=1), flush=True)
    if a.no_solve:
        return
    opts, x0 = start_and_options(a, prob, point_from_solution, res, {})
    # From our guess, single_a ... d first solve without the splash row (our `preliminary`);
    # from our optimum, which satisfies it, directly with it.
    two_step = prob['splash'] is not None and not a.start_at
    res['steps'] = solve_steps(prob, opts, x0, [prob['splash']] if two_step else [])
    tag = '_from_ours' if a.start_at else ''
    write_result(res, t_start, os.path.join(a.out, f'ariane_{a.mission}_{a.hessian}{tag}.json'))


if __name__ == '__main__':
    main()
