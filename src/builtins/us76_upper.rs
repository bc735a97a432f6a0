//! The U.S. Standard Atmosphere 1976 above 86 km: kinetic temperature (closed forms, §1.2.6 of the
//! Standard) and the number densities of N2, O, O2, Ar, He and H from the Standard's diffusion
//! equations (§1.3), integrated once into C2 splines of ln p and ln ρ in geometric altitude.
//!
//! Integration: y_i = ln n_i obeys dy_i/dZ = −T'/T − f_i(Z, n) (the Standard's eqs. 32–35 written
//! as an ODE system), solved by classical RK4 with 25 m steps from 86 km to 1000 km; branch
//! decisions (M = M0 below 100 km, eddy diffusion below 115 km) take the step's midpoint so that
//! no step straddles a switch. Hydrogen (150–1000 km, eq. 39) follows by trapezoidal quadrature
//! on the same steps. Knots every 250 m carry ln p = ln(N k T) and ln ρ = ln(Σ n_i M_i / N_A);
//! both are shifted by a constant so that they meet the layer equations exactly at 86 km (the
//! Standard's Table 9 composition gives p 3.6e-4 below, and ρ 1e-5 above, the layer equations).
//!
//! Knows nothing of the layer equations below 86 km beyond the junction values it is given.

use super::spline::{EndCondition, Jet, UniformSpline};

const G0: f64 = super::us76::G0;
const GAS_CONSTANT: f64 = super::us76::GAS_CONSTANT;
const R0: f64 = super::us76::R0;
/// Boltzmann constant as the Standard defines it [J/K].
const BOLTZMANN: f64 = 1.380622e-23;
/// Avogadro constant as the Standard defines it [1/kmol].
const AVOGADRO: f64 = 6.022169e26;

const Z7: f64 = 86_000.0;
const Z8: f64 = 91_000.0;
const Z9: f64 = 110_000.0;
const Z10: f64 = 120_000.0;
const Z_MIXING_END: f64 = 100_000.0;
const Z_EDDY: f64 = 95_000.0;
const Z_EDDY_END: f64 = 115_000.0;
const Z_HYDROGEN: f64 = 150_000.0;
const Z_HYDROGEN_REFERENCE: f64 = 500_000.0;
const Z_TOP: f64 = 1_000_000.0;
const T9: f64 = 240.0;
const GRADIENT_9: f64 = 0.012;
const T10: f64 = 360.0;
const T_INFINITY: f64 = 1000.0;
const LAMBDA: f64 = 1.875e-5;

/// Species order: N2, O, O2, Ar, He (integrated), then H.
const N_HEAVY: usize = 5;
const MOLAR_MASS: [f64; 6] = [28.0134, 15.9994, 31.9988, 39.948, 4.0026, 1.00797];
/// Number densities at 86 km (Table 9) [1/m³].
const DENSITY_86: [f64; N_HEAVY] = [1.129794e20, 8.6e16, 3.030898e19, 1.351400e18, 7.5817e14];
/// Thermal-diffusion factors α_i.
const THERMAL_DIFFUSION: [f64; 6] = [0.0, 0.0, 0.0, 0.0, -0.40, -0.25];
/// Molecular diffusion D_i = a_i / n · (T/273.15)^b_i for O, O2, Ar, He, H (index − 1).
const DIFFUSION_A: [f64; 5] = [6.986e20, 4.863e20, 4.487e20, 1.700e21, 3.305e21];
const DIFFUSION_B: [f64; 5] = [0.750, 0.750, 0.870, 0.691, 0.500];
/// Vertical-flux terms v_i/(D_i + K) = Q (Z − U)² exp(−W (Z − U)³) for O, O2, Ar, He, in metres.
const FLUX_Q: [f64; 4] = [-5.809644e-13, 1.366212e-13, 9.434079e-14, -2.457369e-13];
const FLUX_U: [f64; 4] = [56_903.11, 86_000.0, 86_000.0, 86_000.0];
const FLUX_W: [f64; 4] = [2.706240e-14, 8.333333e-14, 8.333333e-14, 6.666667e-13];
/// Extra flux term for O below 97 km: q (u − Z)² exp(−w (u − Z)³).
const FLUX_O_Q: f64 = -3.416248e-12;
const FLUX_O_U: f64 = 97_000.0;
const FLUX_O_W: f64 = 5.008765e-13;
/// Hydrogen: density at 500 km [1/m³] and escape flux [1/(m² s)].
const HYDROGEN_500: f64 = 8.0e10;
const HYDROGEN_FLUX: f64 = 7.2e11;

