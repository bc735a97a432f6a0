"""Shared pieces of the Ariane 5 CasADi + IPOPT peers (ariane_single.py: the single-payload
study, issue 8; ariane_dual.py: the dual-payload cases, issue 9): the models `ascent` and
`ballistic` of stdlib/ariane5.ocp with the Earth of stdlib/earth.ocp (SI units, angles in rad),
our US 1976 atmosphere and the data tables as CasADi interpolants, the RK4 step in tau on the
scaled state with OUR step sequence (docs/integrators.md, src/transcribe/shooting.rs), and the
mission-independent NLP plumbing (variables and rows with bounds, our solution.json as a point,
the rows at a point by group, one IPOPT call with its statistics).

This module must not hold a mission: phases, grids, targets and costs are in the mission
scripts. See ariane_single.py for the modelling notes (atmosphere by cubic B-splines on the
50 m points, clamped linear tables, SX steps unrolled CHUNK at a time inside mapaccum loops).
"""
import json
import math
import os
import resource
import re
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
        self.raw_lnrho = ca.interpolant('lnrho', 'bspline', [h], np.log(a[:, 1]))
        self.raw_lnp = ca.interpolant('lnp', 'bspline', [h], np.log(a[:, 2]))
        self.raw_sound = ca.interpolant('sound', 'bspline', [h], a[:, 3])
        # Outside the table CasADi's B-spline gives 0; ours (src/builtins/us76.rs) continues
        # ln rho and ln p linearly with their end slopes and derives the sound speed from p and
        # rho: the same here (end slopes over the last 50 m), a scaled by sqrt(p / rho).
        self.h_range = (h[0], h[-1])
        d = lambda col, i, j: (col[j] - col[i]) / (h[j] - h[i])
        lr, lp = np.log(a[:, 1]), np.log(a[:, 2])
        self.slopes = {'lo': (d(lr, 0, 1), d(lp, 0, 1)), 'hi': (d(lr, -2, -1), d(lp, -2, -1))}

    def _outside(self, h):
        """(clamped h, distance beyond the lower end (<= 0), beyond the upper end (>= 0))."""
        lo, hi = self.h_range
        hc = ca.fmin(ca.fmax(h, lo), hi)
        return hc, ca.fmin(h - lo, 0), ca.fmax(h - hi, 0)

    def lnrho(self, h):
        hc, below, above = self._outside(h)
        return self.raw_lnrho(hc) + self.slopes['lo'][0] * below + self.slopes['hi'][0] * above

    def lnp(self, h):
        hc, below, above = self._outside(h)
        return self.raw_lnp(hc) + self.slopes['lo'][1] * below + self.slopes['hi'][1] * above

    def sound(self, h):
        hc, below, above = self._outside(h)
        lo, hi = self.slopes['lo'], self.slopes['hi']
        return self.raw_sound(hc) * ca.exp(0.5 * ((lo[1] - lo[0]) * below + (hi[1] - hi[0]) * above))

    def check(self):
        mid = self.atm_full[1::2]
        h = mid[:, 0]
        out = {}
        for name, f, ref in [('rho', lambda x: np.exp(self.raw_lnrho(x)), mid[:, 1]),
                             ('p', lambda x: np.exp(self.raw_lnp(x)), mid[:, 2]),
                             ('a', self.raw_sound, mid[:, 3])]:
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


NOM_BALLISTIC = np.array(list(NOM[:6]) + [1e4])


def rk4_step(f, name, nom=None):
    """One RK4 step in tau of the scaled state z = x / nom: inputs z, (tau, h, t0, T, tau_a,
    tau_b), u_a, u_b (the linear control law of the stretch, u(tau_a) = u_a, u(tau_b) = u_b).
    nom: the state nominals (default: the ballistic ones for 'reentry', else the ascent's)."""
    z = ca.SX.sym('z', 8)                    # 7 scaled states and tau
    c = ca.SX.sym('c', 6)
    ua, ub = ca.SX.sym('ua', 2), ca.SX.sym('ub', 2)
    h, t0, T, ta, tb = c[1], c[2], c[3], c[4], c[5]
    if nom is None:
        nom = NOM if name != 'reentry' else NOM_BALLISTIC
    nom = ca.DM(list(nom))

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



