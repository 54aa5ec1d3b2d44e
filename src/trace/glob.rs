//! Channel selection by glob: `*` matches any run of characters (dots included),
//! `?` one character; several patterns (a list, or one string separated by commas)
//! select the union. An empty selector selects everything.

/// A set of glob patterns.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Selector {
    patterns: Vec<String>,
}

impl Selector {
    /// A selector from patterns; each may hold several, separated by commas.
    pub fn new<S: AsRef<str>>(patterns: &[S]) -> Self {
        let patterns = patterns
            .iter()
            .flat_map(|p| p.as_ref().split(','))
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(str::to_owned)
            .collect();
        Self { patterns }
    }

    /// Whether `name` is selected.
    pub fn matches(&self, name: &str) -> bool {
        self.patterns.is_empty() || self.patterns.iter().any(|p| glob_match(p, name))
    }
}

/// `*`/`?` matching, iterative with one backtrack point (linear in practice).
fn glob_match(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let n: Vec<char> = name.chars().collect();
    let (mut i, mut j) = (0usize, 0usize);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || p[i] == n[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs() {
        assert!(glob_match("mtc.*", "mtc.int"));
        assert!(!glob_match("mtc.*", "mtb.int"));
        assert!(glob_match("*.int", "a.b.int"));
        assert!(glob_match("m?c.int", "mtc.int"));
        assert!(!glob_match("m?c.int", "mc.int"));
        assert!(glob_match("*", ""));
        assert!(glob_match("a*b*c", "aXXbYYc"));
        assert!(!glob_match("a*b*c", "aXXbYY"));
        assert!(!glob_match("int", "mtc.int"));
        let s = Selector::new(&["mtc.*, *.field"]);
        assert!(s.matches("mtc.cos"));
        assert!(s.matches("perc.field"));
        assert!(!s.matches("ball.x"));
        assert!(Selector::new::<&str>(&[]).matches("anything"));
    }
}
