//! The closed-loop poles of a stiff timoshenko-kv joint (issue 18: `c` from `2.4e5` to `1e7`
//! with `d = 0.5` on 20 and 45 modes left one pole near `sqrt(c / J)` unverified, because the
//! modal `G ~ -1/K` loses digits there), checked against answers computed other ways:
//! - at `alpha = 1` (the command's ODE path) the eigenvalues of the exported state-space `A`
//!   (nalgebra's Schur form in the test), each within its first-order error bound
//!   `kappa n u ||A||_F` (`kappa` from the singular vectors of `A - lambda I`, Wilkinson), and
//!   each a zero of `Z(s)`;
//! - at `alpha = 1/2` the eigenvalues `mu` of the exported commensurate `A_r`, `s = mu^2`, to
//!   the same bound carried through `ds = 2 mu dmu`;
//! - at other orders the smallest singular value of `Z(s)` written here (SVD, not the finder's
//!   LU), the argument-principle count, and continuity in `c` on a log grid.
//!
//! The wide scan (c 1e-2..1e9, four `d`, four mode counts, 23 orders, with and without air
//! damping) is `#[ignore]`d: `cargo test --release --test physics poles_stiff -- --ignored`.
//! It fails on any pole of the finder that is not a zero of `Z(s)` or a count that disagrees,
//! and on a refusal below `c = 1e7` or with fewer than 10 modes; the refusals above are
//! printed (not built: README Status), and so are the ODE path's (alpha = 1, d = 0) poles that
//! miss 1e-10 (measured: 381 of 8832, the hub pole at c >= 1e7, 1e-10..2e-7). 357 s in release.

use flexlink::arm::Arm;
use flexlink::build;
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use flexlink::poles::{self, timoshenko};
use flexlink::scenario::{self, Source};
use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::common::bin::scenario;

const PI: f64 = std::f64::consts::PI;
const U: f64 = f64::EPSILON / 2.0;

/// The residual every pole must reach: the issue's `1e-10` relative (the finder accepts at
/// a backward error of `1e-11`, `timoshenko::BACKWARD_TOL`).
const RESIDUAL: f64 = 1e-10;

/// The shipped timoshenko-kv arm with `count` modes, joint `c + d s^alpha`, air damping `air`.
fn arm(count: usize, alpha: f64, c: f64, d: f64, air: f64) -> TimoshenkoKvModel {
    let sets = [
        format!("modes.count={count}"),
        format!("joint.order={alpha}"),
        format!("joint.stiffness={c:e}"),
        format!("joint.damping={d:e}"),
        format!("beam.air_damping={air:e}"),
    ];
    let file = scenario("timoshenko-kv-arm.toml");
    let scn = scenario::load(&Source::read(&file).unwrap(), &sets).unwrap();
    let set = build::mode_set(&scn).unwrap();
    match build::linear_arm(&scn, &set).unwrap() {
        Arm::TimoshenkoKv(m) => m,
        other => panic!("not timoshenko-kv: {other:?}"),
    }
}

/// The relative residual of `det Z(s) = 0`, `Z(s) = J s^2 I + s H + J W2 + (c + d s^alpha)
/// b b^T`: the smallest singular value of `Z(s)` (SVD, not the finder's LU) over a term-by-term
/// bound of `||Z||` (Tisseur 2000), the one of tests/physics/poles.rs.
use super::poles::tk_residual as residual;

/// The finder's poles (the characteristic-function search, at any order in `(0, 1]`), each a
/// zero of `det Z` to [`RESIDUAL`] and on the principal sheet.
fn verified(m: &TimoshenkoKvModel) -> Result<Vec<Complex64>, String> {
    let (c, alpha) = (m.joint.stiffness, m.joint.order);
    let found = poles::timoshenko_poles_until(m, None).map_err(|e| e.to_string())?;
    for p in &found {
        let r = residual(m, *p);
        if r > RESIDUAL || p.arg().abs() > PI {
            return Err(format!(
                "c {c:e} alpha {alpha}: pole {p} has residual {r:e}"
            ));
        }
    }
    Ok(found)
}

