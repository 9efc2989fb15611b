//! Fractional weights and history sums against answers computed another way (MODEL.md section 2).

#![allow(clippy::needless_range_loop)]

use crate::common::orders::observed_orders;
use flexlink::fractional::{
    binomial_series, gamma, grunwald_letnikov_weights, power_derivative, trapezoidal_weights,
    History, HistoryMode, StartingWeights,
};

const EPS: f64 = f64::EPSILON;

#[test]
fn grunwald_letnikov_weights_are_signed_binomials() {
    // Closed form b_j = (-1)^j binom(alpha, j) = Gamma(j - alpha) / (Gamma(-alpha) Gamma(j + 1)).
    // Tolerance: the Lanczos Gamma has relative error ~1e-15, amplified by the power t^(x+1/2)
    // with x ~ 100 to ~1e-13; the recurrence accumulates j eps ~ 2e-14.
    for alpha in [0.3, 0.5, 0.8] {
        let b = grunwald_letnikov_weights(alpha, 100);
        for (j, bj) in b.iter().enumerate() {
            let closed = gamma(j as f64 - alpha) / (gamma(-alpha) * gamma(j as f64 + 1.0));
            assert!(
                (bj - closed).abs() <= 1e-12 * closed.abs(),
                "alpha {alpha} j {j}: {bj} vs {closed}"
            );
        }
        // sum_j b_j -> 0 like n^-alpha / Gamma(1 - alpha)
        let s: f64 = b.iter().sum();
        let tail = 100f64.powf(-alpha) / gamma(1.0 - alpha);
        assert!(
            (s - tail).abs() < 0.02 * tail,
            "alpha {alpha}: {s} vs {tail}"
        );
    }
    assert_eq!(
        grunwald_letnikov_weights(1.0, 4),
        vec![1.0, -1.0, 0.0, 0.0, 0.0]
    );
}

#[test]
fn trapezoidal_weights_match_convolution_of_binomial_series() {
    // (2(1-z)/(1+z))^alpha = 2^alpha (1-z)^alpha (1+z)^-alpha: convolve the two binomial series
    // directly. The direct sum of n+1 products has error <= (n+1) eps sum_j |a_j| |c_{n-j}|; the
    // Miller recurrence is allowed the same.
    let n = 3000;
    for alpha in [0.3, 0.5, 0.8, 1.0] {
        let w = trapezoidal_weights(alpha, n);
        let a = binomial_series(alpha, -1.0, n);
        let c = binomial_series(-alpha, 1.0, n);
        let s = 2f64.powf(alpha);
        let mut worst: f64 = 0.0;
        for k in 0..=n {
            let conv: f64 = (0..=k).map(|j| a[j] * c[k - j]).sum::<f64>() * s;
            let mag: f64 = (0..=k).map(|j| (a[j] * c[k - j]).abs()).sum::<f64>() * s;
            let tol = 2.0 * (k as f64 + 1.0) * EPS * mag;
            assert!(
                (w[k] - conv).abs() <= tol,
                "alpha {alpha} k {k}: {} vs {conv}",
                w[k]
            );
            worst = worst.max((w[k] - conv).abs() / (EPS * mag));
        }
        eprintln!("alpha {alpha}: max |miller - conv| = {worst:.1} eps sum|a||c|");
    }
    assert_eq!(trapezoidal_weights(1.0, 3), vec![2.0, -4.0, 4.0, -4.0]);
}

/// `h^-alpha [sum_j w_{n-j} x_j + starting terms]` at `t = 1` for `x = t^p`, `h = 1/n`.
fn cq_at_one(weights: &[f64], sw: Option<&StartingWeights>, alpha: f64, p: f64, n: usize) -> f64 {
    let h = 1.0 / n as f64;
    let x: Vec<f64> = (0..=n).map(|j| (j as f64 * h).powf(p)).collect();
    let mut s: f64 = (0..=n).map(|j| weights[n - j] * x[j]).sum();
    if let Some(sw) = sw {
        for k in 1..=sw.count() {
            s += sw.weight(n, k) * x[k];
        }
    }
    h.powf(-alpha) * s
}

