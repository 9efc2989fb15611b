//! An integer-order approximation of the fractional joint (`flexlink statespace --approximate`,
//! issue 12 item 6): `s^alpha` replaced by Oustaloup's recursive filter over a band
//! `[w_b, w_h]` (Oustaloup, Levron, Mathieu and Nanot 2000, "Frequency-band complex
//! noninteger differentiator: characterization and synthesis", IEEE TCS-I 47(1), eq. 10-12),
//! so that the arm becomes an ordinary ODE `dx/dt = A x + B tau` for control tools.
//!
//! **The filter** of order `N` (`N` pole-zero pairs, `N` states):
//! ```text
//! s^alpha ~ H(s) = K prod_{k=1..N} (s + z_k) / (s + p_k),     K = w_h^alpha,
//! z_k = w_b r^{(2k - 1 - alpha)/2},   p_k = w_b r^{(2k - 1 + alpha)/2},   r = (w_h / w_b)^{1/N}
//! ```
//! (Oustaloup's `2N+1` cells, `k = -N..N`, are the odd orders of this form.) `H(0) = w_b^alpha`,
//! `H(inf) = w_h^alpha`, and the chain is symmetric about `w_c = sqrt(w_b w_h)`
//! (`z_k p_{N+1-k} = w_c^2`), so `|H(j w)| |H(j w_c^2 / w)| = w_c^{2 alpha}`: the magnitude is
//! exact at the centre.
//!
//! **Its error in the band** (derived here). Far from the band edges the chain is an infinite
//! geometric lattice, and the complex log error `E(u) = ln H(j w) - alpha ln(j w)`, `u = ln w`,
//! is periodic in `u` with period `h = ln r`. Each cell contributes
//! `D(v) = g(v) - g(v - alpha h)`, `g(v) = ln(1 + j e^v)`, `v = u - ln z_k`; Poisson summation
//! of `D'` with the Fourier transform
//! `int g'(v) e^{-i xi v} dv = pi e^{-pi xi / 2} / (i sinh(pi xi))` (from
//! `int e^{s v} / (1 + a e^v) dv = a^{-s} pi / sin(pi s)`, continued to `s = 1 - i xi`) gives
//! ```text
//! E(u) = sum_{m != 0} c_m e^{i xi_m (u - ln z_1)},   xi_m = 2 pi m / h,
//! c_m  = -(pi / (h xi_m)) e^{-pi xi_m / 2} / sinh(pi xi_m) (1 - e^{-2 pi i m alpha})
//! ```
//! dominated by `m = -1`: `|c_{-1}| ~ 2 sin(pi alpha) e^{-pi^2 / h}`, the magnitude and phase
//! ripple of the filter ([`ripple`]). The default order is the smallest `N` whose ripple is at
//! most [`DEFAULT_RIPPLE`]. Near the edges the missing cells add an error of first order in
//! `w / w_h` and `w_b / w`, which is why the default band is wider than the arm's poles
//! ([`default_band`]).
//!
//! **The arm** with the filter: a plant `dx/dt = A x + B (tau - v)`, `v = d D^alpha theta =
//! D^alpha (f x)` ([`LinearStateSpace`] with its `fractional_feedback` row `f`) and the filter
//! as a cascade of first-order cells, input `w_0 = f x`:
//! ```text
//! x_k' = -p_k x_k + w_{k-1},   w_k = w_{k-1} + (z_k - p_k) x_k,   v = K w_N      (k = 1..N)
//! ```
//! (each cell is `(s + z)/(s + p) = 1 + (z - p)/(s + p)`), so `v = K (f x + sum_k (z_k - p_k) x_k)`
//! and the whole system `d[x, x_f]/dt = A_a [x, x_f] + B_a tau`, `y = C_a [x, x_f]` is
//! ```text
//! A_a = [[A - K B f, -K B g^T], [L_f f..., A_f]],  (A_f)_kk = -p_k, (A_f)_{k,j<k} = z_j - p_j,
//! g_k = z_k - p_k,  B_a = [B; 0],  C_a = [C, 0]
//! ```
//! The cascade is lower triangular with the poles `-p_k` on its diagonal, so the filter alone is
//! stable; the closed loop's stability is checked on the eigenvalues of `A_a` (the tests).
//!
//! The closed-loop transfer function of the approximation differs from the exact one
//! (`Y = G / (1 + (c + d s^alpha) G_theta)`) by a factor common to every output:
//! `Y_a / Y - 1 = -T_d(s) eps(s) / ...` with `eps = H(s)/s^alpha - 1` and the damper's share
//! `T_d = d s^alpha G_theta / (1 + (c + d H) G_theta)`: `Y_a / Y - 1 = -T_d eps`. So the
//! relative FRF error is the filter's own error weighted by how much the damper matters at that
//! frequency ([`damper_share`]).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::eb_fractional::EbFractionalModel;
use super::timoshenko_kv::LinearStateSpace;
use crate::joint::FractionalJoint;

