//! `trislide workspace`: single-axis ranges, the constant-orientation and orientation
//! workspaces, dexterity, and point-cloud export.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use serde_json::{Value, json};
use trislide::math::Vector3;
use trislide::workspace::{
    Axis, SampledWorkspace, constant_orientation_workspace, dexterity_map, orientation_workspace,
    single_axis_ranges, singularity_crossings,
};
use trislide::{Platform, Pose};

use crate::shared::parse_n;
use crate::shared::report::progress_bar;

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "\
Examples:
  trislide workspace                        # X, Y, Z, roll, pitch, yaw ranges and their limits
  trislide workspace --json
  trislide workspace volume --resolution 5 --points workspace.ply
  trislide workspace volume --orientation 0,10,0 --json
  trislide workspace orientation --position 0,0,50 --resolution 2
  trislide workspace dexterity --z 0 --output slice.csv

Single-axis ranges step outward from home along one axis at a time (1 mm or 0.5°), then
bisect the first crossing; a reachable island beyond a gap does not count. The volume and
orientation workspaces count grid cells reachable and connected to home.";

/// Options of `trislide workspace`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct WorkspaceArgs {
    /// What to compute; without one, the single-axis ranges.
    #[command(subcommand)]
    pub mode: Option<WorkspaceMode>,

    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The workspace analyses beyond the single-axis ranges.
#[derive(Debug, Subcommand)]
pub enum WorkspaceMode {
    /// Constant-orientation workspace: the reachable platform positions at one orientation,
    /// their volume (litres) and bounding box.
    Volume(VolumeArgs),
    /// Orientation workspace: the reachable roll/pitch/yaw at one platform position.
    Orientation(OrientationArgs),
    /// Dexterity: the Jacobian's condition number over an x-y slice, and its worst value
    /// over the constant-orientation workspace.
    Dexterity(DexterityArgs),
}

/// Options of `trislide workspace volume`.
#[derive(Debug, Args)]
pub struct VolumeArgs {
    /// Platform orientation ROLL,PITCH,YAW in degrees.
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    pub orientation: String,
    /// Grid spacing, mm.
    #[arg(long, default_value_t = 5.0, value_name = "MM")]
    pub resolution: f64,
    /// Write the reachable positions as a point cloud (`.csv`: x_mm,y_mm,z_mm; `.ply`).
    #[arg(long, value_name = "FILE")]
    pub points: Option<PathBuf>,
    /// Draw slices of the workspace (`.svg` or `.png`): x-y at each --plot-heights, x-z at
    /// y = 0 and y-z at x = 0, coloured by the least joint margin (green far from every
    /// limit, red at one).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Heights (mm from home) of the x-y slices of --plot.
    #[arg(
        long,
        default_value = "-100,0,100",
        allow_hyphen_values = true,
        value_name = "Z,.."
    )]
    pub plot_heights: String,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Options of `trislide workspace orientation`.
#[derive(Debug, Args)]
pub struct OrientationArgs {
    /// Platform position X,Y,Z in mm, home-relative.
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    pub position: String,
    /// Grid spacing, degrees.
    #[arg(long, default_value_t = 3.0, value_name = "DEG")]
    pub resolution: f64,
    /// Write the reachable orientations as a point cloud (`.csv`: roll_deg,pitch_deg,yaw_deg;
    /// `.ply`).
    #[arg(long, value_name = "FILE")]
    pub points: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Options of `trislide workspace dexterity`.
#[derive(Debug, Args)]
pub struct DexterityArgs {
    /// Height of the x-y slice, mm from home.
    #[arg(
        long,
        default_value_t = 0.0,
        allow_hyphen_values = true,
        value_name = "MM"
    )]
    pub z: f64,
    /// Platform orientation ROLL,PITCH,YAW in degrees.
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    pub orientation: String,
    /// Grid spacing of the slice and of the search for the worst value, mm.
    #[arg(long, default_value_t = 5.0, value_name = "MM")]
    pub resolution: f64,
    /// Write the slice as CSV: x_mm,y_mm,z_mm,condition,inverse_condition.
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Draw the slice's dexterity map (`.svg` or `.png`): green where the inverse condition
    /// number is highest, red where it is lowest.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `trislide workspace`.
