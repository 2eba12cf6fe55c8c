//! Every forward-kinematics solution (assembly mode) of a joint vector (SPEC.md "Forward
//! kinematics"; issue 5).
//!
//! Given `q`, spherical joint `i` lies on a circle: `P_i(θ_i) = b_i + l_i (cos θ_i v_i +
//! sin θ_i n_i)`, centre `b_i` on the slideway, in the plane normal to `u_i`. The three joints
//! must keep the platform's side lengths, `|P_i - P_j| = |p_i - p_j|`: three equations in the
//! three tilt angles. With `t_i = tan(θ_i / 2)` each is biquadratic in its two unknowns.
//! Eliminating `t_2` (Sylvester resultant of two quadratics) leaves a quartic in `t_3` whose
//! coefficients are quartics in `t_1`; eliminating `t_3` against the third equation (the 6×6
//! Sylvester determinant) leaves one polynomial in `t_1` of degree at most 16. Its coefficients
//! are found by evaluating that determinant on 17 points of a circle in the complex plane and
//! interpolating (a discrete Fourier transform); its roots are the eigenvalues of the
//! companion matrix. Each real root gives `t_3` and `t_2` back from the quadratics, every
//! candidate is polished by Newton on the original equations (then on the six joint
//! constraints), and candidates that do not satisfy them are dropped. A tilt of 180° (the root
//! at infinity of the half-angle substitution) is tried separately.

use nalgebra::{Complex, DMatrix, Matrix6};

use crate::error::{Error, Result};
use crate::forward_kinematics::{FkOptions, forward_kinematics_with};
use crate::geometry::Platform;
use crate::jacobian::jacobian;
use crate::kinematics::{Placement, joint_vector};
use crate::math::{Matrix3, Real, Vector3};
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
}

/// The circle each joint lies on, and the pairwise distances.
struct Circles {
    centre: [Vector3; 3],
    radius: [Real; 3],
    upright: [Vector3; 3],
    outward: [Vector3; 3],
    side: [[Real; 3]; 3],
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
        Self {
            centre: std::array::from_fn(|i| s[i].point_at(q.slide[i])),
            radius: q.leg,
            upright: std::array::from_fn(|i| s[i].upright),
            outward: std::array::from_fn(|i| s[i].tilt_reference),
            side,
        }
    }

    fn point(&self, i: usize, theta: Real) -> Vector3 {
        let (s, c) = theta.sin_cos();
        self.centre[i] + (self.upright[i] * c + self.outward[i] * s) * self.radius[i]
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

    /// `|P_i - P_j|² - D²` at the angles.
    fn residuals(&self, theta: &[Real; 3]) -> [Real; 3] {
        let pts = [0, 1, 2].map(|i| self.point(i, theta[i]));
        [(0, 1), (1, 2), (2, 0)]
            .map(|(i, j)| (pts[i] - pts[j]).norm_squared() - self.side[i][j].powi(2))
    }
}

fn poly(c: &[Real], t: C) -> C {
    c.iter().rev().fold(C::new(0.0, 0.0), |acc, &k| acc * t + k)
}

/// The univariate resultant polynomial in t1 evaluated at a complex point.
fn resultant_at(m12: &[[Real; 3]; 3], m23: &[[Real; 3]; 3], m31: &[[Real; 3]; 3], t1: C) -> C {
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
    // Sylvester matrix of r (degree 4 in t3) and e (degree 2 in t3): 6×6.
    let mut s = Matrix6::<C>::zeros();
    for row in 0..2 {
        for k in 0..5 {
            s[(row, row + k)] = r[4 - k];
        }
    }
    for row in 0..4 {
        for k in 0..3 {
            s[(2 + row, row + k)] = e[2 - k];
        }
    }
    s.determinant()
}

