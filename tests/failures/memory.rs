//! The size check before a run (issue 14 item 3): the estimate of the run's peak memory
//! (`flexlink::run::memory_estimate`) is compared with the available memory, here replaced by a
//! tiny fake limit through `FLEXLINK_MEMORY_LIMIT` (nothing is allocated to provoke it).

use crate::common::bin::flexlink;

fn simulate_with_limit(limit: &str, out: &std::path::Path) -> std::process::Output {
    flexlink()
        .env(flexlink::run::MEMORY_LIMIT_VAR, limit)
        .args([
            "simulate",
            "-q",
            "-o",
            out.to_str().unwrap(),
            "--set",
            "simulation.duration=0.01",
        ])
        .output()
        .unwrap()
}

#[test]
fn a_run_beyond_the_available_memory_is_refused_before_it_starts() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    // 1 MB: less than the base of any run (16 MiB)
    let run = simulate_with_limit("1000000", &out);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("needs about") && err.contains("1.0 MB are available"),
        "{err}"
    );
    assert!(
        err.contains("output.every") && err.contains("simulation.step"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written");
    // the same run with room: exit 0
    let run = simulate_with_limit("100000000000", &out);
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

/// The estimate follows the history the run will build: O(log N) for the default at 1e7 steps,
/// the FFT's and the direct sum's O(N) (`history_bytes`), and the kept samples scale with
/// `1 / output.every`. Nothing is stepped.
#[test]
fn the_estimate_follows_the_history_and_the_thinning() {
    use flexlink::scenario::{self, Source};
    let src = Source::read(&crate::common::bin::seed()).unwrap();
    let estimate = |sets: &[&str]| {
        let mut all = vec!["simulation.duration=1000".to_string()];
        all.extend(sets.iter().map(|s| s.to_string()));
        let scn = scenario::load(&src, &all).unwrap();
        let sim = flexlink::build::simulation(&scn).unwrap();
        flexlink::run::memory_estimate(&scn, &sim)
    };
    let default = estimate(&[]);
    assert!(default.history < 100_000, "{default:?}");
    let fft = estimate(&["simulation.history=\"fft\""]);
    // trapezoidal: two components, 1e7 steps: the sources alone are 160 MB
    assert!(fft.history > 160_000_000, "{fft:?}");
    let direct = estimate(&["simulation.history=\"direct\""]);
    assert_eq!(direct.history, 8 * (10_000_001 + 1) + 8 * 10_000_001 * 2);
    let thin = estimate(&["output.every=1000"]);
    assert!(thin.samples * 50 < default.samples, "{thin:?} {default:?}");
    assert!(default.total() > default.samples && default.check == 0);
}
