//! Scalars for exact derivatives: `f64`, forward-mode duals and second-order Taylor jets.
//!
//! The kinematics and the hand-written dynamics are written once, generic over [`Real`].
//! `Dual<S>` carries one directional derivative (Jacobian columns, local partials `dP/dk`);
//! `Jet2<S>` carries a truncated Taylor series in time, `f(t0 + tau) = c0 + c1 tau + c2 tau^2`,
//! so one pass along the strand yields position, velocity `c1` and acceleration `2 c2`.
//! Derivatives computed this way are exact up to rounding, which is what makes the
//! hand-written solver a usable oracle for the generated one.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// A real scalar with the few elementary functions the strand model needs.
pub trait Real:
    Copy
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    /// A constant (all derivative parts zero).
    fn cst(x: f64) -> Self;
    /// The value part (derivatives dropped).
    fn value(self) -> f64;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Square root (callers keep the argument away from zero).
    fn sqrt(self) -> Self;
    /// Multiplication by a plain constant.
    fn scale(self, k: f64) -> Self;
}

impl Real for f64 {
    fn cst(x: f64) -> Self {
        x
    }
    fn value(self) -> f64 {
        self
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn scale(self, k: f64) -> Self {
        self * k
    }
}

/// Forward-mode dual number `re + eps * d`, `d^2 = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<S> {
    /// Value.
    pub re: S,
    /// Directional derivative.
    pub eps: S,
}

impl<S: Real> Dual<S> {
    /// A variable seeded with derivative `eps`.
    pub fn new(re: S, eps: S) -> Self {
        Self { re, eps }
    }
}

impl<S: Real> Add for Dual<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, self.eps + o.eps)
    }
}
impl<S: Real> Sub for Dual<S> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.re - o.re, self.eps - o.eps)
    }
}
impl<S: Real> Mul for Dual<S> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self::new(self.re * o.re, self.re * o.eps + self.eps * o.re)
    }
}
impl<S: Real> Div for Dual<S> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let q = self.re / o.re;
        Self::new(q, (self.eps - q * o.eps) / o.re)
    }
}
impl<S: Real> Neg for Dual<S> {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.re, -self.eps)
    }
}
impl<S: Real> AddAssign for Dual<S> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<S: Real> SubAssign for Dual<S> {
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<S: Real> Real for Dual<S> {
    fn cst(x: f64) -> Self {
        Self::new(S::cst(x), S::cst(0.0))
    }
    fn value(self) -> f64 {
        self.re.value()
    }
    fn sin(self) -> Self {
        Self::new(self.re.sin(), self.re.cos() * self.eps)
    }
    fn cos(self) -> Self {
        Self::new(self.re.cos(), -(self.re.sin() * self.eps))
    }
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        Self::new(r, self.eps / r.scale(2.0))
    }
    fn scale(self, k: f64) -> Self {
        Self::new(self.re.scale(k), self.eps.scale(k))
    }
}

/// Second-order Taylor jet in time: `c0 + c1 tau + c2 tau^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet2<S> {
    /// Value.
    pub c0: S,
    /// First Taylor coefficient (the time derivative).
    pub c1: S,
    /// Second Taylor coefficient (half the second time derivative).
    pub c2: S,
}

impl<S: Real> Jet2<S> {
    /// A jet from its Taylor coefficients.
    pub fn new(c0: S, c1: S, c2: S) -> Self {
        Self { c0, c1, c2 }
    }
    /// `f(c0 + delta)` to second order, given `f`, `f'` and `f''` at `c0`.
    fn compose(self, f: S, df: S, ddf: S) -> Self {
        Self::new(
            f,
            df * self.c1,
            df * self.c2 + (ddf * self.c1 * self.c1).scale(0.5),
        )
    }
}

