//! Contact mechanics between a tool's teeth and one strand, as a [`Load`] of its IDA problem.
//!
//! [`TeethContact`] finds, at every residual evaluation, every point where a tooth (a solid
//! capsule, [`teeth`]) touches the strand (a tube of the hair's radius around the centreline),
//! and applies there a unilateral penalty normal force ([`penalty`]) and regularised Coulomb
//! friction ([`friction`]) as generalised forces `Q = J(s)^T F`, with the solver's own `J(s)`.
//! Its Jacobian block goes into IDA's iteration matrix, so the stiff contact is implicit.
//! [`TeethContact::evaluate`] reports each contact (arclength, normal, gap, normal force,
//! friction) and [`TeethContact::total_force`] the force the teeth apply to the strand (N): the
//! hand feels minus that. All quantities SI. Derivations and measured accuracy:
//! `docs/contact.md`; validation: `tests/contact_mechanics.rs`.
//!
//! [`ScalpContact`] is the same penalty and friction between a strand and the scalp (a fixed
//! ellipsoid, [`crate::head::Ellipsoid`]) at sample points of its centreline ([`scalp`];
//! validation: `tests/scalp_contact.rs`). [`Loads`] (or a pair `(A, B)`) puts several loads
//! on one strand.

pub mod broad_phase;
mod combined;
pub mod friction;
pub mod neighbours;
pub mod penalty;
pub mod scalp;
pub mod teeth;

pub use broad_phase::{chord_pairs, ChordId, ChordPair, Reach, StrandSamples};
pub use combined::Loads;
pub use friction::{friction_coefficient, FrictionLaw};
pub use neighbours::{neighbour_teeth, Extrapolation, Neighbours};
pub use penalty::{NormalForce, NormalLaw};
pub use scalp::{ScalpContact, ScalpPoint};
pub use teeth::{distance_minima, Centreline, TeethMotion, ToothState};

use crate::dynamics::{ContactUnsupported, Load, StrandDynamics};
use crate::model::kinematics::motion_bounds;
use crate::model::{HairType, StrandModel};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Invalid input to the contact model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ContactError {
    /// A coordinate or pose component is NaN or infinite.
    #[error("{what} has a non-finite component ({value}); every tooth pose must be finite")]
    NonFinite {
        /// What it is ("tooth 2 axis end a at t0", "tool pose at t1").
        what: String,
        /// The offending value.
        value: f64,
    },
    /// A tooth radius is negative or not finite.
    #[error("{what}: radius {value} m is invalid; a radius must be finite and >= 0")]
    Radius {
        /// Which tooth, at which end of the frame.
        what: String,
        /// The radius given (m).
        value: f64,
    },
    /// A frame's end is not after its start.
    #[error("frame from t0 = {t0} s to t1 = {t1} s is invalid: both must be finite and t1 > t0")]
    Frame {
        /// Start (s).
        t0: f64,
        /// End (s).
        t1: f64,
    },
    /// Two motions joined into one cover different frames.
    #[error("teeth over the frame {frame:?} s cannot be joined with teeth over {other:?} s")]
    FrameMismatch {
        /// `(t0, t1)` of the first (s).
        frame: (f64, f64),
        /// `(t0, t1)` of the second (s).
        other: (f64, f64),
    },
    /// The two ends of a frame have different numbers of teeth.
    #[error(
        "the frame starts with {start} teeth and ends with {end}; they must be the same teeth"
    )]
    TeethCount {
        /// Teeth at `t0`.
        start: usize,
        /// Teeth at `t1`.
        end: usize,
    },
    /// A tooth's radius differs between the ends of a frame.
    #[error("tooth {tooth} has radius {start} m at t0 and {end} m at t1; teeth are rigid")]
    RadiusChanged {
        /// The tooth.
        tooth: usize,
        /// Radius at `t0` (m).
        start: f64,
        /// Radius at `t1` (m).
        end: f64,
    },
    /// A strand's samples for the broad phase are unusable.
    #[error("strand {strand}: {why}")]
    Samples {
        /// The strand.
        strand: usize,
        /// What is wrong.
        why: String,
    },
    /// A contact parameter is out of range.
    #[error("contact parameter {name} = {value} is invalid: {why}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
}

