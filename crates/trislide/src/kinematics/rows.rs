//! Inverse kinematics of many poses at once, for arrays: four poses at a time in SIMD lanes.
//!
//! [`inverse_kinematics_rows`] reads poses as rows `[x, y, z mm, roll, pitch, yaw deg]`
//! (home-relative, as in the description files and the CSV) and writes, for every row, what
//! [`inverse_kinematics`] gives one pose: the joint vector (mm,
//! reading offsets added), each leg's tilt and cone angle (degrees), each joint's margin to
//! the nearer end of its range (mm) and whether every limit holds; each output is optional
//! ([`IkRowsOut`]), and only what the outputs asked for and the machine's limits need is
//! computed (the tilt's `atan2` and the cone's `acos` only where asked for or limited), so
//! joints and reachability alone cost about half of every output. The sign of `det J` at each
//! pose (which tells a pose beyond a parallel singularity from home) is one more output, per
//! row by the scalar Jacobian, only when asked for. It is the same closed form
//! (SPEC.md "Inverse kinematics"; paper eqs. 3-6) evaluated on four poses at once in
//! `wide::f64x4` (two SSE2 registers in a baseline x86-64 build, one AVX register with FMA
//! where the build targets them), with no per-pose allocation. Each leg is taken in its
//! slideway's orthonormal frame `(u_i, v_i, n_i)`: with `r = P_i - a_i`, the carriage travel
//! is `d_i = r·u_i`, the leg is `(r·v_i, r·n_i)` in the plane across the slideway, so that
//! `l_i = |(r·v_i, r·n_i)|` and the tilt is `atan2(r·n_i, r·v_i)` without a unit vector.
//!
//! The sines and cosines of the Euler angles (Cody-Waite reduction by π/2, Cephes'
//! polynomials), the tilt's `atan2` (Cephes' rational `atan`) and the cone's `acos` (Cephes'
//! rational `asin`, by the half angle near ±1) are
//! written here in floating-point lane operations; they agree with libm to a few units in
//! the last place (tested). Joint values therefore agree with
//! [`inverse_kinematics`] to about 1e-12 mm, not bit for bit, and
//! a pose's reachability can differ only when a value lies within that rounding of a limit.
//!
//! A group of four that holds a pose the lanes do not take (a component that is not finite,
//! an angle beyond ±10⁶ degrees, joint values that overflow) is solved one pose at a time by
//! [`inverse_kinematics`], so such rows and their errors are
//! exactly the scalar path's. The leg-clearance limit (a distance between segments, with
//! branches) is checked per pose by [`segment_distance`] when the
//! machine sets it.

use wide::f64x4;

use super::inverse::{inverse_kinematics, segment_distance};
use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::math::{Real, Vector3};
use crate::pose::Pose;

/// Where [`inverse_kinematics_rows`] writes its answers: row-major buffers of `n` rows, each
/// optional. Only the outputs given are written, and only what they need is computed (a
/// leg's tilt and cone angle are computed when asked for or when the machine limits them);
/// reachability is decided on every limit whether or not it is written.
///
/// A row that cannot be solved has every value NaN and is not reachable.
#[derive(Debug, Default)]
pub struct IkRowsOut<'a> {
    /// `n × 6`: `d1, d2, d3, l1, l2, l3` in mm (reading offsets added); NaN for a row that
    /// could not be solved.
    pub joints_mm: Option<&'a mut [Real]>,
    /// `n × 3`: each leg's tilt θ_i about its slideway (degrees; see
    /// [`LegState::tilt`](super::LegState::tilt)).
    pub tilt_deg: Option<&'a mut [Real]>,
    /// `n × 3`: each leg's angle to its spherical joint's cone axis (degrees; see
    /// [`LegState::cone_angle`](super::LegState::cone_angle)).
    pub cone_deg: Option<&'a mut [Real]>,
    /// `n × 6`: each carriage's, then each leg's distance to the nearer end of its range
    /// (mm, negative outside), on the geometric values as
    /// [`InverseKinematics`](super::InverseKinematics)'s margins.
    pub margin_mm: Option<&'a mut [Real]>,
    /// `n`: whether every limit holds.
    pub reachable: Option<&'a mut [bool]>,
    /// `n`: the sign of `det J` at the pose ([`jacobian`](super::jacobian::jacobian)): `1` or `-1`, `0`
    /// where `J` is singular or the row could not be solved. A pose whose sign is not home's
    /// lies beyond a parallel singularity from home: the machine cannot reach it in its own
    /// assembly mode, and the forward kinematics of its joints gives the own-mode pose
    /// instead. Computed per row (the Jacobian and its LU) only when this buffer is given.
    pub det_sign: Option<&'a mut [i8]>,
}

