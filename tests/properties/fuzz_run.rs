//! Fuzzing by property test (issue 7; cargo-fuzz needs a nightly toolchain this project cannot
//! fetch): random but mostly valid scenarios through validation, `modes` (exact and FE) and a
//! short `simulate`. Nothing may panic; no case may take more than 60 s (a hang); every run
//! that succeeds has finite numbers everywhere; every failure has a message. The ranges are
//! the documented ones (issue 15): joint damping up to 1e15, stiffness up to 1e9, any order in
//! (0, 1] (non-commensurate ones too), `modes.count` up to its cap of 400, masses and inertias
//! from 0 to 1e6, both models, and the closed-loop keys (`[control]`, `[reference]`,
//! `[motor]`: gains up to 1e15 and of either sign where allowed, motor constants from 1e-300
//! to 1e300). Steps divide the duration (others are refused before any work). The case count
//! is small by default; the long runs of the hardening issue set `PROPTEST_CASES` (see the
//! README).

use crate::common::props::{cases, within};
use flexlink::progress::Silent;
use flexlink::scenario::{self, Source};
use proptest::prelude::*;

/// The duration of every fuzzed run, s.
const DURATION: f64 = 0.05;

/// `KEY=10^x`, `x` uniform in `[lo, hi]` (0 now and then): the full range in decades.
fn decades(key: &'static str, lo: f64, hi: f64) -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (lo..hi).prop_map(move |x| format!("{key}={:?}", 10f64.powf(x))),
        1 => Just(format!("{key}=0.0")),
    ]
}

/// [`decades`] of either sign: `KEY=±10^x`.
fn signed_decades(key: &'static str, lo: f64, hi: f64) -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (lo..hi, any::<bool>()).prop_map(move |(x, neg)| {
            let v = 10f64.powf(x);
            format!("{key}={:?}", if neg { -v } else { v })
        }),
        1 => Just(format!("{key}=0.0")),
    ]
}

/// A step that divides [`DURATION`]: 1 to 5000 steps.
fn step() -> impl Strategy<Value = String> {
    (1u32..5000).prop_map(|k| format!("simulation.step={:?}", DURATION / f64::from(k)))
}

/// Any order in (0, 1]: commensurate ones and arbitrary floats.
fn order() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec!["0.5", "1.0", "0.25", "0.75", "0.3", "0.9", "0.123456"])
            .prop_map(|v| format!("joint.order={v}")),
        (1e-3f64..=1.0).prop_map(|v| format!("joint.order={v:?}")),
    ]
}

/// Mode counts up to the cap (400) in a long run (`PROPTEST_CASES` set), up to 40 in the
/// default run of `cargo test` (the nonlinear model costs `O(n^3)` per step: 400 modes would
/// take minutes in a debug build); mostly small either way.
fn count() -> impl Strategy<Value = String> {
    let cap = if std::env::var_os("PROPTEST_CASES").is_some() {
        400
    } else {
        40
    };
    prop_oneof![
        8 => (1i64..8).prop_map(|v| format!("modes.count={v}")),
        1 => (8i64..=cap).prop_map(|v| format!("modes.count={v}")),
    ]
}