/// Everything that defines the contact between teeth and one strand (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// Strand radius (m): the tube around the centreline that the teeth cannot enter.
    pub strand_radius: f64,
    /// The normal penalty.
    pub normal: NormalLaw,
    /// Friction.
    pub friction: FrictionLaw,
}

impl ContactParams {
    /// Parameters for a strand of `hair` fibre: the radius is half Table 1's major-axis
    /// diameter (the elliptic section's largest extent, so contact starts at most `a - b`, about
    /// 12 um, early on its flat side), the penalty of [`NormalLaw::for_fibre`] and the friction
    /// of [`FrictionLaw::for_hair`].
    pub fn for_hair(hair: HairType) -> Self {
        let strand_radius = 0.5e-6 * hair.row().diameter_um;
        ContactParams {
            strand_radius,
            normal: NormalLaw::for_fibre(strand_radius),
            friction: FrictionLaw::for_hair(hair),
        }
    }

    /// Checks every parameter; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ContactError> {
        if !(self.strand_radius.is_finite() && self.strand_radius >= 0.0) {
            return Err(ContactError::Parameter {
                name: "strand_radius",
                value: self.strand_radius,
                why: "must be finite and >= 0",
            });
        }
        self.normal.validate()?;
        self.friction.validate()
    }
}

/// One tooth touching the strand, at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPoint {
    /// Index of the tooth in the motion.
    pub tooth: usize,
    /// Arclength of the contact (m), from the root.
    pub s: f64,
    /// Contact point on the centreline (m).
    pub point: Vector3<f64>,
    /// Closest point on the tooth's axis (m).
    pub tool_point: Vector3<f64>,
    /// Unit normal from the tooth's axis towards the strand: the normal force's direction.
    pub normal: Vector3<f64>,
    /// Distance between the surfaces (m); negative: the penetration.
    pub gap: f64,
    /// Normal force on the strand along `normal` (N), `>= 0`.
    pub normal_force: f64,
    /// The part of `normal_force` due to the penetration rate (N); a lead that wants only the
    /// elastic reaction subtracts it.
    pub normal_damping: f64,
    /// Friction force on the strand (N), in the contact plane.
    pub friction: Vector3<f64>,
    /// Slip (m/s): the strand's velocity relative to the tooth, in the contact plane.
    pub slip: Vector3<f64>,
    /// `d force() / d x_tool` (N/m): how the force on the strand changes when the tooth is
    /// translated, the strand held (penalty stiffness along the normal, with the friction it
    /// carries; the normal's turn at an end).
    pub tool_stiffness: Matrix3<f64>,
    /// `d force() / d v_tool` (N s/m): the same for the tooth's velocity (normal damping and the
    /// friction's slope).
    pub tool_damping: Matrix3<f64>,
}

impl ContactPoint {
    /// Total force of the tooth on the strand here (N).
    pub fn force(&self) -> Vector3<f64> {
        self.normal * self.normal_force + self.friction
    }
}

/// One contact's force and the derivatives its Jacobian block needs.
struct Terms {
    report: ContactPoint,
    /// `d lambda / d p` (N/m) and `d lambda / d p'` (N s/m).
    normal: NormalForce,
    /// The regularised friction direction and `d phi / d slip` (s/m).
    phi: Vector3<f64>,
    dphi: Matrix3<f64>,
    /// Projection on the contact plane, `I - n n^T`.
    plane: Matrix3<f64>,
    /// `d p' / d r` (1/s): the penetration rate's change with the point, through the normal
    /// (`p' = -n . w` with the relative velocity `w`).
    rate_grad: Vector3<f64>,
    /// The force's change with the point through the normal's turn at fixed `lambda` (N/m).
    turn: Matrix3<f64>,
}

