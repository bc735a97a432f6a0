"""Ariane 5 dual-payload problem, case 1 (seed paper Tables 1 and 3; models/ariane5/case1.ocp
with dual_gto_common.ocp) with CasADi + IPOPT, multiple shooting on OUR grid, for the issue-9
bench (docs/performance.md, "Ariane 5 dual-payload"). The models, the RK4 step with OUR step
sequence and the NLP plumbing are ariane_common.py's (shared with ariane_single.py, whose
docstring has the modelling notes).

Same problem as `ocp solve models/ariane5/case1.ocp`:
- seven phases: boost, fairing, core, burn1 (first payload into the 600 km circular orbit at
  7 deg), coast (ballistic, cd = 0.3026 * 22.90 / 22 on S_ref, zero thrust), burn2 (the second
  payload into GTO), and the branch reentry (the empty H155 from main-stage separation to the
  ellipsoid); mass drops at booster separation, stage separation (and the H155's own mass on
  the branch) and first-payload release (3 000 kg);
- parameters: payload 2 (the cost, maximised), the L9.7 propellant loaded (at most 9 300 kg)
  and the parking orbit's radius, fixed by case 1's equality `parking` (600 km);
- events and bounds: booster separation at 129 s, fairing jettison at Qdot = 1135 W/m^2, stage
  separation at 568 s, the free ends of phases 2 and 4-7 with `duration >= 0` rows where the
  duration is not a plain variable (as our transcription adds them), azimuth <= 91.5 deg in the
  boost, Qdot <= 1135 W/m^2 (x 1.001 in the core phase) at the nodes and path points of phases
  3-6, the propellant left at the end of burn2 >= 0;
- targets: orbit 1 by the smooth circular forms of stdlib/orbit.ocp with the parameter radius;
  GTO by apogee radius = R_E + 35 800 km, cos i = cos 7 deg, e . n = 0 and e . (h x n) <= 0
  (argument of perigee 270 deg);
- splash-down: reentry to ellipsoidal altitude 0 and coast_distance(geodetic lat, lon) >= 200
  km, with the paper's two steps as in case1.ocp: `preliminary` without the splash condition,
  `final` with it, warm-started (primal and multipliers). The coast distance is OUR field:
  `cargo bench --bench ariane_dual -- --coast-table FILE LAT0 LAT1 LON0 LON1` writes its values
  at the field's 0.25 deg grid points in a window, interpolated here by a cubic B-spline
  (CasADi 'bspline'), i.e. the same interpolant as ours away from the window's edges;
- integrator: RK4 with OUR step sequence (integrator.rk4_steps = 200).

`--check-at SOLUTION.json` evaluates every row at our solution; `--start-at` starts IPOPT
there; `--max-iter` and `--max-cpu` cap a run from our guess.

Run (after `cargo bench --bench ariane_single -- --us76-table /tmp/us76.csv`,
`cargo bench --bench ariane_dual -- --coast-table /tmp/coast.csv -30 30 20 150` and
`./target/release/ocp simulate models/ariane5/case1.ocp --out /tmp/sim`):
  OMP_NUM_THREADS=1 ./venv/bin/python ariane_dual.py --us76 /tmp/us76.csv \
      --coast /tmp/coast.csv --sim /tmp/sim [--hessian exact|lbfgs] [--check-at F] [--start-at F]
"""
import argparse
import json
import math
import os
import time

import casadi as ca
import numpy as np

import ariane_common as ac
from ariane_common import (DEG, LOWER_STAGES, NOM, NOM_BALLISTIC, REENTRY_NODES, Nlp, R_E,
                           S_ref, Tables, area_core,
                           ascent_rhs, azimuth_max, ballistic_rhs, chunk_of, ellipsoid_radius,
                           h155_mass_at, heat_flux_max, kourou_R, kourou_Vlam, kourou_lat,
                           kourou_lon, l97_dry, l97_prop_max, liftoff_mass, mu_E,
                           nodes_and_knots, p230_sep_mass, phase_variables, rk4_step, rows_at,
                           shoot_phase, solve_steps, start_and_options, uniform,
                           wgs84_f, write_result)

# ---- mission data (dual_gto_common.ocp, case1.ocp) ----------------------------------------
payload1 = 3000.0
orbit1_radius_case1 = R_E + 600e3
orbit2_apogee_radius = R_E + 35800e3
target_incl = 7 * DEG
splash_distance_min = 200e3
coast_cd = 0.3026 * area_core / S_ref
T_STAGE_SEP = 568.0

