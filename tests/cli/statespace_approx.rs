//! `flexlink statespace --approximate` (issue 12 item 6) through the binary: the JSON keeps the
//! keys of every `statespace` form and adds `approximation` (band, order, filter, measured
//! errors); its `A, B, C, D` reproduce the exact transfer function of `frf` over the arm's
//! frequencies to the error the JSON reports; CSV writes one file per matrix; bad flags exit 2.

use crate::common::bin::{ok, run};
use crate::common::data::matrix;
use flexlink::output::statespace::StateSpaceExport;
use nalgebra::DMatrix;
use num_complex::Complex64;

fn approximate(extra: &[&str]) -> StateSpaceExport {
    let mut args = vec!["statespace", "--approximate"];
    args.extend_from_slice(extra);
    serde_json::from_str(&ok(&args)).unwrap()
}

/// `C (jwI - A)^-1 B` of the exported matrices, output `k`.
fn response(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, w: f64, k: usize) -> Complex64 {
    let n = a.nrows();
    let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
        let s = if i == j { w } else { 0.0 };
        Complex64::new(-a[(i, j)], s)
    });
    let rhs = DMatrix::<Complex64>::from_fn(n, 1, |i, _| Complex64::new(b[(i, 0)], 0.0));
    let x = m.lu().solve(&rhs).unwrap();
    (0..n).map(|j| x[j] * c[(k, j)]).sum()
}

#[test]
fn the_seed_arm_exports_an_integer_order_model_with_its_error() {
    let e = approximate(&[]);
    assert_eq!(e.model, "eb-fractional");
    assert_eq!(e.order, 0.5);
    assert_eq!(e.base_order, 1.0);
    let r = e.approximation.clone().unwrap();
    assert_eq!(r.method, "oustaloup");
    let n = r.filter_order;
    assert_eq!(r.zeros_rad_s.len(), n);
    // rigid + 3 modes: [q, dq] and the filter's cells
    assert_eq!(e.states.len(), 8 + n);
    assert_eq!(e.states[8], "oustaloup1");
    let a = matrix(&e, "A");
    assert_eq!((a.nrows(), a.ncols()), (8 + n, 8 + n));
    assert!(r.max_eigenvalue_real_part.unwrap() < 0.0);
    let arm = r.error_over_the_arm.unwrap();
    assert!(arm.worst < 1e-3, "{arm:?}");
    // the band is 3 decades beyond the arm's frequencies
    let [lo, hi] = r.band_hz.unwrap();
    let tau = 2.0 * std::f64::consts::PI;
    assert!((lo * tau * 1e3 / arm.from_rad_s - 1.0).abs() < 1e-12);
    assert!((hi * tau / 1e3 / arm.to_rad_s - 1.0).abs() < 1e-12);
}

/// The exported matrices, read back from JSON, against `frf`'s exact tip response (the modal
/// closed loop with `s^alpha`) over the arm's frequencies: within the worst error the JSON
/// reports there (measured on a finer grid of the same range; 1 % for the grid) plus 1e-12 for
/// the dB/degree round trip of `frf`'s (exact, shortest round-trip) digits.
#[test]
fn the_matrices_reproduce_frf_to_the_reported_error() {
    let e = approximate(&[]);
    let (a, b, c) = (matrix(&e, "A"), matrix(&e, "B"), matrix(&e, "C"));
    let arm = e.approximation.unwrap().error_over_the_arm.unwrap();
    let tau = 2.0 * std::f64::consts::PI;
    let (from, to) = (arm.from_rad_s / tau, arm.to_rad_s / tau);
    let csv = ok(&[
        "frf",
        "--from",
        &from.to_string(),
        "--to",
        &to.to_string(),
        "--points",
        "23",
    ]);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (f, db, deg) = (col("frequency_hz"), col("magnitude_db"), col("phase_deg"));
    let mut rows = 0;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let exact = Complex64::from_polar(10f64.powf(v[db] / 20.0), v[deg].to_radians());
        let ours = response(&a, &b, &c, v[f] * tau, 1);
        let rel = (ours - exact).norm() / exact.norm();
        assert!(
            rel <= arm.worst * 1.01 + 1e-12,
            "{} Hz: {rel} > {}",
            v[f],
            arm.worst
        );
        rows += 1;
    }
    assert_eq!(rows, 23);
}

