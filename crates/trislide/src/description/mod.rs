//! Description files (TOML, millimetres and degrees): the machine ([`Machine::from_toml_str`],
//! [`Machine::from_path`], [`Machine::to_toml`], the built-in machines), motion files
//! ([`motion_file`]), design plans ([`plan_file`]) and synthesis specs ([`synthesis_spec`]).
//! Needs the `toml` feature (on by default).
//!
//! A machine description has a `name`, an optional `description`, exactly one of a
//! `[geometry]` table (the symmetric parameters of SPEC.md) or an `[explicit]` table (three
//! slideway segments and three platform joint points), an optional `[limits]` table, for the
//! dynamics optional `[mass]`, `[friction]` and `[actuators]` tables, and optional `[cueing]`,
//! `[turntable]`, `[perception]` and `[mpc]` tables. Unknown keys are errors; every error names where the text came
//! from and the key ([`Error::InvalidDescription`]).
//!
//! Writing ([`Machine::to_toml`]) gives each number as the shortest decimal that reads back
//! to the same SI value, so reading what was written gives an equal machine.

pub mod motion_file;
pub mod plan_file;
pub mod profile_file;
pub mod synthesis_spec;
mod tables;
mod write;

use std::path::Path;

pub use tables::GeometryTable;
use tables::{
    ActuatorsTable, CueingTable, Description, FrictionTable, MassTable, MpcTable, PerceptionTable,
    TurntableTable,
};

use crate::drive::cueing::CueingParams;
use crate::drive::perception::PerceptionParams;
use crate::dynamics::{
    ActuatorFriction, ActuatorRatings, DynamicModel, Friction, MassProperties, Rating,
    STANDARD_GRAVITY,
};
use crate::error::{Error, Result};
use crate::geometry::{ExplicitGeometry, Limits, Platform, SymmetricGeometry};
use crate::machine::{Machine, Turntable};
use crate::math::{Matrix3, Vector3};
use crate::pose::JointVector;

/// The built-in default machine's description (the paper's optimum).
pub const PAPER_OPTIMUM_TOML: &str = include_str!("../../../../platforms/paper-optimum.toml");
/// The paper's third-round optimum.
pub const PAPER_ROUND3_TOML: &str = include_str!("../../../../platforms/paper-round3.toml");

/// The built-in machines, `(name, description text)`: `paper-optimum` (the default) and
/// `paper-round3`.
pub const BUILT_IN: [(&str, &str); 2] = [
    ("paper-optimum", PAPER_OPTIMUM_TOML),
    ("paper-round3", PAPER_ROUND3_TOML),
];

/// An [`Error::InvalidDescription`] from `origin`.
pub(crate) fn invalid(origin: &str, reason: impl Into<String>) -> Error {
    Error::InvalidDescription {
        origin: origin.to_owned(),
        reason: reason.into(),
    }
}

/// The reason of a TOML error, on one line where it fits (the `toml` crate's message, which
/// names the line, the column and the key).
pub(crate) fn toml_reason(e: &toml::de::Error) -> String {
    e.to_string().trim_end().to_owned()
}

