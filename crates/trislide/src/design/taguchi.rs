//! Optimal design by a Taguchi matrix experiment (SPEC.md "Optimal design"; the paper's
//! Section V, eq. 46): runs, spans, η, level effects, ANOVA, the predicted optimum and its
//! confirmation, and rounds that re-centre the levels.

use rayon::prelude::*;

use crate::design::arrays::OrthogonalArray;
use crate::design::workspace::single_axis_ranges;
use crate::error::{Error, Result};
use crate::geometry::{Limits, Platform, SymmetricGeometry};
use crate::math::Real;

/// A control factor: a geometry key and its levels.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    /// The factor's name in reports (`A`, `rho`, ...).
    pub name: String,
    /// The geometry key it sets (a key of [`SymmetricGeometry::KEYS`], such as
    /// `platform_height_mm`).
    pub key: String,
    /// Its levels, metres (the key's millimetres converted).
    pub levels: Vec<Real>,
    /// The array column it is assigned to (0-based).
    pub column: usize,
}

/// A matrix experiment over geometry factors.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The orthogonal array.
    pub array: OrthogonalArray,
    /// The factors, each on its own column.
    pub factors: Vec<Factor>,
    /// The weights `w_X .. w_ψ` of eq. 46, in pose order.
    pub weights: [Real; 6],
    /// The base machine: the values of every key no factor varies.
    pub base: SymmetricGeometry,
    /// The optional limits every design is checked with.
    pub limits: Limits,
    /// What the analysis maximises.
    pub response: Response,
}

/// How a design fared.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The single-axis extents (metres for X, Y, Z; radians for the angles), in pose order:
    /// positive and negative (as magnitudes).
    Reach {
        /// Extent in the positive direction of each axis.
        plus: [Real; 6],
        /// Extent in the negative direction of each axis, as a magnitude.
        minus: [Real; 6],
    },
    /// The design is not a valid machine (it does not fit, or cannot reach home): why.
    Invalid(String),
}

impl Outcome {
    /// The six spans `plus + minus`, if the design is valid.
    #[must_use]
    pub fn spans(&self) -> Option<[Real; 6]> {
        match self {
            Self::Reach { plus, minus } => Some(std::array::from_fn(|k| plus[k] + minus[k])),
            Self::Invalid(_) => None,
        }
    }
}

/// What the experiment maximises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Response {
    /// η of eq. 46 (the paper's choice).
    #[default]
    Eta,
    /// A standard S/N ratio of one axis, its two extents (plus and minus, in millimetres or
    /// degrees) being the observations of a run.
    Axis {
        /// Pose index of the axis (0 = X .. 5 = yaw).
        axis: usize,
        /// Which ratio.
        ratio: SignalToNoise,
    },
}

/// One run of the experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The level (0-based) of each factor, in factor order.
    pub levels: Vec<usize>,
    /// The value of each factor (metres), in factor order.
    pub values: Vec<Real>,
    /// Its spans, or why it is invalid.
    pub outcome: Outcome,
    /// η by eq. 46 (dB); `None` for an invalid design.
    pub eta: Option<Real>,
    /// The response analysed (η, or the chosen S/N ratio, dB); `None` for an invalid design.
    pub response: Option<Real>,
}

/// One factor's effect: mean response (η) per level (paper Table 4), the range between the best and
/// worst level (delta), its rank by delta (1 = strongest) and its best level.
#[derive(Debug, Clone, PartialEq)]
pub struct Effect {
    /// Mean η of the valid runs at each level; `None` where no run at that level is valid.
    pub means: Vec<Option<Real>>,
    /// Largest minus smallest level mean.
    pub delta: Real,
    /// Rank by delta, 1 for the largest.
    pub rank: usize,
    /// The level (0-based) with the largest mean η.
    pub best: usize,
}

/// One line of the analysis of variance of η.
#[derive(Debug, Clone, PartialEq)]
pub struct AnovaRow {
    /// The factor's name, or `error`.
    pub source: String,
    /// Sum of squares (dB²).
    pub sum_of_squares: Real,
    /// Degrees of freedom.
    pub dof: usize,
    /// Variance `SS / dof`.
    pub variance: Real,
    /// `F = V / V_error`, when the error has degrees of freedom and variance.
    pub f_ratio: Option<Real>,
    /// Percent contribution `SS / SS_total × 100`.
    pub percent: Real,
    /// Whether the factor was pooled into the error.
    pub pooled: bool,
}

