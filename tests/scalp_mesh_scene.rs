//! A mesh scalp in a scene (`[head] scalp = { mesh = ... }`): the shipped mesh is the icosphere
//! it says it is, the shipped mesh scene loads with its guides on the mesh, every bad mesh or
//! value is refused naming the file, the field and the line, and `hairhandle simulate` lets a
//! small head settle onto the mesh without a guide ending inside it (checked on the written
//! centrelines against the mesh's own distance, not on the contact's samples).

use hairhandle::head::{Ellipsoid, Scalp, ScalpMesh, MAX_MESH_BYTES};
use hairhandle::interaction::SimConfig;
use hairhandle::loads::ContactParams;
use hairhandle::scene::Scene;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};
use std::process::Command;

fn path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The header of the shipped mesh.
const HEADER: &str = "The default scalp (Ellipsoid::head: semi-axes 0.095, 0.075, 0.115 m) as an icosphere of\n\
                      5120 triangles, every vertex on the ellipsoid, in m: ScalpMesh::icosphere(&Ellipsoid::head(), 4).\n\
                      Written by tests/scalp_mesh_scene.rs with HAIRHANDLE_WRITE_SCALP_MESH=1.";

/// `scenes/head.obj` is the icosphere of the default head, to the byte; with
/// `HAIRHANDLE_WRITE_SCALP_MESH=1` the test writes it.
#[test]
fn the_shipped_mesh_is_the_icosphere_of_the_default_head() {
    let text = ScalpMesh::icosphere(&Ellipsoid::head(), 4).to_obj(HEADER);
    let file = path("scenes/head.obj");
    if std::env::var_os("HAIRHANDLE_WRITE_SCALP_MESH").is_some() {
        std::fs::write(&file, &text).unwrap();
    }
    assert!(
        std::fs::read_to_string(&file).unwrap() == text,
        "scenes/head.obj differs from ScalpMesh::icosphere(&Ellipsoid::head(), 4)"
    );
    let mesh = ScalpMesh::load(&file, 1.0, Vector3::zeros()).unwrap();
    assert_eq!(mesh.triangles().len(), 5120);
    // Every vertex on the ellipsoid (the file's decimal digits round-trip).
    for v in mesh.vertices() {
        assert!(Ellipsoid::head().level(v).abs() < 1e-15);
    }
}

#[test]
fn the_shipped_mesh_scene_loads_with_its_guides_on_the_mesh() {
    let scene = Scene::load(&path("scenes/head_mesh.toml")).unwrap_or_else(|e| panic!("{e}"));
    let head = scene.head.as_ref().expect("a head");
    assert_eq!(head.guides, 0..300);
    let mesh = head.scalp.mesh().expect("a mesh scalp").clone();
    assert_eq!(mesh.triangles().len(), 5120);
    assert_eq!(head.head.scalp, mesh.frame());
    for (m, q0) in &scene.strands {
        let d = mesh.probe(&m.root).unwrap().distance;
        assert!(d.abs() < 1e-15, "root {d:e} m off the mesh");
        assert_eq!(q0, &m.rest);
        assert!((0.12..=0.2).contains(&m.length()));
    }
    let contact = scene.scalp_contact(0).unwrap().expect("a scalp contact");
    assert_eq!(contact.scalp(), &head.scalp);
    let config = SimConfig::default().with_head(head);
    assert_eq!(config.scalp(), Some(Scalp::Mesh(mesh)));
}

/// Refused scenes of `tests/fixtures/heads/`: fixture, the field the message must name, its
/// line, and the text the message must contain (the mesh file, or the rule).
const REFUSED: &[(&str, &str, usize, &str)] = &[
    ("mesh_missing", "head.scalp.mesh", 7, "no_such_head.obj"),
    (
        "mesh_not_obj",
        "head.scalp.mesh",
        7,
        "mesh_not_obj.obj is not a readable OBJ",
    ),
    (
        "mesh_no_faces",
        "head.scalp.mesh",
        7,
        "mesh_no_faces.obj has no faces",
    ),
    (
        "mesh_nan_vertex",
        "head.scalp.mesh",
        7,
        "mesh_nan_vertex.obj: vertex (-0.03, NaN, -0.03) m",
    ),
    (
        "mesh_degenerate",
        "head.scalp.mesh",
        7,
        "mesh_degenerate.obj: triangle 5",
    ),
    ("mesh_open", "head.scalp.mesh", 7, "mesh_open.obj is open"),
    (
        "mesh_nonmanifold",
        "head.scalp.mesh",
        7,
        "mesh_nonmanifold.obj is not manifold",
    ),
    (
        "mesh_orientation",
        "head.scalp.mesh",
        7,
        "mesh_orientation.obj is not consistently oriented",
    ),
    (
        "mesh_inside_out",
        "head.scalp.mesh",
        7,
        "mesh_inside_out.obj encloses a negative volume",
    ),
    (
        "mesh_scale_zero",
        "head.scalp.scale",
        7,
        "must lie in (0, 1000]",
    ),
    (
        "mesh_scale_tiny",
        "head.scalp.scale",
        7,
        "tetra.obj: half-extent x = 0.0003 m",
    ),
    ("mesh_offset_far", "head.scalp.offset", 7, "not a landscape"),
    ("mesh_unknown_field", "colour", 7, "unknown field"),
    (
        "mesh_density_zero",
        "head.density",
        11,
        "must be finite and > 0",
    ),
    (
        "mesh_density_absurd",
        "head.density",
        11,
        "150-300 hairs per cm^2",
    ),
    (
        "mesh_density_too_many",
        "head.density",
        11,
        "guides; it must give 1 to",
    ),
    (
        "mesh_empty_region",
        "head.crown_angle",
        12,
        "no root can grow",
    ),
    (
        "mesh_with_radii",
        "head.radii",
        12,
        "read by the ellipsoid scalp only",
    ),
    (
        "strand_root_inside",
        "strand[0].root",
        16,
        "m inside the scalp",
    ),
    (
        "strand_root_inside_mesh",
        "strand[0].root",
        15,
        "root defaults to the origin",
    ),
];

