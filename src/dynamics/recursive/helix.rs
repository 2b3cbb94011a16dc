//! One helical segment in the frame of its start, in plain `f64`: the coefficients `a, b, c`
//! with their derivatives in `x = |w|^2`, and the directional derivatives of the segment map
//! in its curvatures `w = (k0, k1, 0)` (rad/m), written out by hand.
//!
//! Everything rests on `Phi(u, w) = u I + b [w]x + c [w]x^2 = int_0^u E(s) ds`, which maps a
//! vector `e` to `Phi e = a e + b w x e + c (w.e) w` (using `u - c x = a`). The centreline
//! offset is `P = Phi e0`, the angular generators are `g_j = Phi e_j`
//! (`docs/discretisation.md`), so every kinematic quantity of a segment and every derivative of
//! it is a contraction of the derivatives of `Phi e`, which [`d_phi`] gives to third order.
//! No case distinction at `w = 0`: the coefficients are entire functions of `z = u^2 |w|^2`,
//! summed as series for small `z`. Accuracy (unit tests): the coefficients and their first
//! three derivatives to 4e-15 relative against 140-digit references at `z` from 0 to 1e4; the
//! segment map, `dP/dk` and `E` to 1e-14 against the dual-number kinematics
//! (`model::kinematics`); the tangents against central differences.

use nalgebra::{Matrix3, Vector3};

/// A 3-vector (m, rad, or their rates, as the caller says).
pub type V3 = Vector3<f64>;

/// Below this `z` the family comes from its series; see [`family`].
const SERIES_BELOW: f64 = 2.0;
/// From this `z` on, derivatives use the recurrence that divides by `z`; see [`family`].
const DIVIDE_FROM: f64 = 12.0;
/// `1/m!` for `m = 0..=9`.
const INV_FACT: [f64; 10] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362880.0,
];

/// `a(x), b(x), c(x)` of a segment at one local arclength `u` (m) and their first `K - 1`
/// derivatives in `x = k0^2 + k1^2`: `a[n] = d^n a / dx^n` (units m^(1+2n), m^(2+2n),
/// m^(3+2n)).
#[derive(Clone, Copy, Debug)]
pub struct Coefs<const K: usize> {
    /// `a = u A(u^2 x)` and its derivatives.
    pub a: [f64; K],
    /// `b = u^2 B(u^2 x)` and its derivatives.
    pub b: [f64; K],
    /// `c = u^3 C(u^2 x)` and its derivatives.
    pub c: [f64; K],
}

/// The coefficients at local arclength `u` for `x = |w|^2` (rad^2/m^2), `K <= 4`.
#[inline(always)]
pub fn coefs<const K: usize>(x: f64, u: f64) -> Coefs<K> {
    let f = family::<K>(x * (u * u));
    let (mut a, mut b, mut c) = ([0.0; K], [0.0; K], [0.0; K]);
    // d^n/dx^n of u^p F(u^2 x) is u^(p + 2n) F^(n)(z).
    let u2 = u * u;
    let mut scale = u;
    for n in 0..K {
        a[n] = scale * f[n][0];
        b[n] = scale * u * f[n][1];
        c[n] = scale * u2 * f[n][2];
        scale *= u2;
    }
    Coefs { a, b, c }
}

/// `out[n] = [f_1^(n)(z), f_2^(n)(z), f_3^(n)(z)]` for `n < K <= 4`, where
/// `f_m(z) = sum_k (-z)^k / (2k + m)!` (`f_1 = A`, `f_2 = B`, `f_3 = C`).
///
/// Three regimes (measured worst 3.7e-15 relative to the largest member of each derivative
/// order, against 140-digit references, switch points included):
/// - `z < 2`: the two highest members by their series, `f_m = 1/m! - z f_(m+2)` downwards,
///   then derivatives by `f_m' = (m f_(m+2) - f_(m+1)) / 2`;
/// - `2 <= z < 12`: the same, with `f_1 .. f_3` from their closed forms;
/// - `z >= 12`: closed forms and `f_m^(n+1) = (f_(m-1)^(n) - (m + 2n) f_m^(n)) / (2z)`
///   (the identity above with the recurrence substituted: the other form cancels to
///   `O(eps z^n)` there, this one to `O(eps / z)` near 0).
pub fn family<const K: usize>(z: f64) -> [[f64; 3]; K] {
    debug_assert!((1..=4).contains(&K) && z >= 0.0);
    let mut out = [[0.0; 3]; K];
    if z >= DIVIDE_FROM {
        let mut d = closed_forms(z);
        for (n, row) in out.iter_mut().enumerate() {
            row.copy_from_slice(&d[1..4]);
            if n + 1 < K {
                let f0 = -0.5 * d[1];
                let inv = 0.5 / z;
                let nn = 2.0 * n as f64;
                let f1 = (d[0] - (1.0 + nn) * d[1]) * inv;
                let f2 = (d[1] - (2.0 + nn) * d[2]) * inv;
                let f3 = (d[2] - (3.0 + nn) * d[3]) * inv;
                d = [f0, f1, f2, f3];
            }
        }
        return out;
    }
    // f_1 .. f_top, top = 3 + 2 (K - 1): enough members for K - 1 derivatives of f_3.
    let top = 1 + 2 * K;
    let mut f = [0.0; 10];
    (f[top - 1], f[top]) = series_pair(z, top - 1, terms_for(z));
    for m in (1..top - 1).rev() {
        f[m] = INV_FACT[m] - z * f[m + 2];
    }
    if z >= SERIES_BELOW {
        let c = closed_forms(z);
        f[1..4].copy_from_slice(&c[1..4]);
    }
    for (n, row) in out.iter_mut().enumerate() {
        row.copy_from_slice(&f[1..4]);
        if n + 1 < K {
            // The next derivative of the members still needed (the top two drop out each time).
            for m in 1..=top - 2 * (n + 1) {
                f[m] = 0.5 * (m as f64 * f[m + 2] - f[m + 1]);
            }
        }
    }
    out
}

/// `[f_0, f_1, f_2, f_3]` from `t = sqrt z` (`z >= 2`, no cancellation beyond `6 eps / z`).
#[inline]
fn closed_forms(z: f64) -> [f64; 4] {
    let t = z.sqrt();
    let (h, hc) = (0.5 * t).sin_cos();
    let s = 2.0 * h * hc;
    [1.0 - 2.0 * h * h, s / t, 2.0 * h * h / z, (t - s) / (z * t)]
}

/// Most series terms ever summed (for `z < DIVIDE_FROM`).
const MAX_TERMS: usize = 15;

