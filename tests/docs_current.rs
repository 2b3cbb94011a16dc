//! The committed `docs/stability.md` and `docs/stability.csv` are what
//! `hairhandle report stability --out docs` writes today, up to the wall-time column: the
//! figures in the docs are current, not curated by hand. (The full work-precision report takes
//! 26 minutes and is checked by running it, not here.)

use hairhandle::report::stability::{stability, Config};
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