/// The ripple the default order is chosen for: `2 sin(pi alpha) e^{-pi^2 N / ln(w_h/w_b)}` at
/// most this (a relative error of 1e-4 of `s^alpha` in the middle of the band).
pub const DEFAULT_RIPPLE: f64 = 1e-4;

/// Decades the default band extends beyond the arm's lowest and highest frequencies, so that the
/// edge error (first order in `w / w_h`, `w_b / w`) is about `10^-DEFAULT_MARGIN_DECADES` there.
pub const DEFAULT_MARGIN_DECADES: f64 = 3.0;

/// Largest order accepted: the cascade's gains `z_k - p_k` and a band of 30 decades stay well
/// inside double precision up to this, and no control tool needs more.
pub const MAX_ORDER: usize = 200;

/// Why a filter cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ApproxError {
    /// The band is not `0 < w_b < w_h < inf`.
    #[error("the band must satisfy 0 < low < high (finite), got [{low}, {high}] rad/s")]
    Band {
        /// `w_b`, rad/s.
        low: f64,
        /// `w_h`, rad/s.
        high: f64,
    },
    /// The band does not reach the arm's frequencies ([`check_band`]).
    #[error(
        "the band [{low:e}, {high:e}] rad/s misses the arm's frequencies [{arm_low:e}, \
         {arm_high:e}] rad/s: the filter equals s^alpha only inside its band, so the arm's \
         damper would not be approximated where it acts (and the FRF error inside such a band \
         measures nothing); give a band that contains them (the default is 1000 x around them)"
    )]
    BandOffArm {
        /// `w_b`, rad/s.
        low: f64,
        /// `w_h`, rad/s.
        high: f64,
        /// The arm's lowest frequency, rad/s.
        arm_low: f64,
        /// The arm's highest frequency, rad/s.
        arm_high: f64,
    },
    /// The order is 0 or above [`MAX_ORDER`].
    #[error("the order must be 1..={MAX_ORDER}, got {0}")]
    Order(usize),
    /// `alpha` outside `(0, 1)`.
    #[error("the fractional order must be in (0, 1), got {0}")]
    Alpha(f64),
}

/// Oustaloup's recursive filter `H(s) = K prod (s + z_k)/(s + p_k)` approximating `s^alpha`
/// over `[w_b, w_h]` (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Oustaloup {
    /// `alpha`, `0 < alpha < 1`.
    pub alpha: f64,
    /// `w_b`, rad/s.
    pub low: f64,
    /// `w_h`, rad/s.
    pub high: f64,
    /// `K = w_h^alpha`.
    pub gain: f64,
    /// `z_k`, rad/s (the zeros are at `s = -z_k`), ascending.
    pub zeros: Vec<f64>,
    /// `p_k`, rad/s (the poles are at `s = -p_k`), ascending.
    pub poles: Vec<f64>,
}

impl Oustaloup {
    /// The filter of order `n` for `s^alpha` over `[low, high]` rad/s (module docs).
    ///
    /// # Errors
    /// [`ApproxError`] for a band, order or `alpha` outside the ranges above.
    pub fn new(alpha: f64, low: f64, high: f64, n: usize) -> Result<Self, ApproxError> {
        if !(alpha > 0.0 && alpha < 1.0) {
            return Err(ApproxError::Alpha(alpha));
        }
        if !(low > 0.0 && high > low && high.is_finite()) {
            return Err(ApproxError::Band { low, high });
        }
        if n == 0 || n > MAX_ORDER {
            return Err(ApproxError::Order(n));
        }
        let h = (high / low).ln() / n as f64;
        let corner = |e: f64| low * (h * e).exp();
        let zeros = (1..=n)
            .map(|k| corner((2.0 * k as f64 - 1.0 - alpha) / 2.0))
            .collect();
        let poles = (1..=n)
            .map(|k| corner((2.0 * k as f64 - 1.0 + alpha) / 2.0))
            .collect();
        Ok(Oustaloup {
            alpha,
            low,
            high,
            gain: high.powf(alpha),
            zeros,
            poles,
        })
    }