/// Reads the text of a file, or an [`Error::Unreadable`] naming it as `what`.
pub(crate) fn read_file(path: &Path, what: &str) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::Unreadable {
        what: what.to_owned(),
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

impl Machine {
    /// Reads a machine from the text of a description (errors name it `description`; a text
    /// without `name` names the machine `unnamed`). The same as `text.parse::<Machine>()`.
    ///
    /// # Errors
    /// As [`Machine::from_toml_str_named`].
    pub fn from_toml_str(text: &str) -> Result<Self> {
        Self::from_toml_str_named(text, "description", "unnamed")
    }

    /// Reads a machine from the text of a description. `origin` names where it came from in
    /// errors (a file's path, or `built-in paper-optimum`); `default_name` is the machine's
    /// name when the text sets no `name`.
    ///
    /// # Errors
    /// [`Error::InvalidDescription`] naming `origin`, the key and the reason, for TOML syntax
    /// errors, unknown or missing keys, wrong types, and every validation failure of
    /// [`Platform`], [`MassProperties`] and [`CueingParams`].
    pub fn from_toml_str_named(text: &str, origin: &str, default_name: &str) -> Result<Self> {
        let d: Description = toml::from_str(text).map_err(|e| invalid(origin, toml_reason(&e)))?;
        from_description(d, origin, default_name)
    }

    /// Reads a machine from a description file; its name defaults to the file's stem.
    ///
    /// # Errors
    /// [`Error::Unreadable`] when the file cannot be read, else as [`Machine::from_toml_str`].
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = read_file(path, "platform description")?;
        let stem = path
            .file_stem()
            .map_or_else(|| "platform".into(), |s| s.to_string_lossy().into_owned());
        Self::from_toml_str_named(&text, &path.display().to_string(), &stem)
    }

    /// A built-in machine by name (see [`BUILT_IN`]).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a name that is not built in, listing those that are.
    pub fn builtin(name: &str) -> Result<Self> {
        let (name, text) =
            BUILT_IN
                .iter()
                .find(|(n, _)| *n == name)
                .ok_or_else(|| Error::InvalidInput {
                    what: "machine name".into(),
                    reason: format!(
                        "'{name}' is not a built-in machine (built in: {})",
                        BUILT_IN.map(|(n, _)| n).join(", ")
                    ),
                })?;
        Self::from_toml_str_named(text, &format!("built-in {name}"), name)
    }

    /// The built-in default machine, the paper's optimum with the shipped dynamics tables.
    #[must_use]
    #[allow(clippy::missing_panics_doc)]
    pub fn paper_optimum() -> Self {
        #[allow(clippy::expect_used)]
        Self::builtin("paper-optimum").expect("the built-in description is valid")
    }

    /// The description file of this machine: reading it back (with
    /// [`Machine::from_toml_str`]) gives a machine equal to this one, up to its `origin`.
    ///
    /// A machine built from symmetric parameters is written as `[geometry]`, any other as
    /// `[explicit]`; tables whose every value is the default (no limits, zero friction,
    /// unrated actuators, the default cueing) are left out.
    #[must_use]
    pub fn to_toml(&self) -> String {
        write::to_toml(self)
    }
}

impl std::str::FromStr for Machine {
    type Err = Error;

    /// [`Machine::from_toml_str`].
    fn from_str(text: &str) -> Result<Self> {
        Self::from_toml_str(text)
    }
}