impl<'a> IkRowsOut<'a> {
    /// Every output, into these buffers.
    #[must_use]
    pub fn all(
        joints_mm: &'a mut [Real],
        tilt_deg: &'a mut [Real],
        cone_deg: &'a mut [Real],
        margin_mm: &'a mut [Real],
        reachable: &'a mut [bool],
    ) -> Self {
        Self {
            joints_mm: Some(joints_mm),
            tilt_deg: Some(tilt_deg),
            cone_deg: Some(cone_deg),
            margin_mm: Some(margin_mm),
            reachable: Some(reachable),
            det_sign: None,
        }
    }

    /// Which outputs are given.
    fn wanted(&self) -> Wanted {
        Wanted {
            joints: self.joints_mm.is_some(),
            tilt: self.tilt_deg.is_some(),
            cone: self.cone_deg.is_some(),
            margin: self.margin_mm.is_some(),
        }
    }
}

/// What a group must compute and keep beyond reachability.
#[derive(Debug, Clone, Copy)]
struct Wanted {
    joints: bool,
    tilt: bool,
    cone: bool,
    margin: bool,
}

/// A row that is not reachable, as [`inverse_kinematics_rows`] reports it.
#[derive(Debug, Clone, PartialEq)]
pub enum RowProblem {
    /// The row's pose violates some limit; its values are written.
    Unreachable,
    /// The row could not be solved (not finite, or its joint values overflow): the error of
    /// [`inverse_kinematics`]. Its outputs are NaN.
    Invalid(Error),
}

/// Lanes a group: the width of `f64x4`.
const LANES: usize = 4;

/// The largest angle (degrees) the lanes' sine and cosine take; beyond, the scalar path.
const MAX_LANE_ANGLE_DEG: Real = 1e6;

/// Inverse kinematics of `n` poses (rows of `[x, y, z mm, roll, pitch, yaw deg]`,
/// home-relative), written into `out` (see the [module](self) documentation); returns the
/// rows that are not reachable, in order, with why.
///
/// # Errors
/// [`Error::InvalidInput`] when `poses` is not a whole number of rows of six, or a buffer of
/// `out` does not hold exactly `n` rows of its width. Rows that cannot be solved are not
/// errors of the call: they come back as [`RowProblem::Invalid`].
///
/// # Example
/// ```
/// use trislide::Platform;
/// use trislide::kinematics::rows::{IkRowsOut, inverse_kinematics_rows};
/// let machine = Platform::paper_optimum();
/// let poses = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 400.0, 0.0, 0.0, 0.0];
/// // Only the joints and reachability: nothing else is computed or written.
/// let (mut joints, mut reachable) = ([0.0; 12], [false; 2]);
/// let problems = inverse_kinematics_rows(&machine, &poses, IkRowsOut {
///     joints_mm: Some(&mut joints),
///     reachable: Some(&mut reachable),
///     ..IkRowsOut::default()
/// }).unwrap();
/// // Home: every carriage mid-travel (135 mm); 400 mm up is beyond the legs' stroke.
/// assert!((joints[0] - 135.0).abs() < 1e-9);
/// assert_eq!(reachable, [true, false]);
/// assert_eq!(problems.len(), 1);
/// assert_eq!(problems[0].0, 1);
/// ```
pub fn inverse_kinematics_rows(
    platform: &Platform,
    poses: &[Real],
    mut out: IkRowsOut<'_>,
) -> Result<Vec<(usize, RowProblem)>> {
    if !poses.len().is_multiple_of(6) {
        return Err(Error::InvalidInput {
            what: "poses".into(),
            reason: format!("holds {} numbers, not rows of 6", poses.len()),
        });
    }
    let n = poses.len() / 6;
    for (what, len, width) in [
        ("joints_mm", out.joints_mm.as_ref().map(|b| b.len()), 6),
        ("tilt_deg", out.tilt_deg.as_ref().map(|b| b.len()), 3),
        ("cone_deg", out.cone_deg.as_ref().map(|b| b.len()), 3),
        ("margin_mm", out.margin_mm.as_ref().map(|b| b.len()), 6),
        ("reachable", out.reachable.as_ref().map(|b| b.len()), 1),
        ("det_sign", out.det_sign.as_ref().map(|b| b.len()), 1),
    ] {
        let Some(len) = len else { continue };
        if len != n * width {
            return Err(Error::InvalidInput {
                what: what.into(),
                reason: format!("holds {len} values, not {n} rows of {width}"),
            });
        }
    }
    let lanes = Lanes::new(platform);
    let wanted = out.wanted();
    let mut problems = Vec::new();
    let mut group = Group::default();
    for start in (0..n).step_by(LANES) {
        let rows = LANES.min(n - start);
        let input = &poses[6 * start..6 * (start + rows)];
        // A partial group at the end is padded with home poses.
        let mut padded;
        let whole = match input.first_chunk() {
            Some(whole) if rows == LANES => whole,
            _ => {
                padded = [0.0; 6 * LANES];
                padded[..input.len()].copy_from_slice(input);
                &padded
            }
        };
        if lanes.solve(whole, wanted, &mut group) {
            if let Some(joints) = out.joints_mm.as_deref_mut() {
                put(&mut joints[6 * start..], &group.joints, 6 * rows);
            }
            if let Some(margin) = out.margin_mm.as_deref_mut() {
                put(&mut margin[6 * start..], &group.margin, 6 * rows);
            }
            if let Some(tilt) = out.tilt_deg.as_deref_mut() {
                put(&mut tilt[3 * start..], &group.tilt, 3 * rows);
            }
            if let Some(cone) = out.cone_deg.as_deref_mut() {
                put(&mut cone[3 * start..], &group.cone, 3 * rows);
            }
            for k in 0..rows {
                let reachable = group.reachable[k]
                    && lanes
                        .clearance
                        .is_none_or(|clearance| group.clear_of_each_other(k, clearance));
                if let Some(out) = out.reachable.as_deref_mut() {
                    out[start + k] = reachable;
                }
                if !reachable {
                    problems.push((start + k, RowProblem::Unreachable));
                }
            }
        } else {
            for (k, pose) in input.chunks_exact(6).enumerate() {
                if let Some(problem) = scalar_row(platform, pose, start + k, &mut out) {
                    problems.push((start + k, problem));
                }
            }
        }
        if let Some(signs) = out.det_sign.as_deref_mut() {
            for (k, pose) in input.chunks_exact(6).enumerate() {
                signs[start + k] = det_sign_of_row(platform, pose);
            }
        }
    }
    Ok(problems)
}