/// Teeth against one strand: unilateral penalty contact with friction at every touching point.
///
/// As a [`Load`]: [`Load::apply`] records the time and clears the solver's built-in point
/// force (so any solver serves, with or without the contact term); [`Load::add_residual`] adds
/// `-J(s)^T F` per contact to the dynamic rows; [`Load::add_jacobian`] adds the blocks of
/// `docs/contact.md` (normal stiffness `J^T k n n^T J`, normal damping and friction on `v`).
#[derive(Clone, Debug)]
pub struct TeethContact {
    params: ContactParams,
    motion: TeethMotion,
    /// Time of the last [`Load::apply`] (s): the Jacobian is evaluated there.
    time: f64,
    /// Contacts of the last evaluation.
    contacts: Vec<ContactPoint>,
    /// Scratch for `J(s)`.
    jac: DMatrix<f64>,
    /// The teeth's distances at a reference state, for skipping far teeth in `visit`.
    reference: ToothReference,
}

/// Spacing (m) of the centreline points from which [`ToothReference`] bounds each tooth's
/// distance: the bound is at most half of it below the true distance.
const REFERENCE_SPACING: f64 = 2.5e-4;
/// How far (m) the centreline may have moved since the reference before it is recomputed.
const REFERENCE_MOTION: f64 = 2.5e-4;

/// Lower bounds on the distance between each tooth's axis and the whole centreline at a
/// reference state and time. From there the strand's points move by at most
/// [`motion_bounds`] (at most `L` times its tip factor) and a tooth's axis by at most its
/// faster end's speed times the time since, so a tooth whose bound minus both still exceeds its
/// reach has no distance minimum within reach: skipping it drops only what
/// [`distance_minima`] would not find (`tests/contact_mechanics.rs` compares a contact reused
/// along a moving strand and teeth with a fresh search at every state).
#[derive(Clone, Debug, Default)]
struct ToothReference {
    /// Curvatures (rad/m) of the reference state; empty: none.
    q: Vec<f64>,
    /// Its time (s).
    t: f64,
    /// Per tooth, a lower bound on its axis' distance to the centreline there (m).
    distance: Vec<f64>,
}

