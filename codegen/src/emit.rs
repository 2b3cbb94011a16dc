//! Optimisation and printing: Symbolica's evaluator (Horner schemes + common subexpression
//! elimination over all outputs of a kernel jointly), exported as an instruction list and
//! printed as straight-line Rust, plus the module around the kernels.

use crate::model::{Features, KernelDef};
use crate::spec::{hash_line, SolverSpec, TERM_NAMES, CODEGEN_VERSION};
use crate::template;
use crate::{KernelStats, Ops};
use std::fmt::Write;
use std::time::Instant;
use symbolica::atom::{Atom, AtomCore};
use symbolica::evaluate::{Instruction, Slot};

/// Horner scheme iterations of the optimiser (more gives fewer operations, slowly).
pub const HORNER_ITERATIONS: usize = 10;

/// Optimises one kernel and prints it as a Rust function.
pub fn kernel(def: KernelDef, derive_secs: f64) -> Result<(String, KernelStats), String> {
    let t0 = Instant::now();
    let params: Vec<Atom> = def.groups.iter().flat_map(|g| g.vars.iter().map(|v| v.ex.clone())).collect();
    let evaluator = Atom::evaluator_multiple(&def.outputs, &params)
        .cores(1)
        .horner_iterations(HORNER_ITERATIONS)
        .build()
        .map_err(|e| format!("kernel {}: evaluator: {e:?}", def.name))?
        .map_coeff(&|x| x.re.to_f64());
    // The exported list already reuses temporaries and outputs; they are printed as one
    // scratch array `t` (thousands of `let` bindings would nest debuginfo scopes beyond
    // rustc's stack).
    let exported = evaluator.export_instructions();
    let optimise_secs = t0.elapsed().as_secs_f64();
    if !exported.sub_evaluators.is_empty() {
        return Err(format!("kernel {}: unexpected sub-evaluators", def.name));
    }
    // Parameter slot -> Rust expression.
    let mut access = Vec::new();
    for g in &def.groups {
        for j in 0..g.vars.len() {
            access.push(format!("{}[{j}]", g.name));
        }
    }
    let slot = |s: &Slot| -> Result<String, String> {
        Ok(match s {
            Slot::Param(i) => access.get(*i).cloned().ok_or("parameter out of range")?,
            Slot::Const(i) => literal(*exported.constants.get(*i).ok_or("constant out of range")?),
            Slot::Temp(i) => format!("t[{i}]"),
            Slot::Out(i) => format!("o[{i}]"),
        })
    };
    let target = |s: &Slot| -> Result<String, String> {
        match s {
            Slot::Temp(i) => Ok(format!("t[{i}]")),
            Slot::Out(i) => Ok(format!("o[{i}]")),
            other => Err(format!("kernel {}: cannot assign to {other:?}", def.name)),
        }
    };
    // Size of the scratch: the largest temporary index used (do not trust a count).
    let mut temps = exported.temporary_count.max(1);
    let mut see = |s: &Slot| {
        if let Slot::Temp(i) = s {
            temps = temps.max(i + 1);
        }
    };
    for ins in &exported.instructions {
        match ins {
            Instruction::Add(o, a, _) | Instruction::Mul(o, a, _) => {
                see(o);
                a.iter().for_each(&mut see);
            }
            Instruction::Pow(o, b, _, _) | Instruction::Assign(o, b) => {
                see(o);
                see(b);
            }
            _ => {}
        }
    }
    let mut ops = Ops::default();
    let mut body = String::new();
    for ins in &exported.instructions {
        let line = match ins {
            Instruction::Add(o, args, _) => {
                ops.add += args.len().saturating_sub(1);
                let a: Result<Vec<String>, String> = args.iter().map(&slot).collect();
                format!("{} = {};", target(o)?, a?.join(" + "))
            }
            Instruction::Mul(o, args, _) => {
                ops.mul += args.len().saturating_sub(1);
                let a: Result<Vec<String>, String> = args.iter().map(&slot).collect();
                format!("{} = {};", target(o)?, a?.join(" * "))
            }
            Instruction::Pow(o, b, e, _) => {
                let b = slot(b)?;
                match *e {
                    2 => {
                        ops.mul += 1;
                        format!("{} = {b} * {b};", target(o)?)
                    }
                    -1 => {
                        ops.other += 1;
                        format!("{} = 1.0 / {b};", target(o)?)
                    }
                    e => {
                        ops.other += 1;
                        format!("{} = {b}.powi({e});", target(o)?)
                    }
                }
            }
            Instruction::Assign(o, v) => format!("{} = {};", target(o)?, slot(v)?),
            other => return Err(format!("kernel {}: unsupported instruction {other}", def.name)),
        };
        body += "    ";
        body += &line;
        body += "\n";
    }
    let inputs = params.len();
    let outputs = exported.output_count;
    let mut sig = Vec::new();
    for g in &def.groups {
        sig.push(format!("{}: &[f64; {}]", g.name, g.vars.len()));
    }
    sig.push(format!("o: &mut [f64; {outputs}]"));
    let mut code = String::new();
    writeln!(code, "/// {}", def.doc).unwrap();
    writeln!(
        code,
        "/// {inputs} inputs, {outputs} outputs; {} additions, {} multiplications, {} other.",
        ops.add, ops.mul, ops.other
    )
    .unwrap();
    writeln!(code, "#[inline(never)]").unwrap();
    writeln!(code, "pub(crate) fn {}({}) {{", def.name, sig.join(", ")).unwrap();
    writeln!(code, "    let mut t = [0.0f64; {}];", temps).unwrap();
    code += &body;
    code += "}\n\n";
    let stats =
        KernelStats { name: def.name.to_string(), inputs, outputs, ops, derive_secs, optimise_secs };
    Ok((code, stats))
}

