//! Render strands per frame: 5000 render strands from 300 guides of 40 points (the demo's head
//! at 4 samples per segment of 10 segments), 4 neighbours each, 40 samples per render strand;
//! and the one-off cost of building the weights. `cargo bench --bench render_strands`.

use criterion::Criterion;
use hairhandle::head::{
    grow, render_roots, Ellipsoid, GuideSpec, Region, RenderHair, RenderStrands, Style,
};
use hairhandle::model::{kinematics, HairType};
use nalgebra::{Point3, Vector3};
use std::hint::black_box;

fn main() {
    let mut c = Criterion::default()
        .sample_size(30)
        .measurement_time(std::time::Duration::from_secs(3))
        .configure_from_args();
    let (scalp, region) = (Ellipsoid::head(), Region::default());
    let spec = GuideSpec {
        count: 300,
        length: (0.1, 0.2),
        segments: 10,
        hair: HairType::GA1,
        style: Style::Wavy {
            amplitude: 40.0,
            wavelength: 0.04,
        },
        tilt: 40f64.to_radians(),
    };
    let guides: Vec<Vec<Point3<f64>>> = grow(&scalp, &region, &spec)
        .expect("guides grow")
        .iter()
        .map(|g| {
            // 4 points per segment without the tip: 40 points.
            let mut p = kinematics::polyline(g, &g.rest, 4);
            p.truncate(40);
            p.into_iter().map(Point3::from).collect()
        })
        .collect();
    assert_eq!(guides[0].len(), 40);
    let groots: Vec<Vector3<f64>> = guides.iter().map(|g| g[0].coords).collect();
    let rroots = render_roots(&scalp, &region, 5000).expect("render roots");
    c.bench_function("render_strands/build 5000 from 300", |b| {
        b.iter(|| RenderHair::new(black_box(&groots), rroots.clone(), 4).expect("weights"))
    });
    let hair = RenderHair::new(&groots, rroots, 4).expect("weights");
    let mut out = RenderStrands::default();
    c.bench_function("render_strands/frame 5000 from 300 x 40", |b| {
        b.iter(|| {
            hair.interpolate(guides.iter().map(Vec::as_slice), 40, &mut out)
                .expect("interpolates");
            black_box(out.points.len())
        })
    });
    c.final_summary();
}
