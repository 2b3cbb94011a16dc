//! The strand model: parameters, hair types, and Super-Helix kinematics.

mod hair_type;
pub mod kinematics;
pub mod quadrature;
pub mod scalar;
pub mod series;
mod strand;

pub use hair_type::{FibreProperties, HairType};
pub use strand::{Bending, ModelError, ModelKind, StrandModel, MAX_QUADRATURE};
