//! The solver driver: a Rust template (`driver.tmpl`) specialised per specification.
//!
//! The template holds the O(N) recursion (forward kinematics pass, backward load pass, the
//! tangent passes of the Jacobian and the mass matrix) that calls the derived kernels.
//! Sections between `//#if TERM` and `//#endif` (with an optional `//#else`) are kept only
//! when the term is present (`uniform` stands for uniform lengths), so absent terms leave no
//! code behind; `@KEY@` placeholders are replaced by values.

use crate::spec::{Lengths, SolverSpec, TERM_NAMES};

/// The template text.
pub const DRIVER: &str = include_str!("driver.tmpl");

/// Whether the condition `name` holds for `spec`.
fn holds(spec: &SolverSpec, name: &str) -> Result<bool, String> {
    if name == "uniform" {
        return Ok(spec.lengths == Lengths::Uniform);
    }
    let i = TERM_NAMES.iter().position(|t| *t == name).ok_or_else(|| format!("driver.tmpl: unknown condition `{name}`"))?;
    Ok(spec.terms.flags()[i])
}

/// Keeps or drops the conditional sections of `text` for `spec`.
pub fn preprocess(text: &str, spec: &SolverSpec) -> Result<String, String> {
    let mut out = String::with_capacity(text.len());
    // Stack of (condition value, in else branch).
    let mut stack: Vec<(bool, bool)> = Vec::new();
    for line in text.lines() {
        let t = line.trim();
        if let Some(cond) = t.strip_prefix("//#if ") {
            stack.push((holds(spec, cond.trim())?, false));
            continue;
        }
        if t == "//#else" {
            let top = stack.last_mut().ok_or("driver.tmpl: //#else without //#if")?;
            top.1 = true;
            continue;
        }
        if t == "//#endif" {
            stack.pop().ok_or("driver.tmpl: //#endif without //#if")?;
            continue;
        }
        if stack.iter().all(|&(v, in_else)| v != in_else) {
            out.push_str(line);
            out.push('\n');
        }
    }
    if !stack.is_empty() {
        return Err("driver.tmpl: unterminated //#if".into());
    }
    Ok(out)
}

/// Replaces every `@KEY@` by its value; fails on a placeholder left over.
pub fn fill(text: &str, values: &[(&str, String)]) -> Result<String, String> {
    let mut s = text.to_string();
    for (k, v) in values {
        s = s.replace(&format!("@{k}@"), v);
    }
    if let Some(i) = s.find('@') {
        let end = s[i + 1..].find('@').map(|j| i + 2 + j).unwrap_or(s.len()).min(i + 40);
        if s[i + 1..end.saturating_sub(1)].chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!("driver.tmpl: unfilled placeholder {}", &s[i..end]));
        }
    }
    Ok(s)
}
