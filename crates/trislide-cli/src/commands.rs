//! The subcommands' bodies.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Write};
use std::path::Path;

use anyhow::{Context, Result};
use serde_json::json;
use trislide::{
    FkOptions, JointVector, Platform, Pose, forward_kinematics_with, inverse_kinematics,
    inverse_kinematics_at,
};

use crate::batch::{self, OutputFormat};
use crate::cli::{DescribeArgs, FkArgs, IkArgs, parse_six};
use crate::report;

const POSE_NAMES: &str = "X,Y,Z,ROLL,PITCH,YAW";
const JOINT_NAMES: &str = "D1,D2,D3,L1,L2,L3";

fn open_input(path: &Path) -> Result<(Box<dyn BufRead>, String)> {
    if path.as_os_str() == "-" {
        Ok((Box::new(io::stdin().lock()), "<stdin>".into()))
    } else {
        let file =
            File::open(path).with_context(|| format!("cannot open input {}", path.display()))?;
        Ok((
            Box::new(BufReader::with_capacity(1 << 16, file)),
            path.display().to_string(),
        ))
    }
}

fn format_of(json: bool) -> OutputFormat {
    if json {
        OutputFormat::JsonLines
    } else {
        OutputFormat::Csv
    }
}

/// Writes each diagnostic line to stderr, buffered (a batch may report a million rows).
fn stderr_diagnostics() -> impl FnMut(std::fmt::Arguments<'_>) {
    let mut stderr = io::BufWriter::new(io::stderr());
    move |line| {
        let _ = writeln!(stderr, "trislide: {line}");
    }
}

