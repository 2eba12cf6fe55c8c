//! Every forward-kinematics solution (assembly mode) of a joint vector (SPEC.md "Forward
//! kinematics").
//!
//! Given `q`, spherical joint `i` lies on a circle: `P_i(θ_i) = b_i + l_i (cos θ_i v_i + sin θ_i
//! n_i)`, centre `b_i` on the slideway, in the plane normal to `u_i`. The three joints must keep
//! the platform's side lengths, `|P_i - P_j| = |p_i - p_j|`: three equations in the three tilt
//! angles. With `t_i = tan(θ_i / 2)` each is biquadratic in its two unknowns. Eliminating `t_2`
//! (Sylvester resultant of two quadratics) leaves a quartic in `t_3` whose coefficients are
//! quartics in `t_1`; eliminating `t_3` against the third equation (the 6×6 Sylvester determinant)
//! leaves one polynomial in `t_1` of degree at most 16. Its coefficients are found by evaluating
//! that determinant at the 17th roots of unity (half of them, the rest by conjugate symmetry, the
//! coefficients being real) and interpolating (a discrete Fourier transform). Its real roots are
//! isolated by Descartes' rule of signs on its Bernstein form (the count of sign changes of the
//! coefficients on an interval bounds the roots there, and is exact for none or one), halving by de
//! Casteljau until each part holds at most one, in `t_1` on `[-1.125, 1.125]` and in `1/t_1` (the
//! reversed polynomial) on the same interval. A part with two sign changes whose derivative's
//! coefficients change sign once has one turning point: Newton on `p'` finds it, and the sign of
//! `p` there gives two brackets or none (a close pair, as a symmetric machine's modes come near
//! home, takes a few steps instead of a halving per digit of its separation); a complex pair there
//! within 0.01 of the axis (by the parabola through the turning point) gives its real part as a
//! candidate, and a value there within the monomial form's rounding of zero leaves the decision to
//! the halving. Each single root is refined by Newton's steps kept in its bracket, four roots at a
//! time in the lanes of an `f64x4`. Complex roots are never computed. Where the isolation meets a
//! cluster of roots or a complex pair near the real axis (a multiple root smeared by rounding: two
//! interval halves that lose a pair of roots their parent counted, when it is narrower than 0.02; a
//! root that rounding alone could move by 0.003; two roots no interval of 1e-10 separates), every
//! complex root is found instead by the Aberth-Ehrlich iteration (on the stack; starts on circles
//! from the Newton polygon, the polynomial evaluated by an even/odd Clenshaw-style split whose four
//! recurrences run in the lanes of one `f64x4`, the sum over the other roots four at a time; a root
//! far from the real axis stops once its step is small against its distance from it, since it is
//! only ever dropped); there the near-real roots are candidates, and so is the mean of each cluster
//! of near-real roots. Few joint vectors take that way: 5 of 3 000 random ones of the kinematics
//! box, 4 of 3 000 of the ±50 mm/° box. Against the Aberth-Ehrlich iteration on every row, 9 000
//! random joint vectors (the kinematics box, the ±50 mm/° box and a wider one) gave the same modes
//! but in two rows: a mirror pair more in one, a mirror pair fewer in the other, where the platform
//! nears flat in the slideways' plane (an eightfold cluster whose rounding leaves a complex pair
//! 0.05 off the axis, caught there by the cluster-mean candidate). Each candidate, and a tilt of
//! 180° for leg 1 (the root at infinity of the half-angle substitution), gives `t_3` and `t_2` back
//! from the quadratics, all held as `(sin θ/2, cos θ/2)` so that 180° is an ordinary value; the
//! pairs that nearly close the third side are polished by Newton in the three tilt angles (the
//! analytic 3×3 Jacobian), then, if rounding is left, on the six joint constraints; candidates that
//! do not satisfy the joint constraints to 1 nm are dropped, and duplicates merged. Each mode's
//! residual and the sign of its `det J` are taken at its placement (no Euler angles on the way
//! back).

use nalgebra::Complex;
use wide::{f64x2, f64x4};

use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::forward::{FkOptions, forward_kinematics_with};
use crate::kinematics::jacobian::jacobian_of_legs;
use crate::kinematics::{LegState, Placement, legs_at};
use crate::math::{Matrix3, Matrix6, Real, Vector3};
use crate::pose::{JointVector, Pose};

type C = Complex<Real>;

/// One assembly mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssemblyMode {
    /// The pose (home-relative).
    pub pose: Pose,
    /// Largest joint error `max |q(pose) - q|`, metres.
    pub residual: Real,
    /// Sign of `det J` at the pose: which side of the parallel singularity (the branch).
    pub det_sign: i8,
    /// The same pose as the solver holds it (platform origin and rotation in `{B}`), for
    /// [`crate::kinematics::inverse::inverse_kinematics_at`] without the Euler angles.
    pub placement: Placement,
}

/// The circle each joint lies on, and the pairwise distances.
struct Circles {
    centre: [Vector3; 3],
    radius: [Real; 3],
    upright: [Vector3; 3],
    outward: [Vector3; 3],
    side: [[Real; 3]; 3],
    /// A length of the problem's size (metres): the largest radius, side or centre distance.
    size: Real,
}

impl Circles {
    fn new(platform: &Platform, q: &JointVector) -> Self {
        let s = platform.slideways();
        let p = platform.platform_joints();
        let mut side = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                side[i][j] = (p[i] - p[j]).norm();
            }
        }
        let centre: [Vector3; 3] = std::array::from_fn(|i| s[i].point_at(q.slide[i]));
        let size = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| side[i][j].max((centre[i] - centre[j]).norm()))
            .chain(q.leg.iter().map(|l| l.abs()))
            .fold(Real::MIN_POSITIVE, Real::max);
        Self {
            centre,
            radius: q.leg,
            upright: std::array::from_fn(|i| s[i].upright),
            outward: std::array::from_fn(|i| s[i].tilt_reference),
            side,
            size,
        }
    }

    fn point_at(&self, i: usize, h: HalfAngle) -> Vector3 {
        let (c, s) = h.full();
        self.centre[i] + (self.upright[i] * c + self.outward[i] * s) * self.radius[i]
    }

    /// The three joint points at the angles, given as `(cos θ_i, sin θ_i)`, and their
    /// derivatives `dP_i/dθ_i`.
    fn points_and_tangents(&self, cs: &[(Real, Real); 3]) -> ([Vector3; 3], [Vector3; 3]) {
        let mut pts = [Vector3::zeros(); 3];
        let mut tangents = [Vector3::zeros(); 3];
        for i in 0..3 {
            let (c, s) = cs[i];
            let r = self.radius[i];
            pts[i] = self.centre[i] + (self.upright[i] * c + self.outward[i] * s) * r;
            tangents[i] = (self.outward[i] * c - self.upright[i] * s) * r;
        }
        (pts, tangents)
    }

    /// The biquadratic `Σ m[p][q] t_i^p t_j^q` of `|P_i - P_j|² - D²` times
    /// `(1 + t_i²)(1 + t_j²)`.
    fn biquadratic(&self, i: usize, j: usize) -> [[Real; 3]; 3] {
        let e = self.centre[i] - self.centre[j];
        let (li, lj) = (self.radius[i], self.radius[j]);
        let (vi, ni, vj, nj) = (
            self.upright[i],
            self.outward[i],
            self.upright[j],
            self.outward[j],
        );
        let constant = e.norm_squared() + li * li + lj * lj - self.side[i][j].powi(2);
        // Terms in (1, c_i, s_i) × (1, c_j, s_j).
        let coefficient = [
            [constant, -2.0 * lj * e.dot(&vj), -2.0 * lj * e.dot(&nj)],
            [
                2.0 * li * e.dot(&vi),
                -2.0 * li * lj * vi.dot(&vj),
                -2.0 * li * lj * vi.dot(&nj),
            ],
            [
                2.0 * li * e.dot(&ni),
                -2.0 * li * lj * ni.dot(&vj),
                -2.0 * li * lj * ni.dot(&nj),
            ],
        ];
        // (1 + t²), (1 - t²), 2t as coefficient vectors of t^0, t^1, t^2.
        let basis = [[1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [0.0, 2.0, 0.0]];
        let mut m = [[0.0; 3]; 3];
        for (a, row) in coefficient.iter().enumerate() {
            for (b, k) in row.iter().enumerate() {
                for p in 0..3 {
                    for q in 0..3 {
                        m[p][q] += k * basis[a][p] * basis[b][q];
                    }
                }
            }
        }
        m
    }
}

fn poly(c: &[Real], t: C) -> C {
    c.iter().rev().fold(C::new(0.0, 0.0), |acc, &k| acc * t + k)
}

