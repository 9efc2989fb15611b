//! The sum-of-exponentials history (`simulation.history = "soe"`, `flexlink::fractional::soe`)
//! against the direct oracle on whole runs (issue 14): the lag sums differ by at most
//! `eps_w max|x|` (`eps_w = soe::WEIGHT_TOLERANCE`, module docs of `soe`), so a dissipative run
//! differs by `<~ N eps_w max|x|` in the worst case; the acceptance bound is 1e-9 of the peak.

use crate::common::arms::{joint, seed_arm};
use flexlink::fractional::HistoryMode;
use flexlink::integrate::{simulate, InitialState, Method, NoObserver, StepOptions};
use flexlink::model::input::Input;

/// max over samples and states of `|soe - direct|` relative to the peak of each state column,
/// for `steps` steps of `auto` (trapezoidal) and `gl` on the seed arm, moving start, sine torque.
fn soe_vs_direct(steps: usize, mode: HistoryMode) -> f64 {
    let m = seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, 0.5));
    let input = Input::Sine {
        amplitude: 0.1,
        start: 0.0,
        frequency: 2.0,
    };
    let init = InitialState {
        q: vec![0.0, 0.001, 0.0, 0.0],
        dq: vec![0.3, 0.0, 0.0, 0.0],
    };
    let mut worst: f64 = 0.0;
    for method in [Method::Trapezoidal, Method::Gl] {
        let mk = |history| StepOptions {
            step: 1e-4,
            duration: steps as f64 * 1e-4,
            method,
            history,
            every: 10,
        };
        let a = simulate(&m, &input, &init, &mk(mode), &mut NoObserver).unwrap();
        let b = simulate(&m, &input, &init, &mk(HistoryMode::Direct), &mut NoObserver).unwrap();
        let nq = a.q[0].len();
        for col in 0..2 * nq {
            let get = |t: &flexlink::integrate::Trajectory, k: usize| {
                if col < nq {
                    t.q[k][col]
                } else {
                    t.dq[k][col - nq]
                }
            };
            let peak = (0..b.time.len()).fold(0.0f64, |s, k| s.max(get(&b, k).abs()));
            let diff =
                (0..b.time.len()).fold(0.0f64, |s, k| s.max((get(&a, k) - get(&b, k)).abs()));
            if peak > 0.0 {
                worst = worst.max(diff / peak);
            }
        }
        eprintln!(
            "{method:?} {mode:?}, {steps} steps: max |{mode:?} - direct| / peak = {worst:.2e}"
        );
    }
    worst
}

#[test]
fn soe_history_matches_direct_at_1e4_steps() {
    let worst = soe_vs_direct(10_000, HistoryMode::Soe);
    assert!(worst <= 1e-9, "{worst:e}");
}

/// The default history (`history = "fast"`, [`HistoryMode::Fast`]) at 1e4 steps (below
/// `SOE_FROM_STEPS`: the FFT history, rounding-level) and 1e5 steps (the ignored test below:
/// the sum of exponentials) is within 1e-9 of the peak of the direct oracle.
#[test]
fn default_history_matches_direct_at_1e4_steps() {
    assert_eq!(HistoryMode::Fast.resolved(10_001, true), HistoryMode::Fft);
    let worst = soe_vs_direct(10_000, HistoryMode::Fast);
    assert!(worst <= 1e-9, "{worst:e}");
}

/// Release only: `cargo test --release --test physics -- --ignored default_history`.
#[test]
#[ignore]
fn default_history_matches_direct_at_1e5_steps() {
    assert_eq!(HistoryMode::Fast.resolved(100_001, true), HistoryMode::Soe);
    let worst = soe_vs_direct(100_000, HistoryMode::Fast);
    assert!(worst <= 1e-9, "{worst:e}");
}

/// Release only (direct history: O(N^2)): `cargo test --release --test physics -- --ignored soe`.
#[test]
#[ignore]
fn soe_history_matches_direct_at_1e5_steps() {
    let worst = soe_vs_direct(100_000, HistoryMode::Soe);
    assert!(worst <= 1e-9, "{worst:e}");
}
