//! Workspace analysis (SPEC.md "Workspace"; the paper's Section V): single-axis ranges (and
//! where one passes a parallel singularity), the constant-orientation and orientation
//! workspaces, and dexterity.

use rayon::prelude::*;

use crate::error::Violation;
use crate::geometry::Platform;
use crate::kinematics::jacobian::{condition_number, det_sign, jacobian};
use crate::kinematics::{inverse_kinematics, is_reachable, joint_margin};
use crate::math::{Real, Vector3};
use crate::pose::Pose;

/// One of the six pose axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// Surge, along x of `{B}`.
    X,
    /// Sway, along y of `{B}`.
    Y,
    /// Heave, along z of `{B}`.
    Z,
    /// Roll, about x.
    Roll,
    /// Pitch, about y.
    Pitch,
    /// Yaw, about z.
    Yaw,
}

impl Axis {
    /// The six axes in pose order.
    pub const ALL: [Self; 6] = [
        Self::X,
        Self::Y,
        Self::Z,
        Self::Roll,
        Self::Pitch,
        Self::Yaw,
    ];

    /// Lower-case name: `x`, `y`, `z`, `roll`, `pitch`, `yaw`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::X => "x",
            Self::Y => "y",
            Self::Z => "z",
            Self::Roll => "roll",
            Self::Pitch => "pitch",
            Self::Yaw => "yaw",
        }
    }

    /// Whether the axis is a rotation (values in radians) rather than a translation (metres).
    #[must_use]
    pub fn is_angle(self) -> bool {
        matches!(self, Self::Roll | Self::Pitch | Self::Yaw)
    }

    /// Index in pose order (x = 0 .. yaw = 5).
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The pose displaced from home by `value` (metres or radians) along this axis alone.
    #[must_use]
    pub fn pose(self, value: Real) -> Pose {
        let mut v = [0.0; 6];
        v[self.index()] = value;
        Pose::from_array(v)
    }
}

/// Settings of the single-axis search (SPEC.md "Workspace"): step outward, then bisect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisSearch {
    /// Outward step along a translation axis, metres (SPEC: at most 1 mm).
    pub translation_step: Real,
    /// Outward step about a rotation axis, radians (SPEC: at most 0.5°).
    pub rotation_step: Real,
    /// How far to search along a translation axis, metres (SPEC: 2000 mm).
    pub translation_max: Real,
    /// How far to search about a rotation axis, radians (SPEC: 179°).
    pub rotation_max: Real,
    /// Bisection stops when the bracket is this narrow, metres (SPEC: at most 1e-3 mm).
    pub translation_tolerance: Real,
    /// Bisection stops when the bracket is this narrow, radians (SPEC: at most 1e-3°).
    pub rotation_tolerance: Real,
}

impl Default for AxisSearch {
    /// 1 mm and 0.5° steps, up to 2000 mm and 179°, refined to 1e-6 mm and 1e-7° (finer
    /// than SPEC.md's 1e-3, so that a limit such as 155.885 mm is right in every printed
    /// digit).
    fn default() -> Self {
        Self {
            translation_step: 1e-3,
            rotation_step: 0.5f64.to_radians(),
            translation_max: 2.0,
            rotation_max: 179f64.to_radians(),
            translation_tolerance: 1e-9,
            rotation_tolerance: 1e-9,
        }
    }
}

/// One end of a single-axis range.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisExtent {
    /// The last reachable displacement before the first crossing, as a magnitude (metres or
    /// radians).
    pub extent: Real,
    /// The limits violated just past it; empty when the search limit was reached first.
    pub stopped_by: Vec<Violation>,
}

impl AxisExtent {
    /// Short codes of what stops the axis (`d2_max;d3_min`), or `search_limit`.
    #[must_use]
    pub fn stop_code(&self) -> String {
        if self.stopped_by.is_empty() {
            "search_limit".into()
        } else {
            self.stopped_by
                .iter()
                .map(Violation::code)
                .collect::<Vec<_>>()
                .join(";")
        }
    }
}

/// The range of one axis from home: how far it goes each way and what stops it.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisRange {
    /// The axis.
    pub axis: Axis,
    /// Extent in the positive direction.
    pub plus: AxisExtent,
    /// Extent in the negative direction, as a positive magnitude.
    pub minus: AxisExtent,
}

impl AxisRange {
    /// The span `plus + minus` (SPEC.md "Optimal design": the response of a run).
    #[must_use]
    pub fn span(&self) -> Real {
        self.plus.extent + self.minus.extent
    }
}

