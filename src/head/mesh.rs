//! A triangle-mesh scalp (m, world frame): read from an OBJ file (`tobj`), checked to be a
//! closed, consistently and outwardly oriented, edge-manifold surface without degenerate
//! triangles, and queried for the signed distance with its derivatives for contact
//! ([`ScalpMesh::probe`], the same [`SurfaceProbe`] the ellipsoid gives).
//!
//! Closest points: a bounding-volume hierarchy of axis-aligned boxes over the triangles
//! (median split, at most [`LEAF_SIZE`] triangles a leaf), searched nearest box first, and
//! Ericson's closest point on a triangle, which also names the feature reached (the face's
//! interior, an edge or a vertex). Sign: Baerentzen and Aanaes' angle-weighted pseudo-normals
//! (the face normal; the sum of the two faces' normals at an edge; the angle-weighted sum at a
//! vertex): `(p - c) . N >= 0` outside, exact for a closed oriented 2-manifold. That is why
//! the mesh must be closed and oriented; vertex manifoldness (no two fans meeting at a vertex)
//! is required but not checked.
//!
//! Derivatives: on a face's region the distance is `n . (p - a)`, its gradient `n` and the
//! normal constant (`dn/dx = 0`); on an edge's region `n = (p - c)/d` turns about the edge,
//! `dn/dx = (I - n n^T - e e^T)/d` (`e` the edge's direction); on a vertex's,
//! `dn/dx = (I - n n^T)/d`. These are exact; the normal derivative jumps from 0 to `1/d` where
//! a face's region meets an edge's (the distance's gradient stays continuous).

use super::scalp::{Ellipsoid, SurfaceProbe};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Largest scalp mesh file (bytes): a head of a million triangles is about 60 MB of OBJ.
pub const MAX_MESH_BYTES: u64 = 64 << 20;
/// Most triangles of a scalp mesh (after triangulating its polygons): the contact's queries
/// are O(log n), but loading and checking are O(n), and a scalp needs far fewer.
pub const MAX_TRIANGLES: usize = 1_000_000;
/// Most triangles in one leaf of the hierarchy.
pub const LEAF_SIZE: usize = 4;

