//! The head both head benches comb (`head_lod`, `haptic_loop`'s head session): included by
//! path, so a bench takes only this piece.

use hairhandle::head::{Ellipsoid, GuideSpec, Head, Region, Style};
use hairhandle::model::{HairType, ModelKind};
use nalgebra::{UnitQuaternion, Vector3};

/// Height (m) of the teeth's tips over the top of the scalp: in the hair lying there (the
/// 15 mm teeth catch what stands off the scalp).
pub const TIP_ABOVE_SCALP: f64 = 0.001;

/// `n` wavy GA1 guides, 12 to 20 cm, 10 segments, over the default scalp (as
/// `scenes/head.toml`).
pub fn wavy_head(n: usize) -> Head {
    Head {
        scalp: Ellipsoid::head(),
        region: Region::default(),
        spec: GuideSpec {
            count: n,
            length: (0.12, 0.2),
            segments: 10,
            hair: HairType::GA1,
            style: Style::Wavy {
                amplitude: 30.0,
                wavelength: 0.05,
            },
            tilt: 60f64.to_radians(),
        },
        model: ModelKind::SuperHelix2,
    }
}

/// Teeth pointing down (-z), the row of teeth across a stroke along x (the row along y).
pub fn teeth_down() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2)
}
