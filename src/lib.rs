//! hairhandle: haptic hairstyling with Super-Helix hair strands.
pub mod model;
pub mod dynamics;
pub mod ida;
