//! All the closed-loop poles on the principal sheet, refined to full precision (MODEL.md
//! section 4), independent of the commensurate state space `A_r`.
//!
//! The poles are the zeros of `F(s) = P(s) + (c + d s^alpha) Q(s)` (see [`super::poly`]) with
//! `|arg s| < pi`. Working in `z = ln s` makes `F(e^z)` an entire function of `z` (`s^alpha =
//! e^{alpha z}`), the principal sheet being the strip `|Im z| < pi`; the `m` sheets of
//! `alpha = k/m` are the strips `(2l - 1) pi < Im z < (2l + 1) pi` and the companion roots `mu`
//! give `z = m Log mu`. Each seed is refined by Newton's method on `psi` in `z`,
//! `z <- z - psi / (s dpsi/ds)`, with the analytic derivative (see [`super::plant`]).
//!
//! * `alpha = 1`: the eigenvalues of the ODE (all of them are
//!   poles), Newton in `s`.
//! * `alpha = k/m`, `m <= MAX_COMPANION_DENOMINATOR`: the companion roots in `mu`; those with
//!   `|arg mu| < pi/m` (plus a margin, then filtered again after refinement) are the poles.
//! * other `alpha`: the roots at the nearest `k0/m0` with a small `m0` are continued in `alpha`
//!   (in `z`, where roots move continuously and may cross the cut `Im z = +-pi`), with
//!   seeds from the neighbouring sheets too.
//!
//! For `alpha < 1` the number of poles found is checked against the argument principle: the
//! winding number of `F(e^z)` around the rectangle `ln eps < Re z < ln R`, `|Im z| < pi`
//! (the keyhole contour of the cut `s` plane), with `R` beyond which `|K G| < 1/2` and `eps`
//! inside which `F` stays close to `F(0) != 0`.

use std::time::Instant;

use num_complex::Complex64;

use super::plant::{Eval, Plant};
use super::poly::balance;
use super::PoleError;

/// Relative residual `|psi| / scale` accepted for a refined pole (`scale` the sum of the
/// magnitudes of the terms of `psi`, [`Eval::scale`]: an exact zero has `~1e-16`; 1e-11 leaves
/// room for the condition of `e^z`, `(1 + |z|)`, and the sums over 400 modes).
const RESIDUAL_TOL: f64 = 1e-11;

/// A refined pole.
#[derive(Clone, Copy, Debug)]
pub struct Root {
    /// `s`, 1/s.
    pub s: Complex64,
    /// `z = ln s` on the principal sheet (`alpha < 1`), or `Log s` (`alpha = 1`).
    pub z: Complex64,
}

/// Newton's method in `s` (`alpha = 1`, where `s^alpha = s` has no cut).
fn newton_s(plant: &Plant, s0: Complex64) -> Result<Complex64, PoleError> {
    let mut s = s0;
    let one = Complex64::new(1.0, 0.0);
    let mut last = f64::INFINITY;
    for _ in 0..100 {
        let e = plant.eval(s, s, one, plant.nearest_mode(s));
        let step = e.psi / e.dpsi_ds;
        if !step.is_finite() {
            break;
        }
        s -= step;
        let size = step.norm();
        if size <= 1e-15 * s.norm() || (size >= last && size < 1e-12 * s.norm()) {
            return check(plant, s, plant.eval(s, s, one, plant.nearest_mode(s)), s0);
        }
        last = size;
    }
    Err(PoleError::NewtonFailed { seed: s0 })
}

/// Newton's method in `z = ln s`.
fn newton_z(plant: &Plant, z0: Complex64) -> Result<Complex64, PoleError> {
    let mut z = z0;
    let mut last = f64::INFINITY;
    for _ in 0..100 {
        let s = z.exp();
        let (s, e) = plant.eval_z(z, plant.nearest_mode(s));
        let step = e.psi / (s * e.dpsi_ds);
        if !step.is_finite() {
            break;
        }
        z -= step;
        let size = step.norm();
        if size <= 1e-15 * z.norm().max(1.0) || (size >= last && size < 1e-12) {
            let s = z.exp();
            let (_, e) = plant.eval_z(z, plant.nearest_mode(s));
            check(plant, s, e, z0.exp())?;
            return Ok(z);
        }
        last = size;
    }
    Err(PoleError::NewtonFailed { seed: z0.exp() })
}

/// Verify a refined zero: `|psi(s)| <= RESIDUAL_TOL` times its rounding scale, else
/// [`PoleError::Unverified`] naming the pole, its residual and the seed it came from.
fn check(_plant: &Plant, s: Complex64, e: Eval, seed: Complex64) -> Result<Complex64, PoleError> {
    let residual = e.psi.norm() / e.scale;
    if residual <= RESIDUAL_TOL {
        Ok(s)
    } else {
        Err(PoleError::Unverified {
            pole: s,
            check: format!(
                "its relative residual |phi| / scale = {residual:.3e} exceeds {RESIDUAL_TOL:e} \
                 after Newton's method from s = {seed}"
            ),
        })
    }
}

/// [`newton_z`] at the end of a loop's path; a root within `1e-10` of the positive real axis
/// (the complex gain path leaves it a rounding-size imaginary part) is polished again from
/// its real part, where the real iteration keeps it real (an unstable loop's real pole).
fn loop_polish(plant: &Plant, z: Complex64) -> Result<Complex64, PoleError> {
    let z = newton_z(plant, z)?;
    if z.im != 0.0 && z.im.abs() <= 1e-10 {
        return newton_z(plant, Complex64::new(z.re, 0.0));
    }
    Ok(z)
}

/// Sort and check that no two refined roots coincide (two seeds converging to one root would
/// lose another root).
fn dedupe_check(mut zs: Vec<Complex64>) -> Result<Vec<Complex64>, PoleError> {
    zs.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
    for w in zs.windows(2) {
        if (w[0] - w[1]).norm() <= 1e-9 * w[0].norm().max(1.0) {
            return Err(PoleError::RootFinding(format!(
                "two seeds converged to the same pole s = {}",
                w[0].exp()
            )));
        }
    }
    Ok(zs)
}

/// The eigenvalues of the ODE of `alpha = 1`, `x = [q, q']`,
/// `A = [[0, I], [-W2 - c u u^T, -diag(2 xi omega) - d u u^T]]` with `u_i = sqrt(beta_i)` (the
/// sign of `b_i` is a similarity `q_i -> -q_i`), balanced (Parlett-Reinsch) and by a real Schur
/// decomposition capped at `1000 n` iterations (nalgebra's uncapped eigenvalue routine, like
/// the companion matrix of the degree-`2N` polynomial, can loop for 45 modes and more).
fn ode_eigenvalues(plant: &Plant) -> Result<Vec<Complex64>, PoleError> {
    if plant.has_loop() {
        return loop_ode_eigenvalues(plant);
    }
    let n = plant.modes();
    let u: Vec<f64> = plant.beta.iter().map(|b| b.sqrt()).collect();
    let mut a = nalgebra::DMatrix::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        a[(n + i, i)] -= plant.omega2[i];
        a[(n + i, n + i)] -= plant.two_xi_omega[i];
        for j in 0..n {
            a[(n + i, j)] -= plant.c * u[i] * u[j];
            a[(n + i, n + j)] -= plant.d * u[i] * u[j];
        }
    }
    balance(&mut a);
    let schur =
        nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 1000 * 2 * n).ok_or_else(|| {
            PoleError::RootFinding(format!(
                "the eigenvalues of the {}-state ODE (alpha = 1) did not converge",
                2 * n
            ))
        })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// The eigenvalues of a closed loop's ODE at `alpha = 1` ([`Plant::has_loop`]): with the loop
/// broken at one common modal input `v`, `q_i'' + 2 xi_i omega_i q_i' + omega_i^2 q_i = v`,
/// `z' = sum_i k_i beta_i q_i` (only with an integral gain) and
/// `v = -sum_i (f_i q_i + h_i q_i') - z`, `f_i = c beta_i + a_i`, `h_i = (d + e) beta_i + g_i`,
/// the loop gain is `sum_i (f_i + h_i s + k_i beta_i / s) / D_i(s) = K_L G + H`, so
/// `det(s I - A) = s^[k_i != 0] prod_i D_i(s) phi(s)` (rank-one update): its eigenvalues are
/// the zeros of `phi`. Balanced and solved as [`ode_eigenvalues`].
fn loop_ode_eigenvalues(plant: &Plant) -> Result<Vec<Complex64>, PoleError> {
    if (0..plant.modes()).any(|i| plant.rate(i) != 0.0) {
        return loop_ode_eigenvalues_with_rates(plant);
    }
    let n = plant.modes();
    let fb = &plant.feedback;
    let integ = fb.integral != 0.0;
    let size = 2 * n + usize::from(integ);
    let mut a = nalgebra::DMatrix::<f64>::zeros(size, size);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        a[(n + i, i)] -= plant.omega2[i];
        a[(n + i, n + i)] -= plant.two_xi_omega[i];
        for j in 0..n {
            a[(n + i, j)] -= plant.c * plant.beta[j] + fb.a(j);
            a[(n + i, n + j)] -= (plant.d + fb.rate) * plant.beta[j] + fb.g(j);
        }
        if integ {
            a[(n + i, 2 * n)] = -1.0;
            a[(2 * n, i)] = fb.integral * plant.beta[i];
        }
    }
    balance(&mut a);
    let schur =
        nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 1000 * size).ok_or_else(|| {
            PoleError::RootFinding(format!(
                "the eigenvalues of the {size}-state closed-loop ODE (alpha = 1) did not converge"
            ))
        })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// [`loop_ode_eigenvalues`] of a plant whose terms carry rates, `(beta_i + eta_i s) / D_i`
