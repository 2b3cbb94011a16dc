//! A corpus of absurd and malformed scenes (`tests/fixtures/absurd/`). For each: the parser
//! and the `simulate` binary must not panic; a refusal must name the field (and the line,
//! where the cause has one); a scene that is accepted must run to an end within a time limit.

use hairhandle::scene::{Scene, SceneError, MAX_SCENE_BYTES};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Refused scenes: fixture name, text the message must contain (the field, as the scene
/// names it), and the line the message must give (`None` where the cause is the whole file).
const REFUSED: &[(&str, &str, Option<usize>)] = &[
    // The four cases of issue 9.
    ("issue_duration_1e308", "simulation.duration", Some(3)),
    (
        "issue_output_interval_1e-300",
        "simulation.output_interval",
        Some(4),
    ),
    ("issue_gravity_1e12", "environment.gravity", Some(7)),
    ("issue_rtol_1e10", "simulation.rtol", Some(5)),
    // [simulation]
    ("too_many_frames", "simulation.output_interval", Some(4)),
    ("duration_nan", "simulation.duration", Some(3)),
    ("duration_inf", "simulation.duration", Some(3)),
    ("duration_negative", "simulation.duration", Some(3)),
    ("duration_zero", "simulation.duration", Some(3)),
    ("duration_string", "duration", Some(3)),
    (
        "output_interval_zero",
        "simulation.output_interval",
        Some(4),
    ),
    (
        "output_interval_negative",
        "simulation.output_interval",
        Some(4),
    ),
    (
        "output_interval_longer_than_duration",
        "simulation.output_interval",
        Some(4),
    ),
    ("rtol_zero", "simulation.rtol", Some(5)),
    ("rtol_negative", "simulation.rtol", Some(5)),
    ("rtol_nan", "simulation.rtol", Some(5)),
    ("atol_one", "simulation.atol", Some(5)),
    ("atol_tiny", "simulation.atol", Some(5)),
    ("simulation_unknown_field", "dt", Some(5)),
    ("duplicate_key", "duration", Some(5)),
    // [environment]
    ("gravity_nan", "environment.gravity", Some(7)),
    ("gravity_two_components", "gravity", Some(7)),
    ("air_drag_negative", "environment.air_drag", Some(7)),
    ("air_drag_huge", "environment.air_drag", Some(7)),
    ("environment_unknown_field", "wind", Some(7)),
    // [[strand]]
    ("length_zero", "strand[0].length", Some(8)),
    ("length_negative", "strand[0].length", Some(8)),
    ("length_huge", "strand[0].length", Some(8)),
    ("length_tiny", "strand[0].length", Some(8)),
    ("segments_zero", "strand[0].segments", Some(9)),
    ("segments_enormous", "strand[0].segments", Some(9)),
    ("segments_negative", "segments", Some(9)),
    ("segments_float", "segments", Some(9)),
    ("segments_overflow", "segments", Some(9)),
    ("count_zero", "strand[0].count", Some(10)),
    ("count_huge", "strand[0].count", Some(10)),
    ("strands_total_over_limit", "strand[1].count", Some(16)),
    ("jacobians_too_large", "strand[0].segments", Some(9)),
    ("lengths_do_not_sum", "strand[0].lengths", Some(10)),
    ("lengths_wrong_count", "strand[0].lengths", Some(10)),
    ("lengths_negative_entry", "strand[0].lengths[2]", Some(10)),
    ("lengths_tiny_entry", "strand[0].lengths[2]", Some(10)),
    ("rest_bend_huge", "strand[0].rest_bend", Some(11)),
    ("rest_twist_negative", "strand[0].rest_twist", Some(11)),
    ("rest_twist_nan", "strand[0].rest_twist", Some(11)),
    ("rest_unknown_shape", "rest", Some(10)),
    (
        "rest_twist_unused_straight",
        "strand[0].rest_twist",
        Some(11),
    ),
    ("rest_twist_unused_wavy", "strand[0].rest_twist", Some(12)),
    ("rho_a_zero", "strand[0].rho_a", Some(10)),
    ("rho_a_huge", "strand[0].rho_a", Some(10)),
    ("ei_tiny", "strand[0].ei", Some(10)),
    ("gj_inf", "strand[0].gj", Some(10)),
    (
        "internal_friction_huge",
        "strand[0].internal_friction",
        Some(10),
    ),
    (
        "internal_friction_negative",
        "strand[0].internal_friction",
        Some(10),
    ),
    ("quadrature_zero", "strand[0].quadrature", Some(10)),
    ("quadrature_huge", "strand[0].quadrature", Some(10)),
    ("direction_zero", "strand[0].direction", Some(10)),
    ("direction_overflows", "strand[0].direction", Some(10)),
    ("direction_subnormal", "strand[0].direction", Some(10)),
    ("major_axis_parallel", "strand[0].major_axis", Some(11)),
    ("major_axis_alone", "strand[0].major_axis", Some(10)),
    ("root_far", "strand[0].root", Some(10)),
    ("spacing_far", "strand[0].spacing", Some(11)),
    ("hair_unknown", "strand[0].hair", Some(7)),
    // The model and its cross-section (issue 12).
    ("model_unknown", "strand[0].model", Some(10)),
    ("ellipticity_below_one", "strand[0].ellipticity", Some(11)),
    ("diameter_zero", "strand[0].diameter", Some(11)),
    ("diameter_negative", "strand[0].diameter", Some(11)),
    (
        "rest_curvatures_wrong_length_3dof",
        "strand[0].rest_curvatures",
        Some(11),
    ),
    (
        "rest_curvatures_wrong_length_2dof",
        "strand[0].rest_curvatures",
        Some(10),
    ),
    (
        "rest_curvatures_with_rest_shape",
        "strand[0].rest_curvatures",
        Some(12),
    ),
    (
        "rest_curvatures_huge_entry",
        "strand[0].rest_curvatures[7]",
        Some(11),
    ),
    // [head] (issue 13).
    ("head_density_zero", "head.density", Some(10)),
    ("head_density_absurd", "head.density", Some(10)),
    ("head_density_too_many_guides", "head.density", Some(10)),
    ("head_radii_zero", "head.radii", Some(11)),
    ("head_radii_negative", "head.radii", Some(11)),
    ("head_centre_far", "head.centre", Some(11)),
    ("head_style_unknown", "head.style", Some(11)),
    ("head_curl_radius_unused", "head.curl_radius", Some(12)),
    ("head_guides_and_density", "head.guides", Some(10)),
    // Neither count nor density: the message points into the [head] section.
    ("head_no_count", "head.guides", Some(8)),
    ("head_guides_zero", "head.guides", Some(10)),
    ("head_tilt_90", "head.tilt", Some(11)),
    ("head_length_max_below_min", "head.length_max", Some(11)),
    ("head_model_unknown", "head.model", Some(11)),
    ("head_empty_region", "head.crown_angle", Some(11)),
    ("head_fibres_zero", "head.fibres", Some(11)),
    ("head_unknown_field", "colour", Some(11)),
    ("hair_number", "hair", Some(7)),
    ("strand_unknown_field", "colour", Some(10)),
    ("unknown_section", "camera", Some(11)),
    ("strand_not_array", "strand", Some(2)),
    // Missing parts: toml points at the table that lacks the field.
    ("missing_duration", "duration", Some(2)),
    ("missing_length", "length", Some(6)),
    ("missing_simulation", "simulation", None),
    ("missing_strand", "strand", None),
    ("empty", "simulation", None),
    // Not a scene at all.
    ("syntax_error", "simulation", Some(2)),
    ("text_garbage", "invalid key", Some(1)),
    ("binary_garbage", "valid UTF-8", None),
];

/// Extreme scenes within the limits: each must complete (exit 0) with finite output.
const RUNS: &[&str] = &[
    "runs_gravity_at_limit",
    "runs_sloppy_tolerances",
    "runs_tight_tolerances",
    "runs_stiff_light",
    "runs_max_drag_and_friction",
    "runs_tightest_curl",
    "runs_shortest_segments",
    "runs_longest_hair",
    "runs_head_small",
];

/// Accepted scenes of the 3-DOF model: run with the default (generated) equations, which
/// serve them from the 3-DOF kernel sets, and with `--solver handwritten`.
const RUNS_THREE_DOF: &[&str] = &["runs_three_dof_curly"];

/// Wall time allowed for one accepted scene (each takes well under a second).
const RUN_LIMIT: Duration = Duration::from_secs(120);

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/absurd")
        .join(format!("{name}.toml"))
}

