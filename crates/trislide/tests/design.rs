//! The Taguchi experiment recomputed by hand on small plans.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use trislide::arrays::OrthogonalArray;
use trislide::design::{Factor, Outcome, Plan, Response, SignalToNoise, recentre, run_experiment};
use trislide::workspace::single_axis_ranges;
use trislide::{Limits, Platform, SymmetricGeometry};

fn factor(name: &str, key: &str, levels: &[f64], column: usize) -> Factor {
    Factor {
        name: name.into(),
        key: key.into(),
        levels: levels.to_vec(),
        column,
    }
}

fn small_plan() -> Plan {
    Plan {
        array: OrthogonalArray::standard("L4").unwrap(),
        factors: vec![
            factor("A", "platform_height_mm", &[0.28, 0.32], 0),
            factor("D", "leg_stroke_mm", &[0.30, 0.36], 1),
        ],
        weights: [1.0, 1.0, 1.0, 1.0, 0.5, 2.0],
        base: SymmetricGeometry::PAPER_OPTIMUM,
        limits: Limits::default(),
        response: Response::Eta,
    }
}

fn spans_of(platform_height: f64, leg_stroke: f64) -> [f64; 6] {
    let g = SymmetricGeometry {
        platform_height,
        leg_stroke,
        ..SymmetricGeometry::PAPER_OPTIMUM
    };
    single_axis_ranges(&Platform::from_geometry("t", g, Limits::default()).unwrap()).spans()
}

/// Runs, η (eq. 46) and the level means of an L4 over two factors, by hand.
#[test]
fn eta_and_level_means_by_hand() {
    let plan = small_plan();
    let e = run_experiment(&plan).unwrap();
    // L4 columns 1 and 2: (1,1), (1,2), (2,1), (2,2).
    let designs = [(0.28, 0.30), (0.28, 0.36), (0.32, 0.30), (0.32, 0.36)];
    let spans: Vec<[f64; 6]> = designs.iter().map(|&(a, d)| spans_of(a, d)).collect();
    let mut max = [0.0f64; 6];
    for s in &spans {
        for k in 0..6 {
            max[k] = max[k].max(s[k]);
        }
    }
    let w = plan.weights;
    let eta: Vec<f64> = spans
        .iter()
        .map(|s| {
            10.0 * (0..6)
                .map(|k| w[k] * (s[k] / max[k]).powi(2))
                .sum::<f64>()
                .log10()
        })
        .collect();
    for (run, expected) in e.runs.iter().zip(&eta) {
        assert!((run.eta.unwrap() - expected).abs() < 1e-12);
    }
    assert_eq!(e.runs[1].values, vec![0.28, 0.36]);
    let a1 = (eta[0] + eta[1]) / 2.0;
    let a2 = (eta[2] + eta[3]) / 2.0;
    let d1 = (eta[0] + eta[2]) / 2.0;
    let d2 = (eta[1] + eta[3]) / 2.0;
    assert!((e.effects[0].means[0].unwrap() - a1).abs() < 1e-12);
    assert!((e.effects[0].means[1].unwrap() - a2).abs() < 1e-12);
    assert!((e.effects[1].means[0].unwrap() - d1).abs() < 1e-12);
    assert!((e.effects[1].means[1].unwrap() - d2).abs() < 1e-12);
    assert!((e.effects[1].delta - (d1 - d2).abs()).abs() < 1e-12);
    assert_eq!(e.effects[1].best, usize::from(d2 > d1));
    // A longer stroke reaches further on every axis.
    assert!(d2 > d1);
    // Prediction by the additive model and the confirmation run's real η.
    let grand = eta.iter().sum::<f64>() / 4.0;
    let a_best = a1.max(a2);
    let anova = e.anova.as_ref().unwrap();
    let mut predicted = grand;
    if !anova[0].pooled {
        predicted += a_best - grand;
    }
    if !anova[1].pooled {
        predicted += d2 - grand;
    }
    assert!((e.predicted - predicted).abs() < 1e-12);
    let best_a = if a2 > a1 { 0.32 } else { 0.28 };
    let s = spans_of(best_a, 0.36);
    let confirm = 10.0
        * (0..6)
            .map(|k| w[k] * (s[k] / max[k]).powi(2))
            .sum::<f64>()
            .log10();
    assert!((e.confirmation.eta.unwrap() - confirm).abs() < 1e-12);
}