/// `SERIES[m][k] = (-1)^k / (2k + m)!`, the coefficients of `f_m`.
const SERIES: [[f64; MAX_TERMS]; 10] = {
    let mut t = [[0.0; MAX_TERMS]; 10];
    let mut m = 0;
    while m < 10 {
        let mut c = INV_FACT[m];
        let mut k = 0;
        while k < MAX_TERMS {
            t[m][k] = c;
            let next = (2 * k + m) as f64;
            c = -c / ((next + 1.0) * (next + 2.0));
            k += 1;
        }
        m += 1;
    }
    t
};

/// Terms of the series of `f_m`, `m >= 2`, for a first omitted term below `1e-17 f_m(z)`
/// (counted with mpmath for the upper end of each range).
#[inline]
fn terms_for(z: f64) -> usize {
    match z {
        z if z < 1e-8 => 2,
        z if z < 1e-4 => 4,
        z if z < 1e-2 => 5,
        z if z < 0.3 => 8,
        z if z < SERIES_BELOW => 10,
        _ => MAX_TERMS,
    }
}

/// `(f_m(z), f_(m+1)(z))` by the first `terms` terms of their series (Horner's rule, the two
/// chains interleaved).
#[inline]
fn series_pair(z: f64, m: usize, terms: usize) -> (f64, f64) {
    let (c, d) = (&SERIES[m], &SERIES[m + 1]);
    let (mut p, mut q) = (c[terms - 1], d[terms - 1]);
    for k in (0..terms - 1).rev() {
        p = p * z + c[k];
        q = q * z + d[k];
    }
    (p, q)
}

/// `D^n (Phi(w) e)[d_1, .., d_n]`, `n = dirs.len() <= 3`, exact: with `x = w.w`, the scalar
/// factors follow Faa di Bruno (`Dx[d] = 2 w.d`, `D^2 x[d, d'] = 2 d.d'`), the vector factors
/// `w x e` and `(w.e) w` are linear and bilinear in `w`:
///
/// `D^n(Phi e)[S] = Da[S] e + Db[S] w x e + Dc[S] (w.e) w
///     + sum_i (Db[S-i] d_i x e + Dc[S-i] ((d_i.e) w + (w.e) d_i))
///     + sum_(i<j) Dc[S-i-j] ((d_i.e) d_j + (d_j.e) d_i)`.
///
/// `SPATIAL = false`: `w`, `e` and the directions lie in the plane of `e0, e1` (the 2-DOF
/// model's curvatures, rates and basis vectors), so every cross product is along `e2` and
/// every other term in the plane; `true`: any vectors (the 3-DOF model).
pub fn d_phi<const SPATIAL: bool>(co: &Coefs<4>, w: &V3, e: &V3, dirs: &[V3]) -> V3 {
    debug_assert!(SPATIAL || (w.z == 0.0 && e.z == 0.0 && dirs.iter().all(|d| d.z == 0.0)));
    let dot = |a: &V3, b: &V3| {
        if SPATIAL {
            a.dot(b)
        } else {
            a.x * b.x + a.y * b.y
        }
    };
    let lam = |d: &V3| 2.0 * dot(w, d);
    let mu = |a: &V3, b: &V3| 2.0 * dot(a, b);
    let (a, b, c) = (&co.a, &co.b, &co.c);
    // Da, Db, Dc over all directions; Db, Dc without direction i; Dc without the pair
    // (0, 1), (0, 2), (1, 2).
    let (mut rest_b, mut rest_c, mut pair_c) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    let (da, db, dc) = match dirs {
        [] => (a[0], b[0], c[0]),
        [d1] => {
            let l1 = lam(d1);
            (rest_b[0], rest_c[0]) = (b[0], c[0]);
            (a[1] * l1, b[1] * l1, c[1] * l1)
        }
        [d1, d2] => {
            let (l1, l2, m12) = (lam(d1), lam(d2), mu(d1, d2));
            (rest_b[0], rest_c[0]) = (b[1] * l2, c[1] * l2);
            (rest_b[1], rest_c[1]) = (b[1] * l1, c[1] * l1);
            pair_c[0] = c[0];
            let both = |f: &[f64; 4]| f[2] * l1 * l2 + f[1] * m12;
            (both(a), both(b), both(c))
        }
        [d1, d2, d3] => {
            let (l1, l2, l3) = (lam(d1), lam(d2), lam(d3));
            let (m12, m13, m23) = (mu(d1, d2), mu(d1, d3), mu(d2, d3));
            let two = |f: &[f64; 4], la: f64, lb: f64, mab: f64| f[2] * la * lb + f[1] * mab;
            (rest_b[0], rest_c[0]) = (two(b, l2, l3, m23), two(c, l2, l3, m23));
            (rest_b[1], rest_c[1]) = (two(b, l1, l3, m13), two(c, l1, l3, m13));
            (rest_b[2], rest_c[2]) = (two(b, l1, l2, m12), two(c, l1, l2, m12));
            pair_c = [c[1] * l3, c[1] * l2, c[1] * l1];
            let all = |f: &[f64; 4]| f[3] * l1 * l2 * l3 + f[2] * (l1 * m23 + l2 * m13 + l3 * m12);
            (all(a), all(b), all(c))
        }
        _ => unreachable!("at most three directions"),
    };
    let we = dot(w, e);
    // The coefficients of e and w, the cross products, then each direction's own terms.
    let (ce, mut cw) = (da, dc * we);
    let mut cross = w.cross(e) * db;
    let mut along = V3::zeros();
    for (i, d) in dirs.iter().enumerate() {
        let de = dot(d, e);
        cross += d.cross(e) * rest_b[i];
        cw += rest_c[i] * de;
        let mut cd = rest_c[i] * we;
        for (pi, (j, k)) in [(0, 1), (0, 2), (1, 2)].into_iter().enumerate() {
            // (d_j.e) d_k + (d_k.e) d_j: the coefficient of d_i from the pairs holding it.
            if j == i && k < dirs.len() {
                cd += pair_c[pi] * dot(&dirs[k], e);
            } else if k == i {
                cd += pair_c[pi] * dot(&dirs[j], e);
            }
        }
        along += d * cd;
    }
    if SPATIAL {
        e * ce + w * cw + along + cross
    } else {
        // In the plane, the cross products have their e2 component only.
        V3::new(
            ce * e.x + cw * w.x + along.x,
            ce * e.y + cw * w.y + along.y,
            cross.z,
        )
    }
}

