//! The linear timoshenko-kv model (issue 5 item 1, issue 8 export; MODEL.md sections 3 and 4):
//! the exact propagator against a step response that involves no time stepping and no matrix
//! exponential (contour integrals of the modal transfer function), for each theory with
//! Kelvin-Voigt and air damping on; the trapezoidal stepper's order at alpha = 1 and 0.5 (against
//! the exact propagator and the eb-fractional oracle); energy; the CLI export and FRF.

use crate::common::arms::{joint, seed_arm};
use crate::common::bin::{flexlink, ok};
use crate::common::data::{matrix, read_csv_numbers};
use crate::common::oracle;
use flexlink::beam::{Link, RootBoundary, Theory};
use flexlink::fractional::HistoryMode;
use flexlink::integrate::timoshenko_kv::simulate;
use flexlink::integrate::{InitialState, NoObserver, Trajectory};
use flexlink::integrate::{Method, StepOptions};
use flexlink::model::eb_fractional::{Derivative, EbFractionalModel, FractionalJoint};
use flexlink::model::input::Input;
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use flexlink::modes;
use flexlink::output::statespace::StateSpaceExport;
use nalgebra::DMatrix;
use num_complex::Complex64;

const KV: f64 = 7.15e6;
const AIR: f64 = 0.5;

/// The arm of scenarios/timoshenko-kv-arm.toml (aluminium 0.5 m, 20 x 5 mm) with a small tip
/// inertia so that every boundary term is exercised.
fn link(theory: Theory) -> Link {
    Link {
        length: 0.5,
        density: 2700.0,
        youngs_modulus: 70e9,
        area: 0.02 * 0.005,
        second_moment: 0.02 * 0.005f64.powi(3) / 12.0,
        shear_modulus: 26e9,
        shear_coefficient: 5.0 / 6.0,
        theory,
        hub_inertia: 0.002,
        tip_mass: 0.1,
        tip_inertia: 1e-5,
        root: RootBoundary::Pinned,
    }
}

fn model(
    theory: Theory,
    count: usize,
    kv: f64,
    air: f64,
    joint: FractionalJoint,
) -> TimoshenkoKvModel {
    let set = modes::solve_exact(&link(theory), count, 0.0).unwrap();
    TimoshenkoKvModel::new(&set, kv, air, joint, Derivative::Caputo).unwrap()
}

fn run(
    m: &TimoshenkoKvModel,
    input: &Input,
    method: Method,
    h: f64,
    t: f64,
    every: usize,
    init: &InitialState,
) -> Trajectory {
    let opts = StepOptions {
        step: h,
        duration: t,
        method,
        history: HistoryMode::Fast,
        every,
    };
    simulate(m, input, init, &opts, &mut NoObserver).unwrap()
}

/// Unit-step response of `[theta, w(L)]` with no time stepping: the inverse Laplace transform
/// `y(t) = sum_k (1/2 pi i) ∮_{C_k} e^{st} Y(s)/s ds` over small circles around the poles of
/// `Y(s)/s` (the eigenvalues of `A`, and 0), with `Y` from the modal dynamic stiffness
/// ([`TimoshenkoKvModel::transfer`], one complex LU per point, not `A`). The trapezoidal rule on
/// a circle of radius `rho` around a cluster, the nearest other pole at distance `>= 4 rho`,
/// converges like `4^-N` for the pole part and like `(e rho t / N)^N` for the entire factor
/// `e^{st}`; with `rho t <= 1` (`rho <= 1 / t_max`) and `N = 64` the quadrature is exact to
/// round-off. The pole positions only place the circles (any error in them smaller than `rho`
/// changes nothing).
struct ContourOracle {
    /// `(s_k, weight_k, Y(s_k)/s_k)`: the integral is `Re sum_k weight_k e^{s_k t} Y_k`.
    nodes: Vec<(Complex64, Complex64, [Complex64; 2])>,
}

