//! Mode solver benchmarks: 100 exact Euler-Bernoulli and Timoshenko modes (issues 2 and 4
//! target: well under 50 ms),
//! against the finite-element model of the same link for scale, and `modes --method fem` at its
//! largest count (123 modes on 1000 elements, the `8 (count + 2)` rule; issue 15 item 4: 52 s
//! and > 60 s with the dense reduction, a banded Lanczos now), both theories.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use flexlink::beam::{Link, RootBoundary, Theory};
use flexlink::{fem, modes};

/// The seed arm (L = 0.96 m, aluminium strip 38 x 1.6 mm) on a pinned hub with a tip mass.
fn arm() -> Link {
    Link {
        length: 0.96,
        density: 2710.0,
        youngs_modulus: 70e9,
        area: 6.08332e-5,
        second_moment: 0.0380208 * 0.0016f64.powi(3) / 12.0,
        shear_modulus: 26e9,
        shear_coefficient: 0.85,
        theory: Theory::EulerBernoulli,
        hub_inertia: 0.002,
        tip_mass: 0.2,
        tip_inertia: 1e-4,
        root: RootBoundary::Pinned,
    }
}

fn bench(c: &mut Criterion) {
    let link = arm();
    c.bench_function("exact EB, 100 modes, pinned hub + tip mass", |b| {
        b.iter(|| modes::solve_exact(black_box(&link), 100, 0.0).unwrap())
    });
    c.bench_function("exact EB, 100 modes, joint spring", |b| {
        b.iter(|| modes::solve_exact(black_box(&link), 100, 50.0).unwrap())
    });
    c.bench_function("exact EB, 10 modes", |b| {
        b.iter(|| modes::solve_exact(black_box(&link), 10, 0.0).unwrap())
    });
    let mut timo = link.clone();
    timo.theory = Theory::Timoshenko;
    c.bench_function("exact Timoshenko, 100 modes, pinned hub + tip mass", |b| {
        b.iter(|| modes::solve_exact(black_box(&timo), 100, 0.0).unwrap())
    });
    let mut g = c.benchmark_group("fem");
    g.sample_size(10);
    g.bench_function("FE EB, 100 elements, 10 modes", |b| {
        b.iter(|| fem::solve(black_box(&link), 10, 0.0, 100).unwrap())
    });
    // The CLI's largest fem request: 123 modes, 8 (123 + 2) = 1000 elements.
    g.bench_function("FE EB, 1000 elements, 123 modes", |b| {
        b.iter(|| fem::solve(black_box(&link), 123, 0.0, 1000).unwrap())
    });
    g.bench_function("FE Timoshenko, 1000 elements, 123 modes", |b| {
        b.iter(|| fem::solve(black_box(&timo), 123, 0.0, 1000).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