/// The sums of squares of the factors and the error add up to the total, with and without
/// pooling.
#[test]
fn anova_sums_of_squares_add_up() {
    for plan in [small_plan(), paper_plan()] {
        let e = run_experiment(&plan).unwrap();
        let etas: Vec<f64> = e.runs.iter().map(|r| r.eta.unwrap()).collect();
        let mean = etas.iter().sum::<f64>() / etas.len() as f64;
        let total: f64 = etas.iter().map(|x| (x - mean).powi(2)).sum();
        let rows = e.anova.unwrap();
        let (error, factors) = rows.split_last().unwrap();
        let unpooled: f64 = factors
            .iter()
            .filter(|r| !r.pooled)
            .map(|r| r.sum_of_squares)
            .sum();
        assert!((unpooled + error.sum_of_squares - total).abs() < 1e-9 * total.max(1.0));
        let dof: usize = factors
            .iter()
            .filter(|r| !r.pooled)
            .map(|r| r.dof)
            .sum::<usize>()
            + error.dof;
        assert_eq!(dof, etas.len() - 1);
        let percent: f64 = factors
            .iter()
            .filter(|r| !r.pooled)
            .map(|r| r.percent)
            .sum::<f64>()
            + error.percent;
        assert!((percent - 100.0).abs() < 1e-6);
    }
}

fn paper_plan() -> Plan {
    Plan {
        array: OrthogonalArray::standard("L9").unwrap(),
        factors: vec![
            factor("A", "platform_height_mm", &[0.30, 0.35, 0.40], 0),
            factor("B", "base_height_mm", &[1.00, 1.05, 1.10], 1),
            factor("C", "home_height_mm", &[0.50, 0.55, 0.60], 2),
            factor("D", "leg_stroke_mm", &[0.27, 0.30, 0.33], 3),
        ],
        weights: [1.0; 6],
        base: SymmetricGeometry::PAPER_OPTIMUM,
        limits: Limits::default(),
        response: Response::Eta,
    }
}

/// The paper's Table 3 on the L9: saturated, so the weakest factor is pooled; A1 is the
/// mean of runs 1-3 (the paper's η_A1 = (η1 + η2 + η3)/3).
#[test]
fn paper_plan_runs_and_pools() {
    let e = run_experiment(&paper_plan()).unwrap();
    assert_eq!(e.runs.len(), 9);
    assert_eq!(e.runs[4].values, vec![0.35, 1.05, 0.60, 0.27]);
    let a1 = (e.runs[0].eta.unwrap() + e.runs[1].eta.unwrap() + e.runs[2].eta.unwrap()) / 3.0;
    assert!((e.effects[0].means[0].unwrap() - a1).abs() < 1e-12);
    let rows = e.anova.unwrap();
    assert_eq!(rows.iter().filter(|r| r.pooled).count(), 1);
    let weakest = rows[..4]
        .iter()
        .min_by(|a, b| a.sum_of_squares.total_cmp(&b.sum_of_squares))
        .unwrap();
    assert!(weakest.pooled);
    // Every η is at most 10 log10(6): no run beats the best span on every axis.
    for r in &e.runs {
        assert!(r.eta.unwrap() <= 10.0 * 6f64.log10() + 1e-12);
    }
    // Like the paper: the smallest platform and the longest stroke are best.
    assert_eq!(e.optimum_levels[0], 0);
    assert_eq!(e.optimum_levels[3], 2);
}

