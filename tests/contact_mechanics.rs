//! Contact mechanics of teeth on a strand (`hairhandle::loads`) against independent references:
//! beam theory for the normal reaction, the regularised Coulomb law for friction along a sliding
//! tooth, brute-force sampling for the closest points, finite differences for the Jacobian, and
//! IDA runs for unilaterality and penetration.

mod common;

use hairhandle::dynamics::{Load, StrandDynamics, StrandProblem};
use hairhandle::haptics::{Brush, Capsule};
use hairhandle::ida::{Ida, IdaOptions, Tolerance};
use hairhandle::loads::{
    friction_coefficient, ContactError, ContactParams, ContactPoint, TeethContact, TeethMotion,
};
use hairhandle::model::kinematics::{centreline, polyline};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for_needs, SolverKind};
use hairhandle::statics::equilibrium_under_load;
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};

/// Strand length (m) of the cantilever tests.
const L: f64 = 0.05;
/// Tooth radius (m): the default brush's.
const TOOTH: f64 = 0.00075;
/// Half the length of a test tooth (m).
const HALF_TOOTH: f64 = 0.005;

/// A straight horizontal cantilever along +x without gravity, bending in the x-z plane
/// (root frame n0 = x, n1 = y, n2 = z).
fn cantilever(hair: HairType, n: usize) -> StrandModel {
    let mut m = StrandModel::uniform(hair, L, n);
    m.root_frame = Matrix3::identity();
    m.gravity = Vector3::zeros();
    m
}

fn generated(model: &StrandModel) -> Box<dyn StrandDynamics> {
    solver_for_needs(model, SolverKind::Generated, false).expect("a compiled kernel set")
}

/// A tooth along y across the straight strand at x = `x`, centred `height` (m) above it.
fn tooth_at(x: f64, height: f64) -> Capsule {
    Capsule {
        a: Point3::new(x, -HALF_TOOTH, height),
        b: Point3::new(x, HALF_TOOTH, height),
        radius: TOOTH,
    }
}

/// The height at which a tooth above the straight strand overlaps it by `overlap` (m).
fn pressing(params: &ContactParams, overlap: f64) -> f64 {
    TOOTH + params.strand_radius - overlap
}

fn at_rest(q: &[f64]) -> Vec<f64> {
    q.iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, q.len()))
        .collect()
}

/// Static equilibrium of the cantilever with a still tooth overlapping the straight strand by
/// `overlap` at x = `s`: the contact and the strand's deflection (m, downward) there.
fn pressed(hair: HairType, n: usize, s: f64, overlap: f64) -> (ContactPoint, f64) {
    let model = cantilever(hair, n);
    let mut dynamics = generated(&model);
    let params = ContactParams::for_hair(hair);
    let motion = TeethMotion::still(vec![tooth_at(s, pressing(&params, overlap))]).unwrap();
    let mut load = TeethContact::new(params, motion).unwrap();
    let force = 3.0 * model.ei * overlap / s.powi(3);
    // Residual max-norm (N m) far below the contact's generalised force (~ F s l).
    let tol = 1e-9 * force * s;
    let q = equilibrium_under_load(&mut *dynamics, &mut load, 0.0, &vec![0.0; 2 * n], tol)
        .expect("equilibrium");
    let contacts = load.evaluate(0.0, &at_rest(&q), &mut *dynamics).to_vec();
    assert_eq!(contacts.len(), 1, "{contacts:?}");
    let c = contacts[0];
    (c, -centreline(&model, &q, c.s).0.z)
}

/// Relative error of the contact force against beam theory, `F s^3 / (3 EI delta) - 1`.
fn beam_error(hair: HairType, c: &ContactPoint, deflection: f64) -> f64 {
    let ei = hair.properties().ei;
    c.normal_force * c.s.powi(3) / (3.0 * ei * deflection) - 1.0
}

#[test]
fn still_tooth_reaction_converges_to_beam_theory() {
    // Equilibrium by Newton's method on the residual at rest (statics::equilibrium_under_load).
    let hair = HairType::GA1;
    let s = L / 2.0;
    let overlap = 1e-3 * s;
    let mut errors = vec![];
    for n in [4, 8, 16, 32, 64] {
        let (c, deflection) = pressed(hair, n, s, overlap);
        let e = beam_error(hair, &c, deflection);
        // Discrete prediction: a point load at a segment end gives each segment the beam's
        // curvature at its midpoint, so the deflection is the midpoint rule of s^3/3, short by
        // 1/(4 m^2) with m = N s / L segments before the contact.
        let m = (n as f64) * s / L;
        let predicted = 1.0 / (1.0 - 1.0 / (4.0 * m * m)) - 1.0;
        println!(
            "N={n}: F = {:.6e} N, delta = {deflection:.6e} m, penetration {:.3e} m, s = {:.9} m, \
             error {e:.4e} (midpoint prediction {predicted:.4e})",
            c.normal_force, -c.gap, c.s
        );
        // Measured |e - predicted|: 1.1e-5 at N = 4, 1.0e-6 at N = 64 (the contact point sits
        // (R + r) times the slope, 1.2 um, off the segment end; (delta/s)^2 = 1e-6).
        assert!(
            (e - predicted).abs() < 1e-5 + 1e-2 * predicted,
            "N={n}: {e} against {predicted}"
        );
        errors.push(e);
    }
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("orders {orders:?}");
    // Measured orders 2.07, 2.02, 2.00, 2.00; error 2.45e-4 at N = 64.
    assert!(orders.iter().all(|&p| p > 1.9), "{orders:?}");
    assert!(errors[4] < 2.5e-3, "{errors:?}");
}

