//! File formats (CSV, JSON, terminal tables) and the atomic output directory.

use std::path::{Component, Path, PathBuf};

use stiction_design::Design;
use stiction_workbench::export::metric_label;
use stiction_workbench::{Failure, ScenarioResult};

/// The widest terminal table by default (characters); `--width` changes it, 0 for no limit.
pub const DEFAULT_WIDTH: usize = 120;

static WIDTH: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(DEFAULT_WIDTH);

/// Sets the widest terminal table (0: no limit).
pub fn set_width(width: usize) {
    WIDTH.store(width, std::sync::atomic::Ordering::Relaxed);
}

/// `prefix` and `text`, a list joined by `sep`, in lines as wide as the tables at most: broken
/// after a separator, the next line indented under the first item.
pub fn hang(prefix: &str, text: &str, sep: &str) -> String {
    let max = match WIDTH.load(std::sync::atomic::Ordering::Relaxed) {
        0 => usize::MAX,
        w => w,
    };
    let indent = " ".repeat(prefix.chars().count());
    let mut out = String::new();
    let mut line = prefix.to_string();
    for (i, part) in text.split(sep).enumerate() {
        if i == 0 {
            line.push_str(part);
        } else if line.chars().count() + sep.chars().count() + part.chars().count() <= max {
            line.push_str(sep);
            line.push_str(part);
        } else {
            out.push_str(&line);
            out.push_str(sep.trim_end());
            out.push('\n');
            line = format!("{indent}{part}");
        }
    }
    out.push_str(&line);
    out.push('\n');
    out
}

/// A plain text table (first column left-aligned, the rest right-aligned), at most as wide as
/// [`set_width`] says: a wider table first wraps its longest headers onto more lines, then is
/// split into blocks of columns, each repeating the first column.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    match WIDTH.load(std::sync::atomic::Ordering::Relaxed) {
        0 => table_within(header, rows, usize::MAX),
        w => table_within(header, rows, w),
    }
}

/// The words a header may be wrapped between: after a space (dropped) or after `-` and `/`
/// (kept), never inside brackets (`[rev s]`, `(N m/rev)` stay whole). Each word with the text
/// that joins it to the next on one line.
fn header_words(h: &str) -> Vec<(String, &'static str)> {
    let mut words = Vec::new();
    let mut w = String::new();
    let mut depth = 0usize;
    for c in h.chars() {
        match c {
            '(' | '[' => depth += 1,
            ')' | ']' => depth = depth.saturating_sub(1),
            _ => {}
        }
        if depth == 0 && c == ' ' {
            if !w.is_empty() {
                words.push((std::mem::take(&mut w), " "));
            }
            continue;
        }
        w.push(c);
        if depth == 0 && (c == '-' || c == '/') {
            words.push((std::mem::take(&mut w), ""));
        }
    }
    if !w.is_empty() {
        words.push((w, ""));
    }
    words
}

/// `h` wrapped into lines of at most `width` characters (a longer word gets its own line).
fn wrap_greedy(h: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut joiner = "";
    for (word, next) in header_words(h) {
        match lines.last_mut() {
            Some(l) if l.chars().count() + joiner.len() + word.chars().count() <= width => {
                l.push_str(joiner);
                l.push_str(&word);
            }
            _ => lines.push(word),
        }
        joiner = next;
    }
    if lines.is_empty() {
        lines.push(String::new());
    }
    lines
}

/// `h` in as few lines of at most `width` characters as wrapping allows, those lines as even as
/// possible (`A + FF` / `130 %`, not `A + FF 130` / `%`).
fn wrap_header(h: &str, width: usize) -> Vec<String> {
    let greedy = wrap_greedy(h, width);
    (1..width)
        .map(|w| wrap_greedy(h, w))
        .find(|l| l.len() <= greedy.len())
        .unwrap_or(greedy)
}

fn width_of(lines: &[String]) -> usize {
    lines.iter().map(|l| l.chars().count()).max().unwrap_or(0)
}

/// Headers wrap onto two lines at most: more would not read at a glance; a table that needs more
/// is split into blocks of columns instead.
const MAX_HEADER_LINES: usize = 2;