fn from_description(d: Description, origin: &str, default_name: &str) -> Result<Machine> {
    let dynamics = match &d.mass {
        None => {
            if d.friction.is_some() {
                return Err(invalid(
                    origin,
                    "[friction] is given without [mass]: the dynamics needs both",
                ));
            }
            None
        }
        Some(m) => Some(DynamicModel {
            mass: mass_properties(m, origin)?,
            friction: friction(
                d.friction.as_ref().unwrap_or(&FrictionTable::default()),
                origin,
            )?,
        }),
    };
    let ratings = ratings(
        d.actuators.as_ref().unwrap_or(&ActuatorsTable::default()),
        origin,
    )?;
    let cueing = cueing(d.cueing.as_ref().unwrap_or(&CueingTable::default()), origin)?;
    let turntable = d
        .turntable
        .as_ref()
        .map(|t| turntable(t, origin))
        .transpose()?;
    let perception = perception(
        d.perception.as_ref().unwrap_or(&PerceptionTable::default()),
        origin,
    )?;
    let mpc = mpc(d.mpc.as_ref().unwrap_or(&MpcTable::default()), origin)?;
    let name = d.name.unwrap_or_else(|| default_name.to_owned());
    let limits = match d.limits {
        None => Limits::default(),
        Some(l) => Limits {
            spherical_joint_cone: l.spherical_joint_cone_deg.map(f64::to_radians),
            leg_tilt_range: l.leg_tilt_range_deg.map(|r| r.map(f64::to_radians)),
            leg_clearance: l.leg_clearance_mm.map(|c| c / 1000.0),
        },
    };
    let platform = match (d.geometry, d.explicit) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                origin,
                "both [geometry] and [explicit] are given; a description has exactly one",
            ));
        }
        (None, None) => {
            return Err(invalid(
                origin,
                "missing table [geometry] (or [explicit]): the machine has no geometry",
            ));
        }
        (Some(g), None) => Platform::from_geometry(name, g.to_geometry(), limits),
        (None, Some(e)) => {
            let starts = e.slideway_starts_mm.map(point_m);
            let ends = e.slideway_ends_mm.map(point_m);
            let joints = e.platform_joints_mm.map(point_m);
            let home_height = e.home_height_mm / 1000.0;
            let leg_stroke = e.leg_stroke_mm / 1000.0;
            let leg_min_length = match e.leg_min_length_mm {
                Some(l) => l / 1000.0,
                None => default_leg_min(&starts, &ends, &joints, home_height, leg_stroke),
            };
            let geometry = ExplicitGeometry {
                slideway_starts: starts,
                slideway_ends: ends,
                platform_joints: joints,
                home_height,
                leg_min_length,
                leg_stroke,
            };
            Platform::from_explicit(name, geometry, limits)
        }
    };
    let mut platform = platform.map_err(|e| invalid(origin, describe_error(&e)))?;
    if let Some(o) = &d.offsets {
        let slide = o.carriage_offsets_mm.unwrap_or([0.0; 3]);
        let leg = o.leg_length_offsets_mm.unwrap_or([0.0; 3]);
        for (key, values) in [
            ("carriage_offsets_mm", slide),
            ("leg_length_offsets_mm", leg),
        ] {
            if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                return Err(invalid(
                    origin,
                    format!("key offsets.{key}: value {} must be a finite number", k + 1),
                ));
            }
        }
        platform = platform
            .with_reading_offsets(JointVector::from_mm([
                slide[0], slide[1], slide[2], leg[0], leg[1], leg[2],
            ]))
            .map_err(|e| invalid(origin, describe_error(&e)))?;
    }
    Ok(Machine {
        platform,
        description: d.description,
        dynamics,
        ratings,
        cueing,
        turntable,
        perception,
        mpc,
        origin: origin.to_owned(),
    })
}

/// The `[mpc]` table in SI (angular-velocity weights per (°/s)² in the file, per (rad/s)² in
/// [`crate::drive::mpc::MpcParams`]).
fn mpc(t: &MpcTable, origin: &str) -> Result<crate::drive::mpc::MpcParams> {
    mpc_on(&crate::drive::mpc::MpcParams::default(), t, origin)
}

/// The predictive cueing's parameters of `base` with the keys of an `[mpc]` table (the same
/// keys and units as a description's `[mpc]`, each optional) put over them: a rig file's
/// `[mpc]` over its platform's.
///
/// # Errors
/// [`Error::InvalidDescription`] naming `origin` for an unknown key, a wrong type or a value
/// [`crate::drive::mpc::MpcParams::validate`] refuses.
pub fn mpc_over(
    base: &crate::drive::mpc::MpcParams,
    table: &toml::Table,
    origin: &str,
) -> Result<crate::drive::mpc::MpcParams> {
    let t: MpcTable = table
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| invalid(origin, toml_reason(&e)))?;
    mpc_on(base, &t, origin)
}