/// The kinematics of one point of a segment at local arclength `u`, in the segment's start
/// frame, given the segment's `C` curvatures `k`, their rates `v` and accelerations `vp`.
#[derive(Clone, Copy, Debug)]
pub struct Local<const C: usize> {
    /// `P(u)` (m) `= g_0`.
    pub p: V3,
    /// `dP/dk_j` (m^2).
    pub dp: [V3; C],
    /// The angular generators `g_j = Phi e_j` (m): `dE/dk_j E^T = [g_j]x`.
    pub g: [V3; C],
    /// `dP/dt` (m/s).
    pub pd: V3,
    /// `d^2 P/dt^2` (m/s^2).
    pub pdd: V3,
    /// Angular velocity of the frame at `u` relative to the start frame (rad/s).
    pub orel: V3,
    /// Its time derivative (rad/s^2), when rotational inertia needs it (else zero).
    pub orel_d: V3,
}

impl<const C: usize> Default for Local<C> {
    fn default() -> Self {
        let z = V3::zeros();
        Local {
            p: z,
            dp: [z; C],
            g: [z; C],
            pd: z,
            pdd: z,
            orel: z,
            orel_d: z,
        }
    }
}

/// `sum_j x_j c_j`.
#[inline(always)]
fn combine<const C: usize>(x: &[V3; C], c: &[f64; C]) -> V3 {
    let mut s = x[0] * c[0];
    for j in 1..C {
        s += x[j] * c[j];
    }
    s
}

/// The kinematics of a segment with `C` coordinates per segment: the 2-DOF model ([`Planar`],
/// `w = (k0, k1, 0)`) or the 3-DOF one ([`Spatial`], `w = (k0, k1, k2)`). The solver is
/// written once over this; each model has its own closed forms.
pub trait Helix<const C: usize>: Copy + Clone + std::fmt::Debug + Default + Send + 'static {
    /// The Darboux vector of curvatures `k` (or of their rates).
    fn darboux(k: &[f64; C]) -> V3;
    /// `P(u)` (m) from the coefficients at `u`.
    fn offset<const K: usize>(co: &Coefs<K>, k: &[f64; C]) -> V3;
    /// [`Local`] at rest: `P`, `dP/dk_j` and `g_j` (`K >= 2`).
    fn shape<const K: usize>(co: &Coefs<K>, k: &[f64; C]) -> Local<C>;
    /// [`Local`] with rates `v` and accelerations `vp` (`rot`: also `orel_d`).
    fn local(co: &Coefs<3>, k: &[f64; C], v: &[f64; C], vp: &[f64; C], rot: bool) -> Local<C>;
    /// The rotation `E = I + a [w]x + b [w]x^2` (columns: the frame at `u` in the start frame).
    fn rotation(a: f64, b: f64, k: &[f64; C]) -> Matrix3<f64>;
    /// [`d_phi`] for this model's vectors.
    fn d_phi(co: &Coefs<4>, w: &V3, e: &V3, dirs: &[V3]) -> V3;
}

/// The 2-DOF Super-Helix: twist and the bend about the major axis.
#[derive(Clone, Copy, Debug, Default)]
pub struct Planar;

/// The 3-DOF Super-Helix: twist and both bends.
#[derive(Clone, Copy, Debug, Default)]
pub struct Spatial;

impl Helix<2> for Planar {
    #[inline(always)]
    fn darboux(k: &[f64; 2]) -> V3 {
        V3::new(k[0], k[1], 0.0)
    }
    #[inline(always)]
    fn offset<const K: usize>(co: &Coefs<K>, k: &[f64; 2]) -> V3 {
        offset(co, *k)
    }
    #[inline(always)]
    fn shape<const K: usize>(co: &Coefs<K>, k: &[f64; 2]) -> Local<2> {
        shape(co, *k)
    }
    #[inline(always)]
    fn local(co: &Coefs<3>, k: &[f64; 2], v: &[f64; 2], vp: &[f64; 2], rot: bool) -> Local<2> {
        local(co, *k, *v, *vp, rot)
    }
    #[inline(always)]
    fn rotation(a: f64, b: f64, k: &[f64; 2]) -> Matrix3<f64> {
        rotation(a, b, *k)
    }
    #[inline(always)]
    fn d_phi(co: &Coefs<4>, w: &V3, e: &V3, dirs: &[V3]) -> V3 {
        d_phi::<false>(co, w, e, dirs)
    }
}

/// `P(u)` (m) of the 2-DOF model from the coefficients at `u`.
#[inline]
pub fn offset<const K: usize>(co: &Coefs<K>, k: [f64; 2]) -> V3 {
    let (a, b, c) = (co.a[0], co.b[0], co.c[0]);
    V3::new(a + c * k[0] * k[0], c * k[0] * k[1], -b * k[1])
}

/// [`Local`] at rest of the 2-DOF model: `P`, `dP/dk_j` and `g_j` from the coefficients at
/// `u` (`K >= 2`).
#[inline]
pub fn shape<const K: usize>(co: &Coefs<K>, k: [f64; 2]) -> Local<2> {
    let (a, a1, b, b1, c, c1) = (co.a[0], co.a[1], co.b[0], co.b[1], co.c[0], co.c[1]);
    let (k0, k1) = (k[0], k[1]);
    let g1 = V3::new(c * k0 * k1, a + c * k1 * k1, b * k0);
    // D(Phi e0)[e_j] = 2 k_j (a' e0 + b' w x e0 + c' k0 w) + b e_j x e0 + c ((e_j.e0) w + k0 e_j).
    let pp = V3::new(a1 + c1 * k0 * k0, c1 * k0 * k1, -b1 * k1);
    let dp0 = pp * (2.0 * k0) + V3::new(2.0 * c * k0, c * k1, 0.0);
    let dp1 = pp * (2.0 * k1) + V3::new(0.0, c * k0, -b);
    let p = offset(co, k);
    Local {
        p,
        dp: [dp0, dp1],
        g: [p, g1],
        ..Local::default()
    }
}

