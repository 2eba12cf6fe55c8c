//! `trislide design PLAN.toml`: the Taguchi matrix experiment of a plan file.
//!
//! A plan names the orthogonal array, the factors (geometry keys of the platform
//! description, levels in mm), the weights of eq. 46, an optional S/N response, and the base
//! machine that gives every key no factor varies.

use std::io::{self, Write};
use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use clap::Args;
use trislide::design::{ContinuousOptimum, Experiment, Outcome, Plan, optimise};
use trislide::workspace::Axis;

use trislide::description::plan_file::{PlanFile, load_plan, parse_response};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "\
Examples:
  trislide design plans/paper-table3.toml
  trislide design plans/paper-table3.toml --rounds 3
  trislide design plans/paper-table3.toml --json

Each run builds the machine of its factor levels (the plan's base machine gives the other
keys), finds its six single-axis spans, and scores it by eq. 46:
eta = 10 log10(sum_k w_k (span_k / max span_k)^2). A run whose machine is invalid is shown
with the reason and left out of the level means.";

/// Options of `trislide design`.
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// The plan (TOML): array, factors and levels, weights, base machine.
    #[arg(value_name = "PLAN")]
    pub plan: PathBuf,

    /// Rounds of the experiment: after each, every factor's levels are re-centred on its best
    /// level (same spacing if the best was an end level, half if it was an inner one).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub rounds: usize,

    /// Analyse a standard S/N ratio of one axis instead of η, as AXIS:RATIO with AXIS one of
    /// x, y, z, roll, pitch, yaw and RATIO larger, smaller or nominal (the axis's plus and
    /// minus extents are a run's two observations). Overrides the plan's `[response]` table.
    #[arg(long, value_name = "AXIS:RATIO")]
    pub response: Option<String>,

    /// Beyond Taguchi: also maximise the same response continuously over the factor box
    /// (argmin's Nelder-Mead, from the Taguchi optimum and from the box centre) and report how
    /// far the Taguchi optimum is from it.
    #[arg(long)]
    pub optimise: bool,

    /// Draw the main-effects plot of the last round (`.svg` or `.png`).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,

    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub use trislide::answers::{design_json as result_json, experiment_json, response_name};

fn axis_scale(k: usize) -> f64 {
    if Axis::ALL[k].is_angle() {
        1f64.to_degrees()
    } else {
        1000.0
    }
}

fn opt(v: Option<f64>, width: usize, decimals: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:>width$.decimals$}"),
        Some(v) => format!("{v:>width$}"),
        None => format!("{:>width$}", "-"),
    }
}

fn print_experiment(out: &mut impl Write, plan: &Plan, e: &Experiment) -> Result<()> {
    let response = response_name(plan.response);
    write!(out, "{:<4}", "run")?;
    for f in &plan.factors {
        write!(out, "{:>9}", f.name)?;
    }
    writeln!(
        out,
        " |{:>9}{:>9}{:>9}{:>9}{:>9}{:>9} |{:>9}",
        "X mm", "Y mm", "Z mm", "roll°", "pitch°", "yaw°", "η dB"
    )?;
    for (i, r) in e
        .runs
        .iter()
        .chain(std::iter::once(&e.confirmation))
        .enumerate()
    {
        let label = if i == e.runs.len() {
            "opt".to_string()
        } else {
            (i + 1).to_string()
        };
        write!(out, "{label:<4}")?;
        for v in &r.values {
            write!(out, "{:>9.1}", v * 1000.0)?;
        }
        match r.outcome.spans() {
            Some(s) => {
                write!(out, " |")?;
                for (k, v) in s.iter().enumerate() {
                    write!(out, "{:>9.2}", v * axis_scale(k))?;
                }
                writeln!(out, " |{}", opt(r.eta, 9, 3))?;
            }
            None => {
                let reason = match &r.outcome {
                    Outcome::Invalid(reason) => reason.as_str(),
                    Outcome::Reach { .. } => "",
                };
                writeln!(out, " | invalid design: {reason}")?;
            }
        }
    }
    writeln!(out)?;
    writeln!(
        out,
        "level effects on {response} (dB): mean over the runs at each level"
    )?;
    let levels = plan
        .factors
        .iter()
        .map(|f| f.levels.len())
        .max()
        .unwrap_or(0);
    write!(out, "{:<8}{:<22}", "factor", "key")?;
    for l in 1..=levels {
        write!(out, "{:>10}", format!("level {l}"))?;
    }
    writeln!(out, "{:>10}{:>6}", "delta", "rank")?;
    for (f, eff) in plan.factors.iter().zip(&e.effects) {
        write!(out, "{:<8}{:<22}", f.name, f.key)?;
        for l in 0..levels {
            write!(out, "{}", opt(eff.means.get(l).copied().flatten(), 10, 3))?;
        }
        writeln!(out, "{:>10.3}{:>6}", eff.delta, eff.rank)?;
    }
    writeln!(out)?;
    let optimum: Vec<String> = plan
        .factors
        .iter()
        .zip(e.optimum_levels.iter().zip(&e.optimum_values))
        .map(|(f, (l, v))| format!("{}{} ({} = {:.1} mm)", f.name, l + 1, f.key, v * 1000.0))
        .collect();
    writeln!(out, "optimum   {}", optimum.join(", "))?;
    match &e.anova {
        Some(rows) => {
            writeln!(out)?;
            writeln!(
                out,
                "ANOVA of {response}: {:<8}{:>12}{:>5}{:>12}{:>10}{:>10}",
                "source", "SS", "dof", "variance", "F", "percent"
            )?;
            for r in rows {
                writeln!(
                    out,
                    "{:<18}{:<8}{:>12.5}{:>5}{:>12.5}{}{:>9.2}%{}",
                    "",
                    r.source,
                    r.sum_of_squares,
                    r.dof,
                    r.variance,
                    opt(r.f_ratio, 10, 3),
                    r.percent,
                    if r.pooled {
                        "  (pooled into error)"
                    } else {
                        ""
                    }
                )?;
            }
        }
        None => writeln!(out, "ANOVA     not computed: some runs are invalid designs")?,
    }
    writeln!(out)?;
    writeln!(
        out,
        "predicted {response} at the optimum {:.3} dB; confirmation run {}",
        e.predicted,
        match e.confirmation.response {
            Some(v) => format!("{v:.3} dB"),
            None => "invalid design".into(),
        }
    )?;
    Ok(())
}