# ---- the grid: OUR step sequence ----------------------------------------------------------
def uniform(n):
    return list(np.linspace(0, 1, n + 1))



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
    max_step = min(b - a for a, b in zip(nodes, nodes[1:])) / ph.get('rk4_steps', 200)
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




# ---- the NLP: variables, rows, shooting ---------------------------------------------------
FIXED_U = ca.DM([90 * DEG, 90 * DEG])        # the vertical rise: pitch and yaw fixed at 90 deg


class Nlp:
    """Variables and rows as they are declared: MX symbols with bounds and starting values,
    rows with bounds and group names (the name without a trailing node number)."""

    def __init__(self):
        self.w, self.w0, self.wlb, self.wub = [], [], [], []
        self.g, self.glb, self.gub, self.gname = [], [], [], []
        self.n_steps = 0

    def var(self, name, n, lb, ub, x0):
        v = ca.MX.sym(name, n)
        self.w.append(v)
        self.wlb.extend(np.broadcast_to(lb, n))
        self.wub.extend(np.broadcast_to(ub, n))
        self.w0.extend(np.broadcast_to(x0, n))
        return v

    def con(self, name, e, lb, ub):
        self.g.append(e)
        n = e.numel()
        self.glb.extend(np.broadcast_to(lb, n))
        self.gub.extend(np.broadcast_to(ub, n))
        self.gname.extend([name] * n)
        return len(self.glb) - n

    def problem(self, f, report, report_names, **extra):
        d = dict(w=ca.vertcat(*self.w), g=ca.vertcat(*self.g), f=f, w0=np.array(self.w0),
                 wlb=np.array(self.wlb), wub=np.array(self.wub), glb=np.array(self.glb),
                 gub=np.array(self.gub), gname=self.gname, n_steps=self.n_steps,
                 report=ca.Function('report', [ca.vertcat(*self.w)], report),
                 report_names=report_names)
        d.update(extra)
        return d


def guess_csv(sim, name):
    """Our guess simulation of a phase (`ocp simulate FILE --out DIR`): the rows, the phase's
    guessed start and duration, and tau of each row."""
    csv = np.loadtxt(os.path.join(sim, name + '.csv'), delimiter=',', skiprows=1)
    t0, T = csv[0, 0], csv[-1, 0] - csv[0, 0]
    return csv, t0, T, (csv[:, 0] - t0) / T


def phase_variables(nlp, ph, sim, nom, m_bounds):
    """Node states (scaled by nom) and control knots of a phase, started from our guess."""
    name = ph['name']
    csv, _, _, tau_csv = guess_csv(sim, name)
    lb = [-np.inf] * 6 + [m_bounds[0] / nom[6]]
    ub = [np.inf] * 6 + [m_bounds[1] / nom[6]]
    Z = []
    for j, tau in enumerate(ph['nodes']):
        x0 = [np.interp(tau, tau_csv, csv[:, 1 + i]) / nom[i] for i in range(7)]
        Z.append(nlp.var(f'{name}_x{j}', 7, lb, ub, x0))
    U = []
    for k, tau in enumerate(knots_of(ph)):
        u0 = [np.interp(tau, tau_csv, csv[:, 8]), np.interp(tau, tau_csv, csv[:, 9])]
        U.append(nlp.var(f'{name}_u{k}', 2, [-90 * DEG, -180 * DEG], [90 * DEG, 180 * DEG], u0))
    return Z, U


def piece_law(piece, U, knots):
    """The linear control law of a stretch: (u_a, u_b, tau_a, tau_b); the fixed rise if None."""
    if piece is None:
        return FIXED_U, FIXED_U, 0.0, 1.0
    return U[piece], U[piece + 1], knots[piece], knots[piece + 1]


