//! Centrelines for digital content creation tools: Wavefront OBJ polylines and USD
//! `BasisCurves` (ASCII `.usda`), both imported directly by Blender, Maya and Houdini.
//!
//! No maintained Rust crate writes USD or Alembic; both formats written here are plain text
//! with a fixed, small grammar (OBJ: `v x y z` and `l i j ...` with 1-based indices; USD:
//! a `BasisCurves` prim with `type = "linear"`, `curveVertexCounts`, `points` and `widths`).
//! Files are written to a temporary sibling and renamed into place, so an existing export is
//! never left half overwritten.

use nalgebra::Vector3;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// An export that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct ExportError {
    /// The file.
    pub path: PathBuf,
    /// The cause.
    pub source: std::io::Error,
}

/// One polyline per strand, root to tip (m, world frame).
pub type Curves = [Vec<Vector3<f64>>];

/// The curves as OBJ text: a vertex per point, a line element per strand. Coordinates in
/// metres with 9 significant digits (1 nm at 1 m: below any visible difference).
pub fn obj_text(curves: &Curves) -> String {
    let mut s = String::from("# hairhandle centrelines: one polyline (l) per strand, metres\n");
    for c in curves {
        for p in c {
            let _ = writeln!(s, "v {:.9e} {:.9e} {:.9e}", p.x, p.y, p.z);
        }
    }
    let mut first = 1usize;
    for (i, c) in curves.iter().enumerate() {
        let _ = write!(s, "o strand_{i}\nl");
        for k in 0..c.len() {
            let _ = write!(s, " {}", first + k);
        }
        s.push('\n');
        first += c.len();
    }
    s
}

/// The curves as a USD ASCII layer: one linear `BasisCurves` prim `/Hair/strands` with
/// `width` (m) at every point, `metersPerUnit = 1` and +z up.
pub fn usda_text(curves: &Curves, width: f64) -> String {
    let mut s = String::from(
        "#usda 1.0\n(\n    defaultPrim = \"Hair\"\n    metersPerUnit = 1\n    upAxis = \"Z\"\n)\n\n",
    );
    s.push_str("def Xform \"Hair\"\n{\n    def BasisCurves \"strands\"\n    {\n");
    s.push_str("        uniform token type = \"linear\"\n");
    let counts: Vec<String> = curves.iter().map(|c| c.len().to_string()).collect();
    let _ = writeln!(
        s,
        "        int[] curveVertexCounts = [{}]",
        counts.join(", ")
    );
    let points: Vec<String> = curves
        .iter()
        .flatten()
        .map(|p| format!("({:.9e}, {:.9e}, {:.9e})", p.x, p.y, p.z))
        .collect();
    let _ = writeln!(s, "        point3f[] points = [{}]", points.join(", "));
    let n: usize = curves.iter().map(Vec::len).sum();
    let widths = vec![format!("{width:e}"); n];
    let _ = writeln!(s, "        float[] widths = [{}] (", widths.join(", "));
    s.push_str("            interpolation = \"vertex\"\n        )\n    }\n}\n");
    s
}

/// Writes `curves` as `dir/stem.obj` and `dir/stem.usda` (USD widths `width`, m); returns
/// both paths.
pub fn write_curves(
    dir: &Path,
    stem: &str,
    curves: &Curves,
    width: f64,
) -> Result<[PathBuf; 2], ExportError> {
    let obj = dir.join(format!("{stem}.obj"));
    let usda = dir.join(format!("{stem}.usda"));
    write_atomically(&obj, &obj_text(curves))?;
    write_atomically(&usda, &usda_text(curves, width))?;
    Ok([obj, usda])
}

/// Writes `text` to `path` through a temporary sibling and a rename.
pub fn write_atomically(path: &Path, text: &str) -> Result<(), ExportError> {
    let err = |source| ExportError {
        path: path.to_owned(),
        source,
    };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f = std::fs::File::create(&tmp).map_err(err)?;
    f.write_all(text.as_bytes()).map_err(err)?;
    f.sync_all().map_err(err)?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(err)
}
