//! The `[head]` section of a scene: a scalp (ellipsoid, or a triangle mesh from an OBJ file:
//! `scalp = { mesh = "head.obj", scale = 1.0, offset = [0, 0, 0] }`, the path relative to the
//! scene file) and guide strands grown from a region of it ([`crate::head`]), every value checked
//! and an error naming field and line (and, for the mesh, the file). Angles are in degrees in
//! the file, lengths in m.

use super::{
    Checker, Num, Scene, SceneError, MAX_EXTENT, MAX_LENGTH, MAX_SEGMENTS, MIN_SEGMENT_LENGTH,
};
use crate::head::{
    Ellipsoid, GuideSpec, Head, HeadError, Region, Scalp, ScalpMesh, Style, MAX_GUIDES,
};
use crate::interaction::MAX_FIBRES;
use crate::loads::{ContactError, ContactParams, ScalpContact};
use crate::model::{HairType, ModelKind, StrandModel};
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

/// Range of each scalp semi-axis (m): a head is about 0.1 m; a scalp of 1 cm to 1 m still
/// makes sense (a doll, a statue), and keeps the scalp's curvature within what the contact's
/// samples resolve (`loads::scalp`).
pub const SCALP_RADIUS_RANGE: (f64, f64) = (0.01, 1.0);
/// Largest guide density (guides per cm^2): a human scalp holds about 150-300 hairs per cm^2,
/// and a guide stands for at least one of them.
pub const MAX_DENSITY: f64 = 300.0;

/// Largest scale factor of a scalp mesh's coordinates (a file in micrometres is scaled by
/// 1e-6, in km by 1e3): the scaled mesh must still fit [`SCALP_RADIUS_RANGE`].
pub const MAX_MESH_SCALE: f64 = 1e3;

/// `scalp = { mesh = "...", scale = ..., offset = [...] }`: a triangle-mesh scalp.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalpSection {
    /// OBJ file, relative to the scene file's folder (closed, oriented, manifold:
    /// [`ScalpMesh::new`]).
    pub mesh: Spanned<String>,
    /// Factor from the file's units to m (default 1).
    #[serde(default)]
    pub scale: Option<Spanned<f64>>,
    /// Added to every scaled vertex (m; default 0).
    #[serde(default)]
    pub offset: Option<Spanned<[f64; 3]>>,
}

/// `[head]`: where the scalp is, where hair grows on it and what the guides are.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadSection {
    /// A mesh scalp instead of the ellipsoid (then `centre` and `radii` are refused).
    #[serde(default)]
    pub scalp: Option<Spanned<ScalpSection>>,
    /// Centre of the scalp ellipsoid (m; default the origin).
    #[serde(default)]
    pub centre: Option<Spanned<[f64; 3]>>,
    /// Semi-axes along x (front), y (side), z (up) (m; default [`Ellipsoid::head`]).
    #[serde(default)]
    pub radii: Option<Spanned<[f64; 3]>>,
    /// Polar angle (degrees from +z) of the lowest roots at the sides and back.
    #[serde(default)]
    pub crown_angle: Option<Spanned<f64>>,
    /// Polar angle (degrees) of the hairline over the face (towards +x).
    #[serde(default)]
    pub hairline_angle: Option<Spanned<f64>>,
    /// Half-width (degrees of azimuth about +x) of the face.
    #[serde(default)]
    pub face_half_width: Option<Spanned<f64>>,
    /// Number of guide strands (or `density`).
    #[serde(default)]
    pub guides: Option<Spanned<usize>>,
    /// Guides per cm^2 of the region's area (or `guides`).
    #[serde(default)]
    pub density: Option<Spanned<f64>>,
    /// Shortest guide (m).
    pub length_min: Spanned<f64>,
    /// Longest guide (m; default `length_min`).
    #[serde(default)]
    pub length_max: Option<Spanned<f64>>,
    /// Segments per guide.
    pub segments: Spanned<usize>,
    /// Hair type of Table 1 (H1, H2, GA1, GC3).
    pub hair: Spanned<String>,
    /// `"straight"` (default), `"wavy"` or `"curly"`.
    #[serde(default)]
    pub style: Option<Spanned<String>>,
    /// Peak bend of `wavy` (rad/m; default 40).
    #[serde(default)]
    pub wave_amplitude: Option<Spanned<f64>>,
    /// Wavelength of `wavy` along the strand (m; default 0.04).
    #[serde(default)]
    pub wave_length: Option<Spanned<f64>>,
    /// Helix radius of `curly` (m; default 0.005).
    #[serde(default)]
    pub curl_radius: Option<Spanned<f64>>,
    /// Rise per turn of `curly` (m; default 0.01).
    #[serde(default)]
    pub curl_pitch: Option<Spanned<f64>>,
    /// Angle (degrees) between the scalp's normal and a guide's root tangent, down the head
    /// (default 60).
    #[serde(default)]
    pub tilt: Option<Spanned<f64>>,
    /// Real fibres each guide stands for (the wisp scale; default 1000).
    #[serde(default)]
    pub fibres: Option<Spanned<f64>>,
    /// `"super-helix-2"` (default) or `"super-helix-3"`.
    #[serde(default)]
    pub model: Option<Spanned<String>>,
}