def shoot_phase(nlp, ph, tab, step, chunk, Z, U, t0, T, nom):
    """The defect rows of a phase (our step sequence through each interval); returns the
    states at the interior path points as (tau, x)."""
    name, nodes, knots = ph['name'], ph['nodes'], knots_of(ph)
    pts_states = []
    for j, (st, pts) in enumerate(stretches(ph, tab)):
        z = ca.vertcat(Z[j], nodes[j])
        for (ta, tb, n, piece) in st:
            ua, ub, ka, kb = piece_law(piece, U, knots)
            h = (tb - ta) / n
            z = advance(step, chunk, z, n, ca.vertcat(ta, h, t0, T, ka, kb), ua, ub)
            nlp.n_steps += n
            if any(abs(tb - p) < 1e-12 for p in pts):
                pts_states.append((tb, z[:7] * nom))
        nlp.con(f'{name}_defect{j}', z[:7] - Z[j + 1], 0, 0)
    return pts_states


def validate(tab, sim, phases, rhs_of, nom_of):
    """Integrate each phase from OUR simulated start with OUR simulated controls at the knots and
    compare the phase's end state with OUR simulated end (same guess, same grid)."""
    out = {}
    for ph in phases:
        name = ph['name']
        nom = nom_of(ph)
        step = rk4_step(rhs_of(ph), name, nom)
        csv, t0, T, tau_csv = guess_csv(sim, name)
        knots = knots_of(ph)
        U = [ca.DM([np.interp(k, tau_csv, csv[:, 8]), np.interp(k, tau_csv, csv[:, 9])])
             for k in knots]
        z = ca.DM(list(csv[0, 1:8] / nom) + [0.0])
        for st, _ in stretches(ph, tab):
            for (ta, tb, n, piece) in st:
                ua, ub, ka, kb = piece_law(piece, U, knots)
                h = (tb - ta) / n
                for _ in range(n):
                    z = step(z, ca.vertcat(ta, h, t0, T, ka, kb), ua, ub)
                    ta += h
        end = np.array(z[:7]).ravel() * nom
        ref = csv[-1, 1:8]
        out[name] = {'ours_end': ref.tolist(), 'casadi_end': end.tolist(),
                     'max_abs_diff_over_nominal': float(np.max(np.abs(end - ref) / nom))}
    return out


STATE_NAMES = ['R', 'lon', 'lat', 'VR', 'Vlam', 'Vdel', 'm']


def nodes_and_knots(d, phases, nom_of):
    """Our solution.json's node states (scaled) and control knots, in phase_variables' order."""
    w = []
    P = d['phases']
    for ph in phases:
        p = P[ph['name']]
        nom = nom_of(ph)
        assert np.allclose(p['nodes']['tau'], ph['nodes']), ph['name']
        for j in range(len(ph['nodes'])):
            w.extend(p['nodes']['states'][n][j] / nom[i] for i, n in enumerate(STATE_NAMES))
        if ph['n_ctrl']:
            k = p['control_knots']
            assert np.allclose(k['pitch']['tau'], knots_of(ph)), ph['name']
            for a, b in zip(k['pitch']['values'], k['yaw']['values']):
                w.extend([a, b])
    return w


def rows_at(prob, w):
    """This NLP's rows at the point w: the largest bound violation overall and by group."""
    assert w.size == prob['w'].numel(), (w.size, prob['w'].numel())
    G = ca.Function('G', [prob['w']], [prob['g']])
    g = np.array(G(w)).ravel()
    viol = np.maximum(prob['glb'] - g, 0) + np.maximum(g - prob['gub'], 0)
    groups = {}
    for name, v in zip(prob['gname'], viol):
        key = re.sub(r'\d+$', '', name)
        groups[key] = max(groups.get(key, 0.0), float(v))
    return {'max_violation': float(viol.max()), 'by_group': groups}, g


def solve(prob, opts, x0, lam_g0=None, lam_x0=None, relax=()):
    """One IPOPT call; `relax`: row indices left free (a step `without` them)."""
    glb, gub = prob['glb'].copy(), prob['gub'].copy()
    for i in relax:
        glb[i], gub[i] = -np.inf, np.inf
    S = ca.nlpsol('S', 'ipopt', {'x': prob['w'], 'f': prob['f'], 'g': prob['g']}, opts)
    args = dict(x0=x0, lbx=prob['wlb'], ubx=prob['wub'], lbg=glb, ubg=gub)
    if lam_g0 is not None:
        args.update(lam_g0=lam_g0, lam_x0=lam_x0)
    t0 = time.perf_counter()
    sol = S(**args)
    t_call = time.perf_counter() - t0
    st = S.stats()
    rep = {k: float(v) for k, v in zip(prob['report_names'], prob['report'](sol['x']))}
    rec = {'status': str(st.get('return_status')), 'success': bool(st.get('success')),
           'iters': int(st.get('iter_count', -1)),
           't_wall_total': float(st.get('t_wall_total', float('nan'))), 't_call': t_call,
           't_eval_by': {k: float(st.get('t_wall_' + k, 0.0)) for k in
                         ('nlp_f', 'nlp_g', 'nlp_grad_f', 'nlp_jac_g', 'nlp_hess_l')}}
    rec.update(rep)
    return sol, rec