/// The whole result of one matrix experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The runs, in array order.
    pub runs: Vec<Run>,
    /// The largest span of each axis over the valid runs (`s_k,max` of eq. 46).
    pub span_max: [Real; 6],
    /// Each factor's effect, in factor order.
    pub effects: Vec<Effect>,
    /// The analysis of variance, one row per factor then `error`; `None` when some run is
    /// invalid (the experiment is then unbalanced).
    pub anova: Option<Vec<AnovaRow>>,
    /// The optimum: each factor at its best level (0-based levels).
    pub optimum_levels: Vec<usize>,
    /// The optimum's factor values, metres.
    pub optimum_values: Vec<Real>,
    /// The response (η by default) predicted at the optimum by the additive model: the grand
    /// mean plus each unpooled factor's best-level mean minus the grand mean.
    pub predicted: Real,
    /// The confirmation run of the optimum, its η normalised by this experiment's
    /// `span_max`.
    pub confirmation: Run,
}

/// η of one run by paper eq. 46: `10 log10(Σ w_k (s_k / s_k,max)²)`. An axis whose largest
/// span is zero contributes nothing.
#[must_use]
pub fn eta(spans: &[Real; 6], span_max: &[Real; 6], weights: &[Real; 6]) -> Real {
    let sum: Real = (0..6)
        .filter(|&k| span_max[k] > 0.0)
        .map(|k| weights[k] * (spans[k] / span_max[k]).powi(2))
        .sum();
    10.0 * sum.log10()
}

/// The three standard signal-to-noise ratios (dB) of a set of observations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalToNoise {
    /// Larger the better: `-10 log10(mean(1/y²))`.
    LargerTheBetter,
    /// Smaller the better: `-10 log10(mean(y²))`.
    SmallerTheBetter,
    /// Nominal the best: `10 log10(ȳ² / s²)` with the sample variance `s²`.
    NominalTheBest,
}

impl SignalToNoise {
    /// The ratio of `samples` (infinite for nominal-the-best samples without spread; NaN
    /// for fewer than two samples there, or none at all).
    #[must_use]
    pub fn of(self, samples: &[Real]) -> Real {
        let n = samples.len() as Real;
        if samples.is_empty() {
            return Real::NAN;
        }
        match self {
            Self::LargerTheBetter => {
                -10.0 * (samples.iter().map(|y| 1.0 / (y * y)).sum::<Real>() / n).log10()
            }
            Self::SmallerTheBetter => {
                -10.0 * (samples.iter().map(|y| y * y).sum::<Real>() / n).log10()
            }
            Self::NominalTheBest => {
                if samples.len() < 2 {
                    return Real::NAN;
                }
                let mean = samples.iter().sum::<Real>() / n;
                let var = samples.iter().map(|y| (y - mean).powi(2)).sum::<Real>() / (n - 1.0);
                10.0 * (mean * mean / var).log10()
            }
        }
    }
}

/// The machine of one design point, or why it is not valid.
fn design_platform(plan: &Plan, values: &[Real]) -> std::result::Result<Platform, String> {
    let mut g = plan.base;
    for (factor, value) in plan.factors.iter().zip(values) {
        g.set(&factor.key, *value);
    }
    Platform::from_geometry("design", g, plan.limits).map_err(|e| e.to_string())
}

fn evaluate(plan: &Plan, values: &[Real]) -> Outcome {
    match design_platform(plan, values) {
        Ok(p) => {
            let r = single_axis_ranges(&p);
            Outcome::Reach {
                plus: r.axes.each_ref().map(|a| a.plus.extent),
                minus: r.axes.each_ref().map(|a| a.minus.extent),
            }
        }
        Err(reason) => Outcome::Invalid(reason),
    }
}

