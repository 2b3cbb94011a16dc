//! Optimisation and printing: Symbolica's evaluator (Horner schemes + common subexpression
//! elimination over all outputs of a kernel jointly), exported as an instruction list and
//! printed as straight-line Rust, plus the module around the kernels.

use crate::model::{Features, KernelDef};
use crate::spec::{Model, SetKey, CODEGEN_VERSION};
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
    let params: Vec<Atom> = def
        .groups
        .iter()
        .flat_map(|g| g.vars.iter().map(|v| v.ex.clone()))
        .collect();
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
            other => {
                return Err(format!(
                    "kernel {}: unsupported instruction {other}",
                    def.name
                ))
            }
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
    let stats = KernelStats {
        name: def.name.to_string(),
        inputs,
        outputs,
        ops,
        derive_secs,
        optimise_secs,
    };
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

/// The kernel module of `key`: header, kernels, and the `SET` constant that hands them and
/// their layout to the generic recursion (`src/solver/recursion.rs`).
pub fn kernel_module(
    key: &SetKey,
    feat: &Features,
    kernels: &str,
    stats: &[KernelStats],
) -> String {
    let name = key.name();
    let mut h = String::new();
    writeln!(
        h,
        "// @generated by hairhandle-codegen {CODEGEN_VERSION} ({name}). Do not edit; regenerate: {}",
        key.regenerate_command()
    )
    .unwrap();
    writeln!(h, "//! Per-segment kernels `{name}`, derived by Symbolica from `codegen/src/model.rs` and printed").unwrap();
    h += "//! from its optimised instruction list (Horner schemes + common subexpressions over all\n";
    h += "//! outputs of a kernel). One set serves every segment count: the recursion over segments\n";
    h += "//! is `src/solver/recursion.rs`.\n//!\n";
    h += &ops_table(stats);
    h += "#![allow(clippy::all, clippy::pedantic, unused_variables, unused_mut, unused_parens)]\n";
    h += "// Generated straight-line code: lints about style do not apply.\n\n";
    format!("{h}{kernels}{}", set_constant(key, feat, stats))
}

/// The `Set` type and its constant: key, layout, operation counts and the kernels behind slice signatures
/// (each converts to its fixed-size arrays once, so a wrong length fails loudly).
fn set_constant(set: &SetKey, feat: &Features, stats: &[KernelStats]) -> String {
    let mut s = String::new();
    // The 2-DOF sets take the trait's default model (their files predate the 3-DOF model).
    if set.model != Model::SuperHelix2 {
        writeln!(
            s,
            "const MODEL: crate::solver::spec::Model = crate::solver::spec::Model::{:?};",
            set.model
        )
        .unwrap();
    }
    let key = &set.kernels;
    s += "const SET: crate::solver::KernelSet = crate::solver::KernelSet {\n";
    writeln!(
        s,
        "    key: crate::solver::spec::KernelKey {{ quadrature: {}, drag: {}, rot_inertia: {}, contact: {} }},",
        key.quadrature, key.drag, key.rot_inertia, key.contact
    )
    .unwrap();
    writeln!(s, "    state: {},", feat.state_width()).unwrap();
    writeln!(s, "    node: {},", feat.node_width()).unwrap();
    let l = crate::model::fwd_layout(feat);
    writeln!(
        s,
        "    fwd_layout: crate::solver::FwdLayout {{ state: {}, length: {}, nodes: {}, node_f: {}, end_f: {}, inputs: {}, outputs: {} }},",
        l.state, l.length, l.nodes, l.node_f, l.end_f, l.inputs, l.outputs
    )
    .unwrap();
    let ops: Vec<String> = stats
        .iter()
        .map(|k| format!("(\"{}\", {})", k.name, k.ops.total()))
        .collect();
    writeln!(s, "    ops: &[{}],", ops.join(", ")).unwrap();
    let conv = |n: &str| format!("{n}.try_into().expect(\"kernel layout\")");
    writeln!(s, "    fwd: |p, o| fwd({}, {}),", conv("p"), conv("o")).unwrap();
    writeln!(
        s,
        "    fwd_acc: |p, o| fwd_acc({}, {}),",
        conv("p"),
        conv("o")
    )
    .unwrap();
    writeln!(
        s,
        "    fwd_dk: |p, cj, o| fwd_dk({}, &[cj], {}),",
        conv("p"),
        conv("o")
    )
    .unwrap();
    writeln!(
        s,
        "    fwd_jvp: |p, dp, o| fwd_jvp({}, {}, {}),",
        conv("p"),
        conv("dp"),
        conv("o")
    )
    .unwrap();
    writeln!(s, "    bwd: |b, o| bwd({}, {}),", conv("b"), conv("o")).unwrap();
    writeln!(
        s,
        "    bwd_dk: |b, o| bwd_dk({}, {}),",
        conv("b"),
        conv("o")
    )
    .unwrap();
    writeln!(s, "    place: |x, o| place({}, {}),", conv("x"), conv("o")).unwrap();
    if feat.contact {
        s += "    contact: Some(crate::solver::ContactKernels {\n";
        writeln!(
            s,
            "        eval: |c, o| contact({}, {}),",
            conv("c"),
            conv("o")
        )
        .unwrap();
        writeln!(
            s,
            "        dk: |c, o| contact_dk({}, {}),",
            conv("c"),
            conv("o")
        )
        .unwrap();
        s += "    }),\n";
    } else {
        s += "    contact: None,\n";
    }
    s += "};\n";
    let body: String = s.lines().map(|l| format!("    {l}\n")).collect();
    format!(
        "\n/// This kernel set, its layout and its kernels, for the generic recursion.\npub(crate) struct Set;\n\n\
         impl crate::solver::Kernels for Set {{\n{body}}}\n"
    )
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