PHASES = LOWER_STAGES + [
    dict(name='burn1', model=(0, 0, 1), nodes=uniform(10), n_ctrl=10, fixed_end=0.0,
         path_points=1),
    dict(name='coast', model=None, drag=(coast_cd, S_ref), nodes=uniform(10), n_ctrl=0,
         fixed_end=0.0, path_points=1),
    dict(name='burn2', model=(0, 0, 1), nodes=uniform(10), n_ctrl=10, fixed_end=0.0,
         path_points=1),
    dict(name='reentry', model=None, drag=(1.0, S_ref),
         nodes=REENTRY_NODES, n_ctrl=0,
         fixed_end=0.0, path_points=1),
]
# End-time variables, scaled by 100 s: (name, lower, upper) of the files' `end in [...]`.
END_TIMES = [('fairing', 130.0, 300.0), ('burn1', 568.0, 2000.0), ('coast', 568.0, 8000.0),
             ('burn2', 568.0, 9000.0), ('reentry', 568.0, 10000.0)]


def nom_of(ph):
    return NOM if ph['model'] else NOM_BALLISTIC


def rhs_of(tab, ph):
    return ascent_rhs(tab, *ph['model']) if ph['model'] else ballistic_rhs(tab, *ph['drag'])


# ---- stdlib/orbit.ocp forms ---------------------------------------------------------------
def speed_sq(VR, Vlam, Vdel):
    return VR ** 2 + Vlam ** 2 + Vdel ** 2


def incl_cos(lat, Vlam, Vdel):
    return Vlam * ca.cos(lat) / ca.sqrt(Vlam ** 2 + Vdel ** 2)


def apogee_radius(R, VR, Vlam, Vdel):
    energy = speed_sq(VR, Vlam, Vdel) / 2 - mu_E / R
    sma = 1 / (2 / R - speed_sq(VR, Vlam, Vdel) / mu_E)
    h = R * ca.sqrt(Vlam ** 2 + Vdel ** 2)
    ecc = ca.sqrt(ca.fmax(0, 1 + 2 * energy * h ** 2 / mu_E ** 2))
    return sma * (1 + ecc)


def ecc_vector(R, VR, Vlam, Vdel):
    return (((speed_sq(VR, Vlam, Vdel) - mu_E / R) * R - R * VR * VR) / mu_E,
            -R * VR * Vlam / mu_E, -R * VR * Vdel / mu_E)


def ecc_dot_node(R, lat, VR, Vlam, Vdel):
    er, ee, en = ecc_vector(R, VR, Vlam, Vdel)
    n1, n2, n3 = ca.cos(lat) * R * Vdel, -ca.sin(lat) * R * Vlam, -ca.sin(lat) * R * Vdel
    return (er * n1 + ee * n2 + en * n3) / math.sqrt(mu_E * R_E)


def ecc_dot_h_cross_node(R, lat, VR, Vlam, Vdel):
    er, ee, en = ecc_vector(R, VR, Vlam, Vdel)
    h2, h3 = -R * Vdel, R * Vlam
    n1, n2, n3 = ca.cos(lat) * R * Vdel, -ca.sin(lat) * R * Vlam, -ca.sin(lat) * R * Vdel
    return (er * (h2 * n3 - h3 * n2) + ee * (h3 * n1) + en * (-h2 * n1)) / (mu_E * R_E)


def geodetic_lat(d):
    return ca.atan2(ca.sin(d), (1 - wgs84_f) ** 2 * ca.cos(d))


class Coast:
    """OUR coast distance [m] in a window, as a cubic B-spline on the field's grid points."""

    def __init__(self, path):
        a = np.loadtxt(path, delimiter=',', skiprows=1)
        lat, lon = np.unique(a[:, 0]), np.unique(a[:, 1])
        assert lat.size * lon.size == a.shape[0]
        v = a[:, 2].reshape(lat.size, lon.size)            # latitude outer (row-major file)
        self.window = (lat[0], lat[-1], lon[0], lon[-1])
        self.f = ca.interpolant('coast', 'bspline', [lat * DEG, lon * DEG], v.ravel(order='F'))

    def __call__(self, lat_geodetic, lon):
        return self.f(ca.vertcat(lat_geodetic, ca.atan2(ca.sin(lon), ca.cos(lon))))