/// Checks a plan: known keys, each factor on its own existing column with as many levels as
/// the column has, finite positive levels and weights.
///
/// # Errors
/// [`Error::InvalidInput`] naming the factor and what is wrong.
pub fn validate_plan(plan: &Plan) -> Result<()> {
    let bad = |what: String, reason: String| Err(Error::InvalidInput { what, reason });
    if plan.factors.is_empty() {
        return bad("plan.factors".into(), "the plan has no factor".into());
    }
    let mut used = vec![false; plan.array.columns()];
    for f in &plan.factors {
        let what = format!("factor {}", f.name);
        if !SymmetricGeometry::KEYS.contains(&f.key.as_str()) {
            return bad(
                what,
                format!(
                    "unknown key '{}' (expected one of {})",
                    f.key,
                    SymmetricGeometry::KEYS.join(", ")
                ),
            );
        }
        if f.column >= plan.array.columns() {
            return bad(
                what,
                format!(
                    "column {} does not exist: {} has {} columns",
                    f.column + 1,
                    plan.array.name,
                    plan.array.columns()
                ),
            );
        }
        if std::mem::replace(&mut used[f.column], true) {
            return bad(what, format!("column {} is already taken", f.column + 1));
        }
        let levels = plan.array.levels[f.column];
        if f.levels.len() != levels {
            return bad(
                what,
                format!(
                    "has {} levels but column {} of {} has {levels}",
                    f.levels.len(),
                    f.column + 1,
                    plan.array.name
                ),
            );
        }
        if let Some(v) = f.levels.iter().find(|v| !v.is_finite()) {
            return bad(what, format!("level {v} is not a finite number"));
        }
    }
    if plan.weights.iter().any(|w| !w.is_finite() || *w < 0.0) {
        return bad(
            "plan.weights".into(),
            "every weight must be a finite number >= 0".into(),
        );
    }
    if plan.weights.iter().all(|w| *w == 0.0) {
        return bad(
            "plan.weights".into(),
            "at least one weight must be positive".into(),
        );
    }
    Ok(())
}

/// Runs the matrix experiment of `plan` (the runs in parallel) and analyses it.
///
/// # Errors
/// [`Error::InvalidInput`] for an invalid plan (see [`validate_plan`]), or when no run is a
/// valid machine.
pub fn run_experiment(plan: &Plan) -> Result<Experiment> {
    validate_plan(plan)?;
    let level_rows: Vec<Vec<usize>> = plan
        .array
        .rows
        .iter()
        .map(|row| plan.factors.iter().map(|f| row[f.column]).collect())
        .collect();
    let outcomes: Vec<(Vec<usize>, Vec<Real>, Outcome)> = level_rows
        .into_par_iter()
        .map(|levels| {
            let values: Vec<Real> = plan
                .factors
                .iter()
                .zip(&levels)
                .map(|(f, &l)| f.levels[l])
                .collect();
            let outcome = evaluate(plan, &values);
            (levels, values, outcome)
        })
        .collect();
    let mut span_max: [Real; 6] = [0.0; 6];
    for (_, _, outcome) in &outcomes {
        if let Some(s) = outcome.spans() {
            for k in 0..6 {
                span_max[k] = span_max[k].max(s[k]);
            }
        }
    }
    if outcomes.iter().all(|(_, _, o)| o.spans().is_none()) {
        return Err(Error::InvalidInput {
            what: "plan".into(),
            reason: "no run of the experiment is a valid machine".into(),
        });
    }
    let runs: Vec<Run> = outcomes
        .into_iter()
        .map(|(levels, values, outcome)| make_run(plan, levels, values, outcome, &span_max))
        .collect();
    let responses: Vec<Option<Real>> = runs.iter().map(|r| r.response).collect();
    analyse(plan, runs, &responses, span_max)
}

fn make_run(
    plan: &Plan,
    levels: Vec<usize>,
    values: Vec<Real>,
    outcome: Outcome,
    span_max: &[Real; 6],
) -> Run {
    let eta = outcome.spans().map(|s| eta(&s, span_max, &plan.weights));
    let response = match (&outcome, plan.response) {
        (_, Response::Eta) => eta,
        (Outcome::Reach { plus, minus }, Response::Axis { axis, ratio }) => {
            // Observed in the units people read: millimetres or degrees.
            let unit = if axis >= 3 { 1f64.to_degrees() } else { 1000.0 };
            Some(ratio.of(&[plus[axis] * unit, minus[axis] * unit]))
        }
        (Outcome::Invalid(_), _) => None,
    };
    Run {
        levels,
        values,
        outcome,
        eta,
        response,
    }
}