/// A constant as a Rust `f64` literal that round-trips.
fn literal(x: f64) -> String {
    let s = format!("{x:?}");
    if s.starts_with('-') {
        format!("({s})")
    } else {
        s
    }
}

/// The kernel module shared by all solvers with the same kernel key.
pub fn kernel_module(spec: &SolverSpec, hash: u64, kernels: &str, stats: &[KernelStats]) -> String {
    let key = spec.kernel_key();
    let mut h = String::new();
    writeln!(
        h,
        "// @generated by hairhandle-codegen {CODEGEN_VERSION} ({key}). Do not edit; regenerate: \
         cargo run -p hairhandle-codegen --release -- --all"
    )
    .unwrap();
    h += &hash_line(hash);
    h += "\n";
    writeln!(h, "//! Per-segment kernels `{key}`, derived by Symbolica from `codegen/src/model.rs` and printed").unwrap();
    h += "//! from its optimised instruction list (Horner schemes + common subexpressions over all\n";
    h += "//! outputs of a kernel). Shared by every solver with this quadrature and these in-segment\n";
    h += "//! terms; the recursion over segments is in the solver files.\n//!\n";
    h += &ops_table(stats);
    h += "#![allow(clippy::all, clippy::pedantic, unused_variables, unused_mut, unused_parens)]\n";
    h += "// Generated straight-line code: lints about style do not apply.\n\n";
    format!("{h}{kernels}")
}

fn ops_table(stats: &[KernelStats]) -> String {
    let mut h = String::new();
    h += "//! | kernel | inputs | outputs | add | mul | other | total |\n";
    h += "//! |---|---|---|---|---|---|---|\n";
    for s in stats {
        writeln!(
            h,
            "//! | `{}` | {} | {} | {} | {} | {} | {} |",
            s.name,
            s.inputs,
            s.outputs,
            s.ops.add,
            s.ops.mul,
            s.ops.other,
            s.ops.total()
        )
        .unwrap();
    }
    h
}

