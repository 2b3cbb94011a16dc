//! Report binary: what the scalp contact costs IDA, per guide, and how the statics settle each
//! guide. For every guide of a head scene (default `tests/fixtures/heads/small.toml`, or
//! `DIAG_SCENE`), as the haptic loop builds it (`SimConfig::with_head`, its tolerances):
//! the statics (`statics::rest_on_scalp`: iterations, rejected steps, residual, contacts; and
//! the previous method, Newton with a line search on `|R|` in 4 gravity steps, where it fails),
//! then IDA's counters over `DIAG_SECONDS` (0.5 s) in 2 ms outputs, free and on the scalp, from
//! `DIAG_START` = `rest` (the rest shape: it falls) or `settled` (the statics' result).
//! One parameter at a time: `DIAG_VEPS` (friction's `v_eps`, m/s), `DIAG_TAU` (penalty
//! relaxation time, s), `DIAG_MU`, `DIAG_ONSET` and `DIAG_K` (factors on the onset and the
//! stiffness), `DIAG_GUIDES=0,3`.
//!
//! `cargo run --release --example scalp_cost`
use hairhandle::integrate::{Integrator, Settings, Tolerances};
use hairhandle::interaction::{settle_on_scalp, triple_buffer, ContactCommand, SimConfig, SimLoop};
use hairhandle::loads::{ContactParams, ScalpContact};
use hairhandle::solver::solver_for_needs;
use std::time::Instant;

fn envf(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|s| s.parse().ok())
}

fn main() {
    let path = std::env::var("DIAG_SCENE").unwrap_or_else(|_| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/heads/small.toml"
        )
        .to_owned()
    });
    let scene = hairhandle::scene::Scene::load(std::path::Path::new(&path)).unwrap();
    let head = scene.head.as_ref().unwrap();
    let config = SimConfig::default().with_head(head);
    let kind = config.solver;
    let (rtol, atol) = (config.wisp.rtol, config.wisp.atol);
    let mut params = ContactParams::for_hair(config.hair);
    if let Some(v) = envf("DIAG_VEPS") {
        params.friction.slip_scale = v;
    }
    if let Some(tau) = envf("DIAG_TAU") {
        params.normal.damping = params.normal.stiffness * tau;
    }
    if let Some(mu) = envf("DIAG_MU") {
        params.friction.mu = mu;
    }
    if let Some(x) = envf("DIAG_ONSET") {
        params.normal.onset *= x;
    }
    if let Some(k) = envf("DIAG_K") {
        params.normal.stiffness *= k;
        params.normal.damping *= k;
    }
    let (_tx, rx) = triple_buffer(ContactCommand::initial(config.hair));
    let sim = SimLoop::new(config, rx, Vec::new(), 0.0).expect("simulation");
    let n = scene.strands.len();
    let guides: Vec<usize> = std::env::var("DIAG_GUIDES")
        .ok()
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|| (0..n).collect());
    let start = std::env::var("DIAG_START").unwrap_or_else(|_| "rest".into());
    let seconds = envf("DIAG_SECONDS").unwrap_or(0.5);
    for i in guides {
        let model = sim.strand_model(i).unwrap().clone();
        let t0 = Instant::now();
        let settled = settle_on_scalp(&model, head.head.scalp, params, kind);
        let settle_time = t0.elapsed().as_secs_f64();
        {
            let mut d = solver_for_needs(&model, kind, true).unwrap();
            let mut sc = ScalpContact::new(params, head.head.scalp, &model).unwrap();
            let r = hairhandle::statics::rest_on_scalp(
                d.as_mut(),
                &mut sc,
                &model.rest,
                1e-9 * model.ei,
            );
            match r {
                Ok((q, rep)) => {
                    let c = sc
                        .evaluate(
                            &q.iter()
                                .copied()
                                .chain(vec![0.0; q.len()])
                                .collect::<Vec<_>>(),
                            d.as_mut(),
                        )
                        .len();
                    println!("guide {i}: statics {rep:?} contacts {c}")
                }
                Err(e) => println!("guide {i}: statics error {e} tol {:.3e}", 1e-9 * model.ei),
            }
            // The previous method: Newton with a line search on |R|, gravity in 4 steps.
            let mut q = model.rest.clone();
            for step in 1..=4 {
                let mut scaled = model.clone();
                scaled.gravity *= step as f64 / 4.0;
                let mut d = solver_for_needs(&scaled, kind, true).unwrap();
                let mut sc = ScalpContact::new(params, head.head.scalp, &scaled).unwrap();
                match hairhandle::statics::equilibrium_under_load(
                    d.as_mut(),
                    &mut sc,
                    0.0,
                    &q,
                    1e-10 * model.ei,
                ) {
                    Ok(next) => q = next,
                    Err(e) => {
                        println!("guide {i}: old statics, gravity step {step}/4: {e}");
                        break;
                    }
                }
            }
        }
        let q0 = match (start.as_str(), &settled) {
            ("settled", Some(q)) => q.clone(),
            ("settled", None) => continue,
            _ => scene.strands[i].1.clone(),
        };
        let v0 = vec![0.0; q0.len()];
        for on in [false, true] {
            let dynamics = solver_for_needs(&model, kind, false).unwrap();
            let settings = Settings {
                steps_per_advance: 1_000_000,
                ..Settings::with_tolerances(Tolerances {
                    rtol,
                    atol,
                    analytic_jacobian: true,
                })
            };
            let load = on.then(|| ScalpContact::new(params, head.head.scalp, &model).unwrap());
            let mut ida = Integrator::start(dynamics, load, 0.0, &q0, &v0, &settings).unwrap();
            let wall = Instant::now();
            let frames = (seconds / 2e-3).round() as usize;
            let mut ok = true;
            let mut maxc = 0;
            for k in 1..=frames {
                if let Err(e) = ida.advance_to(k as f64 * 2e-3) {
                    println!("guide {i}: fail {e}");
                    ok = false;
                    break;
                }
                if on {
                    let (_, y, d, l) = ida.at_output();
                    maxc = maxc.max(l.as_mut().unwrap().evaluate(&y, d).len());
                }
            }
            let s = ida.ida_stats().unwrap();
            let (_, v) = ida.state();
            let speed = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            println!(
                "guide {i} settled={} ({settle_time:.3}s) scalp={on} ok={ok}: steps {} res {} nl {} ncf {} etf {} jac {} order {} h {:.2e} contacts {maxc} |v|max {speed:.1e} wall {:.2}s",
                settled.is_some(),
                s.steps, s.residual_evals, s.nonlinear_iters, s.nonlinear_conv_fails,
                s.error_test_fails, s.jacobian_evals, s.last_order, s.last_step,
                wall.elapsed().as_secs_f64()
            );
        }
    }
}
