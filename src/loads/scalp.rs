//! Unilateral contact of one strand with the scalp (a fixed ellipsoid or triangle mesh,
//! [`Scalp`]), as a [`Load`] of its IDA
//! problem: the strand is a tube of the hair's radius around its centreline, pushed out of the
//! head by the teeth's penalty ([`super::penalty`]) and held by their regularised Coulomb
//! friction ([`super::friction`]) at material sample points of the centreline.
//!
//! Sample points: fixed arclengths, evenly spaced by `h` from `s_first` to the tip (the tip
//! included). Between two samples whose tube clears the scalp, the centreline can dip towards
//! it by at most the sagitta `h^2 (kappa_scalp + kappa_strand) / 8` (the scalp's largest normal
//! curvature: a ball of that radius rolls inside an ellipsoid; the strand's own curvature bends
//! the arc off its chord), so `h = sqrt(8 eps r / kappa)` bounds the tube's penetration between
//! samples by `eps r` ([`DIP_FRACTION`] of the radius) plus the penetration at the samples.
//! `kappa_strand` is the largest rest curvature of the strand's bending: a strand bent much
//! more than its rest shape loosens the bound ([`ScalpContact::dip_bound`] reports it for the
//! rest shape). A root on the scalp holds its tube half inside, so samples start at
//! `s_first = 2 (r - g_root) / cos(alpha)` (`alpha` between the root tangent and the normal,
//! `g_root` the root's distance): where the root's straight tangent has lifted the tube clear
//! with a factor 2 to spare. The clamped stretch before it is not checked.
//!
//! Distance: [`Ellipsoid::probe`]'s estimate `g = F / |grad F|` (exact on a sphere), or
//! [`ScalpMesh::probe`](crate::head::ScalpMesh::probe)'s exact distance to the triangles; gap
//! `g - r`, normal force along the level's normal `n`, penetration rate `-n . v` (the scalp is
//! still), slip `(I - n n^T) v`. All SI.

use super::{
    add_jt_m_j, motion_since, subtract_point_force, Centreline, ContactError, ContactParams,
};
use crate::dynamics::{ContactUnsupported, Load, StrandDynamics};
use crate::head::{Ellipsoid, Scalp};
use crate::model::StrandModel;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Largest penetration of the tube between two samples, as a fraction of the strand radius,
/// that the sample spacing allows on the rest shape (module documentation).
pub const DIP_FRACTION: f64 = 0.1;
/// Most sample points on one strand (a bound on the cost of an extremely long or curly
/// strand; [`ScalpContact::dip_bound`] then reports the looser bound).
pub const MAX_SAMPLES: usize = 4096;

/// One sample point of the strand touching the scalp, at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalpPoint {
    /// Arclength (m), from the root.
    pub s: f64,
    /// Centreline point (m).
    pub point: Vector3<f64>,
    /// Outward unit normal of the scalp there: the normal force's direction.
    pub normal: Vector3<f64>,
    /// Distance between the tube's surface and the scalp (m); negative: the penetration.
    pub gap: f64,
    /// Normal force on the strand along `normal` (N), `>= 0`.
    pub normal_force: f64,
    /// The part of `normal_force` due to the penetration rate (N).
    pub normal_damping: f64,
    /// Friction force on the strand (N), in the tangent plane.
    pub friction: Vector3<f64>,
    /// Slip (m/s): the strand's velocity in the tangent plane.
    pub slip: Vector3<f64>,
}

impl ScalpPoint {
    /// Total force of the scalp on the strand here (N).
    pub fn force(&self) -> Vector3<f64> {
        self.normal * self.normal_force + self.friction
    }
}

/// A strand against a fixed scalp (ellipsoid or mesh): penalty normal force and friction at sample
/// points of its centreline.
///
/// As a [`Load`]: [`Load::apply`] only records the time and leaves the solver's built-in point
/// force alone (so it combines with a load that uses it, e.g. the paper's tool coupling);
/// [`Load::add_residual`] adds `-J(s)^T F` per touching sample; [`Load::add_jacobian`] adds
/// `-J^T (dF/dr) J` and `-J^T (dF/dv) J` (`docs/contact.md`, "Scalp").
#[derive(Clone, Debug)]
pub struct ScalpContact {
    params: ContactParams,
    scalp: Scalp,
    /// Arclengths of the sample points (m), increasing.
    samples: Vec<f64>,
    /// The segment holding each sample and its arclength in it (m).
    sample_segments: Vec<(usize, f64)>,
    /// Bound on the dip between samples on the rest shape (m).
    dip: f64,
    /// Sample clearances at a reference shape, for the cull in `visit`.
    reference: Reference,
    /// Contacts of the last evaluation.
    contacts: Vec<ScalpPoint>,
    /// Scratch for `J(s)`.
    jac: DMatrix<f64>,
}

