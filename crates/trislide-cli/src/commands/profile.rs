//! `trislide profile NAME|FILE`: a spatial-disorientation training profile played offline
//! through the set-point generator of `drive`, with what the rider feels, phase by phase.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use serde_json::json;
use trislide::Machine;
use trislide::description::profile_file::{BUILT_IN_PROFILES, load_profile};
use trislide::drive::perception::CHANNELS;
use trislide::drive::profile::{Played, Profile, play};

use crate::shared::plot::{SeriesPanel, TimeSeries, render};
use crate::shared::report::open_output;
use crate::shared::vehicle::{CUE_HEADER, set_point_row};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "\
Examples:
  trislide profile --list
  trislide profile graveyard-spin -o run.csv --plot run.svg
  trislide profile profiles/coriolis.toml --json
  trislide --platform trainer.toml profile leans --rate 500

Output columns: t_s, phase, the set-points as `cue` writes them (x_mm..yaw_deg, d1_mm..l3_mm,
d1_mm_s..l3_mm_s, status, turntable_deg, turntable_deg_s), the rider's motion at the head
(fx_mps2..fz_mps2, wx_deg_s..wz_deg_s), perceived_fx_mps2..perceived_wz_deg_s,
perceived_roll_deg, perceived_pitch_deg, felt, and with [mass] slide1_N..leg3_N and
turntable_Nm. Exit status 1 when a phase's expectation is not met.";

/// Options of `trislide profile`.
#[derive(Debug, Args)]
pub struct ProfileArgs {
    /// A built-in profile (graveyard-spin, leans, somatogravic, coriolis) or a profile file.
    #[arg(value_name = "NAME|FILE", required_unless_present = "list")]
    pub profile: Option<String>,
    /// List the built-in profiles.
    #[arg(long)]
    pub list: bool,
    /// Write the rows here ('-' for standard output).
    #[arg(long, short = 'o', value_name = "CSV")]
    pub output: Option<PathBuf>,
    /// Plot the turntable, the platform and what the rider perceives (`.svg` or `.png`).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Tick rate, Hz.
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    pub rate: f64,
}