/// The sign of `det J` at a row's pose: `1`, `-1`, or `0` (singular, or not solvable).
fn det_sign_of_row(platform: &Platform, pose: &[Real]) -> i8 {
    let mm_deg: [Real; 6] = std::array::from_fn(|c| pose[c]);
    super::jacobian::det_sign(platform, &Pose::from_mm_deg(mm_deg)).unwrap_or(0)
}

/// The first `len` values of `src` into the start of `dst`: a whole group's copy has a size
/// known when compiled.
#[inline(always)]
fn put<const N: usize>(dst: &mut [Real], src: &[Real; N], len: usize) {
    if len == N {
        if let Some(dst) = dst.first_chunk_mut::<N>() {
            *dst = *src;
        }
    } else {
        dst[..len].copy_from_slice(&src[..len]);
    }
}

/// One row by [`inverse_kinematics`], written into row `r` of `out`; its problem, if any.
fn scalar_row(
    platform: &Platform,
    pose: &[Real],
    r: usize,
    out: &mut IkRowsOut<'_>,
) -> Option<RowProblem> {
    let mm_deg: [Real; 6] = std::array::from_fn(|c| pose[c]);
    let solved = inverse_kinematics(platform, &Pose::from_mm_deg(mm_deg));
    let ik = solved.as_ref().ok();
    let leg = |i: usize, f: fn(&super::LegState) -> Real| ik.map_or(Real::NAN, |ik| f(&ik.legs[i]));
    if let Some(joints) = out.joints_mm.as_deref_mut() {
        let values = ik.map_or([Real::NAN; 6], |ik| ik.joints.to_mm());
        joints[6 * r..6 * r + 6].copy_from_slice(&values);
    }
    if let Some(tilt) = out.tilt_deg.as_deref_mut() {
        for i in 0..3 {
            tilt[3 * r + i] = leg(i, |l| l.tilt().to_degrees());
        }
    }
    if let Some(cone) = out.cone_deg.as_deref_mut() {
        for i in 0..3 {
            cone[3 * r + i] = leg(i, |l| l.cone_angle().to_degrees());
        }
    }
    if let Some(margin) = out.margin_mm.as_deref_mut() {
        for i in 0..3 {
            margin[6 * r + i] = ik.map_or(Real::NAN, |ik| ik.slide_margin[i] * 1000.0);
            margin[6 * r + 3 + i] = ik.map_or(Real::NAN, |ik| ik.leg_margin[i] * 1000.0);
        }
    }
    let reachable = ik.is_some_and(super::InverseKinematics::is_reachable);
    if let Some(out) = out.reachable.as_deref_mut() {
        out[r] = reachable;
    }
    match solved {
        Ok(_) => (!reachable).then_some(RowProblem::Unreachable),
        Err(error) => Some(RowProblem::Invalid(error)),
    }
}

