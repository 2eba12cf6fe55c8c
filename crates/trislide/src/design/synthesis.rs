//! Design synthesis: from requirements to the Pareto front of machines.
//!
//! A [`Spec`] bounds some geometry keys of a symmetric base machine ([`Variable`]), states what
//! every design must do ([`Requirements`]: poses to reach with every limit, a dexterity floor,
//! a motion to perform within the actuator ratings) and what to trade ([`Objective`]s).
//! [`synthesize`] searches the box by NSGA-II (Deb et al. 2002: fast non-dominated sorting,
//! crowding distance, binary tournaments, simulated binary crossover and polynomial mutation)
//! with Deb's constraint handling (a feasible design beats an infeasible one; of two infeasible
//! designs, the smaller total violation wins), seeded and reproducible, evaluating each
//! generation on all cores. Every feasible design it evaluates goes through an archive that
//! keeps the non-dominated ones, so the answer is the best trade-offs ever seen, not only the
//! last population's (the base design, and the paper's two optima where they lie in the box,
//! are in the first population).
//!
//! The requirements are checked exactly: every required pose by the IK with every limit of
//! the base description.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::design::workspace::{constant_orientation_workspace, dexterity};
use crate::dynamics::inverse::inverse_dynamics;
use crate::dynamics::motion::PoseSample;
use crate::error::{Error, Result};
use crate::geometry::{Platform, SymmetricGeometry};
use crate::kinematics::inverse::{is_reachable, joint_vector};
use crate::machine::Machine;
use crate::math::Real;
use crate::pose::{JointVector, Pose};

/// A design variable: a geometry key of the base description and its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// The key, one of [`SymmetricGeometry::KEYS`] (`base_height_mm`, ...).
    pub key: String,
    /// Lower bound, metres.
    pub lower: Real,
    /// Upper bound, metres.
    pub upper: Real,
}

/// A quantity a design is judged by.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Quantity {
    /// A design variable (its key), mm.
    Variable(String),
    /// `footprint_mm`: the radius about the base centre of the circle holding every
    /// slideway's ends (the base's circumradius plus its travel), mm.
    Footprint,
    /// `peak_slide_force_N`: the largest linear-motor force over the motion, N.
    PeakSlideForce,
    /// `peak_leg_force_N`: the largest leg force over the motion, N.
    PeakLegForce,
    /// `rms_slide_force_N`: the largest of the linear motors' RMS forces over the motion, N.
    RmsSlideForce,
    /// `rms_leg_force_N`: the largest of the legs' RMS forces over the motion, N.
    RmsLegForce,
    /// `min_inverse_condition`: the least inverse condition number of the scaled Jacobian
    /// over the required poses (1 isotropic, 0 singular).
    MinInverseCondition,
    /// `workspace_volume_m3`: the constant-orientation workspace volume at level (positions
    /// reachable and connected to home, sampled every 20 mm), m³.
    WorkspaceVolume,
}

/// The names of the quantities that are not design variables.
pub const QUANTITIES: [&str; 7] = [
    "footprint_mm",
    "peak_slide_force_N",
    "peak_leg_force_N",
    "rms_slide_force_N",
    "rms_leg_force_N",
    "min_inverse_condition",
    "workspace_volume_m3",
];