/// The headers of a table wrapped so that it is at most `max` wide, every header no wider than a
/// common cap (the widest that fits) nor than needed by its cells; `None` if two lines per header
/// are not enough.
fn fitted_headers(header: &[&str], cells: &[usize], max: usize) -> Option<Vec<Vec<String>>> {
    let total = |heads: &[Vec<String>]| {
        heads
            .iter()
            .zip(cells)
            .map(|(h, &c)| width_of(h).max(c))
            .sum::<usize>()
            + 2 * heads.len().saturating_sub(1)
    };
    let widest = header.iter().map(|h| h.chars().count()).max().unwrap_or(0);
    for cap in (1..=widest).rev() {
        let heads: Vec<Vec<String>> = header
            .iter()
            .zip(cells)
            .map(|(h, &c)| {
                if h.chars().count() <= cap.max(c) {
                    vec![h.to_string()]
                } else {
                    wrap_header(h, cap.max(c))
                }
            })
            .collect();
        if heads.iter().any(|h| h.len() > MAX_HEADER_LINES) {
            return None;
        }
        if total(&heads) <= max {
            return Some(heads);
        }
    }
    None
}

fn table_within(header: &[&str], rows: &[Vec<String>], max: usize) -> String {
    let nc = header.len();
    let chars = |s: &str| s.chars().count();
    let mut cells = vec![0; nc];
    for r in rows {
        for (j, c) in r.iter().enumerate().take(nc) {
            cells[j] = cells[j].max(chars(c));
        }
    }
    let heads = match fitted_headers(header, &cells, max) {
        Some(h) => h,
        None if nc > 2 => return blocks(header, rows, &cells, max),
        // One column beside the first: as narrow as it gets, even if still too wide.
        None => header.iter().map(|h| vec![h.to_string()]).collect(),
    };
    let w: Vec<usize> = heads
        .iter()
        .zip(&cells)
        .map(|(h, &c)| width_of(h).max(c))
        .collect();
    let lines = heads.iter().map(Vec::len).max().unwrap_or(1);
    let mut s = String::new();
    let line = |s: &mut String, cells: &[&str]| {
        for (j, c) in cells.iter().enumerate().take(nc) {
            let pad = w[j] - chars(c);
            if j == 0 {
                s.push_str(c);
                s.push_str(&" ".repeat(pad));
            } else {
                s.push_str("  ");
                s.push_str(&" ".repeat(pad));
                s.push_str(c);
            }
        }
        // The first line of a wrapped header may end in blanks.
        let kept = s.trim_end_matches(' ').len();
        s.truncate(kept);
        s.push('\n');
    };
    // A wrapped header ends on the line right above the rule.
    for i in 0..lines {
        let cells: Vec<&str> = heads
            .iter()
            .map(|h| {
                let skip = lines - h.len();
                if i < skip { "" } else { h[i - skip].as_str() }
            })
            .collect();
        line(&mut s, &cells);
    }
    s.push_str(&"-".repeat(w.iter().sum::<usize>() + 2 * (nc - 1)));
    s.push('\n');
    for r in rows {
        let cells: Vec<&str> = r.iter().map(String::as_str).collect();
        line(&mut s, &cells);
    }
    s
}

