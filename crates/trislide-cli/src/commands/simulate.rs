//! `trislide simulate`: forward dynamics under a controller tracking a motion, or under given
//! efforts.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde_json::json;
use trislide::Machine;

use crate::shared::motion::{MotionArgs, motion_samples};
use crate::shared::rows_destination;

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "Examples:
  trislide simulate --motion z:30:1 --start-offset 5,0,0,0,0,0 -o sim.csv
  trislide simulate --motion roll:5:0.5 --controller pd --kp 3e5 --kd 6e3
  trislide simulate --controller feedforward --motion-file motions/heave-and-roll.toml
  trislide simulate --controller efforts --efforts forces.csv --duration 2";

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

/// Reads an efforts CSV (`t_s,slide1_N,..,leg3_N`).
fn read_efforts(path: &Path) -> Result<Vec<(f64, [f64; 6])>> {
    let origin = path.display().to_string();
    let mut reader = crate::shared::batch::csv_reader()
        .from_path(path)
        .with_context(|| format!("cannot read efforts {origin}"))?;
    let headers = reader.headers()?.clone();
    let names = [
        "t_s", "slide1_N", "slide2_N", "slide3_N", "leg1_N", "leg2_N", "leg3_N",
    ];
    let columns = crate::shared::batch::header_columns(&headers, &names)
        .map_err(|e| anyhow!("{origin}: {e}"))?;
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

pub use trislide::dynamics::run::{
    Reference, Settings, Simulated, simulate_machine, simulate_machine_on_turntable,
};

/// A simulation that stopped said as the command says it (`simulation stopped: ...`).
fn stopped(e: trislide::Error) -> anyhow::Error {
    match e {
        trislide::Error::InvalidInput { what, reason } if what == "simulation" => {
            anyhow!("simulation {reason}")
        }
        other => other.into(),
    }
}

/// `trislide simulate`.
///
/// # Errors
/// On bad input or when writing fails.
pub fn run(machine: &Machine, args: &SimulateArgs) -> Result<u8> {
    let platform = &machine.platform;
    machine.dynamics()?;
    let mut diagnostics = args.motion.verbosity.diagnostics();
    let given = !args.motion.motion.is_empty()
        || args.motion.motion_file.is_some()
        || args.motion.trajectory.is_some();
    let (samples, motion, turntable) = if given {
        let sampled = motion_samples(&args.motion, &mut diagnostics)?;
        (sampled.samples, sampled.motion, sampled.turntable)
    } else if args.controller == "efforts" {
        if args.motion.turntable_rate.is_some() {
            bail!("--turntable-rate with --controller efforts needs a motion for its times");
        }
        (Vec::new(), None, None)
    } else {
        bail!("no motion to follow: give --motion, --motion-file or --trajectory");
    };
    diagnostics.note_hidden();
    let start_offset = match &args.start_offset {
        Some(offset) => Some(crate::shared::parse_six(
            std::slice::from_ref(offset),
            "--start-offset",
            "X,Y,Z,ROLL,PITCH,YAW (mm, degrees)",
        )?),
        None => None,
    };
    let table = match (&args.efforts, args.controller.as_str()) {
        (Some(path), "efforts") => Some(read_efforts(path)?),
        _ => None,
    };
    if !(args.step.is_finite() && args.step > 0.0 && args.step <= 0.1) {
        bail!(
            "--step: must be a positive number of seconds up to 0.1, got {}",
            args.step
        );
    }
    if args.controller == "efforts" && table.is_none() {
        bail!("--controller efforts needs --efforts CSV");
    }
    let settings = Settings {
        controller: args.controller.clone(),
        kp: args.kp,
        kd: args.kd,
        bandwidth: args.bandwidth,
        start_offset,
        step: args.step,
        duration: args.motion.duration,
    };
    let reference = Reference {
        motion: motion.as_ref(),
        samples: &samples,
    };
    let Simulated {
        samples: simulated,
        duration,
        tracking,
    } = match &turntable {
        None => {
            simulate_machine(machine, &reference, table.as_deref(), &settings).map_err(stopped)?
        }
        Some(spin) => {
            // The turntable's motion at the samples' times, linear between them.
            let times: Vec<f64> = samples.iter().map(|s| s.t).collect();
            let at = move |t: f64| {
                let k = times.partition_point(|&x| x <= t);
                if k == 0 {
                    return spin[0];
                }
                if k >= times.len() {
                    return spin[times.len() - 1];
                }
                let s = (t - times[k - 1]) / (times[k] - times[k - 1]);
                trislide::dynamics::TurntableMotion {
                    rate: spin[k - 1].rate + (spin[k].rate - spin[k - 1].rate) * s,
                    acceleration: spin[k - 1].acceleration
                        + (spin[k].acceleration - spin[k - 1].acceleration) * s,
                }
            };
            simulate_machine_on_turntable(
                machine,
                &reference,
                table.as_deref(),
                &settings,
                Some(&at),
            )
            .map_err(stopped)?
        }
    };
    let given = reference.given();
    let destination = rows_destination(args.output.as_deref(), args.json);
    if let Some(path) = &destination {
        let mut w = crate::shared::report::open_output(Some(path))?;
        writeln!(
            w,
            "t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,slide1_N,slide2_N,slide3_N,leg1_N,leg2_N,leg3_N,tracking_error_mm"
        )?;
        let mut buffer = ryu::Buffer::new();
        for (k, s) in simulated.iter().enumerate() {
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
            if let Some(e) = tracking[k] {
                line.push_str(buffer.format(e * 1000.0));
            }
            writeln!(w, "{line}")?;
        }
        w.flush()?;
    }
    let worst = tracking.iter().flatten().fold(0.0, |a: f64, b| a.max(*b));
    let last = simulated
        .last()
        .map(|s| (s.t, tracking[tracking.len() - 1]));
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
                "final_pose": simulated.last().map(|s| crate::shared::report::pose_json(&s.pose)),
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
            writeln!(
                out,
                "final pose {}",
                crate::shared::report::pose_text(&s.pose)
            )?;
        }
    }
    Ok(0)
}
