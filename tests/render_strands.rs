//! Render strands interpolated from guides (`head::RenderHair`): against geometry that does not
//! go through the interpolation. A render strand on a guide's root is that guide (its vertices
//! for a helix, whose chords are equal; a point on its polyline with its length for any shape);
//! weights are non-negative, sum to 1 and change continuously over the scalp; guides that are
//! translated copies of one shape give render strands of that shape; bad input is refused by
//! name.

use hairhandle::head::{
    grow, render_roots, Ellipsoid, GuideSpec, Region, RenderError, RenderHair, RenderStrands, Style,
};
use hairhandle::model::{kinematics, HairType};
use nalgebra::{Point3, Vector3};
use std::f64::consts::PI;

/// Rounding of sums of a few offsets of 0.1 m: 1e-16 m per operation, a few dozen operations;
/// measured at most 3e-17 m. Bound 1e-13 m.
const EXACT: f64 = 1e-13;

fn guides(count: usize, style: Style) -> Vec<Vec<Point3<f64>>> {
    let spec = GuideSpec {
        count,
        length: (0.1, 0.2),
        segments: 10,
        hair: HairType::GA1,
        style,
        tilt: 40f64.to_radians(),
    };
    grow(&Ellipsoid::head(), &Region::default(), &spec)
        .unwrap()
        .iter()
        .map(|g| {
            kinematics::polyline(g, &g.rest, 4)
                .into_iter()
                .map(Point3::from)
                .collect()
        })
        .collect()
}

fn roots(g: &[Vec<Point3<f64>>]) -> Vec<Vector3<f64>> {
    g.iter().map(|p| p[0].coords).collect()
}