/// The closed-loop keys of both models (`gains` files are left out: a path).
fn control_edit() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec!["none", "pd", "pid"]).prop_map(|v| format!("control.law={v}")),
        // the gains have no upper limit: up to absurd ones, which the loop's fastest pole
        // against the step refuses (`control::check_loop_resolution`)
        decades("control.kp", -3.0, 15.0),
        decades("control.ki", -3.0, 12.0),
        decades("control.kd", -3.0, 12.0),
        signed_decades("control.tip_gain", -3.0, 12.0),
        signed_decades("control.strain_gain", -3.0, 12.0),
        decades("control.sample_rate", 0.0, 5.0),
        decades("control.torque_limit", -3.0, 3.0),
        prop::sample::select(vec!["none", "zv", "zvd", "ei"])
            .prop_map(|v| format!("control.shaper={v}")),
        decades("control.shaper_frequency", -1.0, 3.0),
        prop::sample::select(vec!["step", "pulse", "sine", "none"])
            .prop_map(|v| format!("reference.kind={v}")),
        (-2.0f64..2.0).prop_map(|v| format!("reference.amplitude={v:?}")),
        (0.0f64..0.05).prop_map(|v| format!("reference.start={v:?}")),
        decades("reference.frequency", -1.0, 3.0),
        (0.001f64..0.1).prop_map(|v| format!("reference.duration={v:?}")),
        // the motor's other keys, and its constants over the whole floating-point range (the
        // products that leave it are refused on the key)
        (1e-3f64..=1.0).prop_map(|v| format!("motor.efficiency={v:?}")),
        decades("motor.rotor_inertia", -9.0, 3.0),
        (
            -300.0f64..300.0,
            -300.0f64..300.0,
            -300.0f64..300.0,
            -150.0f64..150.0,
        )
            .prop_map(|(r, kt, km, kg)| {
                let p = |x: f64| format!("{:?}", 10f64.powf(x));
                format!(
                    "motor={{ resistance = {}, torque_constant = {}, back_emf_constant = {}, \
                     gear_ratio = {} }}",
                    p(r),
                    p(kt),
                    p(km),
                    p(kg)
                )
            }),
        // a whole [motor] (its four constants are required together)
        (
            -1.0f64..2.0,
            -4.0f64..0.0,
            -4.0f64..0.0,
            0.0f64..3.0,
            -1.0f64..2.0
        )
            .prop_map(|(r, kt, km, kg, v)| {
                let p = |x: f64| format!("{:?}", 10f64.powf(x));
                format!(
                    "motor={{ resistance = {}, torque_constant = {}, back_emf_constant = {}, \
                     gear_ratio = {}, voltage_limit = {} }}",
                    p(r),
                    p(kt),
                    p(km),
                    p(kg),
                    p(v)
                )
            }),
        (0.0f64..0.5).prop_map(|v| format!("sensors.strain_gauge={v:?}")),
    ]
}

fn edit() -> impl Strategy<Value = String> {
    let num = |lo: f64, hi: f64| (lo..hi).prop_map(|x| format!("{x:?}"));
    prop_oneof![
        num(0.05, 5.0).prop_map(|v| format!("beam.length={v}")),
        num(100.0, 20000.0).prop_map(|v| format!("beam.density={v}")),
        num(1e8, 4e11).prop_map(|v| format!("beam.youngs_modulus={v}")),
        num(1e-4, 0.1).prop_map(|v| format!("beam.section.width={v}")),
        num(1e-4, 0.05).prop_map(|v| format!("beam.section.thickness={v}")),
        decades("hub.inertia", -6.0, 6.0),
        decades("tip.mass", -6.0, 6.0),
        decades("tip.inertia", -6.0, 6.0),
        decades("joint.stiffness", -3.0, 9.0),
        decades("joint.damping", -3.0, 15.0),
        order(),
        count(),
        control_edit(),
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
        step(),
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
        decades("hub.inertia", -6.0, 6.0),
        decades("tip.mass", -6.0, 6.0),
        decades("tip.inertia", -6.0, 6.0),
        decades("joint.stiffness", -3.0, 9.0),
        decades("joint.damping", -3.0, 15.0),
        order(),
        count(),
        control_edit(),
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
        step(),
    ]
}

/// The longest a case may take before it counts as a hang: 60 s in release (issue 15), 10x in
/// a debug build (unoptimised numerics run about 10x slower).
const HANG: std::time::Duration =
    std::time::Duration::from_secs(if cfg!(debug_assertions) { 600 } else { 60 });