fn mpc_on(
    d: &crate::drive::mpc::MpcParams,
    t: &MpcTable,
    origin: &str,
) -> Result<crate::drive::mpc::MpcParams> {
    let d = *d;
    let per_deg2 = 1f64.to_radians().powi(2);
    let p = crate::drive::mpc::MpcParams {
        horizon: t.horizon_s.unwrap_or(d.horizon),
        step: t.step_s.unwrap_or(d.step),
        step_growth: t.step_growth.unwrap_or(d.step_growth),
        rate: t.rate_hz.unwrap_or(d.rate),
        specific_force_weight: t.specific_force_weight.unwrap_or(d.specific_force_weight),
        angular_velocity_weight: t
            .angular_velocity_weight
            .map_or(d.angular_velocity_weight, |w| w.map(|v| v / per_deg2)),
        input_weight: t.input_weight.unwrap_or(d.input_weight),
        home_weight: t.home_weight.unwrap_or(d.home_weight),
        iterations: t.iterations.unwrap_or(d.iterations),
        // °/s in the file, `inf` for no bound; NaN and the rest are left to `validate`.
        tilt_rate_max: t.tilt_rate_max_deg_s.map_or(d.tilt_rate_max, |r| {
            r.map(|v| (v != f64::INFINITY).then(|| v.to_radians()))
        }),
        rotation_pass_hz: t.rotation_pass_hz.unwrap_or(d.rotation_pass_hz),
        reference_decay: t.reference_decay_s.unwrap_or(d.reference_decay),
    };
    p.validate().map_err(|e| invalid(origin, e.to_string()))?;
    Ok(p)
}

fn perception(t: &PerceptionTable, origin: &str) -> Result<PerceptionParams> {
    let d = PerceptionParams::default();
    let p = PerceptionParams {
        canal_time_constant: t.canal_time_constant_s.unwrap_or(d.canal_time_constant),
        canal_adaptation: t.canal_adaptation_s.unwrap_or(d.canal_adaptation),
        canal_short_time_constant: t
            .canal_short_time_constant_s
            .unwrap_or(d.canal_short_time_constant),
        otolith_lead: t.otolith_lead_s.unwrap_or(d.otolith_lead),
        otolith_long: t.otolith_long_s.unwrap_or(d.otolith_long),
        otolith_short: t.otolith_short_s.unwrap_or(d.otolith_short),
        specific_force_threshold: t
            .specific_force_threshold_mps2
            .unwrap_or(d.specific_force_threshold),
        angular_velocity_threshold: t
            .angular_velocity_threshold_deg_s
            .map_or(d.angular_velocity_threshold, |v| v.map(f64::to_radians)),
        head: t.head_mm.map_or(d.head, |v| {
            crate::math::Vector3::new(v[0], v[1], v[2]) / 1000.0
        }),
    };
    p.validate().map_err(|e| invalid(origin, e.to_string()))?;
    Ok(p)
}

impl GeometryTable {
    /// The parameters in metres.
    #[must_use]
    pub fn to_geometry(&self) -> SymmetricGeometry {
        SymmetricGeometry {
            platform_height: self.platform_height_mm / 1000.0,
            base_height: self.base_height_mm / 1000.0,
            home_height: self.home_height_mm / 1000.0,
            leg_stroke: self.leg_stroke_mm / 1000.0,
            slide_range: self.slide_range_mm / 1000.0,
            leg_min_length: self.leg_min_length_mm.map(|l| l / 1000.0),
        }
    }
}

fn cueing(t: &CueingTable, origin: &str) -> Result<CueingParams> {
    cueing_on(&CueingParams::default(), t, origin)
}

/// The washout's parameters of `base` with the keys of a `[cueing]` table (the same keys and
/// units as a description's `[cueing]`, each optional) put over them: a rig file's
/// `[cueing]` over its platform's.
///
/// # Errors
/// [`Error::InvalidDescription`] naming `origin` for an unknown key, a wrong type or a value
/// [`CueingParams::validate`] refuses.
pub fn cueing_over(base: &CueingParams, table: &toml::Table, origin: &str) -> Result<CueingParams> {
    let t: CueingTable = table
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| invalid(origin, toml_reason(&e)))?;
    cueing_on(base, &t, origin)
}