/// The univariate resultant polynomial in t1 evaluated at a complex point, and Hadamard's
/// bound on its size (the product of the Sylvester matrix's row norms).
fn resultant_at(
    m12: &[[Real; 3]; 3],
    m23: &[[Real; 3]; 3],
    m31: &[[Real; 3]; 3],
    t1: C,
) -> (C, Real) {
    // E12 as a quadratic in t2: A_q(t1) = Σ_p m12[p][q] t1^p.
    let a: [C; 3] = std::array::from_fn(|q| poly(&[m12[0][q], m12[1][q], m12[2][q]], t1));
    // E23 = Σ_p Σ_q m23[p][q] t2^p t3^q: B_p(t3) polynomials in t3 (coefficients real).
    // E31 = Σ_p Σ_q m31[p][q] t3^p t1^q: e_p(t1).
    let e: [C; 3] = std::array::from_fn(|p| poly(&m31[p], t1));
    // R(t3) = (A2 B0 - A0 B2)² - (A2 B1 - A1 B2)(A1 B0 - A0 B1), with B_p(t3) = Σ_q m23[p][q] t3^q.
    let b = |p: usize| -> [C; 3] { std::array::from_fn(|q| C::new(m23[p][q], 0.0)) };
    let (b0, b1, b2) = (b(0), b(1), b(2));
    let lin = |x: C, u: &[C; 3], y: C, v: &[C; 3]| -> [C; 3] {
        std::array::from_fn(|k| x * u[k] - y * v[k])
    };
    let mul = |u: &[C; 3], v: &[C; 3]| -> [C; 5] {
        let mut w = [C::new(0.0, 0.0); 5];
        for i in 0..3 {
            for j in 0..3 {
                w[i + j] += u[i] * v[j];
            }
        }
        w
    };
    let x = lin(a[2], &b0, a[0], &b2);
    let y = lin(a[2], &b1, a[1], &b2);
    let z = lin(a[1], &b0, a[0], &b1);
    let xx = mul(&x, &x);
    let yz = mul(&y, &z);
    let r: [C; 5] = std::array::from_fn(|k| xx[k] - yz[k]);
    // Sylvester matrix of r (degree 4 in t3) and e (degree 2 in t3): 6×6; Hadamard's bound
    // is the product of its row norms, |r|² |e|⁴.
    let zero = C::new(0.0, 0.0);
    let mut s = [[zero; 6]; 6];
    for row in 0..2 {
        for k in 0..5 {
            s[row][row + k] = r[4 - k];
        }
    }
    for row in 0..4 {
        for k in 0..3 {
            s[2 + row][row + k] = e[2 - k];
        }
    }
    let norm = |v: &[C]| v.iter().map(|z| z.norm_sqr()).sum::<Real>();
    let bound = norm(&r) * norm(&e).powi(2);
    (determinant(&mut s), bound)
}

/// The determinant of a 6×6 complex matrix by Gaussian elimination with partial pivoting
/// (the matrix is overwritten).
fn determinant(a: &mut [[C; 6]; 6]) -> C {
    let mut det = C::new(1.0, 0.0);
    for k in 0..6 {
        let mut pivot = k;
        for row in k + 1..6 {
            if a[row][k].norm_sqr() > a[pivot][k].norm_sqr() {
                pivot = row;
            }
        }
        if a[pivot][k].norm_sqr() == 0.0 {
            return C::new(0.0, 0.0);
        }
        if pivot != k {
            a.swap(pivot, k);
            det = -det;
        }
        let head = a[k][k];
        det *= head;
        let inverse = head.conj() * head.norm_sqr().recip();
        let (top, rest) = a.split_at_mut(k + 1);
        let pivot_row = &top[k];
        for row in rest.iter_mut() {
            let factor = row[k] * inverse;
            if factor.re == 0.0 && factor.im == 0.0 {
                continue;
            }
            for (target, v) in row[k + 1..].iter_mut().zip(&pivot_row[k + 1..]) {
                *target -= factor * v;
            }
        }
    }
    det
}

/// The resultant's degree: its polynomial is held in the Bernstein basis of this degree.
const DEGREE: usize = 16;

/// A polynomial of degree at most [`DEGREE`]: coefficients low to high (monomial), or the
/// Bernstein coefficients on an interval.
type Coefficients = [Real; DEGREE + 1];

/// `C(n, k)` as a float (exact for the degrees here).
const fn binomial(n: usize, k: usize) -> Real {
    let mut value = 1.0;
    let mut i = 0;
    while i < k {
        value = value * (n - i) as Real / (i + 1) as Real;
        i += 1;
    }
    value
}

/// `POWERS_IN_BERNSTEIN[i][k]`: the `i`-th Bernstein coefficient, degree [`DEGREE`] on
/// `u ∈ [-1, 1]`, of `u^k`. With `u = 2x - 1` and `y = x / (1 - x)`,
/// `u^k = (1 - x)^n (y - 1)^k (y + 1)^(n - k)`: the integer coefficients of that product (at
/// most `2^16`, exact) over `C(n, i)`. Every entry is at most 1 in size, so the conversion
/// loses nothing against the largest coefficient.
const POWERS_IN_BERNSTEIN: [Coefficients; DEGREE + 1] = {
    let mut m = [[0.0; DEGREE + 1]; DEGREE + 1];
    let mut k = 0;
    while k <= DEGREE {
        let mut c = [0.0; DEGREE + 1];
        c[0] = 1.0;
        let mut factors = 0;
        while factors < DEGREE {
            // Multiply by (y - 1) for the first k factors, by (y + 1) for the rest.
            let sign = if factors < k { -1.0 } else { 1.0 };
            let mut i = factors + 1;
            while i > 0 {
                c[i] = c[i - 1] + sign * c[i];
                i -= 1;
            }
            c[0] *= sign;
            factors += 1;
        }
        let mut i = 0;
        while i <= DEGREE {
            m[i][k] = c[i] / binomial(DEGREE, i);
            i += 1;
        }
        k += 1;
    }
    m
};

/// The Bernstein coefficients on `[-1, 1]` of `Σ a_k u^k`.
fn to_bernstein(a: &Coefficients) -> Coefficients {
    std::array::from_fn(|i| {
        POWERS_IN_BERNSTEIN[i]
            .iter()
            .zip(a)
            .map(|(m, a)| m * a)
            .sum()
    })
}

/// The Bernstein coefficients of the two halves of the interval (de Casteljau's algorithm at
/// its midpoint; the left half's last coefficient, the right half's first, is the value there).
fn split(b: &Coefficients, left: &mut Coefficients, right: &mut Coefficients) {
    // The triangle's row j holds sums of neighbours of row j - 1, so 2^j times de Casteljau's
    // means (exactly: scaling by two is exact); its first entry over 2^j is the left half's
    // j-th coefficient, its last the right half's (n - j)-th.
    let mut w = *b;
    left[0] = w[0];
    right[DEGREE] = w[DEGREE];
    let mut scale = 1.0;
    for (j, first) in left.iter_mut().enumerate().skip(1) {
        let last = DEGREE - j;
        // An exclusive range: the inclusive one's end check keeps the loop from vectorising
        // (a quarter of a call's instructions).
        for i in 0..last + 1 {
            w[i] += w[i + 1];
        }
        scale *= 0.5;
        *first = w[0] * scale;
        right[last] = w[last] * scale;
    }
}

/// Sign changes in the sequence, zeros skipped: by Descartes' rule on the Bernstein form, at
/// least the number of roots in the open interval, of the same parity, and exact when it is 0
/// or 1 (no root, one root).
fn sign_changes(b: &Coefficients) -> usize {
    // Without zeros (the rule), the changes are the bits where the sign mask differs from
    // itself shifted by one: no branch on the signs, which are what cannot be predicted.
    let (mut negative, mut zero) = (0u32, false);
    for (i, &v) in b.iter().enumerate() {
        negative |= u32::from(v < 0.0) << i;
        zero |= v == 0.0;
    }
    if !zero {
        return ((negative ^ (negative >> 1)) & ((1 << DEGREE) - 1)).count_ones() as usize;
    }
    let mut count = 0;
    let mut last = 0.0;
    for &v in b {
        if v != 0.0 {
            if last != 0.0 && (v < 0.0) != (last < 0.0) {
                count += 1;
            }
            last = v;
        }
    }
    count
}

/// An interval narrower than this whose sign changes still count two or more roots holds a
/// cluster (a multiple root smeared by rounding, or modes whose leg-1 tilts agree this well).
const CLUSTER_WIDTH: Real = 1e-10;

/// An interval narrower than this (of the half's `[-1, 1]`) in which a pair of roots leaves
/// the count, two roots counted in it but in neither half, held a complex pair about this
/// close to the real axis: a multiple root may have been split by rounding into it.
const NEAR_REAL_WIDTH: Real = 2e-2;

/// A root refined by [`refine`] is settled once Newton's step is below this, relative: it is
/// polished on the mechanism's own equations afterwards.
const ROOT_STEP: Real = 1e-12;

/// A root that rounding in the polynomial's values alone could move this far (in the half's
/// variable: `16 ε Σ|a_k||u|^k / |p'(u)|`) belongs to a cluster, a multiple root smeared by
/// rounding (the kinematics box's simple roots stay below 1.1e-3 over a million, the
/// eightfold root of the platform flat in the slideways' plane gives 6e-3).
const SENSITIVE: Real = 3e-3;

