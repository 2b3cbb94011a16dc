//! The build decision of `build.rs` (`codegen/spec/src/plan.rs`), without Symbolica: which solvers
//! are needed, whether the committed files are fresh, and the failure message with the exact
//! regeneration command when one is missing or stale.

use hairhandle_spec::{plan, spec};
use plan::{failure_message, plan, scene_needs, solver_list, Layout, Status};
use spec::{input_hash, Lengths, SolverSpec, Terms};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scratch workspace with the real codegen sources (the hash inputs) and the given files.
fn scratch(files: &[(&str, &str)]) -> (tempfile::TempDir, Layout) {
    let dir = tempfile::tempdir().unwrap();
    for sub in ["generated", "scenes"] {
        std::fs::create_dir_all(dir.path().join(sub)).unwrap();
    }
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let layout = Layout { codegen_src: root().join("codegen/src"), ..Layout::at(dir.path()) };
    (dir, layout)
}

#[test]
fn committed_solvers_are_fresh() {
    // What a default build (no Symbolica) relies on.
    let entries = plan(&Layout::at(&root())).unwrap();
    assert!(entries.len() >= 14);
    if let Some(msg) = failure_message(&entries) {
        panic!("{msg}");
    }
}

#[test]
fn missing_solver_fails_with_the_command() {
    let (_dir, layout) = scratch(&[("generated/solvers.toml", "solvers = [\"n24-g4-uniform-full\"]\n")]);
    let entries = plan(&layout).unwrap();
    assert_eq!(entries.len(), 1);
    assert_eq!(entries[0].solver.status, Status::Missing);
    let msg = failure_message(&entries).expect("a missing solver fails the build");
    assert!(msg.contains("solver n24-g4-uniform-full"), "{msg}");
    assert!(msg.contains("n24_g4_uniform_full.rs is missing"), "{msg}");
    assert!(msg.contains("needed by generated/solvers.toml"), "{msg}");
    assert!(msg.contains("regenerate: cargo run -p hairhandle-codegen --release -- --segments 24\n"), "{msg}");
}

#[test]
fn scene_needs_are_planned() {
    let scene = "[simulation]\nduration = 1.0\n\n[[strand]]\nhair = \"H1\"\nsegments = 24 # comment\n\n[[strand]]\nsegments = 3\nquadrature = 6\n";
    let (_dir, layout) = scratch(&[("scenes/long.toml", scene)]);
    let entries = plan(&layout).unwrap();
    let names: Vec<String> = entries.iter().map(|e| e.need.spec.name()).collect();
    assert_eq!(names, ["n24-g4-uniform-full", "n3-g6-uniform-full"]);
    let msg = failure_message(&entries).unwrap();
    assert!(msg.contains("needed by scenes/long.toml"), "{msg}");
    assert!(msg.contains("--segments 3 --quadrature 6"), "{msg}");
}

#[test]
fn stale_and_fresh_files() {
    let spec = SolverSpec::full(3);
    let src = root().join("codegen/src");
    let good = |artifact: &str| format!("// header\n// inputs-hash: {:016x}\n", input_hash(artifact, &src).unwrap());
    let (dir, layout) = scratch(&[
        ("generated/solvers.toml", "solvers = [\n  \"n3-g4-uniform-full\", # three\n]\n"),
        ("generated/n3_g4_uniform_full.rs", "// inputs-hash: 0000000000000001\n"),
    ]);
    std::fs::write(dir.path().join("generated").join(spec.kernel_file()), good(&spec.kernel_key())).unwrap();
    let entries = plan(&layout).unwrap();
    assert!(matches!(entries[0].solver.status, Status::Stale { found: Some(1), .. }));
    assert!(matches!(entries[0].kernels.status, Status::Fresh(_)));
    assert!(failure_message(&entries).unwrap().contains("is stale"));
    std::fs::write(dir.path().join("generated/n3_g4_uniform_full.rs"), good(&spec.name())).unwrap();
    assert!(failure_message(&plan(&layout).unwrap()).is_none());
}

#[test]
fn a_generated_file_is_picked_up_without_listing() {
    // What `cargo run -p hairhandle-codegen --release -- --segments 24` leaves behind is built.
    let (_dir, layout) = scratch(&[("generated/n24_g4_uniform_full.rs", "// no hash\n")]);
    let entries = plan(&layout).unwrap();
    assert_eq!(entries[0].need.spec, SolverSpec::full(24));
    assert!(entries[0].need.because[0].contains("exists"));
}

#[test]
fn names_round_trip() {
    let specs = [
        SolverSpec::full(10),
        SolverSpec { segments: 7, quadrature: 3, lengths: Lengths::Given, terms: Terms::NONE },
        SolverSpec { terms: Terms { drag: false, contact: false, rest: false, rot_inertia: false, ..Terms::FULL }, ..SolverSpec::full(10) },
    ];
    for s in specs {
        assert_eq!(SolverSpec::parse(&s.name()).unwrap(), s);
        assert_eq!(plan::spec_of_module(&s.module_name()), Some(s));
    }
    assert_eq!(specs[2].name(), "n10-g4-uniform-gravity+damping");
    assert_eq!(specs[2].regenerate_command(), "cargo run -p hairhandle-codegen --release -- --segments 10 --terms gravity,damping");
    assert_eq!(specs[2].kernel_key(), "kernels-g4-plain");
    assert!(SolverSpec::parse("n0-g4-uniform-full").is_err());
    assert!(SolverSpec::parse("n10-g4-uniform-wind").is_err());
    assert_eq!(solver_list("solvers = [\"a\", # x\n \"b\"]").unwrap(), ["a", "b"]);
    assert_eq!(scene_needs("[strand]\nsegments = 5\n").unwrap(), [SolverSpec::full(5)]);
}

#[test]
fn codegen_version_matches_the_package() {
    let toml = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("codegen/Cargo.toml")).unwrap();
    assert!(toml.contains(&format!("version = \"{}\"", spec::CODEGEN_VERSION)));
}
