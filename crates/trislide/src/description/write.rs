//! Writing a [`Machine`] as a description file.

use super::RATING_SCALES;
use super::tables::{
    ActuatorsTable, CueingTable, Description, ExplicitTable, FrictionTable, GeometryTable,
    LimitsTable, MassTable, MpcTable, OffsetsTable, PerceptionTable, TurntableTable,
};
use crate::drive::cueing::CueingParams;
use crate::drive::perception::PerceptionParams;
use crate::dynamics::{Rating, STANDARD_GRAVITY};
use crate::machine::{Machine, Turntable};
use crate::math::Vector3;

/// The file value near `approx` that reads back to `si` through `read` (the reader's own
/// conversion), the shortest such decimal; `approx` when none within a few ulps does (a value
/// made in code that no file value reads to exactly: it then reads back within an ulp).
fn file_value(si: f64, approx: f64, read: impl Fn(f64) -> f64) -> f64 {
    if !approx.is_finite() {
        return approx;
    }
    let mut best: Option<(usize, f64)> = None;
    let (mut down, mut up) = (approx, approx);
    let mut consider = |v: f64| {
        if read(v) == si {
            let len = v.to_string().len();
            if best.is_none_or(|(l, _)| len < l) {
                best = Some((len, v));
            }
        }
    };
    consider(approx);
    for _ in 0..8 {
        down = down.next_down();
        up = up.next_up();
        consider(down);
        consider(up);
    }
    best.map_or(approx, |(_, v)| v)
}

fn mm(si: f64) -> f64 {
    file_value(si, si * 1000.0, |v| v / 1000.0)
}

fn mm3(v: &Vector3) -> [f64; 3] {
    [mm(v.x), mm(v.y), mm(v.z)]
}

fn deg(si: f64) -> f64 {
    file_value(si, si.to_degrees(), f64::to_radians)
}

fn scaled(si: f64, scale: f64) -> f64 {
    file_value(si, si / scale, |v| v * scale)
}

/// `Some(v)` unless `v` is `default` (then the key is left out).
fn unless(v: f64, default: f64) -> Option<f64> {
    (v != default).then_some(v)
}

