//! The JSON answers both front ends give (the `trislide` command's `--json` and the Python
//! package's result objects), in millimetres and degrees: the machine described, a pose's
//! singularity report, the single-axis ranges, a design's result. Behind the `json` feature
//! (`serde_json`).

use serde_json::{Map, Value, json};

use crate::description::plan_file::PlanFile;
use crate::design::{ContinuousOptimum, Experiment, Outcome, Plan, Response, Run, SignalToNoise};
use crate::error::{Result, Violation};
use crate::geometry::Platform;
use crate::kinematics::inverse::inverse_kinematics;
use crate::machine::Machine;
use crate::pose::{JointVector, Pose};
use crate::workspace::{Axis, AxisExtent, SingleAxisRanges, singularity_crossings};

/// The pose as a JSON object `{"x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"}`.
#[must_use]
pub fn pose_json(pose: &Pose) -> Value {
    pose_mm_deg_json(&pose.to_mm_deg())
}

/// `[x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg]` as the JSON object of [`pose_json`].
#[must_use]
pub fn pose_mm_deg_json(v: &[f64; 6]) -> Value {
    json!({
        "x_mm": v[0], "y_mm": v[1], "z_mm": v[2],
        "roll_deg": v[3], "pitch_deg": v[4], "yaw_deg": v[5],
    })
}

/// The joint vector as a JSON object `{"d1_mm", .., "l3_mm"}`.
#[must_use]
pub fn joints_json(q: &JointVector) -> Value {
    let v = q.to_mm();
    json!({
        "d1_mm": v[0], "d2_mm": v[1], "d3_mm": v[2],
        "l1_mm": v[3], "l2_mm": v[4], "l3_mm": v[5],
    })
}

/// One violation as JSON: its code, leg(s), value, bound and excess in mm or degrees.
#[must_use]
pub fn violation_json(v: &Violation) -> Value {
    let (value, bound, excess, unit) = v.in_display_units();
    json!({
        "limit": v.code(),
        "leg": v.leg,
        "other_leg": v.other_leg,
        "value": value,
        "bound": bound,
        "excess": excess,
        "unit": unit,
        "message": v.to_string(),
    })
}

/// An actuator's rating in the description's units: N, mm/s, mm/s².
fn rating_json(r: &crate::dynamics::Rating) -> Value {
    json!({
        "peak_force_N": r.peak_force,
        "continuous_force_N": r.continuous_force,
        "max_speed_mm_s": r.max_speed * 1e3,
        "max_acceleration_mm_s2": r.max_acceleration * 1e3,
    })
}

/// The resolved machine as `trislide describe --json` prints it: name, symmetric parameters
/// (or `null`), radii, leg length range, slideways, platform joints, limits, the home joint
/// vector (mm and degrees) and the actuators' ratings.
///
/// # Errors
/// Only when the library rejects the home pose (never for a loaded machine).
pub fn describe_json(machine: &Machine) -> Result<Value> {
    let platform = &machine.platform;
    let home = inverse_kinematics(platform, &Pose::HOME)?;
    let [l_min, l_max] = platform.leg_length_range();
    let slideways: Vec<_> = platform
        .slideways()
        .iter()
        .map(|s| {
            let e = s.end();
            json!({
                "start_mm": [s.start.x * 1e3, s.start.y * 1e3, s.start.z * 1e3],
                "end_mm": [e.x * 1e3, e.y * 1e3, e.z * 1e3],
                "direction": [s.direction.x, s.direction.y, s.direction.z],
                "travel_mm": s.length * 1e3,
            })
        })
        .collect();
    let joints: Vec<_> = platform
        .platform_joints()
        .iter()
        .map(|p| json!([p.x * 1e3, p.y * 1e3, p.z * 1e3]))
        .collect();
    let limits = platform.limits();
    let geometry = platform.symmetric_geometry().map(|g| {
        json!({
            "platform_height_mm": g.platform_height * 1e3,
            "base_height_mm": g.base_height * 1e3,
            "home_height_mm": g.home_height * 1e3,
            "leg_stroke_mm": g.leg_stroke * 1e3,
            "slide_range_mm": g.slide_range * 1e3,
            "leg_min_length_mm": l_min * 1e3,
        })
    });
    let value = json!({
        "name": platform.name(),
        "geometry": geometry,
        "r_p_mm": platform.platform_radius() * 1e3,
        "r_s_mm": platform.slideway_radius() * 1e3,
        "home_height_mm": platform.home_height() * 1e3,
        "leg_length_mm": {"min": l_min * 1e3, "max": l_max * 1e3},
        "slideways": slideways,
        "platform_joints_mm": joints,
        "limits": {
            "spherical_joint_cone_deg": limits.spherical_joint_cone.map(f64::to_degrees),
            "leg_tilt_range_deg": limits.leg_tilt_range.map(|r| r.map(f64::to_degrees)),
            "leg_clearance_mm": limits.leg_clearance.map(|c| c * 1e3),
        },
        "home": {
            "joints": joints_json(&home.joints),
            "tilt_deg": home.legs.map(|l| l.tilt().to_degrees()),
        },
        "ratings": {
            "slide": rating_json(&machine.ratings.slide),
            "leg": rating_json(&machine.ratings.leg),
        },
    });
    Ok(value)
}