impl Quantity {
    /// The quantity of a name: one of [`QUANTITIES`], or a geometry key.
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "footprint_mm" => Self::Footprint,
            "peak_slide_force_N" => Self::PeakSlideForce,
            "peak_leg_force_N" => Self::PeakLegForce,
            "rms_slide_force_N" => Self::RmsSlideForce,
            "rms_leg_force_N" => Self::RmsLegForce,
            "min_inverse_condition" => Self::MinInverseCondition,
            "workspace_volume_m3" => Self::WorkspaceVolume,
            key if SymmetricGeometry::KEYS.contains(&key) => Self::Variable(key.to_owned()),
            _ => return None,
        })
    }

    /// Its name, as in a spec file.
    #[must_use]
    pub fn name(&self) -> &str {
        match self {
            Self::Variable(key) => key,
            Self::Footprint => QUANTITIES[0],
            Self::PeakSlideForce => QUANTITIES[1],
            Self::PeakLegForce => QUANTITIES[2],
            Self::RmsSlideForce => QUANTITIES[3],
            Self::RmsLegForce => QUANTITIES[4],
            Self::MinInverseCondition => QUANTITIES[5],
            Self::WorkspaceVolume => QUANTITIES[6],
        }
    }

    /// Whether it is a force over the motion.
    #[must_use]
    pub fn is_force(&self) -> bool {
        matches!(
            self,
            Self::PeakSlideForce | Self::PeakLegForce | Self::RmsSlideForce | Self::RmsLegForce
        )
    }
}

/// An objective: a quantity to minimise or maximise.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Objective {
    /// What is judged.
    pub quantity: Quantity,
    /// Maximise it (else minimise).
    pub maximise: bool,
}

/// What every design must do.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Requirements {
    /// Poses to reach with every limit of the base description (the box's grid, then the
    /// listed poses).
    pub poses: Vec<Pose>,
    /// The least inverse condition number allowed over those poses.
    pub min_inverse_condition: Option<Real>,
    /// A motion to perform within the base description's `[actuators]` ratings (peak and
    /// continuous forces, speeds, accelerations), every sample reachable.
    pub motion: Option<Vec<PoseSample>>,
}

/// A synthesis problem.
#[derive(Debug, Clone)]
pub struct Spec {
    /// The base machine: everything a design does not vary (mass, ratings, limits).
    pub base: Machine,
    /// Its symmetric geometry, which the variables change.
    pub geometry: SymmetricGeometry,
    /// The design variables.
    pub variables: Vec<Variable>,
    /// The requirements.
    pub requirements: Requirements,
    /// The objectives, in the order they are reported.
    pub objectives: Vec<Objective>,
}

/// One evaluated design.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Each variable's value, metres, in [`Spec::variables`] order.
    pub values: Vec<Real>,
    /// Each objective's value in its named unit (mm, N, 1, m³), in [`Spec::objectives`]
    /// order.
    pub objectives: Vec<Real>,
    /// Total constraint violation (0: every requirement met); a sum of dimensionless parts.
    pub violation: Real,
    /// The tightest requirement (the pose and the limit, the dexterity floor or a rating) and
    /// its slack.
    pub binding: String,
    /// For an infeasible design, each requirement it misses, with the numbers.
    pub misses: Vec<String>,
}

impl Design {
    /// Whether every requirement is met.
    #[must_use]
    pub fn is_feasible(&self) -> bool {
        self.violation == 0.0
    }
}

/// Settings of [`synthesize`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SynthesisOptions {
    /// Designs per generation (rounded up to an even number, at least 8).
    pub population: usize,
    /// Generations after the first.
    pub generations: usize,
    /// Seed of the random choices: the same seed gives the same front.
    pub seed: u64,
}

impl Default for SynthesisOptions {
    fn default() -> Self {
        Self {
            population: 80,
            generations: 60,
            seed: 1,
        }
    }
}

/// The answer of [`synthesize`].
#[derive(Debug, Clone, PartialEq)]
pub struct Front {
    /// The non-dominated feasible designs, by their first objective.
    pub designs: Vec<Design>,
    /// Designs evaluated.
    pub evaluations: usize,
    /// The least infeasible design seen, when no design was feasible.
    pub best_infeasible: Option<Design>,
}

impl Spec {
    /// The geometry of a design.
    #[must_use]
    pub fn geometry_of(&self, values: &[Real]) -> SymmetricGeometry {
        let mut g = self.geometry;
        for (v, value) in self.variables.iter().zip(values) {
            g.set(&v.key, *value);
        }
        g
    }