/// Level effects, ANOVA, optimum and confirmation of an experiment whose run responses are
/// `responses` (η, or another S/N ratio), larger being better.
fn analyse(
    plan: &Plan,
    runs: Vec<Run>,
    responses: &[Option<Real>],
    span_max: [Real; 6],
) -> Result<Experiment> {
    let mut effects: Vec<Effect> = plan
        .factors
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            let means: Vec<Option<Real>> = (0..f.levels.len())
                .map(|level| {
                    let at: Vec<Real> = runs
                        .iter()
                        .zip(responses)
                        .filter(|(r, _)| r.levels[fi] == level)
                        .filter_map(|(_, e)| *e)
                        .collect();
                    (!at.is_empty()).then(|| at.iter().sum::<Real>() / at.len() as Real)
                })
                .collect();
            let known: Vec<Real> = means.iter().flatten().copied().collect();
            let best = means
                .iter()
                .enumerate()
                .filter_map(|(l, m)| m.map(|m| (l, m)))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(0, |(l, _)| l);
            let delta = known.iter().copied().fold(Real::NEG_INFINITY, Real::max)
                - known.iter().copied().fold(Real::INFINITY, Real::min);
            Effect {
                means,
                delta: if delta.is_finite() { delta } else { 0.0 },
                rank: 0,
                best,
            }
        })
        .collect();
    let mut order: Vec<usize> = (0..effects.len()).collect();
    order.sort_by(|&a, &b| effects[b].delta.total_cmp(&effects[a].delta));
    for (rank, &i) in order.iter().enumerate() {
        effects[i].rank = rank + 1;
    }
    let valid: Vec<Real> = responses.iter().flatten().copied().collect();
    let grand = valid.iter().sum::<Real>() / valid.len() as Real;
    let anova = if valid.len() == runs.len() {
        Some(anova(plan, &effects, responses, grand))
    } else {
        None
    };
    let pooled = |i: usize| {
        anova
            .as_ref()
            .is_some_and(|rows| rows.get(i).is_some_and(|r| r.pooled))
    };
    let optimum_levels: Vec<usize> = effects.iter().map(|e| e.best).collect();
    let optimum_values: Vec<Real> = plan
        .factors
        .iter()
        .zip(&optimum_levels)
        .map(|(f, &l)| f.levels[l])
        .collect();
    let predicted = grand
        + effects
            .iter()
            .enumerate()
            .filter(|(i, _)| !pooled(*i))
            .filter_map(|(_, e)| e.means[e.best].map(|m| m - grand))
            .sum::<Real>();
    let outcome = evaluate(plan, &optimum_values);
    let confirmation = make_run(
        plan,
        optimum_levels.clone(),
        optimum_values.clone(),
        outcome,
        &span_max,
    );
    Ok(Experiment {
        runs,
        span_max,
        effects,
        anova,
        optimum_levels,
        optimum_values,
        predicted,
        confirmation,
    })
}

/// ANOVA of the responses: `SS_f = Σ_levels n_l (m_l - m)²`, `SS_T = Σ (η_i - m)²`; the
/// error takes what the factors leave. When the array is saturated (no degrees of freedom
/// left for the error), the factor with the smallest sum of squares is pooled into it.
fn anova(
    plan: &Plan,
    effects: &[Effect],
    responses: &[Option<Real>],
    grand: Real,
) -> Vec<AnovaRow> {
    let n = responses.len();
    let total: Real = responses
        .iter()
        .flatten()
        .map(|e| (e - grand).powi(2))
        .sum();
    let mut rows: Vec<AnovaRow> = plan
        .factors
        .iter()
        .zip(effects)
        .map(|(f, e)| {
            let per_level = n as Real / f.levels.len() as Real;
            let ss = e
                .means
                .iter()
                .flatten()
                .map(|m| per_level * (m - grand).powi(2))
                .sum::<Real>();
            AnovaRow {
                source: f.name.clone(),
                sum_of_squares: ss,
                dof: f.levels.len() - 1,
                variance: 0.0,
                f_ratio: None,
                percent: 0.0,
                pooled: false,
            }
        })
        .collect();
    let factor_dof: usize = rows.iter().map(|r| r.dof).sum();
    let mut error_dof = (n - 1).saturating_sub(factor_dof);
    let mut error_ss = (total - rows.iter().map(|r| r.sum_of_squares).sum::<Real>()).max(0.0);
    if error_dof == 0
        && rows.len() > 1
        && let Some(weakest) = (0..rows.len())
            .min_by(|&a, &b| rows[a].sum_of_squares.total_cmp(&rows[b].sum_of_squares))
    {
        rows[weakest].pooled = true;
        error_dof += rows[weakest].dof;
        error_ss += rows[weakest].sum_of_squares;
    }
    let error_variance = if error_dof > 0 {
        error_ss / error_dof as Real
    } else {
        0.0
    };
    for r in &mut rows {
        r.variance = r.sum_of_squares / r.dof.max(1) as Real;
        r.percent = if total > 0.0 {
            100.0 * r.sum_of_squares / total
        } else {
            0.0
        };
        r.f_ratio = (!r.pooled && error_variance > 0.0).then(|| r.variance / error_variance);
    }
    rows.push(AnovaRow {
        source: "error".into(),
        sum_of_squares: error_ss,
        dof: error_dof,
        variance: error_variance,
        f_ratio: None,
        percent: if total > 0.0 {
            100.0 * error_ss / total
        } else {
            0.0
        },
        pooled: false,
    });
    rows
}