    /// The order `N`.
    pub fn order(&self) -> usize {
        self.poles.len()
    }

    /// The lattice step `h = ln r = ln(w_h / w_b) / N`.
    pub fn log_step(&self) -> f64 {
        (self.high / self.low).ln() / self.order() as f64
    }

    /// `H(s) = K prod (s + z_k)/(s + p_k)`.
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.zeros
            .iter()
            .zip(&self.poles)
            .fold(Complex64::new(self.gain, 0.0), |acc, (z, p)| {
                acc * (s + z) / (s + p)
            })
    }

    /// The relative error `eps(s) = H(s) / s^alpha - 1` (principal branch).
    pub fn relative_error(&self, s: Complex64) -> Complex64 {
        self.eval(s) / s.powf(self.alpha) - 1.0
    }

    /// The cascade realisation (module docs) from input `w_0` to `w_N` (without `K`):
    /// `(A_f, B_f, C_f, D_f)` with `x_f' = A_f x_f + B_f w_0`, `w_N = C_f x_f + D_f w_0`,
    /// `A_f` lower triangular, `B_f = 1`, `C_f = g`, `D_f = 1`.
    pub fn cascade(&self) -> (DMatrix<f64>, DVector<f64>, DVector<f64>, f64) {
        let n = self.order();
        let g: Vec<f64> = self
            .zeros
            .iter()
            .zip(&self.poles)
            .map(|(z, p)| z - p)
            .collect();
        let a = DMatrix::from_fn(n, n, |i, j| match i.cmp(&j) {
            std::cmp::Ordering::Equal => -self.poles[i],
            std::cmp::Ordering::Greater => g[j],
            std::cmp::Ordering::Less => 0.0,
        });
        (a, DVector::from_element(n, 1.0), DVector::from_vec(g), 1.0)
    }
}

/// The complex log error `E(u) = ln H(j e^u) - alpha ln(j e^u)` of the infinite Oustaloup
/// lattice of step `h` whose first zero is at `ln z_1 = u0` (module docs; Fourier terms
/// `|m| <= 8`, the next being below `e^{-9 pi^2/h}` of the first).
pub fn lattice_log_error(alpha: f64, h: f64, u0: f64, u: f64) -> Complex64 {
    let i = Complex64::i();
    (-8i32..=8)
        .filter(|m| *m != 0)
        .map(|m| {
            let xi = 2.0 * std::f64::consts::PI * m as f64 / h;
            let pi = std::f64::consts::PI;
            let c = -(pi / (h * xi)) * (-pi * xi / 2.0).exp() / (pi * xi).sinh()
                * (1.0 - (-2.0 * pi * m as f64 * alpha * i).exp());
            c * (i * xi * (u - u0)).exp()
        })
        .sum()
}

/// The leading-order ripple `2 sin(pi alpha) e^{-pi^2 / h}` of the lattice of step `h` (the
/// modulus of its dominant Fourier term, module docs): about the largest relative error of
/// `H / s^alpha` far from the band edges.
pub fn ripple(alpha: f64, h: f64) -> f64 {
    2.0 * (std::f64::consts::PI * alpha).sin() * (-std::f64::consts::PI.powi(2) / h).exp()
}

/// The smallest order whose [`ripple`] over `[low, high]` is at most `target`:
/// `N = ceil(ln(w_h/w_b) ln(2 sin(pi alpha) / target) / pi^2)`, at least 1.
pub fn order_for_ripple(alpha: f64, low: f64, high: f64, target: f64) -> usize {
    let need = (2.0 * (std::f64::consts::PI * alpha).sin() / target).ln();
    let n = ((high / low).ln() * need / std::f64::consts::PI.powi(2)).ceil();
    (n.max(1.0) as usize).min(MAX_ORDER)
}

/// The default band: [`DEFAULT_MARGIN_DECADES`] below the lowest and above the highest of the
/// frequencies that matter, `frequencies` (rad/s; the arm's nonzero mode frequencies and the
/// joint's corners, zeros and non-finite values ignored). `None` if none is positive.
pub fn default_band(frequencies: &[f64]) -> Option<(f64, f64)> {
    let f = frequencies.iter().filter(|w| w.is_finite() && **w > 0.0);
    let lo = f.clone().copied().fold(f64::INFINITY, f64::min);
    let hi = f.copied().fold(0.0, f64::max);
    let m = 10f64.powf(DEFAULT_MARGIN_DECADES);
    (hi > 0.0).then_some((lo / m, hi * m))
}

