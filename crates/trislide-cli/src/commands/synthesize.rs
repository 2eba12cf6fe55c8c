//! `trislide synthesize SPEC.toml`: the Pareto front of machines that meet a spec's
//! requirements, as a CSV, a plot, JSON, or one chosen design as a description file.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Result, anyhow, bail};
use clap::Args;
use serde_json::{Value, json};
use trislide::SymmetricGeometry;
use trislide::description::synthesis_spec::{SpecFile, load_spec};
use trislide::design::synthesis::{Design, Spec, evaluate, knee, synthesize};

use crate::shared::plot::{FrontPlot, Marked, render};
use crate::shared::report::{open_output, progress_bar};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "\
Examples:
  trislide synthesize plans/driving-simulator.toml -o front.csv --plot front.svg
  trislide synthesize plans/driving-simulator.toml --pick knee -o chosen.toml
  trislide synthesize plans/driving-simulator.toml --pick min:leg_stroke_mm -o short.toml
  trislide synthesize plans/driving-simulator.toml --json --seed 7

The spec bounds geometry keys of a base machine ([variables], mm), states what every design
must do ([requirements]: a box of poses on a grid and listed poses, reachable with every
limit; a dexterity floor; a motion file within the [actuators] ratings) and what to trade
([objectives]: minimise and maximise lists of design variables, footprint_mm,
peak_slide_force_N, peak_leg_force_N, rms_slide_force_N, rms_leg_force_N,
min_inverse_condition, workspace_volume_m3). The search is NSGA-II with the requirements as
constraints, seeded (the same seed gives the same front), on all cores.

The front CSV has one row per design: every variable (mm), every objective, and `binding`,
the requirement with the least slack.";

/// Options of `trislide synthesize`.
#[derive(Debug, Args)]
pub struct SynthesizeArgs {
    /// The spec (TOML): base machine, variables, requirements, objectives.
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// Where to write: the front CSV (or JSON with --json); with --pick, the chosen design's
    /// description ('-' or absent: standard output).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Also plot the front, pairwise objectives, with the paper's optimum and its Taguchi
    /// third round marked (.svg or .png).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Choose one design and write it as a description file: `knee` (nearest the ideal
    /// point, each objective scaled over the front), `min:OBJECTIVE` or `max:OBJECTIVE`.
    #[arg(long, value_name = "CHOICE")]
    pub pick: Option<String>,
    /// With --pick, also write the front CSV here.
    #[arg(long, value_name = "CSV")]
    pub front: Option<PathBuf>,
    /// Print JSON: the front and the search's figures.
    #[arg(long)]
    pub json: bool,
    /// Seed of the search (default: the spec's `seed`, else 1).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Designs per generation (default: the spec's `population`, else 80).
    #[arg(long, value_name = "N")]
    pub population: Option<usize>,
    /// Generations after the first (default: the spec's `generations`, else 60).
    #[arg(long, value_name = "N")]
    pub generations: Option<usize>,
}

/// `trislide synthesize`.
///
/// # Errors
/// For an unreadable or invalid spec, a spec no design in the bounds meets (with what the
/// best came closest to), a bad --pick, or files that cannot be written.
pub fn run(args: &SynthesizeArgs) -> Result<u8> {
    let SpecFile {
        name,
        spec,
        mut options,
    } = load_spec(&args.spec)?;
    if let Some(seed) = args.seed {
        options.seed = seed;
    }
    if let Some(p) = args.population {
        if !(8..=10_000).contains(&p) {
            bail!("--population: from 8 to 10000, got {p}");
        }
        options.population = p;
    }
    if let Some(g) = args.generations {
        if g > 100_000 {
            bail!("--generations: at most 100000, got {g}");
        }
        options.generations = g;
    }
    let pick = args
        .pick
        .as_deref()
        .map(|p| parse_pick(&spec, p))
        .transpose()?;
    let started = Instant::now();
    let bar = progress_bar("synthesis");
    let front = synthesize(&spec, &options, &|f| bar.set_position((f * 1000.0) as u64))?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    if front.designs.is_empty() {
        let misses = front
            .best_infeasible
            .map(|d| d.misses.join("; "))
            .unwrap_or_default();
        bail!(
            "{}: no design within the bounds meets every requirement ({} designs tried); the \
             closest came within: {misses}",
            args.spec.display(),
            front.evaluations
        );
    }
    eprintln!(
        "trislide: {} designs on the front of {name} ({} designs evaluated in {seconds:.1} s, \
         seed {})",
        front.designs.len(),
        front.evaluations,
        options.seed
    );
    if let Some(path) = &args.plot {
        let figure = front_plot(&spec, &name, &front.designs);
        render(path, (1400, 1000), &figure)?;
        eprintln!("trislide: plotted the front to {}", path.display());
    }
    if let Some(choice) = pick {
        let index = match choice {
            Pick::Knee => knee(&spec, &front.designs),
            Pick::Best {
                objective,
                maximise,
            } => (0..front.designs.len()).min_by(|&a, &b| {
                let (x, y) = (
                    front.designs[a].objectives[objective],
                    front.designs[b].objectives[objective],
                );
                if maximise {
                    y.total_cmp(&x)
                } else {
                    x.total_cmp(&y)
                }
            }),
        }
        .ok_or_else(|| anyhow!("the front is empty"))?;
        let design = &front.designs[index];
        let machine = spec
            .machine(
                &design.values,
                &format!("{name}-{}", args.pick.as_deref().unwrap_or("")),
            )
            .map_err(|e| anyhow!("the chosen design is not a machine: {e}"))?;
        let mut out = open_output(args.output.as_deref())?;
        out.write_all(machine.to_toml().as_bytes())?;
        out.flush()?;
        eprintln!(
            "trislide: chose {}: {}",
            args.pick.as_deref().unwrap_or(""),
            describe(&spec, design)
        );
        if let Some(path) = &args.front {
            write_front(&spec, &front.designs, Some(path), false)?;
        }
        return Ok(0);
    }
    if args.json {
        let value = json!({
            "spec": name,
            "seed": options.seed,
            "population": options.population,
            "generations": options.generations,
            "evaluations": front.evaluations,
            "seconds": seconds,
            "designs": front.designs.iter().map(|d| design_json(&spec, d)).collect::<Vec<_>>(),
        });
        let mut out = open_output(args.output.as_deref())?;
        writeln!(out, "{value:#}")?;
        out.flush()?;
    } else {
        write_front(&spec, &front.designs, args.output.as_deref(), true)?;
    }
    Ok(0)
}

