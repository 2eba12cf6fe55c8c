//! Platform description files (TOML, millimetres and degrees) and the built-in machines.
//!
//! A description has a `name`, an optional `description`, exactly one of a `[geometry]`
//! table (the symmetric parameters of SPEC.md) or an `[explicit]` table (three slideway
//! segments and three platform joint points), an optional `[limits]` table, and for the
//! dynamics optional `[mass]`, `[friction]` and `[actuators]` tables. Unknown keys are errors;
//! every error names the file and the key.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use serde::Deserialize;
use trislide::cueing::CueingParams;
use trislide::dynamics::{
    ActuatorFriction, ActuatorRatings, DynamicModel, Friction, MassProperties, Rating,
};
use trislide::math::{Matrix3, Vector3};
use trislide::{ExplicitGeometry, Limits, Platform, SymmetricGeometry};

/// The built-in default machine's description (the paper's optimum), embedded in the binary.
pub const PAPER_OPTIMUM_TOML: &str = include_str!("../../../platforms/paper-optimum.toml");
/// The paper's third-round optimum, embedded in the binary.
pub const PAPER_ROUND3_TOML: &str = include_str!("../../../platforms/paper-round3.toml");

/// The built-in machines by name: `paper-optimum` and `paper-round3`.
pub const BUILT_IN: [(&str, &str); 2] = [
    ("paper-optimum", PAPER_OPTIMUM_TOML),
    ("paper-round3", PAPER_ROUND3_TOML),
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Description {
    name: Option<String>,
    #[allow(dead_code)]
    description: Option<String>,
    geometry: Option<GeometryTable>,
    explicit: Option<ExplicitTable>,
    limits: Option<LimitsTable>,
    mass: Option<MassTable>,
    friction: Option<FrictionTable>,
    actuators: Option<ActuatorsTable>,
    cueing: Option<CueingTable>,
    turntable: Option<TurntableTable>,
}

/// `[turntable]`: the 360° yaw turntable under the base.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TurntableTable {
    inertia_kgm2: f64,
    max_rate_deg_s: Option<f64>,
    max_acceleration_deg_s2: Option<f64>,
}

/// A yaw turntable under the base (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turntable {
    /// Inertia about its vertical axis of the turntable and the base it carries, kg·m².
    pub inertia: f64,
    /// `[speed, acceleration]` limits, rad/s and rad/s².
    pub limits: [f64; 2],
}

/// `[cueing]`: the washout's parameters (each key optional; defaults of
/// `trislide::cueing::CueingParams`).
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct CueingTable {
    translational_scale: Option<[f64; 3]>,
    translational_limit_mps2: Option<f64>,
    translational_break_rad_s: Option<f64>,
    translational_damping: Option<f64>,
    return_break_rad_s: Option<f64>,
    tilt_break_rad_s: Option<f64>,
    tilt_damping: Option<f64>,
    tilt_max_deg: Option<f64>,
    tilt_rate_max_deg_s: Option<f64>,
    rotational_scale: Option<[f64; 3]>,
    rotational_limit_deg_s: Option<f64>,
    rotational_break_rad_s: Option<f64>,
    rotational_damping: Option<f64>,
    gravity_mps2: Option<f64>,
}

fn cueing(t: &CueingTable, origin: &str) -> Result<CueingParams> {
    let d = CueingParams::default();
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
        rotational_scale: t.rotational_scale.unwrap_or(d.rotational_scale),
        rotational_limit: deg(t.rotational_limit_deg_s, d.rotational_limit),
        rotational_break: t.rotational_break_rad_s.unwrap_or(d.rotational_break),
        rotational_damping: t.rotational_damping.unwrap_or(d.rotational_damping),
        gravity: t.gravity_mps2.unwrap_or(d.gravity),
    };
    p.validate().map_err(|e| anyhow!("{origin}: {e}"))?;
    Ok(p)
}