/// [`verified`], and as many (conjugates counted) as the argument principle counts on the
/// plant, plus the poles next to the cut found one by one (module docs of
/// `poles::timoshenko_poles_until`).
fn counted(m: &TimoshenkoKvModel) -> Result<Vec<Complex64>, String> {
    let found = verified(m)?;
    let (plant, near_cut) = timoshenko::timoshenko_plant(m).map_err(|e| e.to_string())?;
    let mut count = poles::count_zeros(&plant).map_err(|e| e.to_string())?;
    for l in near_cut {
        if let Some(s) = timoshenko::near_cut_pole(m, l).map_err(|e| e.to_string())? {
            count += if s.im == 0.0 { 1 } else { 2 };
        }
    }
    let real = found.iter().filter(|p| p.im == 0.0).count();
    if 2 * found.len() - real != count {
        return Err(format!(
            "c {:e} alpha {}: {} found (conjugates counted), argument principle {count}",
            m.joint.stiffness,
            m.joint.order,
            2 * found.len() - real
        ));
    }
    Ok(found)
}

/// The eigenvalues of `a` with Wilkinson's first-order error bound each:
/// `kappa n u ||a||_F`, `kappa = 1 / |y^H x|` from the right and left singular vectors of the
/// smallest singular value of `a - lambda I` (unit eigenvectors to first order).
fn eigen_with_bounds(a: &DMatrix<f64>) -> Vec<(Complex64, f64)> {
    let n = a.nrows();
    let ac = a.map(|v| Complex64::new(v, 0.0));
    let norm = a.norm();
    a.complex_eigenvalues()
        .iter()
        .map(|&l| {
            let shifted = &ac - DMatrix::from_diagonal_element(n, n, l);
            let svd = shifted.svd(true, true);
            let k = (0..n)
                .min_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j]))
                .unwrap();
            let left = svd.u.as_ref().unwrap().column(k).into_owned();
            let right = svd.v_t.as_ref().unwrap().row(k).adjoint();
            let kappa = 1.0 / left.dotc(&right).norm();
            (l, kappa * n as f64 * U * norm)
        })
        .collect()
}

/// Every finder pole `mine` (upper half plane and axis) has an eigenvalue `theirs` within
/// twice its bound plus the finder's own error (`RESIDUAL |s|`), and the counts agree.
fn assert_matched(label: &str, mine: &[Complex64], theirs: &[(Complex64, f64)]) {
    assert_eq!(mine.len(), theirs.len(), "{label}: {mine:?} vs {theirs:?}");
    for p in mine {
        let (q, bound) = theirs
            .iter()
            .min_by(|a, b| (a.0 - p).norm().total_cmp(&(b.0 - p).norm()))
            .unwrap();
        let tol = 2.0 * bound + RESIDUAL * p.norm();
        assert!(
            (q - p).norm() <= tol,
            "{label}: pole {p} vs eigenvalue {q}: {:e} > {tol:e}",
            (q - p).norm()
        );
    }
}

#[test]
fn stiff_joint_poles_at_alpha_1_are_the_eigenvalues_of_the_exported_a() {
    // the command's poles at alpha = 1 (the viscous joint's ODE: `timoshenko_poles_until` is
    // for 0 < alpha < 1), each a zero of Z(s), against eig(A) computed here
    for (count, c) in [(20, 1e6), (20, 1e7), (45, 1e6)] {
        let m = arm(count, 1.0, c, 0.5, 0.0);
        let mine: Vec<Complex64> = flexlink::arm::tk_try_poles_until(&m, None)
            .unwrap()
            .into_iter()
            .map(|p| p.s)
            .collect();
        for p in &mine {
            let r = residual(&m, *p);
            assert!(
                r <= RESIDUAL,
                "{count} modes, c {c:e}: pole {p} residual {r:e}"
            );
        }
        let theirs: Vec<(Complex64, f64)> = eigen_with_bounds(&m.state_space().a)
            .into_iter()
            .filter(|(l, _)| l.im >= 0.0)
            .collect();
        assert_matched(&format!("{count} modes, c {c:e}"), &mine, &theirs);
    }
}