///
/// # Errors
/// On bad arguments or when a file cannot be written.
pub fn run(platform: &Platform, args: &WorkspaceArgs) -> Result<u8> {
    match &args.mode {
        None => ranges(platform, args.json),
        Some(WorkspaceMode::Volume(a)) => volume(platform, a),
        Some(WorkspaceMode::Orientation(a)) => orientation(platform, a),
        Some(WorkspaceMode::Dexterity(a)) => dexterity(platform, a),
    }
}

fn scale(axis: Axis) -> f64 {
    if axis.is_angle() {
        1f64.to_degrees()
    } else {
        1000.0
    }
}

fn unit(axis: Axis) -> &'static str {
    if axis.is_angle() { "deg" } else { "mm" }
}

pub use trislide::answers::ranges_json;

fn ranges(platform: &Platform, as_json: bool) -> Result<u8> {
    let ranges = single_axis_ranges(platform);
    let mut out = io::stdout().lock();
    if as_json {
        writeln!(out, "{:#}", ranges_json(platform, &ranges))?;
        return Ok(0);
    }
    writeln!(
        out,
        "single-axis ranges of {} (from home, one axis at a time)",
        platform.name()
    )?;
    writeln!(
        out,
        "{:<6}{:>12}{:>12}{:>12}  {:<5} {:<22} stopped (+) by",
        "axis", "minus", "plus", "span", "unit", "stopped (-) by"
    )?;
    for r in &ranges.axes {
        let k = scale(r.axis);
        writeln!(
            out,
            "{:<6}{:>12.3}{:>12.3}{:>12.3}  {:<5} {:<22} {}",
            r.axis.name(),
            -r.minus.extent * k,
            r.plus.extent * k,
            r.span() * k,
            unit(r.axis),
            r.minus.stop_code(),
            r.plus.stop_code()
        )?;
    }
    for (r, crossing) in ranges
        .axes
        .iter()
        .zip(singularity_crossings(platform, &ranges))
    {
        for (at, sign) in crossing.iter().zip(['+', '-']) {
            if let Some(at) = at {
                writeln!(
                    out,
                    "{} {sign}: passes a parallel singularity at {sign}{:.3} {} (det J changes \
                     sign): beyond it is another assembly mode, not reached from home without \
                     crossing it",
                    r.axis.name(),
                    at * scale(r.axis),
                    unit(r.axis)
                )?;
            }
        }
    }
    Ok(0)
}

fn check_resolution(value: f64, flag: &str, unit: &str, min: f64) -> Result<()> {
    if !value.is_finite() || value < min {
        bail!("{flag}: must be a finite number of at least {min} {unit}, got {value}");
    }
    Ok(())
}

fn sample_json(w: &SampledWorkspace, k: f64, names: [&str; 3]) -> Value {
    let bounds = w.bounds.map(|[lo, hi]| {
        json!({
            names[0]: [lo.x * k, hi.x * k],
            names[1]: [lo.y * k, hi.y * k],
            names[2]: [lo.z * k, hi.z * k],
        })
    });
    json!({
        "cells": w.cells,
        "reachable_cells": w.points.len(),
        "disconnected_cells": w.disconnected,
        "bounds": bounds,
    })
}

