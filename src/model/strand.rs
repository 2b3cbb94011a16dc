//! Parameters of one strand, SI units, and their validation.

use super::hair_type::HairType;
use nalgebra::{Matrix3, Vector3};

/// Which curvatures a segment carries: the paper's 2-DOF Super-Helix or the original 3-DOF one.
///
/// Material frame `n0` (tangent), `n1` (major axis of the elliptic section), `n2` (minor
/// axis). With semi-axes `a` along `n1` and `b = a/e` along `n2`, the second moment about
/// `n1` is `I1 = pi a b^3/4` and about `n2` it is `I2 = pi a^3 b/4 = e^2 I1`: bending about
/// the major axis `n1` (curvature `k1`) is the soft direction, `EI` of Table 1, and bending
/// about the minor axis `n2` (curvature `k2`) is `e^2` times stiffer. The 2-DOF model keeps
/// only the soft bend; it is the 3-DOF model's limit `EI2 -> infinity` (or `k2 = 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bending {
    /// 2 coordinates per segment `(k0, k1)`, Darboux vector `w = (k0, k1, 0)`.
    MajorAxis,
    /// 3 coordinates per segment `(k0, k1, k2)`, `w = (k0, k1, k2)`; `ei2` (N m^2) is the
    /// stiffness of bending about `n2`, `e^2 EI` for an elliptic section.
    Both {
        /// Bending stiffness about the minor axis `n2` (N m^2).
        ei2: f64,
    },
}

impl Bending {
    /// The 3-DOF model of an elliptic section with ellipticity `e` (major over minor axis)
    /// and soft-direction stiffness `ei` (N m^2): `EI2 = e^2 EI`.
    pub fn elliptic(ei: f64, e: f64) -> Self {
        Bending::Both { ei2: e * e * ei }
    }

    /// Coordinates per segment: 2 or 3.
    pub fn coords_per_segment(self) -> usize {
        match self {
            Bending::MajorAxis => 2,
            Bending::Both { .. } => 3,
        }
    }

    /// The scene name of the model: `super-helix-2` or `super-helix-3`.
    pub fn name(self) -> &'static str {
        match self {
            Bending::MajorAxis => "super-helix-2",
            Bending::Both { .. } => "super-helix-3",
        }
    }
}

/// Which Super-Helix, by name: what a scene, the demo and a recording choose; the
/// [`Bending`] follows from it and the fibre's cross-section.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ModelKind {
    /// `super-helix-2`: twist and bend about the major axis (the paper's model).
    #[default]
    SuperHelix2,
    /// `super-helix-3`: twist and both bends, `EI2 = e^2 EI` about the minor axis.
    SuperHelix3,
}

impl ModelKind {
    /// Both, in order.
    pub const ALL: [ModelKind; 2] = [ModelKind::SuperHelix2, ModelKind::SuperHelix3];

    /// The bending of a fibre with soft-direction stiffness `ei` (N m^2) and ellipticity `e`.
    pub fn bending(self, ei: f64, e: f64) -> Bending {
        match self {
            ModelKind::SuperHelix2 => Bending::MajorAxis,
            ModelKind::SuperHelix3 => Bending::elliptic(ei, e),
        }
    }

    /// The name: `super-helix-2` or `super-helix-3`.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::SuperHelix2 => "super-helix-2",
            ModelKind::SuperHelix3 => "super-helix-3",
        }
    }
}

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ModelKind::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!("unknown model {s:?}; use \"super-helix-2\" (twist and bend about the major axis, the paper's model) or \"super-helix-3\" (twist and both bends)")
            })
    }
}

/// Everything that defines one Super-Helix strand (see `docs/discretisation.md`).
#[derive(Clone, Debug, PartialEq)]
pub struct StrandModel {
    /// Segment lengths `l_Q` (m), root to tip.
    pub lengths: Vec<f64>,
    /// Mass per unit length `rhoA` (kg/m).
    pub rho_a: f64,
    /// Bending stiffness about the major axis `EI` (N m^2).
    pub ei: f64,
    /// 2-DOF (bending about `n1` only) or 3-DOF (also about `n2`, with its stiffness).
    pub bending: Bending,
    /// Torsional stiffness `GJ` (N m^2).
    pub gj: f64,
    /// Internal friction `gamma` (N m^2 s): `D = 1/2 sum l_Q gamma |k'_Q|^2`.
    pub gamma: f64,
    /// Air drag `nu` (N s/m^2): force per length is `-nu r'`.
    pub nu: f64,
    /// Cross-section rotational inertia per length `rhoI` (kg m); 0 leaves twist of a
    /// straight strand without inertia (a singular mass matrix).
    pub rho_i: f64,
    /// Gravitational acceleration (m/s^2).
    pub gravity: Vector3<f64>,
    /// Rest curvatures, [`StrandModel::coords_per_segment`] per segment:
    /// `(k0r_Q, k1r_Q)` or `(k0r_Q, k1r_Q, k2r_Q)` (rad/m).
    pub rest: Vec<f64>,
    /// Root position `r0` (m).
    pub root: Vector3<f64>,
    /// Root material frame, columns `n0` (tangent), `n1` (major axis), `n2`.
    pub root_frame: Matrix3<f64>,
    /// Gauss-Legendre points per segment.
    pub quadrature: usize,
}

