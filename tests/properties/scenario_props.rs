//! Property tests of scenario parsing, `--set` and validation (issue 7): no input panics, every
//! refusal names a key or a location, and every accepted scenario renders to TOML that
//! resolves to the same scenario (a fixed point of `check`). The keys are all the documented
//! ones (the closed-loop tables too) and the values span the documented ranges and beyond
//! (issue 15: damping to 1e15, counts past the cap of 400, magnitudes from 1e-300 to 1e300,
//! arbitrary orders).

use crate::common::props::cases;
use flexlink::scenario::{self, Source};
use proptest::prelude::*;

const KEYS: &[&str] = &[
    "version",
    "model",
    "name",
    "beam.length",
    "beam.density",
    "beam.youngs_modulus",
    "beam.area",
    "beam.second_moment",
    "beam.shear_modulus",
    "beam.shear_coefficient",
    "beam.theory",
    "beam.kelvin_voigt",
    "beam.air_damping",
    "beam.section.shape",
    "beam.section.width",
    "beam.section.thickness",
    "beam.section.diameter",
    "beam.section.wall",
    "hub.inertia",
    "hub.boundary",
    "tip.mass",
    "tip.inertia",
    "joint.stiffness",
    "joint.damping",
    "joint.order",
    "modes.count",
    "modes.damping_ratio",
    "input.kind",
    "input.amplitude",
    "input.start",
    "input.duration",
    "input.frequency",
    "input.rate",
    "input.ramp_time",
    "initial.hub_angle",
    "initial.modal_amplitudes",
    "initial.modal_velocities",
    "simulation.duration",
    "simulation.step",
    "simulation.method",
    "simulation.derivative",
    "simulation.history",
    "simulation.dynamics",
    "simulation.geometric_stiffening",
    "output.directory",
    "output.every",
    "control.law",
    "control.kp",
    "control.ki",
    "control.kd",
    "control.tip_gain",
    "control.strain_gain",
    "control.reference_gain",
    "control.sample_rate",
    "control.torque_limit",
    "control.shaper",
    "control.shaper_frequency",
    "control.shaper_damping",
    "reference.kind",
    "reference.amplitude",
    "reference.start",
    "reference.duration",
    "reference.frequency",
    "motor.resistance",
    "motor.torque_constant",
    "motor.back_emf_constant",
    "motor.gear_ratio",
    "motor.efficiency",
    "motor.rotor_inertia",
    "motor.voltage_limit",
    "sensors.strain_gauge",
    "bogus",
    "beam.bogus",
    "joint.order.deeper",
];

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1e12f64..1e12).prop_map(|x| format!("{x:?}")),
        (0.0f64..2.0).prop_map(|x| format!("{x:?}")),
        (-300.0f64..300.0).prop_map(|e| format!("{:?}", 10f64.powf(e))),
        (0.0f64..15.0).prop_map(|e| format!("{:?}", 10f64.powf(e))),
        (1e-6f64..=1.0).prop_map(|x| format!("{x:?}")),
        (-5i64..500).prop_map(|x| x.to_string()),
        Just("400".to_owned()),
        Just("401".to_owned()),
        Just("1e15".to_owned()),
        Just("5e-324".to_owned()),
        Just("nan".to_owned()),
        Just("-inf".to_owned()),
        Just("true".to_owned()),
        Just("[]".to_owned()),
        Just("[0.1, 0.2, 0.3]".to_owned()),
        Just("\"\"".to_owned()),
        prop::sample::select(vec![
            "eb-fractional",
            "timoshenko-kv",
            "timoshenko",
            "shear",
            "rayleigh",
            "euler-bernoulli",
            "rectangle",
            "circle",
            "tube",
            "pinned",
            "clamped",
            "none",
            "step",
            "pulse",
            "bang-bang",
            "sine",
            "spin-up",
            "table",
            "auto",
            "gl",
            "gl-state-space",
            "trapezoidal",
            "exact",
            "caputo",
            "riemann-liouville",
            "fast",
            "direct",
            "linear",
            "nonlinear",
            "pd",
            "pid",
            "state-feedback",
            "zv",
            "zvd",
            "ei",
            "{ a = 1 }",
        ])
        .prop_map(str::to_owned),
    ]
}

fn edits() -> impl Strategy<Value = Vec<String>> {
    prop::collection::vec((prop::sample::select(KEYS.to_vec()), value()), 0..6)
        .prop_map(|v| v.into_iter().map(|(k, x)| format!("{k}={x}")).collect())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(400), ..ProptestConfig::default() })]

    #[test]
    fn edits_never_panic_and_accepted_scenarios_are_fixed_points(sets in edits()) {
        let source = Source::builtin();
        match scenario::load(&source, &sets) {
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(!msg.is_empty());
                prop_assert!(msg.contains("--set") || msg.contains("built-in scenario"), "{}", msg);
            }
            Ok(s) => {
                let text = s.to_toml();
                let again = scenario::load(&Source { text: text.clone(), path: None }, &[]);
                prop_assert!(again.is_ok(), "rendered scenario refused: {:?}\n{}", again.err(), text);
                let again = again.unwrap();
                prop_assert_eq!(again.to_toml(), text);
                prop_assert_eq!(again.link(), s.link());
            }
        }
    }

    #[test]
    fn arbitrary_text_never_panics(text in "[ -~\n]{0,300}") {
        let _ = scenario::load(&Source { text, path: None }, &[]);
    }

    #[test]
    fn mangled_seed_never_panics(cut in 0usize..1500, insert in "[ -~\n]{0,12}") {
        let mut text = scenario::DEFAULT_SCENARIO.to_owned();
        let at = cut.min(text.len());
        let at = (0..=at).rev().find(|i| text.is_char_boundary(*i)).unwrap_or(0);
        text.insert_str(at, &insert);
        let _ = scenario::load(&Source { text, path: None }, &[]);
    }
}