/// The six single-axis ranges of a machine, in pose order.
#[derive(Debug, Clone, PartialEq)]
pub struct SingleAxisRanges {
    /// X, Y, Z, roll, pitch, yaw.
    pub axes: [AxisRange; 6],
}

impl SingleAxisRanges {
    /// The six spans (metres for X, Y, Z; radians for the angles).
    #[must_use]
    pub fn spans(&self) -> [Real; 6] {
        self.axes.each_ref().map(AxisRange::span)
    }
}

/// Halves `[lo, hi]`, where `inside(lo)` holds and `inside(hi)` does not, down to `tolerance`
/// (or to rounding): the last bracket.
fn bisect(
    mut lo: Real,
    mut hi: Real,
    tolerance: Real,
    inside: impl Fn(Real) -> bool,
) -> (Real, Real) {
    while hi - lo > tolerance {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if inside(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo, hi)
}

/// How far the platform moves from home along one axis in one direction (`+1` or `-1`)
/// before its pose first stops being reachable (SPEC.md "Workspace").
///
/// Steps outward by `search`'s step; at the first unreachable step, bisects between it and the
/// last reachable one. A reachable island beyond a gap does not count.
#[must_use]
pub fn axis_extent(
    platform: &Platform,
    axis: Axis,
    direction: Real,
    search: &AxisSearch,
) -> AxisExtent {
    let (step, max, tolerance) = if axis.is_angle() {
        (
            search.rotation_step,
            search.rotation_max,
            search.rotation_tolerance,
        )
    } else {
        (
            search.translation_step,
            search.translation_max,
            search.translation_tolerance,
        )
    };
    let sign = direction.signum();
    let reachable = |s: Real| is_reachable(platform, &axis.pose(sign * s));
    // How fast any joint can move per unit of motion along the axis (see `joint_margin`).
    let rate = if axis.is_angle() {
        platform
            .platform_joints()
            .iter()
            .map(|p| p.norm())
            .fold(0.0, Real::max)
    } else {
        1.0
    };
    let steps = (max / step).ceil() as usize;
    let at = |k: usize| (k as Real * step).min(max);
    let mut last = 0.0;
    let mut k = 1;
    while k <= steps {
        let s = at(k);
        let (ok, skip) = match joint_margin(platform, &axis.pose(sign * s)) {
            // Steps closer than the margin allows are reachable: skip them (one fewer, for
            // rounding).
            Some(m) if m >= 0.0 => (
                true,
                ((m / (rate * step)).floor() as usize).saturating_sub(1),
            ),
            Some(_) => (false, 0),
            None => (reachable(s), 0),
        };
        if ok {
            let k_last = (k + skip).min(steps);
            last = at(k_last);
            k = k_last + 1;
            continue;
        }
        let (lo, hi) = bisect(last, s, tolerance, reachable);
        let stopped_by = inverse_kinematics(platform, &axis.pose(sign * hi))
            .map(|ik| ik.violations)
            .unwrap_or_default();
        return AxisExtent {
            extent: lo,
            stopped_by,
        };
    }
    AxisExtent {
        extent: last,
        stopped_by: Vec::new(),
    }
}

/// The twelve single-axis searches of a machine (SPEC.md "Workspace"), with default
/// [`AxisSearch`] settings.
///
/// # Example
/// ```
/// use trislide::{Platform, workspace::single_axis_ranges};
/// let ranges = single_axis_ranges(&Platform::paper_optimum());
/// // X is limited by the slideways at 135 / cos 30° = 155.885 mm, Y at 135 mm.
/// assert!((ranges.axes[0].plus.extent * 1e3 - 155.885).abs() < 1e-3);
/// assert!((ranges.axes[1].minus.extent * 1e3 - 135.0).abs() < 1e-6);
/// ```
#[must_use]
pub fn single_axis_ranges(platform: &Platform) -> SingleAxisRanges {
    single_axis_ranges_with(platform, &AxisSearch::default())
}

/// [`single_axis_ranges`] with chosen search settings.
#[must_use]
pub fn single_axis_ranges_with(platform: &Platform, search: &AxisSearch) -> SingleAxisRanges {
    SingleAxisRanges {
        axes: Axis::ALL.map(|axis| AxisRange {
            axis,
            plus: axis_extent(platform, axis, 1.0, search),
            minus: axis_extent(platform, axis, -1.0, search),
        }),
    }
}

/// Where the platform, moving from home along one axis in one direction (`+1` or `-1`),
/// first passes a parallel singularity within `extent` (a magnitude, metres or radians, as
/// [`AxisExtent::extent`]): the displacement, as a magnitude, where `det J` first takes the
/// other sign than at home, refined by bisection to `search`'s tolerance; `None` when it
/// keeps home's sign to the end.
///
/// SPEC.md's reachability has no singularity limit, so a single-axis range may go on past
/// such a crossing (the default machine's pitch does, at +57.53°); the poses beyond it are
/// in another assembly mode, which the machine cannot move to from home without crossing
/// `det J = 0`. Samples every `search` step: a crossing and a crossing back within one step
/// are not seen.
#[must_use]
pub fn singularity_crossing(
    platform: &Platform,
    axis: Axis,
    direction: Real,
    extent: Real,
    search: &AxisSearch,
) -> Option<Real> {
    let (step, tolerance) = if axis.is_angle() {
        (search.rotation_step, search.rotation_tolerance)
    } else {
        (search.translation_step, search.translation_tolerance)
    };
    let sign = direction.signum();
    let sign_at = |s: Real| det_sign(platform, &axis.pose(sign * s));
    let home = sign_at(0.0)?;
    let steps = (extent / step).ceil() as usize;
    let mut last = 0.0;
    for k in 1..=steps {
        let s = (k as Real * step).min(extent);
        match sign_at(s) {
            Some(d) if d != home => {
                let (lo, hi) = bisect(last, s, tolerance, |s| sign_at(s) == Some(home));
                return Some(0.5 * (lo + hi));
            }
            Some(_) => last = s,
            None => {}
        }
    }
    None
}

/// [`singularity_crossing`] at both ends of each of the six single-axis ranges, with default
/// [`AxisSearch`] settings: `[plus, minus]` per axis, in pose order.
#[must_use]
pub fn singularity_crossings(
    platform: &Platform,
    ranges: &SingleAxisRanges,
) -> [[Option<Real>; 2]; 6] {
    let search = AxisSearch::default();
    ranges.axes.each_ref().map(|r| {
        [
            singularity_crossing(platform, r.axis, 1.0, r.plus.extent, &search),
            singularity_crossing(platform, r.axis, -1.0, r.minus.extent, &search),
        ]
    })
}

/// A sampled workspace: the grid cells whose centres are reachable and connected to the
/// starting cell (home, or the zero orientation).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledWorkspace {
    /// Grid spacing (metres for positions, radians for orientations).
    pub resolution: Real,
    /// Centres of the reachable cells connected to the start: `(x, y, z)` home-relative in
    /// metres, or `(roll, pitch, yaw)` in radians.
    pub points: Vec<Vector3>,
    /// Cells examined.
    pub cells: usize,
    /// Reachable cells not connected to the start (another assembly of the legs, such as
    /// the platform below the base, that the machine cannot move to): not in `points`.
    pub disconnected: usize,
    /// Smallest and largest coordinate of the points, per axis.
    pub bounds: Option<[Vector3; 2]>,
}

