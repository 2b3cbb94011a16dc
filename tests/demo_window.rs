//! The demo's 3D window under Xvfb: it opens, the scripted virtual device combs the wisp, and
//! the screenshot shows the shaded strands and the force arrow; a device that cannot be opened
//! stops the demo with an error naming it. Without `xvfb-run` it fails and says so: the
//! README's test command installs it (`.ci/setup`), so a missing one is a broken set-up, not
//! a reason to pass. `HAIRHANDLE_SCREENSHOT=FILE` keeps a copy of the screenshot (the README's
//! `docs/demo-3d.png` comes from there).
//!
//! On a head: on the small head fixture the demo runs, quits by `--frames`, and leaves the
//! autosave (a hairstyle file of that head, read back and checked against it by
//! `Hairstyle::load`) and the exports: `guides.obj` parsed back (vertex count, polyline count,
//! and every vertex on the centreline of the autosaved state, computed independently by
//! `loads::Centreline`) and `render.obj` (one polyline per render strand). On the mesh head
//! fixture the window draws the mesh and the render strands root on it (their first points
//! against the mesh's own distance, not the ellipsoid it approximates). Bad input (a scene
//! without a head, a bad field, the autosave on the user's file) stops it with an error naming
//! the file and field.

use hairhandle::hairstyle::Hairstyle;
use hairhandle::head::Scalp;
use hairhandle::loads::Centreline;
use hairhandle::scene::Scene;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// H1's strand colour in the window (the first hair type of the default list), which the
/// window shades by a factor (light and depth cue) between 0.135 and 1.25.
const STRAND: [f64; 3] = [140.0, 90.0, 45.0];

fn xvfb_demo(args: &[&str], env: &[(&str, &str)]) -> Output {
    assert!(
        Command::new("xvfb-run").arg("--help").output().is_ok(),
        "xvfb-run not found: run `bash .ci/setup` first (it installs xvfb and the X11/GL libraries)"
    );
    Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_haptic-demo"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("xvfb-run runs")
}

/// The scalp's skin colour in the window, lit between the ambient 0.3 and 1.
const SKIN: [f64; 3] = [222.0, 190.0, 165.0];

/// Whether `p` is the skin colour times a factor of 0.3 to 1 (to 8 levels per channel).
fn is_skin(p: &[u8]) -> bool {
    let c = [p[0] as f64, p[1] as f64, p[2] as f64];
    let k = c.iter().zip(SKIN).map(|(a, b)| a * b).sum::<f64>()
        / SKIN.iter().map(|b| b * b).sum::<f64>();
    (0.29..=1.01).contains(&k) && c.iter().zip(SKIN).all(|(a, b)| (a - k * b).abs() <= 8.0)
}

/// Whether `p` is the strand colour times some shading factor (to 8 levels per channel).
fn is_hair(p: &[u8]) -> bool {
    let c = [p[0] as f64, p[1] as f64, p[2] as f64];
    let k = c.iter().zip(STRAND).map(|(a, b)| a * b).sum::<f64>()
        / STRAND.iter().map(|b| b * b).sum::<f64>();
    (0.3..=1.3).contains(&k) && c.iter().zip(STRAND).all(|(a, b)| (a - k * b).abs() <= 8.0)
}

/// The force arrow's red, lit between 0.3 and 1: red well above green and blue.
fn is_arrow(p: &[u8]) -> bool {
    let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
    r > 60 && r > 3 * g && r > 3 * b
}

#[test]
fn window_draws_the_hair_in_3d_with_the_brush_and_the_force() {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot.png");
    let shot_arg = shot.to_str().unwrap();
    // 0.8 s into the scripted strokes the comb is 5 cm down the along stroke (it starts at
    // 0.28 s and ends at 1.58 s), holding a strand; the screenshot comes with the first frame
    // after 0.8 s (up to a few hundred ms later on a loaded machine's software GL).
    let o = xvfb_demo(
        &[
            "--strands",
            "7",
            "--device",
            "virtual",
            "--seconds",
            "1.0",
            "--screenshot",
            shot_arg,
        ],
        &[],
    );
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(
        o.status.success(),
        "demo failed under Xvfb:\n{stdout}\n{stderr}"
    );
    assert!(
        stdout.contains("device: virtual: virtual (comb session)"),
        "should say which device it drives:\n{stdout}"
    );
    assert!(
        stdout.contains("session:") && stdout.contains("window:"),
        "should report the session's rates and its frame times:\n{stdout}"
    );
    println!("{stdout}");
    if let Some(keep) = std::env::var_os("HAIRHANDLE_SCREENSHOT") {
        std::fs::copy(&shot, &keep).expect("copies the screenshot");
    }

    let decoder = png::Decoder::new(std::fs::File::open(&shot).expect("screenshot written"));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1100, 760));
    let channels = info.color_type.samples();
    let rows: Vec<&[u8]> = buf[..info.buffer_size()]
        .chunks(info.width as usize * channels)
        .collect();
    // Only the 3D view, left of the panel.
    let view = |f: fn(&[u8]) -> bool| {
        rows.iter()
            .flat_map(|r| r[..700 * channels].chunks(channels))
            .filter(|p| f(p))
            .count()
    };
    let (hair, red) = (view(is_hair), view(is_arrow));
    println!("hair-coloured pixels {hair}, arrow-red pixels {red}");
    // Seven 10 cm guides as 2 px ribbons and 400 render strands of 1 px over the wisp, 3 cm
    // wide and 10 cm long at about 4400 px/m: a 130 x 440 px patch, mostly hair (measured
    // 37,900 hair pixels); bound 5000.
    assert!(hair > 5000, "only {hair} hair-coloured pixels");
    assert!(red > 30, "no force arrow: {red} red pixels");
}