pub(super) fn to_toml(machine: &Machine) -> String {
    let platform = &machine.platform;
    let mut d = Description {
        name: Some(platform.name().to_owned()),
        description: machine.description.clone(),
        ..Description::default()
    };
    if let Some(g) = platform.symmetric_geometry() {
        d.geometry = Some(GeometryTable {
            platform_height_mm: mm(g.platform_height),
            base_height_mm: mm(g.base_height),
            home_height_mm: mm(g.home_height),
            leg_stroke_mm: mm(g.leg_stroke),
            slide_range_mm: mm(g.slide_range),
            leg_min_length_mm: g.leg_min_length.map(mm),
        });
    } else {
        let e = platform.explicit_geometry();
        d.explicit = Some(ExplicitTable {
            slideway_starts_mm: e.slideway_starts.each_ref().map(mm3),
            slideway_ends_mm: e.slideway_ends.each_ref().map(mm3),
            platform_joints_mm: e.platform_joints.each_ref().map(mm3),
            home_height_mm: mm(e.home_height),
            leg_stroke_mm: mm(e.leg_stroke),
            leg_min_length_mm: Some(mm(e.leg_min_length)),
        });
    }
    let offsets = platform.reading_offsets().to_array();
    if offsets.iter().any(|v| *v != 0.0) {
        d.offsets = Some(OffsetsTable {
            carriage_offsets_mm: Some([mm(offsets[0]), mm(offsets[1]), mm(offsets[2])]),
            leg_length_offsets_mm: Some([mm(offsets[3]), mm(offsets[4]), mm(offsets[5])]),
        });
    }
    let l = platform.limits();
    if l.has_optional() {
        d.limits = Some(LimitsTable {
            spherical_joint_cone_deg: l.spherical_joint_cone.map(deg),
            leg_tilt_range_deg: l.leg_tilt_range.map(|r| r.map(deg)),
            leg_clearance_mm: l.leg_clearance.map(mm),
        });
    }
    if let Some(model) = &machine.dynamics {
        let m = &model.mass;
        let i = &m.platform_inertia;
        let inertia = if i[(0, 1)] == 0.0 && i[(0, 2)] == 0.0 && i[(1, 2)] == 0.0 {
            vec![i[(0, 0)], i[(1, 1)], i[(2, 2)]]
        } else {
            vec![
                i[(0, 0)],
                i[(1, 1)],
                i[(2, 2)],
                i[(0, 1)],
                i[(0, 2)],
                i[(1, 2)],
            ]
        };
        d.mass = Some(MassTable {
            platform_kg: m.platform_mass,
            platform_com_mm: mm3(&m.platform_com),
            platform_inertia_kgm2: inertia,
            carriage_kg: m.carriage_mass,
            housing_kg: m.housing_mass,
            housing_com_mm: mm(m.housing_com),
            housing_inertia_kgm2: m.housing_inertia,
            rod_kg: m.rod_mass,
            rod_com_mm: mm(m.rod_com),
            rod_inertia_kgm2: m.rod_inertia,
            gravity_mps2: unless(m.gravity, STANDARD_GRAVITY),
        });
        let f = &model.friction;
        let friction = FrictionTable {
            slide_viscous_n_s_per_m: unless(f.slide.viscous, 0.0),
            slide_coulomb_n: unless(f.slide.coulomb, 0.0),
            leg_viscous_n_s_per_m: unless(f.leg.viscous, 0.0),
            leg_coulomb_n: unless(f.leg.coulomb, 0.0),
        };
        let any = [
            friction.slide_viscous_n_s_per_m,
            friction.slide_coulomb_n,
            friction.leg_viscous_n_s_per_m,
            friction.leg_coulomb_n,
        ]
        .iter()
        .any(Option::is_some);
        d.friction = any.then_some(friction);
    }
    d.actuators = actuators(&machine.ratings.slide, &machine.ratings.leg);
    d.cueing = cueing(&machine.cueing);
    d.turntable = machine.turntable.as_ref().map(turntable);
    d.perception = perception(&machine.perception);
    d.mpc = mpc(&machine.mpc);
    let body = toml::to_string(&d).unwrap_or_else(|e| format!("# cannot write: {e}\n"));
    format!(
        "# Machine description written by trislide (millimetres and degrees; see the README's \
         \"Platform descriptions\").\n{body}"
    )
}

fn rating_values(r: &Rating) -> [Option<f64>; 4] {
    let si = [
        r.peak_force,
        r.continuous_force,
        r.max_speed,
        r.max_acceleration,
    ];
    std::array::from_fn(|k| si[k].is_finite().then(|| scaled(si[k], RATING_SCALES[k])))
}

fn actuators(slide: &Rating, leg: &Rating) -> Option<ActuatorsTable> {
    let s = rating_values(slide);
    let l = rating_values(leg);
    if s.iter().chain(&l).all(Option::is_none) {
        return None;
    }
    Some(ActuatorsTable {
        slide_peak_force_n: s[0],
        slide_continuous_force_n: s[1],
        slide_max_speed_mm_s: s[2],
        slide_max_acceleration_mm_s2: s[3],
        leg_peak_force_n: l[0],
        leg_continuous_force_n: l[1],
        leg_max_speed_mm_s: l[2],
        leg_max_acceleration_mm_s2: l[3],
    })
}

