//! Kinematics against independent references: the helix closed form, 50-digit values of
//! the segment functions, and central finite differences for J and dJ/dq.

use hairhandle::model::kinematics::{
    centreline, placements, point_jacobian, point_jacobian_derivative, segment_map,
};
use hairhandle::model::scalar::{Dual, Real};
use hairhandle::model::series::abc;
use hairhandle::model::{HairType, StrandModel};
use nalgebra::Vector3;

/// `(|W|, [A, B, C, A', B', C'])` at `z = |W|^2`, computed with mpmath at 50 digits (series
/// with 60 terms for z < 50, closed form and numerical differentiation at 50 digits above).
/// Kept at 20 digits as printed, so that the rounding to f64 is the compiler's.
#[allow(clippy::excessive_precision)]
const REFERENCE: [(f64, [f64; 6]); 7] = [
    (
        0.0,
        [
            1.0,
            0.5,
            1.6666666666666666667e-1,
            -1.6666666666666666667e-1,
            -4.1666666666666666667e-2,
            -8.3333333333333333333e-3,
        ],
    ),
    (
        1e-12,
        [
            1.0,
            0.5,
            1.6666666666666666667e-1,
            -1.6666666666666666667e-1,
            -4.1666666666666666667e-2,
            -8.3333333333333333333e-3,
        ],
    ),
    (
        1e-8,
        [
            9.9999999999999998333e-1,
            4.9999999999999999583e-1,
            1.6666666666666666583e-1,
            -1.66666666666666665e-1,
            -4.1666666666666666389e-2,
            -8.3333333333333332937e-3,
        ],
    ),
    (
        1e-4,
        [
            9.9999999833333333417e-1,
            4.9999999958333333347e-1,
            1.6666666658333333335e-1,
            -1.6666666650000000006e-1,
            -4.1666666638888888896e-2,
            -8.3333333293650793659e-3,
        ],
    ),
    (
        1e-2,
        [
            9.9998333341666646825e-1,
            4.9999583334722219742e-1,
            1.6666583333531745756e-1,
            -1.6666500000595236993e-1,
            -4.1666388889632935406e-2,
            -8.3332936508763226511e-3,
        ],
    ),
    (
        1.0,
        [
            8.4147098480789650665e-1,
            4.596976941318602826e-1,
            1.5852901519210349335e-1,
            -1.5058433946987839463e-1,
            -3.8962201727912029273e-2,
            -7.9446757222250987217e-3,
        ],
    ),
    (
        1e3,
        [
            8.2687954053200256026e-4,
            4.3762092370929700892e-7,
            9.9917312045946799744e-7,
            2.8077609837508549426e-7,
            4.1300214934229198312e-10,
            -1.2799492188345534917e-12,
        ],
    ),
];

#[test]
fn segment_functions_match_50_digit_references() {
    for (w, r) in REFERENCE {
        let (a, b, c) = abc(Dual::new(w * w, 1.0));
        let got = [a.re, b.re, c.re, a.eps, b.eps, c.eps];
        for (i, (g, e)) in got.iter().zip(r).enumerate() {
            // Values within 4 ulps; derivatives within 64 ulps (at |W| = 1e3 the closed-form
            // derivative divides by t^3 and sums three terms of similar size).
            let ulps = if i < 3 { 4.0 } else { 64.0 };
            let tol = ulps * f64::EPSILON * e.abs().max(f64::MIN_POSITIVE);
            assert!((g - e).abs() <= tol, "|W|={w} item {i}: {g:e} vs {e:e}");
        }
    }
}

/// A one-segment strand of length `l` at the origin with the identity root frame.
fn one_segment(l: f64) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::H1, l, 1);
    m.root_frame = nalgebra::Matrix3::identity();
    m
}

#[test]
fn constant_curvature_segment_is_the_closed_form_helix() {
    let (k0, k1) = (30.0, 80.0);
    let x: f64 = k0 * k0 + k1 * k1;
    let (radius, pitch) = (k1 / x, 2.0 * std::f64::consts::PI * k0 / x);
    let turn = 2.0 * std::f64::consts::PI / x.sqrt();
    let model = one_segment(3.0 * turn);
    let q = [k0, k1];
    let axis = Vector3::new(k0, k1, 0.0) / x.sqrt();
    let perp = |s: f64| {
        let r = centreline(&model, &q, s).0;
        r - axis * r.dot(&axis)
    };
    for s in [0.1 * turn, 0.37 * turn, 1.2 * turn] {
        // Half a turn later the point is diametrically opposite: distance = 2 radius.
        let d = (perp(s + 0.5 * turn) - perp(s)).norm();
        assert!((d - 2.0 * radius).abs() < 1e-15, "{d} vs {}", 2.0 * radius);
        // A full turn later: same perpendicular position, advanced by the pitch.
        let (r0, r1) = (
            centreline(&model, &q, s).0,
            centreline(&model, &q, s + turn).0,
        );
        assert!((perp(s + turn) - perp(s)).norm() < 1e-15);
        assert!(((r1 - r0).dot(&axis) - pitch).abs() < 1e-15);
    }
}