/// A `--pick` choice.
enum Pick {
    Knee,
    Best { objective: usize, maximise: bool },
}

fn parse_pick(spec: &Spec, text: &str) -> Result<Pick> {
    if text == "knee" {
        return Ok(Pick::Knee);
    }
    let names: Vec<&str> = spec.objectives.iter().map(|o| o.quantity.name()).collect();
    let (maximise, name) = match text.split_once(':') {
        Some(("min", name)) => (false, name),
        Some(("max", name)) => (true, name),
        _ => bail!("--pick: knee, min:OBJECTIVE or max:OBJECTIVE, got '{text}'"),
    };
    let objective = names.iter().position(|n| *n == name).ok_or_else(|| {
        anyhow!(
            "--pick: '{name}' is not an objective of the spec (objectives: {})",
            names.join(", ")
        )
    })?;
    Ok(Pick::Best {
        objective,
        maximise,
    })
}

/// The header of the front CSV: the variables, the objectives, `binding`.
fn header(spec: &Spec) -> Vec<String> {
    spec.variables
        .iter()
        .map(|v| v.key.clone())
        .chain(spec.objectives.iter().map(|o| o.quantity.name().to_owned()))
        .chain(std::iter::once("binding".to_owned()))
        .collect()
}

fn write_front(spec: &Spec, designs: &[Design], path: Option<&Path>, summary: bool) -> Result<()> {
    let mut out = csv::Writer::from_writer(open_output(path)?);
    out.write_record(header(spec))?;
    for d in designs {
        let row: Vec<String> = d
            .values
            .iter()
            .map(|v| format!("{}", v * 1000.0))
            .chain(d.objectives.iter().map(|v| format!("{v}")))
            .chain(std::iter::once(d.binding.clone()))
            .collect();
        out.write_record(row)?;
    }
    out.flush()?;
    if let (true, Some(path)) = (summary, path) {
        eprintln!("trislide: wrote the front to {}", path.display());
    }
    Ok(())
}

fn design_json(spec: &Spec, d: &Design) -> Value {
    let mut variables = serde_json::Map::new();
    for (v, value) in spec.variables.iter().zip(&d.values) {
        variables.insert(v.key.clone(), (value * 1000.0).into());
    }
    let mut objectives = serde_json::Map::new();
    for (o, value) in spec.objectives.iter().zip(&d.objectives) {
        objectives.insert(o.quantity.name().to_owned(), (*value).into());
    }
    json!({"variables": variables, "objectives": objectives, "binding": d.binding})
}

/// One line about a design: its variables and objectives.
fn describe(spec: &Spec, d: &Design) -> String {
    spec.variables
        .iter()
        .zip(&d.values)
        .map(|(v, value)| format!("{} {:.1}", v.key, value * 1000.0))
        .chain(
            spec.objectives
                .iter()
                .zip(&d.objectives)
                .filter(|(o, _)| {
                    !matches!(
                        o.quantity,
                        trislide::design::synthesis::Quantity::Variable(_)
                    )
                })
                .map(|(o, value)| format!("{} {value:.4}", o.quantity.name())),
        )
        .collect::<Vec<_>>()
        .join(", ")
}

/// The front plot, with the paper's optimum and its third round marked where the spec's
/// variables describe them.
fn front_plot(spec: &Spec, name: &str, designs: &[Design]) -> FrontPlot {
    let marked = [
        ("paper optimum", SymmetricGeometry::PAPER_OPTIMUM),
        ("Taguchi round 3", SymmetricGeometry::PAPER_ROUND3),
    ]
    .iter()
    .filter_map(|(label, g)| {
        let values: Option<Vec<f64>> = spec.variables.iter().map(|v| g.get(&v.key)).collect();
        let d = evaluate(spec, &values?);
        Some(Marked {
            label: (*label).to_owned(),
            values: d.objectives.clone(),
            feasible: d.is_feasible(),
        })
    })
    .collect();
    FrontPlot {
        title: format!("Pareto front of {name}"),
        names: spec
            .objectives
            .iter()
            .map(|o| {
                format!(
                    "{} ({})",
                    o.quantity.name(),
                    if o.maximise { "max" } else { "min" }
                )
            })
            .collect(),
        designs: designs.iter().map(|d| d.objectives.clone()).collect(),
        marked,
    }
}
