//! Euler-Bernoulli finite-element model of the link: Hermite cubic elements, consistent mass,
//! hub and tip lumped terms (MODEL.md sections 1 and 4). The oracle the exact EB solver is
//! tested against; it shares no code with it except the normalisation convention.
//!
//! Assembled in the dimensionless form of [`crate::modes::eb`] (`xi = x / L`, rotations
//! `dphi/dxi`, stiffness in `E I / L^3`, mass in `mu L`), element length `h = 1 / N`:
//! ```text
//! k_e = 1/h^3 [[12, 6h, -12, 6h], [6h, 4h^2, -6h, 2h^2], [-12, -6h, 12, -6h], [6h, 2h^2, -6h, 4h^2]]
//! m_e = h/420 [[156, 22h, 54, -13h], [22h, 4h^2, 13h, -3h^2], [54, 13h, 156, -22h],
//!              [-13h, -3h^2, -22h, 4h^2]]
//! ```
//! plus `kappa = c L / (E I)` (stiffness) and `eta_h = J_h / (mu L^3)` (mass) on the root
//! rotation, `m = M_p / (mu L)` on the tip displacement, `eta_p = J_p / (mu L^3)` on the tip
//! rotation; `w(0) = 0` removed, and `w'(0) = 0` for a clamped root. The eigenvalues of
//! `K v = beta^4 M v` are `beta^4 = (lambda L)^4`, solved in shifted inverse form through the
//! Cholesky factor `K + sigma M = L L^T` (`sigma = 1`) as the symmetric problem
//! `L^-1 M L^-T y = y / (beta^4 + sigma)` (banded Cholesky and Lanczos for the wanted modes only,
//! `fem::lowest_modes`), which resolves the low
//! modes to relative accuracy however fine the mesh or heavy the hub and tip. Each eigenvector
//! is then recomputed by inverse iteration on the banded pencil at its eigenvalue (nalgebra's
//! eigenvectors of close pairs can come out mixed, dimforge/nalgebra#1109), and each eigenvalue
//! replaced by the Rayleigh quotient of its eigenvector, with the strain energy summed without
//! cancellation.
//!
//! Rayleigh-Ritz: every FE eigenvalue bounds the exact one of the same index from above, and
//! the error of a frequency falls as `h^4` (cubic elements, energy norm error `O(h^2)`, doubled
//! for the eigenvalue).
//!
//! The rigid mode of a pinned link with a free joint is exactly representable by Hermite cubics
//! (`Phi = x`); its eigenvalue (zero to round-off) is replaced by `omega = 0` and its shape by
//! `ModeShape::Rigid { scale: 1 }`, so both solvers return the same rigid mode.

use super::FemShape;
use super::{lowest_modes, BandCholesky};
use crate::beam::{Link, RootBoundary, Theory};
use crate::modes::eb::{normalise, validate};
use crate::modes::{Method, Mode, ModeError, ModeSet, ModeShape};
use nalgebra::DMatrix;

/// Largest mesh accepted: about `2 N` unknowns; the assembly keeps two dense `2N x 2N` matrices
/// (32 MB each at this size), the eigen-solution is banded (`O(N m^2)`, `m` Lanczos steps).
pub const MAX_ELEMENTS: usize = 1000;

/// Element stiffness (units `E I / L^3`) and consistent mass (units `mu L`) of length `h`.
fn element(h: f64) -> ([[f64; 4]; 4], [[f64; 4]; 4]) {
    let (h2, h3) = (h * h, h * h * h);
    let k = [
        [12.0, 6.0 * h, -12.0, 6.0 * h],
        [6.0 * h, 4.0 * h2, -6.0 * h, 2.0 * h2],
        [-12.0, -6.0 * h, 12.0, -6.0 * h],
        [6.0 * h, 2.0 * h2, -6.0 * h, 4.0 * h2],
    ]
    .map(|r| r.map(|x| x / h3));
    let m = [
        [156.0, 22.0 * h, 54.0, -13.0 * h],
        [22.0 * h, 4.0 * h2, 13.0 * h, -3.0 * h2],
        [54.0, 13.0 * h, 156.0, -22.0 * h],
        [-13.0 * h, -3.0 * h2, -22.0 * h, 4.0 * h2],
    ]
    .map(|r| r.map(|x| x * h / 420.0));
    (k, m)
}

