//! Rendering of diagnostics with codespan-reporting: the only place that turns a `Diagnostic`
//! into text. Plain text for pipes and snapshots, colour for terminals (chosen by the caller).

use super::{Diagnostic, Severity, SourceMap};
use codespan_reporting::diagnostic::{self as cs, LabelStyle};
use codespan_reporting::files::SimpleFiles;
use codespan_reporting::term::{self, termcolor::WriteColor, Config};

fn to_codespan(diag: &Diagnostic, n_files: usize) -> cs::Diagnostic<usize> {
    let severity = match diag.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
        Severity::Note => cs::Severity::Note,
    };
    let labels = diag
        .labels
        .iter()
        .filter(|l| !l.span.is_dummy() && (l.span.file.0 as usize) < n_files)
        .map(|l| {
            let style = if l.primary {
                LabelStyle::Primary
            } else {
                LabelStyle::Secondary
            };
            cs::Label::new(style, l.span.file.0 as usize, l.span.range()).with_message(&l.message)
        })
        .collect();
    let mut notes = diag.notes.clone();
    if let Some(help) = &diag.help {
        notes.push(format!("help: {help}"));
    }
    cs::Diagnostic::new(severity)
        .with_code(diag.code)
        .with_message(&diag.message)
        .with_labels(labels)
        .with_notes(notes)
}

fn files_of(sources: &SourceMap) -> SimpleFiles<&str, &str> {
    let mut files = SimpleFiles::new();
    for f in sources.files() {
        files.add(f.name.as_str(), f.text.as_str());
    }
    files
}

/// Renders diagnostics as plain text (no colour): what pipes, logs and snapshot tests see.
pub fn render_plain(sources: &SourceMap, diags: &[Diagnostic]) -> String {
    let files = files_of(sources);
    let config = Config::default();
    let mut out = String::new();
    for d in diags {
        let cd = to_codespan(d, sources.files().len());
        if term::emit_to_string(&mut out, &config, &files, &cd).is_err() {
            // A span outside its file (a bug upstream) must not hide the message itself.
            out.push_str(&format!("error[{}]: {}\n", d.code, d.message));
        }
    }
    out
}

/// Renders diagnostics to a colour-capable writer (e.g. termcolor's `StandardStream`).
pub fn render_to(
    writer: &mut dyn WriteColor,
    sources: &SourceMap,
    diags: &[Diagnostic],
) -> std::io::Result<()> {
    let files = files_of(sources);
    let config = Config::default();
    for d in diags {
        let cd = to_codespan(d, sources.files().len());
        if term::emit_to_write_style(writer, &config, &files, &cd).is_err() {
            writeln!(writer, "error[{}]: {}", d.code, d.message)?;
        }
    }
    Ok(())
}