    /// The machine of a design: the base description on the design's geometry.
    ///
    /// # Errors
    /// [`Error::InvalidPlatform`] when the geometry is not a valid machine.
    pub fn machine(&self, values: &[Real], name: &str) -> Result<Machine> {
        let platform =
            Platform::from_geometry(name, self.geometry_of(values), *self.base.platform.limits())?;
        Ok(Machine {
            platform,
            ..self.base.clone()
        })
    }

    /// Checks the spec: bounds in order, objectives that can be computed.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming what is wrong.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason: String| {
            Err(Error::InvalidInput {
                what: "synthesis spec".into(),
                reason,
            })
        };
        if self.variables.is_empty() {
            return bad("no design variables".into());
        }
        for v in &self.variables {
            if !(v.lower.is_finite() && v.upper.is_finite() && v.lower > 0.0 && v.lower < v.upper) {
                return bad(format!(
                    "variable {}: the bounds must be positive and increasing, got [{}, {}] mm",
                    v.key,
                    v.lower * 1000.0,
                    v.upper * 1000.0
                ));
            }
        }
        if self.objectives.is_empty() {
            return bad("no objectives".into());
        }
        for o in &self.objectives {
            match &o.quantity {
                Quantity::Variable(key) if !self.variables.iter().any(|v| v.key == *key) => {
                    return bad(format!(
                        "objective {key}: not a design variable of [variables]"
                    ));
                }
                Quantity::MinInverseCondition if self.requirements.poses.is_empty() => {
                    return bad(
                        "objective min_inverse_condition needs required poses (box or poses)"
                            .into(),
                    );
                }
                q if q.is_force() && self.requirements.motion.is_none() => {
                    return bad(format!("objective {}: needs a motion_file", q.name()));
                }
                _ => {}
            }
        }
        if self.requirements.motion.is_some() && self.base.dynamics.is_none() {
            return bad(format!(
                "a motion_file needs the base machine's [mass] table ({} has none)",
                self.base.name()
            ));
        }
        if let Some(floor) = self.requirements.min_inverse_condition
            && !(floor.is_finite() && floor > 0.0 && floor < 1.0)
        {
            return bad(format!(
                "min_inverse_condition must be in (0, 1), got {floor}"
            ));
        }
        Ok(())
    }
}

/// How close a pose is to its joint ranges: the least margin (m, negative beyond), that
/// margin over the joint's range, and its joint and end.
fn joint_slack(platform: &Platform, q: &JointVector) -> (Real, Real, String) {
    let [l_min, l_max] = platform.leg_length_range();
    let mut best = (Real::INFINITY, Real::INFINITY, String::new());
    for k in 0..6 {
        let (lo, hi, v) = if k < 3 {
            (0.0, platform.slideways()[k].length, q.slide[k])
        } else {
            (l_min, l_max, q.leg[k - 3])
        };
        let name = JointVector::COLUMNS[k].trim_end_matches("_mm");
        for (margin, end) in [(v - lo, "min"), (hi - v, "max")] {
            if margin < best.0 {
                best = (margin, margin / (hi - lo), format!("{name} {end}"));
            }
        }
    }
    best
}

fn pose_text(p: &Pose) -> String {
    let v = p.to_mm_deg();
    format!(
        "pose {}/{}/{}/{}/{}/{}",
        round(v[0]),
        round(v[1]),
        round(v[2]),
        round(v[3]),
        round(v[4]),
        round(v[5])
    )
}

fn round(v: Real) -> Real {
    (v * 1000.0).round() / 1000.0
}

