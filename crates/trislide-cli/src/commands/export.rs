//! `trislide export`: the machine as a model file for MuJoCo and Pinocchio (MJCF) or ROS
//! (URDF with its loops in a YAML), and the MJCF configuration of every pose of a CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, Subcommand};
use trislide::export::{
    ExportOptions, QPOS_NAMES, URDF_JOINT_NAMES, kinematic_only_is_ignored, loops_yaml, mjcf, qpos,
    urdf, urdf_joint_values,
};
use trislide::{Machine, Pose};

use crate::shared::batch::{POSE_COLUMNS, csv_reader, header_columns};
use crate::shared::diagnostics::Verbosity;
use crate::shared::{POSE_NAMES, parse_six, report, six_fields};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "\
Examples:
  trislide export mjcf -o machine.xml
  trislide --platform rig.toml export mjcf -o rig.xml --keyframe up=0,0,80,0,0,0
  trislide export urdf -o machine.urdf          # and machine.yaml beside it (the loops)
  trislide export qpos --input poses.csv -o qpos.csv

MJCF joints: d1..d3 (carriage, m from the slideway's start), tilt1..tilt3 (leg tilt about the
slideway, rad), l1..l3 (leg length, m), platform_ball (quaternion w, x, y, z, the identity at
home); motors d1..l3 (ctrl = force, N). The model's default configuration (qpos0, what
mj_resetData gives) is home. Friction: damping (viscous, N s/m) and frictionloss (Coulomb, N)
on d1..l3. Open the model with `python -m mujoco.viewer --mjcf machine.xml`.";

/// Options of `trislide export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// What to write.
    #[command(subcommand)]
    pub format: ExportFormat,
}

/// The files `trislide export` writes.
#[derive(Debug, Subcommand)]
pub enum ExportFormat {
    /// An MJCF model (MuJoCo 3.x and later, Pinocchio's MJCF reader): the open tree, the two
    /// loops as stiff `connect` equalities, motors on the six actuated joints, keyframes.
    Mjcf(ModelArgs),
    /// A URDF open tree (the ball as three revolute joints), and beside it a YAML with the
    /// loops and the actuated joints (Gepetto's toolbox-parallel-robots form).
    Urdf(ModelArgs),
    /// The full MJCF configuration `qpos` of every pose of a CSV (header
    /// x_mm,..,yaw_deg), in the model's joint order, to play it in MuJoCo (with --urdf: the
    /// URDF's joint values).
    Qpos(QposArgs),
}

/// Options of `trislide export mjcf` and `urdf`.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// The file to write ('-' or absent: standard output; `urdf` needs a file, for the YAML
    /// beside it).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Write small nominal masses when the description has no `[mass]` table (the file says
    /// so): for kinematics and pictures only. A description with `[mass]` keeps its masses.
    #[arg(long)]
    pub kinematic_only: bool,
    /// Leave the description's friction out of the model (by default the actuated joints
    /// carry it: MJCF damping and frictionloss, URDF `<dynamics>`).
    #[arg(long)]
    pub no_friction: bool,
    /// A further keyframe NAME=X,Y,Z,ROLL,PITCH,YAW (mm, degrees, home-relative); repeat for
    /// more. `home` is always written; an unreachable pose is refused (exit status 1).
    #[arg(long, value_name = "NAME=POSE", allow_hyphen_values = true)]
    pub keyframe: Vec<String>,
    /// Integration step, s (the loops' stiffness follows it: time constant 2 steps).
    #[arg(long, default_value_t = 5e-4, value_name = "S")]
    pub timestep: f64,
}

/// Options of `trislide export qpos`.
#[derive(Debug, Args)]
pub struct QposArgs {
    /// Poses CSV (header x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg; '-' for standard input).
    #[arg(long, short = 'i', value_name = "CSV")]
    pub input: PathBuf,
    /// Write the configurations here ('-' or absent: standard output).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// The URDF's joint values instead (the ball as platform_ball_x, _y, _z, radians), for
    /// RViz's joint states.
    #[arg(long)]
    pub urdf: bool,
    /// `--verbose`: every problem row on standard error.
    #[command(flatten)]
    pub verbosity: Verbosity,
}

/// `trislide export`: exit status 0, or 1 for an unreachable keyframe (nothing written).
///
/// # Errors
/// For a machine without `[mass]` (unless `--kinematic-only`), bad keyframes, unreadable
/// input or unwritable output.
pub fn run(machine: &Machine, args: &ExportArgs) -> Result<u8> {
    match &args.format {
        ExportFormat::Mjcf(a) => {
            let options = options(a)?;
            say_kinematic_only(machine, &options);
            for (name, pose) in &options.keyframes {
                let ik = trislide::inverse_kinematics(&machine.platform, pose)?;
                if !ik.is_reachable() {
                    let why = trislide::Error::Unreachable {
                        violations: ik.violations,
                    };
                    eprintln!("trislide: --keyframe {name}: {why}; nothing written");
                    return Ok(1);
                }
            }
            let text = mjcf(machine, &options)?;
            write_text(a.output.as_deref(), &text)?;
            Ok(0)
        }
        ExportFormat::Urdf(a) => {
            let path = match a.output.as_deref() {
                Some(p) if p != Path::new("-") => p,
                _ => bail!(
                    "export urdf: give --output FILE.urdf (the loops go to FILE.yaml beside it)"
                ),
            };
            let options = options(a)?;
            say_kinematic_only(machine, &options);
            let text = urdf(machine, &options)?;
            write_text(Some(path), &text)?;
            let yaml = path.with_extension("yaml");
            write_text(Some(&yaml), &loops_yaml(machine))?;
            eprintln!(
                "trislide: wrote {} and the loops in {}",
                path.display(),
                yaml.display()
            );
            Ok(0)
        }
        ExportFormat::Qpos(a) => qpos_batch(machine, a),
    }
}

