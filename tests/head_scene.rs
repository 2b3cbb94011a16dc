//! A head in a scene (`[head]`): the shipped head scene loads, a density becomes the count its
//! closed-form area gives, and `hairhandle simulate` lets a small head settle onto its scalp
//! without any guide ending inside it (checked on the written centrelines, not on the
//! contact's own samples).

use hairhandle::head::Style;
use hairhandle::loads::ContactParams;
use hairhandle::model::ModelKind;
use hairhandle::scene::Scene;
use nalgebra::Vector3;
use std::path::Path;
use std::process::Command;

fn path(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

#[test]
fn the_shipped_head_scene_loads_with_its_guides_on_the_scalp() {
    let scene = Scene::load(&path("scenes/head.toml")).unwrap_or_else(|e| panic!("{e}"));
    let head = scene.head.as_ref().expect("a head");
    assert_eq!(head.guides, 0..300);
    assert_eq!(scene.strands.len(), 300);
    assert_eq!(head.head.model, ModelKind::SuperHelix2);
    assert_eq!(head.fibres, 300.0);
    assert!(matches!(head.head.spec.style, Style::Wavy { .. }));
    for (m, q0) in &scene.strands {
        // Roots on the surface (level zero to rounding), initial state the rest shape.
        assert!(head.head.scalp.level(&m.root).abs() < 1e-12);
        assert_eq!(q0, &m.rest);
        assert!((0.12..=0.2).contains(&m.length()));
        assert_eq!(m.gravity, Vector3::new(0.0, 0.0, -9.81));
    }
    // Every guide gets the scalp contact of its hair type.
    let contact = scene.scalp_contact(0).unwrap().expect("a scalp contact");
    assert_eq!(contact.scalp(), &head.head.scalp);
}

#[test]
fn a_density_gives_the_count_of_the_region_area() {
    // A sphere of radius 0.1 m with hair down to the equator all round: 2 pi r^2 = 628.3 cm^2,
    // so 0.5 guides per cm^2 make 314 guides (rounded).
    let text = r#"
[simulation]
duration = 0.1
output_interval = 0.01

[head]
radii = [0.1, 0.1, 0.1]
crown_angle = 90.0
hairline_angle = 90.0
density = 0.5
hair = "H1"
length_min = 0.05
segments = 4
model = "super-helix-3"
"#;
    let scene = Scene::parse(text, "density.toml").unwrap_or_else(|e| panic!("{e}"));
    let expected = (0.5 * 2.0 * std::f64::consts::PI * 0.01 * 1e4).round() as usize;
    assert_eq!(expected, 314);
    assert_eq!(scene.strands.len(), expected);
    assert!(scene
        .strands
        .iter()
        .all(|(m, _)| m.coords_per_segment() == 3));
}

#[test]
fn a_small_head_settles_onto_its_scalp_without_a_guide_inside_it() {
    let scene_path = path("tests/fixtures/heads/small.toml");
    let scene = Scene::load(&scene_path).unwrap();
    let head = scene.head.clone().unwrap();
    let out = tempfile::tempdir().unwrap();
    let per_segment = 20;
    let run = Command::new(env!("CARGO_BIN_EXE_hairhandle"))
        .arg("simulate")
        .arg(&scene_path)
        .arg("--out")
        .arg(out.path())
        .arg("--points-per-segment")
        .arg(per_segment.to_string())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let csv = std::fs::read_to_string(out.path().join("centrelines.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let t_end = rows.iter().map(|r| r[0]).fold(0.0, f64::max);
    assert!((t_end - scene.duration).abs() < 1e-12, "{t_end}");
    let mut deepest = f64::NEG_INFINITY;
    let mut moved: f64 = 0.0;
    let mut resting = 0;
    for (i, (model, q0)) in scene.strands.iter().enumerate() {
        let params = ContactParams::for_hair(scene.hair[i]);
        let first = scene.scalp_contact(i).unwrap().unwrap().samples()[0];
        let l = model.length() / model.segments() as f64;
        let start = hairhandle::model::kinematics::polyline(model, q0, per_segment);
        let mut closest = f64::INFINITY;
        for row in rows.iter().filter(|r| r[0] == t_end && r[1] as usize == i) {
            let k = row[2] as usize;
            let p = Vector3::new(row[3], row[4], row[5]);
            moved = moved.max((p - start[k]).norm());
            if k as f64 * l / per_segment as f64 >= first {
                let gap = head.head.scalp.probe(&p).unwrap().distance - params.strand_radius;
                deepest = deepest.max(-gap / params.strand_radius);
                closest = closest.min(gap);
            }
        }
        // Lying on the scalp: the tube within a radius of it somewhere.
        resting += usize::from(closest < params.strand_radius);
    }
    println!(
        "after {t_end} s: {resting} of {} guides lie on the scalp; deepest tube penetration \
         {deepest:.3e} strand radii; points moved up to {moved:.3e} m",
        scene.strands.len()
    );
    // Measured 4 of 10 after 0.5 s (the others stand off the head, or still swing).
    assert!(resting >= 3, "{resting} guides on the scalp");
    assert!(moved > 5e-3, "the guides fell onto the scalp: {moved}");
    // Measured 9.2e-3 r. The tube may dip between samples by the dip bound (0.1 r) and sinks
    // at a sample by the penalty's static deflection (nm against r = 45 um): asserted 0.15 r.
    assert!(deepest < 0.15, "{deepest}");
}
