//! A head in the haptic loop's simulation (`SimConfig::head`): a small head of guides settles
//! onto its scalp, a comb stroke runs through it down the back of the head under the contact
//! law, and afterwards no guide is inside the head (checked on a dense polyline of every
//! guide, not on the contact's own samples).

use hairhandle::haptics::{Brush, Capsule};
use hairhandle::head::{Ellipsoid, GuideSpec, Head, Region, Style};
use hairhandle::interaction::{
    settle_on_scalp, triple_buffer, ContactCommand, ControlState, ForceLaw, LodConfig, SimConfig,
    SimLoop, ToolState, WispConfig,
};
use hairhandle::loads::{ContactParams, ScalpContact};
use hairhandle::model::kinematics::polyline;
use hairhandle::model::{HairType, ModelKind};
use nalgebra::{Point3, UnitQuaternion, Vector3};

const FRAME: f64 = 2e-3;

/// One tooth along y, 8 cm long (half the head's breadth), 0.75 mm in radius.
fn comb() -> Brush {
    Brush {
        handle: Capsule {
            a: Point3::new(0.0, 0.0, 1.0),
            b: Point3::new(0.0, 0.0, 1.1),
            radius: 0.001,
        },
        teeth: vec![Capsule {
            a: Point3::new(0.0, -0.04, 0.0),
            b: Point3::new(0.0, 0.04, 0.0),
            radius: 0.00075,
        }],
    }
}

fn command(hair: HairType, seq: u64, t: f64, x: Vector3<f64>, v: Vector3<f64>) -> ContactCommand {
    ContactCommand {
        seq,
        time: t,
        tool: ToolState {
            position: Point3::from(x),
            velocity: v,
        },
        contact: None,
        controls: ControlState::new(hair),
    }
}

