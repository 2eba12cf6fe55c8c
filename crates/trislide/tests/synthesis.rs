//! Design synthesis: every reported design meets every requirement (checked again here by the
//! full IK, the Jacobian's singular values and the virtual-power dynamics), no reported design
//! dominates another, the paper's optimum is matched or beaten where it is feasible, and a
//! two-variable front known in closed form is found.

use trislide::description::synthesis_spec::read_spec;
use trislide::design::synthesis::{Design, Spec, SynthesisOptions, evaluate, synthesize};
use trislide::dynamics::inverse::inverse_dynamics_virtual_work;
use trislide::{Platform, SymmetricGeometry};

fn spec(text: &str) -> (Spec, SynthesisOptions) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans");
    let file = read_spec(text, "test spec", Some(&dir), "test").expect("a valid spec");
    (file.spec, file.options)
}

/// Whether `a` is at least as good as `b` in every objective and better in one.
fn dominates(spec: &Spec, a: &Design, b: &Design) -> bool {
    let better = |k: usize, strict: bool| {
        let (x, y) = (a.objectives[k], b.objectives[k]);
        let (x, y) = if spec.objectives[k].maximise {
            (-x, -y)
        } else {
            (x, y)
        };
        if strict { x < y } else { x <= y }
    };
    let m = spec.objectives.len();
    (0..m).all(|k| better(k, false)) && (0..m).any(|k| better(k, true))
}

/// The machine of a design, built here from its values.
fn platform_of(spec: &Spec, d: &Design) -> Platform {
    let mut g = spec.geometry;
    for (v, value) in spec.variables.iter().zip(&d.values) {
        assert!(
            *value >= v.lower - 1e-12 && *value <= v.upper + 1e-12,
            "{} = {value} outside its bounds",
            v.key
        );
        g.set(&v.key, *value);
    }
    Platform::from_geometry("check", g, *spec.base.platform.limits()).expect("a valid machine")
}

/// The least inverse condition number of the scaled Jacobian over `poses`, from its singular
/// values.
fn least_inverse_condition(platform: &Platform, poses: &[trislide::Pose]) -> f64 {
    poses
        .iter()
        .map(|pose| {
            let j = trislide::jacobian(platform, pose).expect("a Jacobian");
            let scaled = trislide::jacobian::scaled_jacobian(platform, &j);
            let s = scaled.svd(false, false).singular_values;
            s.min() / s.max()
        })
        .fold(f64::INFINITY, f64::min)
}

const DRIVING: &str = r#"
base = "paper-optimum"
seed = 3
population = 40
generations = 25
[variables]
platform_height_mm = [200, 450]
base_height_mm = [700, 1400]
home_height_mm = [400, 700]
leg_stroke_mm = [150, 400]
slide_range_mm = [150, 350]
[requirements]
box = { x_mm = [-60, 60], y_mm = [-60, 60], z_mm = [-50, 50], roll_deg = [-6, 6], pitch_deg = [-6, 6], yaw_deg = [-10, 10], points = 2 }
poses = [[0, 0, 80, 0, 0, 0]]
min_inverse_condition = 0.3
motion_file = "../motions/heave-and-roll.toml"
[objectives]
minimise = ["base_height_mm", "leg_stroke_mm", "peak_leg_force_N"]
maximise = ["min_inverse_condition"]
"#;

