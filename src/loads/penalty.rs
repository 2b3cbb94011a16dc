//! The normal force of a tooth on a strand: a stiff, damped penalty on the penetration, smooth
//! at first touch, never pulling.
//!
//! With penetration `p = -gap` (m) and its rate `p'` (m/s), the force along the contact normal
//! (N, on the strand, away from the tooth) is
//!
//! ```text
//! lambda = max(0, e(p) + c w(p) p')     e(p) = 0                          p <= 0
//!                                              k delta (x^3 - x^4 / 2)    0 < p < delta
//!                                              k (p - delta / 2)          p >= delta
//!                                       w(p) = e'(p) / k = 3 x^2 - 2 x^3 (1 beyond), x = p / delta
//! ```
//!
//! `e` is C2: its stiffness `e'` ramps from 0 to `k` over the onset `delta` with a continuous
//! slope at both ends.
//! The damping ramps with the stiffness, so the contact's relaxation time `c w / (k w) = c / k`
//! is the same at every penetration, and the whole force is C1 in `(p, p')` at first touch
//! (with a ramp `w ~ p` the force's slope in `p` would jump from 0 to `c p' / delta` at a
//! moving touch: a tooth starting to move exactly at touching made IDA fail its error test
//! down to `h` = 1e-13 s), so IDA's Newton iteration sees a continuous Jacobian when a contact
//! starts. The `max` keeps a separating tooth from pulling (no stickiness): the force is
//! exactly zero for `p <= 0`.
//!
//! Parameters ([`NormalLaw::for_fibre`]), see `docs/contact.md` ("Cost" has the measurements
//! behind them):
//! - stiffness `k = F_ref / (eps r)`: penetration `eps r` (a fraction `eps` of the strand radius
//!   `r`) at the reference force `F_ref` = 0.1 mN, the elastic reaction of a fibre bent by a
//!   tooth (`3 EI delta / s^3` <= 0.3 mN for `delta <= s = 1 cm`). About 215 N/m: far softer
//!   than the real (Hertz) contact, 2e4 N/m, yet 1e4 times stiffer than a strand's transverse
//!   stiffness `3 EI / s^3` at `s = 1 cm`, so the reaction a tooth feels is the strand's to
//!   1e-4. Stiffer penalties cost IDA more without changing that reaction (a 2e4 N/m penalty:
//!   24 000 steps for a comb pass that takes 3 000 at 215 N/m);
//! - onset `delta = ONSET_FRACTION eps r`;
//! - damping `c = k tau`: the contact's overdamped slow mode relaxes a penetration to its static
//!   value over `tau` ([`RELAXATION_TIME`], 3 ms, the order of a simulation frame). IDA has to
//!   resolve that mode whenever the contact is excited (an impact, a vibrating tail, a tooth
//!   sliding over a curved strand); at `tau` ~ 10 us (critical damping on the fibre's mass)
//!   it sat at BDF order 1 with one error test failure per step at `h` ~ 3e-6 s. The fast
//!   mode, `c / m` >= 1e6 /s for a fibre's mass `m`, IDA steps over. The price: the elastic
//!   reaction of a freshly pressed contact builds up over `tau`, and the damping part of the
//!   normal force peaks at `c v` at an impact (reported separately as `normal_damping`).

use super::ContactError;

/// Force (N) the stiffness is sized for: the elastic reaction of a fibre bent by a tooth
/// (`3 EI delta / s^3` <= 0.3 mN for `delta <= s = 1 cm`).
pub const REFERENCE_FORCE: f64 = 1e-4;
/// Penetration at [`REFERENCE_FORCE`], as a fraction of the strand radius.
pub const PENETRATION_FRACTION: f64 = 0.01;
/// Width of the quadratic onset, as a fraction of the penetration at [`REFERENCE_FORCE`].
pub const ONSET_FRACTION: f64 = 0.1;
/// Relaxation time `tau = c / k` (s) of the contact's slow mode (module documentation).
pub const RELAXATION_TIME: f64 = 3e-3;

/// Parameters of the penalty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalLaw {
    /// Stiffness `k` beyond the onset (N/m).
    pub stiffness: f64,
    /// Onset width `delta` (m): the penetration over which the stiffness ramps up.
    pub onset: f64,
    /// Damping `c` (N s/m) once the stiffness has ramped up.
    pub damping: f64,
}

/// The normal force at one penetration and rate, with its derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalForce {
    /// `lambda` (N), `>= 0`.
    pub total: f64,
    /// Its part from the penetration rate (N): `lambda - e(p)`; negative while separating.
    pub damping: f64,
    /// `d lambda / d p` (N/m); zero where the force is clamped to zero.
    pub d_penetration: f64,
    /// `d lambda / d p'` (N s/m); zero where the force is clamped to zero.
    pub d_rate: f64,
}

impl NormalLaw {
    /// The law for a fibre of radius `radius` (m), from the constants of this module.
    pub fn for_fibre(radius: f64) -> Self {
        let stiffness = REFERENCE_FORCE / (PENETRATION_FRACTION * radius);
        NormalLaw {
            stiffness,
            onset: ONSET_FRACTION * PENETRATION_FRACTION * radius,
            damping: stiffness * RELAXATION_TIME,
        }
    }

