//! "Did you mean" suggestions: the closest known word by edit distance, where swapping two
//! neighbouring letters counts as one edit (`boots` for `boost`), and, failing that, a word of
//! which the name is an abbreviation or an extension (`max_iter` for `max_iterations`, `mass`
//! for `m`). Language-agnostic: the callers say which words are candidates.

/// The optimal-string-alignment distance (Damerau-Levenshtein without re-edits of a moved
/// pair): insertions, deletions, substitutions and transpositions of neighbours count one each.
pub fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    // rows[i][j]: distance between a[..i] and b[..j]; three rows suffice.
    let width = b.len() + 1;
    let mut before: Vec<usize> = vec![0; width];
    let mut prev: Vec<usize> = (0..width).collect();
    let mut cur = vec![0; width];
    for i in 1..=a.len() {
        cur[0] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut d = (prev[j - 1] + cost).min(prev[j] + 1).min(cur[j - 1] + 1);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d = d.min(before[j - 2] + 1);
            }
            cur[j] = d;
        }
        std::mem::swap(&mut before, &mut prev);
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate closest to `name` by [`distance`], if it is close enough to be a likely
/// typo (a third of the name's length, at least one edit); shorter candidates win ties.
pub fn closest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .filter(|c| *c != name)
        .map(|c| (distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, c)| (*d, c.len()))
        .map(|(_, c)| c)
}

/// Like [`closest`], and when no candidate is that close, one the name abbreviates or
/// extends: a candidate that starts with the name (`max_iter` → `max_iterations`, for names
/// of three characters or more), or else the longest candidate that the name starts with
/// (`mass` → `m`). Candidates are compared without case for the second step.
pub fn closest_or_prefix<'a>(
    name: &str,
    candidates: impl Iterator<Item = &'a str> + Clone,
) -> Option<&'a str> {
    if let Some(c) = closest(name, candidates.clone()) {
        return Some(c);
    }
    let lower = name.to_lowercase();
    let extended = candidates
        .clone()
        .filter(|c| *c != name && lower.chars().count() >= 3)
        .filter(|c| c.to_lowercase().starts_with(&lower))
        .min_by_key(|c| c.len());
    // A candidate the name starts with as written wins over one it starts with in another
    // case (`time` is `t` before `T`); the longest wins among each.
    extended.or_else(|| {
        candidates
            .filter(|c| *c != name && !c.is_empty())
            .filter(|c| lower.starts_with(&c.to_lowercase()))
            .max_by_key(|c| (name.starts_with(*c), c.len()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_find_their_name() {
        assert_eq!(distance("kitten", "sitting"), 3);
        assert_eq!(distance("boots", "boost"), 1);
        assert_eq!(distance("ab", "ba"), 1);
        assert_eq!(distance("", "abc"), 3);
        assert_eq!(
            closest("thrsut", ["thrust", "drag"].into_iter()),
            Some("thrust")
        );
        assert_eq!(closest("velocity", ["drag", "mass"].into_iter()), None);
        assert_eq!(
            closest("thust", ["thrust", "drag"].into_iter()),
            Some("thrust")
        );
        assert_eq!(closest("x", ["y"].into_iter()), Some("y"));
        assert_eq!(
            closest("boots", ["boost", "coast"].into_iter()),
            Some("boost")
        );
        assert_eq!(
            closest("maximise", ["maximize", "minimize"].into_iter()),
            Some("maximize")
        );
    }

    #[test]
    fn abbreviations_and_extensions_are_found_when_no_typo_is_close() {
        let keys = ["sqp.max_iterations", "sqp.tolerance"];
        assert_eq!(
            closest_or_prefix("sqp.max_iter", keys.into_iter()),
            Some("sqp.max_iterations")
        );
        assert_eq!(
            closest_or_prefix("mass", ["h", "v", "m"].into_iter()),
            Some("m")
        );
        assert_eq!(closest_or_prefix("velocity", ["h", "m"].into_iter()), None);
        assert_eq!(closest_or_prefix("sec", ["s", "m"].into_iter()), Some("s"));
        assert_eq!(closest_or_prefix("time", ["T", "t"].into_iter()), Some("t"));
        assert_eq!(
            closest_or_prefix("thrust", ["T", "h"].into_iter()),
            Some("T")
        );
    }
}
