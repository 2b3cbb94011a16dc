//! 3D drawing for the window (macroquad, world frame in m, z up): hair as shaded camera-facing
//! ribbons (line batches in few draw calls), tubes for the brush, the scalp as a lit mesh.
//!
//! Shading is computed on the CPU per vertex: hair by Kajiya and Kay's diffuse term for a thin
//! fibre, `sqrt(1 - (t . l)^2)` for tangent `t` and light `l`, surfaces by Lambert's `n . l`;
//! both with an ambient floor; hair is also dimmed with distance from the eye (depth cue).

use crate::camera::Basis;
use hairhandle::head::{Ellipsoid, ScalpMesh};
use macroquad::models::{draw_mesh, Mesh, Vertex};
use macroquad::prelude::{vec2, vec3, Color, Vec3};
use nalgebra::{Point3, Vector3};

/// Share of the light every surface gets even when facing away.
const AMBIENT: f32 = 0.3;

/// Most vertices and indices of one draw call: macroquad's batch buffers are set to hold
/// them (`window.rs`), and its u16 indices address at most 65536 vertices.
pub const MAX_MESH_VERTICES: usize = 40_000;
/// See [`MAX_MESH_VERTICES`].
pub const MAX_MESH_INDICES: usize = 60_000;

/// The light for a camera: from over the viewer's right shoulder.
pub fn light_for(b: &Basis) -> Vector3<f64> {
    (b.up * 0.8 + b.right * 0.5 - b.forward * 0.6).normalize()
}

fn v3(p: &Point3<f64>) -> Vec3 {
    vec3(p.x as f32, p.y as f32, p.z as f32)
}

/// `c` scaled by `k` (alpha kept).
pub fn scaled(c: Color, k: f32) -> Color {
    Color::new(
        (c.r * k).min(1.0),
        (c.g * k).min(1.0),
        (c.b * k).min(1.0),
        c.a,
    )
}

/// The depth cue: 1 at the target's distance, brighter in front, dimmer behind (m).
pub fn depth_cue(b: &Basis, target_distance: f64, p: &Point3<f64>) -> f32 {
    let z = (p - b.eye).dot(&b.forward);
    (1.0 + 0.8 * (target_distance - z) / target_distance).clamp(0.45, 1.25) as f32
}

fn fibre_light(t: &Vector3<f64>, light: &Vector3<f64>) -> f32 {
    let c = t.dot(light);
    AMBIENT + (1.0 - AMBIENT) * (1.0 - c * c).max(0.0).sqrt() as f32
}

/// Each polyline as a ribbon `width` (m) wide facing the camera, two vertices per point
/// (shared by the segments on either side, shaded by the point's tangent), in meshes of up to
/// [`MAX_MESH_VERTICES`]: a few draw calls for thousands of strands (one call per segment, as
/// `draw_line_3d` makes, costs more on the CPU than the geometry).
///
/// With `vary`, strand `i`'s colour is scaled by a factor in [0.75, 1.05] from the
/// golden-ratio sequence, so that neighbouring render strands read as separate fibres.
pub fn hair_ribbons<'a>(
    strands: impl Iterator<Item = &'a [Point3<f64>]>,
    width: f64,
    base: Color,
    vary: bool,
    b: &Basis,
    target_distance: f64,
) {
    let light = light_for(b);
    let mut mesh = Mesh {
        vertices: Vec::new(),
        indices: Vec::new(),
        texture: None,
    };
    for (i, s) in strands.enumerate() {
        let n = s.len();
        if n < 2 {
            continue;
        }
        if mesh.vertices.len() + 2 * n > MAX_MESH_VERTICES
            || mesh.indices.len() + 6 * n > MAX_MESH_INDICES
        {
            draw_mesh(&mesh);
            mesh.vertices.clear();
            mesh.indices.clear();
        }
        let base = if vary {
            scaled(base, 0.75 + 0.3 * (i as f32 * 0.618_034).fract())
        } else {
            base
        };
        let first = mesh.vertices.len() as u16;
        for (j, p) in s.iter().enumerate() {
            // The tangent over the neighbouring points (one-sided at the ends).
            let t = (s[(j + 1).min(n - 1)] - s[j.saturating_sub(1)])
                .try_normalize(1e-15)
                .unwrap_or_else(Vector3::z);
            let side = t.cross(&b.forward).try_normalize(1e-15).unwrap_or(b.right) * (0.5 * width);
            let c = scaled(
                base,
                fibre_light(&t, &light) * depth_cue(b, target_distance, p),
            );
            mesh.vertices
                .push(Vertex::new2(v3(&(p - side)), vec2(0.0, 0.0), c));
            mesh.vertices
                .push(Vertex::new2(v3(&(p + side)), vec2(0.0, 0.0), c));
        }
        for j in 0..(n - 1) as u16 {
            let a = first + 2 * j;
            mesh.indices
                .extend_from_slice(&[a, a + 1, a + 3, a, a + 3, a + 2]);
        }
    }
    draw_mesh(&mesh);
}

