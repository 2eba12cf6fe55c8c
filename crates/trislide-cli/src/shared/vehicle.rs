//! Vehicle motion for `cue` and `drive`: the built-in scenarios, vehicle CSVs, the settings
//! both commands share, and the set-point rows they write.

use std::path::Path;

use crate::shared::diagnostics::Diagnostics;
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use trislide::Machine;
use trislide::drive::{DriveOptions, SetPoint, status};

pub use trislide::drive::offline::{SCENARIOS, VehicleSample, vehicle_at};

/// A built-in vehicle scenario ([`trislide::drive::offline::scenario`]).
///
/// # Errors
/// For an unknown name (`--scenario`).
pub fn scenario(name: &str) -> Result<Vec<VehicleSample>> {
    trislide::drive::offline::scenario(name).map_err(|_| {
        anyhow!(
            "--scenario: '{name}' is not one of {}",
            SCENARIOS.join(", ")
        )
    })
}

/// Reads a vehicle CSV (`t_s,fx_mps2,fy_mps2,fz_mps2,wx_deg_s,wy_deg_s,wz_deg_s`); bad rows
/// are reported through `diagnostics` with their line and left out.
///
/// # Errors
/// When the file cannot be read, a column is missing, or no good row remains.
pub fn read_vehicle(
    path: &Path,
    diagnostics: &mut Diagnostics,
) -> Result<(Vec<VehicleSample>, usize)> {
    let origin = path.display().to_string();
    let mut reader = crate::shared::batch::csv_reader()
        .from_path(path)
        .with_context(|| format!("cannot read vehicle motion {origin}"))?;
    let headers = reader.headers()?.clone();
    let names = [
        "t_s", "fx_mps2", "fy_mps2", "fz_mps2", "wx_deg_s", "wy_deg_s", "wz_deg_s",
    ];
    let columns = crate::shared::batch::header_columns(&headers, &names)
        .map_err(|e| anyhow!("{origin}: {e}"))?;
    let mut out: Vec<VehicleSample> = Vec::new();
    let mut bad = 0;
    for record in reader.records() {
        let Ok(record) = record else {
            bad += 1;
            diagnostics.report(format_args!("{origin}: an unreadable row"));
            continue;
        };
        let line = record.position().map_or(0, |p| p.line());
        let mut v = [0.0; 7];
        let mut error = None;
        for (k, &c) in columns.iter().enumerate() {
            let text = record.get(c).unwrap_or("");
            match text.parse::<f64>() {
                Ok(x) if x.is_finite() => v[k] = x,
                _ => {
                    error = Some(format!("{}: '{text}' is not a finite number", names[k]));
                    break;
                }
            }
        }
        if error.is_none()
            && let Some(last) = out.last()
            && v[0] <= last.0
        {
            error = Some(format!("t_s {} does not increase from {}", v[0], last.0));
        }
        match error {
            Some(e) => {
                bad += 1;
                diagnostics.report(format_args!("{origin} line {line}: {e}; row skipped"));
            }
            None => out.push((v[0], [v[1], v[2], v[3]], [v[4], v[5], v[6]])),
        }
    }
    if out.is_empty() {
        bail!("{origin}: no usable row");
    }
    Ok((out, bad))
}

/// The game of a `--game` name (any case), or an error listing the names.
///
/// # Errors
/// For a name that is no game's.
pub fn game_named(name: &str) -> Result<trislide::drive::telemetry::Game> {
    use trislide::drive::telemetry::Game;
    Game::parse(name)
        .ok_or_else(|| anyhow!("--game: '{name}' is not one of {}", Game::NAMES.join(", ")))
}

/// Options shared by `cue` and `drive`.
#[derive(Debug, Args)]
pub struct DriveSettings {
    /// Tick rate, Hz.
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    pub rate: f64,
    /// Engage and park ramp, s.
    #[arg(long, default_value_t = 2.0, value_name = "S")]
    pub ramp: f64,
    /// Park when no valid input came for this long, s.
    #[arg(long, default_value_t = 0.1, value_name = "S")]
    pub watchdog: f64,
    /// Send yaw to a 360° turntable under the platform (continuous, no washout); implied by a
    /// `[turntable]` table in the description.
    #[arg(long)]
    pub turntable: bool,
}