const STEP: f64 = 25.0;
const STEPS_PER_KNOT: usize = 10;

/// The Standard's kinetic temperature above 86 km, with the ellipse constants derived from T7
/// and the exact conditions at 91 and 110 km (zero slope at 91 km; 240 K with 12 K/km at 110 km),
/// so that T is C1 at 91, 110 and 120 km.
#[derive(Clone, Copy, Debug)]
pub(super) struct TemperatureProfile {
    t7: f64,
    /// T_c [K], A [K] and the squared semi-axis a² [m²] of eq. 27.
    ellipse_center: f64,
    ellipse_amplitude: f64,
    ellipse_axis_squared: f64,
}

impl TemperatureProfile {
    pub(super) fn new(t7: f64) -> Self {
        let rise = T9 - t7;
        let span = Z9 - Z8;
        // From T(110) = T9 and T'(110) = L_K9: s = sqrt(1 − span²/a²) at 110 km.
        let s = rise / (GRADIENT_9 * span - rise);
        let amplitude = rise / (s - 1.0);
        TemperatureProfile {
            t7,
            ellipse_center: t7 - amplitude,
            ellipse_amplitude: amplitude,
            ellipse_axis_squared: span * span / (1.0 - s * s),
        }
    }

    #[cfg(test)]
    /// (T_c, A, a) of eq. 27 as derived here, for comparison with the printed constants.
    pub(super) fn ellipse_constants(&self) -> (f64, f64, f64) {
        (
            self.ellipse_center,
            self.ellipse_amplitude,
            self.ellipse_axis_squared.sqrt(),
        )
    }

    /// T [K] and its derivatives in Z [m], for Z ≥ 86 km.
    pub(super) fn eval(&self, z: f64) -> Jet {
        if z < Z8 {
            Jet {
                value: self.t7,
                d1: 0.0,
                d2: 0.0,
            }
        } else if z < Z9 {
            let offset = z - Z8;
            let s = (1.0 - offset * offset / self.ellipse_axis_squared).sqrt();
            let amplitude = self.ellipse_amplitude;
            Jet {
                value: self.ellipse_center + amplitude * s,
                d1: -amplitude * offset / (self.ellipse_axis_squared * s),
                d2: -amplitude / (self.ellipse_axis_squared * s * s * s),
            }
        } else if z < Z10 {
            Jet {
                value: T9 + GRADIENT_9 * (z - Z9),
                d1: GRADIENT_9,
                d2: 0.0,
            }
        } else {
            // ξ = (Z − Z10)(r0 + Z10)/(r0 + Z), ξ' = ((r0 + Z10)/(r0 + Z))², ξ'' = −2 ξ'/(r0 + Z).
            let radius = R0 + z;
            let xi = (z - Z10) * (R0 + Z10) / radius;
            let dxi = ((R0 + Z10) / radius).powi(2);
            let d2xi = -2.0 * dxi / radius;
            let decay = (T_INFINITY - T10) * (-LAMBDA * xi).exp();
            Jet {
                value: T_INFINITY - decay,
                d1: LAMBDA * dxi * decay,
                d2: LAMBDA * decay * (d2xi - LAMBDA * dxi * dxi),
            }
        }
    }
}

