//! Physical dimensions: integer exponent vectors over the seven SI base dimensions.

use std::fmt;

/// The SI base units, in the order of [`Dim`]'s exponents.
pub const BASE_UNITS: [&str; 7] = ["m", "kg", "s", "A", "K", "mol", "cd"];

/// A physical dimension: exponents of m, kg, s, A, K, mol, cd. Angles are dimensionless.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Dim(pub [i16; 7]);

impl Dim {
    pub const NONE: Dim = Dim([0; 7]);
    pub const LENGTH: Dim = Dim([1, 0, 0, 0, 0, 0, 0]);
    pub const MASS: Dim = Dim([0, 1, 0, 0, 0, 0, 0]);
    pub const TIME: Dim = Dim([0, 0, 1, 0, 0, 0, 0]);
    pub const TEMPERATURE: Dim = Dim([0, 0, 0, 0, 1, 0, 0]);

    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }

    pub fn times(self, other: Dim) -> Dim {
        let mut e = self.0;
        for (a, b) in e.iter_mut().zip(other.0) {
            *a = a.saturating_add(b);
        }
        Dim(e)
    }

    pub fn per(self, other: Dim) -> Dim {
        let mut e = self.0;
        for (a, b) in e.iter_mut().zip(other.0) {
            *a = a.saturating_sub(b);
        }
        Dim(e)
    }

    pub fn powi(self, k: i32) -> Dim {
        let mut e = self.0;
        for a in e.iter_mut() {
            *a = (i32::from(*a).saturating_mul(k)).clamp(i16::MIN as i32, i16::MAX as i32) as i16;
        }
        Dim(e)
    }

    /// `self ^ k` for a real exponent, if every resulting exponent is an integer.
    pub fn powf(self, k: f64) -> Option<Dim> {
        let mut e = self.0;
        for a in e.iter_mut() {
            let v = f64::from(*a) * k;
            if !v.is_finite() || (v - v.round()).abs() > 1e-9 || v.abs() > f64::from(i16::MAX) {
                return None;
            }
            *a = v.round() as i16;
        }
        Some(Dim(e))
    }

    /// A common name for messages ("a length", "a mass"), when there is one.
    pub fn quantity_name(self) -> Option<&'static str> {
        Some(match self.0 {
            [0, 0, 0, 0, 0, 0, 0] => "dimensionless",
            [1, 0, 0, 0, 0, 0, 0] => "a length",
            [0, 1, 0, 0, 0, 0, 0] => "a mass",
            [0, 0, 1, 0, 0, 0, 0] => "a time",
            [1, 0, -1, 0, 0, 0, 0] => "a speed",
            [1, 0, -2, 0, 0, 0, 0] => "an acceleration",
            [1, 1, -2, 0, 0, 0, 0] => "a force",
            [-1, 1, -2, 0, 0, 0, 0] => "a pressure",
            [0, 1, -3, 0, 0, 0, 0] => "a heat flux",
            [-3, 1, 0, 0, 0, 0, 0] => "a density",
            [0, 0, 0, 0, 1, 0, 0] => "a temperature",
            [0, 1, -1, 0, 0, 0, 0] => "a mass flow",
            [2, 1, -2, 0, 0, 0, 0] => "an energy",
            [2, 1, -3, 0, 0, 0, 0] => "a power",
            [0, 0, -1, 0, 0, 0, 0] => "a rate",
            _ => return None,
        })
    }

    /// "`m/s` (a speed)" for messages.
    pub fn describe(self) -> String {
        match self.quantity_name() {
            Some("dimensionless") => "dimensionless".to_string(),
            Some(name) => format!("`{self}` ({name})"),
            None => format!("`{self}`"),
        }
    }
}

impl fmt::Display for Dim {
    /// SI unit text: `kg*m/s^2`, `m^3/s^2`, `1/s`, `1` for dimensionless.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // kg first reads like the usual `kg*m/s^2`.
        let order = [1usize, 0, 2, 3, 4, 5, 6];
        let part = |i: usize, e: i16| {
            if e == 1 {
                BASE_UNITS[i].to_string()
            } else {
                format!("{}^{}", BASE_UNITS[i], e)
            }
        };
        let num: Vec<String> = order
            .iter()
            .filter(|&&i| self.0[i] > 0)
            .map(|&i| part(i, self.0[i]))
            .collect();
        let den: Vec<String> = order
            .iter()
            .filter(|&&i| self.0[i] < 0)
            .map(|&i| part(i, -self.0[i]))
            .collect();
        let top = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("*")
        };
        if den.is_empty() {
            write!(f, "{top}")
        } else {
            write!(f, "{top}/{}", den.join("/"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_reads_like_si_units() {
        assert_eq!(Dim([1, 1, -2, 0, 0, 0, 0]).to_string(), "kg*m/s^2");
        assert_eq!(Dim([3, 0, -2, 0, 0, 0, 0]).to_string(), "m^3/s^2");
        assert_eq!(Dim([0, 0, -1, 0, 0, 0, 0]).to_string(), "1/s");
        assert_eq!(Dim::NONE.to_string(), "1");
    }

    #[test]
    fn real_powers_need_integer_results() {
        assert_eq!(Dim([2, 0, 0, 0, 0, 0, 0]).powf(0.5), Some(Dim::LENGTH));
        assert_eq!(Dim::LENGTH.powf(0.5), None);
        assert_eq!(Dim::LENGTH.times(Dim::TIME).per(Dim::TIME), Dim::LENGTH);
    }
}