#[test]
fn bad_meshes_and_values_are_refused_naming_file_field_and_line() {
    let mut failures = Vec::new();
    for &(name, field, line, text) in REFUSED {
        let file = path(&format!("tests/fixtures/heads/{name}.toml"));
        let message = match Scene::load(&file) {
            Ok(_) => {
                failures.push(format!("{name}: accepted"));
                continue;
            }
            Err(e) => e.to_string(),
        };
        println!("{name}: {message}");
        for want in [field.to_owned(), text.to_owned(), format!("{name}.toml")] {
            if !message.contains(&want) {
                failures.push(format!("{name}: {message:?} lacks {want:?}"));
            }
        }
        // `line 7` (our message) or `line 7, column 31` (toml's), not `line 70`.
        let needle = format!("line {line}");
        if !message
            .match_indices(&needle)
            .any(|(i, _)| !message[i + needle.len()..].starts_with(|c: char| c.is_ascii_digit()))
        {
            failures.push(format!("{name}: {message:?} lacks {needle:?}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// A mesh file over [`MAX_MESH_BYTES`] is refused from its size, before it is read (a sparse
/// file: no disk is written).
#[test]
fn a_mesh_file_too_large_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("huge.obj");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(MAX_MESH_BYTES + 1)
        .unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[simulation]\nduration = 0.05\noutput_interval = 0.01\n\n[head]\nscalp = { mesh = \"huge.obj\" }\nhair = \"GA1\"\nsegments = 4\nlength_min = 0.05\nguides = 4\n",
    )
    .unwrap();
    let message = Scene::load(&scene).unwrap_err().to_string();
    println!("{message}");
    assert!(message.contains("line 6: head.scalp.mesh"), "{message}");
    assert!(message.contains("huge.obj is 67108865 bytes"), "{message}");
}

/// The small head of `tests/fixtures/heads/small.toml` on the mesh: guides fall onto the mesh
/// and at the end no written centreline point from a guide's first contact sample on is inside
/// it by more than the ellipsoid's bound (tests/head_scene.rs); the deepest over every written
/// time (the impacts) is printed.
#[test]
fn a_small_head_settles_onto_a_mesh_scalp_without_a_guide_inside_it() {
    let scene_path = path("tests/fixtures/heads/small_mesh.toml");
    let scene = Scene::load(&scene_path).unwrap();
    let head = scene.head.clone().unwrap();
    let mesh = head.scalp.mesh().unwrap().clone();
    let out = tempfile::tempdir().unwrap();
    let per_segment = 20;
    let started = std::time::Instant::now();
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
    let wall = started.elapsed().as_secs_f64();
    let csv = std::fs::read_to_string(out.path().join("centrelines.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let t_end = rows.iter().map(|r| r[0]).fold(0.0, f64::max);
    assert!((t_end - scene.duration).abs() < 1e-12, "{t_end}");
    let (mut deepest, mut deepest_ever) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    let (mut resting, mut touched) = (0, 0);
    for (i, (model, _)) in scene.strands.iter().enumerate() {
        let params = ContactParams::for_hair(scene.hair[i]);
        let first = scene.scalp_contact(i).unwrap().unwrap().samples()[0];
        let l = model.length() / model.segments() as f64;
        let (mut closest, mut closest_ever) = (f64::INFINITY, f64::INFINITY);
        for row in rows.iter().filter(|r| r[1] as usize == i) {
            let k = row[2] as usize;
            let p = Vector3::new(row[3], row[4], row[5]);
            if k as f64 * l / per_segment as f64 >= first {
                let gap = mesh.probe(&p).unwrap().distance - params.strand_radius;
                deepest_ever = deepest_ever.max(-gap / params.strand_radius);
                closest_ever = closest_ever.min(gap);
                if row[0] == t_end {
                    deepest = deepest.max(-gap / params.strand_radius);
                    closest = closest.min(gap);
                }
            }
        }
        resting += usize::from(closest < params.strand_radius);
        touched += usize::from(closest_ever < params.strand_radius);
    }
    println!(
        "over {t_end} s ({wall:.1} s wall): {touched} of {} guides came within a radius of the mesh, {resting} lie on it at the end; deepest tube penetration at the end {deepest:.3e} strand radii, over the run {deepest_ever:.3e}",
        scene.strands.len()
    );
    // Measured: 2 lie on it at the end (the others stand off the head, or still swing; the
    // ellipsoid's roots differ, 4 there); 6 came within a radius of it.
    assert!(touched >= 2, "{touched} guides reached the mesh");
    // As on the ellipsoid: the dip bound between samples (0.1 r) and the penalty's static
    // deflection at a sample (nm against r = 45 um): asserted 0.15 r.
    assert!(deepest < 0.15, "{deepest}");
}
