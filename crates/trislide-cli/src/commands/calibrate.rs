//! `trislide calibrate`: identify the machine as built from joint readings at measured poses,
//! and plan the poses to measure.

use std::io::{self, Write};
use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, Subcommand};
use serde_json::json;
use trislide::calibration::{Calibration, CalibrationOptions, Measurement, calibrate, plan_poses};
use trislide::{JointVector, Machine, Pose};

use crate::shared::batch::{POSE_COLUMNS, csv_reader, header_columns};
use crate::shared::diagnostics::Verbosity;
use crate::shared::{report, six_fields};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "\
Examples:
  trislide calibrate plan --poses 40 -o plan.csv
  trislide calibrate --measurements m.csv -o calibrated.toml
  trislide --platform calibrated.toml ik 10,0,20,0,5,0
  trislide --platform rig.toml calibrate --measurements m.csv --json

Measurements: one row per pose, the joint readings d1_mm..l3_mm the controller reports and
the measured pose x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg (in {B}, home-relative).";

/// Options of `trislide calibrate`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct CalibrateArgs {
    /// `plan`: where to measure.
    #[command(subcommand)]
    pub plan: Option<CalibrateMode>,
    /// Measurements CSV: d1_mm..l3_mm and x_mm..yaw_deg per row.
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
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// `--verbose`: every bad row on standard error.
    #[command(flatten)]
    pub verbosity: Verbosity,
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
    let pose = header_columns(&headers, &POSE_COLUMNS).map_err(|e| anyhow!("{name}: {e}"))?;
    let mut diagnostics = args.verbosity.diagnostics();
    let mut measurements = Vec::new();
    let mut lines = Vec::new();
    let mut bad = 0;
    for record in reader.records() {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                bad += 1;
                diagnostics.report(format_args!("{name}: {e}"));
                continue;
            }
        };
        let line = record.position().map_or(0, |p| p.line());
        match (
            six_fields(&record, &joints, &JointVector::COLUMNS),
            six_fields(&record, &pose, &POSE_COLUMNS),
        ) {
            (Ok(q), Ok(p)) => {
                measurements.push(Measurement {
                    readings: JointVector::from_mm(q),
                    pose: Pose::from_mm_deg(p),
                });
                lines.push(line);
            }
            (Err(message), _) | (_, Err(message)) => {
                bad += 1;
                diagnostics.report(format_args!("{name} line {line}: {message}; row skipped"));
            }
        }
    }
    if let Some(limit) = args.outlier_mm
        && !(limit.is_finite() && limit > 0.0)
    {
        bail!("--outlier-mm: must be a positive number of millimetres, got {limit}");
    }
    let options = CalibrationOptions::default();
    let mut c = calibrate(&machine.platform, &measurements, &options)
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let limit = args
        .outlier_mm
        .map_or((5.0 * c.after.rms).max(1e-5), |mm| mm / 1000.0);
    let outliers: Vec<(u64, f64)> = c
        .row_residuals
        .iter()
        .zip(&lines)
        .filter(|(r, _)| **r > limit)
        .map(|(r, line)| (*line, *r))
        .collect();
    for (line, r) in &outliers {
        diagnostics.report(format_args!(
            "{name} line {line}: outlier: joint residual {:.4} mm (limit {:.4} mm)",
            r * 1000.0,
            limit * 1000.0
        ));
    }
    diagnostics.note_hidden();
    if args.reject_outliers && !outliers.is_empty() {
        let keep: Vec<Measurement> = measurements
            .iter()
            .zip(&lines)
            .filter(|(_, line)| !outliers.iter().any(|(l, _)| l == *line))
            .map(|(m, _)| *m)
            .collect();
        c = calibrate(&machine.platform, &keep, &options)
            .map_err(|e| anyhow!("{name} without its {} outlier rows: {e}", outliers.len()))?;
    }
    let identified = c.machine(machine);
    let poses = [
        pose_residuals(&machine.platform, &measurements),
        match &identified {
            Ok(m) => pose_residuals(&m.platform, &measurements),
            Err(_) => ([f64::NAN; 2], [f64::NAN; 2], measurements.len()),
        },
    ];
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
    if args.json {
        let mut value = report_json(machine, &c, measurements.len(), bad);
        for (key, (position, angle, failed)) in ["pose_residual_before", "pose_residual_after"]
            .iter()
            .zip(&poses)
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
        write_report(&mut out, machine, &c, measurements.len(), bad)?;
        for (label, (position, angle, _)) in ["before", "after"].iter().zip(&poses) {
            writeln!(
                out,
                "pose residuals {label:<7} position rms {:.4} mm, worst {:.4} mm; rotation rms {:.5}°, worst {:.5}°",
                position[0], position[1], angle[0], angle[1]
            )?;
        }
        if !outliers.is_empty() {
            writeln!(
                out,
                "{} outlier rows (joint residual over {:.4} mm){}: lines {}",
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
    Ok(u8::from(bad > 0) * 2)
}

/// Pose residuals of a machine: the FK of each measurement's readings (from its measured
/// pose) against that pose, as `[rms, worst]` of the position (mm) and of the rotation angle
/// (degrees); a measurement whose FK fails counts as not converged.
fn pose_residuals(
    platform: &trislide::Platform,
    data: &[Measurement],
) -> ([f64; 2], [f64; 2], usize) {
    let (mut position, mut angle, mut failed) = (Vec::new(), Vec::new(), 0);
    for m in data {
        match trislide::forward_kinematics(platform, &m.readings, &m.pose) {
            Ok(fk) => {
                let origin = |p: &Pose| p.origin(platform.home_height());
                position.push((origin(&fk.pose) - origin(&m.pose)).norm() * 1000.0);
                let relative = fk.pose.rotation() * m.pose.rotation().transpose();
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
    if name.contains("_turn_") {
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
    json!({
        "machine": machine.name(),
        "measurements": rows,
        "bad_rows": bad,
        "residual_before_mm": {"rms": c.before.rms * 1000.0, "worst": c.before.worst * 1000.0},
        "residual_after_mm": {"rms": c.after.rms * 1000.0, "worst": c.after.worst * 1000.0},
        "condition": c.condition,
        "unidentifiable": c.unidentifiable,
        "iterations": c.iterations,
        "parameters": parameters,
    })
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
    writeln!(
        out,
        "condition number {:.1} ({} iterations)",
        c.condition, c.iterations
    )?;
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
