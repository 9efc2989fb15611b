//! The closed-loop poles of model `eb-fractional` for any joint order (issue 18; MODEL.md
//! sections 2 and 4), checked against answers computed other ways: the residual of the
//! characteristic function `phi(s) = 1 + (c + d s^alpha) G(s)` at every pole, the
//! argument-principle count of its zeros on the principal sheet, continuity in `alpha`, and the
//! eigenvalues of the exported commensurate `A_r` at every `alpha = k/m`, `m <= 10`.
//!
//! The default tests take the issue's hard orders; the 200-value grid with 5 and 45 modes is
//! `#[ignore]`d (run it in release: `cargo test --release --test physics poles -- --ignored`).

use flexlink::arm::Arm;
use flexlink::build;
use flexlink::model::eb_fractional::EbFractionalModel;
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use flexlink::poles::{self, timoshenko, Plant};
use flexlink::scenario::{self, Source};
use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::common::bin::{scenario, seed};

const PI: f64 = std::f64::consts::PI;

/// The relative residual `|phi| / scale` every pole must reach (issue 18: 1e-10; the finder's
/// own acceptance is 1e-11, [`poles::characteristic`] gives the rounding scale).
const RESIDUAL: f64 = 1e-10;

/// `n` orders uniform in `(0, 1)` from a fixed seed (splitmix64; no random crate needed).
fn random_orders(n: usize, mut state: u64) -> Vec<f64> {
    (0..n)
        .map(|_| {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            // 53 random bits, shifted off 0
            ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        })
        .collect()
}