/// The check of a band `[low, high]` rad/s against the arm's frequencies `frequencies` (those
/// of [`band_frequencies`]; zeros and non-finite values ignored): `0 < low < high`, finite, and
/// the band overlaps `[min, max]` of the frequencies (`high >= min` and `low <= max`). Outside
/// its band the filter is a constant gain, not `s^alpha` (module docs: its error is first order
/// in `w / w_h` and `w_b / w`), so a band beside the arm approximates nothing of its damper,
/// and the relative FRF error inside it is then that of the rigid mode's `1/s^2` against
/// itself (0 for a band at 1e-300 Hz, which under- and overflows). With the band ratio below
/// `1/eps` (the `--band` parser) an overlapping band also keeps every grid frequency inside
/// `[min eps, max / eps]`, where `s^2` and its inverse are normal numbers.
///
/// # Errors
/// [`ApproxError::Band`] or [`ApproxError::BandOffArm`].
pub fn check_band(low: f64, high: f64, frequencies: &[f64]) -> Result<(), ApproxError> {
    if !(low > 0.0 && high > low && high.is_finite()) {
        return Err(ApproxError::Band { low, high });
    }
    let f = frequencies.iter().filter(|w| w.is_finite() && **w > 0.0);
    let arm_low = f.clone().copied().fold(f64::INFINITY, f64::min);
    let arm_high = f.copied().fold(0.0, f64::max);
    if arm_high > 0.0 && (high < arm_low || low > arm_high) {
        return Err(ApproxError::BandOffArm {
            low,
            high,
            arm_low,
            arm_high,
        });
    }
    Ok(())
}

/// The frequencies that set the default band of an arm: its flexible modes' `omega_i` and the
/// joint's corners `sqrt(c / J)` (the spring on the rigid rotation) and `(c / d)^{1/alpha}`
/// (where the damper's torque equals the spring's), rad/s.
pub fn band_frequencies(omega: &[f64], joint: &FractionalJoint, modal_mass: f64) -> Vec<f64> {
    let (c, d, a) = (joint.stiffness, joint.damping, joint.order);
    let mut f: Vec<f64> = omega.iter().copied().filter(|w| *w > 0.0).collect();
    f.push((c / modal_mass).sqrt());
    if d > 0.0 {
        f.push((c / d).powf(1.0 / a));
    }
    f
}

/// The eb-fractional arm as a plant with its fractional damper outside ([`LinearStateSpace`]
/// with `fractional_feedback = d [b^T, 0]`): `A, B` of the modal equations with the spring
/// folded in and no damper ([`EbFractionalModel::ode_state_space`] of `d = 0`), outputs
/// `[theta, w(L), w(L) - L theta]` = `[b^T, 0]`, `[Phi(L)^T, 0]`, their difference.
pub fn eb_plant(m: &EbFractionalModel) -> LinearStateSpace {
    let mut spring_only = m.clone();
    spring_only.joint.damping = 0.0;
    let (a, b) = spring_only
        .ode_state_space()
        .unwrap_or_else(|| unreachable!("d = 0 is an ODE"));
    let n = m.mode_count();
    let mut c = DMatrix::zeros(3, 2 * n);
    for i in 0..n {
        c[(0, i)] = m.root_slope[i];
        c[(1, i)] = m.tip_displacement[i];
        c[(2, i)] = m.tip_displacement[i] - m.length * m.root_slope[i];
    }
    let f = (m.joint.damping > 0.0 && m.joint.order < 1.0).then(|| {
        DVector::from_fn(2 * n, |j, _| {
            if j < n {
                m.joint.damping * m.root_slope[j]
            } else {
                0.0
            }
        })
    });
    let (a, b, order) = match &f {
        Some(_) => (a, b, m.joint.order),
        // alpha = 1 or no damper: the exact ODE
        None => {
            let (a, b) = m.ode_state_space().unwrap_or((a, b));
            (a, b, 1.0)
        }
    };
    let names = (0..n)
        .map(|i| format!("q{i}"))
        .chain((0..n).map(|i| format!("dq{i}")))
        .collect();
    LinearStateSpace {
        a,
        b,
        c,
        d: DVector::zeros(3),
        order,
        fractional_feedback: f,
        state_names: names,
        input_names: vec!["tau".into()],
        output_names: vec![
            "hub_angle".into(),
            "tip_position".into(),
            "tip_deflection".into(),
        ],
    }
}

