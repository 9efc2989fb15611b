//! The history sum of a convolution quadrature as an online convolution (MODEL.md section 2).
//!
//! A stepper needs, at step `n`, the lag sum `s_n = sum_{j=1..n} w_j x_{n-j}` of everything
//! already known, before it solves for `x_n` (the current term `w_0 x_n` goes into the implicit
//! solve). `x_n` becomes known only after that solve, so the convolution must be computed online.
//!
//! - [`HistoryMode::Direct`]: the sum as written, O(n d) at step `n`, O(N^2 d) over `N` steps.
//!   The oracle.
//! - [`HistoryMode::Fft`]: nested FFT blocks after Hairer, Lubich and Schlichte (1985). The lags
//!   are split into `[1, B)` (summed directly, O(B d) per step) and the dyadic ranges
//!   `[L, 2L)`, `L = B 2^l`. For each level, the targets form blocks `[kL, (k+1)L)`; as soon as
//!   `x_0..x_{kL-1}` are known (after the `kL`-th push) the contribution of the lags `[L, 2L)` to
//!   the whole target block is one middle product of `L` weights with `2L - 1` sources, computed
//!   by a cyclic FFT convolution of size `2L` (no aliasing into the wanted outputs) and added
//!   into an accumulator. Every (target, lag) pair is counted exactly once. Cost per level
//!   O(N log L) over `N` steps, `log N` levels: O(N log^2 N) time; O(N d) memory (the sources,
//!   the accumulator and the transformed weights, `sum_l 2L <= 4N` complex numbers).
//!   Two real components share one complex FFT (the weights are real).
//!
//! Rounding: the FFT computes each block product with a normwise relative error about
//! `eps log2(2L)`, so `|fast - direct| <~ c eps log2(N) sum_j |w_j| |x_{n-j}|` (checked in
//! `tests/fractional.rs`).

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

use super::soe::{self, Soe};

/// How history sums are computed (`simulation.history`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum HistoryMode {
    /// The default: [`HistoryMode::Soe`] for the Grunwald-Letnikov weights of `0 < alpha < 1`
    /// (the `gl` and `trapezoidal` steppers) from [`SOE_FROM_STEPS`] steps on, where the FFT
    /// history's O(N) memory starts to matter; [`HistoryMode::Fft`] otherwise (shorter runs,
    /// whose FFT history is exact to rounding and small, and the other weights).
    #[default]
    Fast,
    /// O(N^2) direct summation, the oracle.
    Direct,
    /// Sum of exponentials ([`super::soe`]): O(N log N) work, O(log N) memory, for
    /// Grunwald-Letnikov weights of order `0 < alpha < 1` (other weights fall back to `Fft`).
    /// Error of a lag sum at most `soe::WEIGHT_TOLERANCE max |x|` (module docs of `soe`).
    Soe,
    /// O(N log^2 N) nested FFT blocks at every length, O(N) memory (`history = "fft"`).
    Fft,
}

/// From this many steps on, [`HistoryMode::Fast`] uses the sum of exponentials for the
/// Grunwald-Letnikov weights. Below it the FFT history holds less than about 10 MB
/// ([`history_bytes`] of 5e4 steps of 2 states: 8.4 MB) and agrees with the direct sum to
/// rounding (1e-13), so the short runs (and the golden records of `tests/cli/golden.rs`, at
/// most 1e4 steps) keep it; from it on the soe history's memory is O(log N) (under 10 kB) and
/// its lag sums are within `soe::WEIGHT_TOLERANCE max |x|` (5e-11) of the direct ones, measured
/// on whole runs within 1e-9 of the peak at 1e4 and 1e5 steps (`tests/physics/history_soe.rs`).
pub const SOE_FROM_STEPS: usize = 50_000;

impl HistoryMode {
    /// The history `mode` actually uses over `steps` steps, `gl` whether its weights are the
    /// Grunwald-Letnikov weights of an order `0 < alpha < 1` (the `gl` and `trapezoidal`
    /// steppers; `gl-state-space` and the Riemann-Liouville start have others): never `Fast`.
    pub fn resolved(self, steps: usize, gl: bool) -> HistoryMode {
        match self {
            HistoryMode::Direct => HistoryMode::Direct,
            m if gl && steps >= soe::NEAR && soe_for(m, steps) => HistoryMode::Soe,
            _ => HistoryMode::Fft,
        }
    }
}