/// `trislide describe`.
///
/// # Errors
/// When writing to standard output fails.
pub fn describe(platform: &Platform, args: &DescribeArgs) -> Result<u8> {
    let home = inverse_kinematics(platform, &Pose::HOME)?;
    let [l_min, l_max] = platform.leg_length_range();
    let mut out = io::stdout().lock();
    if args.json {
        let slideways: Vec<_> = platform
            .slideways()
            .iter()
            .map(|s| {
                let e = s.end();
                json!({
                    "start_mm": [s.start.x * 1e3, s.start.y * 1e3, s.start.z * 1e3],
                    "end_mm": [e.x * 1e3, e.y * 1e3, e.z * 1e3],
                    "direction": [s.direction.x, s.direction.y, s.direction.z],
                    "travel_mm": s.length * 1e3,
                })
            })
            .collect();
        let joints: Vec<_> = platform
            .platform_joints()
            .iter()
            .map(|p| json!([p.x * 1e3, p.y * 1e3, p.z * 1e3]))
            .collect();
        let limits = platform.limits();
        let geometry = platform.symmetric_geometry().map(|g| {
            json!({
                "platform_height_mm": g.platform_height * 1e3,
                "base_height_mm": g.base_height * 1e3,
                "home_height_mm": g.home_height * 1e3,
                "leg_stroke_mm": g.leg_stroke * 1e3,
                "slide_range_mm": g.slide_range * 1e3,
                "leg_min_length_mm": l_min * 1e3,
            })
        });
        let value = json!({
            "name": platform.name(),
            "geometry": geometry,
            "r_p_mm": platform.platform_radius() * 1e3,
            "r_s_mm": platform.slideway_radius() * 1e3,
            "home_height_mm": platform.home_height() * 1e3,
            "leg_length_mm": {"min": l_min * 1e3, "max": l_max * 1e3},
            "slideways": slideways,
            "platform_joints_mm": joints,
            "limits": {
                "spherical_joint_cone_deg": limits.spherical_joint_cone.map(f64::to_degrees),
                "leg_tilt_range_deg": limits.leg_tilt_range.map(|r| r.map(f64::to_degrees)),
                "leg_clearance_mm": limits.leg_clearance.map(|c| c * 1e3),
            },
            "home": {
                "joints": report::joints_json(&home.joints),
                "tilt_deg": home.legs.map(|l| l.tilt().to_degrees()),
            },
        });
        writeln!(out, "{value:#}")?;
        return Ok(0);
    }
    writeln!(out, "machine        {}", platform.name())?;
    if let Some(g) = platform.symmetric_geometry() {
        writeln!(
            out,
            "parameters     rho {:.3} mm, B {:.3} mm, Z_h {:.3} mm, L {:.3} mm, S {:.3} mm",
            g.platform_height * 1e3,
            g.base_height * 1e3,
            g.home_height * 1e3,
            g.leg_stroke * 1e3,
            g.slide_range * 1e3
        )?;
    } else {
        writeln!(out, "parameters     explicit form")?;
    }
    writeln!(
        out,
        "r_p            {:.3} mm (spherical joints' circle)",
        platform.platform_radius() * 1e3
    )?;
    writeln!(
        out,
        "r_s            {:.3} mm (slideway axes from the centre)",
        platform.slideway_radius() * 1e3
    )?;
    writeln!(out, "home height    {:.3} mm", platform.home_height() * 1e3)?;
    writeln!(
        out,
        "leg length     {:.3} .. {:.3} mm (stroke {:.3} mm)",
        l_min * 1e3,
        l_max * 1e3,
        (l_max - l_min) * 1e3
    )?;
    for (i, s) in platform.slideways().iter().enumerate() {
        let e = s.end();
        writeln!(
            out,
            "slideway {}     ({:.3}, {:.3}, {:.3}) -> ({:.3}, {:.3}, {:.3}) mm, travel {:.3} mm",
            i + 1,
            s.start.x * 1e3,
            s.start.y * 1e3,
            s.start.z * 1e3,
            e.x * 1e3,
            e.y * 1e3,
            e.z * 1e3,
            s.length * 1e3
        )?;
    }
    for (i, p) in platform.platform_joints().iter().enumerate() {
        writeln!(
            out,
            "joint {}        ({:.3}, {:.3}, {:.3}) mm in the platform frame",
            i + 1,
            p.x * 1e3,
            p.y * 1e3,
            p.z * 1e3
        )?;
    }
    let limits = platform.limits();
    let none = || "none".to_string();
    writeln!(
        out,
        "limits         cone {}, tilt {}, clearance {}",
        limits
            .spherical_joint_cone
            .map_or_else(none, |c| format!("{:.3}°", c.to_degrees())),
        limits.leg_tilt_range.map_or_else(none, |[a, b]| format!(
            "[{:.3}, {:.3}]°",
            a.to_degrees(),
            b.to_degrees()
        )),
        limits
            .leg_clearance
            .map_or_else(none, |c| format!("{:.3} mm", c * 1e3)),
    )?;
    let q = home.joints.to_mm();
    writeln!(
        out,
        "home joints    d = ({:.3}, {:.3}, {:.3}) mm, l = ({:.3}, {:.3}, {:.3}) mm",
        q[0], q[1], q[2], q[3], q[4], q[5]
    )?;
    writeln!(
        out,
        "home tilt      ({:.3}, {:.3}, {:.3})°",
        home.legs[0].tilt().to_degrees(),
        home.legs[1].tilt().to_degrees(),
        home.legs[2].tilt().to_degrees()
    )?;
    Ok(0)
}

/// `trislide ik`.
///
/// # Errors
/// On bad input (pose, files) or when writing fails.
pub fn ik(platform: &Platform, args: &IkArgs) -> Result<u8> {
    if let Some(input) = &args.input {
        let (reader, name) = open_input(input)?;
        let writer = report::open_output(args.output.as_deref())?;
        let report = batch::ik_batch(
            platform,
            reader,
            &name,
            writer,
            format_of(args.json),
            &mut stderr_diagnostics(),
        )?;
        return Ok(report.exit_status());
    }
    let pose_mm_deg = parse_six(args.pose.as_slice(), "pose", POSE_NAMES)?;
    let pose = Pose::from_mm_deg(pose_mm_deg);
    let ik = inverse_kinematics(platform, &pose)?;
    let mut out = io::stdout().lock();
    if args.json {
        writeln!(out, "{:#}", report::ik_json(platform, &pose_mm_deg, &ik))?;
    } else {
        writeln!(out, "machine  {}", platform.name())?;
        writeln!(out, "pose     {} (from home)", report::pose_text(&pose))?;
        writeln!(out)?;
        write!(out, "{}", report::ik_text(platform, &ik))?;
    }
    Ok(u8::from(!ik.is_reachable()))
}

