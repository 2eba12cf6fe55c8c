//! Training profile files (TOML): a `name`, a `description`, and `[[phase]]` tables, each with
//! a `name`, a `duration_s`, optionally the turntable's target (`turntable_deg_s` at
//! `turntable_deg_s2`), the platform's (`to`, mm and degrees, at `rate_mm_s` and `rate_deg_s`),
//! what the rider should feel (`expect = "felt"` or `"unfelt"` over `channels`, or the lists
//! `felt` and `unfelt`) and, in words, `feel`; read into a [`Profile`]. The built-in profiles
//! ([`BUILT_IN_PROFILES`]) are the classic illusions under `profiles/`.

use std::path::Path;

use serde::Deserialize;

use super::{invalid, read_file, toml_reason};
use crate::drive::perception::CHANNELS;
use crate::drive::profile::{Expectation, Phase, PoseTarget, Profile, TurntableTarget};
use crate::error::Result;
use crate::pose::Pose;

/// The built-in profiles, `(name, text)`.
pub const BUILT_IN_PROFILES: [(&str, &str); 4] = [
    (
        "graveyard-spin",
        include_str!("../../../../profiles/graveyard-spin.toml"),
    ),
    ("leans", include_str!("../../../../profiles/leans.toml")),
    (
        "somatogravic",
        include_str!("../../../../profiles/somatogravic.toml"),
    ),
    (
        "coriolis",
        include_str!("../../../../profiles/coriolis.toml"),
    ),
];

/// The default rates of a platform move: 50 mm/s and 5 °/s.
pub const DEFAULT_POSE_RATES: [f64; 2] = [50.0, 5.0];
/// The default turntable acceleration: 30 °/s².
pub const DEFAULT_TURNTABLE_ACCELERATION_DEG_S2: f64 = 30.0;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileTable {
    name: Option<String>,
    description: Option<String>,
    #[serde(rename = "phase")]
    phases: Vec<PhaseTable>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PhaseTable {
    name: String,
    duration_s: f64,
    turntable_deg_s: Option<f64>,
    turntable_deg_s2: Option<f64>,
    to: Option<[f64; 6]>,
    rate_mm_s: Option<f64>,
    rate_deg_s: Option<f64>,
    expect: Option<String>,
    channels: Option<Vec<String>>,
    #[serde(default)]
    felt: Vec<String>,
    #[serde(default)]
    unfelt: Vec<String>,
    feel: Option<String>,
}

/// Reads a profile's text; `origin` names it in errors, `default_name` is its name when it
/// sets none.
///
/// # Errors
/// [`crate::Error::InvalidDescription`] naming `origin`, the phase and the key.
pub fn read_profile(text: &str, origin: &str, default_name: &str) -> Result<Profile> {
    let file: ProfileTable = toml::from_str(text).map_err(|e| invalid(origin, toml_reason(&e)))?;
    let mut phases = Vec::new();
    for (k, p) in file.phases.into_iter().enumerate() {
        let at = format!("phase {} ({})", k + 1, p.name);
        let channels = |names: &[String]| -> Result<[bool; 6]> {
            let mut set = [false; 6];
            for n in names {
                let c = CHANNELS.iter().position(|c| c == n).ok_or_else(|| {
                    invalid(
                        origin,
                        format!(
                            "{at}: unknown channel '{n}' (channels: {})",
                            CHANNELS.join(", ")
                        ),
                    )
                })?;
                set[c] = true;
            }
            Ok(set)
        };
        let mut expect = Vec::new();
        match p.expect.as_deref() {
            None => {
                if p.channels.is_some() {
                    return Err(invalid(origin, format!("{at}: channels without expect")));
                }
            }
            Some(word @ ("felt" | "unfelt")) => expect.push(Expectation {
                channels: match &p.channels {
                    Some(c) => channels(c)?,
                    None => [true; 6],
                },
                felt: word == "felt",
            }),
            Some(other) => {
                return Err(invalid(
                    origin,
                    format!("{at}: key expect: '{other}' is not \"felt\" or \"unfelt\""),
                ));
            }
        }
        if !p.felt.is_empty() {
            expect.push(Expectation {
                channels: channels(&p.felt)?,
                felt: true,
            });
        }
        if !p.unfelt.is_empty() {
            expect.push(Expectation {
                channels: channels(&p.unfelt)?,
                felt: false,
            });
        }
        let turntable = match (p.turntable_deg_s, p.turntable_deg_s2) {
            (Some(rate), acceleration) => Some(TurntableTarget {
                rate: rate.to_radians(),
                acceleration: acceleration
                    .unwrap_or(DEFAULT_TURNTABLE_ACCELERATION_DEG_S2)
                    .to_radians(),
            }),
            (None, Some(_)) => {
                return Err(invalid(
                    origin,
                    format!("{at}: turntable_deg_s2 without turntable_deg_s"),
                ));
            }
            (None, None) => None,
        };
        let pose = match p.to {
            Some(to) => Some(PoseTarget {
                to: Pose::from_mm_deg(to),
                linear_rate: p.rate_mm_s.unwrap_or(DEFAULT_POSE_RATES[0]) / 1000.0,
                angular_rate: p.rate_deg_s.unwrap_or(DEFAULT_POSE_RATES[1]).to_radians(),
            }),
            None if p.rate_mm_s.is_some() || p.rate_deg_s.is_some() => {
                return Err(invalid(origin, format!("{at}: a rate without `to`")));
            }
            None => None,
        };
        phases.push(Phase {
            name: p.name,
            duration: p.duration_s,
            turntable,
            pose,
            expect,
            feel: p.feel,
        });
    }
    let profile = Profile {
        name: file.name.unwrap_or_else(|| default_name.to_owned()),
        description: file.description,
        phases,
    };
    profile
        .validate()
        .map_err(|e| invalid(origin, e.to_string()))?;
    Ok(profile)
}

/// A built-in profile by name, or a profile file.
///
/// # Errors
/// [`crate::Error::Unreadable`] for a file that cannot be read, else as [`read_profile`].
pub fn load_profile(name_or_path: &str) -> Result<Profile> {
    if let Some((name, text)) = BUILT_IN_PROFILES.iter().find(|(n, _)| *n == name_or_path) {
        return read_profile(text, &format!("built-in profile {name}"), name);
    }
    let path = Path::new(name_or_path);
    let text = read_file(path, "profile")?;
    let stem = path
        .file_stem()
        .map_or_else(|| "profile".into(), |s| s.to_string_lossy().into_owned());
    read_profile(&text, &path.display().to_string(), &stem)
}
