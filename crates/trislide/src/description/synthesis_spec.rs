//! Synthesis spec files (TOML): the base machine, the bounds of the design variables (mm),
//! the requirements (a box of poses on a grid, listed poses, a dexterity floor, a motion file)
//! and the objectives; read into a [`Spec`].
//!
//! ```toml
//! base = "paper-optimum"                 # a built-in machine, or a description file
//! [variables]                            # geometry keys, [lower, upper] mm
//! base_height_mm = [700, 1400]
//! leg_stroke_mm = [150, 400]
//! [requirements]
//! box = { z_mm = [-80, 80], roll_deg = [-12, 12], points = 3 }
//! poses = [[0, 0, 120, 0, 0, 0]]
//! min_inverse_condition = 0.05
//! motion_file = "motions/heave-and-roll.toml"
//! [objectives]
//! minimise = ["base_height_mm", "leg_stroke_mm"]
//! maximise = ["min_inverse_condition"]
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::motion_file::load_motion;
use super::plan_file::base_machine;
use super::{invalid, read_file, toml_reason};
use crate::design::synthesis::{
    Objective, QUANTITIES, Quantity, Requirements, Spec, SynthesisOptions, Variable,
};
use crate::error::Result;
use crate::geometry::SymmetricGeometry;
use crate::math::Real;
use crate::pose::Pose;

/// The most grid poses a box may ask for.
pub const MAX_GRID_POSES: usize = 100_000;
/// The sampling rate of a motion file's forces, at most (Hz): peaks of motions a seat feels
/// (below 30 Hz) are resolved, and a design is checked in milliseconds.
pub const MOTION_RATE_HZ: Real = 250.0;

