//! What the 3D window draws of the hair, without any drawing: render strands interpolated from
//! the frame's guide centrelines (`head::RenderHair`), their roots on the scalp of a head or,
//! for today's wisp, spread around its row of roots; rebuilt when the guides change in number.

use hairhandle::head::{render_roots_on, Ellipsoid, Region, RenderHair, RenderStrands, Scalp};
use hairhandle::interaction::StrandShape;
use nalgebra::{Point3, Vector3};
use std::time::Instant;

/// Guides each render strand is interpolated from.
const NEIGHBOURS: usize = 4;

/// Points along each render strand (as many as a 10-segment guide at 4 samples per segment).
const SAMPLES: usize = 40;

/// Where render roots come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Roots {
    /// On the scalp's hair region, like the guides.
    Head {
        /// The scalp: the ellipsoid or a mesh.
        scalp: Scalp,
        /// The ellipsoid in which `region` is read (on a mesh, its frame).
        frame: Ellipsoid,
        /// Where hair grows.
        region: Region,
    },
    /// Around a row of guide roots (the wisp): over the row's length plus half a spacing at
    /// each end, and `half_depth` (m) in front and behind, on a rectangular lattice.
    Row {
        /// Half the wisp's depth (m).
        half_depth: f64,
    },
}

/// Render strands of the latest frame and what they cost.
pub struct HairView {
    roots: Roots,
    count: usize,
    hair: Option<RenderHair>,
    /// The render strands of the last frame.
    pub strands: RenderStrands,
    /// Interpolation time of the last frame (s).
    pub interpolate_s: f64,
    /// Why there are no render strands, when there are none.
    pub problem: Option<String>,
}

/// `count` points on a lattice over the box around the row `roots`: `nx` along the row and
/// `ny` across it with `nx / ny` the box's aspect.
fn row_roots(roots: &[Vector3<f64>], half_depth: f64, count: usize) -> Vec<Vector3<f64>> {
    let (first, last) = (roots[0], roots[roots.len() - 1]);
    let along = last - first;
    let n = roots.len().max(2) as f64;
    let spacing = along.norm() / (n - 1.0);
    let dir = if along.norm() > 0.0 {
        along.normalize()
    } else {
        Vector3::x()
    };
    let across = dir
        .cross(&Vector3::z())
        .try_normalize(1e-12)
        .unwrap_or(Vector3::y());
    let len = along.norm() + spacing.max(2.0 * half_depth);
    let depth = 2.0 * half_depth;
    let ny = ((count as f64 * depth / len.max(1e-9)).sqrt().round() as usize).clamp(1, count);
    let nx = count.div_ceil(ny);
    let start = first - dir * (0.5 * (len - along.norm()));
    (0..count)
        .map(|i| {
            let (ix, iy) = (i % nx, i / nx);
            let fx = (ix as f64 + 0.5) / nx as f64;
            let fy = (iy as f64 + 0.5) / ny as f64 - 0.5;
            start + dir * (fx * len) + across * (fy * depth)
        })
        .collect()
}

impl HairView {
    /// `count` render strands from `roots` (0: draw the guides only).
    pub fn new(roots: Roots, count: usize) -> Self {
        HairView {
            roots,
            count,
            hair: None,
            strands: RenderStrands::default(),
            interpolate_s: 0.0,
            problem: None,
        }
    }

    /// Number of render strands drawn.
    pub fn count(&self) -> usize {
        self.strands.len()
    }

    /// Interpolates the render strands from `guides` (root to tip), building the weights
    /// first when the guides are new or changed in number; a failure leaves no render strands
    /// and says why in `problem`.
    pub fn update(&mut self, guides: &[StrandShape]) {
        if self.count == 0 || guides.is_empty() || guides.iter().any(|g| g.points.len() < 2) {
            self.strands.points.clear();
            return;
        }
        if self
            .hair
            .as_ref()
            .is_none_or(|h| h.guides() != guides.len())
        {
            let groots: Vec<Vector3<f64>> = guides.iter().map(|g| g.points[0].coords).collect();
            let rroots = match &self.roots {
                Roots::Head {
                    scalp,
                    frame,
                    region,
                } => render_roots_on(scalp, frame, region, self.count).map_err(|e| e.to_string()),
                Roots::Row { half_depth } => Ok(row_roots(&groots, *half_depth, self.count)),
            };
            let built = rroots
                .and_then(|r| RenderHair::new(&groots, r, NEIGHBOURS).map_err(|e| e.to_string()));
            match built {
                Ok(h) => self.hair = Some(h),
                Err(e) => {
                    self.problem = Some(e);
                    self.count = 0;
                    return;
                }
            }
        }
        let Some(hair) = &self.hair else { return };
        let started = Instant::now();
        let r = hair.interpolate(
            guides.iter().map(|g| g.points.as_slice()),
            SAMPLES,
            &mut self.strands,
        );
        self.interpolate_s = started.elapsed().as_secs_f64();
        if let Err(e) = r {
            self.problem = Some(e.to_string());
            self.strands.points.clear();
        }
    }

