//! The demo's window under Xvfb: it opens, draws the wisp for a few frames and saves a
//! screenshot in which the strands are visible. Without `xvfb-run` it fails and says so: the
//! README's test command installs it (`.ci/setup`), so a missing one is a broken set-up, not
//! a reason to pass.

use std::process::Command;

/// H1's strand colour in the window (the first hair type of the default list).
const STRAND: [u8; 3] = [140, 90, 45];

#[test]
fn window_draws_the_strands() {
    assert!(
        Command::new("xvfb-run").arg("--help").output().is_ok(),
        "xvfb-run not found: run `bash .ci/setup` first (it installs xvfb and the X11/GL libraries)"
    );
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot.png");
    let o = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_haptic-demo"))
        .args(["--strands", "3", "--frames", "20", "--screenshot"])
        .arg(&shot)
        .output()
        .expect("xvfb-run runs");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(
        o.status.success(),
        "demo failed under Xvfb:\n{stdout}\n{stderr}"
    );
    assert!(
        stdout.contains("device:"),
        "should say which device it found:\n{stdout}"
    );
    assert!(
        stdout.contains("session:"),
        "should report the session's rates:\n{stdout}"
    );

    let decoder = png::Decoder::new(std::fs::File::open(&shot).expect("screenshot written"));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1100, 760));
    let channels = info.color_type.samples();
    let strand_pixels = buf[..info.buffer_size()]
        .chunks(channels)
        .filter(|p| {
            p.iter()
                .zip(STRAND)
                .all(|(&c, s)| (c as i32 - s as i32).abs() <= 12)
        })
        .count();
    // Three 10 cm strands drawn 2.5 px wide at 5000 px/m: about 3 x 500 x 2 px.
    assert!(
        strand_pixels > 1000,
        "only {strand_pixels} strand-coloured pixels"
    );
}