/// (timoshenko-kv): the term's output is `beta_i x_i + eta_i x_i'` for
/// `x_i'' + p_i x_i' + q_i x_i = v`, and with `D = d + e`, `k = k_i`,
/// `K_L (beta + eta s) + a + g s = f + h s + D eta s^2 + k beta / s`, `f = c beta + a + k eta`,
/// `h = c eta + D beta + g`. `s^2 x_i = v - p_i x_i' - q_i x_i` makes the loop algebraic in `v`:
/// `sigma v = -sum_i [(f_i - D eta_i q_i) x_i + (h_i - D eta_i p_i) x_i'] - z`,
/// `sigma = 1 + D sum_i eta_i`, `z' = sum_i k beta_i x_i`; `det(s I - A)` is again
/// `s^[k != 0] prod_i D_i phi / sigma`. Refused if `sigma = 0` (the loop is not proper).
fn loop_ode_eigenvalues_with_rates(plant: &Plant) -> Result<Vec<Complex64>, PoleError> {
    let n = plant.modes();
    let fb = &plant.feedback;
    let integ = fb.integral != 0.0;
    let size = 2 * n + usize::from(integ);
    let big_d = plant.d + fb.rate;
    let k = fb.integral;
    let sigma = 1.0 + big_d * (0..n).map(|i| plant.rate(i)).sum::<f64>();
    if !(sigma.is_finite() && sigma != 0.0) {
        return Err(PoleError::RootFinding(format!(
            "the closed-loop ODE (alpha = 1) is not proper: 1 + (d + b_e) sum eta = {sigma}"
        )));
    }
    let mut a = nalgebra::DMatrix::<f64>::zeros(size, size);
    // the row of v over the states
    let mut row = vec![0.0; size];
    for j in 0..n {
        let (beta, eta) = (plant.beta[j], plant.rate(j));
        let f = plant.c * beta + fb.a(j) + k * eta;
        let h = plant.c * eta + big_d * beta + fb.g(j);
        row[j] = -(f - big_d * eta * plant.omega2[j]) / sigma;
        row[n + j] = -(h - big_d * eta * plant.two_xi_omega[j]) / sigma;
    }
    if integ {
        row[2 * n] = -1.0 / sigma;
    }
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        a[(n + i, i)] -= plant.omega2[i];
        a[(n + i, n + i)] -= plant.two_xi_omega[i];
        for (c, r) in row.iter().enumerate() {
            a[(n + i, c)] += r;
        }
        if integ {
            a[(2 * n, i)] = k * plant.beta[i];
        }
    }
    balance(&mut a);
    let schur =
        nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 1000 * size).ok_or_else(|| {
            PoleError::RootFinding(format!(
                "the eigenvalues of the {size}-state closed-loop ODE (alpha = 1) did not converge"
            ))
        })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Whether the closed loop keeps the free rigid rotation's pole at `s = 0`: a rigid mode and,
/// without a loop, no joint spring; with one, no rigid monomial of power `<= 0`
/// ([`Plant::rigid_monomials`]: no spring, no proportional and no integral action on it).
pub(crate) fn free_rotation(plant: &Plant) -> bool {
    if !plant.omega2.contains(&0.0) {
        return false;
    }
    if plant.has_loop() {
        plant.rigid_monomials().iter().all(|(p, _)| *p > 0.0)
    } else {
        plant.c == 0.0
    }
}

/// All poles (both half planes) of the closed loop on the principal sheet.
pub fn all_poles(plant: &Plant) -> Result<Vec<Root>, PoleError> {
    all_poles_until(plant, None)
}

/// [`PoleError::Cancelled`] if `until` has passed: the check of every loop of the search whose
/// length is not fixed in advance (path steps, contour bisections).
fn check_time(until: Option<Instant>) -> Result<(), PoleError> {
    match until {
        Some(t) if Instant::now() >= t => Err(PoleError::Cancelled),
        _ => Ok(()),
    }
}

/// [`all_poles`], given up with [`PoleError::Cancelled`] once `until` has passed (checked at
/// every path step and contour piece, so the work stops within one such step of it).
pub fn all_poles_until(plant: &Plant, until: Option<Instant>) -> Result<Vec<Root>, PoleError> {
    let alpha = plant.alpha;
    if alpha == 1.0 {
        // without a joint spring the rigid rotation is free: the eigenvalue at s = 0 (below
        // the solver's resolution, 1e-8 of the largest) is not a zero of phi; the callers
        // report it
        let free = free_rotation(plant);
        let eig = ode_eigenvalues(plant)?;
        let top = eig.iter().fold(0.0_f64, |a, s| a.max(s.norm()));
        let mut out = Vec::new();
        for s0 in eig
            .into_iter()
            .filter(|s| !(free && s.norm() <= 1e-8 * top))
        {
            // a real seed stays on the real axis (real matrix, real Newton step)
            out.push(newton_s(plant, s0)?);
        }
        let zs = dedupe_check(out.iter().map(|s| s.ln()).collect())?;
        return Ok(zs.into_iter().map(|z| Root { s: z.exp(), z }).collect());
    }
    // the upper half by the homotopy (a second pass with a four times finer step if the
    // count disagrees), the lower half by symmetry: F(conj s) = conj F(s)
    let counted = count_zeros_until(plant, until)?;
    if plant.has_loop() || plant.complex_path() {
        // a loop's (or a drag term's) complex gain path tracks both halves (no mirror images)
        let mut zs = homotopy(plant, 0.3, until)?;
        if zs.len() != counted {
            zs = homotopy(plant, 0.075, until)?;
        }
        if counted != zs.len() {
            return Err(PoleError::PoleCount {
                counted,
                found: zs.len(),
            });
        }
        return Ok(zs.into_iter().map(|z| Root { s: z.exp(), z }).collect());
    }
    let mut upper = homotopy(plant, 0.3, until)?;
    if 2 * upper.len() != counted {
        upper = homotopy(plant, 0.075, until)?;
    }
    let mut zs: Vec<Complex64> = upper.iter().map(|z| z.conj()).collect();
    zs.extend(upper);
    let zs = dedupe_check(zs)?;
    if counted != zs.len() {
        return Err(PoleError::PoleCount {
            counted,
            found: zs.len(),
        });
    }
    Ok(zs
        .into_iter()
        .map(|z| {
            // a root on the positive real axis has Im z = 0 exactly (real seed, real iteration)
            Root { s: z.exp(), z }
        })
        .collect())
}

/// Newton's method in `z` on `phi_t` (gain `t`, [`Plant::eval_z_gain`]), at most `max_iter`
/// steps, converged when the step is below `tol` (a relative change of `s`). Returns the root
/// and the number of steps.
fn newton_gain(
    plant: &Plant,
    t: f64,
    z0: Complex64,
    max_iter: usize,
    tol: f64,
) -> Option<(Complex64, usize)> {
    let mut z = z0;
    for it in 0..max_iter {
        let s = z.exp();
        let (s, e) = plant.eval_z_gain(z, plant.nearest_mode(s), t);
        let step = e.psi / (s * e.dpsi_ds);
        if !(step.re.is_finite() && step.im.is_finite()) {
            return None;
        }
        z -= step;
        if step.norm() <= tol {
            return Some((z, it + 1));
        }
    }
    None
}

/// `ln |s_i|` of the free-joint poles of the flexible terms (`omega_i > 0`): `ln omega_i` of a
/// complex pair, and the two real roots of an overdamped one ([`Plant::on_cut`]) each. The
/// paths start from them ([`starts`], one entry per start up to the copy on the next sheet);
/// used to bound the step of each path against the spacing of its neighbours.
fn log_frequencies(plant: &Plant) -> Vec<f64> {
    let mut out = Vec::new();
    for (i, &w2) in plant.omega2.iter().enumerate() {
        if plant.is_drag(i) {
            // the drag pole -p of air damping (timoshenko-kv), on the cut
            out.push(plant.two_xi_omega[i].ln());
        } else if w2 > 0.0 {
            if plant.on_cut(i) {
                out.extend(plant.open_loop_roots(i).iter().map(|r| r.norm().ln()));
            } else {
                out.push(0.5 * w2.ln());
            }
        }
    }
    out
}

