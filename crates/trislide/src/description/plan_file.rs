//! Design plan files (TOML): the orthogonal array, the factors (geometry keys of a machine
//! description, levels in mm), the weights of eq. 46, an optional S/N response, and the base
//! machine that gives every key no factor varies; read into a [`Plan`].

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::tables::GeometryTable;
use super::{BUILT_IN, invalid, read_file, toml_reason};
use crate::design::arrays::{OrthogonalArray, STANDARD_ARRAYS};
use crate::design::workspace::Axis;
use crate::design::{Factor, Plan, Response, SignalToNoise, validate_plan};
use crate::error::{Error, Result};
use crate::geometry::{Limits, Platform};
use crate::machine::Machine;

/// A plan file read: the plan (SI) and the names to print.
#[derive(Debug, Clone)]
pub struct PlanFile {
    /// The plan's `name` (default: the file's stem).
    pub name: String,
    /// The base machine's name (`inline` for a `base` table).
    pub base_name: String,
    /// The plan, in SI.
    pub plan: Plan,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanTable {
    name: Option<String>,
    #[allow(dead_code)]
    description: Option<String>,
    array: String,
    #[serde(alias = "base_platform", alias = "platform")]
    base: Option<toml::Value>,
    weights: Option<toml::Value>,
    response: Option<ResponseTable>,
    #[serde(alias = "factor")]
    factors: Vec<FactorTable>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WeightsTable {
    x: Option<f64>,
    y: Option<f64>,
    z: Option<f64>,
    roll: Option<f64>,
    pitch: Option<f64>,
    yaw: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResponseTable {
    axis: String,
    ratio: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FactorTable {
    name: String,
    key: String,
    levels: Vec<f64>,
    column: Option<usize>,
}

/// Reads a value of a plan that may take two forms, naming the key in errors.
fn from_value<T: serde::de::DeserializeOwned>(
    value: toml::Value,
    origin: &str,
    key: &str,
) -> Result<T> {
    value
        .try_into()
        .map_err(|e: toml::de::Error| invalid(origin, format!("key {key}: {}", toml_reason(&e))))
}

/// An S/N response from an axis name (`x` ... `yaw`) and a ratio name (`larger`, `smaller`,
/// `nominal`).
///
/// # Errors
/// [`Error::InvalidInput`] naming the unknown axis or ratio and the known ones.
pub fn parse_response(axis: &str, ratio: &str) -> Result<Response> {
    let bad = |reason: String| Error::InvalidInput {
        what: "response".into(),
        reason,
    };
    let axis = Axis::ALL
        .iter()
        .position(|a| a.name() == axis)
        .ok_or_else(|| bad(format!("unknown axis '{axis}' (x, y, z, roll, pitch, yaw)")))?;
    let ratio = match ratio {
        "larger" => SignalToNoise::LargerTheBetter,
        "smaller" => SignalToNoise::SmallerTheBetter,
        "nominal" => SignalToNoise::NominalTheBest,
        other => {
            return Err(bad(format!(
                "unknown ratio '{other}' (larger, smaller, nominal)"
            )));
        }
    };
    Ok(Response::Axis { axis, ratio })
}

/// The reason of an [`Error::InvalidInput`] alone (its `what` is said by the caller).
fn reason_of(e: &Error) -> String {
    match e {
        Error::InvalidInput { reason, .. } => reason.clone(),
        other => other.to_string(),
    }
}

/// Reads a plan's text. `origin` names it in errors; `dir` is where a `base` that names a
/// file is looked for first (the plan's folder); `default_name` is the plan's name when it sets
/// none.
///
/// # Errors
/// [`Error::InvalidDescription`] naming `origin` and the key when the text is not valid TOML,
/// has unknown or missing keys, names an unknown array, axis or ratio, or its base machine is
/// invalid or not symmetric.
pub fn read_plan(
    text: &str,
    origin: &str,
    dir: Option<&Path>,
    default_name: &str,
) -> Result<PlanFile> {
    let file: PlanTable = toml::from_str(text).map_err(|e| invalid(origin, toml_reason(&e)))?;
    let array = OrthogonalArray::standard(&file.array).ok_or_else(|| {
        invalid(
            origin,
            format!(
                "key array: unknown array '{}' (known: {})",
                file.array,
                STANDARD_ARRAYS.join(", ")
            ),
        )
    })?;
    // The base machine, and the name a report gives it (its own, or `inline`).
    let (base, base_name) = match file.base {
        Some(table @ toml::Value::Table(_)) => {
            let g: GeometryTable = from_value(table, origin, "base")?;
            let platform = Platform::from_geometry("plan base", g.to_geometry(), Limits::default())
                .map_err(|e| invalid(origin, format!("key base: {e}")))?;
            (platform, "inline".to_owned())
        }
        Some(toml::Value::String(name)) => named_base(&name, origin, dir)?,
        None => named_base("paper-optimum", origin, dir)?,
        Some(_) => {
            return Err(invalid(
                origin,
                "key base: expected a machine's name or file, or a table of [geometry] keys",
            ));
        }
    };
    let geometry = *base.symmetric_geometry().ok_or_else(|| {
        invalid(
            origin,
            format!(
                "key base: '{base_name}' is in explicit form; a plan varies the [geometry] keys \
                 of a symmetric machine"
            ),
        )
    })?;
    let weights = match file.weights {
        None => [1.0; 6],
        Some(list @ toml::Value::Array(_)) => from_value::<[f64; 6]>(list, origin, "weights")?,
        Some(table) => {
            let w: WeightsTable = from_value(table, origin, "weights")?;
            [w.x, w.y, w.z, w.roll, w.pitch, w.yaw].map(|v| v.unwrap_or(1.0))
        }
    };
    let response = match file.response {
        None => Response::Eta,
        Some(r) => parse_response(&r.axis, &r.ratio)
            .map_err(|e| invalid(origin, format!("key response: {}", reason_of(&e))))?,
    };
    let factors = file
        .factors
        .into_iter()
        .enumerate()
        .map(|(i, f)| {
            let column = match f.column {
                Some(0) => {
                    return Err(invalid(
                        origin,
                        format!("factor {}: key column: columns count from 1", f.name),
                    ));
                }
                Some(c) => c - 1,
                None => i,
            };
            Ok(Factor {
                levels: f.levels.iter().map(|v| v / 1000.0).collect(),
                name: f.name,
                key: f.key,
                column,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let plan = Plan {
        array,
        factors,
        weights,
        base: geometry,
        limits: *base.limits(),
        response,
    };
    validate_plan(&plan).map_err(|e| invalid(origin, e.to_string()))?;
    Ok(PlanFile {
        name: file.name.unwrap_or_else(|| default_name.to_owned()),
        base_name,
        plan,
    })
}

/// The base machine a plan names: a built-in name, else a file beside the plan, else a file
/// relative to the working directory.
fn named_base(name: &str, origin: &str, dir: Option<&Path>) -> Result<(Platform, String)> {
    base_machine(name, origin, dir).map(|m| {
        let name = m.name().to_owned();
        (m.platform, name)
    })
}

/// The base machine a plan or a spec names: a built-in machine, or a description file looked
/// for beside the plan first (`dir`), then as given. Errors name `origin` and the `base` key.
pub(super) fn base_machine(name: &str, origin: &str, dir: Option<&Path>) -> Result<Machine> {
    let beside_plan = dir.map(|d| d.join(name));
    if BUILT_IN.iter().any(|(n, _)| *n == name) {
        Machine::builtin(name)
    } else {
        match beside_plan {
            Some(p) if p.exists() => Machine::from_path(p),
            _ => Machine::from_path(PathBuf::from(name)),
        }
    }
    .map_err(|e| invalid(origin, format!("key base: the base machine '{name}': {e}")))
}

/// Reads a plan file (a `base` file is looked for beside it first).
///
/// # Errors
/// [`Error::Unreadable`] when it cannot be read, else as [`read_plan`].
pub fn load_plan(path: impl AsRef<Path>) -> Result<PlanFile> {
    let path = path.as_ref();
    let text = read_file(path, "plan")?;
    let stem = path
        .file_stem()
        .map_or_else(|| "plan".into(), |s| s.to_string_lossy().into_owned());
    read_plan(&text, &path.display().to_string(), path.parent(), &stem)
}