/// What is wrong with a [`StrandModel`].
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    /// A strand needs at least one segment.
    #[error("a strand needs at least one segment")]
    NoSegments,
    /// A parameter is not finite or out of its range.
    #[error("{name} = {value} is invalid: {why}")]
    Invalid {
        /// The parameter.
        name: String,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
    /// The rest curvature has the wrong length.
    #[error("rest curvature has {got} entries, expected {per} per segment = {expected}")]
    RestLength {
        /// Coordinates per segment of the model.
        per: usize,
        /// Entries given.
        got: usize,
        /// Entries expected.
        expected: usize,
    },
}

/// Largest supported Gauss-Legendre order.
pub const MAX_QUADRATURE: usize = 8;

impl StrandModel {
    /// A strand of `hair` fibre, length `length` (m), `n` equal segments, hanging along
    /// `n0 = -z` from the origin under standard gravity, straight at rest, with light
    /// internal friction and air drag.
    pub fn uniform(hair: HairType, length: f64, n: usize) -> Self {
        let p = hair.properties();
        StrandModel {
            lengths: vec![length / n as f64; n],
            rho_a: p.rho_a,
            ei: p.ei,
            bending: Bending::MajorAxis,
            gj: p.gj,
            gamma: 1e-11,
            nu: 1e-5,
            rho_i: 0.0,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            rest: vec![0.0; 2 * n],
            root: Vector3::zeros(),
            // Columns n0 = -z (hanging down), n1 = x, n2 = n0 x n1 = -y.
            root_frame: Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, -1.0, -1.0, 0.0, 0.0),
            quadrature: 4,
        }
    }

    /// Number of segments `N`.
    pub fn segments(&self) -> usize {
        self.lengths.len()
    }

    /// The same strand with `bending` (rest curvatures resized: a new third curvature
    /// rests at 0, a dropped one is discarded).
    pub fn with_bending(mut self, bending: Bending) -> Self {
        let (from, to) = (self.coords_per_segment(), bending.coords_per_segment());
        self.rest = self
            .rest
            .chunks(from)
            .flat_map(|c| (0..to).map(move |j| c.get(j).copied().unwrap_or(0.0)))
            .collect();
        self.bending = bending;
        self
    }

    /// Coordinates per segment: 2 (`k0`, `k1`) or 3 (`k0`, `k1`, `k2`).
    pub fn coords_per_segment(&self) -> usize {
        self.bending.coords_per_segment()
    }

    /// Number of generalized coordinates, `coords_per_segment * N`.
    pub fn dofs(&self) -> usize {
        self.coords_per_segment() * self.lengths.len()
    }

    /// Total length `L` (m).
    pub fn length(&self) -> f64 {
        self.lengths.iter().sum()
    }

    /// Arclength at the start of each segment, plus `L` at the end (`N + 1` entries).
    pub fn segment_starts(&self) -> Vec<f64> {
        let mut s = Vec::with_capacity(self.lengths.len() + 1);
        s.push(0.0);
        for l in &self.lengths {
            s.push(s.last().copied().unwrap_or(0.0) + l);
        }
        s
    }

    /// The segment holding arclength `s` and the local arclength in it; `s` is clamped to
    /// `[0, L]` and `s = L` belongs to the last segment.
    pub fn locate(&self, s: f64) -> (usize, f64) {
        let mut start = 0.0;
        let last = self.lengths.len() - 1;
        for (q, &l) in self.lengths.iter().enumerate() {
            if s < start + l || q == last {
                return (q, (s - start).clamp(0.0, l));
            }
            start += l;
        }
        (last, 0.0)
    }

    /// Stiffness diagonal `K = diag(l_Q GJ, l_Q EI[, l_Q EI2])` (N m^2 * m).
    pub fn stiffness(&self) -> Vec<f64> {
        let per = self.coords_per_segment();
        let ei2 = match self.bending {
            Bending::MajorAxis => 0.0,
            Bending::Both { ei2 } => ei2,
        };
        self.lengths
            .iter()
            .flat_map(|l| [l * self.gj, l * self.ei, l * ei2].into_iter().take(per))
            .collect()
    }

    /// Checks every parameter; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.lengths.is_empty() {
            return Err(ModelError::NoSegments);
        }
        let bad = |name: String, value: f64, why| Err(ModelError::Invalid { name, value, why });
        for (q, &l) in self.lengths.iter().enumerate() {
            if !(l.is_finite() && l > 0.0) {
                return bad(format!("segment length {q}"), l, "must be finite and > 0");
            }
        }
        let ei2 = match self.bending {
            Bending::MajorAxis => None,
            Bending::Both { ei2 } => Some(("ei2", ei2)),
        };
        let positive = [("rho_a", self.rho_a), ("ei", self.ei), ("gj", self.gj)];
        for (name, v) in positive.into_iter().chain(ei2) {
            if !(v.is_finite() && v > 0.0) {
                return bad(name.into(), v, "must be finite and > 0");
            }
        }
        for (name, v) in [
            ("gamma", self.gamma),
            ("nu", self.nu),
            ("rho_i", self.rho_i),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name.into(), v, "must be finite and >= 0");
            }
        }
        if self.rest.len() != self.dofs() {
            return Err(ModelError::RestLength {
                per: self.coords_per_segment(),
                got: self.rest.len(),
                expected: self.dofs(),
            });
        }
        let vectors = [
            ("gravity", self.gravity.as_slice()),
            ("root", self.root.as_slice()),
        ];
        for (name, v) in vectors.into_iter().chain([("rest", self.rest.as_slice())]) {
            if let Some((i, &x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return bad(format!("{name}[{i}]"), x, "must be finite");
            }
        }
        let f = &self.root_frame;
        let err = (f.transpose() * f - Matrix3::identity()).abs().max();
        if f.iter().any(|x| !x.is_finite()) || err > 1e-9 || f.determinant() < 0.0 {
            return bad(
                "root_frame".into(),
                err,
                "must be a rotation (orthonormal, det +1)",
            );
        }
        if !(1..=MAX_QUADRATURE).contains(&self.quadrature) {
            return bad(
                "quadrature".into(),
                self.quadrature as f64,
                "must be 1..=8 points",
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_bad_values_are_named() {
        let m = StrandModel::uniform(HairType::H1, 0.1, 10);
        assert_eq!(m.validate(), Ok(()));
        let mut bad = m.clone();
        bad.lengths[3] = -0.01;
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("segment length 3"));
        let mut bad = m.clone();
        bad.root_frame[(0, 0)] = f64::NAN;
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("root_frame"));
        let mut bad = m;
        bad.rest.pop();
        assert!(matches!(
            bad.validate(),
            Err(ModelError::RestLength {
                per: 2,
                got: 19,
                expected: 20
            })
        ));
    }

    #[test]
    fn bending_sets_coordinates_rest_and_stiffness() {
        let m = StrandModel::uniform(HairType::GA1, 0.1, 3);
        let mut m2 = m.clone();
        m2.rest = vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let m3 = m2.clone().with_bending(Bending::elliptic(m.ei, 1.45));
        assert_eq!((m3.dofs(), m3.coords_per_segment()), (9, 3));
        assert_eq!(m3.rest, [1.0, 2.0, 0.0, 3.0, 4.0, 0.0, 5.0, 6.0, 0.0]);
        assert_eq!(m3.validate(), Ok(()));
        let k = m3.stiffness();
        assert!((k[2] / k[1] - 1.45 * 1.45).abs() < 1e-14);
        // And back: the third curvature is dropped.
        assert_eq!(m3.with_bending(Bending::MajorAxis), m2);
        assert_eq!(Bending::MajorAxis.name(), "super-helix-2");
    }

    #[test]
    fn locate_finds_segment_and_local_arclength() {
        let m = StrandModel::uniform(HairType::H1, 0.1, 4);
        assert_eq!(m.locate(0.0), (0, 0.0));
        let (q, u) = m.locate(0.06);
        assert_eq!(q, 2);
        assert!((u - 0.01).abs() < 1e-15);
        assert_eq!(m.locate(0.1).0, 3);
        assert_eq!(m.locate(0.5), (3, 0.025));
    }
}
