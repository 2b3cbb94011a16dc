//! A model whose specification has no compiled-in solver gets an error that names the
//! regeneration command (never a panic), and every committed N is compiled in.

use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{generated, solver_for, SolverError, SolverKind};

#[test]
fn missing_solver_names_the_command() {
    let model = StrandModel::uniform(HairType::GA1, 0.1, 24);
    let err = solver_for(&model, SolverKind::Generated).err().expect("no n24 solver is committed");
    let msg = err.to_string();
    assert!(matches!(err, SolverError::NotGenerated { .. }));
    assert!(msg.contains("cargo run -p hairhandle-codegen --release -- --segments 24"), "{msg}");
    assert!(msg.contains("n24-g4-uniform-full"), "{msg}");
    // The hand-written solver serves any N.
    assert!(solver_for(&model, SolverKind::Handwritten).is_ok());
    // Non-default quadrature and given lengths are named in the command too.
    let mut m = StrandModel::uniform(HairType::GA1, 0.1, 3);
    m.quadrature = 6;
    m.lengths = vec![0.02, 0.03, 0.05];
    let msg = solver_for(&m, SolverKind::Generated).err().unwrap().to_string();
    assert!(msg.contains("--segments 3 --quadrature 6 --lengths given"), "{msg}");
}

#[test]
fn committed_segment_counts_are_compiled_in() {
    for n in (1..=10).chain([12, 16, 20]) {
        let model = StrandModel::uniform(HairType::GA1, 0.1, n);
        let s = solver_for(&model, SolverKind::Generated).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.name(), format!("generated n{n}-g4-uniform-full"));
    }
    assert!(generated().len() >= 14);
}
