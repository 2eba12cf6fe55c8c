//! Kinematic calibration from measured poses: the geometry of the machine as built, identified
//! from the joint readings the controller reports at poses a tracker measured.
//!
//! The model of a reading: carriage i reads `d_i + δd_i` and leg i reads `l_i + δl_i`, where
//! `d_i`, `l_i` are the closed-form IK of the measured pose on the identified geometry (SPEC.md
//! "Inverse kinematics") and `δd_i`, `δl_i` are the reading offsets (a carriage's zero, a
//! cylinder's length offset). Per leg ten parameters: the slideway's start moved along, up and
//! sideways of its nominal direction (m), the direction turned about the nominal upright and
//! side axes (rad), the spherical joint in `{P}` (m), and the two offsets (m). The home pose
//! and the travel lengths stay as designed.
//!
//! The identification minimises the joint-reading residuals over every measurement by
//! Levenberg-Marquardt on the columns scaled to unit norm (central-difference Jacobian).
//! Combinations the measurements cannot tell apart show as singular values of the scaled
//! Jacobian below [`CalibrationOptions::singular_tolerance`] of the largest: for each, the
//! parameter weighing most in it is held at its nominal value and reported (a slideway's shift
//! along itself is its carriage's zero offset: the shift is held).

use crate::error::{Error, Result};
use crate::geometry::{ExplicitGeometry, Platform};
use crate::kinematics::inverse::Placement;
use crate::math::{Real, Vector3};
use crate::pose::{JointVector, Pose};

/// One measurement: the controller's joint readings and the pose measured there (home-relative,
/// SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// The six joint readings, metres.
    pub readings: JointVector,
    /// The measured pose.
    pub pose: Pose,
}

/// Settings of [`calibrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// Levenberg-Marquardt iterations at most.
    pub max_iterations: usize,
    /// A scaled singular value below this fraction of the largest marks an unidentifiable
    /// combination.
    pub singular_tolerance: Real,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            singular_tolerance: 1e-7,
        }
    }
}

/// One identified parameter (SI: metres or radians).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Its name, e.g. `slideway2_start_up`, `joint3_x`, `leg1_offset`.
    pub name: String,
    /// Its nominal value (the nominal machine's; 0 for the moves, turns and offsets).
    pub nominal: Real,
    /// Its identified value.
    pub value: Real,
    /// Its standard deviation from the residuals (0 when held).
    pub std_dev: Real,
    /// Whether it was held at nominal as unidentifiable.
    pub held: bool,
}

/// Joint-reading residuals over the measurements, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residuals {
    /// Root mean square over every reading.
    pub rms: Real,
    /// The largest, in absolute value.
    pub worst: Real,
}

/// The answer of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The identified geometry (the nominal leg range and home height).
    pub geometry: ExplicitGeometry,
    /// Each carriage's reading offset `δd_i`, metres.
    pub carriage_offsets: [Real; 3],
    /// Each leg's reading offset `δl_i`, metres.
    pub leg_offsets: [Real; 3],
    /// Every parameter, 10 per leg.
    pub parameters: Vec<Parameter>,
    /// Residuals of the nominal machine.
    pub before: Residuals,
    /// Residuals of the identified machine.
    pub after: Residuals,
    /// Condition number of the scaled identification Jacobian (the identified parameters).
    pub condition: Real,
    /// Names of the parameters held at nominal as unidentifiable.
    pub unidentifiable: Vec<String>,
    /// Iterations taken.
    pub iterations: usize,
    /// Each measurement's largest joint-reading residual on the identified machine, metres
    /// (in the order given): a row far above the rest is an outlier.
    pub row_residuals: Vec<Real>,
}

/// Parameters per leg.
const PER_LEG: usize = 10;
/// Names of a leg's parameters (with `{i}` the leg number).
const LEG_PARAMETERS: [&str; PER_LEG] = [
    "slideway{i}_start_along",
    "slideway{i}_start_up",
    "slideway{i}_start_side",
    "slideway{i}_turn_up",
    "slideway{i}_turn_side",
    "joint{i}_x",
    "joint{i}_y",
    "joint{i}_z",
    "carriage{i}_offset",
    "leg{i}_offset",
];