/// Semi-bandwidth of the assembled matrices: an element couples dofs `2e .. 2e + 3`.
const BAND: usize = 3;

/// LU factors with partial pivoting of a banded matrix (lower bandwidth `BAND`, upper `BAND`,
/// the upper factor's widened to `2 BAND` by the row interchanges), as LAPACK's `gbtrf`.
struct BandLu {
    n: usize,
    /// Row `i` of `U`: columns `i ..= i + 2 BAND`.
    u: Vec<[f64; 2 * BAND + 1]>,
    /// Multipliers of step `k`: rows `k + 1 ..= k + BAND`.
    l: Vec<[f64; BAND]>,
    piv: Vec<usize>,
}

impl BandLu {
    /// Factor `a` (entries outside the band are ignored); a zero pivot is replaced by
    /// `eps * max|a|`, harmless for inverse iteration (it only needs a nearly singular solve).
    fn new(a: impl Fn(usize, usize) -> f64, n: usize) -> Self {
        // Working rows: columns i - BAND ..= i + 2 BAND, offset by BAND.
        const W: usize = 3 * BAND + 1;
        let mut rows: Vec<[f64; W]> = (0..n)
            .map(|i| {
                let mut r = [0.0; W];
                for (o, x) in r.iter_mut().enumerate().take(2 * BAND + 1) {
                    if let Some(j) = (i + o).checked_sub(BAND) {
                        if j < n {
                            *x = a(i, j);
                        }
                    }
                }
                r
            })
            .collect();
        let big = rows
            .iter()
            .flat_map(|r| r.iter())
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let tiny = f64::EPSILON * big.max(f64::MIN_POSITIVE);
        let at = |i: usize, j: usize| j + BAND - i; // index of column j in row i
        let mut l = vec![[0.0; BAND]; n];
        let mut piv = vec![0; n];
        for k in 0..n {
            let last = (k + BAND).min(n - 1);
            let p = (k..=last)
                .max_by(|&x, &y| rows[x][at(x, k)].abs().total_cmp(&rows[y][at(y, k)].abs()))
                .unwrap_or(k);
            piv[k] = p;
            if p != k {
                for j in k..=(k + 2 * BAND).min(n - 1) {
                    let (ik, ip) = (at(k, j), at(p, j));
                    let t = rows[k][ik];
                    rows[k][ik] = rows[p][ip];
                    rows[p][ip] = t;
                }
            }
            if rows[k][at(k, k)] == 0.0 {
                rows[k][at(k, k)] = tiny;
            }
            let pivot = rows[k][at(k, k)];
            for i in (k + 1)..=last {
                let f = rows[i][at(i, k)] / pivot;
                l[k][i - k - 1] = f;
                rows[i][at(i, k)] = 0.0;
                for j in (k + 1)..=(k + 2 * BAND).min(n - 1) {
                    rows[i][at(i, j)] -= f * rows[k][at(k, j)];
                }
            }
        }
        let u = rows
            .iter()
            .map(|r| {
                let mut x = [0.0; 2 * BAND + 1];
                x.copy_from_slice(&r[BAND..]);
                x
            })
            .collect();
        BandLu { n, u, l, piv }
    }

    fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            b.swap(k, self.piv[k]);
            for i in (k + 1)..=(k + BAND).min(n - 1) {
                b[i] -= self.l[k][i - k - 1] * b[k];
            }
        }
        for k in (0..n).rev() {
            let hi = (k + 2 * BAND).min(n - 1);
            let s: f64 = b[k + 1..=hi]
                .iter()
                .zip(&self.u[k][1..])
                .fold(b[k], |s, (x, u)| s - u * x);
            b[k] = s / self.u[k][0];
        }
    }
}