/// Evaluates one design (variable values in metres): its objectives, violation, binding
/// requirement and misses.
#[must_use]
pub fn evaluate(spec: &Spec, values: &[Real]) -> Design {
    let n = spec.objectives.len();
    let geometry = spec.geometry_of(values);
    let platform =
        match Platform::from_geometry(spec.base.name(), geometry, *spec.base.platform.limits()) {
            Ok(p) => p,
            Err(e) => {
                return Design {
                    values: values.to_vec(),
                    objectives: vec![Real::NAN; n],
                    violation: 1e3,
                    binding: String::new(),
                    misses: vec![format!("not a machine: {e}")],
                };
            }
        };
    let mut violation = 0.0;
    let mut misses = Vec::new();
    // The tightest requirement: (relative slack, description).
    let mut binding = (Real::INFINITY, String::new());
    let mut tighten = |slack: Real, describe: &dyn Fn() -> String| {
        if slack < binding.0 {
            binding = (slack, describe());
        }
    };

    // Reach, with every limit.
    let required = &spec.requirements.poses;
    let mut unreachable = 0;
    let mut excess = 0.0;
    let mut worst_miss = (Real::INFINITY, String::new());
    for pose in required {
        let Ok(q) = joint_vector(&platform, pose) else {
            unreachable += 1;
            excess += 1.0;
            continue;
        };
        let (margin, relative, joint) = joint_slack(&platform, &q);
        let reachable = is_reachable(&platform, pose);
        if reachable {
            tighten(relative, &|| {
                format!(
                    "{}: {joint}, {:.2} mm left",
                    pose_text(pose),
                    margin * 1000.0
                )
            });
        } else {
            unreachable += 1;
            excess += (-margin).max(0.0);
            if margin < worst_miss.0 {
                worst_miss = (
                    margin,
                    if margin < 0.0 {
                        format!("{}: {joint} by {:.2} mm", pose_text(pose), -margin * 1000.0)
                    } else {
                        format!("{}: a limit of the description", pose_text(pose))
                    },
                );
            }
        }
    }
    if unreachable > 0 {
        violation += unreachable as Real / required.len() as Real + excess;
        misses.push(format!(
            "reach: {unreachable} of {} required poses unreachable (worst: {})",
            required.len(),
            worst_miss.1
        ));
    }

    // Dexterity over the required poses.
    let needs_dexterity = spec.requirements.min_inverse_condition.is_some()
        || spec
            .objectives
            .iter()
            .any(|o| o.quantity == Quantity::MinInverseCondition);
    let least_condition = needs_dexterity.then(|| {
        required
            .iter()
            .map(|p| (dexterity(&platform, p).map_or(0.0, |(_, ic)| ic), p))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or((0.0, String::new()), |(ic, p)| (ic, pose_text(p)))
    });
    if let (Some(floor), Some((ic, at))) =
        (spec.requirements.min_inverse_condition, &least_condition)
    {
        if *ic < floor {
            violation += (floor - ic) / floor;
            misses.push(format!(
                "dexterity: least inverse condition {ic:.4} < {floor} (at {at})"
            ));
        } else {
            tighten((ic - floor) / floor, &|| {
                format!("min_inverse_condition {ic:.4} of at least {floor} (at {at})")
            });
        }
    }

    // The motion, within the ratings.
    let mut forces = [Real::NAN; 4];
    if let (Some(samples), Some(model)) = (&spec.requirements.motion, &spec.base.dynamics) {
        let (mut peak, mut square) = ([0.0 as Real; 6], [0.0 as Real; 6]);
        let (mut speed, mut acceleration) = ([0.0 as Real; 2], [0.0 as Real; 2]);
        let mut failed = 0;
        for s in samples {
            match inverse_dynamics(&platform, model, &s.state()) {
                Ok(id) if is_reachable(&platform, &s.pose) => {
                    for (k, f) in id.efforts().iter().enumerate() {
                        peak[k] = peak[k].max(f.abs());
                        square[k] += f * f;
                    }
                    let (rates, accelerations) = (id.rates.to_array(), id.accelerations.to_array());
                    for k in 0..6 {
                        speed[k / 3] = speed[k / 3].max(rates[k].abs());
                        acceleration[k / 3] = acceleration[k / 3].max(accelerations[k].abs());
                    }
                }
                _ => failed += 1,
            }
        }
        let count = samples.len().max(1) as Real;
        let rms = square.map(|s| (s / count).sqrt());
        let max3 = |v: &[Real]| v.iter().fold(0.0 as Real, |a, b| a.max(*b));
        forces = [
            max3(&peak[..3]),
            max3(&peak[3..]),
            max3(&rms[..3]),
            max3(&rms[3..]),
        ];
        if failed > 0 {
            violation += failed as Real / count;
            misses.push(format!(
                "motion: {failed} of {} samples unreachable or singular",
                samples.len()
            ));
        }
        let r = &spec.base.ratings;
        for (value, rating, what, unit, scale) in [
            (forces[0], r.slide.peak_force, "peak slide force", "N", 1.0),
            (forces[1], r.leg.peak_force, "peak leg force", "N", 1.0),
            (
                forces[2],
                r.slide.continuous_force,
                "RMS slide force",
                "N",
                1.0,
            ),
            (forces[3], r.leg.continuous_force, "RMS leg force", "N", 1.0),
            (speed[0], r.slide.max_speed, "slide speed", "mm/s", 1000.0),
            (speed[1], r.leg.max_speed, "leg speed", "mm/s", 1000.0),
            (
                acceleration[0],
                r.slide.max_acceleration,
                "slide acceleration",
                "mm/s²",
                1000.0,
            ),
            (
                acceleration[1],
                r.leg.max_acceleration,
                "leg acceleration",
                "mm/s²",
                1000.0,
            ),
        ] {
            if !rating.is_finite() {
                continue;
            }
            let (shown, limit) = (value * scale, rating * scale);
            if value > rating {
                violation += value / rating - 1.0;
                misses.push(format!(
                    "motion: {what} {shown:.0} {unit} over the {limit:.0} {unit} rating"
                ));
            } else {
                tighten((rating - value) / rating, &|| {
                    format!("{what} {shown:.0} {unit} of {limit:.0} {unit}")
                });
            }
        }
    }

    let objectives = spec
        .objectives
        .iter()
        .map(|o| match &o.quantity {
            Quantity::Variable(key) => geometry.get(key).unwrap_or(Real::NAN) * 1000.0,
            Quantity::Footprint => footprint(&platform) * 1000.0,
            Quantity::PeakSlideForce => forces[0],
            Quantity::PeakLegForce => forces[1],
            Quantity::RmsSlideForce => forces[2],
            Quantity::RmsLegForce => forces[3],
            Quantity::MinInverseCondition => least_condition.as_ref().map_or(Real::NAN, |c| c.0),
            Quantity::WorkspaceVolume => {
                constant_orientation_workspace(&platform, [0.0; 3], 0.02, &|_| {}).volume()
            }
        })
        .collect();
    Design {
        values: values.to_vec(),
        objectives,
        violation,
        binding: if binding.1.is_empty() {
            "none (no requirement)".to_owned()
        } else {
            binding.1
        },
        misses,
    }
}