fn screw_json(screw: &crate::singularity::ScrewMotion) -> Value {
    use crate::singularity::ScrewMotion;
    match screw {
        ScrewMotion::Translation { direction } => json!({
            "kind": "translation",
            "direction": [direction.x, direction.y, direction.z],
        }),
        ScrewMotion::Screw { axis, point, pitch } => json!({
            "kind": "screw",
            "axis": [axis.x, axis.y, axis.z],
            "point_mm": [point.x * 1e3, point.y * 1e3, point.z * 1e3],
            "pitch_mm_per_rad": pitch * 1e3,
        }),
    }
}

/// The kind of singularity as `trislide singularity --json` names it: `regular`,
/// `near_parallel`, `parallel` or `serial (legs 1, 2)`.
#[must_use]
pub fn singularity_kind_name(kind: &crate::singularity::SingularityKind) -> String {
    use crate::singularity::SingularityKind;
    match kind {
        SingularityKind::Regular => "regular".to_string(),
        SingularityKind::NearParallel => "near_parallel".to_string(),
        SingularityKind::Parallel => "parallel".to_string(),
        SingularityKind::Serial(legs) => format!(
            "serial (legs {})",
            legs.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The singularity report of one pose as `trislide singularity POSE --json` prints it.
///
/// # Errors
/// For a pose the library rejects (not finite).
pub fn singularity_json(platform: &Platform, pose: &Pose) -> Result<Value> {
    let s = crate::singularity::singularity(platform, pose)?;
    Ok(singularity_report_json(
        platform,
        pose,
        &s,
        &singularity_kind_name(&s.kind),
    ))
}

/// A singularity report as JSON, its kind named `kind`.
#[must_use]
pub fn singularity_report_json(
    platform: &Platform,
    pose: &Pose,
    s: &crate::singularity::SingularityReport,
    kind: &str,
) -> Value {
    let m = &s.weakest_motion;
    json!({
        "machine": platform.name(),
        "pose": pose_json(pose),
        "kind": kind,
        "determinant": s.determinant,
        "condition": s.condition,
        "inverse_condition": s.inverse_condition,
        "smallest_singular_value": s.smallest_singular_value,
        "weakest_motion": {
            "v": [m.linear.x, m.linear.y, m.linear.z],
            "omega": [m.angular.x, m.angular.y, m.angular.z],
        },
        "weakest_rates_mm_s": s.weakest_rates.map(|r| r * 1000.0),
        "weakest_screw": screw_json(&s.weakest_screw),
        "nullity": s.nullity,
    })
}

fn axis_scale(axis: Axis) -> f64 {
    if axis.is_angle() {
        1f64.to_degrees()
    } else {
        1000.0
    }
}

/// The single-axis ranges as JSON: `{"machine", "axes": {"x": {"plus", "minus",
/// "plus_limit", "minus_limit", "span", "unit", "plus_stopped_by", "minus_stopped_by",
/// "plus_singular_at", "minus_singular_at"}}}`; the last two are where the range passes a
/// parallel singularity ([`crate::workspace::singularity_crossing`], mm or degrees as a
/// magnitude), `null` where it does not.
#[must_use]
pub fn ranges_json(platform: &Platform, ranges: &SingleAxisRanges) -> Value {
    let crossings = singularity_crossings(platform, ranges);
    let mut axes = Map::new();
    for (r, [plus_singular, minus_singular]) in ranges.axes.iter().zip(crossings) {
        let k = axis_scale(r.axis);
        let stops = |e: &AxisExtent| e.stopped_by.iter().map(violation_json).collect::<Vec<_>>();
        axes.insert(
            r.axis.name().into(),
            json!({
                "plus": r.plus.extent * k,
                "minus": r.minus.extent * k,
                "plus_limit": r.plus.stop_code(),
                "minus_limit": r.minus.stop_code(),
                "span": r.span() * k,
                "unit": if r.axis.is_angle() { "deg" } else { "mm" },
                "plus_stopped_by": stops(&r.plus),
                "minus_stopped_by": stops(&r.minus),
                "plus_singular_at": plus_singular.map(|s| s * k),
                "minus_singular_at": minus_singular.map(|s| s * k),
            }),
        );
    }
    json!({"machine": platform.name(), "axes": axes})
}

fn spans_json(spans: &[f64; 6]) -> Value {
    let mut m = Map::new();
    for (k, axis) in Axis::ALL.iter().enumerate() {
        m.insert(axis.name().into(), (spans[k] * axis_scale(*axis)).into());
    }
    Value::Object(m)
}

fn run_json(plan: &Plan, run: &Run) -> Value {
    let mut factors = Map::new();
    let mut levels = Map::new();
    for (f, (value, level)) in plan.factors.iter().zip(run.values.iter().zip(&run.levels)) {
        factors.insert(f.name.clone(), (value * 1000.0).into());
        levels.insert(f.name.clone(), (level + 1).into());
    }
    let (spans, invalid) = match &run.outcome {
        Outcome::Reach { .. } => (run.outcome.spans().map(|s| spans_json(&s)), None),
        Outcome::Invalid(reason) => (None, Some(reason.clone())),
    };
    json!({
        "factors": factors,
        "levels": levels,
        "spans": spans,
        "eta": run.eta,
        "response": run.response,
        "valid": invalid.is_none(),
        "invalid_reason": invalid,
    })
}

/// The name of a design's response: `eta`, or the axis and its S/N ratio
/// (`x_larger_the_better`, ...).
#[must_use]
pub fn response_name(r: Response) -> String {
    match r {
        Response::Eta => "eta".into(),
        Response::Axis { axis, ratio } => format!(
            "{}_{}",
            Axis::ALL[axis].name(),
            match ratio {
                SignalToNoise::LargerTheBetter => "larger_the_better",
                SignalToNoise::SmallerTheBetter => "smaller_the_better",
                SignalToNoise::NominalTheBest => "nominal_the_best",
            }
        ),
    }
}

/// A design experiment as JSON: `runs`, `effects`, `optimum`, `anova` and the rest (factor
/// values in mm, spans in mm and degrees).
#[must_use]
pub fn experiment_json(loaded: &PlanFile, plan: &Plan, e: &Experiment) -> Value {
    let mut effects = Map::new();
    let mut delta = Map::new();
    let mut rank = Map::new();
    for (f, effect) in plan.factors.iter().zip(&e.effects) {
        effects.insert(f.name.clone(), json!(effect.means));
        delta.insert(f.name.clone(), effect.delta.into());
        rank.insert(f.name.clone(), effect.rank.into());
    }
    let anova = e.anova.as_ref().map(|rows| {
        rows.iter()
            .map(|r| {
                json!({
                    "source": r.source, "sum_of_squares": r.sum_of_squares, "dof": r.dof,
                    "variance": r.variance, "f": r.f_ratio, "percent": r.percent,
                    "pooled": r.pooled,
                })
            })
            .collect::<Vec<_>>()
    });
    let mut optimum_levels = Map::new();
    let mut optimum_factors = Map::new();
    for (f, (level, value)) in plan
        .factors
        .iter()
        .zip(e.optimum_levels.iter().zip(&e.optimum_values))
    {
        optimum_levels.insert(f.name.clone(), (level + 1).into());
        optimum_factors.insert(f.name.clone(), (value * 1000.0).into());
    }
    let keys: Map<String, Value> = plan
        .factors
        .iter()
        .map(|f| (f.name.clone(), f.key.clone().into()))
        .collect();
    json!({
        "plan": loaded.name,
        "array": plan.array.name,
        "base": loaded.base_name,
        "weights": plan.weights,
        "response": response_name(plan.response),
        "keys": keys,
        "runs": e.runs.iter().map(|r| run_json(plan, r)).collect::<Vec<_>>(),
        "span_max": spans_json(&e.span_max),
        "effects": effects,
        "delta": delta,
        "rank": rank,
        "optimum": {
            "levels": optimum_levels,
            "factors": optimum_factors,
            "predicted": e.predicted,
            "confirmation": run_json(plan, &e.confirmation),
        },
        "anova": anova,
    })
}

/// A design's result as `trislide design --json` prints it: the last round's experiment, its
/// continuous optimum when there is one, and every round.
#[must_use]
pub fn design_json(
    loaded: &PlanFile,
    rounds: &[(Plan, Experiment)],
    continuous: Option<&ContinuousOptimum>,
) -> Value {
    let Some((last_plan, last)) = rounds.last() else {
        return Value::Null;
    };
    let mut value = experiment_json(loaded, last_plan, last);
    if let Some(c) = continuous {
        value["continuous"] = continuous_json(last_plan, c);
    }
    value["rounds"] = rounds
        .iter()
        .map(|(p, e)| experiment_json(loaded, p, e))
        .collect::<Vec<_>>()
        .into();
    value
}

fn continuous_json(plan: &Plan, c: &ContinuousOptimum) -> Value {
    let shift: Map<String, Value> = plan
        .factors
        .iter()
        .zip(&c.shift)
        .map(|(f, d)| (f.name.clone(), (d * 1000.0).into()))
        .collect();
    json!({
        "optimum": run_json(plan, &c.run),
        "improvement_over_taguchi": c.improvement,
        "taguchi_shift": shift,
        "evaluations": c.evaluations,
        "invalid_evaluations": c.invalid_evaluations,
    })
}