def build(tab, coast, sim):
    """The NLP as MX: variables, bounds, guess, constraints with bounds, objective."""
    nlp = Nlp()
    var, con = nlp.var, nlp.con
    payload2 = var('payload2', 1, 0, 10, 2.0) * 1e3
    l97 = var('l97', 1, 0, l97_prop_max / 1e4, 0.93) * 1e4
    orbit1_radius = var('orbit1_radius', 1, (R_E + 300e3) / 1e6, (R_E + 700e3) / 1e6,
                        (R_E + 600e3) / 1e6) * 1e6
    tf = {}
    for name, lo, hi in END_TIMES:
        _, t0g, Tg, _ = ac.guess_csv(sim, name)
        tf[name] = var('tf_' + name, 1, lo / 100, hi / 100, (t0g + Tg) / 100) * 100
    start = {'boost': 0.0, 'fairing': 129.0, 'core': tf['fairing'], 'burn1': T_STAGE_SEP,
             'coast': tf['burn1'], 'burn2': tf['coast'], 'reentry': T_STAGE_SEP}
    end = dict(tf, boost=129.0, core=T_STAGE_SEP)
    X, info = {}, {}
    for ph in PHASES:
        name = ph['name']
        nom = nom_of(ph)
        f = rhs_of(tab, ph)
        step = rk4_step(f, name, nom)
        chunk = chunk_of(step, ac.CHUNK)
        Z, U = phase_variables(nlp, ph, sim, nom, (1000.0 if ph['model'] else 1.0, 800000.0))
        t0, T = start[name], end[name] - start[name]
        pts_states = shoot_phase(nlp, ph, tab, step, chunk, Z, U, t0, T, nom)
        path_x = [(tau, Z[j] * nom) for j, tau in enumerate(ph['nodes'])] + pts_states
        for tau, xx in path_x:
            _, heat, azim = f(t0 + tau * T, xx, ca.DM([0, 0]))
            if name == 'boost':
                con('chi_max', azim, -np.inf, azimuth_max)
            elif name == 'core':
                con('heat_core', heat / heat_flux_max, -np.inf, 1 + 1e-3)
            elif name in ('burn1', 'coast', 'burn2'):
                con(name + '_heat', heat / heat_flux_max, -np.inf, 1.0)
        if name != 'boost':
            con(name + '_duration', (end[name] - start[name]) / 100, 0, np.inf)
        X[name] = [zz * nom for zz in Z]
        info[name] = f
    # initial state and links (jumps)
    x_start = ca.vertcat(kourou_R, kourou_lon, kourou_lat, 0, kourou_Vlam, 0,
                         liftoff_mass(payload1 + payload2, l97))
    con('initial', (X['boost'][0] - x_start) / NOM, 0, 0)
    xb, xf, xc = X['boost'][-1], X['fairing'][-1], X['core'][-1]
    x1 = X['burn1'][-1]
    con('link_fairing', (X['fairing'][0] - ca.vertcat(xb[:6], xb[6] - 2 * p230_sep_mass)) / NOM,
        0, 0)
    con('link_core', (X['core'][0] - xf) / NOM, 0, 0)
    con('burn1_link', (X['burn1'][0] - ca.vertcat(xc[:6], xc[6] - h155_mass_at(T_STAGE_SEP)))
        / NOM, 0, 0)
    con('link_coast', (X['coast'][0] - ca.vertcat(x1[:6], x1[6] - payload1)) / NOM_BALLISTIC,
        0, 0)
    con('burn2_link', (X['burn2'][0] - X['coast'][-1]) / NOM, 0, 0)
    con('link_reentry', (X['reentry'][0] - ca.vertcat(xc[:6], h155_mass_at(T_STAGE_SEP)))
        / NOM_BALLISTIC, 0, 0)
    # fairing jettison event
    _, heat, _ = info['fairing'](tf['fairing'], xf, ca.DM([0, 0]))
    con('jettison', heat / heat_flux_max - 1, 0, 0)
    # orbit 1 (circular, the parameter radius) and case 1's `parking`
    R, lat, VR, Vlam, Vdel = [x1[i] for i in (0, 2, 3, 4, 5)]
    con('orbit1_r', (R - orbit1_radius) / orbit1_radius, 0, 0)
    con('orbit1_rv', VR / ca.sqrt(mu_E / orbit1_radius), 0, 0)
    con('orbit1_v', speed_sq(VR, Vlam, Vdel) / (mu_E / orbit1_radius) - 1, 0, 0)
    con('orbit1_i', incl_cos(lat, Vlam, Vdel) - math.cos(target_incl), 0, 0)
    con('parking', (orbit1_radius - orbit1_radius_case1) / 1e6, 0, 0)
    # orbit 2: GTO
    x2 = X['burn2'][-1]
    R, lat, VR, Vlam, Vdel = [x2[i] for i in (0, 2, 3, 4, 5)]
    con('orbit2_apogee', (apogee_radius(R, VR, Vlam, Vdel) - orbit2_apogee_radius) / 1e7, 0, 0)
    con('orbit2_i', incl_cos(lat, Vlam, Vdel) - math.cos(target_incl), 0, 0)
    con('orbit2_omega', ecc_dot_node(R, lat, VR, Vlam, Vdel), 0, 0)
    con('orbit2_omega_side', ecc_dot_h_cross_node(R, lat, VR, Vlam, Vdel), -np.inf, 0)
    con('propellant_left', (x2[6] - l97_dry - payload2) / 1e3, 0, np.inf)
    # splash-down
    xr = X['reentry'][-1]
    con('splash_altitude', (xr[0] - ellipsoid_radius(xr[2])) / 1e3, 0, 0)
    splash_km = coast(geodetic_lat(xr[2]), xr[1]) / 1e3
    splash = con('splash', splash_km / 100, splash_distance_min / 1e5, np.inf)
    wrap = ca.atan2(ca.sin(xr[1]), ca.cos(xr[1])) / DEG
    names = ['payload2_kg', 'l97_prop_kg', 'parking_altitude_km'] + \
        [f'{n}_end_s' for n, _, _ in END_TIMES] + \
        ['splash_lon_deg', 'splash_lat_deg', 'splash_coast_km', 'gto_apogee_km', 'takeoff_kg']
    report = [payload2, l97, (orbit1_radius - R_E) / 1e3] + [tf[n] for n, _, _ in END_TIMES] + \
        [wrap, geodetic_lat(xr[2]) / DEG, splash_km,
         (apogee_radius(R, VR, Vlam, Vdel) - R_E) / 1e3, X['boost'][0][6]]
    return nlp.problem(-payload2 / 1e3, report, names, splash=splash, X=X)


