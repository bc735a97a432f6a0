//! Diagnostics as JSON, for `ocp check --json` and `ocp solve --json` when a mission does not
//! compile: the same facts the rendered text shows (code, severity, message, where, labels,
//! notes, help), with 1-based lines and columns (columns in characters). The document's
//! fields are a contract (docs/solution-format.md, "Diagnostics").

use super::{render_plain, Diagnostic, Severity, SourceMap, Span};
use serde_json::{json, Value};

/// One position as `(file, line, column, end_line, end_column)`, all `null` for a span that
/// points nowhere.
fn place(sources: &SourceMap, span: Span) -> (Value, Value, Value, Value, Value) {
    let file = sources.get(span.file);
    let start = sources.line_col(span);
    let end = sources.line_col(Span {
        start: span.end,
        ..span
    });
    match (file, start, end) {
        (Some(f), Some((l, c)), Some((el, ec))) if !span.is_dummy() => {
            (json!(f.name), json!(l), json!(c), json!(el), json!(ec))
        }
        _ => (
            Value::Null,
            Value::Null,
            Value::Null,
            Value::Null,
            Value::Null,
        ),
    }
}

/// One diagnostic as a JSON object.
pub fn diagnostic_json(sources: &SourceMap, d: &Diagnostic) -> Value {
    let severity = match d.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
        Severity::Note => "note",
    };
    let labels: Vec<Value> = d
        .labels
        .iter()
        .map(|l| {
            let (file, line, column, end_line, end_column) = place(sources, l.span);
            json!({
                "primary": l.primary,
                "message": l.message,
                "file": file,
                "line": line,
                "column": column,
                "end_line": end_line,
                "end_column": end_column,
            })
        })
        .collect();
    let at = d.primary_span().unwrap_or(Span::DUMMY);
    let (file, line, column, end_line, end_column) = place(sources, at);
    json!({
        "code": d.code,
        "severity": severity,
        "message": d.message,
        "file": file,
        "line": line,
        "column": column,
        "end_line": end_line,
        "end_column": end_column,
        "labels": labels,
        "notes": d.notes,
        "help": d.help,
        "rendered": render_plain(sources, std::slice::from_ref(d)),
    })
}

/// The document of a mission that did not compile (or that the transcription rejected):
/// `status` is `compile_error` or `transcription_error`, `message` counts the errors.
pub fn diagnostics_document(
    mission: &str,
    status: &str,
    sources: &SourceMap,
    diags: &[Diagnostic],
) -> Value {
    let errors = diags.iter().filter(|d| d.is_error()).count();
    let warnings = diags
        .iter()
        .filter(|d| d.severity == Severity::Warning)
        .count();
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    json!({
        "format_version": 1,
        "mission": mission,
        "status": status,
        "message": format!("{}, {}", plural(errors, "error"), plural(warnings, "warning")),
        "errors": errors,
        "warnings": warnings,
        "diagnostics": diags.iter().map(|d| diagnostic_json(sources, d)).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_diagnostic_has_its_place_labels_and_help() {
        let mut sources = SourceMap::new();
        let f = sources.add("a.ocp", "const x = 1\nconst y = x + zz\n");
        let d = Diagnostic::error("E0201", "cannot find `zz` in this scope")
            .with_primary(Span::new(f, 26..28), "not found")
            .with_secondary(Span::new(f, 6..7), "x is here")
            .with_note("a note")
            .with_help("did you mean `x`?");
        let v = diagnostic_json(&sources, &d);
        assert_eq!(v["code"], "E0201");
        assert_eq!(v["severity"], "error");
        assert_eq!(v["file"], "a.ocp");
        assert_eq!(
            (v["line"].as_u64(), v["column"].as_u64()),
            (Some(2), Some(15))
        );
        assert_eq!(v["end_column"].as_u64(), Some(17));
        assert_eq!(v["labels"][1]["line"].as_u64(), Some(1));
        assert_eq!(v["labels"][1]["primary"], false);
        assert_eq!(v["notes"][0], "a note");
        assert_eq!(v["help"], "did you mean `x`?");
        let none = diagnostic_json(&sources, &Diagnostic::error("E0901", "empty"));
        assert!(none["line"].is_null() && none["help"].is_null());
        let doc = diagnostics_document("a.ocp", "compile_error", &sources, &[d]);
        assert_eq!(doc["errors"].as_u64(), Some(1));
        assert_eq!(doc["message"], "1 error, 0 warnings");
    }
}