/// A case over [`HANG`]: say which and end the process. Shrinking is no use here: the hung
/// thread keeps running and slows every later case until they all look hung.
fn hang(sets: &[String]) -> ! {
    eprintln!(
        "hang: a case ran over {HANG:?}: --set {}",
        sets.join(" --set ")
    );
    std::process::exit(1)
}

/// Run `scn`: `Err` if it succeeds with a non-finite number anywhere (tip, modal, control
/// tables, metrics) or fails without a message.
fn check_run(scn: &flexlink::scenario::Scenario) -> Result<(), String> {
    match flexlink::run::run(scn, &mut Silent) {
        Ok(r) => {
            let tables = [Some(&r.tip), Some(&r.modal), r.control.as_ref()];
            for t in tables.into_iter().flatten() {
                if let Some(row) = t.rows.iter().find(|row| row.iter().any(|x| !x.is_finite())) {
                    return Err(format!("non-finite output row {row:?} with exit 0"));
                }
            }
            // NaN is `null` for the settling time (never settles) and the damping ratio (no
            // poles computed); every other metric must be finite, none may be infinite
            let m = &r.metrics;
            let must = [
                m.peak_tip_deflection_m,
                m.rms_tip_deflection_m,
                m.final_hub_angle_rad,
                m.dominant_frequency_hz,
            ];
            let nullable = [m.settling_time_s, m.min_damping_ratio];
            if must.iter().any(|x| !x.is_finite()) || nullable.iter().any(|x| x.is_infinite()) {
                return Err(format!("non-finite metric with exit 0: {m:?}"));
            }
            Ok(())
        }
        Err(e) if e.to_string().is_empty() => Err("a failure without a message".into()),
        Err(_) => Ok(()),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(24), ..ProptestConfig::default() })]

    #[test]
    fn valid_scenarios_run_without_panics_or_non_finite_output(mut sets in prop::collection::vec(edit(), 0..8)) {
        // keep runs short: DURATION of simulated time
        sets.push(format!("simulation.duration={DURATION:?}"));
        let Ok(scn) = scenario::load(&Source::builtin(), &sets) else { return Ok(()) };
        let link = scn.link();
        let outcome = within(HANG, {
            let scn = scn.clone();
            move || {
                let mut bad = None;
                if let Ok(set) = flexlink::modes::solve_exact(&link, scn.modes.count, 0.0) {
                    for m in &set.modes {
                        if !(m.omega.is_finite() && m.omega >= 0.0 && m.shape.eval(link.length).phi.is_finite()) {
                            bad = Some(format!("mode {m:?}"));
                        }
                    }
                }
                let _ = flexlink::fem::solve(&link, scn.modes.count.min(123), 0.0, 24);
                (bad, check_run(&scn))
            }
        });
        let Some((bad_mode, run)) = outcome else {
            hang(&sets);
        };
        prop_assert!(bad_mode.is_none(), "{:?} with {:?}", bad_mode, sets);
        prop_assert!(run.is_ok(), "{} with {:?}", run.unwrap_err(), sets);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(24), ..ProptestConfig::default() })]

    /// The same for model timoshenko-kv: every theory, pinned and clamped hubs, linear and
    /// nonlinear dynamics, the spin-up input.
    #[test]
    fn timoshenko_scenarios_run_without_panics_or_non_finite_output(mut sets in prop::collection::vec(timoshenko_edit(), 0..8)) {
        sets.push(format!("simulation.duration={DURATION:?}"));
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/timoshenko-kv-arm.toml");
        let source = Source::read(&path).unwrap();
        let Ok(scn) = scenario::load(&source, &sets) else { return Ok(()) };
        let outcome = within(HANG, {
            let scn = scn.clone();
            move || {
                let _ = flexlink::fem::solve(&scn.link(), scn.modes.count.min(123), 0.0, 16);
                check_run(&scn)
            }
        });
        let Some(run) = outcome else {
            hang(&sets);
        };
        prop_assert!(run.is_ok(), "{} with {:?}", run.unwrap_err(), sets);
    }
}