/// [`Local`] of the 2-DOF model from the coefficients at `u` (`rot`: also `orel_d`).
/// Specialised forms of [`d_phi`] for `w, e_j, v, vp` in the plane of `e0, e1`; the unit
/// tests check them against it.
#[inline(always)]
pub fn local(co: &Coefs<3>, k: [f64; 2], v: [f64; 2], vp: [f64; 2], rot: bool) -> Local<2> {
    let ([_, a1, a2], [_, b1, b2], [c, c1, c2]) = (co.a, co.b, co.c);
    let (k0, k1) = (k[0], k[1]);
    let mut at = shape(co, k);
    let ([dp0, dp1], [p, g1]) = (at.dp, at.g);
    at.pd = dp0 * v[0] + dp1 * v[1];
    // D^2(Phi e0)[w', w'] with lam = 2 w.w', mu = 2 w'.w'.
    let lam = 2.0 * (k0 * v[0] + k1 * v[1]);
    let mu = 2.0 * (v[0] * v[0] + v[1] * v[1]);
    let l2 = lam * lam;
    let (a2s, b2s, c2s) = (a2 * l2 + a1 * mu, b2 * l2 + b1 * mu, c2 * l2 + c1 * mu);
    let cl = 2.0 * c1 * lam;
    let h = V3::new(
        a2s + c2s * k0 * k0 + 2.0 * cl * v[0] * k0 + 2.0 * c * v[0] * v[0],
        c2s * k0 * k1 + cl * (v[0] * k1 + k0 * v[1]) + 2.0 * c * v[0] * v[1],
        -b2s * k1 - 2.0 * b1 * lam * v[1],
    );
    at.pdd = dp0 * vp[0] + dp1 * vp[1] + h;
    at.orel = p * v[0] + g1 * v[1];
    if rot {
        // D(Phi w')[w'] = lam (a' w' + b' w x w' + c' (lam/2) w) + c ((mu/2) w + (lam/2) w').
        let wxv = k0 * v[1] - k1 * v[0];
        let s = lam * c1 * 0.5 * lam + c * 0.5 * mu;
        let t = lam * a1 + c * 0.5 * lam;
        let dd = V3::new(t * v[0] + s * k0, t * v[1] + s * k1, lam * b1 * wxv);
        at.orel_d = p * vp[0] + g1 * vp[1] + dd;
    }
    at
}

/// The rotation `E = I + a [w]x + b [w]x^2` of the 2-DOF model.
#[inline]
pub fn rotation(a: f64, b: f64, k: [f64; 2]) -> Matrix3<f64> {
    let (k0, k1) = (k[0], k[1]);
    Matrix3::new(
        1.0 - b * k1 * k1,
        b * k0 * k1,
        a * k1,
        b * k0 * k1,
        1.0 - b * k0 * k0,
        -a * k0,
        -a * k1,
        a * k0,
        1.0 - b * (k0 * k0 + k1 * k1),
    )
}

impl Helix<3> for Spatial {
    #[inline(always)]
    fn darboux(k: &[f64; 3]) -> V3 {
        V3::from(*k)
    }

    /// `P = Phi e0 = a e0 + b w x e0 + c k0 w`.
    #[inline]
    fn offset<const K: usize>(co: &Coefs<K>, k: &[f64; 3]) -> V3 {
        let (a, b, c) = (co.a[0], co.b[0], co.c[0]);
        let [k0, k1, k2] = *k;
        V3::new(a + c * k0 * k0, c * k0 * k1 + b * k2, c * k0 * k2 - b * k1)
    }

    /// `g_j = a e_j + b w x e_j + c k_j w`, and
    /// `dP/dk_m = 2 k_m (a' e0 + b' w x e0 + c' k0 w) + b e_m x e0 + c (delta_m0 w + k0 e_m)`.
    #[inline]
    fn shape<const K: usize>(co: &Coefs<K>, k: &[f64; 3]) -> Local<3> {
        let (a, a1, b, b1, c, c1) = (co.a[0], co.a[1], co.b[0], co.b[1], co.c[0], co.c[1]);
        let [k0, k1, k2] = *k;
        let p = Self::offset(co, k);
        let g1 = V3::new(c * k0 * k1 - b * k2, a + c * k1 * k1, c * k1 * k2 + b * k0);
        let g2 = V3::new(c * k0 * k2 + b * k1, c * k1 * k2 - b * k0, a + c * k2 * k2);
        let pp = V3::new(
            a1 + c1 * k0 * k0,
            c1 * k0 * k1 + b1 * k2,
            c1 * k0 * k2 - b1 * k1,
        );
        let dp0 = pp * (2.0 * k0) + V3::new(2.0 * c * k0, c * k1, c * k2);
        let dp1 = pp * (2.0 * k1) + V3::new(0.0, c * k0, -b);
        let dp2 = pp * (2.0 * k2) + V3::new(0.0, b, c * k0);
        Local {
            p,
            dp: [dp0, dp1, dp2],
            g: [p, g1, g2],
            ..Local::default()
        }
    }

    /// With `lam = 2 w.v`, `mu = 2 v.v`: `P' = sum dP_m v_m`,
    /// `P'' = sum dP_m v'_m + D^2(Phi e0)[v, v]`, `omega_rel = Phi v`,
    /// `omega_rel' = Phi v' + D(Phi v)[v]` (the terms of [`d_phi`] written out).
    #[inline]
    fn local(co: &Coefs<3>, k: &[f64; 3], v: &[f64; 3], vp: &[f64; 3], rot: bool) -> Local<3> {
        let ([_, a1, a2], [_, b1, b2], [c, c1, c2]) = (co.a, co.b, co.c);
        let mut at = Self::shape(co, k);
        let (w, vv) = (V3::from(*k), V3::from(*v));
        at.pd = combine(&at.dp, v);
        let lam = 2.0 * w.dot(&vv);
        let mu = 2.0 * vv.dot(&vv);
        let l2 = lam * lam;
        let (a2s, b2s, c2s) = (a2 * l2 + a1 * mu, b2 * l2 + b1 * mu, c2 * l2 + c1 * mu);
        // D^2(Phi e0)[v, v] = a'' e0 + b'' w x e0 + c'' k0 w + 2 b' lam v x e0
        //   + 2 c' lam (v0 w + k0 v) + 2 c v0 v  (a'' = a2 lam^2 + a1 mu, likewise b'', c'').
        let (wxe0, vxe0) = (V3::new(0.0, w.z, -w.y), V3::new(0.0, vv.z, -vv.y));
        let h = V3::x() * a2s
            + wxe0 * b2s
            + w * (c2s * w.x)
            + vxe0 * (2.0 * b1 * lam)
            + (w * vv.x + vv * w.x) * (2.0 * c1 * lam)
            + vv * (2.0 * c * vv.x);
        at.pdd = combine(&at.dp, vp) + h;
        at.orel = combine(&at.g, v);
        if rot {
            let s = lam * c1 * 0.5 * lam + c * 0.5 * mu;
            let t = lam * a1 + c * 0.5 * lam;
            let dd = vv * t + w * s + w.cross(&vv) * (lam * b1);
            at.orel_d = combine(&at.g, vp) + dd;
        }
        at
    }

