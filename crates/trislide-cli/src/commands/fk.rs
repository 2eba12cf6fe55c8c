//! `trislide fk`: forward kinematics of one joint vector or of a CSV of them, tracked along
//! a trajectory, or every assembly mode (`--all`).

use std::io::{self, Write};
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::json;
use trislide::{
    FkOptions, JointVector, Platform, Pose, forward_kinematics_with, inverse_kinematics,
    inverse_kinematics_at,
};

use crate::shared::batch::{self};
use crate::shared::diagnostics::Verbosity;
use crate::shared::report;
use crate::shared::{JOINT_NAMES, POSE_NAMES, format_of, open_input, parse_six};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "\
Examples:
  trislide fk 135,135,135,570.088,570.088,570.088
  trislide fk 150,120,135,580,560,575 --guess 0,0,10,0,0,0 --json
  trislide fk --input joints.csv --output poses.csv

Batch input has the header d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm. A row within 10 mm (every
joint) of the previous row is solved from the previous row's pose, so a smooth trajectory
stays on one assembly branch; any other row is solved from --guess (default home). The
output header is
x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,iterations,residual,reachable,violations,other_mode
(residual in mm: the largest joint error left). A row solved from home keeps to the machine's
own assembly mode (the one connected to home): a solve that crossed a parallel singularity is
retried from home along the joints' straight path, and where that fails too the row's
other_mode is true, it counts as failed (exit status 1) and stderr says so.";

/// Options of `trislide fk`.
#[derive(Debug, Args)]
pub struct FkArgs {
    /// The joint vector D1,D2,D3,L1,L2,L3 (mm): six numbers separated by commas.
    #[arg(
        value_name = "JOINTS",
        allow_hyphen_values = true,
        required_unless_present = "input",
        conflicts_with = "input"
    )]
    pub joints: Option<String>,

    /// Read joint vectors from this CSV file ('-' for standard input).
    #[arg(long, short = 'i', value_name = "CSV")]
    pub input: Option<PathBuf>,

    /// Write the batch results to this file ('-' or absent: standard output).
    #[arg(long, short = 'o', value_name = "FILE", requires = "input")]
    pub output: Option<PathBuf>,

    /// First guess X,Y,Z,ROLL,PITCH,YAW (mm, degrees, home-relative); default home.
    #[arg(long, value_name = "POSE", allow_hyphen_values = true)]
    pub guess: Option<String>,

    /// Newton steps before giving up.
    #[arg(long, default_value_t = 50, value_name = "N")]
    pub max_iterations: usize,

    /// Every assembly mode of the joint vector (all real solutions), nearest the guess first,
    /// each with its residual, reachability and the sign of det J (its branch). With
    /// --input: one output row per solution (header line,mode,count,x_mm,..,yaw_deg,
    /// residual_mm,reachable,det_sign,violations).
    #[arg(long)]
    pub all: bool,

    /// Print JSON: one object, or one per line for a batch.
    #[arg(long)]
    pub json: bool,

    /// `--verbose`: every problem row on standard error.
    #[command(flatten)]
    pub verbosity: Verbosity,
}

/// `trislide fk`.
///
/// # Errors
/// On bad input (joints, guess, files) or when writing fails.
pub fn run(platform: &Platform, args: &FkArgs) -> Result<u8> {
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
        let mut diagnostics = args.verbosity.diagnostics();
        let report = if args.all {
            batch::fk_all_batch(
                platform,
                reader,
                &name,
                writer,
                format_of(args.json),
                &guess,
                &mut diagnostics,
            )?
        } else {
            batch::fk_batch(
                platform,
                reader,
                &name,
                writer,
                format_of(args.json),
                &settings,
                &mut diagnostics,
            )?
        };
        report.summarise(
            &name,
            ("solved", "not solved or unreachable"),
            &mut diagnostics,
        );
        return Ok(report.exit_status());
    }
    let joints = JointVector::from_mm(parse_six(args.joints.as_slice(), "joints", JOINT_NAMES)?);
    if args.all {
        return fk_all(platform, &joints, &guess, args.json);
    }
    // From home, the machine's own assembly mode; from another guess, the solution nearest it
    // (in another mode when det J's sign is not home's).
    let solved = if guess == Pose::HOME {
        trislide::forward_kinematics_own_mode(platform, &joints, &options)
            .map(|s| (s.fk, s.other_mode))
    } else {
        forward_kinematics_with(platform, &joints, &guess, &options).and_then(|fk| {
            let sign = |p: &Pose| trislide::jacobian(platform, p).map(|j| j.determinant() >= 0.0);
            Ok((fk, sign(&fk.pose)? != sign(&Pose::HOME)?))
        })
    };
    let (fk, other_mode) = match solved {
        Ok(solved) => solved,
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
        let mut value = report::fk_json(platform, &joints, &fk, &ik);
        value["other_mode"] = other_mode.into();
        writeln!(out, "{value:#}")?;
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
        if other_mode {
            writeln!(
                out,
                "mode        another assembly mode than the machine's own (the solve crossed a \
                 parallel singularity)"
            )?;
        }
        write!(out, "{}", report::reachability_text(&ik.violations))?;
    }
    Ok(u8::from(!ik.is_reachable() || other_mode))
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
