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

/// A key the target type does not know, found by [`deserialize_reporting_unknown`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownKey {
    /// Dotted path of the key (`event[0].surface.typo`).
    pub path: String,
    /// Byte offset of the key in the text.
    pub offset: usize,
    /// Serde's message (`unknown field `typo`, expected …`).
    pub message: String,
}

/// Deserialises `text`, carrying on past unknown keys: serde's `deny_unknown_fields` stops at the
/// first one, so each is found from the error's span in a span-keeping parse, taken out of that
/// parse, and the rest deserialised again, until the text deserialises or fails for another
/// reason (returned as the error, with its span in `text`). At most `max` keys are collected
/// (each round deserialises the whole document again); past them the next error is returned as
/// it is.
pub fn deserialize_reporting_unknown<T>(text: &str, max: usize) -> (Result<T, toml::de::Error>, Vec<UnknownKey>)
where
    T: for<'de> serde::Deserialize<'de>,
{
    let mut doc = match DeTable::parse(text) {
        Ok(doc) => doc,
        Err(e) => return (Err(e), Vec::new()),
    };
    let mut unknown = Vec::new();
    loop {
        let e = match T::deserialize(toml::de::Deserializer::from(doc.clone())) {
            Ok(v) => return (Ok(v), unknown),
            Err(e) => e,
        };
        let found = if unknown.len() < max { unknown_key(&e, &doc) } else { None };
        let Some((path, offset)) = found else { return (Err(e), unknown) };
        if !remove(doc.get_mut(), &path) {
            return (Err(e), unknown);
        }
        unknown.push(UnknownKey { path: render_path(&path), offset, message: e.message().trim().to_string() });
    }
}

/// The path and offset of the key an "unknown field" error is about: the key of that name whose
/// own span holds the error (a struct's field), or else the one in the table whose span the
/// error has (an internally tagged enum reads its table whole and reports no key span).
fn unknown_key(e: &toml::de::Error, doc: &Spanned<DeTable<'_>>) -> Option<(Vec<Seg>, usize)> {
    let span = e.span()?;
    let name = e.message().strip_prefix("unknown field `")?.split('`').next()?;
    let mut at_key = None;
    let mut in_table = None;
    let mut path = Vec::new();
    find_key(doc.get_ref(), doc.span(), name, &span, &mut path, &mut at_key, &mut in_table);
    at_key.or(in_table)
}

type Found = Option<(Vec<Seg>, usize)>;

fn find_key(
    table: &DeTable<'_>,
    table_span: std::ops::Range<usize>,
    name: &str,
    err: &std::ops::Range<usize>,
    path: &mut Vec<Seg>,
    at_key: &mut Found,
    in_table: &mut Found,
) {
    for (k, v) in table.iter() {
        path.push(Seg::Key(k.get_ref().to_string()));
        if k.get_ref() == name {
            let ks = k.span();
            if at_key.is_none() && ks.contains(&err.start) {
                *at_key = Some((path.clone(), ks.start));
            } else if in_table.is_none() && table_span == *err {
                *in_table = Some((path.clone(), ks.start));
            }
        }
        find_value(v, name, err, path, at_key, in_table);
        path.pop();
    }
}

fn find_value(
    v: &Spanned<DeValue<'_>>,
    name: &str,
    err: &std::ops::Range<usize>,
    path: &mut Vec<Seg>,
    at_key: &mut Found,
    in_table: &mut Found,
) {
    match v.get_ref() {
        DeValue::Table(t) => find_key(t, v.span(), name, err, path, at_key, in_table),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                find_value(item, name, err, path, at_key, in_table);
                path.pop();
            }
        }
        _ => {}
    }
}

/// Takes the key at `path` out of `table`; whether it was there.
fn remove(table: &mut DeTable<'_>, path: &[Seg]) -> bool {
    let Some((Seg::Key(last), parents)) = path.split_last() else { return false };
    let mut value: Option<&mut DeValue<'_>> = None;
    let mut table = Some(table);
    for seg in parents {
        let next = match (seg, table, value) {
            (Seg::Key(k), Some(t), _) => t.get_mut(k.as_str()).map(|n| n.get_mut()),
            (Seg::Index(i), _, Some(DeValue::Array(a))) => a.get_mut(*i).map(|n| n.get_mut()),
            _ => None,
        };
        let Some(n) = next else { return false };
        match n {
            DeValue::Table(t) => {
                table = Some(t);
                value = None;
            }
            other => {
                table = None;
                value = Some(other);
            }
        }
    }
    table.is_some_and(|t| t.remove(last.as_str()).is_some())
}

/// `a.b[2].c` from segments.
pub fn render_path(path: &[Seg]) -> String {
    let mut out = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
            Seg::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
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