/// Whether `mode` uses the sum of exponentials for Grunwald-Letnikov weights over `steps` steps.
fn soe_for(mode: HistoryMode, steps: usize) -> bool {
    match mode {
        HistoryMode::Soe => true,
        HistoryMode::Fast => steps >= SOE_FROM_STEPS,
        HistoryMode::Direct | HistoryMode::Fft => false,
    }
}

impl HistoryMode {
    /// The mode named by `simulation.history` (`fast` or `direct`).
    pub fn from_name(name: &str) -> Option<HistoryMode> {
        match name {
            "fast" => Some(HistoryMode::Fast),
            "direct" => Some(HistoryMode::Direct),
            "soe" => Some(HistoryMode::Soe),
            "fft" => Some(HistoryMode::Fft),
            _ => None,
        }
    }

    /// Its name in `simulation.history`.
    pub fn name(self) -> &'static str {
        match self {
            HistoryMode::Fast => "fast",
            HistoryMode::Direct => "direct",
            HistoryMode::Soe => "soe",
            HistoryMode::Fft => "fft",
        }
    }
}

/// Smallest lag handled by FFT blocks; lags below are summed directly.
const DIRECT_LAGS: usize = 64;

/// One FFT level: lags `[len, 2 len)`.
struct Level {
    len: usize,
    /// Complex path (pairs of components, `dim >= 2`).
    pair: Option<PairPath>,
    /// Real path (the last component when `dim` is odd).
    real: Option<RealPath>,
}

/// FFT (size `2 len`) of `w_{len..2 len}` zero-padded, divided by `2 len`, and its plans.
struct PairPath {
    weights_hat: Vec<Complex64>,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
}

/// The `2 len`-point real DFT of the weights, bins `0..=len`, divided by `len`; half-size
/// plans; twiddles `e^{-2 pi i k / (2 len)}`.
struct RealPath {
    weights_half: Vec<Complex64>,
    half_forward: Arc<dyn Fft<f64>>,
    half_inverse: Arc<dyn Fft<f64>>,
    twiddles: Vec<Complex64>,
}

/// An online convolution `s_n = sum_{j=1..n} w_j x_{n-j}` of a sequence of vectors of dimension
/// `dim` with scalar weights `w` (weights beyond `w.len()` are zero).
pub struct History {
    weights: Vec<f64>,
    dim: usize,
    mode: HistoryMode,
    /// `x_m`, component `c` at `m * dim + c`.
    x: Vec<f64>,
    count: usize,
    /// Fast mode: FFT contributions already accumulated for future targets.
    acc: Vec<f64>,
    levels: Vec<Level>,
    buf: Vec<Complex64>,
    scratch: Vec<Complex64>,
    /// Soe mode: the far field (lags `>= soe::NEAR`); `x` is then a ring buffer of `NEAR` rows.
    soe: Option<Soe>,
}

impl std::fmt::Debug for History {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("History")
            .field("dim", &self.dim)
            .field("mode", &self.mode)
            .field("count", &self.count)
            .field("weights", &self.weights.len())
            .finish()
    }
}

