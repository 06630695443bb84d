//! `hilbench sweep merge DIR... --out DIR`: joins the tables of a grid's shards into the table one
//! process would have written, byte for byte, or refuses and says why.
//!
//! It refuses (exit 2, nothing written) folders of different grids (their `grid.json`s disagree),
//! a share given twice or missing, a share that did not finish (killed, interrupted, or still
//! running), and a table with a point missing, repeated, not of its share or with other values
//! than the grid gives; every problem is named. Rows are read as streams and copied as written
//! (see `table`), so a merge of a 10⁶-point grid holds no more than a row per shard.

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::bail;

use super::grid::{Grid, Param, Shard};
use super::manifest::{Counts, Manifest, State};
use super::plan::plural;
use super::runner::{lock_folder, prepare_folder};
use super::table::{Position, RawRow, TableReader, TableWriter};

/// Points named in a message at most; the count says how many there are.
const SHOWN_POINTS: usize = 8;

/// A shard folder.
struct Part {
    dir: PathBuf,
    manifest: Manifest,
    shard: Shard,
}

/// Joins the shards; exit 0 every point passed, 1 some failed a verdict, 2 some did not complete
/// or the merge was refused.
pub fn main(dirs: &[PathBuf], out: &Path) -> anyhow::Result<ExitCode> {
    if dirs.is_empty() {
        bail!("sweep merge: name the shard directories to join");
    }
    let parts = read_parts(dirs)?;
    let grid = grid_of(&parts[0].manifest)?;
    let mut problems = share_problems(&parts);
    if problems.is_empty() {
        for p in &parts {
            problems.extend(row_problems(p, &grid)?);
        }
    }
    if !problems.is_empty() {
        for p in &problems {
            eprintln!("hilbench: sweep merge: {p}");
        }
        bail!(
            "sweep merge: refused ({} {}); nothing was written to {}",
            problems.len(),
            plural(problems.len() as u64, "problem", "problems"),
            out.display()
        );
    }
    let out_abs = std::path::absolute(out)?;
    if let Some(p) = parts.iter().find(|p| std::path::absolute(&p.dir).is_ok_and(|d| d == out_abs)) {
        bail!(
            "sweep merge: --out {} is one of the shards it joins ({}): choose another folder",
            out.display(),
            p.dir.display()
        );
    }
    let _lock = prepare_folder(out)?;
    let counts = write_merged(&parts, &grid, out)?;
    let mut m = Manifest::new(parts[0].manifest.grid.clone(), None, grid.size());
    m.state = State::Finished;
    m.counts = counts;
    m.merged_from = parts.iter().map(|p| p.dir.display().to_string()).collect();
    m.write(out)?;
    println!(
        "merged {} {} from {} {} into {}: {} passed, {} failed a verdict, {} could not complete",
        counts.rows,
        plural(counts.rows, "point", "points"),
        parts.len(),
        plural(parts.len() as u64, "shard", "shards"),
        out.join("results.csv").display(),
        counts.passed,
        counts.failed,
        counts.not_completed
    );
    Ok(ExitCode::from(if counts.not_completed > 0 {
        2
    } else if counts.failed > 0 {
        1
    } else {
        0
    }))
}

/// Every folder's manifest; all of one grid, each a share of the same count.
fn read_parts(dirs: &[PathBuf]) -> anyhow::Result<Vec<Part>> {
    let mut parts: Vec<Part> = Vec::new();
    for d in dirs {
        let manifest = Manifest::read(d)?;
        let Some(s) = manifest.shard else {
            bail!("{}: a merged table, not a shard: give the shard folders it was merged from", d.display());
        };
        let shard = Shard { index: s.index, count: s.count };
        if let Some(first) = parts.first() {
            if manifest.grid_id != first.manifest.grid_id {
                let why = first.manifest.grid.difference(&manifest.grid).unwrap_or_else(|| "its grid differs".into());
                bail!("{}: not a shard of the grid of {}: {why}", d.display(), first.dir.display());
            }
            if shard.count != first.shard.count {
                bail!(
                    "{}: shard {shard}, but {} is shard {}: the shards of one run share their count",
                    d.display(),
                    first.dir.display(),
                    first.shard
                );
            }
        }
        parts.push(Part { dir: d.clone(), manifest, shard });
    }
    Ok(parts)
}

/// The grid a manifest defines (its points' values, to check rows against).
fn grid_of(m: &Manifest) -> anyhow::Result<Grid> {
    let params = m
        .grid
        .params
        .iter()
        .map(|p| Param::parse(&format!("{}={:?}..{:?}:{}", p.name, p.from, p.to, p.n)))
        .collect::<Result<Vec<_>, _>>()?;
    let g = Grid::new(params)?;
    if g.size() != m.grid.points {
        bail!("grid.json: {} points, but its parameters make {}", m.grid.points, g.size());
    }
    Ok(g)
}

