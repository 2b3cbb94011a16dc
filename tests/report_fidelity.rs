//! `hairhandle report fidelity`: the machinery that compares the 2-DOF and 3-DOF models,
//! checked where the answer is known independently of it.
//!
//! - In the bending plane with rest curvature about the major axis only (`combing-in-plane`),
//!   the 3-DOF model's `k2` is never excited, so the two models (different equations: the
//!   generated 2-DOF kernels and the 3-DOF oracle, different state sizes) must agree to the
//!   integrator's own error.
//! - Out of the plane the 2-DOF model is the 3-DOF one's limit `EI2 -> infinity`: the
//!   difference must shrink as `EI2` grows, at the rate of linear elasticity (`1/EI2`).

use hairhandle::model::Bending;
use hairhandle::report::fidelity::{
    compare, fidelity, lift_to_three, scene, stiff_plane_frame, Comparison, Config, SCENES,
};
use hairhandle::report::runner::fastest_kind;
use hairhandle::report::scenes::tilted_strand;
use hairhandle::solver::SolverKind;
use indicatif::ProgressBar;
use nalgebra::Vector3;

fn by_name<'a>(report: &'a [Comparison], name: &str) -> &'a Comparison {
    report.iter().find(|c| c.scene == name).expect(name)
}

#[test]
fn quick_report_agrees_in_plane_differs_out_of_plane_and_names_its_solvers() {
    let report = fidelity(&Config {
        scenes: Vec::new(),
        quick: true,
        repeats: 1,
        progress: false,
    })
    .unwrap();
    assert_eq!(report.comparisons.len(), SCENES.len());
    let control = by_name(&report.comparisons, "combing-in-plane");
    let same = control.max_difference().expect("both finished");
    let floor = control.floor().expect("checks finished");
    println!("in plane: difference {same:e} m, floor {floor:e} m");
    // Two different sets of equations and state sizes agree to their own integration error:
    // measured 1.58e-7 m against a floor of 1.47e-7 m (1.1 times) at rtol 1e-6, on a strand
    // whose tip moves 34 mm. Allow 10 times the floor.
    assert!(
        same < 10.0 * floor.max(1e-12),
        "{same:e} vs floor {floor:e}"
    );
    for c in &report.comparisons {
        let d = c.max_difference().expect("both finished");
        println!(
            "{}: difference {d:e} m ({:e} L), floor {:e} m, tip motion {:?}, ratio {:?}",
            c.scene,
            d / c.length,
            c.floor().unwrap(),
            c.tip_motion,
            c.time_ratios()
        );
        // Both models from the same Table 1 fibre: EI2 / EI = e^2.
        let e = if c.scene == "curly" { 1.42 } else { 1.36 };
        assert!((c.stiffness_ratio - e * e).abs() < 1e-12, "{}", c.scene);
        // The report names the equations of every run, the fastest through the one selector.
        let s = scene(&c.scene, true).unwrap();
        let contact = s.contact.is_some();
        assert_eq!(c.fastest[0].kind, fastest_kind(&s.two, contact));
        assert_eq!(c.fastest[1].kind, fastest_kind(&s.three, contact));
        assert!(c.oracle.iter().all(|r| r.kind == SolverKind::Handwritten));
        assert!(c.oracle.iter().all(|r| r.solver == "handwritten"));
        assert_eq!(
            c.fastest.each_ref().map(|r| r.model),
            ["super-helix-2", "super-helix-3"]
        );
        if c.scene != "combing-in-plane" {
            // Where the assumption matters the difference is far above both the control's and
            // the floor: measured at least 1.8e3 times the control's (curly, 2.8e-4 m) and
            // 1.5e4 times its floor (combing-out-of-plane); bound 100 times.
            assert!(
                d > 100.0 * same && d > 100.0 * c.floor().unwrap(),
                "{}: {d:e}",
                c.scene
            );
        }
    }
    let dir = std::env::temp_dir().join(format!("hairhandle-fidelity-{}", std::process::id()));
    let files = report.write(&dir, "test").unwrap();
    for name in [
        "fidelity.md",
        "fidelity.csv",
        "fidelity_series.csv",
        "fidelity.svg",
    ] {
        assert!(files.contains(&dir.join(name)), "{name}");
    }
    let md = std::fs::read_to_string(dir.join("fidelity.md")).unwrap();
    // The run-time table names the equations each model ran on: the generated 3-DOF sets
    // since they were compiled in, and the oracle for the like-with-like ratio.
    assert!(md.contains("## Run time") && md.contains("oracle"), "{md}");
    assert!(md.contains("kernels-sh3-"), "{md}");
    let series = std::fs::read_to_string(dir.join("fidelity_series.csv")).unwrap();
    // One line per sample of every scene plus the header.
    let samples: usize = report.comparisons.iter().map(|c| c.times.len()).sum();
    assert_eq!(series.lines().count(), 1 + samples);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The quick out-of-plane comb (N = 5, a 0.1 s stroke) with the 3-DOF model's `EI2` scaled
/// by `factor` from `e^2 EI`.
fn out_of_plane(factor: f64) -> Comparison {
    let mut s = scene("combing-out-of-plane", true).unwrap();
    let Bending::Both { ei2 } = s.three.bending else {
        panic!("3-DOF")
    };
    s.three.bending = Bending::Both { ei2: ei2 * factor };
    compare(&s, 1, &ProgressBar::hidden())
}

#[test]
fn out_of_plane_difference_shrinks_as_the_minor_axis_stiffens() {
    let factors = [1.0, 10.0, 100.0, 1000.0];
    let d: Vec<f64> = factors
        .iter()
        .map(|&f| out_of_plane(f).max_difference().expect("finished"))
        .collect();
    println!("out-of-plane comb, EI2 x {factors:?}: {d:?} m");
    for w in d.windows(2) {
        assert!(w[1] < w[0], "{d:?}");
    }
    // Once the stiff bend's lowest frequency (about 160 and 520 rad/s at x 100 and x 1000) is
    // well above the 0.1 s stroke's, the k2 deflection is quasi-static, proportional to 1/EI2
    // (measured: 3.9e-2, 1.8e-2, 1.4e-3, 1.2e-4 m; ratios 0.080 from x 10 to x 100 and 0.083
    // from x 100 to x 1000, against 0.1 for exactly 1/EI2). Bounds: a factor 2 around 1/EI2.
    for r in [d[2] / d[1], d[3] / d[2]] {
        assert!((0.05..0.2).contains(&r), "{r}: {d:?}");
    }
}

#[test]
fn stiff_plane_frame_puts_the_major_axis_in_the_plane_of_gravity() {
    let f = stiff_plane_frame(17.0);
    // Orthonormal, right-handed, n0 as the tilted strand's, n1 in the plane y = 0, n2 = -y.
    assert!(
        (f.transpose() * f - nalgebra::Matrix3::identity())
            .abs()
            .max()
            < 1e-15
    );
    assert!((f.determinant() - 1.0).abs() < 1e-15);
    assert_eq!(f.column(0), tilted_strand(1).root_frame.column(0));
    assert_eq!(f[(1, 1)], 0.0);
    assert!((f.column(2) - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
    assert_eq!(
        lift_to_three(&[1.0, 2.0, 3.0, 4.0]),
        [1.0, 2.0, 0.0, 3.0, 4.0, 0.0]
    );
}
