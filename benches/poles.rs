//! Closed-loop poles for any joint order (issue 18): the time of `modes --poles` (mode solve
//! and pole finder, through the library as the command calls it) with 5, 45 and 100 modes at
//! orders that are and are not small-denominator fractions (eb-fractional; timoshenko-kv with
//! 5, 20 and 45 modes, joint damping 0.1 and 0.5), the pole finder alone, and the
//! cost of `simulate` (which computes the poles for `poles.csv`) at 100 random orders in
//! `(0, 1)` against the run at `alpha = 1/2` (printed as the largest ratio; issue 18: at most
//! 1.5). Group "modes --poles closed loop" (issue 12 item 6): the same command on a loop, a PID
//! with tip feedback around the fractional damper (eb-fractional 5 and 45 modes, timoshenko-kv
//! 5, 20 and 45 modes). Run: `cargo bench --bench poles`.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use flexlink::integrate::NoObserver;
use flexlink::scenario::{self, Scenario, Source};
use flexlink::{build, run};
use std::path::Path;
use std::time::{Duration, Instant};

fn scenario_with(sets: &[String]) -> Scenario {
    scenario_from("scenarios/seed-eb-fractional.toml", sets)
}

fn scenario_from(file: &str, sets: &[String]) -> Scenario {
    let src = Source::read(Path::new(file)).unwrap();
    scenario::load(&src, sets).unwrap()
}

/// What `modes --poles` computes: the mode set, the linear arm, its poles.
fn modes_poles(scn: &Scenario) -> usize {
    let set = build::mode_set(scn).unwrap();
    let arm = build::linear_arm(scn, &set).unwrap();
    arm.try_poles().unwrap().len()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("modes --poles");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for count in [5usize, 45, 100] {
        for order in ["0.5", "0.7904", "0.123456"] {
            let scn = scenario_with(&[
                format!("modes.count={count}"),
                format!("joint.order={order}"),
                "joint.stiffness=7".into(),
            ]);
            g.bench_with_input(
                BenchmarkId::new(format!("{count} modes"), order),
                &scn,
                |b, scn| b.iter(|| modes_poles(black_box(scn))),
            );
            let set = build::mode_set(&scn).unwrap();
            let arm = build::linear_arm(&scn, &set).unwrap();
            g.bench_with_input(
                BenchmarkId::new(format!("poles only, {count} modes"), order),
                &arm,
                |b, arm| b.iter(|| arm.try_poles().unwrap().len()),
            );
        }
    }
    // timoshenko-kv (dense Kelvin-Voigt damping, the overdamped high modes on the cut)
    // with the golden joint (d = 0.1) and the review's (d = 0.5: zeros next to the cut)
    for (count, d) in [(5usize, "0.1"), (20, "0.1"), (45, "0.1"), (45, "0.5")] {
        for order in ["0.5", "0.8", "0.7904", "0.123456"] {
            let scn = scenario_from(
                "scenarios/timoshenko-kv-arm.toml",
                &[
                    format!("modes.count={count}"),
                    format!("joint.order={order}"),
                    "joint.stiffness=2".into(),
                    format!("joint.damping={d}"),
                ],
            );
            g.bench_with_input(
                BenchmarkId::new(format!("timoshenko-kv, {count} modes, d {d}"), order),
                &scn,
                |b, scn| b.iter(|| modes_poles(black_box(scn))),
            );
            if count == 45 {
                let set = build::mode_set(&scn).unwrap();
                let arm = build::linear_arm(&scn, &set).unwrap();
                g.bench_with_input(
                    BenchmarkId::new(
                        format!("timoshenko-kv poles only, {count} modes, d {d}"),
                        order,
                    ),
                    &arm,
                    |b, arm| b.iter(|| arm.try_poles().unwrap().len()),
                );
            }
        }
    }
    g.finish();
    simulate_ratio();
}

/// `simulate` (0.2 s of the seed arm at step 1e-4, poles included) at 100 random orders in
/// `(0, 1)`: the best of 3 wall times of each against the best of 5 at `alpha = 1/2`.
fn simulate_ratio() {
    let missing = std::cell::RefCell::new(Vec::new());
    let time = |order: f64, reps: usize| -> f64 {
        let scn = scenario_with(&[
            format!("joint.order={order}"),
            "simulation.duration=0.2".into(),
        ]);
        (0..reps)
            .map(|_| {
                let t = Instant::now();
                let r = run::run(&scn, &mut NoObserver).unwrap();
                if r.poles.is_none() {
                    missing.borrow_mut().push(order);
                }
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let base = time(0.5, 5);
    // a fixed linear congruential sequence, so the orders are the same on every run
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let mut worst = (0.0, 0.0);
    for _ in 0..100 {
        x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        let order = ((x >> 11) as f64 / (1u64 << 53) as f64).clamp(1e-3, 0.999);
        let r = time(order, 3) / base;
        if r > worst.0 {
            worst = (r, order);
        }
    }
    println!(
        "simulate at 100 random orders: alpha = 1/2 takes {:.1} ms; the slowest order, {:.6}, \
         takes {:.2} x that",
        base * 1e3,
        worst.1,
        worst.0
    );
    let mut missing = missing.into_inner();
    missing.dedup();
    println!("orders whose poles were not computed (simulate succeeded): {missing:?}");
}

/// The PID + tip feedback law appended to a shipped scenario, with a step reference (gains as
/// in tests/physics/loop_grid.rs).
const PID_TIP: &str =
    "\n[control]\nlaw = \"pid\"\nkp = 4.0\nki = 3.0\nkd = 0.3\ntip_gain = 20.0\n\n\
                       [reference]\nkind = \"step\"\namplitude = 0.1\n";

/// What `modes --poles` computes on a closed loop around a fractional damper: the mode set
/// and the loop's poles ([`build::fractional_loop_poles`], the zeros of `1 + K_L G + H`).
fn loop_poles(scn: &Scenario) -> usize {
    let set = build::mode_set(scn).unwrap();
    build::fractional_loop_poles(scn, &set)
        .unwrap()
        .unwrap()
        .len()
}

fn closed_loop(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("modes --poles closed loop");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (file, count, joint) in [
        (
            "seed-eb-fractional.toml",
            5usize,
            ["joint.stiffness=2", "joint.damping=0.5"],
        ),
        (
            "seed-eb-fractional.toml",
            45,
            ["joint.stiffness=2", "joint.damping=0.5"],
        ),
        (
            "timoshenko-kv-arm.toml",
            5,
            ["joint.stiffness=7", "joint.damping=0.5"],
        ),
        (
            "timoshenko-kv-arm.toml",
            20,
            ["joint.stiffness=7", "joint.damping=0.5"],
        ),
        (
            "timoshenko-kv-arm.toml",
            45,
            ["joint.stiffness=7", "joint.damping=0.5"],
        ),
    ] {
        let text = std::fs::read_to_string(Path::new("scenarios").join(file)).unwrap();
        let path = dir.path().join(file);
        std::fs::write(&path, format!("{text}{PID_TIP}")).unwrap();
        let model = file.split('.').next().unwrap();
        for order in ["0.5", "0.7904", "0.123456"] {
            let mut sets = vec![
                format!("modes.count={count}"),
                format!("joint.order={order}"),
            ];
            sets.extend(joint.iter().map(|s| s.to_string()));
            let scn = scenario::load(&Source::read(&path).unwrap(), &sets).unwrap();
            g.bench_with_input(
                BenchmarkId::new(format!("{model}, {count} modes, pid + tip"), order),
                &scn,
                |b, scn| b.iter(|| loop_poles(black_box(scn))),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench, closed_loop);
criterion_main!(benches);