impl ContourOracle {
    fn new(m: &TimoshenkoKvModel, t_max: f64) -> Self {
        let sigma = m.balancing_scale();
        let mut poles = m.state_space().eigenvalues(&sigma);
        poles.push(Complex64::new(0.0, 0.0));
        // clusters: poles closer than 1e-6 (1 + |s|) are one (double poles, zero)
        let mut centers: Vec<Complex64> = Vec::new();
        for p in poles {
            if !centers
                .iter()
                .any(|c| (c - p).norm() < 1e-6 * (1.0 + p.norm()))
            {
                centers.push(p);
            }
        }
        let n = 64;
        let mut nodes = Vec::new();
        for (i, c) in centers.iter().enumerate() {
            let d = centers
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, o)| (o - c).norm())
                .fold(f64::INFINITY, f64::min);
            let rho = (0.25 * d).min(1.0 / t_max);
            for k in 0..n {
                let e =
                    Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * k as f64 / n as f64);
                let s = c + rho * e;
                let y = m.transfer(s);
                // (1/2 pi i) ∮ f ds = (1/N) sum f(s_k) rho e^{i phi_k}
                nodes.push((s, rho * e / n as f64, [y[0] / s, y[1] / s]));
            }
        }
        ContourOracle { nodes }
    }

    fn step(&self, t: f64) -> [f64; 2] {
        if t <= 0.0 {
            return [0.0; 2];
        }
        let mut y = [Complex64::new(0.0, 0.0); 2];
        for (s, w, v) in &self.nodes {
            let e = (s * t).exp() * w;
            y[0] += e * v[0];
            y[1] += e * v[1];
        }
        [y[0].re, y[1].re]
    }

    /// Response to a bang-bang torque `+a` on `[0, T/2)`, `-a` on `[T/2, T)`.
    fn bang_bang(&self, a: f64, dur: f64, t: f64) -> [f64; 2] {
        let (r0, r1, r2) = (self.step(t), self.step(t - 0.5 * dur), self.step(t - dur));
        [
            a * (r0[0] - 2.0 * r1[0] + r2[0]),
            a * (r0[1] - 2.0 * r1[1] + r2[1]),
        ]
    }
}

/// Max error of hub angle and tip position against `exact`, relative to their peaks.
fn rel_error(m: &TimoshenkoKvModel, traj: &Trajectory, exact: impl Fn(f64) -> [f64; 2]) -> f64 {
    let (mut e, mut p) = ([0.0f64; 2], [0.0f64; 2]);
    for (k, &t) in traj.time.iter().enumerate() {
        let x = exact(t);
        let ours = [m.hub_angle(&traj.q[k]), m.tip_position(&traj.q[k])];
        for o in 0..2 {
            e[o] = e[o].max((ours[o] - x[o]).abs());
            p[o] = p[o].max(x[o].abs());
        }
    }
    (e[0] / p[0]).max(e[1] / p[1])
}

fn rel_diff(m: &TimoshenkoKvModel, a: &Trajectory, b: &Trajectory) -> f64 {
    let (mut e, mut p) = (0.0f64, 0.0f64);
    for k in 0..a.time.len() {
        assert_eq!(a.time[k], b.time[k]);
        for f in [
            TimoshenkoKvModel::hub_angle,
            TimoshenkoKvModel::tip_position,
        ] {
            let (x, y) = (f(m, &a.q[k]), f(m, &b.q[k]));
            e = e.max((x - y).abs());
            p = p.max(y.abs());
        }
    }
    e / p
}

const BANG: Input = Input::BangBang {
    amplitude: 0.5,
    start: 0.0,
    duration: 0.25,
};