/// Largest move of a path in `z` per step at `z`: a tenth (`fraction`) of the distance of
/// `Re z` to the nearest free-joint log-frequency other than the path's own start (so that the
/// corrector cannot jump to a neighbouring path), at most `0.1` (a 10 % change of `s`).
fn step_cap(logw: &[f64], own: Option<usize>, z: Complex64, fraction: f64) -> f64 {
    let gap = logw
        .iter()
        .enumerate()
        .filter(|&(i, _)| Some(i) != own)
        .map(|(_, &l)| (z.re - l).abs())
        .fold(f64::INFINITY, f64::min);
    (fraction * gap).clamp(1e-6, 0.1)
}

/// Track one zero of `phi_t` from `(t0, z0)` to `t = 1` by predictor (the exact tangent
/// `dz/dt = -(dpsi/dt) / (s dpsi/ds)`) and Newton corrector, the step in `t` adapted so that
/// the predicted move stays under [`step_cap`] and the corrector converges in at most 6 steps
/// and moves the point by at most a quarter of the predicted move. `Err(t)`: the step fell
/// below its floor (`1e-12`, or `1e-3 t0` for a start at a smaller gain) at `t`.
fn track(
    plant: &Plant,
    logw: &[f64],
    own: Option<usize>,
    t0: f64,
    z0: Complex64,
    fraction: f64,
    until: Option<Instant>,
) -> Result<Result<Complex64, f64>, PoleError> {
    let (mut t, mut z) = (t0, z0);
    let mut h = (1.0 - t).min(0.05);
    let mut steps = 0usize;
    // the floor of the step: 1e-12, or 1e-3 t0 for a start at a gain t0 below 1e-9 (the
    // rigid start of a weak drag term, t0 ~ 1e-3 p^2 / (beta c): the capped steps near t0 are
    // ~0.1 t), and 1e-6 of the gain at which a drag term's poles meet ([`drag_gain`])
    let mut floor = if t0 > 0.0 {
        1e-12_f64.min(1e-3 * t0)
    } else {
        1e-12
    };
    if let Some(g) = drag_gain(plant) {
        floor = floor.min(1e-6 * g);
    }
    while t < 1.0 {
        check_time(until)?;
        steps += 1;
        if steps > 100_000 || h < floor {
            return Ok(Err(t));
        }
        let s = z.exp();
        let (s, e) = plant.eval_z_gain(z, plant.nearest_mode(s), t);
        let dzdt = -e.dpsi_dt / (s * e.dpsi_ds);
        if !(dzdt.re.is_finite() && dzdt.im.is_finite()) {
            return Ok(Err(t));
        }
        let cap = step_cap(logw, own, z, fraction);
        let mut hh = h.min(1.0 - t);
        if hh * dzdt.norm() > cap {
            hh = cap / dzdt.norm();
        }
        let next = if hh >= 1.0 - t { 1.0 } else { t + hh };
        let pred = z + (next - t) * dzdt;
        let moved = ((next - t) * dzdt.norm()).max(1e-9);
        match newton_gain(plant, next, pred, 6, 1e-12 * z.norm().max(1.0)) {
            Some((zn, its)) if (zn - pred).norm() <= 0.25 * moved.max(1e-6) => {
                t = next;
                z = zn;
                h = if its <= 3 { 2.0 * hh } else { hh };
            }
            _ => h = 0.5 * hh,
        }
    }
    Ok(Ok(z))
}

/// The starting points of the paths (upper half of the `z` strip and the next sheet,
/// `0 <= Im z < 2 pi`): each free-joint pole `s_i` of a flexible mode at `t = 0` (`z = Log s_i`,
/// and `2 pi i + conj(Log s_i)` on the next sheet, which may enter the principal sheet through
/// the cut; the two real roots of an overdamped pair at `z = ln |s_i| + i pi`, on the cut), and for a rigid mode (`D_0 = s^2`, a double zero at `s = 0` where `z = -inf`) the
/// zeros at a small gain `t0` of `s^2 + t0 beta_0 (c + d s^alpha)`, seeded from the two
/// balances `s^2 = -t0 beta_0 c` and `s^{2 - alpha} = -t0 beta_0 d`. Each start is
/// `(own mode among the flexible ones, t0, z0)`.
fn starts(plant: &Plant, logw: &[f64]) -> Vec<(Option<usize>, f64, Complex64)> {
    use std::f64::consts::PI;
    let mut out = Vec::new();
    let mut flex = 0usize;
    for i in 0..plant.modes() {
        let w2 = plant.omega2[i];
        if plant.is_drag(i) {
            // the drag pole -p (air damping): on the cut, as an overdamped root; when it is
            // far below the rigid pair's scale the pair's start at t0 holds it
            // ([`drag_pair_regime`])
            if !drag_pair_regime(plant, i) {
                out.push((
                    Some(flex),
                    0.0,
                    Complex64::new(plant.two_xi_omega[i].ln(), PI),
                ));
            }
            flex += 1;
        } else if w2 > 0.0 && plant.on_cut(i) {
            // an overdamped pair: two real negative roots, on the cut (Im z = pi, the upper
            // bank; the lower bank is the conjugate path)
            for r in plant.open_loop_roots(i) {
                out.push((Some(flex), 0.0, Complex64::new(r.norm().ln(), PI)));
                flex += 1;
            }
        } else if w2 > 0.0 {
            let b = plant.two_xi_omega[i];
            let disc = w2 - 0.25 * b * b;
            let s = Complex64::new(-0.5 * b, disc.max(0.0).sqrt());
            let z = s.ln();
            out.push((Some(flex), 0.0, z));
            out.push((Some(flex), 0.0, Complex64::new(z.re, 2.0 * PI - z.im)));
            flex += 1;
        }
    }
    let alpha = plant.alpha;
    if plant.has_loop() {
        out.extend(loop_rigid_starts(plant, logw));
        return out;
    }
    for i in (0..plant.modes()).filter(|&i| plant.omega2[i] == 0.0) {
        let beta = plant.beta[i];
        if beta <= 0.0 {
            continue;
        }
        // final size of the rigid pair, from |s|^2 ~ beta (c + d |s|^alpha)
        let r1 = (beta * plant.c.abs())
            .sqrt()
            .max((beta * plant.d.abs()).powf(1.0 / (2.0 - alpha)));
        let lowest = logw.iter().fold(f64::INFINITY, |a, &l| a.min(l)).exp();
        let r0 = 1e-3 * r1.min(lowest);
        if !(r0 > 0.0 && r0.is_finite()) {
            continue;
        }
        let k0 = plant.c.abs() + plant.d.abs() * r0.powf(alpha);
        if plant.is_drag(i) {
            out.extend(drag_rigid_starts(plant, i, r1, lowest));
            continue;
        }
        let t0 = (r0 * r0 / (beta * k0)).min(1e-2);
        let mut seeds = Vec::new();
        if plant.c > 0.0 {
            let r = (t0 * beta * plant.c).sqrt().ln();
            seeds.push(Complex64::new(r, 0.5 * PI));
            seeds.push(Complex64::new(r, 1.5 * PI));
        }
        if plant.d > 0.0 {
            let r = (t0 * beta * plant.d).ln() / (2.0 - alpha);
            for l in 0..4 {
                let im = PI * (2 * l + 1) as f64 / (2.0 - alpha);
                if im < 2.0 * PI {
                    seeds.push(Complex64::new(r, im));
                }
            }
        }
        // at gain t0 the rigid pair sits at |s| ~ r0 (t0 is chosen so) and every other zero
        // of phi_t within O(t0) of a free-joint pole, |s| >= lowest: a seed whose Newton
        // iteration ends beyond the geometric mean of the two scales has wandered onto a
        // flexible path (which has its own start) and is dropped; kept, it would be tracked
        // twice (alpha = 0.905, 45 modes: the d seed landed on mode 25)
        let reach = (r0 * lowest).sqrt();
        let found = refined_distinct(plant, t0, seeds, |im| (0.0..2.0 * PI).contains(&im), reach);
        out.extend(found.into_iter().map(|z| (None, t0, z)));
    }
    out
}

