//! FFT (nested FFT blocks, `history = "fft"`) vs direct history sums (MODEL.md section 2, issue 3 speed targets):
//! an online run of N steps of `lag_sum` + `push` with Grunwald-Letnikov weights, alpha = 0.5.
//! Targets: fast >= 100x faster than direct at 1e5 steps; fast cost growth 1e5 -> 1e6 <= 15x.
//! Issue 14: soe (sum of exponentials, O(log N) memory) time per step at 1e7 steps at most 1.5x
//! its time per step at 1e5 (compare `soe/1e7` / 100 with `soe/1e5`), and at 1e6 steps not slower
//! than `fast/1e6`. The Soe history is built inside the timed loop, as a stepper builds it.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexlink::fractional::{grunwald_letnikov_weights, History, HistoryMode};
use std::hint::black_box;
use std::time::Duration;

fn online(weights: &[f64], dim: usize, steps: usize, mode: HistoryMode) -> f64 {
    run(History::new(weights.to_vec(), dim, mode), steps)
}

fn run(mut h: History, steps: usize) -> f64 {
    let dim = h.dim();
    let mut out = vec![0.0; dim];
    let mut x = vec![0.0; dim];
    let mut acc = 0.0;
    for n in 0..steps {
        h.lag_sum(&mut out);
        for (c, xv) in x.iter_mut().enumerate() {
            *xv = (1e-3 * n as f64 + c as f64).sin() - 0.1 * out[c];
        }
        acc += out[0];
        h.push(&x);
    }
    acc
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("history");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for &n in &[10_000usize, 100_000, 1_000_000] {
        let w = grunwald_letnikov_weights(0.5, n);
        g.bench_with_input(BenchmarkId::new("fast", n), &n, |b, &n| {
            b.iter(|| online(black_box(&w), 1, n, HistoryMode::Fft))
        });
        if n <= 100_000 {
            g.bench_with_input(BenchmarkId::new("direct", n), &n, |b, &n| {
                b.iter(|| online(black_box(&w), 1, n, HistoryMode::Direct))
            });
        }
    }
    for &n in &[100_000usize, 1_000_000, 10_000_000] {
        for dim in [1, 2] {
            g.bench_with_input(BenchmarkId::new(format!("soe-dim{dim}"), n), &n, |b, &n| {
                b.iter(|| {
                    run(
                        History::grunwald_letnikov(0.5, black_box(n), dim, HistoryMode::Soe),
                        n,
                    )
                })
            });
        }
    }
    let n = 1_000_000;
    let w = grunwald_letnikov_weights(0.5, n);
    g.bench_with_input(BenchmarkId::new("fast-dim2", n), &n, |b, &n| {
        b.iter(|| online(black_box(&w), 2, n, HistoryMode::Fft))
    });
    // vector history (gl-state-space of a rigid + 4 mode arm: 20 states)
    let n = 100_000;
    let w = grunwald_letnikov_weights(0.5, n);
    g.bench_with_input(BenchmarkId::new("fast-dim20", n), &n, |b, &n| {
        b.iter(|| online(black_box(&w), 20, n, HistoryMode::Fft))
    });
    g.bench_with_input(BenchmarkId::new("soe-dim20", n), &n, |b, &n| {
        b.iter(|| online(black_box(&w), 20, n, HistoryMode::Soe))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