/// An interval holding exactly one root, for [`refine`].
#[derive(Clone, Copy)]
struct Bracket {
    lo: Real,
    hi: Real,
    /// The polynomial's sign just right of `lo`.
    lo_negative: bool,
    /// The first estimate: where the Bernstein control polygon crosses zero.
    start: Real,
}

impl Bracket {
    /// The bracket of `[lo, hi]` with Bernstein coefficients `b` (one sign change).
    fn new(b: &Coefficients, (lo, hi): (Real, Real)) -> Self {
        let first = b.iter().find(|v| **v != 0.0).copied().unwrap_or(0.0);
        let crossing = b
            .windows(2)
            .position(|w| (w[0] < 0.0) != (w[1] < 0.0) && w[1] != 0.0)
            .map_or(0.5, |i| {
                let (p, q) = (b[i], b[i + 1]);
                let fraction = if p == q { 0.5 } else { p / (p - q) };
                (i as Real + fraction.clamp(0.0, 1.0)) / DEGREE as Real
            });
        Self {
            lo,
            hi,
            lo_negative: first < 0.0,
            start: lo + (hi - lo) * crossing,
        }
    }
}

/// The root of `a` in each bracket, into `out`: Newton's steps, bisection where a step would
/// leave the bracket; settled when the step is below [`ROOT_STEP`] or `|p|` is at rounding
/// level. Four brackets at a time, the polynomial evaluated in the lanes of one `f64x4`.
fn refine(a: &Coefficients, brackets: &[Bracket], out: &mut Vec<Real>) -> Result<(), NearReal> {
    for group in brackets.chunks(4) {
        let lane = |k: usize| group.get(k).unwrap_or(&group[0]);
        let (mut lo, mut hi): ([Real; 4], [Real; 4]) = (
            std::array::from_fn(|k| lane(k).lo),
            std::array::from_fn(|k| lane(k).hi),
        );
        let mut u: [Real; 4] = std::array::from_fn(|k| lane(k).start);
        let mut done: [bool; 4] = std::array::from_fn(|k| k >= group.len());
        for _ in 0..100 {
            let x = f64x4::from(u);
            let size = x.abs();
            let (mut p, mut dp, mut bound) = (f64x4::ZERO, f64x4::ZERO, f64x4::ZERO);
            for &c in a.iter().rev() {
                dp = dp * x + p;
                p = p * x + f64x4::splat(c);
                bound = bound * size + f64x4::splat(c.abs());
            }
            let (p, dp, bound) = (p.to_array(), dp.to_array(), bound.to_array());
            for k in 0..4 {
                if done[k] {
                    continue;
                }
                let noise = 16.0 * Real::EPSILON * bound[k];
                if p[k].abs() <= noise {
                    done[k] = true;
                    if noise >= SENSITIVE * dp[k].abs() {
                        // Rounding alone moves the root this far: a cluster.
                        return Err(NearReal);
                    }
                    continue;
                }
                if (p[k] < 0.0) == lane(k).lo_negative {
                    lo[k] = u[k];
                } else {
                    hi[k] = u[k];
                }
                let newton = u[k] - p[k] / dp[k];
                let next = if newton > lo[k] && newton < hi[k] {
                    newton
                } else {
                    0.5 * (lo[k] + hi[k])
                };
                let tolerance = ROOT_STEP * (1.0 + next.abs());
                done[k] = (next - u[k]).abs() <= tolerance || hi[k] - lo[k] <= tolerance;
                u[k] = next;
            }
            if done.iter().all(|d| *d) {
                break;
            }
        }
        out.extend_from_slice(&u[..group.len()]);
    }
    Ok(())
}

/// A cluster of roots or a complex pair near the real axis, met by [`isolate`].
struct NearReal;

/// The real roots of `Σ a_k u^k` in `[lo, hi]` (`b`: its Bernstein coefficients there), into
/// `out`: Descartes' rule of signs on the Bernstein form, the interval halved by de Casteljau
/// until each part holds no root or exactly one (Collins and Akritas 1976, in the Bernstein
/// basis of Lane and Riesenfeld 1981), each single root then refined. Stops with
/// [`NearReal`] at a cluster or a near-real complex pair, which it cannot place well.
fn isolate(
    a: &Coefficients,
    b: &Coefficients,
    (lo, hi): (Real, Real),
    out: &mut Vec<Real>,
    brackets: &mut Vec<Bracket>,
) -> Result<(), NearReal> {
    let count = sign_changes(b);
    subdivide(a, b, count, (lo, hi), out, brackets)
}

/// [`isolate`] on an interval whose coefficients `b` change sign `count` times (`a`: the
/// same polynomial's monomial coefficients).
fn subdivide(
    a: &Coefficients,
    b: &Coefficients,
    count: usize,
    (lo, hi): (Real, Real),
    out: &mut Vec<Real>,
    brackets: &mut Vec<Bracket>,
) -> Result<(), NearReal> {
    match count {
        0 => Ok(()),
        1 => {
            brackets.push(Bracket::new(b, (lo, hi)));
            Ok(())
        }
        2 if b[0] != 0.0
            && b[DEGREE] != 0.0
            && slope_changes(b) == 1
            && unimodal(a, b, (lo, hi), out, brackets) =>
        {
            Ok(())
        }
        _ if hi - lo <= CLUSTER_WIDTH => Err(NearReal),
        _ => {
            let mid = 0.5 * (lo + hi);
            let (mut left, mut right) = ([0.0; DEGREE + 1], [0.0; DEGREE + 1]);
            split(b, &mut left, &mut right);
            let size = b.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
            // A root at the midpoint, or one rounding cannot tell from it.
            let at_mid = left[DEGREE].abs() <= 64.0 * Real::EPSILON * size;
            if at_mid {
                out.push(mid);
            }
            let (in_left, in_right) = (sign_changes(&left), sign_changes(&right));
            let lost = in_left + in_right + usize::from(at_mid) < count;
            if lost && hi - lo <= NEAR_REAL_WIDTH {
                return Err(NearReal);
            }
            subdivide(a, &left, in_left, (lo, mid), out, brackets)?;
            subdivide(a, &right, in_right, (mid, hi), out, brackets)
        }
    }
}

/// Sign changes of the differences of the Bernstein coefficients: of the derivative's own
/// (degree one less, the same interval), so a bound on the turning points there.
fn slope_changes(b: &Coefficients) -> usize {
    let mut slopes = [0.0; DEGREE + 1];
    for (d, w) in slopes.iter_mut().zip(b.windows(2)) {
        *d = w[1] - w[0];
    }
    // The last entry repeats its neighbour: no change added.
    slopes[DEGREE] = slopes[DEGREE - 1];
    sign_changes(&slopes)
}

/// A complex pair whose real part's value, against the curvature there, puts it this close
/// to the real axis (`sqrt(2 |p| / |p''|)`, in the half's variable) is a candidate: a double
/// root (two assembly modes sharing a tilt of leg 1) that rounding split off the axis.
const NEAR_REAL_PAIR: Real = 1e-2;

/// An interval with two sign changes on which the derivative changes sign once: the
/// polynomial has one turning point there, so two roots, one on either side of it, or none
/// (a complex pair). Newton on `p'` (bisection where a step would leave the interval) finds
/// the turning point; `p` there of the other sign than at the ends gives the two brackets,
/// of the same sign a pair, a candidate when near the real axis ([`NEAR_REAL_PAIR`]).
/// What takes bisection a halving per digit of a close pair's separation takes a few steps.
/// `false` (nothing added) when `p` at the turning point is within the monomial form's
/// rounding of zero: the Bernstein form's halving, more exact there, decides instead.
fn unimodal(
    a: &Coefficients,
    b: &Coefficients,
    (lo, hi): (Real, Real),
    out: &mut Vec<Real>,
    brackets: &mut Vec<Bracket>,
) -> bool {
    let ends_negative = b[0] < 0.0;
    // The slope's sign just right of `lo`, and the start where the derivative's control
    // polygon crosses zero (its abscissae i / (n - 1)).
    let falling = b
        .windows(2)
        .map(|w| w[1] - w[0])
        .find(|d| *d != 0.0)
        .is_some_and(|d| d < 0.0);
    let crossing = b
        .windows(3)
        .position(|w| (w[1] - w[0] < 0.0) != (w[2] - w[1] < 0.0))
        .map_or(0.5, |i| {
            let (p, q) = (b[i + 1] - b[i], b[i + 2] - b[i + 1]);
            let fraction = if p == q { 0.5 } else { p / (p - q) };
            (i as Real + fraction.clamp(0.0, 1.0)) / (DEGREE - 1) as Real
        });
    let (mut left, mut right) = (lo, hi);
    let mut x = lo + (hi - lo) * crossing;
    let (mut p, mut curvature, mut bound);
    let mut steps = 0;
    loop {
        let size = x.abs();
        let (mut v, mut d1, mut d2) = (0.0, 0.0, 0.0);
        bound = 0.0;
        for &c in a.iter().rev() {
            d2 = d2 * x + d1;
            d1 = d1 * x + v;
            v = v * x + c;
            bound = bound * size + c.abs();
        }
        (p, curvature) = (v, 2.0 * d2);
        steps += 1;
        if d1 == 0.0 || steps > 60 {
            break;
        }
        if (d1 < 0.0) == falling {
            left = x;
        } else {
            right = x;
        }
        let newton = x - d1 / curvature;
        let next = if newton > left && newton < right {
            newton
        } else {
            0.5 * (left + right)
        };
        let tolerance = ROOT_STEP * (1.0 + next.abs());
        let settled = (next - x).abs() <= tolerance || right - left <= tolerance;
        x = next;
        if settled {
            break;
        }
    }
    // Horner's rounding is below 2n ε Σ|a_k||x|^k.
    if p.abs() <= 64.0 * Real::EPSILON * bound {
        return false;
    }
    if (p < 0.0) != ends_negative {
        // Two roots, where the parabola through the turning point puts them.
        let offset = (2.0 * p.abs() / curvature.abs()).sqrt();
        let start = |guess: Real, (l, h): (Real, Real)| {
            if guess > l && guess < h {
                guess
            } else {
                0.5 * (l + h)
            }
        };
        brackets.push(Bracket {
            lo,
            hi: x,
            lo_negative: ends_negative,
            start: start(x - offset, (lo, x)),
        });
        brackets.push(Bracket {
            lo: x,
            hi,
            lo_negative: !ends_negative,
            start: start(x + offset, (x, hi)),
        });
    } else if 2.0 * p.abs() <= NEAR_REAL_PAIR * NEAR_REAL_PAIR * curvature.abs() {
        out.push(x);
    }
    true
}