/// The deepest penetration of any guide's tube into the scalp, in strand radii, over 20 points
/// per segment from each guide's first contact sample to its tip.
fn deepest(sim: &SimLoop, head: &Head, params: &ContactParams, guides: usize) -> f64 {
    let per = 20;
    (0..guides)
        .map(|i| {
            let model = sim.strand_model(i).unwrap();
            let first = ScalpContact::new(*params, head.scalp, model)
                .unwrap()
                .samples()[0];
            let (q, _) = sim.strand_state(i).unwrap();
            let l = model.length() / model.segments() as f64;
            polyline(model, q, per)
                .iter()
                .enumerate()
                .filter(|(k, _)| *k as f64 * l / per as f64 >= first)
                .map(|(_, p)| {
                    let gap = head.scalp.probe(p).unwrap().distance - params.strand_radius;
                    -gap / params.strand_radius
                })
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn a_comb_stroke_through_a_small_head_leaves_no_guide_inside_it() {
    let hair = HairType::GA1;
    let head = Head {
        scalp: Ellipsoid::head(),
        region: Region::default(),
        spec: GuideSpec {
            count: 12,
            length: (0.05, 0.07),
            segments: 5,
            hair,
            style: Style::Straight,
            tilt: 70f64.to_radians(),
        },
        model: ModelKind::SuperHelix2,
    };
    // Stroke down the meridian of a guide rooted 35 to 70 degrees from the crown, from 10
    // degrees above its root to 40 below, the tooth across the meridian (along the azimuth).
    let (theta_root, phi) = head
        .guides()
        .unwrap()
        .iter()
        .map(|m| {
            let u = (m.root - head.scalp.centre).component_div(&head.scalp.radii);
            (u.z.clamp(-1.0, 1.0).acos(), u.y.atan2(u.x))
        })
        .find(|(t, _)| (35f64.to_radians()..70f64.to_radians()).contains(t))
        .expect("a guide in the band");
    let orientation =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi - std::f64::consts::PI);
    let config = SimConfig {
        wisp: WispConfig {
            fibres: 100.0,
            ..WispConfig::default()
        },
        hair,
        law: ForceLaw::Contact,
        brush: comb(),
        brush_orientation: orientation,
        head: Some(head),
        ..SimConfig::default()
    };
    let (_tx, rx) = triple_buffer(ContactCommand::initial(hair));
    let mut sim = SimLoop::new(config, rx, Vec::new(), 0.0).expect("simulation");
    let guides = head.spec.count;
    let params = ContactParams::for_hair(hair);
    // The guide lies in its meridian plane, rising off the scalp from its root at its tilt.
    // The tooth, across that plane, comes down along the normal 15 degrees below the root from
    // 25 mm to 1 mm off the scalp (its surface 0.25 mm above it), pressing the guide onto the
    // scalp, then combs down the meridian to 45 degrees below the root and leaves.
    let scalp = head.scalp;
    let above = |theta: f64, height: f64| {
        let on = scalp.point(theta, phi);
        on + scalp.normal(&on) * height
    };
    let far = Vector3::new(-0.5, 0.0, 0.5);
    let (settle, press, stroke, after) = (100u64, 100u64, 150u64, 50u64);
    let below = |deg: f64| theta_root + deg.to_radians();
    let path = |k: u64| -> Vector3<f64> {
        if k <= settle {
            far
        } else if k <= settle + press {
            let u = (k - settle) as f64 / press as f64;
            above(below(15.0), 0.025 + (0.001 - 0.025) * u)
        } else if k <= settle + press + stroke {
            let u = (k - settle - press) as f64 / stroke as f64;
            above(below(15.0 + 30.0 * u), 0.001)
        } else {
            far
        }
    };
    let mut touched = 0;
    let mut during = f64::NEG_INFINITY;
    let mut largest: f64 = 0.0;
    for k in 1..=settle + press + stroke + after {
        let t = k as f64 * FRAME;
        let x = path(k);
        let v = (x - path(k - 1)) / FRAME;
        let report = sim.step_with(&command(hair, k, t, x, v), &mut || t);
        assert!(!report.failed, "frame {k}: {:?}", sim.frame().fault);
        if let Some(r) = sim.frame().reaction {
            touched += 1;
            largest = largest.max(r.force.norm());
        }
        if k > settle && k <= settle + press + stroke && k % 5 == 0 {
            during = during.max(deepest(&sim, &head, &params, guides));
        }
        if k == settle {
            println!(
                "settled for {} s: deepest {:.3e} r",
                t,
                deepest(&sim, &head, &params, guides)
            );
        }
    }
    let depth = deepest(&sim, &head, &params, guides);
    let steps = sim.frame().counters.ida_steps;
    println!(
        "after the stroke: the comb touched guides in {touched} of {} frames, largest \
         reaction {largest:.3e} N; deepest tube penetration {during:.3e} strand radii while \
         the comb pressed (every 5th frame), {depth:.3e} after; \
         {steps} IDA steps",
        press + stroke
    );
    // Measured 131 of 250 frames.
    assert!(
        touched > 50,
        "the comb went through the hair: {touched} frames"
    );
    // Measured 2.6e-2 r while the comb pressed a guide onto the scalp, none touching after
    // (the guides spring back off it). Between samples the tube dips by at most 0.1 r on the
    // rest shape, at a sample it sinks by the penalty's deflection under the comb's push (nm to
    // a few 100 nm): asserted 0.15 r.
    assert!(depth < 0.15 && during < 0.15, "{depth} {during}");
}

/// The loop built from a head scene (what the demo calls): the scene's guides, hair type,
/// model and fibres; each guide starts at rest on the scalp where the statics solve converges
/// ([`settle_on_scalp`]) and sleeps, the others at their rest shape, awake.
#[test]
fn the_loop_takes_a_head_from_a_scene() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/heads/small.toml"
    );
    let scene = hairhandle::scene::Scene::load(std::path::Path::new(path)).unwrap();
    let head = scene.head.as_ref().unwrap();
    let config = SimConfig::default().with_head(head);
    assert_eq!(config.wisp.fibres, head.fibres);
    assert_eq!(config.hair, head.head.spec.hair);
    let (_tx, rx) = triple_buffer(ContactCommand::initial(config.hair));
    let params = ContactParams::for_hair(config.hair);
    let kind = config.solver;
    let sim = SimLoop::new(config, rx, Vec::new(), 0.0).expect("simulation");
    assert_eq!(sim.frame().strands.len(), scene.strands.len());
    let mut settled = 0;
    for (i, (model, q0)) in scene.strands.iter().enumerate() {
        assert_eq!(sim.strand_model(i).unwrap().root, model.root);
        // The loop's own model (the scene's plus the wisp's rotational inertia, which selects
        // other kernels: Newton's convergence near its tolerance can differ at rounding level).
        let at_rest = settle_on_scalp(sim.strand_model(i).unwrap(), head.head.scalp, params, kind);
        settled += usize::from(at_rest.is_some());
        assert_eq!(sim.is_awake(i), at_rest.is_none(), "guide {i}");
        assert_eq!(
            sim.strand_state(i).unwrap().0,
            &at_rest.unwrap_or(q0.clone())[..]
        );
    }
    println!("{settled} of {} guides start at rest", scene.strands.len());
    assert_eq!(settled, scene.strands.len(), "every guide starts at rest");
}

