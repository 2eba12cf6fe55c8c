//! `trislide calibrate`: identify the machine as built from joint readings at measured poses,
//! and plan the poses to measure.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, Subcommand};
use serde_json::json;
use trislide::calibration::{
    Calibration, CalibrationOptions, Measurement, MeasurementFrame, Measurements,
    TargetMeasurement, calibrate, far_measurements, plan_poses,
};
use trislide::math::Vector3;
use trislide::{JointVector, Machine, Pose};

use crate::shared::batch::{POSE_COLUMNS, csv_reader, header_columns};
use crate::shared::diagnostics::{Diagnostics, Verbosity};
use crate::shared::{fields, report, six_fields};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "\
Examples:
  trislide calibrate plan --poses 40 -o plan.csv
  trislide calibrate --measurements m.csv -o calibrated.toml
  trislide --platform calibrated.toml ik 10,0,20,0,5,0
  trislide --platform rig.toml calibrate --measurements m.csv --json

  trislide calibrate --measurements targets.csv --frame free -o calibrated.toml

Measurements: the joint readings d1_mm..l3_mm the controller reports, and either
  pose mode:   the measured pose x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg (in {B},
               home-relative), one row per pose; or
  target mode: a target column (its name) and its measured position px_mm,py_mm,pz_mm,
               one row per target, the rows of one pose one after the other with the same
               readings. The targets' places on the platform are identified, and the written
               machine's {P} is the frame of its identified joint centres.
Rows no machine near the nominal one explains (more than 20 mm off, readings beyond their
travel) are named and left out (exit 2).";

/// Options of `trislide calibrate`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct CalibrateArgs {
    /// `plan`: where to measure.
    #[command(subcommand)]
    pub plan: Option<CalibrateMode>,
    /// Measurements CSV: d1_mm..l3_mm and x_mm..yaw_deg per row (pose mode), or
    /// d1_mm..l3_mm, target and px_mm..pz_mm (target mode).
    #[arg(long, short = 'm', value_name = "CSV")]
    pub measurements: Option<PathBuf>,
    /// Write the identified machine here: an `[explicit]` description with the reading
    /// offsets in `[offsets]`, everything else of the nominal description kept.
    #[arg(long, short = 'o', value_name = "TOML")]
    pub output: Option<PathBuf>,
    /// A row whose largest joint residual on the identified machine exceeds this (mm) is an
    /// outlier; default: 5 times the RMS residual, and at least 0.01 mm.
    #[arg(long, value_name = "MM")]
    pub outlier_mm: Option<f64>,
    /// Leave the outlier rows out and identify again from the rest.
    #[arg(long)]
    pub reject_outliers: bool,
    /// The frame the measurements are in: `base` ({B}), or `free` (the tracker's own frame,
    /// identified with the machine; the pose columns are then the platform frame's
    /// placement in it, not home-relative).
    #[arg(long, value_enum, default_value_t = Frame::Base)]
    pub frame: Frame,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// `--verbose`: every bad row on standard error.
    #[command(flatten)]
    pub verbosity: Verbosity,
}

/// The frame of the measurements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Frame {
    /// The base frame {B}.
    Base,
    /// A frame of the tracker's own, identified too.
    Free,
}

impl From<Frame> for MeasurementFrame {
    fn from(frame: Frame) -> Self {
        match frame {
            Frame::Base => Self::Base,
            Frame::Free => Self::Free,
        }
    }
}

/// What `trislide calibrate` can do besides identifying.
#[derive(Debug, Subcommand)]
pub enum CalibrateMode {
    /// Reachable poses that make the identification well conditioned (D-optimal among
    /// candidates spread over the workspace), as a pose CSV to drive to.
    Plan(PlanArgs),
}

/// Options of `trislide calibrate plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// How many poses.
    #[arg(long, default_value_t = 40, value_name = "N")]
    pub poses: usize,
    /// Candidate poses to choose from.
    #[arg(long, default_value_t = 2000, value_name = "N")]
    pub candidates: usize,
    /// Write the poses here ('-' or absent: standard output).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// `trislide calibrate`.
