//! Where a value stands in the file the user wrote: dotted paths resolved to line numbers.
//!
//! Serde reports syntax and type errors with their span; the validator's own checks (a range, a
//! window, a pair of fields that exclude each other) run on typed values that no longer carry
//! one. Rather than wrapping every field in `Spanned`, each problem names its path
//! (`event[2].sensor.noise`, `plant.vehicle.mass_kg`) and this module finds it in a span-keeping
//! parse of the same text. A path the text does not contain (a default, a sweep override)
//! resolves to its nearest written ancestor.

use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// One step of a path: a key or an array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array element.
    Index(usize),
}

/// Parses `a.b[2].c` into segments.
pub fn parse_path(path: &str) -> Vec<Seg> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let mut rest = part;
        if let Some(i) = rest.find('[') {
            if i > 0 {
                out.push(Seg::Key(rest[..i].to_string()));
            }
            rest = &rest[i..];
            while let Some(stripped) = rest.strip_prefix('[') {
                let Some(end) = stripped.find(']') else { break };
                if let Ok(n) = stripped[..end].parse() {
                    out.push(Seg::Index(n));
                }
                rest = &stripped[end + 1..];
            }
        } else if !rest.is_empty() {
            out.push(Seg::Key(rest.to_string()));
        }
    }
    out
}

/// Line numbers of paths in one text.
pub struct Lines<'t> {
    text: &'t str,
    doc: Option<Spanned<DeTable<'t>>>,
}

impl<'t> Lines<'t> {
    /// Indexes `text` (a text that does not parse resolves every path to no line).
    pub fn new(text: &'t str) -> Self {
        Self { text, doc: DeTable::parse(text).ok() }
    }

    /// 1-based line of a byte offset.
    pub fn line_of_offset(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        self.text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() + 1
    }

    /// The line of the deepest part of `path` the text contains.
    pub fn line(&self, path: &str) -> Option<usize> {
        let doc = self.doc.as_ref()?;
        let mut span = None;
        let mut table: Option<&DeTable<'t>> = Some(doc.get_ref());
        let mut value: Option<&DeValue<'t>> = None;
        for seg in parse_path(path) {
            let next: Option<&Spanned<DeValue<'t>>> = match (&seg, table, value) {
                (Seg::Key(k), Some(t), _) => t.get(k.as_str()),
                (Seg::Index(i), _, Some(DeValue::Array(a))) => a.get(*i),
                _ => None,
            };
            let Some(n) = next else { break };
            span = Some(n.span());
            value = Some(n.get_ref());
            table = match n.get_ref() {
                DeValue::Table(t) => Some(t),
                _ => None,
            };
        }
        span.map(|s| self.line_of_offset(s.start))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_resolve_to_the_line_written() {
        let text = "name = \"x\"\n[initial]\nsoc = 1.9\n\n[[event]]\nat_s = 1\n[[event]]\nat_s = 2\nsensor = { signal = \"soc\", noise = nan }\n[plant.vehicle]\n\nmass_kg = 1e300\n";
        let l = Lines::new(text);
        assert_eq!(l.line("initial.soc"), Some(3));
        assert_eq!(l.line("event[1]"), Some(7));
        assert_eq!(l.line("event[1].sensor.noise"), Some(9));
        assert_eq!(l.line("plant.vehicle.mass_kg"), Some(12));
        // Not written: the nearest ancestor.
        assert_eq!(l.line("plant.vehicle.wheel_radius_m"), l.line("plant.vehicle"));
        assert_eq!(l.line("run.rate_hz"), None);
        assert_eq!(
            parse_path("a.b[2][3].c"),
            [Seg::Key("a".into()), Seg::Key("b".into()), Seg::Index(2), Seg::Index(3), Seg::Key("c".into())]
        );
    }
}
