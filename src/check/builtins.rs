//! Signatures and dimension rules of the built-in functions (spec §4). Their
//! implementations live in `builtins/` (atmosphere, coast) and `tape/` (math); the checker
//! only declares them so that calls are resolved and dimension-checked.

use crate::ir::{Builtin, Dim};

/// How a built-in's argument dimensions determine its result.
pub enum Rule {
    /// Dimensionless arguments, dimensionless result (`exp`, `sin`...).
    Dimensionless,
    /// Exponents halved (must be even).
    Sqrt,
    /// All arguments share one dimension, which is the result's (`min`, `hypot`, `abs`...).
    Same,
    /// All arguments share one dimension; the result is dimensionless (`atan2`).
    SameToNone,
    /// Fixed argument and result dimensions.
    Fixed(&'static [Dim], Dim),
}

const PRESSURE: Dim = Dim([-1, 1, -2, 0, 0, 0, 0]);
const DENSITY: Dim = Dim([-3, 1, 0, 0, 0, 0, 0]);
const SPEED: Dim = Dim([1, 0, -1, 0, 0, 0, 0]);

/// The built-in called `name`, its arity and its dimension rule.
pub fn lookup(name: &str) -> Option<(Builtin, usize, Rule)> {
    use Builtin::*;
    Some(match name {
        "sqrt" => (Sqrt, 1, Rule::Sqrt),
        "exp" => (Exp, 1, Rule::Dimensionless),
        "log" => (Log, 1, Rule::Dimensionless),
        "sin" => (Sin, 1, Rule::Dimensionless),
        "cos" => (Cos, 1, Rule::Dimensionless),
        "tan" => (Tan, 1, Rule::Dimensionless),
        "asin" => (Asin, 1, Rule::Dimensionless),
        "acos" => (Acos, 1, Rule::Dimensionless),
        "atan" => (Atan, 1, Rule::Dimensionless),
        "atan2" => (Atan2, 2, Rule::SameToNone),
        "hypot" => (Hypot, 2, Rule::Same),
        "abs" => (Abs, 1, Rule::Same),
        "min" => (Min, 2, Rule::Same),
        "max" => (Max, 2, Rule::Same),
        "smooth_abs" => (SmoothAbs, 2, Rule::Same),
        "smooth_max" => (SmoothMax, 3, Rule::Same),
        "smooth_min" => (SmoothMin, 3, Rule::Same),
        "us76_density" => (Us76Density, 1, Rule::Fixed(&[Dim::LENGTH], DENSITY)),
        "us76_pressure" => (Us76Pressure, 1, Rule::Fixed(&[Dim::LENGTH], PRESSURE)),
        "us76_temperature" => (
            Us76Temperature,
            1,
            Rule::Fixed(&[Dim::LENGTH], Dim::TEMPERATURE),
        ),
        "us76_sound_speed" => (Us76SoundSpeed, 1, Rule::Fixed(&[Dim::LENGTH], SPEED)),
        "coast_distance" => (
            CoastDistance,
            2,
            Rule::Fixed(&[Dim::NONE, Dim::NONE], Dim::LENGTH),
        ),
        _ => return None,
    })
}

/// A one-line signature for messages: `atan2(y, x)`.
pub fn signature(b: Builtin) -> &'static str {
    use Builtin::*;
    match b {
        Sqrt => "sqrt(x)",
        Exp => "exp(x)",
        Log => "log(x)",
        Sin => "sin(x)",
        Cos => "cos(x)",
        Tan => "tan(x)",
        Asin => "asin(x)",
        Acos => "acos(x)",
        Atan => "atan(x)",
        Atan2 => "atan2(y, x)",
        Hypot => "hypot(a, b)",
        Abs => "abs(x)",
        Min => "min(a, b)",
        Max => "max(a, b)",
        SmoothAbs => "smooth_abs(x, eps)",
        SmoothMax => "smooth_max(a, b, eps)",
        SmoothMin => "smooth_min(a, b, eps)",
        Us76Density => "us76_density(h [m]) -> [kg/m^3]",
        Us76Pressure => "us76_pressure(h [m]) -> [Pa]",
        Us76Temperature => "us76_temperature(h [m]) -> [K]",
        Us76SoundSpeed => "us76_sound_speed(h [m]) -> [m/s]",
        CoastDistance => "coast_distance(lat, lon) -> [m]",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_is_declared_once_by_its_name() {
        for b in Builtin::ALL {
            let (found, arity, _) = lookup(b.name()).expect("declared");
            assert_eq!(found, b);
            assert!(arity >= 1);
            assert!(signature(b).starts_with(b.name()));
        }
    }
}