/// The most roots [`polynomial_roots`] finds: the resultant's degree.
const MAX_DEGREE: usize = DEGREE;

/// Up to [`MAX_DEGREE`] complex numbers, on the stack.
#[derive(Clone, Copy)]
struct Roots {
    z: [C; MAX_DEGREE],
    len: usize,
}

impl Roots {
    const EMPTY: Self = Self {
        z: [C::new(0.0, 0.0); MAX_DEGREE],
        len: 0,
    };

    /// Appends `z` (nothing beyond [`MAX_DEGREE`]).
    fn push(&mut self, z: C) {
        if let Some(slot) = self.z.get_mut(self.len) {
            *slot = z;
            self.len += 1;
        }
    }

    fn as_slice(&self) -> &[C] {
        &self.z[..self.len]
    }
}

/// The most powers of `w = z²` an [`Evaluator`] holds: `MAX_DEGREE / 2 + 1`, and one more for
/// the derivatives' padding.
const MAX_TERMS: usize = MAX_DEGREE / 2 + 2;

/// A real polynomial prepared for evaluating `p`, `p'` and the rounding bound
/// `Σ |c_k| |z|^k` at complex points quickly: split into even and odd parts,
/// `p(z) = A(z²) + z B(z²)`, so that `p' = 2z A'(z²) + B(z²) + 2z² B'(z²)`, and the four
/// polynomials `A, B, A'`, `B'` run through Clenshaw's recurrence side by side in the lanes of
/// one `f64x4` (the two bound sums in an `f64x2`): six short independent chains instead of two
/// long ones, which is what the time of an evaluation depends on.
struct Evaluator {
    /// Per power `j` of `w = z²`, the coefficients of `A, B, A', B'`, and `|a_j|`, `|b_j|`.
    terms: [(f64x4, f64x2); MAX_TERMS],
    len: usize,
}

impl Evaluator {
    /// The evaluator of `Σ c_k z^k` (at most `MAX_DEGREE + 1` coefficients, low to high).
    fn new(c: &[Real]) -> Self {
        let len = (c.len().div_ceil(2) + 1).min(MAX_TERMS);
        let at = |k: usize| c.get(k).copied().unwrap_or(0.0);
        let mut terms = [(f64x4::ZERO, f64x2::ZERO); MAX_TERMS];
        for (j, term) in terms.iter_mut().enumerate().take(len) {
            *term = (
                f64x4::from([
                    at(2 * j),
                    at(2 * j + 1),
                    (j + 1) as Real * at(2 * j + 2),
                    (j + 1) as Real * at(2 * j + 3),
                ]),
                f64x2::from([at(2 * j).abs(), at(2 * j + 1).abs()]),
            );
        }
        Self { terms, len }
    }

    /// `(p(z), p'(z), Σ |c_k| |z|^k)`. Plain multiplications and additions, never fused,
    /// so that every build (with FMA or not) finds the same roots to the last bit.
    fn evaluate(&self, z: C) -> (C, C, Real) {
        let w = z * z;
        let (s, t) = (f64x4::splat(2.0 * w.re), f64x4::splat(-w.norm_sqr()));
        let r2 = z.norm_sqr();
        let squared = f64x2::splat(r2);
        let (mut b1, mut b2, mut bound) = (f64x4::ZERO, f64x4::ZERO, f64x2::ZERO);
        let Some(((k0, m0), rest)) = self.terms[..self.len].split_first() else {
            return (C::new(0.0, 0.0), C::new(0.0, 0.0), 0.0);
        };
        for (k, m) in rest.iter().rev() {
            let b = *k + s * b1 + t * b2;
            b2 = b1;
            b1 = b;
            bound = bound * squared + *m;
        }
        let re = (b1 * f64x4::splat(w.re) + *k0 + t * b2).to_array();
        let im = (b1 * f64x4::splat(w.im)).to_array();
        let value = |lane: usize| C::new(re[lane], im[lane]);
        let (a, b, da, db) = (value(0), value(1), value(2), value(3));
        let bound = (bound * squared + *m0).to_array();
        let bound = bound[0] + r2.sqrt() * bound[1];
        (a + z * b, z * da * 2.0 + b + w * db * 2.0, bound)
    }
}

/// Starting points for [`polynomial_roots`]: circles whose radii come from the upper convex
/// hull of `(k, ln |c_k|)` (the Newton polygon; Bini 1996), so that roots of very different
/// sizes each get a start of their own size; on each circle the points are one turn apart.
fn initial_roots(c: &[Real]) -> Roots {
    let n = c.len() - 1;
    let mut hull = [(0usize, 0.0); MAX_DEGREE + 1];
    let mut len = 0;
    for (k, v) in c.iter().enumerate() {
        if *v == 0.0 {
            continue;
        }
        let p = (k, v.abs().ln());
        while len >= 2 {
            let (a, b) = (hull[len - 2], hull[len - 1]);
            // Drop b when it lies on or below the chord from a to p.
            let cross = (b.0 - a.0) as Real * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) as Real;
            if cross >= 0.0 {
                len -= 1;
            } else {
                break;
            }
        }
        if let Some(slot) = hull.get_mut(len) {
            *slot = p;
            len += 1;
        }
    }
    let mut roots = Roots::EMPTY;
    for (segment, pair) in hull[..len].windows(2).enumerate() {
        let ((a, la), (b, lb)) = (pair[0], pair[1]);
        let count = b - a;
        let radius = ((la - lb) / count as Real).exp();
        let first = std::f64::consts::TAU * segment as Real / n as Real + 0.4;
        let turn = C::from_polar(1.0, std::f64::consts::TAU / count as Real);
        let mut z = C::from_polar(radius, first);
        for _ in 0..count {
            roots.push(z);
            z *= turn;
        }
    }
    roots
}

/// A root of [`polynomial_roots`] stops moving once its step is below this, relative: the
/// iteration converges cubically, so the root is then far more exact than this, and every
/// root is polished on the mechanism's own equations afterwards.
const STEP_TOLERANCE: Real = 1e-9;

/// A root whose imaginary part exceeds this times `1 + |re|` is complex for
/// [`real_roots`] (ten times its widest test for a real root) ...
const COMPLEX_WIDTH: Real = 0.5;

/// ... and stops moving once its step is below this fraction of its imaginary part.
const COMPLEX_STEP: Real = 1e-3;

/// Where the lanes past the last root sit: so far away that their terms of the sum over the
/// other roots (about `1 / FAR`) vanish against any root's, and their squares still finite.
const FAR: Real = 1e150;

/// Lane `i % 4` of group `i / 4` set to `v`.
fn set_lane(groups: &mut [f64x4], i: usize, v: Real) {
    if let Some(group) = groups.get_mut(i / 4) {
        let mut lanes = group.to_array();
        lanes[i % 4] = v;
        *group = f64x4::from(lanes);
    }
}

