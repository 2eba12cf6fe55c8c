//! `trislide describe`: the resolved machine.

use std::io::{self, Write};

use anyhow::Result;
use clap::Args;
use serde_json::Value;
use trislide::{Machine, Pose, inverse_kinematics};

/// Options of `trislide describe`.
#[derive(Debug, Args)]
pub struct DescribeArgs {
    /// Print one JSON object instead of a table.
    #[arg(long, conflicts_with = "toml")]
    pub json: bool,

    /// Print the machine as a description file (TOML, mm and degrees) that reads back to the
    /// same machine: every table it has, numbers in their shortest exact form.
    #[arg(long)]
    pub toml: bool,
}

/// `trislide describe`.
///
/// # Errors
/// When writing to standard output fails.
pub fn run(machine: &Machine, args: &DescribeArgs) -> Result<u8> {
    let platform = &machine.platform;
    if args.toml {
        io::stdout()
            .lock()
            .write_all(machine.to_toml().as_bytes())?;
        return Ok(0);
    }
    let home = inverse_kinematics(platform, &Pose::HOME)?;
    let [l_min, l_max] = platform.leg_length_range();
    let mut out = io::stdout().lock();
    if args.json {
        writeln!(out, "{:#}", json(machine)?)?;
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

/// The resolved machine as `trislide describe --json` prints it: name, symmetric parameters
/// (or `null`), radii, leg length range, slideways, platform joints, limits, the home joint
/// vector (mm and degrees) and the actuators' ratings.
///
/// # Errors
/// Only when the library rejects the home pose (never for a loaded machine).
pub fn json(machine: &Machine) -> trislide::Result<Value> {
    trislide::answers::describe_json(machine)
}
