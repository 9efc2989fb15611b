//! `estimated_error` when the run keeps few samples (issue 17, the review's finding: with
//! `output.every` above the number of steps it was about 100 times low): it must be within the
//! factor 3 of `tests/physics/estimate.rs` of the true error of the whole run, whatever
//! `output.every` is. The true error: the same run kept at every step against the step-free
//! `exact` method (stated accuracy 1e-10 of peak, far below the errors here), relative to peak,
//! worst of hub angle and tip deflection, over every step. Both the in-memory run
//! (`flexlink::run::run`) and the streamed one (`run_into`, what `simulate` does) are checked.

use flexlink::integrate::NoObserver;
use flexlink::run::{run, run_into};
use flexlink::scenario::{load, Scenario, Source};

use crate::estimate::true_error;

fn scenario(sets: &[String]) -> Scenario {
    load(&Source::builtin(), sets).unwrap()
}

/// The few-samples estimate compares two coarse runs, at `2 h` and `4 h`: the same steps in the
/// asymptotic range as the usual estimate, so the cases of `tests/physics/estimate.rs`.
#[test]
fn a_large_output_every_keeps_the_estimate_honest() {
    let dir = tempfile::tempdir().unwrap();
    for (method, h) in [
        ("trapezoidal", "2.5e-4"),
        ("trapezoidal", "1e-3"),
        ("gl", "2.5e-4"),
        ("gl", "1e-3"),
    ] {
        let base = [
            "simulation.duration=0.4".to_owned(),
            format!("simulation.step={h}"),
            format!("simulation.method={method}"),
        ];
        let with = |more: &[&str]| -> Vec<String> {
            base.iter()
                .cloned()
                .chain(more.iter().map(|s| (*s).to_owned()))
                .collect()
        };
        let all = run(&scenario(&with(&["output.every=1"])), &mut NoObserver).unwrap();
        let exact = run(
            &scenario(&with(&["output.every=1", "simulation.method=exact"])),
            &mut NoObserver,
        )
        .unwrap();
        let truth = true_error(&all, &exact);
        // every above the run (2 samples kept), near it, and the default
        for every in ["100000", "700", "20"] {
            let sets = with(&[&format!("output.every={every}")]);
            let scn = scenario(&sets);
            let memory = run(&scn, &mut NoObserver).unwrap().estimated_error.unwrap();
            let out = dir.path().join(format!("{method}-{h}-{every}"));
            let streamed = run_into(&scn, &mut NoObserver, &out)
                .unwrap()
                .estimated_error
                .unwrap();
            eprintln!(
                "{method} h = {h} every {every}: estimate {memory:.3e} (streamed {streamed:.3e}), \
                 true {truth:.3e}, ratio {:.2}",
                memory / truth
            );
            assert_eq!(memory, streamed, "{method} {h} {every}");
            assert!(
                memory <= 3.0 * truth && truth <= 3.0 * memory,
                "{method} h = {h} every {every}: {memory:e} vs {truth:e}"
            );
        }
    }
}

/// A sampled loop on the fractional joint (seed arm, `alpha = 1/2`, PD at 1 kHz, 10 steps a
/// period, coarse run at `5 h` recording one compared sample every 16 coarse steps): the
/// estimate against the true error, the same loop at `h / 8` (80 steps a period: the same
/// discrete loop), whose own error is `1/64` of the run's (order 2), so the truth is
/// `64/63 |y_h - y_(h/8)|` to 2 %, at the run's kept samples.
#[test]
fn a_sampled_loop_estimate_is_within_a_factor_3() {
    let dir = tempfile::tempdir().unwrap();
    let seed = std::fs::read_to_string(crate::common::bin::seed()).unwrap();
    let path = dir.path().join("loop.toml");
    std::fs::write(
        &path,
        format!(
            "{seed}\n[control]\nlaw = \"pd\"\nkp = 5.0\nkd = 0.2\nsample_rate = 1000.0\n\n\
             [reference]\nkind = \"step\"\namplitude = 0.5\n"
        ),
    )
    .unwrap();
    let source = Source::read(&path).unwrap();
    let at = |h: &str, every: &str| {
        let sets = [
            "simulation.duration=0.5".to_owned(),
            "simulation.method=trapezoidal".to_owned(),
            format!("simulation.step={h}"),
            format!("output.every={every}"),
        ];
        run(&load(&source, &sets).unwrap(), &mut NoObserver).unwrap()
    };
    let (coarse, fine) = (at("1e-4", "10"), at("1.25e-5", "80"));
    let truth = true_error(&coarse, &fine) * 64.0 / 63.0;
    let estimate = coarse.estimated_error.unwrap();
    eprintln!(
        "sampled loop: estimate {estimate:.3e}, true {truth:.3e}, ratio {:.2}",
        estimate / truth
    );
    assert!(estimate <= 3.0 * truth && truth <= 3.0 * estimate);
}