#[test]
fn band_and_order_are_taken_and_csv_writes_one_file_per_matrix() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m");
    let (code, _, err) = run(&[
        "statespace",
        "--approximate=oustaloup",
        "--band",
        "0.001:1e4",
        "--order",
        "12",
        "--format",
        "csv",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("order 12"), "{err}");
    for m in ["A", "B", "C", "D", "states"] {
        assert!(out.join(format!("{m}.csv")).is_file(), "{m}");
    }
    let states = std::fs::read_to_string(out.join("states.csv")).unwrap();
    assert_eq!(states.lines().count(), 8 + 12);
}

/// `alpha = 1` or `d = 0`: the arm is an ODE already; `--approximate` exports it exactly.
#[test]
fn a_viscous_joint_or_no_damper_exports_the_exact_ode() {
    for set in ["joint.order=1.0", "joint.damping=0"] {
        let e = approximate(&["--set", set]);
        let r = e.approximation.clone().unwrap();
        assert_eq!(r.method, "exact");
        assert_eq!(r.filter_order, 0);
        assert_eq!(e.states.len(), 8);
        assert!(r.max_eigenvalue_real_part.unwrap() < 0.0);
    }
}

#[test]
fn bad_bands_orders_and_combinations_are_exit_2() {
    for (args, needle) in [
        (vec!["--approximate", "--band", "3:1"], "--band 3:1"),
        (vec!["--approximate", "--band", "0:1"], "--band 0:1"),
        (vec!["--approximate", "--band", "x"], "--band x"),
        (vec!["--approximate", "--order", "0"], "--order 0"),
        (vec!["--approximate", "--order", "100000"], "order"),
        // a loop to close needs [control]
        (vec!["--approximate", "--closed-loop"], "--closed-loop"),
        (vec!["--band", "1:2"], "--approximate"),
    ] {
        let mut all = vec!["statespace"];
        all.extend(args.iter());
        let (code, out, err) = run(&all);
        assert_eq!(code, Some(2), "{all:?}: {err}");
        assert!(out.is_empty(), "{all:?}");
        assert!(err.contains(needle), "{all:?}: {err}");
    }
}

/// A PD with kd and a tip gain (no integral: the reference enters as `k_r` times the torque
/// input, so the loop's hub response to a hub torque is the exported `hub_angle / k_r`).
const PD_TIP: [&str; 8] = [
    "--set",
    "control.law=\"pd\"",
    "--set",
    "control.kp=3.0",
    "--set",
    "control.kd=0.2",
    "--set",
    "control.tip_gain=1.5",
];

/// `statespace --approximate --closed-loop` through the binary against `frf` of the same loop
/// (the exact fractional loop, `Arm::loop_response`): with the filter's shift
/// `Delta = d (H(jw) - (jw)^alpha)` (`H` evaluated here from the JSON's `gain`, `zeros_rad_s`,
/// `poles_rad_s`) the approximated loop is the exact one with the joint `c + d H`, so
/// `Y_a / Y - 1 = -Delta P_a`, `P_a` the approximated loop's hub angle per hub torque, here
/// `theta_a / (k_r r)` of the exported matrices: an identity between the exported matrices and
/// `frf`'s digits, checked to 1e-9 (the LU's round-off `eps kappa`, `kappa <= (rho(A) + w) / w`
/// ~ 1e5 at the band's 3 rad/s bottom, plus the dB/degree round trip 1e-14). Its worst over the
/// arm's frequencies is the closed loop's approximation error (printed; bounded by
/// `|T_cl| max |eps|`, the open loop's rule of the README with the loop's damper share), below
/// 1e-3 as the JSON's `error_over_the_arm` (sampled on another grid).
#[test]
fn the_closed_loop_of_the_approximation_is_the_exact_loop_times_the_filter_error() {
    let tk = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/timoshenko-kv-arm.toml"
    );
    // the built-in seed arm (eb-fractional), and timoshenko-kv with the same joint
    let tk_joint = [
        tk,
        "--set",
        "joint.stiffness=2.0",
        "--set",
        "joint.damping=0.5",
        "--set",
        "joint.order=0.5",
        "--set",
        "modes.count=3",
    ];
    for scenario in [&[][..], &tk_joint[..]] {
        approximate_loop_against_frf(scenario);
    }
}

