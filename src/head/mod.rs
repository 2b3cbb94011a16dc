//! A head of hair: the scalp and the guide strands grown from it.
//!
//! The scalp is an ellipsoid ([`Ellipsoid::head`] by default); guides grow from a region of it
//! ([`Region`]: a cap around the crown with a hairline over the face) with a count, a length
//! range, a hair type, a style (straight, wavy, curly) and a tilt ([`GuideSpec`]). Every
//! guide is an ordinary [`StrandModel`](crate::model::StrandModel). For drawing, many more
//! render strands are interpolated from the guides' centrelines ([`RenderHair`]).

mod guides;
mod render;
mod scalp;

pub use guides::{grow, GuideSpec, Head, HeadError, Region, Style, MAX_GUIDES};
pub use render::{
    render_roots, RenderError, RenderHair, RenderStrands, MAX_NEIGHBOURS, MAX_RENDER_STRANDS,
    MAX_SAMPLES,
};
pub use scalp::{Ellipsoid, SurfaceProbe};
