//! The cost of `summary.json`'s `estimated_error` (`flexlink::estimate`, issue 17 item 4): the
//! coarse Richardson run against the whole run (`flexlink::run::run`, which includes it), on the
//! shipped scenarios at their own steps and durations, stepped as `run` steps them (every step
//! kept for an open loop's energy check). `estimate-all`: the coarse run recording every sample
//! the fine one has; `estimate-kept`: only those at the user's `output.every` (what `run`
//! does). Report: `estimate / run`. Each run is
//! `O(N)` in its `N` steps (`O(N log N)` with the fractional history), the estimate `O(N / r)`
//! plus one `O(N / every)` pass over the kept samples.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexlink::integrate::NoObserver;
use flexlink::scenario::{load, Source};
use std::path::Path;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("estimate");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(4));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    for name in [
        "seed-eb-fractional.toml",
        "timoshenko-kv-arm.toml",
        "quanser-closed-loop.toml",
    ] {
        let scn = load(&Source::read(&dir.join(name)).unwrap(), &[]).unwrap();
        g.bench_with_input(BenchmarkId::new("run", name), &scn, |b, scn| {
            b.iter(|| flexlink::run::run(scn, &mut NoObserver).unwrap())
        });
        // as `run` steps it: every step kept for the energy check of an open loop
        let mut sim = flexlink::build::simulation(&scn).unwrap();
        let every = sim.options.every;
        if sim.control.is_none() {
            sim.options.every = 1;
        }
        let series = sim.run(&mut NoObserver).unwrap();
        // the coarse run recording every sample the fine series has (before) ...
        g.bench_with_input(BenchmarkId::new("estimate-all", name), &sim, |b, sim| {
            b.iter(|| flexlink::estimate::estimated_error(sim, &series))
        });
        // ... and only the samples the user keeps (what `run` does)
        g.bench_with_input(BenchmarkId::new("estimate-kept", name), &sim, |b, sim| {
            b.iter(|| flexlink::estimate::estimated_error_kept(sim, &series, every))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
