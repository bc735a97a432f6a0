//! The solution as JSON text: writing (`solution_json`, the document of `--json` and of
//! `solution.json`) and reading back (`solution_from_json`, for `--warm-start`).
//!
//! Owns the text layout: objects one key per line, arrays of numbers on one line, arrays of
//! objects one element per line, two-space indent, a final newline. The layout is fixed so
//! that the same solution always gives the same bytes (and diffs of two solutions read well).
//! Knows nothing of which fields exist: that is `solution.rs`. Does no IO.

use super::solution::Solution;
use serde::Serialize;
use serde_json::ser::Formatter;
use std::io::{self, Write};

/// Why a solution document could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SolutionReadError {
    #[error("not a solution document: {0}")]
    Json(#[from] serde_json::Error),
    #[error("inconsistent solution document: {}", .0.join("; "))]
    Shape(Vec<String>),
}

/// The solution as a JSON document (UTF-8, ending in a newline). Non-finite numbers are
/// written as `null` and listed under `non_finite`.
pub fn solution_json(solution: &Solution) -> String {
    let mut bytes = Vec::new();
    let mut serializer = serde_json::Serializer::with_formatter(&mut bytes, Layout::default());
    // Serialising into memory only fails on a map key that is not a string, and every map key
    // here is a name (a `String`); a failure would leave a truncated document, so it is still
    // reported in the text rather than dropped.
    if let Err(error) = solution.serialize(&mut serializer) {
        return format!(
            "{{\"status\": \"failed\", \"message\": {}}}\n",
            serde_json::Value::String(format!("cannot serialise the solution: {error}"))
        );
    }
    bytes.push(b'\n');
    // serde_json writes only UTF-8 (strings are escaped, numbers are ASCII).
    String::from_utf8(bytes).unwrap_or_default()
}

/// Reads a solution document (as written by `solution_json`, or by a newer `ocp`: unknown
/// fields are ignored) and checks that its series have consistent lengths.
pub fn solution_from_json(text: &str) -> Result<Solution, SolutionReadError> {
    let solution: Solution = serde_json::from_str(text)?;
    let problems = solution.shape_problems();
    if problems.is_empty() {
        Ok(solution)
    } else {
        Err(SolutionReadError::Shape(problems))
    }
}

/// One open container while writing.
#[derive(Clone, Copy, Debug)]
enum Open {
    Object {
        has_entries: bool,
    },
    /// `multiline` once an element turned out to be a container.
    Array {
        multiline: bool,
    },
}

/// The serde_json formatter of the fixed layout. An array's elements are not known in advance,
/// so the whitespace before an element is decided when the element starts: a container goes
/// on a new line, a scalar follows on the same line.
#[derive(Default)]
struct Layout {
    open: Vec<Open>,
    /// An array element was announced and its first token not yet written.
    pending_element: bool,
    /// That element is the array's first.
    pending_first: bool,
}

impl Layout {
    fn newline<W: ?Sized + Write>(writer: &mut W, depth: usize) -> io::Result<()> {
        writer.write_all(b"\n")?;
        for _ in 0..depth {
            writer.write_all(b"  ")?;
        }
        Ok(())
    }

    /// Before a scalar: a space after the comma of a non-first array element.
    fn before_scalar<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        if self.pending_element {
            self.pending_element = false;
            if !self.pending_first {
                writer.write_all(b" ")?;
            }
        }
        Ok(())
    }

    /// Before `{` or `[`: inside an array, a new line.
    fn before_container<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        if self.pending_element {
            self.pending_element = false;
            if let Some(Open::Array { multiline }) = self.open.last_mut() {
                *multiline = true;
            }
            Self::newline(writer, self.open.len())?;
        }
        Ok(())
    }
}