#[test]
fn exact_propagator_equals_the_contour_oracle_at_any_step_for_each_theory() {
    // joint spring and damper on; then a free joint (the rigid mode's double pole at 0, and the
    // real pole air damping gives it, inside the contours)
    let cases = [
        (Theory::EulerBernoulli, 2.0, 0.02),
        (Theory::Rayleigh, 2.0, 0.02),
        (Theory::Shear, 2.0, 0.02),
        (Theory::Timoshenko, 2.0, 0.02),
        (Theory::Timoshenko, 0.0, 0.0),
    ];
    for (theory, c, d) in cases {
        let m = model(theory, 4, KV, AIR, joint(c, d, 1.0));
        assert!(
            m.damping[(1, 2)].abs() > 1e-3 * m.damping[(1, 1)],
            "H must be dense"
        );
        let oracle = ContourOracle::new(&m, 0.5);
        let init = InitialState::at_rest(m.mode_count());
        // Steps 2^-7 ~ 7.8e-3 s and 2^-13 ~ 1.2e-4 s: the jumps of the input (0, 1/8, 1/4 s)
        // fall exactly on both grids. Tolerance: each step rounds at ~ dim eps relative, and
        // over N <= 4096 steps of a marginally stable (rigid + lightly damped) system the
        // errors add at most linearly: N dim eps ~ 4096 * 10 * 2.2e-16 ~ 1e-11; the oracle's
        // LU solves add ~ cond eps ~ 1e-12. 1e-10 leaves a factor 10 for the exponential.
        for (h, every) in [(2f64.powi(-7), 1), (2f64.powi(-13), 64)] {
            let traj = run(&m, &BANG, Method::Exact, h, 0.5, every, &init);
            let err = rel_error(&m, &traj, |t| oracle.bang_bang(0.5, 0.25, t));
            eprintln!("{theory:?} c = {c} h = {h:e}: exact propagator vs contour oracle {err:.2e}");
            assert!(err < 1e-10, "{theory:?} c = {c} h = {h}: {err:e}");
        }
    }
}

#[test]
fn contour_oracle_reproduces_the_eb_matrix_exponential_oracle() {
    // The oracle itself against oracle::ode_step_response (an independent matrix exponential)
    // on a model with diagonal H, built from the same numbers as an EbFractionalModel.
    let eb = seed_arm([0.0, 0.01, 0.02, 0.03], joint(2.0, 0.05, 1.0));
    let m = from_eb(&eb);
    let oracle = ContourOracle::new(&m, 1.0);
    let times: Vec<f64> = (1..50).map(|k| 0.02 * k as f64).collect();
    let ode = oracle::ode_step_response(&eb, &times).unwrap();
    let peak = ode.iter().map(|s| s.hub_angle.abs()).fold(0.0, f64::max);
    for s in &ode {
        let y = oracle.step(s.time);
        // both exact to ~1e-13 relative (exponential with ||M t|| <~ 300, quadrature)
        assert!((y[0] - s.hub_angle).abs() < 1e-11 * peak, "t = {}", s.time);
        assert!(
            (y[1] - s.tip_position).abs() < 1e-11 * peak,
            "t = {}",
            s.time
        );
    }
}

/// The timoshenko-kv model with the numbers of an eb-fractional one: `H = diag(2 xi omega J)`.
fn from_eb(eb: &EbFractionalModel) -> TimoshenkoKvModel {
    let n = eb.mode_count();
    TimoshenkoKvModel {
        omega: eb.omega.clone(),
        root_rotation: eb.root_slope.clone(),
        tip_displacement: eb.tip_displacement.clone(),
        damping: DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                2.0 * eb.damping_ratio[i] * eb.omega[i] * eb.modal_mass
            } else {
                0.0
            }
        }),
        modal_mass: eb.modal_mass,
        length: eb.length,
        joint: eb.joint,
        derivative: eb.derivative,
    }
}

#[test]
fn trapezoidal_at_order_one_converges_to_the_exact_propagator_at_order_two() {
    let m = model(Theory::Timoshenko, 2, KV, AIR, joint(2.0, 0.02, 1.0));
    let init = InitialState::at_rest(m.mode_count());
    let h = 2f64.powi(-11);
    let exact = run(&m, &BANG, Method::Exact, h / 4.0, 0.5, 64, &init);
    let e1 = rel_diff(
        &m,
        &run(&m, &BANG, Method::Trapezoidal, h, 0.5, 16, &init),
        &exact,
    );
    let e2 = rel_diff(
        &m,
        &run(&m, &BANG, Method::Trapezoidal, h / 2.0, 0.5, 32, &init),
        &exact,
    );
    let order = (e1 / e2).log2();
    eprintln!("trapezoidal alpha = 1: errors {e1:.2e}, {e2:.2e}, order {order:.3}");
    // order 2 (jumps on the grid keep it, Input::left_value); slack as in tests/physics/steppers_vs_oracle.rs
    assert!((1.75..2.6).contains(&order), "order {order}");
}