/// An integer-order state space `dx/dt = A x + B tau`, `y = C x + D tau` of a plant whose
/// fractional damper is replaced by a [`Oustaloup`] filter (module docs), or the plant itself
/// where it has no fractional damper (`filter = None`).
#[derive(Clone, Debug)]
pub struct Approximation {
    /// The integer-order system (`fractional_feedback = None`); states `x` then the filter's
    /// `oustaloup1..N`.
    pub system: LinearStateSpace,
    /// The filter, `None` where the plant was already an ODE (`alpha = 1` or `d = 0`).
    pub filter: Option<Oustaloup>,
}

/// Replace `D^alpha` in `plant`'s fractional feedback by `filter` (module docs: `A_a, B_a,
/// C_a`). A plant without fractional feedback is returned as it is (`filter` unused).
pub fn approximate(plant: &LinearStateSpace, filter: Oustaloup) -> Approximation {
    let Some(f) = &plant.fractional_feedback else {
        return Approximation {
            system: plant.clone(),
            filter: None,
        };
    };
    let nx = plant.states();
    let nf = filter.order();
    let (af, bf, cf, df) = filter.cascade();
    let k = filter.gain;
    let mut a = DMatrix::zeros(nx + nf, nx + nf);
    // plant rows: A x - K B (D_f f x + C_f x_f)
    for i in 0..nx {
        for j in 0..nx {
            a[(i, j)] = plant.a[(i, j)] - k * df * plant.b[i] * f[j];
        }
        for j in 0..nf {
            a[(i, nx + j)] = -k * plant.b[i] * cf[j];
        }
    }
    // filter rows: A_f x_f + B_f f x
    for i in 0..nf {
        for j in 0..nx {
            a[(nx + i, j)] = bf[i] * f[j];
        }
        for j in 0..nf {
            a[(nx + i, nx + j)] = af[(i, j)];
        }
    }
    let mut b = DVector::zeros(nx + nf);
    b.rows_mut(0, nx).copy_from(&plant.b);
    let mut c = DMatrix::zeros(plant.c.nrows(), nx + nf);
    c.columns_mut(0, nx).copy_from(&plant.c);
    let mut names = plant.state_names.clone();
    names.extend((1..=nf).map(|k| format!("oustaloup{k}")));
    Approximation {
        system: LinearStateSpace {
            a,
            b,
            c,
            d: plant.d.clone(),
            order: 1.0,
            fractional_feedback: None,
            state_names: names,
            input_names: plant.input_names.clone(),
            output_names: plant.output_names.clone(),
        },
        filter: Some(filter),
    }
}

/// The damper's share `T_d(s) = d s^alpha G_theta / (1 + (c + d H(s)) G_theta)` of a plant with
/// fractional feedback (module docs), from the plant's own matrices: `d G_theta = f (sI - A)^-1 B`
/// with the spring inside `A`; so `Y_a / Y - 1 = -T_d (H / s^alpha - 1)` for every output.
/// Zero for a plant without fractional feedback.
pub fn damper_share(plant: &LinearStateSpace, filter: &Oustaloup, s: Complex64) -> Complex64 {
    let Some(f) = &plant.fractional_feedback else {
        return Complex64::new(0.0, 0.0);
    };
    let x = resolvent_b(&plant.a, &plant.b, s);
    let dg: Complex64 = (0..x.len()).map(|j| x[j] * f[j]).sum();
    s.powf(filter.alpha) * dg / (1.0 + filter.eval(s) * dg)
}

/// `(sI - A)^-1 B` by LU (NaN where singular).
fn resolvent_b(a: &DMatrix<f64>, b: &DVector<f64>, s: Complex64) -> DVector<Complex64> {
    let n = a.nrows();
    let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
        let v = Complex64::new(-a[(i, j)], 0.0);
        if i == j {
            v + s
        } else {
            v
        }
    });
    let rhs = DVector::<Complex64>::from_fn(n, |i, _| Complex64::new(b[i], 0.0));
    m.lu()
        .solve(&rhs)
        .unwrap_or_else(|| DVector::from_element(n, Complex64::new(f64::NAN, f64::NAN)))
}

/// The frequency response of an ODE system prepared once for many frequencies: `A = Q H Q^T`
/// (Hessenberg, `O(n^3)` once), then `C (sI - A)^-1 B = (C Q) (sI - H)^-1 (Q^T B)` by Gaussian
/// elimination with partial pivoting on the Hessenberg matrix, `O(n^2)` per frequency.
pub struct FastFrf {
    h: DMatrix<f64>,
    qb: DVector<f64>,
    cq: DMatrix<f64>,
    d: DVector<f64>,
}

