//! Hints for syntax errors: what a writer used to another language typed (`**` for `^`, `,`
//! between statements, `:=`, `#` comments, `and` for `&&`), an interval without its comma, a
//! misspelled keyword (`maximise`), and
//! brackets left open across a line (the error then points at the `[` or `(`, not at the next
//! line's first word).

use crate::diag::{suggest, Diagnostic, FileId, Span};

/// Keywords that start an item, the candidates when the parser expected an item.
pub(super) const ITEM_KEYWORDS: &[&str] = &[
    "import",
    "include",
    "const",
    "fn",
    "table",
    "model",
    "param",
    "phase",
    "branch",
    "minimize",
    "maximize",
    "constraints",
    "output",
    "settings",
    "solve",
];

/// What the parser found and expected, for the hints.
pub(super) struct Found<'a> {
    pub file: FileId,
    pub text: &'a str,
    /// The byte offset of the error.
    pub pos: usize,
    /// The expectations in the user's words (`` `}` ``, "a name").
    pub expected: &'a [&'a str],
    /// Whether an item may start here (the expectations were folded into "an item").
    pub item: bool,
}

impl<'a> Found<'a> {
    fn rest(&self) -> &'a str {
        self.text.get(self.pos..).unwrap_or("")
    }

    fn before(&self) -> &'a str {
        self.text.get(..self.pos).unwrap_or("")
    }

    /// The word (letters, digits, `_`) at the error, if one starts there.
    fn word(&self) -> Option<&'a str> {
        let rest = self.rest();
        let len = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        (len > 0 && rest.starts_with(|c: char| c.is_ascii_alphabetic())).then(|| &rest[..len])
    }

    fn expects(&self, words: &str) -> bool {
        self.expected.contains(&words)
    }
}

/// `diag` with the first hint that fits the error, if any.
pub(super) fn add_hints(diag: Diagnostic, f: &Found) -> Diagnostic {
    if let Some(d) = unclosed_bracket(&diag, f) {
        return d;
    }
    if diag.help.is_some() {
        return diag;
    }
    let rest = f.rest();
    if rest.starts_with('*') && f.before().ends_with('*') {
        return diag.with_help("a power is written `^`: `v^2`, not `v**2`");
    }
    if rest.starts_with(',') && f.expects("`}`") {
        return diag.with_help(
            "statements in a block are separated by newlines or `;`, not `,`: `{ h = 1 [m]; v = 0 [m/s] }`",
        );
    }
    if rest.starts_with('=') {
        let before = f.before().trim_end();
        if let Some(word) = ["nodes", "path_points"]
            .iter()
            .find(|w| before.ends_with(*w))
        {
            return diag.with_help(format!(
                "the count follows `{word}` without `=`: `{word} 20`"
            ));
        }
    }
    if f.expects("`:`") {
        let line = f.before().rsplit('\n').next().unwrap_or("").trim_start();
        if let Some(kw) = ["phase", "branch"].iter().find(|k| line.starts_with(*k)) {
            return diag.with_help(format!(
                "a {kw} names its model after `:`: `{kw} NAME: MODEL {{ ... }}`"
            ));
        }
    }
    if rest.starts_with('[') && f.before().trim_end().ends_with(']') {
        return diag.with_help(
            "a unit follows a number, not an interval: `in [0.01 [s], 1 [s]]` (a plain number takes the declared unit)",
        );
    }
    if rest.starts_with(":=") {
        return diag.with_help("a value is given with `=`, not `:=`");
    }
    if f.expects("`,`")
        && rest.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '.')
        && innermost_open(f.text, f.pos, b'[', b']')
            .and_then(|at| f.text.get(at..f.pos))
            .is_some_and(|between| !between.contains('\n'))
    {
        return diag.with_help("the two bounds of an interval are separated by `,`: `[lo, hi]`");
    }
    if rest.starts_with('#') {
        return diag.with_help("comments start with `//`");
    }
    if let Some(word) = f.word() {
        if word == "guess" && f.expects("`der`") {
            return diag.with_help(
                "a model has no guesses: a phase gives them, `guess { m = 1 [kg] }` in its body",
            );
        }
        if let Some(hint) = foreign_word(word) {
            return diag.with_help(hint);
        }
        if let Some(k) = misspelled_keyword(word, f) {
            return diag.with_help(format!("did you mean `{k}`?"));
        }
    }
    if let Some((number, word)) = number_then_word(f) {
        let help = format!("a number's unit is written in brackets: `{number} [{word}]`");
        // The word's offset in the file (both are slices of `f.text`).
        let at = word.as_ptr() as usize - f.text.as_ptr() as usize;
        if at == f.pos {
            return diag.with_help(help);
        }
        // Found further on (the next line's `}`): the bare unit is the cause.
        let found = diag
            .primary_span()
            .unwrap_or(Span::new(f.file, f.pos..f.pos));
        return Diagnostic::error(
            "E0101",
            format!("a unit without brackets: `{number} {word}`"),
        )
        .with_primary(Span::new(f.file, at..at + word.len()), "not in brackets")
        .with_secondary(found, "the parser stopped here")
        .with_help(help);
    }
    diag
}