/// The gain at which the drag pole `-p` and the rigid rotation's pole of a drag term
/// ([`Plant::is_drag`]) interact, `|s (s + p)| = t beta |K|` at `|s| = p`:
/// `t = 2 p^2 / (beta (|c| + |d| p^alpha))` (the paths near it move by `~p` over a change of `t`
/// of its size, `~1e-13` for `p ~ 1e-4` and a stiff joint, measured). `None` without one.
///
/// With a loop ([`Plant::has_loop`]) the numerator is the loop's, `|s (s + p)| = t |N|` with
/// `|N| <= sum_p |a_p| p^p` at `|s| = p` ([`Plant::drag_monomials`]):
/// `t = 2 p^2 / sum_p |a_p| p^p`.
fn drag_gain(plant: &Plant) -> Option<f64> {
    if plant.has_loop() {
        return (0..plant.modes()).find(|&i| plant.is_drag(i)).map(|i| {
            let p = plant.two_xi_omega[i];
            let n: f64 = plant
                .drag_monomials(i)
                .iter()
                .map(|(q, a)| a.abs() * p.powf(*q))
                .sum();
            2.0 * p * p / n
        });
    }
    if !plant.complex_path() {
        return None;
    }
    (0..plant.modes()).find(|&i| plant.is_drag(i)).map(|i| {
        let p = plant.two_xi_omega[i];
        2.0 * p * p / (plant.beta[i] * (plant.c.abs() + plant.d.abs() * p.powf(plant.alpha)))
    })
}

/// `|s|` of the lowest free-joint pole of the flexible terms (`omega_i > 0`; both roots of an
/// overdamped pair), infinite without one.
fn lowest_flexible(plant: &Plant) -> f64 {
    (0..plant.modes())
        .filter(|&i| plant.omega2[i] > 0.0)
        .flat_map(|i| {
            if plant.on_cut(i) {
                plant.open_loop_roots(i).iter().map(|r| r.norm()).collect()
            } else {
                vec![plant.omega2[i].sqrt()]
            }
        })
        .fold(f64::INFINITY, f64::min)
}

/// The rigid pair's final scale `r1` (from `|s|^2 ~ beta (|c| + |d| |s|^alpha)`) and the
/// scale `r_a = 1e-3 min(r1, lowest flexible)` at which [`drag_rigid_starts`] starts the pair
/// of a drag term `i` whose pole `-p` lies far below it.
/// With a loop ([`Plant::has_loop`]) `r1` is from `|s|^(2 - p) ~ |a_p|` of the drag term's
/// monomials of power below 2 ([`Plant::drag_monomials`]), as [`loop_rigid_starts`].
fn drag_scales(plant: &Plant, i: usize) -> (f64, f64) {
    let (alpha, beta) = (plant.alpha, plant.beta[i]);
    let r1 = if plant.has_loop() {
        plant
            .drag_monomials(i)
            .iter()
            .filter(|(p, _)| *p < 2.0)
            .map(|(p, a)| a.abs().powf(1.0 / (2.0 - p)))
            .fold(0.0_f64, f64::max)
    } else {
        (beta * plant.c.abs())
            .sqrt()
            .max((beta * plant.d.abs()).powf(1.0 / (2.0 - alpha)))
    };
    (r1, 1e-3 * r1.min(lowest_flexible(plant)))
}

/// Whether the drag term `i` ([`Plant::is_drag`]) is started as a pair: `p <= 1e-3 r_a`
/// ([`drag_scales`]), so that at the pair's start the drag pole has already joined the rigid
/// rotation's (`s^2 + p s + g K beta` with `p |s| <= 1e-3 |s|^2`), and the drag pole has no
/// start of its own on the cut.
fn drag_pair_regime(plant: &Plant, i: usize) -> bool {
    let (_, ra) = drag_scales(plant, i);
    ra.is_finite() && plant.two_xi_omega[i] <= 1e-3 * ra
}

/// The starts of the rigid rotation's paths of an arm with air damping ([`Plant::is_drag`]
/// term `i`, `D = s (s + p)`), on the complex gain path `g(t)` ([`Plant::complex_path`]), in
/// both halves of the strip, at a small gain `t0` where the zeros sit at the scale `r0`:
/// * the drag pole far below the pair ([`drag_pair_regime`]): `r0 = r_a >= 1e3 p`, the two
///   zeros of `s^2 + g(t0) K beta` (`p s` a perturbation of `1e-3`), seeded from the balances
///   `s^2 = -g beta c` and `s^(2 - alpha) = -g beta d`;
/// * otherwise the drag pole has its own start on the cut ([`starts`]) and `r0 = 1e-3 min(r1,
///   lowest)` (`lowest` includes `p`: [`log_frequencies`] holds `ln p`) makes the zero near the
///   origin simple with `s + p ~ p`: seeded from `s p = -g beta c` and
///   `s^(1 - alpha) p = -g beta d`.
///
/// `t0 = r0 (r0 + p) / (beta k0)` (`k0 = |K|` at `r0`, at most `1e-2`); a balance
/// `s^e = -g beta k / q` gives `z = (ln(|g| beta k / q) + i (pi + arg g + 2 pi l)) / e` with
/// `|Im z| < 2 pi`; each is refined by Newton on `phi_t0` and kept if in `|Im z| < 2 pi`, within
/// the rigid reach `sqrt(r0 lowest)` (not the drag pole's or a flexible path) and distinct.
fn drag_rigid_starts(
    plant: &Plant,
    i: usize,
    r1: f64,
    lowest: f64,
) -> Vec<(Option<usize>, f64, Complex64)> {
    use std::f64::consts::PI;
    let (alpha, beta, p) = (plant.alpha, plant.beta[i], plant.two_xi_omega[i]);
    let pair = drag_pair_regime(plant, i);
    let (r0, lowest) = if pair {
        (drag_scales(plant, i).1, lowest_flexible(plant))
    } else {
        (1e-3 * r1.min(lowest), lowest)
    };
    if !(r0 > 0.0 && r0.is_finite()) {
        return Vec::new();
    }
    let k0 = plant.c.abs() + plant.d.abs() * r0.powf(alpha);
    let t0 = (r0 * (r0 + p) / (beta * k0)).min(1e-2);
    let (g0, _) = super::plant::loop_gain_path(t0);
    let mut seeds = Vec::new();
    // s^e = -g beta k / q
    let mut balance = |k: f64, q: f64, e: f64| {
        let r = (g0.norm() * beta * k / q).ln() / e;
        for l in -8..8 {
            let im = (PI + g0.arg() + 2.0 * PI * l as f64) / e;
            if im.abs() < 2.0 * PI {
                seeds.push(Complex64::new(r, im));
            }
        }
    };
    let (q, e) = if pair { (1.0, 2.0) } else { (p, 1.0) };
    if plant.c > 0.0 {
        balance(plant.c, q, e);
    }
    if plant.d > 0.0 && alpha < 1.0 {
        balance(plant.d, q, e - alpha);
    }
    let reach = (r0 * lowest).sqrt();
    refined_distinct(plant, t0, seeds, |im| im.abs() < 2.0 * PI, reach)
        .into_iter()
        .map(|z| (None, t0, z))
        .collect()
}

/// The seeds `z0` of the rigid rotation's paths at the gain `t0`, each refined by Newton's
/// method on `phi_t0` (at most 60 steps, to `1e-13 |z0|`) and kept if `Im z` passes `im_ok`,
/// `Re z <= ln reach` (within the rigid reach: a seed that ends beyond it has wandered onto a
/// flexible path, which has its own start) and it is distinct (`1e-6` relative) from those
/// kept before. Shared by [`starts`], [`drag_rigid_starts`] and [`loop_rigid_starts`].
fn refined_distinct(
    plant: &Plant,
    t0: f64,
    seeds: impl IntoIterator<Item = Complex64>,
    im_ok: impl Fn(f64) -> bool,
    reach: f64,
) -> Vec<Complex64> {
    let mut found: Vec<Complex64> = Vec::new();
    for z0 in seeds {
        if let Some((z, _)) = newton_gain(plant, t0, z0, 60, 1e-13 * z0.norm().max(1.0)) {
            if im_ok(z.im)
                && z.re <= reach.ln()
                && found
                    .iter()
                    .all(|f| (f - z).norm() > 1e-6 * z.norm().max(1.0))
            {
                found.push(z);
            }
        }
    }
    found
}

