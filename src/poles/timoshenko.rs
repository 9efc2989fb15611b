//! The closed-loop poles of model `timoshenko-kv` at any joint order, by the characteristic
//! function of the rank-one joint (MODEL.md sections 3 and 4), with the machinery of
//! eb-fractional ([`super::all_poles_until`]: homotopy from the free joint, Newton's method,
//! the argument-principle count).
//!
//! The modal equations of `timoshenko-kv` (`src/model/timoshenko_kv.rs`) in the Laplace domain
//! are `Z(s) q = b tau` with
//! ```text
//! Z(s) = Z_0(s) + K(s) b b^T,   Z_0(s) = J s^2 I + s H + J W2,   K(s) = c + d s^alpha,
//! ```
//! `b = Psi(0)` (the joint acts through the hub angle `theta = b^T q`), `H` the dense
//! Kelvin-Voigt + air damping matrix. By the matrix determinant lemma
//! `det Z = det Z_0 (1 + K(s) G(s))`, `G(s) = b^T Z_0(s)^-1 b`: the poles on the principal
//! sheet are the zeros of `phi = 1 + K G` with `|arg s| < pi`, as for eb-fractional.
//!
//! **`G` in the form of [`Plant`]**. The rigid mode (index 0, `omega_0 = 0`, no damping
//! coupling: `H_0j = 0`, true without air damping since `Psi_0' = 0`) gives `b_0^2 / (J s^2)`.
//! With air damping (`beam.air_damping > 0`, [`rigid_mode_coupled`]) the rigid mode joins the
//! pencil: `Z_0(0) = J W2` has the null vector `e_0`, a simple eigenvalue at `0` (the rigid
//! rotation, `Z_0'(0) = H`: the exact residue `r_0 = b_0^2 / H_00`), and the drag eigenvalue
//! `-p` (real, near `-H_00 / J`, on the cut: the real eigenvalue with the largest rigid
//! component). The two make one term
//! ```text
//! r_0 / s + r_d / (s + p) = (beta + eta s) / (s (s + p)),   beta = r_0 p,   eta = r_0 + r_d,
//! ```
//! `D = s^2 + p s` ([`Plant::is_drag`]: `omega = 0`, `2 xi omega = p`), with `eta` from the sum
//! rule `sum_k r_k = 0` (`G ~ b^T b / (J s^2)` has no `1/s` term) over the other terms and the
//! residues left out of `G` (below), because `r_0 + r_d` cancels to `~u b_0^2 / H_00`, large for
//! weak air damping. The pole finder folds `D` into the contour's factor on the cut, starts a
//! path from `-p` on the cut and follows a complex gain path ([`Plant::complex_path`]).
//! The flexible block is a symmetric quadratic pencil `Z_f(s)`; at a simple eigenvalue
//! `lambda_k` (from the real Schur form of its balanced `2N x 2N` companion, then refined by
//! inverse iteration with the two-sided Rayleigh functional, Lancaster 1966:
//! `lambda <- lambda - v^T Z_f(lambda) v / v^T Z_f'(lambda) v`) with right = left eigenvector
//! `v` (`Z_f` symmetric), `Z_f^-1` has the residue `v v^T / (v^T Z_f'(lambda_k) v)`, so
//! ```text
//! G_f(s) = sum_k r_k / (s - lambda_k),   r_k = (b^T v_k)^2 / (v_k^T (2 J lambda_k I + H) v_k),
//! ```
//! and a conjugate pair (or two real roots of an overdamped mode) is one real term
//! `(beta + eta s) / D(s)`, `D = (s - lambda_k)(s - lambda_l)`, `eta = r_k + r_l`,
//! `beta = -(r_k lambda_l + r_l lambda_k)`. Evaluating `phi` is then O(N).
//!
//! Cost: the Schur form O(N^3); the refinement about two LUs of `Z_f` per eigenvalue
//! (O(N^3) each, O(N^4) in all); the polish and verification at most four LUs of `Z_0` per
//! pole (one per point, serving both its Newton step and its backward error; `||H||_2` once
//! per model), a near-cut pole one LU per Newton step. The LUs ([`Lu`]) are nalgebra's
//! operations in its order on split real and imaginary parts, bit for bit the same numbers.
//! Measured at 45 modes (`modes --poles`, callgrind instructions of the whole command at
//! `alpha = 0.7904`): 557e6 before, 324e6 now; the LUs are about half of it (5 modes 4-8 ms,
//! 20 modes 19-27 ms, `benches/poles.rs`), on top of the O(N)-per-step search of
//! eb-fractional.
//!
//! **The loop with air damping** ([`HubLoop`], [`timoshenko_loop_plant`]). A controller
//! makes the rank-one update non-symmetric,
//! ```text
//! Z_L(s) = Z_0(s) + b u(s)^T,   u = K_L b + w,   K_L = c + d s^alpha + b_e s + k_i / s,
//! w(s) = K_q + s K_v,
//! ```
//! and the determinant lemma `det(Z_0 + b u^T) = det Z_0 (1 + u^T Z_0^-1 b)` gives
//! `phi = 1 + K_L G + H`, `H = w^T Z_0^-1 b`. `H` has the poles of `Z_0^-1`: at a simple
//! eigenvalue `lambda_k` the residue `R_k = v_k v_k^T / (v_k^T Z_0'(lambda_k) v_k)`, so
//! `rho_k = (K_q + lambda_k K_v)^T R_k b` ([`loop_residue`]; `s Z_0^-1 = sum_k lambda_k R_k /
//! (s - lambda_k) + sum_k R_k`, and `sum_k R_k = 0`). With air damping the rigid rotation and
//! the drag pole give the drag term of `H`,
//! ```text
//! rho_0 / s + rho_d / (s + p) = (a_0 + g_0 s) / (s (s + p)),   a_0 = rho_0 p,   g_0 = rho_0 + rho_d,
//! ```
//! with the same `D = s (s + p)` as `G`'s ([`drag_loop_term`]):
//! * `rho_0` is exact: `Z_0(0) = J W2` has the null vector `e_0`, `Z_0'(0) = H`, so
//!   `R_0 = e_0 e_0^T / H_00` and `rho_0 = K_q,0 b_0 / H_00` (`K_v` drops out at `lambda = 0`);
//!   `a_0 = rho_0 p` has no cancellation (`rho_0 ~ 1 / H_00`, `p ~ H_00 / J`).
//! * `g_0` is from the sum rule. `Z_0^-1 = I / (J s^2) - H / (J^2 s^3) + ...` at infinity
//!   against `sum_k R_k / (s - lambda_k) = sum_k R_k / s + sum_k lambda_k R_k / s^2 + ...`
//!   gives `sum_k R_k = 0` and `sum_k lambda_k R_k = I / J`, so over every residue (the terms
//!   of the plant and the on-cut ones left out of it)
//!   `sum_k rho_k = K_q^T (sum_k R_k) b + K_v^T (sum_k lambda_k R_k) b = K_v^T b / J`, and
//!   `g_0 = K_v^T b / J - sum_(k != 0, d) rho_k`. The direct `rho_0 + rho_d` cancels: for weak
//!   air damping `rho_d = -rho_0 + O(1)` with `|rho_0| = |K_q,0 b_0| / H_00` large, and `rho_d`
//!   from the eigenvector carries an error `~u |rho_0|` (measured: 8.4e-9 of `|H|` at
//!   `beam.air_damping = 1e-8`, against 7.5e-15 by the sum rule; the sum has only the `O(1)`
//!   residues of the flexible terms).
//!
//! The search takes the drag term into the loop's contour factor on the cut
//! ([`Plant::factors_z`]) and its starts and inner radius from the small-`|s|` behaviour of
//! `s (s + p) phi` ([`Plant::drag_monomials`]); each pole is then verified on `Z_L` as any
//! loop's ([`loop_polish_and_verify`]).
//!
//! **Verification against `Z(s)` itself**. Every pole is polished by Newton's method on
//! `1/G + K` with `G` from an LU of `Z_0(s)` (regular at the open-loop poles) and accepted only
//! if `(s, x)`, `x = Z_0(s)^-1 b` (the null vector of `Z(s)`: `Z x = b phi`), is an eigenpair
//! of a relative perturbation of the matrices of at most [`BACKWARD_TOL`]: the backward error
//! of Tisseur (2000), `||Z(s) x|| / ((J |s|^2 + ||H|| |s| + J omega_max^2 + |K| ||b||^2) ||x||)`,
//! `Z(s) x` multiplied out from the matrices.
//!
//! **A controller's loop** ([`HubLoop`]) is the same search on `phi = 1 + K_L G + H`; its
//! overdamped free-joint roots left out of the plant (next to the cut, first-order shift below
//! [`LOOP_SHIFT`]` |lambda|`) are found one by one by Newton's method on the bordered
//! `det Z_L(s) / det M(s)` ([`loop_bordered`]), not on `phi / G`: a root of tiny residue `r`
//! (the Kelvin-Voigt cluster near `-E / K_D`) has a zero of `G`, a pole of `phi / G`, within
//! `|r / G_rest|` of it, which threw Newton's method off (a strain gain on 15 or more modes
//! of the shipped arm). The cluster's roots are ~1e-3 `|lambda|` apart and the shift below
//! 1e-6 `|lambda|`, so Newton on a function regular there converges from `lambda` to its own
//! pole; the count stays the argument principle's on the plant plus these poles.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::model::timoshenko_kv::TimoshenkoKvModel;

