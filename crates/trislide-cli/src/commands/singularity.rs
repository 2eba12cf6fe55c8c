//! `trislide singularity`: a pose's distance to a singularity, its kind and the uncontrolled
//! motion, or that distance over a slice of poses.

use std::io::{self, Write};
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::json;
use trislide::{Platform, Pose};

use crate::shared::report;
use crate::shared::{POSE_NAMES, parse_six};

/// Options of `trislide singularity`.
#[derive(Debug, Args)]
pub struct SingularityArgs {
    /// The pose X,Y,Z,ROLL,PITCH,YAW (mm, degrees, home-relative). Without it, --map and
    /// --output map a slice instead.
    #[arg(
        value_name = "POSE",
        allow_hyphen_values = true,
        required_unless_present_any = ["map", "output"]
    )]
    pub pose: Option<String>,

    /// Draw the distance to a singularity over a slice of poses (`.svg` or `.png`):
    /// log-scaled from red (singular) to green, faded where the pose is unreachable.
    #[arg(long, value_name = "FILE", conflicts_with = "pose")]
    pub map: Option<PathBuf>,

    /// Write the slice as CSV: x_mm,y_mm,z_mm,inverse_condition,determinant,reachable.
    #[arg(long, short = 'o', value_name = "FILE", conflicts_with = "pose")]
    pub output: Option<PathBuf>,

    /// The slice's plane: xy, xz or yz.
    #[arg(long, default_value = "xz", value_parser = ["xy", "xz", "yz"])]
    pub plane: String,

    /// The value of the third position axis (mm from home).
    #[arg(
        long,
        default_value_t = 0.0,
        allow_hyphen_values = true,
        value_name = "MM"
    )]
    pub at: f64,

    /// Platform orientation ROLL,PITCH,YAW of the slice, degrees.
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    pub orientation: String,

    /// Range LO,HI of the first axis of the plane, mm (default ±400).
    #[arg(long, allow_hyphen_values = true, value_name = "LO,HI")]
    pub range1: Option<String>,

    /// Range LO,HI of the second axis of the plane, mm (default ±400, and for z -800,300: down
    /// through the slideways' plane).
    #[arg(long, allow_hyphen_values = true, value_name = "LO,HI")]
    pub range2: Option<String>,

    /// Grid spacing of the slice, mm.
    #[arg(long, default_value_t = 5.0, value_name = "MM")]
    pub resolution: f64,

    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `trislide singularity`.
///
/// # Errors
/// On a bad pose or when writing fails.
pub fn run(platform: &Platform, args: &SingularityArgs) -> Result<u8> {
    use trislide::singularity::{SingularityKind, singularity};
    let Some(pose_text) = &args.pose else {
        return singularity_map(platform, args);
    };
    let pose = Pose::from_mm_deg(parse_six(
        std::slice::from_ref(pose_text),
        "pose",
        POSE_NAMES,
    )?);
    let s = singularity(platform, &pose)?;
    let kind = trislide::answers::singularity_kind_name(&s.kind);
    let m = &s.weakest_motion;
    let mut out = io::stdout().lock();
    if args.json {
        writeln!(
            out,
            "{:#}",
            trislide::answers::singularity_report_json(platform, &pose, &s, &kind)
        )?;
    } else {
        writeln!(out, "machine            {}", platform.name())?;
        writeln!(
            out,
            "pose               {} (from home)",
            report::pose_text(&pose)
        )?;
        writeln!(out, "kind               {kind}")?;
        writeln!(out, "det J              {:.6e}", s.determinant)?;
        writeln!(
            out,
            "1/cond             {:.6} (condition {:.4e}; J's angular columns divided by r_p)",
            s.inverse_condition, s.condition
        )?;
        writeln!(
            out,
            "weakest motion     v ({:.4}, {:.4}, {:.4}) m/s, omega ({:.4}, {:.4}, {:.4}) rad/s (|v|² + (r_p |omega|)² = 1)",
            m.linear.x, m.linear.y, m.linear.z, m.angular.x, m.angular.y, m.angular.z
        )?;
        writeln!(
            out,
            "                   needs joint rates of {:.4e} m/s (0 at a parallel singularity)",
            s.smallest_singular_value
        )?;
        writeln!(out, "as a screw         {}", screw_text(&s.weakest_screw))?;
        writeln!(
            out,
            "uncontrolled       {} independent motion{} (the nullity of J)",
            s.nullity,
            if s.nullity == 1 { "" } else { "s" }
        )?;
    }
    Ok(u8::from(!matches!(s.kind, SingularityKind::Regular)))
}