/// The real roots of `Σ c_k t^k` (coefficients from low to high degree), by the eigenvalues of
/// the companion matrix; leading coefficients negligible against the largest are dropped
/// (those roots are at infinity).
fn real_roots(c: &[Real]) -> Vec<Real> {
    let scale = c.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
    if scale == 0.0 {
        return Vec::new();
    }
    let mut degree = c.len() - 1;
    while degree > 0 && c[degree].abs() <= 1e-11 * scale {
        degree -= 1;
    }
    if degree == 0 {
        return Vec::new();
    }
    let lead = c[degree];
    let mut companion = DMatrix::<Real>::zeros(degree, degree);
    for k in 0..degree {
        companion[(0, k)] = -c[degree - 1 - k] / lead;
        if k + 1 < degree {
            companion[(k + 1, k)] = 1.0;
        }
    }
    let Some(schur) = nalgebra::linalg::Schur::try_new(companion, 1e-14, 10_000) else {
        return Vec::new();
    };
    schur
        .complex_eigenvalues()
        .iter()
        .filter(|z| z.im.abs() <= 1e-4 * (1.0 + z.re.abs()))
        .map(|z| z.re)
        .collect()
}

/// The roots in t of `m0 + m1 t + m2 t²` (real), as angles `2 atan t`; a vanishing `m2`
/// adds the root at infinity (180°).
fn quadratic_angles(m: [Real; 3]) -> Vec<Real> {
    let scale = m.iter().fold(0.0, |a: Real, v| a.max(v.abs())).max(1e-300);
    let mut out = Vec::new();
    if m[2].abs() <= 1e-10 * scale {
        out.push(std::f64::consts::PI);
        if m[1].abs() > 1e-12 * scale {
            out.push(2.0 * (-m[0] / m[1]).atan());
        }
        return out;
    }
    let disc = m[1] * m[1] - 4.0 * m[2] * m[0];
    // Near-double roots: accept a slightly negative discriminant, Newton will settle it.
    if disc < -1e-9 * scale * scale {
        return out;
    }
    let sq = disc.max(0.0).sqrt();
    for t in [(-m[1] + sq) / (2.0 * m[2]), (-m[1] - sq) / (2.0 * m[2])] {
        out.push(2.0 * t.atan());
    }
    out
}