/// A table too wide even with wrapped headers, as blocks of its columns (each with the first
/// column): the fewest blocks of even size that fit.
fn blocks(header: &[&str], rows: &[Vec<String>], cells: &[usize], max: usize) -> String {
    let n = header.len() - 1;
    let pick = |cols: &[usize]| -> (Vec<&str>, Vec<usize>) {
        std::iter::once(0)
            .chain(cols.iter().copied())
            .map(|j| (header[j], cells[j]))
            .unzip()
    };
    let fits = |cols: &[usize]| {
        let (h, c) = pick(cols);
        fitted_headers(&h, &c, max).is_some()
    };
    let split = |count: usize| -> Vec<Vec<usize>> {
        // Sizes differing by one at most, the larger blocks first.
        let (per, extra) = (n / count, n % count);
        let mut next = 1;
        (0..count)
            .map(|b| {
                let len = per + usize::from(b < extra);
                let g: Vec<usize> = (next..next + len).collect();
                next += len;
                g
            })
            .collect()
    };
    let groups = (2..=n)
        .map(split)
        .find(|gs| gs.iter().all(|g| fits(g)))
        .unwrap_or_else(|| split(n));
    groups
        .iter()
        .map(|g| {
            let (h, _) = pick(g);
            let r: Vec<Vec<String>> = rows
                .iter()
                .map(|row| {
                    std::iter::once(0)
                        .chain(g.iter().copied())
                        .map(|j| row.get(j).cloned().unwrap_or_default())
                        .collect()
                })
                .collect();
            table_within(&h, &r, max)
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The filter constants a design uses (`TF1 = 2.00e-3, ...`), `-` for none.
pub fn filters(d: &Design) -> String {
    let f = &d.filters;
    let parts: Vec<String> = [("TF1", f.tf1), ("TF2", f.tf2), ("Teo", f.teo), ("TF", f.tf)]
        .iter()
        .filter_map(|(n, v)| v.map(|v| format!("{n} = {}", cell(Some(v)))))
        .collect();
    if parts.is_empty() {
        "-".into()
    } else {
        parts.join(", ")
    }
}

/// Short numeric cell: 3 significant digits, `-` for `None`.
pub fn cell(v: Option<f64>) -> String {
    match v {
        None => "-".into(),
        Some(x) => sig3(x),
    }
}

pub use stiction_workbench::describe::sig3;

/// Columns of the main metrics table.
pub const MAIN_COLUMNS: [(&str, &str); 10] = [
    ("IAE", "iae"),
    ("max|e|", "max_abs_error"),
    ("ss err", "steady_state_error"),
    ("stick", "stick_phases"),
    ("stuck s", "stuck_time"),
    ("cycle amp", "limit_cycle_amplitude"),
    ("ripple rms", "speed_ripple_rms"),
    ("flat s", "flat_spot_duration"),
    ("load peak", "load_peak_deviation"),
    ("m1R noise", "torque_noise_rms"),
];

/// Rows of the main table for one scenario.
pub fn main_rows(sr: &ScenarioResult) -> Vec<Vec<String>> {
    sr.structures
        .iter()
        .map(|r| {
            let f = r.metrics.fields();
            let get = |key: &str| f.iter().find(|(k, _)| *k == key).and_then(|(_, v)| *v);
            let mut row = vec![r.run.structure.clone()];
            row.extend(MAIN_COLUMNS.iter().map(|(_, k)| cell(get(k))));
            row
        })
        .collect()
}

/// The main table of one scenario as text.
pub fn main_table(sr: &ScenarioResult) -> String {
    let h = main_header(sr);
    let h: Vec<&str> = h.iter().map(String::as_str).collect();
    table(&h, &main_rows(sr))
}

/// Header of the main table; in an SI scenario every column with its unit.
pub fn main_header(sr: &ScenarioResult) -> Vec<String> {
    let mut h = vec!["structure".to_string()];
    h.extend(
        MAIN_COLUMNS
            .iter()
            .map(|(t, k)| metric_label(&sr.scenario, k, t)),
    );
    h
}

/// Every metric of one scenario (one row per metric, one column per structure), the terminal's
/// counterpart of the report's "All metrics"; `-` where a metric does not apply.
pub fn all_metrics_table(sr: &ScenarioResult) -> String {
    let mut h = vec!["metric"];
    h.extend(sr.structures.iter().map(|r| r.run.structure.as_str()));
    let fields: Vec<_> = sr.structures.iter().map(|r| r.metrics.fields()).collect();
    let rows: Vec<Vec<String>> = stiction_workbench::metrics::FIELD_NAMES
        .iter()
        .map(|name| {
            let mut row = vec![metric_label(&sr.scenario, name, name)];
            let get =
                |f: &[(&str, Option<f64>)]| f.iter().find(|(k, _)| k == name).and_then(|(_, v)| *v);
            row.extend(fields.iter().map(|f| match (*name, get(f)) {
                ("limit_cycle" | "oscillation", Some(v)) => {
                    (if v != 0.0 { "yes" } else { "no" }).into()
                }
                (_, v) => cell(v),
            }));
            row
        })
        .collect();
    table(&h, &rows)
}

/// The marker file in every folder `stiction` writes: `--out` replaces only a folder that has it,
/// an empty folder, or (with `--force`) any folder.
pub const MARKER: &str = ".stiction-output";

/// The marker's one line.
pub fn marker_text() -> String {
    format!(
        "stiction output folder, written by stiction {}; a later --out run may replace this \
         folder and everything in it\n",
        env!("CARGO_PKG_VERSION")
    )
}

/// An `--out` directory and what it may replace.
pub struct Out<'a> {
    /// The directory as given.
    pub dir: &'a Path,
    /// `--force`: replace an existing non-empty folder that stiction did not write.
    pub force: bool,
    /// Every file the run reads (scenario and table files): none may be inside `dir`.
    pub inputs: &'a [PathBuf],
}

impl Out<'_> {
    /// Checks `--out` before anything runs (and again right before the replacement): it must name
    /// a directory (not `.` or `..`), not be an existing file, and its nearest existing ancestor
    /// must be a directory (missing parents are created by [`Out::write`]); no input may be inside
    /// it (even with `--force`); an existing non-empty folder must carry the [`MARKER`] unless
    /// `--force` is given.
    pub fn check(&self) -> Result<(), Failure> {
        let dir = self.dir;
        if dir.exists() && !dir.is_dir() {
            return Err(Failure::Input(format!(
                "--out {} exists and is not a directory",
                dir.display()
            )));
        }
        if dir.file_name().is_none() {
            return Err(Failure::Input(format!(
                "--out {} must name a directory (not `.` or `..`)",
                dir.display()
            )));
        }
        if let Some(a) = dir.ancestors().skip(1).find(|a| a.exists())
            && !a.is_dir()
        {
            return Err(Failure::Input(format!(
                "--out {}: {} is not a directory",
                dir.display(),
                a.display()
            )));
        }
        let cannot = |p: &Path, e: std::io::Error| {
            Failure::Input(format!(
                "--out {}: cannot resolve {}: {e}",
                dir.display(),
                p.display()
            ))
        };
        let target = resolve(dir).map_err(|e| cannot(dir, e))?;
        // The working folder (or one holding it) is never replaced: the shell would be left in a
        // deleted folder, and the user's files with it.
        if let Ok(cwd) = std::env::current_dir().and_then(|c| c.canonicalize())
            && cwd.starts_with(&target)
        {
            return Err(Failure::Input(format!(
                "--out {} is the current folder or holds it: replacing it would delete the folder \
                 you are working in (refused even with --force); choose another --out",
                dir.display()
            )));
        }
        for f in self.inputs {
            // Both the file's entry (a symbolic link is deleted with its folder) and its target.
            // (A file removed since it was read has no target left to protect.)
            let entry = entry(f).map_err(|e| cannot(f, e))?;
            let real = f.canonicalize().ok();
            if entry.starts_with(&target) || real.is_some_and(|r| r.starts_with(&target)) {
                return Err(Failure::Input(format!(
                    "{} is inside --out {}: replacing that folder would delete it (refused even \
                     with --force); choose another --out",
                    f.display(),
                    dir.display()
                )));
            }
        }
        if self.force || !dir.is_dir() {
            return Ok(());
        }
        let mut entries = std::fs::read_dir(dir).map_err(|e| cannot(dir, e))?;
        let marked = std::fs::symlink_metadata(dir.join(MARKER)).is_ok_and(|m| m.is_file());
        if entries.next().is_some() && !marked {
            return Err(Failure::Input(format!(
                "--out {}: the folder is not empty and was not written by stiction (no {MARKER} \
                 file); replacing it would delete its contents: choose another --out, or add \
                 --force to replace it",
                dir.display()
            )));
        }
        Ok(())
    }

    /// Writes `files` (name, contents) into the folder atomically: see [`Out::begin`].
    pub fn write(&self, files: &[(String, Vec<u8>)]) -> Result<(), Failure> {
        let staging = self.begin()?;
        for (name, data) in files {
            staging.write(name, data)?;
        }
        staging.commit()
    }

    /// Starts writing: a fresh temporary folder beside `dir` (its missing parents created) that
    /// receives the files, while the runs go on, and replaces `dir` at [`Staging::commit`]. If the
    /// staging is dropped without a commit (a failed run, an error), the temporary folder and the
    /// parents it created are removed and an existing `dir` is untouched.
    pub fn begin(&self) -> Result<Staging<'_>, Failure> {
        let dir = self.dir;
        self.check()?;
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let mut created = Vec::new();
        let mut p = parent.as_path();
        while !p.as_os_str().is_empty() && !p.exists() {
            created.push(p.to_path_buf());
            match p.parent() {
                Some(q) => p = q,
                None => break,
            }
        }
        std::fs::create_dir_all(&parent).map_err(|e| io_failure("cannot create", &parent, e))?;
        let base = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = parent.join(format!(".{base}.tmp-{}", std::process::id()));
        let old = parent.join(format!(".{base}.old-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let staging = Staging {
            out: self,
            tmp,
            old,
            created,
            done: false,
        };
        std::fs::create_dir(&staging.tmp)
            .map_err(|e| io_failure("cannot create", &staging.tmp, e))?;
        Ok(staging)
    }
}

fn io_failure(what: &str, p: &Path, e: std::io::Error) -> Failure {
    Failure::Run(format!("{what} {}: {e}", p.display()))
}

/// An output folder being written (see [`Out::begin`]).
pub struct Staging<'a> {
    out: &'a Out<'a>,
    tmp: PathBuf,
    old: PathBuf,
    created: Vec<PathBuf>,
    done: bool,
}