/// IDA options for the dynamic tests: curvatures (rad/m) and their rates to 1e-10 absolute.
fn ida_options() -> IdaOptions {
    IdaOptions {
        rtol: 1e-7,
        atol: Tolerance::Scalar(1e-10),
        max_steps: Some(200_000),
        ..IdaOptions::default()
    }
}

type ContactIda = Ida<StrandProblem<TeethContact>>;

/// IDA on `model` at rest in its initial shape `q0` with `contact` on it.
fn start(model: &StrandModel, q0: &[f64], contact: TeethContact) -> ContactIda {
    let mut problem = StrandProblem::with_load(generated(model), contact);
    let (y, yp) = problem
        .consistent_start(0.0, &at_rest(q0))
        .expect("consistent start");
    Ida::new(problem, 0.0, &y, &yp, &ida_options()).expect("IDA")
}

/// Integrates to `t1` with the teeth moving by `motion`, restarting IDA at the current time
/// (the teeth's velocity may jump there); calls `each(t, y, contacts)` after every step.
fn frame(
    ida: &mut ContactIda,
    motion: TeethMotion,
    t1: f64,
    each: impl FnMut(f64, &[f64], &[ContactPoint]),
) {
    let (t0, y) = (ida.state().t, ida.state().y.to_vec());
    let problem = ida.problem_mut();
    problem.load.set_motion(motion);
    let yp = problem
        .consistent_yp(t0, &y)
        .expect("no contact term needed");
    ida.reinit(t0, &y, &yp).expect("reinit");
    steps_to(ida, t1, each);
}

/// Steps IDA to `t1` with the teeth's motion as it is, calling `each` after every step.
fn steps_to(ida: &mut ContactIda, t1: f64, mut each: impl FnMut(f64, &[f64], &[ContactPoint])) {
    ida.set_stop_time(t1).expect("stop time");
    loop {
        let state = ida.step(t1).expect("IDA step");
        let (t, y) = (state.t, state.y.to_vec());
        let problem = ida.problem_mut();
        let contacts = problem
            .load
            .evaluate(t, &y, &mut *problem.dynamics)
            .to_vec();
        each(t, &y, &contacts);
        if t >= t1 {
            break;
        }
    }
}

/// A single tooth moving from `from` to `to` over `[t0, t1]`.
fn moving(t0: f64, from: Capsule, t1: f64, to: Capsule) -> TeethMotion {
    TeethMotion::new(t0, vec![from], t1, vec![to]).unwrap()
}

/// Damped IDA run of the cantilever: a tooth lowered over 10 ms from touching the straight
/// strand at x = `s` to overlapping it by `overlap`, then held still to t = 0.3 s. Returns the
/// final contact and deflection (m) there.
fn pressed_by_ida(hair: HairType, n: usize, s: f64, overlap: f64) -> (ContactPoint, f64) {
    let mut model = cantilever(hair, n);
    // Internal friction near critical for the supported strand's slow modes (~100 rad/s); the
    // equilibrium does not depend on it.
    model.gamma = 1e-10;
    let params = ContactParams::for_hair(hair);
    let (touch, press) = (
        tooth_at(s, pressing(&params, 0.0)),
        tooth_at(s, pressing(&params, overlap)),
    );
    let contact = TeethContact::new(params, TeethMotion::still(vec![touch]).unwrap()).unwrap();
    let mut ida = start(&model, &vec![0.0; 2 * n], contact);
    frame(
        &mut ida,
        moving(0.0, touch, 0.01, press),
        0.01,
        |_, _, _| {},
    );
    let mut last = None;
    frame(
        &mut ida,
        TeethMotion::still(vec![press]).unwrap(),
        0.3,
        |_, y, c| last = c.first().map(|c| (*c, y.to_vec())),
    );
    let (c, y) = last.expect("in contact at the end");
    (c, -centreline(&model, &y[..2 * n], c.s).0.z)
}