/// `[mass]`: kg, mm, kg·m² (see SPEC.md "Dynamics").
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MassTable {
    platform_kg: f64,
    platform_com_mm: [f64; 3],
    platform_inertia_kgm2: Vec<f64>,
    carriage_kg: f64,
    housing_kg: f64,
    housing_com_mm: f64,
    housing_inertia_kgm2: [f64; 2],
    rod_kg: f64,
    rod_com_mm: f64,
    rod_inertia_kgm2: [f64; 2],
    gravity_mps2: Option<f64>,
}

/// `[friction]`: viscous N·s/m and Coulomb N per actuator kind (each absent key is 0).
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FrictionTable {
    #[serde(rename = "slide_viscous_N_s_per_m")]
    slide_viscous_n_s_per_m: Option<f64>,
    #[serde(rename = "slide_coulomb_N")]
    slide_coulomb_n: Option<f64>,
    #[serde(rename = "leg_viscous_N_s_per_m")]
    leg_viscous_n_s_per_m: Option<f64>,
    #[serde(rename = "leg_coulomb_N")]
    leg_coulomb_n: Option<f64>,
}

/// `[actuators]`: ratings, N, mm/s, mm/s² (each absent key: not rated).
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ActuatorsTable {
    #[serde(rename = "slide_peak_force_N")]
    slide_peak_force_n: Option<f64>,
    #[serde(rename = "slide_continuous_force_N")]
    slide_continuous_force_n: Option<f64>,
    slide_max_speed_mm_s: Option<f64>,
    slide_max_acceleration_mm_s2: Option<f64>,
    #[serde(rename = "leg_peak_force_N")]
    leg_peak_force_n: Option<f64>,
    #[serde(rename = "leg_continuous_force_N")]
    leg_continuous_force_n: Option<f64>,
    leg_max_speed_mm_s: Option<f64>,
    leg_max_acceleration_mm_s2: Option<f64>,
}

/// A machine with what its description says beyond the geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Machine {
    /// The kinematic machine.
    pub platform: Platform,
    /// Mass properties and friction, when the description has a `[mass]` table.
    pub dynamics: Option<DynamicModel>,
    /// Actuator ratings (unrated where the `[actuators]` table is silent).
    pub ratings: ActuatorRatings,
    /// Motion-cueing parameters (defaults where the `[cueing]` table is silent).
    pub cueing: CueingParams,
    /// The yaw turntable, when the description has a `[turntable]` table.
    pub turntable: Option<Turntable>,
    /// Where the description came from, for messages.
    pub origin: String,
}

impl Machine {
    /// The dynamic model, or an error saying the description lacks `[mass]`.
    ///
    /// # Errors
    /// When the description has no `[mass]` table.
    pub fn dynamics(&self) -> Result<&DynamicModel> {
        self.dynamics.as_ref().ok_or_else(|| {
            anyhow!(
                "{}: no [mass] table: the dynamics needs the bodies' masses (keys platform_kg, \
                 platform_com_mm, platform_inertia_kgm2, carriage_kg, housing_kg, housing_com_mm, \
                 housing_inertia_kgm2, rod_kg, rod_com_mm, rod_inertia_kgm2; see \
                 platforms/paper-optimum.toml)",
                self.origin
            )
        })
    }
}

