//! A head of hair: the scalp and the guide strands grown from it.
//!
//! The scalp is an ellipsoid ([`Ellipsoid::head`] by default) or a closed triangle mesh read from
//! an OBJ file ([`ScalpMesh`]; [`Scalp`] is either); guides grow from a region of it
//! ([`Region`]: a cap around the crown with a hairline over the face) with a count, a length
//! range, a hair type, a style (straight, wavy, curly) and a tilt ([`GuideSpec`]). Every
//! guide is an ordinary [`StrandModel`](crate::model::StrandModel). For drawing, many more
//! render strands are interpolated from the guides' centrelines ([`RenderHair`]).

mod guides;
mod mesh;
mod render;
mod scalp;

pub use guides::{
    grow, grow_on_mesh, mesh_roots, GuideSpec, Head, HeadError, Region, Style, MAX_GUIDES,
};
pub use mesh::{
    icosphere_chord_depth, Closest, Feature, MeshError, Point, ScalpMesh, LEAF_SIZE,
    MAX_MESH_BYTES, MAX_TRIANGLES,
};
pub use render::{
    render_roots, render_roots_on, RenderError, RenderHair, RenderStrands, MAX_NEIGHBOURS,
    MAX_RENDER_STRANDS, MAX_SAMPLES,
};
pub use scalp::{Ellipsoid, Scalp, SurfaceProbe};