/// Strand models with their initial curvatures.
type Strands = Vec<(StrandModel, Vec<f64>)>;

/// A head of a scene, its guides among the scene's strands.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadScene {
    /// Region, guides and model; its scalp is the ellipsoid, or on a mesh the mesh's frame
    /// ([`ScalpMesh::frame`]).
    pub head: Head,
    /// The surface every strand of the scene touches: `Scalp::Ellipsoid(head.scalp)` or the
    /// mesh.
    pub scalp: Scalp,
    /// Real fibres per guide.
    pub fibres: f64,
    /// Indices of the guides in [`super::Scene::strands`].
    pub guides: std::ops::Range<usize>,
}

impl Scene {
    /// The scalp contact of strand `i` ([`ContactParams::for_hair`] of its hair type), `None`
    /// when the scene has no head.
    pub fn scalp_contact(&self, i: usize) -> Result<Option<ScalpContact>, ContactError> {
        let Some(head) = &self.head else {
            return Ok(None);
        };
        let params = ContactParams::for_hair(self.hair[i]);
        ScalpContact::new(params, head.scalp.clone(), &self.strands[i].0).map(Some)
    }
}

impl Checker<'_> {
    /// An optional number in `[lo, hi]` (open at `lo` when `open_lo`), `default` when absent.
    #[allow(clippy::too_many_arguments)]
    fn optional_within(
        &self,
        s: &Option<Spanned<f64>>,
        field: &str,
        default: f64,
        (lo, hi): (f64, f64),
        open_lo: bool,
        unit: &str,
        why: &str,
    ) -> Result<f64, SceneError> {
        let Some(s) = s else { return Ok(default) };
        let v = *s.get_ref();
        let above = if open_lo { v > lo } else { v >= lo };
        if v.is_finite() && above && v <= hi {
            return Ok(v);
        }
        let open = if open_lo { "(" } else { "[" };
        Err(self.err(
            s,
            field,
            format!(
                "{}{unit} must lie in {open}{}, {}]{unit}: {why}",
                Num(v),
                Num(lo),
                Num(hi)
            ),
        ))
    }

    /// `[head]` with `gravity` and air drag `nu` of the environment: the scalp and the guides
    /// grown on it.
    pub(super) fn head(
        &self,
        h: &HeadSection,
        gravity: Vector3<f64>,
        nu: f64,
    ) -> Result<(HeadScene, Strands), SceneError> {
        let (scalp_surface, scalp) = match &h.scalp {
            Some(section) => {
                let mesh = Arc::new(self.scalp_mesh(h, section)?);
                let frame = mesh.frame();
                (Scalp::Mesh(mesh), frame)
            }
            None => {
                let e = self.ellipsoid(h)?;
                (Scalp::Ellipsoid(e), e)
            }
        };
        let area = match &scalp_surface {
            Scalp::Mesh(m) => self.region(h)?.area_on(m, &scalp),
            Scalp::Ellipsoid(e) => self.region(h)?.area(e),
        };
        self.grown(h, gravity, nu, scalp_surface, scalp, area)
    }

    /// The ellipsoid of `centre` and `radii` (defaults [`Ellipsoid::head`]).
    fn ellipsoid(&self, h: &HeadSection) -> Result<Ellipsoid, SceneError> {
        let default = Ellipsoid::head();
        let centre = match &h.centre {
            Some(c) => self.bounded_vector(
                c,
                "head.centre",
                MAX_EXTENT,
                " m",
                "a scene is a head of hair, not a landscape",
            )?,
            None => default.centre,
        };
        let radii = match &h.radii {
            Some(r) => {
                let v = self.vector(r, "head.radii", false)?;
                let (lo, hi) = SCALP_RADIUS_RANGE;
                if let Some((i, a)) = v.iter().enumerate().find(|(_, a)| !(lo..=hi).contains(*a)) {
                    let why = format!(
                        "semi-axis {} = {} m must lie in [{lo}, {hi}] m: a head is about 0.1 m",
                        ["x", "y", "z"][i],
                        Num(*a)
                    );
                    return Err(self.err(r, "head.radii", why));
                }
                v
            }
            None => default.radii,
        };
        Ok(Ellipsoid { centre, radii })
    }

    /// The mesh scalp of `section`: read relative to the scene file's folder, scaled and
    /// offset, its frame's semi-axes within [`SCALP_RADIUS_RANGE`].
    fn scalp_mesh(
        &self,
        h: &HeadSection,
        section: &Spanned<ScalpSection>,
    ) -> Result<ScalpMesh, SceneError> {
        let s = section.get_ref();
        let ellipsoid_only = "is read by the ellipsoid scalp only; a mesh scalp is placed by scalp.scale and scalp.offset";
        if let Some(c) = &h.centre {
            return Err(self.err(c, "head.centre", ellipsoid_only));
        }
        if let Some(r) = &h.radii {
            return Err(self.err(r, "head.radii", ellipsoid_only));
        }
        let scale = self.optional_within(
            &s.scale,
            "head.scalp.scale",
            1.0,
            (0.0, MAX_MESH_SCALE),
            true,
            "",
            "the factor from the file's units to m",
        )?;
        let offset = match &s.offset {
            Some(o) => self.bounded_vector(
                o,
                "head.scalp.offset",
                MAX_EXTENT,
                " m",
                "a scene is a head of hair, not a landscape",
            )?,
            None => Vector3::zeros(),
        };
        let file = Path::new(self.origin)
            .parent()
            .unwrap_or(Path::new(""))
            .join(s.mesh.get_ref());
        let mesh = ScalpMesh::load(&file, scale, offset)
            .map_err(|e| self.err(&s.mesh, "head.scalp.mesh", e.to_string()))?;
        let radii = mesh.frame().radii;
        let (lo, hi) = SCALP_RADIUS_RANGE;
        if let Some((i, a)) = radii
            .iter()
            .enumerate()
            .find(|(_, a)| !(lo..=hi).contains(*a))
        {
            let why = format!(
                "{}: half-extent {} = {} m after scale {} must lie in [{lo}, {hi}] m: a head is about 0.1 m (is the file in other units? set scale)",
                file.display(),
                ["x", "y", "z"][i],
                Num(*a),
                Num(scale)
            );
            let at = s
                .scale
                .as_ref()
                .map_or(self.line(&s.mesh), |x| self.line(x));
            return Err(SceneError::Invalid {
                origin: self.origin.into(),
                line: at,
                field: "head.scalp.scale".into(),
                why,
            });
        }
        Ok(mesh)
    }

    /// The hair region of `crown_angle`, `hairline_angle` and `face_half_width`.
    fn region(&self, h: &HeadSection) -> Result<Region, SceneError> {
        let r = Region::default();
        let degrees = |s: &Option<Spanned<f64>>, field: &str, default: f64, why: &str| {
            self.optional_within(
                s,
                field,
                default.to_degrees(),
                (0.0, 180.0),
                false,
                " degrees",
                why,
            )
            .map(f64::to_radians)
        };
        Ok(Region {
            crown_angle: degrees(
                &h.crown_angle,
                "head.crown_angle",
                r.crown_angle,
                "a polar angle from the crown",
            )?,
            hairline_angle: degrees(
                &h.hairline_angle,
                "head.hairline_angle",
                r.hairline_angle,
                "a polar angle from the crown",
            )?,
            face_half_width: degrees(
                &h.face_half_width,
                "head.face_half_width",
                r.face_half_width,
                "half the face's azimuth range",
            )?,
        })
    }

    /// The guides of `h` grown on `surface` (`scalp` its ellipsoid or frame), the region's
    /// area on it `area` (m^2).
    fn grown(
        &self,
        h: &HeadSection,
        gravity: Vector3<f64>,
        nu: f64,
        surface: Scalp,
        scalp: Ellipsoid,
        area: f64,
    ) -> Result<(HeadScene, Strands), SceneError> {
        let region = self.region(h)?;
        let hair = HairType::parse(h.hair.get_ref()).ok_or_else(|| {
            let why = format!(
                "unknown hair type {:?}; use H1, H2, GA1 or GC3",
                h.hair.get_ref()
            );
            self.err(&h.hair, "head.hair", why)
        })?;
        let model = match &h.model {
            None => ModelKind::default(),
            Some(m) => m
                .get_ref()
                .parse::<ModelKind>()
                .map_err(|why| self.err(m, "head.model", why))?,
        };
        let segments = *h.segments.get_ref();
        if segments == 0 || segments > MAX_SEGMENTS {
            let why = format!("{segments} must be between 1 and {MAX_SEGMENTS}");
            return Err(self.err(&h.segments, "head.segments", why));
        }
        let record = "the longest human hair on record is 5.6 m";
        let lo = self.at_most(
            &h.length_min,
            "head.length_min",
            true,
            MAX_LENGTH,
            " m",
            record,
        )?;
        if lo / (segments as f64) < MIN_SEGMENT_LENGTH {
            let why = format!("{} m in {segments} segments gives segments shorter than {MIN_SEGMENT_LENGTH} m (about a fibre's diameter)", Num(lo));
            return Err(self.err(&h.length_min, "head.length_min", why));
        }
        let hi = match &h.length_max {
            Some(s) => {
                let v = self.at_most(s, "head.length_max", true, MAX_LENGTH, " m", record)?;
                if v < lo {
                    let why = format!("{} m is shorter than length_min = {} m", Num(v), Num(lo));
                    return Err(self.err(s, "head.length_max", why));
                }
                v
            }
            None => lo,
        };
        let style = self.style(h)?;
        let tilt = self
            .optional_within(
                &h.tilt,
                "head.tilt",
                60.0,
                (0.0, 89.0),
                false,
                " degrees",
                "hair leaves the scalp at a slant, below 90 degrees from its normal",
            )?
            .to_radians();
        let fibres = self.optional_within(
            &h.fibres,
            "head.fibres",
            1000.0,
            (1.0, MAX_FIBRES),
            false,
            "",
            "the real fibres one guide stands for",
        )?;
        if area <= 0.0 {
            let span = h.crown_angle.as_ref().or(h.hairline_angle.as_ref());
            let why = "with hairline_angle the region holds no area: no root can grow";
            return Err(match span {
                Some(s) => self.err(s, "head.crown_angle", why),
                None => self.err(&h.segments, "head.crown_angle", why),
            });
        }
        let count = self.guide_count(h, area)?;
        let spec = GuideSpec {
            count,
            length: (lo, hi),
            segments,
            hair,
            style,
            tilt,
        };
        let anchor = h
            .guides
            .as_ref()
            .map(|g| self.line(g))
            .or(h.density.as_ref().map(|d| self.line(d)));
        let head = Head {
            scalp,
            region,
            spec,
            model,
        };
        let grown = head.guides_on(&surface).map_err(|e| {
            let field = match e {
                HeadError::EmptyRegion => "head.crown_angle",
                _ => "head",
            };
            SceneError::Invalid {
                origin: self.origin.into(),
                line: anchor.unwrap_or(0),
                field: field.into(),
                why: e.to_string(),
            }
        })?;
        let strands = grown
            .into_iter()
            .map(|mut m| {
                m.gravity = gravity;
                m.nu = nu;
                let q0 = m.rest.clone();
                (m, q0)
            })
            .collect();
        Ok((
            HeadScene {
                head,
                scalp: surface,
                fibres,
                guides: 0..count,
            },
            strands,
        ))
    }

    /// Refuses a `[[strand]]` group of a head scene with a root inside the scalp (every strand
    /// of the scene touches it, and a root inside holds its strand in the head): roots lie on the
    /// surface or outside it, to 1e-9 m.
    pub(super) fn roots_outside_scalp(
        &self,
        head: &HeadScene,
        group: &Strands,
        s: &super::StrandSection,
        at: &str,
    ) -> Result<(), SceneError> {
        for (k, (m, _)) in group.iter().enumerate() {
            // No probe: at the ellipsoid's centre, inside.
            let depth = head
                .scalp
                .probe(&m.root)
                .map_or(f64::INFINITY, |p| -p.distance);
            if depth > 1e-9 {
                let r = m.root;
                let why = format!(
                    "root {k} of the group, ({}, {}, {}) m, lies {} m inside the scalp: a strand grows from the scalp's surface or outside it",
                    Num(r.x),
                    Num(r.y),
                    Num(r.z),
                    Num(depth)
                );
                let field = format!("{at}.root");
                return Err(match &s.root {
                    Some(span) => self.err(span, field, why),
                    None => self.err(&s.length, field, why + " (root defaults to the origin)"),
                });
            }
        }
        Ok(())
    }

    /// `guides`, or `density` times the region's `area` (m^2): exactly one of them, 1 to
    /// [`MAX_GUIDES`] guides.
    fn guide_count(&self, h: &HeadSection, area: f64) -> Result<usize, SceneError> {
        match (&h.guides, &h.density) {
            (Some(g), Some(_)) => {
                Err(self.err(g, "head.guides", "give either guides or density, not both"))
            }
            (None, None) => Err(self.err(
                &h.segments,
                "head.guides",
                "missing: give guides (a count) or density (guides per cm^2)",
            )),
            (Some(g), None) => {
                let n = *g.get_ref();
                if n == 0 || n > MAX_GUIDES {
                    return Err(self.err(
                        g,
                        "head.guides",
                        format!("{n} must be between 1 and {MAX_GUIDES}"),
                    ));
                }
                Ok(n)
            }
            (None, Some(d)) => {
                let rho = self.at_most(d, "head.density", true, MAX_DENSITY, " per cm^2", "a human scalp holds 150-300 hairs per cm^2, and a guide stands for at least one")?;
                let area = area * 1e4;
                let n = (rho * area).round();
                if !(1.0..=MAX_GUIDES as f64).contains(&n) {
                    let why = format!("{} per cm^2 over the region's {area:.1} cm^2 gives {n} guides; it must give 1 to {MAX_GUIDES}", Num(rho));
                    return Err(self.err(d, "head.density", why));
                }
                Ok(n as usize)
            }
        }
    }

    /// The style and the parameters it reads; a parameter it does not read is refused.
    fn style(&self, h: &HeadSection) -> Result<Style, SceneError> {
        let name = h
            .style
            .as_ref()
            .map_or("straight", |s| s.get_ref().as_str());
        let params: [(&str, &Option<Spanned<f64>>, &str); 4] = [
            ("wave_amplitude", &h.wave_amplitude, "wavy"),
            ("wave_length", &h.wave_length, "wavy"),
            ("curl_radius", &h.curl_radius, "curly"),
            ("curl_pitch", &h.curl_pitch, "curly"),
        ];
        if let Some((field, Some(span), owner)) = params
            .iter()
            .find(|(_, v, owner)| v.is_some() && *owner != name)
        {
            let why = format!("is read by style = \"{owner}\" only, and the style is \"{name}\"");
            return Err(self.err(span, format!("head.{field}"), why));
        }
        let curl = "a curl tighter than 1 mm or looser than 1 m is not hair's";
        match name {
            "straight" => Ok(Style::Straight),
            "wavy" => Ok(Style::Wavy {
                amplitude: self.optional_within(
                    &h.wave_amplitude,
                    "head.wave_amplitude",
                    40.0,
                    (0.0, super::MAX_CURVATURE),
                    false,
                    " rad/m",
                    "a bend radius of 0.1 mm or more",
                )?,
                wavelength: self.optional_within(
                    &h.wave_length,
                    "head.wave_length",
                    0.04,
                    (1e-3, MAX_LENGTH),
                    false,
                    " m",
                    curl,
                )?,
            }),
            "curly" => Ok(Style::Curly {
                radius: self.optional_within(
                    &h.curl_radius,
                    "head.curl_radius",
                    0.005,
                    (1e-3, 1.0),
                    false,
                    " m",
                    curl,
                )?,
                pitch: self.optional_within(
                    &h.curl_pitch,
                    "head.curl_pitch",
                    0.01,
                    (0.0, 1.0),
                    false,
                    " m",
                    curl,
                )?,
            }),
            other => {
                let span = h.style.as_ref().expect("a named style was given");
                Err(self.err(
                    span,
                    "head.style",
                    format!("unknown style {other:?}; use straight, wavy or curly"),
                ))
            }
        }
    }
}
