//! `hairhandle` command line.
fn main() {}
