//! `trislide dynamics` and `trislide simulate`: motions from the command line, from a TOML
//! motion file or from a trajectory CSV; the inverse dynamics of every sample with the
//! actuator-sizing summary; and forward simulation under a controller.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::json;
use trislide::dynamics::{ActuatorRatings, DynamicModel, MotionState, Rating, inverse_dynamics};
use trislide::motion::{Motion, Move, PoseSample, Profile, Sinusoid, estimate_derivatives};
use trislide::{Platform, Pose};

use crate::description::Machine;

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
}

/// Options of `trislide dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    /// The motion (one of --motion, --motion-file, --trajectory) and its sampling.
    #[command(flatten)]
    pub motion: MotionArgs,

    /// Write one row per sample to this CSV file ('-' for standard output). Without it the
    /// rows go to standard output (and the summary to standard error), unless --json.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,

    /// Plot the actuator forces and the joint motions over time (`.svg` or `.png`).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,

    /// Write the joint reactions per sample (CSV, N and N·m in {B}): the force of each leg
    /// on the platform at its spherical joint (`sph1_x_N..`), and the force and moment of
    /// each carriage on its leg at the revolute joint (`rev1_x_N..`, `rev1_mx_Nm..`).
    #[arg(long, value_name = "FILE")]
    pub reactions: Option<PathBuf>,

    /// Leave friction out (the description's `[friction]` table is ignored).
    #[arg(long)]
    pub no_friction: bool,

    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Options of `trislide simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The motion (one of --motion, --motion-file, --trajectory) and its sampling.
    #[command(flatten)]
    pub motion: MotionArgs,

    /// What drives the actuators: `feedforward` (the motion's inverse-dynamics efforts, open
    /// loop), `pd` (joint PD with gravity compensation), `computed-torque`, or `efforts` (the
    /// file given by --efforts, open loop).
    #[arg(long, default_value = "computed-torque", value_parser = ["feedforward", "pd", "computed-torque", "efforts"])]
    pub controller: String,

    /// Efforts CSV for `--controller efforts`: `t_s,slide1_N,slide2_N,slide3_N,leg1_N,leg2_N,leg3_N`
    /// (linear between rows, held after the last).
    #[arg(long, value_name = "CSV")]
    pub efforts: Option<PathBuf>,

    /// PD stiffness, N/m (pd).
    #[arg(long, default_value_t = 2e5, value_name = "N_PER_M")]
    pub kp: f64,

    /// PD damping, N·s/m (pd).
    #[arg(long, default_value_t = 5e3, value_name = "N_S_PER_M")]
    pub kd: f64,

    /// Computed torque: natural frequency of each joint's error, Hz (critically damped).
    #[arg(long, default_value_t = 5.0, value_name = "HZ")]
    pub bandwidth: f64,

    /// Start offset from the motion's first pose X,Y,Z,ROLL,PITCH,YAW (mm, degrees), at rest.
    #[arg(long, value_name = "POSE", allow_hyphen_values = true)]
    pub start_offset: Option<String>,

    /// Integration step, s (RK4).
    #[arg(long, default_value_t = 1e-3, value_name = "S")]
    pub step: f64,

    /// Write the simulated motion to this CSV file ('-' for standard output). Without it the
    /// rows go to standard output (the summary always goes to standard error), unless --json.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,

    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// The axis index of a pose axis name, and its scale from file units (mm, deg) to SI.
fn axis(name: &str) -> Option<(usize, f64)> {
    let k = ["x", "y", "z", "roll", "pitch", "yaw"]
        .iter()
        .position(|a| a.eq_ignore_ascii_case(name.trim()))?;
    Some((k, if k < 3 { 1e-3 } else { 1f64.to_radians() }))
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
        let to = crate::cli::parse_n::<6>(parts[1], &what, "X,Y,Z,ROLL,PITCH,YAW (mm, degrees)")?;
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
    let (index, scale) = axis(parts[0]).ok_or_else(|| {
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MotionFile {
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

fn read_motion_file(path: &Path) -> Result<(Motion, Option<f64>, Option<f64>)> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read motion file {origin}"))?;
    let file: MotionFile =
        toml::from_str(&text).map_err(|e| anyhow!("{origin}: {}", e.to_string().trim_end()))?;
    let mut motion = Motion {
        start: file.start.map_or(Pose::HOME, Pose::from_mm_deg),
        ..Motion::default()
    };
    for (k, s) in file.sine.iter().enumerate() {
        let (index, scale) = axis(&s.axis).ok_or_else(|| {
            anyhow!(
                "{origin}: sine {}: axis '{}' is not x, y, z, roll, pitch or yaw",
                k + 1,
                s.axis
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
            Some("jerk_limited") | Some("jerk") => Profile::JerkLimited {
                acceleration_fraction: m.acceleration_fraction.unwrap_or(0.25),
                jerk_fraction: m.jerk_fraction.unwrap_or(0.25),
            },
            Some(other) => bail!(
                "{origin}: move {}: profile '{other}' is not quintic or jerk_limited",
                k + 1
            ),
        };
        motion.moves.push(Move {
            to: Pose::from_mm_deg(m.to),
            duration: m.duration_s,
            profile,
            dwell: m.dwell_s.unwrap_or(0.0),
        });
    }
    motion.validate().map_err(|e| anyhow!("{origin}: {e}"))?;
    Ok((motion, file.duration_s, file.rate_hz))
}

const RATE_COLUMNS: [&str; 6] = [
    "vx_mm_s",
    "vy_mm_s",
    "vz_mm_s",
    "vroll_deg_s",
    "vpitch_deg_s",
    "vyaw_deg_s",
];
const ACCELERATION_COLUMNS: [&str; 6] = [
    "ax_mm_s2",
    "ay_mm_s2",
    "az_mm_s2",
    "aroll_deg_s2",
    "apitch_deg_s2",
    "ayaw_deg_s2",
];

/// Reads a trajectory CSV into samples (SI), estimating missing rates and accelerations. Bad
/// rows are reported through `diagnostics` with their line and left out.
///
/// # Errors
/// When the file cannot be read, lacks a column, a column group is incomplete, or fewer than
/// three good rows remain.
pub fn read_trajectory(
    path: &Path,
    diagnostics: &mut dyn FnMut(String),
) -> Result<(Vec<PoseSample>, usize)> {
    let origin = path.display().to_string();
    let mut reader = crate::batch::csv_reader()
        .from_path(path)
        .with_context(|| format!("cannot read trajectory {origin}"))?;
    let headers = reader
        .headers()
        .with_context(|| format!("{origin}: cannot read the header"))?
        .clone();
    let find = |name: &str| headers.iter().position(|h| h == name);
    let time =
        crate::batch::header_columns(&headers, &["t_s"]).map_err(|e| anyhow!("{origin}: {e}"))?[0];
    let pose = crate::batch::header_columns(&headers, &crate::batch::POSE_COLUMNS)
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
    let mut samples = Vec::new();
    let mut bad = 0;
    for record in reader.records() {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                bad += 1;
                diagnostics(format!("{origin}: {e}"));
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
        let row = (|| -> Result<PoseSample, String> {
            let t = value(time, "t_s")?;
            let mut p = [0.0; 6];
            for (k, &c) in pose.iter().enumerate() {
                p[k] = value(c, crate::batch::POSE_COLUMNS[k])?;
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
            Ok(sample)
        })();
        match row {
            Ok(s) => {
                if let Some(last) = samples.last().map(|l: &PoseSample| l.t)
                    && (s.t.is_nan() || s.t <= last)
                {
                    bad += 1;
                    diagnostics(format!(
                        "{origin} line {line}: t_s {} does not increase from {last}; row skipped",
                        s.t
                    ));
                    continue;
                }
                samples.push(s);
            }
            Err(message) => {
                bad += 1;
                diagnostics(format!("{origin} line {line}: {message}; row skipped"));
            }
        }
    }
    estimate_derivatives(&mut samples, rates.is_some(), accelerations.is_some())
        .map_err(|e| anyhow!("{origin}: {e}"))?;
    Ok((samples, bad))
}

/// The samples of the motion the arguments describe, and the bad trajectory rows.
///
/// # Errors
/// For bad terms or files, or when no motion is given.
pub fn motion_samples(
    args: &MotionArgs,
    diagnostics: &mut dyn FnMut(String),
) -> Result<(Vec<PoseSample>, Option<Motion>, usize)> {
    if let Some(path) = &args.trajectory {
        let (samples, bad) = read_trajectory(path, diagnostics)?;
        return Ok((samples, None, bad));
    }
    let (motion, file_duration, file_rate) = match &args.motion_file {
        Some(path) => read_motion_file(path)?,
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
    Ok((samples, Some(motion), 0))
}

/// Header of `trislide dynamics --output`.
pub const DYNAMICS_HEADER: [&str; 27] = [
    "t_s", "d1_mm", "d2_mm", "d3_mm", "l1_mm", "l2_mm", "l3_mm", "d1_mm_s", "d2_mm_s", "d3_mm_s",
    "l1_mm_s", "l2_mm_s", "l3_mm_s", "d1_mm_s2", "d2_mm_s2", "d3_mm_s2", "l1_mm_s2", "l2_mm_s2",
    "l3_mm_s2", "slide1_N", "slide2_N", "slide3_N", "leg1_N", "leg2_N", "leg3_N", "power_W",
    "flags",
];

const ACTUATORS: [&str; 6] = ["slide1", "slide2", "slide3", "leg1", "leg2", "leg3"];
const JOINT_NAMES: [&str; 6] = ["d1", "d2", "d3", "l1", "l2", "l3"];

/// One sample's answer.
struct Row {
    t: f64,
    result: Result<trislide::dynamics::InverseDynamics, String>,
    flags: Vec<String>,
}

fn rating_of(ratings: &ActuatorRatings, k: usize) -> &Rating {
    if k < 3 { &ratings.slide } else { &ratings.leg }
}

fn solve_rows(
    platform: &Platform,
    model: &DynamicModel,
    ratings: &ActuatorRatings,
    samples: &[PoseSample],
) -> Vec<Row> {
    samples
        .par_iter()
        .map(|s| {
            let state = s.state();
            let mut flags = Vec::new();
            if let Ok(ik) = trislide::inverse_kinematics(platform, &s.pose) {
                for v in &ik.violations {
                    flags.push(format!("unreachable:{}", v.code()));
                }
            }
            let result = inverse_dynamics(platform, model, &state).map_err(|e| e.to_string());
            if let Ok(id) = &result {
                let (f, v, a) = (
                    id.efforts(),
                    id.rates.to_array(),
                    id.accelerations.to_array(),
                );
                for k in 0..6 {
                    let r = rating_of(ratings, k);
                    if f[k].abs() > r.peak_force {
                        flags.push(format!("{}_peak_force", ACTUATORS[k]));
                    }
                    if v[k].abs() > r.max_speed {
                        flags.push(format!("{}_speed", JOINT_NAMES[k]));
                    }
                    if a[k].abs() > r.max_acceleration {
                        flags.push(format!("{}_acceleration", JOINT_NAMES[k]));
                    }
                }
            } else if let Err(e) = &result {
                flags.push(format!("error: {e}"));
            }
            Row {
                t: s.t,
                result,
                flags,
            }
        })
        .collect()
}

/// Per actuator: the figures a designer sizes a motor by.
#[derive(Debug, Default, Clone, Copy)]
struct ActuatorSummary {
    peak_force: f64,
    rms_force: f64,
    peak_speed: f64,
    peak_acceleration: f64,
    peak_power: f64,
}

fn summarise(rows: &[Row]) -> ([ActuatorSummary; 6], f64, f64) {
    let mut s = [ActuatorSummary::default(); 6];
    let mut sum_squares = [0.0; 6];
    let (mut peak_power, mut energy_in, mut n) = (0.0f64, 0.0, 0usize);
    let mut last_t = None;
    for row in rows {
        let Ok(id) = &row.result else { continue };
        n += 1;
        let (f, v, a) = (
            id.efforts(),
            id.rates.to_array(),
            id.accelerations.to_array(),
        );
        for k in 0..6 {
            s[k].peak_force = s[k].peak_force.max(f[k].abs());
            sum_squares[k] += f[k] * f[k];
            s[k].peak_speed = s[k].peak_speed.max(v[k].abs());
            s[k].peak_acceleration = s[k].peak_acceleration.max(a[k].abs());
            s[k].peak_power = s[k].peak_power.max((f[k] * v[k]).abs());
        }
        let p = id.power();
        peak_power = peak_power.max(p.abs());
        if let Some(t0) = last_t {
            energy_in += p.max(0.0) * (row.t - t0);
        }
        last_t = Some(row.t);
    }
    for k in 0..6 {
        s[k].rms_force = if n > 0 {
            (sum_squares[k] / n as f64).sqrt()
        } else {
            0.0
        };
    }
    (s, peak_power, energy_in)
}

/// Where the per-sample rows go: `--output`, or standard output when neither `--output` nor
/// `--json` is given (then the summary goes to standard error).
pub(crate) fn rows_destination(output: Option<&Path>, json: bool) -> Option<PathBuf> {
    match output {
        Some(p) => Some(p.to_path_buf()),
        None if json => None,
        None => Some(PathBuf::from("-")),
    }
}

/// `trislide dynamics`.
///
/// # Errors
/// On bad input (motion, files, a description without `[mass]`) or when writing fails.
pub fn run_dynamics(machine: &Machine, args: &DynamicsArgs) -> Result<u8> {
    let mut model = *machine.dynamics()?;
    if args.no_friction {
        model.friction = Default::default();
    }
    let mut diagnostics = |m: String| eprintln!("trislide: {m}");
    let (samples, _, bad_rows) = motion_samples(&args.motion, &mut diagnostics)?;
    let rows = solve_rows(&machine.platform, &model, &machine.ratings, &samples);
    let destination = rows_destination(args.output.as_deref(), args.json);
    if let Some(path) = &destination {
        let mut w = crate::report::open_output(Some(path))?;
        writeln!(w, "{}", DYNAMICS_HEADER.join(","))?;
        let mut buffer = ryu::Buffer::new();
        for row in &rows {
            let mut line = String::with_capacity(400);
            line.push_str(buffer.format(row.t));
            match &row.result {
                Ok(id) => {
                    let groups = [
                        id.joints.to_array(),
                        id.rates.to_array(),
                        id.accelerations.to_array(),
                    ];
                    for g in groups {
                        for v in g {
                            line.push(',');
                            line.push_str(buffer.format(v * 1000.0));
                        }
                    }
                    for f in id.efforts() {
                        line.push(',');
                        line.push_str(buffer.format(f));
                    }
                    line.push(',');
                    line.push_str(buffer.format(id.power()));
                }
                Err(_) => line.push_str(&",".repeat(25)),
            }
            line.push(',');
            let flags = row.flags.join(";");
            if flags.contains(',') || flags.contains('"') {
                line.push('"');
                line.push_str(&flags.replace('"', "\"\""));
                line.push('"');
            } else {
                line.push_str(&flags);
            }
            writeln!(w, "{line}")?;
        }
        w.flush()?;
    }
    if let Some(path) = &args.reactions {
        write_reactions(path, &rows)?;
    }
    let flagged = rows.iter().filter(|r| !r.flags.is_empty()).count();
    let failed = rows.iter().filter(|r| r.result.is_err()).count();
    let unreachable = rows
        .iter()
        .filter(|r| r.flags.iter().any(|f| f.starts_with("unreachable")))
        .count();
    for row in rows.iter().filter(|r| r.result.is_err()).take(5) {
        if let Err(e) = &row.result {
            eprintln!("trislide: t = {} s: {e}", row.t);
        }
    }
    let (summary, peak_power, energy_in) = summarise(&rows);
    if let Some(path) = &args.plot {
        plot(path, machine, &rows)?;
    }
    let ratings = &machine.ratings;
    let over = |k: usize, s: &ActuatorSummary| -> Vec<&'static str> {
        let r = rating_of(ratings, k);
        let mut v = Vec::new();
        if s.peak_force > r.peak_force {
            v.push("peak force");
        }
        if s.rms_force > r.continuous_force {
            v.push("continuous force");
        }
        if s.peak_speed > r.max_speed {
            v.push("speed");
        }
        if s.peak_acceleration > r.max_acceleration {
            v.push("acceleration");
        }
        v
    };
    let rated = |x: f64| if x.is_finite() { json!(x) } else { json!(null) };
    let exceeded = (0..6).any(|k| !over(k, &summary[k]).is_empty());
    if args.json {
        let actuators: Vec<_> = (0..6)
            .map(|k| {
                let s = &summary[k];
                let r = rating_of(ratings, k);
                json!({
                    "actuator": ACTUATORS[k],
                    "peak_force_N": s.peak_force,
                    "rms_force_N": s.rms_force,
                    "peak_speed_mm_s": s.peak_speed * 1000.0,
                    "peak_acceleration_mm_s2": s.peak_acceleration * 1000.0,
                    "peak_power_W": s.peak_power,
                    "rated_peak_force_N": rated(r.peak_force),
                    "rated_continuous_force_N": rated(r.continuous_force),
                    "rated_speed_mm_s": rated(r.max_speed * 1000.0),
                    "rated_acceleration_mm_s2": rated(r.max_acceleration * 1000.0),
                    "exceeded": over(k, s),
                })
            })
            .collect();
        writeln!(
            io::stdout().lock(),
            "{:#}",
            json!({
                "machine": machine.platform.name(),
                "samples": rows.len(),
                "bad_rows": bad_rows,
                "failed_samples": failed,
                "unreachable_samples": unreachable,
                "flagged_samples": flagged,
                "duration_s": rows.last().map_or(0.0, |r| r.t) - rows.first().map_or(0.0, |r| r.t),
                "friction": !args.no_friction,
                "peak_power_W": peak_power,
                "energy_in_J": energy_in,
                "actuators": actuators,
            })
        )?;
    } else {
        // When the CSV went to standard output, the summary goes to standard error.
        let mut out: Box<dyn Write> =
            if destination.as_deref().is_some_and(|p| p.as_os_str() == "-") {
                Box::new(io::stderr().lock())
            } else {
                Box::new(io::stdout().lock())
            };
        print_summary(
            &mut out,
            machine,
            &rows,
            &summary,
            peak_power,
            energy_in,
            flagged,
            unreachable,
            failed,
            &over,
        )?;
    }
    Ok(if bad_rows > 0 || failed > 0 {
        2
    } else {
        u8::from(flagged > 0 || exceeded)
    })
}

#[allow(clippy::too_many_arguments)]
fn print_summary(
    out: &mut dyn Write,
    machine: &Machine,
    rows: &[Row],
    summary: &[ActuatorSummary; 6],
    peak_power: f64,
    energy_in: f64,
    flagged: usize,
    unreachable: usize,
    failed: usize,
    over: &dyn Fn(usize, &ActuatorSummary) -> Vec<&'static str>,
) -> Result<()> {
    let span = rows.last().map_or(0.0, |r| r.t) - rows.first().map_or(0.0, |r| r.t);
    writeln!(
        out,
        "inverse dynamics of {} over {} samples ({span:.3} s)",
        machine.platform.name(),
        rows.len()
    )?;
    writeln!(
        out,
        "actuator   peak N     rms N   peak mm/s  peak mm/s²   peak W   over its rating"
    )?;
    for k in 0..6 {
        let s = &summary[k];
        let o = over(k, s);
        writeln!(
            out,
            "{:<8} {:>8.1} {:>9.1} {:>11.1} {:>11.1} {:>8.1}   {}",
            ACTUATORS[k],
            s.peak_force,
            s.rms_force,
            s.peak_speed * 1000.0,
            s.peak_acceleration * 1000.0,
            s.peak_power,
            if o.is_empty() {
                "-".to_string()
            } else {
                o.join(", ")
            }
        )?;
    }
    writeln!(
        out,
        "total power: peak {peak_power:.1} W; energy put in {energy_in:.1} J"
    )?;
    let r = &machine.ratings;
    let show = |x: f64, k: f64| {
        if x.is_finite() {
            format!("{:.0}", x * k)
        } else {
            "-".into()
        }
    };
    writeln!(
        out,
        "ratings: slide {} N peak, {} N continuous, {} mm/s, {} mm/s²; leg {} N peak, {} N continuous, {} mm/s, {} mm/s²",
        show(r.slide.peak_force, 1.0),
        show(r.slide.continuous_force, 1.0),
        show(r.slide.max_speed, 1000.0),
        show(r.slide.max_acceleration, 1000.0),
        show(r.leg.peak_force, 1.0),
        show(r.leg.continuous_force, 1.0),
        show(r.leg.max_speed, 1000.0),
        show(r.leg.max_acceleration, 1000.0),
    )?;
    writeln!(
        out,
        "flagged samples: {flagged} (outside the workspace: {unreachable}; failed: {failed})"
    )?;
    Ok(())
}

fn write_reactions(path: &Path, rows: &[Row]) -> Result<()> {
    let mut w = crate::report::open_output(Some(path))?;
    let mut header = vec!["t_s".to_string()];
    for (prefix, unit) in [("sph", "N"), ("rev", "N"), ("rev", "Nm")] {
        for leg in 1..=3 {
            for c in ["x", "y", "z"] {
                let c = if unit == "Nm" {
                    format!("m{c}")
                } else {
                    c.to_string()
                };
                header.push(format!("{prefix}{leg}_{c}_{unit}"));
            }
        }
    }
    writeln!(w, "{}", header.join(","))?;
    let mut buffer = ryu::Buffer::new();
    for row in rows {
        let mut line = String::from(buffer.format(row.t));
        match &row.result {
            Ok(id) => {
                for group in [&id.spherical, &id.revolute_force, &id.revolute_moment] {
                    for v in group.iter() {
                        for c in v.iter() {
                            line.push(',');
                            line.push_str(buffer.format(*c));
                        }
                    }
                }
            }
            Err(_) => line.push_str(&",".repeat(27)),
        }
        writeln!(w, "{line}")?;
    }
    w.flush()?;
    Ok(())
}

fn plot(path: &Path, machine: &Machine, rows: &[Row]) -> Result<()> {
    // At most ~4000 points a line.
    let stride = (rows.len() / 4000).max(1);
    let pick = |f: &dyn Fn(&trislide::dynamics::InverseDynamics) -> f64| -> Vec<(f64, f64)> {
        rows.iter()
            .step_by(stride)
            .filter_map(|r| r.result.as_ref().ok().map(|id| (r.t, f(id))))
            .collect()
    };
    let group = |range: std::ops::Range<usize>,
                 f: &dyn Fn(&trislide::dynamics::InverseDynamics, usize) -> f64| {
        range
            .map(|k| (ACTUATORS[k].to_string(), pick(&|id| f(id, k))))
            .collect::<Vec<_>>()
    };
    let joints = |range: std::ops::Range<usize>,
                  f: &dyn Fn(&trislide::dynamics::InverseDynamics, usize) -> f64| {
        range
            .map(|k| (JOINT_NAMES[k].to_string(), pick(&|id| f(id, k))))
            .collect::<Vec<_>>()
    };
    let figure = crate::plot::TimeSeries {
        title: format!("Inverse dynamics of {}", machine.platform.name()),
        panels: vec![
            crate::plot::SeriesPanel {
                title: "linear motor forces".into(),
                y_label: "N".into(),
                series: group(0..3, &|id, k| id.efforts()[k]),
            },
            crate::plot::SeriesPanel {
                title: "leg forces".into(),
                y_label: "N".into(),
                series: group(3..6, &|id, k| id.efforts()[k]),
            },
            crate::plot::SeriesPanel {
                title: "joint positions".into(),
                y_label: "mm".into(),
                series: joints(0..6, &|id, k| id.joints.to_array()[k] * 1000.0),
            },
            crate::plot::SeriesPanel {
                title: "joint speeds".into(),
                y_label: "mm/s".into(),
                series: joints(0..6, &|id, k| id.rates.to_array()[k] * 1000.0),
            },
        ],
    };
    crate::plot::render(path, (1100, 1300), &figure)
}

/// Reads an efforts CSV (`t_s,slide1_N,..,leg3_N`).
fn read_efforts(path: &Path) -> Result<Vec<(f64, [f64; 6])>> {
    let origin = path.display().to_string();
    let mut reader = crate::batch::csv_reader()
        .from_path(path)
        .with_context(|| format!("cannot read efforts {origin}"))?;
    let headers = reader.headers()?.clone();
    let names = [
        "t_s", "slide1_N", "slide2_N", "slide3_N", "leg1_N", "leg2_N", "leg3_N",
    ];
    let columns =
        crate::batch::header_columns(&headers, &names).map_err(|e| anyhow!("{origin}: {e}"))?;
    let mut out: Vec<(f64, [f64; 6])> = Vec::new();
    for record in reader.records() {
        let record = record.with_context(|| format!("{origin}: unreadable row"))?;
        let line = record.position().map_or(0, |p| p.line());
        let mut v = [0.0; 7];
        for (k, &c) in columns.iter().enumerate() {
            let text = record.get(c).unwrap_or("");
            v[k] = text
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    anyhow!(
                        "{origin} line {line}: {}: '{text}' is not a finite number",
                        names[k]
                    )
                })?;
        }
        if let Some((t, _)) = out.last()
            && v[0] <= *t
        {
            bail!("{origin} line {line}: t_s {} does not increase", v[0]);
        }
        out.push((v[0], [v[1], v[2], v[3], v[4], v[5], v[6]]));
    }
    if out.is_empty() {
        bail!("{origin}: no rows");
    }
    Ok(out)
}

fn interpolate(table: &[(f64, [f64; 6])], t: f64) -> [f64; 6] {
    let k = table.partition_point(|(tk, _)| *tk <= t);
    if k == 0 {
        return table[0].1;
    }
    if k >= table.len() {
        return table[table.len() - 1].1;
    }
    let ((t0, a), (t1, b)) = (table[k - 1], table[k]);
    let f = (t - t0) / (t1 - t0);
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * f)
}

/// `trislide simulate`.
///
/// # Errors
/// On bad input or when writing fails.
pub fn run_simulate(machine: &Machine, args: &SimulateArgs) -> Result<u8> {
    use trislide::simulation::{ComputedTorque, OpenLoop, Pd, State, simulate};
    let model = *machine.dynamics()?;
    let platform = &machine.platform;
    let mut diagnostics = |m: String| eprintln!("trislide: {m}");
    let given = !args.motion.motion.is_empty()
        || args.motion.motion_file.is_some()
        || args.motion.trajectory.is_some();
    let (samples, motion, _) = if given {
        motion_samples(&args.motion, &mut diagnostics)?
    } else if args.controller == "efforts" {
        (Vec::new(), None, 0)
    } else {
        bail!("no motion to follow: give --motion, --motion-file or --trajectory");
    };
    // The reference at any time: the analytic motion, or the trajectory interpolated linearly
    // (held at its ends).
    let reference = |t: f64| -> MotionState {
        if let Some(m) = &motion {
            return m.sample(t).state();
        }
        if samples.is_empty() {
            return MotionState::at_rest(Pose::HOME);
        }
        if samples.len() == 1 {
            return samples[0].state();
        }
        let k = samples
            .partition_point(|s| s.t <= t)
            .clamp(1, samples.len() - 1);
        let (a, b) = (&samples[k - 1], &samples[k]);
        let f = if b.t > a.t {
            ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let mix = |x: [f64; 6], y: [f64; 6]| -> [f64; 6] {
            std::array::from_fn(|i| x[i] + (y[i] - x[i]) * f)
        };
        MotionState::from_pose_derivatives(
            Pose::from_array(mix(a.pose.to_array(), b.pose.to_array())),
            &mix(a.rates, b.rates),
            &mix(a.accelerations, b.accelerations),
        )
    };
    let duration = match (
        &args.motion.duration,
        samples.last(),
        args.controller.as_str(),
    ) {
        (Some(d), _, _) => *d,
        (None, Some(last), _) => last.t - samples[0].t,
        (None, None, _) => 10.0,
    };
    let first = reference(0.0);
    let mut start = State {
        placement: trislide::Placement::from_pose(&first.pose, platform.home_height()),
        twist: first.twist,
    };
    if let Some(offset) = &args.start_offset {
        let o = Pose::from_mm_deg(crate::cli::parse_six(
            std::slice::from_ref(offset),
            "--start-offset",
            "X,Y,Z,ROLL,PITCH,YAW (mm, degrees)",
        )?);
        let p = first.pose.to_array();
        let shifted: [f64; 6] = std::array::from_fn(|k| p[k] + o.to_array()[k]);
        start = State::at_rest(platform, &Pose::from_array(shifted));
    }
    if !(args.step.is_finite() && args.step > 0.0 && args.step <= 0.1) {
        bail!(
            "--step: must be a positive number of seconds up to 0.1, got {}",
            args.step
        );
    }
    let simulated = match args.controller.as_str() {
        "feedforward" => {
            let mut c = OpenLoop(|t: f64| {
                inverse_dynamics(platform, &model, &reference(t))
                    .map(|id| id.efforts())
                    .unwrap_or([f64::NAN; 6])
            });
            simulate(platform, &model, &mut c, start, duration, args.step)
        }
        "efforts" => {
            let path = args
                .efforts
                .as_ref()
                .ok_or_else(|| anyhow!("--controller efforts needs --efforts CSV"))?;
            let table = read_efforts(path)?;
            let duration = args.motion.duration.unwrap_or(table[table.len() - 1].0);
            if !given {
                start = State::at_rest(platform, &Pose::HOME);
            }
            let mut c = OpenLoop(|t: f64| interpolate(&table, t));
            simulate(platform, &model, &mut c, start, duration, args.step)
        }
        "pd" => {
            let mut c = Pd {
                platform,
                model: &model,
                kp: args.kp,
                kd: args.kd,
                reference: Box::new(reference),
            };
            simulate(platform, &model, &mut c, start, duration, args.step)
        }
        _ => {
            let w = std::f64::consts::TAU * args.bandwidth;
            let mut c = ComputedTorque {
                platform,
                model: &model,
                kp: w * w,
                kd: 2.0 * w,
                reference: Box::new(reference),
            };
            simulate(platform, &model, &mut c, start, duration, args.step)
        }
    };
    let simulated = simulated.map_err(|e| anyhow!("simulation stopped: {e}"))?;
    let tracking = |s: &trislide::simulation::SimulatedSample| -> Option<f64> {
        if !given {
            return None;
        }
        let want = trislide::joint_vector(platform, &reference(s.t).pose).ok()?;
        Some(
            (0..6)
                .map(|k| (s.joints.to_array()[k] - want.to_array()[k]).abs())
                .fold(0.0, f64::max),
        )
    };
    let destination = rows_destination(args.output.as_deref(), args.json);
    if let Some(path) = &destination {
        let mut w = crate::report::open_output(Some(path))?;
        writeln!(
            w,
            "t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,slide1_N,slide2_N,slide3_N,leg1_N,leg2_N,leg3_N,tracking_error_mm"
        )?;
        let mut buffer = ryu::Buffer::new();
        for s in &simulated {
            let mut line = String::from(buffer.format(s.t));
            for v in s
                .pose
                .to_mm_deg()
                .into_iter()
                .chain(s.joints.to_mm())
                .chain(s.efforts)
            {
                line.push(',');
                line.push_str(buffer.format(v));
            }
            line.push(',');
            if let Some(e) = tracking(s) {
                line.push_str(buffer.format(e * 1000.0));
            }
            writeln!(w, "{line}")?;
        }
        w.flush()?;
    }
    let worst = simulated.iter().filter_map(tracking).fold(0.0, f64::max);
    let last = simulated.last().map(|s| (s.t, tracking(s)));
    if args.json {
        writeln!(
            io::stdout().lock(),
            "{:#}",
            json!({
                "machine": platform.name(),
                "controller": args.controller,
                "integrator": "rk4",
                "step_s": args.step,
                "steps": simulated.len().saturating_sub(1),
                "duration_s": duration,
                "worst_tracking_error_mm": if given { json!(worst * 1000.0) } else { json!(null) },
                "final_tracking_error_mm": last.and_then(|(_, e)| e).map(|e| e * 1000.0),
                "final_pose": simulated.last().map(|s| crate::report::pose_json(&s.pose)),
            })
        )?;
    } else {
        let mut out = io::stderr().lock();
        writeln!(
            out,
            "simulated {} s of {} with {} (RK4, step {} s, {} steps)",
            duration,
            platform.name(),
            args.controller,
            args.step,
            simulated.len().saturating_sub(1)
        )?;
        if given {
            writeln!(out, "worst joint tracking error {:.6} mm", worst * 1000.0)?;
            if let Some((t, Some(e))) = last {
                writeln!(out, "at the end (t = {t} s): {:.6} mm", e * 1000.0)?;
            }
        }
        if let Some(s) = simulated.last() {
            writeln!(out, "final pose {}", crate::report::pose_text(&s.pose))?;
        }
    }
    Ok(0)
}