impl History {
    /// A history with weights `w_0, w_1, ...` (`w_0` is not used: it multiplies the current term,
    /// which belongs to the implicit solve) over vectors of dimension `dim`.
    /// Trailing zero weights are dropped (so `alpha = 1` Grunwald-Letnikov, `1, -1`, costs O(1)).
    pub fn new(mut weights: Vec<f64>, dim: usize, mode: HistoryMode) -> Self {
        while weights.len() > 1 && weights.last() == Some(&0.0) {
            weights.pop();
        }
        if soe_for(mode, weights.len() - 1) {
            if let Some(alpha) = gl_order(&weights) {
                let steps = weights.len() - 1;
                weights.truncate(soe::NEAR);
                weights.shrink_to_fit();
                return Self::with_soe(weights, alpha, steps, dim);
            }
        }
        let mode = match mode {
            HistoryMode::Soe | HistoryMode::Fast => HistoryMode::Fft,
            m => m,
        };
        let mut levels = Vec::new();
        if mode == HistoryMode::Fft {
            let mut planner = FftPlanner::<f64>::new();
            let mut len = DIRECT_LAGS;
            while len < weights.len() {
                let size = 2 * len;
                let mut hat: Vec<Complex64> = (0..size)
                    .map(|e| {
                        let w = if e < len {
                            weights.get(len + e).copied().unwrap_or(0.0)
                        } else {
                            0.0
                        };
                        Complex64::new(w / size as f64, 0.0)
                    })
                    .collect();
                let forward = planner.plan_fft_forward(size);
                forward.process(&mut hat);
                let real = (dim % 2 == 1).then(|| RealPath {
                    weights_half: hat[..=len]
                        .iter()
                        .map(|w| w * (size as f64 / len as f64))
                        .collect(),
                    half_forward: planner.plan_fft_forward(len),
                    half_inverse: planner.plan_fft_inverse(len),
                    twiddles: (0..len)
                        .map(|k| {
                            Complex64::from_polar(
                                1.0,
                                -std::f64::consts::PI * k as f64 / len as f64,
                            )
                        })
                        .collect(),
                });
                let pair = (dim >= 2).then(|| PairPath {
                    weights_hat: hat,
                    inverse: planner.plan_fft_inverse(size),
                    forward,
                });
                levels.push(Level { len, pair, real });
                len *= 2;
            }
        }
        History {
            weights,
            dim,
            mode,
            x: Vec::new(),
            count: 0,
            acc: Vec::new(),
            levels,
            buf: Vec::new(),
            scratch: Vec::new(),
            soe: None,
        }
    }

    /// The history of the Grunwald-Letnikov weights `b_0..b_steps` of order `alpha`
    /// ([`super::grunwald_letnikov_weights`]): as [`History::new`], except that in
    /// [`HistoryMode::Soe`] (`0 < alpha < 1`) the `steps + 1` weights are never held, so the
    /// memory stays O(log steps).
    pub fn grunwald_letnikov(alpha: f64, steps: usize, dim: usize, mode: HistoryMode) -> Self {
        if soe_for(mode, steps) && alpha > 0.0 && alpha < 1.0 && steps >= soe::NEAR {
            let w = super::grunwald_letnikov_weights(alpha, soe::NEAR - 1);
            return Self::with_soe(w, alpha, steps, dim);
        }
        Self::new(super::grunwald_letnikov_weights(alpha, steps), dim, mode)
    }

    fn with_soe(weights: Vec<f64>, alpha: f64, steps: usize, dim: usize) -> Self {
        History {
            weights,
            dim,
            mode: HistoryMode::Soe,
            x: vec![0.0; soe::NEAR * dim],
            count: 0,
            acc: Vec::new(),
            levels: Vec::new(),
            buf: Vec::new(),
            scratch: Vec::new(),
            soe: Some(Soe::new(alpha, steps, dim)),
        }
    }

    /// The far-field compression, in [`HistoryMode::Soe`].
    pub fn soe(&self) -> Option<&Soe> {
        self.soe.as_ref()
    }

    /// Number of vectors pushed so far (`n` of the next [`History::lag_sum`]).
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether nothing was pushed yet.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Dimension of the vectors.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// `out = sum_{j=1..n} w_j x_{n-j}`, `n` = [`History::len`]. Direct: O(n dim);
    /// fast: O(B dim), `B = 64`.
    pub fn lag_sum(&self, out: &mut [f64]) {
        let d = self.dim;
        let n = self.count;
        assert_eq!(out.len(), d, "lag_sum: output has the wrong dimension");
        if let Some(soe) = &self.soe {
            out.iter_mut().for_each(|o| *o = 0.0);
            soe.add_far(out);
            let near = n.min(soe::NEAR - 1);
            for j in 1..=near {
                let w = self.weights[j];
                let m = (n - j) % soe::NEAR;
                let row = &self.x[m * d..(m + 1) * d];
                for (o, xv) in out.iter_mut().zip(row) {
                    *o += w * xv;
                }
            }
            return;
        }
        let far = match self.mode {
            HistoryMode::Direct => n,
            HistoryMode::Fft | HistoryMode::Fast | HistoryMode::Soe => n.min(DIRECT_LAGS - 1),
        };
        let far = far.min(self.weights.len().saturating_sub(1));
        match self.mode {
            HistoryMode::Fft if !self.levels.is_empty() && self.acc.len() >= (n + 1) * d => {
                out.copy_from_slice(&self.acc[n * d..(n + 1) * d]);
            }
            _ => out.iter_mut().for_each(|o| *o = 0.0),
        }
        if d == 1 {
            let mut s = 0.0;
            for j in 1..=far {
                s += self.weights[j] * self.x[n - j];
            }
            out[0] += s;
        } else {
            for j in 1..=far {
                let w = self.weights[j];
                let row = &self.x[(n - j) * d..(n - j + 1) * d];
                for (o, xv) in out.iter_mut().zip(row) {
                    *o += w * xv;
                }
            }
        }
    }