impl SampledWorkspace {
    /// The measure of the workspace: the number of its cells times the cell volume (m³ for
    /// positions, rad³ for orientations).
    #[must_use]
    pub fn volume(&self) -> Real {
        self.points.len() as Real * self.resolution.powi(3)
    }
}

/// Cell centres `lower + (i + 1/2) h` covering `[lower, upper]`, placed so that 0 is a
/// centre (the grid is aligned on home).
fn grid_axis(lower: Real, upper: Real, h: Real) -> Vec<Real> {
    let first = (lower / h).floor() as i64;
    let last = (upper / h).ceil() as i64;
    (first..=last).map(|i| i as Real * h).collect()
}

/// Evaluates `reachable` at every grid point in parallel (over the outer axis) and keeps the
/// cells 6-connected to `start` (indices into the three axes).
fn sample_connected(
    axes: [&[Real]; 3],
    start: [usize; 3],
    resolution: Real,
    reachable: &(dyn Fn(Real, Real, Real) -> bool + Sync),
    progress: &(dyn Fn(Real) + Sync),
) -> SampledWorkspace {
    let [a0, a1, a2] = axes;
    let (n0, n1, n2) = (a0.len(), a1.len(), a2.len());
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mask: Vec<bool> = a2
        .par_iter()
        .flat_map_iter(|&c| {
            let mut slice = Vec::with_capacity(n0 * n1);
            for &b in a1 {
                for &a in a0 {
                    slice.push(reachable(a, b, c));
                }
            }
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n as Real / n2 as Real);
            slice
        })
        .collect();
    let index = |i: usize, j: usize, k: usize| (k * n1 + j) * n0 + i;
    let total = mask.iter().filter(|&&m| m).count();
    let mut seen = vec![false; mask.len()];
    let mut points = Vec::new();
    let [si, sj, sk] = start;
    if si < n0 && sj < n1 && sk < n2 && mask[index(si, sj, sk)] {
        let mut stack = vec![(si, sj, sk)];
        seen[index(si, sj, sk)] = true;
        while let Some((i, j, k)) = stack.pop() {
            points.push(Vector3::new(a0[i], a1[j], a2[k]));
            let neighbours = [
                (i.wrapping_sub(1), j, k),
                (i + 1, j, k),
                (i, j.wrapping_sub(1), k),
                (i, j + 1, k),
                (i, j, k.wrapping_sub(1)),
                (i, j, k + 1),
            ];
            for (ni, nj, nk) in neighbours {
                if ni < n0 && nj < n1 && nk < n2 {
                    let at = index(ni, nj, nk);
                    if mask[at] && !seen[at] {
                        seen[at] = true;
                        stack.push((ni, nj, nk));
                    }
                }
            }
        }
    }
    let bounds = points.iter().fold(None, |acc: Option<[Vector3; 2]>, p| {
        Some(match acc {
            None => [*p, *p],
            Some([lo, hi]) => [lo.inf(p), hi.sup(p)],
        })
    });
    SampledWorkspace {
        resolution,
        disconnected: total - points.len(),
        points,
        cells: mask.len(),
        bounds,
    }
}

