//! "Did you mean" suggestions: the closest known name by edit distance.

/// Levenshtein distance between two short ASCII-ish strings.
pub fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cost = usize::from(ca != *cb);
            cur[j + 1] = (prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate closest to `name`, if it is close enough to be a likely typo.
pub fn closest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .filter(|c| *c != name)
        .map(|c| (distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, c)| (*d, c.len()))
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_find_their_name() {
        assert_eq!(distance("kitten", "sitting"), 3);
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
    }
}
