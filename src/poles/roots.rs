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
//! * `alpha = 1`: the companion roots of the degree-`2N` polynomial in `s` (all of them are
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

use num_complex::Complex64;

use super::plant::{Eval, Plant};
use super::poly::{characteristic_polynomial, roots};
use super::PoleError;

/// Largest denominator `m` of `alpha = k/m` solved with the companion matrix directly (its
/// size is `2 m N`).
pub(crate) const MAX_COMPANION_DENOMINATOR: u32 = 20;

/// Relative residual `|psi| / scale` accepted for a refined pole.
const RESIDUAL_TOL: f64 = 1e-11;

/// A refined pole.
#[derive(Clone, Copy, Debug)]
pub struct Root {
    /// `s`, 1/s.
    pub s: Complex64,
    /// `z = ln s` on the principal sheet (`alpha < 1`), or `Log s` (`alpha = 1`).
    pub z: Complex64,
}

/// `alpha = k/m` with `m <= max_den`, lowest terms (same rule as
/// `EbFractionalModel::commensurate_order`).
pub(crate) fn commensurate(alpha: f64, max_den: u32) -> Option<(u32, u32)> {
    (1..=max_den).find_map(|m| {
        let k = (alpha * m as f64).round();
        ((alpha * m as f64 - k).abs() < 1e-12 && k >= 1.0).then_some((k as u32, m))
    })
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

fn check(_plant: &Plant, s: Complex64, e: Eval, seed: Complex64) -> Result<Complex64, PoleError> {
    if e.psi.norm() <= RESIDUAL_TOL * e.scale {
        Ok(s)
    } else {
        Err(PoleError::NewtonFailed { seed })
    }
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

/// All poles (both half planes) of the closed loop on the principal sheet.
pub fn all_poles(plant: &Plant) -> Result<Vec<Root>, PoleError> {
    let alpha = plant.alpha;
    if alpha == 1.0 {
        let f = characteristic_polynomial(plant, 1, 1);
        if f[0] == 0.0 {
            return Err(PoleError::PoleAtOrigin);
        }
        let mut out = Vec::new();
        for s0 in roots(&f) {
            // a real seed stays on the real axis (real polynomial, real Newton step)
            out.push(newton_s(plant, s0)?);
        }
        let zs = dedupe_check(out.iter().map(|s| s.ln()).collect())?;
        return Ok(zs.into_iter().map(|z| Root { s: z.exp(), z }).collect());
    }
    let zs = if let Some((k, m)) = commensurate(alpha, MAX_COMPANION_DENOMINATOR) {
        let f = characteristic_polynomial(plant, k as usize, m as usize);
        if f[0] == 0.0 {
            return Err(PoleError::PoleAtOrigin);
        }
        let mf = m as f64;
        let mut zs = Vec::new();
        for mu in roots(&f) {
            let z0 = mf * mu.ln();
            if z0.im.abs() < std::f64::consts::PI * 1.25 {
                let z = newton_z(plant, z0)?;
                if z.im.abs() < std::f64::consts::PI {
                    zs.push(z);
                }
            }
        }
        dedupe_check(zs)?
    } else {
        continuation(plant)?
    };
    let counted = count_zeros(plant)?;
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

/// Continuation in `alpha` from the nearest `k0/m0` with `m0 <= 12`: seeds are all roots with
/// `|Im z| < 3 pi` there (the companion roots and their copies shifted by the period
/// `2 pi m0 i` of `F(e^z)` at `alpha0 = k0/m0`).
fn continuation(plant: &Plant) -> Result<Vec<Complex64>, PoleError> {
    use std::f64::consts::PI;
    let alpha = plant.alpha;
    let (mut k0, mut m0) = (1u32, 1u32);
    for m in 1..=12u32 {
        let k = ((alpha * m as f64).round() as u32).clamp(1, m);
        if (k as f64 / m as f64 - alpha).abs() < (k0 as f64 / m0 as f64 - alpha).abs() {
            (k0, m0) = (k, m);
        }
    }
    let alpha0 = k0 as f64 / m0 as f64;
    let mut start = plant.clone();
    start.alpha = alpha0;
    let f = characteristic_polynomial(&start, k0 as usize, m0 as usize);
    if f[0] == 0.0 {
        return Err(PoleError::PoleAtOrigin);
    }
    let period = 2.0 * PI * m0 as f64;
    let mut zs = Vec::new();
    for mu in roots(&f) {
        let z0 = m0 as f64 * mu.ln();
        for l in -2..=2 {
            let z = z0 + Complex64::new(0.0, period * l as f64);
            if z.im.abs() < 3.0 * PI {
                zs.push(z);
            }
        }
    }
    // Seeds off the principal strip that Newton cannot refine are dropped: if one of them was
    // needed, the argument-principle count below catches it.
    let mut refined = Vec::new();
    for z in zs {
        match newton_z(&start, z) {
            Ok(r) => refined.push(r),
            Err(e) if z.im.abs() < 1.25 * PI => return Err(e),
            Err(_) => {}
        }
    }
    let mut zs = dedupe_check(refined)?;
    // march alpha0 -> alpha, halving the step when Newton fails or roots merge
    let mut a = alpha0;
    let mut h = (alpha - alpha0).signum() * 0.002_f64.min((alpha - alpha0).abs());
    let mut stage = plant.clone();
    while (alpha - a).abs() > 0.0 {
        let next = if (alpha - a).abs() <= h.abs() {
            alpha
        } else {
            a + h
        };
        stage.alpha = next;
        let trial: Result<Vec<_>, _> = zs
            .iter()
            .filter_map(|&z| match newton_z(&stage, z) {
                Err(_) if z.im.abs() > 1.5 * PI => None,
                r => Some(r),
            })
            .collect();
        match trial.and_then(dedupe_check) {
            Ok(v) => {
                zs = v;
                a = next;
                h *= 1.5;
            }
            Err(e) => {
                h *= 0.5;
                if h.abs() < 1e-9 {
                    return Err(e);
                }
            }
        }
        // drop roots that went far from the principal strip
        zs.retain(|z| z.im.abs() < 3.0 * PI);
    }
    zs.retain(|z| z.im.abs() < PI);
    Ok(zs)
}

/// Number of zeros of `F(e^z)` in the rectangle `ln eps < Re z < ln R`, `|Im z| < pi` (the
/// keyhole domain of the cut `s` plane), by the argument principle: the change of
/// `arg F = arg phi + sum_i arg D_i` around the boundary, each factor tracked separately with
/// steps bisected until its argument changes by less than `pi/4`.
pub(crate) fn count_zeros(plant: &Plant) -> Result<usize, PoleError> {
    use std::f64::consts::PI;
    let big = plant.outer_radius();
    // |F(s) - F(0)| <= |F(0)|/2 for |s| <= eps: F(0) = c Q(0) with a rigid mode; the deviations are
    // d eps^alpha Q and eps^2 P~ (P~ = P/s^2), bounded by taking eps small against c/d and c.
    let mut eps: f64 = 1e-6;
    if plant.d != 0.0 && plant.c != 0.0 {
        eps = eps.min((0.01 * (plant.c / plant.d).abs()).powf(1.0 / plant.alpha));
    }
    let beta_sum: f64 = plant.beta.iter().sum();
    if plant.c != 0.0 && beta_sum > 0.0 {
        eps = eps.min((0.01 * plant.c.abs() / beta_sum).sqrt());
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
        let (s, e) = plant.eval_z(z, None);
        let mut v: Vec<Complex64> = (0..plant.modes()).map(|i| plant.den(i, s)).collect();
        v.push(e.psi);
        v
    };
    let mut total = 0.0;
    for side in 0..4 {
        let (a, b) = (corners[side], corners[(side + 1) % 4]);
        let pieces = 512;
        for p in 0..pieces {
            let za = a + (b - a) * (p as f64 / pieces as f64);
            let zb = a + (b - a) * ((p + 1) as f64 / pieces as f64);
            total += winding_piece(&factors, za, zb, 0)?;
        }
    }
    let n = total / (2.0 * PI);
    let rounded = n.round();
    if (n - rounded).abs() > 0.05 || rounded < 0.0 {
        return Err(PoleError::RootFinding(format!(
            "argument principle gave a non-integer count {n}"
        )));
    }
    Ok(rounded as usize)
}

fn winding_piece(
    factors: &dyn Fn(Complex64) -> Vec<Complex64>,
    za: Complex64,
    zb: Complex64,
    depth: u32,
) -> Result<f64, PoleError> {
    let (fa, fb) = (factors(za), factors(zb));
    let mut sum = 0.0;
    let mut fine = true;
    for (x, y) in fa.iter().zip(&fb) {
        let d = (y / x).arg();
        if !d.is_finite() || d.abs() > std::f64::consts::FRAC_PI_4 {
            fine = false;
            break;
        }
        sum += d;
    }
    if fine {
        return Ok(sum);
    }
    if depth > 40 {
        return Err(PoleError::RootFinding(
            "argument principle: a zero lies on the contour".into(),
        ));
    }
    let mid = 0.5 * (za + zb);
    Ok(winding_piece(factors, za, mid, depth + 1)? + winding_piece(factors, mid, zb, depth + 1)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::eb_fractional::{Derivative, EbFractionalModel, FractionalJoint};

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