fn cueing_on(d: &CueingParams, t: &CueingTable, origin: &str) -> Result<CueingParams> {
    let d = *d;
    let deg = |v: Option<f64>, default: f64| v.map_or(default, f64::to_radians);
    let p = CueingParams {
        translational_scale: t.translational_scale.unwrap_or(d.translational_scale),
        translational_limit: t.translational_limit_mps2.unwrap_or(d.translational_limit),
        translational_break: t.translational_break_rad_s.unwrap_or(d.translational_break),
        translational_damping: t.translational_damping.unwrap_or(d.translational_damping),
        return_break: t.return_break_rad_s.unwrap_or(d.return_break),
        tilt_break: t.tilt_break_rad_s.unwrap_or(d.tilt_break),
        tilt_damping: t.tilt_damping.unwrap_or(d.tilt_damping),
        tilt_max: deg(t.tilt_max_deg, d.tilt_max),
        tilt_rate_max: deg(t.tilt_rate_max_deg_s, d.tilt_rate_max),
        tilt_acceleration_max: deg(t.tilt_acceleration_max_deg_s2, d.tilt_acceleration_max),
        rotational_scale: t.rotational_scale.unwrap_or(d.rotational_scale),
        rotational_limit: deg(t.rotational_limit_deg_s, d.rotational_limit),
        rotational_break: t.rotational_break_rad_s.unwrap_or(d.rotational_break),
        rotational_damping: t.rotational_damping.unwrap_or(d.rotational_damping),
        gravity: t.gravity_mps2.unwrap_or(d.gravity),
    };
    p.validate().map_err(|e| invalid(origin, e.to_string()))?;
    Ok(p)
}

fn turntable(t: &TurntableTable, origin: &str) -> Result<Turntable> {
    let inertia = non_negative(origin, "turntable.inertia_kgm2", Some(t.inertia_kgm2), 0.0)?;
    let per_deg = 1f64.to_radians();
    let rate = positive(
        origin,
        "turntable.max_rate_deg_s",
        t.max_rate_deg_s,
        per_deg,
    )?;
    let accel = positive(
        origin,
        "turntable.max_acceleration_deg_s2",
        t.max_acceleration_deg_s2,
        per_deg,
    )?;
    let max_torque = positive(origin, "turntable.max_torque_Nm", t.max_torque_nm, 1.0)?;
    let park = positive(origin, "turntable.park_deg_s2", t.park_deg_s2, per_deg)?;
    let pick = |v: f64, d: f64| if v.is_finite() { v } else { d };
    let limits = [
        pick(rate, Turntable::DEFAULT_LIMITS[0]),
        pick(accel, Turntable::DEFAULT_LIMITS[1]),
    ];
    let park_acceleration = pick(park, Turntable::DEFAULT_PARK_ACCELERATION.min(limits[1]));
    if park_acceleration > limits[1] * (1.0 + 1e-12) {
        return Err(invalid(
            origin,
            format!(
                "key turntable.park_deg_s2: {} °/s² is above the turntable's maximum acceleration, {} °/s² (max_acceleration_deg_s2): the gentle stop cannot be harder than the machine's hardest",
                park_acceleration.to_degrees(),
                limits[1].to_degrees()
            ),
        ));
    }
    Ok(Turntable {
        inertia,
        limits,
        max_torque,
        park_acceleration,
    })
}

fn mass_properties(t: &MassTable, origin: &str) -> Result<MassProperties> {
    let i = &t.platform_inertia_kgm2;
    let inertia = match i.len() {
        3 => Matrix3::from_diagonal(&Vector3::new(i[0], i[1], i[2])),
        6 => Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2]),
        n => {
            return Err(invalid(
                origin,
                format!(
                    "key mass.platform_inertia_kgm2: expected [Ixx, Iyy, Izz] or [Ixx, Iyy, \
                     Izz, Ixy, Ixz, Iyz], got {n} numbers"
                ),
            ));
        }
    };
    let mass = MassProperties {
        platform_mass: t.platform_kg,
        platform_com: point_m(t.platform_com_mm),
        platform_inertia: inertia,
        carriage_mass: t.carriage_kg,
        housing_mass: t.housing_kg,
        housing_com: t.housing_com_mm / 1000.0,
        housing_inertia: t.housing_inertia_kgm2,
        rod_mass: t.rod_kg,
        rod_com: t.rod_com_mm / 1000.0,
        rod_inertia: t.rod_inertia_kgm2,
        gravity: t.gravity_mps2.unwrap_or(STANDARD_GRAVITY),
    };
    mass.validate()
        .map_err(|e| invalid(origin, describe_error(&e)))?;
    Ok(mass)
}

