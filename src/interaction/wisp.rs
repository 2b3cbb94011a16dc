//! The wisp being combed: a row of identical strands, their models per hair type, their rest
//! equilibrium, and the one place that picks the solver implementation.

use crate::model::{HairType, ModelKind, StrandModel};
use crate::scene::{rest_curvature, root_frame, RestShape};
use crate::statics::{equilibrium, StaticsError};
use nalgebra::Vector3;

/// Geometry and material options of a wisp. Roots lie on the x axis, centred on the origin;
/// strands hang along -z with their major axis `n1` along +y, so they bend in the x-z plane
/// (the wisp's plane; this model has one bending axis).
#[derive(Debug, Clone, PartialEq)]
pub struct WispConfig {
    /// Number of strands.
    pub strands: usize,
    /// Distance between neighbouring roots (m).
    pub spacing: f64,
    /// Strand length (m).
    pub length: f64,
    /// Segments per strand.
    pub segments: usize,
    /// Amplitude of the wavy rest bend, alternating per segment (rad/m); 0 for straight hair.
    pub rest_bend: f64,
    /// Give the cross-section its rotational inertia, so the mass matrix stays regular when
    /// combing pulls a strand straight (twist of a straight strand moves no mass otherwise).
    pub rotational_inertia: bool,
    /// Wisp scale: the real fibres each simulated strand stands for (dimensionless, >= 1). The
    /// force law acts on the wisp; each simulated strand receives `1 / fibres` of it (as one
    /// fibre of the bundle) and the hand feels the whole. 1e4 (a bundle of ~8 mm diameter of
    /// 70 um fibres) makes the contact follow the tooth within ~10 % while keeping the coupled
    /// system's fastest mode (mass / damping ~ 1 ms) within what IDA steps over cheaply.
    pub fibres: f64,
    /// Which Super-Helix: the paper's 2-DOF (the default) or the 3-DOF one, whose strands can
    /// also bend out of the wisp's plane (about their stiff minor axis, `e^2 EI`).
    pub model: ModelKind,
    /// IDA relative tolerance.
    pub rtol: f64,
    /// IDA absolute tolerance on the curvatures (rad/m); on their rates it is
    /// `atol / RATE_TIME` under the paper's law, `atol` under the contact law (rad/(m s),
    /// [`crate::interaction::StrandTolerances`]).
    pub atol: f64,
}

impl Default for WispConfig {
    /// Seven 10 cm strands of 10 segments, 3 mm apart (against the comb's 4 mm teeth only the
    /// middle strand lines up with a tooth, so the comb picks it), gently wavy. Tolerances are for
    /// interaction, where 1e-4 of a curvature of ~20 rad/m is far below what can be seen.
    fn default() -> Self {
        WispConfig {
            strands: 7,
            spacing: 0.003,
            length: 0.1,
            segments: 10,
            rest_bend: 20.0,
            rotational_inertia: true,
            fibres: 1e4,
            model: ModelKind::SuperHelix2,
            rtol: 1e-4,
            atol: 1e-4,
        }
    }
}

/// Most fibres one simulated strand may stand for: 1e6 fibres of 70 um fill a bundle of 7 cm,
/// a whole head's worth; more would make the strand's share of the law vanish below rounding.
pub const MAX_FIBRES: f64 = 1e6;

/// A wisp option out of range.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("wisp: {field} = {value} is invalid: {why}")]
pub struct WispError {
    /// The option.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// The rule it breaks.
    pub why: &'static str,
}

impl WispConfig {
    /// Checks every option; the error names the first bad one.
    pub fn validate(&self) -> Result<(), WispError> {
        let bad = |field, value: f64, why| Err(WispError { field, value, why });
        if !(1..=1000).contains(&self.strands) {
            return bad("strands", self.strands as f64, "must be 1..=1000");
        }
        if !(1..=200).contains(&self.segments) {
            return bad("segments", self.segments as f64, "must be 1..=200");
        }
        let positive = [
            ("length", self.length),
            ("rtol", self.rtol),
            ("atol", self.atol),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "must be finite and > 0");
            }
        }
        if !(self.fibres.is_finite() && (1.0..=MAX_FIBRES).contains(&self.fibres)) {
            return bad(
                "fibres",
                self.fibres,
                "must be within 1..=1e6 (fibres per simulated strand)",
            );
        }
        for (field, v) in [("spacing", self.spacing), ("rest_bend", self.rest_bend)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v, "must be finite and >= 0");
            }
        }
        Ok(())
    }

    /// Root of strand `i` (m).
    pub fn root(&self, i: usize) -> Vector3<f64> {
        let offset = (i as f64 - (self.strands as f64 - 1.0) / 2.0) * self.spacing;
        Vector3::new(offset, 0.0, 0.0)
    }

    /// The model of strand `i` made of `hair`.
    pub fn model(&self, hair: HairType, i: usize) -> StrandModel {
        let n = self.segments;
        let mut m = StrandModel::uniform(hair, self.length, n);
        m.rest = if self.rest_bend > 0.0 {
            rest_curvature(RestShape::Wavy, n, None, Some(self.rest_bend))
        } else {
            vec![0.0; 2 * n]
        };
        m.root_frame =
            root_frame(-Vector3::z(), Some(Vector3::y())).expect("-z and +y are orthogonal");
        m.root = self.root(i);
        if self.rotational_inertia {
            m.rho_i = hair.properties().rho_i;
        }
        let bending = self.model.bending(m.ei, hair.row().ellipticity);
        m.with_bending(bending)
    }

    /// The models of every strand, made of `hair`.
    pub fn models(&self, hair: HairType) -> Vec<StrandModel> {
        (0..self.strands).map(|i| self.model(hair, i)).collect()
    }
}

/// Static equilibrium under gravity of `model`, starting from its rest shape (the strands of a
/// wisp differ only in their root, so one solve serves them all).
pub fn settle(model: &StrandModel) -> Result<Vec<f64>, StaticsError> {
    // Load stepping in 4 steps converges for the default wisp (alpha = w L^3 / EI ~ 10); the
    // tolerance is relative to the elastic force scale EI (N m^2 -> generalized forces).
    equilibrium(model, &model.rest, 4, 1e-10 * model.ei)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_wisp_is_valid_and_centred() {
        let w = WispConfig::default();
        assert_eq!(w.validate(), Ok(()));
        assert!((w.root(0).x + w.root(6).x).abs() < 1e-15);
        assert_eq!(w.root(3), Vector3::zeros());
        for m in w.models(HairType::GC3) {
            assert_eq!(m.validate(), Ok(()));
        }
        let bad = WispConfig {
            length: f64::NAN,
            ..w
        };
        assert!(bad.validate().unwrap_err().to_string().contains("length"));
    }
}