use super::{LoopGains, Plant, PoleError};

/// Backward error accepted for a pole of `Z(s)` (relative perturbation of `J I`, `H`, `J W2`
/// and `b b^T`): an exact pole computed in floating point reaches `~n u`; 1e-11 leaves room
/// for the `O(N)` terms of the polished `G` and the conditioning of `x` near an open-loop pole.
pub const BACKWARD_TOL: f64 = 1e-11;

/// `Z_0(s) = J s^2 I + s H + J W2` of the indices `idx` (n x n, complex), column-major.
fn z0(model: &TimoshenkoKvModel, idx: &[usize], s: Complex64) -> Vec<Complex64> {
    let jm = model.modal_mass;
    let n = idx.len();
    let mut z = Vec::with_capacity(n * n);
    for &j in idx {
        for &i in idx {
            let h = s * model.damping[(i, j)];
            z.push(if i == j {
                jm * (s * s + model.omega[i] * model.omega[i]) + h
            } else {
                h
            });
        }
    }
    z
}

/// `Z_0'(s) v = 2 J s v + H v` of the indices `idx` (`v` in the order of `idx`), summed over
/// the columns in order as nalgebra's matrix-vector product of the same (complex) matrix.
fn dz0_times(
    model: &TimoshenkoKvModel,
    idx: &[usize],
    s: Complex64,
    v: &[Complex64],
) -> Vec<Complex64> {
    let two_js = 2.0 * model.modal_mass * s;
    let mut y = vec![Complex64::default(); idx.len()];
    for (b, &j) in idx.iter().enumerate() {
        let vj = v[b];
        for (a, &i) in idx.iter().enumerate() {
            let h = model.damping[(i, j)];
            let term = if i == j {
                (two_js + h) * vj
            } else {
                Complex64::new(h * vj.re, h * vj.im)
            };
            y[a] = if b == 0 { term } else { term + y[a] };
        }
    }
    y
}

/// `v^T M v` (no conjugation: the pencil is complex symmetric) of the column-major `n x n`
/// matrix `m`, `(M v)_i` summed over the columns in order.
fn quad(v: &[Complex64], m: &[Complex64]) -> Complex64 {
    let n = v.len();
    let mut y = vec![Complex64::default(); n];
    for (j, col) in m.chunks_exact(n).enumerate() {
        let vj = v[j];
        for (yi, &mij) in y.iter_mut().zip(col) {
            *yi = if j == 0 { mij * vj } else { mij * vj + *yi };
        }
    }
    dot(&y, v)
}

/// `sum_i a_i b_i` (no conjugation), summed in order from zero.
fn dot(a: &[Complex64], b: &[Complex64]) -> Complex64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Gaussian elimination with partial pivoting of a dense complex `n x n` matrix (column-major),
/// `P Z = L U`: the operations of nalgebra's `LU::new` and `LU::solve` in their order
/// (pivot of the largest `|Re| + |Im|`, first of equals; multipliers by the reciprocal of the
/// pivot; column-by-column rank-one updates), so every non-zero number is the same to the bit,
/// without its generic `a x c + beta y` (`c = beta = 1`) per entry: `n^3 / 3` complex
/// multiply-adds, about three times faster at 45 modes (`benches/poles.rs`).
struct Lu {
    n: usize,
    /// real and imaginary parts of `L` (below the diagonal, unit diagonal) and `U`, column-major
    /// (split so that the rank-one updates vectorise)
    re: Vec<f64>,
    im: Vec<f64>,
    swaps: Vec<(usize, usize)>,
}

/// `y <- p c + y` on split complex columns, as `Complex64` computes `p * c + y`.
#[inline]
fn axpy_split(p: Complex64, cr: &[f64], ci: &[f64], yr: &mut [f64], yi: &mut [f64]) {
    let (pr, pi) = (p.re, p.im);
    let m = yr.len();
    let (cr, ci, yi) = (&cr[..m], &ci[..m], &mut yi[..m]);
    for k in 0..m {
        yr[k] += pr * cr[k] - pi * ci[k];
        yi[k] += pr * ci[k] + pi * cr[k];
    }
}

impl Lu {
    fn new(n: usize, a: Vec<Complex64>) -> Self {
        let mut re: Vec<f64> = a.iter().map(|c| c.re).collect();
        let mut im: Vec<f64> = a.iter().map(|c| c.im).collect();
        let mut swaps = Vec::new();
        for i in 0..n {
            let col = i * n;
            let mut piv = i;
            let mut max = re[col + i].abs() + im[col + i].abs();
            for r in i + 1..n {
                let v = re[col + r].abs() + im[col + r].abs();
                if v > max {
                    max = v;
                    piv = r;
                }
            }
            let diag = Complex64::new(re[col + piv], im[col + piv]);
            if diag.re == 0.0 && diag.im == 0.0 {
                continue; // no non-zero entry in this column (as nalgebra)
            }
            if piv != i {
                swaps.push((i, piv));
                for k in 0..=i {
                    re.swap(k * n + i, k * n + piv);
                    im.swap(k * n + i, k * n + piv);
                }
            }
            let inv = Complex64::new(1.0, 0.0) / diag;
            for r in col + i + 1..col + n {
                let c = Complex64::new(re[r], im[r]) * inv;
                re[r] = c.re;
                im[r] = c.im;
            }
            let (lre, rre) = re.split_at_mut((i + 1) * n);
            let (lim, rim) = im.split_at_mut((i + 1) * n);
            let (cr, ci) = (&lre[col + i + 1..col + n], &lim[col + i + 1..col + n]);
            for (yr, yi) in rre.chunks_exact_mut(n).zip(rim.chunks_exact_mut(n)) {
                if piv != i {
                    yr.swap(i, piv);
                    yi.swap(i, piv);
                }
                let p = -Complex64::new(yr[i], yi[i]);
                axpy_split(p, cr, ci, &mut yr[i + 1..], &mut yi[i + 1..]);
            }
        }
        Lu { n, re, im, swaps }
    }

    /// `Z^-1 b`; `None` for a zero pivot (as nalgebra's `solve`).
    fn solve(&self, b: &[Complex64]) -> Option<Vec<Complex64>> {
        let n = self.n;
        let (re, im) = (&self.re, &self.im);
        let mut xr: Vec<f64> = b.iter().map(|c| c.re).collect();
        let mut xi: Vec<f64> = b.iter().map(|c| c.im).collect();
        for &(i, p) in &self.swaps {
            xr.swap(i, p);
            xi.swap(i, p);
        }
        for i in 0..n.saturating_sub(1) {
            let c = -Complex64::new(xr[i], xi[i]);
            let col = i * n + i + 1..(i + 1) * n;
            axpy_split(
                c,
                &re[col.clone()],
                &im[col],
                &mut xr[i + 1..],
                &mut xi[i + 1..],
            );
        }
        for i in (0..n).rev() {
            let diag = Complex64::new(re[i * n + i], im[i * n + i]);
            if diag.re == 0.0 && diag.im == 0.0 {
                return None;
            }
            let coeff = Complex64::new(xr[i], xi[i]) / diag;
            xr[i] = coeff.re;
            xi[i] = coeff.im;
            let col = i * n..i * n + i;
            axpy_split(
                -coeff,
                &re[col.clone()],
                &im[col],
                &mut xr[..i],
                &mut xi[..i],
            );
        }
        Some(
            xr.iter()
                .zip(&xi)
                .map(|(&r, &i)| Complex64::new(r, i))
                .collect(),
        )
    }
}

/// `Z^-1 b` for the column-major `n x n` matrix `z`, `None` if singular or not finite.
fn solve_finite(n: usize, z: Vec<Complex64>, b: &[Complex64]) -> Option<Vec<Complex64>> {
    Lu::new(n, z)
        .solve(b)
        .filter(|x| x.iter().all(|c| c.is_finite()))
}

/// Inverse iteration with the Rayleigh functional on the flexible pencil from the Schur
/// eigenvalue `lambda0`: the refined eigenvalue and its (unit) eigenvector. A real `lambda0`
/// stays real. At most 8 steps, converged when the update is below `4 u |lambda|`.
fn refine(
    model: &TimoshenkoKvModel,
    idx: &[usize],
    lambda0: Complex64,
) -> Result<(Complex64, DVector<Complex64>), PoleError> {
    let n = idx.len();
    let real = lambda0.im == 0.0;
    let mut lambda = lambda0;
    // a start with a component along every mode
    let mut v: Vec<Complex64> = (0..n)
        .map(|i| Complex64::new(1.0 + 0.1 * i as f64, 0.0))
        .collect();
    for _ in 0..8 {
        let z = z0(model, idx, lambda);
        let x = solve_finite(n, z.clone(), &v)
            // the shift is an eigenvalue to the last bit: solve at a neighbour
            .or_else(|| solve_finite(n, z0(model, idx, lambda * (1.0 + 4.0 * f64::EPSILON)), &v))
            .ok_or_else(|| {
                PoleError::RootFinding(format!(
                    "the free-joint pole s = {lambda0} of the flexible modes could not be refined"
                ))
            })?;
        let norm = Complex64::new(DVector::from_column_slice(&x).norm(), 0.0);
        v = x.iter().map(|c| c / norm).collect();
        let mut step = quad(&v, &z) / dot(&dz0_times(model, idx, lambda, &v), &v);
        if real {
            step.im = 0.0;
        }
        if !step.is_finite() {
            break;
        }
        lambda -= step;
        if step.norm() <= 4.0 * f64::EPSILON * lambda.norm() {
            break;
        }
    }
    Ok((lambda, DVector::from_vec(v)))
}