fn volume(platform: &Platform, args: &VolumeArgs) -> Result<u8> {
    check_resolution(args.resolution, "--resolution", "mm", 0.5)?;
    let [roll, pitch, yaw] = parse_n::<3>(&args.orientation, "--orientation", "ROLL,PITCH,YAW")?;
    let bar = progress_bar("volume");
    let w = constant_orientation_workspace(
        platform,
        [roll.to_radians(), pitch.to_radians(), yaw.to_radians()],
        args.resolution / 1000.0,
        &|f| bar.set_position((f * 1000.0) as u64),
    );
    bar.finish_and_clear();
    if let Some(path) = &args.points {
        write_points(path, &w.points, 1000.0, ["x_mm", "y_mm", "z_mm"])?;
    }
    if let Some(path) = &args.plot {
        let heights: Vec<f64> = args
            .plot_heights
            .split(',')
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .map(|t| {
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| anyhow::anyhow!("--plot-heights: '{t}' is not a number"))
            })
            .collect::<Result<_>>()?;
        let orientation = [roll.to_radians(), pitch.to_radians(), yaw.to_radians()];
        let figure = slices_figure(platform, &w, orientation, &heights);
        crate::shared::plot::render(path, (1400, 900), &figure)?;
    }
    let litres = w.volume() * 1000.0;
    let mut out = io::stdout().lock();
    if args.json {
        let mut v = sample_json(&w, 1000.0, ["x_mm", "y_mm", "z_mm"]);
        v["machine"] = platform.name().into();
        v["orientation_deg"] = json!([roll, pitch, yaw]);
        v["resolution_mm"] = args.resolution.into();
        v["volume_l"] = litres.into();
        writeln!(out, "{v:#}")?;
        return Ok(0);
    }
    writeln!(
        out,
        "constant-orientation workspace of {} at roll {roll}°, pitch {pitch}°, yaw {yaw}°",
        platform.name()
    )?;
    writeln!(out, "grid       {} mm, {} cells", args.resolution, w.cells)?;
    writeln!(
        out,
        "volume     {litres:.3} l ({} cells connected to home; {} reachable cells elsewhere left out)",
        w.points.len(),
        w.disconnected
    )?;
    if let Some([lo, hi]) = w.bounds {
        for (name, a, b) in [("x", lo.x, hi.x), ("y", lo.y, hi.y), ("z", lo.z, hi.z)] {
            writeln!(out, "{name}          {:.1} .. {:.1} mm", a * 1e3, b * 1e3)?;
        }
    }
    Ok(0)
}

fn orientation(platform: &Platform, args: &OrientationArgs) -> Result<u8> {
    check_resolution(args.resolution, "--resolution", "degrees", 0.25)?;
    let [x, y, z] = parse_n::<3>(&args.position, "--position", "X,Y,Z")?;
    let bar = progress_bar("orientations");
    let w = orientation_workspace(
        platform,
        Vector3::new(x, y, z) / 1000.0,
        args.resolution.to_radians(),
        &|f| bar.set_position((f * 1000.0) as u64),
    );
    bar.finish_and_clear();
    let k = 1f64.to_degrees();
    if let Some(path) = &args.points {
        write_points(path, &w.points, k, ["roll_deg", "pitch_deg", "yaw_deg"])?;
    }
    let mut out = io::stdout().lock();
    if args.json {
        let mut v = sample_json(&w, k, ["roll_deg", "pitch_deg", "yaw_deg"]);
        v["machine"] = platform.name().into();
        v["position_mm"] = json!([x, y, z]);
        v["resolution_deg"] = args.resolution.into();
        v["volume_deg3"] = (w.volume() * k.powi(3)).into();
        writeln!(out, "{v:#}")?;
        return Ok(0);
    }
    writeln!(
        out,
        "orientation workspace of {} at x {x} mm, y {y} mm, z {z} mm",
        platform.name()
    )?;
    writeln!(out, "grid       {}°, {} cells", args.resolution, w.cells)?;
    writeln!(
        out,
        "reachable  {} orientations connected to level ({:.0} deg³); {} elsewhere left out",
        w.points.len(),
        w.volume() * k.powi(3),
        w.disconnected
    )?;
    if let Some([lo, hi]) = w.bounds {
        for (name, a, b) in [
            ("roll", lo.x, hi.x),
            ("pitch", lo.y, hi.y),
            ("yaw", lo.z, hi.z),
        ] {
            writeln!(out, "{name:<10} {:.1} .. {:.1}°", a * k, b * k)?;
        }
    }
    Ok(0)
}