    /// The scalp, when the hair is a head's.
    pub fn scalp(&self) -> Option<&Scalp> {
        match &self.roots {
            Roots::Head { scalp, .. } => Some(scalp),
            Roots::Row { .. } => None,
        }
    }

    /// The middle of the hair's bounding box of `guides` (m): where the camera looks.
    pub fn centre(guides: &[StrandShape]) -> Option<Point3<f64>> {
        let mut pts = guides.iter().flat_map(|g| g.points.iter());
        let first = *pts.next()?;
        let (lo, hi) = pts.fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
        Some(nalgebra::center(&lo, &hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hairhandle::head::{grow, GuideSpec, Style};
    use hairhandle::model::{kinematics, HairType};

    fn shape(points: Vec<Point3<f64>>) -> StrandShape {
        StrandShape {
            points,
            ..StrandShape::default()
        }
    }

    #[test]
    fn a_head_gets_its_render_strands_rooted_on_the_scalp() {
        let scalp = Ellipsoid::head();
        let region = Region::default();
        let spec = GuideSpec {
            count: 50,
            length: (0.1, 0.15),
            segments: 5,
            hair: HairType::H1,
            style: Style::Straight,
            tilt: 0.5,
        };
        let guides: Vec<StrandShape> = grow(&scalp, &region, &spec)
            .unwrap()
            .iter()
            .map(|g| {
                shape(
                    kinematics::polyline(g, &g.rest, 4)
                        .into_iter()
                        .map(Point3::from)
                        .collect(),
                )
            })
            .collect();
        let roots = Roots::Head {
            scalp: Scalp::from(scalp),
            frame: scalp,
            region,
        };
        let mut view = HairView::new(roots, 800);
        view.update(&guides);
        assert_eq!(view.count(), 800);
        assert!(view.problem.is_none());
        for s in view.strands.iter() {
            assert!(scalp.level(&s[0].coords).abs() < 1e-12);
            assert_eq!(s.len(), SAMPLES);
        }
        // Fewer guides next frame: rebuilt, not refused.
        view.update(&guides[..20]);
        assert_eq!(view.count(), 800);
    }

    #[test]
    fn a_row_gets_render_roots_around_it_in_its_plane() {
        let roots: Vec<Vector3<f64>> = (0..7)
            .map(|i| Vector3::new(0.005 * i as f64 - 0.015, 0.0, 0.0))
            .collect();
        let r = row_roots(&roots, 0.0015, 500);
        assert_eq!(r.len(), 500);
        for p in &r {
            // Half a spacing beyond the end roots, 1.5 mm in front and behind, at the roots'
            // height.
            assert!(p.x > -0.0175 - 1e-12 && p.x < 0.0175 + 1e-12, "{p}");
            assert!(p.y.abs() <= 0.0015 && p.z == 0.0, "{p}");
        }
        let guides: Vec<StrandShape> = roots
            .iter()
            .map(|r| shape(vec![Point3::from(*r), Point3::from(r - Vector3::z() * 0.1)]))
            .collect();
        let mut view = HairView::new(Roots::Row { half_depth: 0.0015 }, 500);
        view.update(&guides);
        // Straight guides hanging 10 cm: so does every render strand.
        for s in view.strands.iter() {
            assert!(((s[0] - s[SAMPLES - 1]) - Vector3::z() * 0.1).norm() < 1e-14);
        }
        assert_eq!(
            HairView::centre(&guides),
            Some(Point3::new(0.0, 0.0, -0.05))
        );
    }
}
