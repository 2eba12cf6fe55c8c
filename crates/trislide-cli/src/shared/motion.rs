//! Motions for `dynamics` and `simulate`: `--motion` terms, motion files (read by the library)
//! and trajectory CSVs (with estimated derivatives), sampled at a rate.

use std::path::{Path, PathBuf};

use crate::shared::diagnostics::{Diagnostics, Verbosity};
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use trislide::Pose;
use trislide::dynamics::TurntableMotion;
use trislide::motion::{Motion, Move, PoseSample, Profile, Sinusoid, estimate_derivatives};

/// Where a motion comes from (one of three), and how it is sampled.
#[derive(Debug, Args)]
pub struct MotionArgs {
    /// A motion term, repeatable (terms add up): a sinusoid `AXIS:AMPLITUDE:FREQ_HZ[:PHASE_DEG
    /// [:OFFSET]]` (AXIS x, y, z in mm or roll, pitch, yaw in degrees), or a point-to-point move
    /// `move:X,Y,Z,ROLL,PITCH,YAW:DURATION_S[:quintic|jerk[:DWELL_S]]` from the previous move's
    /// end (home first).
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    pub motion: Vec<String>,

    /// A TOML motion file: optional `duration_s`, `rate_hz`, `start` (mm/deg), `[[sine]]`
    /// (`axis`, `amplitude`, `frequency_hz`, `phase_deg`, `offset`) and `[[move]]` (`to`,
    /// `duration_s`, `profile` = "quintic" or "jerk_limited", `acceleration_fraction`,
    /// `jerk_fraction`, `dwell_s`) tables.
    #[arg(long, value_name = "FILE", conflicts_with = "motion")]
    pub motion_file: Option<PathBuf>,

    /// A trajectory CSV: `t_s`, the six pose columns `x_mm..yaw_deg`, optionally the rates
    /// `vx_mm_s..vyaw_deg_s` and accelerations `ax_mm_s2..ayaw_deg_s2` (estimated by
    /// second-order finite differences when absent).
    #[arg(long, value_name = "CSV", conflicts_with_all = ["motion", "motion_file"])]
    pub trajectory: Option<PathBuf>,

    /// Length of the motion, s (default: the moves' duration, or 10 s of sinusoids).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,

    /// Sampling rate, Hz (default 1000, or the motion file's `rate_hz`).
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,

    /// A turntable under the base spinning steadily at this rate, °/s (about the z axis of
    /// {B}); a trajectory CSV may give its motion instead (`turntable_deg`, and optionally
    /// `turntable_deg_s`, `turntable_deg_s2`).
    #[arg(long, value_name = "DEG_S", allow_hyphen_values = true)]
    pub turntable_rate: Option<f64>,

    /// `--verbose`: every skipped trajectory row on standard error.
    #[command(flatten)]
    pub verbosity: Verbosity,
}

fn number(text: &str, what: &str) -> Result<f64> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| anyhow!("{what}: '{text}' is not a number"))?;
    if !v.is_finite() {
        bail!("{what}: '{text}' is not a finite number");
    }
    Ok(v)
}

/// Parses one `--motion` term into `motion`.
fn add_term(motion: &mut Motion, spec: &str) -> Result<()> {
    let what = format!("--motion '{spec}'");
    let parts: Vec<&str> = spec.split(':').collect();
    if parts[0].trim().eq_ignore_ascii_case("move") {
        if !(3..=5).contains(&parts.len()) {
            bail!("{what}: expected move:X,Y,Z,ROLL,PITCH,YAW:DURATION_S[:quintic|jerk[:DWELL_S]]");
        }
        let to =
            crate::shared::parse_n::<6>(parts[1], &what, "X,Y,Z,ROLL,PITCH,YAW (mm, degrees)")?;
        let duration = number(parts[2], &format!("{what} duration"))?;
        let profile = match parts.get(3).map(|p| p.trim().to_ascii_lowercase()) {
            None => Profile::Quintic,
            Some(p) if p == "quintic" => Profile::Quintic,
            Some(p) if p == "jerk" || p == "jerk_limited" => Profile::JerkLimited {
                acceleration_fraction: 0.25,
                jerk_fraction: 0.25,
            },
            Some(p) => bail!("{what}: profile '{p}' is not quintic or jerk"),
        };
        let dwell = match parts.get(4) {
            Some(d) => number(d, &format!("{what} dwell"))?,
            None => 0.0,
        };
        motion.moves.push(Move {
            to: Pose::from_mm_deg(to),
            duration,
            profile,
            dwell,
        });
        return Ok(());
    }
    let parts: Vec<&str> = if parts[0].trim().eq_ignore_ascii_case("sine") {
        parts[1..].to_vec()
    } else {
        parts
    };
    if !(3..=5).contains(&parts.len()) {
        bail!(
            "{what}: expected AXIS:AMPLITUDE:FREQ_HZ[:PHASE_DEG[:OFFSET]] or move:POSE:DURATION_S"
        );
    }
    let (index, scale) = trislide::description::motion_file::axis(parts[0]).ok_or_else(|| {
        anyhow!(
            "{what}: axis '{}' is not x, y, z, roll, pitch or yaw",
            parts[0]
        )
    })?;
    motion.sines.push(Sinusoid {
        axis: index,
        amplitude: number(parts[1], &format!("{what} amplitude"))? * scale,
        frequency: number(parts[2], &format!("{what} frequency"))?,
        phase: match parts.get(3) {
            Some(p) => number(p, &format!("{what} phase"))?.to_radians(),
            None => 0.0,
        },
        offset: match parts.get(4) {
            Some(o) => number(o, &format!("{what} offset"))? * scale,
            None => 0.0,
        },
    });
    Ok(())
}