#[test]
fn fractional_trapezoidal_with_diagonal_h_matches_the_eb_oracle_and_stepper() {
    use flexlink::integrate::{simulate as eb_simulate, Method, StepOptions};
    let eb = seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, 0.5));
    let m = from_eb(&eb);
    let init = InitialState::at_rest(m.mode_count());
    let input = Input::BangBang {
        amplitude: 1.0,
        start: 0.0,
        duration: 0.5,
    };
    let errs: Vec<f64> = [2f64.powi(-9), 2f64.powi(-10)]
        .iter()
        .map(|&h| {
            let every = (2f64.powi(-7) / h) as usize;
            let traj = run(&m, &input, Method::Trapezoidal, h, 1.0, every, &init);
            let exact = oracle::response(&eb, &input, &traj.time).unwrap();
            let err = rel_error(&m, &traj, |t| {
                let k = traj.time.iter().position(|&x| x == t).unwrap();
                [exact[k].hub_angle, exact[k].tip_position]
            });
            // the eb-fractional trapezoidal stepper is the same scheme with diagonal H: equal
            // up to the rounding of a different (dense vs rank-one) solve, ~ N eps cond
            let opts = StepOptions {
                step: h,
                duration: 1.0,
                method: Method::Trapezoidal,
                history: HistoryMode::Fast,
                every,
            };
            let theirs = eb_simulate(&eb, &input, &init, &opts, &mut NoObserver).unwrap();
            let same = rel_diff(&m, &traj, &theirs);
            eprintln!("alpha 0.5 h = {h:e}: vs oracle {err:.2e}, vs eb stepper {same:.2e}");
            assert!(same < 1e-10, "h = {h}: {same:e}");
            err
        })
        .collect();
    let order = (errs[0] / errs[1]).log2();
    eprintln!("fractional trapezoidal, alpha = 0.5: observed order {order:.3}");
    assert!((1.75..2.6).contains(&order), "order {order}");
}

#[test]
fn fractional_trapezoidal_with_dense_h_has_order_two() {
    // Dense H (Kelvin-Voigt + air), alpha = 0.5: errors against a solution at h/16, whose own
    // error (1/256 of the coarse one) shifts the observed order by < 0.02.
    let m = model(Theory::Timoshenko, 2, KV, AIR, joint(2.0, 0.5, 0.5));
    let init = InitialState::at_rest(m.mode_count());
    let h = 2f64.powi(-10);
    let fine = run(&m, &BANG, Method::Trapezoidal, h / 16.0, 0.5, 64, &init);
    let e1 = rel_diff(
        &m,
        &run(&m, &BANG, Method::Trapezoidal, h, 0.5, 4, &init),
        &fine,
    );
    let e2 = rel_diff(
        &m,
        &run(&m, &BANG, Method::Trapezoidal, h / 2.0, 0.5, 8, &init),
        &fine,
    );
    let order = (e1 / e2).log2();
    eprintln!("dense H alpha = 0.5: errors {e1:.2e}, {e2:.2e}, order {order:.3}");
    assert!((1.75..2.6).contains(&order), "order {order}");
}

fn energies(m: &TimoshenkoKvModel, t: &Trajectory) -> Vec<f64> {
    (0..t.time.len())
        .map(|k| m.energy(&t.q[k], &t.dq[k]))
        .collect()
}

#[test]
fn energy_is_constant_undamped_and_never_increases_damped() {
    let n = 5;
    let mut q = vec![0.0; n];
    let mut dq = vec![0.0; n];
    q[1] = 1e-3;
    q[3] = 2e-4;
    dq[0] = 0.5;
    dq[2] = 0.3;
    let init = InitialState { q, dq };
    for (method, h) in [(Method::Exact, 1e-3), (Method::Trapezoidal, 1e-4)] {
        let m = model(Theory::Timoshenko, n - 1, 0.0, 0.0, joint(2.0, 0.0, 1.0));
        let e = energies(&m, &run(&m, &Input::None, method, h, 0.5, 10, &init));
        let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / e[0];
        eprintln!("{method:?} undamped energy drift {drift:.2e}");
        // both conserve the quadratic energy exactly in exact arithmetic (the exact flow; the
        // trapezoidal rule's Cayley transform), so only rounding: N dim eps ~ 5e3*10*2e-16
        assert!(drift < 1e-10, "{method:?}: {drift:e}");
        for (kv, air, d) in [(KV, 0.0, 0.0), (0.0, AIR, 0.0), (KV, AIR, 0.05)] {
            let m = model(Theory::Timoshenko, n - 1, kv, air, joint(2.0, d, 1.0));
            let e = energies(&m, &run(&m, &Input::None, method, h, 0.5, 10, &init));
            for w in e.windows(2) {
                // dE/dt = -q'^T H q' - d theta'^2 <= 0; rounding allowance 1e-12 relative
                assert!(
                    w[1] <= w[0] * (1.0 + 1e-12),
                    "{method:?} {kv} {air} {d}: {} > {}",
                    w[1],
                    w[0]
                );
            }
            assert!(e[e.len() - 1] < e[0]);
        }
    }
}