/// A number followed by a bare word (`600 km`) just before the error, or at it: a unit
/// without its brackets.
fn number_then_word<'a>(f: &Found<'a>) -> Option<(&'a str, &'a str)> {
    // The code before the error on its line, or on the last line with code before it.
    let code_of = |line: &'a str| line.split("//").next().unwrap_or("").trim_end();
    let before = f.text.get(..f.pos)?;
    let mut lines = before.rsplit('\n');
    let current = lines.next().unwrap_or("");
    let (text, word_at_error) = match (code_of(current), f.word()) {
        (c, Some(w))
            if c.ends_with(|ch: char| ch.is_ascii_digit()) && current.ends_with([' ', '\t']) =>
        {
            (current, Some(w))
        }
        (c, _) if !c.trim().is_empty() => (c, None),
        _ => (lines.map(code_of).find(|l| !l.trim().is_empty())?, None),
    };
    let (head, word) = match word_at_error {
        // The unit as written from the error on: `m/s^2`.
        Some(w) => {
            let rest = f.rest();
            let len = rest
                .find(|c: char| !(c.is_ascii_alphanumeric() || "*/^-".contains(c)))
                .unwrap_or(rest.len());
            (text, rest.get(..len).unwrap_or(w))
        }
        None => {
            let word_start = text
                .rfind(|c: char| !c.is_ascii_alphabetic())
                .map_or(0, |i| i + 1);
            let word = text.get(word_start..)?;
            (text.get(..word_start)?, word)
        }
    };
    if word.is_empty() || !head.ends_with(' ') {
        return None;
    }
    let head = head.trim_end();
    let number_start = head
        .rfind(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e'))
        .map_or(0, |i| i + 1);
    let number = head.get(number_start..)?;
    number
        .starts_with(|c: char| c.is_ascii_digit())
        .then_some((number, word))
}

/// Words of other languages that have a spelling here.
fn foreign_word(word: &str) -> Option<&'static str> {
    Some(match word {
        "and" => "conditions are joined with `&&`: `a > 0 && b > 0`",
        "or" => "conditions are joined with `||`: `a > 0 || b > 0`",
        "not" => "a condition is negated with `!`: `!(a > 0)`",
        "elif" | "elseif" | "elsif" => "write `else if c then ...`",
        "var" | "val" | "def" => {
            "a value is named with `let NAME = ...` in a model, or `const NAME = ...`"
        }
        "function" | "func" | "fun" => "a function is declared with `fn NAME(x) = ...`",
        _ => return None,
    })
}

/// The keyword the parser expected here that `word` misspells, if one is close.
fn misspelled_keyword(word: &str, f: &Found) -> Option<&'static str> {
    let expected = f.expected.iter().filter_map(|w| {
        let inner = w.strip_prefix('`')?.strip_suffix('`')?;
        inner
            .chars()
            .all(|c| c.is_ascii_alphabetic() || c == '_')
            .then_some(inner)
    });
    let mut candidates: Vec<&str> = expected.collect();
    if f.item {
        candidates.extend(ITEM_KEYWORDS);
    }
    let found = suggest::closest(word, candidates.iter().copied())?;
    // Back to a 'static str: every candidate is one of the grammar's keywords.
    ITEM_KEYWORDS
        .iter()
        .chain(BLOCK_KEYWORDS)
        .copied()
        .find(|k| *k == found)
}

/// Keywords that start statements inside models, phases, blocks and solve steps.
const BLOCK_KEYWORDS: &[&str] = &[
    "state",
    "control",
    "let",
    "der",
    "nominal",
    "in",
    "guess",
    "after",
    "from",
    "start",
    "end",
    "duration",
    "free",
    "initial",
    "final",
    "at",
    "tau",
    "path",
    "bounds",
    "nodes",
    "path_points",
    "jump",
    "fixed",
    "until",
    "then",
    "else",
    "step",
    "without",
    "set",
    "as",
    "csv",
];

/// An error that expects a closing `]` or `)` on a later line than the bracket it would
/// close: the bracket is the cause, so the error points at it.
fn unclosed_bracket(diag: &Diagnostic, f: &Found) -> Option<Diagnostic> {
    let (open, close, what) = if f.expects("`]`") {
        (b'[', b']', "`[`")
    } else if f.expects("`)`") {
        (b'(', b')', "`(`")
    } else {
        return None;
    };
    let at = innermost_open(f.text, f.pos, open, close)?;
    let between = f.text.get(at..f.pos)?;
    if !between.contains('\n') {
        return None;
    }
    let closer = char::from(close);
    let found = diag
        .labels
        .iter()
        .find(|l| l.primary)
        .map(|l| l.span)
        .unwrap_or(Span::new(f.file, f.pos..f.pos));
    let unit = open == b'[' && looks_like_unit(between);
    let message = if unit {
        format!("unclosed {what} in a unit")
    } else {
        format!("unclosed {what}")
    };
    let help = if unit {
        "close the unit on the same line: `1 [m/s^2]`".to_string()
    } else {
        format!("add the missing `{closer}`")
    };
    Some(
        Diagnostic::error("E0101", message)
            .with_primary(
                Span::new(f.file, at..at + 1),
                format!("this {what} is not closed"),
            )
            .with_secondary(found, format!("expected `{closer}` before this"))
            .with_help(help),
    )
}

/// Whether the text after a `[` reads as a unit (`m/s^2`) rather than an interval.
fn looks_like_unit(after_open: &str) -> bool {
    let line = after_open
        .get(1..)
        .unwrap_or("")
        .lines()
        .next()
        .unwrap_or("");
    !line.trim().is_empty()
        && line
            .trim()
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "*/^-() ".contains(c))
        && line
            .trim()
            .starts_with(|c: char| c.is_ascii_alphabetic() || c == '1')
}

/// The byte offset of the innermost `open` still unclosed at `pos` (comments and strings
/// skipped).
pub(super) fn innermost_open(text: &str, pos: usize, open: u8, close: u8) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut stack = Vec::new();
    let mut i = 0;
    while i < pos.min(bytes.len()) {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b if b == open => stack.push(i),
            b if b == close => {
                stack.pop();
            }
            _ => {}
        }
        i += 1;
    }
    stack.pop()
}