/// The residues `[r_theta, r_tip]` of `b^T Z_f^-1 b` and `Phi(L)^T Z_f^-1 b` at the eigenvalue
/// `lambda` with eigenvector `v` (module docs).
fn residues(
    model: &TimoshenkoKvModel,
    idx: &[usize],
    lambda: Complex64,
    v: &DVector<Complex64>,
) -> [Complex64; 2] {
    let v = v.as_slice();
    let den = dot(&dz0_times(model, idx, lambda, v), v);
    let bv: Complex64 = idx
        .iter()
        .zip(v.iter())
        .map(|(&i, c)| model.root_rotation[i] * c)
        .sum();
    let pv: Complex64 = idx
        .iter()
        .zip(v.iter())
        .map(|(&i, c)| model.tip_displacement[i] * c)
        .sum();
    [bv * bv / den, pv * bv / den]
}

/// Whether the damping matrix couples a rigid mode (`omega_i = 0`) to the others or damps it
/// (`beam.air_damping > 0`): [`Plant::timoshenko`] then builds the drag term (module docs).
pub fn rigid_mode_coupled(model: &TimoshenkoKvModel) -> bool {
    let n = model.mode_count();
    (0..n)
        .filter(|&r| model.omega[r] == 0.0)
        .any(|r| (0..n).any(|j| model.damping[(r, j)] != 0.0 || model.damping[(j, r)] != 0.0))
}

/// Distance from the cut, relative to `|s|`, below which a closed-loop pole is left to
/// [`near_cut_pole`] rather than the contour along the cut: `Im z = pi - delta` is representable
/// only for `delta` above the spacing of doubles at `pi` (4.4e-16), and the factor of the
/// contour that holds the overdamped terms ([`Plant::factors_z`]) has a rounding error that
/// placed zeros `1e-12` from the cut on the wrong side (20 modes of the shipped arm,
/// `alpha = 0.4`: a count of 38 against 32 found). 1e-9 leaves three orders of margin.
const ON_CUT: f64 = 1e-9;

impl Plant {
    /// The plant of a `timoshenko-kv` model (module docs): the rigid term `b_0^2 / (J s^2)` (with
    /// air damping the drag term `(beta + eta s) / (s (s + p))`) and one term `(beta + eta s) / D` per pair of eigenvalues of the flexible pencil. The real
    /// eigenvalues the joint leaves on the cut ([`timoshenko_plant`]) are left out.
    ///
    /// # Errors
    /// As [`timoshenko_plant`].
    pub fn timoshenko(model: &TimoshenkoKvModel) -> Result<Self, PoleError> {
        timoshenko_plant(model).map(|(p, _)| p)
    }
}

/// The plant of [`Plant::timoshenko`] and the real free-joint eigenvalues left out of it: an
/// overdamped (real negative) eigenvalue `lambda` with residue `r` whose first-order shift by
/// the joint, `delta = -K(lambda) r`, moves it off the cut by less than [`ON_CUT`]`|lambda|`
/// (`|Im K(lambda + i0)| |r|`, the upper bank) has its closed-loop pole next to the cut, too
/// close for the contour along it. It is found by [`near_cut_pole`] on `Z(s)` itself from
/// `lambda`, and its term, of size `|r| / |s - lambda|`, leaves `G` (the polish on `Z(s)`
/// restores its effect on the other poles).
///
/// # Errors
/// [`PoleError::InvalidModel`] for an order outside `(0, 1]`, non-finite joint constants,
/// a damping matrix that couples other than one rigid mode with `H_00 > 0`, a drag eigenvalue
/// that is not negative, or an eigenvalue computation that does not converge or gives a
/// defective pair.
pub fn timoshenko_plant(model: &TimoshenkoKvModel) -> Result<(Plant, Vec<f64>), PoleError> {
    plant_with(model, None).map(|(p, cut, _)| (p, cut))
}