#[test]
fn exact_needs_a_viscous_joint() {
    let m = model(Theory::Timoshenko, 2, KV, 0.0, joint(2.0, 0.5, 0.5));
    let opts = StepOptions {
        step: 1e-3,
        duration: 0.01,
        method: Method::Exact,
        history: HistoryMode::Fast,
        every: 1,
    };
    let err = simulate(&m, &BANG, &InitialState::at_rest(3), &opts, &mut NoObserver).unwrap_err();
    assert!(err.to_string().contains("joint.order = 1"), "{err}");
}

// ---- CLI: statespace, simulate, frf on scenarios/timoshenko-kv-arm.toml ----

const SCN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/timoshenko-kv-arm.toml"
);
const SETS: [&str; 6] = [
    "--set",
    "joint.stiffness=2.0",
    "--set",
    "joint.damping=0.01",
    "--set",
    "beam.air_damping=0.5",
];

#[test]
fn statespace_round_trips_its_eigenvalues_are_the_poles_and_it_reproduces_simulate() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["statespace", SCN];
    args.extend(SETS);
    let e: StateSpaceExport = serde_json::from_str(&ok(&args)).unwrap();
    assert_eq!(e.model, "timoshenko-kv");
    assert_eq!(e.states[..2], ["q0", "q1"]);
    assert_eq!(e.outputs, ["hub_angle", "tip_position", "tip_deflection"]);
    let (a, b, c) = (matrix(&e, "A"), matrix(&e, "B"), matrix(&e, "C"));
    let nx = a.nrows();
    assert_eq!(nx, 10);
    // CSV round-trips exactly
    let csv_dir = dir.path().join("ss");
    let mut args = vec![
        "statespace",
        SCN,
        "--format",
        "csv",
        "-o",
        csv_dir.to_str().unwrap(),
    ];
    args.extend(SETS);
    ok(&args);
    let a_csv = std::fs::read_to_string(csv_dir.join("A.csv")).unwrap();
    let rows: Vec<Vec<f64>> = a_csv
        .lines()
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows, e.matrix("A").unwrap().rows);

    // simulate with a step input; poles.csv and tip.csv
    let out = dir.path().join("run");
    let mut args = vec![
        "simulate",
        SCN,
        "-o",
        out.to_str().unwrap(),
        "--set",
        "input.kind=\"step\"",
        "--set",
        "simulation.duration=0.5",
        "--set",
        "output.every=50",
    ];
    args.extend(SETS);
    ok(&args);
    let poles = read_csv_numbers(&out.join("poles.csv"));
    // eigenvalues of the exported A (unbalanced here: error ~ eps |A| ~ 2e-16 * 1e7, relative
    // to the smallest pole |s| ~ 7 below 1e-8)
    let mut eig: Vec<Complex64> = a
        .complex_eigenvalues()
        .iter()
        .copied()
        .filter(|s| s.im >= 0.0)
        .collect();
    eig.sort_by(|x, y| x.im.total_cmp(&y.im));
    assert_eq!(eig.len(), poles.len(), "{eig:?}");
    for (s, p) in eig.iter().zip(&poles) {
        let d = (s - Complex64::new(p[1], p[2])).norm();
        assert!(d < 1e-8 * s.norm().max(1.0), "{s} vs {p:?}");
    }
    // the step response of the exported matrices alone, y(t) = C ∫_0^t e^{A r} dr B u by one
    // exponential per sample (Van Loan), against tip.csv (the propagator stepped N times).
    // The exponential is taken on the balanced S M S^-1 (S = diag(|A_{n+i,i}|^(1/2), 1, ...)).
    let tip = read_csv_numbers(&out.join("tip.csv"));
    let n = nx / 2;
    let sig: Vec<f64> = (0..n)
        .map(|i| (-a[(n + i, i)]).abs().sqrt().max(1.0))
        .collect();
    let s = |i: usize| if i < n { sig[i] } else { 1.0 };
    let mut mm = DMatrix::<f64>::zeros(nx + 1, nx + 1);
    for i in 0..nx {
        for j in 0..nx {
            mm[(i, j)] = a[(i, j)] * s(i) / s(j);
        }
        mm[(i, nx)] = b[(i, 0)] * s(i);
    }
    let peak = tip.iter().map(|r| r[3].abs()).fold(0.0, f64::max);
    for row in &tip {
        let t = row[0];
        let ex = (&mm * t).exp();
        let x: Vec<f64> = (0..nx).map(|i| 0.5 * ex[(i, nx)] / s(i)).collect();
        let th: f64 = (0..nx).map(|j| c[(0, j)] * x[j]).sum();
        let w: f64 = (0..nx).map(|j| c[(1, j)] * x[j]).sum();
        // both exact; rounding ~ N eps growth over 5000 steps ~ 1e-12, exponential ~ 1e-13
        assert!(
            (th - row[1]).abs() < 1e-9 * peak,
            "t = {t}: {th} vs {}",
            row[1]
        );
        assert!(
            (w - row[3]).abs() < 1e-9 * peak,
            "t = {t}: {w} vs {}",
            row[3]
        );
    }
}