impl Formatter for Layout {
    fn write_null<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        self.before_scalar(writer)?;
        writer.write_all(b"null")
    }

    fn write_bool<W: ?Sized + Write>(&mut self, writer: &mut W, value: bool) -> io::Result<()> {
        self.before_scalar(writer)?;
        writer.write_all(if value { b"true" } else { b"false" })
    }

    fn write_i64<W: ?Sized + Write>(&mut self, writer: &mut W, value: i64) -> io::Result<()> {
        self.before_scalar(writer)?;
        write!(writer, "{value}")
    }

    fn write_u64<W: ?Sized + Write>(&mut self, writer: &mut W, value: u64) -> io::Result<()> {
        self.before_scalar(writer)?;
        write!(writer, "{value}")
    }

    fn write_i32<W: ?Sized + Write>(&mut self, writer: &mut W, value: i32) -> io::Result<()> {
        self.write_i64(writer, value.into())
    }

    fn write_u32<W: ?Sized + Write>(&mut self, writer: &mut W, value: u32) -> io::Result<()> {
        self.write_u64(writer, value.into())
    }

    fn write_i16<W: ?Sized + Write>(&mut self, writer: &mut W, value: i16) -> io::Result<()> {
        self.write_i64(writer, value.into())
    }

    fn write_u16<W: ?Sized + Write>(&mut self, writer: &mut W, value: u16) -> io::Result<()> {
        self.write_u64(writer, value.into())
    }

    fn write_i8<W: ?Sized + Write>(&mut self, writer: &mut W, value: i8) -> io::Result<()> {
        self.write_i64(writer, value.into())
    }

    fn write_u8<W: ?Sized + Write>(&mut self, writer: &mut W, value: u8) -> io::Result<()> {
        self.write_u64(writer, value.into())
    }

    fn write_i128<W: ?Sized + Write>(&mut self, writer: &mut W, value: i128) -> io::Result<()> {
        self.before_scalar(writer)?;
        write!(writer, "{value}")
    }

    fn write_u128<W: ?Sized + Write>(&mut self, writer: &mut W, value: u128) -> io::Result<()> {
        self.before_scalar(writer)?;
        write!(writer, "{value}")
    }

    fn write_f32<W: ?Sized + Write>(&mut self, writer: &mut W, value: f32) -> io::Result<()> {
        self.write_f64(writer, value.into())
    }

    fn write_f64<W: ?Sized + Write>(&mut self, writer: &mut W, value: f64) -> io::Result<()> {
        self.before_scalar(writer)?;
        // serde_json only calls this for finite values (it writes `null` otherwise); the
        // shortest round-trip form, as serde_json's own formatter writes it.
        serde_json::ser::CompactFormatter.write_f64(writer, value)
    }

    fn write_number_str<W: ?Sized + Write>(
        &mut self,
        writer: &mut W,
        value: &str,
    ) -> io::Result<()> {
        self.before_scalar(writer)?;
        writer.write_all(value.as_bytes())
    }

    fn begin_string<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        self.before_scalar(writer)?;
        writer.write_all(b"\"")
    }

    fn write_raw_fragment<W: ?Sized + Write>(
        &mut self,
        writer: &mut W,
        fragment: &str,
    ) -> io::Result<()> {
        self.before_scalar(writer)?;
        writer.write_all(fragment.as_bytes())
    }

    fn begin_array<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        self.before_container(writer)?;
        self.open.push(Open::Array { multiline: false });
        writer.write_all(b"[")
    }

    fn end_array<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        if let Some(Open::Array { multiline: true }) = self.open.pop() {
            Self::newline(writer, self.open.len())?;
        }
        writer.write_all(b"]")
    }

    fn begin_array_value<W: ?Sized + Write>(
        &mut self,
        writer: &mut W,
        first: bool,
    ) -> io::Result<()> {
        if !first {
            writer.write_all(b",")?;
        }
        self.pending_element = true;
        self.pending_first = first;
        Ok(())
    }

    fn end_array_value<W: ?Sized + Write>(&mut self, _writer: &mut W) -> io::Result<()> {
        Ok(())
    }

    fn begin_object<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        self.before_container(writer)?;
        self.open.push(Open::Object { has_entries: false });
        writer.write_all(b"{")
    }

    fn end_object<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        if let Some(Open::Object { has_entries: true }) = self.open.pop() {
            Self::newline(writer, self.open.len())?;
        }
        writer.write_all(b"}")
    }

    fn begin_object_key<W: ?Sized + Write>(
        &mut self,
        writer: &mut W,
        first: bool,
    ) -> io::Result<()> {
        if !first {
            writer.write_all(b",")?;
        }
        if let Some(Open::Object { has_entries }) = self.open.last_mut() {
            *has_entries = true;
        }
        Self::newline(writer, self.open.len())
    }

    fn begin_object_value<W: ?Sized + Write>(&mut self, writer: &mut W) -> io::Result<()> {
        writer.write_all(b": ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn layout(value: &serde_json::Value) -> String {
        let mut bytes = Vec::new();
        let mut serializer = serde_json::Serializer::with_formatter(&mut bytes, Layout::default());
        value
            .serialize(&mut serializer)
            .expect("a Value serialises into memory");
        String::from_utf8(bytes).expect("serde_json writes UTF-8")
    }

    #[test]
    fn numbers_stay_on_one_line_objects_do_not() {
        let value = json!({"a": [1, 2.5, null], "b": [{"c": "x"}, {}], "d": {}, "e": []});
        let text = layout(&value);
        assert_eq!(
            text,
            "{\n  \"a\": [1, 2.5, null],\n  \"b\": [\n    {\n      \"c\": \"x\"\n    },\n    {}\n  ],\n  \"d\": {},\n  \"e\": []\n}"
        );
        let back: serde_json::Value = serde_json::from_str(&text).expect("the layout is JSON");
        assert_eq!(back, value);
    }

    #[test]
    fn nested_number_arrays_parse_back() {
        let value = json!([[1, 2], [3], [], "s", true]);
        let text = layout(&value);
        let back: serde_json::Value = serde_json::from_str(&text).expect("the layout is JSON");
        assert_eq!(back, value);
    }
}