fn length(p: &[Point3<f64>]) -> f64 {
    p.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

fn distance_to_polyline(q: &Point3<f64>, p: &[Point3<f64>]) -> f64 {
    p.windows(2)
        .map(|w| {
            let d = w[1] - w[0];
            let t = ((q - w[0]).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            (q - (w[0] + d * t)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

fn interpolate(hair: &RenderHair, g: &[Vec<Point3<f64>>], samples: usize) -> RenderStrands {
    let mut out = RenderStrands::default();
    hair.interpolate(g.iter().map(Vec::as_slice), samples, &mut out)
        .unwrap();
    out
}

#[test]
fn a_render_strand_on_a_guide_root_is_that_guide() {
    // Curly guides are helices (constant Darboux vector), sampled at equal arclength: equal
    // chords, so resampling at equal fractions of length lands on the guide's own vertices.
    let curly = guides(
        60,
        Style::Curly {
            radius: 0.005,
            pitch: 0.02,
        },
    );
    let n = curly[0].len();
    let hair = RenderHair::new(&roots(&curly), roots(&curly), 4).unwrap();
    let out = interpolate(&hair, &curly, n);
    let mut worst = 0.0f64;
    for (i, g) in curly.iter().enumerate() {
        assert_eq!(hair.weights(i)[0], (i as u32, 1.0));
        for (p, q) in out.strand(i).iter().zip(g) {
            worst = worst.max((p - q).norm());
        }
    }
    println!("curly: largest distance to the guide's vertex {worst:.2e} m");
    assert!(worst < EXACT);

    // Wavy guides: unequal chords, so the render strand's points are other points of the same
    // polyline; it starts and ends where the guide does and is as long.
    let wavy = guides(
        60,
        Style::Wavy {
            amplitude: 60.0,
            wavelength: 0.03,
        },
    );
    let hair = RenderHair::new(&roots(&wavy), roots(&wavy), 4).unwrap();
    let out = interpolate(&hair, &wavy, 200);
    let (mut off, mut ends, mut len) = (0.0f64, 0.0f64, 0.0f64);
    for (i, g) in wavy.iter().enumerate() {
        let s = out.strand(i);
        off = s
            .iter()
            .map(|q| distance_to_polyline(q, g))
            .fold(off, f64::max);
        ends = ends
            .max((s[0] - g[0]).norm())
            .max((s[199] - g[g.len() - 1]).norm());
        // A sample interval that straddles a vertex of the guide cuts its corner: never
        // longer, and shorter by at most (1 - cos(a/2)) of the interval for a turn a, here
        // up to 60 rad/m x 2.5 mm = 0.15 rad (2.8e-3). Measured 6.4e-4 overall; bound 1e-2.
        assert!(length(s) <= length(g) * (1.0 + 1e-15));
        len = len.max((length(s) / length(g) - 1.0).abs());
    }
    println!("wavy: off the guide {off:.2e} m, ends {ends:.2e} m, length rel {len:.2e}");
    assert!(off < EXACT && ends < EXACT);
    assert!(len < 1e-2);
}

#[test]
fn weights_are_non_negative_sum_to_one_and_use_the_nearest_guides() {
    let g = guides(300, Style::Straight);
    let groots = roots(&g);
    let rroots = render_roots(&Ellipsoid::head(), &Region::default(), 5000).unwrap();
    let head = Ellipsoid::head();
    assert!(rroots.iter().all(|r| head.level(r).abs() < 1e-12));
    let hair = RenderHair::new(&groots, rroots.clone(), 4).unwrap();
    let mut worst = 0.0f64;
    for (i, r) in rroots.iter().enumerate() {
        let w = hair.weights(i);
        assert!(w.iter().all(|&(_, x)| (0.0..=1.0).contains(&x)), "{w:?}");
        worst = worst.max((w.iter().map(|&(_, x)| x).sum::<f64>() - 1.0).abs());
        // The weighted guides are the four nearest by brute force.
        let mut by_distance: Vec<usize> = (0..groots.len()).collect();
        by_distance.sort_by(|&a, &b| (groots[a] - r).norm().total_cmp(&(groots[b] - r).norm()));
        let mut used: Vec<usize> = w.iter().map(|&(j, _)| j as usize).collect();
        let mut want = by_distance[..4].to_vec();
        used.sort_unstable();
        want.sort_unstable();
        assert_eq!(used, want, "render root {i}");
    }
    println!("largest |sum of weights - 1| {worst:.2e}");
    // Rounding of a sum of four normalised weights: 4 ulp.
    assert!(worst < 1e-14);
}

#[test]
fn guides_that_are_translated_copies_give_that_shape() {
    // One helix (equal chords) copied to every guide root: every render strand is the helix
    // from its own root, wherever its weights fall.
    let helix: Vec<Vector3<f64>> = (0..41)
        .map(|j| {
            let a = 6.0 * PI * j as f64 / 40.0;
            Vector3::new(0.004 * (a.cos() - 1.0), 0.004 * a.sin(), -0.003 * a)
        })
        .collect();
    let groots = roots(&guides(300, Style::Straight));
    let copies: Vec<Vec<Point3<f64>>> = groots
        .iter()
        .map(|r| helix.iter().map(|h| Point3::from(r + h)).collect())
        .collect();
    let rroots = render_roots(&Ellipsoid::head(), &Region::default(), 2000).unwrap();
    let hair = RenderHair::new(&groots, rroots.clone(), 6).unwrap();
    let out = interpolate(&hair, &copies, 41);
    let mut worst = 0.0f64;
    for (s, r) in out.iter().zip(&rroots) {
        for (p, h) in s.iter().zip(&helix) {
            worst = worst.max((p - Point3::from(r + h)).norm());
        }
    }
    println!("translated copies: largest distance to the shape {worst:.2e} m");
    assert!(worst < EXACT);
}

#[test]
fn weights_change_continuously_across_the_scalp() {
    // Sweep a render root over the scalp and compare the largest change of any guide's weight
    // per metre at two step sizes. A weight that jumps (as plain inverse distance over a fixed
    // set of k would where the set changes) makes the ratio grow tenfold with a tenfold
    // finer step; a continuous one with bounded slope keeps it. Measured ratio 1.0.
    let groots = roots(&guides(300, Style::Straight));
    let head = Ellipsoid::head();
    let slope = |steps: usize| {
        let path: Vec<Vector3<f64>> = (0..=steps)
            .map(|i| head.point(0.9, -2.0 + 4.0 * i as f64 / steps as f64))
            .collect();
        let hair = RenderHair::new(&groots, path.clone(), 4).unwrap();
        let dense = |i: usize| {
            let mut w = vec![0.0; groots.len()];
            for &(j, x) in hair.weights(i) {
                w[j as usize] = x;
            }
            w
        };
        let mut worst = 0.0f64;
        let mut prev = dense(0);
        for i in 1..=steps {
            let next = dense(i);
            let h = (path[i] - path[i - 1]).norm();
            let jump = prev
                .iter()
                .zip(&next)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            worst = worst.max(jump / h);
            prev = next;
        }
        worst
    };
    let (coarse, fine) = (slope(5_000), slope(50_000));
    println!("largest weight change per metre: {coarse:.3e} (step 1x), {fine:.3e} (step 0.1x)");
    assert!(
        fine < 2.0 * coarse,
        "weights jump: {coarse:.3e} -> {fine:.3e}"
    );
}

#[test]
fn bad_input_is_refused_by_name() {
    let g = guides(10, Style::Straight);
    let r = roots(&g);
    let e = RenderHair::new(&r, r.clone(), 0).unwrap_err();
    assert!(matches!(
        e,
        RenderError::Invalid {
            field: "neighbours",
            ..
        }
    ));
    assert!(RenderHair::new(&[], r.clone(), 4).is_err());
    let mut bad = r.clone();
    bad[3].y = f64::NAN;
    assert_eq!(
        RenderHair::new(&r, bad, 4).unwrap_err(),
        RenderError::NotFinite {
            which: "render",
            index: 3
        }
    );
    let hair = RenderHair::new(&r, r.clone(), 4).unwrap();
    let mut out = RenderStrands::default();
    let e = hair
        .interpolate(g[..9].iter().map(Vec::as_slice), 20, &mut out)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "render strands: the frame has 9 guide centrelines, the weights were built for 10"
    );
    let mut short = g.clone();
    short[2].truncate(1);
    let e = hair
        .interpolate(short.iter().map(Vec::as_slice), 20, &mut out)
        .unwrap_err();
    assert_eq!(
        e,
        RenderError::ShortGuide {
            index: 2,
            points: 1
        }
    );
    let e = hair
        .interpolate(g.iter().map(Vec::as_slice), 1, &mut out)
        .unwrap_err();
    assert!(matches!(
        e,
        RenderError::Invalid {
            field: "samples",
            ..
        }
    ));
    assert!(render_roots(&Ellipsoid::head(), &Region::default(), 0).is_err());
}