/// ln p and ln ρ splines above 86 km and the temperature law.
pub(super) struct UpperAtmosphere {
    temperature: TemperatureProfile,
    log_pressure: UniformSpline,
    log_density: UniformSpline,
    /// ∫ g M_H/(R* T) dZ from 150 to 500 km, and the flux integral of eq. 39 over the same range
    /// [1/m³]: the Standard prints 0.40463343 and 9.8776951e10 (checked in the tests).
    pub(super) hydrogen_tau_integral: f64,
    pub(super) hydrogen_flux_integral: f64,
}

fn gravity(z: f64) -> f64 {
    G0 * (R0 / (R0 + z)).powi(2)
}

fn eddy_diffusion(z: f64) -> f64 {
    if z < Z_EDDY {
        120.0
    } else if z < Z_EDDY_END {
        let offset = z - Z_EDDY;
        120.0 * (1.0 - 4.0e8 / (4.0e8 - offset * offset)).exp()
    } else {
        0.0
    }
}

fn flux_term(species: usize, z: f64) -> f64 {
    let offset = z - FLUX_U[species - 1];
    let mut term =
        FLUX_Q[species - 1] * offset * offset * (-FLUX_W[species - 1] * offset.powi(3)).exp();
    if species == 1 && z < FLUX_O_U {
        let offset = FLUX_O_U - z;
        term += FLUX_O_Q * offset * offset * (-FLUX_O_W * offset.powi(3)).exp();
    }
    term
}

/// dy/dZ for y = ln n of the five heavy species at altitude z; `branch_z` decides the
/// piecewise definitions (the midpoint of the current step).
fn heavy_rates(
    z: f64,
    branch_z: f64,
    temperature: &TemperatureProfile,
    y: &[f64; N_HEAVY],
) -> [f64; N_HEAVY] {
    let t = temperature.eval(z);
    let g = gravity(z);
    let eddy = eddy_diffusion(z);
    let n: [f64; N_HEAVY] = std::array::from_fn(|i| y[i].exp());
    let mixed = branch_z < Z_MIXING_END;
    let buoyancy = g / (GAS_CONSTANT * t.value);
    let mut rates = [0.0; N_HEAVY];
    let nitrogen_mass = if mixed {
        super::us76::M0
    } else {
        MOLAR_MASS[0]
    };
    rates[0] = -t.d1 / t.value - nitrogen_mass * buoyancy;
    for species in 1..N_HEAVY {
        // The gases whose number density enters D_i and the mean molar mass M (eq. 34).
        let n_background = if species <= 2 { 1 } else { 3 };
        let background: f64 = n[..n_background].iter().sum();
        let mean_mass = if mixed {
            super::us76::M0
        } else {
            n[..n_background]
                .iter()
                .zip(MOLAR_MASS)
                .map(|(ni, mi)| ni * mi)
                .sum::<f64>()
                / background
        };
        let alpha = THERMAL_DIFFUSION[species];
        let mass = MOLAR_MASS[species];
        let thermal = alpha * GAS_CONSTANT * t.d1 / g;
        let f = if branch_z < Z_EDDY_END {
            let diffusion = DIFFUSION_A[species - 1] / background
                * (t.value / 273.15).powf(DIFFUSION_B[species - 1]);
            buoyancy * (diffusion * (mass + thermal) + mean_mass * eddy) / (diffusion + eddy)
        } else {
            buoyancy * (mass + thermal)
        };
        rates[species] = -t.d1 / t.value - f - flux_term(species, z);
    }
    rates
}

