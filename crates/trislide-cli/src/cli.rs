//! The command line: `trislide describe | ik | fk | workspace | singularity | dynamics |
//! simulate | design`.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// trislide: design, analyse, see and drive the 3-leg 6-DOF linear-motor parallel platform
/// (3-PRPS): kinematics, workspace and optimal design, singularities, dynamics, motion
/// cueing and a real-time loop, and a 3D view in the browser.
///
/// Poses are home-relative: x, y, z in millimetres (surge, sway, heave of the platform origin
/// from its home position, in the base frame) and roll, pitch, yaw in degrees
/// (R = Rz(yaw)·Ry(pitch)·Rx(roll)). Joint vectors are d1,d2,d3 (carriage positions from the
/// start of each slideway) and l1,l2,l3 (leg lengths), in millimetres.
///
/// Exit status: 0 when everything succeeded, 1 when some pose is unreachable or some solve
/// did not converge, 2 on bad input or usage.
#[derive(Debug, Parser)]
#[command(name = "trislide", version, propagate_version = true)]
pub struct Cli {
    /// Platform description (TOML, mm and degrees), or the name of a built-in machine
    /// (paper-optimum, paper-round3). Default: the built-in paper optimum.
    #[arg(long, short = 'p', global = true, value_name = "FILE")]
    pub platform: Option<PathBuf>,

    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Show the resolved machine: r_p, r_s, slideways, leg length range, home joint values.
    Describe(DescribeArgs),
    /// Inverse kinematics: joint values and reachability of a pose, or of every row of a CSV.
    #[command(after_help = IK_EXAMPLES)]
    Ik(IkArgs),
    /// Forward kinematics (Newton's method): the pose of a joint vector, or of every row of a
    /// CSV.
    #[command(after_help = FK_EXAMPLES)]
    Fk(FkArgs),
    /// Workspace: single-axis ranges (default), volume, orientations, dexterity.
    #[command(after_help = WORKSPACE_EXAMPLES)]
    Workspace(crate::workspace::WorkspaceArgs),
    /// Singularity analysis of a pose: distance to a singularity, its kind, and the motion
    /// the platform would make uncontrolled (exit status 1 unless the pose is regular); or,
    /// with --map/--output, that distance over a slice of poses.
    Singularity(SingularityArgs),
    /// Inverse dynamics of a motion: every actuator's force, speed and power, per sample and
    /// summed up for choosing the motors (needs the description's `[mass]` table).
    #[command(after_help = DYNAMICS_EXAMPLES)]
    Dynamics(crate::dynamics::DynamicsArgs),
    /// Forward dynamics: integrate the platform's motion under a controller tracking a motion
    /// (computed torque, PD) or under given efforts.
    #[command(after_help = SIMULATE_EXAMPLES)]
    Simulate(crate::dynamics::SimulateArgs),
    /// Motion cueing offline: vehicle motion (a CSV or a built-in scenario) through the
    /// washout filter, workspace limiter and actuator limits to set-points.
    #[command(after_help = CUE_EXAMPLES)]
    Cue(crate::drive::CueArgs),
    /// The real-time loop: vehicle motion or poses in over UDP, cueing, limits and IK at a
    /// fixed rate, actuator set-points out over UDP.
    #[command(after_help = DRIVE_EXAMPLES)]
    Drive(crate::drive::DriveArgs),
    /// The machine in 3D in the browser: a web page and a JSON API over the IK, on
    /// 127.0.0.1:8080 by default.
    Serve(crate::serve::ServeArgs),
    /// Optimal design: the Taguchi matrix experiment of a plan (paper Section V, eq. 46).
    #[command(after_help = DESIGN_EXAMPLES)]
    Design(crate::design::DesignArgs),
}

const DESIGN_EXAMPLES: &str = "\
Examples:
  trislide design plans/paper-table3.toml
  trislide design plans/paper-table3.toml --rounds 3
  trislide design plans/paper-table3.toml --json

Each run builds the machine of its factor levels (the plan's base machine gives the other
keys), finds its six single-axis spans, and scores it by eq. 46:
eta = 10 log10(sum_k w_k (span_k / max span_k)^2). A run whose machine is invalid is shown
with the reason and left out of the level means.";

const WORKSPACE_EXAMPLES: &str = "\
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

const IK_EXAMPLES: &str = "\
Examples:
  trislide ik 0,0,0,0,0,0
  trislide ik -20,10,30,2,-3,15
  trislide ik 10,0,0,0,5,0 --json
  trislide ik --input poses.csv --output joints.csv

Batch input has the header x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg (other columns are
ignored; '#' starts a comment line). The output has one row per input row, with the header
d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,reachable,violations; a bad row keeps its place, with
empty joint values and its error in the violations column, and is also reported on stderr
with its line number.";

const FK_EXAMPLES: &str = "\
Examples:
  trislide fk 135,135,135,570.088,570.088,570.088
  trislide fk 150,120,135,580,560,575 --guess 0,0,10,0,0,0 --json
  trislide fk --input joints.csv --output poses.csv

