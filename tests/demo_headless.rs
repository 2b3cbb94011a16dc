//! The `haptic-demo` binary end to end, headless: it finishes, writes its files, its table
//! measures both force laws (the paper's relative-velocity law against its expected fractions,
//! the contact law's reaction falling from root to tip and growing with EI), `--record` /
//! `--replay` reproduce the forces, and bad input gives a clear error instead of a panic.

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
fn headless_session_writes_its_files_and_measures_both_laws() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = demo(&["--out", out.to_str().unwrap(), "--strands", "3"]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "failed:\n{stdout}\n{stderr}");
    assert!(
        stdout.contains("no display"),
        "should say why it runs headless:\n{stdout}"
    );
    let laws = ["contact", "paper"];
    let hairs = ["H1", "H2", "GA1", "GC3"];
    for law in laws {
        assert!(
            is_png(&out.join(format!("forces_{law}.png"))),
            "forces_{law}.png"
        );
        for h in hairs {
            for phase in ["along", "across"] {
                let f = format!("frame_{law}_{h}_{phase}.png");
                assert!(is_png(&out.join(&f)), "{f} missing or not a PNG");
            }
        }
    }
    let csv = std::fs::read_to_string(out.join("forces.csv")).unwrap();
    assert!(csv.starts_with("law,hair,t_s,phase,attached"));
    assert!(csv.lines().count() > 20_000, "force trace too short");
    for law in laws {
        for h in hairs {
            assert!(
                csv.lines()
                    .any(|l| l.starts_with(&format!("{law},{h},")) && l.contains(",along,1,")),
                "no contact for {law} {h}"
            );
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["solver_failures"], 0);
    let rows = summary["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    let num = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    for r in rows {
        assert!(num(r, "peak") < 12.0, "{r}");
        assert!(num(r, "rtf") > 0.0, "{r}");
        let place: Vec<f64> = r["by_place"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        if r["law"] == "paper" {
            // The paper's law on the tool's velocity relative to the wisp. Across (5 cm/s) the
            // wisp is dragged along with the tooth, so what is felt is far below the law on the
            // tool's own speed, yet not zero: measured 13-15 % of it; a force on the tool's
            // absolute velocity (100 %), a strand that does not move (idem) or one that
            // follows perfectly (0 %) fail. Along (10 cm/s) the tooth slides and the strand
            // hardly moves lengthwise: measured 97 % of the law on the tool's speed.
            let (beta, f) = (num(r, "beta"), num(r, "f"));
            let (perp, par) = (num(r, "across_perp"), num(r, "along_par"));
            assert!(
                (0.05 * 0.05 * beta..=0.5 * 0.05 * beta).contains(&perp),
                "{r}"
            );
            assert!((0.9 * 0.10 * f..=1.0 * 0.10 * f).contains(&par), "{r}");
            // The law does not care where it acts: the thirds within 5 % (measured 1 %).
            assert!(
                place.iter().all(|&p| (p / place[1] - 1.0).abs() < 0.05),
                "{r}"
            );
        } else {
            // Contact: the strand's elasticity reaches the hand, so the reaction falls from the
            // root to the tip (measured medians 0.11-0.22, 0.03-0.05, 0.009-0.02 N per third,
            // 3 to 4 times less from one third to the next); a law blind to where it acts
            // (the paper's) or a reaction without the strand's stiffness fails.
            assert!(
                place[0] > 1.5 * place[1] && place[1] > 1.5 * place[2],
                "{r}"
            );
        }
    }
    // Stiffer hair resists more across the wisp under the contact law (measured ordering
    // H2 > H1 > GC3 > GA1, Table 1's EI order): compare the stiffest and the softest.
    let across = |h: &str| {
        rows.iter()
            .find(|r| r["law"] == "contact" && r["hair"] == h)
            .map(|r| num(r, "across_perp"))
            .unwrap()
    };
    assert!(
        across("H2") > across("GA1"),
        "{} vs {}",
        across("H2"),
        across("GA1")
    );
    assert!(
        stdout.contains("measured, law contact: by across:perp"),
        "{stdout}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("table.txt"))
            .unwrap()
            .trim(),
        stdout
            .lines()
            .skip_while(|l| !l.starts_with("Forces of the simulated wisp"))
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
        (
            vec!["--law".into(), "magic".into()],
            "unknown force law `magic`",
        ),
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

#[test]
fn the_3dof_model_combs_in_plane_like_the_2dof_one() {
    // The scripted strokes stay in the wisp's bending plane, where the two models agree to
    // 1.7e-7 m (docs/fidelity.md): the felt forces of the paper's law must agree too, to the
    // integrator's tolerance (rtol = atol = 1e-4, the rates to atol / RATE_TIME). Measured
    // (GA1, 3 strands): along 4.1e-6, across 2.6e-4 apart (3.4e-8 and 4.8e-6 with the rates
    // held to atol as well); bounds 1e-4 and 3e-3, 24x and 12x above. A 3-DOF strand that
    // bent about its minor axis in the plane, or a generated 3-DOF set with a wrong term, is
    // caught where it changes a mean force by more than that.
    let dir = tempfile::tempdir().unwrap();
    let mut means = Vec::new();
    for model in ["super-helix-2", "super-helix-3"] {
        let out = dir.path().join(model);
        let o = demo(&[
            "--headless",
            "--out",
            out.to_str().unwrap(),
            "--strands",
            "3",
            "--hair",
            "GA1",
            "--law",
            "paper",
            "--model",
            model,
        ]);
        let (stdout, stderr) = text(&o);
        assert!(o.status.success(), "{model} failed:\n{stdout}\n{stderr}");
        assert!(stdout.contains(&format!("segments of {model}")), "{stdout}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["solver_failures"], 0);
        let r = &summary["rows"][0];
        means.push((
            r["along_par"].as_f64().unwrap(),
            r["across_perp"].as_f64().unwrap(),
        ));
    }
    let (two, three) = (means[0], means[1]);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    println!(
        "2-DOF along {:.6e} across {:.6e}; 3-DOF relative differences {:.2e} and {:.2e}",
        two.0,
        two.1,
        rel(three.0, two.0),
        rel(three.1, two.1)
    );
    assert!(two.0.abs() > 1e-2 && two.1.abs() > 1e-3, "{two:?}");
    assert!(rel(three.0, two.0) < 1e-4, "{two:?} {three:?}");
    assert!(rel(three.1, two.1) < 3e-3, "{two:?} {three:?}");
}