/// The radius about the base centre (in the base plane) of the circle holding every
/// slideway's ends, metres.
#[must_use]
pub fn footprint(platform: &Platform) -> Real {
    platform
        .slideways()
        .iter()
        .flat_map(|s| [s.start, s.end()])
        .map(|p| p.xy().norm())
        .fold(0.0, Real::max)
}

/// One member of the population: variables scaled to [0, 1], minimised objectives.
#[derive(Debug, Clone)]
struct Member {
    x: Vec<Real>,
    f: Vec<Real>,
    violation: Real,
    design: Design,
    rank: usize,
    crowding: Real,
}

/// Whether `a` beats `b` by Deb's rule: feasible over infeasible, less violation between
/// infeasible ones, Pareto dominance between feasible ones.
fn beats(a: &Member, b: &Member) -> bool {
    match (a.violation > 0.0, b.violation > 0.0) {
        (false, true) => true,
        (true, true) => a.violation < b.violation,
        (true, false) => false,
        (false, false) => dominates(&a.f, &b.f),
    }
}

/// Pareto dominance of minimised objective vectors.
fn dominates(a: &[Real], b: &[Real]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

/// Fast non-dominated sorting; sets each member's rank, returns the fronts.
fn sort_fronts(pop: &mut [Member]) -> Vec<Vec<usize>> {
    let n = pop.len();
    let mut beaten_by = vec![0usize; n];
    let mut beats_list = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            if beats(&pop[i], &pop[j]) {
                beats_list[i].push(j);
                beaten_by[j] += 1;
            } else if beats(&pop[j], &pop[i]) {
                beats_list[j].push(i);
                beaten_by[i] += 1;
            }
        }
    }
    let mut fronts = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| beaten_by[i] == 0).collect();
    let mut rank = 0;
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            pop[i].rank = rank;
            for &j in &beats_list[i] {
                beaten_by[j] -= 1;
                if beaten_by[j] == 0 {
                    next.push(j);
                }
            }
        }
        fronts.push(std::mem::take(&mut current));
        current = next;
        rank += 1;
    }
    fronts
}