pub use trislide::batch::{ACCELERATION_COLUMNS, RATE_COLUMNS};

/// The turntable columns of a trajectory CSV: its angle, and optionally its rate and
/// acceleration (°, °/s, °/s²).
pub const TURNTABLE_COLUMNS: [&str; 3] = ["turntable_deg", "turntable_deg_s", "turntable_deg_s2"];

/// A motion sampled: the platform's samples, the motion they came from (not for a
/// trajectory), the bad trajectory rows, and the turntable's motion at each sample when it
/// turns.
pub struct Sampled {
    /// The platform's samples.
    pub samples: Vec<PoseSample>,
    /// The motion (for `--motion` and `--motion-file`).
    pub motion: Option<Motion>,
    /// Trajectory rows left out.
    pub bad: usize,
    /// The turntable at each sample.
    pub turntable: Option<Vec<TurntableMotion>>,
}

/// Reads a trajectory CSV into samples (SI), estimating missing rates and accelerations, and
/// the turntable's motion when it has a `turntable_deg` column. Bad rows are reported through
/// `diagnostics` with their line and left out.
///
/// # Errors
/// When the file cannot be read, lacks a column, a column group is incomplete, or fewer than
/// three good rows remain.
pub fn read_trajectory(
    path: &Path,
    diagnostics: &mut Diagnostics,
) -> Result<(Vec<PoseSample>, usize, Option<Vec<TurntableMotion>>)> {
    let origin = path.display().to_string();
    let mut reader = crate::shared::batch::csv_reader()
        .from_path(path)
        .with_context(|| format!("cannot read trajectory {origin}"))?;
    let headers = reader
        .headers()
        .with_context(|| format!("{origin}: cannot read the header"))?
        .clone();
    let find = |name: &str| headers.iter().position(|h| h == name);
    let time = crate::shared::batch::header_columns(&headers, &["t_s"])
        .map_err(|e| anyhow!("{origin}: {e}"))?[0];
    let pose = crate::shared::batch::header_columns(&headers, &crate::shared::batch::POSE_COLUMNS)
        .map_err(|e| anyhow!("{origin}: {e}"))?;
    let group = |names: &[&str; 6], label: &str| -> Result<Option<Vec<usize>>> {
        let found: Vec<Option<usize>> = names.iter().map(|c| find(c)).collect();
        match found.iter().filter(|f| f.is_some()).count() {
            0 => Ok(None),
            6 => Ok(Some(found.into_iter().flatten().collect())),
            _ => {
                let missing: Vec<&str> = names
                    .iter()
                    .zip(&found)
                    .filter(|(_, f)| f.is_none())
                    .map(|(n, _)| *n)
                    .collect();
                bail!(
                    "{origin}: the {label} columns are incomplete (missing {}): give all six or none",
                    missing.join(", ")
                )
            }
        }
    };
    let rates = group(&RATE_COLUMNS, "rate")?;
    let accelerations = group(&ACCELERATION_COLUMNS, "acceleration")?;
    let table: [Option<usize>; 3] = TURNTABLE_COLUMNS.map(find);
    if table[0].is_none()
        && let Some(k) = (1..3).find(|&k| table[k].is_some())
    {
        bail!(
            "{origin}: {} without turntable_deg: give the turntable's angle too",
            TURNTABLE_COLUMNS[k]
        );
    }
    let mut spin: Vec<[f64; 3]> = Vec::new();
    let mut samples = Vec::new();
    let mut bad = 0;
    for record in reader.records() {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                bad += 1;
                diagnostics.report(format_args!("{origin}: {e}"));
                continue;
            }
        };
        let line = record.position().map_or(0, |p| p.line());
        let value = |index: usize, name: &str| -> Result<f64, String> {
            let text = record.get(index).unwrap_or("");
            let v: f64 = text
                .parse()
                .map_err(|_| format!("{name}: '{text}' is not a number"))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("{name}: '{text}' is not a finite number"))
            }
        };
        let row = (|| -> Result<(PoseSample, [f64; 3]), String> {
            let t = value(time, "t_s")?;
            let mut p = [0.0; 6];
            for (k, &c) in pose.iter().enumerate() {
                p[k] = value(c, crate::shared::batch::POSE_COLUMNS[k])?;
            }
            let scale = |k: usize| if k < 3 { 1e-3 } else { 1f64.to_radians() };
            let mut sample = PoseSample {
                t,
                pose: Pose::from_mm_deg(p),
                rates: [0.0; 6],
                accelerations: [0.0; 6],
            };
            if let Some(columns) = &rates {
                for (k, &c) in columns.iter().enumerate() {
                    sample.rates[k] = value(c, RATE_COLUMNS[k])? * scale(k);
                }
            }
            if let Some(columns) = &accelerations {
                for (k, &c) in columns.iter().enumerate() {
                    sample.accelerations[k] = value(c, ACCELERATION_COLUMNS[k])? * scale(k);
                }
            }
            let mut turn = [0.0; 3];
            for (k, column) in table.iter().enumerate() {
                if let Some(c) = column {
                    turn[k] = value(*c, TURNTABLE_COLUMNS[k])?.to_radians();
                }
            }
            Ok((sample, turn))
        })();
        match row {
            Ok((s, turn)) => {
                if let Some(last) = samples.last().map(|l: &PoseSample| l.t)
                    && (s.t.is_nan() || s.t <= last)
                {
                    bad += 1;
                    diagnostics.report(format_args!(
                        "{origin} line {line}: t_s {} does not increase from {last}; row skipped",
                        s.t
                    ));
                    continue;
                }
                samples.push(s);
                spin.push(turn);
            }
            Err(message) => {
                bad += 1;
                diagnostics.report(format_args!("{origin} line {line}: {message}; row skipped"));
            }
        }
    }
    estimate_derivatives(&mut samples, rates.is_some(), accelerations.is_some())
        .map_err(|e| anyhow!("{origin}: {e}"))?;
    let turntable = match table[0] {
        None => None,
        Some(_) => {
            let times: Vec<f64> = samples.iter().map(|s| s.t).collect();
            let column = |k: usize| -> Vec<f64> { spin.iter().map(|v| v[k]).collect() };
            let (rates, accelerations) = (column(1), column(2));
            Some(
                trislide::motion::turntable_derivatives(
                    &times,
                    &column(0),
                    table[1].map(|_| rates.as_slice()),
                    table[2].map(|_| accelerations.as_slice()),
                )
                .map_err(|e| anyhow!("{origin}: {e}"))?,
            )
        }
    };
    Ok((samples, bad, turntable))
}

