//! One scalp probe (signed distance, normal, gradient, normal derivative) at points 1 mm off
//! the default head: on the ellipsoid, and on its icospheres of 1280, 5120 and 20480 triangles
//! (the hierarchy's search); and loading `scenes/head.obj` (5120 triangles: read, check, build).
//! `cargo bench --bench scalp_probe`.

use criterion::Criterion;
use hairhandle::head::{Ellipsoid, Scalp, ScalpMesh};
use nalgebra::Vector3;
use std::hint::black_box;
use std::sync::Arc;

fn main() {
    let mut c = Criterion::default()
        .sample_size(30)
        .measurement_time(std::time::Duration::from_secs(3))
        .configure_from_args();
    let head = Ellipsoid::head();
    // 1000 points 1 mm outside the head, spread over it (a Fibonacci lattice of directions).
    let points: Vec<Vector3<f64>> = (0..1000)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / 1000.0;
            let phi = i as f64 * 2.399_963_229_728_653;
            let on = head.point(z.acos(), phi);
            on + head.normal(&on) * 1e-3
        })
        .collect();
    let mut scalps = vec![("ellipsoid".to_owned(), Scalp::Ellipsoid(head))];
    for k in [3, 4, 5] {
        let mesh = ScalpMesh::icosphere(&head, k);
        let name = format!("mesh {} triangles", mesh.triangles().len());
        scalps.push((name, Scalp::Mesh(Arc::new(mesh))));
    }
    for (name, scalp) in &scalps {
        c.bench_function(&format!("probe 1000 points, {name}"), |b| {
            b.iter(|| {
                points
                    .iter()
                    .map(|p| scalp.probe(black_box(p)).unwrap().distance)
                    .sum::<f64>()
            })
        });
    }
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/head.obj");
    c.bench_function("load scenes/head.obj", |b| {
        b.iter(|| ScalpMesh::load(std::path::Path::new(file), 1.0, Vector3::zeros()).unwrap())
    });
    c.final_summary();
}