impl FastFrf {
    /// Prepare `system` (its fractional feedback, if any, is ignored: pass an ODE). `A` is
    /// first balanced, `A_b = D^-1 A D` with `D` diagonal in powers of 2 (Parlett and Reinsch
    /// 1969: row and column norms equalised; exact in floating point, the same transfer
    /// function `C D (sI - A_b)^-1 D^-1 B`): the arm's `q` and `q'` rows differ by
    /// `omega_N^2` and the filter's by its corners, and unbalanced the Hessenberg
    /// elimination's rounding `~ u max|A| / |s|` swamped the response at 400 modes.
    pub fn new(system: &LinearStateSpace) -> Self {
        let mut a = system.a.clone();
        let n = a.nrows();
        let mut scale = vec![1.0f64; n];
        for _ in 0..200 {
            let mut done = true;
            for i in 0..n {
                let (mut c, mut r) = (0.0f64, 0.0f64);
                for j in 0..n {
                    if j != i {
                        c += a[(j, i)].abs();
                        r += a[(i, j)].abs();
                    }
                }
                if c == 0.0 || r == 0.0 || !(c + r).is_finite() {
                    continue;
                }
                let (sum, mut f) = (c + r, 1.0f64);
                let (mut cc, mut rr) = (c, r);
                while cc < rr / 2.0 {
                    cc *= 2.0;
                    rr /= 2.0;
                    f *= 2.0;
                }
                while cc >= rr * 2.0 {
                    cc /= 2.0;
                    rr *= 2.0;
                    f /= 2.0;
                }
                if cc + rr < 0.95 * sum {
                    done = false;
                    scale[i] *= f;
                    for j in 0..n {
                        a[(i, j)] /= f;
                        a[(j, i)] *= f;
                    }
                }
            }
            if done {
                break;
            }
        }
        let b = DVector::from_fn(n, |i, _| system.b[i] / scale[i]);
        let c = DMatrix::from_fn(system.c.nrows(), n, |r, j| system.c[(r, j)] * scale[j]);
        let (q, h) = a.hessenberg().unpack();
        FastFrf {
            h,
            qb: q.transpose() * &b,
            cq: &c * &q,
            d: system.d.clone(),
        }
    }

    /// `C (sI - A)^-1 B + D` for each output.
    pub fn eval(&self, s: Complex64) -> Vec<Complex64> {
        let n = self.h.nrows();
        let mut m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let v = Complex64::new(-self.h[(i, j)], 0.0);
            if i == j {
                v + s
            } else {
                v
            }
        });
        let mut x: Vec<Complex64> = self.qb.iter().map(|b| Complex64::new(*b, 0.0)).collect();
        for k in 0..n.saturating_sub(1) {
            if m[(k + 1, k)].norm() > m[(k, k)].norm() {
                m.swap_rows(k, k + 1);
                x.swap(k, k + 1);
            }
            if m[(k, k)].norm() == 0.0 {
                continue;
            }
            let l = m[(k + 1, k)] / m[(k, k)];
            for j in k..n {
                let v = m[(k, j)];
                m[(k + 1, j)] -= l * v;
            }
            let v = x[k];
            x[k + 1] -= l * v;
        }
        for k in (0..n).rev() {
            let tail: Complex64 = ((k + 1)..n).map(|j| m[(k, j)] * x[j]).sum();
            x[k] = (x[k] - tail) / m[(k, k)];
        }
        (0..self.cq.nrows())
            .map(|r| (0..n).map(|j| x[j] * self.cq[(r, j)]).sum::<Complex64>() + self.d[r])
            .collect()
    }
}

/// The worst relative error of an approximation's FRF on one frequency range.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RangeError {
    /// The range, rad/s.
    pub from_rad_s: f64,
    /// The range, rad/s.
    pub to_rad_s: f64,
    /// `max |Y_a - Y| / |Y|` over the outputs and a log grid of [`POINTS_PER_DECADE`].
    pub worst: f64,
    /// Where, rad/s.
    pub at_rad_s: f64,
}

/// Grid density of [`worst_error`].
pub const POINTS_PER_DECADE: f64 = 40.0;

