//! The committed report tables are what their commands write today, up to the columns that
//! hold wall times: the figures in the docs are current, not curated by hand.
//!
//! - `docs/stability.md` and `docs/stability.csv`: `hairhandle report stability --out docs`,
//!   run in full here (about 10 s).
//! - `docs/work-precision/work_precision.{md,csv}`:
//!   `hairhandle report work-precision --out docs/work-precision` (12 minutes in full); here
//!   the `hanging` scene is run alone (the same runs as in the full report, about 20 s) and
//!   compared with its rows and sections of the committed tables.
//!   `HAIRHANDLE_DOCS_SCENES=hanging,curly,combing,long` checks those scenes instead.

use hairhandle::report::scenes::SCENES;
use hairhandle::report::stability::{stability, Config};
use hairhandle::report::work_precision::{self, is_timing_column, work_precision};
use std::path::Path;

/// The fields of a line split at `sep`, keeping separators inside double quotes (CSV).
fn split(line: &str, sep: char) -> Vec<String> {
    let (mut fields, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        if c == '"' {
            quoted = !quoted;
        }
        if c == sep && !quoted {
            fields.push(std::mem::take(&mut cur));
        } else {
            cur.push(c);
        }
    }
    fields.push(cur);
    fields
}

/// Replaces the field under `header` in every row of each table that has that header with
/// `*` (a table ends at a blank line or a heading).
fn mask(text: &str, header: &str, sep: char) -> String {
    let mut col = None;
    let mut out = String::new();
    for line in text.lines() {
        let mut fields = split(line, sep);
        if let Some(i) = fields.iter().position(|f| f.trim() == header) {
            col = Some(i);
        } else if line.is_empty() || line.starts_with('#') {
            col = None;
        } else if let Some(i) = col.filter(|&i| i < fields.len() && !line.starts_with("|-")) {
            fields[i] = "*".into();
        }
        out += &fields.join(&sep.to_string());
        out.push('\n');
    }
    out
}

/// A Markdown table with the headings above it, its timing cells replaced by `*`.
#[derive(Debug, PartialEq)]
struct MdTable {
    section: String,
    subsection: String,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

/// The cells of a Markdown table line (`\|` is a `|` inside a cell).
fn md_cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|');
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    let mut cells = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                chars.next();
                cells.last_mut().unwrap().push_str("\\|");
            }
            '|' => cells.push(String::new()),
            c => cells.last_mut().unwrap().push(c),
        }
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

/// Every table of a report's Markdown, with the work-precision timing columns masked.
fn md_tables(text: &str) -> Vec<MdTable> {
    let (mut section, mut subsection) = (String::new(), String::new());
    let mut tables: Vec<MdTable> = Vec::new();
    let mut open = false;
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            (section, subsection) = (h.to_string(), String::new());
        } else if let Some(h) = line.strip_prefix("### ") {
            subsection = h.to_string();
        }
        if !line.starts_with('|') {
            open = false;
            continue;
        }
        if line.starts_with("|-") {
            continue;
        }
        let cells = md_cells(line);
        if !open {
            open = true;
            tables.push(MdTable {
                section: section.clone(),
                subsection: subsection.clone(),
                header: cells,
                rows: Vec::new(),
            });
            continue;
        }
        let table = tables.last_mut().unwrap();
        let row = cells
            .into_iter()
            .enumerate()
            .map(|(i, c)| match table.header.get(i) {
                Some(h) if is_timing_column(h) => "*".to_string(),
                _ => c,
            })
            .collect();
        table.rows.push(row);
    }
    tables
}

/// The committed tables restricted to `scenes`: a per-scene section only for those scenes,
/// and in a table with a `scene` column only their rows.
fn restrict(tables: Vec<MdTable>, scenes: &[&str]) -> Vec<MdTable> {
    let of_scene = |section: &str| {
        section
            .strip_prefix("Scene `")
            .and_then(|s| s.strip_suffix('`'))
            .map(str::to_string)
    };
    tables
        .into_iter()
        .filter(|t| of_scene(&t.section).is_none_or(|s| scenes.contains(&s.as_str())))
        .map(|mut t| {
            if let Some(i) = t.header.iter().position(|h| h == "scene") {
                t.rows.retain(|r| scenes.contains(&r[i].as_str()));
            }
            t
        })
        .collect()
}

/// The CSV lines of `scenes` (the first column), timing fields masked; the header first.
fn csv_rows(text: &str, scenes: &[&str]) -> Vec<Vec<String>> {
    let mut lines = text.lines();
    let header = split(lines.next().unwrap_or(""), ',');
    let mut out = vec![header.clone()];
    for line in lines {
        let fields = split(line, ',');
        if scenes.contains(&fields[0].as_str()) {
            out.push(
                fields
                    .into_iter()
                    .zip(&header)
                    .map(|(f, h)| if is_timing_column(h) { "*".into() } else { f })
                    .collect(),
            );
        }
    }
    out
}