impl Staging<'_> {
    /// Where the file `name` goes (to stream into it).
    pub fn path(&self, name: &str) -> PathBuf {
        self.tmp.join(name)
    }

    /// Writes one file.
    pub fn write(&self, name: &str, data: &[u8]) -> Result<(), Failure> {
        let p = self.path(name);
        std::fs::write(&p, data).map_err(|e| io_failure("cannot write", &p, e))
    }

    /// Streams one file through a buffer: `fill` writes its contents.
    pub fn stream(
        &self,
        name: &str,
        fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
    ) -> Result<(), Failure> {
        use std::io::Write as _;
        let p = self.path(name);
        let f = std::fs::File::create(&p).map_err(|e| io_failure("cannot write", &p, e))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 16, f);
        fill(&mut w)
            .and_then(|_| w.flush())
            .map_err(|e| io_failure("cannot write", &p, e))
    }

    /// Adds the marker and replaces the output folder with the written one.
    pub fn commit(mut self) -> Result<(), Failure> {
        let dir = self.out.dir;
        self.write(MARKER, marker_text().as_bytes())?;
        // The folder may have changed while the scenarios ran.
        self.out.check()?;
        if dir.exists() {
            std::fs::rename(dir, &self.old).map_err(|e| io_failure("cannot move aside", dir, e))?;
            if let Err(e) = std::fs::rename(&self.tmp, dir) {
                let _ = std::fs::rename(&self.old, dir);
                return Err(io_failure("cannot rename into", dir, e));
            }
            let _ = std::fs::remove_dir_all(&self.old);
        } else {
            std::fs::rename(&self.tmp, dir)
                .map_err(|e| io_failure("cannot rename into", dir, e))?;
        }
        self.done = true;
        Ok(())
    }
}