/// `[cueing]` with every key, defaults too: the table a rig builder tunes.
fn cueing(p: &CueingParams) -> Option<CueingTable> {
    Some(CueingTable {
        translational_scale: Some(p.translational_scale),
        translational_limit_mps2: Some(p.translational_limit),
        translational_break_rad_s: Some(p.translational_break),
        translational_damping: Some(p.translational_damping),
        return_break_rad_s: Some(p.return_break),
        tilt_break_rad_s: Some(p.tilt_break),
        tilt_damping: Some(p.tilt_damping),
        tilt_max_deg: Some(deg(p.tilt_max)),
        tilt_rate_max_deg_s: Some(deg(p.tilt_rate_max)),
        tilt_acceleration_max_deg_s2: Some(deg(p.tilt_acceleration_max)),
        rotational_scale: Some(p.rotational_scale),
        rotational_limit_deg_s: Some(deg(p.rotational_limit)),
        rotational_break_rad_s: Some(p.rotational_break),
        rotational_damping: Some(p.rotational_damping),
        gravity_mps2: Some(p.gravity),
    })
}

fn turntable(t: &Turntable) -> TurntableTable {
    let per_deg = 1f64.to_radians();
    TurntableTable {
        inertia_kgm2: t.inertia,
        max_rate_deg_s: Some(scaled(t.limits[0], per_deg)),
        max_acceleration_deg_s2: Some(scaled(t.limits[1], per_deg)),
        max_torque_nm: t.max_torque.is_finite().then_some(t.max_torque),
        park_deg_s2: Some(scaled(t.park_acceleration, per_deg)),
    }
}

fn mpc(p: &crate::drive::mpc::MpcParams) -> Option<MpcTable> {
    let d = crate::drive::mpc::MpcParams::default();
    if *p == d {
        return None;
    }
    let per_deg2 = 1f64.to_radians().powi(2);
    Some(MpcTable {
        horizon_s: unless(p.horizon, d.horizon),
        step_s: unless(p.step, d.step),
        step_growth: unless(p.step_growth, d.step_growth),
        rate_hz: unless(p.rate, d.rate),
        specific_force_weight: (p.specific_force_weight != d.specific_force_weight)
            .then_some(p.specific_force_weight),
        angular_velocity_weight: (p.angular_velocity_weight != d.angular_velocity_weight)
            .then(|| p.angular_velocity_weight.map(|v| v * per_deg2)),
        input_weight: (p.input_weight != d.input_weight).then_some(p.input_weight),
        home_weight: (p.home_weight != d.home_weight).then_some(p.home_weight),
        iterations: (p.iterations != d.iterations).then_some(p.iterations),
        tilt_rate_max_deg_s: (p.tilt_rate_max != d.tilt_rate_max).then(|| {
            p.tilt_rate_max
                .map(|v| v.map_or(f64::INFINITY, f64::to_degrees))
        }),
        rotation_pass_hz: unless(p.rotation_pass_hz, d.rotation_pass_hz),
        reference_decay_s: (p.reference_decay != d.reference_decay).then_some(p.reference_decay),
    })
}

fn perception(p: &PerceptionParams) -> Option<PerceptionTable> {
    let d = PerceptionParams::default();
    if *p == d {
        return None;
    }
    let vec3 = |v: [f64; 3], dv: [f64; 3]| (v != dv).then_some(v);
    Some(PerceptionTable {
        canal_time_constant_s: unless(p.canal_time_constant, d.canal_time_constant),
        canal_adaptation_s: unless(p.canal_adaptation, d.canal_adaptation),
        canal_short_time_constant_s: unless(
            p.canal_short_time_constant,
            d.canal_short_time_constant,
        ),
        otolith_lead_s: unless(p.otolith_lead, d.otolith_lead),
        otolith_long_s: unless(p.otolith_long, d.otolith_long),
        otolith_short_s: unless(p.otolith_short, d.otolith_short),
        specific_force_threshold_mps2: vec3(p.specific_force_threshold, d.specific_force_threshold),
        angular_velocity_threshold_deg_s: (p.angular_velocity_threshold
            != d.angular_velocity_threshold)
            .then(|| p.angular_velocity_threshold.map(deg)),
        head_mm: (p.head != d.head).then(|| mm3(&p.head)),
    })
}
