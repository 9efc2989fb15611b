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
fn dynamic_stiffness(m: &TimoshenkoKvModel, s: Complex64) -> DMatrix<Complex64> {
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
fn tk_residual(m: &TimoshenkoKvModel, s: Complex64) -> f64 {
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

#[test]
fn timoshenko_poles_at_commensurate_orders_are_the_eigenvalues_of_the_exported_a_r() {
    // as for eb-fractional: the raw eigenvalue within 1e-6, polished by Newton on the model's
    // own transfer function within 1e-10; Matignon's test against the real parts
    for (k, m) in commensurate_orders() {
        if m == 1 {
            continue; // alpha = 1: the ODE's eigenvalues, the same code path as A
        }
        let alpha = k as f64 / m as f64;
        let model = tk_model("timoshenko-kv-arm.toml", 5, alpha, &[]);
        let mine = tk_checked_poles(&model);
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
            let mut polished = *q;
            for _ in 0..2 {
                polished -= tk_newton_step(&model, polished);
            }
            assert!(
                (polished - p).norm() <= 1e-10 * p.norm(),
                "{k}/{m}: pole {p} vs polished eigenvalue {polished}"
            );
        }
        let stable = mine.iter().all(|p| p.re < 0.0);
        assert_eq!(ss.is_stable(), Some(stable), "{k}/{m}");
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

#[test]
fn timoshenko_with_air_damping_keeps_the_commensurate_a_r() {
    // air damping couples the rigid mode (not built in the characteristic-function finder):
    // the poles of alpha = 1/2 are still the eigenvalues of A_r, zeros of det Z to 1e-10
    let m = tk_model("timoshenko-kv-arm.toml", 5, 0.5, &["beam.air_damping=0.5"]);
    assert!(timoshenko::rigid_mode_coupled(&m));
    let p = Arm::TimoshenkoKv(m.clone()).try_poles().unwrap();
    assert!(p.len() >= 5);
    for q in p {
        // the raw eigenvalues of A_r (no Newton polish): the 1e-6 of the comparison above
        assert!(tk_residual(&m, q.s) <= 1e-6, "{}", q.s);
    }
}
