//! Fuzzing by property test (issue 7; cargo-fuzz needs a nightly toolchain this project cannot
//! fetch): random but mostly valid scenarios through validation, `modes` (exact and FE) and a
//! short `simulate`. Nothing may panic; every run that succeeds has finite numbers everywhere;
//! every failure has a message. The case count is small by default; the long runs of the
//! hardening issue set `PROPTEST_CASES` (see the README).

use crate::common::props::cases;
use flexlink::progress::Silent;
use flexlink::scenario::{self, Source};
use proptest::prelude::*;

fn edit() -> impl Strategy<Value = String> {
    let num = |lo: f64, hi: f64| (lo..hi).prop_map(|x| format!("{x:?}"));
    prop_oneof![
        num(0.05, 5.0).prop_map(|v| format!("beam.length={v}")),
        num(100.0, 20000.0).prop_map(|v| format!("beam.density={v}")),
        num(1e8, 4e11).prop_map(|v| format!("beam.youngs_modulus={v}")),
        num(1e-4, 0.1).prop_map(|v| format!("beam.section.width={v}")),
        num(1e-4, 0.05).prop_map(|v| format!("beam.section.thickness={v}")),
        num(0.0, 0.5).prop_map(|v| format!("hub.inertia={v}")),
        num(0.0, 20.0).prop_map(|v| format!("tip.mass={v}")),
        num(0.0, 0.1).prop_map(|v| format!("tip.inertia={v}")),
        num(0.0, 1000.0).prop_map(|v| format!("joint.stiffness={v}")),
        num(0.0, 50.0).prop_map(|v| format!("joint.damping={v}")),
        prop::sample::select(vec!["0.5", "1.0", "0.25", "0.75", "0.3", "0.9", "0.123"])
            .prop_map(|v| format!("joint.order={v}")),
        (1i64..8).prop_map(|v| format!("modes.count={v}")),
        num(0.0, 0.3).prop_map(|v| format!("modes.damping_ratio={v}")),
        prop::sample::select(vec!["none", "step", "pulse", "bang-bang", "sine"])
            .prop_map(|v| format!("input.kind={v}")),
        num(-10.0, 10.0).prop_map(|v| format!("input.amplitude={v}")),
        num(0.001, 0.2).prop_map(|v| format!("input.duration={v}")),
        num(0.1, 500.0).prop_map(|v| format!("input.frequency={v}")),
        num(-1.0, 1.0).prop_map(|v| format!("initial.hub_angle={v}")),
        prop::sample::select(vec!["auto", "gl", "gl-state-space", "trapezoidal", "exact"])
            .prop_map(|v| format!("simulation.method={v}")),
        prop::sample::select(vec!["caputo", "riemann-liouville"])
            .prop_map(|v| format!("simulation.derivative={v}")),
        prop::sample::select(vec!["fast", "direct"])
            .prop_map(|v| format!("simulation.history={v}")),
        num(1e-5, 1e-2).prop_map(|v| format!("simulation.step={v}")),
        (1i64..50).prop_map(|v| format!("output.every={v}")),
    ]
}