#[test]
fn derivative_of_powers_converges_with_the_theoretical_orders() {
    // D^alpha t^p (t = 1) = Gamma(p+1)/Gamma(p+1-alpha). Grids n = 400 .. 3200.
    let ns = [400, 800, 1600, 3200];
    let alpha = 0.5;
    let exact = |p: f64| power_derivative(alpha, p, 1.0);
    let run = |w: &dyn Fn(usize) -> Vec<f64>, sw: bool, p: f64| -> Vec<f64> {
        let errs: Vec<f64> = ns
            .iter()
            .map(|&n| {
                let weights = w(n);
                let starting =
                    sw.then(|| StartingWeights::new(&weights, alpha, &[1.0, 2.0, 3.0 - alpha]));
                (cq_at_one(&weights, starting.as_ref(), alpha, p, n) - exact(p)).abs()
            })
            .collect();
        let o = observed_orders(&errs);
        eprintln!("p = {p}, starting weights {sw}: errors {errs:?} orders {o:.3?}");
        o
    };
    let gl = |n| grunwald_letnikov_weights(alpha, n);
    let tr = |n| trapezoidal_weights(alpha, n);
    // Grunwald-Letnikov: first order for t and t^2 (error c1 h + O(h^2); the order estimate is
    // off by O(h) relative, < 0.05 at these n).
    for p in [1.0, 2.0] {
        for o in run(&gl, false, p) {
            assert!((o - 1.0).abs() < 0.05, "GL p={p}: order {o}");
        }
    }
    // Trapezoidal CQ without starting weights: order 2 for t^2 and t^3 (no alternating term for
    // even powers; for t^3 it is O(h^(4 - 2 alpha)) = O(h^3)), but for t only
    // 2 - 2 alpha = 1 (the alternating tail of the weights).
    for p in [2.0, 3.0] {
        for o in run(&tr, false, p) {
            assert!((o - 2.0).abs() < 0.1, "trapezoidal p={p}: order {o}");
        }
    }
    for o in run(&tr, false, 1.0) {
        assert!(
            (o - (2.0 - 2.0 * alpha)).abs() < 0.1,
            "trapezoidal p=1: order {o}"
        );
    }
    // With starting weights for {1, 2, 3 - alpha}: those powers are exact (to the rounding of
    // sum |w| x ~ n^alpha eps, times h^-alpha), and t^3 and t^(4 - alpha) converge at order 2.
    for &n in &ns {
        let weights = tr(n);
        let sw = StartingWeights::new(&weights, alpha, &[1.0, 2.0, 3.0 - alpha]);
        for p in [1.0, 2.0, 3.0 - alpha] {
            let e = (cq_at_one(&weights, Some(&sw), alpha, p, n) - exact(p)).abs();
            let tol = 1e3 * EPS * (n as f64).powf(2.0 * alpha);
            assert!(e <= tol, "n {n} p {p}: error {e:e} > {tol:e}");
        }
    }
    for p in [3.0, 4.0 - alpha] {
        for o in run(&tr, true, p) {
            assert!(
                (o - 2.0).abs() < 0.1,
                "trapezoidal+starting p={p}: order {o}"
            );
        }
    }
}