impl UpperAtmosphere {
    /// Integrates the diffusion equations; `t7`, `log_pressure_86` and `log_density_86` are the
    /// layer equations' kinetic temperature, ln p and ln ρ at 86 km.
    pub(super) fn integrate(t7: f64, log_pressure_86: f64, log_density_86: f64) -> Self {
        let temperature = TemperatureProfile::new(t7);
        let n_steps = ((Z_TOP - Z7) / STEP).round() as usize;
        let n_knots = n_steps / STEPS_PER_KNOT + 1;
        let mut y: [f64; N_HEAVY] = std::array::from_fn(|i| DENSITY_86[i].ln());
        // Heavy species at every knot; hydrogen's running integrals (from 150 km) at every knot.
        let mut knot_heavy = Vec::with_capacity(n_knots);
        let mut knot_tau = Vec::with_capacity(n_knots);
        let mut knot_flux = Vec::with_capacity(n_knots);
        knot_heavy.push(y);
        knot_tau.push(0.0);
        knot_flux.push(0.0);
        let t500 = temperature.eval(Z_HYDROGEN_REFERENCE).value;
        let hydrogen_alpha = THERMAL_DIFFUSION[5];
        // Integrands of τ and of the (unnormalised) flux integral at altitude z.
        let hydrogen_integrands = |z: f64, y: &[f64; N_HEAVY], tau: f64| {
            let t = temperature.eval(z).value;
            let tau_rate = gravity(z) * MOLAR_MASS[5] / (GAS_CONSTANT * t);
            let background: f64 = y.iter().map(|yi| yi.exp()).sum();
            let diffusion = DIFFUSION_A[4] / background * (t / 273.15).powf(DIFFUSION_B[4]);
            let flux_rate =
                HYDROGEN_FLUX / diffusion * (t / t500).powf(1.0 + hydrogen_alpha) * tau.exp();
            (tau_rate, flux_rate)
        };
        let (mut tau, mut flux_integral) = (0.0, 0.0);
        for step in 0..n_steps {
            let z = Z7 + STEP * step as f64;
            let branch_z = z + 0.5 * STEP;
            let k1 = heavy_rates(z, branch_z, &temperature, &y);
            let y2 = std::array::from_fn(|i| y[i] + 0.5 * STEP * k1[i]);
            let k2 = heavy_rates(z + 0.5 * STEP, branch_z, &temperature, &y2);
            let y3 = std::array::from_fn(|i| y[i] + 0.5 * STEP * k2[i]);
            let k3 = heavy_rates(z + 0.5 * STEP, branch_z, &temperature, &y3);
            let y4 = std::array::from_fn(|i| y[i] + STEP * k3[i]);
            let k4 = heavy_rates(z + STEP, branch_z, &temperature, &y4);
            let y_next: [f64; N_HEAVY] = std::array::from_fn(|i| {
                y[i] + STEP / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
            if branch_z > Z_HYDROGEN {
                // Trapezoid for τ, then for the flux integrand (which needs τ at both ends).
                let (tau_rate_0, _) = hydrogen_integrands(z, &y, tau);
                let (tau_rate_1, _) = hydrogen_integrands(z + STEP, &y_next, tau);
                let tau_next = tau + 0.5 * STEP * (tau_rate_0 + tau_rate_1);
                let (_, flux_0) = hydrogen_integrands(z, &y, tau);
                let (_, flux_1) = hydrogen_integrands(z + STEP, &y_next, tau_next);
                if branch_z < Z_HYDROGEN_REFERENCE {
                    flux_integral += 0.5 * STEP * (flux_0 + flux_1);
                }
                tau = tau_next;
            }
            y = y_next;
            if (step + 1).is_multiple_of(STEPS_PER_KNOT) {
                knot_heavy.push(y);
                knot_tau.push(tau);
                knot_flux.push(flux_integral);
            }
        }
        let knot_altitude = |k: usize| Z7 + STEP * (k * STEPS_PER_KNOT) as f64;
        let reference_knot =
            ((Z_HYDROGEN_REFERENCE - Z7) / (STEP * STEPS_PER_KNOT as f64)).round() as usize;
        let tau_500 = knot_tau[reference_knot];
        // Eq. 39 normalised: the flux integrand carried exp(τ(z)); the Standard's carries exp(τ(z) − τ(500)).
        let flux_500 = knot_flux[reference_knot] * (-tau_500).exp();
        let mut log_pressure = Vec::with_capacity(n_knots);
        let mut log_density = Vec::with_capacity(n_knots);
        for k in 0..n_knots {
            let z = knot_altitude(k);
            let t = temperature.eval(z).value;
            let hydrogen = if z < Z_HYDROGEN {
                0.0
            } else {
                let remaining_flux = if z < Z_HYDROGEN_REFERENCE {
                    flux_500 - knot_flux[k] * (-tau_500).exp()
                } else {
                    0.0
                };
                (HYDROGEN_500 + remaining_flux)
                    * (t500 / t).powf(1.0 + hydrogen_alpha)
                    * (tau_500 - knot_tau[k]).exp()
            };
            let heavy: [f64; N_HEAVY] = std::array::from_fn(|i| knot_heavy[k][i].exp());
            let total = heavy.iter().sum::<f64>() + hydrogen;
            let mass = heavy
                .iter()
                .zip(MOLAR_MASS)
                .map(|(ni, mi)| ni * mi)
                .sum::<f64>()
                + hydrogen * MOLAR_MASS[5];
            log_pressure.push((total * BOLTZMANN * t).ln());
            log_density.push((mass / AVOGADRO).ln());
        }
        let pressure_shift = log_pressure_86 - log_pressure[0];
        let density_shift = log_density_86 - log_density[0];
        for value in log_pressure.iter_mut() {
            *value += pressure_shift;
        }
        for value in log_density.iter_mut() {
            *value += density_shift;
        }
        let knot_step = STEP * STEPS_PER_KNOT as f64;
        UpperAtmosphere {
            temperature,
            log_pressure: UniformSpline::new(
                Z7,
                knot_step,
                log_pressure,
                EndCondition::Natural,
                EndCondition::Natural,
            ),
            log_density: UniformSpline::new(
                Z7,
                knot_step,
                log_density,
                EndCondition::Natural,
                EndCondition::Natural,
            ),
            hydrogen_tau_integral: tau_500,
            hydrogen_flux_integral: flux_500,
        }
    }

    pub(super) fn temperature(&self, z: f64) -> Jet {
        self.temperature.eval(z)
    }

    pub(super) fn log_pressure(&self, z: f64) -> Jet {
        self.log_pressure.eval(z)
    }

    pub(super) fn log_density(&self, z: f64) -> Jet {
        self.log_density.eval(z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_constants_match_the_printed_ones() {
        // Printed (eq. 27): T_c 263.1905 K, A −76.3232 K, |a| 19.9429 km; derived here from the
        // exact conditions they round, so they agree to the printed rounding (1e-3).
        let (center, amplitude, axis) = TemperatureProfile::new(186.8673).ellipse_constants();
        assert!((center - 263.1905).abs() < 1.5e-3, "T_c {center}");
        assert!((amplitude + 76.3232).abs() < 1.5e-3, "A {amplitude}");
        assert!((axis - 19_942.9).abs() < 0.5, "a {axis}");
    }

    #[test]
    fn temperature_is_c1_at_the_segment_joins() {
        let profile = TemperatureProfile::new(186.8673);
        for z in [Z8, Z9, Z10] {
            let below = profile.eval(z - 1e-6);
            let above = profile.eval(z + 1e-6);
            assert!((below.value - above.value).abs() < 1e-7, "T at {z}");
            assert!(
                (below.d1 - above.d1).abs() < 1e-9,
                "T' at {z}: {} vs {}",
                below.d1,
                above.d1
            );
        }
        assert!((profile.eval(Z9).value - 240.0).abs() < 1e-9);
        assert!((profile.eval(Z10).value - 360.0).abs() < 1e-9);
    }
}