#[test]
fn a_device_that_cannot_be_opened_is_named() {
    let o = xvfb_demo(
        &["--device", "omega", "--frames", "1"],
        &[("HAIRHANDLE_DHD_LIB", "/nonexistent/libdhd.so")],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(
            "haptic-demo: error: --device omega: Force Dimension DHD library not found (tried /nonexistent/libdhd.so"
        ),
        "{stderr}"
    );
}

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/heads/small.toml")
}

/// An OBJ file's vertices and its polylines (0-based vertex indices).
fn parse_obj(text: &str) -> (Vec<[f64; 3]>, Vec<Vec<usize>>) {
    let (mut v, mut l) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let mut f = line.split_whitespace();
        match f.next() {
            Some("v") => {
                let x: Vec<f64> = f.map(|x| x.parse().expect("a number")).collect();
                assert_eq!(x.len(), 3, "{line}");
                v.push([x[0], x[1], x[2]]);
            }
            Some("l") => l.push(
                f.map(|i| i.parse::<usize>().expect("an index") - 1)
                    .collect(),
            ),
            _ => {}
        }
    }
    (v, l)
}

#[test]
fn the_demo_autosaves_and_exports_a_head_at_exit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let scene = fixture();
    let o = xvfb_demo(
        &[
            scene.to_str().unwrap(),
            "--device",
            "virtual",
            "--frames",
            "20",
            "--render",
            "100",
            "--out",
            out.to_str().unwrap(),
            "--export-at-exit",
        ],
        &[],
    );
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "demo failed:\n{stdout}\n{stderr}");
    println!("{stdout}");
    let autosave = out.join("autosave.json");
    assert!(
        stdout.contains(&format!("hairstyle autosaved: {}", autosave.display())),
        "{stdout}"
    );

    // The autosave belongs to the fixture's head (fingerprint, counts, finiteness checked).
    let head = Scene::load(&scene).unwrap().head.expect("a head");
    let mut models = head.head.guides().unwrap();
    let style = Hairstyle::load(&autosave, &models).expect("the autosave reads back");
    style.apply(&mut models);

    // guides.obj: one polyline per guide, 4 samples per segment plus the tip (the window's
    // frames, SimConfig::points_per_segment), each vertex on the autosaved centreline.
    let text = std::fs::read_to_string(out.join("guides.obj")).unwrap();
    let (v, lines) = parse_obj(&text);
    let per = 4;
    let samples: usize = models.iter().map(|m| per * m.segments() + 1).sum();
    assert_eq!(lines.len(), models.len());
    assert_eq!(v.len(), samples);
    let mut worst = 0.0f64;
    for ((line, m), s) in lines.iter().zip(&models).zip(&style.strands) {
        assert_eq!(line.len(), per * m.segments() + 1);
        let c = Centreline::new(m, &s.q);
        let starts = m.segment_starts();
        let at: Vec<f64> = (0..m.segments())
            .flat_map(|seg| (0..per).map(move |k| (seg, k)))
            .map(|(seg, k)| starts[seg] + m.lengths[seg] * k as f64 / per as f64)
            .chain([m.length()])
            .collect();
        for (&i, &s) in line.iter().zip(&at) {
            let p = c.at(s).0;
            let d = ((v[i][0] - p.x).powi(2) + (v[i][1] - p.y).powi(2) + (v[i][2] - p.z).powi(2))
                .sqrt();
            worst = worst.max(d);
        }
    }
    println!("guides.obj: largest distance from the autosaved centrelines {worst:.2e} m");
    // Measured 5.0e-11 m: OBJ's 9 significant digits round 0.2 m by up to 5e-10 m, and the
    // two samplings (composed segment maps, per-segment placements) differ by rounding. Bound
    // 2e-9 m (40x), far below a hair's width.
    assert!(worst < 2e-9, "{worst:e} m");
    assert!(out.join("guides.usda").exists());

    let render = std::fs::read_to_string(out.join("render.obj")).unwrap();
    let (rv, rl) = parse_obj(&render);
    assert_eq!(rl.len(), 100, "one polyline per render strand");
    assert!(rl.iter().all(|l| l.iter().all(|&i| i < rv.len())));
}