///
/// # Errors
/// For unreadable or bad measurements, too few of them, or a plan that cannot be made.
pub fn run(machine: &Machine, args: &CalibrateArgs) -> Result<u8> {
    if let Some(CalibrateMode::Plan(plan)) = &args.plan {
        if plan.candidates > 200_000 {
            bail!("--candidates: at most 200000, got {}", plan.candidates);
        }
        let poses = plan_poses(&machine.platform, plan.poses, plan.candidates)?;
        let mut out = csv::Writer::from_writer(report::open_output(plan.output.as_deref())?);
        out.write_record(POSE_COLUMNS)?;
        for p in &poses {
            out.serialize(p.to_mm_deg())?;
        }
        out.flush()?;
        eprintln!(
            "trislide: {} poses to measure on {} (chosen from {} candidates)",
            poses.len(),
            machine.name(),
            plan.candidates
        );
        return Ok(0);
    }
    let Some(path) = &args.measurements else {
        bail!("give --measurements CSV (or `calibrate plan` for where to measure)");
    };
    if let Some(limit) = args.outlier_mm
        && !(limit.is_finite() && limit > 0.0)
    {
        bail!("--outlier-mm: must be a positive number of millimetres, got {limit}");
    }
    let name = path.display().to_string();
    let mut diagnostics = args.verbosity.diagnostics();
    let mut rows = read_measurements(path, &mut diagnostics)?;
    let options = CalibrationOptions {
        frame: args.frame.into(),
        ..CalibrationOptions::default()
    };

    // Rows no nearby machine explains: named, left out (exit 2), unless they are most rows.
    let far = far_measurements(&machine.platform, rows.measurements(), &options)
        .map_err(|e| anyhow!("{name}: {e}"))?;
    if !far.is_empty() {
        if 2 * far.len() >= rows.len() {
            let first = &far[0];
            bail!(
                "{name}: {} of {} rows are unreachable on any machine near {} (line {}: {}); \
                 check the columns, their units and --frame",
                far.len(),
                rows.len(),
                machine.name(),
                rows.lines[first.index],
                first.reason
            );
        }
        for f in &far {
            diagnostics.report(format_args!(
                "{name} line {}: {}: unreachable on any nearby machine; row left out",
                rows.lines[f.index], f.reason
            ));
        }
        rows.bad += far.len();
        rows.retain(|k| far.binary_search_by_key(&k, |f| f.index).is_err());
    }

    let mut c = calibrate(&machine.platform, rows.measurements(), &options)
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let limit = args
        .outlier_mm
        .map_or((5.0 * c.after.rms).max(1e-5), |mm| mm / 1000.0);
    let outliers: Vec<(u64, f64)> = c
        .row_residuals
        .iter()
        .zip(&rows.lines)
        .filter(|(r, _)| **r > limit)
        .map(|(r, line)| (*line, *r))
        .collect();
    for (line, r) in &outliers {
        diagnostics.report(format_args!(
            "{name} line {line}: outlier: residual {:.4} mm (limit {:.4} mm)",
            r * 1000.0,
            limit * 1000.0
        ));
    }
    diagnostics.note_hidden();
    if args.reject_outliers && !outliers.is_empty() {
        let mut keep = rows.clone();
        keep.retain(|k| !outliers.iter().any(|(l, _)| *l == rows.lines[k]));
        c = calibrate(&machine.platform, keep.measurements(), &options)
            .map_err(|e| anyhow!("{name} without its {} outlier rows: {e}", outliers.len()))?;
    }
    let identified = c.machine(machine);
    let poses = match &rows.kind {
        Rows::Poses(data) => Some([
            pose_residuals(&machine.platform, &c, data, true),
            match &identified {
                Ok(m) => pose_residuals(&m.platform, &c, data, false),
                Err(_) => ([f64::NAN; 2], [f64::NAN; 2], data.len()),
            },
        ]),
        Rows::Targets(_) => None,
    };
    if let Some(path) = &args.output {
        let identified = identified
            .as_ref()
            .map_err(|e| anyhow!("the identified machine is not valid: {e}"))?;
        std::fs::write(path, identified.to_toml())
            .with_context(|| format!("cannot write {}", path.display()))?;
        eprintln!(
            "trislide: wrote the identified machine to {}",
            path.display()
        );
    }
    let mut out = io::stdout().lock();
    let count = rows.len();
    if args.json {
        let mut value = report_json(machine, &c, count, rows.bad);
        value["mode"] = rows.kind.mode().into();
        for (key, (position, angle, failed)) in ["pose_residual_before", "pose_residual_after"]
            .iter()
            .zip(poses.iter().flatten())
        {
            value[*key] = json!({
                "position_mm": {"rms": position[0], "worst": position[1]},
                "rotation_deg": {"rms": angle[0], "worst": angle[1]},
                "fk_failed": failed,
            });
        }
        value["outlier_limit_mm"] = (limit * 1000.0).into();
        value["outliers"] = outliers
            .iter()
            .map(|(line, r)| json!({"line": line, "residual_mm": r * 1000.0}))
            .collect::<Vec<_>>()
            .into();
        value["outliers_rejected"] = (args.reject_outliers && !outliers.is_empty()).into();
        writeln!(out, "{value:#}")?;
    } else {
        write_report(&mut out, machine, &c, count, rows.bad)?;
        for (label, (position, angle, _)) in ["before", "after"].iter().zip(poses.iter().flatten())
        {
            writeln!(
                out,
                "pose residuals {label:<7} position rms {:.4} mm, worst {:.4} mm; rotation rms {:.5}°, worst {:.5}°",
                position[0], position[1], angle[0], angle[1]
            )?;
        }
        if !outliers.is_empty() {
            writeln!(
                out,
                "{} outlier rows (residual over {:.4} mm){}: lines {}",
                outliers.len(),
                limit * 1000.0,
                if args.reject_outliers {
                    ", left out and identified again"
                } else {
                    "; --reject-outliers leaves them out"
                },
                outliers
                    .iter()
                    .map(|(l, _)| l.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )?;
        }
    }
    Ok(u8::from(rows.bad > 0) * 2)
}

/// The measurement rows of a file, of either kind, with their line numbers.
#[derive(Debug, Clone)]
struct MeasurementRows {
    kind: Rows,
    /// Each row's line in the file.
    lines: Vec<u64>,
    /// Rows left out (unreadable, not finite, unreachable).
    bad: usize,
}

#[derive(Debug, Clone)]
enum Rows {
    Poses(Vec<Measurement>),
    Targets(Vec<TargetMeasurement>),
}

impl Rows {
    fn mode(&self) -> &'static str {
        match self {
            Self::Poses(_) => "pose",
            Self::Targets(_) => "target",
        }
    }
}

