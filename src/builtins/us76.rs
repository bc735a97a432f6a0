//! The U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562) from −5 km to 1000 km geometric altitude,
//! with exact first and second derivatives in the geometric altitude `h` [m].
//!
//! Below 86 km: the Standard's layer equations in geopotential altitude (closed forms, so the
//! derivatives are exact by the chain rule through H(h)). Above 86 km: the Standard's temperature
//! law (closed forms) and ln p, ln ρ from the diffusion equations, integrated once at first use by
//! `us76_upper` into C2 natural cubic splines whose derivatives are the exact derivatives of the
//! interpolant. All four quantities are continuous in value at every layer boundary and at 86 km;
//! their slopes jump where the Standard's temperature gradient jumps (the Standard is only C0 there).
//!
//! Speed of sound everywhere: a = sqrt(γ p / ρ), γ = 1.40. Below 86 km this is exactly the
//! Standard's a = sqrt(γ R* T_M / M0); above 86 km the Standard defines none, and this is the
//! continuous extension for a gas of mean molar mass M (a = sqrt(γ R* T / M)).
//!
//! Outside [−5 km, 1000 km]: ln ρ and ln p continue linearly with their end slopes (C1), T
//! continues linearly with its end slope; the sound speed follows from p and ρ. Inputs that are
//! not finite, or results that overflow, are errors; nothing returns NaN.
//!
//! This file knows nothing of tapes beyond the [`Builtin`] shape.

use std::sync::OnceLock;

use super::spline::{EndCondition, Jet, UniformSpline};
use super::us76_upper::UpperAtmosphere;
use super::{check_buffers, Builtin};

/// Standard acceleration of gravity g0 [m/s²].
pub const G0: f64 = 9.80665;
/// Universal gas constant R* as the Standard defines it [J/(kmol K)].
pub const GAS_CONSTANT: f64 = 8314.32;
/// Sea-level mean molar mass M0 [kg/kmol].
pub const M0: f64 = 28.9644;
/// Effective Earth radius r0 for geopotential altitude [m].
pub const R0: f64 = 6_356_766.0;
/// Ratio of specific heats γ.
pub const GAMMA: f64 = 1.40;
/// Sea-level pressure [Pa].
pub const P0: f64 = 101_325.0;
/// Sea-level temperature [K].
pub const T0: f64 = 288.15;
/// Lowest altitude of the Standard [m].
pub const H_MIN: f64 = -5_000.0;
/// Highest altitude of the Standard [m].
pub const H_MAX: f64 = 1_000_000.0;
/// Geometric altitude of the junction between the layer equations and the diffusion model [m].
pub const Z_86: f64 = 86_000.0;

/// Base geopotential altitudes H_b [m'] of the layers 0..6.
const LAYER_BASE: [f64; 7] = [
    0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0,
];
/// Molecular-scale temperature gradients L_b [K/m'] of the layers 0..6.
const LAYER_GRADIENT: [f64; 7] = [-0.0065, 0.0, 0.0010, 0.0028, 0.0, -0.0028, -0.0020];
/// M/M0 at Z = 80, 80.5, …, 86 km (the Standard's Table 8).
const MOLAR_MASS_RATIO: [f64; 13] = [
    1.000000, 0.999996, 0.999989, 0.999971, 0.999941, 0.999909, 0.999870, 0.999829, 0.999786,
    0.999741, 0.999694, 0.999641, 0.999579,
];
const Z_80: f64 = 80_000.0;

/// A quantity and its first and second derivatives with respect to geometric altitude [per m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derivatives {
    pub value: f64,
    pub d1: f64,
    pub d2: f64,
}

/// The atmosphere at one altitude. Units: ρ [kg/m³], p [Pa], T [K] (kinetic), a [m/s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    pub density: Derivatives,
    pub pressure: Derivatives,
    pub temperature: Derivatives,
    pub sound_speed: Derivatives,
}

/// Why an evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Us76Error {
    #[error("us76: altitude is not finite ({0})")]
    AltitudeNotFinite(f64),
    #[error("us76: result overflows at altitude {0} m")]
    Overflow(f64),
}

/// The layer equations below 86 km: bases derived from the Standard's defining H_b and L_b.
struct LowerAtmosphere {
    /// Molecular-scale temperature T_M,b [K] at each layer base.
    base_temperature: [f64; 7],
    /// ln P_b [ln Pa] at each layer base.
    base_log_pressure: [f64; 7],
    /// M/M0 between 80 and 86 km (C2 spline, zero slope at 80 km so T is C1 there).
    molar_mass_ratio: UniformSpline,
}

/// The Standard's precomputed pieces: layer bases below 86 km and the upper-atmosphere splines.
pub struct Atmosphere {
    lower: LowerAtmosphere,
    upper: UpperAtmosphere,
    /// (ln ρ, ln p, T) at the two ends of the domain, for the linear extrapolation.
    low_end: [Jet; 3],
    high_end: [Jet; 3],
}

