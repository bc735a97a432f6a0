//! Wrapping `ocp explain`'s text to the terminal: paragraphs are filled to the width, lines
//! that start with a space (the examples) are kept as written.

/// The width to wrap to: `COLUMNS` if set, else the terminal's on stdout, else 80; at least
/// 40 and at most 100 columns (long lines read badly).
pub fn width() -> usize {
    let env = std::env::var("COLUMNS")
        .ok()
        .and_then(|c| c.trim().parse::<usize>().ok());
    env.or_else(terminal_width)
        .filter(|&w| w > 0)
        .unwrap_or(80)
        .clamp(40, 100)
}

#[cfg(unix)]
fn terminal_width() -> Option<usize> {
    rustix::termios::tcgetwinsize(std::io::stdout())
        .ok()
        .map(|w| usize::from(w.ws_col))
}

#[cfg(not(unix))]
fn terminal_width() -> Option<usize> {
    None
}

/// `text` with every line that does not start with whitespace filled to `width` columns
/// (words are never split; a word longer than the width stands on its own line).
pub fn wrap(text: &str, width: usize) -> String {
    let mut out = String::with_capacity(text.len() + text.len() / width.max(1));
    for line in text.split('\n') {
        if line.starts_with(char::is_whitespace) || line.chars().count() <= width {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let mut col = 0;
        for word in line.split(' ').filter(|w| !w.is_empty()) {
            let n = word.chars().count();
            if col > 0 && col + 1 + n > width {
                out.push('\n');
                col = 0;
            } else if col > 0 {
                out.push(' ');
                col += 1;
            }
            out.push_str(word);
            col += n;
        }
        out.push('\n');
    }
    // `split` yields one piece after the final newline: drop the newline added for it.
    out.pop();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paragraphs_are_filled_and_examples_kept() {
        let text = "one two three four five six\n\n    const x = 1 [m] + 2 [m] + 3 [m]\n";
        assert_eq!(
            wrap(text, 10),
            "one two\nthree four\nfive six\n\n    const x = 1 [m] + 2 [m] + 3 [m]\n"
        );
        assert_eq!(wrap("short\n", 80), "short\n");
        assert_eq!(
            wrap("averyveryverylongword x", 5),
            "averyveryverylongword\nx"
        );
    }
}
