//! `flexlink statespace` (issue 8): the exported matrices are the model's, their eigenvalues are
//! the poles `modes --poles` reports, JSON and CSV round-trip exactly.

use crate::common::bin::{flexlink, ok};
use crate::common::data::matrix;
use flexlink::output::statespace::StateSpaceExport;
use nalgebra::DMatrix;

#[test]
fn json_has_the_paper_structure_and_the_reported_poles() {
    let e: StateSpaceExport = serde_json::from_str(&ok(&["statespace"])).unwrap();
    assert_eq!(e.model, "eb-fractional");
    assert_eq!(e.base_order, 0.5);
    assert_eq!(
        e.states.len(),
        16,
        "rigid + 3 modes, 4 states each (seed eq. 17)"
    );
    assert_eq!(e.states[..4], ["q0", "D^1/2 q0", "dq0", "D^3/2 q0"]);
    let ar = matrix(&e, "A_r");
    let a = matrix(&e, "A");
    let b = matrix(&e, "b");
    let r = matrix(&e, "r");
    // A_r = A - b r^T (seed eq. 19)
    assert!((&a - &b * &r - &ar).abs().max() < 1e-12 * ar.abs().max());
    // ones on the super-diagonal of each mode's block (seed eq. 22-23)
    for blk in 0..4 {
        for s in 0..3 {
            assert_eq!(ar[(4 * blk + s, 4 * blk + s + 1)], 1.0);
        }
    }
    // Eigenvalues mu of A_r on the principal sheet, s = mu^2, against modes --poles.
    let mut ours: Vec<(f64, f64)> = ar
        .complex_eigenvalues()
        .iter()
        .filter(|mu| mu.arg().abs() < std::f64::consts::FRAC_PI_2 - 1e-12)
        .map(|mu| mu * mu)
        .filter(|s| s.im >= -1e-9 * s.norm().max(1.0))
        .map(|s| (s.re, s.im))
        .collect();
    ours.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.total_cmp(&y.0)));
    let poles = ok(&["modes", "--poles", "--format", "csv"]);
    let reported: Vec<(f64, f64)> = poles
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[1], v[2])
        })
        .collect();
    assert_eq!(ours.len(), reported.len());
    for (x, y) in ours.iter().zip(&reported) {
        let scale = x.0.hypot(x.1).max(1.0);
        assert!(
            (x.0 - y.0).abs() < 1e-9 * scale && (x.1 - y.1).abs() < 1e-9 * scale,
            "{x:?} vs {y:?}"
        );
    }
}

#[test]
fn csv_round_trips_exactly() {
    let e: StateSpaceExport = serde_json::from_str(&ok(&["statespace"])).unwrap();
    let dir = tempfile::tempdir().unwrap();
    ok(&[
        "statespace",
        "--format",
        "csv",
        "-o",
        dir.path().to_str().unwrap(),
    ]);
    for m in &e.matrices {
        let text = std::fs::read_to_string(dir.path().join(format!("{}.csv", m.name))).unwrap();
        let rows: Vec<Vec<f64>> = text
            .lines()
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows, m.rows, "{}", m.name);
    }
    let states = std::fs::read_to_string(dir.path().join("states.csv")).unwrap();
    assert_eq!(states.lines().collect::<Vec<_>>(), e.states);
    // csv without a directory is a usage error
    let out = flexlink()
        .args(["statespace", "--format", "csv"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `flexlink frf` (modal sum of the transfer function with `(j omega)^alpha`) against the
/// resolvent of the exported commensurate state space, `c (mu I - A_r)^-1 b` with
/// `mu = (j omega)^(1/m)`: two independent evaluations of the same transfer function.
#[test]
fn frf_equals_the_resolvent_of_the_exported_state_space() {
    use num_complex::Complex64;
    let e: StateSpaceExport = serde_json::from_str(&ok(&["statespace"])).unwrap();
    let ar = matrix(&e, "A_r").map(|x| Complex64::new(x, 0.0));
    let b = matrix(&e, "b").map(|x| Complex64::new(x, 0.0));
    let c = matrix(&e, "c").map(|x| Complex64::new(x, 0.0));
    let n = ar.nrows();
    let frf = ok(&["frf", "--from", "0.05", "--to", "80", "--points", "40"]);
    let mut lines = frf.lines();
    assert_eq!(lines.next().unwrap(), "frequency_hz,magnitude_db,phase_deg");
    let mut count = 0;
    let mut prev_phase: Option<f64> = None;
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * v[0]);
        let mu = s.powf(e.base_order);
        let m = DMatrix::<Complex64>::identity(n, n) * mu - &ar;
        let h = (&c * m.lu().solve(&b).unwrap())[(0, 0)];
        // the resolvent's condition number near the lightly damped resonances is ~1/xi, so
        // allow 1e-9 relative in magnitude (about 1e-8 dB) and 1e-7 degree in phase.
        let db = 20.0 * h.norm().log10();
        assert!((db - v[1]).abs() < 1e-7, "{} Hz: {db} vs {}", v[0], v[1]);
        let mut ph = h.arg().to_degrees();
        while ph - v[2] > 180.0 {
            ph -= 360.0;
        }
        while ph - v[2] < -180.0 {
            ph += 360.0;
        }
        assert!(
            (ph - v[2]).abs() < 1e-6,
            "{} Hz: phase {ph} vs {}",
            v[0],
            v[2]
        );
        if let Some(p) = prev_phase {
            assert!((v[2] - p).abs() < 180.0, "phase must be unwrapped");
        }
        prev_phase = Some(v[2]);
        count += 1;
    }
    assert_eq!(count, 40);
}