#[test]
fn every_reported_design_meets_every_requirement_and_none_dominates_another() {
    let (spec, options) = spec(DRIVING);
    let front = synthesize(&spec, &options, &|_| {}).unwrap();
    eprintln!(
        "{} designs from {} evaluations",
        front.designs.len(),
        front.evaluations
    );
    assert!(front.designs.len() >= 5, "{}", front.designs.len());
    let motion = spec.requirements.motion.as_ref().unwrap();
    let model = spec.base.dynamics.as_ref().unwrap();
    let ratings = spec.base.ratings;
    for d in &front.designs {
        assert!(d.is_feasible() && d.misses.is_empty(), "{d:?}");
        let platform = platform_of(&spec, d);
        // Reach with the full IK.
        for pose in &spec.requirements.poses {
            let ik = trislide::inverse_kinematics(&platform, pose).unwrap();
            assert!(ik.is_reachable(), "{pose:?} unreachable on {:?}", d.values);
        }
        // Dexterity from the singular values.
        let ic = least_inverse_condition(&platform, &spec.requirements.poses);
        assert!(ic >= 0.3 - 1e-12, "{ic}");
        assert!(
            (ic - d.objectives[3]).abs() < 1e-9,
            "{ic} vs {}",
            d.objectives[3]
        );
        // The motion by the virtual-power formulation: forces within the ratings, and the
        // peak leg force the objective reports.
        let mut peak_leg: f64 = 0.0;
        let mut peak_slide: f64 = 0.0;
        for s in motion {
            let id = inverse_dynamics_virtual_work(&platform, model, &s.state()).unwrap();
            for (k, f) in id.iter().enumerate() {
                if k < 3 {
                    peak_slide = peak_slide.max(f.abs());
                } else {
                    peak_leg = peak_leg.max(f.abs());
                }
            }
        }
        assert!(peak_leg <= ratings.leg.peak_force && peak_slide <= ratings.slide.peak_force);
        assert!(
            (peak_leg - d.objectives[2]).abs() < 1e-6 * peak_leg,
            "{peak_leg} vs {}",
            d.objectives[2]
        );
        assert!(!d.binding.is_empty());
    }
    for a in &front.designs {
        for b in &front.designs {
            assert!(!dominates(&spec, a, b), "{a:?} dominates {b:?}");
        }
    }
    // The same seed gives the same front.
    let again = synthesize(&spec, &options, &|_| {}).unwrap();
    assert_eq!(again.designs, front.designs);
}

#[test]
fn the_front_matches_or_beats_the_paper_optimum_where_it_is_feasible() {
    let (spec, options) = spec(
        r#"
base = "paper-round3"
population = 40
generations = 20
[variables]
platform_height_mm = [200, 450]
base_height_mm = [900, 1300]
leg_stroke_mm = [250, 450]
slide_range_mm = [200, 320]
[requirements]
box = { x_mm = [-80, 80], z_mm = [-60, 60], roll_deg = [-8, 8], pitch_deg = [-8, 8], points = 3 }
[objectives]
minimise = ["base_height_mm", "leg_stroke_mm", "footprint_mm"]
maximise = ["platform_height_mm"]
"#,
    );
    let values: Vec<f64> = spec
        .variables
        .iter()
        .map(|v| SymmetricGeometry::PAPER_OPTIMUM.get(&v.key).unwrap())
        .collect();
    let paper = evaluate(&spec, &values);
    assert!(paper.is_feasible(), "{:?}", paper.misses);
    let front = synthesize(&spec, &options, &|_| {}).unwrap();
    let matched = front.designs.iter().any(|d| {
        (0..spec.objectives.len()).all(|k| {
            let (x, y) = (d.objectives[k], paper.objectives[k]);
            if spec.objectives[k].maximise {
                x >= y - 1e-9
            } else {
                x <= y + 1e-9
            }
        })
    });
    assert!(
        matched,
        "nothing on the front is as good as {:?}",
        paper.objectives
    );
    // The footprint is the slideways' reach: r_s and half the travel, in quadrature.
    let d = &front.designs[0];
    let g = spec.geometry_of(&d.values);
    let want = (g.slideway_radius().hypot(g.slide_range / 2.0)) * 1000.0;
    assert!(
        (d.objectives[2] - want).abs() < 1e-6,
        "{} vs {want}",
        d.objectives[2]
    );
}