/// The machine's constants, splatted across the lanes.
struct Lanes {
    home_height: f64x4,
    legs: [LegConstants; 3],
    l_min: f64x4,
    l_max: f64x4,
    cone_limit: Option<f64x4>,
    tilt_range: Option<[f64x4; 2]>,
    clearance: Option<Real>,
}

struct LegConstants {
    joint: [f64x4; 3],
    cone_axis: [f64x4; 3],
    start: [f64x4; 3],
    direction: [f64x4; 3],
    upright: [f64x4; 3],
    tilt_reference: [f64x4; 3],
    length: f64x4,
    slide_offset: f64x4,
    leg_offset: f64x4,
}

fn splat3(v: &Vector3) -> [f64x4; 3] {
    [f64x4::splat(v.x), f64x4::splat(v.y), f64x4::splat(v.z)]
}

/// The answers of one group of four poses, row-major as in the outputs.
#[derive(Default)]
struct Group {
    joints: [Real; 6 * LANES],
    tilt: [Real; 3 * LANES],
    cone: [Real; 3 * LANES],
    margin: [Real; 6 * LANES],
    reachable: [bool; LANES],
    /// Each leg's carriage point `b_i` and joint `P_i` (metres, `{B}`), lane by lane: kept
    /// only when the machine has a leg clearance to check.
    carriage: [[[Real; LANES]; 3]; 3],
    joint: [[[Real; LANES]; 3]; 3],
}

/// Column `c` of a row-major group of rows `width` wide: lane `k` into row `k`.
#[inline(always)]
fn scatter<const N: usize>(rows: &mut [Real; N], width: usize, c: usize, v: f64x4) {
    let lanes = v.to_array();
    for (k, value) in lanes.into_iter().enumerate() {
        rows[width * k + c] = value;
    }
}

impl Group {
    /// Whether lane `k`'s legs keep `clearance` (metres) from each other, as
    /// [`inverse_kinematics`] checks it.
    fn clear_of_each_other(&self, k: usize, clearance: Real) -> bool {
        let point = |points: &[[[Real; LANES]; 3]; 3], i: usize| {
            Vector3::new(points[i][0][k], points[i][1][k], points[i][2][k])
        };
        [(0, 1), (1, 2), (0, 2)].iter().all(|&(i, j)| {
            segment_distance(
                point(&self.carriage, i),
                point(&self.joint, i),
                point(&self.carriage, j),
                point(&self.joint, j),
            ) >= clearance
        })
    }
}

impl Lanes {
    fn new(platform: &Platform) -> Self {
        let offsets = platform.reading_offsets();
        let [l_min, l_max] = platform.leg_length_range();
        let limits = platform.limits();
        Self {
            home_height: f64x4::splat(platform.home_height()),
            legs: std::array::from_fn(|i| {
                let s = &platform.slideways()[i];
                LegConstants {
                    joint: splat3(&platform.platform_joints()[i]),
                    cone_axis: splat3(&platform.cone_axes()[i]),
                    start: splat3(&s.start),
                    direction: splat3(&s.direction),
                    upright: splat3(&s.upright),
                    tilt_reference: splat3(&s.tilt_reference),
                    length: f64x4::splat(s.length),
                    slide_offset: f64x4::splat(offsets.slide[i]),
                    leg_offset: f64x4::splat(offsets.leg[i]),
                }
            }),
            l_min: f64x4::splat(l_min),
            l_max: f64x4::splat(l_max),
            cone_limit: limits.spherical_joint_cone.map(f64x4::splat),
            tilt_range: limits
                .leg_tilt_range
                .map(|[lo, hi]| [f64x4::splat(lo), f64x4::splat(hi)]),
            clearance: limits.leg_clearance,
        }
    }