/// Crowding distances of `members` (objective vectors), each objective normalised by its
/// spread; the extremes are infinite.
fn crowding_of(objectives: &[&[Real]]) -> Vec<Real> {
    let n = objectives.len();
    let mut d = vec![0.0; n];
    if n <= 2 {
        return vec![Real::INFINITY; n];
    }
    let dimensions = objectives[0].len();
    let columns = (0..dimensions).map(|m| objectives.iter().map(|o| o[m]).collect::<Vec<Real>>());
    for values in columns {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        let (lo, hi) = (values[order[0]], values[order[n - 1]]);
        d[order[0]] = Real::INFINITY;
        d[order[n - 1]] = Real::INFINITY;
        if hi > lo {
            for w in order.windows(3) {
                d[w[1]] += (values[w[2]] - values[w[0]]) / (hi - lo);
            }
        }
    }
    d
}

/// Simulated binary crossover (distribution index 15) of two scaled parents.
fn crossover(rng: &mut StdRng, a: &[Real], b: &[Real]) -> (Vec<Real>, Vec<Real>) {
    const ETA: Real = 15.0;
    let (mut c1, mut c2) = (a.to_vec(), b.to_vec());
    if rng.random::<Real>() > 0.9 {
        return (c1, c2);
    }
    for k in 0..a.len() {
        if rng.random::<Real>() > 0.5 || (a[k] - b[k]).abs() < 1e-14 {
            continue;
        }
        let u: Real = rng.random();
        let beta = if u <= 0.5 {
            (2.0 * u).powf(1.0 / (ETA + 1.0))
        } else {
            (1.0 / (2.0 * (1.0 - u))).powf(1.0 / (ETA + 1.0))
        };
        let (x, y) = (a[k], b[k]);
        c1[k] = (0.5 * ((1.0 + beta) * x + (1.0 - beta) * y)).clamp(0.0, 1.0);
        c2[k] = (0.5 * ((1.0 - beta) * x + (1.0 + beta) * y)).clamp(0.0, 1.0);
    }
    (c1, c2)
}

/// Polynomial mutation (distribution index 20), each variable with probability 1/n.
fn mutate(rng: &mut StdRng, x: &mut [Real]) {
    const ETA: Real = 20.0;
    let p = 1.0 / x.len() as Real;
    for v in x.iter_mut() {
        if rng.random::<Real>() >= p {
            continue;
        }
        let u: Real = rng.random();
        let delta = if u < 0.5 {
            (2.0 * u).powf(1.0 / (ETA + 1.0)) - 1.0
        } else {
            1.0 - (2.0 * (1.0 - u)).powf(1.0 / (ETA + 1.0))
        };
        *v = (*v + delta).clamp(0.0, 1.0);
    }
}

/// The feasible non-dominated designs seen so far, at most `capacity` (the most crowded
/// dropped first).
struct Archive {
    members: Vec<Member>,
    capacity: usize,
}