/// `--cueing`, for `cue` and `drive`.
#[derive(Debug, Args)]
pub struct CueingArgs {
    /// The motion cueing: `washout` (the classical washout, the default; with `drive --rig`,
    /// the rig file's `[cueing] kind`) or `mpc` (predictive: the description's `[mpc]`
    /// table, the rider's perceived error as the cost, the machine's limits as the
    /// constraints).
    #[arg(long, value_enum, value_name = "KIND")]
    pub cueing: Option<CueingKind>,
}

/// `--cueing`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CueingKind {
    /// The classical washout.
    Washout,
    /// Model-predictive cueing.
    Mpc,
}

impl DriveSettings {
    /// The set-point generator's options for `machine` (its ratings, cueing and turntable).
    ///
    /// # Errors
    /// For a tick rate that is not a positive number of Hz up to 20 000.
    pub fn options(&self, machine: &Machine) -> Result<DriveOptions> {
        if !(self.rate.is_finite() && self.rate > 0.0 && self.rate <= 20_000.0) {
            bail!(
                "--rate: must be a positive number of Hz up to 20000, got {}",
                self.rate
            );
        }
        Ok(trislide::drive::offline::drive_options(
            machine,
            self.rate,
            self.ramp,
            self.watchdog,
            self.turntable,
        )?)
    }
}

impl CueingArgs {
    /// The cueing asked for: `--cueing`, else `file`'s (a rig file's), else the washout.
    #[must_use]
    pub fn kind(&self, file: Option<CueingKind>) -> CueingKind {
        self.cueing.or(file).unwrap_or(CueingKind::Washout)
    }

    /// Selects the cueing `kind` in `options`: with `mpc`, the description's `[mpc]` table
    /// and `[perception]`, the solves inline (`cue`: reproducible) or on a thread of their
    /// own (`drive`: the loop never waits).
    pub fn apply(
        kind: CueingKind,
        machine: &Machine,
        options: &mut DriveOptions,
        solving: trislide::drive::mpc::Solving,
    ) {
        options.mpc = (kind == CueingKind::Mpc).then_some(trislide::drive::mpc::MpcOptions {
            params: machine.mpc,
            perception: machine.perception,
            solving,
        });
    }
}

/// Header of `trislide cue --output` (and of `drive --log`'s sent part).
pub const CUE_HEADER: &str = "t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,d1_mm_s,d2_mm_s,d3_mm_s,l1_mm_s,l2_mm_s,l3_mm_s,status";

/// One row of [`CUE_HEADER`] for a set-point (with the turntable's angle and rate when it
/// turns), without the line end.
pub fn set_point_row(p: &SetPoint, turntable: bool, buffer: &mut ryu::Buffer) -> String {
    let mut line = String::from(buffer.format(p.t));
    for v in p
        .pose
        .to_mm_deg()
        .into_iter()
        .chain(p.joints.to_mm())
        .chain(p.rates.to_mm())
    {
        line.push(',');
        line.push_str(buffer.format(v));
    }
    line.push(',');
    line.push_str(&status::describe(p.status));
    if turntable {
        for v in p.turntable {
            line.push(',');
            line.push_str(buffer.format(v.to_degrees()));
        }
    }
    line
}

/// The predictive cueing's solves in words, for `cue`'s and `drive`'s text summaries: solves
/// finished, their times (median, p99, max, ms), late and failed solves, and when it fell
/// back to the washout.
#[must_use]
pub fn mpc_words(s: &trislide::drive::mpc::MpcStats) -> String {
    format!(
        "predictive cueing: {} solves (median {:.2} ms, p99 {:.2} ms, max {:.2} ms), {} late, {} failed{}",
        s.seconds.len(),
        s.quantile(0.5) * 1e3,
        s.quantile(0.99) * 1e3,
        s.quantile(1.0) * 1e3,
        s.late,
        s.failed,
        s.fell_back_at.map_or(String::new(), |t| format!(
            "; fell back to the washout at {t:.2} s"
        ))
    )
}

/// The predictive cueing's statistics as `cue --json` and `drive --json` give them: the
/// solves, their times (ms), iterations and QP solves (linearisations), late and failed
/// solves, and when it fell back to the washout (s, or null).
#[must_use]
pub fn mpc_json(s: &trislide::drive::mpc::MpcStats) -> serde_json::Value {
    serde_json::json!({
        "solves": s.seconds.len(),
        "solve_ms": {"median": s.quantile(0.5) * 1e3, "p99": s.quantile(0.99) * 1e3, "max": s.quantile(1.0) * 1e3},
        "iterations": s.iterations,
        "linearisations": s.linearisations,
        "late": s.late,
        "failed": s.failed,
        "fell_back_at_s": s.fell_back_at,
    })
}
