//! The force law `F_hap = beta v_perp + f(gamma) v_par` against values computed by hand.
//!
//! Tolerance: inputs are O(1) and each component takes under ten flops, so the rounding error is
//! a few ulps (~1e-15); 1e-12 absolute leaves margin without hiding a wrong formula.

use approx::assert_relative_eq;
use hairhandle::haptics::{haptic_force, limit_damping, split_velocity, HapticCoefficients};
use nalgebra::Vector3;

const TOL: f64 = 1e-12;

#[test]
fn velocity_split_by_hand() {
    // Tangent (3, 4, 0) (deliberately not unit): n = (0.6, 0.8, 0).
    // v = (1, 2, 2): v.n = 0.6 + 1.6 = 2.2
    //   v_par  = 2.2 n           = (1.32, 1.76, 0)
    //   v_perp = v - v_par       = (-0.32, 0.24, 2)
    let (par, perp) = split_velocity(&Vector3::new(1.0, 2.0, 2.0), &Vector3::new(3.0, 4.0, 0.0));
    assert_relative_eq!(par, Vector3::new(1.32, 1.76, 0.0), epsilon = TOL);
    assert_relative_eq!(perp, Vector3::new(-0.32, 0.24, 2.0), epsilon = TOL);
}

#[test]
fn force_law_by_hand() {
    // beta = 2 N s/m, f = 0.5 N s/m, same v and tangent as above:
    //   F_perp = 2 (-0.32, 0.24, 2)   = (-0.64, 0.48, 4)
    //   F_par  = 0.5 (1.32, 1.76, 0)  = (0.66, 0.88, 0)
    //   F_hap  = (0.02, 1.36, 4); the device renders -F_hap.
    let c = HapticCoefficients {
        beta: 2.0,
        friction: 0.5,
    };
    let f = haptic_force(
        &c,
        &Vector3::new(1.0, 2.0, 2.0),
        &Vector3::new(3.0, 4.0, 0.0),
    );
    assert_relative_eq!(
        f.perpendicular,
        Vector3::new(-0.64, 0.48, 4.0),
        epsilon = TOL
    );
    assert_relative_eq!(f.parallel, Vector3::new(0.66, 0.88, 0.0), epsilon = TOL);
    assert_relative_eq!(f.on_strand(), Vector3::new(0.02, 1.36, 4.0), epsilon = TOL);
    assert_relative_eq!(
        f.device_force(),
        Vector3::new(-0.02, -1.36, -4.0),
        epsilon = TOL
    );
}

#[test]
fn pure_along_and_pure_across() {
    let c = HapticCoefficients {
        beta: 7.59,
        friction: 0.64,
    };
    let n = Vector3::new(0.0, -1.0, 0.0);
    // Along the strand only friction acts; across it only beta.
    let along = haptic_force(&c, &Vector3::new(0.0, -0.1, 0.0), &n);
    assert_relative_eq!(
        along.on_strand(),
        Vector3::new(0.0, -0.064, 0.0),
        epsilon = TOL
    );
    assert_relative_eq!(along.perpendicular, Vector3::zeros(), epsilon = TOL);
    let across = haptic_force(&c, &Vector3::new(0.1, 0.0, 0.0), &n);
    assert_relative_eq!(
        across.on_strand(),
        Vector3::new(0.759, 0.0, 0.0),
        epsilon = TOL
    );
    assert_relative_eq!(across.parallel, Vector3::zeros(), epsilon = TOL);
}

#[test]
fn the_user_feels_a_damper() {
    // Passivity: the device force opposes the tool's motion relative to the strand
    // (-F_hap . v = -(beta |v_perp|^2 + f |v_par|^2) <= 0 for beta, f >= 0).
    let c = HapticCoefficients {
        beta: 3.0,
        friction: 1.0,
    };
    let v = Vector3::new(0.2, -0.3, 0.1);
    let f = haptic_force(&c, &v, &Vector3::new(1.0, 1.0, 0.0));
    let (par, perp) = split_velocity(&v, &Vector3::new(1.0, 1.0, 0.0));
    let power = f.device_force().dot(&v);
    assert_relative_eq!(
        power,
        -(3.0 * perp.norm_squared() + par.norm_squared()),
        epsilon = TOL
    );
    assert!(power < 0.0);
}

#[test]
fn degenerate_tangent_counts_all_as_perpendicular() {
    let c = HapticCoefficients {
        beta: 2.0,
        friction: 0.5,
    };
    let v = Vector3::new(1.0, 0.0, 0.0);
    for n in [Vector3::zeros(), Vector3::new(f64::NAN, 0.0, 0.0)] {
        let f = haptic_force(&c, &v, &n);
        assert_eq!(f.on_strand(), Vector3::new(2.0, 0.0, 0.0));
    }
}

#[test]
fn effective_damping_and_limit() {
    let c = HapticCoefficients {
        beta: 60.0,
        friction: 10.0,
    };
    assert_eq!(c.effective_damping(), 60.0);
    // Scaled by 30/60, ratio kept.
    assert_eq!(
        limit_damping(c, 30.0),
        HapticCoefficients {
            beta: 30.0,
            friction: 5.0
        }
    );
    let ok = HapticCoefficients {
        beta: 20.0,
        friction: 10.0,
    };
    assert_eq!(limit_damping(ok, 30.0), ok);
    // Negative (energy-injecting) parts are dropped, non-finite gives nothing.
    assert_eq!(
        limit_damping(
            HapticCoefficients {
                beta: -5.0,
                friction: 1.0
            },
            30.0
        ),
        HapticCoefficients {
            beta: 0.0,
            friction: 1.0
        }
    );
    assert_eq!(
        limit_damping(
            HapticCoefficients {
                beta: f64::NAN,
                friction: 1.0
            },
            30.0
        ),
        HapticCoefficients {
            beta: 0.0,
            friction: 0.0
        }
    );
    assert_eq!(
        HapticCoefficients {
            beta: f64::INFINITY,
            friction: 1.0
        }
        .effective_damping(),
        f64::INFINITY
    );
}