    /// Solves four rows (padding rows are home) into `group`, computing what `wanted` asks for
    /// and what the limits need; false when some row needs the scalar path.
    #[inline]
    fn solve(&self, input: &[Real; 6 * LANES], wanted: Wanted, group: &mut Group) -> bool {
        let column = |c: usize| f64x4::from([input[c], input[6 + c], input[12 + c], input[18 + c]]);
        let [x, y, z, roll, pitch, yaw] = std::array::from_fn(column);
        let limit = f64x4::splat(MAX_LANE_ANGLE_DEG);
        let in_range =
            roll.abs().simd_le(limit) & pitch.abs().simd_le(limit) & yaw.abs().simd_le(limit);
        if !in_range.all() {
            return false;
        }
        // Pose::from_mm_deg and Pose::rotation (math::rotation_from_euler), lane by lane.
        let to_radians = f64x4::splat(std::f64::consts::PI / 180.0);
        let milli = f64x4::splat(1000.0);
        let (sr, cr) = sin_cos(roll * to_radians);
        let (sp, cp) = sin_cos(pitch * to_radians);
        let (sy, cy) = sin_cos(yaw * to_radians);
        let r = [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ];
        let origin = [x / milli, y / milli, self.home_height + z / milli];
        let rotate = |v: &[f64x4; 3]| -> [f64x4; 3] {
            std::array::from_fn(|row| r[row][0] * v[0] + r[row][1] * v[1] + r[row][2] * v[2])
        };
        let dot = |a: &[f64x4; 3], b: &[f64x4; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let zero = f64x4::ZERO;
        let one = f64x4::ONE;
        let mut reachable = zero.simd_eq(zero);
        let mut finite = reachable;
        let to_degrees = f64x4::splat(180.0 / std::f64::consts::PI);
        let tilt_needed = wanted.tilt || self.tilt_range.is_some();
        let cone_needed = wanted.cone || self.cone_limit.is_some();
        for (i, c) in self.legs.iter().enumerate() {
            let arm = rotate(&c.joint);
            // P_i - a_i, and its parts along the slideway's orthonormal frame (u_i, v_i, n_i):
            // the carriage's travel d_i along u_i, the leg b_i P_i = (v_i, n_i) parts.
            let relative: [f64x4; 3] = std::array::from_fn(|a| origin[a] + arm[a] - c.start[a]);
            let slide = dot(&relative, &c.direction);
            let along_v = dot(&relative, &c.upright);
            let along_n = dot(&relative, &c.tilt_reference);
            let length = along_v.mul_add(along_v, along_n * along_n).sqrt();
            let d = slide + c.slide_offset;
            let l = length + c.leg_offset;
            finite &= d.is_finite() & l.is_finite();
            if wanted.joints {
                scatter(&mut group.joints, 6, i, d * milli);
                scatter(&mut group.joints, 6, 3 + i, l * milli);
            }
            if wanted.margin {
                scatter(&mut group.margin, 6, i, slide.min(c.length - slide) * milli);
                scatter(
                    &mut group.margin,
                    6,
                    3 + i,
                    (length - self.l_min).min(self.l_max - length) * milli,
                );
            }
            reachable &= slide.simd_ge(zero)
                & slide.simd_le(c.length)
                & length.simd_ge(self.l_min)
                & length.simd_le(self.l_max);
            if tilt_needed {
                let tilt = atan2(along_n, along_v);
                if wanted.tilt {
                    scatter(&mut group.tilt, 3, i, tilt * to_degrees);
                }
                if let Some([lo, hi]) = self.tilt_range {
                    reachable &= !tilt.simd_lt(lo) & !tilt.simd_gt(hi);
                }
            }
            if cone_needed {
                let cone_axis = rotate(&c.cone_axis);
                let leg_along_cone =
                    slide.mul_neg_add(dot(&c.direction, &cone_axis), dot(&relative, &cone_axis));
                // A leg of no length takes the upright axis, as `inverse_kinematics` does.
                let cosine = length
                    .simd_gt(zero)
                    .select(leg_along_cone / length, dot(&c.upright, &cone_axis));
                let cone = acos(cosine.max(-one).min(one));
                if wanted.cone {
                    scatter(&mut group.cone, 3, i, cone * to_degrees);
                }
                if let Some(cone_limit) = self.cone_limit {
                    reachable &= !cone.simd_gt(cone_limit);
                }
            }
            if self.clearance.is_some() {
                for a in 0..3 {
                    group.carriage[i][a] = c.direction[a].mul_add(slide, c.start[a]).to_array();
                    group.joint[i][a] = (origin[a] + arm[a]).to_array();
                }
            }
        }
        if !finite.all() {
            return false;
        }
        let mask = reachable.to_bitmask();
        group.reachable = std::array::from_fn(|k| mask & (1 << k) != 0);
        true
    }
}

/// Rounds to the nearest integer (ties to even) for |v| < 2⁵¹: adding and taking away
/// 1.5 × 2⁵² leaves no fraction bits.
#[inline(always)]
fn round(v: f64x4) -> f64x4 {
    let magic = f64x4::splat(6_755_399_441_055_744.0);
    (v + magic) - magic
}

/// `(sin x, cos x)` for |x| below about 10⁹ radians: Cody-Waite reduction by π/2 and Cephes'
/// polynomials on [-π/4, π/4] (as Cephes' `sin.c`), in floating point only.
#[inline(always)]
fn sin_cos(x: f64x4) -> (f64x4, f64x4) {
    let q = round(x * f64x4::splat(std::f64::consts::FRAC_2_PI));
    // π/2 in three parts, the first two short enough that q times them is exact.
    let r = q.mul_neg_add(
        f64x4::splat(3.061_616_997_868_383e-17 * 2.0),
        q.mul_neg_add(
            f64x4::splat(7.946_627_356_147_928e-9 * 2.0),
            q.mul_neg_add(f64x4::splat(7.853_981_554_508_209e-1 * 2.0), x),
        ),
    );
    let r2 = r * r;
    let s = poly(r2, &SIN);
    let c = poly(r2, &COS);
    let s = (r * r2).mul_add(s, r);
    let c = (r2 * r2).mul_add(c, r2.mul_neg_add(f64x4::splat(0.5), f64x4::ONE));
    // The quadrant q mod 4 as -2..=2 (a tie rounds to ±2, the same quadrant).
    let m = q - f64x4::splat(4.0) * round(q * f64x4::splat(0.25));
    let odd = m.abs().simd_eq(f64x4::ONE);
    let sin = odd.select(c, s);
    let cos = odd.select(s, c);
    let half = f64x4::splat(0.5);
    let three_halves = f64x4::splat(1.5);
    let sin_negative = m.simd_lt(-half) | m.simd_gt(three_halves);
    let cos_negative = m.simd_gt(half) | m.simd_lt(-three_halves);
    (
        sin_negative.select(-sin, sin),
        cos_negative.select(-cos, cos),
    )
}

/// Cephes' `sin.c` coefficients: sin r = r + r³ (S0 + S1 r² + ... + S5 r¹⁰).
const SIN: [Real; 6] = [
    -1.666_666_666_666_663e-1,
    8.333_333_333_322_119e-3,
    -1.984_126_982_958_954e-4,
    2.755_731_362_138_572_5e-6,
    -2.505_074_776_285_780_7e-8,
    1.589_623_015_765_465_7e-10,
];

/// Cephes' `sin.c` coefficients: cos r = 1 - r²/2 + r⁴ (C0 + C1 r² + ... + C5 r¹⁰).
const COS: [Real; 6] = [
    4.166_666_666_666_659e-2,
    -1.388_888_888_887_305_6e-3,
    2.480_158_728_885_170_5e-5,
    -2.755_731_417_929_674e-7,
    2.087_570_084_197_473e-9,
    -1.135_853_652_138_768_2e-11,
];

/// `c[0] + c[1] v + ... + c[5] v⁵` by Horner's rule.
#[inline(always)]
fn poly(v: f64x4, c: &[Real; 6]) -> f64x4 {
    let mut p = f64x4::splat(c[5]);
    for &k in c[..5].iter().rev() {
        p = p.mul_add(v, f64x4::splat(k));
    }
    p
}

/// `atan2(y, x)` (radians, in (-π, π]): reduced to a ratio in [0, 1], then below tan(π/8) by
/// atan t = π/4 + atan((t - 1)/(t + 1)), and Cephes' `atan.c` rational form there. One
/// division for the ratio and one for the rational form.
#[inline(always)]
fn atan2(y: f64x4, x: f64x4) -> f64x4 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    // The part of π/2 that π/2 as a double leaves out (Cephes' MOREBITS).
    const MORE_BITS: Real = 6.123_233_995_736_766e-17;
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay.simd_gt(ax);
    let numerator = ax.min(ay);
    let denominator = ax.max(ay);
    let above = numerator.simd_gt(f64x4::splat(std::f64::consts::SQRT_2 - 1.0) * denominator);
    let a = above.select(numerator - denominator, numerator);
    let b = above.select(numerator + denominator, denominator);
    // (0, 0) gives 0, as libm's atan2.
    let b = b.simd_eq(f64x4::ZERO).select(f64x4::ONE, b);
    let z = a / b;
    let zz = z * z;
    let mut p = f64x4::splat(ATAN_P[4]);
    for &k in ATAN_P[..4].iter().rev() {
        p = p.mul_add(zz, f64x4::splat(k));
    }
    let mut q = zz + f64x4::splat(ATAN_Q[4]);
    for &k in ATAN_Q[..4].iter().rev() {
        q = q.mul_add(zz, f64x4::splat(k));
    }
    let mut angle = (p / q).mul_add(z * zz, z);
    angle += above.select(f64x4::splat(FRAC_PI_4 + 0.5 * MORE_BITS), f64x4::ZERO);
    angle = swap.select(
        f64x4::splat(FRAC_PI_2) - angle + f64x4::splat(MORE_BITS),
        angle,
    );
    angle = x
        .simd_lt(f64x4::ZERO)
        .select(f64x4::splat(PI) - angle, angle);
    y.simd_lt(f64x4::ZERO).select(-angle, angle)
}