/// A design that cannot be built is reported with its reason; the rest still run.
#[test]
fn invalid_designs_are_reported_not_fatal() {
    let mut plan = small_plan();
    plan.factors[1] = factor("D", "leg_stroke_mm", &[0.30, 2.0], 1);
    let e = run_experiment(&plan).unwrap();
    let invalid: Vec<_> = e.runs.iter().filter(|r| r.eta.is_none()).collect();
    assert_eq!(invalid.len(), 2);
    match &invalid[0].outcome {
        Outcome::Invalid(reason) => assert!(reason.contains("leg_stroke_mm"), "{reason}"),
        Outcome::Reach { .. } => panic!("expected invalid"),
    }
    assert!(e.anova.is_none(), "unbalanced: no ANOVA");
    assert_eq!(e.effects[1].means[1], None);
    assert_eq!(e.effects[1].best, 0);
    // A plan with a factor on a missing column, or a wrong number of levels, is an error.
    let mut bad = small_plan();
    bad.factors[0].column = 7;
    assert!(run_experiment(&bad).is_err());
    let mut bad = small_plan();
    bad.factors[0].levels.push(0.4);
    assert!(run_experiment(&bad).is_err());
    let mut bad = small_plan();
    bad.factors[0].key = "colour_mm".into();
    assert!(
        run_experiment(&bad)
            .unwrap_err()
            .to_string()
            .contains("colour_mm")
    );
}

#[test]
fn rounds_recentre_on_the_best_level() {
    let plan = paper_plan();
    let e = run_experiment(&plan).unwrap();
    let next = recentre(&plan, &e);
    for (f, (old, effect)) in next.factors.iter().zip(plan.factors.iter().zip(&e.effects)) {
        let best = old.levels[effect.best];
        assert!(
            (f.levels[1] - best).abs() < 1e-12,
            "the best level is the new centre"
        );
        let spacing = old.levels[1] - old.levels[0];
        let expected = if effect.best == 1 {
            spacing / 2.0
        } else {
            spacing
        };
        assert!((f.levels[1] - f.levels[0] - expected).abs() < 1e-12);
    }
}

#[test]
fn signal_to_noise_ratios_in_closed_form() {
    let y = [2.0, 4.0];
    let larger = SignalToNoise::LargerTheBetter.of(&y);
    assert!((larger - -10.0 * ((0.25 + 0.0625) / 2.0f64).log10()).abs() < 1e-12);
    let smaller = SignalToNoise::SmallerTheBetter.of(&y);
    assert!((smaller - -10.0 * 10f64.log10()).abs() < 1e-12);
    let nominal = SignalToNoise::NominalTheBest.of(&y);
    assert!((nominal - 10.0 * (9.0f64 / 2.0).log10()).abs() < 1e-12);
    assert!(SignalToNoise::NominalTheBest.of(&[1.0]).is_nan());
    // Analysing one axis: the yaw span's larger-the-better ratio.
    let mut plan = small_plan();
    plan.response = Response::Axis {
        axis: 5,
        ratio: SignalToNoise::LargerTheBetter,
    };
    let e = run_experiment(&plan).unwrap();
    let s = spans_of(0.28, 0.30);
    let half = s[5].to_degrees() / 2.0; // yaw is symmetric: plus = minus = span / 2, in degrees
    assert!((e.runs[0].response.unwrap() - 20.0 * half.log10()).abs() < 1e-9);
}

/// The continuous optimum is a valid design inside the factor box, never worse than the
/// Taguchi optimum it starts from, and its reported η is the η of its own spans.
#[test]
fn continuous_optimum_beats_or_matches_taguchi() {
    for plan in [
        small_plan(),
        recentre(&paper_plan(), &run_experiment(&paper_plan()).unwrap()),
    ] {
        let e = run_experiment(&plan).unwrap();
        let c = trislide::design::optimise(&plan, &e).unwrap();
        assert!(c.improvement.unwrap() >= -1e-12, "{:?}", c.improvement);
        for (f, v) in plan.factors.iter().zip(&c.run.values) {
            let lo = f.levels.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = f.levels.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert!(*v >= lo - 1e-12 && *v <= hi + 1e-12);
        }
        let s = c.run.outcome.spans().unwrap();
        let again = trislide::design::eta(&s, &e.span_max, &plan.weights);
        assert!((again - c.run.eta.unwrap()).abs() < 1e-12);
        assert!(c.evaluations > 10);
    }
}