fn coefficient_of(m: &[[Real; 3]; 3], fixed_first: bool, value: Real) -> [Real; 3] {
    // The biquadratic as a quadratic in the other variable with the first (or second) fixed.
    let (s, c) = (value / 2.0).sin_cos();
    // t = tan(value/2), handled by homogenising: t^p = s^p c^(2-p) (times 1/c² overall).
    let w = [c * c, s * c, s * s];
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

/// Newton on the three tilt angles for the three side-length equations.
fn polish_angles(circles: &Circles, mut theta: [Real; 3]) -> Option<[Real; 3]> {
    for _ in 0..50 {
        let f = circles.residuals(&theta);
        if f.iter().all(|v| v.abs() < 1e-22) {
            return Some(theta);
        }
        let h = 1e-7;
        let mut j = Matrix3::zeros();
        for k in 0..3 {
            let mut tp = theta;
            let mut tm = theta;
            tp[k] += h;
            tm[k] -= h;
            let (fp, fm) = (circles.residuals(&tp), circles.residuals(&tm));
            for r in 0..3 {
                j[(r, k)] = (fp[r] - fm[r]) / (2.0 * h);
            }
        }
        let step = j.lu().solve(&Vector3::new(-f[0], -f[1], -f[2]))?;
        for k in 0..3 {
            theta[k] += step[k];
        }
        if step.amax() < 1e-15 {
            break;
        }
    }
    let f = circles.residuals(&theta);
    f.iter().all(|v| v.abs() < 1e-12).then_some(theta)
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
    Some(Placement {
        origin: pts[0] - rotation * p[0],
        rotation,
    })
}

/// Every real assembly mode of a joint vector, sorted by distance from `reference` (a sum of
/// metres and radians over the pose components).
///
/// # Errors
/// [`Error::InvalidInput`] for a non-finite joint vector, and when no real assembly exists
/// (the legs cannot close the loop).
pub fn assembly_modes(
    platform: &Platform,
    joints: &JointVector,
    reference: &Pose,
) -> Result<Vec<AssemblyMode>> {
    joints.ensure_finite("joints")?;
    let circles = Circles::new(platform, joints);
    let m12 = circles.biquadratic(0, 1);
    let m23 = circles.biquadratic(1, 2);
    let m31 = circles.biquadratic(2, 0);
    // Interpolate the degree-16 polynomial on 17 points of the unit circle (DFT).
    const N: usize = 17;
    let values: Vec<C> = (0..N)
        .map(|k| {
            let z = C::from_polar(1.0, 2.0 * std::f64::consts::PI * k as Real / N as Real);
            resultant_at(&m12, &m23, &m31, z)
        })
        .collect();
    let coefficients: Vec<Real> = (0..N)
        .map(|d| {
            let sum: C = (0..N)
                .map(|k| {
                    values[k]
                        * C::from_polar(
                            1.0,
                            -2.0 * std::f64::consts::PI * (k * d) as Real / N as Real,
                        )
                })
                .sum();
            sum.re / N as Real
        })
        .collect();
    let mut theta1: Vec<Real> = real_roots(&coefficients)
        .iter()
        .map(|t| 2.0 * t.atan())
        .collect();
    theta1.push(std::f64::consts::PI);
    let mut candidates: Vec<[Real; 3]> = Vec::new();
    for &a in &theta1 {
        for c3 in quadratic_angles(coefficient_of(&m31, false, a)) {
            for c2 in quadratic_angles(coefficient_of(&m12, true, a)) {
                candidates.push([a, c2, c3]);
            }
        }
    }
    let options = FkOptions::default();
    let mut modes: Vec<AssemblyMode> = Vec::new();
    candidates.dedup_by(|a, b| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-9));
    for candidate in candidates {
        // The pairing of t2 and t3 roots is not known: keep those that satisfy all three.
        let f = circles.residuals(&candidate);
        let scale = circles
            .side
            .iter()
            .flatten()
            .fold(1.0, |m: Real, v| m.max(v * v));
        if f.iter().any(|v| v.abs() > 1e-3 * scale) {
            continue;
        }
        // Polish on the six joint constraints from the candidate's pose; should Newton fail
        // there, polish the angles on the side equations first and try again.
        let solve = |theta: &[Real; 3]| {
            let pts = [0, 1, 2].map(|i| circles.point(i, theta[i]));
            let placement = placement_from_points(platform, &pts)?;
            let guess = placement.to_pose(platform.home_height());
            forward_kinematics_with(platform, joints, &guess, &options).ok()
        };
        let Some(fk) = solve(&candidate)
            .or_else(|| polish_angles(&circles, candidate).and_then(|t| solve(&t)))
        else {
            continue;
        };
        let q = joint_vector(platform, &fk.pose)?;
        let residual = (0..6)
            .map(|k| (q.to_array()[k] - joints.to_array()[k]).abs())
            .fold(0.0, Real::max);
        if residual > 1e-9 {
            continue;
        }
        let same = |m: &AssemblyMode| {
            let a = Placement::from_pose(&m.pose, platform.home_height());
            (a.origin - fk.placement.origin).amax() < 1e-7
                && (a.rotation - fk.placement.rotation).amax() < 1e-7
        };
        if modes.iter().any(same) {
            continue;
        }
        let j = jacobian(platform, &fk.pose)?;
        modes.push(AssemblyMode {
            pose: fk.pose,
            residual,
            det_sign: if j.determinant() >= 0.0 { 1 } else { -1 },
        });
    }
    if modes.is_empty() {
        return Err(Error::InvalidInput {
            what: "joints".into(),
            reason: "no real assembly: the legs cannot hold a platform of this size".into(),
        });
    }
    let distance = |p: &Pose| {
        let (a, b) = (p.to_array(), reference.to_array());
        (0..6).map(|k| (a[k] - b[k]).abs()).sum::<Real>()
    };
    modes.sort_by(|a, b| distance(&a.pose).total_cmp(&distance(&b.pose)));
    Ok(modes)
}
