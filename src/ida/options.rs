//! Integrator settings: tolerances, step limits, Jacobian choice.

use super::IdaError;

/// Absolute tolerance: one value for all components or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    /// The same absolute tolerance for every component (units of `y`).
    Scalar(f64),
    /// One absolute tolerance per component; length must equal the problem's `len()`.
    Vector(Vec<f64>),
}

/// Settings for [`Ida::new`](super::Ida::new).
///
/// IDA keeps the local error of component `i` below about `rtol * |y_i| + atol_i`.
#[derive(Debug, Clone, PartialEq)]
pub struct IdaOptions {
    /// Relative tolerance (dimensionless, `>= 0`). Default `1e-6`.
    pub rtol: f64,
    /// Absolute tolerance (units of `y`, `>= 0`). Default `Scalar(1e-9)`.
    /// Every component needs `rtol > 0` or a positive absolute tolerance.
    pub atol: Tolerance,
    /// Maximum number of internal steps per [`solve_to`](super::Ida::solve_to) call.
    /// `None` keeps IDA's default (500); a negative value removes the limit.
    pub max_steps: Option<i64>,
    /// Largest allowed step `|h|` (units of `t`, `> 0`). `None`: unlimited.
    pub max_step: Option<f64>,
    /// First step to try (units of `t`, non-zero, signed like the integration direction).
    /// `None`: IDA estimates it.
    pub init_step: Option<f64>,
    /// Maximum BDF order, 1 to 5. `None`: IDA's default (5).
    pub max_order: Option<i32>,
    /// Use the problem's analytic Jacobian when [`DaeProblem::has_jacobian`] says it has one
    /// (default `true`); otherwise, or when `false`, IDA uses difference quotients.
    ///
    /// [`DaeProblem::has_jacobian`]: super::DaeProblem::has_jacobian
    pub use_analytic_jacobian: bool,
}

impl Default for IdaOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-9),
            max_steps: None,
            max_step: None,
            init_step: None,
            max_order: None,
            use_analytic_jacobian: true,
        }
    }
}

impl IdaOptions {
    /// Checks the options for a problem of `n` equations; names the first offending field.
    pub(super) fn validate(&self, n: usize) -> Result<(), IdaError> {
        let bad = |msg: String| Err(IdaError::InvalidInput(msg));
        if !(self.rtol.is_finite() && self.rtol >= 0.0) {
            return bad(format!("rtol = {} must be finite and >= 0", self.rtol));
        }
        let atol: &[f64] = match &self.atol {
            Tolerance::Scalar(a) => std::slice::from_ref(a),
            Tolerance::Vector(v) if v.len() != n => {
                return bad(format!(
                    "atol has length {} but the problem has {n} equations",
                    v.len()
                ))
            }
            Tolerance::Vector(v) => v,
        };
        for (i, &a) in atol.iter().enumerate() {
            if !(a.is_finite() && a >= 0.0) {
                return bad(format!("atol[{i}] = {a} must be finite and >= 0"));
            }
            if a == 0.0 && self.rtol == 0.0 {
                return bad(format!(
                    "rtol = 0 and atol[{i}] = 0: at least one tolerance must be positive"
                ));
            }
        }
        if let Some(h) = self.max_step {
            if !(h.is_finite() && h > 0.0) {
                return bad(format!("max_step = {h} must be finite and > 0"));
            }
        }
        if let Some(h) = self.init_step {
            if !(h.is_finite() && h != 0.0) {
                return bad(format!("init_step = {h} must be finite and non-zero"));
            }
        }
        if let Some(k) = self.max_order {
            if !(1..=5).contains(&k) {
                return bad(format!("max_order = {k} must be between 1 and 5"));
            }
        }
        Ok(())
    }
}