/// ln ρ, ln p and T with their derivatives: every regime computes these three; the public
/// quantities follow from them in one place.
struct LogState {
    log_density: Jet,
    log_pressure: Jet,
    temperature: Jet,
}

impl Atmosphere {
    /// The Standard, built on first use (the upper-atmosphere integration takes a few ms).
    pub fn standard() -> &'static Atmosphere {
        static ATMOSPHERE: OnceLock<Atmosphere> = OnceLock::new();
        ATMOSPHERE.get_or_init(Atmosphere::build)
    }

    fn build() -> Atmosphere {
        let lower = LowerAtmosphere::new();
        // The upper atmosphere is matched to the layer equations at 86 km (value continuity).
        let junction = lower.eval(Z_86);
        let upper = UpperAtmosphere::integrate(
            junction.temperature.value,
            junction.log_pressure.value,
            junction.log_density.value,
        );
        let low = lower.eval(H_MIN);
        let high = upper_state(&upper, H_MAX);
        Atmosphere {
            lower,
            upper,
            low_end: [low.log_density, low.log_pressure, low.temperature],
            high_end: [high.log_density, high.log_pressure, high.temperature],
        }
    }

    /// ρ, p, T, a and their derivatives at geometric altitude `h` [m].
    pub fn eval(&self, h: f64) -> Result<State, Us76Error> {
        if !h.is_finite() {
            return Err(Us76Error::AltitudeNotFinite(h));
        }
        let log_state = if h < H_MIN {
            extrapolate(&self.low_end, h - H_MIN)
        } else if h < Z_86 {
            self.lower.eval(h)
        } else if h <= H_MAX {
            upper_state(&self.upper, h)
        } else {
            extrapolate(&self.high_end, h - H_MAX)
        };
        let density = exp_jet(log_state.log_density);
        let pressure = exp_jet(log_state.log_pressure);
        // ln a = (ln γ + ln p − ln ρ) / 2.
        let log_sound_speed = Jet {
            value: 0.5 * (GAMMA.ln() + log_state.log_pressure.value - log_state.log_density.value),
            d1: 0.5 * (log_state.log_pressure.d1 - log_state.log_density.d1),
            d2: 0.5 * (log_state.log_pressure.d2 - log_state.log_density.d2),
        };
        let sound_speed = exp_jet(log_sound_speed);
        let state = State {
            density,
            pressure,
            temperature: to_derivatives(log_state.temperature),
            sound_speed,
        };
        let all = [
            state.density,
            state.pressure,
            state.temperature,
            state.sound_speed,
        ];
        if all
            .iter()
            .any(|q| !(q.value.is_finite() && q.d1.is_finite() && q.d2.is_finite()))
        {
            return Err(Us76Error::Overflow(h));
        }
        Ok(state)
    }

    /// The Standard's hydrogen integrals as computed here: (τ from 150 to 500 km, flux integral
    /// [1/m³]); the Standard prints 0.40463343 and 9.8776951e10.
    pub fn hydrogen_integrals(&self) -> (f64, f64) {
        (
            self.upper.hydrogen_tau_integral,
            self.upper.hydrogen_flux_integral,
        )
    }
}

impl LowerAtmosphere {
    fn new() -> Self {
        let mut base_temperature = [T0; 7];
        let mut base_log_pressure = [P0.ln(); 7];
        let hydrostatic = G0 * M0 / GAS_CONSTANT;
        for b in 0..6 {
            let dh = LAYER_BASE[b + 1] - LAYER_BASE[b];
            let gradient = LAYER_GRADIENT[b];
            base_temperature[b + 1] = base_temperature[b] + gradient * dh;
            base_log_pressure[b + 1] = if gradient == 0.0 {
                base_log_pressure[b] - hydrostatic * dh / base_temperature[b]
            } else {
                base_log_pressure[b]
                    + hydrostatic / gradient * (base_temperature[b] / base_temperature[b + 1]).ln()
            };
        }
        let molar_mass_ratio = UniformSpline::new(
            Z_80,
            500.0,
            MOLAR_MASS_RATIO.to_vec(),
            EndCondition::Slope(0.0),
            EndCondition::Natural,
        );
        LowerAtmosphere {
            base_temperature,
            base_log_pressure,
            molar_mass_ratio,
        }
    }