/// [`timoshenko_plant`] and, with a loop (`hub`), the residues of its `H` paired like those of
/// `G` ([`timoshenko_loop_plant`]): `(a_i, g_i)` per term, zero without a loop.
fn plant_with(
    model: &TimoshenkoKvModel,
    hub: Option<&HubLoop>,
) -> Result<(Plant, Vec<f64>, LoopGains), PoleError> {
    {
        let n = model.mode_count();
        super::plant::check_joint(model.joint, model.modal_mass)?;
        let alpha = model.joint.order;
        let (c, d) = (model.joint.stiffness, model.joint.damping);
        let jm = model.modal_mass;
        let rigid: Vec<usize> = (0..n).filter(|&i| model.omega[i] == 0.0).collect();
        let flex: Vec<usize> = (0..n).filter(|&i| model.omega[i] > 0.0).collect();
        // air damping (`H_0j != 0`): the rigid mode joins the pencil, and G gets the drag term
        // (module docs); one rigid mode with `H_00 > 0` (a pinned hub)
        let coupled = rigid_mode_coupled(model);
        if coupled && !(rigid.len() == 1 && model.damping[(rigid[0], rigid[0])] > 0.0) {
            return Err(PoleError::InvalidModel(format!(
                "the damping matrix couples {} rigid modes to the others: the pole finder of \
                 timoshenko-kv takes one rigid mode with positive air damping H_00",
                rigid.len()
            )));
        }
        let pencil: Vec<usize> = if coupled {
            (0..n).collect()
        } else {
            flex.clone()
        };
        let mut plant = Plant {
            beta: Vec::new(),
            gamma: Vec::new(),
            two_xi_omega: Vec::new(),
            omega2: Vec::new(),
            c,
            d,
            alpha,
            beta_rate: Vec::new(),
            gamma_rate: Vec::new(),
            feedback: Default::default(),
        };
        let mut deflated = Vec::new();
        let mut fb = LoopGains::default();
        if let Some(h) = hub {
            fb.rate = h.rate;
            fb.integral = h.integral;
        }
        let mut push =
            |beta: f64, gamma: f64, p: f64, q: f64, eta: f64, tip_eta: f64, h: [f64; 2]| {
                fb.stiffness.push(h[0]);
                fb.damping.push(h[1]);
                plant.beta.push(beta);
                plant.gamma.push(gamma);
                plant.two_xi_omega.push(p);
                plant.omega2.push(q);
                plant.beta_rate.push(eta);
                plant.gamma_rate.push(tip_eta);
            };
        for &r in &rigid {
            if coupled {
                // the drag term, set once the pencil's eigenvalues are known (below)
                push(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, [0.0; 2]);
                continue;
            }
            let b = model.root_rotation[r];
            // the loop's rigid term (a_0 + g_0 s) / s^2, a_0 = b_0 K_q,0 / J, g_0 = b_0 K_v,0 / J
            let h = hub.map_or([0.0; 2], |h| {
                [b * h.position[r] / jm, b * h.velocity[r] / jm]
            });
            push(
                b * b / jm,
                b * model.tip_displacement[r] / jm,
                0.0,
                0.0,
                0.0,
                0.0,
                h,
            );
        }
        let nf = flex.len();
        // the sums of the rate coefficients of the flexible terms and of the residues left out
        // (the drag term's rates follow from them, module docs)
        let (mut rate_sum, mut tip_rate_sum) = (0.0, 0.0);
        // with a loop and air damping, the same sum of the loop's residues (`g_i`, and `rho`
        // of the residues left out): the drag term's `g_0` follows from it ([`drag_loop_term`])
        let mut loop_rate_sum = 0.0;
        // the drag eigenvalue: (lambda_d, its weight on the rigid mode)
        let mut drag: Option<f64> = None;
        if !pencil.is_empty() {
            // the flexible companion [[0, I], [-W2, -H / J]] with the states interleaved,
            // [omega_1 q_1, q_1', omega_2 q_2, ...] (balanced: each modal block
            // [[0, omega], [-omega, -H_ii / J]]; interleaved, an undamped link is block
            // diagonal, where the Schur iteration of the [[0, I], [-W2, 0]] layout, a
            // skew-symmetric matrix after balancing, stalls); with air damping the rigid mode
            // adds its velocity only (its angle is the eigenvalue 0, decoupled: W2_00 = 0)
            let mut states = Vec::with_capacity(pencil.len());
            let mut size = 0usize;
            for &i in &pencil {
                if model.omega[i] > 0.0 {
                    states.push((Some(size), size + 1));
                    size += 2;
                } else {
                    states.push((None, size));
                    size += 1;
                }
            }
            let mut a = DMatrix::<f64>::zeros(size, size);
            for (ai, &i) in pencil.iter().enumerate() {
                let (pos, vel) = states[ai];
                if let Some(pos) = pos {
                    let w = model.omega[i];
                    a[(pos, vel)] = w;
                    a[(vel, pos)] = -w;
                }
                for (aj, &j) in pencil.iter().enumerate() {
                    a[(vel, states[aj].1)] -= model.damping[(i, j)] / jm;
                }
            }
            let eig: Vec<Complex64> = nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 100 * size)
                .ok_or_else(|| {
                    PoleError::RootFinding(format!(
                        "the eigenvalues of the {size}-state free-joint companion did not converge"
                    ))
                })?
                .complex_eigenvalues()
                .iter()
                .copied()
                .collect();
            let rigid_at = pencil.iter().position(|&i| model.omega[i] == 0.0);
            let mut reals = Vec::new();
            let mut weights = Vec::new();
            for lambda0 in eig.into_iter().filter(|l| l.im >= 0.0) {
                let (lambda, v) = refine(model, &pencil, lambda0)?;
                let [r, rt] = residues(model, &pencil, lambda, &v);
                let rho = hub.map_or(Complex64::default(), |h| {
                    loop_residue(model, &pencil, h, lambda, &v)
                });
                if lambda0.im == 0.0 {
                    reals.push((lambda.re, r.re, rt.re, rho.re));
                    weights.push(rigid_at.map_or(0.0, |k| v[k].norm()));
                } else {
                    // r / (s - l) + conj: (2 Re r s - 2 Re(r conj l)) / (s^2 - 2 Re l s + |l|^2)
                    rate_sum += 2.0 * r.re;
                    tip_rate_sum += 2.0 * rt.re;
                    loop_rate_sum += 2.0 * rho.re;
                    push(
                        -2.0 * (r * lambda.conj()).re,
                        -2.0 * (rt * lambda.conj()).re,
                        -2.0 * lambda.re,
                        lambda.norm_sqr(),
                        2.0 * r.re,
                        2.0 * rt.re,
                        [-2.0 * (rho * lambda.conj()).re, 2.0 * rho.re],
                    );
                }
            }
            if coupled {
                // the drag eigenvalue: the real one with the largest rigid component
                let k = (0..reals.len())
                    .max_by(|&x, &y| weights[x].total_cmp(&weights[y]))
                    .ok_or_else(|| {
                        PoleError::RootFinding(
                            "the free-joint companion with air damping has no real (drag) \
                             eigenvalue"
                                .into(),
                        )
                    })?;
                drag = Some(reals.remove(k).0);
            }
            if reals.len() % 2 == 1 {
                return Err(PoleError::RootFinding(
                    "the free-joint companion has an odd number of real eigenvalues".into(),
                ));
            }
            // the eigenvalues the joint leaves on the cut (see above), an even number of them
            // (the least coupled) so that the rest pair up
            let off_cut = |&(l, r, _, _): &(f64, f64, f64, f64)| {
                let (k, _) = impedance(model, Complex64::new(l, 0.0));
                k.im.abs() * r.abs() / l.abs()
            };
            let mut order: Vec<usize> = (0..reals.len())
                // (a loop at alpha = 1, whose ODE has no cut: none; a loop's eigenvalue whose
                // real shift is not small either stays: [`timoshenko_loop_plant`])
                .filter(|&k| {
                    off_cut(&reals[k]) < ON_CUT
                        && !(hub.is_some() && alpha == 1.0)
                        && hub.is_none_or(|h| loop_shift(model, h, reals[k]) < LOOP_SHIFT)
                })
                .collect();
            order.sort_by(|&x, &y| off_cut(&reals[x]).total_cmp(&off_cut(&reals[y])));
            if order.len() % 2 == 1 {
                order.pop();
            }
            deflated = order.iter().map(|&k| reals[k].0).collect();
            for &k in &order {
                rate_sum += reals[k].1;
                tip_rate_sum += reals[k].2;
                loop_rate_sum += reals[k].3;
            }
            let mut keep = vec![true; reals.len()];
            order.iter().for_each(|&k| keep[k] = false);
            let mut reals: Vec<(f64, f64, f64, f64)> = reals
                .iter()
                .zip(&keep)
                .filter(|(_, &k)| k)
                .map(|(r, _)| *r)
                .collect();
            // pair the k-th most negative with the k-th least negative: far apart roots, so
            // that N(lambda_a) = r_a (lambda_a - lambda_b) of a small residue keeps its digits
            // (neighbours of the cluster of slow Kelvin-Voigt roots near -E / K_D would lose
            // them in beta + eta lambda_a)
            reals.sort_by(|x, y| x.0.total_cmp(&y.0));
            let half = reals.len() / 2;
            for k in 0..half {
                let ((la, ra, ta, ha), (lb, rb, tb, hb)) = (reals[k], reals[reals.len() - 1 - k]);
                if !(la < 0.0 && lb < 0.0) {
                    return Err(PoleError::InvalidModel(format!(
                        "the free-joint flexible modes have a real eigenvalue {} >= 0",
                        la.max(lb)
                    )));
                }
                rate_sum += ra + rb;
                tip_rate_sum += ta + tb;
                loop_rate_sum += ha + hb;
                push(
                    -(ra * lb + rb * la),
                    -(ta * lb + tb * la),
                    -(la + lb),
                    la * lb,
                    ra + rb,
                    ta + tb,
                    [-(ha * lb + hb * la), ha + hb],
                );
            }
            if 2 * plant.omega2.len() + deflated.len() != 2 * (rigid.len() + nf) {
                return Err(PoleError::RootFinding(format!(
                    "the free-joint companion gave {} pairs of eigenvalues for {nf} flexible \
                     modes",
                    plant.omega2.len() - rigid.len() + deflated.len() / 2
                )));
            }
        }
        if coupled {
            // the drag term (module docs): r_0 / s + r_d / (s + p) with the exact residue
            // r_0 = b_0^2 / H_00 of the rigid rotation (null vector e_0 of Z_0(0) = J W2,
            // Z_0'(0) = H), p = -lambda_d, and eta = r_0 + r_d from the sum rule (the residues
            // of G ~ b^T b / (J s^2) sum to zero), not from r_0 + r_d, which cancel to
            // ~u b_0^2 / H_00 (large for weak air damping)
            let r = rigid[0];
            let h00 = model.damping[(r, r)];
            let b = model.root_rotation[r];
            let p = match drag {
                Some(l) if l < 0.0 && l.is_finite() => -l,
                // no flexible mode: J s^2 + H_00 s
                None if pencil.len() == 1 => h00 / jm,
                other => {
                    return Err(PoleError::InvalidModel(format!(
                        "the drag eigenvalue of the free joint {other:?} is not negative"
                    )))
                }
            };
            plant.beta[0] = b * b / h00 * p;
            plant.gamma[0] = b * model.tip_displacement[r] / h00 * p;
            plant.two_xi_omega[0] = p;
            plant.omega2[0] = 0.0;
            plant.beta_rate[0] = -rate_sum;
            plant.gamma_rate[0] = -tip_rate_sum;
            if let Some(h) = hub {
                [fb.stiffness[0], fb.damping[0]] = drag_loop_term(model, h, r, p, loop_rate_sum);
            }
        }
        for i in 0..plant.modes() {
            let vals = [
                plant.beta[i],
                plant.gamma[i],
                plant.two_xi_omega[i],
                plant.omega2[i],
                plant.beta_rate[i],
                plant.gamma_rate[i],
            ];
            if !vals.iter().all(|v| v.is_finite()) {
                return Err(PoleError::InvalidModel(format!(
                    "term {i} of the modal expansion of G is not finite (a defective pair of \
                     free-joint eigenvalues)"
                )));
            }
        }
        Ok((plant, deflated, fb))
    }
}

/// `G`, `dG/ds` and `x` of [`direct`].
type Direct = (Complex64, Complex64, DVector<Complex64>);

/// `G = b^T x`, `x = Z_0(s)^-1 b` and `dG/ds = -x^T Z_0'(s) x` from an LU of the full
/// `Z_0(s)` ([`Lu`], `n^3 / 3` complex multiply-adds); `None` if `Z_0(s)` is singular to the
/// last bit.
fn direct(model: &TimoshenkoKvModel, s: Complex64) -> Option<Direct> {
    let n = model.mode_count();
    let idx: Vec<usize> = (0..n).collect();
    let b: Vec<Complex64> = (0..n)
        .map(|i| Complex64::new(model.root_rotation[i], 0.0))
        .collect();
    let solve = |s: Complex64| solve_finite(n, z0(model, &idx, s), &b);
    // at an open-loop eigenvalue to the last bit (a pole on the cut, left out of G): its
    // neighbour, x then along the eigenvector
    let x = solve(s).or_else(|| solve(s * (1.0 + 4.0 * f64::EPSILON)))?;
    let g = dot(&x, &b);
    let dg = -dot(&dz0_times(model, &idx, s, &x), &x);
    Some((g, dg, DVector::from_vec(x)))
}

/// `K(s) = c + d s^alpha` and `dK/ds` (principal branch).
fn impedance(model: &TimoshenkoKvModel, s: Complex64) -> (Complex64, Complex64) {
    let (c, d, alpha) = (
        model.joint.stiffness,
        model.joint.damping,
        model.joint.order,
    );
    if alpha == 1.0 {
        return (c + d * s, Complex64::new(d, 0.0));
    }
    let sa = s.powf(alpha);
    (c + d * sa, d * alpha * sa / s)
}

