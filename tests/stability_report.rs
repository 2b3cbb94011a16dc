//! `hairhandle report stability`: the report files, case selection and errors.

use clap::Parser;
use hairhandle::report::stability::{case_names, stability, Config};
use hairhandle::report::{ReportCommand, ReportError};

#[test]
fn report_writes_markdown_and_csv() {
    let cases = vec![
        "shape_n1".to_string(),
        "request_zero_tolerances".to_string(),
        "singular_index2".to_string(),
    ];
    let report = stability(&Config {
        cases: cases.clone(),
        quick: true,
        progress: false,
    })
    .unwrap();
    assert_eq!(report.cases.len(), 3);
    assert!(report.cases.iter().all(|c| c.passed), "{:?}", report.cases);
    let dir = tempfile::tempdir().unwrap();
    let files = report
        .write(dir.path(), "hairhandle report stability --quick")
        .unwrap();
    assert_eq!(files.len(), 2);
    let csv = std::fs::read_to_string(dir.path().join("stability.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("case,group,passed,outcome_label,kind"));
    // One line per case (no field holds a newline).
    assert_eq!(lines.count(), 3);
    let md = std::fs::read_to_string(dir.path().join("stability.md")).unwrap();
    for c in &cases {
        assert!(md.contains(&format!("`{c}`")), "{c} missing");
    }
    assert!(md.contains("index-2"), "the refusal names its cause");
    assert!(md.contains("3 of 3 cases met their expected outcome"));
}

#[test]
fn unknown_case_is_a_typed_error() {
    let err = stability(&Config {
        cases: vec!["nope".into()],
        quick: true,
        progress: false,
    })
    .unwrap_err();
    assert!(matches!(err, ReportError::UnknownCase(..)));
    assert!(err.to_string().contains("stiff_ei_x1e3"));
}

#[test]
fn case_names_are_unique() {
    let names = case_names();
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), names.len());
    assert!(names.len() >= 25);
}

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    cmd: ReportCommand,
}

#[test]
fn command_line_parses() {
    let cli = Cli::try_parse_from([
        "x",
        "stability",
        "--quick",
        "--case",
        "shape_n1,stiff_n50",
        "--out",
        "d",
    ])
    .unwrap();
    assert_eq!(
        cli.cmd,
        ReportCommand::Stability {
            out: "d".into(),
            case: vec!["shape_n1".into(), "stiff_n50".into()],
            quick: true
        }
    );
    let cli = Cli::try_parse_from([
        "x",
        "work-precision",
        "--scene",
        "hanging",
        "--scene",
        "curly",
        "--repeats",
        "5",
    ])
    .unwrap();
    assert_eq!(
        cli.cmd,
        ReportCommand::WorkPrecision {
            out: "out/work-precision".into(),
            scene: vec!["hanging".into(), "curly".into()],
            quick: false,
            repeats: Some(5),
            three_dof: false,
        }
    );
    assert!(Cli::try_parse_from(["x", "work-precision", "--repeats", "0"]).is_err());
}