/// Every complex root of `Σ c_k z^k` (coefficients from low to high degree, the last one not
/// zero, at most [`MAX_DEGREE`] of them) by the Aberth-Ehrlich iteration (Gauss-Seidel form:
/// each approximation moves by `p / (p' - p Σ_j 1/(z_i - z_j))` using the others' newest
/// values). A root stops moving once `|p(z)| ≤ 8 ε Σ |c_k| |z|^k` or its step is below
/// [`STEP_TOLERANCE`].
fn polynomial_roots(c: &[Real]) -> Roots {
    let mut roots = Roots::EMPTY;
    let mut low = 0;
    while low < c.len() && c[low] == 0.0 {
        roots.push(C::new(0.0, 0.0));
        low += 1;
    }
    let c = &c[low..];
    if c.len() < 2 {
        return roots;
    }
    let start = initial_roots(c);
    let n = start.len;
    // The approximations, and in lanes of four: the sum over the others runs four at a time,
    // the lanes past the last root far away, the root itself masked out of its own group.
    let mut re = [FAR; MAX_DEGREE];
    let mut im = [0.0; MAX_DEGREE];
    for (k, z) in start.as_slice().iter().enumerate() {
        (re[k], im[k]) = (z.re, z.im);
    }
    let groups = n.div_ceil(4);
    let lanes = |v: &[Real; MAX_DEGREE]| -> [f64x4; MAX_DEGREE / 4] {
        std::array::from_fn(|g| f64x4::from([v[4 * g], v[4 * g + 1], v[4 * g + 2], v[4 * g + 3]]))
    };
    let (mut re4, mut im4) = (lanes(&re), lanes(&im));
    let lane = f64x4::from([0.0, 1.0, 2.0, 3.0]);
    let others: [f64x4; 4] = std::array::from_fn(|k| lane.simd_ne(f64x4::splat(k as Real)));
    let evaluator = Evaluator::new(c);
    let mut done = [false; MAX_DEGREE];
    for _ in 0..500 {
        let mut moving = false;
        for i in 0..n {
            if done[i] {
                continue;
            }
            let zi = C::new(re[i], im[i]);
            let (p, dp, bound) = evaluator.evaluate(zi);
            if p.norm_sqr() <= (8.0 * Real::EPSILON * bound).powi(2) {
                done[i] = true;
                continue;
            }
            moving = true;
            let ratio = p / dp;
            // Σ_{j ≠ i} 1 / (z_i - z_j), four at a time.
            let (xr, xi) = (f64x4::splat(zi.re), f64x4::splat(zi.im));
            let (own, own_lane) = (i / 4, i % 4);
            let (mut sr, mut si) = (f64x4::ZERO, f64x4::ZERO);
            for (g, (r, m)) in re4.iter().zip(&im4).enumerate().take(groups) {
                let (dx, dy) = (xr - *r, xi - *m);
                let inverse = f64x4::ONE / (dx * dx + dy * dy);
                let w = if g == own {
                    others[own_lane].select(inverse, f64x4::ZERO)
                } else {
                    inverse
                };
                sr += dx * w;
                si += dy * w;
            }
            // Added up in a fixed order: the same bits with two SSE halves or one AVX register.
            let (sr, si) = (sr.to_array(), si.to_array());
            let (sr, si) = (
                sr[0] + sr[1] + sr[2] + sr[3],
                -(si[0] + si[1] + si[2] + si[3]),
            );
            let step = ratio / (C::new(1.0, 0.0) - ratio * C::new(sr, si));
            if step.re.is_finite() && step.im.is_finite() {
                re[i] -= step.re;
                im[i] -= step.im;
                set_lane(&mut re4, i, re[i]);
                set_lane(&mut im4, i, im[i]);
                let size = re[i] * re[i] + im[i] * im[i];
                // A root far from the real axis is only ever dropped: it stops once its step
                // is small against that distance.
                let off_axis = im[i].abs() > COMPLEX_WIDTH * (1.0 + re[i].abs())
                    && step.norm_sqr() <= (COMPLEX_STEP * im[i]).powi(2);
                if off_axis || step.norm_sqr() <= STEP_TOLERANCE * STEP_TOLERANCE * size {
                    done[i] = true;
                }
            } else {
                // p'(z) vanished: nudge the point off the critical point.
                let nudged = zi * C::from_polar(1.0 + 1e-7, 1e-3);
                (re[i], im[i]) = (nudged.re, nudged.im);
                set_lane(&mut re4, i, re[i]);
                set_lane(&mut im4, i, im[i]);
            }
        }
        if !moving {
            break;
        }
    }
    for k in 0..n {
        roots.push(C::new(re[k], im[k]));
    }
    roots
}

/// The candidates of [`real_roots`] where a cluster or a near-real pair is met: every complex
/// root of `Σ c_k t^k` (coefficients from low to high degree) found, leading coefficients
/// negligible against the largest are dropped (those roots are at infinity). Roots with an
/// imaginary part below `1e-2 (1 + |t|)` count as real: a multiple root (two assembly modes
/// sharing a tilt of leg 1, as symmetric machines have at home) splits into a cluster that
/// wide, and every candidate is polished and checked on the original equations anyway; each
/// cluster's mean is a candidate too.
fn near_real_roots(c: &[Real]) -> Vec<HalfAngle> {
    let scale = c.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
    if scale == 0.0 {
        return Vec::new();
    }
    let mut degree = c.len() - 1;
    while degree > 0 && c[degree].abs() <= 1e-11 * scale {
        degree -= 1;
    }
    let found = polynomial_roots(&c[..=degree]);
    let all = found.as_slice();
    let near_real = |z: &&C, width: Real| z.im.abs() <= width * (1.0 + z.re.abs());
    let mut roots: Vec<Real> = all
        .iter()
        .filter(|z| near_real(z, 1e-2))
        .map(|z| z.re)
        .collect();
    // A root of multiplicity m (the platform at a singularity, where m modes meet) is smeared
    // by rounding into a cluster of radius ~ε^(1/m) whose mean is far more exact than any
    // member: add the mean of each cluster of near-real roots as a further candidate.
    // (Simple real roots come out with imaginary parts at rounding level, so only a cluster
    // with a visibly complex member counts.)
    let mut near = Roots::EMPTY;
    for z in all.iter().filter(|z| near_real(z, 5e-2)) {
        near.push(*z);
    }
    let cluster = &mut near.z[..near.len];
    cluster.sort_by(|a, b| a.re.total_cmp(&b.re));
    let mut start = 0;
    for k in 1..=cluster.len() {
        let gap = k == cluster.len()
            || cluster[k].re - cluster[k - 1].re > 5e-2 * (1.0 + cluster[k].re.abs());
        if gap {
            let members = &cluster[start..k];
            let smeared = members
                .iter()
                .any(|z| z.im.abs() > 1e-8 * (1.0 + z.re.abs()));
            if members.len() >= 2 && smeared {
                roots.push(members.iter().map(|z| z.re).sum::<Real>() / members.len() as Real);
            }
            start = k;
        }
    }
    roots.sort_by(Real::total_cmp);
    roots.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * (1.0 + a.abs()));
    roots.into_iter().map(HalfAngle::from_tan).collect()
}

/// How far past ±1 each half of [`real_roots`] reaches.
const OVERLAP: Real = 1.125;

/// The candidate tilts of leg 1 from the resultant `Σ c_k t^k` (coefficients low to high
/// degree), as half angles: its real roots, isolated by [`isolate`] in `t` and in `s = 1/t`
/// (the reversed coefficients), each on `[-1.125, 1.125]` ([`OVERLAP`]) so that every root
/// lies in a bounded interval of a well-conditioned basis (`s = 0` is the root at infinity,
/// 180°, a half angle of `(1, 0)`), those found in both merged; where the isolation meets a
/// cluster or a near-real pair, [`near_real_roots`] instead. Leading coefficients negligible
/// against the largest (below `1e-11` of it) are taken as zero: their roots are at infinity.
fn real_roots(c: &[Real; DEGREE + 1]) -> Vec<HalfAngle> {
    let scale = c.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
    let mut roots = Vec::with_capacity(DEGREE + 2);
    if scale == 0.0 || !scale.is_finite() {
        return roots;
    }
    let mut a: Coefficients = c.map(|v| v / scale);
    let mut degree = DEGREE;
    while degree > 0 && a[degree].abs() <= 1e-11 {
        a[degree] = 0.0;
        degree -= 1;
    }
    // Each half on [-λ, λ], λ a little over 1, so that a root near ±1 is inside both (and
    // merged below): `Σ a_k λ^k v^k` on v ∈ [-1, 1].
    let stretched = |a: &Coefficients| -> Coefficients {
        let mut power = 1.0;
        a.map(|v| {
            let term = v * power;
            power *= OVERLAP;
            term
        })
    };
    let mut found = Vec::with_capacity(DEGREE + 2);
    let mut brackets = Vec::with_capacity(DEGREE);
    let mut half = |a: &Coefficients, found: &mut Vec<Real>| -> Result<(), NearReal> {
        found.clear();
        brackets.clear();
        isolate(a, &to_bernstein(a), (-1.0, 1.0), found, &mut brackets)?;
        refine(a, &brackets, found)
    };
    let t_half = stretched(&a);
    if half(&t_half, &mut found).is_err() {
        return near_real_roots(c);
    }
    roots.extend(found.iter().map(|&v| HalfAngle::from_tan(OVERLAP * v)));
    // s^d p(1/s), d the degree: the roots beyond ±1.
    let mut reversed = [0.0; DEGREE + 1];
    for k in 0..=degree {
        reversed[k] = a[degree - k];
    }
    if half(&stretched(&reversed), &mut found).is_err() {
        return near_real_roots(c);
    }
    roots.extend(found.iter().map(|&v| HalfAngle::from_cot(OVERLAP * v)));
    // In order of θ (sin θ/2 rises with it), the candidates found twice (in both halves, or
    // as a root and as a cluster's) merged: closer than rounding leaves two roots apart.
    roots.sort_by(|x, y| x.sin.total_cmp(&y.sin));
    roots.dedup_by(|x, y| (x.sin - y.sin).abs() <= 1e-8 && (x.cos - y.cos).abs() <= 1e-8);
    roots
}

