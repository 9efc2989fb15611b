//! `flexlink fit` on the worked example of the README (`scenarios/fit-seed-arm.toml` and its
//! synthetic log): the 3-parameter time-domain fit of `c, d, alpha` to a 2 s, 1 kHz log of the
//! seed arm (target: under 10 s, release), and the same fit to the arm's frequency response at
//! 200 frequencies (target: under 1 s). One fit of the time log is ~100 runs of 20 000 steps
//! (`O(steps)` each with the fast history), the Jacobian's runs in parallel.

use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use flexlink::fit::synthetic::frequency_log;
use flexlink::fit::{fit, FitRequest, FreeArg};
use flexlink::output::format::csv::write_table;
use flexlink::output::records::log_space;
use flexlink::scenario::{load, Source};

fn request(source: &Source, data: &Path) -> FitRequest {
    FitRequest {
        source: source.clone(),
        sets: vec![],
        data: data.to_owned(),
        free: ["joint.stiffness", "joint.damping", "joint.order"]
            .iter()
            .map(|k| FreeArg {
                key: (*k).to_owned(),
                bounds: None,
            })
            .collect(),
        columns: vec![],
        sigmas: vec![],
        max_iterations: 100,
    }
}

fn bench(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let source = Source::read(&dir.join("fit-seed-arm.toml")).unwrap();
    let log = dir.join("fit-seed-arm-log.csv");
    let tmp = tempfile::tempdir().unwrap();
    let truth = load(
        &source,
        &[
            "joint.stiffness=2.0".into(),
            "joint.damping=0.5".into(),
            "joint.order=0.5".into(),
        ],
    )
    .unwrap();
    let frf = frequency_log(&truth, &log_space(0.05, 50.0, 200), false, 0.0, 0).unwrap();
    let frf_path = tmp.path().join("frf.csv");
    write_table(&mut std::fs::File::create(&frf_path).unwrap(), &frf).unwrap();
    let mut g = c.benchmark_group("fit");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(20));
    g.bench_function("time_2s_1khz_c_d_alpha", |b| {
        b.iter(|| assert!(fit(&request(&source, &log)).unwrap().converged))
    });
    g.bench_function("frequency_200_points_c_d_alpha", |b| {
        b.iter(|| assert!(fit(&request(&source, &frf_path)).unwrap().converged))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
