//! Motion files (TOML): a start pose, per-axis sinusoids and chained point-to-point moves, in
//! millimetres, degrees and seconds, read into a [`Motion`].
//!
//! ```toml
//! duration_s = 6.0            # optional: how long to sample (default: the motion's length)
//! rate_hz = 1000.0            # optional: the sampling rate
//! start = [0, 0, 0, 0, 0, 0]  # optional: x, y, z mm, roll, pitch, yaw deg, home-relative
//! [[sine]]                    # any number: AXIS amplitude (mm or deg) at frequency_hz
//! axis = "z"
//! amplitude = 40.0
//! frequency_hz = 0.5
//! # phase_deg = 0, offset = 0
//! [[move]]                    # any number, one after the other from `start`
//! to = [0, 0, 50, 0, 5, 0]
//! duration_s = 1.5
//! # profile = "quintic" or "jerk_limited" (with acceleration_fraction, jerk_fraction); dwell_s
//! ```

use std::path::Path;

use serde::Deserialize;

use super::{invalid, read_file, toml_reason};
use crate::dynamics::motion::{Motion, Move, Profile, Sinusoid};
use crate::error::Result;
use crate::pose::Pose;

/// A motion file read: the motion (SI) and the sampling it asks for.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionFile {
    /// The motion.
    pub motion: Motion,
    /// `duration_s`: how long to sample, seconds, when the file says.
    pub duration: Option<f64>,
    /// `rate_hz`: the sampling rate, Hz, when the file says.
    pub rate: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MotionTable {
    duration_s: Option<f64>,
    rate_hz: Option<f64>,
    start: Option<[f64; 6]>,
    #[serde(default)]
    sine: Vec<SineTable>,
    #[serde(default, rename = "move")]
    moves: Vec<MoveTable>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SineTable {
    axis: String,
    amplitude: f64,
    frequency_hz: f64,
    phase_deg: Option<f64>,
    offset: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MoveTable {
    to: [f64; 6],
    duration_s: f64,
    profile: Option<String>,
    acceleration_fraction: Option<f64>,
    jerk_fraction: Option<f64>,
    dwell_s: Option<f64>,
}

/// A pose axis by name (`x`, `y`, `z`, `roll`, `pitch`, `yaw`, any case): its index in a pose
/// and the scale from file units (mm, degrees) to SI.
#[must_use]
pub fn axis(name: &str) -> Option<(usize, f64)> {
    let k = ["x", "y", "z", "roll", "pitch", "yaw"]
        .iter()
        .position(|a| a.eq_ignore_ascii_case(name.trim()))?;
    Some((k, if k < 3 { 1e-3 } else { 1f64.to_radians() }))
}

/// Reads a motion file's text; `origin` names it in errors.
///
/// # Errors
/// [`crate::Error::InvalidDescription`] naming `origin` for TOML errors, unknown keys, an
/// unknown axis or profile (with the sine's or move's number), and an invalid motion.
pub fn read_motion(text: &str, origin: &str) -> Result<MotionFile> {
    let file: MotionTable = toml::from_str(text).map_err(|e| invalid(origin, toml_reason(&e)))?;
    let mut motion = Motion {
        start: file.start.map_or(Pose::HOME, Pose::from_mm_deg),
        ..Motion::default()
    };
    for (k, s) in file.sine.iter().enumerate() {
        let (index, scale) = axis(&s.axis).ok_or_else(|| {
            invalid(
                origin,
                format!(
                    "sine {}: axis '{}' is not x, y, z, roll, pitch or yaw",
                    k + 1,
                    s.axis
                ),
            )
        })?;
        motion.sines.push(Sinusoid {
            axis: index,
            amplitude: s.amplitude * scale,
            frequency: s.frequency_hz,
            phase: s.phase_deg.unwrap_or(0.0).to_radians(),
            offset: s.offset.unwrap_or(0.0) * scale,
        });
    }
    for (k, m) in file.moves.iter().enumerate() {
        let profile = match m.profile.as_deref() {
            None | Some("quintic") => Profile::Quintic,
            Some("jerk_limited" | "jerk") => Profile::JerkLimited {
                acceleration_fraction: m.acceleration_fraction.unwrap_or(0.25),
                jerk_fraction: m.jerk_fraction.unwrap_or(0.25),
            },
            Some(other) => {
                return Err(invalid(
                    origin,
                    format!(
                        "move {}: profile '{other}' is not quintic or jerk_limited",
                        k + 1
                    ),
                ));
            }
        };
        motion.moves.push(Move {
            to: Pose::from_mm_deg(m.to),
            duration: m.duration_s,
            profile,
            dwell: m.dwell_s.unwrap_or(0.0),
        });
    }
    motion
        .validate()
        .map_err(|e| invalid(origin, e.to_string()))?;
    Ok(MotionFile {
        motion,
        duration: file.duration_s,
        rate: file.rate_hz,
    })
}

/// Reads a motion file.
///
/// # Errors
/// [`crate::Error::Unreadable`] when it cannot be read, else as [`read_motion`].
pub fn load_motion(path: impl AsRef<Path>) -> Result<MotionFile> {
    let path = path.as_ref();
    let text = read_file(path, "motion file")?;
    read_motion(&text, &path.display().to_string())
}
