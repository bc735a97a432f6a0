//! One CSV file per phase: the dense trajectory, time first, then every state and every
//! control, in SI (header `t [s],h [m],v [m/s],...,pitch [rad]`), one row per time.
//!
//! Owns the CSV text and the number format: the shortest decimal that reads back to the same
//! f64 (`format_number`), plain below 1e16 and in exponent form for very large or small
//! magnitudes, so files stay short and exact. Non-finite values are written `NaN`, `inf`,
//! `-inf` (what Rust, numpy and pandas parse). Rows end in `\n`. Does no IO.

use super::solution::PhaseSolution;

/// The CSV text of one phase.
pub fn phase_csv(phase: &PhaseSolution) -> String {
    let columns: Vec<_> = phase.states.iter().chain(&phase.controls).collect();
    let mut header = vec![header_cell("t", "s")];
    header.extend(columns.iter().map(|s| header_cell(&s.name, &s.unit)));
    let mut out = header.join(",");
    out.push('\n');
    for (row, &t) in phase.times.iter().enumerate() {
        out.push_str(&format_number(t));
        for series in &columns {
            out.push(',');
            // A series shorter than `times` is a producer bug (`Solution::shape_problems`
            // names it); the cell stays empty rather than shifting the columns.
            if let Some(&value) = series.values.get(row) {
                out.push_str(&format_number(value));
            }
        }
        out.push('\n');
    }
    out
}

/// `name [unit]`, quoted as RFC 4180 asks if it contains a comma, a quote or a line break.
/// A dimensionless quantity (unit empty or `1`) is `name [1]`.
fn header_cell(name: &str, unit: &str) -> String {
    let unit = if unit.is_empty() { "1" } else { unit };
    let cell = format!("{name} [{unit}]");
    if cell.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", cell.replace('"', "\"\""))
    } else {
        cell
    }
}

/// The shortest text that parses back to exactly `value`: Rust's `Display` (shortest
/// round-trip digits, never an exponent) for magnitudes in [1e-5, 1e16), else `LowerExp`
/// (also shortest round-trip) so that 1e-300 is not 300 zeros. `-0` stays `-0`.
pub fn format_number(value: f64) -> String {
    if !value.is_finite() {
        return value.to_string(); // NaN, inf, -inf
    }
    let magnitude = value.abs();
    if magnitude == 0.0 || (1e-5..1e16).contains(&magnitude) {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::solution::Series;

    #[test]
    fn numbers_round_trip_and_stay_short() {
        for value in [
            0.0,
            -0.0,
            1.0,
            0.1,
            12345.678,
            1e-5,
            9.99e-6,
            1e16,
            1.7976931348623157e308,
            5e-324,
            -2.5e-300,
            std::f64::consts::PI,
        ] {
            let text = format_number(value);
            let back: f64 = text
                .parse()
                .expect("format_number writes a parsable number");
            assert_eq!(back.to_bits(), value.to_bits(), "{value} written as {text}");
            assert!(text.len() <= 24, "{text}");
        }
        assert_eq!(format_number(0.1), "0.1");
        assert_eq!(format_number(129.0), "129");
        assert_eq!(format_number(1e-7), "1e-7");
        assert_eq!(format_number(f64::NAN), "NaN");
        assert_eq!(format_number(f64::NEG_INFINITY), "-inf");
        let nan: f64 = format_number(f64::NAN).parse().expect("NaN parses");
        assert!(nan.is_nan());
    }

    #[test]
    fn header_names_every_column_with_its_unit() {
        let series = |name: &str, unit: &str, values: Vec<f64>| Series {
            name: name.into(),
            unit: unit.into(),
            display: None,
            values,
        };
        let phase = PhaseSolution {
            name: "boost".into(),
            times: vec![0.0, 0.5],
            states: vec![
                series("h", "m", vec![1.0, 2.0]),
                series("q", "1", vec![3.0]),
            ],
            controls: vec![series("u", "", vec![0.25, 0.75])],
            ..PhaseSolution::default()
        };
        assert_eq!(
            phase_csv(&phase),
            "t [s],h [m],q [1],u [1]\n0,1,3,0.25\n0.5,2,,0.75\n"
        );
        assert_eq!(header_cell("a,b", "m"), "\"a,b [m]\"");
    }
}