    /// `E = I + a [w]x + b (w w^T - |w|^2 I)`.
    #[inline]
    fn rotation(a: f64, b: f64, k: &[f64; 3]) -> Matrix3<f64> {
        let [k0, k1, k2] = *k;
        let (s01, s12, s02) = (k0 * k0 + k1 * k1, k1 * k1 + k2 * k2, k0 * k0 + k2 * k2);
        Matrix3::new(
            1.0 - b * s12,
            b * k0 * k1 - a * k2,
            a * k1 + b * k0 * k2,
            b * k0 * k1 + a * k2,
            1.0 - b * s02,
            b * k1 * k2 - a * k0,
            b * k0 * k2 - a * k1,
            a * k0 + b * k1 * k2,
            1.0 - b * s01,
        )
    }

    #[inline(always)]
    fn d_phi(co: &Coefs<4>, w: &V3, e: &V3, dirs: &[V3]) -> V3 {
        d_phi::<true>(co, w, e, dirs)
    }
}

/// The derivative of a point's [`Local`] along one coordinate of its own segment: curvature
/// `m` (then `gamma = g_m`, the frame turns by `dE = [gamma]x E`), or its rate and acceleration
/// `(dv, dvp) e_m` (then `gamma = 0`).
#[derive(Clone, Copy, Debug, Default)]
pub struct LocalTangent<const C: usize> {
    /// The derivative of every field.
    pub d: Local<C>,
    /// The infinitesimal rotation of the frame at `u` (rad per unit of the coordinate).
    pub gamma: V3,
}

/// The distinct derivatives of `Phi e` at one point that the tangents along its own segment's
/// coordinates need (`(C - 1) C + C (C + 1) / 2 + 2 C` [`d_phi`] evaluations: nine for the
/// 2-DOF model, eighteen for the 3-DOF one; the rest are contractions).
#[derive(Clone, Copy, Debug)]
pub struct SeedTable<const C: usize> {
    /// `g_k[j][m] = D(Phi e_j)[e_m]` (`g_k[0]` is `dP/dk`).
    g_k: [[V3; C]; C],
    /// `D^2(Phi e0)[e_i, e_j]` (symmetric).
    p_kk: [[V3; C]; C],
    /// `D^3(Phi e0)[w', w', e_m]`.
    p_vvk: [V3; C],
    /// `D^2(Phi w')[w', e_m]`.
    o_vk: [V3; C],
}

impl<const C: usize> SeedTable<C> {
    /// The table at a point with coefficients `co` (third order), rest kinematics `at`,
    /// curvatures `k`, rates `v`.
    pub fn new<H: Helix<C>>(co: &Coefs<4>, at: &Local<C>, k: &[f64; C], v: &[f64; C]) -> Self {
        let w = H::darboux(k);
        let vv = H::darboux(v);
        let e = |i: usize| V3::ith(i, 1.0);
        let e0 = V3::x();
        let mut g_k = [[V3::zeros(); C]; C];
        g_k[0] = at.dp;
        for (j, row) in g_k.iter_mut().enumerate().skip(1) {
            for (m, x) in row.iter_mut().enumerate() {
                *x = H::d_phi(co, &w, &e(j), &[e(m)]);
            }
        }
        // Symmetric: each pair once.
        let mut p_kk = [[V3::zeros(); C]; C];
        for (i, m) in (0..C).flat_map(|i| (i..C).map(move |m| (i, m))) {
            p_kk[i][m] = H::d_phi(co, &w, &e0, &[e(i), e(m)]);
            p_kk[m][i] = p_kk[i][m];
        }
        SeedTable {
            g_k,
            p_kk,
            p_vvk: std::array::from_fn(|m| H::d_phi(co, &w, &e0, &[vv, vv, e(m)])),
            o_vk: std::array::from_fn(|m| H::d_phi(co, &w, &vv, &[vv, e(m)])),
        }
    }
}

/// Along curvature `k_m` of the point's segment, from its [`SeedTable`] and primal [`Local`],
/// with rates `v` and accelerations `vp`.
#[inline]
pub fn tangent_k<const C: usize>(
    t: &SeedTable<C>,
    at: &Local<C>,
    v: &[f64; C],
    vp: &[f64; C],
    m: usize,
) -> LocalTangent<C> {
    let dp: [V3; C] = std::array::from_fn(|j| t.p_kk[j][m]);
    let g: [V3; C] = std::array::from_fn(|j| t.g_k[j][m]);
    LocalTangent {
        d: Local {
            p: at.dp[m],
            dp,
            g,
            pd: combine(&dp, v),
            pdd: combine(&dp, vp) + t.p_vvk[m],
            orel: combine(&g, v),
            orel_d: combine(&g, vp) + t.o_vk[m],
        },
        gamma: at.g[m],
    }
}