def point_from_solution(path):
    """Our solution (`ocp solve FILE --out DIR`, DIR/solution.json) as this NLP's variables."""
    d = json.load(open(path))
    P, p = d['phases'], d['parameters']
    w = [p['payload2'] / 1e3, p['l97_prop'] / 1e4, p['orbit1_radius'] / 1e6]
    w += [P[n]['t_end'] / 100 for n, _, _ in END_TIMES]
    w += nodes_and_knots(d, PHASES, nom_of)
    return np.array(w), d


def main():
    ap = argparse.ArgumentParser()
    ac.add_common_args(ap)
    ap.add_argument('--coast', required=True, help='our coast distance in a window (see above)')
    ap.add_argument('--max-iter', type=int, default=3000)
    ap.add_argument('--max-cpu', type=float, default=1e6, help="IPOPT's max_cpu_time per step [s]")
    a = ap.parse_args()
    ac.CHUNK = a.chunk
    t_start = time.perf_counter()
    tab = Tables(a.us76)
    coast = Coast(a.coast)
    res = {'mission': 'case1', 'hessian': a.hessian, 'chunk': ac.CHUNK, 'casadi': ca.__version__,
           'load_avg': open('/proc/loadavg').read().strip(), 'coast_window_deg': coast.window}
    if a.validate:
        res['validation'] = ac.validate(tab, a.sim, PHASES, lambda ph: rhs_of(tab, ph), nom_of)
        print(json.dumps(res['validation'], indent=1))
    t0 = time.perf_counter()
    prob = build(tab, coast, a.sim)
    res['t_build_graph'] = time.perf_counter() - t0
    res['nx'], res['ng'], res['rk4_steps'] = (int(prob['w'].numel()), int(prob['g'].numel()),
                                             prob['n_steps'])
    print(json.dumps({k: res[k] for k in ('nx', 'ng', 'rk4_steps', 't_build_graph')}), flush=True)
    if a.check_at:
        w, d = point_from_solution(a.check_at)
        chk, g = rows_at(prob, w)
        rep = {k: float(v) for k, v in zip(prob['report_names'], prob['report'](w))}
        res['check_at_ours'] = dict(chk, ours_payload2_kg=d['parameters']['payload2'],
                                    at_ours=rep, ours_outputs=d.get('outputs'))
        print(json.dumps(res['check_at_ours'], indent=1), flush=True)
    if a.no_solve:
        return
    caps = {'ipopt.max_iter': a.max_iter, 'ipopt.max_cpu_time': a.max_cpu}
    opts, x0 = start_and_options(a, prob, point_from_solution, res, caps)
    # case1.ocp's two steps: `preliminary` without the splash condition, `final` with it.
    res['steps'] = solve_steps(prob, opts, x0, [prob['splash']])
    tag = '_from_ours' if a.start_at else ''
    write_result(res, t_start, os.path.join(a.out, f'ariane_case1_{a.hessian}{tag}.json'))


if __name__ == '__main__':
    main()