/// How far the centreline may have moved before the samples' reference clearances are
/// recomputed (m): the bound grows with every step of a moving strand, and a sample is skipped
/// only while its reference clearance exceeds the bound plus the contact margin.
const REFERENCE_MOTION: f64 = 5e-4;

/// Lower bounds on the samples' clearances ([`Scalp::clearance`]) at one shape of the strand.
/// Clearance is Lipschitz-1, so a sample whose reference clearance minus how far it can have
/// moved since ([`motion_bounds`](crate::model::kinematics::motion_bounds)) still exceeds the
/// contact margin cannot touch: skipping it drops only what the distance test would drop
/// (`tests/scalp_contact.rs` compares a contact reused along a moving strand with a fresh
/// search at every shape).
#[derive(Clone, Debug, Default)]
struct Reference {
    /// Curvatures of the reference shape (rad/m); empty before the first search.
    q: Vec<f64>,
    /// A lower bound on each sample's clearance there (m); NaN: none (never skips).
    clearance: Vec<f64>,
}

/// One touching sample's force and its derivatives in the point and its velocity.
struct Terms {
    report: ScalpPoint,
    /// `dF/dr` (N/m) and `dF/dv` (N s/m).
    d_point: Matrix3<f64>,
    d_velocity: Matrix3<f64>,
}