fn mass_properties(t: &MassTable, origin: &str) -> Result<MassProperties> {
    let i = &t.platform_inertia_kgm2;
    let inertia = match i.len() {
        3 => Matrix3::from_diagonal(&Vector3::new(i[0], i[1], i[2])),
        6 => Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2]),
        n => {
            return Err(anyhow!(
                "{origin}: key mass.platform_inertia_kgm2: expected [Ixx, Iyy, Izz] or [Ixx, Iyy, \
                 Izz, Ixy, Ixz, Iyz], got {n} numbers"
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
        gravity: t
            .gravity_mps2
            .unwrap_or(trislide::dynamics::STANDARD_GRAVITY),
    };
    mass.validate()
        .map_err(|e| anyhow!("{origin}: {}", describe_error(&e)))?;
    Ok(mass)
}

fn non_negative(origin: &str, key: &str, v: Option<f64>, default: f64) -> Result<f64> {
    match v {
        None => Ok(default),
        Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
        Some(x) => Err(anyhow!(
            "{origin}: key {key}: must be a finite number, zero or more, got {x}"
        )),
    }
}

fn positive(origin: &str, key: &str, v: Option<f64>, scale: f64) -> Result<f64> {
    match v {
        None => Ok(f64::INFINITY),
        Some(x) if x.is_finite() && x > 0.0 => Ok(x * scale),
        Some(x) => Err(anyhow!(
            "{origin}: key {key}: must be a positive finite number, got {x}"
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

fn ratings(t: &ActuatorsTable, origin: &str) -> Result<ActuatorRatings> {
    let r = |key: &str, v, scale| positive(origin, &format!("actuators.{key}"), v, scale);
    Ok(ActuatorRatings {
        slide: Rating {
            peak_force: r("slide_peak_force_N", t.slide_peak_force_n, 1.0)?,
            continuous_force: r("slide_continuous_force_N", t.slide_continuous_force_n, 1.0)?,
            max_speed: r("slide_max_speed_mm_s", t.slide_max_speed_mm_s, 1e-3)?,
            max_acceleration: r(
                "slide_max_acceleration_mm_s2",
                t.slide_max_acceleration_mm_s2,
                1e-3,
            )?,
        },
        leg: Rating {
            peak_force: r("leg_peak_force_N", t.leg_peak_force_n, 1.0)?,
            continuous_force: r("leg_continuous_force_N", t.leg_continuous_force_n, 1.0)?,
            max_speed: r("leg_max_speed_mm_s", t.leg_max_speed_mm_s, 1e-3)?,
            max_acceleration: r(
                "leg_max_acceleration_mm_s2",
                t.leg_max_acceleration_mm_s2,
                1e-3,
            )?,
        },
    })
}

/// The `[geometry]` table of a description (millimetres), also a plan's inline `base`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryTable {
    platform_height_mm: f64,
    base_height_mm: f64,
    home_height_mm: f64,
    leg_stroke_mm: f64,
    slide_range_mm: f64,
    leg_min_length_mm: Option<f64>,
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExplicitTable {
    slideway_starts_mm: [[f64; 3]; 3],
    slideway_ends_mm: [[f64; 3]; 3],
    platform_joints_mm: [[f64; 3]; 3],
    home_height_mm: f64,
    leg_stroke_mm: f64,
    leg_min_length_mm: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsTable {
    spherical_joint_cone_deg: Option<f64>,
    leg_tilt_range_deg: Option<[f64; 2]>,
    leg_clearance_mm: Option<f64>,
}

fn point_m(p: [f64; 3]) -> Vector3 {
    Vector3::new(p[0], p[1], p[2]) / 1000.0
}

/// Parses a description from its text. `origin` names where it came from in errors (a file
/// path, or `built-in paper-optimum`); `default_name` is used when the text sets no `name`.
///
/// # Errors
/// A message naming `origin`, the key and the reason, for TOML syntax errors, unknown or
/// missing keys, wrong types, and every validation failure of [`Platform`].
pub fn parse_description(text: &str, origin: &str, default_name: &str) -> Result<Platform> {
    parse_machine(text, origin, default_name).map(|m| m.platform)
}

/// Parses a description with its `[mass]`, `[friction]` and `[actuators]` tables.
///
/// # Errors
/// As [`parse_description`], and for invalid values in those tables (naming the key).
pub fn parse_machine(text: &str, origin: &str, default_name: &str) -> Result<Machine> {
    let d: Description =
        toml::from_str(text).map_err(|e| anyhow!("{origin}: {}", e.to_string().trim_end()))?;
    let dynamics = match &d.mass {
        None => {
            if d.friction.is_some() {
                return Err(anyhow!(
                    "{origin}: [friction] is given without [mass]: the dynamics needs both"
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
    let turntable = match &d.turntable {
        None => None,
        Some(t) => {
            let inertia =
                non_negative(origin, "turntable.inertia_kgm2", Some(t.inertia_kgm2), 0.0)?;
            let rate = positive(
                origin,
                "turntable.max_rate_deg_s",
                t.max_rate_deg_s,
                1f64.to_radians(),
            )?;
            let accel = positive(
                origin,
                "turntable.max_acceleration_deg_s2",
                t.max_acceleration_deg_s2,
                1f64.to_radians(),
            )?;
            let pick = |v: f64, d: f64| if v.is_finite() { v } else { d };
            Some(Turntable {
                inertia,
                limits: [
                    pick(rate, 120f64.to_radians()),
                    pick(accel, 60f64.to_radians()),
                ],
            })
        }
    };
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
            return Err(anyhow!(
                "{origin}: both [geometry] and [explicit] are given; a description has exactly one"
            ));
        }
        (None, None) => {
            return Err(anyhow!(
                "{origin}: missing table [geometry] (or [explicit]): the machine has no geometry"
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
    let platform = platform.map_err(|e| anyhow!("{origin}: {}", describe_error(&e)))?;
    Ok(Machine {
        platform,
        dynamics,
        ratings,
        cueing,
        turntable,
        origin: origin.to_owned(),
    })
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

fn describe_error(e: &trislide::Error) -> String {
    match e {
        trislide::Error::InvalidPlatform { field, reason } => format!("key {field}: {reason}"),
        other => other.to_string(),
    }
}

/// Loads the machine: the file at `path` if given, else the built-in paper optimum.
///
/// A path that does not exist but names a built-in machine (`paper-optimum`,
/// `paper-round3`) selects it.
///
/// # Errors
/// When the file cannot be read or its description is invalid (see [`parse_description`]).
pub fn load_platform(path: Option<&Path>) -> Result<Platform> {
    load_machine(path).map(|m| m.platform)
}

/// Loads the machine with its dynamics tables, as [`load_platform`] finds it.
///
/// # Errors
/// As [`load_platform`].
pub fn load_machine(path: Option<&Path>) -> Result<Machine> {
    let Some(path) = path else {
        return parse_machine(
            PAPER_OPTIMUM_TOML,
            "built-in paper-optimum",
            "paper-optimum",
        );
    };
    if !path.exists()
        && let Some((name, text)) = BUILT_IN.iter().find(|(n, _)| path.as_os_str() == *n)
    {
        return parse_machine(text, &format!("built-in {name}"), name);
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read platform description {}", path.display()))?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "platform".into());
    parse_machine(&text, &path.display().to_string(), &stem)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped default file describes exactly the library's built-in machine.
    #[test]
    fn built_in_description_is_the_library_default() {
        let parsed = load_platform(None).unwrap();
        assert_eq!(parsed, Platform::paper_optimum());
    }

    #[test]
    fn round3_is_the_papers_third_result() {
        let p = parse_description(PAPER_ROUND3_TOML, "round3", "x").unwrap();
        let g = p.symmetric_geometry().unwrap();
        assert_eq!(
            (
                g.platform_height,
                g.base_height,
                g.home_height,
                g.leg_stroke
            ),
            (0.230, 1.050, 0.550, 0.400)
        );
        assert_eq!(p.name(), "paper-round3");
    }

    #[test]
    fn both_or_neither_geometry_table_is_an_error() {
        let both = format!(
            "{PAPER_OPTIMUM_TOML}\n[explicit]\nslideway_starts_mm = [[0,0,0],[0,0,0],[0,0,0]]\n\
             slideway_ends_mm = [[0,0,0],[0,0,0],[0,0,0]]\nplatform_joints_mm = [[0,0,0],[0,0,0],[0,0,0]]\n\
             home_height_mm = 1\nleg_stroke_mm = 1\n"
        );
        let e = parse_description(&both, "f.toml", "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.toml") && e.contains("exactly one"), "{e}");
        let e = parse_description("name = \"n\"", "g.toml", "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("g.toml") && e.contains("[geometry]"), "{e}");
    }

    #[test]
    fn name_defaults_to_the_file_stem() {
        let text = PAPER_OPTIMUM_TOML.replace("name = \"paper-optimum\"", "");
        assert_eq!(
            parse_description(&text, "o", "stem").unwrap().name(),
            "stem"
        );
    }
}
