//! Where to measure: reachable poses that make the identification well conditioned.

use nalgebra::DMatrix;

use super::minimum_poses;
use super::model::{Group, Joints, PER_LEG, Problem};
use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::math::Real;
use crate::pose::Pose;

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
    let needed = minimum_poses(&Problem::new(
        nominal,
        Joints::Free(*nominal.platform_joints()),
        Vec::new(),
    ));
    if count < needed {
        return Err(Error::InvalidInput {
            what: "calibration plan".into(),
            reason: format!(
                "{count} poses are too few: the identification needs at least {needed}"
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
    // The identifiable parameters: all but the slideways' shifts along themselves. One
    // Jacobian over every candidate (readings 0: only the derivatives matter), cut into each
    // candidate's six rows.
    let groups = pool
        .iter()
        .map(|pose| Group::Pose {
            readings: [0.0; 6],
            pose: *pose,
        })
        .collect();
    let problem = Problem::new(nominal, Joints::Free(*nominal.platform_joints()), groups);
    let active: Vec<usize> = (0..problem.len())
        .filter(|k| k % PER_LEG != 0 || *k >= 3 * PER_LEG)
        .collect();
    let x = vec![0.0; problem.len()];
    let full = problem.jacobian(&x, &pool, &active);
    let blocks: Vec<DMatrix<Real>> = (0..pool.len())
        .map(|c| full.rows(6 * c, 6).clone_owned())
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
    let blocks: Vec<DMatrix<Real>> = blocks
        .into_iter()
        .map(|mut b| {
            for (c, s) in scales.iter().enumerate() {
                b.column_mut(c).scale_mut(*s);
            }
            b
        })
        .collect();
    let dim = active.len();
    let mut information = DMatrix::<Real>::identity(dim, dim) * 1e-9;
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
            let gain = (DMatrix::identity(6, 6) + b * &inverse * b.transpose()).determinant();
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