/// A time response computed from the exported matrices alone, by a Grunwald-Letnikov stepper
/// written here (`h^-beta sum_j w_j x_{n-j} = A_r x_n + b tau_n`, direct O(N^2) sum), equals
/// `flexlink simulate` with `gl-state-space` (the same discretisation, implemented separately)
/// to round-off, and the second-order `trapezoidal` run to the GL method's O(h) error.
#[test]
fn exported_matrices_reproduce_the_simulation() {
    let e: StateSpaceExport = serde_json::from_str(&ok(&["statespace"])).unwrap();
    let ar = matrix(&e, "A_r");
    let b = matrix(&e, "b");
    let c = matrix(&e, "c");
    let n = ar.nrows();
    let (h, steps, every, tau) = (1e-4f64, 2000usize, 10usize, 0.1f64);
    let beta = e.base_order;
    let mut w = vec![1.0];
    for j in 1..=steps {
        let prev = w[j - 1];
        w.push(prev * (1.0 - (1.0 + beta) / j as f64));
    }
    let hb = h.powf(-beta);
    let lu = (DMatrix::<f64>::identity(n, n) * hb - &ar).lu();
    let mut xs: Vec<nalgebra::DVector<f64>> = vec![nalgebra::DVector::zeros(n)];
    let mut tip = vec![0.0];
    for k in 1..=steps {
        let mut hist = nalgebra::DVector::zeros(n);
        for j in 1..=k {
            hist += &xs[k - j] * w[j];
        }
        let rhs = b.column(0) * tau - hist * hb;
        let x = lu.solve(&rhs).unwrap();
        tip.push((&c * &x)[(0, 0)]);
        xs.push(x);
    }
    let dir = tempfile::tempdir().unwrap();
    let read_tip = |method: &str| -> Vec<f64> {
        let out = dir.path().join(method);
        ok(&[
            "simulate",
            "--quiet",
            "-o",
            out.to_str().unwrap(),
            "--set",
            &format!("simulation.method={method}"),
            "--set",
            "simulation.duration=0.2",
            "--set",
            "simulation.step=1e-4",
            "--set",
            "output.every=10",
        ]);
        let mut rdr = csv::Reader::from_path(out.join("tip.csv")).unwrap();
        rdr.records()
            .map(|r| r.unwrap()[3].parse().unwrap())
            .collect()
    };
    let gl = read_tip("gl-state-space");
    let trap = read_tip("trapezoidal");
    assert_eq!(gl.len(), steps / every + 1);
    let peak = tip.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (k, (g, t)) in gl.iter().zip(&trap).enumerate() {
        let ours = tip[k * every];
        // same scheme, different code: round-off, amplified by the O(N) history sums
        assert!(
            (g - ours).abs() < 1e-9 * peak,
            "t = {}: {g} vs {ours}",
            k as f64 * every as f64 * h
        );
        // the first-order GL error at h = 1e-4 is a few 1e-3 of the peak here
        assert!(
            (t - ours).abs() < 3e-2 * peak,
            "t = {}: trapezoidal {t} vs {ours}",
            k as f64 * every as f64 * h
        );
    }
}

/// A PID with kd and a tip gain on the built-in seed arm (`alpha = 1/2`, `d = 0.5`).
const PID: [&str; 10] = [
    "--set",
    "control.law=\"pid\"",
    "--set",
    "control.kp=3.0",
    "--set",
    "control.ki=0.5",
    "--set",
    "control.kd=0.2",
    "--set",
    "control.tip_gain=1.5",
];

/// `modes --poles --format csv` of `args`, as `(re, im)`.
fn reported_poles(args: &[&str]) -> Vec<(f64, f64)> {
    let mut all = vec!["modes", "--poles", "--format", "csv"];
    all.extend_from_slice(args);
    ok(&all)
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[1], v[2])
        })
        .collect()
}

