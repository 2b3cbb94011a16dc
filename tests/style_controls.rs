//! The demo's styling controls and hairstyle files through the simulation loop (headless,
//! [`SimLoop::step_with`] on commands, no window): curliness scales the rest shape and keeps
//! the state, combing ease scales the brush friction and the wisp scale, a save and a load
//! round-trip the style bit for bit, a load and a fix autosave first, and a file of another head is
//! refused with nothing changed.

use hairhandle::interaction::{
    curl_factor, ease_factor, triple_buffer, ContactCommand, ControlState, SimConfig, SimLoop,
    StyleControls, StyleFiles, ToolState, WispConfig,
};
use hairhandle::loads::ContactParams;
use hairhandle::model::HairType;
use nalgebra::{Point3, Vector3};
use std::path::Path;

const HAIR: HairType = HairType::GA1;

fn sim(strands: usize, files: Option<StyleFiles>) -> SimLoop {
    let config = SimConfig {
        wisp: WispConfig {
            strands,
            ..WispConfig::default()
        },
        hair: HAIR,
        style_files: files,
        ..SimConfig::default()
    };
    let (_tx, rx) = triple_buffer(ContactCommand::initial(HAIR));
    SimLoop::new(config, rx, Vec::new(), 0.0).expect("simulation")
}

/// The command of tick `seq` (1 ms apart), the tool far from the wisp.
fn command(seq: u64, style: StyleControls) -> ContactCommand {
    ContactCommand {
        seq,
        time: seq as f64 * 1e-3,
        tool: ToolState {
            position: Point3::new(0.5, 0.5, 0.5),
            velocity: Vector3::zeros(),
        },
        contact: None,
        controls: ControlState {
            style,
            ..ControlState::new(HAIR)
        },
    }
}

fn step(sim: &mut SimLoop, seq: u64, style: StyleControls) {
    let cmd = command(seq, style);
    sim.step_with(&cmd, &mut || cmd.time);
}

/// The wisp's `n` strands as grown.
fn wisp_models(n: usize) -> Vec<hairhandle::model::StrandModel> {
    WispConfig {
        strands: n,
        ..WispConfig::default()
    }
    .models(HAIR)
}

fn states(sim: &SimLoop, n: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    (0..n)
        .map(|i| {
            let (q, v) = sim.strand_state(i).unwrap();
            (q.to_vec(), v.to_vec())
        })
        .collect()
}

fn rests(sim: &SimLoop, n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| sim.strand_model(i).unwrap().rest.clone())
        .collect()
}

#[test]
fn the_mappings_are_powers_of_two() {
    // Closed forms: 2^(k/2) at the ends and an odd step, 2^-k for the ease.
    assert!((curl_factor(4) - 4.0).abs() < 1e-15);
    assert!((curl_factor(-4) - 0.25).abs() < 1e-16);
    assert!((curl_factor(1) - std::f64::consts::SQRT_2).abs() < 1e-15);
    assert_eq!(curl_factor(0), 1.0);
    assert_eq!(ease_factor(0), 1.0);
    assert_eq!(ease_factor(1), 0.5);
    assert_eq!(ease_factor(-3), 8.0);
}