/// An angle θ held as `(sin θ/2, cos θ/2)` with `cos θ/2 ≥ 0`, so that the root at infinity
/// of the half-angle substitution (θ = 180°) is an ordinary value and no trigonometric
/// function is needed to go from `t = tan θ/2` to the joint point.
#[derive(Debug, Clone, Copy)]
struct HalfAngle {
    sin: Real,
    cos: Real,
}

impl HalfAngle {
    const HALF_TURN: Self = Self { sin: 1.0, cos: 0.0 };

    fn from_tan(t: Real) -> Self {
        let r = (1.0 + t * t).sqrt().recip();
        Self { sin: t * r, cos: r }
    }

    /// The angle whose `cot θ/2` is `s` (`s = 0`: 180°).
    fn from_cot(s: Real) -> Self {
        let r = (1.0 + s * s).sqrt().recip();
        Self {
            sin: r.copysign(s),
            cos: s.abs() * r,
        }
    }

    /// `(cos θ, sin θ)`.
    fn full(self) -> (Real, Real) {
        (
            self.cos * self.cos - self.sin * self.sin,
            2.0 * self.sin * self.cos,
        )
    }
}

/// The roots `t` of `m0 + m1 t + m2 t²` (real); a vanishing `m2` gives the root at infinity
/// (180°). A slightly negative discriminant counts as a double root: the coefficients come
/// from an approximate angle, and Newton settles the rest.
fn quadratic_roots(m: [Real; 3]) -> ([HalfAngle; 2], usize) {
    let scale = m.iter().fold(0.0, |a: Real, v| a.max(v.abs())).max(1e-300);
    let none = HalfAngle::HALF_TURN;
    if m[2].abs() <= 1e-10 * scale {
        if m[1].abs() > 1e-12 * scale {
            return ([none, HalfAngle::from_tan(-m[0] / m[1])], 2);
        }
        return ([none, none], 1);
    }
    let disc = m[1] * m[1] - 4.0 * m[2] * m[0];
    if disc < -1e-4 * (m[1] * m[1] + (4.0 * m[2] * m[0]).abs()) {
        return ([none, none], 0);
    }
    let sq = disc.max(0.0).sqrt();
    // The larger root without cancellation, the other from the product of the roots.
    let big = -(m[1] + sq.copysign(m[1])) / (2.0 * m[2]);
    let small = if big != 0.0 { m[0] / (m[2] * big) } else { 0.0 };
    ([HalfAngle::from_tan(big), HalfAngle::from_tan(small)], 2)
}

/// The biquadratic `Σ m[p][q] a^p b^q` as a quadratic in the free variable, with the first
/// (`fixed_first`) or the second variable fixed at `tan(h)`; homogenised by `cos² h`
/// (`t^p = sin^p cos^(2-p)`), so that a fixed value of 180° works too.
fn coefficient_of(m: &[[Real; 3]; 3], fixed_first: bool, h: HalfAngle) -> [Real; 3] {
    let w = [h.cos * h.cos, h.sin * h.cos, h.sin * h.sin];
    std::array::from_fn(|k| {
        (0..3)
            .map(|p| {
                if fixed_first {
                    m[p][k] * w[p]
                } else {
                    m[k][p] * w[p]
                }
            })
            .sum()
    })
}

/// `(cos θ, sin θ)` turned on by a small angle `δ` (radians), renormalised; the Taylor
/// series stands in for `sin_cos` when `|δ| < 0.01` (error below `δ⁷/5040`).
fn turn(cs: (Real, Real), delta: Real) -> (Real, Real) {
    let (cd, sd) = if delta.abs() < 1e-2 {
        let d2 = delta * delta;
        (
            1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0)),
            delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0)),
        )
    } else {
        let (s, c) = delta.sin_cos();
        (c, s)
    };
    let (c, s) = (cs.0 * cd - cs.1 * sd, cs.1 * cd + cs.0 * sd);
    let norm = (c * c + s * s).sqrt().recip();
    (c * norm, s * norm)
}

/// Newton on the three tilt angles for the three side-length equations, with their analytic
/// Jacobian: `∂f_ij/∂θ_i = 2 (P_i - P_j)·P_i'(θ_i)`, `∂f_ij/∂θ_j = -2 (P_i - P_j)·P_j'(θ_j)`.
/// The angles are held as `(cos θ, sin θ)` and turned by each step. Gives the three joint
/// points, or `None` when it does not settle on a real solution.
fn polish_angles(circles: &Circles, start: [HalfAngle; 3]) -> Option<[Vector3; 3]> {
    let pairs = [(0, 1), (1, 2), (2, 0)];
    let tolerance = 1e-15 * circles.size * circles.size;
    let mut cs = start.map(HalfAngle::full);
    let residual = |pts: &[Vector3; 3], row: usize| {
        let (a, b) = pairs[row];
        (pts[a] - pts[b]).norm_squared() - circles.side[a][b].powi(2)
    };
    for _ in 0..30 {
        let (pts, tangents) = circles.points_and_tangents(&cs);
        let mut f = Vector3::zeros();
        let mut j = Matrix3::zeros();
        for (row, &(a, b)) in pairs.iter().enumerate() {
            let e = pts[a] - pts[b];
            f[row] = residual(&pts, row);
            j[(row, a)] = 2.0 * e.dot(&tangents[a]);
            j[(row, b)] = -2.0 * e.dot(&tangents[b]);
        }
        if f.amax() <= tolerance {
            return Some(pts);
        }
        let step = j.try_inverse()? * f;
        if !step.amax().is_finite() {
            return None;
        }
        for k in 0..3 {
            cs[k] = turn(cs[k], -step[k]);
        }
    }
    let (pts, _) = circles.points_and_tangents(&cs);
    (0..3)
        .all(|row| residual(&pts, row).abs() <= 1e3 * tolerance)
        .then_some(pts)
}

/// The platform placement that puts joint `i` at `pts[i]` (exact when the distances agree).
fn placement_from_points(platform: &Platform, pts: &[Vector3; 3]) -> Option<Placement> {
    let p = platform.platform_joints();
    let frame = |a: &Vector3, b: &Vector3, c: &Vector3| -> Option<Matrix3> {
        let e1 = (b - a).try_normalize(1e-12)?;
        let e3 = e1.cross(&(c - a)).try_normalize(1e-12)?;
        Some(Matrix3::from_columns(&[e1, e3.cross(&e1), e3]))
    };
    let fb = frame(&pts[0], &pts[1], &pts[2])?;
    let fp = frame(&p[0], &p[1], &p[2])?;
    let rotation = fb * fp.transpose();
    // The centroid of the three fits is the least-squares origin.
    let origin = (0..3).map(|i| pts[i] - rotation * p[i]).sum::<Vector3>() / 3.0;
    Some(Placement { origin, rotation })
}

/// Largest `|q(legs) - q|` (the readings, with their offsets), metres.
fn joint_residual(platform: &Platform, legs: &[LegState; 3], joints: &JointVector) -> Real {
    let offsets = platform.reading_offsets();
    (0..3)
        .map(|i| {
            let slide = legs[i].slide + offsets.slide[i] - joints.slide[i];
            let leg = legs[i].length + offsets.leg[i] - joints.leg[i];
            slide.abs().max(leg.abs())
        })
        .fold(0.0, Real::max)
}

/// The sign of `det m` (`+1` for a zero determinant), by Gaussian elimination with partial
/// pivoting (on plain rows: nalgebra's indexing checks cost as much as the arithmetic here).
fn determinant_sign(m: &Matrix6) -> i8 {
    let mut rows: [[Real; 6]; 6] = std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]));
    let mut negative = false;
    for k in 0..6 {
        let mut pivot = k;
        for r in k + 1..6 {
            if rows[r][k].abs() > rows[pivot][k].abs() {
                pivot = r;
            }
        }
        let head = rows[pivot][k];
        if head == 0.0 {
            return 1;
        }
        if pivot != k {
            rows.swap(pivot, k);
            negative = !negative;
        }
        negative ^= head < 0.0;
        let top = rows[k];
        for row in rows.iter_mut().skip(k + 1) {
            let factor = row[k] / head;
            for c in k + 1..6 {
                row[c] -= factor * top[c];
            }
        }
    }
    if negative { -1 } else { 1 }
}

