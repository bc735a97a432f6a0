//! The `// expect:` lines of a mission: their syntax (checked: a malformed line is an error
//! with its line number) and the check of a solved value against one. Owns nothing else.
//!
//! ```text
//! // expect: objective 2 rel 1e-6
//! // expect: output apogee 35786 abs 0.5
//! ```

/// What an expectation is about.
#[derive(Clone, Debug, PartialEq)]
pub enum Quantity {
    /// The cost's value as written (the maximum for a maximisation).
    Objective,
    /// The `output` of that name, in its declared unit.
    Output(String),
}

/// How close the solved value must be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance {
    /// `|actual - value| <= tol * |value|`.
    Rel(f64),
    /// `|actual - value| <= tol`.
    Abs(f64),
}

/// One `// expect:` line.
#[derive(Clone, Debug, PartialEq)]
pub struct Expectation {
    /// The line's number in its file, from 1.
    pub line: usize,
    pub quantity: Quantity,
    pub value: f64,
    pub tolerance: Tolerance,
}

/// A malformed `// expect:` line: its number and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpectError {
    pub line: usize,
    pub message: String,
}

const SYNTAX: &str = "`// expect: objective VALUE rel|abs TOL` or \
                      `// expect: output NAME VALUE rel|abs TOL`";

/// Every `// expect:` line of `source` (a whole-line comment whose text starts with
/// `expect:`), or every malformed one.
pub fn parse_expectations(source: &str) -> Result<Vec<Expectation>, Vec<ExpectError>> {
    let mut found = Vec::new();
    let mut errors = Vec::new();
    for (i, line) in source.lines().enumerate() {
        let Some(comment) = line.trim().strip_prefix("//") else {
            continue;
        };
        let Some(rest) = comment.trim_start().strip_prefix("expect:") else {
            continue;
        };
        match parse_one(rest) {
            Ok((quantity, value, tolerance)) => found.push(Expectation {
                line: i + 1,
                quantity,
                value,
                tolerance,
            }),
            Err(message) => errors.push(ExpectError {
                line: i + 1,
                message,
            }),
        }
    }
    if errors.is_empty() {
        Ok(found)
    } else {
        Err(errors)
    }
}

/// The words after `expect:`.
fn parse_one(rest: &str) -> Result<(Quantity, f64, Tolerance), String> {
    let words: Vec<&str> = rest.split_whitespace().collect();
    let (quantity, numbers) = match words.as_slice() {
        ["objective", tail @ ..] => (Quantity::Objective, tail),
        ["output", name, tail @ ..] => (Quantity::Output((*name).to_string()), tail),
        _ => return Err(format!("expected {SYNTAX}")),
    };
    let [value, kind, tol] = numbers else {
        return Err(format!("expected {SYNTAX}"));
    };
    let value = number(value, "value")?;
    let tol = number(tol, "tolerance")?;
    if tol < 0.0 {
        return Err(format!("the tolerance {tol} is negative"));
    }
    let tolerance = match *kind {
        "rel" => Tolerance::Rel(tol),
        "abs" => Tolerance::Abs(tol),
        other => return Err(format!("`{other}`: the tolerance is `rel` or `abs`")),
    };
    Ok((quantity, value, tolerance))
}

fn number(word: &str, what: &str) -> Result<f64, String> {
    match word.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("the {what} `{word}` is not a finite number")),
    }
}

impl Expectation {
    /// `Ok` if `actual` is within the tolerance, else why not.
    pub fn check(&self, actual: f64) -> Result<(), String> {
        let error = (actual - self.value).abs();
        let (limit, kind, tol) = match self.tolerance {
            Tolerance::Rel(tol) => (tol * self.value.abs(), "rel", tol),
            Tolerance::Abs(tol) => (tol, "abs", tol),
        };
        if error <= limit {
            return Ok(());
        }
        let what = match &self.quantity {
            Quantity::Objective => "objective".to_string(),
            Quantity::Output(name) => format!("output {name}"),
        };
        Err(format!(
            "line {}: {what} is {actual}, expected {} {kind} {tol:e} (off by {error:e})",
            self.line, self.value
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_lines_parse_and_others_are_ignored() {
        let src = "// a comment\n// expect: objective 2 rel 1e-6\nx = 1 // expect: nothing\n\
                   //expect: output apogee 3.5e4 abs 0.5\n";
        let found = parse_expectations(src).expect("both lines are well formed");
        assert_eq!(found.len(), 2);
        assert_eq!(found[0].line, 2);
        assert_eq!(found[1].quantity, Quantity::Output("apogee".into()));
        assert_eq!(found[1].tolerance, Tolerance::Abs(0.5));
        assert!(found[0].check(2.000001).is_ok());
        assert!(found[0].check(2.1).is_err());
    }

    #[test]
    fn malformed_lines_are_errors_with_their_line() {
        let src = "\n// expect: objective two rel 1e-6\n// expect: objective 2 within 1\n\
                   // expect: objectiv 2 rel 1\n// expect: objective 2 rel -1\n";
        let errors = parse_expectations(src).expect_err("four malformed lines");
        let lines: Vec<usize> = errors.iter().map(|e| e.line).collect();
        assert_eq!(lines, [2, 3, 4, 5]);
    }
}