/// A box (home-relative, metres) that holds every reachable platform position at rotation
/// `r`: each joint `P = T + R p` lies within `l_max` of its slideway segment, and, for
/// horizontal slideways, each carriage's travel confines `T` to a slab across its slideway;
/// the box holds the slabs' intersection.
fn position_box(platform: &Platform, r: &crate::math::Matrix3) -> [Vector3; 2] {
    let home = Vector3::new(0.0, 0.0, platform.home_height());
    let l_max = platform.leg_length_range()[1];
    let mut lo = Vector3::repeat(Real::NEG_INFINITY);
    let mut hi = Vector3::repeat(Real::INFINITY);
    let mut slabs = Vec::new();
    for (s, p) in platform.slideways().iter().zip(platform.platform_joints()) {
        let m = r * p;
        let end = s.end();
        for axis in 0..3 {
            lo[axis] = lo[axis].max(s.start[axis].min(end[axis]) - l_max - m[axis]);
            hi[axis] = hi[axis].min(s.start[axis].max(end[axis]) + l_max - m[axis]);
        }
        // 0 <= (T + m - a)·u <= S  <=>  a·u - m·u <= T·u <= a·u - m·u + S
        let offset = (s.start - m).dot(&s.direction);
        slabs.push((s.direction, offset, offset + s.length));
    }
    if slabs.iter().all(|(u, _, _)| u.z.abs() < 1e-12) {
        let mut xy_lo = [Real::INFINITY; 2];
        let mut xy_hi = [Real::NEG_INFINITY; 2];
        let mut any = false;
        for (i, (ui, lo_i, hi_i)) in slabs.iter().enumerate() {
            for (uj, lo_j, hi_j) in slabs.iter().skip(i + 1) {
                let det = ui.x * uj.y - ui.y * uj.x;
                if det.abs() < 1e-9 {
                    continue;
                }
                for ci in [*lo_i, *hi_i] {
                    for cj in [*lo_j, *hi_j] {
                        let x = (ci * uj.y - cj * ui.y) / det;
                        let y = (ui.x * cj - uj.x * ci) / det;
                        let inside = slabs.iter().all(|(u, a, b)| {
                            let t = u.x * x + u.y * y;
                            t >= a - 1e-9 && t <= b + 1e-9
                        });
                        if inside {
                            any = true;
                            xy_lo = [xy_lo[0].min(x), xy_lo[1].min(y)];
                            xy_hi = [xy_hi[0].max(x), xy_hi[1].max(y)];
                        }
                    }
                }
            }
        }
        if any {
            for axis in 0..2 {
                lo[axis] = lo[axis].max(xy_lo[axis]);
                hi[axis] = hi[axis].min(xy_hi[axis]);
            }
        }
    }
    [lo - home, hi - home]
}