impl Archive {
    fn offer(&mut self, m: &Member) {
        if m.violation > 0.0 || m.f.iter().any(|v| !v.is_finite()) {
            return;
        }
        if self
            .members
            .iter()
            .any(|a| dominates(&a.f, &m.f) || a.f == m.f)
        {
            return;
        }
        self.members.retain(|a| !dominates(&m.f, &a.f));
        self.members.push(m.clone());
        if self.members.len() > self.capacity {
            let fs: Vec<&[Real]> = self.members.iter().map(|a| a.f.as_slice()).collect();
            let d = crowding_of(&fs);
            let drop = (0..d.len())
                .min_by(|&a, &b| d[a].total_cmp(&d[b]))
                .unwrap_or(0);
            self.members.remove(drop);
        }
    }
}

/// Searches the spec's box for its Pareto front (see the module docs). `progress` gets the
/// fraction done after each generation.
///
/// # Errors
/// [`Error::InvalidInput`] for a spec that does not validate.
pub fn synthesize(
    spec: &Spec,
    options: &SynthesisOptions,
    progress: &(dyn Fn(Real) + Sync),
) -> Result<Front> {
    spec.validate()?;
    let nv = spec.variables.len();
    let size = options.population.max(8).next_multiple_of(2);
    let mut rng = StdRng::seed_from_u64(options.seed);
    let unscale = |x: &[Real]| -> Vec<Real> {
        spec.variables
            .iter()
            .zip(x)
            .map(|(v, t)| v.lower + (v.upper - v.lower) * t)
            .collect()
    };
    let scale = |values: &[Real]| -> Option<Vec<Real>> {
        let x: Vec<Real> = spec
            .variables
            .iter()
            .zip(values)
            .map(|(v, value)| (value - v.lower) / (v.upper - v.lower))
            .collect();
        x.iter().all(|t| (0.0..=1.0).contains(t)).then_some(x)
    };
    let sense: Vec<Real> = spec
        .objectives
        .iter()
        .map(|o| if o.maximise { -1.0 } else { 1.0 })
        .collect();
    let evaluate_all = |xs: Vec<Vec<Real>>| -> Vec<Member> {
        xs.into_par_iter()
            .map(|x| {
                let design = evaluate(spec, &unscale(&x));
                let f = design
                    .objectives
                    .iter()
                    .zip(&sense)
                    .map(|(v, s)| v * s)
                    .collect();
                Member {
                    x,
                    f,
                    violation: design.violation,
                    design,
                    rank: 0,
                    crowding: 0.0,
                }
            })
            .collect()
    };

    // The first population: the base design and the paper's optima where the box holds
    // them, then a Latin hypercube.
    let mut first: Vec<Vec<Real>> = [
        spec.geometry,
        SymmetricGeometry::PAPER_OPTIMUM,
        SymmetricGeometry::PAPER_ROUND3,
    ]
    .iter()
    .filter_map(|g| {
        let values: Option<Vec<Real>> = spec.variables.iter().map(|v| g.get(&v.key)).collect();
        values.and_then(|v| scale(&v))
    })
    .collect();
    first.dedup();
    let strata: Vec<Vec<usize>> = (0..nv)
        .map(|_| {
            let mut s: Vec<usize> = (0..size).collect();
            for i in (1..s.len()).rev() {
                s.swap(i, rng.random_range(0..=i));
            }
            s
        })
        .collect();
    let fill = size - first.len().min(size);
    first.extend((0..fill).map(|k| {
        (0..nv)
            .map(|v| (strata[v][k] as Real + rng.random::<Real>()) / size as Real)
            .collect::<Vec<Real>>()
    }));
    let mut archive = Archive {
        members: Vec::new(),
        capacity: 4 * size,
    };
    let mut evaluations = 0;
    let mut best_infeasible: Option<Member> = None;
    let mut note = |members: &[Member], archive: &mut Archive| {
        for m in members {
            archive.offer(m);
            if m.violation > 0.0
                && best_infeasible
                    .as_ref()
                    .is_none_or(|b| m.violation < b.violation)
            {
                best_infeasible = Some(m.clone());
            }
        }
    };
    let mut pop = evaluate_all(first);
    evaluations += pop.len();
    note(&pop, &mut archive);
    let fronts = sort_fronts(&mut pop);
    set_crowding(&mut pop, &fronts);

    for generation in 0..options.generations {
        let pick = |rng: &mut StdRng, pop: &[Member]| -> usize {
            let (a, b) = (
                rng.random_range(0..pop.len()),
                rng.random_range(0..pop.len()),
            );
            let better = |i: usize, j: usize| {
                pop[i].rank < pop[j].rank
                    || (pop[i].rank == pop[j].rank && pop[i].crowding > pop[j].crowding)
            };
            if better(b, a) { b } else { a }
        };
        let mut children = Vec::with_capacity(size);
        while children.len() < size {
            let (p1, p2) = (pick(&mut rng, &pop), pick(&mut rng, &pop));
            let (mut c1, mut c2) = crossover(&mut rng, &pop[p1].x, &pop[p2].x);
            mutate(&mut rng, &mut c1);
            mutate(&mut rng, &mut c2);
            children.push(c1);
            children.push(c2);
        }
        let children = evaluate_all(children);
        evaluations += children.len();
        note(&children, &mut archive);
        pop.extend(children);
        let fronts = sort_fronts(&mut pop);
        set_crowding(&mut pop, &fronts);
        // The next population: whole fronts, then the least crowded of the front that does
        // not fit.
        let mut keep = Vec::with_capacity(size);
        for front in &fronts {
            if keep.len() + front.len() <= size {
                keep.extend_from_slice(front);
            } else {
                let mut rest = front.clone();
                rest.sort_by(|&a, &b| pop[b].crowding.total_cmp(&pop[a].crowding));
                keep.extend_from_slice(&rest[..size - keep.len()]);
                break;
            }
        }
        keep.sort_unstable();
        let mut taken: Vec<Option<Member>> = pop.into_iter().map(Some).collect();
        pop = keep.iter().filter_map(|&i| taken[i].take()).collect();
        progress((generation + 1) as Real / options.generations as Real);
    }
    let mut designs: Vec<Design> = archive.members.into_iter().map(|m| m.design).collect();
    designs.sort_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]));
    Ok(Front {
        best_infeasible: if designs.is_empty() {
            best_infeasible.map(|m| m.design)
        } else {
            None
        },
        designs,
        evaluations,
    })
}