fn timoshenko_edit() -> impl Strategy<Value = String> {
    let num = |lo: f64, hi: f64| (lo..hi).prop_map(|x| format!("{x:?}"));
    prop_oneof![
        num(0.05, 8.0).prop_map(|v| format!("beam.length={v}")),
        num(1e8, 4e11).prop_map(|v| format!("beam.youngs_modulus={v}")),
        num(2e10, 3e10).prop_map(|v| format!("beam.shear_modulus={v}")),
        prop::sample::select(vec!["timoshenko", "shear", "rayleigh", "euler-bernoulli"])
            .prop_map(|v| format!("beam.theory={v}")),
        num(0.0, 1e8).prop_map(|v| format!("beam.kelvin_voigt={v}")),
        num(0.0, 5.0).prop_map(|v| format!("beam.air_damping={v}")),
        num(1e-4, 0.05).prop_map(|v| format!("beam.section.thickness={v}")),
        prop::sample::select(vec!["pinned", "clamped"]).prop_map(|v| format!("hub.boundary={v}")),
        num(0.0, 0.5).prop_map(|v| format!("hub.inertia={v}")),
        num(0.0, 5.0).prop_map(|v| format!("tip.mass={v}")),
        num(0.0, 0.01).prop_map(|v| format!("tip.inertia={v}")),
        num(0.0, 100.0).prop_map(|v| format!("joint.stiffness={v}")),
        num(0.0, 5.0).prop_map(|v| format!("joint.damping={v}")),
        prop::sample::select(vec!["1.0", "0.5", "0.3"]).prop_map(|v| format!("joint.order={v}")),
        (1i64..6).prop_map(|v| format!("modes.count={v}")),
        prop::sample::select(vec![
            "none",
            "step",
            "pulse",
            "bang-bang",
            "sine",
            "spin-up"
        ])
        .prop_map(|v| format!("input.kind={v}")),
        num(-2.0, 2.0).prop_map(|v| format!("input.amplitude={v}")),
        num(0.1, 50.0).prop_map(|v| format!("input.frequency={v}")),
        num(0.1, 20.0).prop_map(|v| format!("input.rate={v}")),
        num(0.05, 1.0).prop_map(|v| format!("input.ramp_time={v}")),
        prop::sample::select(vec!["linear", "nonlinear"])
            .prop_map(|v| format!("simulation.dynamics={v}")),
        prop::sample::select(vec!["true", "false"])
            .prop_map(|v| format!("simulation.geometric_stiffening={v}")),
        prop::sample::select(vec!["auto", "exact", "trapezoidal", "gl"])
            .prop_map(|v| format!("simulation.method={v}")),
        num(1e-5, 1e-2).prop_map(|v| format!("simulation.step={v}")),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(24), ..ProptestConfig::default() })]

    #[test]
    fn valid_scenarios_run_without_panics_or_non_finite_output(mut sets in prop::collection::vec(edit(), 0..8)) {
        // keep runs short: at most 0.2 s of simulated time
        sets.push("simulation.duration=0.2".into());
        let Ok(scn) = scenario::load(&Source::builtin(), &sets) else { return Ok(()) };
        let link = scn.link();
        if let Ok(set) = flexlink::modes::solve_exact(&link, scn.modes.count, 0.0) {
            for m in &set.modes {
                prop_assert!(m.omega.is_finite() && m.omega >= 0.0);
                prop_assert!(m.shape.eval(link.length).phi.is_finite());
            }
        }
        let _ = flexlink::fem::solve(&link, scn.modes.count, 0.0, 24);
        match flexlink::run::run(&scn, &mut Silent) {
            Ok(r) => {
                for row in r.tip.rows.iter().chain(&r.modal.rows) {
                    prop_assert!(row.iter().all(|x| x.is_finite()), "non-finite output with {:?}", sets);
                }
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(24), ..ProptestConfig::default() })]

    /// The same for model timoshenko-kv: every theory, pinned and clamped hubs, linear and
    /// nonlinear dynamics, the spin-up input.
    #[test]
    fn timoshenko_scenarios_run_without_panics_or_non_finite_output(mut sets in prop::collection::vec(timoshenko_edit(), 0..8)) {
        sets.push("simulation.duration=0.2".into());
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/timoshenko-kv-arm.toml");
        let source = Source::read(&path).unwrap();
        let Ok(scn) = scenario::load(&source, &sets) else { return Ok(()) };
        let _ = flexlink::fem::solve(&scn.link(), scn.modes.count, 0.0, 16);
        match flexlink::run::run(&scn, &mut Silent) {
            Ok(r) => {
                for row in r.tip.rows.iter().chain(&r.modal.rows) {
                    prop_assert!(row.iter().all(|x| x.is_finite()), "non-finite output with {:?}", sets);
                }
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