/// The nominal machine's frames per leg: start, direction, upright, side, joint.
struct Nominal {
    start: [Vector3; 3],
    along: [Vector3; 3],
    up: [Vector3; 3],
    side: [Vector3; 3],
    joint: [Vector3; 3],
    /// The nominal machine's reading offsets (d1..l3), metres.
    offsets: [Real; 6],
    home_height: Real,
}

impl Nominal {
    fn of(platform: &Platform) -> Self {
        let s = platform.slideways();
        Self {
            start: std::array::from_fn(|i| s[i].start),
            along: std::array::from_fn(|i| s[i].direction),
            up: std::array::from_fn(|i| s[i].upright),
            side: std::array::from_fn(|i| s[i].tilt_reference),
            joint: *platform.platform_joints(),
            offsets: platform.reading_offsets().to_array(),
            home_height: platform.home_height(),
        }
    }

    /// Leg i's start, direction, joint and offsets for parameters `x`.
    fn leg(&self, x: &[Real], i: usize) -> (Vector3, Vector3, Vector3, Real, Real) {
        let p = &x[PER_LEG * i..PER_LEG * (i + 1)];
        let start = self.start[i] + self.along[i] * p[0] + self.up[i] * p[1] + self.side[i] * p[2];
        let direction = (self.along[i] + self.side[i] * p[3] - self.up[i] * p[4]).normalize();
        let joint = self.joint[i] + Vector3::new(p[5], p[6], p[7]);
        (
            start,
            direction,
            joint,
            self.offsets[i] + p[8],
            self.offsets[3 + i] + p[9],
        )
    }

    /// The six readings the model predicts at `pose`.
    fn readings(&self, x: &[Real], pose: &Pose) -> [Real; 6] {
        let placement = Placement::from_pose(pose, self.home_height);
        let mut q = [0.0; 6];
        for i in 0..3 {
            let (start, u, p, dd, dl) = self.leg(x, i);
            let joint = placement.origin + placement.rotation * p;
            let rel = joint - start;
            let d = rel.dot(&u);
            q[i] = d + dd;
            q[3 + i] = (rel - u * d).norm() + dl;
        }
        q
    }
}

fn residuals(nominal: &Nominal, x: &[Real], data: &[Measurement]) -> Vec<Real> {
    let mut r = Vec::with_capacity(6 * data.len());
    for m in data {
        let q = nominal.readings(x, &m.pose);
        let read = m.readings.to_array();
        r.extend((0..6).map(|k| q[k] - read[k]));
    }
    r
}

fn summary(r: &[Real]) -> Residuals {
    let rms = (r.iter().map(|v| v * v).sum::<Real>() / r.len().max(1) as Real).sqrt();
    let worst = r.iter().fold(0.0, |a: Real, v| a.max(v.abs()));
    Residuals { rms, worst }
}

/// Columns `active` of the Jacobian of the residuals at `x`, by central differences.
fn jacobian(
    nominal: &Nominal,
    x: &[Real],
    data: &[Measurement],
    active: &[usize],
) -> nalgebra::DMatrix<Real> {
    let rows = 6 * data.len();
    let mut j = nalgebra::DMatrix::zeros(rows, active.len());
    let h = 1e-7;
    let mut probe = x.to_vec();
    for (c, &k) in active.iter().enumerate() {
        probe[k] = x[k] + h;
        let plus = residuals(nominal, &probe, data);
        probe[k] = x[k] - h;
        let minus = residuals(nominal, &probe, data);
        probe[k] = x[k];
        for r in 0..rows {
            j[(r, c)] = (plus[r] - minus[r]) / (2.0 * h);
        }
    }
    j
}

/// Scales each column to unit norm; returns the scales.
fn scale_columns(j: &mut nalgebra::DMatrix<Real>) -> Vec<Real> {
    (0..j.ncols())
        .map(|c| {
            let norm = j.column(c).norm();
            let s = if norm > 0.0 { 1.0 / norm } else { 1.0 };
            j.column_mut(c).scale_mut(s);
            s
        })
        .collect()
}