fn options(args: &ModelArgs) -> Result<ExportOptions> {
    let mut keyframes = Vec::new();
    for spec in &args.keyframe {
        let (name, pose) = spec.split_once('=').ok_or_else(|| {
            anyhow!("--keyframe: expected NAME=X,Y,Z,ROLL,PITCH,YAW, got '{spec}'")
        })?;
        let name = name.trim();
        if name.is_empty() || name == "home" {
            bail!("--keyframe: '{spec}' needs a name other than home (home is always written)");
        }
        let values = parse_six(
            &[pose.to_owned()],
            &format!("--keyframe {name}"),
            POSE_NAMES,
        )?;
        keyframes.push((name.to_owned(), Pose::from_mm_deg(values)));
    }
    if !(args.timestep.is_finite() && args.timestep > 0.0 && args.timestep <= 0.01) {
        bail!(
            "--timestep: must be a positive number of seconds up to 0.01, got {}",
            args.timestep
        );
    }
    Ok(ExportOptions {
        kinematic_only: args.kinematic_only,
        keyframes,
        timestep: args.timestep,
        friction: !args.no_friction,
    })
}

/// `--kinematic-only` on a machine with `[mass]` changes nothing: say so.
fn say_kinematic_only(machine: &Machine, options: &ExportOptions) {
    if kinematic_only_is_ignored(machine, options) {
        eprintln!(
            "trislide: --kinematic-only: the description has a [mass] table, so its masses are \
             written (nominal masses only replace a missing [mass])"
        );
    }
}

fn write_text(path: Option<&Path>, text: &str) -> Result<()> {
    let mut out = report::open_output(path)?;
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .with_context(|| match path {
            Some(p) => format!("cannot write {}", p.display()),
            None => "cannot write to standard output".into(),
        })
}

/// `trislide export qpos`: one row of [`QPOS_NAMES`] per pose; a bad row is reported and
/// written empty, an unreachable pose written and counted (exit status 1).
fn qpos_batch(machine: &Machine, args: &QposArgs) -> Result<u8> {
    let platform = &machine.platform;
    let name = args.input.display().to_string();
    let mut reader = if args.input == Path::new("-") {
        csv_reader().from_reader(Box::new(std::io::stdin()) as Box<dyn std::io::Read>)
    } else {
        let file = std::fs::File::open(&args.input)
            .with_context(|| format!("cannot read poses {name}"))?;
        csv_reader().from_reader(Box::new(file) as Box<dyn std::io::Read>)
    };
    let headers = reader
        .headers()
        .with_context(|| format!("{name}: cannot read the header"))?
        .clone();
    let columns = header_columns(&headers, &POSE_COLUMNS).map_err(|e| anyhow!("{name}: {e}"))?;
    let mut out = csv::Writer::from_writer(report::open_output(args.output.as_deref())?);
    let width = if args.urdf {
        URDF_JOINT_NAMES.len()
    } else {
        QPOS_NAMES.len()
    };
    if args.urdf {
        out.write_record(URDF_JOINT_NAMES)?;
    } else {
        out.write_record(QPOS_NAMES)?;
    }
    let empty = vec![""; width];
    let mut diagnostics = args.verbosity.diagnostics();
    let (mut rows, mut bad, mut unreachable) = (0usize, 0usize, 0usize);
    let mut buffer = ryu::Buffer::new();
    for record in reader.records() {
        rows += 1;
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                bad += 1;
                diagnostics.report(format_args!("{name}: {e}"));
                out.write_record(&empty)?;
                continue;
            }
        };
        let line = record.position().map_or(0, |p| p.line());
        let parsed = six_fields(&record, &columns, &POSE_COLUMNS);
        let pose = match parsed {
            Ok(v) => Pose::from_mm_deg(v),
            Err(message) => {
                bad += 1;
                diagnostics.report(format_args!("{name} line {line}: {message}"));
                out.write_record(&empty)?;
                continue;
            }
        };
        let values = if args.urdf {
            urdf_joint_values(platform, &pose).map(|v| v.to_vec())
        } else {
            qpos(platform, &pose).map(|v| v.to_vec())
        };
        match values {
            Ok(values) => {
                if !trislide::is_reachable(platform, &pose) {
                    unreachable += 1;
                    diagnostics.report(format_args!(
                        "{name} line {line}: unreachable pose (its joints are outside their ranges in the model)"
                    ));
                }
                out.write_record(values.iter().map(|v| buffer.format(*v).to_owned()))?;
            }
            Err(e) => {
                bad += 1;
                diagnostics.report(format_args!("{name} line {line}: {e}"));
                out.write_record(&empty)?;
            }
        }
    }
    out.flush()?;
    diagnostics.note_hidden();
    eprintln!(
        "trislide: {rows} poses from {name}: {} written, {unreachable} of them unreachable, {bad} bad rows (left empty)",
        rows - bad
    );
    Ok(if bad > 0 {
        2
    } else {
        u8::from(unreachable > 0)
    })
}