/// The principal-sheet eigenvalues `mu^m` (`|arg mu| < pi/m`, `Im s >= 0`) of `A_r` read back
/// from the JSON, balanced first by the magnitudes of the slots (`D^{s/m}` of mode `i` scaled
/// by `omega_i^{-s/m}`, `omega_i` estimated from the diagonal block's last row, `|A_r[last,
/// base]|^{1/2}`: a similarity, the same eigenvalues).
fn loop_eigenvalues(e: &StateSpaceExport, m: usize) -> Vec<(f64, f64)> {
    let ar = matrix(e, "A_r");
    let n = ar.nrows();
    let per = 2 * m;
    let modes = e.states.iter().filter(|s| s.starts_with("dq")).count();
    let scale: Vec<f64> = (0..n)
        .map(|r| {
            if r < per * modes {
                let base = per * (r / per);
                let w = ar[(base + per - 1, base)].abs().sqrt().max(1.0);
                w.powf(-((r % per) as f64) / m as f64)
            } else {
                1.0
            }
        })
        .collect();
    let b = DMatrix::from_fn(n, n, |i, j| ar[(i, j)] * scale[i] / scale[j]);
    let lim = std::f64::consts::PI / m as f64;
    let mut out: Vec<(f64, f64)> = b
        .complex_eigenvalues()
        .iter()
        .filter(|mu| mu.arg().abs() < lim - 1e-12)
        .map(|mu| mu.powf(m as f64))
        .filter(|s| s.im >= -1e-9 * s.norm().max(1.0))
        .map(|s| (s.re, s.im.max(0.0)))
        .collect();
    out.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.total_cmp(&y.0)));
    out
}

/// `statespace --closed-loop` on the fractional damper (issue 12 item 6): the loop of a PID
/// with kd and a tip gain in the arm's commensurate form, `D^(1/m) x = A_r x + b r`, its
/// principal-sheet eigenvalues against `modes --poles` of the same loop (the characteristic-
/// function finder: an independent computation) to 1e-10 relative (the balanced eigenproblem's
/// round-off, measured below 1e-11, against the finder's 1e-11 Newton residual); eb-fractional
/// at 1/2 and 2/3, timoshenko-kv at 1/2. The integrator is the chain of `m` states `z, D^1/m z, ..`.
#[test]
fn the_closed_loop_on_a_fractional_damper_is_its_commensurate_form() {
    let tk = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/timoshenko-kv-arm.toml"
    );
    for (file, sets, m) in [
        (None, vec![], 2usize),
        (None, vec!["--set", "joint.order=0.6666666666666666"], 3),
        (
            Some(tk),
            vec![
                "--set",
                "joint.stiffness=2.0",
                "--set",
                "joint.damping=0.5",
                "--set",
                "joint.order=0.5",
                "--set",
                "modes.count=3",
            ],
            2,
        ),
    ] {
        let mut args: Vec<&str> = file.into_iter().collect();
        args.extend(sets.iter());
        args.extend(PID.iter());
        let mut ss = vec!["statespace", "--closed-loop"];
        ss.extend(args.iter());
        let e: StateSpaceExport = serde_json::from_str(&ok(&ss)).unwrap();
        assert_eq!(e.base_order, 1.0 / m as f64, "{args:?}");
        assert_eq!(e.inputs, ["reference"]);
        assert_eq!(e.outputs, ["hub_angle", "tip_position", "tip_deflection"]);
        assert_eq!(e.states.last().unwrap(), &format!("D^{}/{m} z", m - 1));
        let (ar, b, c) = (matrix(&e, "A_r"), matrix(&e, "b"), matrix(&e, "C"));
        assert_eq!((b.nrows(), c.ncols()), (ar.nrows(), ar.ncols()));
        let ours = loop_eigenvalues(&e, m);
        let reported = reported_poles(&args);
        assert_eq!(
            ours.len(),
            reported.len(),
            "{args:?}: {ours:?} vs {reported:?}"
        );
        let mut worst = 0.0f64;
        for (x, y) in ours.iter().zip(&reported) {
            let scale = x.0.hypot(x.1).max(1e-300);
            worst = worst.max((x.0 - y.0).hypot(x.1 - y.1) / scale);
        }
        println!("{args:?}: {} poles, worst {worst:.2e}", ours.len());
        assert!(worst <= 1e-10, "{args:?}: {worst:e}");
    }
}

/// An order with no commensurate form of `m <= 16` (the open-loop export's rule) is exit 2
/// naming `joint.order` and pointing to `--approximate --closed-loop`.
#[test]
fn a_fractional_loop_without_a_commensurate_form_is_exit_2() {
    let mut args = vec!["statespace", "--closed-loop", "--set", "joint.order=0.123"];
    args.extend(PID.iter());
    let (code, out, err) = crate::common::bin::run(&args);
    assert_eq!(code, Some(2), "{err}");
    assert!(out.is_empty());
    assert!(
        err.contains("joint.order") && err.contains("--approximate --closed-loop"),
        "{err}"
    );
}