/// The backward error of the pole `s` with the vector `x` (module docs): `||Z(s) x||` over
/// `(J |s|^2 + ||H||_2 |s| + J omega_max^2 + |K| ||b||^2) ||x||`, `Z(s) x` multiplied out.
pub fn backward_error(model: &TimoshenkoKvModel, s: Complex64, x: &DVector<Complex64>) -> f64 {
    backward_error_with(model, s, x, damping_norm(model))
}

/// `||H||_2`, the largest eigenvalue magnitude of the symmetric damping matrix (O(N^3): taken
/// once per model by [`crate::poles::timoshenko_poles_until`] for all its poles, not once per
/// pole or per backward error).
pub fn damping_norm(model: &TimoshenkoKvModel) -> f64 {
    model.damping.clone().symmetric_eigenvalues().amax()
}

/// [`backward_error`] with `||H||_2` given (`h2`, [`damping_norm`]): O(N^2).
fn backward_error_with(
    model: &TimoshenkoKvModel,
    s: Complex64,
    x: &DVector<Complex64>,
    h2: f64,
) -> f64 {
    let n = model.mode_count();
    let jm = model.modal_mass;
    let (k, _) = impedance(model, s);
    let b = &model.root_rotation;
    let bx: Complex64 = (0..n).map(|i| b[i] * x[i]).sum();
    let mut r2 = 0.0;
    for i in 0..n {
        let mut ri = jm * (s * s + model.omega[i] * model.omega[i]) * x[i] + k * b[i] * bx;
        for j in 0..n {
            ri += s * model.damping[(i, j)] * x[j];
        }
        r2 += ri.norm_sqr();
    }
    let w2 = model.omega.iter().fold(0.0_f64, |a, w| a.max(w * w));
    let b2: f64 = b.iter().map(|v| v * v).sum();
    let scale = jm * s.norm_sqr() + h2 * s.norm() + jm * w2 + k.norm() * b2;
    r2.sqrt() / (scale * x.norm())
}

/// The closed-loop pole next to the overdamped free-joint pole `lambda` (real, negative) that
/// [`timoshenko_plant`] left out of `G`: Newton's method on `1/G + K` (`G` from the LU of
/// `Z_0`) from the upper bank `lambda + i0`. Its first step says the side: into `Im s > 0` the
/// zero is on the principal sheet (followed to convergence, verified by [`backward_error`]);
/// into `Im s < 0` it has left the principal sheet through the cut (`Im z > pi`: `None`);
/// within rounding of the axis (`|Im| <= 4 u |s|`) it is the real pole it is to rounding,
/// followed along the axis by [`polish_from`] (a stiff joint's real shift `~Re K / Im K`
/// times the imaginary one is far above rounding: `c = 1e6`, 45 modes, `alpha = 0.3`, `-1.08e4`
/// moves by `~1e-4 |lambda|`).
///
/// Without neighbours the pole may go anywhere (`reach` infinite, [`near_cut_pole_with`]):
/// [`crate::poles::timoshenko_poles_until`] gives each pole its own disc.
///
/// # Errors
/// [`PoleError::Unverified`] naming the pole: Newton did not converge, or the backward error
/// exceeds [`BACKWARD_TOL`].
pub fn near_cut_pole(
    model: &TimoshenkoKvModel,
    lambda: f64,
) -> Result<Option<Complex64>, PoleError> {
    near_cut_pole_with(model, lambda, damping_norm(model), f64::INFINITY)
}

/// [`near_cut_pole`] with `||H||_2` given (`h2`, [`damping_norm`]) and the pole kept within
/// `reach` of `lambda` ([`polish_reach`]: half the distance to the nearest other pole or
/// free-joint eigenvalue, so that the discs of all poles are disjoint). One LU of `Z_0` per
/// Newton step (at most 30 off the axis, then at most [`POLISH_STEPS`]; O(N^3) each); the
/// polish reuses the LU of the point it starts from.
///
/// # Errors
/// As [`near_cut_pole`], and [`PoleError::Unverified`] for a pole that leaves its disc.
pub fn near_cut_pole_with(
    model: &TimoshenkoKvModel,
    lambda: f64,
    h2: f64,
    reach: f64,
) -> Result<Option<Complex64>, PoleError> {
    near_cut_follow(model, lambda, h2, reach, false)
        .or_else(|e| near_cut_follow(model, lambda, h2, reach, true).map_err(|_| e))
}

/// The Newton iteration of [`near_cut_pole_with`] on `f = 1/G + K` (`stiff` false) or, where
/// that fails, on `phi = 1 + K G` (`stiff` true), whose zeros are the same. A stiff joint
/// (`|K|` large) puts the pole next to a zero of `G`, where `1/G` has a pole and Newton's
/// method on `f` diverges (measured: `c = 1e7`, `alpha = 0.3`, 20 modes, from
/// `lambda = -47038`: steps -13, -38, -1181, -7e4); `phi` is smooth there (`G` is, away from
/// `lambda`). At most 30 steps, one LU of `Z_0` each.
fn near_cut_follow(
    model: &TimoshenkoKvModel,
    lambda: f64,
    h2: f64,
    reach: f64,
    stiff: bool,
) -> Result<Option<Complex64>, PoleError> {
    let start = Complex64::new(lambda, 0.0);
    let mut s = start;
    for it in 0..30 {
        let Some(at) = direct(model, s) else {
            break;
        };
        let (g, dg) = (at.0, at.1);
        let (k, dk) = impedance(model, s);
        // (the first step on f in both: phi has a pole at lambda, Newton cannot leave it)
        let step = if stiff && it > 0 {
            (1.0 + k * g) / (dk * g + k * dg)
        } else {
            (1.0 / g + k) / (-dg / (g * g) + dk)
        };
        if !step.is_finite() {
            break;
        }
        let next = s - step;
        let axis = 4.0 * f64::EPSILON * next.norm();
        if it == 0 && next.im < -axis {
            return Ok(None);
        }
        if it == 0 && next.im.abs() <= axis {
            // real to rounding of |s|; if not verified there, it is resolvably off the axis
            // on the scale |s - lambda| of the shift (measured: 45 modes, c = 1e6, alpha =
            // 0.3, lambda = -10761.8: a shift 1.4e-6, Im of the step -9.3e-12, against 4 u
            // |s| = 9.6e-12; the real point's backward error 5.5e-8): the sign of the step's
            // Im (Im K over the derivative on the bank, where G is real) says the side
            let real = polish_from(model, s, Some(at), h2, reach);
            if real.is_ok() || next.im == 0.0 {
                return real.map(Some);
            }
            if next.im < 0.0 {
                return Ok(None);
            }
        }
        if next.im <= 0.0 || (next - start).norm() > reach {
            break;
        }
        s = next;
        if step.norm() <= 4.0 * f64::EPSILON * s.norm() {
            let left = reach - (s - start).norm();
            return polish_and_verify_with(model, s, h2, left).map(Some);
        }
    }
    Err(PoleError::Unverified {
        pole: s,
        check: format!(
            "Newton's method on Z(s) from the overdamped free-joint pole s = {lambda} (next to \
             the cut) did not converge on the principal sheet within {reach:.3e} of it"
        ),
    })
}

/// Polish a pole by Newton's method on `1/G + K` (`G` from the LU of `Z_0`, module docs) and
/// verify it by its [`backward_error`]; the better of the unpolished and polished points is
/// kept. Without neighbours the polish may go anywhere (`reach` infinite,
/// [`polish_and_verify_with`]).
///
/// # Errors
/// [`PoleError::Unverified`] naming the pole and its backward error.
pub fn polish_and_verify(model: &TimoshenkoKvModel, s0: Complex64) -> Result<Complex64, PoleError> {
    polish_and_verify_with(model, s0, damping_norm(model), f64::INFINITY)
}

/// [`polish_and_verify`] with `||H||_2` given (`h2`, [`damping_norm`]) and the polish kept
/// within `reach` of `s0` ([`polish_reach`]): at most `1 +` [`POLISH_STEPS`] LUs of `Z_0`
/// (the start and the Newton steps; each LU serves both the backward error of its point and
/// the Newton step from it), O(N^3) each.
///
/// # Errors
/// As [`polish_and_verify`].
pub fn polish_and_verify_with(
    model: &TimoshenkoKvModel,
    s0: Complex64,
    h2: f64,
    reach: f64,
) -> Result<Complex64, PoleError> {
    polish_from(model, s0, direct(model, s0), h2, reach)
}

/// Most Newton steps of [`polish_from`]. Newton converges quadratically once inside its basin,
/// so 8 steps take a start off by `1e-2` of the pole's basin to rounding; a stiff joint's
/// poles from the modal `G` were off by up to `1.6e-4 |s|` (`c = 1e7`, 20 modes: the
/// hub pole near `7.07e4 i`), which the three steps of at most `1e-6 |s|` before refused.
pub const POLISH_STEPS: usize = 8;