impl MeasurementRows {
    fn len(&self) -> usize {
        self.lines.len()
    }

    fn measurements(&self) -> Measurements<'_> {
        match &self.kind {
            Rows::Poses(m) => Measurements::Poses(m),
            Rows::Targets(m) => Measurements::Targets(m),
        }
    }

    /// Keeps the rows (by index) for which `keep` holds.
    fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let kept: Vec<usize> = (0..self.len()).filter(|&k| keep(k)).collect();
        self.lines = kept.iter().map(|&k| self.lines[k]).collect();
        self.kind = match &self.kind {
            Rows::Poses(m) => Rows::Poses(kept.iter().map(|&k| m[k]).collect()),
            Rows::Targets(m) => Rows::Targets(kept.iter().map(|&k| m[k].clone()).collect()),
        };
    }
}

/// Target-mode columns: the target's name and its measured position.
const TARGET_COLUMNS: [&str; 4] = ["target", "px_mm", "py_mm", "pz_mm"];

/// Reads a measurements CSV: pose mode, or target mode when the header has a `target`
/// column. Rows that do not parse are reported and counted.
fn read_measurements(path: &Path, diagnostics: &mut Diagnostics) -> Result<MeasurementRows> {
    let name = path.display().to_string();
    let mut reader = csv_reader()
        .from_path(path)
        .with_context(|| format!("cannot read measurements {name}"))?;
    let headers = reader
        .headers()
        .with_context(|| format!("{name}: cannot read the header"))?
        .clone();
    let joints =
        header_columns(&headers, &JointVector::COLUMNS).map_err(|e| anyhow!("{name}: {e}"))?;
    let targets = headers.iter().any(|h| h == "target");
    let columns = if targets {
        header_columns(&headers, &TARGET_COLUMNS)
    } else {
        header_columns(&headers, &POSE_COLUMNS)
            .map_err(|e| format!("{e} (and no target column for target mode)"))
    }
    .map_err(|e| anyhow!("{name}: {e}"))?;
    let mut rows = MeasurementRows {
        kind: if targets {
            Rows::Targets(Vec::new())
        } else {
            Rows::Poses(Vec::new())
        },
        lines: Vec::new(),
        bad: 0,
    };
    for record in reader.records() {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                rows.bad += 1;
                diagnostics.report(format_args!("{name}: {e}"));
                continue;
            }
        };
        let line = record.position().map_or(0, |p| p.line());
        let readings =
            six_fields(&record, &joints, &JointVector::COLUMNS).map(JointVector::from_mm);
        let parsed = match &mut rows.kind {
            Rows::Poses(data) => readings
                .and_then(|q| Ok((q, six_fields(&record, &columns, &POSE_COLUMNS)?)))
                .map(|(readings, p)| {
                    data.push(Measurement {
                        readings,
                        pose: Pose::from_mm_deg(p),
                    });
                }),
            Rows::Targets(data) => readings.and_then(|readings| {
                let target = record.get(columns[0]).unwrap_or("").trim();
                if target.is_empty() {
                    return Err("target: empty (name the target)".to_owned());
                }
                let p = fields::<3>(&record, &columns[1..], &TARGET_COLUMNS[1..])?;
                data.push(TargetMeasurement {
                    readings,
                    target: target.to_owned(),
                    position: Vector3::new(p[0], p[1], p[2]) / 1000.0,
                });
                Ok(())
            }),
        };
        match parsed {
            Ok(()) => rows.lines.push(line),
            Err(message) => {
                rows.bad += 1;
                diagnostics.report(format_args!("{name} line {line}: {message}; row skipped"));
            }
        }
    }
    Ok(rows)
}

