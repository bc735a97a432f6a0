//! The nesting guard that runs before pest: a cheap scan of the raw text for bracket depth
//! and nested `if`s, so that neither pest nor any later pass recurses deeper than
//! [`MAX_NESTING`]. It knows only brackets, `//` comments, strings and the word `if`.

use crate::diag::{Diagnostic, FileId, Span};

/// The deepest nesting of brackets (and `if` expressions) accepted in one file.
pub const MAX_NESTING: usize = 200;

/// Returns an E0906 diagnostic at the first place where nesting exceeds [`MAX_NESTING`].
pub fn check_nesting(file: FileId, text: &str) -> Option<Diagnostic> {
    let bytes = text.as_bytes();
    // One counter of open `if`s per open bracket: a bracket closes the `if`s opened inside it.
    let mut if_counts: Vec<usize> = vec![0];
    let mut depth_total = 0usize;
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' | b'[' | b'{' => {
                if_counts.push(0);
                depth_total += 1;
            }
            b')' | b']' | b'}' if if_counts.len() > 1 => {
                let closed = if_counts.pop().unwrap_or(0);
                depth_total = depth_total.saturating_sub(closed + 1);
            }
            // A lone `=` (not `==`, `<=`, `-=`...) or `;` starts a new statement: no `if`
            // expression spans one, so the `if`s counted so far are closed.
            b'=' if bytes.get(i + 1) != Some(&b'=')
                && (i == 0 || !matches!(bytes[i - 1], b'=' | b'<' | b'>' | b'!' | b'-' | b'+')) =>
            {
                if let Some(last) = if_counts.last_mut() {
                    depth_total -= *last;
                    *last = 0;
                }
            }
            b';' => {
                if let Some(last) = if_counts.last_mut() {
                    depth_total -= *last;
                    *last = 0;
                }
            }
            b'i' if bytes.get(i + 1) == Some(&b'f')
                && !bytes
                    .get(i + 2)
                    .is_some_and(|b| b.is_ascii_alphanumeric() || *b == b'_')
                && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_')) =>
            {
                if let Some(last) = if_counts.last_mut() {
                    *last += 1;
                    depth_total += 1;
                }
            }
            _ => {}
        }
        if depth_total > MAX_NESTING {
            let span = Span::new(file, i..i + 1);
            return Some(
                Diagnostic::error("E0906", "nested too deeply")
                    .with_primary(span, format!("nesting exceeds {MAX_NESTING} levels here"))
                    .with_help("split the expression with `let` bindings or constants"),
            );
        }
        i += 1;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_parens_are_caught_at_the_first_excess() {
        let text = "(".repeat(MAX_NESTING + 5);
        let diag = check_nesting(FileId(0), &text).expect("too deep");
        assert_eq!(diag.code, "E0906");
        assert_eq!(
            diag.primary_span().map(|s| s.start),
            Some(MAX_NESTING as u32)
        );
    }

    #[test]
    fn brackets_that_close_do_not_accumulate() {
        let text = "(a) ".repeat(10_000);
        assert!(check_nesting(FileId(0), &text).is_none());
    }

    #[test]
    fn nested_ifs_count_and_semicolons_reset() {
        let deep = "if a then ".repeat(MAX_NESTING + 1);
        assert!(check_nesting(FileId(0), &deep).is_some());
        let flat = "let x = if a then 1 else 2\n".repeat(1000);
        assert!(check_nesting(FileId(0), &flat).is_none());
        assert!(check_nesting(FileId(0), "// ((((((\n \"((((\" diff").is_none());
    }
}