/// The starts of the rigid mode's paths for a closed loop ([`Plant::has_loop`]), as in
/// [`starts`]: at a small gain `t0` the zeros of `s^2 + g(t0) sum_p a_p s^p`
/// ([`Plant::rigid_monomials`]; `3` of them with an integral gain, the integrator's pole among
/// them; `g` the complex gain path of [`super::plant::loop_gain_path`]), seeded from each
/// balance `s^(2 - p) = -g(t0) a_p`, `z = (ln(|g| |a_p|) + i (arg(-a_p) + arg g + 2 pi l)) /
/// (2 - p)` with `|Im z| < 2 pi` (both halves: the path is not conjugation-symmetric), refined
/// by Newton on `phi_t0`, kept if distinct and within the reach of the rigid scale.
fn loop_rigid_starts(plant: &Plant, logw: &[f64]) -> Vec<(Option<usize>, f64, Complex64)> {
    use std::f64::consts::PI;
    if let Some(i) = (0..plant.modes()).find(|&i| plant.is_drag(i)) {
        return loop_drag_starts(plant, i, logw);
    }
    let mono = plant.rigid_monomials();
    if mono.is_empty() || !plant.omega2.contains(&0.0) {
        return Vec::new();
    }
    // final size of the rigid poles, from |s|^(2 - p) ~ |a_p|
    let r1 = mono
        .iter()
        .map(|(p, a)| a.abs().powf(1.0 / (2.0 - p)))
        .fold(0.0_f64, f64::max);
    let lowest = logw.iter().fold(f64::INFINITY, |a, &l| a.min(l)).exp();
    let r0 = 1e-3 * r1.min(lowest);
    if !(r0 > 0.0 && r0.is_finite()) {
        return Vec::new();
    }
    let k0 = mono
        .iter()
        .map(|(p, a)| a.abs() * r0.powf(*p))
        .fold(0.0_f64, f64::max);
    let t0 = (r0 * r0 / k0).min(1e-2);
    let (g0, _) = super::plant::loop_gain_path(t0);
    let mut seeds = Vec::new();
    for (p, a) in &mono {
        let order = 2.0 - p;
        let r = (g0.norm() * a.abs()).ln() / order;
        let arg0 = if *a > 0.0 { PI } else { 0.0 } + g0.arg();
        for l in 0..8 {
            let im = (arg0 + 2.0 * PI * l as f64) / order;
            if im < 2.0 * PI {
                seeds.push(Complex64::new(r, im));
            }
        }
        // the upper half's other seeds come from the lower half's mirror images in
        // [`homotopy`]; the complex path breaks the symmetry, so seed below as well
        for l in 1..8 {
            let im = (arg0 - 2.0 * PI * l as f64) / order;
            if im > -2.0 * PI {
                seeds.push(Complex64::new(r, im));
            }
        }
    }
    let reach = (r0 * lowest).sqrt();
    refined_distinct(plant, t0, seeds, |im| im.abs() < 2.0 * PI, reach)
        .into_iter()
        .map(|z| (None, t0, z))
        .collect()
}

/// [`loop_rigid_starts`] of an arm with air damping (the drag term `i`, [`Plant::is_drag`],
/// `D = s (s + p)`): the zeros near the origin at a small gain `t0` of
/// `s (s + p) + g(t0) sum_p a_p s^p` ([`Plant::drag_monomials`]), as [`drag_rigid_starts`] for
/// the joint alone, in its two regimes ([`drag_pair_regime`], with the loop's scale
/// [`drag_scales`]): the drag pole far below the rigid scale, `r0 = r_a`, where
/// `s (s + p) ~ s^2` and the balances are `s^(2 - p) = -g a_p`; otherwise the drag pole has
/// its own start on the cut ([`starts`]), `r0 = 1e-3 min(r1, lowest)` (`lowest` includes `p`),
/// where `s (s + p) ~ p s` and the balances are `s^(1 - p) = -g a_p / p` (powers below 1: the
/// zeros that leave the origin; `p s` against a power-1 term has none). `t0 = r0 (r0 + p) / k0`
/// (`k0 = max |a_p| r0^p`, at most `1e-2`); each balance `s^e = w` (also those of two of the
/// loop's monomials) seeds `z = (ln |w| + i (arg w + 2 pi l)) / e`, `|Im z| < 2 pi`, refined and kept
/// as [`refined_distinct`] with the rigid reach `sqrt(r0 lowest)` (so not the drag pole's
/// path nor a flexible one).
fn loop_drag_starts(plant: &Plant, i: usize, logw: &[f64]) -> Vec<(Option<usize>, f64, Complex64)> {
    use std::f64::consts::PI;
    let p = plant.two_xi_omega[i];
    let mono = plant.drag_monomials(i);
    let pair = drag_pair_regime(plant, i);
    let (r1, ra) = drag_scales(plant, i);
    let (r0, lowest) = if pair {
        (ra, lowest_flexible(plant))
    } else {
        let lowest = logw.iter().fold(f64::INFINITY, |a, &l| a.min(l)).exp();
        (1e-3 * r1.min(lowest), lowest)
    };
    if !(r0 > 0.0 && r0.is_finite()) {
        return Vec::new();
    }
    let k0 = mono
        .iter()
        .map(|(q, a)| a.abs() * r0.powf(*q))
        .fold(0.0_f64, f64::max);
    let t0 = (r0 * (r0 + p) / k0).min(1e-2);
    let (g0, _) = super::plant::loop_gain_path(t0);
    let (lead, q) = if pair { (2.0, 1.0) } else { (1.0, p) };
    // every edge of the Newton polygon: the balance of each two of the leading `q s^lead` and
    // the `g a_p s^p` below it, `s^(p1 - p2) = -c2 / c1` (a zero whose two dominant terms are
    // both the loop's, e.g. the integrator's `s ~ -k_i beta / (c beta + a_0)`, which does not
    // scale with `g`: measured, kp = 50 and ki = 0.5 at air damping 20 lost it)
    let mut terms: Vec<(f64, Complex64)> = vec![(lead, Complex64::new(q, 0.0))];
    terms.extend(
        mono.iter()
            .filter(|(pw, _)| *pw < lead)
            .map(|&(pw, a)| (pw, g0 * a)),
    );
    terms.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut seeds = Vec::new();
    for (k, &(p1, c1)) in terms.iter().enumerate() {
        for &(p2, c2) in &terms[k + 1..] {
            let order = p1 - p2;
            let w = -c2 / c1;
            let r = w.norm().ln() / order;
            for l in -8..8 {
                let im = (w.arg() + 2.0 * PI * l as f64) / order;
                if im.abs() < 2.0 * PI {
                    seeds.push(Complex64::new(r, im));
                }
            }
        }
    }
    let reach = (r0 * lowest).sqrt();
    refined_distinct(plant, t0, seeds, |im| im.abs() < 2.0 * PI, reach)
        .into_iter()
        .map(|z| (None, t0, z))
        .collect()
}

/// The zeros of `F(e^z)` with `0 < Im z < pi` (the upper half of the principal sheet) for
/// `alpha < 1`, by tracking every start of [`starts`] along the homotopy `phi_t = 1 + t K G`,
/// `t: 0 -> 1`, polishing at `t = 1` ([`newton_z`]), and keeping the distinct ones inside the
/// strip. `fraction` is the step bound of [`step_cap`]; `until` the deadline.
fn homotopy(
    plant: &Plant,
    fraction: f64,
    until: Option<Instant>,
) -> Result<Vec<Complex64>, PoleError> {
    use std::f64::consts::PI;
    let logw = log_frequencies(plant);
    let mut zs = Vec::new();
    let looped = plant.has_loop() || plant.complex_path();
    let mut all = starts(plant, &logw);
    if looped {
        // the complex gain path: the lower half's free-joint starts too (mirror images of
        // the upper's at t = 0; the rigid starts at g(t0) cover both halves already)
        let lower: Vec<_> = all
            .iter()
            .filter(|s| s.1 == 0.0)
            .map(|&(o, t0, z)| (o, t0, z.conj()))
            .collect();
        all.extend(lower);
    }
    for (own, t0, z0) in all {
        if looped {
            match track(plant, &logw, own, t0, z0, fraction, until)? {
                Ok(z) if z.im.abs() < PI => zs.push(loop_polish(plant, z)?),
                Ok(z) if z.im.abs() < PI + 1e-13 => {
                    return Err(PoleError::Unverified {
                        pole: z.exp(),
                        check: "it lies on the branch cut (negative real axis) to rounding".into(),
                    })
                }
                Ok(_) => {}
                Err(t) if z0.im.abs() <= PI => {
                    return Err(PoleError::TrackingFailed {
                        seed: z0.exp(),
                        gain: t,
                    })
                }
                Err(_) => {}
            }
            continue;
        }
        match track(plant, &logw, own, t0, z0, fraction, until)? {
            Ok(z) => {
                if z.im > 0.0 && z.im < PI {
                    zs.push(newton_z(plant, z)?);
                } else if z.im.abs() < PI + 1e-13 {
                    // a zero within rounding of the cut cannot be placed on a sheet (Newton
                    // leaves z with an error ~1e-15 |z|; paths of overdamped
                    // timoshenko-kv modes end 1e-12 to 1e-10 past the cut, on the next sheet)
                    return Err(PoleError::Unverified {
                        pole: z.exp(),
                        check: "it lies on the branch cut (negative real axis) to rounding".into(),
                    });
                }
            }
            // a path that starts inside the principal strip or on the cut (an overdamped
            // timoshenko-kv pair) must arrive; one from the next sheet that cannot be followed
            // is counted by the argument principle if it mattered
            Err(t) if z0.im <= PI => {
                return Err(PoleError::TrackingFailed {
                    seed: z0.exp(),
                    gain: t,
                })
            }
            Err(_) => {}
        }
    }
    let zs: Vec<Complex64> = zs
        .into_iter()
        .filter(|z| (z.im > 0.0 || looped) && z.im.abs() < PI)
        .collect();
    dedupe_check(zs)
}

