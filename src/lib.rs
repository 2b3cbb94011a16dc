//! hairhandle: haptic hairstyling with Super-Helix hair strands.
pub mod ida;
