//! The long explanations of every code `ocp` can emit, printed by `ocp explain CODE`: a title,
//! the text, a wrong example and the same example fixed. One table (`codes`), so that
//! docs/errors.md and the tests can check that every code in the source is here.

mod codes;

pub use codes::CODES;

/// One code's explanation.
#[derive(Clone, Copy, Debug)]
pub struct Code {
    /// `E0301`, `W0709`.
    pub code: &'static str,
    /// A few words, as docs/errors.md lists them.
    pub title: &'static str,
    /// What the code means, why, and how to fix it: one paragraph.
    pub text: &'static str,
    /// A mission (or a file of one) that gives the code.
    pub wrong: &'static str,
    /// The same, fixed.
    pub fixed: &'static str,
}

/// The explanation of `code` (case-insensitive), as printed by `ocp explain`: the text as one
/// line per paragraph (the caller wraps it), the examples indented by four spaces.
pub fn explain(code: &str) -> Option<String> {
    let code = code.to_ascii_uppercase();
    let c = CODES.iter().find(|c| c.code == code)?;
    let indent = |s: &str| -> String {
        s.lines()
            .map(|l| {
                if l.is_empty() {
                    String::new()
                } else {
                    format!("    {l}")
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let wrong = if c.wrong.trim().is_empty() {
        "    (an empty file)".to_string()
    } else {
        indent(&c.wrong.replace('\0', "\\0"))
    };
    Some(format!(
        "{}: {}\n\n{}\n\nWrong:\n\n{wrong}\n\nFixed:\n\n{}\n",
        c.code,
        c.title,
        c.text,
        indent(c.fixed)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_sorted() {
        // Sorted by number, E before W; a warning sits among the errors of its group.
        for w in CODES.windows(2) {
            let key = |c: &str| (c[1..].to_string(), c[..1].to_string());
            assert!(
                key(w[0].code) < key(w[1].code),
                "{} before {}",
                w[0].code,
                w[1].code
            );
        }
        let text = explain("e0301").unwrap_or_default();
        assert!(text.starts_with("E0301: dimension mismatch"), "{text}");
        assert!(
            text.contains("\nWrong:\n\n    const r = 6378 [km]\n"),
            "{text}"
        );
        assert!(text.contains("\nFixed:\n\n    "), "{text}");
        assert!(explain("E9999").is_none());
    }

    #[test]
    fn docs_errors_md_lists_every_code() {
        let table = include_str!("../../docs/errors.md");
        for c in CODES {
            assert!(
                table.contains(&format!("| {} | {} |", c.code, c.title.replace('\\', ""))),
                "{} missing from docs/errors.md",
                c.code
            );
        }
    }
}
