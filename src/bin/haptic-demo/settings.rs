//! Session settings: from the command line, and to and from a recording's schedule (so a
//! replay rebuilds exactly the wisp and loops that were recorded).

use hairhandle::interaction::{ForceLaw, InteractionConfig};
use hairhandle::model::{HairType, ModelKind};
use hairhandle::solver::SolverKind;

/// The settings a session depends on, as `key=value` pairs.
pub fn config_to_meta(c: &InteractionConfig) -> Vec<(String, String)> {
    let w = &c.sim.wisp;
    let kv = |k: &str, v: String| (k.to_owned(), v);
    vec![
        kv("hair", c.sim.hair.name().to_owned()),
        kv("strands", w.strands.to_string()),
        kv("spacing", w.spacing.to_string()),
        kv("length", w.length.to_string()),
        kv("segments", w.segments.to_string()),
        kv("rest_bend", w.rest_bend.to_string()),
        kv("rotational_inertia", w.rotational_inertia.to_string()),
        kv("rtol", w.rtol.to_string()),
        kv("atol", w.atol.to_string()),
        kv("model", w.model.to_string()),
        kv("solver", c.sim.solver.to_string()),
        kv("law", c.sim.law.to_string()),
        kv("fibres", w.fibres.to_string()),
        kv("ramp", c.sim.coupling.ramp.to_string()),
        kv("period", c.period.to_string()),
        kv("sim_frame", c.sim_frame.to_string()),
    ]
}

/// `base` with every setting found in `meta`; an unknown key or a bad value is an error naming
/// it (a replay with other settings would not reproduce the session).
pub fn config_from_meta(
    meta: &[(String, String)],
    base: &InteractionConfig,
) -> Result<InteractionConfig, String> {
    let mut c = base.clone();
    for (k, v) in meta {
        let bad = |why: &str| format!("schedule setting {k}={v}: {why}");
        let num = || v.parse::<f64>().map_err(|e| bad(&e.to_string()));
        let int = || v.parse::<usize>().map_err(|e| bad(&e.to_string()));
        let w = &mut c.sim.wisp;
        match k.as_str() {
            "hair" => c.sim.hair = HairType::parse(v).ok_or_else(|| bad("unknown hair type"))?,
            "strands" => w.strands = int()?,
            "spacing" => w.spacing = num()?,
            "length" => w.length = num()?,
            "segments" => w.segments = int()?,
            "rest_bend" => w.rest_bend = num()?,
            "rotational_inertia" => {
                w.rotational_inertia = v.parse().map_err(|_| bad("expected true or false"))?
            }
            "rtol" => w.rtol = num()?,
            "atol" => w.atol = num()?,
            "model" => w.model = v.parse::<ModelKind>().map_err(|e| bad(&e))?,
            "solver" => c.sim.solver = v.parse::<SolverKind>().map_err(|e| bad(&e))?,
            "law" => c.sim.law = v.parse::<ForceLaw>().map_err(|e| bad(&e))?,
            "fibres" => w.fibres = num()?,
            // Recordings before the wisp scale gave the strand's share of the law instead.
            "share" => w.fibres = 1.0 / num()?,
            "ramp" => c.sim.coupling.ramp = num()?,
            "period" => c.period = num()?,
            "sim_frame" => c.sim_frame = num()?,
            _ => return Err(bad("unknown setting")),
        }
    }
    c.sim.wisp.validate().map_err(|e| e.to_string())?;
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(c.period)
        && ok(c.sim_frame)
        && c.sim.coupling.ramp.is_finite()
        && c.sim.coupling.ramp >= 0.0)
    {
        return Err("schedule settings: period and sim_frame must be > 0, ramp >= 0".to_owned());
    }
    Ok(c)
}