/// How far the polish of `poles[i]` may move it: half the distance from it to the nearest
/// other of `poles` (the upper half plane and the real axis) and of the free-joint
/// eigenvalues `cut` left out of `G` ([`timoshenko_plant`]). O(n) per pole.
///
/// **Why this size**: the discs of radius `reach` about all the starts are disjoint, and
/// [`polish_from`] keeps a complex pole in its open half plane and a real one on the axis, so
/// the polished poles are distinct (with their conjugates, which lie in the other half
/// plane), each a verified zero of `det Z` in its own disc. Their number is the
/// argument-principle count of the search (`1 + K G` of the plant, whose contour keeps away
/// from its zeros, so its count is that of `det Z / det Z_0` when the plant's rounding error
/// is below `|1 + K G|` on the contour), so no pole is lost or found twice. A Newton step
/// that would leave the disc is refused (the pole stays at its best point, and is verified or
/// reported), not followed to a neighbour. The disc is far larger than the error of the
/// modal `G` (measured: at most `1.6e-4 |s|` for `c = 1e7`, against a nearest neighbour
/// `> 1e-2 |s|` away).
pub fn polish_reach(poles: &[Complex64], cut: &[f64], i: usize) -> f64 {
    let p = poles[i];
    let mut d = f64::INFINITY;
    for (j, q) in poles.iter().enumerate() {
        if j != i {
            d = d.min((p - q).norm());
        }
    }
    for &l in cut {
        d = d.min((p - l).norm());
    }
    0.5 * d
}

/// [`polish_and_verify_with`] from `s0` with its [`direct`] evaluation `at` already made: at
/// most [`POLISH_STEPS`] Newton steps on `1/G + K`, each point within `reach` of `s0` (a real
/// start stays real, a complex one in its half plane), each accepted only if its backward
/// error falls; the best point kept and accepted at [`BACKWARD_TOL`].
fn polish_from(
    model: &TimoshenkoKvModel,
    s0: Complex64,
    mut at: Option<Direct>,
    h2: f64,
    reach: f64,
) -> Result<Complex64, PoleError> {
    let measure = |s: Complex64, at: &Option<Direct>| {
        at.as_ref()
            .map(|(_, _, x)| backward_error_with(model, s, x, h2))
    };
    let mut best = (s0, measure(s0, &at).unwrap_or(f64::INFINITY));
    let mut s = s0;
    for _ in 0..POLISH_STEPS {
        let Some((g, dg, _)) = at else {
            break;
        };
        let (k, dk) = impedance(model, s);
        let f = 1.0 / g + k;
        let df = -dg / (g * g) + dk;
        let step = f / df;
        if !step.is_finite() {
            break;
        }
        let next = s - step;
        let next = if s.im == 0.0 {
            Complex64::new(next.re, 0.0)
        } else {
            next
        };
        if s.im != 0.0 && next.im * s.im <= 0.0 {
            break; // a complex pole stays in its half plane (its conjugate in the other)
        }
        if (next - s0).norm() > reach {
            break; // towards a neighbour's disc
        }
        at = direct(model, next);
        match measure(next, &at) {
            Some(e) if e < best.1 => best = (next, e),
            _ => break,
        }
        s = next;
    }
    let (s, err) = best;
    if err <= BACKWARD_TOL {
        Ok(s)
    } else {
        Err(PoleError::Unverified {
            pole: s,
            check: format!(
                "its backward error in Z(s) = J s^2 I + s H + J W2 + K(s) b b^T is {err:.3e}, \
                 above {BACKWARD_TOL:e}"
            ),
        })
    }
}

// ---- the closed loop of a controller (issue 12) ------------------------------------------

/// A continuous, unsaturated controller around the timoshenko-kv joint in modal coordinates
/// (MODEL.md section 6): `u = -K_q . q - K_v . q' + k_i (r - theta) / s + k_r r` and a viscous
/// hub term `b_e theta'` (a motor's back-EMF). With the joint, the loop's dynamic stiffness is
/// ```text
/// Z_L(s) = Z_0(s) + b (K_L(s) b + w(s))^T,   K_L = c + d s^alpha + b_e s + k_i / s,
/// w(s) = K_q + s K_v,
/// ```
/// so (matrix determinant lemma) `det Z_L = det Z_0 phi`, `phi = 1 + K_L G + H`,
/// `G = b^T Z_0^-1 b`, `H = w^T Z_0^-1 b`: the form of [`LoopGains`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HubLoop {
    /// `b_e`, N m s/rad.
    pub rate: f64,
    /// `k_i`, N m/(rad s).
    pub integral: f64,
    /// `K_q`, one gain per mode, N m.
    pub position: Vec<f64>,
    /// `K_v`, one gain per mode, N m s.
    pub velocity: Vec<f64>,
}

/// The residue `rho_k` of `H(s) = (K_q + s K_v)^T Z_0^-1 b` at the flexible eigenvalue
/// `lambda` with eigenvector `v` ([`residues`]): `Z_0^-1 b` has the residue
/// `R = v (b^T v) / (v^T Z_0'(lambda) v)` there, and `s Z_0^-1 b = sum_k lambda_k R_k / (s -
/// lambda_k)` since `sum_k R_k = 0` (the pencil's leading coefficient `J I`: `Z_0^-1 ~ I / (J
/// s^2)`, no `1/s` term), so `rho_k = (K_q + lambda_k K_v)^T R_k` and `H` has the first-order
/// poles of `G` only.
fn loop_residue(
    model: &TimoshenkoKvModel,
    idx: &[usize],
    hub: &HubLoop,
    lambda: Complex64,
    v: &DVector<Complex64>,
) -> Complex64 {
    let den = dot(&dz0_times(model, idx, lambda, v.as_slice()), v.as_slice());
    let (mut bv, mut wv) = (Complex64::default(), Complex64::default());
    for (&i, c) in idx.iter().zip(v.iter()) {
        bv += model.root_rotation[i] * c;
        wv += (hub.position[i] + lambda * hub.velocity[i]) * c;
    }
    wv * bv / den
}

/// The loop's drag term `(a_0 + g_0 s) / (s (s + p))` of an arm with air damping (module docs,
/// "The loop with air damping"): the residues of `H = (K_q + s K_v)^T Z_0^-1 b` at the rigid
/// rotation `s = 0` and at the drag pole `-p`, `rho_0 / s + rho_d / (s + p)`, as
/// `a_0 = rho_0 p` with the exact `rho_0 = K_q,r b_r / H_rr` (`r` the rigid mode: `Z_0^-1` has
/// the residue `e_r e_r^T / H_rr` at 0) and `g_0 = rho_0 + rho_d` from the sum rule
/// `sum_k rho_k = K_v^T b / J` over every residue (`others`: the sum of the `g_i` of the other
/// terms and the `rho` of the residues left out), not as `rho_0 + rho_d`, which cancel to
/// `~u |rho_0|` (large for weak air damping). O(N).
fn drag_loop_term(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    r: usize,
    p: f64,
    others: f64,
) -> [f64; 2] {
    let b = &model.root_rotation;
    let rho0 = hub.position[r] * b[r] / model.damping[(r, r)];
    let total: f64 = (0..model.mode_count())
        .map(|i| hub.velocity[i] * b[i])
        .sum::<f64>()
        / model.modal_mass;
    [rho0 * p, total - others]
}

/// The plant of a closed loop on a `timoshenko-kv` model ([`HubLoop`]): [`timoshenko_plant`]'s
/// terms `(beta_i + eta_i s) / D_i` of `G`, with the loop's `(a_i + g_i s) / D_i` of `H` from
/// the same eigenpairs ([`loop_residue`]; a conjugate pair `a = -2 Re(rho conj(lambda))`,
/// `g = 2 Re rho`; two real roots `a = -(rho_a lambda_b + rho_b lambda_a)`, `g = rho_a +
/// rho_b`; the rigid term `a_0 = b_0 K_q,0 / J`, `g_0 = b_0 K_v,0 / J`, or with air damping
/// the drag term of [`drag_loop_term`]), closed by
/// [`Plant::with_loop`]; and the overdamped free-joint eigenvalues left out of it. Their
/// first-order shift `-(K_L(lambda) r + rho)` has the imaginary part of the joint's alone
/// (`rho`, `b_e lambda`, `k_i / lambda` are real there), so they are the same as without the loop;
/// [`loop_near_cut_pole`] finds their poles on `Z_L(s)`.
///
/// # Errors
/// As [`timoshenko_plant`]; [`PoleError::InvalidModel`] for gains of the wrong length or that
/// do not fit ([`Plant::with_loop`]).
pub fn timoshenko_loop_plant(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
) -> Result<(Plant, Vec<f64>), PoleError> {
    let n = model.mode_count();
    if hub.position.len() != n || hub.velocity.len() != n {
        return Err(PoleError::InvalidModel(format!(
            "the loop has {} position and {} velocity gains for {n} modes",
            hub.position.len(),
            hub.velocity.len()
        )));
    }
    let (plant, cut, fb) = plant_with(model, Some(hub))?;
    Ok((plant.with_loop(fb)?, cut))
}