#[test]
fn starting_weights_fft_path_matches_direct_sums() {
    // The residual sums sum_j w_{n-j} j^gamma are taken by FFT for n > 256: compare the weights
    // against those from direct sums. Both solve the same 3x3 system V W = r; the FFT sum has
    // error ~ eps log2(size) |w|_2 |x|_2 (x_j = j^gamma), carried into W by V^-1. (This error is
    // as large as the rounding of the history sum the weights correct: see StartingWeights.)
    let n = 3000;
    for alpha in [0.3, 0.8] {
        let w = trapezoidal_weights(alpha, n);
        let ex = [1.0, 2.0, 3.0 - alpha];
        let sw = StartingWeights::new(&w, alpha, &ex);
        for m in [300, 1000, 2999, 3000] {
            let mut mat = [[0.0; 3]; 3];
            let mut rhs = [0.0; 3];
            for (e, &g) in ex.iter().enumerate() {
                for k in 1..=3 {
                    mat[e][k - 1] = (k as f64).powf(g);
                }
                let direct: f64 = (0..=m).map(|j| w[m - j] * (j as f64).powf(g)).sum();
                rhs[e] = power_derivative(alpha, g, m as f64) - direct;
            }
            let v = nalgebra::Matrix3::from_fn(|r, c| mat[r][c]);
            let vinv = v.try_inverse().unwrap();
            let x = vinv * nalgebra::Vector3::from_row_slice(&rhs);
            // |delta W| <= |V^-1|_max sum_e |delta S_e|, |delta S_e| <= 10 eps log2(size) |w|_2 |j^g_e|_2
            let wnorm: f64 = w.iter().map(|v| v * v).sum::<f64>().sqrt();
            let size = (2 * (n + 1)).next_power_of_two() as f64;
            let tol: f64 = ex
                .iter()
                .map(|&g| {
                    let xnorm: f64 = (0..=n)
                        .map(|j| (j as f64).powf(2.0 * g))
                        .sum::<f64>()
                        .sqrt();
                    10.0 * EPS * size.log2() * wnorm * xnorm * vinv.amax() * 3.0
                })
                .sum();
            for k in 1..=3 {
                let d = (sw.weight(m, k) - x[k - 1]).abs();
                assert!(d < tol, "alpha {alpha} m {m} k {k}: diff {d:e} > {tol:e}");
            }
        }
    }
}

/// Deterministic pseudo-random numbers in [-1, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn compare_fast_direct(weights: Vec<f64>, dim: usize, steps: usize) -> f64 {
    let mut fast = History::new(weights.clone(), dim, HistoryMode::Fast);
    let mut direct = History::new(weights.clone(), dim, HistoryMode::Direct);
    let mut seed = 7u64;
    let mut xs: Vec<Vec<f64>> = Vec::new();
    let (mut a, mut b) = (vec![0.0; dim], vec![0.0; dim]);
    let mut worst: f64 = 0.0;
    for n in 0..steps {
        fast.lag_sum(&mut a);
        direct.lag_sum(&mut b);
        for c in 0..dim {
            // Bound: direct sum worst case n eps sum|w||x|, FFT c eps log2(N) sum|w||x|.
            let mag: f64 = (1..=n.min(weights.len() - 1))
                .map(|j| (weights[j] * xs[n - j][c]).abs())
                .sum();
            let tol = (n as f64 + 16.0 * (steps as f64).log2()) * EPS * mag + 1e-300;
            let err = (a[c] - b[c]).abs();
            assert!(err <= tol, "n {n} c {c}: fast {} direct {}", a[c], b[c]);
            if mag > 0.0 {
                worst = worst.max(err / (EPS * mag));
            }
        }
        let x: Vec<f64> = (0..dim)
            .map(|c| (0.01 * n as f64 + c as f64).sin() + 0.1 * lcg(&mut seed))
            .collect();
        fast.push(&x);
        direct.push(&x);
        xs.push(x);
    }
    worst
}

#[test]
fn fast_and_direct_history_agree_to_round_off() {
    let n = 4100;
    for (name, w) in [
        ("GL 0.5", grunwald_letnikov_weights(0.5, n)),
        ("trapezoidal 0.7", trapezoidal_weights(0.7, n)),
    ] {
        for dim in [1, 2, 3] {
            let worst = compare_fast_direct(w.clone(), dim, n);
            eprintln!("{name} dim {dim}: max |fast - direct| = {worst:.2} eps sum|w||x|");
        }
    }
    // weights shorter than the run: lags beyond are zero in both
    let worst = compare_fast_direct(grunwald_letnikov_weights(0.4, 300), 1, 1000);
    eprintln!("short weights: {worst:.2}");
}