def solve_steps(prob, opts, x0, relaxed_first):
    """The solve sequence: one step `solve`, or, with rows in relaxed_first, `preliminary`
    without them, then (if it succeeded) `final` with them, warm-started (primal and
    multipliers), as our solve steps do. Prints each step's record; returns the records."""
    steps = []
    sol, rec = solve(prob, opts, x0, relax=relaxed_first)
    rec['step'] = 'preliminary' if relaxed_first else 'solve'
    steps.append(rec)
    print(json.dumps(rec), flush=True)
    if relaxed_first and rec['success']:
        o2 = dict(opts, **{'ipopt.warm_start_init_point': 'yes'})
        sol, rec = solve(prob, o2, sol['x'], sol['lam_g'], sol['lam_x'])
        rec['step'] = 'final'
        steps.append(rec)
        print(json.dumps(rec), flush=True)
    return steps


def start_and_options(a, prob, point_from_solution, res, caps):
    """IPOPT's options (tol, print level 5, max_iter 3000, `caps` over them, L-BFGS if asked)
    and the starting point: our guess, or with --start-at our solution (mu_init 1e-6, small
    bound pushes, no multipliers). Notes the start in res."""
    opts = {'ipopt.print_level': 5, 'ipopt.tol': a.tol, 'ipopt.max_iter': 3000,
            'ipopt.sb': 'yes', 'record_time': True, 'print_time': False}
    opts.update(caps)
    if a.hessian == 'lbfgs':
        opts['ipopt.hessian_approximation'] = 'limited-memory'
    x0 = prob['w0']
    if a.start_at:
        x0 = point_from_solution(a.start_at)[0]
        opts.update({'ipopt.mu_init': 1e-6, 'ipopt.bound_push': 1e-9, 'ipopt.bound_frac': 1e-9})
        res['start'] = 'ours: ' + a.start_at
    else:
        res['start'] = 'our guess simulation: ' + a.sim
    return opts, x0


def write_result(res, t_start, path):
    """Adds wall and CPU time and peak memory of this process to res and writes it as JSON."""
    res['wall_total_s'] = time.perf_counter() - t_start
    ru = resource.getrusage(resource.RUSAGE_SELF)
    res['cpu_total_s'] = ru.ru_utime + ru.ru_stime
    res['peak_rss_mb'] = ru.ru_maxrss / 1024
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, 'w') as fh:
        json.dump(res, fh, indent=1)
    print(json.dumps({k: v for k, v in res.items() if k not in ('validation',)}, indent=1))


def add_common_args(ap):
    """The command-line options both Ariane peers take."""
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


# The phases that single_common.ocp and dual_gto_common.ocp declare alike: name, model
# arguments (boosters, core, upper), nodes, control intervals, end of the fixed rise (tau),
# path points per interval; and the reentry's nodes (close together at the atmospheric entry).
LOWER_STAGES = [
    dict(name='boost', model=(2, 1, 0), nodes=[0, 0.0388] + [k / 10 for k in range(1, 11)],
         n_ctrl=10, fixed_end=5 / 129, path_points=3, start=0.0, dur=129.0),
    dict(name='fairing', model=(0, 1, 0), nodes=uniform(4), n_ctrl=4, fixed_end=0.0,
         path_points=1),
    dict(name='core', model=(0, 1, 0), nodes=uniform(20), n_ctrl=20, fixed_end=0.0,
         path_points=2),
]
REENTRY_NODES = [0, 0.15, 0.3, 0.45, 0.6, 0.7, 0.8, 0.86, 0.9, 0.93, 0.96, 1]