#[test]
fn curliness_scales_the_rest_shape_and_keeps_the_state() {
    let n = 3;
    let mut sim = sim(n, None);
    step(&mut sim, 1, StyleControls::default());
    // The wisp's rest shape: WispConfig's rest bend on every segment, no twist.
    let grown = wisp_models(n);
    assert_eq!(
        rests(&sim, n),
        grown.iter().map(|m| m.rest.clone()).collect::<Vec<_>>()
    );
    let before = states(&sim, n);
    let curl = StyleControls {
        curl: 2,
        ..StyleControls::default()
    };
    let cmd = command(2, curl);
    assert!(sim.has_requests(&cmd.controls));
    // The change alone, over no time: the state is kept exactly (no jump in position).
    let still = ContactCommand { time: 1e-3, ..cmd };
    sim.step_with(&still, &mut || 1e-3);
    assert_eq!(
        states(&sim, n),
        before,
        "the control change moved the strands"
    );
    assert_eq!(sim.frame().style.curl, 2);
    assert!(!sim.has_requests(&cmd.controls));
    for (rest, m) in rests(&sim, n).iter().zip(&grown) {
        for (r, g) in rest.iter().zip(&m.rest) {
            // 2^(2/2) = 2 exactly: the product is exact.
            assert_eq!(*r, 2.0 * g);
        }
    }
    // The strands now move towards the curlier rest shape: they were at rest for the old one.
    for k in 3..=60 {
        step(&mut sim, k, curl);
    }
    let moved = states(&sim, n)
        .iter()
        .zip(&before)
        .map(|((q, _), (q0, _))| {
            q.iter()
                .zip(q0)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    println!("largest curvature change over 59 ms after curliness +2: {moved:e} rad/m");
    // Rest bend 20 rad/m doubled: the strands bend towards it (measured 22 rad/m 59 ms
    // after); bound 1 rad/m, far above rounding.
    assert!(moved > 1.0, "curvature moved by {moved:e} rad/m only");
    // Back to step 0: the grown rest shape again (halving 2 g is exact).
    step(&mut sim, 61, StyleControls::default());
    assert_eq!(
        rests(&sim, n),
        grown.iter().map(|m| m.rest.clone()).collect::<Vec<_>>()
    );
}

#[test]
fn combing_ease_scales_the_brush_friction_and_the_wisp_scale() {
    let mut sim = sim(3, None);
    step(&mut sim, 1, StyleControls::default());
    let mu = ContactParams::for_hair(HAIR).friction.mu;
    let fibres = WispConfig::default().fibres;
    assert_eq!(sim.brush_params().friction.mu, mu);
    assert_eq!(sim.fibres(), fibres);
    let ease = StyleControls {
        ease: 2,
        ..StyleControls::default()
    };
    step(&mut sim, 2, ease);
    assert_eq!(sim.brush_params().friction.mu, mu / 4.0);
    assert_eq!(sim.fibres(), fibres / 4.0);
    // The scalp and the tube radius are unchanged: only the brush's friction eases.
    assert_eq!(
        sim.brush_params().strand_radius,
        ContactParams::for_hair(HAIR).strand_radius
    );
    let note = sim.frame().style_note.clone().expect("a note");
    assert!(
        !note.failed && note.message.contains("combing ease +2"),
        "{note:?}"
    );
}

fn files(dir: &Path) -> StyleFiles {
    StyleFiles {
        file: dir.join("style.json"),
        autosave: dir.join("autosave.json"),
    }
}

#[test]
fn save_and_load_round_trip_and_a_load_autosaves_first() {
    let dir = tempfile::tempdir().unwrap();
    let f = files(dir.path());
    let n = 3;
    let mut sim = sim(n, Some(f.clone()));
    let curl = StyleControls {
        curl: 1,
        ..StyleControls::default()
    };
    for k in 1..=20 {
        step(&mut sim, k, curl);
    }
    // The curliness change autosaved the style before it (rest at step 0).
    let pre_curl = hairhandle::hairstyle::Hairstyle::load(&f.autosave, &wisp_models(n))
        .expect("autosave before the curliness change");
    assert_eq!(
        pre_curl.strands[0].rest,
        WispConfig::default().models(HAIR)[0].rest
    );

    let saved_states = states(&sim, n);
    let saved_rests = rests(&sim, n);
    let save = StyleControls { save: 1, ..curl };
    step(&mut sim, 21, save);
    let note = sim.frame().style_note.clone().unwrap();
    assert!(
        !note.failed && note.message.contains("style.json"),
        "{note:?}"
    );
    let on_disk = std::fs::read_to_string(&f.file).unwrap();
    assert!(on_disk.contains("hairhandle-hairstyle"));

    // Restyle (curlier) and let it move, then load: back to the saved rest and state.
    let curlier = StyleControls { curl: 3, ..save };
    for k in 22..=40 {
        step(&mut sim, k, curlier);
    }
    let before_load = states(&sim, n);
    let load = StyleControls { load: 1, ..curlier };
    let cmd = ContactCommand {
        time: 40e-3,
        ..command(41, load)
    };
    sim.step_with(&cmd, &mut || 40e-3);
    let note = sim.frame().style_note.clone().unwrap();
    assert!(!note.failed, "{note:?}");
    let file = hairhandle::hairstyle::Hairstyle::load(&f.file, &wisp_models(n)).unwrap();
    for i in 0..n {
        assert_eq!(sim.strand_model(i).unwrap().rest, file.strands[i].rest);
        let (q, v) = sim.strand_state(i).unwrap();
        assert_eq!((q, v), (&file.strands[i].q[..], &file.strands[i].v[..]));
    }
    // The save came before step 21 integrated: the file holds the state and rest at curliness
    // 1 from before it ...
    assert_eq!(rests(&sim, n), saved_rests);
    for (saved, (q, _)) in file.strands.iter().zip(&saved_states) {
        assert_eq!(&saved.q, q);
    }
    // ... and the autosave holds the curlier style the load replaced.
    let auto = std::fs::read_to_string(&f.autosave).unwrap();
    let auto: hairhandle::hairstyle::Hairstyle = serde_json::from_str(&auto).unwrap();
    for (auto, (q, _)) in auto.strands.iter().zip(&before_load) {
        assert_eq!(&auto.q, q);
    }
}

#[test]
fn a_style_of_another_head_is_refused_and_nothing_changes() {
    let dir = tempfile::tempdir().unwrap();
    let f = files(dir.path());
    // Four strands save a style ...
    let mut four = sim(4, Some(f.clone()));
    step(
        &mut four,
        1,
        StyleControls {
            save: 1,
            ..StyleControls::default()
        },
    );
    assert!(f.file.exists());
    // ... which three strands refuse.
    let mut three = sim(3, Some(f.clone()));
    step(&mut three, 1, StyleControls::default());
    let before = (states(&three, 3), rests(&three, 3));
    // Over no time (the state would otherwise move by the frame's integration).
    let cmd = ContactCommand {
        time: 1e-3,
        ..command(
            2,
            StyleControls {
                load: 1,
                ..StyleControls::default()
            },
        )
    };
    three.step_with(&cmd, &mut || 1e-3);
    let note = three.frame().style_note.clone().unwrap();
    assert!(note.failed, "{note:?}");
    assert!(
        note.message.contains("style.json") && note.message.contains("field `head`"),
        "{}",
        note.message
    );
    assert_eq!((states(&three, 3), rests(&three, 3)), before);
}

#[test]
fn fix_hairstyle_autosaves_the_style_it_replaces() {
    let dir = tempfile::tempdir().unwrap();
    let f = files(dir.path());
    let n = 3;
    let mut sim = sim(n, Some(f.clone()));
    // Released from curliness +2 the strands bend away from their equilibrium; fix mid-way.
    let curl = StyleControls {
        curl: 2,
        ..StyleControls::default()
    };
    for k in 1..=30 {
        step(&mut sim, k, curl);
    }
    let before = rests(&sim, n);
    let cmd = ContactCommand {
        controls: ControlState {
            fix: 1,
            style: curl,
            ..ControlState::new(HAIR)
        },
        ..command(31, curl)
    };
    sim.step_with(&cmd, &mut || cmd.time);
    let report = sim.frame().fix_report.clone().expect("a fix");
    assert_eq!(report.fixed, n, "{report}");
    assert_ne!(rests(&sim, n), before, "the fix changed no rest shape");
    let auto = hairhandle::hairstyle::Hairstyle::load(&f.autosave, &wisp_models(n)).unwrap();
    let saved: Vec<Vec<f64>> = auto.strands.iter().map(|s| s.rest.clone()).collect();
    assert_eq!(
        saved, before,
        "the autosave is not the style before the fix"
    );
}