/// The constant-orientation workspace: the platform positions (home-relative, on a grid of
/// spacing `resolution` metres aligned on home) reachable with the platform held at
/// `orientation = [roll, pitch, yaw]` (radians) and connected to the home position (or to
/// the grid point nearest it). Runs on all cores; `progress` gets the fraction done.
#[must_use]
pub fn constant_orientation_workspace(
    platform: &Platform,
    orientation: [Real; 3],
    resolution: Real,
    progress: &(dyn Fn(Real) + Sync),
) -> SampledWorkspace {
    let [roll, pitch, yaw] = orientation;
    let r = crate::math::rotation_from_euler(roll, pitch, yaw);
    let [lo, hi] = position_box(platform, &r);
    let xs = grid_axis(lo.x, hi.x, resolution);
    let ys = grid_axis(lo.y, hi.y, resolution);
    let zs = grid_axis(lo.z.min(0.0), hi.z.max(0.0), resolution);
    let nearest = |axis: &[Real]| {
        axis.iter()
            .enumerate()
            .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map_or(0, |(i, _)| i)
    };
    let start = [nearest(&xs), nearest(&ys), nearest(&zs)];
    sample_connected(
        [&xs, &ys, &zs],
        start,
        resolution,
        &|x, y, z| is_reachable(platform, &Pose::new(x, y, z, roll, pitch, yaw)),
        progress,
    )
}

/// The orientation workspace: the orientations `(roll, pitch, yaw)` (a grid of spacing
/// `resolution` radians through 0, each angle within ±180°) reachable with the platform
/// origin held at `position` (home-relative, metres) and connected to the zero orientation.
/// Runs on all cores; `progress` gets the fraction done.
#[must_use]
pub fn orientation_workspace(
    platform: &Platform,
    position: Vector3,
    resolution: Real,
    progress: &(dyn Fn(Real) + Sync),
) -> SampledWorkspace {
    let limit = std::f64::consts::PI - 1e-12;
    let angles = grid_axis(-limit, limit, resolution);
    let angles: Vec<Real> = angles.into_iter().filter(|a| a.abs() <= limit).collect();
    let zero = angles
        .iter()
        .position(|a| a.abs() < 0.5 * resolution)
        .unwrap_or(0);
    sample_connected(
        [&angles, &angles, &angles],
        [zero; 3],
        resolution,
        &|roll, pitch, yaw| {
            is_reachable(
                platform,
                &Pose::new(position.x, position.y, position.z, roll, pitch, yaw),
            )
        },
        progress,
    )
}

/// The dexterity of a pose: the condition number of the Jacobian made dimensionless by the
/// characteristic length `r_p` (its angular columns divided by `r_p`), and its inverse
/// (1 is isotropic, 0 singular). `None` when the pose is unreachable or not finite.
#[must_use]
pub fn dexterity(platform: &Platform, pose: &Pose) -> Option<(Real, Real)> {
    if !is_reachable(platform, pose) {
        return None;
    }
    let j = jacobian(platform, pose).ok()?;
    let scaled = crate::kinematics::jacobian::scaled_jacobian(platform, &j);
    let k = condition_number(&scaled);
    Some((k, if k.is_finite() { 1.0 / k } else { 0.0 }))
}

/// One sample of a dexterity map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DexteritySample {
    /// The pose (home-relative).
    pub pose: Pose,
    /// Condition number of the scaled Jacobian (see [`dexterity`]).
    pub condition: Real,
    /// Its inverse.
    pub inverse_condition: Real,
}

/// The dexterity at each reachable pose of a list (on all cores), and the least inverse
/// condition number among them (`None` when none is reachable).
#[must_use]
pub fn dexterity_map(
    platform: &Platform,
    poses: &[Pose],
) -> (Vec<DexteritySample>, Option<DexteritySample>) {
    let samples: Vec<DexteritySample> = poses
        .par_iter()
        .filter_map(|pose| {
            dexterity(platform, pose).map(|(condition, inverse_condition)| DexteritySample {
                pose: *pose,
                condition,
                inverse_condition,
            })
        })
        .collect();
    let least = samples
        .iter()
        .copied()
        .min_by(|a, b| a.inverse_condition.total_cmp(&b.inverse_condition));
    (samples, least)
}