/// Number of zeros of `F(e^z)` in the rectangle `ln eps < Re z < ln R`, `|Im z| < pi` (the
/// keyhole domain of the cut `s` plane: the circle `|s| = R`, both banks of the cut, and the
/// circle `|s| = eps` around the branch point), by the argument principle: the change of
/// `arg F = arg phi + sum_i arg D_i` (times `arg s^{-alpha}` for a free joint spring, `c = 0`,
/// where `F = s^alpha (s^{2 - alpha} P~ + d Q)` vanishes at the branch point) around the
/// boundary.
///
/// Each factor is tracked separately on pieces bisected until its argument changes by less
/// than `pi/4` over the piece *and* over both halves of it: a factor that winds once more
/// between two samples would have to turn by `2 pi` while showing less than `pi/4` at three
/// equally spaced points. That holds for a zero at a distance from the contour comparable to
/// the piece, not for one much closer: the zeros next to the cut (overdamped timoshenko-kv
/// terms, `1e-9` of `|s|` from it) turn their factor by `~pi` over a length `~1e-9`, and two of
/// them between samples cancel or add to `2 pi` unseen; the banks are therefore also sampled at
/// the breakpoints of those zeros ([`bank_breakpoints`]). The count is accepted only if the total is within `0.05` of an
/// integer (the rounding of the summed arguments is ~`1e-12` per piece); otherwise the
/// contour passes a zero too closely and the count is refused, never rounded.
///
/// `R` ([`Plant::outer_radius`]) is beyond which `|K G| < 1/2`, so no zero lies outside.
/// `eps` must leave no zero inside `|s| <= eps` on the sheet. With a rigid mode (`beta_0` the
/// sum of the rigid `beta`), `c > 0` and `d >= 0` this is proved without `d` or `alpha`
/// entering `eps` (the earlier bound `eps^alpha <= 0.01 c / d` underflowed below alpha ~ 0.012):
/// for `|arg s| <= pi`, `K = c + d s^alpha` has `|arg(d s^alpha)| <= alpha pi`, so
/// `|K| >= c_eff = c` (`alpha <= 1/2`) or `c sin(alpha pi)`; for `eps <= omega_min / 5` every
/// flexible `|D_j| >= omega_j^2 (1 - 1/25 - 2/5) >= omega_j^2 / 2`, so
/// `|G_flex| <= 2 S`, `S = sum beta_j / omega_j^2`; then
/// `|s^2 phi| = |s^2 + K (beta_0 + s^2 G_flex)| >= |K| (beta_0 - 2 eps^2 S) - eps^2 > 0` once
/// `eps^2 <= 0.01 min(c_eff beta_0, beta_0 / S)` (`>= 0.97 c_eff beta_0`), and `F(0) = c Q(0) != 0`.
/// Otherwise `eps` is small enough that `F` stays within `|F(0)|/2` of its value at the
/// origin: with a spring `F(0) = c Q(0)` and the deviations `d eps^alpha Q` and `eps^2 P~` are
/// bounded by `eps^alpha <= 0.01 c / d` and `eps^2 <= 0.01 c / sum beta`; without one the rigid
/// pair sits at `|s| ~ (d beta_0)^{1/(2 - alpha)}` and `eps` is a hundredth of that.
pub fn count_zeros(plant: &Plant) -> Result<usize, PoleError> {
    count_zeros_until(plant, None)
}

/// [`count_zeros`], given up with [`PoleError::Cancelled`] once `until` has passed.
pub fn count_zeros_until(plant: &Plant, until: Option<Instant>) -> Result<usize, PoleError> {
    use std::f64::consts::PI;
    let big = plant.outer_radius();
    let alpha = plant.alpha;
    let rigid: f64 = (0..plant.modes())
        .filter(|&i| plant.omega2[i] == 0.0)
        .map(|i| plant.beta[i])
        .sum();
    let free_spring = plant.c == 0.0 && rigid > 0.0;
    let mut eps: f64 = 1e-6;
    if plant.has_loop() {
        eps = loop_inner_radius(plant)?;
    } else if rigid > 0.0 && plant.c > 0.0 && plant.d >= 0.0 {
        // zero-free disk around the branch point, independent of d and alpha's smallness
        let flex = (0..plant.modes()).filter(|&i| plant.omega2[i] > 0.0);
        let w_min = flex
            .clone()
            .fold(f64::INFINITY, |a, i| a.min(plant.omega2[i].sqrt()));
        // a heavily damped term (timoshenko-kv, 2 xi omega > omega): also eps <= 0.4 omega^2 /
        // (2 xi omega), so that 2 xi omega eps <= 0.4 omega^2 as for xi < 1 (never binding
        // there: 0.2 omega / xi > 0.2 omega)
        let damped = flex
            .clone()
            .filter(|&i| plant.two_xi_omega[i] > 0.0)
            .fold(f64::INFINITY, |a, i| {
                a.min(0.4 * plant.omega2[i] / plant.two_xi_omega[i])
            });
        // |beta_j + eta_j s| <= |beta_j| + |eta_j| eps, eps <= 1e-6
        let s_flex: f64 = flex
            .map(|i| (plant.beta[i].abs() + 1e-6 * plant.rate(i).abs()) / plant.omega2[i])
            .sum();
        eps = eps.min(damped);
        let c_eff = if alpha <= 0.5 {
            plant.c
        } else {
            plant.c * (PI * alpha).sin()
        };
        eps = eps
            .min(0.2 * w_min)
            .min((0.01 * (c_eff * rigid).min(rigid / s_flex)).sqrt());
    } else {
        if plant.d != 0.0 && plant.c != 0.0 {
            eps = eps.min((0.01 * (plant.c / plant.d).abs()).powf(1.0 / alpha));
        }
        let beta_sum: f64 = plant.beta.iter().sum();
        if plant.c != 0.0 && beta_sum > 0.0 {
            eps = eps.min((0.01 * plant.c.abs() / beta_sum).sqrt());
        }
        if free_spring && plant.d != 0.0 {
            eps = eps.min(0.01 * (plant.d.abs() * rigid).powf(1.0 / (2.0 - alpha)));
        }
    }
    // (a loop's drag term is bounded by [`loop_inner_radius`])
    if let Some(i) = (0..plant.modes()).find(|&i| plant.is_drag(i) && !plant.has_loop()) {
        eps = drag_inner_radius(plant, i, eps);
    }
    let eps = eps.max(1e-300);
    let (x0, x1) = (eps.ln(), big.ln());
    let corners = [
        Complex64::new(x0, -PI),
        Complex64::new(x1, -PI),
        Complex64::new(x1, PI),
        Complex64::new(x0, PI),
    ];
    let factors = |z: Complex64| -> Vec<Complex64> {
        let mut v = Vec::with_capacity(plant.modes() + 2);
        plant.factors_z(z, &mut v);
        if free_spring {
            v.push((-alpha * z).exp());
        }
        v
    };
    // the banks (sides 0 and 2) are sampled at the uniform points and at the breakpoints of
    // the zeros next to the cut ([`bank_breakpoints`]), the other sides uniformly
    let extra = bank_breakpoints(plant, x0, x1);
    let mut total = 0.0;
    for side in 0..4 {
        let (a, b) = (corners[side], corners[(side + 1) % 4]);
        let pieces = 512;
        let mut ts: Vec<f64> = (1..=pieces).map(|p| p as f64 / pieces as f64).collect();
        if side == 0 || side == 2 {
            ts.extend(extra.iter().map(|x| (x - a.re) / (b.re - a.re)));
            ts.retain(|t| *t > 0.0 && *t <= 1.0);
            ts.sort_by(f64::total_cmp);
            ts.dedup();
        }
        let mut za = a;
        let mut fa = factors(za);
        for t in ts {
            let zb = if t == 1.0 { b } else { a + (b - a) * t };
            let fb = factors(zb);
            total += winding_piece(&factors, za, zb, &fa, &fb, 0, until)?;
            (za, fa) = (zb, fb);
        }
    }
    let n = total / (2.0 * PI);
    let rounded = n.round();
    if (n - rounded).abs() > 0.05 || rounded < 0.0 {
        return Err(PoleError::RootFinding(format!(
            "the argument principle gave a non-integer count {n} (the contour passes a zero \
             too closely)"
        )));
    }
    Ok(rounded as usize)
}