/// Pose residuals of a machine: the FK of each measurement's readings (from its measured
/// pose, in {B} through the identified frame or with `initial` its first estimate) against
/// that pose, as `[rms, worst]` of the position (mm) and of the rotation angle
/// (degrees); a measurement whose FK fails counts as not converged.
fn pose_residuals(
    platform: &trislide::Platform,
    c: &Calibration,
    data: &[Measurement],
    initial: bool,
) -> ([f64; 2], [f64; 2], usize) {
    let (mut position, mut angle, mut failed) = (Vec::new(), Vec::new(), 0);
    for m in data {
        let measured = c.pose_in_base(&m.pose, platform.home_height(), initial);
        match trislide::forward_kinematics(platform, &m.readings, &measured) {
            Ok(fk) => {
                let origin = |p: &Pose| p.origin(platform.home_height());
                position.push((origin(&fk.pose) - origin(&measured)).norm() * 1000.0);
                let relative = fk.pose.rotation() * measured.rotation().transpose();
                let turn = ((relative.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
                angle.push(turn.to_degrees());
            }
            Err(_) => failed += 1,
        }
    }
    let stats = |v: &[f64]| {
        let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
        [rms, v.iter().fold(0.0, |a: f64, x| a.max(*x))]
    };
    (stats(&position), stats(&angle), failed)
}

/// A parameter's value in the report's units: mm for positions and offsets, degrees for
/// turns.
fn shown(name: &str, v: f64) -> (f64, &'static str) {
    if name.contains("_turn_") || name.ends_with("_angle") {
        (v.to_degrees(), "deg")
    } else {
        (v * 1000.0, "mm")
    }
}

fn report_json(machine: &Machine, c: &Calibration, rows: usize, bad: usize) -> serde_json::Value {
    let parameters: Vec<_> = c
        .parameters
        .iter()
        .map(|p| {
            let (nominal, unit) = shown(&p.name, p.nominal);
            json!({
                "name": p.name,
                "unit": unit,
                "nominal": nominal,
                "identified": shown(&p.name, p.value).0,
                "std_dev": shown(&p.name, p.std_dev).0,
                "held": p.held,
            })
        })
        .collect();
    let mm = |r: &trislide::calibration::Residuals| json!({"rms": r.rms * 1000.0, "worst": r.worst * 1000.0});
    let mut value = json!({
        "machine": machine.name(),
        "measurements": rows,
        "bad_rows": bad,
        "residual_before_mm": mm(&c.before),
        "residual_after_mm": mm(&c.after),
        "condition": c.condition,
        "unidentifiable": c.unidentifiable,
        "iterations": c.iterations,
        "parameters": parameters,
    });
    if let (Some(before), Some(after)) = (&c.target_before, &c.target_after) {
        value["target_residual_before_mm"] = mm(before);
        value["target_residual_after_mm"] = mm(after);
        value["targets"] = c
            .targets
            .iter()
            .map(|t| {
                json!({
                    "name": t.name,
                    "position_mm": (t.position * 1000.0).as_slice(),
                    "std_dev_mm": (t.std_dev * 1000.0).as_slice(),
                })
            })
            .collect::<Vec<_>>()
            .into();
    }
    if let Some(f) = &c.frame {
        let [x, y, z, roll, pitch, yaw] = frame_mm_deg(f);
        value["frame"] = json!({
            "x_mm": x, "y_mm": y, "z_mm": z,
            "roll_deg": roll, "pitch_deg": pitch, "yaw_deg": yaw,
        });
    }
    value
}

/// A measurement frame as the placement of {M} in {B}: its origin (mm) and its orientation
/// (roll, pitch, yaw in degrees, R = Rz Ry Rx).
fn frame_mm_deg(f: &trislide::calibration::FrameTransform) -> [f64; 6] {
    let (roll, pitch, yaw) = trislide::math::euler_from_rotation(&f.rotation);
    let t = f.translation * 1000.0;
    [
        t.x,
        t.y,
        t.z,
        roll.to_degrees(),
        pitch.to_degrees(),
        yaw.to_degrees(),
    ]
}

fn write_report(
    out: &mut impl Write,
    machine: &Machine,
    c: &Calibration,
    rows: usize,
    bad: usize,
) -> Result<()> {
    writeln!(
        out,
        "calibration of {} from {rows} measurements ({bad} bad rows)",
        machine.name()
    )?;
    writeln!(
        out,
        "joint residuals  before: rms {:.4} mm, worst {:.4} mm; after: rms {:.4} mm, worst {:.4} mm",
        c.before.rms * 1000.0,
        c.before.worst * 1000.0,
        c.after.rms * 1000.0,
        c.after.worst * 1000.0
    )?;
    if let (Some(before), Some(after)) = (&c.target_before, &c.target_after) {
        writeln!(
            out,
            "target residuals before: rms {:.4} mm, worst {:.4} mm; after: rms {:.4} mm, worst {:.4} mm",
            before.rms * 1000.0,
            before.worst * 1000.0,
            after.rms * 1000.0,
            after.worst * 1000.0
        )?;
    }
    writeln!(
        out,
        "condition number {:.1} ({} iterations)",
        c.condition, c.iterations
    )?;
    if let Some(f) = &c.frame {
        let [x, y, z, roll, pitch, yaw] = frame_mm_deg(f);
        writeln!(
            out,
            "measurement frame in {{B}}: origin ({x:.3}, {y:.3}, {z:.3}) mm, roll {roll:.4}°, pitch {pitch:.4}°, yaw {yaw:.4}°"
        )?;
    }
    if !c.unidentifiable.is_empty() {
        writeln!(
            out,
            "held at nominal (the measurements cannot tell them apart): {}",
            c.unidentifiable.join(", ")
        )?;
    }
    writeln!(
        out,
        "{:<26}{:>14}{:>14}{:>12}  unit",
        "parameter", "nominal", "identified", "std dev"
    )?;
    for p in &c.parameters {
        let (nominal, unit) = shown(&p.name, p.nominal);
        let value = shown(&p.name, p.value).0;
        let sd = if p.held {
            "held".to_owned()
        } else {
            format!("{:.4}", shown(&p.name, p.std_dev).0)
        };
        writeln!(
            out,
            "{:<26}{nominal:>14.4}{value:>14.4}{sd:>12}  {unit}",
            p.name
        )?;
    }
    Ok(())
}