/// Banded product `y = a x`.
fn band_mul(a: &DMatrix<f64>, x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(BAND);
            let hi = (i + BAND).min(n - 1);
            (lo..=hi).map(|j| a[(i, j)] * x[j]).sum()
        })
        .collect()
}

/// Eigenvector of `K v = s M v` for `s` an accurate eigenvalue: three steps of inverse
/// iteration `(K - s M) x = M v` from `start` (plus a small smooth perturbation, so that every
/// mode is present in it), each dividing the other modes' share by `|lambda_j - s| / |lambda - s|`.
fn inverse_iteration(k: &DMatrix<f64>, m: &DMatrix<f64>, s: f64, start: &[f64]) -> Vec<f64> {
    let n = start.len();
    let lu = BandLu::new(|i, j| k[(i, j)] - s * m[(i, j)], n);
    let scale = start.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let mut v: Vec<f64> = start
        .iter()
        .enumerate()
        .map(|(i, x)| x + 1e-6 * scale * (1.0 + (i as f64 * 0.7).sin()))
        .collect();
    for _ in 0..3 {
        let mut x = band_mul(m, &v);
        lu.solve(&mut x);
        let norm = x.iter().fold(0.0f64, |a, y| a.max(y.abs()));
        if !(norm.is_finite() && norm > 0.0) {
            return start.to_vec();
        }
        v = x.iter().map(|y| y / norm).collect();
    }
    v
}

/// `v_e^T k_e v_e = ∫_0^h (phi'')^2 = h (a^2 + a b + b^2) / 3`, with `phi''` linear from `a` at the
/// element's start to `b` at its end, `a = (6 d - 4 t0 - 2 t1) / h`, `b = (-6 d + 2 t0 + 4 t1) / h`,
/// `d = (w1 - w0) / h`: the same quadratic form as `k_e` without its `1 / (lambda h)^4`
/// cancellation.
fn strain_energy(h: f64, v: [f64; 4]) -> f64 {
    let d = (v[2] - v[0]) / h;
    let a = (6.0 * d - 4.0 * v[1] - 2.0 * v[3]) / h;
    let b = (-6.0 * d + 2.0 * v[1] + 4.0 * v[3]) / h;
    h * (a * a + a * b + b * b) / 3.0
}