fn set_crowding(pop: &mut [Member], fronts: &[Vec<usize>]) {
    for front in fronts {
        let fs: Vec<&[Real]> = front.iter().map(|&i| pop[i].f.as_slice()).collect();
        let d = crowding_of(&fs);
        for (k, &i) in front.iter().enumerate() {
            pop[i].crowding = d[k];
        }
    }
}

/// The knee of a front: the design nearest the ideal point (each objective's best over the
/// front) once every objective is scaled to [0, 1] over the front. `None` for an empty front.
#[must_use]
pub fn knee(spec: &Spec, designs: &[Design]) -> Option<usize> {
    let m = spec.objectives.len();
    let (mut lo, mut hi) = (vec![Real::INFINITY; m], vec![Real::NEG_INFINITY; m]);
    for d in designs {
        for k in 0..m {
            lo[k] = lo[k].min(d.objectives[k]);
            hi[k] = hi[k].max(d.objectives[k]);
        }
    }
    let distance = |d: &Design| -> Real {
        (0..m)
            .map(|k| {
                let span = hi[k] - lo[k];
                if span <= 0.0 {
                    return 0.0;
                }
                let t = (d.objectives[k] - lo[k]) / span;
                let from_best = if spec.objectives[k].maximise {
                    1.0 - t
                } else {
                    t
                };
                from_best * from_best
            })
            .sum()
    };
    (0..designs.len()).min_by(|&a, &b| distance(&designs[a]).total_cmp(&distance(&designs[b])))
}