/// Along the rate `dv` and acceleration `dvp` of coordinate `m` of the point's segment.
#[inline]
pub fn tangent_v<const C: usize>(
    t: &SeedTable<C>,
    at: &Local<C>,
    v: &[f64; C],
    m: usize,
    dv: f64,
    dvp: f64,
) -> LocalTangent<C> {
    let gm = at.g[m];
    // D(Phi e_m)[w'] + D(Phi w')[e_m].
    let mut mixed = V3::zeros();
    let mut p_vk = V3::zeros();
    for (j, vj) in v.iter().enumerate() {
        mixed += (t.g_k[m][j] + t.g_k[j][m]) * *vj;
        p_vk += t.p_kk[j][m] * *vj;
    }
    LocalTangent {
        d: Local {
            pd: at.dp[m] * dv,
            pdd: at.dp[m] * dvp + p_vk * (2.0 * dv),
            orel: gm * dv,
            orel_d: gm * dvp + mixed * dv,
            ..Local::default()
        },
        gamma: V3::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(z, [f_1, f_2, f_3]^(n) for n = 0..3)`: mpmath at 140 digits, the term-wise
    /// differentiated series `sum_k (-1)^k k!/(k-n)! z^(k-n) / (2k+m)!` until terms < 1e-80.
    /// Kept at 20 digits as printed, so that the rounding to f64 is the compiler's.
    #[allow(clippy::excessive_precision)]
    const FAMILY_REFERENCE: [(f64, [[f64; 3]; 4]); 16] = [
        (
            0.0,
            [
                [1.0, 5.0e-1, 1.6666666666666666667e-1],
                [
                    -1.6666666666666666667e-1,
                    -4.1666666666666666667e-2,
                    -8.3333333333333333333e-3,
                ],
                [
                    1.6666666666666666667e-2,
                    2.7777777777777777778e-3,
                    3.968253968253968254e-4,
                ],
                [
                    -1.1904761904761904762e-3,
                    -1.4880952380952380952e-4,
                    -1.6534391534391534392e-5,
                ],
            ],
        ),
        (
            1e-12,
            [
                [
                    9.9999999999983333333e-1,
                    4.9999999999995833333e-1,
                    1.6666666666665833333e-1,
                ],
                [
                    -1.6666666666665e-1,
                    -4.1666666666663888889e-2,
                    -8.3333333333329365079e-3,
                ],
                [
                    1.666666666666547619e-2,
                    2.7777777777776289683e-3,
                    3.9682539682538029101e-4,
                ],
                [
                    -1.1904761904761243386e-3,
                    -1.4880952380951719577e-4,
                    -1.6534391534390933141e-5,
                ],
            ],
        ),
        (
            1e-8,
            [
                [
                    9.9999999833333333417e-1,
                    4.9999999958333333347e-1,
                    1.6666666658333333335e-1,
                ],
                [
                    -1.6666666650000000006e-1,
                    -4.1666666638888888896e-2,
                    -8.3333333293650793659e-3,
                ],
                [
                    1.6666666654761904765e-2,
                    2.77777777628968254e-3,
                    3.9682539666005291008e-4,
                ],
                [
                    -1.190476189814814815e-3,
                    -1.488095237433862434e-4,
                    -1.653439152837902838e-5,
                ],
            ],
        ),
        (
            1e-4,
            [
                [
                    9.9998333341666646825e-1,
                    4.9999583334722219742e-1,
                    1.6666583333531745756e-1,
                ],
                [
                    -1.6666500000595236993e-1,
                    -4.1666388889632935406e-2,
                    -8.3332936508763226511e-3,
                ],
                [
                    1.6666547619378306377e-2,
                    2.7777628968584655667e-3,
                    3.9682374338924963604e-4,
                ],
                [
                    -1.1904695767346079653e-3,
                    -1.4880886243511503791e-4,
                    -1.6534331409427763503e-5,
                ],
            ],
        ),
        (
            1e-2,
            [
                [
                    9.9833416646828152307e-1,
                    4.9958347219742339044e-1,
                    1.6658335317184769319e-1,
                ],
                [
                    -1.6650005951278784863e-1,
                    -4.1638896328262890973e-2,
                    -8.3293659059844556802e-3,
                ],
                [
                    1.6654765211139217646e-2,
                    2.7762900131857631546e-3,
                    3.9666008296937139322e-4,
                ],
                [
                    -1.1898149651081958807e-3,
                    -1.48743398768064047e-4,
                    -1.6528379991829898527e-5,
                ],
            ],
        ),
        (
            0.3,
            [
                [
                    9.5074466511781170857e-1,
                    4.8762433258422101407e-1,
                    1.6418444960729430478e-1,
                ],
                [
                    -1.6171994148846335464e-1,
                    -4.0840000084383865954e-2,
                    -8.2150270627698337987e-3,
                ],
                [
                    1.6312486510807016078e-2,
                    2.7334314151201819533e-3,
                    3.9189204910883839995e-4,
                ],
                [
                    -1.1707696830056717767e-3,
                    -1.4683663319012607013e-4,
                    -1.6354881069478077265e-5,
                ],
            ],
        ),
        (
            1.0,
            [
                [
                    8.4147098480789650665e-1,
                    4.596976941318602826e-1,
                    1.5852901519210349335e-1,
                ],
                [
                    -1.5058433946987839463e-1,
                    -3.8962201727912029273e-2,
                    -7.9446757222250987217e-3,
                ],
                [
                    1.5508763002843465276e-2,
                    2.6322337208848612327e-3,
                    3.8058844160673216788e-4,
                ],
                [
                    -1.1258226396390645324e-3,
                    -1.4231966123285106042e-4,
                    -1.5942685181131971217e-5,
                ],
            ],
        ),
        (
            1.999,
            [
                [
                    6.9859163391978208763e-1,
                    4.220645539405137753e-1,
                    1.507795728265222173e-1,
                ],
                [
                    -1.35642490556995779e-1,
                    -3.6402569775198965224e-2,
                    -7.5723272984124253608e-3,
                ],
                [
                    1.4415121238393269932e-2,
                    2.4931937328164286886e-3,
                    3.6494915379268673831e-4,
                ],
                [
                    -1.0641222895118709751e-3,
                    -1.3607832879072091042e-4,
                    -1.5370271068628934355e-5,
                ],
            ],
        ),
        (
            2.0,
            [
                [
                    6.9845599863660835984e-1,
                    4.2202815261731276327e-1,
                    1.5077200068169582008e-1,
                ],
                [
                    -1.356280759678084716e-1,
                    -3.6400076649504291676e-2,
                    -7.5719623569436742409e-3,
                ],
                [
                    1.4414057146280308717e-2,
                    2.4930576575521737764e-3,
                    3.6493378380351988215e-4,
                ],
                [
                    -1.0640619368743269471e-3,
                    -1.3607219975818348531e-4,
                    -1.5369707268116349651e-5,
                ],
            ],
        ),
        (
            5.0,
            [
                [
                    3.5184490787569899038e-1,
                    3.2345457529143331881e-1,
                    1.2963101842486020192e-1,
                ],
                [
                    -9.6911778433286558444e-2,
                    -2.9506424270716764724e-2,
                    -6.543847998314728696e-3,
                ],
                [
                    1.1481288136201018014e-2,
                    2.1113918649580500453e-3,
                    3.2128157208568787556e-4,
                ],
                [
                    -8.9505514643618108488e-4,
                    -1.1870630535472822577e-4,
                    -1.3757913964176508361e-5,
                ],
            ],
        ),
        (
            11.99,
            [
                [
                    -9.1137384582492093552e-2,
                    1.6254376784664630331e-1,
                    9.1003952008548131239e-2,
                ],
                [
                    -3.5769907919049086034e-2,
                    -1.7357169319257076737e-2,
                    -4.6066759040449578987e-3,
                ],
                [
                    6.3752467076060594194e-3,
                    1.4036184052535121316e-3,
                    2.3670601338480870542e-4,
                ],
                [
                    -5.834561959343517131e-4,
                    -8.5340438862177371573e-5,
                    -1.0563956982491609938e-5,
                ],
            ],
        ),
        (
            12.0,
            [
                [
                    -9.1494764996574326554e-2,
                    1.6237026632015231343e-1,
                    9.0957897083047860546e-2,
                ],
                [
                    -3.570618461855222644e-2,
                    -1.7343137401536623059e-2,
                    -4.6043093720413028422e-3,
                ],
                [
                    6.3694140147476601082e-3,
                    1.4027652078164277414e-3,
                    2.3660039411124546468e-4,
                ],
                [
                    -5.8308240685259113837e-4,
                    -8.5299051339621097516e-5,
                    -1.0559897956762104639e-5,
                ],
            ],
        ),
        (
            30.0,
            [
                [
                    -1.3172645569509122915e-1,
                    1.0252696280208405333e-2,
                    3.7724215189836374305e-2,
                ],
                [
                    1.3735759454813984486e-2,
                    -2.537197470925133997e-3,
                    -1.7153324881550119597e-3,
                ],
                [
                    4.1093249138506101865e-4,
                    3.9807582230857534123e-4,
                    1.0065774949749876336e-4,
                ],
                [
                    -1.4870903640553828894e-4,
                    -3.2958707374439850479e-5,
                    -5.1088070695652667046e-6,
                ],
            ],
        ),
        (
            100.0,
            [
                [
                    -5.440211108893698134e-2,
                    1.8390715290764524523e-2,
                    1.0544021110889369813e-2,
                ],
                [
                    -3.9233470899375773546e-3,
                    -4.5591770835233015193e-4,
                    -6.6206740209517924588e-5,
                ],
                [
                    1.9485548407140611367e-4,
                    -1.0498381282641283734e-5,
                    -6.2442003652370264494e-7,
                ],
                [
                    4.9369806230587905447e-6,
                    1.2892288588362690804e-6,
                    -3.0637205134876826099e-8,
                ],
            ],
        ),
        (
            1e3,
            [
                [
                    6.4946269680604301001e-3,
                    2.1317303440107721723e-5,
                    9.935053730319395699e-4,
                ],
                [
                    4.8609403479591592409e-4,
                    3.2259961805901073283e-6,
                    -1.479599407827855494e-6,
                ],
                [
                    -2.3527977942089814112e-6,
                    2.3659502503677774739e-7,
                    5.3119966098646923991e-9,
                ],
                [
                    -1.1564151421345652749e-7,
                    -1.8861839722148239477e-9,
                    9.9705524383862450297e-11,
                ],
            ],
        ),
        (
            1e4,
            [
                [
                    -5.0636564110975879366e-3,
                    1.376811277123160659e-5,
                    1.0050636564110975879e-4,
                ],
                [
                    4.3369126434939076102e-5,
                    -2.5455963183200255749e-7,
                    -1.438754920760488349e-8,
                ],
                [
                    1.20086041312198837e-7,
                    2.2193682481133543166e-9,
                    -9.131094289698907002e-12,
                ],
                [
                    -1.1142496712015266118e-9,
                    5.338491591175935555e-12,
                    1.1416429540706233328e-13,
                ],
            ],
        ),
    ];

    // Reference: FAMILY_REFERENCE, relative to the largest member of each derivative order
    // (single members cross zero). Measured worst 3.7e-15 (values), 2.2e-16, 2.3e-15, 8.2e-16 (derivatives of order 1, 2, 3); the
    // tolerance 4e-14 is 10 times the worst.
    #[test]
    fn family_matches_50_digit_references() {
        let mut worst = [0.0f64; 4];
        for (z, r) in FAMILY_REFERENCE {
            let f = family::<4>(z);
            for n in 0..4 {
                let scale = r[n].iter().fold(0.0f64, |m, x| m.max(x.abs()));
                for m in 0..3 {
                    let e = (f[n][m] - r[n][m]).abs() / scale;
                    worst[n] = worst[n].max(e);
                    assert!(
                        e < 4e-14,
                        "z={z} n={n} m={}: {} vs {}",
                        m + 1,
                        f[n][m],
                        r[n][m]
                    );
                }
            }
        }
        eprintln!(
            "family: worst relative error per derivative order {:?}",
            worst.map(|w| format!("{w:.1e}"))
        );
    }

    use crate::model::kinematics::Darboux;
    use crate::model::scalar::Jet2;

    /// `k` as the oracle's Darboux vector.
    fn darboux<S: Copy, const C: usize>(k: [S; C]) -> Darboux<S> {
        match C {
            2 => Darboux::Two([k[0], k[1]]),
            _ => Darboux::Three([k[0], k[1], k[2]]),
        }
    }

    /// The reference kinematics of a point at `u`: `model::kinematics` with dual numbers for
    /// `P`, `g_j`, `E` and `dP/dk_j`, with Taylor jets along `k + v t + vp t^2 / 2` for `P'`,
    /// `P''`, `omega_rel = axial(E' E^T)` and `omega_rel' = axial(E'' E^T)`.
    fn reference<const C: usize>(
        k: [f64; C],
        v: [f64; C],
        vp: [f64; C],
        u: f64,
    ) -> (Local<C>, Matrix3<f64>) {
        let map = darboux(k).map(u);
        let (_, b, c) = map.abc;
        let g = std::array::from_fn(|j| V3::from(darboux(k).generator(u, b, c, j).values()));
        let dp = std::array::from_fn(|j| {
            V3::from(darboux(k).seeded(j).map(u).p.map(|x| x.eps).values())
        });
        let jets: [Jet2<f64>; C] = std::array::from_fn(|i| Jet2::new(k[i], v[i], 0.5 * vp[i]));
        let jm = darboux(jets).map(u);
        let m = |f: &dyn Fn(Jet2<f64>) -> f64| {
            let e = jm.e.map(f).values();
            Matrix3::from_fn(|i, j| e[i][j])
        };
        let (e0, e1, e2) = (m(&|x| x.c0), m(&|x| x.c1), m(&|x| 2.0 * x.c2));
        let axial = |a: Matrix3<f64>| {
            let s = (a - a.transpose()) * 0.5;
            V3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)])
        };
        let local = Local {
            p: V3::from(map.p.values()),
            dp,
            g,
            pd: V3::from(jm.p.map(|x| x.c1).values()),
            pdd: V3::from(jm.p.map(|x| 2.0 * x.c2).values()),
            orel: axial(e1 * e0.transpose()),
            orel_d: axial(e2 * e0.transpose()),
        };
        (local, e0)
    }

    /// Every field of a [`Local`] in one list.
    fn fields<const C: usize>(l: &Local<C>) -> Vec<V3> {
        let mut f = vec![l.p, l.pd, l.pdd, l.orel, l.orel_d];
        f.extend(l.dp);
        f.extend(l.g);
        f
    }

    fn check_local<const C: usize, H: Helix<C>>(k: [f64; C], u: f64) {
        let v = std::array::from_fn(|i| [0.7, -1.3, 2.1][i]);
        let vp = std::array::from_fn(|i| [5.0, 2.5, -3.5][i]);
        let x = k.iter().map(|k| k * k).sum::<f64>();
        let co3 = coefs::<3>(x, u);
        let at = H::local(&co3, &k, &v, &vp, true);
        let (r, e) = reference(k, v, vp, u);
        // Fields in the order of `fields`: P, P', P'', omega_rel, omega_rel', dP/dk, g.
        for (i, (a, b)) in fields(&at).iter().zip(fields(&r)).enumerate() {
            assert!(
                (a - b).norm() <= 1e-14 * (b.norm() + u),
                "field {i} k={k:?} u={u}: {a:?} vs {b:?}"
            );
        }
        assert!(
            (H::rotation(co3.a[0], co3.b[0], &k) - e).norm() < 1e-14,
            "E k={k:?}"
        );
        assert!((H::offset(&co3, &k) - at.p).norm() == 0.0);
        // The general derivative formula on the same quantities.
        let co4 = coefs::<4>(x, u);
        let (w, vv, vvp) = (H::darboux(&k), H::darboux(&v), H::darboux(&vp));
        let e0 = V3::x();
        let by_phi = [
            H::d_phi(&co4, &w, &e0, &[vv]),
            H::d_phi(&co4, &w, &e0, &[vvp]) + H::d_phi(&co4, &w, &e0, &[vv, vv]),
            H::d_phi(&co4, &w, &vv, &[]),
            H::d_phi(&co4, &w, &vvp, &[]) + H::d_phi(&co4, &w, &vv, &[vv]),
        ];
        for (a, b) in by_phi.iter().zip([r.pd, r.pdd, r.orel, r.orel_d]) {
            assert!((a - b).norm() <= 1e-14 * (b.norm() + u), "d_phi k={k:?}");
        }
    }

    // Reference: `model::kinematics` with dual numbers and Taylor jets (the oracle's own
    // kinematics, a different formulation: matrices of jets instead of the contracted
    // formulas), for both models, at straight, nearly straight, gently and strongly curved
    // segments. Agreement to 1e-14 relative (rounding of O(10) operations).
    #[test]
    fn local_matches_dual_and_jet_kinematics() {
        for (k, u) in [
            ([0.0, 0.0, 0.0], 0.01),
            ([1e-9, -2e-9, 3e-9], 0.01),
            ([3.0, -7.0, 4.0], 0.02),
            ([-40.0, 25.0, 10.0], 0.1),
            ([200.0, 150.0, -90.0], 0.05),
        ] {
            check_local::<2, Planar>([k[0], k[1]], u);
            check_local::<3, Spatial>(k, u);
            // The 3-DOF model with k2 = 0 is the 2-DOF one.
            check_local::<3, Spatial>([k[0], k[1], 0.0], u);
        }
    }

    // The planar shortcut of `d_phi` against its spatial form on in-plane vectors: the same
    // terms, so the same values to rounding (1e-15 relative measured; 1e-13 demanded).
    #[test]
    fn planar_d_phi_is_the_spatial_one_in_the_plane() {
        let co = coefs::<4>(12.0_f64.powi(2) + 30.0_f64.powi(2), 0.03);
        let (w, e) = (V3::new(12.0, -30.0, 0.0), V3::new(0.3, 0.9, 0.0));
        let d = [V3::new(1.0, 2.0, 0.0), V3::new(-0.5, 0.7, 0.0), V3::y()];
        for n in 0..=3 {
            let (a, b) = (
                d_phi::<false>(&co, &w, &e, &d[..n]),
                d_phi::<true>(&co, &w, &e, &d[..n]),
            );
            assert!((a - b).norm() <= 1e-13 * b.norm(), "n={n}: {a:?} vs {b:?}");
        }
    }

    /// Central differences of `local` in `k_m` and along `(v_m, v'_m)` against the tangents,
    /// every field, relative to the largest entry of the quotient.
    fn check_tangents<const C: usize, H: Helix<C>>(k: [f64; C]) {
        let u = 0.03;
        let v: [f64; C] = std::array::from_fn(|i| [0.7, -1.3, 2.1][i]);
        let vp: [f64; C] = std::array::from_fn(|i| [5.0, 2.5, -3.5][i]);
        let at = |k: [f64; C], v: [f64; C], vp: [f64; C]| {
            let x = k.iter().map(|k| k * k).sum::<f64>();
            H::local(&coefs::<3>(x, u), &k, &v, &vp, true)
        };
        let flat = |l: &Local<C>| {
            fields(l)
                .iter()
                .flat_map(|x| x.iter().copied().collect::<Vec<_>>())
                .collect::<Vec<f64>>()
        };
        let diff = |p: &Local<C>, m: &Local<C>, h: f64| -> Vec<f64> {
            flat(p)
                .iter()
                .zip(flat(m))
                .map(|(a, b)| (a - b) / (2.0 * h))
                .collect()
        };
        let close = |t: &[f64], fd: &[f64], what: &str| {
            let scale = fd.iter().fold(0.0f64, |s, x| s.max(x.abs()));
            for (i, (a, b)) in t.iter().zip(fd).enumerate() {
                assert!((a - b).abs() < 1e-7 * scale, "{what} entry {i}: {a} vs {b}");
            }
        };
        let x = k.iter().map(|k| k * k).sum::<f64>();
        let base = at(k, v, vp);
        let table = SeedTable::new::<H>(&coefs::<4>(x, u), &base, &k, &v);
        for m in 0..C {
            let h = 1e-6 * 30.0;
            let (mut kp, mut km) = (k, k);
            kp[m] += h;
            km[m] -= h;
            let fd = diff(&at(kp, v, vp), &at(km, v, vp), h);
            close(
                &flat(&tangent_k(&table, &base, &v, &vp, m).d),
                &fd,
                &format!("k{m}"),
            );
            let (dv, dvp, hv) = (1.0, 3.0, 1e-6);
            let (mut vpl, mut vmi, mut apl, mut ami) = (v, v, vp, vp);
            vpl[m] += hv * dv;
            vmi[m] -= hv * dv;
            apl[m] += hv * dvp;
            ami[m] -= hv * dvp;
            let fd = diff(&at(k, vpl, apl), &at(k, vmi, ami), hv);
            let t = flat(&tangent_v(&table, &base, &v, m, dv, dvp).d);
            close(&t, &fd, &format!("v{m}"));
        }
    }

    // Reference: central differences of `local` in k and v (step 1e-6 relative), to 1e-7 of
    // the quotient's largest entry (its own error is near 1e-9).
    #[test]
    fn tangents_match_differences_of_local() {
        check_tangents::<2, Planar>([12.0, -30.0]);
        check_tangents::<3, Spatial>([12.0, -30.0, 18.0]);
        check_tangents::<3, Spatial>([0.0, 0.0, 0.0]);
    }
}