/// Why a scalp mesh was refused; every case names the file (`path`).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum MeshError {
    /// The file cannot be read.
    #[error("scalp mesh {path}: {why}")]
    Io {
        /// The file.
        path: String,
        /// The system's reason.
        why: String,
    },
    /// The file is larger than [`MAX_MESH_BYTES`].
    #[error("scalp mesh {path} is {bytes} bytes, more than the {limit} a scalp needs")]
    TooLarge {
        /// The file.
        path: String,
        /// Its size.
        bytes: u64,
        /// [`MAX_MESH_BYTES`].
        limit: u64,
    },
    /// The OBJ reader refused the file.
    #[error("scalp mesh {path} is not a readable OBJ file: {why}")]
    Obj {
        /// The file.
        path: String,
        /// The reader's reason.
        why: String,
    },
    /// No triangle.
    #[error("scalp mesh {path} has no faces: an OBJ scalp needs `v` and `f` lines")]
    NoFaces {
        /// The file.
        path: String,
    },
    /// More than [`MAX_TRIANGLES`].
    #[error("scalp mesh {path} has {count} triangles, more than {limit}")]
    TooMany {
        /// The file.
        path: String,
        /// Its triangles.
        count: usize,
        /// [`MAX_TRIANGLES`].
        limit: usize,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("scalp mesh {path}: vertex {vertex} has coordinate {value}: every coordinate must be finite")]
    NonFinite {
        /// The file.
        path: String,
        /// The vertex (its coordinates after scaling).
        vertex: Point,
        /// The coordinate.
        value: f64,
    },
    /// A face refers to a vertex that does not exist.
    #[error("scalp mesh {path}: triangle {triangle} refers to vertex {vertex} of {count}")]
    BadIndex {
        /// The file.
        path: String,
        /// The triangle, 1-based.
        triangle: usize,
        /// The vertex, 1-based.
        vertex: usize,
        /// Vertices in the file.
        count: usize,
    },
    /// A triangle of no area (or repeated vertices).
    #[error("scalp mesh {path}: triangle {triangle} (1-based, after triangulating polygons) is degenerate: area {area:e} m^2")]
    Degenerate {
        /// The file.
        path: String,
        /// The triangle, 1-based.
        triangle: usize,
        /// Its area after scaling (m^2).
        area: f64,
    },
    /// An edge that is not shared by exactly two triangles.
    #[error("scalp mesh {path} is {kind}: the edge from {a} to {b} belongs to {faces} triangle(s); the scalp must be a closed surface, every edge shared by exactly two triangles")]
    NotClosed {
        /// The file.
        path: String,
        /// "open" (one triangle) or "not manifold" (more than two).
        kind: &'static str,
        /// The edge's ends (after scaling).
        a: Point,
        /// See `a`.
        b: Point,
        /// How many triangles hold it.
        faces: usize,
    },
    /// Two triangles run along their shared edge in the same direction.
    #[error("scalp mesh {path} is not consistently oriented: the two triangles on the edge from {a} to {b} both run along it the same way")]
    Orientation {
        /// The file.
        path: String,
        /// The edge's ends (after scaling).
        a: Point,
        /// See `a`.
        b: Point,
    },
    /// The triangles wind clockwise seen from outside.
    #[error("scalp mesh {path} encloses a negative volume ({volume:e} m^3): its triangles wind clockwise seen from outside; reverse their vertex order")]
    InsideOut {
        /// The file.
        path: String,
        /// The signed volume (m^3).
        volume: f64,
    },
    /// A scale or offset out of range.
    #[error("scalp mesh {path}: {field} = {value} is invalid: {why}")]
    Transform {
        /// The file.
        path: String,
        /// `scale` or `offset`.
        field: &'static str,
        /// The value.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
}

/// A vertex position in an error message, `(x, y, z) m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point(pub [f64; 3]);

impl std::fmt::Display for Point {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y, z] = self.0;
        write!(f, "({x}, {y}, {z}) m")
    }
}

/// Which part of a triangle a closest point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// The interior of the face.
    Face,
    /// Edge `k`: from the triangle's vertex `k` to vertex `(k + 1) % 3`.
    Edge(usize),
    /// Vertex `k` of the triangle.
    Vertex(usize),
}

/// The closest point of the mesh to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    /// The point on the mesh (m).
    pub point: Vector3<f64>,
    /// Its triangle (0-based).
    pub triangle: usize,
    /// The feature of that triangle it lies on.
    pub feature: Feature,
    /// Squared distance to the query point (m^2).
    pub distance2: f64,
}

/// A node of the hierarchy: a box and either two children or a range of `order`.
#[derive(Debug, Clone)]
struct Node {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    /// `Some((left, right))` for an inner node.
    children: Option<(usize, usize)>,
    /// The node's triangles: `order[start..end]`.
    start: usize,
    end: usize,
}

/// A closed, oriented triangle mesh of the scalp with its distance queries (module
/// documentation). Immutable once built.
#[derive(Clone)]
pub struct ScalpMesh {
    name: String,
    vertices: Vec<Vector3<f64>>,
    triangles: Vec<[usize; 3]>,
    /// Outward unit normal per triangle.
    normals: Vec<Vector3<f64>>,
    areas: Vec<f64>,
    /// Pseudo-normal of each triangle's edge `k` (unnormalised sum of the two faces' normals).
    edge_normals: Vec<[Vector3<f64>; 3]>,
    /// Angle-weighted pseudo-normal per vertex (unnormalised).
    vertex_normals: Vec<Vector3<f64>>,
    nodes: Vec<Node>,
    order: Vec<usize>,
    curvature: f64,
    /// Below this distance from the surface (m) a point counts as on it.
    on_surface: f64,
}