/// Solve `count` flexible EB modes with `elements` Hermite elements (mode layout of
/// [`crate::modes::eb::solve`]). Errors: not an EB link, non-physical parameters, zero elements,
/// or fewer degrees of freedom than modes asked for.
pub fn solve(
    link: &Link,
    count: usize,
    joint_stiffness: f64,
    elements: usize,
) -> Result<ModeSet, ModeError> {
    if link.theory != Theory::EulerBernoulli {
        return Err(ModeError::Theory {
            solver: "Euler-Bernoulli finite-element model",
            theory: link.theory.name(),
        });
    }
    validate(link, joint_stiffness)?;
    if elements == 0 || elements > MAX_ELEMENTS {
        return Err(ModeError::Elements {
            model: "the finite-element model",
            max: MAX_ELEMENTS,
            elements,
        });
    }
    let pinned = link.root == RootBoundary::Pinned;
    let (mu, l, ei) = (
        link.mass_per_length(),
        link.length,
        link.flexural_rigidity(),
    );
    let kappa = if pinned {
        joint_stiffness * l / ei
    } else {
        0.0
    };
    let rigid = pinned && joint_stiffness == 0.0;
    let wanted = count.saturating_add(usize::from(pinned));

    // Global dofs (w_0, t_0, w_1, t_1, ...); the first `fixed` are removed.
    let fixed = if pinned { 1 } else { 2 };
    let ndof = 2 * (elements + 1) - fixed;
    if wanted > ndof {
        return Err(ModeError::TooFewFreedoms {
            wanted,
            model: "a finite-element model",
            freedoms: ndof,
            unit: "degrees of freedom",
        });
    }
    let h = 1.0 / elements as f64;
    let (ke, me) = element(h);
    let mut k = DMatrix::<f64>::zeros(ndof, ndof);
    let mut m = DMatrix::<f64>::zeros(ndof, ndof);
    for e in 0..elements {
        for a in 0..4 {
            let Some(i) = (2 * e + a).checked_sub(fixed) else {
                continue;
            };
            for b in 0..4 {
                let Some(j) = (2 * e + b).checked_sub(fixed) else {
                    continue;
                };
                k[(i, j)] += ke[a][b];
                m[(i, j)] += me[a][b];
            }
        }
    }
    if pinned {
        k[(0, 0)] += kappa;
        m[(0, 0)] += link.hub_inertia / (mu * l.powi(3));
    }
    m[(ndof - 2, ndof - 2)] += link.tip_mass / (mu * l);
    m[(ndof - 1, ndof - 1)] += link.tip_inertia / (mu * l.powi(3));

    // Shifted inverse form: K + sigma M = L L^T, then L^-1 M L^-T y = y / (beta^4 + sigma).
    // The Lanczos solver's absolute error is eps times the largest eigenvalue, here
    // 1 / (beta_1^4 + sigma) <= 1 / sigma: the low modes (the ones that matter, and the ones
    // whose beta^4 can be tiny beside the 1/h^4 of the mesh) are resolved to relative accuracy.
    const SIGMA: f64 = 1.0;
    let chol = BandCholesky::new(|i, j| k[(i, j)] + SIGMA * m[(i, j)], ndof, BAND).ok_or(
        ModeError::Factorisation("finite-element stiffness matrix is not positive definite"),
    )?;
    let (nus, starts) = lowest_modes(&chol, |i, j| m[(i, j)], wanted);

    let mut modes = Vec::with_capacity(wanted);
    for (rank, (nu, v0)) in nus.iter().zip(&starts).enumerate() {
        if rank == 0 && rigid {
            modes.push(Mode {
                omega: 0.0,
                lambda: 0.0,
                shape: ModeShape::Rigid { scale: 1.0 },
            });
            continue;
        }
        // The eigenvector is refined by inverse iteration on the banded pencil at its
        // eigenvalue (the Lanczos Ritz vector is accurate to eps / gap only, and a close
        // pair's vectors can mix).
        let shift = 1.0 / nu - SIGMA;
        let v = inverse_iteration(&k, &m, shift, v0);
        // Nodal values with 1 m scale: Phi(x_i) = w_i, Phi'(x_i) = (dphi/dxi)_i / L.
        let full = |g: usize| if g < fixed { 0.0 } else { v[g - fixed] };
        let mut shape = FemShape {
            length: l,
            displacement: (0..=elements).map(|i| full(2 * i)).collect(),
            rotation: (0..=elements).map(|i| full(2 * i + 1) / l).collect(),
        };
        // ∫ Phi^2 dx = L ∑_e v_e^T m_e v_e (the consistent mass is the exact integral of the
        // Hermite interpolant squared).
        let mut integral = 0.0;
        for e in 0..elements {
            let ve = [
                full(2 * e),
                full(2 * e + 1),
                full(2 * e + 2),
                full(2 * e + 3),
            ];
            for a in 0..4 {
                for b in 0..4 {
                    integral += ve[a] * me[a][b] * ve[b];
                }
            }
        }
        let p0 = shape.eval(0.0);
        let pl = shape.eval(l);
        let f = normalise(
            link,
            l * integral,
            [p0.phi, p0.dphi, p0.dpsi, 0.0],
            [pl.phi, pl.dphi, pl.dpsi, 0.0],
        );
        shape.displacement.iter_mut().for_each(|x| *x *= f);
        shape.rotation.iter_mut().for_each(|x| *x *= f);
        // Rayleigh quotient of the eigenvector, with the strain energy summed without
        // cancellation (see `strain_energy`): its error is quadratic in the eigenvector's.
        let mut stiff = 0.0;
        for e in 0..elements {
            stiff += strain_energy(
                h,
                [
                    full(2 * e),
                    full(2 * e + 1),
                    full(2 * e + 2),
                    full(2 * e + 3),
                ],
            );
        }
        if pinned {
            stiff += kappa * full(1) * full(1);
        }
        let lumped = if pinned {
            link.hub_inertia / (mu * l.powi(3)) * full(1) * full(1)
        } else {
            0.0
        } + link.tip_mass / (mu * l) * full(2 * elements).powi(2)
            + link.tip_inertia / (mu * l.powi(3)) * full(2 * elements + 1).powi(2);
        let beta = (stiff / (integral + lumped)).max(0.0).powf(0.25);
        let lambda = beta / l;
        modes.push(Mode {
            omega: link.omega_of_lambda(lambda),
            lambda,
            shape: ModeShape::Piecewise(std::sync::Arc::new(shape)),
        });
    }
    Ok(ModeSet {
        link: link.clone(),
        joint_stiffness,
        modes,
        modal_mass: link.modal_mass(),
        method: Method::Fem,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modes::eb::tests::unit_link;

    #[test]
    fn element_matrices_reproduce_rigid_motions() {
        // k_e annihilates the rigid translation (1, 0, 1, 0) and rotation (0, 1, h, 1);
        // m_e integrates 1 to h and x^2 over [0, h] to h^3 / 3.
        let h = 0.3;
        let (k, m) = element(h);
        for r in [[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, h, 1.0]] {
            for row in &k {
                let s: f64 = row.iter().zip(&r).map(|(a, b)| a * b).sum();
                assert!(s.abs() < 1e-12);
            }
        }
        let quad = |v: [f64; 4]| -> f64 {
            (0..4)
                .map(|a| (0..4).map(|b| v[a] * m[a][b] * v[b]).sum::<f64>())
                .sum()
        };
        assert!((quad([1.0, 0.0, 1.0, 0.0]) - h).abs() < 1e-15);
        assert!((quad([0.0, 1.0, h, 1.0]) - h.powi(3) / 3.0).abs() < 1e-15);
    }

    #[test]
    fn strain_energy_is_the_element_stiffness_form() {
        let h = 0.37;
        let (k, _) = element(h);
        let v = [0.3, -1.2, 0.7, 2.1];
        let form: f64 = (0..4)
            .map(|a| (0..4).map(|b| v[a] * k[a][b] * v[b]).sum::<f64>())
            .sum();
        assert!((strain_energy(h, v) - form).abs() < 1e-12 * form.abs());
    }

    #[test]
    fn band_lu_solves() {
        // A banded, indefinite, pivot-demanding matrix against a dense solve.
        let n = 9;
        let a = DMatrix::from_fn(n, n, |i, j| {
            if i.abs_diff(j) > BAND {
                0.0
            } else if i == j {
                if i % 3 == 0 {
                    1e-14
                } else {
                    -2.0 + i as f64
                }
            } else {
                1.0 / (1.0 + i as f64 + 2.0 * j as f64)
            }
        });
        let b: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let lu = BandLu::new(|i, j| a[(i, j)], n);
        let mut x = b.clone();
        lu.solve(&mut x);
        let r = band_mul(&a, &x);
        for (ri, bi) in r.iter().zip(&b) {
            assert!((ri - bi).abs() < 1e-12, "{ri} vs {bi}");
        }
    }

    #[test]
    fn too_few_dofs_is_an_error() {
        let link = unit_link(RootBoundary::Clamped, 0.0, 0.0, 0.0);
        assert!(solve(&link, 5, 0.0, 2).is_err());
        assert!(solve(&link, 4, 0.0, 2).is_ok());
    }
}