Batch input has the header d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm. A row within 10 mm (every
joint) of the previous row is solved from the previous row's pose, so a smooth trajectory
stays on one assembly branch; any other row is solved from --guess (default home). The
output header is
x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,iterations,residual,reachable,violations
(residual in mm: the largest joint error left).";

/// Options of `trislide describe`.
#[derive(Debug, Args)]
pub struct DescribeArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Options of `trislide ik`.
#[derive(Debug, Args)]
pub struct IkArgs {
    /// The pose X,Y,Z,ROLL,PITCH,YAW (mm, degrees, home-relative): six numbers separated by
    /// commas (spaces allowed inside quotes).
    #[arg(
        value_name = "POSE",
        allow_hyphen_values = true,
        required_unless_present = "input",
        conflicts_with = "input"
    )]
    pub pose: Option<String>,

    /// Read poses from this CSV file ('-' for standard input).
    #[arg(long, short = 'i', value_name = "CSV")]
    pub input: Option<PathBuf>,

    /// Write the batch results to this file ('-' or absent: standard output).
    #[arg(long, short = 'o', value_name = "FILE", requires = "input")]
    pub output: Option<PathBuf>,

    /// Print JSON: one object, or one per line for a batch.
    #[arg(long)]
    pub json: bool,
}

const DYNAMICS_EXAMPLES: &str = "Examples:
  trislide dynamics --motion z:30:1 --motion pitch:5:0.5
  trislide dynamics --motion move:0,0,80,0,0,0:1.5:jerk --motion move:0,0,0,0,0,0:1.5 -o forces.csv
  trislide dynamics --trajectory run.csv --plot forces.svg --json
  trislide dynamics --motion-file motions/heave-and-roll.toml

Output columns: t_s, d1_mm..l3_mm, d1_mm_s..l3_mm_s, d1_mm_s2..l3_mm_s2, slide1_N..slide3_N,
leg1_N..leg3_N, power_W, flags (unreachable:CODE, ACTUATOR_peak_force, JOINT_speed,
JOINT_acceleration, error: ...). Exit status 1 when a sample is flagged or a rating exceeded.";

const SIMULATE_EXAMPLES: &str = "Examples:
  trislide simulate --motion z:30:1 --start-offset 5,0,0,0,0,0 -o sim.csv
  trislide simulate --motion roll:5:0.5 --controller pd --kp 3e5 --kd 6e3
  trislide simulate --controller feedforward --motion-file motions/heave-and-roll.toml
  trislide simulate --controller efforts --efforts forces.csv --duration 2";

const CUE_EXAMPLES: &str = "Examples:
  trislide cue --scenario braking -o setpoints.csv --plot cues.svg
  trislide cue --input vehicle.csv -o setpoints.csv --turntable
  trislide cue --scenario sustained-turn --turntable --json

Input columns: t_s,fx_mps2,fy_mps2,fz_mps2,wx_deg_s,wy_deg_s,wz_deg_s (specific force at the
driver's head, vehicle frame x forward, y left, z up: fz = +9.81 at rest). Output columns:
t_s, x_mm..yaw_deg, d1_mm..l3_mm, d1_mm_s..l3_mm_s, status (then turntable_deg,
turntable_deg_s with a turntable, and turntable_Nm when the description has [turntable] and
[mass]). Scenarios: braking, accelerating, cornering,
sustained-turn, drive (all four).";

const DRIVE_EXAMPLES: &str = "Examples:
  trislide drive --listen 127.0.0.1:9000 --send 127.0.0.1:9001 --log drive.csv
  trislide drive --duration 60 --watchdog 0.2 --json

Packets (version 1, little-endian) are documented byte by byte in the module docs of
crates/trislide-cli/src/drive.rs and in README.md: 68-byte input (TSIN, kind 1 vehicle
motion, 2 pose, 3 park), 132-byte output (TSOU, status word, sequence, set-point positions
and speeds). The machine engages on the first valid packet and parks when input stops.";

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
}

/// Parses `N` numbers separated by commas (spaces allowed) from one argument.
///
/// # Errors
/// As [`parse_six`].
pub fn parse_n<const N: usize>(text: &str, what: &str, names: &str) -> anyhow::Result<[f64; N]> {
    let fields: Vec<&str> = text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if fields.len() != N {
        anyhow::bail!(
            "{what}: expected {N} numbers {names}, got {} in '{text}'",
            fields.len()
        );
    }
    let labels: Vec<&str> = names.split(',').collect();
    let mut values = [0.0; N];
    for (k, field) in fields.iter().enumerate() {
        let label = labels.get(k).copied().unwrap_or("?");
        let v: f64 = field
            .parse()
            .map_err(|_| anyhow::anyhow!("{what}: {label}: '{field}' is not a number"))?;
        if !v.is_finite() {
            anyhow::bail!("{what}: {label}: '{field}' is not a finite number");
        }
        values[k] = v;
    }
    Ok(values)
}

/// Parses six numbers separated by commas (spaces allowed) from one or more arguments.
///
/// # Errors
/// A message naming `what` and the `names` of the expected values when there are not exactly
/// six numbers, or one is not a finite number.
pub fn parse_six(parts: &[String], what: &str, names: &str) -> anyhow::Result<[f64; 6]> {
    parse_n::<6>(&parts.join(","), what, names)
}