    /// Append `x_n`. In fast mode, when the count becomes a multiple `kL` of a level's length
    /// `L`, adds that level's contribution to the targets `[kL, (k+1)L)`: O(L log L dim).
    pub fn push(&mut self, x: &[f64]) {
        assert_eq!(x.len(), self.dim, "push: vector has the wrong dimension");
        if let Some(soe) = &mut self.soe {
            let d = self.dim;
            let m = self.count % soe::NEAR;
            self.x[m * d..(m + 1) * d].copy_from_slice(x);
            self.count += 1;
            // x_{count - NEAR} leaves the near field (lags 1..NEAR-1)
            if self.count >= soe::NEAR {
                let old = (self.count - soe::NEAR) % soe::NEAR;
                soe.fold(&self.x[old * d..(old + 1) * d]);
            }
            return;
        }
        self.x.extend_from_slice(x);
        self.count += 1;
        if self.mode == HistoryMode::Fft {
            let n = self.count;
            for li in 0..self.levels.len() {
                let len = self.levels[li].len;
                if !n.is_multiple_of(len) {
                    // lengths double, so no higher level divides n either
                    break;
                }
                self.block(li, n);
            }
        }
    }

    /// Contribution of lags `[L, 2L)` of level `li` to targets `[n, n + L)`, `n = kL`.
    fn block(&mut self, li: usize, n: usize) {
        let d = self.dim;
        let len = self.levels[li].len;
        let size = 2 * len;
        let need = (n + len) * d;
        if self.acc.len() < need {
            self.acc.resize(need, 0.0);
        }
        if d == 1 {
            self.block_real(li, n, 0);
            return;
        }
        self.buf.resize(size, Complex64::new(0.0, 0.0));
        let level = self.levels[li]
            .pair
            .as_ref()
            .expect("dim >= 2 has the complex path");
        let scratch_len = level
            .forward
            .get_inplace_scratch_len()
            .max(level.inverse.get_inplace_scratch_len());
        self.scratch.resize(scratch_len, Complex64::new(0.0, 0.0));
        // sources m = n - 2L + 1 + i, i in [0, 2L - 1)
        let first = n as isize - size as isize + 1;
        let mut c = 0;
        while c < d {
            if c + 1 == d {
                self.block_real(li, n, c);
                break;
            }
            let c2 = (c + 1 < d).then_some(c + 1);
            for i in 0..size {
                let m = first + i as isize;
                self.buf[i] = if i + 1 < size && m >= 0 {
                    let m = m as usize;
                    let re = self.x[m * d + c];
                    let im = c2.map_or(0.0, |c2| self.x[m * d + c2]);
                    Complex64::new(re, im)
                } else {
                    Complex64::new(0.0, 0.0)
                };
            }
            level
                .forward
                .process_with_scratch(&mut self.buf, &mut self.scratch);
            for (b, w) in self.buf.iter_mut().zip(&level.weights_hat) {
                *b *= w;
            }
            level
                .inverse
                .process_with_scratch(&mut self.buf, &mut self.scratch);
            // target n + t is output p = t + L - 1
            for t in 0..len {
                let v = self.buf[t + len - 1];
                self.acc[(n + t) * d + c] += v.re;
                if let Some(c2) = c2 {
                    self.acc[(n + t) * d + c2] += v.im;
                }
            }
            c += 2;
        }
    }