#[test]
fn simulated_reaction_grows_with_stiffness_and_nearness_to_the_root() {
    let n = 32;
    let (s1, s2) = (L / 4.0, L / 2.0);
    let overlap = 2.5e-5;
    let (soft, d_soft) = pressed_by_ida(HairType::GA1, n, s2, overlap);
    let (stiff, d_stiff) = pressed_by_ida(HairType::H2, n, s2, overlap);
    let (near, d_near) = pressed_by_ida(HairType::GA1, n, s1, overlap);
    // The IDA equilibrium is the Newton one.
    let (newton, _) = pressed(HairType::GA1, n, s2, overlap);
    let settled = soft.normal_force / newton.normal_force - 1.0;
    println!(
        "F: GA1 at s2 {:.6e} N (Newton {:.6e}, {settled:.2e}), H2 at s2 {:.6e} N, GA1 at s1 {:.6e} N",
        soft.normal_force, newton.normal_force, stiff.normal_force, near.normal_force
    );
    // Measured: 5.9e-7 after 0.3 s.
    assert!(settled.abs() < 1e-5, "{settled}");

    let (ei_soft, ei_stiff) = (HairType::GA1.properties().ei, HairType::H2.properties().ei);
    assert!(stiff.normal_force > soft.normal_force && near.normal_force > soft.normal_force);
    // Same N and s: the discretisation factor cancels and the ratio is EI's.
    let by_type = stiff.normal_force / soft.normal_force / (ei_stiff / ei_soft * d_stiff / d_soft);
    // Nearer the root: (s2/s1)^3, up to the two midpoint errors 1/(4 m^2), m = N s / L.
    let m = |s: f64| n as f64 * s / L;
    let midpoint = |s: f64| 1.0 / (1.0 - 0.25 / m(s).powi(2));
    let beam = (s2 / s1).powi(3) * d_near / d_soft;
    let by_place = near.normal_force / soft.normal_force / beam;
    println!(
        "ratio / beam theory: by type {:.3e}, by place {:.3e} (midpoint errors predict {:.3e})",
        by_type - 1.0,
        by_place - 1.0,
        midpoint(s1) / midpoint(s2) - 1.0
    );
    // Measured: by type 6.1e-7; by place 3.37e-3, of which the midpoint errors predict 2.94e-3
    // (the rest: the contact at s1 sits 2.4 um beyond its segment end, 2e-4 of s1).
    assert!((by_type - 1.0).abs() < 1e-5, "{by_type}");
    assert!((by_place - 1.0).abs() < 3.5e-2, "{by_place}");
}

/// A cantilever pressed by a tooth at x = `s0` (over 10 ms, then held for 0.3 s to settle),
/// which then slides along the strand at `speed` (m/s) for 0.1 s and stops. Calls `sliding`
/// with every contact while it slides (after the first 20 ms) and the strand's deflection (m)
/// there, and returns the contact at the end of a 0.3 s rest.
fn slide(speed: f64, mut sliding: impl FnMut(&ContactPoint, f64)) -> ContactPoint {
    let hair = HairType::GA1;
    let n = 16;
    let (s0, overlap) = (0.02, 2e-5);
    let mut model = cantilever(hair, n);
    model.gamma = 1e-10;
    let params = ContactParams::for_hair(hair);
    let height = pressing(&params, overlap);
    let (touch, press) = (tooth_at(s0, pressing(&params, 0.0)), tooth_at(s0, height));
    let (pressed, settled, slid, rested) = (0.01, 0.31, 0.41, 0.71);
    let end = tooth_at(s0 + speed * (slid - settled), height);
    let contact = TeethContact::new(params, TeethMotion::still(vec![touch]).unwrap()).unwrap();
    let mut ida = start(&model, &vec![0.0; 2 * n], contact);
    frame(
        &mut ida,
        moving(0.0, touch, pressed, press),
        pressed,
        |_, _, _| {},
    );
    let hold = TeethMotion::still(vec![press]).unwrap();
    frame(&mut ida, hold, settled, |_, _, _| {});
    let motion = moving(settled, press, slid, end);
    frame(&mut ida, motion, slid, |t, y, contacts| {
        if t > settled + 0.02 {
            assert_eq!(contacts.len(), 1, "t = {t}: {contacts:?}");
            let c = &contacts[0];
            sliding(c, -centreline(&model, &y[..2 * n], c.s).0.z);
        }
    });
    let mut last = None;
    frame(
        &mut ida,
        TeethMotion::still(vec![end]).unwrap(),
        rested,
        |_, _, c| last = c.first().copied(),
    );
    last.expect("still in contact")
}