/// The plan of the next round: each factor's levels re-centred on its best level.
///
/// Rule: with `n` levels at mean spacing `Δ` (last minus first over `n - 1`), the new
/// levels are `best + (j - (n-1)/2) Δ'` for `j = 0 .. n-1`, where `Δ' = Δ` when the best level
/// was an end level (the search moves on) and `Δ' = Δ/2` when it was an inner level (the
/// search closes in). Levels that make an invalid machine are kept and reported as invalid
/// runs.
#[must_use]
pub fn recentre(plan: &Plan, experiment: &Experiment) -> Plan {
    let mut next = plan.clone();
    for (f, e) in next.factors.iter_mut().zip(&experiment.effects) {
        let n = f.levels.len();
        if n < 2 {
            continue;
        }
        let spacing = (f.levels[n - 1] - f.levels[0]) / (n - 1) as Real;
        let best = f.levels[e.best];
        let inner = e.best > 0 && e.best < n - 1;
        let step = if inner { spacing / 2.0 } else { spacing };
        let centre = (n - 1) as Real / 2.0;
        f.levels = (0..n).map(|j| best + (j as Real - centre) * step).collect();
    }
    next
}

/// `count` rounds of the plan's experiment, each on the plan [`recentre`]d on the previous
/// round's best levels: the plan and the experiment of every round.
///
/// # Errors
/// The round (from 1) that failed, and why (no run of it is a valid machine).
pub fn run_rounds(
    plan: &Plan,
    count: usize,
) -> core::result::Result<Vec<(Plan, Experiment)>, (usize, Error)> {
    let mut plan = plan.clone();
    let mut rounds = Vec::with_capacity(count);
    for round in 1..=count {
        let experiment = run_experiment(&plan).map_err(|e| (round, e))?;
        let next = recentre(&plan, &experiment);
        rounds.push((plan, experiment));
        plan = next;
    }
    Ok(rounds)
}

/// The best design found by a continuous optimiser over the factor box.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousOptimum {
    /// The run at the optimum (its `values` are the factor values, metres; `levels` is empty).
    pub run: Run,
    /// The response at the optimum minus the Taguchi confirmation run's (dB).
    pub improvement: Option<Real>,
    /// Each factor's optimum minus its Taguchi optimum, metres.
    pub shift: Vec<Real>,
    /// Designs evaluated.
    pub evaluations: usize,
    /// Of those, designs that were not valid machines (steered away from by a penalty).
    pub invalid_evaluations: usize,
}

struct DesignCost<'a> {
    plan: &'a Plan,
    span_max: [Real; 6],
    lower: Vec<Real>,
    upper: Vec<Real>,
    evaluations: &'a std::sync::atomic::AtomicUsize,
    invalid: &'a std::sync::atomic::AtomicUsize,
}

impl DesignCost<'_> {
    /// The design point inside the box nearest `x`, and how far outside `x` is (in units of
    /// each factor's range, squared).
    fn project(&self, x: &[Real]) -> (Vec<Real>, Real) {
        let mut outside = 0.0;
        let inside = x
            .iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(&v, (&lo, &hi))| {
                let c = v.clamp(lo, hi);
                let range = (hi - lo).max(1e-12);
                outside += ((v - c) / range).powi(2);
                c
            })
            .collect();
        (inside, outside)
    }
}

