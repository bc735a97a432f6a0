//! The `// expect:` lines of a mission: their syntax (checked: a malformed line is an error
//! with its line number) and the check of a solved value against one. Owns nothing else.
//!
//! ```text
//! // expect: objective 2 rel 1e-6
//! // expect: output apogee 35786 abs 0.5
//! // expect: status infeasible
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

/// One `// expect:` line: a value, or the status the solve must end with.
#[derive(Clone, Debug, PartialEq)]
pub enum Expectation {
    Value(ValueExpectation),
    /// `status WORD`: the solve ends with this status word (`infeasible`, `unbounded`, ...:
    /// docs/solution-format.md), a failure the mission is written to show.
    Status {
        line: usize,
        word: String,
    },
}

/// `objective VALUE rel|abs TOL` or `output NAME VALUE rel|abs TOL`.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueExpectation {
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

const SYNTAX: &str = "`// expect: objective VALUE rel|abs TOL`, \
                      `// expect: output NAME VALUE rel|abs TOL` or `// expect: status WORD`";

/// The status words a solve can end with (docs/solution-format.md).
const STATUS_WORDS: &[&str] = {
    use crate::report::solution::status::*;
    &[
        CONVERGED,
        ACCEPTABLE,
        INFEASIBLE,
        UNBOUNDED,
        NOT_A_MINIMUM,
        MAX_ITERATIONS,
        TIME_LIMIT,
        LINE_SEARCH_FAILURE,
        QP_FAILURE,
        EVALUATION_ERROR,
        INVALID_PROBLEM,
    ]
};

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
        let words: Vec<&str> = rest.split_whitespace().collect();
        if let ["status", word] = words.as_slice() {
            if STATUS_WORDS.contains(word) {
                let word = (*word).to_string();
                found.push(Expectation::Status { line: i + 1, word });
            } else {
                let known = STATUS_WORDS.join(", ");
                let message = format!("`{word}` is not a status word (one of {known})");
                errors.push(ExpectError {
                    line: i + 1,
                    message,
                });
            }
            continue;
        }
        match parse_one(&words) {
            Ok((quantity, value, tolerance)) => found.push(Expectation::Value(ValueExpectation {
                line: i + 1,
                quantity,
                value,
                tolerance,
            })),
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
fn parse_one(words: &[&str]) -> Result<(Quantity, f64, Tolerance), String> {
    let (quantity, numbers) = match words {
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

impl ValueExpectation {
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
                   //expect: output apogee 3.5e4 abs 0.5\n\
                   // expect: status infeasible\n";
        let found = parse_expectations(src).expect("the lines are well formed");
        let [Expectation::Value(a), Expectation::Value(b), Expectation::Status { line: 5, word }] =
            found.as_slice()
        else {
            panic!("two values and a status: {found:?}");
        };
        assert_eq!(a.line, 2);
        assert_eq!(b.quantity, Quantity::Output("apogee".into()));
        assert_eq!(b.tolerance, Tolerance::Abs(0.5));
        assert_eq!(word, "infeasible");
        assert!(a.check(2.000001).is_ok());
        assert!(a.check(2.1).is_err());
    }

    #[test]
    fn malformed_lines_are_errors_with_their_line() {
        let src = "\n// expect: objective two rel 1e-6\n// expect: objective 2 within 1\n\
                   // expect: objectiv 2 rel 1\n// expect: objective 2 rel -1\n// expect: status\n\
                   // expect: status infeasable\n";
        let errors = parse_expectations(src).expect_err("six malformed lines");
        let lines: Vec<usize> = errors.iter().map(|e| e.line).collect();
        assert_eq!(lines, [2, 3, 4, 5, 6, 7]);
    }
}
