"""Ariane 5 single-payload problem (seed paper Table 6; models/ariane5/single_common.ocp) with
CasADi + IPOPT, multiple shooting on OUR grid, for the issue-8 bench (docs/performance.md,
"Ariane 5 single-payload"). Written in the style of ocp_common.py, but standalone: the problem
has five phases, a branch, two parameters, a fixed vertical rise and control grids that are not
the shooting grids, which ocp_common's Phase does not describe.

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
import re
import resource
import sys
import time

import casadi as ca
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
DEG = math.pi / 180

# ---- stdlib/earth.ocp ----------------------------------------------------------------------
mu_E, R_E, J2, Omega_E, g0 = 3.98602e14, 6378.135e3, 1.08263e-3, 7.29246e-5, 9.7983
wgs84_a, wgs84_f = 6378.137e3, 1 / 298.257223563


def geocentric_lat(phi):
    return math.atan2((1 - wgs84_f) ** 2 * math.sin(phi), math.cos(phi))


def ellipsoid_radius(d):
    return wgs84_a * (1 - wgs84_f) / ca.sqrt((1 - wgs84_f) ** 2 * ca.cos(d) ** 2 + ca.sin(d) ** 2)


def earth_rates(R, lat, VR, Vlam, Vdel):
    s2 = ca.sin(lat) ** 2
    gR = -mu_E / R ** 2 * (1 + 1.5 * J2 * (R_E / R) ** 2 * (1 - 3 * s2))
    gN = -3 * mu_E / R ** 2 * J2 * (R_E / R) ** 2 * ca.sin(lat) * ca.cos(lat)
    return [VR,
            Vlam / (R * ca.cos(lat)) - Omega_E,
            Vdel / R,
            (Vlam ** 2 + Vdel ** 2) / R + gR,
            Vlam * (Vdel * ca.tan(lat) - VR) / R,
            (-Vlam ** 2 * ca.tan(lat) - VR * Vdel) / R + gN]


# ---- stdlib/ariane5.ocp --------------------------------------------------------------------
h155_total, h155_dry, p230_total, p230_dry = 170000.0, 15000.0, 275000.0, 39000.0
l97_dry, l97_prop_max = 3800.0, 9300.0
h155_prop = h155_total - h155_dry
p230_isp, p230_exit_area, p230_sep_mass = 274.2648, 7.0, p230_dry + 22.3
h155_mdot = h155_prop / 570.0
h155_isp, h155_exit_area = 431.0, 2.43
h155_thrust_vac = h155_mdot * h155_isp * g0
l97_thrust_vac, l97_mdot, l97_exit_area = 28e3, l97_prop_max / 1020.0, 0.0
S_ref, area_castellini, area_core = 22.0, 37.51, 22.90
cN_alpha_boosters, cY_beta_boosters = 0.94 * 37.51 / 22.0, 4.3 * 37.51 / 22.0
cN_alpha_core = 2 * 22.90 / 22.0
eps_air = 1.0
heat_flux_max, azimuth_max = 1135.0, 91.5 * DEG
kourou_lat = geocentric_lat(5.239 * DEG)
kourou_lon = -52.768 * DEG
kourou_R = float(ellipsoid_radius(kourou_lat))
kourou_Vlam = Omega_E * kourou_R * math.cos(kourou_lat)


def h155_mass_at(t):
    return h155_total - h155_mdot * t


def liftoff_mass(payload, l97_prop):
    return h155_total + 2 * p230_total + l97_dry + payload + l97_prop


def read_csv(path):
    a = np.loadtxt(path, delimiter=',', skiprows=1)
    return a[:, 0], a[:, 1]


def clamped_linear(name, x, y):
    """`linear clamp`: flat continuation far outside (CasADi's linear interpolant extrapolates)."""
    x = np.concatenate([[x[0] - 1e6], x, [x[-1] + 1e6]])
    y = np.concatenate([[y[0]], y, [y[-1]]])
    return ca.interpolant(name, 'linear', [x], y)


class Tables:
    def __init__(self, us76_file):
        t, T = read_csv(os.path.join(ROOT, 'stdlib/data/p230_thrust_vacuum_kN.csv'))
        self.p230 = clamped_linear('p230', t, T * 1e3)
        self.p230_knots = t
        M, c = read_csv(os.path.join(ROOT, 'stdlib/data/cd0_vs_mach_castellini.csv'))
        self.cd0 = clamped_linear('cd0', M, c)
        a = np.loadtxt(us76_file, delimiter=',', skiprows=1)
        self.atm_full = a
        a = a[::2]                           # the 50 m points; the 25 m midpoints check them
        h = a[:, 0]
        self.lnrho = ca.interpolant('lnrho', 'bspline', [h], np.log(a[:, 1]))
        self.lnp = ca.interpolant('lnp', 'bspline', [h], np.log(a[:, 2]))
        self.sound = ca.interpolant('sound', 'bspline', [h], a[:, 3])

    def check(self):
        mid = self.atm_full[1::2]
        h = mid[:, 0]
        out = {}
        for name, f, ref in [('rho', lambda x: np.exp(self.lnrho(x)), mid[:, 1]),
                             ('p', lambda x: np.exp(self.lnp(x)), mid[:, 2]),
                             ('a', self.sound, mid[:, 3])]:
            v = np.array(f(ca.DM(h).T)).ravel()
            err = np.abs(v / ref - 1)
            i = int(np.argmax(err))
            sel = h <= 150e3
            out[name] = {'max_rel': float(err.max()), 'at_m': float(h[i]),
                         'max_rel_below_150km': float(err[sel].max()),
                         'p99_rel': float(np.percentile(err, 99))}
        return out


def ascent_rhs(tab, boosters, core, upper):
    """Model `ascent`: (t, x, u) -> (dx/dt, heat flux, azimuth)."""
    t = ca.SX.sym('t')
    x = ca.SX.sym('x', 7)
    u = ca.SX.sym('u', 2)
    R, lon, lat, VR, Vlam, Vdel, m = [x[i] for i in range(7)]
    pitch, yaw = u[0], u[1]
    alt = R - ellipsoid_radius(lat)
    rho = ca.exp(tab.lnrho(alt))
    pressure = ca.exp(tab.lnp(alt))
    va_e = Vlam - Omega_E * R * ca.cos(lat)
    v2 = VR ** 2 + va_e ** 2 + Vdel ** 2
    va = ca.sqrt(v2 + eps_air ** 2)
    mach = va / tab.sound(alt)
    q = 0.5 * rho * v2
    heat = 0.5 * rho * v2 * va
    azim = ca.atan2(Vlam, Vdel)
    xb_r, xb_e, xb_n = ca.sin(pitch), ca.cos(pitch) * ca.sin(yaw), ca.cos(pitch) * ca.cos(yaw)
    yb_e, yb_n = ca.cos(yaw), -ca.sin(yaw)
    zb_r, zb_e, zb_n = -ca.cos(pitch), ca.sin(pitch) * ca.sin(yaw), ca.sin(pitch) * ca.cos(yaw)
    v_b = va_e * yb_e + Vdel * yb_n
    w_b = VR * zb_r + va_e * zb_e + Vdel * zb_n
    area_ratio = area_castellini / S_ref if boosters > 0 else area_core / S_ref
    c_axial = tab.cd0(mach) * area_ratio
    cNa = cN_alpha_boosters if boosters > 0 else cN_alpha_core
    cYb = cY_beta_boosters if boosters > 0 else cN_alpha_core
    axial = q * S_ref * c_axial
    n_w = 0.5 * rho * S_ref * cNa * va
    s_v = 0.5 * rho * S_ref * cYb * va
    p230_vac = tab.p230(t) if boosters > 0 else 0.0
    thrust = (boosters * (p230_vac - p230_exit_area * pressure)
              + core * (h155_thrust_vac - h155_exit_area * pressure)
              + upper * (l97_thrust_vac - l97_exit_area * pressure))
    mdot = boosters * p230_vac / (p230_isp * g0) + core * h155_mdot + upper * l97_mdot
    f_r = ((thrust - axial) * xb_r - n_w * w_b * zb_r) / m
    f_e = ((thrust - axial) * xb_e - n_w * w_b * zb_e - s_v * v_b * yb_e) / m
    f_n = ((thrust - axial) * xb_n - n_w * w_b * zb_n - s_v * v_b * yb_n) / m
    e = earth_rates(R, lat, VR, Vlam, Vdel)
    dx = ca.vertcat(e[0], e[1], e[2], e[3] + f_r, e[4] + f_e, e[5] + f_n, -mdot)
    return ca.Function('ascent', [t, x, u], [dx, heat, azim])


def ballistic_rhs(tab, cd=1.0, area=S_ref):
    t = ca.SX.sym('t')
    x = ca.SX.sym('x', 7)
    u = ca.SX.sym('u', 2)                    # unused: one step signature for every phase
    R, lon, lat, VR, Vlam, Vdel, m = [x[i] for i in range(7)]
    alt = R - ellipsoid_radius(lat)
    rho = ca.exp(tab.lnrho(alt))
    va_e = Vlam - Omega_E * R * ca.cos(lat)
    v2 = VR ** 2 + va_e ** 2 + Vdel ** 2
    va = ca.sqrt(v2 + eps_air ** 2)
    heat = 0.5 * rho * v2 * va
    dpv = 0.5 * rho * cd * area * va / m
    e = earth_rates(R, lat, VR, Vlam, Vdel)
    dx = ca.vertcat(e[0], e[1], e[2], e[3] - dpv * VR, e[4] - dpv * va_e, e[5] - dpv * Vdel, 0)
    return ca.Function('ballistic', [t, x, u], [dx, heat, ca.atan2(Vlam, Vdel)])


NOM = np.array([6.4e6, 1, 1, 1e3, 7e3, 1e3, 1e5])      # ascent nominals (ballistic m: 1e4)


def rk4_step(f, name):
    """One RK4 step in tau of the scaled state z = x / nom: inputs z, (tau, h, t0, T, tau_a,
    tau_b), u_a, u_b (the linear control law of the stretch, u(tau_a) = u_a, u(tau_b) = u_b)."""
    z = ca.SX.sym('z', 8)                    # 7 scaled states and tau
    c = ca.SX.sym('c', 6)
    ua, ub = ca.SX.sym('ua', 2), ca.SX.sym('ub', 2)
    h, t0, T, ta, tb = c[1], c[2], c[3], c[4], c[5]
    nom = ca.DM(NOM if name != 'reentry' else list(NOM[:6]) + [1e4])

    def g(zz):
        tau = zz[7]
        u = ua + (ub - ua) * (tau - ta) / (tb - ta)
        dx = f(t0 + tau * T, zz[:7] * nom, u)[0]
        return ca.vertcat(T * dx / nom, 1)
    k1 = g(z)
    k2 = g(z + h / 2 * k1)
    k3 = g(z + h / 2 * k2)
    k4 = g(z + h * k3)
    return ca.Function('step_' + name, [z, c, ua, ub], [z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


CHUNK = 20


def chunk_of(step, K):
    """K steps unrolled in SX (same signature as one step; tau advances inside z)."""
    z = ca.SX.sym('z', 8)
    c, ua, ub = ca.SX.sym('c', 6), ca.SX.sym('ua', 2), ca.SX.sym('ub', 2)
    zz = z
    for _ in range(K):
        zz = step(zz, c, ua, ub)
    return ca.Function(step.name() + '_x%d' % K, [z, c, ua, ub], [zz])


def advance(step, chunk, z, n, c, ua, ub):
    """n steps from z: n // K chunks, then the remaining steps one by one (mapaccum loops)."""
    K = CHUNK
    for f, m in ((chunk, n // K), (step, n % K)):
        if m > 0:
            z = f.mapaccum(m)(z, ca.repmat(c, 1, m), ca.repmat(ua, 1, m), ca.repmat(ub, 1, m))[:, -1]
    return z


# ---- the grid (single_common.ocp) --------------------------------------------------------
def uniform(n):
    return list(np.linspace(0, 1, n + 1))


PHASES = [
    # name, model args, nodes, control knots (None: no controls), fixed-rise end tau, path points
    dict(name='boost', model=(2, 1, 0), nodes=[0, 0.0388] + [k / 10 for k in range(1, 11)],
         n_ctrl=10, fixed_end=5 / 129, path_points=3, start=0.0, dur=129.0),
    dict(name='fairing', model=(0, 1, 0), nodes=uniform(4), n_ctrl=4, fixed_end=0.0,
         path_points=1),
    dict(name='core', model=(0, 1, 0), nodes=uniform(20), n_ctrl=20, fixed_end=0.0,
         path_points=2),
    dict(name='burn', model=(0, 0, 1), nodes=uniform(10), n_ctrl=10, fixed_end=0.0,
         path_points=1),
    dict(name='reentry', model=None,
         nodes=[0, 0.15, 0.3, 0.45, 0.6, 0.7, 0.8, 0.86, 0.9, 0.93, 0.96, 1], n_ctrl=0,
         fixed_end=0.0, path_points=1),
]


def knots_of(ph):
    if ph['n_ctrl'] == 0:
        return []
    s0 = ph['fixed_end']
    return [s0 + k / ph['n_ctrl'] * (1 - s0) for k in range(ph['n_ctrl'] + 1)]


def stretches(ph, tab):
    """Per shooting interval: the list of (tau_a, tau_b, n_steps, piece) of our step rule,
    piece = None (fixed 90 deg) or the index k of the knot pair (k, k+1), and the taus of the
    interior path points (step ends)."""
    nodes = ph['nodes']
    max_step = min(b - a for a, b in zip(nodes, nodes[1:])) / 200
    knots = knots_of(ph)
    brk = set(knots) | ({ph['fixed_end']} if ph['fixed_end'] > 0 else set())
    if ph['name'] == 'boost':               # fixed start and duration: table knots at fixed tau
        brk |= {t / ph['dur'] for t in tab.p230_knots}
    out = []
    for a, b in zip(nodes, nodes[1:]):
        pts = [a + (b - a) * k / ph['path_points'] for k in range(1, ph['path_points'])]
        ends = sorted({a, b} | {x for x in brk if a < x < b} | set(pts))
        st = []
        for ta, tb in zip(ends, ends[1:]):
            n = max(1, math.ceil((tb - ta) / max_step - 1e-9))
            mid = 0.5 * (ta + tb)
            if not knots or mid < ph['fixed_end']:
                piece = None
            else:
                piece = min(max(k for k in range(len(knots) - 1) if knots[k] <= mid),
                            len(knots) - 2)
            st.append((ta, tb, n, piece))
        out.append((st, pts))
    return out


def build(tab, mission, sim):
    """The NLP as MX: variables, bounds, guess, constraints with bounds, objective."""
    w, w0, wlb, wub = [], [], [], []
    g, glb, gub, gname = [], [], [], []

    def var(name, n, lb, ub, x0):
        v = ca.MX.sym(name, n)
        w.append(v)
        wlb.extend(np.broadcast_to(lb, n))
        wub.extend(np.broadcast_to(ub, n))
        w0.extend(np.broadcast_to(x0, n))
        return v

    def con(name, e, lb, ub):
        g.append(e)
        n = e.numel()
        glb.extend(np.broadcast_to(lb, n))
        gub.extend(np.broadcast_to(ub, n))
        gname.extend([name] * n)

    payload = var('payload', 1, 0, 3, 1.5) * 1e4
    l97 = var('l97', 1, 0, l97_prop_max / 1e4, 0.93) * 1e4
    tf_fair = var('tf_fairing', 1, 1.30, 3.00, 1.50) * 100
    tf_burn = var('tf_burn', 1, 5.68, 20.0, (568 + 1020) / 100) * 100
    tf_re = var('tf_reentry', 1, 5.68, 100.0, 17.50) * 100
    times = {'boost': (0.0, 129.0), 'fairing': (129.0, tf_fair - 129.0),
             'core': (tf_fair, 568.0 - tf_fair), 'burn': (568.0, tf_burn - 568.0),
             'reentry': (568.0, tf_re - 568.0)}
    guess_times = {'boost': (0, 129), 'fairing': (129, 21), 'core': (150, 418),
                   'burn': (568, 1020), 'reentry': (568, 1182)}
    X, info = {}, {}
    n_steps_total = 0
    for ph in PHASES:
        name = ph['name']
        nom = NOM if name != 'reentry' else np.array(list(NOM[:6]) + [1e4])
        f = ascent_rhs(tab, *ph['model']) if ph['model'] else ballistic_rhs(tab)
        step = rk4_step(f, name)
        chunk = chunk_of(step, CHUNK)
        csv = np.loadtxt(os.path.join(sim, name + '.csv'), delimiter=',', skiprows=1)
        g0t, gT = guess_times[name]
        tau_csv = (csv[:, 0] - g0t) / gT
        nodes = ph['nodes']
        mlo = 1000.0 if name != 'reentry' else 1.0
        lb = [-np.inf] * 6 + [mlo / nom[6]]
        ub = [np.inf] * 6 + [800000.0 / nom[6]]
        Z = []
        for j, tau in enumerate(nodes):
            x0 = [np.interp(tau, tau_csv, csv[:, 1 + i]) / nom[i] for i in range(7)]
            Z.append(var(f'{name}_x{j}', 7, lb, ub, x0))
        knots = knots_of(ph)
        U = []
        for k, tau in enumerate(knots):
            u0 = [np.interp(tau, tau_csv, csv[:, 8]), np.interp(tau, tau_csv, csv[:, 9])]
            U.append(var(f'{name}_u{k}', 2, [-90 * DEG, -180 * DEG], [90 * DEG, 180 * DEG], u0))
        t0, T = times[name]
        fixed_u = ca.DM([90 * DEG, 90 * DEG])
        pts_states = []
        for j, (st, pts) in enumerate(stretches(ph, tab)):
            z = ca.vertcat(Z[j], nodes[j])
            for (ta, tb, n, piece) in st:
                if piece is None:
                    ua, ub, ka, kb = fixed_u, fixed_u, 0.0, 1.0
                else:
                    ua, ub, ka, kb = U[piece], U[piece + 1], knots[piece], knots[piece + 1]
                h = (tb - ta) / n
                c = ca.vertcat(ta, h, t0, T, ka, kb)
                z = advance(step, chunk, z, n, c, ua, ub)
                n_steps_total += n
                if any(abs(tb - p) < 1e-12 for p in pts):
                    pts_states.append((tb, z[:7] * nom))
            con(f'{name}_defect{j}', z[:7] - Z[j + 1], 0, 0)
        # path constraints at the nodes and the interior points (states only: azimuth, heat flux)
        path_x = [(tau, Z[j] * nom) for j, tau in enumerate(nodes)] + pts_states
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
        splash = (len(glb), lon_targets[mission] * DEG)
        con('splash', xr[1], lon_targets[mission] * DEG, lon_targets[mission] * DEG)
    report = ca.Function('report', [ca.vertcat(*w)],
                         [payload, l97, tf_fair, tf_burn, tf_re, xr[1] / DEG, X['boost'][0][6]])
    return dict(w=ca.vertcat(*w), g=ca.vertcat(*g), f=-payload / 1e4, w0=np.array(w0),
                wlb=np.array(wlb), wub=np.array(wub), glb=np.array(glb), gub=np.array(gub),
                gname=gname, splash=splash, report=report, n_steps=n_steps_total, X=X)


def validate(tab, sim):
    """Integrate each phase from OUR simulated start with OUR simulated controls at the knots and
    compare the phase's end state with OUR simulated end (same guess, same grid)."""
    guess_times = {'boost': (0, 129), 'fairing': (129, 21), 'core': (150, 418),
                   'burn': (568, 1020), 'reentry': (568, 1182)}
    out = {}
    for ph in PHASES:
        name = ph['name']
        nom = NOM if name != 'reentry' else np.array(list(NOM[:6]) + [1e4])
        f = ascent_rhs(tab, *ph['model']) if ph['model'] else ballistic_rhs(tab)
        step = rk4_step(f, name)
        csv = np.loadtxt(os.path.join(sim, name + '.csv'), delimiter=',', skiprows=1)
        t0, T = guess_times[name]
        tau_csv = (csv[:, 0] - t0) / T
        knots = knots_of(ph)
        U = [ca.DM([np.interp(k, tau_csv, csv[:, 8]), np.interp(k, tau_csv, csv[:, 9])])
             for k in knots]
        z = ca.DM(list(csv[0, 1:8] / nom) + [0.0])
        for j, (st, _) in enumerate(stretches(ph, tab)):
            for (ta, tb, n, piece) in st:
                if piece is None:
                    ua, ub, ka, kb = ca.DM([90 * DEG] * 2), ca.DM([90 * DEG] * 2), 0.0, 1.0
                else:
                    ua, ub, ka, kb = U[piece], U[piece + 1], knots[piece], knots[piece + 1]
                h = (tb - ta) / n
                for _ in range(n):
                    z = step(z, ca.vertcat(ta, h, t0, T, ka, kb), ua, ub)
                    ta += h
        end = np.array(z[:7]).ravel() * nom
        ref = csv[-1, 1:8]
        out[name] = {'ours_end': ref.tolist(), 'casadi_end': end.tolist(),
                     'max_abs_diff_over_nominal': float(np.max(np.abs(end - ref) / nom))}
    return out


def point_from_solution(path):
    """Our solution (`ocp solve FILE --out DIR`, DIR/solution.json) as this NLP's variables."""
    d = json.load(open(path))
    P = d['phases']
    w = [d['parameters']['payload'] / 1e4, d['parameters']['l97_prop'] / 1e4,
         P['fairing']['t_end'] / 100, P['burn']['t_end'] / 100, P['reentry']['t_end'] / 100]
    names = ['R', 'lon', 'lat', 'VR', 'Vlam', 'Vdel', 'm']
    for ph in PHASES:
        p = P[ph['name']]
        nom = NOM if ph['name'] != 'reentry' else np.array(list(NOM[:6]) + [1e4])
        assert np.allclose(p['nodes']['tau'], ph['nodes']), ph['name']
        for j in range(len(ph['nodes'])):
            w.extend(p['nodes']['states'][n][j] / nom[i] for i, n in enumerate(names))
        if ph['n_ctrl']:
            k = p['control_knots']
            assert np.allclose(k['pitch']['tau'], knots_of(ph)), ph['name']
            for a, b in zip(k['pitch']['values'], k['yaw']['values']):
                w.extend([a, b])
    return np.array(w), d


def check_at(prob, path):
    """Both sides at a common point: this NLP's constraints at OUR optimum, by row group."""
    w, d = point_from_solution(path)
    assert w.size == prob['w'].numel()
    G = ca.Function('G', [prob['w']], [prob['g']])
    g = np.array(G(w)).ravel()
    viol = np.maximum(prob['glb'] - g, 0) + np.maximum(g - prob['gub'], 0)
    groups = {}
    for name, v in zip(prob['gname'], viol):
        key = re.sub(r'\d+$', '', name)
        groups[key] = max(groups.get(key, 0.0), float(v))
    return {'ours_payload_kg': d['parameters']['payload'], 'max_violation': float(viol.max()),
            'by_group': groups}


def solve(prob, opts, x0, lam_g0=None, lam_x0=None, with_splash=True):
    glb, gub = prob['glb'].copy(), prob['gub'].copy()
    if not with_splash and prob['splash'] is not None:
        i = prob['splash'][0]
        glb[i], gub[i] = -np.inf, np.inf
    S = ca.nlpsol('S', 'ipopt', {'x': prob['w'], 'f': prob['f'], 'g': prob['g']}, opts)
    args = dict(x0=x0, lbx=prob['wlb'], ubx=prob['wub'], lbg=glb, ubg=gub)
    if lam_g0 is not None:
        args.update(lam_g0=lam_g0, lam_x0=lam_x0)
    t0 = time.perf_counter()
    sol = S(**args)
    t_call = time.perf_counter() - t0
    st = S.stats()
    rep = [float(v) for v in prob['report'](sol['x'])]
    return sol, {'status': str(st.get('return_status')), 'success': bool(st.get('success')),
                 'iters': int(st.get('iter_count', -1)),
                 't_wall_total': float(st.get('t_wall_total', float('nan'))), 't_call': t_call,
                 't_eval_by': {k: float(st.get('t_wall_' + k, 0.0)) for k in
                               ('nlp_f', 'nlp_g', 'nlp_grad_f', 'nlp_jac_g', 'nlp_hess_l')},
                 'payload_kg': rep[0], 'l97_prop_kg': rep[1], 'fairing_end_s': rep[2],
                 'burn_end_s': rep[3], 'reentry_end_s': rep[4], 'splash_lon_deg_unwrapped': rep[5],
                 'takeoff_kg': rep[6]}


def main():
    global CHUNK
    ap = argparse.ArgumentParser()
    ap.add_argument('--mission', default='single_free')
    ap.add_argument('--us76', required=True)
    ap.add_argument('--sim', required=True)
    ap.add_argument('--hessian', default='exact', choices=['exact', 'lbfgs'])
    ap.add_argument('--tol', type=float, default=1e-8)
    ap.add_argument('--validate', action='store_true')
    ap.add_argument('--check-at', help="our solution.json: evaluate this NLP's rows there")
    ap.add_argument('--no-solve', action='store_true')
    ap.add_argument('--start-at', help='our solution.json as the starting point (not our guess); '
                    'IPOPT with mu_init 1e-6 and small bound pushes, no multipliers')
    ap.add_argument('--chunk', type=int, default=20,
                    help='RK4 steps unrolled in SX per mapaccum iteration')
    ap.add_argument('--out', default=os.path.join(HERE, 'results'))
    a = ap.parse_args()
    CHUNK = a.chunk
    t_start = time.perf_counter()
    tab = Tables(a.us76)
    res = {'mission': a.mission, 'hessian': a.hessian, 'chunk': CHUNK, 'casadi': ca.__version__,
           'load_avg': open('/proc/loadavg').read().strip()}
    if a.validate:
        res['atmosphere_check'] = tab.check()
        res['validation'] = validate(tab, a.sim)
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
    opts = {'ipopt.print_level': 5, 'ipopt.tol': a.tol, 'ipopt.max_iter': 3000,
            'ipopt.sb': 'yes', 'record_time': True, 'print_time': False}
    if a.hessian == 'lbfgs':
        opts['ipopt.hessian_approximation'] = 'limited-memory'
    steps = []
    x0 = prob['w0']
    if a.start_at:
        x0 = point_from_solution(a.start_at)[0]
        opts.update({'ipopt.mu_init': 1e-6, 'ipopt.bound_push': 1e-9, 'ipopt.bound_frac': 1e-9})
        res['start'] = 'ours: ' + a.start_at
    else:
        res['start'] = 'our guess simulation: ' + a.sim
    # From our guess, single_a ... d first solve without the splash row (our `preliminary`);
    # from our optimum, which satisfies it, directly with it.
    two_step = prob['splash'] is not None and not a.start_at
    sol, rec = solve(prob, opts, x0, with_splash=not two_step)
    rec['step'] = 'preliminary' if two_step else 'solve'
    steps.append(rec)
    print(json.dumps(rec), flush=True)
    if two_step:
        o2 = dict(opts, **{'ipopt.warm_start_init_point': 'yes'})
        sol, rec = solve(prob, o2, sol['x'], sol['lam_g'], sol['lam_x'])
        rec['step'] = 'final'
        steps.append(rec)
        print(json.dumps(rec), flush=True)
    res['steps'] = steps
    res['wall_total_s'] = time.perf_counter() - t_start
    ru = resource.getrusage(resource.RUSAGE_SELF)
    res['cpu_total_s'] = ru.ru_utime + ru.ru_stime
    res['peak_rss_mb'] = ru.ru_maxrss / 1024
    os.makedirs(a.out, exist_ok=True)
    tag = '_from_ours' if a.start_at else ''
    fn = os.path.join(a.out, f'ariane_{a.mission}_{a.hessian}{tag}.json')
    with open(fn, 'w') as fh:
        json.dump(res, fh, indent=1)
    print(json.dumps({k: v for k, v in res.items() if k not in ('validation',)}, indent=1))


if __name__ == '__main__':
    main()