/// A spec file read: the spec (SI), the search settings it gives, its name.
#[derive(Debug, Clone)]
pub struct SpecFile {
    /// The spec's `name` (default: the file's stem).
    pub name: String,
    /// The spec.
    pub spec: Spec,
    /// `seed`, `population`, `generations` where the file sets them, else the defaults.
    pub options: SynthesisOptions,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecTable {
    name: Option<String>,
    #[allow(dead_code)]
    description: Option<String>,
    base: Option<String>,
    seed: Option<u64>,
    population: Option<usize>,
    generations: Option<usize>,
    variables: toml::Table,
    #[serde(default)]
    requirements: RequirementsTable,
    objectives: ObjectivesTable,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RequirementsTable {
    #[serde(rename = "box")]
    grid: Option<BoxTable>,
    #[serde(default)]
    poses: Vec<[f64; 6]>,
    min_inverse_condition: Option<f64>,
    motion_file: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxTable {
    x_mm: Option<[f64; 2]>,
    y_mm: Option<[f64; 2]>,
    z_mm: Option<[f64; 2]>,
    roll_deg: Option<[f64; 2]>,
    pitch_deg: Option<[f64; 2]>,
    yaw_deg: Option<[f64; 2]>,
    points: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectivesTable {
    #[serde(default, alias = "minimize")]
    minimise: Vec<String>,
    #[serde(default, alias = "maximize")]
    maximise: Vec<String>,
}

/// The poses of a box's grid: `points` values per axis that spans, corners included, in
/// mm and degrees (home-relative).
fn grid(b: &BoxTable, origin: &str) -> Result<Vec<Pose>> {
    let axes = [b.x_mm, b.y_mm, b.z_mm, b.roll_deg, b.pitch_deg, b.yaw_deg];
    let names = ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"];
    if b.points < 2 {
        return Err(invalid(
            origin,
            format!("key requirements.box.points: at least 2, got {}", b.points),
        ));
    }
    let mut values: Vec<Vec<f64>> = Vec::new();
    for (axis, name) in axes.iter().zip(names) {
        values.push(match axis {
            None => vec![0.0],
            Some([lo, hi]) if lo.is_finite() && hi.is_finite() && lo <= hi => {
                if lo == hi {
                    vec![*lo]
                } else {
                    (0..b.points)
                        .map(|k| lo + (hi - lo) * k as f64 / (b.points - 1) as f64)
                        .collect()
                }
            }
            Some([lo, hi]) => {
                return Err(invalid(
                    origin,
                    format!(
                        "key requirements.box.{name}: [{lo}, {hi}] is not an increasing pair of numbers"
                    ),
                ));
            }
        });
    }
    let count: usize = values.iter().map(Vec::len).product();
    if count > MAX_GRID_POSES {
        return Err(invalid(
            origin,
            format!(
                "key requirements.box: {count} grid poses (at most {MAX_GRID_POSES}): use fewer points"
            ),
        ));
    }
    let mut poses = Vec::with_capacity(count);
    for k in 0..count {
        let mut rest = k;
        let mut v = [0.0; 6];
        for a in (0..6).rev() {
            v[a] = values[a][rest % values[a].len()];
            rest /= values[a].len();
        }
        poses.push(Pose::from_mm_deg(v));
    }
    Ok(poses)
}

/// Finds a file named in a spec: beside the spec first, then as given.
fn beside(name: &str, dir: Option<&Path>) -> PathBuf {
    match dir.map(|d| d.join(name)) {
        Some(p) if p.exists() => p,
        _ => PathBuf::from(name),
    }
}

/// Reads a spec's text. `origin` names it in errors; `dir` is where the files it names are
/// looked for first; `default_name` is its name when it sets none.
///
/// # Errors
/// [`crate::Error::InvalidDescription`] naming `origin` and the key for invalid TOML, unknown
/// keys, unknown variables or objectives, bad bounds, a base machine that cannot be read or is
/// not symmetric, or a motion file that cannot be read.
pub fn read_spec(
    text: &str,
    origin: &str,
    dir: Option<&Path>,
    default_name: &str,
) -> Result<SpecFile> {
    let file: SpecTable = toml::from_str(text).map_err(|e| invalid(origin, toml_reason(&e)))?;
    let base_name = file.base.as_deref().unwrap_or("paper-optimum");
    let base = base_machine(base_name, origin, dir)?;
    let geometry = *base.platform.symmetric_geometry().ok_or_else(|| {
        invalid(
            origin,
            format!(
                "key base: '{base_name}' is in explicit form; a synthesis varies the [geometry] \
                 keys of a symmetric machine"
            ),
        )
    })?;
    let mut variables = Vec::new();
    for (key, bounds) in &file.variables {
        let [lo, hi]: [f64; 2] = bounds.clone().try_into().map_err(|_| {
            invalid(
                origin,
                format!("key variables.{key}: expected [lower, upper] in mm"),
            )
        })?;
        let (lo, hi) = (&lo, &hi);
        if !SymmetricGeometry::KEYS.contains(&key.as_str()) {
            return Err(invalid(
                origin,
                format!(
                    "key variables.{key}: not a geometry key (known: {})",
                    SymmetricGeometry::KEYS.join(", ")
                ),
            ));
        }
        if !(lo.is_finite() && hi.is_finite() && *lo > 0.0 && lo < hi) {
            return Err(invalid(
                origin,
                format!("key variables.{key}: [{lo}, {hi}] mm must be positive and increasing"),
            ));
        }
        variables.push(Variable {
            key: key.clone(),
            lower: lo / 1000.0,
            upper: hi / 1000.0,
        });
    }
    let r = file.requirements;
    let mut poses = match &r.grid {
        Some(b) => grid(b, origin)?,
        None => Vec::new(),
    };
    for (k, p) in r.poses.iter().enumerate() {
        if !p.iter().all(|v| v.is_finite()) {
            return Err(invalid(
                origin,
                format!("key requirements.poses: pose {} is not finite", k + 1),
            ));
        }
        poses.push(Pose::from_mm_deg(*p));
    }
    let motion = match &r.motion_file {
        None => None,
        Some(name) => {
            let m = load_motion(beside(name, dir))
                .map_err(|e| invalid(origin, format!("key requirements.motion_file: {e}")))?;
            let duration = m.duration.unwrap_or_else(|| m.motion.moves_duration());
            let rate = m.rate.unwrap_or(MOTION_RATE_HZ).min(MOTION_RATE_HZ);
            Some(
                m.motion
                    .samples(duration, rate)
                    .map_err(|e| invalid(origin, format!("key requirements.motion_file: {e}")))?,
            )
        }
    };
    let mut objectives = Vec::new();
    for (names, maximise) in [
        (&file.objectives.minimise, false),
        (&file.objectives.maximise, true),
    ] {
        for name in names {
            let quantity = Quantity::parse(name).ok_or_else(|| {
                invalid(
                    origin,
                    format!(
                        "key objectives: unknown objective '{name}' (a design variable, or one \
                         of {})",
                        QUANTITIES.join(", ")
                    ),
                )
            })?;
            if objectives
                .iter()
                .any(|o: &Objective| o.quantity == quantity)
            {
                return Err(invalid(
                    origin,
                    format!("key objectives: '{name}' is named twice"),
                ));
            }
            objectives.push(Objective { quantity, maximise });
        }
    }
    let spec = Spec {
        base,
        geometry,
        variables,
        requirements: Requirements {
            poses,
            min_inverse_condition: r.min_inverse_condition,
            motion,
        },
        objectives,
    };
    spec.validate().map_err(|e| {
        invalid(
            origin,
            match e {
                crate::Error::InvalidInput { reason, .. } => reason,
                other => other.to_string(),
            },
        )
    })?;
    let defaults = SynthesisOptions::default();
    Ok(SpecFile {
        name: file.name.unwrap_or_else(|| default_name.to_owned()),
        spec,
        options: SynthesisOptions {
            population: file.population.unwrap_or(defaults.population),
            generations: file.generations.unwrap_or(defaults.generations),
            seed: file.seed.unwrap_or(defaults.seed),
        },
    })
}

/// Reads a spec file (the files it names are looked for beside it first).
///
/// # Errors
/// [`crate::Error::Unreadable`] when it cannot be read, else as [`read_spec`].
pub fn load_spec(path: impl AsRef<Path>) -> Result<SpecFile> {
    let path = path.as_ref();
    let text = read_file(path, "synthesis spec")?;
    let stem = path
        .file_stem()
        .map_or_else(|| "spec".into(), |s| s.to_string_lossy().into_owned());
    read_spec(&text, &path.display().to_string(), path.parent(), &stem)
}