/// The worst relative FRF error `max |Y_a(jw) - Y(jw)| / |Y(jw)|` over the hub angle and the
/// tip position on a log grid
/// ([`POINTS_PER_DECADE`]) of `[lo, hi]` rad/s; `exact` is the exact transfer function
/// (`Arm::transfer`), the approximation's is [`FastFrf`] of its matrices. An output whose exact
/// response is zero at a frequency is skipped there; a NaN is the worst. `O(points n^2)`.
pub fn worst_error(
    frf: &FastFrf,
    exact: &dyn Fn(Complex64) -> Option<[Complex64; 3]>,
    lo: f64,
    hi: f64,
) -> RangeError {
    worst_on_grid(lo, hi, |s| {
        let y = exact(s)?;
        // hub angle and tip position: the relative error is the same factor `1 - T_d eps` for
        // every output (module docs), and the tip deflection `w(L) - L theta` loses digits to
        // cancellation at low frequency (rigid motion) in any evaluation
        let mut worst = 0.0f64;
        for (ya, y) in frf.eval(s).iter().zip(y).take(2) {
            if y.norm() > 0.0 {
                let e = (ya - y).norm() / y.norm();
                if e.is_nan() {
                    return Some(e);
                }
                worst = worst.max(e);
            }
        }
        Some(worst)
    })
}

/// The largest `err(s)` at `s = i w` over the log grid of [`POINTS_PER_DECADE`] of `[lo, hi]`
/// rad/s, and where it is ([`worst_error`], [`filter_error`]); `None` (no exact response) or a
/// NaN is the worst and ends the scan. `O(points)` calls of `err`.
fn worst_on_grid(lo: f64, hi: f64, mut err: impl FnMut(Complex64) -> Option<f64>) -> RangeError {
    let points = ((hi / lo).log10() * POINTS_PER_DECADE).ceil().max(1.0) as usize + 1;
    let mut out = RangeError {
        from_rad_s: lo,
        to_rad_s: hi,
        worst: 0.0,
        at_rad_s: lo,
    };
    for k in 0..points {
        let w = lo * (hi / lo).powf(k as f64 / (points - 1).max(1) as f64);
        let Some(e) = err(Complex64::new(0.0, w)) else {
            out.worst = f64::NAN;
            return out;
        };
        if e > out.worst || e.is_nan() {
            out.worst = e;
            out.at_rad_s = w;
        }
        if out.worst.is_nan() {
            break;
        }
    }
    out
}

