//! Freshness of the committed generated code (prost-bootstrap style).
//!
//! With `--features codegen`, `build.rs` derives one small solver (`n2-g4-uniform-full` and
//! its kernel file) with Symbolica into `OUT_DIR/freshness/`; this test compares them with the
//! committed files. On a difference it overwrites the committed files and fails: CI catches
//! drift, a local run fixes it (review and commit). Run it alone, so that Symbolica runs in one
//! process at a time:
//!
//! ```text
//! cargo test --features codegen --test codegen_freshness -- --ignored --test-threads=1
//! ```

#[test]
#[ignore = "needs --features codegen (Symbolica); run with -- --ignored --test-threads=1"]
fn committed_solver_matches_a_fresh_derivation() {
    #[cfg(feature = "codegen")]
    {
        let fresh = std::path::Path::new(env!("OUT_DIR")).join("freshness");
        let committed = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("generated");
        let mut drift = Vec::new();
        for file in ["n2_g4_uniform_full.rs", "kernels_g4_drag_rotinertia_contact.rs"] {
            let new = std::fs::read_to_string(fresh.join(file)).expect("derived by build.rs");
            let old = std::fs::read_to_string(committed.join(file)).unwrap_or_default();
            if new != old {
                std::fs::write(committed.join(file), &new).unwrap();
                drift.push(file);
            }
        }
        assert!(
            drift.is_empty(),
            "generated/{drift:?} differed from a fresh derivation and have been rewritten; review and commit \
             them (and regenerate the rest: cargo run -p hairhandle-codegen --release -- --all)"
        );
    }
    #[cfg(not(feature = "codegen"))]
    panic!("the freshness check derives code with Symbolica: run it with --features codegen");
}