/// `K_L(s) = c + d s^alpha + b_e s + k_i / s` and `dK_L/ds` (principal branch).
fn loop_impedance(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    s: Complex64,
) -> (Complex64, Complex64) {
    let (k, dk) = impedance(model, s);
    let inv = 1.0 / s;
    (
        k + hub.rate * s + hub.integral * inv,
        dk + hub.rate - hub.integral * inv * inv,
    )
}

/// `f = phi / G = (1 + u^T x) / (b^T x)` (`x = Z_0(s)^-1 b`, `u = K_L b + K_q + s K_v`), regular
/// at the open-loop poles where `phi` and `G` both are not, its derivative
/// `f' = (u'^T x - y^T Z_0' x) / g + (1 + u^T x) (x^T Z_0' x) / g^2` (`y = Z_0^-1 u`, `Z_0`
/// symmetric, `g = b^T x`, `u' = K_L' b + K_v`) from one LU of `Z_0(s)`, and `x`, the null
/// vector of `Z_L(s)` at a pole (`Z_L x = b phi`). `None` if `Z_0(s)` is singular to the last
/// bit at `s` and its neighbour.
fn loop_direct(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    s: Complex64,
) -> Option<(Complex64, Complex64, DVector<Complex64>)> {
    let n = model.mode_count();
    let idx: Vec<usize> = (0..n).collect();
    let b = DVector::<Complex64>::from_fn(n, |i, _| Complex64::new(model.root_rotation[i], 0.0));
    let (k, dk) = loop_impedance(model, hub, s);
    let u = DVector::<Complex64>::from_fn(n, |i, _| {
        k * model.root_rotation[i] + hub.position[i] + s * hub.velocity[i]
    });
    let solve = |s: Complex64| {
        let lu = Lu::new(n, z0(model, &idx, s));
        let x = DVector::from_vec(lu.solve(b.as_slice())?);
        let y = DVector::from_vec(lu.solve(u.as_slice())?);
        (x.iter().chain(y.iter()).all(|c| c.is_finite())).then_some((x, y))
    };
    let (x, y) = solve(s).or_else(|| solve(s * (1.0 + 4.0 * f64::EPSILON)))?;
    let jm = model.modal_mass;
    let dz = DMatrix::from_fn(n, n, |i, j| {
        let diag = if i == j {
            2.0 * jm * s
        } else {
            Complex64::default()
        };
        diag + model.damping[(i, j)]
    });
    let dzx = &dz * &x;
    let dot = |p: &DVector<Complex64>, q: &DVector<Complex64>| -> Complex64 {
        p.iter().zip(q.iter()).map(|(a, b)| a * b).sum()
    };
    let g = dot(&b, &x);
    let num = 1.0 + dot(&u, &x);
    let du = DVector::<Complex64>::from_fn(n, |i, _| dk * model.root_rotation[i] + hub.velocity[i]);
    let dnum = dot(&du, &x) - dot(&y, &dzx);
    let dg = -dot(&x, &dzx);
    let f = num / g;
    let df = dnum / g - num * dg / (g * g);
    Some((f, df, x))
}

/// The backward error of the loop's pole `s` with the vector `x` (as [`backward_error`]):
/// `||Z_L(s) x||` (`Z_L x = Z_0 x + b (K_L b + w)^T x`, multiplied out from the matrices and
/// gains) over `(J |s|^2 + ||H||_2 |s| + J omega_max^2 + |K_L| ||b||^2 + ||b|| ||w(s)||) ||x||`,
/// the norms of the terms of `Z_L`. O(N^2) with `h2 = ||H||_2` given.
pub fn loop_backward_error(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    s: Complex64,
    x: &DVector<Complex64>,
) -> f64 {
    loop_backward_error_with(model, hub, s, x, damping_norm(model))
}

fn loop_backward_error_with(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    s: Complex64,
    x: &DVector<Complex64>,
    h2: f64,
) -> f64 {
    let n = model.mode_count();
    let jm = model.modal_mass;
    let (k, _) = loop_impedance(model, hub, s);
    let b = &model.root_rotation;
    let ux: Complex64 = (0..n)
        .map(|i| (k * b[i] + hub.position[i] + s * hub.velocity[i]) * x[i])
        .sum();
    let mut r2 = 0.0;
    for i in 0..n {
        let mut ri = jm * (s * s + model.omega[i] * model.omega[i]) * x[i] + b[i] * ux;
        for j in 0..n {
            ri += s * model.damping[(i, j)] * x[j];
        }
        r2 += ri.norm_sqr();
    }
    let w2 = model.omega.iter().fold(0.0_f64, |a, w| a.max(w * w));
    let b2: f64 = b.iter().map(|v| v * v).sum();
    let wn: f64 = (0..n)
        .map(|i| (hub.position[i] + s * hub.velocity[i]).norm_sqr())
        .sum::<f64>()
        .sqrt();
    let scale = jm * s.norm_sqr() + h2 * s.norm() + jm * w2 + k.norm() * b2 + b2.sqrt() * wn;
    r2.sqrt() / (scale * x.norm())
}

/// Largest first-order shift `|K_L(lambda) r + rho| / |lambda|` of an overdamped free-joint
/// eigenvalue that [`timoshenko_loop_plant`] leaves out of the loop's plant (besides its
/// imaginary part, below [`ON_CUT`] as without a loop): strain and state gains on the high
/// modes can move such an eigenvalue far along the cut (`rho` large where `r` is tiny); left
/// out, its term would change the other poles beyond the polish ([`LOOP_POLISH_MOVE`]) and
/// its own pole beyond Newton's reach from `lambda`. Kept, it is tracked like any on-cut term.
const LOOP_SHIFT: f64 = 1e-6;

/// `|K_L(lambda) r + rho| / |lambda|` of a real free-joint eigenvalue `(lambda, r, r_tip, rho)`
/// ([`LOOP_SHIFT`]), `K_L` on the upper bank.
fn loop_shift(model: &TimoshenkoKvModel, hub: &HubLoop, real: (f64, f64, f64, f64)) -> f64 {
    let (l, r, _, rho) = real;
    let (k, _) = loop_impedance(model, hub, Complex64::new(l, 0.0));
    (k * r + rho).norm() / l.abs()
}

/// [`polish_and_verify`] for a closed loop: Newton's method on `f = phi / G` of
/// [`loop_direct`] (at most [`LOOP_POLISH_STEPS`] steps of at most [`LOOP_POLISH_MOVE`]` |s|`,
/// a complex pole kept on the principal sheet, a real one real), the best of the unpolished
/// and polished points kept, accepted if its [`loop_backward_error`] is at most
/// [`BACKWARD_TOL`]. The loop's plant leaves out the overdamped terms next to the cut, whose
/// `H` residues grow with strain and state gains on the high modes (a strain gain of 300 on
/// 20 modes of the shipped arm left a pole of the plant at a backward error of 1.3e-11 on
/// `Z_L`, its first Newton step beyond `1e-6 |s|`), so the polish may move further than the
/// joint's (`1e-6 |s|`, 3 steps); two poles polished onto one are refused by the caller.
///
/// # Errors
/// [`PoleError::Unverified`] naming the pole and its backward error.
pub fn loop_polish_and_verify(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    s0: Complex64,
) -> Result<Complex64, PoleError> {
    let h2 = damping_norm(model);
    let measure = |s: Complex64| {
        loop_direct(model, hub, s).map(|(_, _, x)| loop_backward_error_with(model, hub, s, &x, h2))
    };
    let mut best = (s0, measure(s0).unwrap_or(f64::INFINITY));
    let mut s = s0;
    for _ in 0..LOOP_POLISH_STEPS {
        let Some((f, df, _)) = loop_direct(model, hub, s) else {
            break;
        };
        let step = f / df;
        if !step.is_finite() || step.norm() > LOOP_POLISH_MOVE * s.norm() {
            break;
        }
        let mut next = s - step;
        if s.im == 0.0 {
            next.im = 0.0;
        }
        if s.im != 0.0 && next.arg().abs() >= std::f64::consts::PI {
            break;
        }
        match measure(next) {
            Some(e) if e < best.1 => best = (next, e),
            _ => break,
        }
        s = next;
    }
    let (s, err) = best;
    if err <= BACKWARD_TOL {
        Ok(s)
    } else {
        Err(PoleError::Unverified {
            pole: s,
            check: format!(
                "its backward error in the loop's Z_L(s) = J s^2 I + s H + J W2 + b (K_L b + K_q \
                 + s K_v)^T is {err:.3e}, above {BACKWARD_TOL:e}"
            ),
        })
    }
}

/// Most Newton steps of [`loop_polish_and_verify`].
const LOOP_POLISH_STEPS: usize = 8;

/// Largest Newton step of [`loop_polish_and_verify`], relative to `|s|`: a tenth of a percent
/// (Newton converges quadratically from the plant's pole, a zero of a nearby function; a step
/// that jumps to a neighbouring pole shows as a duplicate,
/// `super::timoshenko_loop_poles_until`).
const LOOP_POLISH_MOVE: f64 = 1e-3;