#[test]
fn straight_and_planar_special_cases() {
    let model = one_segment(0.05);
    // Twist only: the centreline stays on n0 (= x) exactly, the frame turns about it.
    let (r, f) = centreline(&model, &[40.0, 0.0], 0.05);
    assert_eq!((r.y, r.z), (0.0, 0.0));
    assert!((r.x - 0.05).abs() < 1e-17);
    assert!((f[(1, 1)] - (2.0f64).cos()).abs() < 1e-15);
    // Bend only: a planar arc of radius 1/k1 in the n0-n2 plane.
    let k1 = 20.0;
    for s in [0.01, 0.03, 0.05] {
        let (r, _) = centreline(&model, &[0.0, k1], s);
        assert_eq!(r.y, 0.0);
        let centre = Vector3::new(0.0, 0.0, -1.0 / k1);
        assert!(((r - centre).norm() - 1.0 / k1).abs() < 1e-15);
    }
}

#[test]
fn frames_stay_orthonormal_on_curly_long_strands() {
    let mut model = StrandModel::uniform(HairType::GA1, 0.3, 20);
    model.root_frame = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
    let q: Vec<f64> = (0..40).map(|i| 300.0 * ((i as f64) * 1.7).sin()).collect();
    for p in placements(&model, &q) {
        let f = p.frame.values();
        let m = nalgebra::Matrix3::from_fn(|i, j| f[i][j]);
        let err = (m.transpose() * m - nalgebra::Matrix3::identity())
            .abs()
            .max();
        assert!(err < 1e-14, "orthonormality error {err:e}");
    }
}

#[test]
fn segment_map_is_smooth_through_zero_curvature() {
    // Near |W| = 0 the map must equal its Taylor expansion P = (u - u^3 k1^2/6, ...), with
    // no 0/0: compare at |W| = 1e-9 with the first two terms (error O(u^5 |W|^4)).
    let (k0, k1, u) = (6e-10, 8e-10, 0.01);
    let m = segment_map(k0, k1, u);
    let c = u * u * u / 6.0;
    let expected = [u - c * k1 * k1, c * k0 * k1, -u * u / 2.0 * k1];
    for (got, want) in m.p.0.iter().zip(expected) {
        // Both sides are rounded a few times: allow 4 ulps.
        assert!((got - want).abs() <= 4.0 * f64::EPSILON * want.abs());
    }
    let zero = segment_map(0.0, 0.0, u);
    assert_eq!(zero.p.0, [u, 0.0, 0.0]);
}

/// Central differences with step `h`: error O(h^2 f''') plus rounding O(eps/h).
fn fd_jacobian(model: &StrandModel, q: &[f64], s: f64, h: f64) -> nalgebra::DMatrix<f64> {
    let mut j = nalgebra::DMatrix::zeros(3, q.len());
    for c in 0..q.len() {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[c] += h;
        qm[c] -= h;
        let d = (centreline(model, &qp, s).0 - centreline(model, &qm, s).0) / (2.0 * h);
        j.set_column(c, &d);
    }
    j
}

#[test]
fn jacobians_match_central_differences() {
    let model = StrandModel::uniform(HairType::H1, 0.1, 5);
    for q in [
        vec![0.0; 10],
        vec![1e-9, -2e-9, 3e-9, 1e-9, 0.0, 5e-10, -1e-9, 2e-9, 1e-9, 0.0],
        (0..10).map(|i| 40.0 * ((i as f64) * 0.9).cos()).collect(),
    ] {
        for s in [0.013, 0.05, 0.1] {
            let j = point_jacobian(&model, &q, s);
            // h = 1e-4 rad/m: curvature scale of the state is 40 1/m over 0.1 m, so
            // truncation ~ h^2 * L^3 ~ 1e-11 m and rounding ~ 1e-16 * 0.1 / 1e-4 ~ 1e-13.
            let fd = fd_jacobian(&model, &q, s, 1e-4);
            assert!(
                (&j - &fd).abs().max() < 1e-10,
                "J at s={s}: {:e}",
                (&j - &fd).abs().max()
            );
            let dj = point_jacobian_derivative(&model, &q, s);
            for (b, djb) in dj.iter().enumerate() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[b] += 1e-4;
                qm[b] -= 1e-4;
                let fd = (point_jacobian(&model, &qp, s) - point_jacobian(&model, &qm, s)) / 2e-4;
                // Same truncation argument one derivative higher: ~ h^2 * L^4.
                assert!((djb - &fd).abs().max() < 1e-9, "dJ/dq_{b} at s={s}");
            }
        }
    }
}

#[test]
fn dual_scalar_is_a_real() {
    // Guards the generic code path used above: a dual of a constant has zero derivative.
    assert_eq!(Dual::<f64>::cst(3.0).eps, 0.0);
}