/// The coefficients (low to high degree) of the degree-16 resultant polynomial in `t_1`, by
/// interpolation on the 17th roots of unity; `None` when it vanishes identically (the circles
/// are degenerate, e.g. coaxial, and the loop does not fix the pose).
fn resultant_polynomial(circles: &Circles) -> Option<[Real; 17]> {
    const N: usize = 17;
    let m12 = circles.biquadratic(0, 1);
    let m23 = circles.biquadratic(1, 2);
    let m31 = circles.biquadratic(2, 0);
    let unit = C::from_polar(1.0, std::f64::consts::TAU / N as Real);
    let mut roots_of_unity = [C::new(1.0, 0.0); N];
    for k in 1..N {
        roots_of_unity[k] = roots_of_unity[k - 1] * unit;
    }
    // The polynomial has real coefficients: its values at conjugate points are conjugate, so
    // half the circle gives the rest.
    let mut values = [C::new(0.0, 0.0); N];
    let mut vanishes = true;
    for k in 0..=N / 2 {
        let (value, bound) = resultant_at(&m12, &m23, &m31, roots_of_unity[k]);
        values[k] = value;
        if k > 0 {
            values[N - k] = value.conj();
        }
        vanishes &= value.norm() <= 1e-12 * bound;
    }
    if vanishes {
        return None;
    }
    Some(std::array::from_fn(|d| {
        let sum: C = (0..N)
            .map(|k| values[k] * roots_of_unity[(k * d) % N].conj())
            .sum();
        sum.re / N as Real
    }))
}

/// Every real assembly mode of a joint vector, sorted by distance from `reference` (a sum of
/// metres and radians over the pose components).
///
/// # Errors
/// [`Error::InvalidInput`] for a non-finite joint vector; [`Error::NoAssembly`] when no real
/// assembly exists (the legs cannot close the loop), and when the joint vector does not fix a
/// finite set of poses (degenerate circles, such as three slideways on one line).
pub fn assembly_modes(
    platform: &Platform,
    joints: &JointVector,
    reference: &Pose,
) -> Result<Vec<AssemblyMode>> {
    joints.ensure_finite("joints")?;
    // The circles are geometric: the readings less their offsets.
    let geometric =
        JointVector::from_vector(&(joints.to_vector() - platform.reading_offsets().to_vector()));
    let circles = Circles::new(platform, &geometric);
    let Some(coefficients) = resultant_polynomial(&circles) else {
        return Err(Error::NoAssembly {
            reason: "the side-length equations are dependent (the three joint circles are \
                     degenerate, e.g. coaxial): the joint vector does not fix the pose"
                .into(),
        });
    };
    let mut theta1 = real_roots(&coefficients);
    theta1.push(HalfAngle::HALF_TURN);
    let m12 = circles.biquadratic(0, 1);
    let m31 = circles.biquadratic(2, 0);
    let coarse = 1e-3 * circles.size * circles.size;
    let side23 = circles.side[1][2].powi(2);
    // Each mode: the placement from the joint points (for de-duplication), its pose, residual
    // and the legs at that pose.
    let mut found: Vec<(Placement, Pose, Real, [LegState; 3])> = Vec::new();
    for &h1 in &theta1 {
        let (h3, n3) = quadratic_roots(coefficient_of(&m31, false, h1));
        let (h2, n2) = quadratic_roots(coefficient_of(&m12, true, h1));
        let p3 = h3.map(|h| circles.point_at(2, h));
        let p2 = h2.map(|h| circles.point_at(1, h));
        for (a3, b3) in h3.iter().zip(&p3).take(n3) {
            for (a2, b2) in h2.iter().zip(&p2).take(n2) {
                // The pairing of t2 and t3 roots is not known: keep the pairs that (nearly)
                // satisfy the third equation, then polish them on all three.
                if ((b2 - b3).norm_squared() - side23).abs() > coarse {
                    continue;
                }
                let Some(pts) = polish_angles(&circles, [h1, *a2, *a3]) else {
                    continue;
                };
                let Some(mut placement) = placement_from_points(platform, &pts) else {
                    continue;
                };
                if found.iter().any(|(p, _, _, _)| {
                    (p.origin - placement.origin).amax() < 1e-7
                        && (p.rotation - placement.rotation).amax() < 1e-7
                }) {
                    continue;
                }
                let mut pose = placement.to_pose(platform.home_height());
                let mut legs = legs_at(platform, &placement);
                let mut residual = joint_residual(platform, &legs, joints);
                if residual > 1e-12 {
                    // Rounding in the angles: one Newton solve on the six constraints.
                    let options = FkOptions::default();
                    let Ok(fk) = forward_kinematics_with(platform, joints, &pose, &options) else {
                        continue;
                    };
                    pose = fk.pose;
                    placement = fk.placement;
                    legs = legs_at(platform, &placement);
                    residual = joint_residual(platform, &legs, joints);
                }
                if residual <= 1e-9 {
                    found.push((placement, pose, residual, legs));
                }
            }
        }
    }
    if found.is_empty() {
        return Err(Error::NoAssembly {
            reason: "no real solution: the legs cannot hold a platform of this size".into(),
        });
    }
    let mut modes = Vec::with_capacity(found.len());
    for (placement, pose, residual, legs) in found {
        let j = jacobian_of_legs(&legs);
        modes.push(AssemblyMode {
            pose,
            residual,
            det_sign: determinant_sign(&j),
            placement,
        });
    }
    let distance = |p: &Pose| {
        let (a, b) = (p.to_array(), reference.to_array());
        (0..6).map(|k| (a[k] - b[k]).abs()).sum::<Real>()
    };
    modes.sort_by(|a, b| distance(&a.pose).total_cmp(&distance(&b.pose)));
    Ok(modes)
}

/// Why [`assembly_modes`] found an odd number of solutions.
///
/// Real solutions of the degree-16 polynomial (counting the root at infinity, a tilt of
/// 180°) come in an even number when each is counted with its multiplicity; an odd count
/// means a solution counted twice by the polynomial was returned once.
#[derive(Debug, Clone, PartialEq)]
pub enum OddCount {
    /// This solution (index into the list) lies on or next to a parallel singularity (its
    /// inverse condition number is given): two assembly modes meet there, a double root.
    SingularMode {
        /// Index of the mode in the list.
        index: usize,
        /// Its distance to the singularity, [`crate::kinematics::singularity::SingularityReport::inverse_condition`].
        inverse_condition: Real,
    },
    /// No returned solution is near a singularity: two solutions closer than the
    /// de-duplication tolerance (1e-7 m and 1e-7 in the rotation matrix) were merged, or one
    /// was lost to rounding.
    Unexplained,
}

impl std::fmt::Display for OddCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::SingularMode {
                index,
                inverse_condition,
            } => write!(
                f,
                "solution {} lies at a parallel singularity (inverse condition {inverse_condition:.3e}): \
                 two assembly modes meet there and count once",
                index + 1
            ),
            Self::Unexplained => f.write_str(
                "no solution is singular: two nearly coincident solutions were merged or one \
                 was lost to rounding",
            ),
        }
    }
}