/// The samples of the motion the arguments describe, the bad trajectory rows, and the
/// turntable's motion (a trajectory's columns, or `--turntable-rate`).
///
/// # Errors
/// For bad terms or files, when no motion is given, or for a turntable given twice.
pub fn motion_samples(args: &MotionArgs, diagnostics: &mut Diagnostics) -> Result<Sampled> {
    let steady = match args.turntable_rate {
        Some(r) if !r.is_finite() => {
            bail!("--turntable-rate: must be a finite number of °/s, got {r}")
        }
        r => r.map(f64::to_radians),
    };
    let steady_at = |samples: &[PoseSample]| {
        steady.map(|rate| {
            vec![
                TurntableMotion {
                    rate,
                    acceleration: 0.0
                };
                samples.len()
            ]
        })
    };
    if let Some(path) = &args.trajectory {
        let (samples, bad, turntable) = read_trajectory(path, diagnostics)?;
        if turntable.is_some() && steady.is_some() {
            bail!(
                "{}: the trajectory gives the turntable's motion; leave out --turntable-rate",
                path.display()
            );
        }
        let turntable = turntable.or_else(|| steady_at(&samples));
        return Ok(Sampled {
            samples,
            motion: None,
            bad,
            turntable,
        });
    }
    let (motion, file_duration, file_rate) = match &args.motion_file {
        Some(path) => {
            let f = trislide::description::motion_file::load_motion(path)?;
            (f.motion, f.duration, f.rate)
        }
        None => {
            if args.motion.is_empty() {
                bail!(
                    "no motion: give --motion SPEC (for example --motion z:20:0.5), --motion-file \
                     FILE or --trajectory CSV"
                );
            }
            let mut motion = Motion::default();
            for spec in &args.motion {
                add_term(&mut motion, spec)?;
            }
            motion.validate().map_err(|e| anyhow!("--motion: {e}"))?;
            (motion, None, None)
        }
    };
    let duration = args.duration.or(file_duration).unwrap_or_else(|| {
        if motion.moves.is_empty() {
            10.0
        } else {
            motion.moves_duration()
        }
    });
    let rate = args.rate.or(file_rate).unwrap_or(1000.0);
    if !(duration.is_finite() && duration >= 0.0) {
        bail!("--duration: must be zero or more seconds, got {duration}");
    }
    if !(rate.is_finite() && rate > 0.0) {
        bail!("--rate: must be a positive number of Hz, got {rate}");
    }
    let samples = motion.samples(duration, rate)?;
    let turntable = steady_at(&samples);
    Ok(Sampled {
        samples,
        motion: Some(motion),
        bad: 0,
        turntable,
    })
}