impl ScalpContact {
    /// Contact of `model`'s strand with `scalp` under `params` (the tube's radius, penalty and
    /// friction; [`ContactParams::for_hair`]). Places the sample points (module documentation).
    pub fn new(
        params: ContactParams,
        scalp: impl Into<Scalp>,
        model: &StrandModel,
    ) -> Result<Self, ContactError> {
        params.validate()?;
        let scalp = scalp.into();
        if let Scalp::Ellipsoid(e) = &scalp {
            check_ellipsoid(e)?;
        }
        let (samples, dip) = sample_arclengths(model, &scalp, params.strand_radius);
        // As `Centreline::segment_of`: a segment start belongs to that segment.
        let starts = model.segment_starts();
        let inner = &starts[1..model.segments()];
        let sample_segments = samples
            .iter()
            .map(|&s| {
                let seg = inner.partition_point(|&x| x <= s);
                (seg, (s - starts[seg]).clamp(0.0, model.lengths[seg]))
            })
            .collect();
        Ok(ScalpContact {
            params,
            scalp,
            samples,
            sample_segments,
            dip,
            reference: Reference::default(),
            contacts: Vec::new(),
            jac: DMatrix::zeros(0, 0),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// The scalp.
    pub fn scalp(&self) -> &Scalp {
        &self.scalp
    }

    /// Arclengths of the sample points (m).
    pub fn samples(&self) -> &[f64] {
        &self.samples
    }

    /// Largest dip (m) of the centreline towards the scalp between two samples, beyond the
    /// samples' own penetration, for a strand as curved as its rest shape.
    pub fn dip_bound(&self) -> f64 {
        self.dip
    }

    /// The contacts of the last evaluation (inside IDA possibly a Newton iterate).
    pub fn contacts(&self) -> &[ScalpPoint] {
        &self.contacts
    }

    /// The force of the scalp on the strand in the last evaluation (N).
    pub fn total_force(&self) -> Vector3<f64> {
        self.contacts.iter().map(ScalpPoint::force).sum()
    }

    /// The contacts at state `y = (q, v)`, with `dynamics`' own kinematics.
    pub fn evaluate(&mut self, y: &[f64], dynamics: &mut dyn StrandDynamics) -> &[ScalpPoint] {
        self.visit(y, dynamics, |_, _| {});
        &self.contacts
    }

    /// The penalty's stored energy (J) at curvatures `q`, summed over the touching samples
    /// ([`NormalLaw::energy`](super::NormalLaw::energy) of each one's penetration), with
    /// `dynamics`' own kinematics. At rest (`v = 0`) friction and damping vanish and the
    /// scalp's force is minus this energy's gradient (up to the angle between the force's
    /// direction `n` and `grad g`, of the order of the gap times the scalp's curvature: 1e-3
    /// at a gap of one radius on the default head), so elastic plus gravitational
    /// plus this energy is what statics minimises ([`crate::statics::rest_on_scalp`]).
    pub fn potential(&mut self, q: &[f64], dynamics: &mut dyn StrandDynamics) -> f64 {
        let y: Vec<f64> = q
            .iter()
            .copied()
            .chain(std::iter::repeat_n(0.0, q.len()))
            .collect();
        let law = self.params.normal;
        self.evaluate(&y, dynamics);
        self.contacts.iter().map(|c| law.energy(-c.gap)).sum()
    }

    /// Finds every touching sample at `y`, records it, and hands its terms and `J(s)` to `each`.
    fn visit(
        &mut self,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        mut each: impl FnMut(&Terms, &DMatrix<f64>),
    ) {
        let dofs = y.len() / 2;
        let (q, v) = y.split_at(dofs);
        let candidates = self.candidates(dynamics.model(), q);
        self.contacts.clear();
        let mut jac = std::mem::take(&mut self.jac);
        let v = DVector::from_column_slice(v);
        for s in candidates {
            let r = dynamics.point_jacobian(q, s, &mut jac);
            let jv = &jac * &v;
            let velocity = Vector3::new(jv[0], jv[1], jv[2]);
            if let Some(terms) = self.terms(s, &r, &velocity) {
                each(&terms, &jac);
                self.contacts.push(terms.report);
            }
        }
        self.jac = jac;
    }

    /// The arclengths of the samples that may touch the scalp at curvatures `q`.
    ///
    /// Candidates come from the O(1)-per-point centreline, with a margin of 1e-3 r for rounding
    /// between it and the solver's own kinematics. Two culls skip samples that provably clear
    /// the scalp by that margin (they drop only samples the distance test would drop): the
    /// samples of a segment whose ends clear it by more than half its length, and those whose
    /// clearance at the reference shape exceeds how far they can have moved since
    /// ([`Reference`], recomputed once that bound passes [`REFERENCE_MOTION`]).
    fn candidates(&mut self, model: &StrandModel, q: &[f64]) -> Vec<f64> {
        let line = Centreline::new(model, q);
        let margin = self.params.strand_radius * 1.001;
        // One clearance per segment end, each shared by two segments.
        let ends: Vec<f64> = (0..=model.segments())
            .map(|k| self.scalp.clearance(&line.vertex(k)))
            .collect();
        let clear: Vec<bool> = model
            .lengths
            .iter()
            .enumerate()
            .map(|(k, &l)| Scalp::clear_of_curve(ends[k], ends[k + 1], l, margin))
            .collect();
        // Per-segment motion factors since the reference, while the tip's bound stays small.
        let motion = motion_since(model, &self.reference.q, q, REFERENCE_MOTION);
        if motion.is_none() {
            self.reference = Reference {
                q: q.to_vec(),
                clearance: vec![f64::NAN; self.samples.len()],
            };
        }
        let mut found = Vec::new();
        for (i, (&s, &(seg, u))) in self.samples.iter().zip(&self.sample_segments).enumerate() {
            if clear[seg] {
                if motion.is_none() {
                    // Lipschitz from the segment's ends: no point to evaluate.
                    let l = model.lengths[seg];
                    self.reference.clearance[i] = (ends[seg] - u).max(ends[seg + 1] - (l - u));
                }
                continue;
            }
            if let Some(m) = &motion {
                if self.reference.clearance[i] - s * m[seg] > margin {
                    continue;
                }
            }
            let point = line.at(s).0;
            if motion.is_none() {
                self.reference.clearance[i] = self.scalp.clearance(&point);
            }
            if self.scalp.distance(&point).is_some_and(|d| d < margin) {
                found.push(s);
            }
        }
        found
    }

    /// The contact of the sample at arclength `s`, point `r` moving at `velocity`; `None`
    /// unless the tube overlaps the scalp.
    fn terms(&self, s: f64, r: &Vector3<f64>, velocity: &Vector3<f64>) -> Option<Terms> {
        let probe = self.scalp.probe(r)?;
        let gap = probe.distance - self.params.strand_radius;
        if gap.is_nan() || gap >= 0.0 {
            return None;
        }
        let (n, dn) = (probe.normal, probe.normal_derivative);
        let rate = -n.dot(velocity);
        let force = self.params.normal.force(-gap, rate);
        let plane = Matrix3::identity() - n * n.transpose();
        let slip = plane * velocity;
        let (phi, dphi) = self.params.friction.direction(&slip);
        let mu = self.params.friction.mu;
        let lambda = force.total;
        let friction = phi * (-mu * lambda);
        // lambda(p, p') with p = r - g(x), p' = -n(x) . v:
        // d lambda/dx = -lambda_p grad g - lambda_p' (dn/dx)^T v, d lambda/dv = -lambda_p' n.
        let dl_dx =
            -probe.gradient * force.d_penetration - dn.transpose() * velocity * force.d_rate;
        let dl_dv = -n * force.d_rate;
        // The slip (I - n n^T) v turns with the normal: dw/dx = -(dn (n . v) + n v^T dn).
        let dw_dx = -(dn * n.dot(velocity) + n * (velocity.transpose() * dn));
        let push = n - phi * mu;
        let d_point = push * dl_dx.transpose() + dn * lambda - dphi * dw_dx * (mu * lambda);
        let d_velocity = push * dl_dv.transpose() - dphi * plane * (mu * lambda);
        Some(Terms {
            report: ScalpPoint {
                s,
                point: *r,
                normal: n,
                gap,
                normal_force: lambda,
                normal_damping: force.damping,
                friction,
                slip,
            },
            d_point,
            d_velocity,
        })
    }
}

/// Refuses an ellipsoid with a non-finite or non-positive semi-axis, or a non-finite centre.
fn check_ellipsoid(scalp: &Ellipsoid) -> Result<(), ContactError> {
    for (name, a) in [
        ("scalp radii.x", scalp.radii.x),
        ("scalp radii.y", scalp.radii.y),
        ("scalp radii.z", scalp.radii.z),
    ] {
        if !(a.is_finite() && a > 0.0) {
            return Err(ContactError::Parameter {
                name,
                value: a,
                why: "must be finite and > 0 m",
            });
        }
    }
    if let Some(&c) = scalp.centre.iter().find(|c| !c.is_finite()) {
        return Err(ContactError::NonFinite {
            what: "scalp centre".into(),
            value: c,
        });
    }
    Ok(())
}

/// The sample arclengths of `model` against `scalp` for a tube of `radius` (m), and the dip
/// bound (m) between them (module documentation).
fn sample_arclengths(model: &StrandModel, scalp: &Scalp, radius: f64) -> (Vec<f64>, f64) {
    let length = model.length();
    let per = model.coords_per_segment();
    // The centreline's curvature is the bending part of the Darboux vector (twist is index 0).
    let strand = model
        .rest
        .chunks(per)
        .map(|k| k[1..].iter().map(|x| x * x).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let kappa = scalp.max_curvature() + strand;
    let first = match scalp.probe(&model.root) {
        Some(p) if p.distance < radius => {
            let cos = model.root_frame.column(0).dot(&p.normal).max(0.05);
            (2.0 * (radius - p.distance) / cos).min(length)
        }
        _ => 0.0,
    };
    let spacing = (8.0 * DIP_FRACTION * radius / kappa).sqrt();
    let intervals = (((length - first) / spacing).ceil() as usize).clamp(1, MAX_SAMPLES - 1);
    let h = (length - first) / intervals as f64;
    // The last sample is the tip itself (not a rounding of it).
    let samples = (0..intervals)
        .map(|i| first + (length - first) * i as f64 / intervals as f64)
        .chain([length])
        .collect();
    (samples, h * h * kappa / 8.0)
}

impl Load for ScalpContact {
    fn apply(
        &mut self,
        _t: f64,
        _y: &[f64],
        _dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        Ok(())
    }

    fn add_residual(
        &mut self,
        _t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        res: &mut [f64],
    ) {
        let dofs = y.len() / 2;
        self.visit(y, dynamics, |terms, jac| {
            subtract_point_force(&mut res[dofs..], jac, &terms.report.force());
        });
    }

    /// Adds `-J^T (dF/dr) J` to the q-block and `-J^T (dF/dv) J` to the v-block per touching
    /// sample. Left out: the change of `J` with `q` (in `J^T F` and in the velocity `J v`),
    /// of the order of the force, and of the damping and friction slope times `|v|`, over the
    /// strand's radius of curvature; `docs/contact.md` has its measured size.
    fn add_jacobian(
        &mut self,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        jac: &mut DMatrix<f64>,
    ) {
        let dofs = y.len() / 2;
        self.visit(y, dynamics, |terms, pj| {
            for (c0, d) in [(0, &terms.d_point), (dofs, &terms.d_velocity)] {
                add_jt_m_j(&mut jac.view_mut((dofs, c0), (dofs, dofs)), pj, d, -1.0);
            }
        });
    }
}
