//! hairhandle: haptic hairstyling with Super-Helix hair strands.
pub mod model;
pub mod dynamics;
pub mod scene;
pub mod simulation;
pub mod statics;
pub mod validation;
pub mod output;
pub mod ida;
pub mod haptics;
pub mod solver;
pub mod interaction;
pub mod report;
pub mod font;