/// The solver module: header and driver (the kernels are in [`kernel_module`]).
pub fn module(spec: &SolverSpec, feat: &Features, hash: u64, stats: &[KernelStats]) -> Result<String, String> {
    let n = spec.segments;
    let mut h = String::new();
    writeln!(
        h,
        "// @generated by hairhandle-codegen {CODEGEN_VERSION} ({}). Do not edit; regenerate: {}",
        spec.name(),
        spec.regenerate_command()
    )
    .unwrap();
    h += &hash_line(hash);
    h += "\n";
    writeln!(h, "//! Generated Super-Helix solver `{}` (Symbolica derivation, see `codegen/src/model.rs`).", spec.name()).unwrap();
    h += "//!\n";
    let present: Vec<&str> =
        TERM_NAMES.iter().zip(spec.terms.flags()).filter(|(_, b)| *b).map(|(t, _)| *t).collect();
    let absent: Vec<&str> =
        TERM_NAMES.iter().zip(spec.terms.flags()).filter(|(_, b)| !*b).map(|(t, _)| *t).collect();
    writeln!(
        h,
        "//! Specification: {n} segments, {} Gauss-Legendre points per segment, {} lengths;",
        spec.quadrature,
        match spec.lengths {
            crate::spec::Lengths::Uniform => "uniform",
            crate::spec::Lengths::Given => "given (per segment)",
        }
    )
    .unwrap();
    writeln!(h, "//! terms present: {}; absent: {}.", list(&present), list(&absent)).unwrap();
    h += "//! Equations: `docs/discretisation.md`, computed as a per-segment forward pass (kinematics\n";
    h += "//! and own loads) and a backward pass (loads beyond, projection), both O(N); the Jacobian\n";
    h += "//! propagates 4 tangents per segment (O(N^2)); the mass matrix 2 columns per segment.\n";
    h += "//!\n";
    writeln!(h, "//! Kernels (`{}`), optimised by Symbolica (Horner + CSE over all outputs), per call:", spec.kernel_module()).unwrap();
    h += "//!\n";
    h += &ops_table(stats);
    let get = |name: &str| stats.iter().find(|s| s.name == name).map(|s| s.ops.total()).unwrap_or(0);
    let contact_ops = if feat.contact { get("contact") } else { 0 };
    writeln!(
        h,
        "//!\n//! Per residual: {n} x (`fwd` + `bwd`) = {} kernel operations (+ {} f-family evaluations{}).",
        n * (get("fwd") + get("bwd")),
        n * (spec.quadrature + 1),
        if feat.contact { format!(", + {contact_ops} with a contact") } else { String::new() }
    )
    .unwrap();
    writeln!(
        h,
        "//! Per Jacobian: residual + {n} x `fwd_dk` + {} x `fwd_jvp` + {} x `bwd` + {n} x `bwd_dk` = {} kernel operations.",
        n * (n - 1) / 2,
        4 * n * n,
        n * (get("fwd") + get("bwd") + get("fwd_dk") + get("bwd_dk"))
            + n * (n - 1) / 2 * get("fwd_jvp")
            + 4 * n * n * get("bwd")
    )
    .unwrap();
    h += "#![allow(clippy::all, clippy::pedantic, unused_variables, unused_mut, unused_parens)]\n";
    h += "// Generated straight-line code: lints about style do not apply.\n\n";
    let node_consts = {
        let mut v = vec!["u", "model.rho_a * w"];
        if feat.drag {
            v.push("model.nu * w");
        }
        if feat.rot_inertia {
            v.push("model.rho_i * w");
        }
        v.join(", ")
    };
    let ops_list: Vec<String> = stats.iter().map(|s| format!("(\"{}\", {})", s.name, s.ops.total())).collect();
    let flags = spec.terms.flags();
    let mut values: Vec<(&str, String)> = vec![
        ("N", n.to_string()),
        ("G", spec.quadrature.to_string()),
        ("S", feat.state_width().to_string()),
        ("NW", feat.node_width().to_string()),
        ("NAME", spec.name()),
        ("NODE_CONSTS", node_consts),
        ("OPS", ops_list.join(", ")),
        (
            "LENGTHS",
            match spec.lengths {
                crate::spec::Lengths::Uniform => "Uniform".into(),
                crate::spec::Lengths::Given => "Given".into(),
            },
        ),
    ];
    for (name, f) in TERM_NAMES.iter().zip(flags) {
        values.push((name, f.to_string()));
    }
    values.push(("KERNELS", spec.kernel_module()));
    let names: Vec<&str> = stats.iter().map(|s| s.name.as_str()).collect();
    values.push(("KERNEL_NAMES", names.join(", ")));
    let driver = template::fill(&template::preprocess(template::DRIVER, spec)?, &values)?;
    Ok(format!("{h}{driver}"))
}

fn list(v: &[&str]) -> String {
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}
