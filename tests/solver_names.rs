//! Names of solvers and kernel sets: canonical, round-tripping, and the regeneration command
//! a user is told to run.

use hairhandle::solver::spec::{
    shipped_sets, KernelKey, Lengths, Model, SetKey, SolverSpec, Terms, SHIPPED_KERNELS,
};

#[test]
fn kernel_names_round_trip_and_only_canonical_names_parse() {
    for g in 1..=8 {
        for bits in 0..8u8 {
            let key = KernelKey {
                quadrature: g,
                drag: bits & 1 != 0,
                rot_inertia: bits & 2 != 0,
                contact: bits & 4 != 0,
            };
            assert_eq!(
                KernelKey::parse(&key.name()).unwrap(),
                key,
                "{}",
                key.name()
            );
            assert_eq!(
                KernelKey::parse(&key.module_name()).unwrap(),
                key,
                "{}",
                key.module_name()
            );
            assert_eq!(KernelKey::from_terms(g, &key.terms_arg()).unwrap(), key);
        }
    }
    for bad in [
        "kernels-g4-none",
        "kernels-g4-contact+drag",
        "kernels-g9-drag",
        "kernels-g4-wind",
        "n10-g4-uniform-full",
        "",
    ] {
        assert!(KernelKey::parse(bad).is_err(), "{bad} parsed");
    }
    let err = KernelKey::from_terms(4, "drag,damping").unwrap_err();
    assert!(err.contains("`damping` is a run-time term"), "{err}");
}

#[test]
fn set_names_carry_the_model_and_round_trip() {
    let drag = KernelKey::from_terms(4, "drag").unwrap();
    let two = SetKey::two(drag);
    let three = SetKey {
        model: Model::SuperHelix3,
        kernels: drag,
    };
    // 2-DOF sets keep the names (and files) they had before the 3-DOF model.
    assert_eq!(
        (two.name(), two.file_name()),
        ("kernels-g4-drag".into(), "kernels_g4_drag.rs".into())
    );
    assert_eq!(
        (three.name(), three.file_name()),
        (
            "kernels-sh3-g4-drag".into(),
            "kernels_sh3_g4_drag.rs".into()
        )
    );
    assert_eq!(
        three.regenerate_command(),
        "cargo run -p hairhandle-codegen --release -- --model super-helix-3 --terms drag"
    );
    assert_eq!(two.regenerate_command(), drag.regenerate_command());
    let sets = shipped_sets();
    assert_eq!(sets.len(), 2 * SHIPPED_KERNELS.len());
    for set in sets {
        assert_eq!(SetKey::parse(&set.name()).unwrap(), set, "{set}");
        assert_eq!(SetKey::parse(&set.module_name()).unwrap(), set, "{set}");
    }
    for bad in [
        "kernels-sh3-g4-none",
        "kernels-sh2-g4-drag",
        "kernels-sh3-drag",
    ] {
        assert!(SetKey::parse(bad).is_err(), "{bad} parsed");
    }
    for m in Model::ALL {
        assert_eq!(Model::parse(m.name()), Ok(m));
        assert_eq!(Model::with_coords(m.coords()), Some(m));
    }
    assert!(Model::parse("super-helix-4").is_err());
}

#[test]
fn regeneration_commands_name_quadrature_and_terms() {
    let cmds: Vec<String> = SHIPPED_KERNELS
        .iter()
        .map(KernelKey::regenerate_command)
        .collect();
    assert_eq!(
        cmds,
        [
            "cargo run -p hairhandle-codegen --release -- --terms none",
            "cargo run -p hairhandle-codegen --release -- --terms drag",
            "cargo run -p hairhandle-codegen --release -- --terms drag,rotinertia,contact",
        ]
    );
    let key = KernelKey {
        quadrature: 6,
        drag: false,
        rot_inertia: true,
        contact: true,
    };
    assert_eq!(
        key.regenerate_command(),
        "cargo run -p hairhandle-codegen --release -- --quadrature 6 --terms rotinertia,contact"
    );
}

#[test]
fn solver_names_round_trip() {
    let specs = [
        SolverSpec::full(10),
        SolverSpec {
            segments: 7,
            quadrature: 3,
            lengths: Lengths::Given,
            terms: Terms::NONE,
        },
        SolverSpec {
            terms: Terms {
                drag: false,
                contact: false,
                rest: false,
                rot_inertia: false,
                ..Terms::FULL
            },
            ..SolverSpec::full(24)
        },
    ];
    for s in specs {
        assert_eq!(SolverSpec::parse(&s.name()).unwrap(), s);
    }
    assert_eq!(specs[2].name(), "n24-g4-uniform-gravity+damping");
    assert!(SolverSpec::parse("n0-g4-uniform-full").is_err());
    assert!(SolverSpec::parse("n10-g4-uniform-wind").is_err());
    // The kernel set a solver calls carries only the in-segment terms.
    assert_eq!(
        SolverSpec::full(10).kernels().name(),
        "kernels-g4-drag+rotinertia+contact"
    );
    assert_eq!(specs[2].kernels().name(), "kernels-g4-plain");
}