    /// As [`History::block`] for the single real component `c`, with a real FFT of size `2L`
    /// done as a complex FFT of size `L` (even samples in the real part, odd in the imaginary
    /// part; the standard split into even/odd spectra `E_k`, `O_k`, `X_k = E_k + w^k O_k`):
    /// half the cost of the complex transform.
    fn block_real(&mut self, li: usize, n: usize, c: usize) {
        let d = self.dim;
        let len = self.levels[li].len;
        let level = self.levels[li]
            .real
            .as_ref()
            .expect("odd dim has the real path");
        let size = 2 * len;
        self.buf.resize(size + 1, Complex64::new(0.0, 0.0));
        let scratch_len = level
            .half_forward
            .get_inplace_scratch_len()
            .max(level.half_inverse.get_inplace_scratch_len());
        self.scratch.resize(scratch_len, Complex64::new(0.0, 0.0));
        let first = n as isize - size as isize + 1;
        let src = |i: usize| -> f64 {
            let m = first + i as isize;
            if i + 1 < size && m >= 0 {
                self.x[m as usize * d + c]
            } else {
                0.0
            }
        };
        let (z, y) = self.buf.split_at_mut(len);
        for (k, zk) in z.iter_mut().enumerate() {
            *zk = Complex64::new(src(2 * k), src(2 * k + 1));
        }
        level
            .half_forward
            .process_with_scratch(z, &mut self.scratch);
        // spectrum of the real sources, bins 0..=len, times the weights
        let half = Complex64::new(0.5, 0.0);
        let mhalf_i = Complex64::new(0.0, -0.5);
        for k in 0..len {
            let zc = z[(len - k) % len].conj();
            let e = (z[k] + zc) * half;
            let o = (z[k] - zc) * mhalf_i;
            y[k] = (e + level.twiddles[k] * o) * level.weights_half[k];
            if k == 0 {
                y[len] = (e - o) * level.weights_half[len];
            }
        }
        // back to even/odd samples: E_k = (Y_k + conj Y_{L-k})/2, O_k = (Y_k - conj Y_{L-k})/2 w^-k
        for k in 0..len {
            let yc = y[len - k].conj();
            let e = (y[k] + yc) * half;
            let o = (y[k] - yc) * half * level.twiddles[k].conj();
            z[k] = e + Complex64::new(-o.im, o.re);
        }
        level
            .half_inverse
            .process_with_scratch(z, &mut self.scratch);
        // output p = t + L - 1 is sample p of the real result: even p in re, odd p in im
        for t in 0..len {
            let p = t + len - 1;
            let v = if p.is_multiple_of(2) {
                z[p / 2].re
            } else {
                z[p / 2].im
            };
            self.acc[(n + t) * d + c] += v;
        }
    }
}

/// `Some(alpha)` if `w` (at least `soe::NEAR` long) are the Grunwald-Letnikov weights of an order
/// `0 < alpha < 1`, i.e. `w_0 = 1`, `w_1 = -alpha` and `w_j = (1 - (1+alpha)/j) w_{j-1}` exactly
/// (the recurrence of [`super::grunwald_letnikov_weights`]) for `j < soe::NEAR`.
fn gl_order(w: &[f64]) -> Option<f64> {
    if w.len() <= soe::NEAR || w[0] != 1.0 {
        return None;
    }
    let alpha = -w[1];
    if !(alpha > 0.0 && alpha < 1.0) {
        return None;
    }
    (2..soe::NEAR)
        .all(|j| w[j] == (1.0 - (1.0 + alpha) / j as f64) * w[j - 1])
        .then_some(alpha)
}

