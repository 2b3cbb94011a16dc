//! Symbolic derivation of the Super-Helix equations of motion (filled by the code-generation work).