/// Pure heave of ±h: the leg at the top of the heave must stay within half the stroke of its
/// home length, so the least stroke at home height Z is
/// `L(Z) = 2 (sqrt(d² + (Z + h)²) - sqrt(d² + Z²))` with `d = r_s - r_p` the joints' radial
/// offset: minimising the stroke while maximising the home height traces that curve.
#[test]
fn a_two_variable_front_known_in_closed_form_is_found() {
    let (spec, options) = spec(
        r#"
base = "paper-optimum"
population = 40
generations = 200
[variables]
home_height_mm = [400, 700]
leg_stroke_mm = [100, 400]
[requirements]
box = { z_mm = [-100, 100], points = 3 }
[objectives]
minimise = ["leg_stroke_mm"]
maximise = ["home_height_mm"]
"#,
    );
    let front = synthesize(&spec, &options, &|_| {}).unwrap();
    let g = SymmetricGeometry::PAPER_OPTIMUM;
    let d = (g.slideway_radius() - g.platform_radius()) * 1000.0;
    let h = 100.0;
    let least = |z: f64| 2.0 * ((d * d + (z + h) * (z + h)).sqrt() - (d * d + z * z).sqrt());
    let (mut lo, mut hi, mut gap) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for design in &front.designs {
        let (stroke, z) = (design.objectives[0], design.objectives[1]);
        assert!(
            stroke >= least(z) - 1e-6,
            "infeasible? {stroke} < {}",
            least(z)
        );
        assert!(
            stroke - least(z) < 0.5,
            "stroke {stroke} mm at Z {z} mm, the least is {}",
            least(z)
        );
        lo = lo.min(z);
        hi = hi.max(z);
        gap = gap.max(stroke - least(z));
    }
    eprintln!(
        "{} designs, Z from {lo} to {hi}, at most {gap} mm above the least stroke",
        front.designs.len()
    );
    assert!(front.designs.len() >= 15);
    assert!(lo < 420.0 && hi > 690.0, "Z from {lo} to {hi}");
}

#[test]
fn an_infeasible_spec_says_which_requirement_no_design_meets() {
    let (spec, options) = spec(
        r#"
base = "paper-optimum"
population = 16
generations = 4
[variables]
leg_stroke_mm = [100, 150]
[requirements]
box = { z_mm = [-200, 200], points = 3 }
[objectives]
minimise = ["leg_stroke_mm"]
"#,
    );
    let front = synthesize(&spec, &options, &|_| {}).unwrap();
    assert!(front.designs.is_empty());
    let best = front.best_infeasible.unwrap();
    assert!(
        best.misses
            .iter()
            .any(|m| m.starts_with("reach: 2 of 3 required poses")),
        "{:?}",
        best.misses
    );
    // The closest came at the top of the stroke range.
    assert!((best.values[0] - 0.150).abs() < 0.01, "{:?}", best.values);
}

#[test]
fn bad_specs_are_errors_that_name_the_key() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plans");
    let error = |text: &str| {
        read_spec(text, "bad.toml", Some(&dir), "bad")
            .unwrap_err()
            .to_string()
    };
    let base =
        "[variables]\nleg_stroke_mm = [100, 300]\n[objectives]\nminimise = [\"leg_stroke_mm\"]\n";
    let e = error(&base.replace("leg_stroke_mm = [100", "leg_strok_mm = [100"));
    assert!(
        e.contains("bad.toml") && e.contains("variables.leg_strok_mm"),
        "{e}"
    );
    let e = error(&base.replace("[100, 300]", "[300, 100]"));
    assert!(e.contains("positive and increasing"), "{e}");
    let e = error(&base.replace("minimise = [\"leg_stroke_mm\"]", "minimise = [\"volume\"]"));
    assert!(e.contains("unknown objective 'volume'"), "{e}");
    let e = error(&base.replace(
        "minimise = [\"leg_stroke_mm\"]",
        "minimise = [\"peak_leg_force_N\"]",
    ));
    assert!(e.contains("needs a motion_file"), "{e}");
    let e = error(&base.replace(
        "minimise = [\"leg_stroke_mm\"]",
        "minimise = [\"base_height_mm\"]",
    ));
    assert!(e.contains("not a design variable"), "{e}");
    let e = error(&format!(
        "{base}[requirements]\nbox = {{ z_mm = [-10, 10], points = 1 }}\n"
    ));
    assert!(e.contains("points: at least 2"), "{e}");
    let e = error(&format!("base = \"no-such-machine.toml\"\n{base}"));
    assert!(e.contains("key base"), "{e}");
}

#[test]
fn the_variables_keep_the_spec_files_order() {
    let (spec, _) = spec(
        "[variables]\nslide_range_mm = [200, 300]\nbase_height_mm = [900, 1200]\n\
         [objectives]\nminimise = [\"slide_range_mm\", \"base_height_mm\"]\n",
    );
    let keys: Vec<&str> = spec.variables.iter().map(|v| v.key.as_str()).collect();
    assert_eq!(keys, ["slide_range_mm", "base_height_mm"]);
}