/// The inner radius of [`count_zeros`] with air damping: the drag term `i` ([`Plant::is_drag`],
/// `(beta_0 + eta_0 s) / (s (s + p))`) replaces `s^2` by `s (s + p)`, so the bounds of the
/// rigid mode are taken with `|s (s + p)| <= m = eps (eps + p)`, and `eps` (from `eps0`) is
/// halved until they hold. With `eps <= omega_min / 5` and `<= 0.4 omega_j^2 / (2 xi_j omega_j)`
/// every flexible `|D_j| >= omega_j^2 / 2`, so `|G_flex| <= 2 S`,
/// `S = sum_j (|beta_j| + eps |eta_j|) / omega_j^2`, and
/// `s (s + p) phi = s (s + p) + K (beta_0 + eta_0 s) + s (s + p) K G_flex`:
/// * `c > 0`: `|.| >= |K| (beta_0 - |eta_0| eps - 2 S m) - m > 0` once
///   `|eta_0| eps <= 0.01 beta_0` and `m <= 0.01 min(c_eff beta_0, beta_0 / S)` (`|K| >= c_eff`,
///   [`count_zeros`]): `>= 0.96 c_eff beta_0`.
/// * `c = 0` (the free rotation's zero `s^alpha` is divided out): with `eps <= p / 10`,
///   `X = s^(1 - alpha) (s + p)` has `|arg X| <= theta = (1 - alpha) pi + asin(eps / p)`, so
///   `|d beta_0 + X| >= d beta_0 c_theta` (the distance of `-d beta_0` from the sector:
///   `c_theta = 1` for `theta <= pi/2`, else `sin theta`), and `|X + d (beta_0 + eta_0 s) +
///   s (s + p) d G_flex| >= d (c_theta beta_0 - |eta_0| eps - 2 S m) > 0` once
///   `|eta_0| eps` and `S m` are at most `0.01 c_theta beta_0`.
fn drag_inner_radius(plant: &Plant, i: usize, eps0: f64) -> f64 {
    use std::f64::consts::PI;
    let (alpha, beta, p, eta) = (
        plant.alpha,
        plant.beta[i],
        plant.two_xi_omega[i],
        plant.rate(i).abs(),
    );
    let flex: Vec<usize> = (0..plant.modes())
        .filter(|&j| plant.omega2[j] > 0.0)
        .collect();
    let mut eps = eps0;
    for &j in &flex {
        eps = eps.min(0.2 * plant.omega2[j].sqrt());
        if plant.two_xi_omega[j] > 0.0 {
            eps = eps.min(0.4 * plant.omega2[j] / plant.two_xi_omega[j]);
        }
    }
    let c_eff = if alpha <= 0.5 {
        plant.c
    } else {
        plant.c * (PI * alpha).sin()
    };
    eps = eps.min(0.1 * p);
    for _ in 0..2000 {
        let m = eps * (eps + p);
        let s_flex: f64 = flex
            .iter()
            .map(|&j| (plant.beta[j].abs() + eps * plant.rate(j).abs()) / plant.omega2[j])
            .sum();
        let ok = if plant.c > 0.0 {
            eta * eps <= 0.01 * beta && m * s_flex <= 0.01 * beta && m <= 0.01 * c_eff * beta
        } else {
            // X = s^(1 - alpha) (s + p) has |arg X| <= theta = (1 - alpha) pi + asin(eps / p),
            // so |d beta_0 + X| >= d beta_0 c_theta, c_theta = 1 (theta <= pi/2) or sin theta
            let theta = (1.0 - alpha) * PI + (eps / p).asin();
            let c_theta = if theta <= 0.5 * PI { 1.0 } else { theta.sin() };
            eta * eps <= 0.01 * c_theta * beta && m * s_flex <= 0.01 * c_theta * beta
        };
        if ok || eps < 1e-300 {
            break;
        }
        eps *= 0.5;
    }
    eps
}

/// Relative distance from the cut (`|Im z| - pi`) within which a zero of `F` next to an
/// open-loop pole on the cut ([`Plant::on_cut`]) is resolved by breakpoints on the banks
/// ([`bank_breakpoints`]); farther zeros are resolved by the bisection of [`winding_piece`]
/// (the arg of the factor turns by at most `pi/4` over a piece of length `~delta`).
const BANK_FEATURE: f64 = 1e-3;

/// The points `Re z` on the banks `Im z = +-pi` at which the argument principle must sample
/// `F` so that no zero close to the cut is missed or counted twice. A zero at `z_*` with
/// `delta = ||Im z_*| - pi|` small turns the arg of its factor by nearly `pi` over a length
/// `~delta` of the bank around `Re z_*`; two such zeros between two samples (one inside, one
/// outside the strip, or two on one side, arg change `~0` or `~2 pi`) are invisible to the
/// three-point test of [`winding_piece`]. Measured: 20 modes of the shipped timoshenko-kv arm,
/// `c = 2, d = 0.5, alpha = 0.7904`, counted 32 with the 30 zeros that the homotopy and
/// the split contours (`[ln eps, 12] + [12, ln R]`) agree on; five zeros 1e-9 to 5e-8 outside
/// the cut near `|s| = 1.1e4`.
///
/// The zeros next to the cut are those of the overdamped terms: each real root `lambda` of an
/// on-cut `D_i` is moved by the joint to `lambda - K(lambda) r + O(r^2)` (`r` the residue, tiny
/// for the Kelvin-Voigt cluster). Newton's method in `z` on the regular form `psi_i` from
/// `ln |lambda| + i pi` finds it on either side of the bank; around each zero with
/// `delta < BANK_FEATURE` the banks get the points `Re z_* +- delta 2^k / 4`, `k = 0, 1, ...`
/// up to `BANK_FEATURE`, so that its factor turns by at most `atan(1/4)` between samples near it
/// and by a geometrically bounded amount farther out. A start whose Newton iteration does not
/// converge gets the points at `ln |lambda|` with `delta = 1e-13` (the resolution of `Im z`
/// near `pi` is `4.4e-16`). O(N) starts of O(N) evaluations, and `O(log(1 / delta))` points each.
fn bank_breakpoints(plant: &Plant, x0: f64, x1: f64) -> Vec<f64> {
    use std::f64::consts::PI;
    let mut out = Vec::new();
    for i in 0..plant.modes() {
        for r in plant.cut_roots(i) {
            let start = Complex64::new(r.norm().ln(), PI);
            let mut z = start;
            let mut converged = false;
            for _ in 0..30 {
                let (s, e) = plant.eval_z(z, Some(i));
                let step = e.psi / (s * e.dpsi_ds);
                if !(step.re.is_finite() && step.im.is_finite()) || step.norm() > 0.1 {
                    break;
                }
                z -= step;
                if step.norm() <= 1e-15 * z.norm().max(1.0) {
                    converged = true;
                    break;
                }
            }
            let (x, delta) = if converged {
                (z.re, (z.im.abs() - PI).abs())
            } else {
                (start.re, 0.0)
            };
            if delta >= BANK_FEATURE {
                continue;
            }
            let mut h = delta.max(1e-13) / 4.0;
            out.push(x);
            while h < BANK_FEATURE {
                out.push(x - h);
                out.push(x + h);
                h *= 2.0;
            }
        }
    }
    out.retain(|x| *x > x0 && *x < x1);
    out
}