/// `trislide profile`.
///
/// # Errors
/// For an unknown or invalid profile, a bad rate, or files that cannot be written.
pub fn run(machine: &Machine, args: &ProfileArgs) -> Result<u8> {
    if args.list {
        for (name, _) in BUILT_IN_PROFILES {
            let p = load_profile(name)?;
            println!(
                "{name:16} {:6.1} s  {}",
                p.duration(),
                p.description.unwrap_or_default()
            );
        }
        return Ok(0);
    }
    let Some(name) = &args.profile else {
        bail!("give a profile: a built-in name (--list) or a file");
    };
    if !(args.rate.is_finite() && (10.0..=10_000.0).contains(&args.rate)) {
        bail!("--rate: from 10 to 10000 Hz, got {}", args.rate);
    }
    let profile = load_profile(name)?;
    let played = play(machine, &profile, 1.0 / args.rate)?;
    if let Some(path) = &args.output {
        write_rows(path, &profile, &played, machine.dynamics.is_some())?;
    }
    if let Some(path) = &args.plot {
        render(path, (1200, 1000), &figure(&profile, &played))?;
    }
    let met = played.expectations_met();
    if args.json {
        let phases: Vec<_> = profile
            .phases
            .iter()
            .zip(&played.phases)
            .map(|(phase, outcome)| {
                let felt: serde_json::Map<String, serde_json::Value> = CHANNELS
                    .iter()
                    .zip(outcome.felt)
                    .map(|(c, s)| ((*c).to_owned(), s.into()))
                    .collect();
                json!({
                    "name": phase.name,
                    "duration_s": phase.duration,
                    "feel": phase.feel,
                    "felt_s": felt,
                    "expectations": outcome.expectations.iter().map(|(e, ok)| json!({
                        "expect": if e.felt { "felt" } else { "unfelt" },
                        "channels": channel_names(&e.channels),
                        "met": ok,
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        println!(
            "{:#}",
            json!({
                "profile": profile.name,
                "machine": machine.name(),
                "duration_s": played.rows.last().map_or(0.0, |r| r.set_point.t),
                "expectations_met": met,
                "phases": phases,
            })
        );
    } else {
        println!(
            "profile {} on {} ({:.1} s, then parked)",
            profile.name,
            machine.name(),
            profile.duration()
        );
        for (phase, outcome) in profile.phases.iter().zip(&played.phases) {
            let felt: Vec<String> = CHANNELS
                .iter()
                .zip(outcome.felt)
                .filter(|(_, s)| *s > 0.0)
                .map(|(c, s)| format!("{c} {s:.1} s"))
                .collect();
            let checks: Vec<String> = outcome
                .expectations
                .iter()
                .map(|(e, ok)| {
                    format!(
                        "{} {}: {}",
                        if e.felt { "felt" } else { "unfelt" },
                        channel_names(&e.channels).join(";"),
                        if *ok { "met" } else { "NOT MET" }
                    )
                })
                .collect();
            println!(
                "  {:<18} {:5.1} s  felt: {:<32} {}{}",
                phase.name,
                phase.duration,
                if felt.is_empty() {
                    "nothing".to_owned()
                } else {
                    felt.join(", ")
                },
                checks.join(", "),
                phase
                    .feel
                    .as_ref()
                    .map_or(String::new(), |f| format!("  ({f})"))
            );
        }
        println!(
            "{}",
            if met {
                "every expectation met"
            } else {
                "SOME EXPECTATIONS NOT MET"
            }
        );
    }
    Ok(u8::from(!met))
}

fn channel_names(set: &[bool; 6]) -> Vec<&'static str> {
    CHANNELS
        .iter()
        .zip(set)
        .filter(|(_, on)| **on)
        .map(|(c, _)| *c)
        .collect()
}

fn write_rows(
    path: &std::path::Path,
    profile: &Profile,
    played: &Played,
    efforts: bool,
) -> Result<()> {
    let mut out = open_output(Some(path))?;
    let mut header = format!(
        "t_s,phase,{},turntable_deg,turntable_deg_s",
        &CUE_HEADER[4..]
    );
    header.push_str(",fx_mps2,fy_mps2,fz_mps2,wx_deg_s,wy_deg_s,wz_deg_s");
    header.push_str(",perceived_fx_mps2,perceived_fy_mps2,perceived_fz_mps2,perceived_wx_deg_s,perceived_wy_deg_s,perceived_wz_deg_s,perceived_roll_deg,perceived_pitch_deg,felt");
    if efforts {
        header.push_str(",slide1_N,slide2_N,slide3_N,leg1_N,leg2_N,leg3_N,turntable_Nm");
    }
    writeln!(out, "{header}")?;
    let mut buffer = ryu::Buffer::new();
    for row in &played.rows {
        let set_point = set_point_row(&row.set_point, true, &mut buffer);
        // The set-point row starts with t_s: the phase goes after it.
        let (t, rest) = set_point.split_once(',').unwrap_or((&set_point, ""));
        let phase = row
            .phase
            .map_or("park", |k| profile.phases[k].name.as_str());
        let mut line = format!("{t},{},{rest}", csv_cell(phase));
        let (f, w) = row.head;
        for v in f.iter().chain(&w.map(f64::to_degrees)) {
            line.push(',');
            line.push_str(buffer.format(*v));
        }
        let p = &row.perceived;
        for v in p
            .specific_force
            .iter()
            .chain(&p.angular_velocity.map(f64::to_degrees))
            .chain(&p.tilt.map(f64::to_degrees))
        {
            line.push(',');
            line.push_str(buffer.format(*v));
        }
        line.push(',');
        line.push_str(&p.felt_cell());
        if efforts {
            match row.efforts {
                Some((e, torque)) => {
                    for v in e.iter().chain(std::iter::once(&torque)) {
                        line.push(',');
                        line.push_str(buffer.format(*v));
                    }
                }
                None => line.push_str(",,,,,,,"),
            }
        }
        writeln!(out, "{line}")?;
    }
    out.flush()?;
    Ok(())
}

/// A CSV cell, quoted when it needs to be.
fn csv_cell(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

fn figure(profile: &Profile, played: &Played) -> TimeSeries {
    let series = |name: &str, f: &dyn Fn(&trislide::drive::profile::PlayedRow) -> f64| {
        (
            name.to_owned(),
            played
                .rows
                .iter()
                .map(|r| (r.set_point.t, f(r)))
                .collect::<Vec<_>>(),
        )
    };
    TimeSeries {
        title: format!("Profile {}", profile.name),
        panels: vec![
            SeriesPanel {
                title: "turntable and the yaw the rider perceives".into(),
                y_label: "°/s".into(),
                series: vec![
                    series("turntable rate", &|r| r.set_point.turntable[1].to_degrees()),
                    series("head wz", &|r| r.head.1[2].to_degrees()),
                    series("perceived wz", &|r| {
                        r.perceived.angular_velocity[2].to_degrees()
                    }),
                ],
            },
            SeriesPanel {
                title: "roll and pitch rates at the head, perceived".into(),
                y_label: "°/s".into(),
                series: vec![
                    series("perceived wx", &|r| {
                        r.perceived.angular_velocity[0].to_degrees()
                    }),
                    series("perceived wy", &|r| {
                        r.perceived.angular_velocity[1].to_degrees()
                    }),
                ],
            },
            SeriesPanel {
                title: "platform attitude and the tilt the rider perceives".into(),
                y_label: "°".into(),
                series: vec![
                    series("roll", &|r| r.set_point.pose.roll.to_degrees()),
                    series("pitch", &|r| r.set_point.pose.pitch.to_degrees()),
                    series("perceived roll", &|r| r.perceived.tilt[0].to_degrees()),
                    series("perceived pitch", &|r| r.perceived.tilt[1].to_degrees()),
                ],
            },
        ],
    }
}