/// Identifies the geometry of the machine as built from `measurements`, starting from
/// `nominal`.
///
/// # Errors
/// [`Error::InvalidInput`] for fewer readings than parameters, a measurement that is not
/// finite, or an identification that does not converge to a finite answer.
pub fn calibrate(
    nominal: &Platform,
    measurements: &[Measurement],
    options: &CalibrationOptions,
) -> Result<Calibration> {
    let n = 3 * PER_LEG;
    let invalid = |reason: String| Error::InvalidInput {
        what: "calibration".into(),
        reason,
    };
    if 6 * measurements.len() < n + 6 {
        return Err(invalid(format!(
            "{} measurements give {} readings for {n} parameters: measure at least {} poses",
            measurements.len(),
            6 * measurements.len(),
            n.div_ceil(6) + 1
        )));
    }
    for (k, m) in measurements.iter().enumerate() {
        m.pose
            .ensure_finite(&format!("measurement {} pose", k + 1))?;
        m.readings
            .ensure_finite(&format!("measurement {} readings", k + 1))?;
    }
    let model = Nominal::of(nominal);
    let names: Vec<String> = (0..3)
        .flat_map(|i| LEG_PARAMETERS.map(|p| p.replace("{i}", &(i + 1).to_string())))
        .collect();
    let mut x = vec![0.0; n];
    let before = summary(&residuals(&model, &x, measurements));

    // Hold the parameters the measurements cannot tell apart.
    let mut active: Vec<usize> = (0..n).collect();
    let mut held = Vec::new();
    loop {
        let mut j = jacobian(&model, &x, measurements, &active);
        scale_columns(&mut j);
        let svd = j.svd(false, true);
        let (Some(v_t), values) = (svd.v_t, svd.singular_values) else {
            return Err(invalid(
                "the identification Jacobian has no decomposition".into(),
            ));
        };
        let largest = values.max();
        let Some((k, _)) = values
            .iter()
            .enumerate()
            .filter(|(_, s)| **s < options.singular_tolerance * largest)
            .min_by(|a, b| a.1.total_cmp(b.1))
        else {
            break;
        };
        // The parameter weighing most in that combination; a slideway's shift along itself
        // before its carriage's offset.
        let row = v_t.row(k);
        let weight = |c: usize| {
            let along = names[active[c]].ends_with("_start_along");
            row[c].abs() * if along { 1.0 + 1e-6 } else { 1.0 }
        };
        let worst = (0..active.len())
            .max_by(|a, b| weight(*a).total_cmp(&weight(*b)))
            .unwrap_or(0);
        held.push(active.remove(worst));
    }

    // Levenberg-Marquardt on the active parameters.
    let mut r = residuals(&model, &x, measurements);
    let mut cost: Real = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for _ in 0..options.max_iterations {
        iterations += 1;
        let mut j = jacobian(&model, &x, measurements, &active);
        let scales = scale_columns(&mut j);
        let g = j.transpose() * nalgebra::DVector::from_column_slice(&r);
        let h = j.transpose() * &j;
        let mut improved = false;
        for _ in 0..20 {
            let mut a = h.clone();
            for d in 0..a.nrows() {
                a[(d, d)] += lambda * (1.0 + a[(d, d)]);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = x.clone();
            for (c, &k) in active.iter().enumerate() {
                trial[k] += step[c] * scales[c];
            }
            let tr = residuals(&model, &trial, measurements);
            let tc: Real = tr.iter().map(|v| v * v).sum();
            if tc.is_finite() && tc < cost {
                let gain = (cost - tc) / cost.max(Real::MIN_POSITIVE);
                x = trial;
                r = tr;
                cost = tc;
                lambda = (lambda * 0.3).max(1e-12);
                improved = gain > 1e-15;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    if !x.iter().all(|v| v.is_finite()) {
        return Err(invalid(
            "the identification did not converge to a finite machine".into(),
        ));
    }
    let after = summary(&r);

    // Standard deviations: σ² (JᵀJ)⁻¹ on the active parameters, σ² the residual variance.
    let mut j = jacobian(&model, &x, measurements, &active);
    let scales = scale_columns(&mut j);
    let svd = j.clone().svd(false, false);
    let condition = svd.singular_values.max() / svd.singular_values.min().max(Real::MIN_POSITIVE);
    let dof = (r.len() - active.len()).max(1) as Real;
    let variance = cost / dof;
    let covariance = (j.transpose() * &j).try_inverse();
    let mut std_dev = vec![0.0; n];
    if let Some(c) = covariance {
        for (col, &k) in active.iter().enumerate() {
            std_dev[k] = (variance * c[(col, col)]).max(0.0).sqrt() * scales[col];
        }
    }

    let mut starts = [Vector3::zeros(); 3];
    let mut ends = [Vector3::zeros(); 3];
    let mut joints = [Vector3::zeros(); 3];
    let mut carriage_offsets = [0.0; 3];
    let mut leg_offsets = [0.0; 3];
    for i in 0..3 {
        let (start, u, p, dd, dl) = model.leg(&x, i);
        starts[i] = start;
        ends[i] = start + u * nominal.slideways()[i].length;
        joints[i] = p;
        carriage_offsets[i] = dd;
        leg_offsets[i] = dl;
    }
    let nominal_geometry = nominal.explicit_geometry();
    let geometry = ExplicitGeometry {
        slideway_starts: starts,
        slideway_ends: ends,
        platform_joints: joints,
        ..*nominal_geometry
    };
    let nominal_value = |k: usize| {
        let (i, p) = (k / PER_LEG, k % PER_LEG);
        match p {
            5..=7 => model.joint[i][p - 5],
            8 => model.offsets[i],
            9 => model.offsets[3 + i],
            _ => 0.0,
        }
    };
    let parameters = (0..n)
        .map(|k| Parameter {
            name: names[k].clone(),
            nominal: nominal_value(k),
            value: nominal_value(k) + x[k],
            std_dev: std_dev[k],
            held: held.contains(&k),
        })
        .collect();
    Ok(Calibration {
        geometry,
        carriage_offsets,
        leg_offsets,
        parameters,
        before,
        after,
        condition,
        unidentifiable: held.iter().map(|&k| names[k].clone()).collect(),
        iterations,
        row_residuals: r
            .chunks(6)
            .map(|row| row.iter().fold(0.0, |a: Real, v| a.max(v.abs())))
            .collect(),
    })
}

impl Calibration {
    /// The identified machine: `nominal`'s name, limits and everything its description says
    /// beyond the geometry, on the identified geometry with the identified reading offsets.
    ///
    /// # Errors
    /// [`Error::InvalidPlatform`] when the identified geometry is not a valid machine (home
    /// unreachable on it, for one).
    pub fn machine(&self, nominal: &crate::Machine) -> Result<crate::Machine> {
        let platform =
            Platform::from_explicit(nominal.name(), self.geometry, *nominal.platform.limits())?
                .with_reading_offsets(JointVector {
                    slide: self.carriage_offsets,
                    leg: self.leg_offsets,
                })?;
        Ok(crate::Machine {
            platform,
            ..nominal.clone()
        })
    }
}

/// The largest angle of a planned pose, radians (30°).
const ANGLE_CAP: Real = 0.523_598_775_598_298_8;

/// The `k`-th point of the Halton sequence in base `base`, in [0, 1).
fn halton(mut k: usize, base: usize) -> Real {
    let (mut f, mut r) = (1.0, 0.0);
    while k > 0 {
        f /= base as Real;
        r += f * (k % base) as Real;
        k /= base;
    }
    r
}

/// Reachable poses at which measurements make the identification well conditioned: from
/// `candidates` reachable poses spread over the workspace (a Halton sequence in the box of
/// the single-axis ranges, 0.8 of each, angles within ±30°), `count` chosen greedily so that each most increases
/// the determinant of the scaled information matrix `Jᵀ J` of the identifiable parameters
/// (D-optimal design). Deterministic.
///
/// # Errors
/// [`Error::InvalidInput`] for fewer poses than the identification needs, or when fewer
/// candidates than `count` are reachable.
pub fn plan_poses(nominal: &Platform, count: usize, candidates: usize) -> Result<Vec<Pose>> {
    let n = 3 * PER_LEG;
    if 6 * count < n + 6 {
        return Err(Error::InvalidInput {
            what: "calibration plan".into(),
            reason: format!(
                "{count} poses are too few: the identification needs at least {}",
                n.div_ceil(6) + 1
            ),
        });
    }
    let ranges = crate::design::workspace::single_axis_ranges(nominal);
    let (lo, hi): (Vec<Real>, Vec<Real>) = ranges
        .axes
        .iter()
        .map(|r| {
            // Angles within ±30° of level: spherical joints rarely allow more, even where a
            // description sets no cone limit.
            let cap = if r.axis.is_angle() {
                ANGLE_CAP
            } else {
                Real::INFINITY
            };
            (
                (-0.8 * r.minus.extent).max(-cap),
                (0.8 * r.plus.extent).min(cap),
            )
        })
        .unzip();
    let bases = [2, 3, 5, 7, 11, 13];
    let mut pool = Vec::new();
    let mut k = 1;
    while pool.len() < candidates.max(count) && k < 200 * candidates.max(count) {
        let v: [Real; 6] = std::array::from_fn(|a| lo[a] + (hi[a] - lo[a]) * halton(k, bases[a]));
        let pose = Pose::from_array(v);
        if crate::kinematics::inverse::is_reachable(nominal, &pose) {
            pool.push(pose);
        }
        k += 1;
    }
    if pool.len() < count {
        return Err(Error::InvalidInput {
            what: "calibration plan".into(),
            reason: format!("only {} reachable candidate poses for {count}", pool.len()),
        });
    }
    // The identifiable parameters: all but the slideways' shifts along themselves.
    let active: Vec<usize> = (0..n).filter(|k| k % PER_LEG != 0).collect();
    let model = Nominal::of(nominal);
    let x = vec![0.0; n];
    let blocks: Vec<nalgebra::DMatrix<Real>> = pool
        .iter()
        .map(|pose| {
            let probe = Measurement {
                readings: JointVector::from_array([0.0; 6]),
                pose: *pose,
            };
            jacobian(&model, &x, std::slice::from_ref(&probe), &active)
        })
        .collect();
    // One scale per parameter over every candidate, so metres and radians weigh alike.
    let scales: Vec<Real> = (0..active.len())
        .map(|c| {
            let norm = blocks
                .iter()
                .map(|b| b.column(c).norm_squared())
                .sum::<Real>()
                .sqrt();
            if norm > 0.0 { 1.0 / norm } else { 1.0 }
        })
        .collect();
    let blocks: Vec<nalgebra::DMatrix<Real>> = blocks
        .into_iter()
        .map(|mut b| {
            for (c, s) in scales.iter().enumerate() {
                b.column_mut(c).scale_mut(*s);
            }
            b
        })
        .collect();
    let dim = active.len();
    let mut information = nalgebra::DMatrix::<Real>::identity(dim, dim) * 1e-9;
    let mut chosen = Vec::with_capacity(count);
    let mut taken = vec![false; pool.len()];
    for _ in 0..count {
        let Some(inverse) = information.clone().try_inverse() else {
            break;
        };
        let mut best = (Real::NEG_INFINITY, 0);
        for (c, b) in blocks.iter().enumerate() {
            if taken[c] {
                continue;
            }
            // det(M + Bᵀ B) = det M · det(I + B M⁻¹ Bᵀ): the 6 × 6 factor decides.
            let gain =
                (nalgebra::DMatrix::identity(6, 6) + b * &inverse * b.transpose()).determinant();
            if gain > best.0 {
                best = (gain, c);
            }
        }
        taken[best.1] = true;
        information += blocks[best.1].transpose() * &blocks[best.1];
        chosen.push(pool[best.1]);
    }
    Ok(chosen)
}