fn approximate_loop_against_frf(scenario: &[&str]) {
    let mut args = vec!["statespace", "--approximate", "--closed-loop"];
    args.extend(scenario.iter());
    args.extend(PD_TIP.iter());
    let e: StateSpaceExport = serde_json::from_str(&ok(&args)).unwrap();
    let r = e.approximation.clone().unwrap();
    assert_eq!(e.inputs, ["reference"]);
    assert_eq!(e.outputs, ["hub_angle", "tip_position", "tip_deflection"]);
    let n = r.filter_order;
    let modes = e.states.iter().filter(|s| s.starts_with("dq")).count();
    assert_eq!(
        e.states.len(),
        2 * modes + n,
        "no integrator: [q, dq, oustaloup1..N]"
    );
    assert!(r.max_eigenvalue_real_part.unwrap() < 0.0);
    let (a, b, c) = (matrix(&e, "A"), matrix(&e, "B"), matrix(&e, "C"));
    let (kp, d, alpha) = (3.0, 0.5, 0.5);
    let h = |s: Complex64| {
        let k = r.gain.unwrap();
        r.zeros_rad_s
            .iter()
            .zip(&r.poles_rad_s)
            .fold(Complex64::new(k, 0.0), |acc, (z, p)| {
                acc * (s + z) / (s + p)
            })
    };
    let arm = r.error_over_the_arm.unwrap();
    let tau = 2.0 * std::f64::consts::PI;
    let mut fargs: Vec<String> = vec!["frf".to_owned()];
    fargs.extend(scenario.iter().map(|s| s.to_string()));
    fargs.extend([
        "--from".to_owned(),
        (arm.from_rad_s / tau).to_string(),
        "--to".to_owned(),
        (arm.to_rad_s / tau).to_string(),
        "--points".to_owned(),
        "61".to_owned(),
    ]);
    fargs.extend(PD_TIP.iter().map(|s| s.to_string()));
    let fargs: Vec<&str> = fargs.iter().map(|s| s.as_str()).collect();
    let csv = ok(&fargs);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (f, db, deg) = (col("frequency_hz"), col("magnitude_db"), col("phase_deg"));
    let mut worst = 0.0f64;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let exact = Complex64::from_polar(10f64.powf(v[db] / 20.0), v[deg].to_radians());
        let w = v[f] * tau;
        let s = Complex64::new(0.0, w);
        let tip = response(&a, &b, &c, w, 1);
        let hub = response(&a, &b, &c, w, 0);
        let delta = d * (h(s) - s.powf(alpha));
        let predicted = -delta * hub / kp;
        let measured = tip / exact - 1.0;
        assert!(
            (measured - predicted).norm() <= 1e-9,
            "{scenario:?} {} Hz: {measured} vs {predicted}",
            v[f]
        );
        worst = worst.max(measured.norm());
    }
    println!(
        "{scenario:?}: closed-loop approximation error over the arm: {worst:.3e} (JSON {:.3e})",
        arm.worst
    );
    // the JSON's grid (40 per decade) and frf's (61 points) sample the loop's resonance
    // peaks at different frequencies: the same order of magnitude, not the same number
    assert!(worst < 1e-3 && arm.worst < 1e-3, "{worst} vs {}", arm.worst);
}