/// `Z_L(s) = Z_0(s) + b (K_L(s) b + K_q + s K_v)^T` ([`HubLoop`]) and `Z_L'(s) = 2 J s I + H +
/// b (K_L'(s) b + K_v)^T`, dense from the model's matrices and gains.
fn loop_matrix(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    s: Complex64,
) -> (DMatrix<Complex64>, DMatrix<Complex64>) {
    let n = model.mode_count();
    let jm = model.modal_mass;
    let b = &model.root_rotation;
    let (k, dk) = loop_impedance(model, hub, s);
    let z = DMatrix::from_fn(n, n, |i, j| {
        let diag = if i == j {
            jm * (s * s + model.omega[i] * model.omega[i])
        } else {
            Complex64::default()
        };
        diag + s * model.damping[(i, j)] + b[i] * (k * b[j] + hub.position[j] + s * hub.velocity[j])
    });
    let dz = DMatrix::from_fn(n, n, |i, j| {
        let diag = if i == j {
            2.0 * jm * s
        } else {
            Complex64::default()
        };
        diag + model.damping[(i, j)] + b[i] * (dk * b[j] + hub.velocity[j])
    });
    (z, dz)
}

/// The borders `(a, c)` of [`loop_bordered`] at an overdamped free-joint eigenvalue `lambda`:
/// one step of inverse iteration on `Z_L(lambda)` and on its transpose from the vector of ones
/// (at `lambda` the loop's pole is within [`LOOP_SHIFT`]` |lambda|`, so `Z_L(lambda)` is
/// nearly singular and the steps give its right and left null vectors `x`, `y`), `c =
/// conj(x)`, `a = conj(y)`: then `c^T x = |x|^2` and `y^T a = |y|^2` are far from zero and
/// the bordered matrix is regular near the pole. `None` if a solve is not finite.
fn loop_borders(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    lambda: f64,
) -> Option<(DVector<Complex64>, DVector<Complex64>)> {
    let n = model.mode_count();
    let s = Complex64::new(lambda, 0.0);
    let ones = DVector::from_element(n, Complex64::new(1.0, 0.0));
    let unit = |v: DVector<Complex64>| {
        let norm = v.norm();
        (norm.is_finite() && norm > 0.0).then(|| v.map(|c| c.conj() / norm))
    };
    let near = |s: Complex64| {
        let (z, _) = loop_matrix(model, hub, s);
        let x = z.clone().lu().solve(&ones)?;
        let y = z.transpose().lu().solve(&ones)?;
        Some((unit(y)?, unit(x)?))
    };
    near(s).or_else(|| near(s * (1.0 + 1e-12)))
}

/// The bordered characteristic function of the loop (Govaerts, *Numerical Methods for
/// Bifurcations of Dynamical Equilibria*, SIAM 2000, section 3.3): with
/// ```text
/// M(s) = [[Z_L(s), a], [c^T, 0]],   M(s) [x; g] = [0; 1],
/// ```
/// `g(s) = det Z_L(s) / det M(s)` (Cramer's rule) vanishes exactly at the loop's poles where
/// `M` is regular, and `g' = -y^T Z_L'(s) x` with `M^T [y; h] = [0; 1]` (differentiating `M w =
/// e`). Unlike `f = phi / G` ([`loop_direct`]) it has no pole next to an overdamped free-joint
/// eigenvalue of tiny residue `r` (`G` vanishes within `|r / G_rest|` of it, a pole of `f`
/// that threw Newton's method from `lambda` to `-5327` or `49 + 17i` with a strain gain on 20
/// modes of the shipped arm). Returns `(g, g', x)`, `x` the null vector of `Z_L` at a pole
/// (`Z_L x = -g a`); two LUs of the `(n + 1) x (n + 1)` matrix, O(n^3).
fn loop_bordered(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    borders: &(DVector<Complex64>, DVector<Complex64>),
    s: Complex64,
) -> Option<(Complex64, Complex64, DVector<Complex64>)> {
    let n = model.mode_count();
    let (a, c) = borders;
    let (z, dz) = loop_matrix(model, hub, s);
    let mut m = DMatrix::<Complex64>::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&z);
    for i in 0..n {
        m[(i, n)] = a[i];
        m[(n, i)] = c[i];
    }
    let mut e = DVector::<Complex64>::zeros(n + 1);
    e[n] = Complex64::new(1.0, 0.0);
    let w = m.clone().lu().solve(&e)?;
    let yh = m.transpose().lu().solve(&e)?;
    let x = w.rows(0, n).into_owned();
    let y = yh.rows(0, n).into_owned();
    let g = w[n];
    let dg = -(y.transpose() * (&dz * &x))[(0, 0)];
    (g.is_finite() && dg.is_finite() && dg != Complex64::default()).then_some((g, dg, x))
}

/// Accepts the loop's pole `s` found by [`loop_bordered`] with its null vector `x`: at a
/// [`loop_backward_error`] of at most [`BACKWARD_TOL`], else after [`loop_polish_and_verify`]
/// (which uses `x = Z_0(s)^-1 b`).
fn loop_accept(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    s: Complex64,
    x: &DVector<Complex64>,
) -> Result<Complex64, PoleError> {
    if loop_backward_error(model, hub, s, x) <= BACKWARD_TOL {
        Ok(s)
    } else {
        loop_polish_and_verify(model, hub, s)
    }
}

/// [`near_cut_pole`] for a closed loop: Newton's method on the bordered function `g` of
/// [`loop_bordered`] from the upper bank `lambda + i0` of an overdamped free-joint eigenvalue
/// left out of the loop's plant ([`timoshenko_loop_plant`]), whose pole is within
/// [`LOOP_SHIFT`]` |lambda|` of it (first-order shift), far closer than its neighbours (the
/// Kelvin-Voigt cluster near `-E / K_D` of the shipped arm is spaced ~1e-3 `|lambda|`), so
/// Newton converges to it quadratically from `lambda`. The first step says the side (into
/// `Im s > 0`: on the principal sheet, followed and verified ([`loop_accept`]); into
/// `Im s < 0`: through the cut, `None`; within `4 u |s|` of the axis: the real pole to
/// rounding, followed along the axis ([`loop_axis_pole`]) and verified). Every iterate stays
/// within [`LOOP_POLISH_MOVE`]` |lambda|` of `lambda`. At most 30 steps, each two LUs of
/// order `n + 1`.
///
/// # Errors
/// [`PoleError::Unverified`]: Newton did not converge, or the backward error is too large.
pub fn loop_near_cut_pole(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    lambda: f64,
) -> Result<Option<Complex64>, PoleError> {
    let mut s = Complex64::new(lambda, 0.0);
    if let Some(borders) = loop_borders(model, hub, lambda) {
        for it in 0..30 {
            let Some((g, dg, x)) = loop_bordered(model, hub, &borders, s) else {
                break;
            };
            let step = g / dg;
            if step == Complex64::default() {
                return loop_accept(model, hub, s, &x).map(Some);
            }
            let next = s - step;
            let axis = 4.0 * f64::EPSILON * next.norm();
            if it == 0 && next.im < -axis {
                return Ok(None);
            }
            if it == 0 && next.im.abs() <= axis {
                return loop_axis_pole(model, hub, &borders, lambda).map(Some);
            }
            if next.im <= 0.0 || (next - lambda).norm() > LOOP_POLISH_MOVE * lambda.abs() {
                break;
            }
            s = next;
            if step.norm() <= 4.0 * f64::EPSILON * s.norm() {
                let x = loop_bordered(model, hub, &borders, s).map_or(x, |(_, _, x)| x);
                return loop_accept(model, hub, s, &x).map(Some);
            }
        }
    }
    Err(PoleError::Unverified {
        pole: s,
        check: format!(
            "Newton's method on the loop's Z_L(s) from the overdamped free-joint pole s = \
             {lambda} (next to the cut) did not converge on the principal sheet"
        ),
    })
}

/// The real pole of [`loop_near_cut_pole`] (within rounding of the axis): Newton's method on
/// the bordered `g` ([`loop_bordered`]) along the upper bank from `lambda` (the real part of
/// each step, at most 30 steps, converged below `4 u |s|`, within [`LOOP_POLISH_MOVE`]`
/// |lambda|` of `lambda`: its first-order shift is below [`LOOP_SHIFT`]), then
/// [`loop_accept`].
///
/// # Errors
/// [`PoleError::Unverified`]: Newton did not converge, or the backward error is too large.
fn loop_axis_pole(
    model: &TimoshenkoKvModel,
    hub: &HubLoop,
    borders: &(DVector<Complex64>, DVector<Complex64>),
    lambda: f64,
) -> Result<Complex64, PoleError> {
    let mut s = Complex64::new(lambda, 0.0);
    for _ in 0..30 {
        let Some((g, dg, x)) = loop_bordered(model, hub, borders, s) else {
            break;
        };
        let step = (g / dg).re;
        if !step.is_finite() {
            break;
        }
        s.re -= step;
        if (s.re - lambda).abs() > LOOP_POLISH_MOVE * lambda.abs() {
            break; // wandered off: not this pole
        }
        if step.abs() <= 4.0 * f64::EPSILON * s.norm() {
            let x = loop_bordered(model, hub, borders, s).map_or(x, |(_, _, x)| x);
            return loop_accept(model, hub, s, &x);
        }
    }
    Err(PoleError::Unverified {
        pole: s,
        check: format!(
            "Newton's method on the loop's Z_L(s) along the cut from the overdamped free-joint \
             pole s = {lambda} did not converge"
        ),
    })
}
