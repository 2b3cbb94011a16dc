//! The few Symbolica operations the derivation uses, and 3-vectors of expressions.
//!
//! Everything that touches Symbolica's API for building and differentiating expressions is
//! here; `model.rs` is written in terms of these helpers.

use symbolica::atom::{Atom, AtomCore, Symbol};
use symbolica::symbol;

/// An expression.
pub type Ex = Atom;

/// A symbol and its expression.
#[derive(Clone, Debug)]
pub struct Var {
    /// The symbol.
    pub sym: Symbol,
    /// `Atom::var(sym)`.
    pub ex: Ex,
}

/// The variable called `name` (global in Symbolica's state; the same name is the same symbol).
pub fn var(name: &str) -> Var {
    let sym = symbol!(name);
    Var {
        sym,
        ex: Atom::var(sym),
    }
}

/// The integer `n`.
pub fn int(n: i64) -> Ex {
    Atom::num(n)
}

/// The rational `n / d`.
pub fn rat(n: i64, d: i64) -> Ex {
    Atom::num(n) / Atom::num(d)
}

/// Whether `e` is the number 0.
pub fn is_zero(e: &Ex) -> bool {
    e.is_zero()
}

/// `sum_s de/ds * rate(s)` over the rules `(s, rate)`: a directional derivative (chain rule
/// through symbols that stand for functions of other symbols).
pub fn directional(e: &Ex, rules: &[(Symbol, Ex)]) -> Ex {
    let mut acc = int(0);
    for (s, rate) in rules {
        if is_zero(rate) {
            continue;
        }
        let d = e.derivative(*s);
        if !is_zero(&d) {
            acc += d * rate;
        }
    }
    acc
}

/// A 3-vector of expressions.
#[derive(Clone, Debug)]
pub struct V3(pub [Ex; 3]);

impl V3 {
    /// The zero vector.
    pub fn zero() -> Self {
        V3([int(0), int(0), int(0)])
    }
    /// From three variables.
    pub fn of(v: &[Var]) -> Self {
        V3([v[0].ex.clone(), v[1].ex.clone(), v[2].ex.clone()])
    }
    /// Sum.
    pub fn add(&self, o: &V3) -> V3 {
        V3(std::array::from_fn(|i| &self.0[i] + &o.0[i]))
    }
    /// Difference.
    pub fn sub(&self, o: &V3) -> V3 {
        V3(std::array::from_fn(|i| &self.0[i] - &o.0[i]))
    }
    /// Scalar multiple.
    pub fn scale(&self, k: &Ex) -> V3 {
        V3(std::array::from_fn(|i| &self.0[i] * k))
    }
    /// Negation.
    pub fn neg(&self) -> V3 {
        V3(std::array::from_fn(|i| -&self.0[i]))
    }
    /// Dot product.
    pub fn dot(&self, o: &V3) -> Ex {
        &self.0[0] * &o.0[0] + &self.0[1] * &o.0[1] + &self.0[2] * &o.0[2]
    }
    /// Cross product.
    pub fn cross(&self, o: &V3) -> V3 {
        let (a, b) = (&self.0, &o.0);
        V3([
            &a[1] * &b[2] - &a[2] * &b[1],
            &a[2] * &b[0] - &a[0] * &b[2],
            &a[0] * &b[1] - &a[1] * &b[0],
        ])
    }
    /// Applies `f` to every component.
    pub fn map(&self, f: impl Fn(&Ex) -> Ex) -> V3 {
        V3(std::array::from_fn(|i| f(&self.0[i])))
    }
}

/// A 3x3 matrix of expressions, row-major.
#[derive(Clone, Debug)]
pub struct M3(pub [[Ex; 3]; 3]);

impl M3 {
    /// `self * v`.
    pub fn mul_v(&self, v: &V3) -> V3 {
        V3(std::array::from_fn(|i| {
            &self.0[i][0] * &v.0[0] + &self.0[i][1] * &v.0[1] + &self.0[i][2] * &v.0[2]
        }))
    }
    /// `self^T * v`.
    pub fn tmul_v(&self, v: &V3) -> V3 {
        V3(std::array::from_fn(|i| {
            &self.0[0][i] * &v.0[0] + &self.0[1][i] * &v.0[1] + &self.0[2][i] * &v.0[2]
        }))
    }
}