impl argmin::core::CostFunction for DesignCost<'_> {
    type Param = Vec<Real>;
    type Output = Real;

    /// Minus the response of the design (clamped into the box, plus a penalty outside it);
    /// an invalid machine costs 1000.
    fn cost(&self, x: &Self::Param) -> std::result::Result<Real, argmin::core::Error> {
        use std::sync::atomic::Ordering::Relaxed;
        self.evaluations.fetch_add(1, Relaxed);
        let (inside, outside) = self.project(x);
        let run = make_run(
            self.plan,
            Vec::new(),
            inside.clone(),
            evaluate(self.plan, &inside),
            &self.span_max,
        );
        let penalty = 100.0 * outside;
        Ok(match run.response {
            Some(r) if r.is_finite() => -r + penalty,
            _ => {
                self.invalid.fetch_add(1, Relaxed);
                1000.0 + penalty
            }
        })
    }
}

/// Beyond Taguchi: maximises the plan's response (η with the experiment's normalisation
/// `span_max`, or its S/N ratio) continuously over the box spanned by each factor's lowest
/// and highest level, with argmin's Nelder-Mead simplex, started from the Taguchi optimum
/// and from the box centre; the better result is kept. Invalid designs are counted and
/// steered away from by a penalty, never returned.
///
/// # Errors
/// [`Error::InvalidInput`] when the optimiser fails or finds no valid design.
pub fn optimise(plan: &Plan, experiment: &Experiment) -> Result<ContinuousOptimum> {
    use argmin::core::{Executor, State};
    use argmin::solver::neldermead::NelderMead;
    let lower: Vec<Real> = plan
        .factors
        .iter()
        .map(|f| f.levels.iter().copied().fold(Real::INFINITY, Real::min))
        .collect();
    let upper: Vec<Real> = plan
        .factors
        .iter()
        .map(|f| f.levels.iter().copied().fold(Real::NEG_INFINITY, Real::max))
        .collect();
    let fail = |reason: String| Error::InvalidInput {
        what: "continuous optimisation".into(),
        reason,
    };
    let mut best: Option<(Vec<Real>, Real)> = None;
    let centre: Vec<Real> = lower
        .iter()
        .zip(&upper)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    let evaluated = std::sync::atomic::AtomicUsize::new(0);
    let rejected = std::sync::atomic::AtomicUsize::new(0);
    let cost_of = || DesignCost {
        plan,
        span_max: experiment.span_max,
        lower: lower.clone(),
        upper: upper.clone(),
        evaluations: &evaluated,
        invalid: &rejected,
    };
    for start in [experiment.optimum_values.clone(), centre] {
        let cost = cost_of();
        // A simplex of the start and one step of 15 % of each factor's range inwards.
        let mut simplex = vec![start.clone()];
        for k in 0..start.len() {
            let mut p = start.clone();
            let step = 0.15 * (upper[k] - lower[k]);
            p[k] += if p[k] + step <= upper[k] { step } else { -step };
            simplex.push(p);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-9)
            .map_err(|e| fail(e.to_string()))?;
        let result = Executor::new(cost, solver)
            .configure(|s| s.max_iters(400))
            .run()
            .map_err(|e| fail(e.to_string()))?;
        let state = result.state();
        if let Some(param) = state.get_best_param() {
            let value = state.get_best_cost();
            let (inside, _) = cost_of().project(param);
            if best.as_ref().is_none_or(|(_, b)| value < *b) {
                best = Some((inside, value));
            }
        }
    }
    let evaluations = evaluated.into_inner();
    let invalid = rejected.into_inner();
    let (values, _) = best.ok_or_else(|| fail("no result".into()))?;
    let run = make_run(
        plan,
        Vec::new(),
        values.clone(),
        evaluate(plan, &values),
        &experiment.span_max,
    );
    if run.response.is_none() {
        return Err(fail("no valid design found in the factor box".into()));
    }
    let improvement = match (run.response, experiment.confirmation.response) {
        (Some(a), Some(b)) => Some(a - b),
        _ => None,
    };
    let shift = values
        .iter()
        .zip(&experiment.optimum_values)
        .map(|(a, b)| a - b)
        .collect();
    Ok(ContinuousOptimum {
        run,
        improvement,
        shift,
        evaluations,
        invalid_evaluations: invalid,
    })
}