/// The inner radius of the argument principle's contour for a closed loop
/// ([`Plant::has_loop`]): an `eps` with no zero of `F` in `0 < |s| <= eps`. With a rigid mode,
/// `s^2 phi = s^2 + sum_p a_p s^p + s^2 sum_flex N_j / D_j` ([`Plant::rigid_monomials`],
/// `N_j = K_L (beta_j + eta_j s) + a_j + g_j s`, `eta_j` the rate of a timoshenko-kv term). For `eps <= omega_min / 5` (and `<= 0.4 omega_j^2 /
/// (2 xi_j omega_j)`) every flexible `|D_j| >= omega_j^2 / 2` ([`count_zeros`]), so with the
/// lowest power `p*` and its coefficient `A`, every other term is bounded by a power of `|s|`
/// above `p*` (the flexible ones by `2 |s|^2 sum_j |N_j|_max / omega_j^2`, at least `|s|^1`):
/// their sum over `A |s|^p*` grows with `|s|`, and where it is below `1/2` at `|s| = eps`,
/// `s^2 phi` has no zero on the whole punctured disk. `eps` is halved from
/// `min(1e-6, ...)` until it is. Without a rigid mode (no integral gain, [`Plant::with_loop`])
/// `phi(0) = 1 + sum_j (c beta_j + a_j) / omega_j^2` bounds the same way (`p* = 0`).
///
/// # Errors
/// [`PoleError::RootFinding`] if no such `eps` above `1e-300` exists (`phi(0) = 0`).
fn loop_inner_radius(plant: &Plant) -> Result<f64, PoleError> {
    let fb = &plant.feedback;
    let flex: Vec<usize> = (0..plant.modes())
        .filter(|&i| plant.omega2[i] > 0.0)
        .collect();
    let mut eps: f64 = 1e-6;
    for &i in &flex {
        eps = eps.min(0.2 * plant.omega2[i].sqrt());
        if plant.two_xi_omega[i] > 0.0 {
            eps = eps.min(0.4 * plant.omega2[i] / plant.two_xi_omega[i]);
        }
    }
    // the bound of s^2 sum_flex N_j / D_j at |s| = r: 2 r^2 sum_j |N_j|max / omega_j^2
    let flex_bound = |r: f64| -> f64 {
        let k = plant.c.abs()
            + plant.d.abs() * r.powf(plant.alpha)
            + fb.rate.abs() * r
            + fb.integral.abs() / r;
        let sum: f64 = flex
            .iter()
            .map(|&i| {
                ((plant.beta[i].abs() + plant.rate(i).abs() * r) * k
                    + fb.a(i).abs()
                    + fb.g(i).abs() * r)
                    / plant.omega2[i]
            })
            .sum();
        2.0 * r * r * sum
    };
    let rigid = plant.omega2.contains(&0.0);
    let drag = (0..plant.modes()).find(|&i| plant.is_drag(i));
    let mut mono = if let Some(i) = drag {
        // s (s + p) phi: the drag term's monomials with p s and s^2 merged in by power
        let mut m = plant.drag_monomials(i);
        for (pw, a) in [(1.0, plant.two_xi_omega[i]), (2.0, 1.0)] {
            match m.iter_mut().find(|(q, _)| *q == pw) {
                Some(t) => t.1 += a,
                None => m.push((pw, a)),
            }
        }
        m.retain(|(_, a)| *a != 0.0);
        m
    } else if rigid {
        plant.rigid_monomials()
    } else {
        Vec::new()
    };
    if rigid && drag.is_none() {
        mono.push((2.0, 1.0));
    }
    mono.sort_by(|a, b| a.0.total_cmp(&b.0));
    // the flexible terms times s (s + p) rather than s^2: (r + p) / r times the bound
    let drag_p = drag.map_or(0.0, |i| plant.two_xi_omega[i]);
    for _ in 0..1000 {
        let ok = if rigid {
            let (p0, a0) = mono[0];
            let others: f64 = mono[1..]
                .iter()
                .map(|(p, a)| a.abs() * eps.powf(*p))
                .sum::<f64>()
                + if drag.is_some() {
                    flex_bound(eps) * (eps + drag_p) / eps
                } else {
                    flex_bound(eps)
                };
            others <= 0.5 * a0.abs() * eps.powf(p0)
        } else {
            let phi0: f64 = 1.0
                + flex
                    .iter()
                    .map(|&i| (plant.c * plant.beta[i] + fb.a(i)) / plant.omega2[i])
                    .sum::<f64>();
            // |phi(s) - phi(0)| <= sum_j |N_j / D_j - N_j(0) / omega_j^2|
            //   <= sum_j 2 |N_j - N_j(0)| / omega_j^2 + 2 |N_j(0)| |s^2 + 2 xi omega s| / omega_j^4
            let dev: f64 = flex
                .iter()
                .map(|&i| {
                    let w2 = plant.omega2[i];
                    let n0 = (plant.c * plant.beta[i] + fb.a(i)).abs();
                    let dn = plant.beta[i].abs()
                        * (plant.d.abs() * eps.powf(plant.alpha) + fb.rate.abs() * eps)
                        + fb.g(i).abs() * eps
                        + plant.rate(i).abs()
                            * eps
                            * (plant.c.abs()
                                + plant.d.abs() * eps.powf(plant.alpha)
                                + fb.rate.abs() * eps);
                    2.0 * dn / w2 + 2.0 * n0 * (eps * eps + plant.two_xi_omega[i] * eps) / (w2 * w2)
                })
                .sum();
            dev <= 0.5 * phi0.abs()
        };
        if ok {
            return Ok(eps);
        }
        eps *= 0.5;
        if eps < 1e-300 {
            break;
        }
    }
    Err(PoleError::RootFinding(
        "the argument principle: the closed loop has a zero of its characteristic function at \
         the origin (no zero-free inner radius)"
            .into(),
    ))
}

/// The change of `arg` of each factor from `za` to `zb` (values `fa`, `fb`), summed; bisected
/// until every factor turns by less than `pi/4` over the piece and over both its halves.
fn winding_piece(
    factors: &dyn Fn(Complex64) -> Vec<Complex64>,
    za: Complex64,
    zb: Complex64,
    fa: &[Complex64],
    fb: &[Complex64],
    depth: u32,
    until: Option<Instant>,
) -> Result<f64, PoleError> {
    check_time(until)?;
    let mid = 0.5 * (za + zb);
    let fm = factors(mid);
    let small = |d: f64| d.is_finite() && d.abs() < std::f64::consts::FRAC_PI_4;
    let mut sum = 0.0;
    let mut fine = true;
    // with |d1|, |d2| < pi/4 the turn over the piece, arg(y / x), is d1 + d2 itself (no
    // wrap: |d1 + d2| < pi/2), so its test needs no third arg
    for ((x, y), w) in fa.iter().zip(fb).zip(&fm) {
        let (d1, d2) = ((w / x).arg(), (y / w).arg());
        if !(small(d1) && small(d2) && small(d1 + d2)) {
            fine = false;
            break;
        }
        sum += d1 + d2;
    }
    if fine {
        return Ok(sum);
    }
    if depth > 48 {
        return Err(PoleError::RootFinding(format!(
            "argument principle: a zero lies on the contour near s = {}",
            mid.exp()
        )));
    }
    Ok(winding_piece(factors, za, mid, fa, &fm, depth + 1, until)?
        + winding_piece(factors, mid, zb, &fm, fb, depth + 1, until)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::eb_fractional::{Derivative, EbFractionalModel, FractionalJoint};

    #[test]
    fn contour_factors_are_those_of_the_full_evaluation() {
        // factors_z (the argument principle's lean evaluation) against eval_z: the same
        // operations, so the same bits, on and off the cut and on both sides of a mode
        let m = EbFractionalModel {
            omega: vec![0.0, 52.0, 310.0],
            damping_ratio: vec![0.0, 0.01, 0.02],
            root_slope: vec![1.0, 3.1, 5.2],
            tip_displacement: vec![0.96, -0.5, 0.45],
            modal_mass: 0.2,
            length: 0.96,
            joint: FractionalJoint {
                stiffness: 7.0,
                damping: 0.3,
                order: 0.0699,
            },
            derivative: Derivative::Caputo,
        };
        for order in [0.0699, 0.5, 1.0] {
            let mut m = m.clone();
            m.joint.order = order;
            let plant = Plant::new(&m).unwrap();
            for z in [
                Complex64::new(-3.0, 0.0),
                Complex64::new(3.95, 1.5),
                Complex64::new(5.7, -std::f64::consts::PI),
                Complex64::new(8.0, 3.0),
            ] {
                let mut v = Vec::new();
                plant.factors_z(z, &mut v);
                let (s, e) = plant.eval_z(z, None);
                assert_eq!(v.len(), 4);
                for (i, d) in v.iter().take(3).enumerate() {
                    assert_eq!(*d, plant.den(i, s));
                }
                assert_eq!(v[3], e.psi, "order {order}, z = {z}");
            }
        }
    }

    #[test]
    fn argument_principle_counts_the_rigid_mode_pair() {
        // Rigid mode only, J s^2 + d s^alpha + c = 0: for small d two complex conjugate roots
        // near +-i sqrt(c/J) = +-2i on the principal sheet, and no others (in mu = s^{1/2} the
        // quartic J mu^4 + d mu + c has its other two roots at |arg mu| > pi/2).
        let m = EbFractionalModel {
            omega: vec![0.0],
            damping_ratio: vec![0.0],
            root_slope: vec![1.0],
            tip_displacement: vec![1.0],
            modal_mass: 0.5,
            length: 1.0,
            joint: FractionalJoint {
                stiffness: 2.0,
                damping: 0.1,
                order: 0.5,
            },
            derivative: Derivative::Caputo,
        };
        let plant = Plant::new(&m).unwrap();
        assert_eq!(count_zeros(&plant).unwrap(), 2);
        let poles = all_poles(&plant).unwrap();
        assert_eq!(poles.len(), 2);
        for p in poles {
            // 0.5 s^2 + 0.1 s^{1/2} + 2 = 0, terms of size ~2: residual at round-off
            let f = 0.5 * p.s * p.s + 0.1 * p.s.sqrt() + 2.0;
            assert!(f.norm() < 1e-14, "{}", f.norm());
            assert!((p.s.norm() - 2.0).abs() < 0.1);
        }
    }
}
