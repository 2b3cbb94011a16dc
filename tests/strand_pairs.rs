//! The broad phase between strands (`hairhandle::loads::broad_phase`, `neighbours`): the grid's
//! pair list against the O(n^2) list on random chords and on grown heads, a chord exactly at
//! the reach boundary, the listed pairs as exactly those the worst motion within the travel
//! bounds brings into touch, and the samples' geometry and velocities against the kinematics.

use hairhandle::head::{grow, Ellipsoid, GuideSpec, Region, Style};
use hairhandle::loads::broad_phase::{closest_points, segment_distance, travel_overrun};
use hairhandle::loads::neighbours::sample_strand;
use hairhandle::loads::{
    chord_pairs, neighbour_teeth, ChordId, ChordPair, ContactError, Extrapolation, Reach,
    StrandSamples,
};
use hairhandle::model::kinematics::centreline;
use hairhandle::model::{HairType, StrandModel};
use nalgebra::Vector3;

mod common;
use common::Rng;

/// A random vector with components uniform in [-scale, scale).
fn vector(rng: &mut Rng, scale: f64) -> Vector3<f64> {
    Vector3::new(rng.sym(scale), rng.sym(scale), rng.sym(scale))
}

/// Every pair of chords of different strands that `reach` keeps, by testing them all.
fn brute_force(strands: &[StrandSamples], reach: &Reach) -> Vec<ChordPair> {
    let ids: Vec<ChordId> = strands
        .iter()
        .enumerate()
        .flat_map(|(strand, s)| (0..s.chords()).map(move |chord| ChordId { strand, chord }))
        .collect();
    let mut pairs = Vec::new();
    for (i, &a) in ids.iter().enumerate() {
        for &b in &ids[i + 1..] {
            if a.strand != b.strand && reach.within(strands, a, b) {
                pairs.push(ChordPair { a, b });
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// Random polylines in a 2 cm box: random walks of 2 mm steps with random velocities up to
/// `speed` (m/s).
fn random_strands(rng: &mut Rng, count: usize, speed: f64) -> Vec<StrandSamples> {
    (0..count)
        .map(|i| {
            let n = 2 + (rng.next() * 10.0) as usize;
            let mut p = vector(rng, 0.01);
            let (mut s, mut arclength, mut points, mut velocities) = (0.0, vec![], vec![], vec![]);
            for _ in 0..n {
                points.push(p);
                arclength.push(s);
                velocities.push(vector(rng, speed));
                let step = vector(rng, 1e-3);
                // The arc is up to 5 % longer than its chord: a deviation of up to 0.16 l.
                s += step.norm() * (1.0 + 0.05 * rng.next());
                p += step;
            }
            StrandSamples::new(i, arclength, points, velocities).unwrap()
        })
        .collect()
}

#[test]
fn grid_pairs_equal_brute_force_on_random_chords() {
    let mut rng = Rng(11);
    let r = 4.6e-5;
    let mut total = 0;
    // Still strands, frame-sized motion, and speeds whose boxes exceed the grid's per-box
    // cell limit (tested against every chord).
    for (speed, slack) in [(0.0, 0.0), (0.05, 1e-4), (0.5, 1e-3), (20.0, 0.0)] {
        for count in [2, 30, 150] {
            let strands = random_strands(&mut rng, count, speed);
            let reach = Reach {
                strand_radius: r,
                duration: 0.01,
                slack,
            };
            let grid = chord_pairs(&strands, &reach).unwrap();
            let reference = brute_force(&strands, &reach);
            println!(
                "speed {speed} m/s, slack {slack} m, {count} strands: {} pairs",
                grid.len()
            );
            assert_eq!(
                grid, reference,
                "speed {speed}, slack {slack}, {count} strands"
            );
            total += grid.len();
        }
    }
    // Not a vacuous comparison: measured 1e4 pairs in all.
    assert!(total > 1000, "{total} pairs");
}

/// `count` grown guides of `style` at their rest shape, sampled to the radius r (coarser than
/// the default 0.1 r, so that the O(n^2) reference stays quick), moving with a
/// rigid rotation about the head's vertical axis at `spin` rad/s (the samples' velocities
/// then differ from strand to strand, as a swinging head of hair's do).
fn grown_samples(count: usize, style: Style, spin: f64) -> Vec<StrandSamples> {
    let spec = GuideSpec {
        count,
        length: (0.1, 0.2),
        segments: 10,
        hair: HairType::GA1,
        style,
        tilt: 40f64.to_radians(),
    };
    let guides = grow(&Ellipsoid::head(), &Region::default(), &spec).unwrap();
    let r = 0.5e-6 * HairType::GA1.row().diameter_um;
    guides
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let zero = vec![0.0; g.dofs()];
            let s = sample_strand(i, g, &g.rest, &zero, r).unwrap();
            let w = Vector3::z() * spin;
            let v = s.points().iter().map(|p| w.cross(p)).collect();
            StrandSamples::new(i, s.arclength().to_vec(), s.points().to_vec(), v).unwrap()
        })
        .collect()
}

#[test]
fn grid_pairs_equal_brute_force_on_grown_heads() {
    let r = 0.5e-6 * HairType::GA1.row().diameter_um;
    let curly = Style::Curly {
        radius: 0.01,
        pitch: 0.03,
    };
    let wavy = Style::Wavy {
        amplitude: 30.0,
        wavelength: 0.05,
    };
    for (count, style) in [
        (50, curly),
        (100, curly),
        (300, wavy),
        (300, Style::Straight),
    ] {
        let strands = grown_samples(count, style, 2.0);
        // A 20 ms frame with 5 mm of slack: neighbours well apart still pair.
        let reach = Reach {
            strand_radius: r,
            duration: 0.02,
            slack: 5e-3,
        };
        let grid = chord_pairs(&strands, &reach).unwrap();
        let reference = brute_force(&strands, &reach);
        let chords: usize = strands.iter().map(StrandSamples::chords).sum();
        println!(
            "{count} guides {style:?}: {chords} chords, {} pairs",
            grid.len()
        );
        assert_eq!(grid, reference, "{count} guides, {style:?}");
        // Measured: hundreds to thousands of pairs on these heads.
        assert!(!grid.is_empty());
    }
}

#[test]
fn a_chord_exactly_at_the_reach_is_a_pair_and_one_beyond_is_not() {
    // Dyadic values, so that the reach and the distance are exact: chords along x and along
    // y crossing above each other, straight (deviation 0: arclength = chord length), still.
    let r = 2f64.powi(-14);
    let reach = Reach {
        strand_radius: r,
        duration: 2f64.powi(-6),
        slack: 2f64.powi(-12),
    };
    let at = |h: f64| {
        let lower = StrandSamples::new(
            0,
            vec![0.0, 0.5],
            vec![Vector3::new(-0.25, 0.0, 0.0), Vector3::new(0.25, 0.0, 0.0)],
            vec![Vector3::zeros(); 2],
        )
        .unwrap();
        // The upper chord moves at 2^-4 m/s: travel 2^-10 m.
        let v = Vector3::new(0.0, 0.0, 2f64.powi(-4));
        let upper = StrandSamples::new(
            1,
            vec![0.0, 0.5],
            vec![Vector3::new(0.0, -0.25, h), Vector3::new(0.0, 0.25, h)],
            vec![v; 2],
        )
        .unwrap();
        vec![lower, upper]
    };
    // 2 r + (slack) + (slack + speed dt).
    let boundary = 2.0 * r + reach.slack + (reach.slack + 2f64.powi(-10));
    let pair = ChordPair {
        a: ChordId {
            strand: 0,
            chord: 0,
        },
        b: ChordId {
            strand: 1,
            chord: 0,
        },
    };
    let strands = at(boundary);
    assert_eq!(
        segment_distance(
            &strands[0].points()[0],
            &strands[0].points()[1],
            &strands[1].points()[0],
            &strands[1].points()[1]
        ),
        boundary
    );
    assert_eq!(chord_pairs(&strands, &reach).unwrap(), vec![pair]);
    let beyond = at(boundary.next_up());
    assert!(!reach.within(&beyond, pair.a, pair.b));
    assert_eq!(chord_pairs(&beyond, &reach).unwrap(), vec![]);
}

#[test]
fn listed_pairs_are_those_that_can_touch_within_the_travel_bounds() {
    // Straight chords (deviation 0). The worst motion of a pair within the bounds translates
    // each chord by its travel bound T towards the other, along the line of their closest
    // points, which brings them exactly T_a + T_b closer, or into contact if they are
    // nearer (the distance between convex sets changes by the translation along the
    // separating direction). Under it, no unlisted pair
    // touches (distance > 2 r) and every listed pair does (<= 2 r, to rounding); any other
    // motion within the bounds brings a pair less close.
    let mut rng = Rng(5);
    let r = 4.6e-5;
    let reach = Reach {
        strand_radius: r,
        duration: 0.01,
        slack: 2e-4,
    };
    let (mut listed_count, mut closest_unlisted) = (0, f64::INFINITY);
    for _ in 0..10 {
        let strands: Vec<StrandSamples> = random_strands(&mut rng, 40, 0.05)
            .into_iter()
            .enumerate()
            .map(|(i, s)| {
                let mut arc = vec![0.0];
                for p in s.points().windows(2) {
                    arc.push(arc[arc.len() - 1] + (p[1] - p[0]).norm());
                }
                StrandSamples::new(i, arc, s.points().to_vec(), s.velocities().to_vec()).unwrap()
            })
            .collect();
        let listed = chord_pairs(&strands, &reach).unwrap();
        listed_count += listed.len();
        for (a, sa) in strands.iter().enumerate() {
            for (b, sb) in strands.iter().enumerate().skip(a + 1) {
                for i in 0..sa.chords() {
                    for j in 0..sb.chords() {
                        let pair = ChordPair {
                            a: ChordId {
                                strand: a,
                                chord: i,
                            },
                            b: ChordId {
                                strand: b,
                                chord: j,
                            },
                        };
                        let ((a0, a1), (b0, b1)) = (sa.chord(i), sb.chord(j));
                        let (p, q) = closest_points(&a0, &a1, &b0, &b1);
                        let u = (q - p).normalize();
                        let (ta, tb) = (reach.travel(sa, i), reach.travel(sb, j));
                        // No farther than to meet (past that they would separate again).
                        let meet = ((q - p).norm() / (ta + tb)).min(1.0);
                        let (ta, tb) = (ta * meet, tb * meet);
                        let d = segment_distance(
                            &(a0 + u * ta),
                            &(a1 + u * ta),
                            &(b0 - u * tb),
                            &(b1 - u * tb),
                        );
                        if listed.binary_search(&pair).is_ok() {
                            // Rounding of the translated coordinates: ~1e-18 m.
                            assert!(d <= 2.0 * r + 1e-15, "{pair:?}: {d} m, listed");
                        } else {
                            closest_unlisted = closest_unlisted.min(d - 2.0 * r);
                            assert!(d > 2.0 * r, "{pair:?}: {d} m, not listed");
                        }
                    }
                }
            }
        }
    }
    println!("{listed_count} listed; closest unlisted approach 2 r + {closest_unlisted:.2e} m");
    assert!(listed_count > 100);
}

/// Guides of `style` with a bent, moving state: the rest curvatures plus a random offset, and
/// random rates.
fn moving_guides(style: Style) -> Vec<(StrandModel, Vec<f64>, Vec<f64>)> {
    let spec = GuideSpec {
        count: 6,
        length: (0.1, 0.2),
        segments: 10,
        hair: HairType::H1,
        style,
        tilt: 30f64.to_radians(),
    };
    let mut rng = Rng(3);
    grow(&Ellipsoid::head(), &Region::default(), &spec)
        .unwrap()
        .into_iter()
        .map(|g| {
            let q = g.rest.iter().map(|k| k + 20.0 * rng.next()).collect();
            let v = (0..g.dofs()).map(|_| 100.0 * (rng.next() - 0.5)).collect();
            (g, q, v)
        })
        .collect()
}

#[test]
fn samples_follow_the_centreline_within_the_sagitta_with_its_velocities() {
    let sagitta = 4.6e-6;
    let curly = Style::Curly {
        radius: 0.005,
        pitch: 0.02,
    };
    for (i, (g, q, v)) in moving_guides(curly).into_iter().enumerate() {
        let s = sample_strand(i, &g, &q, &v, sagitta).unwrap();
        let mut worst: f64 = 0.0;
        for j in 0..s.chords() {
            let (a, b) = s.chord(j);
            let (s0, s1) = (s.arclength()[j], s.arclength()[j + 1]);
            // The sample points are the centreline's (the same kinematics: to rounding).
            assert!((centreline(&g, &q, s0).0 - a).norm() < 1e-15);
            for k in 1..20 {
                let p = centreline(&g, &q, s0 + (s1 - s0) * k as f64 / 20.0).0;
                let off = segment_distance(&p, &p, &a, &b);
                worst = worst.max(off);
                // Within the chord's bound, and within the asked sagitta (rounding: 1e-15 m).
                assert!(off <= s.deviation(j) + 1e-15, "chord {j}: {off} m");
                assert!(off <= sagitta + 1e-15, "chord {j}: {off} m");
            }
        }
        // Velocities against central differences of the points along v (h = 1e-7 s: the
        // quotient's error is ~ |a| h^2 ~ 1e-12 m/s; asserted 1e-7 of the speed scale).
        let h = 1e-7;
        let shift =
            |sign: f64| -> Vec<f64> { q.iter().zip(&v).map(|(x, d)| x + sign * h * d).collect() };
        let (qp, qm) = (shift(1.0), shift(-1.0));
        let scale = s.velocities().iter().map(|x| x.norm()).fold(0.0, f64::max);
        for (j, &sj) in s.arclength().iter().enumerate() {
            let fd = (centreline(&g, &qp, sj).0 - centreline(&g, &qm, sj).0) / (2.0 * h);
            let err = (fd - s.velocities()[j]).norm() / scale;
            assert!(err < 1e-7, "strand {i} sample {j}: {err:.2e}");
        }
        println!(
            "strand {i}: {} chords, largest offset {worst:.2e} m, speed scale {scale:.3} m/s",
            s.chords()
        );
    }
}

#[test]
fn neighbours_get_each_others_chords_extrapolated() {
    // Two crossing chords 0.15 mm apart (reach 2 r + 0.1 mm: the upper one moves down at
    // 1 cm/s for 10 ms) and a third strand far away.
    let r = 4.6e-5;
    let strand = |i: usize, a: Vector3<f64>, b: Vector3<f64>, v: Vector3<f64>| {
        let l = (b - a).norm();
        StrandSamples::new(i, vec![0.0, l], vec![a, b], vec![v; 2]).unwrap()
    };
    let v = Vector3::new(0.0, 0.0, -0.01);
    let strands = vec![
        strand(
            0,
            Vector3::new(-0.01, 0.0, 0.0),
            Vector3::new(0.01, 0.0, 0.0),
            Vector3::zeros(),
        ),
        strand(
            1,
            Vector3::new(0.0, -0.01, 1.5e-4),
            Vector3::new(0.0, 0.01, 1.5e-4),
            v,
        ),
        strand(
            2,
            Vector3::new(0.0, 0.05, 0.0),
            Vector3::new(0.0, 0.07, 0.0),
            Vector3::zeros(),
        ),
    ];
    let reach = Reach {
        strand_radius: r,
        duration: 0.01,
        slack: 0.0,
    };
    let pairs = chord_pairs(&strands, &reach).unwrap();
    assert_eq!(pairs.len(), 1);
    let teeth = neighbour_teeth(&strands, &pairs, r, (0.1, 0.11), Extrapolation::Linear).unwrap();
    assert_eq!(
        teeth[0].chords,
        vec![ChordId {
            strand: 1,
            chord: 0
        }]
    );
    assert_eq!(
        teeth[1].chords,
        vec![ChordId {
            strand: 0,
            chord: 0
        }]
    );
    assert!(teeth[2].chords.is_empty() && teeth[2].motion.is_empty());
    // Strand 0's tooth is strand 1's chord, moving at its velocity, of the strand radius.
    let tooth = teeth[0].motion.tooth(0, 0.105);
    assert_eq!(tooth.radius, r);
    assert!((tooth.a - (Vector3::new(0.0, -0.01, 1.5e-4) + v * 0.005)).norm() < 1e-15);
    assert!((tooth.va - v).norm() < 1e-15);
    // A pair naming a chord the samples do not have is refused by strand.
    let bad = [ChordPair {
        a: ChordId {
            strand: 0,
            chord: 0,
        },
        b: ChordId {
            strand: 1,
            chord: 3,
        },
    }];
    assert!(matches!(
        neighbour_teeth(&strands, &bad, r, (0.1, 0.11), Extrapolation::Linear),
        Err(ContactError::Samples { strand: 1, .. })
    ));
    // The travel check: a sample that moved farther than its bound shows as an overrun.
    let mut after = strands.clone();
    let moved = strands[1].points()[0] + Vector3::new(0.0, 0.0, -1.5e-4);
    after[1] = StrandSamples::new(
        1,
        strands[1].arclength().to_vec(),
        vec![moved, strands[1].points()[1] + v * 0.01],
        strands[1].velocities().to_vec(),
    )
    .unwrap();
    let overrun = travel_overrun(&strands, &after, &reach).unwrap();
    // Moved 1.5e-4 m against a bound of 1e-4 m (0.01 m/s for 10 ms).
    assert!((overrun - 5e-5).abs() < 1e-15, "{overrun}");
}

#[test]
fn bad_samples_and_reaches_are_refused_by_name() {
    let p = vec![Vector3::zeros(), Vector3::x()];
    let v = vec![Vector3::zeros(); 2];
    let err = StrandSamples::new(4, vec![0.0, 1.0], vec![Vector3::zeros()], v.clone());
    assert!(matches!(err, Err(ContactError::Samples { strand: 4, .. })));
    let err = StrandSamples::new(2, vec![0.0, 0.0], p.clone(), v.clone()).unwrap_err();
    assert!(err.to_string().contains("strand 2") && err.to_string().contains("sample 1"));
    let nan = vec![Vector3::zeros(), Vector3::new(f64::NAN, 0.0, 0.0)];
    let err = StrandSamples::new(0, vec![0.0, 1.0], nan, v.clone()).unwrap_err();
    assert!(err.to_string().contains("non-finite"), "{err}");
    let ok = vec![StrandSamples::new(0, vec![0.0, 1.0], p, v).unwrap()];
    for (name, reach) in [
        (
            "strand_radius",
            Reach {
                strand_radius: -1.0,
                duration: 0.01,
                slack: 0.0,
            },
        ),
        (
            "duration",
            Reach {
                strand_radius: 1e-5,
                duration: f64::NAN,
                slack: 0.0,
            },
        ),
        (
            "slack",
            Reach {
                strand_radius: 1e-5,
                duration: 0.01,
                slack: f64::INFINITY,
            },
        ),
    ] {
        let err = chord_pairs(&ok, &reach).unwrap_err();
        assert!(
            matches!(err, ContactError::Parameter { name: n, .. } if n == name),
            "{err}"
        );
    }
    let g = StrandModel::uniform(HairType::H1, 0.1, 5);
    let err = sample_strand(3, &g, &g.rest, &[0.0; 3], 1e-6).unwrap_err();
    assert!(matches!(err, ContactError::Samples { strand: 3, .. }));
    let err = sample_strand(3, &g, &g.rest, &g.rest, 0.0).unwrap_err();
    assert!(matches!(
        err,
        ContactError::Parameter {
            name: "sagitta",
            ..
        }
    ));
}

#[test]
fn joined_teeth_are_the_parts_teeth_with_their_bodies_apart() {
    use hairhandle::haptics::Capsule;
    use hairhandle::loads::TeethMotion;
    use nalgebra::Point3;
    let capsule = |x: f64, radius: f64| Capsule {
        a: Point3::new(x, 0.0, 0.0),
        b: Point3::new(x, 0.01, 0.0),
        radius,
    };
    let brush = TeethMotion::still(vec![capsule(0.0, 7.5e-4), capsule(0.01, 7.5e-4)]).unwrap();
    let moved = vec![capsule(0.021, 4e-5), capsule(0.031, 4e-5)];
    let chords = TeethMotion::new(
        0.1,
        vec![capsule(0.02, 4e-5), capsule(0.03, 4e-5)],
        0.11,
        moved,
    )
    .unwrap()
    .grouped(vec![3, 3])
    .unwrap();
    let joined = brush.join(&chords).unwrap();
    assert_eq!(joined.len(), 4);
    assert_eq!(joined.frame(), (0.1, 0.11));
    for t in [0.1, 0.105, 0.11] {
        // The brush's teeth held still over the chords' frame, the chords moving as before.
        assert_eq!(joined.tooth(1, t).a, brush.tooth(1, t).a);
        assert_eq!(joined.tooth(1, t).va, Vector3::zeros());
        assert_eq!(joined.tooth(3, t), chords.tooth(1, t));
    }
    // The brush's teeth are bodies 0 and 1, the chords' one body after them.
    let groups: Vec<usize> = (0..4).map(|k| joined.group(k)).collect();
    assert_eq!(groups, vec![0, 1, 5, 5]);
    let other = TeethMotion::new(
        0.2,
        vec![capsule(0.0, 1e-4)],
        0.21,
        vec![capsule(0.0, 1e-4)],
    );
    let err = chords.join(&other.unwrap()).unwrap_err();
    assert!(matches!(err, ContactError::FrameMismatch { .. }), "{err}");
    assert!(chords.grouped(vec![0]).is_err());
}