impl Drop for Staging<'_> {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.tmp);
            // Only the parents this run created, innermost first, and only while empty.
            for p in &self.created {
                let _ = std::fs::remove_dir(p);
            }
        }
    }
}

/// `p` made absolute with its nearest existing ancestor canonicalized (symbolic links and `..`
/// resolved) and the missing rest appended (`..` there taken lexically, as creating it would).
fn resolve(p: &Path) -> std::io::Result<PathBuf> {
    let abs = std::path::absolute(p)?;
    let parts: Vec<Component> = abs.components().collect();
    for i in (1..=parts.len()).rev() {
        let Ok(mut r) = parts[..i].iter().collect::<PathBuf>().canonicalize() else {
            continue;
        };
        for c in &parts[i..] {
            match c {
                Component::ParentDir => {
                    r.pop();
                }
                Component::Normal(n) => r.push(n),
                _ => {}
            }
        }
        return Ok(r);
    }
    Ok(abs)
}

/// Where the directory entry of file `p` is: its folder resolved, its own name kept (a symbolic
/// link not followed).
fn entry(p: &Path) -> std::io::Result<PathBuf> {
    let abs = std::path::absolute(p)?;
    match (abs.parent(), abs.file_name()) {
        (Some(d), Some(n)) => Ok(resolve(d)?.join(n)),
        _ => resolve(&abs),
    }
}

/// Short label of a scenario: its name up to the first ` (`.
pub fn short_name(name: &str) -> &str {
    name.split(" (").next().unwrap_or(name)
}