fn non_negative(origin: &str, key: &str, v: Option<f64>, default: f64) -> Result<f64> {
    match v {
        None => Ok(default),
        Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
        Some(x) => Err(invalid(
            origin,
            format!("key {key}: must be a finite number, zero or more, got {x}"),
        )),
    }
}

fn positive(origin: &str, key: &str, v: Option<f64>, scale: f64) -> Result<f64> {
    match v {
        None => Ok(f64::INFINITY),
        Some(x) if x.is_finite() && x > 0.0 => Ok(x * scale),
        Some(x) => Err(invalid(
            origin,
            format!("key {key}: must be a positive finite number, got {x}"),
        )),
    }
}

fn friction(t: &FrictionTable, origin: &str) -> Result<Friction> {
    let f = |key: &str, v| non_negative(origin, &format!("friction.{key}"), v, 0.0);
    Ok(Friction {
        slide: ActuatorFriction {
            viscous: f("slide_viscous_N_s_per_m", t.slide_viscous_n_s_per_m)?,
            coulomb: f("slide_coulomb_N", t.slide_coulomb_n)?,
        },
        leg: ActuatorFriction {
            viscous: f("leg_viscous_N_s_per_m", t.leg_viscous_n_s_per_m)?,
            coulomb: f("leg_coulomb_N", t.leg_coulomb_n)?,
        },
    })
}

/// The SI scale of a rating key: forces in N, speeds and accelerations in mm.
pub(crate) const RATING_SCALES: [f64; 4] = [1.0, 1.0, 1e-3, 1e-3];

fn ratings(t: &ActuatorsTable, origin: &str) -> Result<ActuatorRatings> {
    let rating = |kind: &str, values: [Option<f64>; 4]| -> Result<Rating> {
        let keys = [
            "peak_force_N",
            "continuous_force_N",
            "max_speed_mm_s",
            "max_acceleration_mm_s2",
        ];
        let mut si = [0.0; 4];
        for k in 0..4 {
            let key = format!("actuators.{kind}_{}", keys[k]);
            si[k] = positive(origin, &key, values[k], RATING_SCALES[k])?;
        }
        Ok(Rating {
            peak_force: si[0],
            continuous_force: si[1],
            max_speed: si[2],
            max_acceleration: si[3],
        })
    };
    Ok(ActuatorRatings {
        slide: rating(
            "slide",
            [
                t.slide_peak_force_n,
                t.slide_continuous_force_n,
                t.slide_max_speed_mm_s,
                t.slide_max_acceleration_mm_s2,
            ],
        )?,
        leg: rating(
            "leg",
            [
                t.leg_peak_force_n,
                t.leg_continuous_force_n,
                t.leg_max_speed_mm_s,
                t.leg_max_acceleration_mm_s2,
            ],
        )?,
    })
}

fn point_m(p: [f64; 3]) -> Vector3 {
    Vector3::new(p[0], p[1], p[2]) / 1000.0
}

/// Without `leg_min_length_mm`, an explicit machine's home sits at mid-stroke on average: the
/// mean home leg length minus half the stroke (each leg's home length measured orthogonally
/// from its slideway's line to its joint at the home pose).
fn default_leg_min(
    starts: &[Vector3; 3],
    ends: &[Vector3; 3],
    joints: &[Vector3; 3],
    home_height: f64,
    stroke: f64,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..3 {
        let u = (ends[i] - starts[i]).normalize();
        let p = joints[i] + Vector3::new(0.0, 0.0, home_height) - starts[i];
        sum += (p - u * p.dot(&u)).norm();
    }
    sum / 3.0 - stroke / 2.0
}

/// A library error as a description error's reason: `key FIELD: REASON` for an invalid
/// platform, the error's own words otherwise.
pub(crate) fn describe_error(e: &Error) -> String {
    match e {
        Error::InvalidPlatform { field, reason } => format!("key {field}: {reason}"),
        other => other.to_string(),
    }
}