#[test]
fn stiff_joint_poles_at_alpha_half_are_the_eigenvalues_of_the_exported_a_r() {
    for (count, c) in [(20, 1e6), (20, 1e7)] {
        let m = arm(count, 0.5, c, 0.5, 0.0);
        // the finder's poles, without those within 1e-6 |s| of the cut (below A_r's
        // resolution of which side they are on: tests/physics/poles.rs)
        let off_cut = |s: &Complex64| !(s.re < 0.0 && s.im.abs() <= 1e-6 * s.norm());
        let mine: Vec<Complex64> = counted(&m).unwrap().into_iter().filter(off_cut).collect();
        let ss = m.commensurate_state_space(10).unwrap();
        assert_eq!(ss.order_denominator, 2);
        // principal sheet |arg mu| < pi/2, upper half plane, s = mu^2 with |ds| = 2 |mu| |dmu|
        let theirs: Vec<(Complex64, f64)> = eigen_with_bounds(&ss.a_r)
            .into_iter()
            .filter(|(mu, _)| mu.re > 0.0 && mu.im >= 0.0)
            .map(|(mu, e)| (mu * mu, 2.0 * mu.norm() * e))
            .filter(|(s, _)| off_cut(s))
            .collect();
        assert_matched(&format!("{count} modes, c {c:e}, 1/2"), &mine, &theirs);
        // Matignon: stable iff every verified pole is in the left half plane
        assert_eq!(ss.is_stable(), Some(mine.iter().all(|p| p.re < 0.0)));
    }
}

#[test]
fn stiff_joint_poles_at_other_orders_are_zeros_of_z_and_counted() {
    // the failing set of the issue (exit 1 before): 20 and 45 modes, d = 0.5
    for (count, alpha, c) in [
        (20, 0.5, 1e6),
        (20, 0.3, 2.4e5),
        (20, 0.99, 1e6),
        (20, 0.7904, 1e7),
        (45, 0.99, 2.4e5),
        (45, 0.3, 1e6),
    ] {
        let m = arm(count, alpha, c, 0.5, 0.0);
        let p = counted(&m).unwrap_or_else(|e| panic!("{count} modes: {e}"));
        assert!(
            p.len() > count,
            "{count} modes, {alpha}, {c:e}: {}",
            p.len()
        );
    }
    // with air damping (the drag term)
    let m = arm(20, 0.5, 1e6, 0.5, 0.5);
    counted(&m).unwrap();
}

/// Every pole of `a` has a partner in `b` within `tol |s|` and vice versa, except poles within
/// `0.1` of the cut (which may leave or enter the principal sheet).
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
fn stiff_joint_poles_move_continuously_in_c() {
    // c from 1e4 to 1e7, 8 per decade (ratio 1.33: the hub pole ~ sqrt(c / J) moves by 15 %
    // per step, the others less; 0.2 admits it)
    let mut last: Option<(f64, Vec<Complex64>)> = None;
    for i in 0..=24 {
        let c = 1e4 * 10f64.powf(i as f64 / 8.0);
        let p = verified(&arm(20, 0.5, c, 0.5, 0.0)).unwrap();
        if let Some((c0, q)) = &last {
            continuous(q, &p, 0.2).unwrap_or_else(|e| panic!("c {c0:e} -> {c:e}: {e}"));
        }
        last = Some((c, p));
    }
}