/// Shares given twice or missing, and shares that did not finish.
fn share_problems(parts: &[Part]) -> Vec<String> {
    let count = parts[0].shard.count;
    let size = parts[0].manifest.grid.points;
    let mut by_share: BTreeMap<u64, Vec<&Part>> = BTreeMap::new();
    for p in parts {
        by_share.entry(p.shard.index).or_default().push(p);
    }
    let mut problems = Vec::new();
    for (index, ps) in &by_share {
        if ps.len() > 1 {
            let s = Shard { index: *index, count };
            let dirs: Vec<String> = ps.iter().map(|p| p.dir.display().to_string()).collect();
            problems.push(format!(
                "shard {s} is given {} times ({}): its {} would be duplicated",
                ps.len(),
                dirs.join(", "),
                some_points(s, size)
            ));
        }
    }
    let missing: Vec<u64> = (0..count).filter(|i| !by_share.contains_key(i)).collect();
    for &index in missing.iter().take(SHOWN_POINTS) {
        let s = Shard { index, count };
        problems.push(format!("shard {s} is missing (no folder given holds it): {}", some_points(s, size)));
    }
    if missing.len() > SHOWN_POINTS {
        problems.push(format!("… and {} more shards of {count} are missing", missing.len() - SHOWN_POINTS));
    }
    for p in parts {
        let m = &p.manifest;
        let why = match m.state {
            State::Finished => continue,
            State::Interrupted => format!(
                "was stopped by signal {} after {} of {} points",
                m.signal.unwrap_or(0),
                m.counts.rows,
                m.shard_points
            ),
            State::Running if lock_folder(&p.dir).is_err() => "is still running".to_string(),
            State::Running => {
                "did not finish (its grid.json says running and no sweep holds its folder: killed?)".into()
            }
        };
        problems.push(format!("{}: shard {} {why}: run it again", p.dir.display(), p.shard));
    }
    problems
}

/// `points 2, 6, 10, … (25 points)`, `point 2`, `no points`: a share's first points and how many.
fn some_points(s: Shard, size: u64) -> String {
    let n = s.len(size);
    let shown: Vec<String> = (0..n.min(SHOWN_POINTS as u64)).map(|k| s.point(k).to_string()).collect();
    let more = if n > SHOWN_POINTS as u64 { ", …" } else { "" };
    match n {
        0 => "no points".into(),
        1 => format!("point {}", shown.join("")),
        _ => format!("points {}{more} ({n} points)", shown.join(", ")),
    }
}

/// Checks a shard's table: every point of its share once, in order, with the grid's values.
fn row_problems(p: &Part, grid: &Grid) -> anyhow::Result<Vec<String>> {
    let mut r = TableReader::open(&p.dir, &p.manifest.grid)?;
    let (mut next, mut missing, mut repeated, mut foreign, mut wrong) =
        (0u64, Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let names: Vec<&str> = grid.params().iter().map(|q| q.path.as_str()).collect();
    while let Some(row) = r.next_row()? {
        let i = row.head.index;
        if i >= grid.size() || !p.shard.owns(i) {
            foreign.push(i);
            continue;
        }
        let pos = (i - p.shard.index) / p.shard.count;
        if pos < next {
            repeated.push(i);
            continue;
        }
        missing.extend((next..pos).map(|k| p.shard.point(k)));
        next = pos + 1;
        let values = grid.values(i);
        let same = names.iter().zip(&values).all(|(n, v)| row.head.params.get(*n).and_then(|x| x.as_f64()) == Some(*v));
        if !same || row.head.params.len() != names.len() {
            wrong.push(i);
        }
    }
    missing.extend((next..p.shard.len(grid.size())).map(|k| p.shard.point(k)));
    let list = |v: &[u64]| {
        let shown: Vec<String> = v.iter().take(SHOWN_POINTS).map(u64::to_string).collect();
        format!("{}{}", shown.join(", "), if v.len() > SHOWN_POINTS { ", …" } else { "" })
    };
    let mut out = Vec::new();
    let d = p.dir.display();
    for (v, what) in [
        (&missing, "missing from its table"),
        (&repeated, "in its table more than once (or out of order)"),
        (&foreign, "not of its share (or not of the grid)"),
        (&wrong, "with other parameter values than the grid gives"),
    ] {
        if !v.is_empty() {
            out.push(format!(
                "{d}: shard {}: {} {} {what}: {}",
                p.shard,
                v.len(),
                plural(v.len() as u64, "point", "points"),
                list(v)
            ));
        }
    }
    Ok(out)
}

/// Rows held in memory at most while merging, over all shards.
const ROW_BUDGET: u64 = 16_384;

/// A shard's rows, read a batch at a time with its files closed in between (a merge of a
/// 1000-task array would otherwise need 2000 open files).
struct Feed<'a> {
    dir: &'a Path,
    at: Position,
    rows: VecDeque<RawRow>,
}

impl Feed<'_> {
    fn next(&mut self, batch: u64) -> anyhow::Result<Option<RawRow>> {
        if self.rows.is_empty() {
            let mut r = TableReader::resume(self.dir, self.at)?;
            for _ in 0..batch {
                match r.next_row()? {
                    Some(row) => self.rows.push_back(row),
                    None => break,
                }
            }
            self.at = r.position();
        }
        Ok(self.rows.pop_front())
    }
}

/// Writes the merged table (rows copied as the shards wrote them) and counts it.
fn write_merged(parts: &[Part], grid: &Grid, out: &Path) -> anyhow::Result<Counts> {
    let count = parts[0].shard.count;
    let mut feeds: Vec<Option<Feed<'_>>> = (0..count).map(|_| None).collect();
    for p in parts {
        let at = TableReader::open(&p.dir, &p.manifest.grid)?.position();
        feeds[p.shard.index as usize] = Some(Feed { dir: &p.dir, at, rows: VecDeque::new() });
    }
    let batch = (ROW_BUDGET / count).max(1);
    let mut table = TableWriter::create(out, &parts[0].manifest.grid)?;
    let mut counts = Counts::default();
    for index in 0..grid.size() {
        let feed = feeds[(index % count) as usize].as_mut();
        let row = match feed.map(|f| f.next(batch)).transpose()?.flatten() {
            Some(row) if row.head.index == index => row,
            _ => bail!("sweep merge: point {index} changed while it was being merged"),
        };
        table.push(&row.json, &row.csv)?;
        counts.add(&row.head.status, row.head.passed);
    }
    table.finish()?;
    Ok(counts)
}