/// Cephes' `atan.c` numerator P(z²), lowest power first.
const ATAN_P: [Real; 5] = [
    -6.485_021_904_942_025e1,
    -1.228_866_684_490_136_2e2,
    -7.500_855_792_314_705e1,
    -1.615_753_718_733_365e1,
    -8.750_608_600_031_904e-1,
];

/// Cephes' `atan.c` denominator Q(z²) without its leading 1, lowest power first.
const ATAN_Q: [Real; 5] = [
    1.945_506_571_482_614e2,
    4.853_903_996_359_137e2,
    4.328_810_604_912_903e2,
    1.650_270_098_316_988_5e2,
    2.485_846_490_142_306_4e1,
];

/// `acos c` (radians) for c in [-1, 1], by Cephes' `asin.c` rational forms: for |c| ≥ 0.625,
/// `acos |c| = 2 asin √((1 - |c|)/2)` with `1 - |c|` exact (the small angles of the cone,
/// where `1 - c²` would lose digits); below, `π/2 - asin c`. Both forms share one division,
/// and the square root runs beside it.
#[inline(always)]
fn acos(c: f64x4) -> f64x4 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let abs = c.abs();
    let big = abs.simd_ge(f64x4::splat(0.625));
    let x = big.select(f64x4::ONE - abs, abs * abs);
    // c[0] + c[1] x + ..., with a leading 1 above the last coefficient when `monic`.
    let horner = |coefficients: &[Real], monic: bool| {
        let (mut p, rest) = if monic {
            (f64x4::ONE, coefficients)
        } else {
            let (last, rest) = coefficients.split_last().unwrap_or((&0.0, &[]));
            (f64x4::splat(*last), rest)
        };
        for &k in rest.iter().rev() {
            p = p.mul_add(x, f64x4::splat(k));
        }
        p
    };
    let numerator = big.select(horner(&ASIN_R, false), horner(&ASIN_P, false));
    let denominator = big.select(horner(&ASIN_S, true), horner(&ASIN_Q, true));
    let y = numerator / denominator * x;
    let root = (x + x).sqrt();
    let near_one = root.mul_add(y, root);
    let small = abs.mul_add(y, abs);
    let near_one = c
        .simd_lt(f64x4::ZERO)
        .select(f64x4::splat(PI) - near_one, near_one);
    let small = f64x4::splat(FRAC_PI_2) - c.simd_lt(f64x4::ZERO).select(-small, small);
    big.select(near_one, small)
}