impl ToothReference {
    /// The bounds for `motion`'s teeth at time `t` against `line` (curvatures `q`), from points
    /// at most [`REFERENCE_SPACING`] apart along each segment: a point between two of them
    /// `l_c` apart in arclength is at most `l_c` away from both together, so its distance is
    /// at least `(d_a + d_b - l_c) / 2`.
    fn new(
        line: &Centreline<'_>,
        model: &StrandModel,
        q: &[f64],
        motion: &TeethMotion,
        t: f64,
    ) -> Self {
        let starts = model.segment_starts();
        // (arclength, point) per piece end; each segment's pieces shorter than the spacing.
        let mut pieces: Vec<(f64, Vector3<f64>)> = Vec::new();
        for (seg, &l) in model.lengths.iter().enumerate() {
            let n = ((l / REFERENCE_SPACING).ceil() as usize).max(1);
            let first = usize::from(seg > 0);
            for i in first..=n {
                let s = if i == n {
                    starts[seg + 1]
                } else {
                    starts[seg] + l * i as f64 / n as f64
                };
                pieces.push((s, line.at(s).0));
            }
        }
        let distance = (0..motion.len())
            .map(|k| {
                let tooth = motion.tooth(k, t);
                let d: Vec<f64> = pieces.iter().map(|(_, p)| tooth.distance(p)).collect();
                pieces
                    .windows(2)
                    .zip(d.windows(2))
                    .map(|(p, d)| 0.5 * (d[0] + d[1] - (p[1].0 - p[0].0)))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        ToothReference {
            q: q.to_vec(),
            t,
            distance,
        }
    }
}

impl TeethContact {
    /// Contact with `params` against teeth moving by `motion`.
    pub fn new(params: ContactParams, motion: TeethMotion) -> Result<Self, ContactError> {
        params.validate()?;
        Ok(TeethContact {
            params,
            motion,
            time: 0.0,
            contacts: Vec::new(),
            jac: DMatrix::zeros(0, 0),
            reference: ToothReference::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// The teeth's motion.
    pub fn motion(&self) -> &TeethMotion {
        &self.motion
    }

    /// Hands over the next frame of the teeth's motion.
    pub fn set_motion(&mut self, motion: TeethMotion) {
        self.motion = motion;
        self.reference = ToothReference::default();
    }

    /// The contacts of the last evaluation (residual, Jacobian or [`evaluate`](Self::evaluate)).
    /// Inside IDA the last residual may be a Newton iterate: use `evaluate` at the state IDA
    /// returns for what to report.
    pub fn contacts(&self) -> &[ContactPoint] {
        &self.contacts
    }

    /// The force the teeth apply to the strand in the last evaluation (N): the sum of every
    /// contact's normal force and friction. The hand feels minus this (times a wisp scale).
    pub fn total_force(&self) -> Vector3<f64> {
        self.contacts.iter().map(ContactPoint::force).sum()
    }

    /// The contacts at time `t` (s) and state `y = (q, v)`, evaluated with `dynamics`' own
    /// kinematics.
    pub fn evaluate(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> &[ContactPoint] {
        self.visit(t, y, dynamics, |_, _| {});
        &self.contacts
    }

    /// Finds every contact at `(t, y)`, records it, and hands its terms and `J(s)` to `each`.
    fn visit(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        mut each: impl FnMut(&Terms, &DMatrix<f64>),
    ) {
        let dofs = y.len() / 2;
        let (q, v) = y.split_at(dofs);
        let radius = self.params.strand_radius;
        // Candidates first (the search borrows the model), then forces with the solver's J.
        let length = dynamics.model().length();
        let candidates: Vec<(usize, f64, Vector3<f64>, f64)> = {
            let model = dynamics.model();
            let line = Centreline::new(model, q);
            let near = self.near_teeth(&line, model, q, t);
            let found = (0..self.motion.len()).filter(|&k| near[k]).flat_map(|k| {
                let tooth = self.motion.tooth(k, t);
                let minima = distance_minima(&line, &tooth, tooth.radius + radius);
                minima.into_iter().map(move |s| (k, s))
            });
            if self.motion.is_grouped() {
                self.blend_per_body(&line, t, found.collect())
            } else {
                found.map(|(k, s)| (k, s, line.at(s).1, 1.0)).collect()
            }
        };
        self.contacts.clear();
        let mut jac = std::mem::take(&mut self.jac);
        let v = DVector::from_column_slice(v);
        for (k, s, tangent, weight) in candidates {
            let tooth = self.motion.tooth(k, t);
            let r = dynamics.point_jacobian(q, s, &mut jac);
            let jv = &jac * &v;
            let velocity = Vector3::new(jv[0], jv[1], jv[2]);
            let at = StrandPoint {
                r,
                tangent,
                velocity,
                end: s <= 0.0 || s >= length,
            };
            if let Some(terms) = self.terms(k, s, &tooth, &at).map(|t| t.scaled(weight)) {
                each(&terms, &jac);
                self.contacts.push(terms.report);
            }
        }
        self.jac = jac;
    }

    /// Which teeth may come within reach of the strand at `(t, q)`: all but those the
    /// [`ToothReference`] rules out (recomputed here when missing or when the strand may have
    /// moved more than [`REFERENCE_MOTION`] since).
    fn near_teeth(
        &mut self,
        line: &Centreline<'_>,
        model: &StrandModel,
        q: &[f64],
        t: f64,
    ) -> Vec<bool> {
        let moved = motion_since(model, &self.reference.q, q, REFERENCE_MOTION);
        let moved = match moved {
            Some(m) => model.length() * m[m.len() - 1],
            None => {
                self.reference = ToothReference::new(line, model, q, &self.motion, t);
                0.0
            }
        };
        let radius = self.params.strand_radius;
        let elapsed = (t - self.reference.t).abs();
        (0..self.motion.len())
            .map(|k| {
                let tooth = self.motion.tooth(k, t);
                let travel = tooth.va.norm().max(tooth.vb.norm()) * elapsed;
                // 1e-12 m: rounding of the bounds' sums.
                self.reference.distance[k] - moved - travel <= tooth.radius + radius + 1e-12
            })
            .collect()
    }

    /// The minima `(tooth, s)` with their weights: where teeth of one body have minima within
    /// `2 (R + r)` of arclength of each other (two chords meeting where the strand crosses
    /// their shared vertex), one cluster whose weights `d_k^4 / sum d^4` (`d` the depth, zero
    /// where apart) sum to 1, so the body pushes once, not once per chord; elsewhere weight 1.
    /// The weights are continuous in the state (C3 as a depth leaves zero), where keeping
    /// only the deepest of a cluster jumps from one contact point to the other as a strand
    /// slides over the vertex: a strand pinched there between a tooth and the neighbour
    /// stalled IDA at `h` ~ 1e-7 s (`tests/strand_contact_loop.rs`). Their change with the
    /// state is left out of the Jacobian. Sorted by body and arclength.
    fn blend_per_body(
        &self,
        line: &Centreline<'_>,
        t: f64,
        found: Vec<(usize, f64)>,
    ) -> Vec<(usize, f64, Vector3<f64>, f64)> {
        let radius = self.params.strand_radius;
        let mut found: Vec<(usize, usize, f64, f64, Vector3<f64>)> = found
            .into_iter()
            .map(|(k, s)| {
                let tooth = self.motion.tooth(k, t);
                let (r, tangent) = line.at(s);
                let depth = tooth.radius + radius - tooth.distance(&r);
                (self.motion.group(k), k, s, depth, tangent)
            })
            .collect();
        found.sort_by(|a, b| a.0.cmp(&b.0).then(a.2.total_cmp(&b.2)));
        let mut out = Vec::with_capacity(found.len());
        let mut cluster: Vec<(usize, usize, f64, f64, Vector3<f64>)> = Vec::new();
        let flush = |cluster: &mut Vec<(usize, usize, f64, f64, Vector3<f64>)>,
                     out: &mut Vec<(usize, f64, Vector3<f64>, f64)>| {
            let g = |d: f64| d.max(0.0).powi(4);
            let total: f64 = cluster.iter().map(|c| g(c.3)).sum();
            for c in cluster.drain(..) {
                // No member touches: none acts (each would find itself apart anyway).
                let w = if total > 0.0 { g(c.3) / total } else { 0.0 };
                out.push((c.1, c.2, c.4, w));
            }
        };
        for c in found {
            let joins = cluster.last().is_some_and(|last| {
                let tooth = self.motion.tooth(c.1, t);
                last.0 == c.0 && last.1 != c.1 && c.2 - last.2 <= 2.0 * (tooth.radius + radius)
            });
            if !joins {
                flush(&mut cluster, &mut out);
            }
            cluster.push(c);
        }
        flush(&mut cluster, &mut out);
        out
    }

    /// The contact of tooth `k` at arclength `s` with the strand there (`at`); `None` unless the
    /// surfaces overlap.
    fn terms(&self, k: usize, s: f64, tooth: &ToothState, at: &StrandPoint) -> Option<Terms> {
        let StrandPoint {
            r,
            tangent,
            velocity,
            end,
        } = at;
        let (r, tangent, end) = (r, tangent, *end);
        let (u, p, tool_velocity) = tooth.closest(r);
        let offset = r - p;
        let distance = offset.norm();
        let gap = distance - (tooth.radius + self.params.strand_radius);
        // Apart, touching, or a NaN state (whose residual is NaN anyway): no force.
        if gap.is_nan() || gap >= 0.0 {
            return None;
        }
        let normal = offset
            .try_normalize(0.0)
            .unwrap_or_else(|| axis_normal(tooth, tangent));
        let relative = *velocity - tool_velocity;
        let force = self.params.normal.force(-gap, -normal.dot(&relative));
        let plane = Matrix3::identity() - normal * normal.transpose();
        let slip = plane * relative;
        let (phi, dphi) = self.params.friction.direction(&slip);
        let friction = phi * (-self.params.friction.mu * force.total);
        // How r - p moves with the strand's point: both closest points slide to keep r - p
        // along the common normal at a crossing (then the normal does not turn with a
        // translation, `d(r - p)/dr = n n^T`); at the strand's end (`end`) r is a material
        // point, and at a tooth's end cap p stays put, so only the other one slides.
        let axis = (tooth.b - tooth.a).try_normalize(0.0);
        let along_axis = axis.filter(|_| u > 0.0 && u < 1.0);
        let slide = match (along_axis, end) {
            (Some(_), false) => normal * normal.transpose(),
            (Some(a), true) => Matrix3::identity() - a * a.transpose(),
            (None, false) => Matrix3::identity() - tangent * tangent.transpose(),
            (None, true) => Matrix3::identity(),
        };
        let dn = if distance > 0.0 {
            plane * slide / distance
        } else {
            Matrix3::zeros()
        };
        let rate_grad = -(dn.transpose() * relative);
        let mu = self.params.friction.mu;
        let push = normal - phi * mu;
        // The turn of the normal in the force: lambda dn/dr, and in the friction through the
        // contact plane's turn, d(P w)/dr = -((n . w) dn/dr + n w^T dn/dr).
        let slip_turn = -(dn * normal.dot(&relative) + normal * (relative.transpose() * dn));
        let turn = dn * force.total - dphi * slip_turn * (mu * force.total);
        // A tooth translated by dx moves r - p by -dx: the opposite of the strand's point.
        let tool_stiffness = push * normal.transpose() * force.d_penetration
            - push * rate_grad.transpose() * force.d_rate
            - turn;
        let tool_damping =
            push * normal.transpose() * force.d_rate + dphi * plane * (mu * force.total);
        Some(Terms {
            report: ContactPoint {
                tooth: k,
                s,
                point: *r,
                tool_point: p,
                normal,
                gap,
                normal_force: force.total,
                normal_damping: force.damping,
                friction,
                slip,
                tool_stiffness,
                tool_damping,
            },
            normal: force,
            phi,
            dphi,
            plane,
            rate_grad,
            turn,
        })
    }
}

impl Terms {
    /// The contact's force and every derivative taken `weight` times (a share of a body's
    /// push, [`TeethContact::blend_per_body`]).
    fn scaled(mut self, weight: f64) -> Terms {
        if weight == 1.0 {
            return self;
        }
        let r = &mut self.report;
        r.normal_force *= weight;
        r.normal_damping *= weight;
        r.friction *= weight;
        r.tool_stiffness *= weight;
        r.tool_damping *= weight;
        let n = &mut self.normal;
        n.total *= weight;
        n.damping *= weight;
        n.d_penetration *= weight;
        n.d_rate *= weight;
        self.turn *= weight;
        self
    }
}

/// A point of the centreline where a tooth may touch it.
struct StrandPoint {
    /// Position (m).
    r: Vector3<f64>,
    /// Unit tangent.
    tangent: Vector3<f64>,
    /// Velocity (m/s).
    velocity: Vector3<f64>,
    /// At the root or the tip (a material point: it does not slide along the strand).
    end: bool,
}

/// A normal for a centreline point exactly on a tooth's axis (a penetration of the whole
/// reach, which the penalty makes unreachable in practice): the common normal of the axis and
/// the tangent, or any direction across the axis when they are parallel.
fn axis_normal(tooth: &ToothState, tangent: &Vector3<f64>) -> Vector3<f64> {
    let axis = (tooth.b - tooth.a)
        .try_normalize(0.0)
        .unwrap_or_else(Vector3::x);
    axis.cross(tangent)
        .try_normalize(1e-12)
        .or_else(|| axis.cross(&Vector3::x()).try_normalize(1e-12))
        .unwrap_or_else(|| axis.cross(&Vector3::y()).normalize())
}

impl Load for TeethContact {
    fn apply(
        &mut self,
        t: f64,
        _y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        self.time = t;
        dynamics.set_contact(None)
    }

    fn add_residual(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        res: &mut [f64],
    ) {
        let dofs = y.len() / 2;
        self.visit(t, y, dynamics, |terms, jac| {
            subtract_point_force(&mut res[dofs..], jac, &terms.report.force());
        });
    }

    /// Adds `-J^T dF/dy` per contact (`F(y)` its force on the strand), keeping the terms that
    /// scale with the contact's stiffness, damping and friction slope:
    /// `dF/dq = (n - mu phi) (dlambda/dp) (-n^T J)`, and
    /// `dF/dv = (n - mu phi) (dlambda/dp') (-n^T J) - mu lambda (dphi/dw) P J`, and the
    /// normal's rotation with `q` (`dn/dr = P D / l`, `l` the tooth-strand distance, `D` how
    /// `r - p` follows `r`: zero at a crossing, where both closest points slide; not at the
    /// strand's end or a tooth's cap) in the damping's rate (order `c |w| / l`, as large as the
    /// stiffness when a damped contact slides over the tip) and in the force's direction
    /// (order `lambda / l`) and the friction's contact plane (order `mu lambda |w| / (v_eps l)`).
    /// Left out are the sliding of the contact point along the strand and the change of `J`
    /// with `q` (order `c |w| / R`, `R` a radius of curvature); `docs/contact.md` has their
    /// measured size.
    fn add_jacobian(
        &mut self,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        jac: &mut DMatrix<f64>,
    ) {
        let dofs = y.len() / 2;
        let mu = self.params.friction.mu;
        self.visit(self.time, y, dynamics, |terms, point_jac| {
            let n = terms.report.normal;
            let lambda = terms.report.normal_force;
            // J^T (n - mu phi) and J^T n, both 2N long.
            let push =
                point_jac.tr_mul(&DVector::from_column_slice((n - terms.phi * mu).as_slice()));
            let along = point_jac.tr_mul(&DVector::from_column_slice(n.as_slice()));
            let mut q_block = jac.view_mut((dofs, 0), (dofs, dofs));
            q_block.ger(terms.normal.d_penetration, &push, &along, 1.0);
            // The normal's rotation with q: in the rate of the damping term and in the force's
            // direction, `-J^T ((n - mu phi) (dlambda/dp') (dp'/dr)^T + lambda dn/dr) J`.
            let turn = -((n - terms.phi * mu) * terms.rate_grad.transpose() * terms.normal.d_rate
                + terms.turn);
            add_jt_m_j(&mut q_block, point_jac, &turn, 1.0);
            let mut v_block = jac.view_mut((dofs, dofs), (dofs, dofs));
            v_block.ger(terms.normal.d_rate, &push, &along, 1.0);
            if mu > 0.0 && lambda > 0.0 {
                let slope = terms.dphi * terms.plane * (mu * lambda);
                add_jt_m_j(&mut v_block, point_jac, &slope, 1.0);
            }
        });
    }
}

/// The [`motion_bounds`] factors from curvatures `reference` to `q`, while a reference exists
/// (`reference` as long as `q`) and the tip may have moved at most `limit` (m); `None`: the
/// caller recomputes its reference at `q`. Shared by the scalp's and the teeth's culls.
fn motion_since(model: &StrandModel, reference: &[f64], q: &[f64], limit: f64) -> Option<Vec<f64>> {
    (reference.len() == q.len())
        .then(|| motion_bounds(model, reference, q))
        .filter(|m| model.length() * m[m.len() - 1] <= limit)
}

/// Subtracts the generalised force `J^T f` of the point force `f` (N) from the dynamic rows
/// `res_v` of a residual (`J` the 3 x D point Jacobian).
fn subtract_point_force(res_v: &mut [f64], jac: &DMatrix<f64>, f: &Vector3<f64>) {
    for (j, r) in res_v.iter_mut().enumerate() {
        *r -= jac[(0, j)] * f.x + jac[(1, j)] * f.y + jac[(2, j)] * f.z;
    }
}

/// `block += scale J^T m J` for a 3 x D point Jacobian `J` and a 3 x 3 `m`.
fn add_jt_m_j(
    block: &mut nalgebra::DMatrixViewMut<'_, f64>,
    jac: &DMatrix<f64>,
    m: &Matrix3<f64>,
    scale: f64,
) {
    let mj = DMatrix::from_fn(3, jac.ncols(), |i, j| {
        (0..3).map(|k| m[(i, k)] * jac[(k, j)]).sum()
    });
    block.gemm_tr(scale, jac, &mj, 1.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2 cm tooth along x, 0.75 mm in radius, moving across and towards the strand.
    fn moving_tooth() -> ToothState {
        ToothState {
            a: Vector3::new(-0.01, 0.0, 0.0),
            b: Vector3::new(0.01, 0.0, 0.0),
            va: Vector3::new(0.0, 0.03, 0.01),
            vb: Vector3::new(0.0, 0.03, 0.01),
            radius: 7.5e-4,
        }
    }

    /// The force's derivative in the position of a strand point at the tip (a material point,
    /// the normal turns with it) against central differences: the Jacobian's normal-rotation
    /// term. Measured: 1.1e-7 and 2.6e-7 (the quotients' truncation); asserted 1e-5.
    #[test]
    fn force_derivative_at_the_tip_matches_differences() {
        let params = ContactParams {
            strand_radius: 4.6e-5,
            normal: NormalLaw::for_fibre(4.6e-5),
            friction: FrictionLaw::for_hair(HairType::H1),
        };
        let c = TeethContact::new(params, TeethMotion::still(vec![]).unwrap()).unwrap();
        let tooth = moving_tooth();
        // 0.1 um deep, approaching, sliding along the tooth and across it.
        let r = Vector3::new(0.001, 7.5e-4 + 4.6e-5 - 1e-7, 1e-5);
        let (t, v) = (Vector3::z(), Vector3::new(0.02, 0.01, -0.03));
        let f = |r: &Vector3<f64>| {
            let at = StrandPoint {
                r: *r,
                tangent: t,
                velocity: v,
                end: true,
            };
            c.terms(0, 0.1, &tooth, &at).unwrap()
        };
        let base = f(&r);
        let n = base.report.normal;
        let push = n - base.phi * params.friction.mu;
        let analytic = push * (-n.transpose()) * base.normal.d_penetration
            + push * base.rate_grad.transpose() * base.normal.d_rate
            + base.turn;
        let scale = analytic.norm();
        for (i, tol) in [(1, 1e-5), (2, 1e-5)] {
            let h = 1e-11;
            let (mut rp, mut rm) = (r, r);
            rp[i] += h;
            rm[i] -= h;
            let num = (f(&rp).report.force() - f(&rm).report.force()) / (2.0 * h);
            let err = (num - analytic.column(i)).norm() / num.norm();
            println!("column {i}: {err:.2e}");
            assert!(err < tol, "column {i}: {err:.2e}");
            assert!(num.norm() > 1e-3 * scale);
        }
    }

    /// The tool-side derivatives a haptic renderer uses (`ContactPoint::tool_stiffness`,
    /// `tool_damping`) against central differences in the tooth's translation and velocity,
    /// at a crossing and at the tip. Measured: 1e-6 or better; asserted 1e-4.
    #[test]
    fn tool_derivatives_match_differences() {
        let params = ContactParams::for_hair(HairType::GC3);
        let c = TeethContact::new(params, TeethMotion::still(vec![]).unwrap()).unwrap();
        let tooth = moving_tooth();
        let r = Vector3::new(0.001, 7.5e-4 + params.strand_radius - 2e-7, 1e-5);
        let (t, v) = (Vector3::z(), Vector3::new(0.02, 0.01, -0.03));
        for end in [false, true] {
            let at = |dx: Vector3<f64>, dv: Vector3<f64>| {
                let moved = ToothState {
                    a: tooth.a + dx,
                    b: tooth.b + dx,
                    va: tooth.va + dv,
                    vb: tooth.vb + dv,
                    ..tooth
                };
                // At a crossing the strand's closest point slides along it (the tooth's axis is
                // along x, the strand along z): the strand line's point at the axis' height.
                let r = if end {
                    r
                } else {
                    r + t * t.dot(&(moved.a - r))
                };
                let at = StrandPoint {
                    r,
                    tangent: t,
                    velocity: v,
                    end,
                };
                c.terms(0, 0.05, &moved, &at).unwrap().report
            };
            let base = at(Vector3::zeros(), Vector3::zeros());
            for i in 0..3 {
                let e = Vector3::ith(i, 1.0);
                let (hx, hv) = (1e-11, 1e-7);
                let dx = (at(e * hx, Vector3::zeros()).force()
                    - at(-e * hx, Vector3::zeros()).force())
                    / (2.0 * hx);
                let dv = (at(Vector3::zeros(), e * hv).force()
                    - at(Vector3::zeros(), -e * hv).force())
                    / (2.0 * hv);
                let ex = (dx - base.tool_stiffness.column(i)).norm() / base.tool_stiffness.norm();
                let ev = (dv - base.tool_damping.column(i)).norm() / base.tool_damping.norm();
                println!("end {end}, column {i}: {ex:.2e} {ev:.2e}");
                assert!(
                    ex < 1e-4 && ev < 1e-4,
                    "end {end}, column {i}: {ex:.2e} {ev:.2e}"
                );
            }
        }
    }
}