/// `trislide fk`.
///
/// # Errors
/// On bad input (joints, guess, files) or when writing fails.
pub fn fk(platform: &Platform, args: &FkArgs) -> Result<u8> {
    let guess = match &args.guess {
        Some(g) => Pose::from_mm_deg(parse_six(std::slice::from_ref(g), "--guess", POSE_NAMES)?),
        None => Pose::HOME,
    };
    let options = FkOptions {
        max_iterations: args.max_iterations,
        ..FkOptions::default()
    };
    if let Some(input) = &args.input {
        let (reader, name) = open_input(input)?;
        let writer = report::open_output(args.output.as_deref())?;
        let settings = batch::FkSettings { guess, options };
        let report = if args.all {
            batch::fk_all_batch(
                platform,
                reader,
                &name,
                writer,
                format_of(args.json),
                &guess,
                &mut stderr_diagnostics(),
            )?
        } else {
            batch::fk_batch(
                platform,
                reader,
                &name,
                writer,
                format_of(args.json),
                &settings,
                &mut stderr_diagnostics(),
            )?
        };
        return Ok(report.exit_status());
    }
    let joints = JointVector::from_mm(parse_six(args.joints.as_slice(), "joints", JOINT_NAMES)?);
    if args.all {
        return fk_all(platform, &joints, &guess, args.json);
    }
    let fk = match forward_kinematics_with(platform, &joints, &guess, &options) {
        Ok(fk) => fk,
        Err(e @ trislide::Error::InvalidInput { .. }) => return Err(e.into()),
        Err(e) => {
            if args.json {
                let mut value = json!({"machine": platform.name(), "error": e.to_string()});
                if let trislide::Error::NotConverged {
                    iterations,
                    residual,
                } = e
                {
                    value["iterations"] = iterations.into();
                    value["residual_mm"] = (residual * 1000.0).into();
                }
                writeln!(io::stdout().lock(), "{value:#}")?;
            } else {
                eprintln!("trislide: forward kinematics failed: {e}");
            }
            return Ok(1);
        }
    };
    let ik = inverse_kinematics_at(platform, &fk.placement)?;
    let mut out = io::stdout().lock();
    if args.json {
        writeln!(out, "{:#}", report::fk_json(platform, &joints, &fk, &ik))?;
    } else {
        writeln!(out, "machine     {}", platform.name())?;
        writeln!(
            out,
            "pose        {} (from home)",
            report::pose_text(&fk.pose)
        )?;
        writeln!(
            out,
            "solved in   {} Newton steps, residual {:.3e} mm",
            fk.iterations,
            fk.residual * 1000.0
        )?;
        write!(out, "{}", report::reachability_text(&ik.violations))?;
    }
    Ok(u8::from(!ik.is_reachable()))
}