/// Cephes' `asin.c` numerator for |c| ≥ 0.625, in `1 - |c|`, lowest power first.
const ASIN_R: [Real; 5] = [
    2.853_665_548_261_061_5e1,
    -2.556_901_049_652_824_6e1,
    6.968_710_824_104_713,
    -5.634_242_780_008_963e-1,
    2.967_721_961_301_243e-3,
];

/// Cephes' `asin.c` denominator for |c| ≥ 0.625 without its leading 1, lowest power first.
const ASIN_S: [Real; 4] = [
    3.424_398_657_913_078_6e2,
    -3.838_770_957_603_691e2,
    1.470_656_354_026_815e2,
    -2.194_779_531_642_920_6e1,
];

/// Cephes' `asin.c` numerator for |c| < 0.625, in `c²`, lowest power first.
const ASIN_P: [Real; 6] = [
    -8.198_089_802_484_825,
    1.956_261_983_317_594_7e1,
    -1.626_247_967_210_700_2e1,
    5.444_622_390_564_711,
    -6.019_598_008_014_124e-1,
    4.253_011_369_004_428e-3,
];

/// Cephes' `asin.c` denominator for |c| < 0.625 without its leading 1, lowest power first.
const ASIN_Q: [Real; 5] = [
    -4.918_853_881_490_881e1,
    1.395_105_614_657_485_7e2,
    -1.471_791_292_232_726e2,
    7.049_610_280_856_842e1,
    -1.474_091_372_988_853_8e1,
];

