//! Linear timoshenko-kv model, alpha = 1, 10 flexible modes (22 states), 1e6 steps with the
//! exact propagator (issue 5 "Speed": target about 0.5 s or less). Three measurements:
//! - `simulate_1e6_steps`: the whole run through `integrate::timoshenko_kv::simulate`
//!   (propagator set-up, bang-bang input sampled twice per step, first and last samples kept);
//! - `propagator_1e6_steps`: the bare `ExactPropagator::step` loop;
//! - `matvec_1e6`: 1e6 products of a 22 x 22 matrix with a vector (nalgebra gemv), the floor
//!   "one matrix-vector product per step" is measured against.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use flexlink::beam::{Link, RootBoundary, Theory};
use flexlink::fractional::HistoryMode;
use flexlink::integrate::timoshenko_kv::{simulate, ExactPropagator};
use flexlink::integrate::{InitialState, NoObserver};
use flexlink::integrate::{Method, StepOptions};
use flexlink::model::eb_fractional::{Derivative, FractionalJoint};
use flexlink::model::input::Input;
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use nalgebra::{DMatrix, DVector};

const STEPS: usize = 1_000_000;

fn model() -> TimoshenkoKvModel {
    model_with(10, 7.15e6, 0.5, 0.01)
}

/// The bench link with `count` flexible modes, Kelvin-Voigt `kv`, air damping `air` and a
/// viscous joint damper `d`.
fn model_with(count: usize, kv: f64, air: f64, d: f64) -> TimoshenkoKvModel {
    let link = Link {
        length: 0.5,
        density: 2700.0,
        youngs_modulus: 70e9,
        area: 1e-4,
        second_moment: 0.02 * 0.005f64.powi(3) / 12.0,
        shear_modulus: 26e9,
        shear_coefficient: 5.0 / 6.0,
        theory: Theory::Timoshenko,
        hub_inertia: 0.002,
        tip_mass: 0.1,
        tip_inertia: 0.0,
        root: RootBoundary::Pinned,
    };
    let set = flexlink::modes::solve_exact(&link, count, 0.0).unwrap();
    let joint = FractionalJoint {
        stiffness: 2.0,
        damping: d,
        order: 1.0,
    };
    TimoshenkoKvModel::new(&set, kv, air, joint, Derivative::Caputo).unwrap()
}

fn bench(c: &mut Criterion) {
    let m = model();
    let input = Input::BangBang {
        amplitude: 0.5,
        start: 0.0,
        duration: 0.4,
    };
    let h = 1e-5;
    let opts = StepOptions {
        step: h,
        duration: STEPS as f64 * h,
        method: Method::Exact,
        history: HistoryMode::Fast,
        every: STEPS,
    };
    let init = InitialState::at_rest(m.mode_count());
    let mut g = c.benchmark_group("linear_alpha1_10modes");
    g.sample_size(10);
    g.bench_function("simulate_1e6_steps", |b| {
        b.iter(|| simulate(&m, &input, &init, &opts, &mut NoObserver).unwrap())
    });
    let ss = m.state_space();
    let prop = ExactPropagator::new(&ss, &m.balancing_scale(), h);
    g.bench_function("propagator_setup", |b| {
        b.iter(|| ExactPropagator::new(black_box(&ss), &m.balancing_scale(), h))
    });
    g.bench_function("propagator_1e6_steps", |b| {
        b.iter(|| {
            let mut y = vec![0.0; prop.dim()];
            let mut z = vec![0.0; prop.dim()];
            for _ in 0..STEPS {
                prop.step(&y, black_box(0.5), black_box(0.0), &mut z);
                std::mem::swap(&mut y, &mut z);
            }
            y
        })
    });
    let a = DMatrix::<f64>::from_fn(22, 22, |i, j| 1e-3 * ((i * 22 + j) as f64).sin());
    g.bench_function("matvec_1e6", |b| {
        b.iter(|| {
            let mut x = DVector::<f64>::from_element(22, 1.0);
            let mut y = DVector::<f64>::zeros(22);
            for _ in 0..STEPS {
                y.gemv(1.0, &a, &x, 0.0);
                std::mem::swap(&mut x, &mut y);
            }
            x
        })
    });
    g.finish();
}

/// Issue 14 item 6: the exact propagator at 40 flexible modes (82 states), 1e5 steps, undamped
/// (modal 2 x 2 blocks) and with Kelvin-Voigt damping (dense), each against the forced dense
/// propagator (`ExactPropagator::with_blocks(.., false)`), in one run: the ratios are the
/// figures.
fn bench_blocks(c: &mut Criterion) {
    const N: usize = 100_000;
    let h = 1e-5;
    let mut g = c.benchmark_group("exact_propagator_40modes_1e5_steps");
    g.sample_size(10);
    for (name, kv, air, d) in [
        ("undamped", 0.0, 0.0, 0.0),
        ("kelvin_voigt", 7.15e6, 0.5, 0.0),
    ] {
        let m = model_with(40, kv, air, d);
        let ss = m.state_space();
        for blocks in [true, false] {
            let prop = ExactPropagator::with_blocks(&ss, &m.balancing_scale(), h, blocks);
            let label = format!("{name}/{}", if blocks { "auto" } else { "dense" });
            g.bench_function(label, |b| {
                b.iter(|| {
                    let mut y = vec![0.0; prop.dim()];
                    let mut z = vec![0.0; prop.dim()];
                    for _ in 0..N {
                        prop.step(&y, black_box(0.5), black_box(0.0), &mut z);
                        std::mem::swap(&mut y, &mut z);
                    }
                    y
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, bench_blocks);
criterion_main!(benches);
