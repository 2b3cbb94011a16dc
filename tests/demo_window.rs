//! The demo's 3D window under Xvfb: it opens, the scripted virtual device combs the wisp, and
//! the screenshot shows the shaded strands and the force arrow; a device that cannot be opened
//! stops the demo with an error naming it. Without `xvfb-run` it fails and says so: the
//! README's test command installs it (`.ci/setup`), so a missing one is a broken set-up, not
//! a reason to pass. `HAIRHANDLE_SCREENSHOT=FILE` keeps a copy of the screenshot (the README's
//! `docs/demo-3d.png` comes from there).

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