fn dexterity(platform: &Platform, args: &DexterityArgs) -> Result<u8> {
    check_resolution(args.resolution, "--resolution", "mm", 0.5)?;
    let [roll, pitch, yaw] = parse_n::<3>(&args.orientation, "--orientation", "ROLL,PITCH,YAW")?;
    let angles = [roll.to_radians(), pitch.to_radians(), yaw.to_radians()];
    let h = args.resolution / 1000.0;
    let bar = progress_bar("dexterity");
    let volume = constant_orientation_workspace(platform, angles, h, &|f| {
        bar.set_position((f * 500.0) as u64);
    });
    let pose = |p: &Vector3| Pose::new(p.x, p.y, p.z, angles[0], angles[1], angles[2]);
    let all: Vec<Pose> = volume.points.iter().map(pose).collect();
    let (_, least) = dexterity_map(platform, &all);
    bar.set_position(900);
    let z = args.z / 1000.0;
    let slice_poses: Vec<Pose> = volume
        .points
        .iter()
        .filter(|p| (p.z - z).abs() < 0.5 * h)
        .map(pose)
        .collect();
    let (slice, slice_least) = dexterity_map(platform, &slice_poses);
    bar.finish_and_clear();
    if let Some(path) = &args.plot {
        let lo = slice
            .iter()
            .map(|s| s.inverse_condition)
            .fold(f64::INFINITY, f64::min);
        let hi = slice
            .iter()
            .map(|s| s.inverse_condition)
            .fold(f64::NEG_INFINITY, f64::max);
        let span = (hi - lo).max(1e-12);
        let figure = crate::shared::plot::PanelGrid {
            title: format!("Dexterity of {} at z = {} mm", platform.name(), args.z),
            legend: format!(
                "inverse condition number of J (angular columns / r_p): red {lo:.3} .. green {hi:.3}"
            ),
            columns: 1,
            panels: vec![crate::shared::plot::Panel {
                title: format!("x-y slice, roll {roll}°, pitch {pitch}°, yaw {yaw}°"),
                x_label: "x (mm)".into(),
                y_label: "y (mm)".into(),
                cell: args.resolution,
                outside: Vec::new(),
                cells: slice
                    .iter()
                    .map(|s| {
                        (
                            s.pose.x * 1e3,
                            s.pose.y * 1e3,
                            (s.inverse_condition - lo) / span,
                        )
                    })
                    .collect(),
            }],
        };
        crate::shared::plot::render(path, (900, 900), &figure)?;
    }
    if let Some(path) = &args.output {
        let mut w = create(path)?;
        writeln!(w, "x_mm,y_mm,z_mm,condition,inverse_condition")?;
        for s in &slice {
            writeln!(
                w,
                "{},{},{},{},{}",
                s.pose.x * 1e3,
                s.pose.y * 1e3,
                s.pose.z * 1e3,
                s.condition,
                s.inverse_condition
            )?;
        }
        w.flush()?;
    }
    let sample_json = |s: &Option<trislide::workspace::DexteritySample>| {
        s.map(|s| {
            json!({
                "x_mm": s.pose.x * 1e3, "y_mm": s.pose.y * 1e3, "z_mm": s.pose.z * 1e3,
                "condition": s.condition, "inverse_condition": s.inverse_condition,
            })
        })
    };
    let mut out = io::stdout().lock();
    if args.json {
        let v = json!({
            "machine": platform.name(),
            "orientation_deg": [roll, pitch, yaw],
            "resolution_mm": args.resolution,
            "slice_z_mm": args.z,
            "slice_points": slice.len(),
            "slice_least": sample_json(&slice_least),
            "workspace_points": all.len(),
            "workspace_least": sample_json(&least),
        });
        writeln!(out, "{v:#}")?;
        return Ok(0);
    }
    writeln!(
        out,
        "dexterity of {} (condition number of J with its angular columns divided by r_p)",
        platform.name()
    )?;
    let line = |label: &str, s: &Option<trislide::workspace::DexteritySample>, n: usize| match s {
        Some(s) => format!(
            "{label} over {n} points: least 1/cond {:.5} (cond {:.3}) at x {:.1}, y {:.1}, z {:.1} mm",
            s.inverse_condition,
            s.condition,
            s.pose.x * 1e3,
            s.pose.y * 1e3,
            s.pose.z * 1e3
        ),
        None => format!("{label}: no reachable point"),
    };
    writeln!(
        out,
        "{}",
        line(
            &format!("slice z = {} mm", args.z),
            &slice_least,
            slice.len()
        )
    )?;
    writeln!(out, "{}", line("workspace", &least, all.len()))?;
    Ok(0)
}