/// Peak bytes of the history of `steps` steps of `states` values each in `mode`, as allocated by
/// [`History::new`] / [`History::grunwald_letnikov`] and their pushes (an upper bound within a
/// few kB; the caller adds the stepper's own weight vector when it passes one to
/// [`History::new`]):
/// - `Direct`: the weights `8 (N+1)` and the sources `8 N d`.
/// - `Fast`: the weights, the sources and the accumulator (up to `8 (N + L) d`, `L` the largest
///   level, `< N`), and per level `L = 64 2^l < N+1` the spectra: `32 L` (complex path, `d >= 2`)
///   and `32 L` (real path, `d` odd: spectrum and twiddles), plus the rustfft plans, taken as
///   `32 size` each (twiddles `16 size` and as much again for the sub-plans; calibrated against
///   the measured peak RSS: 199 MB at 1e6 steps, `d = 2`, whole run, against 216 MB here).
/// - `Soe`: `8 (2K + K d + NEAR d + NEAR)` (`K` exponentials), independent of `N` but for `log N`.
pub fn history_bytes(steps: u64, states: u64, mode: HistoryMode) -> u64 {
    let n = steps;
    let d = states.max(1);
    match mode {
        HistoryMode::Direct => 8 * (n + 1) + 8 * n * d,
        HistoryMode::Soe => {
            let k = soe::exponential_count(steps as usize) as u64;
            let near = soe::NEAR as u64;
            8 * (2 * k + k * d + near * d + near)
        }
        // Fast as its largest case, the FFT ([`HistoryMode::resolved`] says which it is)
        HistoryMode::Fft | HistoryMode::Fast => {
            let mut bytes = 8 * (n + 1) + 8 * n * d;
            let mut len = DIRECT_LAGS as u64;
            let mut top = 0;
            while len < n + 1 {
                if d >= 2 {
                    bytes += 32 * len + 2 * 32 * (2 * len);
                }
                if d % 2 == 1 {
                    bytes += 16 * (len + 1) + 16 * len + 2 * 32 * len;
                }
                top = len;
                len *= 2;
            }
            bytes + 8 * (n + top) * d + 16 * (2 * top + 1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fractional::grunwald_letnikov_weights;

    /// Online run with feedback (the next source depends on the lag sum, as in a stepper).
    fn online(mut h: History, steps: usize) -> Vec<f64> {
        let d = h.dim();
        let mut out = vec![0.0; d];
        let mut x = vec![0.0; d];
        let mut sums = Vec::with_capacity(steps * d);
        for n in 0..steps {
            h.lag_sum(&mut out);
            for (c, xv) in x.iter_mut().enumerate() {
                *xv = (1e-3 * n as f64 + c as f64).sin() - 0.1 * out[c];
            }
            sums.extend_from_slice(&out);
            h.push(&x);
        }
        sums
    }

    /// Soe against the direct oracle at 1e4 steps: `|soe - direct| <= eps_w max|x|`
    /// (soe module docs; `max|x| <= 1.2` here), plus round-off `K eps`.
    #[test]
    fn soe_matches_direct() {
        let steps = 10_000;
        for (alpha, dim) in [(0.5, 1), (0.3, 2), (0.9, 3)] {
            let w = grunwald_letnikov_weights(alpha, steps);
            let direct = online(History::new(w.clone(), dim, HistoryMode::Direct), steps);
            let soe = online(History::new(w, dim, HistoryMode::Soe), steps);
            let lean = online(
                History::grunwald_letnikov(alpha, steps, dim, HistoryMode::Soe),
                steps,
            );
            let bound = 1.2 * soe::WEIGHT_TOLERANCE + 1e3 * f64::EPSILON;
            for sums in [&soe, &lean] {
                let err = direct
                    .iter()
                    .zip(sums)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                eprintln!("alpha {alpha} dim {dim}: |soe - direct| = {err:.2e}");
                assert!(err <= bound, "alpha {alpha} dim {dim}: {err:e} > {bound:e}");
            }
        }
    }

    /// The FFT history after dropping the unused path gives the same sums as the direct one.
    #[test]
    fn fast_matches_direct() {
        let steps = 5_000;
        for dim in [1, 2, 3] {
            let w = grunwald_letnikov_weights(0.5, steps);
            let direct = online(History::new(w.clone(), dim, HistoryMode::Direct), steps);
            let fast = online(History::new(w, dim, HistoryMode::Fft), steps);
            let err = direct
                .iter()
                .zip(&fast)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-13, "dim {dim}: {err:e}");
        }
    }

    #[test]
    fn soe_memory_is_bounded() {
        let small = history_bytes(1_000_000, 2, HistoryMode::Soe);
        let big = history_bytes(100_000_000, 2, HistoryMode::Soe);
        assert!(big < 32_000 && big - small < 4_000, "{small} {big}");
        assert!(history_bytes(1_000_000, 2, HistoryMode::Fft) > 40_000_000);
    }
}
