//! The error `statespace --approximate` reports for the approximated system itself
//! ([`flexlink::model::oustaloup::filter_error`], issue 12 item 6): checked against the
//! approximated arm's FRF written here by modal algebra, `Y_a = G_tip / (1 + (c + d H) G_theta)`
//! (the exported system's transfer function in exact arithmetic, no resolvent), and, on the
//! seed arm whose matrices are well scaled, against the dense resolvent's measured error
//! ([`flexlink::model::oustaloup::worst_error`]).

use flexlink::arm::Arm;
use flexlink::model::oustaloup::{self as ou, FastFrf};
use flexlink::scenario::{load, Source};
use num_complex::Complex64;

fn seed(modes: usize) -> Arm {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/seed-eb-fractional.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let scn = load(
        &Source { text, path: None },
        &[format!("modes.count={modes}")],
    )
    .unwrap();
    let set = flexlink::build::mode_set(&scn).unwrap();
    flexlink::build::linear_arm(&scn, &set).unwrap()
}

#[test]
fn the_filters_own_error_is_the_modal_approximated_arms() {
    for modes in [3, 40] {
        let arm = seed(modes);
        let Arm::EbFractional(m) = &arm else {
            unreachable!()
        };
        let (plant, freqs) = arm.fractional_plant().unwrap();
        let (lo, hi) = ou::default_band(&freqs).unwrap();
        let n = ou::order_for_ripple(m.joint.order, lo, hi, ou::DEFAULT_RIPPLE);
        let filter = ou::Oustaloup::new(m.joint.order, lo, hi, n).unwrap();
        let exact = |s| arm.transfer(s);
        let (c, d) = (m.joint.stiffness, m.joint.damping);
        // pointwise: one grid point per call (lo = hi)
        for w in [3.0, 30.0, 300.0, 3e3, 3e4] {
            let e = ou::filter_error(&filter, d, &exact, w, w).worst;
            let s = Complex64::new(0.0, w);
            let (g_theta, g_tip) = m.open_loop(s);
            let ya = g_tip / (1.0 + (c + d * filter.eval(s)) * g_theta);
            let y = arm.transfer(s).unwrap()[1];
            let direct = ((ya - y) / y).norm();
            // two evaluations of one quantity ~1e-5 with terms of size ~1: round-off 1e-15
            // of the terms, i.e. 1e-10 of e; 1e-8 relative leaves room for cancellation
            assert!(
                (e - direct).abs() <= 1e-8 * direct + 1e-15,
                "{modes} modes, {w} rad/s: identity {e:e} vs modal {direct:e}"
            );
            assert!(e < 1e-3, "{modes} modes, {w}: {e}");
        }
        if modes == 3 {
            // well scaled (max|A| ~ 1e8): the dense resolvent measures the same worst error,
            // up to its rounding u max|A| / omega_lo times a growth factor 100
            let approx = ou::approximate(&plant, filter.clone());
            let frf = FastFrf::new(&approx.system);
            let (a_lo, a_hi) = (freqs.iter().copied().fold(f64::INFINITY, f64::min), 2e3);
            let measured = ou::worst_error(&frf, &exact, a_lo, a_hi).worst;
            let own = ou::filter_error(&filter, d, &exact, a_lo, a_hi).worst;
            let bound = 100.0 * f64::EPSILON * approx.system.a.amax() / a_lo;
            assert!(
                (measured - own).abs() <= bound,
                "measured {measured:e} vs own {own:e} (bound {bound:e})"
            );
        }
    }
}

/// At 400 modes (831 states, `max|A|` = 7.4e17) the balanced resolvent measures the filter's
/// own error (3.5e-4); unbalanced it measured its rounding, 972 at 3.2e6 rad/s. 1 %: the two
/// grids are the same, the balanced resolvent's rounding is well below the error.
/// Heavy (about 10 s in a debug build): `cargo test --release --test physics -- --ignored
/// four_hundred`.
#[test]
#[ignore]
fn four_hundred_modes_measure_the_filter_not_the_rounding() {
    let arm = seed(400);
    let Arm::EbFractional(m) = &arm else {
        unreachable!()
    };
    let (plant, freqs) = arm.fractional_plant().unwrap();
    let (lo, hi) = ou::default_band(&freqs).unwrap();
    let n = ou::order_for_ripple(m.joint.order, lo, hi, ou::DEFAULT_RIPPLE);
    let filter = ou::Oustaloup::new(m.joint.order, lo, hi, n).unwrap();
    let approx = ou::approximate(&plant, filter.clone());
    let frf = FastFrf::new(&approx.system);
    let exact = |s| arm.transfer(s);
    let (a_lo, a_hi) = (
        freqs.iter().copied().fold(f64::INFINITY, f64::min),
        freqs.iter().copied().fold(0.0, f64::max),
    );
    let measured = ou::worst_error(&frf, &exact, a_lo, a_hi).worst;
    let own = ou::filter_error(&filter, m.joint.damping, &exact, a_lo, a_hi).worst;
    assert!(
        (measured / own - 1.0).abs() < 1e-2,
        "measured {measured:e} vs own {own:e}"
    );
}