/// Slices of a constant-orientation workspace, each cell coloured by its least joint margin
/// relative to the largest (green far from every limit, red at one).
fn slices_figure(
    platform: &Platform,
    w: &SampledWorkspace,
    orientation: [f64; 3],
    heights_mm: &[f64],
) -> crate::shared::plot::PanelGrid {
    let h = w.resolution;
    let margin = |p: &Vector3| {
        let pose = Pose::new(
            p.x,
            p.y,
            p.z,
            orientation[0],
            orientation[1],
            orientation[2],
        );
        trislide::kinematics::joint_margin(platform, &pose).unwrap_or(1.0)
    };
    let margins: Vec<f64> = w.points.iter().map(margin).collect();
    let top = margins.iter().copied().fold(0.0, f64::max).max(1e-12);
    let near = |a: f64, b: f64| (a - b).abs() < 0.5 * h;
    let panel = |title: String, x: &str, y: &str, pick: &dyn Fn(&Vector3) -> Option<(f64, f64)>| {
        crate::shared::plot::Panel {
            title,
            x_label: x.into(),
            y_label: y.into(),
            cell: h * 1e3,
            outside: Vec::new(),
            cells: w
                .points
                .iter()
                .zip(&margins)
                .filter_map(|(p, m)| pick(p).map(|(u, v)| (u * 1e3, v * 1e3, m / top)))
                .collect(),
        }
    };
    let mut panels: Vec<crate::shared::plot::Panel> = heights_mm
        .iter()
        .map(|&z_mm| {
            let z = z_mm / 1e3;
            panel(format!("x-y at z = {z_mm} mm"), "x (mm)", "y (mm)", &|p| {
                near(p.z, z).then_some((p.x, p.y))
            })
        })
        .collect();
    panels.push(panel("x-z at y = 0".into(), "x (mm)", "z (mm)", &|p| {
        near(p.y, 0.0).then_some((p.x, p.z))
    }));
    panels.push(panel("y-z at x = 0".into(), "y (mm)", "z (mm)", &|p| {
        near(p.x, 0.0).then_some((p.y, p.z))
    }));
    crate::shared::plot::PanelGrid {
        title: format!(
            "Constant-orientation workspace of {} ({:.3} l)",
            platform.name(),
            w.volume() * 1000.0
        ),
        legend: format!(
            "cells of {} mm; colour: least joint margin, green {:.1} mm .. red 0 mm (home-relative positions)",
            h * 1e3,
            top * 1e3
        ),
        columns: panels.len().div_ceil(2).max(1),
        panels,
    }
}

pub(crate) fn create(path: &Path) -> Result<BufWriter<File>> {
    Ok(BufWriter::new(File::create(path).with_context(|| {
        format!("cannot create {}", path.display())
    })?))
}

/// Writes points (scaled by `k` to mm or degrees) as CSV or ASCII PLY, by the file's
/// extension.
fn write_points(path: &Path, points: &[Vector3], k: f64, names: [&str; 3]) -> Result<()> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let mut w = create(path)?;
    match extension.as_deref() {
        Some("csv") => {
            writeln!(w, "{}", names.join(","))?;
            for p in points {
                writeln!(w, "{},{},{}", p.x * k, p.y * k, p.z * k)?;
            }
        }
        Some("ply") => {
            writeln!(w, "ply\nformat ascii 1.0")?;
            writeln!(
                w,
                "comment trislide workspace; x y z are {}",
                names.join(" ")
            )?;
            writeln!(w, "element vertex {}", points.len())?;
            writeln!(
                w,
                "property double x\nproperty double y\nproperty double z\nend_header"
            )?;
            for p in points {
                writeln!(w, "{} {} {}", p.x * k, p.y * k, p.z * k)?;
            }
        }
        _ => bail!(
            "--points {}: the file name must end in .csv or .ply",
            path.display()
        ),
    }
    w.flush()?;
    Ok(())
}