#[test]
#[ignore = "heavy: ~7700 cases; run in release"]
fn stiff_joint_scan_over_c_d_modes_orders_and_air() {
    let mut orders: Vec<f64> = (1..=19).map(|i| i as f64 / 20.0).collect();
    orders.extend([0.7904, 0.123456, 0.99, 1.0]);
    let mut failures = Vec::new();
    let mut refused = Vec::new();
    let mut ode = Vec::new();
    let mut cases = 0;
    for air in [0.0, 0.5] {
        for count in [5, 10, 20, 45] {
            for d in [0.0, 0.05, 0.5, 5.0] {
                for e in -2..=9 {
                    let c = 10f64.powi(e);
                    for &alpha in &orders {
                        cases += 1;
                        let m = arm(count, alpha, c, d, air);
                        // the command's path (the ODE's eigenvalues at alpha = 1 or d = 0)
                        let p = match flexlink::arm::tk_try_poles_until(&m, None) {
                            Ok(p) => p,
                            Err(e) => {
                                // a refusal (exit 1 naming the pole): allowed only where it is
                                // known not built (README Status: c >= 1e7, 10 modes or more)
                                let f = format!(
                                    "air {air} modes {count} d {d} c {c:e} alpha {alpha}: {e}"
                                );
                                if c < 1e7 || count < 10 {
                                    failures.push(f.clone());
                                }
                                refused.push(f);
                                continue;
                            }
                        };
                        // every pole given is a zero of Z(s), and all of them are given
                        let mut check = Ok(());
                        for s in p.iter().map(|p| p.s).filter(|s| s.norm() != 0.0) {
                            let r = residual(&m, s);
                            if r > RESIDUAL {
                                check = Err(format!("pole {s} residual {r:e}"));
                            }
                        }
                        if check.is_ok() && alpha < 1.0 && d != 0.0 {
                            check = counted(&m).map(|_| ());
                        }
                        if let Err(e) = check {
                            let f =
                                format!("air {air} modes {count} d {d} c {c:e} alpha {alpha}: {e}");
                            // the ODE's eigenvalues (alpha = 1 or d = 0, not the finder):
                            // measured, the hub pole of c >= 1e7 (and 1e6 with air damping at
                            // alpha = 1) misses 1e-10 (1e-10..2e-7); printed, not asserted
                            if alpha < 1.0 && d != 0.0 {
                                failures.push(f);
                            } else {
                                ode.push(f);
                            }
                        }
                    }
                }
            }
        }
    }
    for f in &refused {
        eprintln!("refused: {f}");
    }
    for f in &ode {
        eprintln!("ODE path: {f}");
    }
    for f in &failures {
        eprintln!("FAILED: {f}");
    }
    eprintln!(
        "{cases} cases: {} refused, {} ODE-path residuals above 1e-10, {} failures",
        refused.len(),
        ode.len(),
        failures.len()
    );
    assert!(failures.is_empty(), "{} of {cases} failed", failures.len());
}

/// Issue 18's ODE path (`alpha = 1`, or no damper `d = 0`) at stiff joints: the eigenvalues
/// of `A` were given with a hub pole whose residual on `Z(s)` was 1e-10..5e-7 (this file's
/// ignored scan). `tk_try_poles_until` now verifies each and polishes it by Newton's method on
/// `det Z` where it is above the tolerance: every pole a zero of `Z(s)` to [`RESIDUAL`] by the
/// smallest singular value computed here, and at `alpha = 1` (5 and 20 modes) each an
/// eigenvalue of the exported `A` within Wilkinson's bound.
#[test]
fn stiff_joint_poles_on_the_ode_path_are_verified() {
    // (modes, alpha, c, d, air, compare with eig(A))
    let cases = [
        (5, 1.0, 1e9, 0.5, 0.0, true),
        (20, 1.0, 1e9, 0.5, 0.0, true),
        (5, 1.0, 1e6, 0.5, 0.5, true),
        (20, 0.5, 1e9, 0.0, 0.0, false),
        (45, 1.0, 1e7, 0.5, 0.0, false),
    ];
    for (count, alpha, c, d, air, eig) in cases {
        let label = format!("{count} modes, alpha {alpha}, c {c:e}, d {d}, air {air}");
        let m = arm(count, alpha, c, d, air);
        let mine: Vec<Complex64> = flexlink::arm::tk_try_poles_until(&m, None)
            .unwrap_or_else(|e| panic!("{label}: {e}"))
            .into_iter()
            .map(|p| p.s)
            .collect();
        for p in &mine {
            let r = residual(&m, *p);
            assert!(r <= RESIDUAL, "{label}: pole {p} residual {r:e}");
        }
        if eig {
            let theirs: Vec<(Complex64, f64)> = eigen_with_bounds(&m.state_space().a)
                .into_iter()
                .filter(|(l, _)| l.im >= 0.0)
                .collect();
            assert_matched(&label, &mine, &theirs);
        }
    }
}