#[test]
fn sliding_tooth_drags_the_strand_with_coulomb_friction() {
    let mu = friction_coefficient(HairType::GA1);
    let ei = HairType::GA1.properties().ei;
    for speed in [0.05f64, 1e-3] {
        // The regularised law at the imposed slip: 1 - 2e-4 at 5 cm/s, 1/sqrt(2) at v_eps.
        let expected = speed / (speed * speed + 1e-6).sqrt();
        let (mut law, mut beam, mut off_x, mut slip) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let rest = slide(speed, |c, deflection| {
            law = law.max((c.friction.norm() / (mu * c.normal_force) / expected - 1.0).abs());
            slip = slip.max((c.slip.norm() / speed - 1.0).abs());
            // The friction pulls the strand along with the tooth (+x, along the strand's
            // tangent, which the bend tilts by its slope); the hand feels minus it.
            off_x = off_x.max(1.0 - c.friction.normalize().x);
            assert!(c.friction.dot(&c.slip) < 0.0, "friction along the slip");
            beam = beam.max((c.normal_force * c.s.powi(3) / (3.0 * ei * deflection) - 1.0).abs());
        });
        let at_rest = rest.friction.norm() / (mu * rest.normal_force);
        println!(
            "speed {speed} m/s: slip off the tooth's speed by {slip:.2e}, |F_t|/(mu F_n) off the \
             law by {law:.2e}, direction off +x by {off_x:.2e}, F_n off beam theory by \
             {beam:.2e}; at rest |F_t|/(mu F_n) = {at_rest:.2e}"
        );
        // Measured (5 cm/s, 1 mm/s): slip 6.0e-7, 6.5e-7 (the strand's own motion); law 2e-10,
        // 3.3e-7; direction 1.0e-6, 1.1e-6 (half the squared slope); at rest 2e-13, 6e-15.
        assert!(slip < 1e-5 && law < 1e-5, "{slip} {law}");
        assert!(off_x < 1e-4, "{off_x}");
        assert!(at_rest < 1e-11, "{at_rest}");
        if speed < 0.01 {
            // The known normal load: beam theory within its discretisation error (the contact is
            // now inside a segment: first order in the offset). At 5 cm/s the strand's internal
            // friction, which resists its unbending as the tooth moves tipwards, lowers F_n by 5 %.
            // Measured 4.6e-3 (N = 16).
            assert!(beam < 5e-2, "{beam}");
        }
    }
}

/// A helical strand at rest in its rest shape without gravity (an exact equilibrium): twist
/// `K0`, bend `K1` on every segment, root frame n0 = x, n1 = y, n2 = z.
const K0: f64 = 20.0;
const K1: f64 = 150.0;
const HELIX_LENGTH: f64 = 0.2;

struct Helix {
    model: StrandModel,
    q: Vec<f64>,
    /// A point of the helix's axis (m) and its unit direction.
    centre: Vector3<f64>,
    axis: Vector3<f64>,
    /// Helix radius (m).
    radius: f64,
}

fn helix(n: usize) -> Helix {
    let mut model = StrandModel::uniform(HairType::H1, HELIX_LENGTH, n);
    model.root_frame = Matrix3::identity();
    model.gravity = Vector3::zeros();
    let q: Vec<f64> = (0..n).flat_map(|_| [K0, K1]).collect();
    model.rest = q.clone();
    let w2 = K0 * K0 + K1 * K1;
    // Darboux vector k0 n0 + k1 n1; the principal normal at the root is -n2.
    let axis = Vector3::new(K0, K1, 0.0) / w2.sqrt();
    let radius = K1 / w2;
    let centre = Vector3::new(0.0, 0.0, -radius);
    Helix {
        model,
        q,
        centre,
        axis,
        radius,
    }
}

impl Helix {
    /// A tooth parallel to the helix's axis on the side `side` (unit, across the axis),
    /// overlapping the helix by `overlap` (m) once per turn, spanning the whole helix.
    fn tooth(&self, side: Vector3<f64>, overlap: f64, strand_radius: f64) -> Capsule {
        let offset = self.centre + side * (self.radius + TOOTH + strand_radius - overlap);
        let advance = HELIX_LENGTH * K0 / (K0 * K0 + K1 * K1).sqrt();
        Capsule {
            a: Point3::from(offset - self.axis * 0.01),
            b: Point3::from(offset + self.axis * (advance + 0.01)),
            radius: TOOTH,
        }
    }
}