/// The seed scenario's eb-fractional model with `count` flexible modes, joint order `alpha`
/// and the issue's joint constants where given.
fn seed_model(count: usize, alpha: f64, extra: &[&str]) -> EbFractionalModel {
    let mut sets = vec![
        format!("modes.count={count}"),
        format!("joint.order={alpha}"),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scn = scenario::load(&Source::read(&seed()).unwrap(), &sets).unwrap();
    let set = build::mode_set(&scn).unwrap();
    match build::linear_arm(&scn, &set).unwrap() {
        Arm::EbFractional(m) => m,
        other => panic!("not eb-fractional: {other:?}"),
    }
}

/// The poles of `model` with every check of the issue: found, each a zero of `phi` to
/// [`RESIDUAL`], on the principal sheet, and as many (counting the conjugates) as the argument
/// principle counts. Returns the upper-half-plane poles.
fn checked_poles(model: &EbFractionalModel) -> Vec<Complex64> {
    let alpha = model.joint.order;
    let found = poles::poles(model).unwrap_or_else(|e| panic!("alpha {alpha}: {e}"));
    for p in &found {
        let (f, scale) = poles::characteristic(model, *p);
        assert!(
            f.norm() <= RESIDUAL * scale,
            "alpha {alpha}: pole {p} has residual {:e}",
            f.norm() / scale
        );
        assert!(
            p.arg().abs() < PI || alpha == 1.0,
            "alpha {alpha}: {p} off the sheet"
        );
    }
    if alpha < 1.0 {
        let counted = poles::count_zeros(&Plant::new(model).unwrap()).unwrap();
        let real = found.iter().filter(|p| p.im == 0.0).count();
        assert_eq!(
            2 * found.len() - real,
            counted,
            "alpha {alpha}: argument principle"
        );
    }
    found
}

/// Every pole of `a` has a partner in `b` within `tol |s|` and vice versa, except a pole that
/// leaves or enters the principal sheet through the cut (`|arg s|` within `0.1` of `pi`).
fn continuous(a: &[Complex64], b: &[Complex64], tol: f64) -> Result<(), String> {
    for (x, y) in [(a, b), (b, a)] {
        for p in x {
            let near = y.iter().any(|q| (q - p).norm() <= tol * p.norm());
            if !near && p.arg().abs() < PI - 0.1 {
                return Err(format!("pole {p} has no partner"));
            }
        }
    }
    Ok(())
}

#[test]
fn the_orders_of_issue_18_give_verified_poles_with_5_and_45_modes() {
    for count in [5, 45] {
        for alpha in [
            0.8, 0.79, 0.7904, 0.61, 0.123456, 0.5, 0.75, 0.333, 0.9999, 1.0,
        ] {
            let model = seed_model(count, alpha, &["joint.stiffness=7"]);
            let p = checked_poles(&model);
            // the rigid pair and one per flexible mode at least (here all lightly damped)
            assert!(p.len() > count, "alpha {alpha}, {count} modes: {}", p.len());
        }
    }
}

#[test]
fn a_free_joint_spring_leaves_a_pole_at_the_origin_and_verified_others() {
    // c = 0: the rigid rotation is free (a pole at s = 0, reported once); the others are zeros
    // of phi as everywhere
    let model = seed_model(5, 0.7904, &["joint.stiffness=0"]);
    let arm = Arm::EbFractional(model.clone());
    let all = arm.try_poles().unwrap();
    assert_eq!(all.iter().filter(|p| p.s.norm() == 0.0).count(), 1);
    let p = checked_poles(&model);
    assert_eq!(p.len() + 1, all.len());
}

/// The commensurate orders `k/m`, `m <= 10`, in lowest terms.
fn commensurate_orders() -> Vec<(u32, u32)> {
    let gcd = |mut a: u32, mut b: u32| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    (1..=10u32)
        .flat_map(|m| (1..=m).map(move |k| (k, m)))
        .filter(|&(k, m)| gcd(k, m) == 1)
        .collect()
}

#[test]
fn at_every_commensurate_order_the_poles_are_the_eigenvalues_of_the_exported_a_r() {
    // The eigenvalues of A_r (size 2 m N) have a rounding error ~ u ||A_r|| cond: they are
    // compared after one Newton step on phi (the quadratic convergence makes the polished
    // eigenvalue exact to rounding if it was within the basin), to 1e-10 relative; the raw
    // eigenvalue must be within 1e-6 (the eigenvalue condition of the balanced companion).
    for (k, m) in commensurate_orders() {
        let alpha = k as f64 / m as f64;
        let model = seed_model(5, alpha, &[]);
        let mine = checked_poles(&model);
        let ss = model.commensurate_state_space(10).unwrap();
        let theirs: Vec<Complex64> = ss.poles().unwrap().iter().map(|p| p.s).collect();
        assert_eq!(mine.len(), theirs.len(), "{k}/{m}: {mine:?} vs {theirs:?}");
        for p in &mine {
            let q = theirs
                .iter()
                .min_by(|a, b| (*a - p).norm().total_cmp(&(*b - p).norm()))
                .unwrap();
            assert!(
                (q - p).norm() <= 1e-6 * p.norm(),
                "{k}/{m}: pole {p} vs eigenvalue {q}"
            );
            let polished = q - newton_step(&model, *q);
            assert!(
                (polished - p).norm() <= 1e-10 * p.norm(),
                "{k}/{m}: pole {p} vs polished eigenvalue {polished}"
            );
        }
        // Matignon's test on A_r against the sign of the real parts of the verified poles
        let stable = mine.iter().all(|p| p.re < 0.0);
        assert_eq!(ss.is_stable(), Some(stable), "{k}/{m}");
    }
}

/// `phi / phi'` at `s`, the derivative analytic ([`Plant::eval`], principal branch).
fn newton_step(model: &EbFractionalModel, s: Complex64) -> Complex64 {
    let plant = Plant::new(model).unwrap();
    let a = model.joint.order;
    let sa = s.powf(a);
    let e = plant.eval(s, sa, a * sa / s, plant.nearest_mode(s));
    e.psi / e.dpsi_ds
}

#[test]
#[ignore = "heavy: 2 x 200 orders; run in release"]
fn poles_on_a_200_order_grid_are_verified_counted_and_continuous() {
    // k = 1 (alpha = 0.005) used to fail: the argument principle's circle around the branch
    // point underflowed; alpha = 0.905 with 45 modes: a rigid seed wandered onto mode 25
    let mut grid: Vec<f64> = (1..=200).map(|i| i as f64 / 200.0).collect();
    grid.extend([0.8, 0.79, 0.7904, 0.61, 0.123456, 0.999, 0.9999]);
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    for count in [5, 45] {
        for extra in [&["joint.stiffness=7"][..], &[][..]] {
            let mut last: Option<(f64, Vec<Complex64>)> = None;
            for &alpha in &grid {
                let model = seed_model(count, alpha, extra);
                let p = checked_poles(&model);
                if let Some((a0, q)) = &last {
                    // neighbouring orders 0.005 apart: a pole moves by |ds/dalpha| 0.005,
                    // ~|s ln s| 0.005 <= 0.1 |s| for |s| < 1e8
                    continuous(q, &p, 0.1)
                        .unwrap_or_else(|e| panic!("{count} modes, {a0} -> {alpha}: {e}"));
                }
                last = Some((alpha, p));
            }
        }
    }
}

#[test]
#[ignore = "heavy: 2 x 2 x 100 random orders; run in release"]
fn poles_at_random_orders_are_verified_and_counted() {
    for count in [5, 45] {
        for extra in [&["joint.stiffness=7"][..], &[][..]] {
            for alpha in random_orders(100, 18 + count as u64) {
                checked_poles(&seed_model(count, alpha, extra));
            }
        }
    }
}

#[test]
fn tiny_and_awkward_orders_give_verified_counted_poles() {
    // the two defects the grid found, in the default run: alpha = 1/200 (origin circle
    // underflow) and 0.905 with 45 modes (a rigid seed on a flexible path), and a few orders
    // drawn at random
    checked_poles(&seed_model(5, 0.005, &[]));
    checked_poles(&seed_model(5, 1e-3, &["joint.stiffness=7"]));
    checked_poles(&seed_model(45, 0.905, &["joint.stiffness=7"]));
    for alpha in random_orders(3, 7) {
        checked_poles(&seed_model(5, alpha, &[]));
    }
}

#[test]
fn a_passed_deadline_gives_the_search_up_with_a_typed_error() {
    // issue 15 item 4: the budgeted pole thread of `simulate` must be able to stop; every
    // unbounded loop of the search checks the deadline, the first one at once
    let model = seed_model(5, 0.7904, &[]);
    let now = std::time::Instant::now();
    assert_eq!(
        poles::poles_until(&model, Some(now)),
        Err(poles::PoleError::Cancelled)
    );
    let arm = Arm::EbFractional(model.clone());
    assert_eq!(
        arm.try_poles_until(Some(now)),
        Err(poles::PoleError::Cancelled)
    );
    // no deadline: the same poles as without one
    assert_eq!(poles::poles_until(&model, None), poles::poles(&model));
}

// ---- timoshenko-kv (issue 18 for the dense damping matrix) ----------------------------------

/// The shipped timoshenko-kv arm (Kelvin-Voigt damping, modes 4 and up heavily damped) or the
/// template (undamped link) with `count` flexible modes, joint order `alpha` and the joint
/// `c = 2`, `d = 0.1` of the golden fractional case unless `extra` overrides them.
fn tk_model(file: &str, count: usize, alpha: f64, extra: &[&str]) -> TimoshenkoKvModel {
    let mut sets = vec![
        format!("modes.count={count}"),
        format!("joint.order={alpha}"),
        "joint.stiffness=2".to_string(),
        "joint.damping=0.1".to_string(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scn = scenario::load(&Source::read(&scenario(file)).unwrap(), &sets).unwrap();
    let set = build::mode_set(&scn).unwrap();
    match build::linear_arm(&scn, &set).unwrap() {
        Arm::TimoshenkoKv(m) => m,
        other => panic!("not timoshenko-kv: {other:?}"),
    }
}

/// `Z(s) = J s^2 I + s H + J W2 + (c + d s^alpha) b b^T` from the model's matrices.
pub(crate) fn dynamic_stiffness(m: &TimoshenkoKvModel, s: Complex64) -> DMatrix<Complex64> {
    let n = m.mode_count();
    let k = m.joint.impedance(s);
    let b = &m.root_rotation;
    DMatrix::from_fn(n, n, |i, j| {
        let diag = if i == j {
            m.modal_mass * (s * s + m.omega[i] * m.omega[i])
        } else {
            Complex64::new(0.0, 0.0)
        };
        diag + s * m.damping[(i, j)] + k * (b[i] * b[j])
    })
}

/// The relative residual of `det Z(s) = 0` as a backward error (Tisseur 2000): the smallest
/// singular value of `Z(s)` (SVD, not the finder's LU) over
/// `J |s|^2 + ||H|| |s| + J omega_max^2 + |K| ||b||^2` (Frobenius norm of `H`, an upper bound).
pub(crate) fn tk_residual(m: &TimoshenkoKvModel, s: Complex64) -> f64 {
    let sv = dynamic_stiffness(m, s).singular_values();
    let smin = sv.iter().fold(f64::INFINITY, |a, &v| a.min(v));
    let w2 = m.omega.iter().fold(0.0_f64, |a, w| a.max(w * w));
    let b2: f64 = m.root_rotation.iter().map(|v| v * v).sum();
    let scale = m.modal_mass * s.norm_sqr()
        + m.damping.norm() * s.norm()
        + m.modal_mass * w2
        + m.joint.impedance(s).norm() * b2;
    smin / scale
}

/// The poles of a timoshenko-kv model (the origin of a free joint spring left out) with every
/// check of the issue: found, each a zero of `det Z` to [`RESIDUAL`] relative, on the principal
/// sheet, and as many as the argument principle counts.
fn tk_checked_poles(m: &TimoshenkoKvModel) -> Vec<Complex64> {
    let alpha = m.joint.order;
    let found: Vec<Complex64> = flexlink::arm::tk_try_poles_until(m, None)
        .unwrap_or_else(|e| panic!("alpha {alpha}: {e}"))
        .into_iter()
        .map(|p| p.s)
        .filter(|s| s.norm() != 0.0)
        .collect();
    for p in &found {
        let r = tk_residual(m, *p);
        assert!(r <= RESIDUAL, "alpha {alpha}: pole {p} has residual {r:e}");
        assert!(p.arg().abs() <= PI, "alpha {alpha}: {p} off the sheet");
    }
    if alpha < 1.0 {
        // the argument principle counts the zeros of the plant without the overdamped terms
        // the joint barely moves off the cut; their poles, next to the contour, are found one
        // by one on Z(s) (each verified above by its residual) and added to the count
        let (plant, near_cut) = timoshenko::timoshenko_plant(m).unwrap();
        let mut counted = poles::count_zeros(&plant).unwrap();
        for l in near_cut {
            if let Some(s) = timoshenko::near_cut_pole(m, l).unwrap() {
                counted += if s.im == 0.0 { 1 } else { 2 };
            }
        }
        let real = found.iter().filter(|p| p.im == 0.0).count();
        assert_eq!(
            2 * found.len() - real,
            counted,
            "alpha {alpha}: argument principle"
        );
    }
    found
}

#[test]
fn timoshenko_poles_at_the_orders_of_issue_18_with_5_and_20_modes() {
    for (file, count) in [
        ("timoshenko-kv-arm.toml", 5),
        ("timoshenko-kv-arm.toml", 20),
        ("template-timoshenko-kv.toml", 5),
    ] {
        for alpha in [0.4, 0.8, 0.79, 0.7904, 0.61, 0.123456, 0.5, 0.9999] {
            let p = tk_checked_poles(&tk_model(file, count, alpha, &[]));
            assert!(p.len() >= count, "{file} alpha {alpha}: {}", p.len());
        }
    }
}

#[test]
fn timoshenko_zeros_next_to_the_cut_are_counted_once() {
    // the review's case (c = 2, d = 0.5, 20 modes, orders 0.76-0.9): five zeros 1e-9 to 5e-8 of
    // |s| outside the cut near |s| = 1.1e4 fooled the bank sampling of the argument principle
    // (32 counted, 30 found); now counted with breakpoints at them, found by the homotopy,
    // each verified on Z(s) by its smallest singular value
    for alpha in [0.7904, 0.76, 0.8, 0.85, 0.9] {
        let m = tk_model(
            "timoshenko-kv-arm.toml",
            20,
            alpha,
            &["joint.damping=0.5", "joint.stiffness=2"],
        );
        let p = tk_checked_poles(&m);
        assert!(p.len() > 20, "alpha {alpha}: {}", p.len());
    }
    // and with 45 modes (the issue's larger set; the 207-order grid is the ignored test)
    for alpha in [0.7904, 0.123456] {
        let m = tk_model(
            "timoshenko-kv-arm.toml",
            45,
            alpha,
            &["joint.damping=0.5", "joint.stiffness=2"],
        );
        let p = tk_checked_poles(&m);
        assert!(p.len() > 45, "45 modes, alpha {alpha}: {}", p.len());
    }
}

#[test]
fn timoshenko_free_joint_spring_leaves_one_pole_at_the_origin() {
    let m = tk_model("timoshenko-kv-arm.toml", 5, 0.7904, &["joint.stiffness=0"]);
    let all = Arm::TimoshenkoKv(m.clone()).try_poles().unwrap();
    assert_eq!(all.iter().filter(|p| p.s.norm() == 0.0).count(), 1);
    assert_eq!(tk_checked_poles(&m).len() + 1, all.len());
}

/// `1 / Y_theta(s) = 1 / G + K` (the closed-loop hub-angle transfer of the model's own LU
/// solve, [`TimoshenkoKvModel::transfer`]) and its Newton step with a central-difference
/// derivative (`h = 1e-6 |s|`: relative error `~h^2`, harmless for a step of `~1e-8 |s|`).
fn tk_newton_step(m: &TimoshenkoKvModel, s: Complex64) -> Complex64 {
    let f = |s: Complex64| 1.0 / m.transfer(s)[0];
    let h = 1e-6 * s.norm();
    let df = (f(s + h) - f(s - h)) / (2.0 * h);
    f(s) / df
}

/// The timoshenko-kv poles at `alpha = k/m` against the eigenvalues of the exported `A_r`, as
/// for eb-fractional: the raw eigenvalue within 1e-6, polished by Newton on the model's own
/// transfer function within 1e-10; Matignon's test against the real parts.
fn assert_tk_poles_are_the_eigenvalues_of_a_r(model: &TimoshenkoKvModel, k: u32, m: u32) {
    // poles within 1e-6 of |s| of the cut (the raw tolerance below) are left out of both:
    // which side of the cut they lie on (1e-12 of |s| for four of air damping 5000) is below
    // the resolution of A_r's eigenvalues (measured: 6e-8 relative at 1/7, whose eigenvalue
    // 9e-8 of |s| above the cut is the finder's pole 1e-12 above it); tk_checked_poles
    // verifies them on Z(s) and counts them
    let off_cut = |s: &Complex64| !(s.re < 0.0 && s.im.abs() <= 1e-6 * s.norm());
    let mine: Vec<Complex64> = tk_checked_poles(model)
        .into_iter()
        .filter(off_cut)
        .collect();
    let ss = model.commensurate_state_space(10).unwrap();
    // the upper half (the eigenvalue solver keeps both members of a pair 1e-9 of |s| from
    // the real axis), once each, without the free rotation's origin (left out of `mine`)
    let mut theirs: Vec<Complex64> = Vec::new();
    for s in ss.poles().unwrap().iter().map(|p| p.s).filter(off_cut) {
        let s = if s.im < 0.0 { s.conj() } else { s };
        if s.norm() != 0.0 && theirs.iter().all(|q| (q - s).norm() > 1e-9 * s.norm()) {
            theirs.push(s);
        }
    }
    assert_eq!(mine.len(), theirs.len(), "{k}/{m}: {mine:?} vs {theirs:?}");
    for p in &mine {
        let q = theirs
            .iter()
            .min_by(|a, b| (*a - p).norm().total_cmp(&(*b - p).norm()))
            .unwrap();
        assert!(
            (q - p).norm() <= 1e-6 * p.norm(),
            "{k}/{m}: pole {p} vs eigenvalue {q}"
        );
        // the raw, once and twice polished eigenvalue: the closest (a pole 1e-11 of |s| from
        // the cut, air damping 5000, is within 3e-11 raw, and Newton's step there can cross
        // the cut onto the next sheet)
        let mut polished = *q;
        let mut best = (q - p).norm();
        for _ in 0..2 {
            polished -= tk_newton_step(model, polished);
            best = best.min((polished - p).norm());
        }
        assert!(
            best <= 1e-10 * p.norm(),
            "{k}/{m}: pole {p} vs eigenvalue {q}, polished {polished}"
        );
    }
    // (a free joint spring's origin makes A_r marginal, not stable)
    let stable = mine.iter().all(|p| p.re < 0.0) && model.joint.stiffness != 0.0;
    assert_eq!(ss.is_stable(), Some(stable), "{k}/{m}");
}

#[test]
fn timoshenko_poles_at_commensurate_orders_are_the_eigenvalues_of_the_exported_a_r() {
    for (k, m) in commensurate_orders() {
        if m == 1 {
            continue; // alpha = 1: the ODE's eigenvalues, the same code path as A
        }
        let alpha = k as f64 / m as f64;
        let model = tk_model("timoshenko-kv-arm.toml", 5, alpha, &[]);
        assert_tk_poles_are_the_eigenvalues_of_a_r(&model, k, m);
    }
}

#[test]
#[ignore = "heavy: 7 x 207 orders; run in release"]
fn timoshenko_poles_on_a_200_order_grid_are_verified_counted_and_continuous() {
    let mut grid: Vec<f64> = (1..=199).map(|i| i as f64 / 200.0).collect();
    grid.extend([0.4, 0.8, 0.79, 0.7904, 0.61, 0.123456, 0.999, 0.9999]);
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    // the golden joint (c = 2, d = 0.1) and the review's (d = 0.5, zeros next to the cut)
    for (file, count, extra) in [
        ("timoshenko-kv-arm.toml", 5, &[][..]),
        ("timoshenko-kv-arm.toml", 20, &[]),
        ("timoshenko-kv-arm.toml", 45, &[]),
        ("timoshenko-kv-arm.toml", 5, &["joint.damping=0.5"]),
        ("timoshenko-kv-arm.toml", 20, &["joint.damping=0.5"]),
        ("timoshenko-kv-arm.toml", 45, &["joint.damping=0.5"]),
        ("template-timoshenko-kv.toml", 20, &[]),
    ] {
        let mut last: Option<(f64, Vec<Complex64>)> = None;
        for &alpha in &grid {
            let p = tk_checked_poles(&tk_model(file, count, alpha, extra));
            if let Some((a0, q)) = &last {
                continuous(q, &p, 0.1).unwrap_or_else(|e| {
                    panic!("{file}, {count} modes, {extra:?}, {a0} -> {alpha}: {e}")
                });
            }
            last = Some((alpha, p));
        }
    }
}

// ---- timoshenko-kv with air damping (issue 18: the drag term) --------------------------------

/// The air damping values (N s/m^2) of the tests on the shipped arm, by where the drag pole
/// `-p` (`p ~ H_00 / J`, about 1.1 air) falls: far below the rigid pair (1e-6: started with
/// the pair), weak (0.5), at the rigid pair's scale (50), and far from the origin, beyond the
/// fifth flexible mode (5000: `p ~ 1.9e4`).
const AIR: [&str; 4] = ["1e-6", "0.5", "50", "5000"];

/// The arm of [`tk_model`] with `beam.air_damping = air` and the joint spring `c`.
fn tk_air(count: usize, alpha: f64, air: &str, c: &str) -> TimoshenkoKvModel {
    let m = tk_model(
        "timoshenko-kv-arm.toml",
        count,
        alpha,
        &[
            &format!("beam.air_damping={air}"),
            &format!("joint.stiffness={c}"),
            "joint.damping=0.5",
        ],
    );
    assert!(timoshenko::rigid_mode_coupled(&m));
    m
}

#[test]
fn timoshenko_air_damping_plant_is_b_z0_inverse_b() {
    // the plant's G (drag term (beta + eta s) / (s (s + p)) with the exact rigid residue and
    // eta from the sum rule, flexible pairs from the pencil with the rigid mode) against
    // G = b^T Z_0(s)^-1 b solved directly by LU at points from the origin to beyond the modes;
    // each term carries the rounding of its eigenpair (~1e-15 relative), summed over 6 terms
    // whose magnitudes exceed |G| by at most ~1e2 near the anti-resonances: 1e-11. (At air
    // 5000 two overdamped roots the joint barely moves are left out of G by design, found on
    // Z(s) one by one: that G is checked by the backward error of the poles instead.)
    for air in &AIR[..3] {
        let m = tk_air(5, 0.7904, air, "2");
        let (plant, near_cut) = timoshenko::timoshenko_plant(&m).unwrap();
        assert!(near_cut.is_empty(), "{air}: {near_cut:?}");
        assert!(plant.is_drag(0), "{air}");
        let p = plant.two_xi_omega[0];
        let h00 = m.damping[(0, 0)];
        // the drag pole is near -H_00 / J (exact for an uncoupled rigid mode)
        assert!((p - h00 / m.modal_mass).abs() <= 0.5 * p, "{air}: p {p}");
        let n = m.mode_count();
        let b = nalgebra::DVector::<Complex64>::from_fn(n, |i, _| m.root_rotation[i].into());
        for s in [
            Complex64::new(1e-3, 2e-3),
            Complex64::new(-0.3, 5.0),
            Complex64::new(-20.0, 150.0),
            Complex64::new(3.0, 2500.0),
            Complex64::new(-500.0, 3.0e4),
            Complex64::new(0.0, 1e6),
        ] {
            let z0 = DMatrix::from_fn(n, n, |i, j| {
                let diag = if i == j {
                    m.modal_mass * (s * s + m.omega[i] * m.omega[i])
                } else {
                    Complex64::new(0.0, 0.0)
                };
                diag + s * m.damping[(i, j)]
            });
            let direct = b.dot(&z0.lu().solve(&b).unwrap());
            let e = plant.eval(s, s.powf(plant.alpha), Complex64::new(0.0, 0.0), None);
            let err = (e.num[0] - direct).norm() / direct.norm();
            assert!(
                err <= 1e-11,
                "{air}, s = {s}: {} vs {direct}, {err:e}",
                e.num[0]
            );
        }
    }
}

#[test]
fn timoshenko_air_damping_poles_at_the_orders_of_issue_18() {
    // every pole a zero of det Z (smallest singular value, 1e-10), on the principal sheet, and
    // as many as the argument principle counts; the free rotation's origin once for c = 0
    for air in AIR {
        for c in ["2", "0"] {
            for alpha in [0.8, 0.79, 0.7904, 0.61, 0.123456, 0.999, 0.9999] {
                let m = tk_air(5, alpha, air, c);
                let p = tk_checked_poles(&m);
                assert!(p.len() >= 5, "air {air}, c {c}, alpha {alpha}: {p:?}");
                if c == "0" {
                    let all = Arm::TimoshenkoKv(m.clone()).try_poles().unwrap();
                    assert_eq!(all.iter().filter(|p| p.s.norm() == 0.0).count(), 1);
                }
            }
        }
    }
    for air in ["0.5", "5000"] {
        let p = tk_checked_poles(&tk_air(45, 0.7904, air, "2"));
        assert!(p.len() >= 45, "45 modes, air {air}: {}", p.len());
    }
}

#[test]
fn timoshenko_air_damping_poles_at_commensurate_orders_are_the_eigenvalues_of_a_r() {
    for (k, m) in commensurate_orders() {
        if m == 1 {
            continue;
        }
        for air in ["0.5", "5000"] {
            let model = tk_air(5, k as f64 / m as f64, air, "2");
            assert_tk_poles_are_the_eigenvalues_of_a_r(&model, k, m);
        }
    }
    // and without a joint spring (the origin left out of both)
    let model = tk_air(5, 0.5, "50", "0");
    assert_tk_poles_are_the_eigenvalues_of_a_r(&model, 1, 2);
}

#[test]
#[ignore = "heavy: 2 x 4 x 207 orders and 2 x 207 runs of the binary; run in release"]
fn timoshenko_air_damping_poles_on_a_200_order_grid_are_verified_counted_and_continuous() {
    let mut grid: Vec<f64> = (1..=199).map(|i| i as f64 / 200.0).collect();
    grid.extend([0.4, 0.8, 0.79, 0.7904, 0.61, 0.123456, 0.999, 0.9999]);
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    for (count, air, c) in [
        (5, "0.5", "2"),
        (5, "50", "2"),
        (5, "5000", "2"),
        (5, "50", "0"),
        (45, "0.5", "2"),
        (45, "50", "2"),
        (45, "5000", "2"),
        (45, "1e-6", "2"),
    ] {
        let mut last: Option<(f64, Vec<Complex64>)> = None;
        for &alpha in &grid {
            let p = tk_checked_poles(&tk_air(count, alpha, air, c));
            if let Some((a0, q)) = &last {
                continuous(q, &p, 0.1).unwrap_or_else(|e| {
                    panic!("{count} modes, air {air}, c {c}, {a0} -> {alpha}: {e}")
                });
            }
            last = Some((alpha, p));
        }
    }
    // through the binary: every order exits 0
    let file = scenario("timoshenko-kv-arm.toml");
    for air in ["0.5", "5000"] {
        for &alpha in &grid {
            crate::common::bin::ok(&[
                "modes",
                "-q",
                "--poles",
                "--format",
                "csv",
                file.to_str().unwrap(),
                "--set",
                &format!("joint.order={alpha}"),
                "--set",
                "joint.stiffness=2",
                "--set",
                "joint.damping=0.5",
                "--set",
                &format!("beam.air_damping={air}"),
                "--set",
                "modes.count=45",
            ]);
        }
    }
}