/// The worst relative FRF error of the approximated system itself (in exact arithmetic) on the
/// grid of [`worst_error`], from the identity of the module docs: with `K_a - K = d (H - s^alpha)`,
/// `Y_a / Y - 1 = -d (H - s^alpha) G_theta / (1 + K_a G_theta)
///  = -d (H - s^alpha) / (1 / Y_theta + d (H - s^alpha))`
/// (`1 / G_theta = 1 / Y_theta - K`), the same for every output, from the exact hub response
/// `Y_theta` (`exact(s)[0]`, `Arm::transfer`) and the filter alone: no resolvent of the
/// approximation's matrices, whose dense evaluation in double precision loses
/// `~ u max|A| / |s|` relative (the filter's gain `K` times its top corners and `omega_N^2`
/// make `max|A|` ~ 1e17 at 400 modes) and so measures its own rounding, not the filter
/// ([`worst_error`] is that measurement). `O(points)` evaluations of `exact`.
pub fn filter_error(
    filter: &Oustaloup,
    damping: f64,
    exact: &dyn Fn(Complex64) -> Option<[Complex64; 3]>,
    lo: f64,
    hi: f64,
) -> RangeError {
    worst_on_grid(lo, hi, |s| {
        let y = exact(s)?;
        let shift = damping * (filter.eval(s) - s.powf(filter.alpha));
        Some((shift / (1.0 / y[0] + shift)).norm())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The filter's corners interlace (`z_1 < p_1 < z_2 < ...`), span the band, and its limits
    /// are `w_b^alpha` at 0 and `w_h^alpha` at infinity; the magnitude is exact at the centre.
    #[test]
    fn corners_limits_and_centre() {
        let f = Oustaloup::new(0.4, 0.1, 1000.0, 7).unwrap();
        for k in 0..7 {
            assert!(f.zeros[k] < f.poles[k]);
            if k + 1 < 7 {
                assert!(f.poles[k] < f.zeros[k + 1]);
            }
        }
        assert!(f.zeros[0] > 0.1 && f.poles[6] < 1000.0);
        let h0 = f.eval(Complex64::new(0.0, 0.0)).re;
        assert!((h0 / 0.1f64.powf(0.4) - 1.0).abs() < 1e-13);
        let hinf = f.eval(Complex64::new(1e30, 0.0)).re;
        assert!((hinf / 1000f64.powf(0.4) - 1.0).abs() < 1e-13);
        let wc = (0.1f64 * 1000.0).sqrt();
        let hc = f.eval(Complex64::new(0.0, wc)).norm();
        assert!((hc / wc.powf(0.4) - 1.0).abs() < 1e-13, "{hc}");
    }

    /// The finite filter's log error in the middle of a wide band against the closed form of
    /// the infinite lattice: the difference is the edge error, first order in `w / w_h` and
    /// `w_b / w` (times the lattice's sum `sum_k (1/z_k - 1/p_k) w <= w / (z_{N+1} (1 - 1/r))`),
    /// here at most `2 * 1e-6 / (1 - 1/r)` over the middle period of a band of 16 decades.
    #[test]
    fn ripple_matches_the_closed_form_of_the_lattice() {
        for &(alpha, n) in &[(0.5, 16), (0.3, 24), (0.85, 12), (0.123456, 20)] {
            let (lo, hi) = (1e-8, 1e8);
            let f = Oustaloup::new(alpha, lo, hi, n).unwrap();
            let h = f.log_step();
            let r = h.exp();
            // first order in w / w_h = w_b / w <= e^{h/2} 1e-8, per cell sum r / (r - 1), both ends
            let edge = 2.0 * (h / 2.0).exp() * 1e-8 * r / (r - 1.0);
            let u0 = f.zeros[0].ln();
            let mut peak = 0.0f64;
            for k in 0..=200 {
                let u = -h / 2.0 + h * k as f64 / 200.0;
                let w = u.exp();
                let s = Complex64::new(0.0, w);
                let e = f.eval(s).ln() - alpha * s.ln();
                let closed = lattice_log_error(alpha, h, u0, u);
                assert!(
                    (e.re - closed.re).abs() < edge,
                    "alpha {alpha} N {n} w {w}: {} vs {}",
                    e.re,
                    closed.re
                );
                peak = peak.max(e.re.abs());
            }
            // the leading term predicts the peak to the other terms, |c_m| <= e^{-2 pi^2/h} for
            // m = -2 and smaller beyond: at most 2 e^{-2 pi^2/h} in all
            let lead = ripple(alpha, h);
            let rest = 2.0 * (-2.0 * std::f64::consts::PI.powi(2) / h).exp();
            assert!(
                (peak - lead).abs() <= rest + edge,
                "alpha {alpha}: peak {peak} vs {lead}"
            );
        }
    }

    /// The cascade realises `H / K`: `C_f (sI - A_f)^-1 B_f + D_f`.
    #[test]
    fn cascade_realises_the_filter() {
        let f = Oustaloup::new(0.5, 0.01, 1e4, 9).unwrap();
        let (a, b, c, d) = f.cascade();
        for w in [1e-3, 0.3, 7.0, 2e3, 1e6] {
            let s = Complex64::new(0.0, w);
            let x = resolvent_b(&a, &b, s);
            let y: Complex64 = (0..9).map(|j| x[j] * c[j]).sum::<Complex64>() + d;
            let e = (y * f.gain / f.eval(s) - 1.0).norm();
            assert!(e < 1e-12, "w {w}: {e}");
        }
    }

    #[test]
    fn bad_filters_are_refused() {
        assert!(matches!(
            Oustaloup::new(1.0, 1.0, 2.0, 3),
            Err(ApproxError::Alpha(_))
        ));
        assert!(matches!(
            Oustaloup::new(0.5, 2.0, 1.0, 3),
            Err(ApproxError::Band { .. })
        ));
        assert!(matches!(
            Oustaloup::new(0.5, 0.0, 1.0, 3),
            Err(ApproxError::Band { .. })
        ));
        assert!(matches!(
            Oustaloup::new(0.5, 1.0, 2.0, 0),
            Err(ApproxError::Order(0))
        ));
    }

    #[test]
    fn order_for_ripple_meets_its_target() {
        for alpha in [0.1, 0.5, 0.9] {
            let n = order_for_ripple(alpha, 1e-2, 1e4, 1e-4);
            let h = (1e6f64).ln() / n as f64;
            assert!(ripple(alpha, h) <= 1e-4);
            let h1 = (1e6f64).ln() / (n - 1).max(1) as f64;
            assert!(n == 1 || ripple(alpha, h1) > 1e-4);
        }
    }
}