impl std::fmt::Debug for ScalpMesh {
    /// Its name and size, not its arrays (a configuration holding a mesh stays readable).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScalpMesh")
            .field("name", &self.name)
            .field("vertices", &self.vertices.len())
            .field("triangles", &self.triangles.len())
            .field("max_curvature", &self.curvature)
            .finish_non_exhaustive()
    }
}

impl PartialEq for ScalpMesh {
    /// Same vertices and triangles (everything else follows from them).
    fn eq(&self, other: &Self) -> bool {
        self.vertices == other.vertices && self.triangles == other.triangles
    }
}

impl ScalpMesh {
    /// Reads an OBJ file (its `v` and `f` lines; polygons are fanned into triangles, every
    /// group and object joined into one surface, vertices no face uses dropped), maps each vertex `v` to `scale v + offset`
    /// (m) and checks the result ([`ScalpMesh::new`]).
    pub fn load(path: &Path, scale: f64, offset: Vector3<f64>) -> Result<ScalpMesh, MeshError> {
        let name = path.display().to_string();
        let io = |e: std::io::Error| MeshError::Io {
            path: name.clone(),
            why: e.to_string(),
        };
        let bytes = std::fs::metadata(path).map_err(io)?.len();
        if bytes > MAX_MESH_BYTES {
            return Err(MeshError::TooLarge {
                path: name,
                bytes,
                limit: MAX_MESH_BYTES,
            });
        }
        let transform = |field, value: f64, ok: bool, why| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(MeshError::Transform {
                    path: name.clone(),
                    field,
                    value,
                    why,
                })
            }
        };
        transform("scale", scale, scale > 0.0, "must be finite and > 0")?;
        for c in offset.iter() {
            transform("offset", *c, true, "must be finite (m)")?;
        }
        // Points and lines would become degenerate triangles: they are no part of a surface.
        let options = tobj::LoadOptions {
            triangulate: true,
            ignore_points: true,
            ignore_lines: true,
            ..tobj::LoadOptions::default()
        };
        // Materials are not read: a missing .mtl file does not matter to the scalp.
        let (models, _) = tobj::load_obj(path, &options).map_err(|e| MeshError::Obj {
            path: name.clone(),
            why: e.to_string(),
        })?;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for m in &models {
            let base = vertices.len();
            let count = m.mesh.positions.len() / 3;
            if triangles.len() + m.mesh.indices.len() / 3 > MAX_TRIANGLES {
                return Err(MeshError::TooMany {
                    path: name,
                    count: triangles.len() + m.mesh.indices.len() / 3,
                    limit: MAX_TRIANGLES,
                });
            }
            vertices.extend(
                m.mesh
                    .positions
                    .chunks_exact(3)
                    .map(|p| Vector3::new(p[0], p[1], p[2]) * scale + offset),
            );
            for (t, tri) in m.mesh.indices.chunks_exact(3).enumerate() {
                let mut out = [0; 3];
                for (o, &i) in out.iter_mut().zip(tri) {
                    if i as usize >= count {
                        return Err(MeshError::BadIndex {
                            path: name,
                            triangle: triangles.len() + t + 1,
                            vertex: i as usize + 1,
                            count,
                        });
                    }
                    *o = base + i as usize;
                }
                triangles.push(out);
            }
        }
        ScalpMesh::new(name, vertices, triangles)
    }

    /// A mesh of `vertices` (m) and counter-clockwise (seen from outside) `triangles`, `name`
    /// naming it in errors: refused unless every coordinate is finite, every index exists,
    /// every triangle has an area above `1e-12` of the bounding box's squared diagonal, every
    /// edge is shared by exactly two triangles running along it in opposite directions, and
    /// the enclosed volume is positive.
    pub fn new(
        name: impl Into<String>,
        vertices: Vec<Vector3<f64>>,
        triangles: Vec<[usize; 3]>,
    ) -> Result<ScalpMesh, MeshError> {
        let path = name.into();
        if triangles.is_empty() {
            return Err(MeshError::NoFaces { path });
        }
        if triangles.len() > MAX_TRIANGLES {
            return Err(MeshError::TooMany {
                path,
                count: triangles.len(),
                limit: MAX_TRIANGLES,
            });
        }
        for v in &vertices {
            if let Some(&value) = v.iter().find(|c| !c.is_finite()) {
                return Err(MeshError::NonFinite {
                    path,
                    vertex: Point([v.x, v.y, v.z]),
                    value,
                });
            }
        }
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i >= vertices.len()) {
                return Err(MeshError::BadIndex {
                    path,
                    triangle: t + 1,
                    vertex: i + 1,
                    count: vertices.len(),
                });
            }
        }
        let (lo, hi) = bounds(triangles.iter().flatten().map(|&i| &vertices[i]));
        let diagonal2 = (hi - lo).norm_squared();
        let mut normals = Vec::with_capacity(triangles.len());
        let mut areas = Vec::with_capacity(triangles.len());
        for (t, &[a, b, c]) in triangles.iter().enumerate() {
            let cross = (vertices[b] - vertices[a]).cross(&(vertices[c] - vertices[a]));
            let area = 0.5 * cross.norm();
            if area <= 1e-12 * diagonal2 || a == b || b == c || a == c {
                return Err(MeshError::Degenerate {
                    path,
                    triangle: t + 1,
                    area,
                });
            }
            normals.push(cross / (2.0 * area));
            areas.push(area);
        }
        let edges = check_edges(&path, &vertices, &triangles)?;
        // Divergence theorem: V = sum over triangles of a . (b x c) / 6.
        let volume: f64 = triangles
            .iter()
            .map(|&[a, b, c]| vertices[a].dot(&vertices[b].cross(&vertices[c])) / 6.0)
            .sum();
        if volume <= 0.0 {
            return Err(MeshError::InsideOut { path, volume });
        }
        let mut mesh = ScalpMesh {
            name: path,
            vertices,
            triangles,
            normals,
            areas,
            edge_normals: Vec::new(),
            vertex_normals: Vec::new(),
            nodes: Vec::new(),
            order: Vec::new(),
            curvature: 0.0,
            on_surface: 1e-12 * diagonal2.sqrt(),
        };
        mesh.pseudo_normals(&edges);
        mesh.build_hierarchy();
        Ok(mesh)
    }

    /// Edge and vertex pseudo-normals and the largest discrete curvature, from the map of
    /// each undirected edge to its two triangles.
    fn pseudo_normals(&mut self, edges: &HashMap<(usize, usize), [usize; 2]>) {
        let centroid = |t: usize| -> Vector3<f64> {
            self.triangles[t]
                .iter()
                .map(|&i| self.vertices[i])
                .sum::<Vector3<f64>>()
                / 3.0
        };
        let mut edge_normals = vec![[Vector3::zeros(); 3]; self.triangles.len()];
        let mut curvature: f64 = 0.0;
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let pair = edges[&(a.min(b), a.max(b))];
                let other = if pair[0] == t { pair[1] } else { pair[0] };
                let (n1, n2) = (self.normals[t], self.normals[other]);
                edge_normals[t][k] = n1 + n2;
                // Turning angle over the distance between the two centroids: the curvature
                // of the polygon that crosses the edge (1/R on an icosphere of radius R).
                let angle = n1.cross(&n2).norm().atan2(n1.dot(&n2));
                curvature = curvature.max(angle / (centroid(t) - centroid(other)).norm());
            }
        }
        let mut vertex_normals = vec![Vector3::zeros(); self.vertices.len()];
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let p = self.vertices[tri[k]];
                let u = (self.vertices[tri[(k + 1) % 3]] - p).normalize();
                let w = (self.vertices[tri[(k + 2) % 3]] - p).normalize();
                let angle = u.cross(&w).norm().atan2(u.dot(&w));
                vertex_normals[tri[k]] += self.normals[t] * angle;
            }
        }
        self.edge_normals = edge_normals;
        self.vertex_normals = vertex_normals;
        self.curvature = curvature;
    }

    /// The hierarchy over all triangles.
    fn build_hierarchy(&mut self) {
        let centroids: Vec<Vector3<f64>> = self
            .triangles
            .iter()
            .map(|t| t.iter().map(|&i| self.vertices[i]).sum::<Vector3<f64>>() / 3.0)
            .collect();
        self.order = (0..self.triangles.len()).collect();
        self.nodes.clear();
        self.build_node(0, self.order.len(), &centroids);
    }

    /// Builds the node over `order[start..end]` and returns its index.
    fn build_node(&mut self, start: usize, end: usize, centroids: &[Vector3<f64>]) -> usize {
        let (lo, hi) = bounds(
            self.order[start..end]
                .iter()
                .flat_map(|&t| self.triangles[t].iter())
                .map(|&i| &self.vertices[i]),
        );
        let index = self.nodes.len();
        self.nodes.push(Node {
            lo,
            hi,
            children: None,
            start,
            end,
        });
        if end - start > LEAF_SIZE {
            let (clo, chi) = bounds(self.order[start..end].iter().map(|&t| &centroids[t]));
            let axis = (chi - clo).imax();
            let mid = start + (end - start) / 2;
            self.order[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
                centroids[a][axis].total_cmp(&centroids[b][axis])
            });
            let left = self.build_node(start, mid, centroids);
            let right = self.build_node(mid, end, centroids);
            self.nodes[index].children = Some((left, right));
        }
        index
    }

    /// The name the mesh was loaded under (its file).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Vertices (m).
    pub fn vertices(&self) -> &[Vector3<f64>] {
        &self.vertices
    }

    /// Triangles (0-based vertex indices, counter-clockwise seen from outside).
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// Outward unit normal of triangle `t`.
    pub fn normal(&self, t: usize) -> Vector3<f64> {
        self.normals[t]
    }

    /// Area of triangle `t` (m^2).
    pub fn area(&self, t: usize) -> f64 {
        self.areas[t]
    }

    /// The largest discrete curvature (1/m): over the edges, the angle between the two
    /// triangles' normals over the distance between their centroids. On a mesh inscribed in
    /// a smooth surface it estimates that surface's largest normal curvature (1/R on an
    /// icosphere of radius R); the contact's sample spacing reads it as
    /// [`Ellipsoid::max_curvature`] (`loads::scalp`).
    pub fn max_curvature(&self) -> f64 {
        self.curvature
    }

    /// The ellipsoid inscribed in the mesh's bounding box (centre the box's, semi-axes its
    /// half-extents): the frame in which a hair region's angles are read on the mesh
    /// ([`super::Region::contains_point`]).
    pub fn frame(&self) -> Ellipsoid {
        let (lo, hi) = bounds(self.vertices.iter());
        Ellipsoid {
            centre: (lo + hi) / 2.0,
            radii: (hi - lo) / 2.0,
        }
    }

    /// The closest point of the mesh to `p` (which must be finite), by the hierarchy.
    pub fn closest(&self, p: &Vector3<f64>) -> Closest {
        let mut best = Closest {
            point: *p,
            triangle: 0,
            feature: Feature::Face,
            distance2: f64::INFINITY,
        };
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i];
            if box_distance2(&node.lo, &node.hi, p) >= best.distance2 {
                continue;
            }
            match node.children {
                None => {
                    for &t in &self.order[node.start..node.end] {
                        let c = self.closest_on(t, p);
                        if c.distance2 < best.distance2 {
                            best = c;
                        }
                    }
                }
                Some((l, r)) => {
                    let dl = box_distance2(&self.nodes[l].lo, &self.nodes[l].hi, p);
                    let dr = box_distance2(&self.nodes[r].lo, &self.nodes[r].hi, p);
                    // The nearer child is searched first (pushed last).
                    if dl < dr {
                        stack.extend([r, l]);
                    } else {
                        stack.extend([l, r]);
                    }
                }
            }
        }
        best
    }

    /// The closest point of triangle `t` to `p` (Ericson, Real-Time Collision Detection,
    /// 5.1.5), with the feature it lies on.
    pub fn closest_on(&self, t: usize, p: &Vector3<f64>) -> Closest {
        let [ia, ib, ic] = self.triangles[t];
        let (a, b, c) = (self.vertices[ia], self.vertices[ib], self.vertices[ic]);
        let (ab, ac, ap) = (b - a, c - a, p - a);
        let done = |point: Vector3<f64>, feature| Closest {
            point,
            triangle: t,
            feature,
            distance2: (p - point).norm_squared(),
        };
        let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
        if d1 <= 0.0 && d2 <= 0.0 {
            return done(a, Feature::Vertex(0));
        }
        let bp = p - b;
        let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
        if d3 >= 0.0 && d4 <= d3 {
            return done(b, Feature::Vertex(1));
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            return done(a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
        }
        let cp = p - c;
        let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
        if d6 >= 0.0 && d5 <= d6 {
            return done(c, Feature::Vertex(2));
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            return done(a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return done(b + (c - b) * w, Feature::Edge(1));
        }
        let denom = 1.0 / (va + vb + vc);
        done(a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
    }

    /// The signed distance at `p` (negative inside) with its gradient, the outward normal and
    /// the normal's derivative (module documentation); `None` for a non-finite point.
    pub fn probe(&self, p: &Vector3<f64>) -> Option<SurfaceProbe> {
        if !p.iter().all(|c| c.is_finite()) {
            return None;
        }
        let c = self.closest(p);
        let w = p - c.point;
        let tri = self.triangles[c.triangle];
        let pseudo = match c.feature {
            Feature::Face => {
                let n = self.normals[c.triangle];
                return Some(SurfaceProbe {
                    distance: n.dot(&w),
                    normal: n,
                    gradient: n,
                    normal_derivative: Matrix3::zeros(),
                });
            }
            Feature::Edge(k) => self.edge_normals[c.triangle][k],
            Feature::Vertex(k) => self.vertex_normals[tri[k]],
        };
        let u = w.norm();
        if u <= self.on_surface {
            let n = pseudo.normalize();
            return Some(SurfaceProbe {
                distance: 0.0,
                normal: n,
                gradient: n,
                normal_derivative: Matrix3::zeros(),
            });
        }
        let sign = if w.dot(&pseudo) >= 0.0 { 1.0 } else { -1.0 };
        let distance = sign * u;
        let n = w / distance;
        let mut turn = Matrix3::identity() - n * n.transpose();
        if let Feature::Edge(k) = c.feature {
            let e = (self.vertices[tri[(k + 1) % 3]] - self.vertices[tri[k]]).normalize();
            turn -= e * e.transpose();
        }
        Some(SurfaceProbe {
            distance,
            normal: n,
            gradient: n,
            normal_derivative: turn / distance,
        })
    }

    /// The triangles' text as an OBJ file (`v` and `f` lines, full precision).
    pub fn to_obj(&self, header: &str) -> String {
        let mut s = String::new();
        for line in header.lines() {
            s.push_str(&format!("# {line}\n"));
        }
        for v in &self.vertices {
            s.push_str(&format!("v {:?} {:?} {:?}\n", v.x, v.y, v.z));
        }
        for t in &self.triangles {
            s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        s
    }

    /// An icosphere inscribed in `ellipsoid`: the icosahedron with each triangle split into 4
    /// `subdivisions` times (20 4^k triangles), its vertices pushed out onto the unit sphere
    /// and then mapped onto the ellipsoid (`centre + u * radii`). Every vertex lies on the
    /// ellipsoid; on a sphere of radius `R` the faces cut at most
    /// [`icosphere_chord_depth`] inside it.
    pub fn icosphere(ellipsoid: &Ellipsoid, subdivisions: usize) -> ScalpMesh {
        let (vertices, triangles) = unit_icosphere(subdivisions);
        let vertices = vertices
            .iter()
            .map(|u| ellipsoid.centre + u.component_mul(&ellipsoid.radii))
            .collect();
        ScalpMesh::new(format!("icosphere({subdivisions})"), vertices, triangles)
            .expect("an icosphere is a closed oriented mesh")
    }
}

/// The deepest a face of [`ScalpMesh::icosphere`]'s unit sphere lies inside it, computed on
/// its triangles: `1 - min over triangles of the distance of the triangle's plane from the
/// centre` (the chordal error bound, for radius 1; times `R` for a sphere of radius `R`).
pub fn icosphere_chord_depth(subdivisions: usize) -> f64 {
    let (v, t) = unit_icosphere(subdivisions);
    let nearest = t
        .iter()
        .map(|&[a, b, c]| {
            let n = (v[b] - v[a]).cross(&(v[c] - v[a])).normalize();
            n.dot(&v[a])
        })
        .fold(f64::INFINITY, f64::min);
    1.0 - nearest
}

/// Vertices on the unit sphere and counter-clockwise triangles of the subdivided icosahedron.
fn unit_icosphere(subdivisions: usize) -> (Vec<Vector3<f64>>, Vec<[usize; 3]>) {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut vertices: Vec<Vector3<f64>> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vector3::new(x, y, z).normalize())
    .collect();
    let mut triangles: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut middle: HashMap<(usize, usize), usize> = HashMap::new();
        let mut mid = |a: usize, b: usize, vertices: &mut Vec<Vector3<f64>>| -> usize {
            *middle.entry((a.min(b), a.max(b))).or_insert_with(|| {
                vertices.push(((vertices[a] + vertices[b]) / 2.0).normalize());
                vertices.len() - 1
            })
        };
        let mut next = Vec::with_capacity(triangles.len() * 4);
        for &[a, b, c] in &triangles {
            let ab = mid(a, b, &mut vertices);
            let bc = mid(b, c, &mut vertices);
            let ca = mid(c, a, &mut vertices);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    (vertices, triangles)
}

/// Each undirected edge's two triangles; refuses an edge held by one or by more than two
/// triangles, or by two running along it the same way.
fn check_edges(
    path: &str,
    vertices: &[Vector3<f64>],
    triangles: &[[usize; 3]],
) -> Result<HashMap<(usize, usize), [usize; 2]>, MeshError> {
    // Per undirected edge: its triangles (up to 2 kept), how many, and how many run a -> b
    // with a < b.
    let mut edges: HashMap<(usize, usize), ([usize; 2], usize, usize)> = HashMap::new();
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let e = edges.entry((a.min(b), a.max(b))).or_insert(([t, t], 0, 0));
            if e.1 < 2 {
                e.0[e.1] = t;
            }
            e.1 += 1;
            e.2 += usize::from(a < b);
        }
    }
    // Deterministic report: the lowest offending edge.
    let mut bad: Vec<_> = edges
        .iter()
        .filter(|(_, &(_, n, forward))| n != 2 || forward != 1)
        .collect();
    bad.sort();
    if let Some((&(a, b), &(_, faces, _))) = bad.first() {
        let at = |i: usize| Point([vertices[i].x, vertices[i].y, vertices[i].z]);
        let (a, b) = (at(a), at(b));
        return Err(if faces == 2 {
            MeshError::Orientation {
                path: path.into(),
                a,
                b,
            }
        } else {
            MeshError::NotClosed {
                path: path.into(),
                kind: if faces < 2 { "open" } else { "not manifold" },
                a,
                b,
                faces,
            }
        });
    }
    Ok(edges.into_iter().map(|(k, (t, _, _))| (k, t)).collect())
}

/// The axis-aligned bounds of `points` (infinite and inverted for none).
fn bounds<'a>(points: impl Iterator<Item = &'a Vector3<f64>>) -> (Vector3<f64>, Vector3<f64>) {
    points.fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    )
}

/// Squared distance from `p` to the box `[lo, hi]` (0 inside).
fn box_distance2(lo: &Vector3<f64>, hi: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
    let d = (lo - p).sup(&Vector3::zeros()).sup(&(p - hi));
    d.norm_squared()
}