    /// Checks that the stiffness and onset are finite and `> 0` and the damping finite, `>= 0`.
    pub fn validate(&self) -> Result<(), ContactError> {
        let positive = [("stiffness", self.stiffness), ("onset", self.onset)];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ContactError::Parameter {
                    name,
                    value,
                    why: "must be finite and > 0",
                });
            }
        }
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(ContactError::Parameter {
                name: "damping",
                value: self.damping,
                why: "must be finite and >= 0",
            });
        }
        Ok(())
    }

    /// `e(p)` (N) and `e'(p)` (N/m) of the elastic part.
    fn elastic(&self, p: f64) -> (f64, f64) {
        let (k, delta) = (self.stiffness, self.onset);
        if p <= 0.0 {
            (0.0, 0.0)
        } else if p < delta {
            let x = p / delta;
            (
                k * delta * x * x * x * (1.0 - 0.5 * x),
                k * x * x * (3.0 - 2.0 * x),
            )
        } else {
            (k * (p - 0.5 * delta), k)
        }
    }

    /// The elastic energy `U(p) = integral of e from 0 to p` (J) stored at penetration `p` (m):
    /// `k delta^2 (x^4 / 4 - x^5 / 10)` over the onset, `0.15 k delta^2 + k ((p^2 - delta^2) / 2 -
    /// delta (p - delta) / 2)` beyond it; zero for `p <= 0`. The potential whose gradient is the
    /// elastic part of the force (for energy-based statics).
    pub fn energy(&self, p: f64) -> f64 {
        let (k, delta) = (self.stiffness, self.onset);
        if p <= 0.0 {
            0.0
        } else if p < delta {
            let x = p / delta;
            k * delta * delta * x.powi(4) * (0.25 - 0.1 * x)
        } else {
            k * (0.15 * delta * delta + 0.5 * (p * p - delta * delta) - 0.5 * delta * (p - delta))
        }
    }

    /// The damping ramp `w(p) = e'(p) / k` in `[0, 1]` and its derivative (1/m).
    fn ramp(&self, p: f64) -> (f64, f64) {
        if p <= 0.0 {
            (0.0, 0.0)
        } else if p < self.onset {
            let x = p / self.onset;
            (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / self.onset)
        } else {
            (1.0, 0.0)
        }
    }

    /// The force at penetration `p` (m) and penetration rate `rate` (m/s).
    pub fn force(&self, p: f64, rate: f64) -> NormalForce {
        let (e, de) = self.elastic(p);
        let (w, dw) = self.ramp(p);
        let viscous = self.damping * w * rate;
        if e + viscous > 0.0 {
            NormalForce {
                total: e + viscous,
                damping: viscous,
                d_penetration: de + self.damping * rate * dw,
                d_rate: self.damping * w,
            }
        } else {
            NormalForce {
                total: 0.0,
                damping: -e,
                d_penetration: 0.0,
                d_rate: 0.0,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference: the closed forms of the module documentation.
    #[test]
    fn continuous_at_the_onset_and_never_pulling() {
        let law = NormalLaw {
            stiffness: 2.0e4,
            onset: 5e-8,
            damping: 0.2,
        };
        for rate in [0.0, 1e-3] {
            let below = law.force(law.onset * (1.0 - 1e-12), rate);
            let above = law.force(law.onset * (1.0 + 1e-12), rate);
            assert!((below.total - above.total).abs() < 1e-9 * above.total);
            assert!((below.d_rate - above.d_rate).abs() < 1e-9 * law.damping);
            // The slope in p is continuous at the onset's end, resting or moving.
            assert!((below.d_penetration - above.d_penetration).abs() < 1e-6 * law.stiffness);
        }
        // ... and at first touch while moving: a ramp w ~ p would jump to c p' / delta there.
        let touch = law.force(1e-6 * law.onset, 1e-3);
        assert!(touch.d_penetration < 1e-5 * law.damping * 1e-3 / law.onset);
        assert!((law.force(law.onset, 0.0).total - law.stiffness * law.onset / 2.0).abs() < 1e-15);
        // The relaxation time c w / e' does not depend on p.
        let tau = |p: f64| {
            let f = law.force(p, 0.0);
            f.d_rate / f.d_penetration
        };
        for p in [0.01 * law.onset, 0.5 * law.onset, 3.0 * law.onset] {
            assert!(
                (tau(p) / (law.damping / law.stiffness) - 1.0).abs() < 1e-12,
                "{p}"
            );
        }
        // The energy's derivative is the elastic force (central differences, step 1e-3 delta:
        // truncation (1e-3)^2 of the force's curvature, measured 1e-7 relative).
        for p in [
            0.3 * law.onset,
            0.9 * law.onset,
            1.5 * law.onset,
            20.0 * law.onset,
        ] {
            let h = 1e-3 * law.onset;
            let slope = (law.energy(p + h) - law.energy(p - h)) / (2.0 * h);
            let elastic = law.force(p, 0.0).total;
            assert!(
                (slope - elastic).abs() < 1e-5 * elastic,
                "{p}: {slope} {elastic}"
            );
        }
        assert_eq!(law.energy(-1e-9), 0.0);
        assert_eq!(law.force(0.0, 1.0).total, 0.0);
        assert_eq!(law.force(-1e-9, -1.0).total, 0.0);
        // A fast separation would make the damped force negative: it is clamped to zero.
        let separating = law.force(2.0 * law.onset, -1.0);
        assert_eq!(separating.total, 0.0);
        assert_eq!(separating.d_rate, 0.0);
    }
}