/// `None` when `modes` has an even number of solutions, else the reason it is odd: the most
/// singular mode when its inverse condition number is below
/// [`crate::kinematics::singularity::NEAR_SINGULAR_INVERSE_CONDITION`], else [`OddCount::Unexplained`].
///
/// # Errors
/// Only from [`crate::kinematics::singularity::singularity`] (non-finite poses cannot come from
/// [`assembly_modes`]).
pub fn odd_count_reason(platform: &Platform, modes: &[AssemblyMode]) -> Result<Option<OddCount>> {
    if modes.len().is_multiple_of(2) {
        return Ok(None);
    }
    let mut worst: Option<(usize, Real)> = None;
    for (index, mode) in modes.iter().enumerate() {
        let d =
            crate::kinematics::singularity::singularity(platform, &mode.pose)?.inverse_condition;
        if worst.is_none_or(|(_, w)| d < w) {
            worst = Some((index, d));
        }
    }
    Ok(Some(match worst {
        Some((index, inverse_condition))
            if inverse_condition
                < crate::kinematics::singularity::NEAR_SINGULAR_INVERSE_CONDITION =>
        {
            OddCount::SingularMode {
                index,
                inverse_condition,
            }
        }
        _ => OddCount::Unexplained,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_roots(roots: &[Real]) -> Vec<Real> {
        // Π (t - r), low to high degree.
        let mut c = vec![1.0];
        for &r in roots {
            let mut next = vec![0.0; c.len() + 1];
            for (k, v) in c.iter().enumerate() {
                next[k + 1] += v;
                next[k] -= r * v;
            }
            c = next;
        }
        c
    }

    /// The candidates' `tan θ/2`, sorted, those at 180° (the root at infinity) left out.
    fn finite_roots(c: &[Real]) -> Vec<Real> {
        let mut padded = [0.0; DEGREE + 1];
        padded[..c.len()].copy_from_slice(c);
        let mut t: Vec<Real> = real_roots(&padded)
            .iter()
            .filter(|h| h.cos > 1e-12)
            .map(|h| h.sin / h.cos)
            .collect();
        t.sort_by(Real::total_cmp);
        t
    }

    /// `Σ_i b_i C(n, i) x^i (1 - x)^(n - i)` at `u = 2x - 1`.
    fn bernstein_value(b: &Coefficients, u: Real) -> Real {
        let x = 0.5 * (u + 1.0);
        (0..=DEGREE)
            .map(|i| {
                b[i] * binomial(DEGREE, i) * x.powi(i as i32) * (1.0 - x).powi((DEGREE - i) as i32)
            })
            .sum()
    }

    #[test]
    fn the_bernstein_form_and_its_halves_are_the_same_polynomial() {
        let a: Coefficients = std::array::from_fn(|k| ((k * 7919) % 13) as Real - 6.0);
        let b = to_bernstein(&a);
        let (mut left, mut right) = ([0.0; DEGREE + 1], [0.0; DEGREE + 1]);
        split(&b, &mut left, &mut right);
        for k in 0..=20 {
            let u = -1.0 + 0.1 * k as Real;
            let want: Real = a.iter().rev().fold(0.0, |acc, c| acc * u + c);
            assert!((bernstein_value(&b, u) - want).abs() < 1e-12, "u {u}");
            // The left half maps [-1, 1] onto [-1, 0], the right one onto [0, 1].
            let (inner, half) = if u <= 0.0 {
                (2.0 * u + 1.0, &left)
            } else {
                (2.0 * u - 1.0, &right)
            };
            assert!((bernstein_value(half, inner) - want).abs() < 1e-12, "u {u}");
        }
        assert!(POWERS_IN_BERNSTEIN.iter().flatten().all(|m| m.abs() <= 1.0));
    }

    #[test]
    fn sign_changes_skip_zeros() {
        let mut b = [1.0; DEGREE + 1];
        assert_eq!(sign_changes(&b), 0);
        b[3] = -2.0;
        b[DEGREE] = -1.0;
        assert_eq!(sign_changes(&b), 3);
        b[4] = 0.0;
        b[DEGREE - 1] = 0.0;
        assert_eq!(sign_changes(&b), 3);
        b[5] = -0.5;
        assert_eq!(sign_changes(&b), 3);
        b[0] = 0.0;
        b[1] = -1.0;
        assert_eq!(sign_changes(&b), 4);
    }

    #[test]
    fn real_roots_of_very_different_sizes_are_found() {
        let want = [-17.0, -3.5, -0.75, -0.05, 0.02, 0.4, 2.0, 9.0, 120.0];
        let got = finite_roots(&from_roots(&want));
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-9 * w.abs().max(1.0), "{g} vs {w}");
        }
    }

    #[test]
    fn sixteen_close_real_roots_are_each_found() {
        // 16 roots in [-1.5, 1.5], some 1e-3 apart, and across t = ±1 (both halves).
        let want = [
            -1.5, -1.0005, -0.9995, -0.6, -0.3, -0.2995, -0.1, 0.0, 0.05, 0.3, 0.45, 0.4505, 0.8,
            0.9999, 1.0001, 1.4,
        ];
        let got = finite_roots(&from_roots(&want));
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-9, "{g} vs {w}");
        }
    }

    #[test]
    fn complex_pairs_are_not_real_roots_and_zero_roots_are() {
        // (t² + 1)(t² + 0.25)(t - 3) t²: real roots 3 and the double root 0.
        let mut c = vec![0.0, 0.0];
        c.extend(from_roots(&[3.0]));
        let quadratic = |c: &[Real], a: Real| {
            let mut out = vec![0.0; c.len() + 2];
            for (k, v) in c.iter().enumerate() {
                out[k] += a * v;
                out[k + 2] += v;
            }
            out
        };
        let c = quadratic(&quadratic(&c, 1.0), 0.25);
        let mut got = finite_roots(&c);
        got.dedup();
        assert_eq!(got.len(), 2, "{got:?}");
        assert_eq!(got[0], 0.0);
        assert!((got[1] - 3.0).abs() < 1e-12, "{got:?}");
    }

    #[test]
    fn a_near_real_pair_is_a_candidate_and_a_far_one_is_not() {
        // (t - 0.2)² + δ²: a double root split into a complex pair by rounding-sized δ.
        for (delta, candidate) in [(1e-4, true), (0.3, false)] {
            let c = [0.04 + delta * delta, -0.4, 1.0];
            let got = finite_roots(&c);
            assert_eq!(!got.is_empty(), candidate, "δ {delta}: {got:?}");
            for t in got {
                assert!((t - 0.2).abs() < 2e-3, "δ {delta}: {t}");
            }
        }
    }

    #[test]
    fn a_turning_point_splits_a_close_pair_and_rejects_a_complex_one() {
        // On [0, 1] (the right half of [-1, 1]): the pair 0.5 ± δ, or the complex pair
        // 0.5 ± iδ, with two roots to the left; the interval counts two sign changes and
        // one turning point.
        for (delta, real) in [(1e-2, true), (1e-7, true), (0.08, false), (1e-5, false)] {
            let outside = from_roots(&[-0.5, -0.8]);
            let pair = if real {
                from_roots(&[0.5 - delta, 0.5 + delta])
            } else {
                vec![0.25 + delta * delta, -1.0, 1.0]
            };
            let mut a = [0.0; DEGREE + 1];
            for (i, x) in outside.iter().enumerate() {
                for (j, y) in pair.iter().enumerate() {
                    a[i + j] += x * y;
                }
            }
            let (mut left, mut right) = ([0.0; DEGREE + 1], [0.0; DEGREE + 1]);
            split(&to_bernstein(&a), &mut left, &mut right);
            assert_eq!(
                (sign_changes(&right), slope_changes(&right)),
                (2, 1),
                "δ {delta}"
            );
            let (mut out, mut brackets) = (Vec::new(), Vec::new());
            assert!(unimodal(&a, &right, (0.0, 1.0), &mut out, &mut brackets));
            if real {
                assert!(out.is_empty());
                refine(&a, &brackets, &mut out).ok().expect("simple roots");
                assert_eq!(out.len(), 2, "δ {delta}");
                // A close pair's roots are as exact as rounding in the coefficients allows:
                // about ε / δ.
                for (got, want) in out.iter().zip([0.5 - delta, 0.5 + delta]) {
                    assert!(
                        (got - want).abs() <= 1e-14 / delta,
                        "δ {delta}: {got} vs {want}"
                    );
                }
            } else {
                // Far from the axis nothing; near it the real part, a candidate.
                assert!(brackets.is_empty());
                let near = delta <= NEAR_REAL_PAIR;
                assert_eq!(out.len(), usize::from(near), "δ {delta}: {out:?}");
                if near {
                    assert!((out[0] - 0.5).abs() <= 1e-9, "{out:?}");
                }
            }
        }
    }

    #[test]
    fn the_determinant_sign_is_that_of_the_determinant() {
        // Matrices of mixed signs and sizes (a fixed sequence), each with two rows swapped
        // too: the sign must follow nalgebra's LU determinant.
        let mut seed: u64 = 12345;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as Real / (1u64 << 53) as Real - 0.5) * 10f64.powi((seed % 5) as i32)
        };
        let mut seen = [0; 2];
        for _ in 0..500 {
            let mut m = Matrix6::from_fn(|_, _| next());
            for _ in 0..2 {
                let want = if m.determinant() < 0.0 { -1 } else { 1 };
                assert_eq!(determinant_sign(&m), want, "{m}");
                seen[usize::from(want > 0)] += 1;
                m.swap_rows(0, 3);
            }
        }
        assert!(seen.iter().all(|&n| n > 300), "{seen:?}");
        assert_eq!(determinant_sign(&Matrix6::zeros()), 1);
    }

    #[test]
    fn a_vanishing_leading_coefficient_is_a_root_at_infinity() {
        let mut c = from_roots(&[1.0, -2.0, 5.0]);
        c.push(1e-30);
        let got = finite_roots(&c);
        assert_eq!(got.len(), 3, "{got:?}");
        for (g, w) in got.iter().zip([-2.0, 1.0, 5.0]) {
            assert!((g - w).abs() < 1e-12, "{g} vs {w}");
        }
    }

    #[test]
    fn half_angles_cover_the_half_turn() {
        let (c, s) = HalfAngle::HALF_TURN.full();
        assert!((c + 1.0).abs() < 1e-15 && s.abs() < 1e-15);
        let (c, s) = HalfAngle::from_tan(1.0).full();
        assert!(c.abs() < 1e-15 && (s - 1.0).abs() < 1e-15);
        // A vanishing t² coefficient: the root at infinity (180°) and the linear one.
        let (roots, n) = quadratic_roots([2.0, 1.0, 0.0]);
        assert_eq!(n, 2);
        assert!(roots[0].cos.abs() < 1e-15);
        assert!((roots[1].sin / roots[1].cos + 2.0).abs() < 1e-12);
    }

    #[test]
    fn turning_matches_sin_cos() {
        for delta in [1e-9, 3e-3, -9.9e-3, 0.2, -2.5] {
            let (c, s) = turn((0.6, 0.8), delta);
            let angle = 0.8f64.atan2(0.6) + delta;
            assert!((c - angle.cos()).abs() < 1e-15 && (s - angle.sin()).abs() < 1e-15);
        }
    }
}