/// Runs `trislide design`.
///
/// # Errors
/// On a bad plan file or arguments, or when no run of a round is a valid machine.
pub fn run(args: &DesignArgs) -> Result<u8> {
    if args.rounds == 0 || args.rounds > 100 {
        bail!("--rounds: must be between 1 and 100, got {}", args.rounds);
    }
    let mut loaded = load_plan(&args.plan)?;
    if let Some(spec) = &args.response {
        let (axis, ratio) = spec.split_once(':').ok_or_else(|| {
            anyhow!("--response: expected AXIS:RATIO such as yaw:larger, got '{spec}'")
        })?;
        loaded.plan.response = parse_response(axis.trim(), ratio.trim()).map_err(|e| match e {
            trislide::Error::InvalidInput { reason, .. } => anyhow!("--response: {reason}"),
            other => anyhow!("--response: {other}"),
        })?;
    }
    let rounds = run_rounds(&loaded, args.rounds, &args.plan.display().to_string())?;
    let mut out = io::stdout().lock();
    let Some((last_plan, last)) = rounds.last() else {
        return Ok(0);
    };
    if let Some(path) = &args.plot {
        let responses: Vec<f64> = last.runs.iter().filter_map(|r| r.response).collect();
        let grand_mean = responses.iter().sum::<f64>() / responses.len().max(1) as f64;
        let figure = crate::shared::plot::MainEffects {
            title: format!(
                "Main effects on {} ({})",
                response_name(last_plan.response),
                loaded.name
            ),
            response: format!("mean of {} (dB)", response_name(last_plan.response)),
            grand_mean,
            factors: last_plan
                .factors
                .iter()
                .zip(&last.effects)
                .map(|(f, e)| {
                    let levels = f
                        .levels
                        .iter()
                        .zip(&e.means)
                        .map(|(v, m)| (format!("{:.0}", v * 1000.0), *m))
                        .collect();
                    (
                        format!("{} ({})", f.name, f.key.trim_end_matches("_mm")),
                        levels,
                    )
                })
                .collect(),
        };
        crate::shared::plot::render(path, (1200, 450), &figure)?;
    }
    let continuous = if args.optimise {
        Some(optimise(last_plan, last).map_err(|e| anyhow!("{}: {e}", args.plan.display()))?)
    } else {
        None
    };
    if args.json {
        writeln!(
            out,
            "{:#}",
            result_json(&loaded, &rounds, continuous.as_ref())
        )?;
        return Ok(0);
    }
    for (i, (p, e)) in rounds.iter().enumerate() {
        writeln!(
            out,
            "== {} round {} of {}: {} runs on {}, base {}, weights {:?}",
            loaded.name,
            i + 1,
            rounds.len(),
            p.array.runs(),
            p.array.name,
            loaded.base_name,
            p.weights
        )?;
        print_experiment(&mut out, p, e)?;
        writeln!(out)?;
    }
    if let Some(c) = &continuous {
        print_continuous(&mut out, last_plan, c)?;
    }
    Ok(0)
}

/// Runs `count` rounds of the plan's experiment, each centred on the previous round's best
/// levels; `origin` names the plan in errors.
///
/// # Errors
/// When no run of a round is a valid machine.
pub fn run_rounds(
    loaded: &PlanFile,
    count: usize,
    origin: &str,
) -> Result<Vec<(Plan, Experiment)>> {
    trislide::design::run_rounds(&loaded.plan, count)
        .map_err(|(round, e)| anyhow!("{origin}: round {round}: {e}"))
}

fn print_continuous(out: &mut impl Write, plan: &Plan, c: &ContinuousOptimum) -> Result<()> {
    writeln!(
        out,
        "== beyond Taguchi: Nelder-Mead over the factor box ({} designs, {} invalid)",
        c.evaluations, c.invalid_evaluations
    )?;
    for (f, (v, d)) in plan.factors.iter().zip(c.run.values.iter().zip(&c.shift)) {
        let (lo, hi) = f
            .levels
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        writeln!(
            out,
            "{:<8}{:<22}{:>10.2} mm   (Taguchi optimum {:+.2} mm away; box {:.0} .. {:.0} mm)",
            f.name,
            f.key,
            v * 1000.0,
            crate::shared::report::tidy(-d * 1000.0),
            lo * 1000.0,
            hi * 1000.0
        )?;
    }
    if let Some(s) = c.run.outcome.spans() {
        let parts: Vec<String> = Axis::ALL
            .iter()
            .enumerate()
            .map(|(k, a)| format!("{} {:.2}", a.name(), s[k] * axis_scale(k)))
            .collect();
        writeln!(out, "spans   {}", parts.join(", "))?;
    }
    writeln!(
        out,
        "{} {} dB, {} than the Taguchi confirmation run",
        response_name(plan.response),
        opt(c.run.response, 0, 3).trim(),
        match c.improvement {
            Some(d) => format!("{:+.3} dB better", crate::shared::report::tidy(d)),
            None => "not comparable".into(),
        }
    )?;
    Ok(())
}