#[test]
fn bad_input_is_refused_naming_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let stderr = |o: &Output| String::from_utf8_lossy(&o.stderr).into_owned();
    // A scene without [head].
    let wisp = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/wisp.toml");
    let o = xvfb_demo(&[wisp.to_str().unwrap(), "--frames", "1"], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("{}: no [head] section", wisp.display())),
        "{}",
        stderr(&o)
    );
    // A head with zero guides: the scene loader's error, with file, line and field.
    let bad = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(fixture())
        .unwrap()
        .replace("guides = 10", "guides = 0");
    std::fs::write(&bad, text).unwrap();
    let o = xvfb_demo(&[bad.to_str().unwrap(), "--frames", "1"], &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains(&bad.display().to_string()) && e.contains("line 8") && e.contains("guides"),
        "{e}"
    );
    // The autosave may not be the user's hairstyle file.
    let f = dir.path().join("mine.json");
    let f = f.to_str().unwrap();
    let o = xvfb_demo(
        &[fixture().to_str().unwrap(), "--style", f, "--autosave", f],
        &[],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("would overwrite it"), "{}", stderr(&o));
}

/// A head on a mesh scalp: the window draws a scalp (skin-coloured pixels in the screenshot)
/// and the render strands grow from the mesh's triangles. Reference: `ScalpMesh::probe`'s
/// exact distance of each render strand's first point, against the mesh the scene loads.
#[test]
fn on_a_mesh_head_the_window_draws_the_mesh_and_roots_render_strands_on_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let shot = dir.path().join("shot.png");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/heads/small_mesh.toml");
    let o = xvfb_demo(
        &[
            scene.to_str().unwrap(),
            "--device",
            "virtual",
            "--frames",
            "10",
            "--render",
            "200",
            "--out",
            out.to_str().unwrap(),
            "--export-at-exit",
            "--screenshot",
            shot.to_str().unwrap(),
        ],
        &[],
    );
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "demo failed:\n{stdout}\n{stderr}");

    let head = Scene::load(&scene).unwrap().head.expect("a head");
    let Scalp::Mesh(mesh) = &head.scalp else {
        panic!("the fixture's scalp is a mesh");
    };
    let render = std::fs::read_to_string(out.join("render.obj")).unwrap();
    let (v, lines) = parse_obj(&render);
    assert_eq!(lines.len(), 200, "one polyline per render strand");
    let (mut on_mesh, mut on_frame) = (0.0f64, 0.0f64);
    for line in &lines {
        let p = nalgebra::Vector3::from(v[line[0]]);
        on_mesh = on_mesh.max(mesh.probe(&p).unwrap().distance.abs());
        on_frame = on_frame.max(head.head.scalp.level(&p).abs());
    }
    println!("render roots: off the mesh by at most {on_mesh:.2e} m; the frame ellipsoid's level there up to {on_frame:.2e}");
    // Measured 4.0e-11 m (the OBJ's printed digits and the probe's rounding); bound 2e-9 m
    // (50x). Roots on the frame ellipsoid instead would sit about 1e-4 m off the mesh (the
    // level of the ellipsoid at these roots is up to 1.1e-3).
    assert!(on_mesh < 2e-9, "{on_mesh:e} m");

    let decoder = png::Decoder::new(std::fs::File::open(&shot).expect("screenshot written"));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let skin = buf[..info.buffer_size()]
        .chunks(info.width as usize * channels)
        .flat_map(|r| r[..700 * channels].chunks(channels))
        .filter(|p| is_skin(p))
        .count();
    println!("skin-coloured pixels {skin}");
    // The head fills much of the view behind 10 guides and 200 render strands (measured 62,535
    // pixels; without a scalp drawn, none). Bound 20,000, for a camera framing the hair a
    // little differently. This shows a scalp is drawn, not that it is the mesh: the roots
    // above show the mesh is the one used.
    assert!(
        skin > 20_000,
        "only {skin} skin-coloured pixels: no scalp drawn"
    );
}