/// Every guide starts at rest on the scalp, at an equilibrium of the dynamics with the scalp
/// contact: simulated (every strand awake), none moves.
#[test]
fn guides_settled_on_the_scalp_stay_put() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/heads/small.toml"
    );
    let scene = hairhandle::scene::Scene::load(std::path::Path::new(path)).unwrap();
    let head = scene.head.as_ref().unwrap();
    let config = SimConfig {
        lod: LodConfig {
            everything: true,
            ..LodConfig::default()
        },
        ..SimConfig::default().with_head(head)
    };
    let params = ContactParams::for_hair(config.hair);
    let kind = config.solver;
    let hair = config.hair;
    let (_tx, rx) = triple_buffer(ContactCommand::initial(hair));
    let mut sim = SimLoop::new(config, rx, Vec::new(), 0.0).expect("simulation");
    let settled: Vec<bool> = (0..scene.strands.len())
        .map(|i| {
            settle_on_scalp(sim.strand_model(i).unwrap(), head.head.scalp, params, kind).is_some()
        })
        .collect();
    // Every guide settles (before the energy descent of `rest_on_scalp`, 7 of these 10 did).
    assert!(
        settled.iter().all(|&s| s),
        "every guide settles: {settled:?}"
    );
    let start: Vec<Vec<Point3<f64>>> = sim
        .frame()
        .strands
        .iter()
        .map(|s| s.points.clone())
        .collect();
    // 50 ms with the tool far away.
    let far = Vector3::new(1.0, 1.0, 1.0);
    for k in 1..=25u64 {
        let t = k as f64 * FRAME;
        sim.step_with(&command(hair, k, t, far, Vector3::zeros()), &mut || t);
    }
    assert_eq!(sim.frame().failures, 0);
    let moved = sim
        .frame()
        .strands
        .iter()
        .zip(&start)
        .zip(&settled)
        .filter(|(_, &s)| s)
        .flat_map(|((now, then), _)| now.points.iter().zip(then).map(|(a, b)| (a - b).norm()))
        .fold(0.0, f64::max);
    println!("settled guides moved at most {moved:.3e} m in 50 ms");
    // An equilibrium to a residual of 1e-9 EI moves a 15 cm guide by about that over its
    // stiffness (far below a micrometre): measured 5.4e-14 m over all 10 guides (IDA's own error at
    // rtol 1e-4 on a state at rest). Bound 100 times that: 5 pm.
    assert!(moved < 5e-12, "{moved} m");
}