#[test]
fn committed_stability_report_is_current() {
    let report = stability(&Config {
        cases: Vec::new(),
        quick: false,
        progress: false,
    })
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    report
        .write(dir.path(), "hairhandle report stability --out docs")
        .unwrap();
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    for (file, header, sep) in [
        ("stability.md", "wall (ms)", '|'),
        ("stability.csv", "wall_s", ','),
    ] {
        let fresh = std::fs::read_to_string(dir.path().join(file)).unwrap();
        let committed = std::fs::read_to_string(docs.join(file)).unwrap();
        let (a, b) = (mask(&fresh, header, sep), mask(&committed, header, sep));
        let first = a.lines().zip(b.lines()).position(|(x, y)| x != y);
        assert!(
            a == b,
            "docs/{file} is not what the command writes (first difference at line {:?}); regenerate it with \
             `cargo run --release -- report stability --out docs`\nfresh:     {:?}\ncommitted: {:?}",
            first.map(|i| i + 1),
            first.and_then(|i| a.lines().nth(i)),
            first.and_then(|i| b.lines().nth(i)),
        );
    }
}

/// The `hanging` scene of the full work-precision report, run alone, gives exactly the rows
/// and the `hanging` sections of the committed tables (every counter and error; wall times and
/// what is chosen from them masked, see `is_timing_column`). A run of `--scene hanging` is the
/// same computation as that scene in the full report: scenes share nothing.
#[test]
fn committed_work_precision_tables_are_current() {
    let chosen = std::env::var("HAIRHANDLE_DOCS_SCENES").unwrap_or_else(|_| "hanging".into());
    let chosen: Vec<&str> = chosen.split(',').map(str::trim).collect();
    // In report order, as the committed tables list them.
    let scenes: Vec<&str> = SCENES.into_iter().filter(|s| chosen.contains(s)).collect();
    assert_eq!(
        scenes.len(),
        chosen.len(),
        "HAIRHANDLE_DOCS_SCENES: {chosen:?}, known scenes {SCENES:?}"
    );
    let report = work_precision(&work_precision::Config {
        scenes: scenes.iter().map(|s| s.to_string()).collect(),
        quick: false,
        // Counters are those of the first repetition; only the timing columns see the others.
        repeats: 1,
        progress: false,
        // The committed tables are of the command without --three-dof.
        three_dof: false,
    })
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    report
        .write(
            dir.path(),
            "hairhandle report work-precision --out docs/work-precision",
        )
        .unwrap();
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/work-precision");
    let read = |dir: &Path, file: &str| {
        std::fs::read_to_string(dir.join(file))
            .unwrap_or_else(|e| panic!("{}: {e}", dir.join(file).display()))
    };
    let regenerate = "regenerate it with `cargo run --release -- report work-precision --out docs/work-precision` (about 12 min)";

    let fresh = csv_rows(&read(dir.path(), "work_precision.csv"), &scenes);
    let committed = csv_rows(&read(&docs, "work_precision.csv"), &scenes);
    // Per scene 9 tolerances x (4 solver variants + 4 quadratures) + 2 schemes x 2 steps.
    assert_eq!(fresh.len(), 1 + 76 * scenes.len(), "rows of the fresh run");
    let first = fresh.iter().zip(&committed).position(|(a, b)| a != b);
    assert!(
        fresh == committed,
        "docs/work-precision/work_precision.csv is not what the command writes for {scenes:?} \
         ({} fresh rows, {} committed; first difference at row {first:?}); {regenerate}\n\
         fresh:     {:?}\ncommitted: {:?}",
        fresh.len(),
        committed.len(),
        first.and_then(|i| fresh.get(i)),
        first.and_then(|i| committed.get(i)),
    );

    let fresh = md_tables(&read(dir.path(), "work_precision.md"));
    let committed = restrict(md_tables(&read(&docs, "work_precision.md")), &scenes);
    // References, fastest runs, and per scene two sweep matrices and three families.
    assert_eq!(fresh.len(), 2 + 5 * scenes.len(), "tables of the fresh run");
    for (a, b) in fresh.iter().zip(&committed) {
        assert_eq!(
            a, b,
            "docs/work-precision/work_precision.md, table under `{} / {}`, is not what the \
             command writes; {regenerate}",
            a.section, a.subsection
        );
    }
    assert_eq!(
        fresh.len(),
        committed.len(),
        "tables in docs/work-precision/work_precision.md for {scenes:?}; {regenerate}"
    );
}