impl<S: Real> Add for Jet2<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.c0 + o.c0, self.c1 + o.c1, self.c2 + o.c2)
    }
}
impl<S: Real> Sub for Jet2<S> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.c0 - o.c0, self.c1 - o.c1, self.c2 - o.c2)
    }
}
impl<S: Real> Mul for Jet2<S> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.c0 * o.c0,
            self.c0 * o.c1 + self.c1 * o.c0,
            self.c0 * o.c2 + self.c1 * o.c1 + self.c2 * o.c0,
        )
    }
}
impl<S: Real> Div for Jet2<S> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let q0 = self.c0 / o.c0;
        let q1 = (self.c1 - q0 * o.c1) / o.c0;
        let q2 = (self.c2 - q0 * o.c2 - q1 * o.c1) / o.c0;
        Self::new(q0, q1, q2)
    }
}
impl<S: Real> Neg for Jet2<S> {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.c0, -self.c1, -self.c2)
    }
}
impl<S: Real> AddAssign for Jet2<S> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<S: Real> SubAssign for Jet2<S> {
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<S: Real> Real for Jet2<S> {
    fn cst(x: f64) -> Self {
        Self::new(S::cst(x), S::cst(0.0), S::cst(0.0))
    }
    fn value(self) -> f64 {
        self.c0.value()
    }
    fn sin(self) -> Self {
        let (s, c) = (self.c0.sin(), self.c0.cos());
        self.compose(s, c, -s)
    }
    fn cos(self) -> Self {
        let (s, c) = (self.c0.sin(), self.c0.cos());
        self.compose(c, -s, -c)
    }
    fn sqrt(self) -> Self {
        let r = self.c0.sqrt();
        let d = S::cst(0.5) / r;
        self.compose(r, d, -(d / self.c0).scale(0.5))
    }
    fn scale(self, k: f64) -> Self {
        Self::new(self.c0.scale(k), self.c1.scale(k), self.c2.scale(k))
    }
}

/// A 3-vector over any [`Real`] (nalgebra's generic bounds do not fit jets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<S>(pub [S; 3]);

/// A 3x3 matrix over any [`Real`], row-major: `self.0[row][col]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct M3<S>(pub [[S; 3]; 3]);

impl<S: Real> V3<S> {
    /// The zero vector.
    pub fn zero() -> Self {
        V3([S::cst(0.0); 3])
    }
    /// From plain numbers.
    pub fn from_f64(v: [f64; 3]) -> Self {
        V3([S::cst(v[0]), S::cst(v[1]), S::cst(v[2])])
    }
    /// Dot product.
    pub fn dot(self, o: Self) -> S {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    /// Cross product.
    pub fn cross(self, o: Self) -> Self {
        let (a, b) = (self.0, o.0);
        V3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    /// Multiplication by a scalar.
    pub fn mul_s(self, k: S) -> Self {
        V3(self.0.map(|x| x * k))
    }
    /// Applies `f` to every component.
    pub fn map<T>(self, f: impl FnMut(S) -> T) -> V3<T> {
        V3(self.0.map(f))
    }
    /// Value parts.
    pub fn values(self) -> [f64; 3] {
        self.0.map(Real::value)
    }
}

impl<S: Real> Add for V3<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        V3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl<S: Real> Sub for V3<S> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        V3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl<S: Real> AddAssign for V3<S> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<S: Real> M3<S> {
    /// The identity.
    pub fn identity() -> Self {
        let (o, z) = (S::cst(1.0), S::cst(0.0));
        M3([[o, z, z], [z, o, z], [z, z, o]])
    }
    /// From plain numbers (row-major).
    pub fn from_f64(m: [[f64; 3]; 3]) -> Self {
        M3(m.map(|r| r.map(S::cst)))
    }
    /// Matrix product.
    pub fn mul_m(&self, o: &Self) -> Self {
        let mut out = [[S::cst(0.0); 3]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = self.0[i][0] * o.0[0][j] + self.0[i][1] * o.0[1][j] + self.0[i][2] * o.0[2][j];
            }
        }
        M3(out)
    }
    /// Matrix-vector product.
    pub fn mul_v(&self, v: V3<S>) -> V3<S> {
        let r = |i: usize| self.0[i][0] * v.0[0] + self.0[i][1] * v.0[1] + self.0[i][2] * v.0[2];
        V3([r(0), r(1), r(2)])
    }
    /// Column `j` (the material frame vector `n_j` when this is a frame).
    pub fn col(&self, j: usize) -> V3<S> {
        V3([self.0[0][j], self.0[1][j], self.0[2][j]])
    }
    /// Transpose.
    pub fn transpose(&self) -> Self {
        let m = &self.0;
        M3([
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ])
    }
    /// Applies `f` to every entry.
    pub fn map<T>(&self, mut f: impl FnMut(S) -> T) -> M3<T> {
        M3(self.0.map(|r| r.map(&mut f)))
    }
    /// Value parts.
    pub fn values(&self) -> [[f64; 3]; 3] {
        self.0.map(|r| r.map(Real::value))
    }
    /// The axial vector of the skew part, `(m - m^T)/2 = [axial]x`.
    pub fn axial(&self) -> V3<S> {
        let m = &self.0;
        V3([
            (m[2][1] - m[1][2]).scale(0.5),
            (m[0][2] - m[2][0]).scale(0.5),
            (m[1][0] - m[0][1]).scale(0.5),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference: closed-form derivatives of elementary functions at one point.
    #[test]
    fn dual_and_jet_match_closed_forms() {
        let x = Dual::new(0.7, 1.0);
        let f = (x.sin() * x.sqrt()) / x.cos();
        let d = (0.7f64.cos() * 0.7f64.sqrt() + 0.7f64.sin() * 0.5 / 0.7f64.sqrt()) / 0.7f64.cos()
            + 0.7f64.sin() * 0.7f64.sqrt() * 0.7f64.sin() / 0.7f64.cos().powi(2);
        assert!((f.eps - d).abs() < 1e-14);
        // sin(0.7 + tau + 2 tau^2): c1 = cos(0.7), c2 = 2 cos(0.7) - sin(0.7)/2.
        let j = Jet2::new(0.7, 1.0, 2.0).sin();
        assert!((j.c1 - 0.7f64.cos()).abs() < 1e-15);
        assert!((j.c2 - (2.0 * 0.7f64.cos() - 0.5 * 0.7f64.sin())).abs() < 1e-15);
        // sqrt(4 + tau): c1 = 1/4, c2 = -1/64; 1/(1 + tau) = 1 - tau + tau^2.
        let s = Jet2::new(4.0, 1.0, 0.0).sqrt();
        assert!((s.c1 - 0.25).abs() < 1e-15 && (s.c2 + 1.0 / 64.0).abs() < 1e-15);
        let r = Jet2::cst(1.0) / Jet2::new(1.0, 1.0, 0.0);
        assert_eq!((r.c1, r.c2), (-1.0, 1.0));
    }
}