#[test]
fn frf_equals_the_modal_transfer_function() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frf.csv");
    for order in ["1.0", "0.5"] {
        let set_order = format!("joint.order={order}");
        let mut args = vec![
            "frf",
            SCN,
            "--points",
            "40",
            "-o",
            path.to_str().unwrap(),
            "--set",
            &set_order,
        ];
        args.extend(SETS);
        ok(&args);
        let rows = read_csv_numbers(&path);
        let alpha: f64 = order.parse().unwrap();
        let mut m = model(Theory::Timoshenko, 4, KV, 0.5, joint(2.0, 0.01, alpha));
        // the scenario's section uses Cowper's shear coefficient: rebuild from the scenario
        let scn = flexlink::scenario::load(
            &flexlink::scenario::Source::read(std::path::Path::new(SCN)).unwrap(),
            &[
                "joint.stiffness=2.0".into(),
                "joint.damping=0.01".into(),
                "beam.air_damping=0.5".into(),
                set_order.clone(),
            ],
        )
        .unwrap();
        let set = modes::solve_exact(&scn.link(), 4, 0.0).unwrap();
        m = TimoshenkoKvModel::new(
            &set,
            scn.beam.kelvin_voigt,
            0.5,
            m.joint,
            Derivative::Caputo,
        )
        .unwrap();
        for r in rows {
            let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * r[0]);
            let y = m.transfer(s)[1];
            // two LU solves (2(n+1) state space vs (n+1) modal) of condition <~ 1e6: 1e-9 dB
            let db = 20.0 * y.norm().log10();
            assert!(
                (db - r[1]).abs() < 1e-7,
                "{order} f = {}: {db} vs {}",
                r[0],
                r[1]
            );
            let dphi = (y.arg().to_degrees() - r[2]).rem_euclid(360.0);
            assert!(
                dphi.min(360.0 - dphi) < 1e-6,
                "{order} f = {}: phase {dphi}",
                r[0]
            );
        }
    }
}

#[test]
fn gl_is_refused_with_a_reason() {
    // (nonlinear dynamics and the clamped hub run through the rotating-frame model: tests/physics/rotating.rs)
    let out = flexlink()
        .args([
            "simulate",
            SCN,
            "-o",
            "/nonexistent/never",
            "--set",
            "simulation.method=\"gl\"",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "a method the model does not have is a scenario error"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("simulation.method") && err.contains("trapezoidal"),
        "{err}"
    );
}