/// The scenarios with the same structures as the first one (the study's comparison of the
/// paper's structures; scenarios of other structures, such as the compensation methods, have
/// their own tables).
pub fn shared(results: &[ScenarioResult]) -> Vec<&ScenarioResult> {
    let Some(first) = results.first() else {
        return Vec::new();
    };
    let names: Vec<&str> = first
        .structures
        .iter()
        .map(|r| r.run.structure.as_str())
        .collect();
    results
        .iter()
        .filter(|r| {
            r.structures.len() == names.len()
                && r.structures
                    .iter()
                    .zip(&names)
                    .all(|(a, b)| a.run.structure == *b)
        })
        .collect()
}

/// The study's main table: one row per structure, one column per scenario holding that
/// scenario's headline metric, over the scenarios with the first one's structures. `None` with
/// fewer than two such scenarios.
pub fn study_rows(results: &[ScenarioResult]) -> Option<(Vec<String>, Vec<Vec<String>>)> {
    let results = shared(results);
    if results.len() < 2 {
        return None;
    }
    let names: Vec<&str> = results[0]
        .structures
        .iter()
        .map(|r| r.run.structure.as_str())
        .collect();
    let mut header = vec!["structure".to_string()];
    header.extend(
        results
            .iter()
            .map(|r| short_name(&r.scenario.name).to_string()),
    );
    let rows = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let mut row = vec![n.to_string()];
            row.extend(
                results
                    .iter()
                    .map(|r| cell(r.structures[i].metrics.get(&r.scenario.headline))),
            );
            row
        })
        .collect();
    Some((header, rows))
}

/// Which metric each column of [`study_rows`] shows.
pub fn study_legend(results: &[ScenarioResult]) -> String {
    shared(results)
        .iter()
        .map(|r| format!("{}: {}", short_name(&r.scenario.name), r.scenario.headline))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The main table as text (empty if the scenarios do not share their structures).
pub fn study_table(results: &[ScenarioResult]) -> String {
    match study_rows(results) {
        Some((h, rows)) => {
            let hr: Vec<&str> = h.iter().map(String::as_str).collect();
            format!(
                "main table (headline metric per scenario; - = does not occur)\n{}{}",
                table(&hr, &rows),
                hang("columns: ", &study_legend(results), "; ")
            )
        }
        None => String::new(),
    }
}

/// The design table of a scenario, as `stiction design` prints it and the report shows it: gains
/// in the file's units (`values` from [`stiction_workbench::export::design_json`], one per design),
/// the filters, the largest `|z|` (5 decimals: its distance from 1 is what matters), the least
/// damping, the noise gain, the low-frequency stiffness, accepted.
pub fn design_table(
    sc: &stiction_workbench::Scenario,
    designs: &[&Design],
    values: &[serde_json::Value],
) -> (Vec<String>, Vec<Vec<String>>) {
    let rows = sc
        .structures
        .iter()
        .zip(designs.iter().zip(values))
        .map(|(st, (d, v))| {
            let g = |k: &str| v.get(k).and_then(|x| x.as_f64());
            vec![
                st.name.clone(),
                cell(g("te")),
                cell(g("ti")),
                cell(g("kw")),
                cell(g("km")),
                cell(g("ka")),
                cell(g("ts")),
                filters(d),
                format!("{:.5}", d.check.max_pole_magnitude),
                cell(Some(d.check.least_damping)),
                cell(g("noise_gain")),
                cell(g("stiffness_low_frequency")),
                if d.forced {
                    "explicit gains"
                } else if d.check.accepted {
                    "yes"
                } else {
                    "NO"
                }
                .into(),
            ]
        })
        .collect();
    // Per-unit headers stay as they are; an SI scenario names the unit of every gain.
    let [ka, kw, ti, noise, stiffness] =
        stiction_workbench::export::DesignUnits::of(&sc.units, sc.mode).labels();
    let si = |name: &str, unit: &str| {
        if sc.units.is_per_unit() {
            name.to_string()
        } else {
            format!("{name} ({unit})")
        }
    };
    let header = vec![
        "structure".to_string(),
        "Te (s)".into(),
        format!("TI ({ti})"),
        si("Kw", &kw),
        "Km".into(),
        si("Ka", &ka),
        "TS (s)".into(),
        "filter (s)".into(),
        "max |z|".into(),
        "damping".into(),
        si("noise gain", &noise),
        si("stiffness(0)", &stiffness),
        "accepted".into(),
    ];
    (header, rows)
}