/// `trislide singularity`.
///
/// # Errors
/// On a bad pose or when writing fails.
pub fn singularity(platform: &Platform, args: &crate::cli::SingularityArgs) -> Result<u8> {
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
    let kind = match &s.kind {
        SingularityKind::Regular => "regular".to_string(),
        SingularityKind::NearParallel => "near_parallel".to_string(),
        SingularityKind::Parallel => "parallel".to_string(),
        SingularityKind::Serial(legs) => format!(
            "serial (legs {})",
            legs.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let m = &s.weakest_motion;
    let mut out = io::stdout().lock();
    if args.json {
        let value = json!({
            "machine": platform.name(),
            "pose": report::pose_json(&pose),
            "kind": kind,
            "determinant": s.determinant,
            "condition": s.condition,
            "inverse_condition": s.inverse_condition,
            "smallest_singular_value": s.smallest_singular_value,
            "weakest_motion": {
                "v": [m.linear.x, m.linear.y, m.linear.z],
                "omega": [m.angular.x, m.angular.y, m.angular.z],
            },
            "weakest_rates_mm_s": s.weakest_rates.map(|r| r * 1000.0),
            "weakest_screw": screw_json(&s.weakest_screw),
            "nullity": s.nullity,
        });
        writeln!(out, "{value:#}")?;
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

fn screw_json(screw: &trislide::singularity::ScrewMotion) -> serde_json::Value {
    use trislide::singularity::ScrewMotion;
    match screw {
        ScrewMotion::Translation { direction } => json!({
            "kind": "translation",
            "direction": [direction.x, direction.y, direction.z],
        }),
        ScrewMotion::Screw { axis, point, pitch } => json!({
            "kind": "screw",
            "axis": [axis.x, axis.y, axis.z],
            "point_mm": [point.x * 1e3, point.y * 1e3, point.z * 1e3],
            "pitch_mm_per_rad": pitch * 1e3,
        }),
    }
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
fn singularity_map(platform: &Platform, args: &crate::cli::SingularityArgs) -> Result<u8> {
    use trislide::singularity::{Plane, Slice, singularity_map};
    let [roll, pitch, yaw] =
        crate::cli::parse_n::<3>(&args.orientation, "--orientation", "ROLL,PITCH,YAW")?;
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
                let r = crate::cli::parse_n::<2>(t, flag, "LO,HI (mm)")?;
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
        let figure = crate::plot::PanelGrid {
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
            panels: vec![crate::plot::Panel {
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
        crate::plot::render(path, (900, 900), &figure)?;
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

/// `trislide fk --all`: every assembly mode.
fn fk_all(
    platform: &Platform,
    joints: &JointVector,
    reference: &Pose,
    as_json: bool,
) -> Result<u8> {
    let modes = match trislide::assembly_modes::assembly_modes(platform, joints, reference) {
        Ok(m) => m,
        Err(e @ trislide::Error::InvalidInput { .. }) => {
            return Err(e.into());
        }
        Err(e) => {
            if as_json {
                writeln!(
                    io::stdout().lock(),
                    "{:#}",
                    json!({"machine": platform.name(), "count": 0, "solutions": [], "error": e.to_string()})
                )?;
            } else {
                eprintln!("trislide: {e}");
            }
            return Ok(1);
        }
    };
    let mut out = io::stdout().lock();
    if as_json {
        let mut value = json!({"machine": platform.name()});
        let modes_value = report::assembly_modes_json(platform, &modes)?;
        if let (Some(target), Some(source)) = (value.as_object_mut(), modes_value.as_object()) {
            target.extend(source.clone());
        }
        writeln!(out, "{value:#}")?;
        return Ok(0);
    }
    writeln!(
        out,
        "{} assembly modes (nearest the guess first)",
        modes.len()
    )?;
    for (k, m) in modes.iter().enumerate() {
        let ik = inverse_kinematics(platform, &m.pose)?;
        writeln!(
            out,
            "{:>2}  {}  residual {:.1e} mm  det {}  {}",
            k + 1,
            report::pose_text(&m.pose),
            m.residual * 1000.0,
            if m.det_sign > 0 { "+" } else { "-" },
            if ik.is_reachable() {
                "reachable"
            } else {
                "unreachable"
            }
        )?;
    }
    if let Some(reason) = trislide::assembly_modes::odd_count_reason(platform, &modes)? {
        writeln!(out, "odd count: {reason}")?;
    }
    Ok(0)
}
