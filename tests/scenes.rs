//! Scene parsing: the shipped scenes load; malformed ones give errors that name the field
//! and the line, and never panic.

use hairhandle::scene::{Scene, SceneError};

const GOOD: &str = r#"
[simulation]
duration = 1.0
output_interval = 0.1

[[strand]]
hair = "H1"
length = 0.1
segments = 4
"#;

#[test]
fn shipped_scenes_load() {
    for name in ["hanging", "cantilever", "curly", "wisp"] {
        let path = format!("{}/scenes/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let scene = Scene::load(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
        assert!(!scene.strands.is_empty());
    }
    let wisp = Scene::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/wisp.toml"
    )))
    .unwrap();
    assert_eq!(wisp.strands.len(), 20);
}

fn error(text: &str) -> String {
    match Scene::parse(text, "test.toml") {
        Ok(_) => panic!("accepted a bad scene:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_scenes_name_field_and_line() {
    assert!(Scene::parse(GOOD, "good").is_ok());
    // Missing field.
    let e = error(&GOOD.replace("segments = 4\n", ""));
    assert!(e.contains("segments"), "{e}");
    // Wrong type: toml reports the line.
    let e = error(&GOOD.replace("length = 0.1", "length = \"long\""));
    assert!(e.contains("line 8") && e.contains("length"), "{e}");
    // Unknown field is an error, not ignored.
    let e = error(&GOOD.replace("segments = 4", "segments = 4\ncolour = \"red\""));
    assert!(e.contains("colour"), "{e}");
    // Negative length, zero segments, NaN: validation with line numbers.
    let e = error(&GOOD.replace("length = 0.1", "length = -0.1"));
    assert!(
        e.contains("line 8") && e.contains("strand[0].length"),
        "{e}"
    );
    let e = error(&GOOD.replace("segments = 4", "segments = 0"));
    assert!(
        e.contains("line 9") && e.contains("strand[0].segments"),
        "{e}"
    );
    let e = error(&GOOD.replace("duration = 1.0", "duration = nan"));
    assert!(
        e.contains("line 3") && e.contains("simulation.duration"),
        "{e}"
    );
    let e = error(&GOOD.replace("\"H1\"", "\"H7\""));
    assert!(e.contains("unknown hair type"), "{e}");
    let e = error(&format!(
        "{GOOD}direction = [1.0, 0.0, 0.0]\nmajor_axis = [2.0, 0.0, 0.0]\n"
    ));
    assert!(e.contains("major_axis") && e.contains("parallel"), "{e}");
    let e = error(&GOOD.replace(
        "[[strand]]\nhair = \"H1\"\nlength = 0.1\nsegments = 4\n",
        "",
    ));
    assert!(e.contains("strand"), "{e}");
    // Syntax error.
    let e = error("[simulation\nduration = 1");
    assert!(e.contains("line 1"), "{e}");
}

#[test]
fn missing_file_is_an_io_error() {
    assert!(matches!(
        Scene::load(std::path::Path::new("/no/such/scene.toml")),
        Err(SceneError::Io { .. })
    ));
}

#[test]
fn presets_produce_the_documented_rest_shapes() {
    let curly = Scene::parse(&format!("{GOOD}rest = \"curly\"\nrest_twist = 10.0\n"), "c").unwrap();
    assert_eq!(&curly.strands[0].0.rest[..2], &[10.0, 200.0]);
    let wavy = Scene::parse(&format!("{GOOD}rest = \"wavy\"\n"), "w").unwrap();
    assert_eq!(&wavy.strands[0].0.rest[..4], &[0.0, 40.0, 0.0, -40.0]);
}

#[test]
fn given_segment_lengths_are_checked_and_used() {
    let ok = Scene::parse(&format!("{GOOD}lengths = [0.04, 0.03, 0.02, 0.01]\n"), "l").unwrap();
    assert_eq!(ok.strands[0].0.lengths, vec![0.04, 0.03, 0.02, 0.01]);
    // The line of the `lengths` entry is line 10 (after GOOD's nine).
    let e = error(&format!("{GOOD}lengths = [0.05, 0.05]\n"));
    assert!(
        e.contains("line 10") && e.contains("strand[0].lengths") && e.contains("2 entries"),
        "{e}"
    );
    let e = error(&format!("{GOOD}lengths = [0.04, 0.03, 0.02, 0.02]\n"));
    assert!(e.contains("sum to") && e.contains("length = 0.1"), "{e}");
    let e = error(&format!("{GOOD}lengths = [0.04, 0.07, -0.02, 0.01]\n"));
    assert!(
        e.contains("strand[0].lengths[2]") && e.contains("positive"),
        "{e}"
    );
}

#[test]
fn limits_accept_their_bound_and_refuse_beyond() {
    use hairhandle::scene::{MAX_DURATION, MAX_FRAMES, MAX_GRAVITY};
    let with = |from: &str, to: &str| GOOD.replace(from, to);
    // A million frames over an hour: the largest run accepted.
    let most = with(
        "duration = 1.0\noutput_interval = 0.1",
        "duration = 3600.0\noutput_interval = 0.0036",
    );
    assert_eq!(
        Scene::parse(&most, "m").unwrap().frames(),
        MAX_FRAMES as usize
    );
    let e = error(&with(
        "duration = 1.0\noutput_interval = 0.1",
        "duration = 3600.0\noutput_interval = 0.0035",
    ));
    assert!(
        e.contains("line 4") && e.contains("simulation.output_interval") && e.contains("frames"),
        "{e}"
    );
    let e = error(&with(
        "duration = 1.0",
        &format!("duration = {}", MAX_DURATION * 1.001),
    ));
    assert!(
        e.contains("line 3") && e.contains("simulation.duration") && e.contains("3600"),
        "{e}"
    );
    // Gravity: 1000 m/s^2 in any direction, not more.
    let env = |v: f64| {
        GOOD.replace(
            "[[strand]]",
            &format!("[environment]\ngravity = [{v}, 0.0, 0.0]\n\n[[strand]]"),
        )
    };
    assert!(Scene::parse(&env(MAX_GRAVITY), "g").is_ok());
    let e = error(&env(-1000.5));
    assert!(
        e.contains("line 7") && e.contains("environment.gravity"),
        "{e}"
    );
    // Tolerances in [1e-14, 1).
    let tol = |rtol: &str| {
        GOOD.replace(
            "output_interval = 0.1",
            &format!("output_interval = 0.1\nrtol = {rtol}"),
        )
    };
    assert!(Scene::parse(&tol("1e-14"), "t").is_ok() && Scene::parse(&tol("0.999"), "t").is_ok());
    for bad in ["1.0", "9e-15", "0.0"] {
        let e = error(&tol(bad));
        assert!(
            e.contains("line 5") && e.contains("simulation.rtol"),
            "{bad}: {e}"
        );
    }
    // Uniform segments no shorter than 0.1 mm.
    assert!(Scene::parse(&with("length = 0.1", "length = 0.0008"), "s").is_ok());
    let e = error(&with("length = 0.1", "length = 0.0003"));
    assert!(
        e.contains("line 8") && e.contains("strand[0].length") && e.contains("segments of"),
        "{e}"
    );
}
