//! The numbers a user reads after a run, in the units they read them in
//! (kN, m/h, g), shared by `simulate`, `sweep` and `validate`.

use serde_json::{json, Value};
use surfvib_plant::offline::RunResult;
use surfvib_shared::units::{m_per_s_to_m_per_h, n_to_kn};

/// Statistics of one run as JSON (keys carry their units).
pub fn run_json(r: &RunResult) -> Value {
    let s = &r.stats;
    let intervals: Vec<Value> = r
        .profile
        .grade_intervals()
        .into_iter()
        .map(|(a, b, g)| json!({"from_m": a, "to_m": b, "grade": g.number()}))
        .collect();
    let max_grade = r.profile.grades().into_iter().max().map(|g| g.number());
    json!({
        "wob_mean_kn": n_to_kn(s.wob_mean),
        "wob_std_kn": n_to_kn(s.wob_std),
        "wob_min_kn": n_to_kn(s.wob_min),
        "wob_max_kn": n_to_kn(s.wob_max),
        "rop_mean_m_per_h": m_per_s_to_m_per_h(s.rop_mean),
        "hook_load_mean_kn": n_to_kn(s.hook_load_mean),
        "wall_friction_mean_kn": n_to_kn(s.wall_friction_mean),
        "top_power_mean_w": s.top_power_mean,
        "off_bottom_fraction": s.off_bottom_fraction,
        "drilled_m": s.drilled,
        "rms_max_g": r.profile.rms_max_g(),
        "rms_near_bit_g": r.profile.rms_near_bit_g(),
        "max_grade": max_grade,
        "grade_intervals": intervals,
        "steps": r.steps,
        "vibrator": vibrator_json(r),
    })
}

/// The envelope and how it bound after the settle time (`null` for an
/// ideal force source): the fraction of the statistics time each limit cut
/// the force, the peaks reached and the limit that bound longest.
fn vibrator_json(r: &RunResult) -> Value {
    let Some((spec, sat)) = r.vibrator else {
        return Value::Null;
    };
    let t = r.stats.time.max(f64::MIN_POSITIVE);
    json!({
        "stroke_m": spec.stroke,
        "max_piston_speed_m_s": spec.max_speed,
        "max_force_kn": n_to_kn(spec.max_force),
        "max_power_kw": spec.max_power * 1e-3,
        "bound_fraction": {
            "stroke": sat.stroke_s / t,
            "speed": sat.speed_s / t,
            "force": sat.force_s / t,
            "power": sat.power_s / t,
            "any": sat.any_fraction(r.stats.time),
            "overrun": sat.overrun_s / t,
        },
        "limited_by": sat.longest_binding(),
        "peak_stroke_m": sat.peak_stroke,
        "peak_piston_speed_m_s": sat.peak_speed,
        "peak_force_kn": n_to_kn(sat.peak_force),
        "peak_power_kw": sat.peak_power * 1e-3,
    })
}

/// One line on the envelope for text output: the fraction of the time it
/// cut the force and by which limit, and the stroke used; `None` for an
/// ideal force source.
pub fn vibrator_text(r: &RunResult) -> Option<String> {
    let (spec, sat) = r.vibrator?;
    let bound = match sat.longest_binding() {
        Some(name) => format!(
            "envelope cut the force {:.1}% of the time (mostly {name})",
            100.0 * sat.any_fraction(r.stats.time)
        ),
        None => "envelope never bound".to_string(),
    };
    Some(format!(
        "{bound}; peak stroke {:.1} of {:.1} mm, piston speed {:.3} of {:.3} m/s, force {:.1} of {:.1} kN, power {:.1} of {:.1} kW",
        sat.peak_stroke * 1e3,
        spec.stroke * 1e3,
        sat.peak_speed,
        spec.max_speed,
        n_to_kn(sat.peak_force),
        n_to_kn(spec.max_force),
        sat.peak_power * 1e-3,
        spec.max_power * 1e-3,
    ))
}

/// Grade intervals as the paper's Table 2 writes them: "0~1230 g0, ~1755 g1, ...".
pub fn intervals_text(r: &RunResult) -> String {
    r.profile
        .grade_intervals()
        .into_iter()
        .enumerate()
        .map(|(i, (a, b, g))| {
            if i == 0 {
                format!("{a:.0}~{b:.0} m: {g}")
            } else {
                format!("~{b:.0} m: {g}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}