/// Distance (m) from `r` to the segment `a`-`b`, written out here as the test's own reference.
fn segment_distance(r: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let d = b - a;
    let u = ((r - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
    (r - a - d * u).norm()
}

/// Brute force: the local minima `(s, distance)` of the distance from the centreline to the
/// axis of `tooth` within `reach` (the strand's ends included), by sampling 4000 points per
/// segment, then 2000 more around each sampled minimum.
fn brute_force_minima(h: &Helix, tooth: &Capsule, reach: f64) -> Vec<(f64, f64)> {
    let (a, b) = (tooth.a.coords, tooth.b.coords);
    let per = 4000;
    let pts = polyline(&h.model, &h.q, per);
    let step = HELIX_LENGTH / (h.model.segments() * per) as f64;
    let d: Vec<f64> = pts.iter().map(|r| segment_distance(r, &a, &b)).collect();
    let mut out = vec![];
    let last = d.len() - 1;
    for j in 0..=last {
        let below_left = j == 0 || d[j] <= d[j - 1];
        let below_right = j == last || d[j] < d[j + 1];
        if below_left && below_right && d[j] < reach + step {
            let fine = (0..=2000)
                .map(|i| ((j as f64 - 1.0 + i as f64 / 1000.0) * step).clamp(0.0, HELIX_LENGTH))
                .map(|s| {
                    (
                        s,
                        segment_distance(&centreline(&h.model, &h.q, s).0, &a, &b),
                    )
                })
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap();
            if fine.1 < reach {
                out.push(fine);
            }
        }
    }
    out
}

#[test]
fn every_crossing_of_a_curly_strand_is_a_contact() {
    let h = helix(8);
    let params = ContactParams::for_hair(HairType::H1);
    // Helix sanity: every centreline point is `radius` from the axis.
    for r in polyline(&h.model, &h.q, 10) {
        let across = (r - h.centre) - h.axis * (r - h.centre).dot(&h.axis);
        assert!(
            (across.norm() - h.radius).abs() < 1e-12,
            "{}",
            across.norm()
        );
    }
    // Two teeth on different sides, overlapping by 2e-7 m (linear part of the penalty) and
    // 2e-8 m (its onset).
    let up = Vector3::z();
    let sides = [up, h.axis.cross(&up)];
    let overlaps = [2e-7, 2e-8];
    let teeth: Vec<Capsule> = sides
        .iter()
        .zip(overlaps)
        .map(|(side, o)| h.tooth(*side, o, params.strand_radius))
        .collect();
    let mut contact =
        TeethContact::new(params, TeethMotion::still(teeth.clone()).unwrap()).unwrap();
    let mut dynamics = generated(&h.model);
    let found = contact
        .evaluate(0.0, &at_rest(&h.q), &mut *dynamics)
        .to_vec();
    let reach = TOOTH + params.strand_radius;
    let (mut ds, mut dgap) = (0.0f64, 0.0f64);
    for (k, tooth) in teeth.iter().enumerate() {
        let mine: Vec<&ContactPoint> = found.iter().filter(|c| c.tooth == k).collect();
        let reference = brute_force_minima(&h, tooth, reach);
        println!(
            "tooth {k}: {} contacts, reference {}",
            mine.len(),
            reference.len()
        );
        // A 0.2 m strand with 41.5 mm turns: four or five crossings per tooth (the first tooth
        // also touches the clamped root, where J = 0).
        assert!(mine.len() >= 4, "{mine:?}");
        assert_eq!(
            mine.len(),
            reference.len(),
            "{mine:?} against {reference:?}"
        );
        for (c, (s, d)) in mine.iter().zip(&reference) {
            ds = ds.max((c.s - s).abs());
            dgap = dgap.max((c.gap - (d - reach)).abs());
            // Every crossing has the same depth: the circle's closest approach to a parallel line
            // (measured to 5.5e-18 m).
            assert!(
                (c.gap + overlaps[k]).abs() < 1e-16,
                "gap {} for {}",
                c.gap,
                overlaps[k]
            );
            assert!(c.normal_force > 0.0);
        }
    }
    println!("against brute force: arclength {ds:.2e} m, gap {dgap:.2e} m");
    // Measured: arclength 2.9e-9 m (the reference's own resolution, 3e-9 m), gap 5.8e-15 m
    // (its distance error there).
    assert!(ds < 1e-7 && dgap < 1e-13, "{ds} {dgap}");
}

#[test]
fn jacobian_block_matches_finite_differences() {
    let h = helix(8);
    let params = ContactParams::for_hair(HairType::H1);
    let dofs = h.q.len();
    // A moving state: curvature rates of 0.5 rad/(m s) (strand points at ~2 cm/s), teeth
    // approaching at 3 cm/s and sliding sideways at 4 cm/s, so that every contact has damping
    // and sliding friction.
    let y: Vec<f64> =
        h.q.iter()
            .copied()
            .chain((0..dofs).map(|i| 0.5 * (1.0 + i as f64).sin()))
            .collect();
    let up = Vector3::z();
    let sides = [up, h.axis.cross(&up)];
    let (start, end): (Vec<Capsule>, Vec<Capsule>) = sides
        .iter()
        .zip([3e-7, 3e-8])
        .map(|(side, o)| {
            let c = h.tooth(*side, o, params.strand_radius);
            // Half the motion of the 1 ms frame on either side of t = 0.
            let half = -*side * 0.015e-3 + side.cross(&h.axis) * 0.02e-3;
            let at = |x: Vector3<f64>| Capsule {
                a: c.a + x,
                b: c.b + x,
                ..c
            };
            (at(-half), at(half))
        })
        .unzip();
    let t = 0.0;
    let motion = TeethMotion::new(-0.5e-3, start, 0.5e-3, end).unwrap();
    for kind in [SolverKind::Generated, SolverKind::Handwritten] {
        let mut dynamics = solver_for_needs(&h.model, kind, false).unwrap();
        let mut load = TeethContact::new(params, motion.clone()).unwrap();
        load.evaluate(t, &y, &mut *dynamics);
        let contacts = load.contacts().to_vec();
        assert!(contacts.len() >= 8, "{contacts:?}");
        assert!(contacts
            .iter()
            .all(|c| c.normal_force > 0.0 && c.slip.norm() > 1e-2));
        let (by_q, by_v) = common::load_jacobian_vs_differences(&mut load, &mut *dynamics, t, &y);
        println!(
            "{kind}: {} contacts, relative error of the block in q {by_q:.2e}, in v {by_v:.2e}",
            contacts.len()
        );
        // Measured: in v 1.5e-8 (generated), 1.3e-8 (hand-written): the difference quotients'
        // own error, the v-block is exact; in q 3.7e-4: the terms left out (the contact point's
        // sliding and J's change with q, order c |w| / R; module documentation), against the
        // penalty's 215 N/m and 0.65 N s/m (1.6e-5 with 2e4 N/m and 0.24 N s/m).
        assert!(by_v < 1e-6, "{by_v}");
        assert!(by_q < 1e-3, "{by_q}");
    }
}

#[test]
fn a_tooth_lifted_off_exerts_exactly_nothing() {
    let hair = HairType::GA1;
    let (n, s) = (16, L / 2.0);
    let model = cantilever(hair, n);
    let mut dynamics = generated(&model);
    let params = ContactParams::for_hair(hair);
    let height = pressing(&params, 1e-4);
    let mut load = TeethContact::new(
        params,
        TeethMotion::still(vec![tooth_at(s, height)]).unwrap(),
    )
    .unwrap();
    // Residual max-norm 1e-9 of the contact's generalised force (F s l, F ~ 3 EI 1e-4 / s^3).
    let q = equilibrium_under_load(&mut *dynamics, &mut load, 0.0, &vec![0.0; 2 * n], 1e-20)
        .expect("equilibrium");
    let y = at_rest(&q);
    let pressed = load.evaluate(0.0, &y, &mut *dynamics)[0];
    let (penetration, normal) = (-pressed.gap, pressed.normal);
    let mut free = vec![0.0; 4 * n];
    dynamics.residual(&y, &vec![0.0; 4 * n], &mut free);
    for (lift, touching) in [
        (penetration - 1e-13, true),
        (penetration + 1e-13, false),
        (1e-3, false),
    ] {
        // Lifted along the contact normal (the strand's slope there is 3e-3: a vertical lift
        // would open the gap by lift cos(slope), 4e-6 short, as much as the 1e-13 m margin
        // of a 7 nm penetration).
        let base = tooth_at(s, height);
        let away = normal * -lift;
        let tooth = Capsule {
            a: base.a + away,
            b: base.b + away,
            ..base
        };
        let motion = TeethMotion::still(vec![tooth]).unwrap();
        load.set_motion(motion);
        let mut res = free.clone();
        load.apply(0.0, &y, &mut *dynamics).unwrap();
        load.add_residual(0.0, &y, &mut *dynamics, &mut res);
        let force = load.total_force();
        println!(
            "lifted by {lift:.3e} m: {} contacts, force {force:?}",
            load.contacts().len()
        );
        if touching {
            // The penalty is continuous: a 1e-13 m penetration pushes by k p^3 / (3 delta^2).
            assert_eq!(load.contacts().len(), 1);
            assert!(force.norm() > 0.0 && force.norm() < 1e-12, "{force:?}");
        } else {
            assert!(load.contacts().is_empty());
            assert_eq!(force, Vector3::zeros());
            assert_eq!(res, free, "the residual is the free strand's, bit for bit");
        }
    }
}

#[test]
fn a_retracting_tooth_releases_the_strand_without_pulling() {
    // The strand bent by 0.5 mm at mid-length, then the tooth pulled up at 0.2 m/s: faster than
    // the strand springs back at first, so the damping term alone would pull it (a sticky
    // penalty). Once apart, the run must be the free strand's, bit for bit.
    let hair = HairType::GA1;
    let (n, s) = (16, L / 2.0);
    let mut model = cantilever(hair, n);
    model.gamma = 1e-10;
    let mut dynamics = generated(&model);
    let params = ContactParams::for_hair(hair);
    let press = tooth_at(s, pressing(&params, 5e-4));
    let mut load = TeethContact::new(params, TeethMotion::still(vec![press]).unwrap()).unwrap();
    let q = equilibrium_under_load(&mut *dynamics, &mut load, 0.0, &vec![0.0; 2 * n], 1e-19)
        .expect("equilibrium");
    let mut ida = start(&model, &q, load);
    let up = Capsule {
        a: press.a + Vector3::z() * 2e-3,
        b: press.b + Vector3::z() * 2e-3,
        ..press
    };
    let (mut clamped, mut last_touch) = (false, 0.0);
    let mut released = None;
    frame(
        &mut ida,
        moving(0.0, press, 0.01, up),
        0.01,
        |t, y, contacts| {
            for c in contacts {
                assert!(c.normal_force >= 0.0);
                // Overlapping (every reported contact is), separating fast enough that the
                // damping part outweighs the elastic one: the force is held at zero.
                clamped |= c.normal_force == 0.0 && c.normal_damping < 0.0;
                last_touch = t;
            }
            if contacts.is_empty() && released.is_none() && t > 0.0 {
                released = Some((t, y.to_vec()));
            }
        },
    );
    let (t_free, y_free) = released.expect("the tooth lets go");
    println!("last contact at {last_touch:.3e} s (clamped: {clamped}), apart from {t_free:.3e} s");
    assert!(
        last_touch < t_free,
        "contact again after release at {last_touch}"
    );
    // The clamp acted: unclamped, the damped penalty would have pulled the strand there.
    assert!(clamped);
    // The same state integrated without any load.
    let mut free = StrandProblem::new(generated(&model));
    let yp = free.consistent_yp(t_free, &y_free).unwrap();
    let mut free_ida = Ida::new(free, t_free, &y_free, &yp, &ida_options()).unwrap();
    let mut loaded = start(
        &model,
        &q,
        TeethContact::new(params, moving(0.0, press, 0.01, up)).unwrap(),
    );
    let yp = loaded.problem_mut().consistent_yp(t_free, &y_free).unwrap();
    loaded.reinit(t_free, &y_free, &yp).unwrap();
    let a = free_ida.solve_to(0.01).unwrap().y.to_vec();
    let b = loaded.solve_to(0.01).unwrap().y.to_vec();
    assert_eq!(a, b);
}

#[test]
fn a_tooth_combing_through_a_hanging_strand_never_enters_it() {
    // An H1 strand 10 cm long hanging under gravity (n0 = -z, bending in the y-z plane), a
    // horizontal tooth 9 cm below the root sweeping through it along +y at 0.2 m/s, handed
    // over in 10 ms frames (continuous velocity: IDA goes on across them): it hits the strand,
    // bends it, slides to the tip and lets go. N = 5 keeps the test short: with N = 10 the same
    // pass takes 1e5 steps (docs/contact.md, "Cost").
    let hair = HairType::H1;
    let (n, length, depth, speed) = (5, 0.1, 0.09, 0.2);
    let model = StrandModel::uniform(hair, length, n);
    let params = ContactParams::for_hair(hair);
    let y0 = -(TOOTH + params.strand_radius + 1e-3);
    let tooth = |t: f64| {
        let y = y0 + speed * t;
        Capsule {
            a: Point3::new(-HALF_TOOTH, y, -depth),
            b: Point3::new(HALF_TOOTH, y, -depth),
            radius: TOOTH,
        }
    };
    let still = TeethMotion::still(vec![tooth(0.0)]).unwrap();
    let mut problem =
        StrandProblem::with_load(generated(&model), TeethContact::new(params, still).unwrap());
    let (y, yp) = problem.consistent_start(0.0, &vec![0.0; 4 * n]).unwrap();
    let options = IdaOptions {
        rtol: 1e-6,
        atol: Tolerance::Scalar(1e-8),
        max_steps: Some(200_000),
        ..IdaOptions::default()
    };
    let mut ida = Ida::new(problem, 0.0, &y, &yp, &options).unwrap();
    let (mut deepest, mut largest, mut reached) = (0.0f64, 0.0f64, 0.0f64);
    let (mut touching, mut released) = (0, false);
    for f in 0..30 {
        let (t0, t1) = (f as f64 * 0.01, (f + 1) as f64 * 0.01);
        ida.problem_mut()
            .load
            .set_motion(moving(t0, tooth(t0), t1, tooth(t1)));
        steps_to(&mut ida, t1, |_, _, contacts| {
            for c in contacts {
                deepest = deepest.max(-c.gap);
                largest = largest.max(c.normal_force);
                reached = reached.max(c.s);
            }
            touching += usize::from(!contacts.is_empty());
            released = touching > 0 && contacts.is_empty();
        });
    }
    let steps = ida.stats().unwrap().steps;
    println!(
        "deepest penetration {deepest:.3e} m = {:.2e} of the strand radius, largest normal force \
         {largest:.3e} N, contact reached s = {reached:.4} m, {touching} of {steps} steps in contact",
        deepest / params.strand_radius
    );
    assert!(touching > 0, "the tooth met the strand");
    assert!(
        released && reached > 0.099,
        "it combed through to the tip: {reached}"
    );
    // Measured: 2.0e-3 of the radius, at first touch (the damped penalty takes up the strand's
    // momentum, m v = 1e-8 N s, over microseconds; the force peaks at c v = 3 cN).
    assert!(deepest < 0.05 * params.strand_radius, "{deepest}");
}

#[test]
fn bad_teeth_are_typed_errors() {
    let good = tooth_at(0.01, 0.001);
    let mut nan = good;
    nan.b.x = f64::NAN;
    let mut negative = good;
    negative.radius = -1e-3;
    let mut wider = good;
    wider.radius = 2.0 * TOOTH;
    let cases: Vec<(Result<TeethMotion, ContactError>, &str)> = vec![
        (
            TeethMotion::new(0.0, vec![good], 1e-3, vec![nan]),
            "tooth 0 axis end b at t1",
        ),
        (
            TeethMotion::still(vec![good, negative]),
            "tooth 1 at rest: radius -0.001 m",
        ),
        (
            TeethMotion::new(1e-3, vec![good], 1e-3, vec![good]),
            "t1 > t0",
        ),
        (
            TeethMotion::new(f64::NAN, vec![good], 1e-3, vec![good]),
            "t0 = NaN",
        ),
        (
            TeethMotion::new(0.0, vec![good], 1e-3, vec![]),
            "starts with 1 teeth and ends with 0",
        ),
        (
            TeethMotion::new(0.0, vec![good], 1e-3, vec![wider]),
            "teeth are rigid",
        ),
    ];
    for (result, message) in cases {
        let err = result.expect_err(message);
        assert!(err.to_string().contains(message), "{err} lacks `{message}`");
    }
    let pose = Isometry3::identity();
    let mut bad = pose;
    bad.translation.vector.y = f64::INFINITY;
    let err = TeethMotion::from_brush(&Brush::default(), 0.0, &pose, 1e-3, &bad).unwrap_err();
    assert!(err.to_string().contains("tool pose at t1"), "{err}");
    let mut params = ContactParams::for_hair(HairType::H1);
    params.normal.stiffness = -1.0;
    let err = TeethContact::new(params, TeethMotion::still(vec![good]).unwrap()).unwrap_err();
    assert!(
        matches!(
            err,
            ContactError::Parameter {
                name: "stiffness",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn brush_teeth_move_linearly_over_a_frame() {
    // Reference: the brush's own placement of its teeth at both poses.
    let brush = Brush::default();
    let pose0 = Isometry3::from_parts(
        Translation3::new(0.01, 0.0, -0.02),
        UnitQuaternion::identity(),
    );
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.02);
    let pose1 = Isometry3::from_parts(Translation3::new(0.012, 0.001, -0.02), rot);
    let motion = TeethMotion::from_brush(&brush, 0.1, &pose0, 0.105, &pose1).unwrap();
    assert_eq!(motion.len(), brush.teeth.len());
    for (k, (c0, c1)) in brush
        .teeth_at(&pose0)
        .zip(brush.teeth_at(&pose1))
        .enumerate()
    {
        let (at0, at1, mid) = (
            motion.tooth(k, 0.1),
            motion.tooth(k, 0.105),
            motion.tooth(k, 0.1025),
        );
        assert!((at0.a - c0.a.coords).norm() < 1e-15 && (at1.b - c1.b.coords).norm() < 1e-15);
        assert!((mid.a - (c0.a.coords + c1.a.coords) / 2.0).norm() < 1e-15);
        assert!((at0.va - (c1.a - c0.a) / 0.005).norm() < 1e-9);
        assert_eq!(at0.radius, c0.radius);
    }
}

/// A contact reused along a moving strand and moving teeth (its teeth's distances kept at a
/// reference state, far teeth skipped while they provably stay out of reach) finds at every
/// state exactly the contacts a fresh contact finds. Eight teeth around the curly strand, 0.1
/// to 0.8 mm out of reach. First the teeth stand still while the strand swings about its root
/// (the first segment bending on by 0.014 1/m per state, 3,000 states, the reference kept over
/// two or three); then the strand stands still while the teeth close in by 1.5 times their
/// distance over 400 states (set anew with `set_motion`). It fails when the cull ignores the
/// teeth's travel since the reference (checked by hand). Ignoring the strand's motion goes
/// unnoticed here (the reference's own slack, up to half the 0.25 mm spacing, covers what the
/// strand moves within one reference); `kinematics::motion_bounds` itself is checked in
/// `tests/scalp_contact.rs`.
#[test]
fn a_contact_reused_along_moving_teeth_finds_what_a_fresh_one_finds() {
    let h = helix(8);
    let params = ContactParams::for_hair(HairType::H1);
    let duration = 0.02;
    let (mut start, mut end) = (Vec::new(), Vec::new());
    for k in 0..8 {
        let angle = k as f64 * std::f64::consts::FRAC_PI_4;
        let side = Vector3::z() * angle.cos() + h.axis.cross(&Vector3::z()) * angle.sin();
        let away = 1e-4 * (k as f64 + 1.0);
        start.push(h.tooth(side, -away, params.strand_radius));
        end.push(h.tooth(side, 0.5 * away, params.strand_radius));
    }
    let still = TeethMotion::still(start.clone()).unwrap();
    let closing = TeethMotion::new(0.0, start, duration, end).unwrap();
    let mut reused = TeethContact::new(params, still.clone()).unwrap();
    let mut dynamics = generated(&h.model);
    let key = |c: &ContactPoint| (c.tooth, c.s.to_bits());
    let mut check = |reused: &mut TeethContact, motion: &TeethMotion, t: f64, q: &[f64]| {
        let y = at_rest(q);
        let found: Vec<_> = reused
            .evaluate(t, &y, &mut *dynamics)
            .iter()
            .map(key)
            .collect();
        let mut fresh = TeethContact::new(params, motion.clone()).unwrap();
        let expected: Vec<_> = fresh
            .evaluate(t, &y, &mut *dynamics)
            .iter()
            .map(key)
            .collect();
        assert_eq!(found, expected, "at t = {t}");
        found.len()
    };
    let (mut moving_strand, mut moving_teeth) = (0, 0);
    let states = 3000;
    let mut q = h.q.clone();
    for i in 0..=states {
        // The first segment bends on: everything beyond it swings about the root.
        q = h.q.clone();
        q[1] += 0.014 * i as f64;
        moving_strand += check(&mut reused, &still, 0.0, &q);
    }
    reused.set_motion(closing.clone());
    for i in 0..=400 {
        moving_teeth += check(&mut reused, &closing, duration * i as f64 / 400.0, &q);
    }
    // Not vacuous: contacts appear in both phases (measured: see the print).
    assert!(
        moving_strand > 0 && moving_teeth > 0,
        "{moving_strand} {moving_teeth}"
    );
    println!("reused teeth contact agrees: {moving_strand} contacts while the strand moves, {moving_teeth} while the teeth move");
}
