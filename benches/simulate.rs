//! Simulation of a seed-like arm (rigid + 4 flexible modes, omega 50..3000 rad/s) with the
//! fractional joint (alpha = 0.5), fast history. Target: 1e6 steps in about 2 s (release).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexlink::fractional::HistoryMode;
use flexlink::integrate::{simulate, InitialState, Method, NoObserver, StepOptions};
use flexlink::model::eb_fractional::{Derivative, EbFractionalModel, FractionalJoint};
use flexlink::model::input::Input;
use std::time::Duration;

fn arm() -> EbFractionalModel {
    EbFractionalModel {
        omega: vec![0.0, 52.0, 310.0, 980.0, 3000.0],
        damping_ratio: vec![0.0, 0.01, 0.01, 0.01, 0.01],
        root_slope: vec![1.0, 3.1, 5.2, 7.3, 9.4],
        tip_displacement: vec![0.96, -0.5, 0.45, -0.4, 0.38],
        modal_mass: 0.2,
        length: 0.96,
        joint: FractionalJoint {
            stiffness: 5.0,
            damping: 0.3,
            order: 0.5,
        },
        derivative: Derivative::Caputo,
    }
}

fn bench(c: &mut Criterion) {
    let model = arm();
    let input = Input::BangBang {
        amplitude: 0.5,
        start: 0.0,
        duration: 0.5,
    };
    let init = InitialState::at_rest(model.mode_count());
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    let cases: [(Method, usize); 4] = [
        (Method::Trapezoidal, 1_000_000),
        (Method::Gl, 1_000_000),
        (Method::Trapezoidal, 100_000),
        (Method::GlStateSpace, 100_000),
    ];
    for (method, steps) in cases {
        let opts = StepOptions {
            step: 1e-5,
            duration: steps as f64 * 1e-5,
            method,
            history: HistoryMode::Fast,
            every: 10,
        };
        g.bench_with_input(BenchmarkId::new(method.name(), steps), &opts, |b, o| {
            b.iter(|| simulate(&model, &input, &init, o, &mut NoObserver).unwrap())
        });
    }
    // a hub that starts moving: the trapezoidal stepper adds starting weights (one FFT
    // convolution per exponent at set-up)
    let mut moving = init.clone();
    moving.dq[0] = 0.1;
    let opts = StepOptions {
        step: 1e-5,
        duration: 10.0,
        method: Method::Trapezoidal,
        history: HistoryMode::Fast,
        every: 10,
    };
    g.bench_function("trapezoidal-moving/1000000", |b| {
        b.iter(|| simulate(&model, &input, &moving, &opts, &mut NoObserver).unwrap())
    });
    g.finish();
}

/// The rotating-frame steppers (issue 14 item 7): the spin-up of scenarios/spin-up.toml
/// (clamped hub, 3000 steps of 0.01 s) and a pinned slew of the template timoshenko-kv arm
/// (3000 steps of 1e-5 s, bang-bang 0.5 N m, Kelvin-Voigt, a joint spring and a viscous or a
/// fractional damper), at 16 and 32 flexible modes: the cost ratio 32 / 16 is the figure.
fn nonlinear(c: &mut Criterion) {
    use flexlink::beam::{Link, RootBoundary, Theory};
    use flexlink::integrate::nonlinear::{
        simulate_clamped, simulate_pinned_nonlinear, RotatingInitial,
    };
    use flexlink::model::rotating::{RotatingModel, RotatingParameters};
    use flexlink::modes::solve_exact;
    let spin_beam = Link {
        length: 8.0,
        density: 2766.67,
        youngs_modulus: 68.952e9,
        area: 7.2968e-5,
        second_moment: 8.2189e-9,
        shear_modulus: 26.0e9,
        shear_coefficient: 5.0 / 6.0,
        theory: Theory::EulerBernoulli,
        hub_inertia: 0.0,
        tip_mass: 0.0,
        tip_inertia: 0.0,
        root: RootBoundary::Clamped,
    };
    let template = Link {
        length: 0.5,
        density: 7850.0,
        youngs_modulus: 200e9,
        area: 0.02 * 0.005,
        second_moment: 0.02 * 0.005f64.powi(3) / 12.0,
        shear_modulus: 77e9,
        shear_coefficient: 0.85,
        theory: Theory::Timoshenko,
        hub_inertia: 0.002,
        tip_mass: 0.1,
        tip_inertia: 1e-5,
        root: RootBoundary::Pinned,
    };
    let params = |kd: f64, c: f64, d: f64, order: f64| RotatingParameters {
        kelvin_voigt: kd,
        air_damping: 0.0,
        joint_stiffness: c,
        joint_damping: d,
        joint_order: order,
        derivative: Derivative::Caputo,
        geometric_stiffening: true,
        nonlinear: true,
    };
    let mut g = c.benchmark_group("nonlinear");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3));
    for n in [16, 32] {
        let set = solve_exact(&spin_beam, n, 0.0).unwrap();
        let model = RotatingModel::new(&set, &params(0.0, 0.0, 0.0, 1.0)).unwrap();
        let spin = Input::SpinUp {
            rate: 4.0,
            ramp_time: 15.0,
            start: 0.0,
        };
        let opts = StepOptions {
            step: 0.01,
            duration: 30.0,
            method: Method::ImplicitMidpoint,
            history: HistoryMode::Fast,
            every: 1,
        };
        g.bench_function(BenchmarkId::new("spin-up", n), |b| {
            b.iter(|| {
                simulate_clamped(
                    &model,
                    &spin,
                    &RotatingInitial::at_rest(n),
                    opts,
                    &mut NoObserver,
                )
                .unwrap()
            })
        });
        let set = solve_exact(&template, n, 0.0).unwrap();
        let slew = Input::BangBang {
            amplitude: 0.5,
            start: 0.0,
            duration: 0.02,
        };
        let opts = StepOptions {
            step: 1e-5,
            duration: 0.03,
            every: 10,
            ..opts
        };
        for (name, order) in [("pinned-viscous", 1.0), ("pinned-fractional", 0.5)] {
            let model = RotatingModel::new(&set, &params(2e7, 2.0, 0.05, order)).unwrap();
            g.bench_function(BenchmarkId::new(name, n), |b| {
                b.iter(|| {
                    simulate_pinned_nonlinear(
                        &model,
                        &slew,
                        &RotatingInitial::at_rest(n),
                        opts,
                        &mut NoObserver,
                    )
                    .unwrap()
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, nonlinear);
criterion_main!(benches);