/// A closed tube from `a` to `b` of radii `ra` at `a` and `rb` at `b` (m) (a cone when one is
/// 0), lit by `light`, with flat end caps.
pub fn tube(
    a: &Point3<f64>,
    b: &Point3<f64>,
    ra: f64,
    rb: f64,
    colour: Color,
    light: &Vector3<f64>,
) {
    const SIDES: usize = 12;
    let axis = b - a;
    let Some(t) = axis.try_normalize(1e-15) else {
        return;
    };
    let helper = if t.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = t.cross(&helper).normalize();
    let v = t.cross(&u);
    let lit = |n: &Vector3<f64>| {
        scaled(
            colour,
            AMBIENT + (1.0 - AMBIENT) * n.dot(light).max(0.0) as f32,
        )
    };
    let mut mesh = Mesh {
        vertices: Vec::with_capacity(4 * SIDES + 2),
        indices: Vec::with_capacity(12 * SIDES),
        texture: None,
    };
    for k in 0..SIDES {
        let ang = 2.0 * std::f64::consts::PI * k as f64 / SIDES as f64;
        let radial = u * ang.cos() + v * ang.sin();
        // The side's normal tilts towards the thin end of a cone.
        let n = (radial * axis.norm() + t * (ra - rb)).normalize();
        let c = lit(&n);
        mesh.vertices
            .push(Vertex::new2(v3(&(a + radial * ra)), vec2(0.0, 0.0), c));
        mesh.vertices
            .push(Vertex::new2(v3(&(b + radial * rb)), vec2(0.0, 0.0), c));
    }
    for k in 0..SIDES {
        let (i, j) = (2 * k as u16, 2 * ((k + 1) % SIDES) as u16);
        mesh.indices
            .extend_from_slice(&[i, i + 1, j + 1, i, j + 1, j]);
    }
    for (centre, r, n) in [(a, ra, -t), (b, rb, t)] {
        if r <= 0.0 {
            continue;
        }
        let c = lit(&n);
        let base = mesh.vertices.len() as u16;
        mesh.vertices
            .push(Vertex::new2(v3(centre), vec2(0.0, 0.0), c));
        for k in 0..SIDES {
            let ang = 2.0 * std::f64::consts::PI * k as f64 / SIDES as f64;
            let p = centre + (u * ang.cos() + v * ang.sin()) * r;
            mesh.vertices.push(Vertex::new2(v3(&p), vec2(0.0, 0.0), c));
        }
        for k in 0..SIDES as u16 {
            let next = (k + 1) % SIDES as u16;
            mesh.indices
                .extend_from_slice(&[base, base + 1 + k, base + 1 + next]);
        }
    }
    draw_mesh(&mesh);
}

/// A scalp mesh, flat-shaded by `light` (each triangle its own three vertices, so its normal),
/// in as many draw calls as [`MAX_MESH_VERTICES`] needs.
pub fn triangle_mesh(scalp: &ScalpMesh, colour: Color, light: &Vector3<f64>) {
    let mut mesh = Mesh {
        vertices: Vec::new(),
        indices: Vec::new(),
        texture: None,
    };
    for (t, tri) in scalp.triangles().iter().enumerate() {
        if mesh.vertices.len() + 3 > MAX_MESH_VERTICES || mesh.indices.len() + 3 > MAX_MESH_INDICES
        {
            draw_mesh(&mesh);
            mesh.vertices.clear();
            mesh.indices.clear();
        }
        let k = AMBIENT + (1.0 - AMBIENT) * scalp.normal(t).dot(light).max(0.0) as f32;
        let first = mesh.vertices.len() as u16;
        for &v in tri {
            let p = Point3::from(scalp.vertices()[v]);
            mesh.vertices
                .push(Vertex::new2(v3(&p), vec2(0.0, 0.0), scaled(colour, k)));
        }
        mesh.indices
            .extend_from_slice(&[first, first + 1, first + 2]);
    }
    draw_mesh(&mesh);
}

/// A mesh of `scalp` (`rings` x `sectors` quads), lit by `light` from where it is built.
pub fn ellipsoid_mesh(scalp: &Ellipsoid, colour: Color, light: &Vector3<f64>) -> Mesh {
    let (rings, sectors) = (36usize, 72usize);
    let mut mesh = Mesh {
        vertices: Vec::with_capacity((rings + 1) * (sectors + 1)),
        indices: Vec::with_capacity(6 * rings * sectors),
        texture: None,
    };
    for i in 0..=rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..=sectors {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / sectors as f64;
            let p = Point3::from(scalp.point(theta, phi));
            let n = scalp.normal(&p.coords);
            let k = AMBIENT + (1.0 - AMBIENT) * n.dot(light).max(0.0) as f32;
            mesh.vertices
                .push(Vertex::new2(v3(&p), vec2(0.0, 0.0), scaled(colour, k)));
        }
    }
    let row = (sectors + 1) as u16;
    for i in 0..rings as u16 {
        for j in 0..sectors as u16 {
            let a = i * row + j;
            mesh.indices
                .extend_from_slice(&[a, a + row, a + row + 1, a, a + row + 1, a + 1]);
        }
    }
    mesh
}