    /// The layer equations, valid for h < 86 km (and used down to the −5 km end).
    fn eval(&self, h: f64) -> LogState {
        // Geopotential altitude and its derivatives in h.
        let radius = R0 + h;
        let geopotential = R0 * h / radius;
        let dgeo = (R0 / radius) * (R0 / radius);
        let d2geo = -2.0 * dgeo / radius;
        let layer = LAYER_BASE
            .iter()
            .rposition(|&base| geopotential >= base)
            .unwrap_or(0);
        let gradient = LAYER_GRADIENT[layer];
        let molecular_temperature =
            self.base_temperature[layer] + gradient * (geopotential - LAYER_BASE[layer]);
        let hydrostatic = G0 * M0 / GAS_CONSTANT;
        let log_pressure_value = if gradient == 0.0 {
            self.base_log_pressure[layer]
                - hydrostatic * (geopotential - LAYER_BASE[layer]) / molecular_temperature
        } else {
            self.base_log_pressure[layer]
                + hydrostatic / gradient
                    * (self.base_temperature[layer] / molecular_temperature).ln()
        };
        // Derivatives in H, then the chain rule to h: q_h = q_H H', q_hh = q_HH H'^2 + q_H H''.
        let chain = |value: f64, d_geo: f64, d2_geo: f64| Jet {
            value,
            d1: d_geo * dgeo,
            d2: d2_geo * dgeo * dgeo + d_geo * d2geo,
        };
        let log_pressure = chain(
            log_pressure_value,
            -hydrostatic / molecular_temperature,
            hydrostatic * gradient / (molecular_temperature * molecular_temperature),
        );
        let log_tm = chain(
            molecular_temperature.ln(),
            gradient / molecular_temperature,
            -(gradient / molecular_temperature).powi(2),
        );
        // ρ = p M0 / (R* T_M).
        let log_density = Jet {
            value: log_pressure.value + (M0 / GAS_CONSTANT).ln() - log_tm.value,
            d1: log_pressure.d1 - log_tm.d1,
            d2: log_pressure.d2 - log_tm.d2,
        };
        let tm = chain(molecular_temperature, gradient, 0.0);
        // Kinetic temperature T = T_M M/M0, with M/M0 < 1 only between 80 and 86 km.
        let temperature = if h > Z_80 {
            let ratio = self.molar_mass_ratio.eval(h);
            Jet {
                value: tm.value * ratio.value,
                d1: tm.d1 * ratio.value + tm.value * ratio.d1,
                d2: tm.d2 * ratio.value + 2.0 * tm.d1 * ratio.d1 + tm.value * ratio.d2,
            }
        } else {
            tm
        };
        LogState {
            log_density,
            log_pressure,
            temperature,
        }
    }
}

fn upper_state(upper: &UpperAtmosphere, h: f64) -> LogState {
    LogState {
        log_density: upper.log_density(h),
        log_pressure: upper.log_pressure(h),
        temperature: upper.temperature(h),
    }
}

fn extrapolate(end: &[Jet; 3], distance: f64) -> LogState {
    let line = |jet: Jet| Jet {
        value: jet.value + jet.d1 * distance,
        d1: jet.d1,
        d2: 0.0,
    };
    LogState {
        log_density: line(end[0]),
        log_pressure: line(end[1]),
        temperature: line(end[2]),
    }
}

/// exp of a jet: (e^u)' = e^u u', (e^u)'' = e^u (u'' + u'^2).
fn exp_jet(log: Jet) -> Derivatives {
    let value = log.value.exp();
    Derivatives {
        value,
        d1: value * log.d1,
        d2: value * (log.d2 + log.d1 * log.d1),
    }
}

fn to_derivatives(jet: Jet) -> Derivatives {
    Derivatives {
        value: jet.value,
        d1: jet.d1,
        d2: jet.d2,
    }
}

macro_rules! us76_builtin {
    ($type_name:ident, $name:literal, $field:ident, $doc:literal) => {
        #[doc = $doc]
        #[derive(Clone, Copy, Debug, Default)]
        pub struct $type_name;

        impl Builtin for $type_name {
            fn name(&self) -> &str {
                $name
            }
            fn n_args(&self) -> usize {
                1
            }
            fn eval(
                &self,
                args: &[f64],
                grad: &mut [f64],
                hess: &mut [f64],
            ) -> Result<f64, String> {
                check_buffers($name, 1, args, grad, hess)?;
                let state = Atmosphere::standard()
                    .eval(args[0])
                    .map_err(|error| error.to_string())?;
                grad[0] = state.$field.d1;
                hess[0] = state.$field.d2;
                Ok(state.$field.value)
            }
        }
    };
}

us76_builtin!(
    Us76Density,
    "us76_density",
    density,
    "`us76_density(h [m]) -> [kg/m^3]`."
);
us76_builtin!(
    Us76Pressure,
    "us76_pressure",
    pressure,
    "`us76_pressure(h [m]) -> [Pa]`."
);
us76_builtin!(
    Us76Temperature,
    "us76_temperature",
    temperature,
    "`us76_temperature(h [m]) -> [K]` (kinetic temperature)."
);
us76_builtin!(
    Us76SoundSpeed,
    "us76_sound_speed",
    sound_speed,
    "`us76_sound_speed(h [m]) -> [m/s]`, a = sqrt(1.4 p / ρ)."
);
