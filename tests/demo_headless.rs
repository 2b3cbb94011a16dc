//! The `haptic-demo` binary end to end, headless: it finishes, writes its files, its table shows
//! the Table 1 ordering, `--record` / `--replay` reproduce the forces, and bad input gives a
//! clear error instead of a panic.

use std::path::Path;
use std::process::{Command, Output};

fn demo(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_haptic-demo"))
        .args(args)
        // Headless whatever the machine has.
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("haptic-demo runs")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

#[test]
fn headless_session_writes_its_files_and_follows_table_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = demo(&["--out", out.to_str().unwrap(), "--strands", "3"]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "failed:\n{stdout}\n{stderr}");
    assert!(
        stdout.contains("no display"),
        "should say why it runs headless:\n{stdout}"
    );
    for f in ["forces.png"].into_iter().map(String::from).chain(
        ["H1", "H2", "GA1", "GC3"].iter().flat_map(|h| {
            [
                format!("frame_{h}_along.png"),
                format!("frame_{h}_across.png"),
            ]
        }),
    ) {
        assert!(is_png(&out.join(&f)), "{f} missing or not a PNG");
    }
    let csv = std::fs::read_to_string(out.join("forces.csv")).unwrap();
    assert!(csv.starts_with("hair,t_s,phase,attached"));
    assert!(csv.lines().count() > 10_000, "force trace too short");
    for h in ["H1", "H2", "GA1", "GC3"] {
        assert!(
            csv.lines()
                .any(|l| l.starts_with(&format!("{h},")) && l.contains(",along,1,")),
            "no contact for {h}"
        );
    }

    // The Table 1 ordering, in the printed table and in the summary.
    assert!(
        stdout.contains("by across:perp force:  H2 > H1 > GC3 > GA1   OK"),
        "{stdout}"
    );
    assert!(
        stdout.contains("by along:par force:    GC3 > H2 > GA1 > H1   OK"),
        "{stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["across_order_ok"], true);
    assert_eq!(summary["along_order_ok"], true);
    assert_eq!(summary["solver_failures"], 0);
    let rows = summary["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for r in rows {
        // The law acts on the tool's velocity relative to the wisp. Across (5 cm/s), the wisp
        // is dragged along with the tooth, so what is felt is far below the law on the tool's
        // own speed, yet not zero: measured 13-15 % of it; a force on the tool's absolute
        // velocity (100 %) or a strand that does not move (idem) or one that follows perfectly
        // (0 %) fail. Along (10 cm/s) the tooth slides and the strand hardly moves lengthwise:
        // measured 97 % of the law on the tool's speed.
        let (beta, f) = (r["beta"].as_f64().unwrap(), r["f"].as_f64().unwrap());
        let (perp, par) = (
            r["across_perp"].as_f64().unwrap(),
            r["along_par"].as_f64().unwrap(),
        );
        assert!(
            (0.05 * 0.05 * beta..=0.5 * 0.05 * beta).contains(&perp),
            "{r}"
        );
        assert!((0.9 * 0.10 * f..=1.0 * 0.10 * f).contains(&par), "{r}");
        assert!(r["peak"].as_f64().unwrap() < 12.0);
        assert!(r["rtf"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(
        std::fs::read_to_string(out.join("table.txt"))
            .unwrap()
            .trim(),
        stdout
            .lines()
            .skip_while(|l| !l.starts_with("Forces felt"))
            .take_while(|l| !l.starts_with("wrote"))
            .collect::<Vec<_>>()
            .join("\n")
            .trim()
    );
}

#[test]
fn record_then_replay_gives_the_same_forces() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("combing.session");
    let s = session.to_str().unwrap();
    let o = demo(&[
        "--headless",
        "--hair",
        "GC3",
        "--strands",
        "3",
        "--out",
        dir.path().join("a").to_str().unwrap(),
        "--record",
        s,
    ]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stdout}\n{stderr}");
    assert!(session.exists() && dir.path().join("combing.session.schedule").exists());
    let o = demo(&[
        "--replay",
        s,
        "--out",
        dir.path().join("b").to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("every force identical to the recording"),
        "{stdout}"
    );

    // A replay on another wisp (a tampered setting) is caught and reported.
    let sched = dir.path().join("combing.session.schedule");
    let text_in = std::fs::read_to_string(&sched).unwrap();
    let tampered = text_in.replacen("# rest_bend=20", "# rest_bend=25", 1);
    assert_ne!(tampered, text_in);
    std::fs::write(&sched, tampered).unwrap();
    let o = demo(&[
        "--replay",
        s,
        "--out",
        dir.path().join("c").to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&o);
    assert!(
        !o.status.success(),
        "a replay with other settings must not match:\n{stdout}"
    );
    assert!(
        stderr.contains("replay differs from the recording at tick"),
        "{stderr}"
    );
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--hair".into(), "H9".into()], "unknown hair type `H9`"),
        (vec!["--strands".into(), "0".into()], "--strands"),
        (
            vec!["--fibres".into(), "0.5".into()],
            "0.5 fibres per strand is outside 1..=1e6",
        ),
        (vec!["--fibres".into(), "NaN".into()], "--fibres"),
        (
            vec!["--fibres".into(), "lots".into()],
            "`lots` is not a number",
        ),
        (
            vec![
                "--replay".into(),
                dir.path().join("missing").display().to_string(),
            ],
            "missing",
        ),
        (
            vec![
                "--headless".into(),
                "--screenshot".into(),
                "x.png".into(),
                "--frames".into(),
                "2".into(),
            ],
            "need a window",
        ),
    ];
    for (args, expect) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = demo(&args);
        let (stdout, stderr) = text(&o);
        assert!(!o.status.success(), "{args:?} succeeded:\n{stdout}");
        assert!(
            stderr.contains(expect),
            "{args:?}: expected `{expect}` in:\n{stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
    }
    // A corrupt recording names the file and line.
    let bad = dir.path().join("bad.session");
    std::fs::write(
        &bad,
        "# hairhandle session v1\n# name=x\ntime,px,py,pz,vx,vy,vz,buttons\n0,1,2\n",
    )
    .unwrap();
    let o = demo(&[
        "--replay",
        bad.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    let (_, stderr) = text(&o);
    assert!(
        !o.status.success() && stderr.contains("line 4") && !stderr.contains("panicked"),
        "{stderr}"
    );
}