/// Whether `text` says `line {n}` (and not `line {n}0`).
fn names_line(text: &str, n: usize) -> bool {
    let needle = format!("line {n}");
    text.match_indices(&needle)
        .any(|(i, _)| !text[i + needle.len()..].starts_with(|c: char| c.is_ascii_digit()))
}

/// Runs `hairhandle simulate` with `args`, killing it after `limit`; `None` if it had to be
/// killed.
fn simulate(args: &[&std::ffi::OsStr], limit: Duration) -> Option<Output> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hairhandle"))
        .arg("simulate")
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start hairhandle");
    let start = Instant::now();
    while start.elapsed() < limit {
        if child.try_wait().expect("poll hairhandle").is_some() {
            return Some(child.wait_with_output().expect("collect output"));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

#[test]
fn every_fixture_is_in_a_table() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/absurd");
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .expect("fixture folder")
        .map(|e| {
            e.expect("entry")
                .path()
                .file_stem()
                .expect("name")
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = REFUSED
        .iter()
        .map(|c| c.0)
        .chain(RUNS.iter().copied())
        .chain(RUNS_THREE_DOF.iter().copied())
        .map(String::from)
        .collect();
    listed.sort();
    assert_eq!(on_disk, listed);
    assert!(REFUSED.len() >= 20);
}

#[test]
fn absurd_scenes_are_refused_naming_field_and_line() {
    let mut failures = Vec::new();
    for &(name, field, line) in REFUSED {
        let path = fixture(name);
        let message = match std::panic::catch_unwind(|| Scene::load(&path)) {
            Err(_) => {
                failures.push(format!("{name}: the parser panicked"));
                continue;
            }
            Ok(Ok(_)) => {
                failures.push(format!("{name}: accepted"));
                continue;
            }
            Ok(Err(e)) => e.to_string(),
        };
        if !message.contains(field) {
            failures.push(format!(
                "{name}: message does not name `{field}`: {message}"
            ));
        }
        if let Some(n) = line {
            if !names_line(&message, n) {
                failures.push(format!("{name}: message does not give line {n}: {message}"));
            }
        }
        // The binary refuses it too, with the same message and status 1 (a panic is 101).
        let out = simulate(
            &[
                path.as_os_str(),
                "--out".as_ref(),
                std::env::temp_dir()
                    .join("hairhandle-corpus-unused")
                    .as_os_str(),
            ],
            RUN_LIMIT,
        );
        match out {
            None => failures.push(format!("{name}: the binary did not stop")),
            Some(out) => {
                let stderr = String::from_utf8_lossy(&out.stderr);
                if out.status.code() != Some(1) || !stderr.contains(field) {
                    failures.push(format!(
                        "{name}: binary exited with {:?}: {stderr}",
                        out.status
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        REFUSED.len(),
        failures.join("\n")
    );
}

#[test]
fn extreme_scenes_within_the_limits_run_to_an_end() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let mut failures = Vec::new();
    let runs = RUNS.iter().chain(RUNS_THREE_DOF).map(|n| (n, "generated"));
    for (&name, solver) in runs.chain(RUNS_THREE_DOF.iter().map(|n| (n, "handwritten"))) {
        let path = fixture(name);
        if let Err(e) = Scene::load(&path) {
            failures.push(format!("{name}: refused: {e}"));
            continue;
        }
        let out_dir = tmp.path().join(format!("{name}-{solver}"));
        // The default (generated) equations: every segment count of both models has them.
        let args = [
            path.as_os_str(),
            "--out".as_ref(),
            out_dir.as_os_str(),
            "--solver".as_ref(),
            solver.as_ref(),
        ];
        let Some(out) = simulate(&args, RUN_LIMIT) else {
            failures.push(format!("{name}: still running after {RUN_LIMIT:?}"));
            continue;
        };
        if !out.status.success() {
            failures.push(format!(
                "{name}: exit {:?}: {}",
                out.status,
                String::from_utf8_lossy(&out.stderr)
            ));
            continue;
        }
        let energy = std::fs::read_to_string(out_dir.join("energy.csv")).expect("energy.csv");
        let bad = energy
            .lines()
            .skip(1)
            .flat_map(|l| l.split(','))
            .find(|x| !x.parse::<f64>().is_ok_and(f64::is_finite));
        if let Some(x) = bad {
            failures.push(format!("{name}: energy.csv holds {x:?}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_3dof_scene_runs_on_the_generated_3dof_kernels_by_default() {
    let tmp = tempfile::tempdir().expect("temp dir");
    for &name in RUNS_THREE_DOF {
        let path = fixture(name);
        let args = [path.as_os_str(), "--out".as_ref(), tmp.path().as_os_str()];
        let out = simulate(&args, RUN_LIMIT).expect("stops");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stderr}");
        let summary = std::fs::read_to_string(tmp.path().join("summary.json")).expect("summary");
        assert!(summary.contains("(kernels-sh3-g4-"), "{name}: {summary}");
    }
}

#[test]
fn oversized_and_endless_inputs_are_refused_unread() {
    let tmp = tempfile::tempdir().expect("temp dir");
    // A valid scene padded with comments past the size limit.
    let big = tmp.path().join("big.toml");
    let mut text = std::fs::read_to_string(fixture("runs_longest_hair")).expect("fixture");
    while text.len() as u64 <= MAX_SCENE_BYTES {
        text.push_str("# padding padding padding padding padding padding padding padding\n");
    }
    std::fs::write(&big, &text).expect("write");
    assert!(matches!(
        Scene::load(&big),
        Err(SceneError::TooLarge { .. })
    ));
    // An endless stream: `load` must stop reading.
    #[cfg(unix)]
    assert!(matches!(
        Scene::load(Path::new("/dev/zero")),
        Err(SceneError::TooLarge { .. })
    ));
    // An enormous `lengths` array within the size limit.
    let lengths = vec!["0.000002"; 50_000].join(", ");
    let text = format!("[simulation]\nduration = 1.0\noutput_interval = 0.1\n\n[[strand]]\nhair = \"H1\"\nlength = 0.1\nsegments = 4\nlengths = [{lengths}]\n");
    assert!((text.len() as u64) < MAX_SCENE_BYTES);
    let e = Scene::parse(&text, "lengths.toml")
        .expect_err("accepted")
        .to_string();
    assert!(
        e.contains("strand[0].lengths") && e.contains("50000 entries") && names_line(&e, 9),
        "{e}"
    );
}