#[cfg(test)]
mod tests {
    use super::*;

    /// The largest error of `f` against `reference` over `samples`, in units of the
    /// reference's last place (at least 2⁻⁵² absolute, for results near zero).
    fn worst_ulps(
        samples: &[Real],
        f: impl Fn(f64x4) -> f64x4,
        reference: impl Fn(Real) -> Real,
    ) -> Real {
        samples
            .chunks_exact(4)
            .flat_map(|c| {
                let got = f(f64x4::from([c[0], c[1], c[2], c[3]])).to_array();
                (0..4).map(move |k| (c[k], got[k])).collect::<Vec<_>>()
            })
            .map(|(v, got)| {
                let want = reference(v);
                let ulp = (want.abs() * Real::EPSILON).max(Real::EPSILON);
                (got - want).abs() / ulp
            })
            .fold(0.0, Real::max)
    }

    fn spread(lo: Real, hi: Real, n: usize) -> Vec<Real> {
        (0..n)
            .map(|k| lo + (hi - lo) * k as Real / (n - 1) as Real)
            .collect()
    }

    #[test]
    fn sine_and_cosine_agree_with_libm_to_a_few_ulps() {
        let mut angles = spread(-40.0, 40.0, 400_004);
        angles.extend(spread(-1e6_f64.to_radians(), 1e6_f64.to_radians(), 100_000));
        // Multiples of π/2 and their neighbours: the quadrant boundaries.
        for k in -2000..2000 {
            let edge = k as Real * std::f64::consts::FRAC_PI_2;
            angles.extend([edge, edge + 1e-12, edge - 1e-12, edge + 0.785]);
        }
        let sin = worst_ulps(&angles, |v| sin_cos(v).0, libm::sin);
        let cos = worst_ulps(&angles, |v| sin_cos(v).1, libm::cos);
        assert!(sin < 4.0, "sin is {sin} ulps off");
        assert!(cos < 4.0, "cos is {cos} ulps off");
    }

    #[test]
    fn atan2_agrees_with_libm_in_every_octant() {
        let mut ys = Vec::new();
        let mut xs = Vec::new();
        for k in 0..200_000 {
            let angle = -3.2 + 6.4 * k as Real / 200_000.0;
            let radius = 0.5 + (k % 7) as Real;
            ys.push(radius * angle.sin());
            xs.push(radius * angle.cos());
        }
        let got: Vec<Real> = ys
            .chunks_exact(4)
            .zip(xs.chunks_exact(4))
            .flat_map(|(y, x)| {
                atan2(
                    f64x4::from([y[0], y[1], y[2], y[3]]),
                    f64x4::from([x[0], x[1], x[2], x[3]]),
                )
                .to_array()
            })
            .collect();
        for ((y, x), got) in ys.iter().zip(&xs).zip(&got) {
            let want = libm::atan2(*y, *x);
            assert!(
                (got - want).abs() <= 4.0 * Real::EPSILON * want.abs().max(1e-3),
                "atan2({y}, {x}) = {got}, libm {want}"
            );
        }
        assert_eq!(atan2(f64x4::ZERO, f64x4::ZERO).to_array(), [0.0; 4]);
        assert_eq!(
            atan2(f64x4::ZERO, f64x4::splat(-1.0)).to_array(),
            [std::f64::consts::PI; 4]
        );
    }

    #[test]
    fn acos_agrees_with_libm_from_minus_one_to_one() {
        let mut cosines = spread(-1.0, 1.0, 200_000);
        // Small angles, where the cone angle usually is.
        cosines.extend((0..4000).map(|k| (k as Real * 1e-4).cos()));
        let worst = cosines
            .chunks_exact(4)
            .flat_map(|c| {
                let got = acos(f64x4::from([c[0], c[1], c[2], c[3]])).to_array();
                (0..4).map(move |k| (c[k], got[k])).collect::<Vec<_>>()
            })
            .map(|(c, got)| {
                (got - libm::acos(c)).abs() / (libm::acos(c) * Real::EPSILON).max(Real::EPSILON)
            })
            .fold(0.0, Real::max);
        assert!(worst < 6.0, "acos is {worst} ulps off");
    }
}