fn screw_text(screw: &trislide::singularity::ScrewMotion) -> String {
    use trislide::singularity::ScrewMotion;
    match screw {
        ScrewMotion::Translation { direction } => format!(
            "translation along ({:.4}, {:.4}, {:.4})",
            direction.x, direction.y, direction.z
        ),
        ScrewMotion::Screw { axis, point, pitch } => format!(
            "turn about axis ({:.4}, {:.4}, {:.4}) through ({:.1}, {:.1}, {:.1}) mm in {{B}}, pitch {:.3} mm/rad",
            axis.x,
            axis.y,
            axis.z,
            point.x * 1e3,
            point.y * 1e3,
            point.z * 1e3,
            pitch * 1e3
        ),
    }
}

/// `trislide singularity --map/--output`: the distance to a singularity over a slice.
fn singularity_map(platform: &Platform, args: &SingularityArgs) -> Result<u8> {
    use trislide::singularity::{Plane, Slice, singularity_map};
    let [roll, pitch, yaw] =
        crate::shared::parse_n::<3>(&args.orientation, "--orientation", "ROLL,PITCH,YAW")?;
    let plane = match args.plane.as_str() {
        "xy" => Plane::XY,
        "yz" => Plane::YZ,
        _ => Plane::XZ,
    };
    let (names, third) = match plane {
        Plane::XY => (["x", "y"], "z"),
        Plane::XZ => (["x", "z"], "y"),
        Plane::YZ => (["y", "z"], "x"),
    };
    let range = |text: &Option<String>, flag: &str, default: [f64; 2]| -> Result<[f64; 2]> {
        match text {
            None => Ok(default),
            Some(t) => {
                let r = crate::shared::parse_n::<2>(t, flag, "LO,HI (mm)")?;
                if r[0] >= r[1] || !r.iter().all(|v| v.is_finite()) {
                    anyhow::bail!("{flag}: LO must be below HI, got '{t}'");
                }
                Ok(r)
            }
        }
    };
    let second_default = if names[1] == "z" {
        [-800.0, 300.0]
    } else {
        [-400.0, 400.0]
    };
    let first = range(&args.range1, "--range1", [-400.0, 400.0])?;
    let second = range(&args.range2, "--range2", second_default)?;
    if !(args.resolution.is_finite() && args.resolution > 0.0) {
        anyhow::bail!(
            "--resolution: must be a positive number of mm, got {}",
            args.resolution
        );
    }
    let slice = Slice {
        plane,
        at: args.at / 1000.0,
        orientation: [roll.to_radians(), pitch.to_radians(), yaw.to_radians()],
        first: first.map(|v| v / 1000.0),
        second: second.map(|v| v / 1000.0),
        step: args.resolution / 1000.0,
    };
    let map = singularity_map(platform, &slice)?;
    let coordinate = |p: &Pose, name: &str| match name {
        "x" => p.x * 1e3,
        "y" => p.y * 1e3,
        _ => p.z * 1e3,
    };
    if let Some(path) = &args.output {
        let mut w = crate::workspace::create(path)?;
        writeln!(w, "x_mm,y_mm,z_mm,inverse_condition,determinant,reachable")?;
        for s in &map {
            writeln!(
                w,
                "{},{},{},{},{},{}",
                s.pose.x * 1e3,
                s.pose.y * 1e3,
                s.pose.z * 1e3,
                s.inverse_condition,
                s.determinant,
                s.reachable
            )?;
        }
        w.flush()?;
    }
    // Colour: log10 of the inverse condition from 1e-4 (red) to the slice's largest (green).
    let floor = 1e-4f64;
    let top = map
        .iter()
        .map(|s| s.inverse_condition)
        .fold(floor * 10.0, f64::max);
    let shade = |v: f64| (v.max(floor).log10() - floor.log10()) / (top.log10() - floor.log10());
    if let Some(path) = &args.map {
        let figure = crate::shared::plot::PanelGrid {
            title: format!(
                "Distance to a singularity, {} ({}-{} slice at {third} = {} mm)",
                platform.name(),
                names[0],
                names[1],
                args.at
            ),
            legend: format!(
                "inverse condition number of J (angular columns / r_p), log scale: red <= {floor:.0e} .. green {top:.3}; faded: unreachable"
            ),
            columns: 1,
            panels: vec![crate::shared::plot::Panel {
                title: format!("roll {roll}°, pitch {pitch}°, yaw {yaw}°"),
                x_label: format!("{} (mm)", names[0]),
                y_label: format!("{} (mm)", names[1]),
                cell: args.resolution,
                cells: map
                    .iter()
                    .map(|s| {
                        (
                            coordinate(&s.pose, names[0]),
                            coordinate(&s.pose, names[1]),
                            shade(s.inverse_condition),
                        )
                    })
                    .collect(),
                outside: map.iter().map(|s| !s.reachable).collect(),
            }],
        };
        crate::shared::plot::render(path, (900, 900), &figure)?;
    }
    let least = map
        .iter()
        .min_by(|a, b| a.inverse_condition.total_cmp(&b.inverse_condition));
    let least_reachable = map
        .iter()
        .filter(|s| s.reachable)
        .min_by(|a, b| a.inverse_condition.total_cmp(&b.inverse_condition));
    let sample_json = |s: Option<&trislide::singularity::MapSample>| {
        s.map(|s| {
            json!({
                "x_mm": s.pose.x * 1e3, "y_mm": s.pose.y * 1e3, "z_mm": s.pose.z * 1e3,
                "inverse_condition": s.inverse_condition,
            })
        })
    };
    let mut out = io::stdout().lock();
    if args.json {
        writeln!(
            out,
            "{:#}",
            json!({
                "machine": platform.name(),
                "plane": args.plane,
                "at_mm": args.at,
                "orientation_deg": [roll, pitch, yaw],
                "resolution_mm": args.resolution,
                "points": map.len(),
                "reachable_points": map.iter().filter(|s| s.reachable).count(),
                "least": sample_json(least),
                "least_reachable": sample_json(least_reachable),
            })
        )?;
        return Ok(0);
    }
    writeln!(
        out,
        "distance to a singularity over the {}-{} slice at {third} = {} mm ({} points, {} reachable)",
        names[0],
        names[1],
        args.at,
        map.len(),
        map.iter().filter(|s| s.reachable).count()
    )?;
    for (label, s) in [
        ("least anywhere", least),
        ("least reachable", least_reachable),
    ] {
        match s {
            Some(s) => writeln!(
                out,
                "{label:<16} 1/cond {:.3e} at x {:.1}, y {:.1}, z {:.1} mm",
                s.inverse_condition,
                s.pose.x * 1e3,
                s.pose.y * 1e3,
                s.pose.z * 1e3
            )?,
            None => writeln!(out, "{label:<16} none")?,
        }
    }
    Ok(0)
}

/// The singularity report of one pose as `trislide singularity POSE --json` prints it.
///
/// # Errors
/// For a pose the library rejects (not finite).
pub fn pose_json(platform: &Platform, pose: &Pose) -> Result<serde_json::Value> {
    Ok(trislide::answers::singularity_json(platform, pose)?)
}
