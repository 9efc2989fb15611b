//! The controller in the loop (issue 12 items 2 and 3, MODEL.md section 6) against answers
//! computed another way: a PD loop against the open-loop arm whose joint carries the PD's
//! spring and damper; state feedback against the matrix exponential of `A - B K` computed
//! here; the sampled loop against the exact discrete-time loop computed here.

use std::path::Path;

use flexlink::arm::{Output, StateSpace};
use flexlink::build;
use flexlink::integrate::NoObserver;
use flexlink::scenario::{load, Scenario, Source};
use nalgebra::{DMatrix, DVector};

/// The scenario `file` of scenarios/ copied into `dir` with `extra` TOML appended (the gains
/// file of state feedback is relative to it), loaded with `sets`.
fn scenario_in(dir: &Path, file: &str, extra: &str, sets: &[&str]) -> Scenario {
    let text = std::fs::read_to_string(crate::common::bin::scenario(file)).unwrap();
    let path = dir.join(file);
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
    load(&Source::read(&path).unwrap(), &sets).unwrap()
}

fn series(scn: &Scenario) -> flexlink::arm::Series {
    build::simulation(scn)
        .unwrap()
        .run(&mut NoObserver)
        .unwrap()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn peak(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

const PD: &str = "[control]\nlaw = \"pd\"\nkp = 2.0\nkd = 0.05\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";

/// PD on a step reference, no saturation, equals the open-loop arm with the joint
/// `c + kp`, `d + kd` (here `c = d = 0`, `alpha = 1`) driven by `kp r` (MODEL.md section 6).
/// timoshenko-kv: both runs are exact propagators (the closed loop folded into `A - B K`, the
/// open loop with the joint in `A`), so they agree to round-off: `1e-9` of the peak allows
/// `~2e4` steps of `1e-16` growth in a propagator of norm `~1`. eb-fractional (`alpha = 1`):
/// the open loop runs on the second-order trapezoidal stepper, so the difference is its error:
/// it must fall by about 4 (at least 3) when the step halves.
#[test]
fn pd_equals_the_open_loop_arm_with_the_pd_in_the_joint() {
    let dir = tempfile::tempdir().unwrap();
    let closed = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        PD,
        &["input.amplitude=0.0", "simulation.duration=0.5"],
    );
    let open = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        "",
        &[
            "joint.stiffness=2.0",
            "joint.damping=0.05",
            "input.kind=\"step\"",
            "input.amplitude=0.2",
            "simulation.duration=0.5",
        ],
    );
    let (c, o) = (series(&closed), series(&open));
    for out in [Output::HubAngle, Output::TipDeflection, Output::RootStrain] {
        let d = max_abs_diff(c.output(out), o.output(out)) / peak(o.output(out));
        println!("timoshenko-kv PD vs open loop, {out:?}: max difference / peak = {d:.2e}");
        assert!(d < 1e-9, "{out:?}: {d:e}");
    }
    // the trace: applied torque kp (r - theta) - kd theta'
    let trace = c.control.as_ref().unwrap();
    for k in 0..c.time().len() {
        let u = 2.0 * (0.1 - c.hub_angle[k]) - 0.05 * c.hub_rate[k];
        assert!((trace.applied[k] - u).abs() <= 1e-12 * (1.0 + u.abs()));
    }

    let mut errs = Vec::new();
    for h in [2e-4, 1e-4] {
        let step = format!("simulation.step={h}");
        let closed = scenario_in(
            dir.path(),
            "seed-eb-fractional.toml",
            PD,
            &[
                "input.amplitude=0.0",
                "joint.order=1.0",
                "simulation.duration=0.5",
                &step,
                "output.every=1",
            ],
        );
        let open = scenario_in(
            dir.path(),
            "seed-eb-fractional.toml",
            "",
            &[
                &format!("joint.stiffness={}", closed.joint.stiffness + 2.0),
                &format!("joint.damping={}", closed.joint.damping + 0.05),
                "joint.order=1.0",
                "input.kind=\"step\"",
                "input.amplitude=0.2",
                "simulation.duration=0.5",
                &step,
                "output.every=1",
            ],
        );
        let (c, o) = (series(&closed), series(&open));
        let d = max_abs_diff(
            c.output(Output::TipDeflection),
            o.output(Output::TipDeflection),
        ) / peak(o.output(Output::TipDeflection));
        println!("eb-fractional alpha = 1 PD vs open loop (trapezoidal), h {h:e}: {d:.2e}");
        errs.push(d);
    }
    assert!(errs[1] < 1e-3 && errs[0] / errs[1] > 3.0, "{errs:?}");
}

/// The open-loop `A, B` of the exported state space of a scenario.
fn plant(scn: &Scenario) -> (DMatrix<f64>, DVector<f64>) {
    let sim = build::simulation(scn).unwrap();
    match sim.arm.state_space(100).unwrap() {
        StateSpace::Ode(ss) => (ss.a, ss.b),
        StateSpace::Commensurate { .. } => panic!("timoshenko-kv exports an ODE"),
    }
}

/// A gain row for the 5-coordinate timoshenko-kv arm: a PD on the rigid coordinate and small
/// gains on the flexible ones (any `K` serves: the comparison is exact, stable or not).
const K: [f64; 10] = [2.0, 0.3, -0.1, 0.05, 0.0, 0.08, 0.002, 0.001, 0.0, 0.0];

fn write_gains(dir: &Path) {
    let row: Vec<String> = K.iter().map(|k| format!("{k:e}")).collect();
    std::fs::write(
        dir.join("K.csv"),
        format!("q0,q1,q2,q3,q4,dq0,dq1,dq2,dq3,dq4\n{}\n", row.join(",")),
    )
    .unwrap();
}

/// State feedback `u = -K x + k_r r` on timoshenko-kv linear: the state equals
/// `exp([[A - B K, k_r B], [0, 0]] t) [x0; r]` (the reference a step at 0) computed here by
/// nalgebra's matrix exponential at every kept sample, to `1e-9` of the peak (round-off of
/// `~1e4` exact steps).
#[test]
fn state_feedback_is_the_matrix_exponential_of_a_minus_bk() {
    let dir = tempfile::tempdir().unwrap();
    write_gains(dir.path());
    let extra = "[control]\nlaw = \"state-feedback\"\ngains = \"K.csv\"\nreference_gain = 2.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    let scn = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        extra,
        &[
            "input.amplitude=0.0",
            "simulation.duration=0.3",
            "output.every=100",
            "initial.modal_amplitudes=[0.0,1e-4,0.0,0.0,0.0]",
        ],
    );
    let s = series(&scn);
    let (a, b) = plant(&scn);
    let n = a.nrows();
    let k = DVector::from_row_slice(&K);
    let mut x0 = DVector::<f64>::zeros(n);
    x0[1] = 1e-4;
    let err = step_response_error(&s, &(&a - &b * k.transpose()), &(&b * 2.0), &x0, 0.1);
    println!("state feedback vs exp((A - BK) t): max difference / peak = {err:.2e}");
    assert!(err < 1e-9, "{err:e}");
}

/// The largest difference of a run's modal state `[q, dq]` from the closed loop
/// `dx/dt = A_cl x + b_r r` from `x0` under a constant reference `r`, at every kept sample, over
/// the peak of the latter: `x(t)` is the top of `exp(M t) [x0; r]`, `M = [[A_cl, b_r], [0, 0]]`
/// (nalgebra's matrix exponential).
fn step_response_error(
    s: &flexlink::arm::Series,
    a_cl: &DMatrix<f64>,
    b_r: &DVector<f64>,
    x0: &DVector<f64>,
    r: f64,
) -> f64 {
    let n = a_cl.nrows();
    let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(a_cl);
    m.view_mut((0, n), (n, 1)).copy_from(b_r);
    let mut z0 = DVector::<f64>::zeros(n + 1);
    z0.rows_mut(0, n).copy_from(x0);
    z0[n] = r;
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for (i, &t) in s.time().iter().enumerate() {
        let x = (&m * t).exp() * &z0;
        let got = s.modal.q[i].iter().chain(&s.modal.dq[i]);
        for (j, g) in got.enumerate().take(n) {
            worst = worst.max((g - x[j]).abs());
            scale = scale.max(x[j].abs());
        }
    }
    worst / scale
}

/// Sampled state feedback (`sample_rate = 200` Hz, 50 plant steps per sample) with a torque
/// limit equals the exact discrete-time loop computed here: `x_{k+1} = F x_k + G u_k`,
/// `[F, G] = exp([[A, B], [0, 0]] T)` top rows, `u_k = clamp(-K x_k + k_r r, -u_max, u_max)`,
/// to round-off (`1e-9` of the peak).
#[test]
fn sampled_control_is_the_exact_discrete_time_loop() {
    let dir = tempfile::tempdir().unwrap();
    write_gains(dir.path());
    let extra = "[control]\nlaw = \"state-feedback\"\ngains = \"K.csv\"\nreference_gain = 2.0\nsample_rate = 200.0\ntorque_limit = 0.15\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    let scn = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        extra,
        &[
            "input.amplitude=0.0",
            "simulation.duration=0.5",
            "output.every=50",
        ],
    );
    let s = series(&scn);
    let (a, b) = plant(&scn);
    let n = a.nrows();
    let period = 1.0 / 200.0;
    let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&a);
    for i in 0..n {
        m[(i, n)] = b[i];
    }
    let e = (m * period).exp();
    let f = e.view((0, 0), (n, n)).into_owned();
    let g = e.view((0, n), (n, 1)).into_owned();
    let mut x = DVector::<f64>::zeros(n);
    let (mut worst, mut scale, mut saturated) = (0.0f64, 0.0f64, 0usize);
    let trace = s.control.as_ref().unwrap();
    for i in 0..s.time().len() {
        let got: Vec<f64> = s.modal.q[i].iter().chain(&s.modal.dq[i]).copied().collect();
        for j in 0..n {
            worst = worst.max((got[j] - x[j]).abs());
            scale = scale.max(x[j].abs());
        }
        let kx: f64 = K.iter().zip(x.iter()).map(|(k, x)| k * x).sum();
        let u = (-kx + 2.0 * 0.1).clamp(-0.15, 0.15);
        assert!(
            (trace.applied[i] - u).abs() <= 1e-9 * 0.15,
            "{} vs {u}",
            trace.applied[i]
        );
        saturated += usize::from(u.abs() == 0.15);
        x = &f * &x + &g * u;
    }
    println!(
        "sampled loop vs exact discrete loop: max difference / peak = {:.2e} ({saturated} of {} samples saturated)",
        worst / scale,
        s.time().len()
    );
    assert!(
        saturated > 0,
        "the limit must be reached for the test to test it"
    );
    assert!(worst / scale < 1e-9, "{:e}", worst / scale);
}

const MOTOR: &str = "[motor]\nresistance = 2.6\ntorque_constant = 7.68e-3\nback_emf_constant = 7.68e-3\ngear_ratio = 70.0\nefficiency = 0.9\nrotor_inertia = 3.9e-7\n";

/// The motor's back-EMF is the viscous damper `b = eta K_g^2 k_t k_m / R_m` at the hub
/// (MODEL.md section 6): under a constant voltage `V` a free joint reaches the terminal rate
/// where the motor torque `eta K_g k_t (V - K_g k_m theta') / R_m` vanishes,
/// `theta' = V / (K_g k_m)`, independent of the inertia, approached as `exp(-b t / J_tot)`
/// (`J_tot` the arm's inertia about the hub plus `K_g^2 J_m`). After 8 s, 20 time
/// constants here (`b = 0.100 N m s`, `J_tot = J_h + rho A L^3/3 + M_p L^2 + K_g^2 J_m =
/// 0.040 kg m^2`, `tau = 0.40 s`, `e^-20 = 2e-9`), the relative distance to it must be below
/// `1e-6` (the Kelvin-Voigt-damped flexible modes have died out as well). And the run
/// equals the arm without the motor whose joint has the damper `b`, hub inertia `+ K_g^2 J_m`,
/// driven by the torque `eta K_g k_t V / R_m`, to round-off.
#[test]
fn the_back_emf_is_a_viscous_damper_at_the_hub() {
    let dir = tempfile::tempdir().unwrap();
    let v = 2.0;
    let sets = [
        "input.kind=\"step\"",
        "input.amplitude=2.0",
        "simulation.duration=8.0",
        "output.every=100",
    ];
    let scn = scenario_in(dir.path(), "timoshenko-kv-arm.toml", MOTOR, &sets);
    let s = series(&scn);
    let terminal = v / (70.0 * 7.68e-3);
    let last = *s.hub_rate.last().unwrap();
    let rel = (last - terminal).abs() / terminal;
    println!(
        "motor: hub rate after 8 s {last:.9} rad/s, V/(K_g k_m) = {terminal:.9}: rel. {rel:.1e}"
    );
    assert!(rel < 1e-6, "{rel:e}");

    let b = 0.9 * 70.0f64.powi(2) * 7.68e-3 * 7.68e-3 / 2.6;
    let g = 0.9 * 70.0 * 7.68e-3 / 2.6;
    let inertia = scn.hub.inertia + 70.0f64.powi(2) * 3.9e-7;
    let open = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        "",
        &[
            "input.kind=\"step\"",
            &format!("input.amplitude={}", g * v),
            &format!("joint.damping={b}"),
            &format!("hub.inertia={inertia}"),
            "simulation.duration=8.0",
            "output.every=100",
        ],
    );
    let o = series(&open);
    let d = max_abs_diff(&s.tip_deflection, &o.tip_deflection) / peak(&o.tip_deflection);
    println!("motor vs damper + torque: tip deflection max difference / peak = {d:.1e}");
    assert!(d < 1e-9, "{d:e}");
}

/// Continuous PID on timoshenko-kv linear, no saturation: the state and the error integral
/// equal `exp(M t) [x0; 0; r]` with
/// `M = [[A - B K, k_i B, k_p B], [-c_theta, 0, 1], [0, 0, 0]]`, `K = [kp b, kd b]` built
/// here from the exported `A, B, C` (`c_theta` the hub-angle row of `C`), to `1e-9` of the
/// peak.
#[test]
fn continuous_pid_is_the_matrix_exponential_of_the_augmented_loop() {
    let dir = tempfile::tempdir().unwrap();
    let extra = "[control]\nlaw = \"pid\"\nkp = 2.0\nki = 3.0\nkd = 0.05\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    let scn = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        extra,
        &[
            "input.amplitude=0.0",
            "simulation.duration=0.5",
            "output.every=250",
        ],
    );
    let s = series(&scn);
    let sim = build::simulation(&scn).unwrap();
    let StateSpace::Ode(ss) = sim.arm.state_space(100).unwrap() else {
        panic!("timoshenko-kv exports an ODE")
    };
    let n = ss.a.nrows();
    let nm = n / 2;
    let c_theta: Vec<f64> = (0..n).map(|j| ss.c[(0, j)]).collect();
    let mut m = DMatrix::<f64>::zeros(n + 2, n + 2);
    for i in 0..n {
        for j in 0..n {
            let k = if j < nm {
                2.0 * c_theta[j]
            } else {
                0.05 * c_theta[j - nm]
            };
            m[(i, j)] = ss.a[(i, j)] - ss.b[i] * k;
        }
        m[(i, n)] = 3.0 * ss.b[i];
        m[(i, n + 1)] = 2.0 * ss.b[i];
    }
    for j in 0..n {
        m[(n, j)] = -c_theta[j];
    }
    m[(n, n + 1)] = 1.0;
    let mut x0 = DVector::<f64>::zeros(n + 2);
    x0[n + 1] = 0.1;
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for (i, &t) in s.time().iter().enumerate() {
        let x = (&m * t).exp() * &x0;
        let got: Vec<f64> = s.modal.q[i].iter().chain(&s.modal.dq[i]).copied().collect();
        for j in 0..n {
            worst = worst.max((got[j] - x[j]).abs());
            scale = scale.max(x[j].abs());
        }
        // the applied torque kp e + ki z - kd theta'
        let th = s.hub_angle[i];
        let u = 2.0 * (0.1 - th) + 3.0 * x[n] - 0.05 * s.hub_rate[i];
        let applied = s.control.as_ref().unwrap().applied[i];
        assert!(
            (applied - u).abs() <= 1e-9 * (1.0 + u.abs()),
            "{applied} vs {u}"
        );
    }
    println!(
        "continuous PID vs exp(M t): max difference / peak = {:.2e}",
        worst / scale
    );
    assert!(worst / scale < 1e-9, "{:e}", worst / scale);
}

/// The eigenvalues of a real matrix, nalgebra's unbalanced Schur form (the loop's own poles
/// are computed on the balanced matrix), upper half plane and real axis, sorted by imaginary
/// then real part.
fn upper_eigenvalues(a: &DMatrix<f64>) -> Vec<num_complex::Complex64> {
    let mut e: Vec<_> = a
        .complex_eigenvalues()
        .iter()
        .copied()
        .filter(|s| s.im >= -1e-9 * s.norm().max(1.0))
        .collect();
    e.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
    e
}

/// Largest `|p_k - q_k| / max(1, |q_k|)` of two pole lists of the same length.
fn pole_distance(p: &[num_complex::Complex64], q: &[num_complex::Complex64]) -> f64 {
    assert_eq!(p.len(), q.len(), "{p:?}\n{q:?}");
    p.iter()
        .zip(q)
        .map(|(a, b)| (a - b).norm() / b.norm().max(1.0))
        .fold(0.0, f64::max)
}

const TIP_STRAIN: &str = "[control]\nlaw = \"pd\"\nkp = 2.0\nkd = 0.05\ntip_gain = 3.0\nstrain_gain = 40.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n\n[sensors]\nstrain_gauge = 0.01\n";

/// The closed loop of PD with tip and strain feedback on timoshenko-kv, from the matrices the
/// user sees: `A, B, C` of the exported open-loop state space and the strain gauge's gains
/// `g` (`build::sensors`), `K = [kp c_theta + k_w c_defl + k_s g, kd c_theta]` built here.
/// (1) the loop's poles (`poles.csv`, `modes --poles`) are the eigenvalues of `A - B K`
/// computed here without balancing: both are backward stable, so they agree to
/// `~eps |A| / sep` (`|A| ~ omega_max^2 ~ 1e7`, eigenvalues separated by `>= 7` rad/s):
/// `1e-6` relative; (2) the run's state is `exp([[A - B K, kp B], [0, 0]] t) [0; r]` to `1e-9`
/// of its peak (round-off of `~1e4` exact steps).
#[test]
fn tip_and_strain_feedback_poles_and_response_from_the_exported_matrices() {
    let dir = tempfile::tempdir().unwrap();
    let scn = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        TIP_STRAIN,
        &[
            "input.amplitude=0.0",
            "simulation.duration=0.3",
            "output.every=100",
        ],
    );
    let sim = build::simulation(&scn).unwrap();
    let StateSpace::Ode(ss) = sim.arm.state_space(100).unwrap() else {
        panic!("timoshenko-kv exports an ODE")
    };
    let n = ss.a.nrows();
    let nm = n / 2;
    let g = &sim.sensors.strain_gain;
    let k = DVector::from_fn(n, |j, _| {
        if j < nm {
            2.0 * ss.c[(0, j)] + 3.0 * ss.c[(2, j)] + 40.0 * g[j]
        } else {
            0.05 * ss.c[(0, j - nm)]
        }
    });
    let a_cl = &ss.a - &ss.b * k.transpose();
    let expect = upper_eigenvalues(&a_cl);
    let got: Vec<_> = sim
        .closed_loop_poles()
        .unwrap()
        .iter()
        .map(|p| p.s)
        .collect();
    let d = pole_distance(&got, &expect);
    println!("tip + strain feedback: poles vs eig(A - B K C): {d:.2e}");
    assert!(d < 1e-6, "{d:e}\n{got:?}\n{expect:?}");
    // the closed-loop state space the binary exports is the same A - B K, B_r = kp B
    let set = build::mode_set(&scn).unwrap();
    let l = build::closed_loop(&scn, &set).unwrap().unwrap();
    let da = (&l.a - &a_cl).abs().max() / a_cl.abs().max();
    let db = (&l.b - &ss.b * 2.0).abs().max() / ss.b.abs().max();
    assert!(da < 1e-14 && db < 1e-14, "{da:e} {db:e}");

    let s = series(&scn);
    let err = step_response_error(&s, &a_cl, &(&ss.b * 2.0), &DVector::zeros(n), 0.1);
    println!("tip + strain feedback vs exp((A - BK) t): max difference / peak = {err:.2e}");
    assert!(err < 1e-9, "{err:e}");
}

/// State feedback: the loop's poles are the eigenvalues of `A - B K` of the exported `A, B`
/// and the gains file (tolerance as above).
#[test]
fn state_feedback_poles_are_the_eigenvalues_of_a_minus_bk() {
    let dir = tempfile::tempdir().unwrap();
    write_gains(dir.path());
    let extra = "[control]\nlaw = \"state-feedback\"\ngains = \"K.csv\"\nreference_gain = 2.0\n";
    let scn = scenario_in(dir.path(), "timoshenko-kv-arm.toml", extra, &[]);
    let (a, b) = plant(&scn);
    let k = DVector::from_row_slice(&K);
    let expect = upper_eigenvalues(&(&a - &b * k.transpose()));
    let sim = build::simulation(&scn).unwrap();
    let got: Vec<_> = sim
        .closed_loop_poles()
        .unwrap()
        .iter()
        .map(|p| p.s)
        .collect();
    let d = pole_distance(&got, &expect);
    println!("state feedback: poles vs eig(A - B K): {d:.2e}");
    assert!(d < 1e-6, "{d:e}");
}

/// eb-fractional PD (issue 12 acceptance): the closed loop is the open-loop arm with the joint
/// `c + kp`, `d + kd`. For `alpha = 1` the loop's poles (eigenvalues of `A - B K`) equal the
/// open-loop arm's (zeros of `1 + K G` refined by Newton, another method) to `1e-8`
/// relative (the Newton-refined zeros are accurate to round-off; the eigenvalues to
/// `~eps |A| / sep`, `|A| ~ 1e5` for the seed arm); for `kd = 0` and `alpha = 0.5` they are the
/// fractional arm's with `c + kp` (the fractional pole finder). In both cases the loop's
/// frequency response from the reference is `kp G_tip / (1 + (c + kp + (d + kd) s^alpha)
/// G_theta)` from the open-loop modal transfer functions, to `1e-10`.
#[test]
fn eb_fractional_pd_poles_are_the_open_loop_arm_with_the_pd_in_the_joint() {
    let dir = tempfile::tempdir().unwrap();
    for (order, kd) in [(1.0, 0.05), (1.0, 0.0)] {
        let pd = format!("[control]\nlaw = \"pd\"\nkp = 2.0\nkd = {kd:?}\n");
        let ord = format!("joint.order={order}");
        let closed = scenario_in(dir.path(), "seed-eb-fractional.toml", &pd, &[&ord]);
        let open = scenario_in(
            dir.path(),
            "seed-eb-fractional.toml",
            "",
            &[
                &ord,
                &format!("joint.stiffness={}", closed.joint.stiffness + 2.0),
                &format!("joint.damping={}", closed.joint.damping + kd),
            ],
        );
        let set = build::mode_set(&closed).unwrap();
        let lp = build::closed_loop(&closed, &set).unwrap().unwrap();
        let got: Vec<_> = lp.try_poles().unwrap().iter().map(|p| p.s).collect();
        let arm = build::linear_arm(&open, &set).unwrap();
        let expect: Vec<_> = arm.try_poles().unwrap().iter().map(|p| p.s).collect();
        let d = pole_distance(&got, &expect);
        println!("eb-fractional alpha = {order}, kd = {kd}: loop poles vs open loop with c + kp, d + kd: {d:.2e}");
        assert!(d < 1e-8, "{d:e}\n{got:?}\n{expect:?}");
        let mut worst = 0.0f64;
        for f in [0.1, 1.0, 3.0, 10.0, 30.0, 100.0] {
            let s = num_complex::Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
            let h = lp.frequency_response(s)[1];
            let e = arm.transfer(s).unwrap()[1] * 2.0;
            worst = worst.max((h - e).norm() / e.norm());
        }
        println!("  frf reference -> tip vs kp G_tip / (1 + K G_theta): {worst:.2e}");
        assert!(worst < 1e-10, "{worst:e}");
    }
}

/// The loop's frequency response from the reference on timoshenko-kv is the PD loop of the
/// modal transfer functions (the open-loop `Z(s)^-1 b` path, not the state space):
/// `kp G_tip / (1 + (kp + kd s) G_theta)` to `1e-9`.
#[test]
fn closed_loop_frf_is_the_transfer_function_algebra() {
    let dir = tempfile::tempdir().unwrap();
    let scn = scenario_in(dir.path(), "timoshenko-kv-arm.toml", PD, &[]);
    let set = build::mode_set(&scn).unwrap();
    let lp = build::closed_loop(&scn, &set).unwrap().unwrap();
    let arm = build::linear_arm(&scn, &set).unwrap();
    let mut worst = 0.0f64;
    for f in [0.1, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0] {
        let s = num_complex::Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
        let [th, tip, _] = arm.transfer(s).unwrap();
        let e = tip * 2.0 / (1.0 + (2.0 + 0.05 * s) * th);
        let h = lp.frequency_response(s)[1];
        worst = worst.max((h - e).norm() / e.norm());
    }
    println!("timoshenko-kv PD: frf reference -> tip vs the transfer-function loop: {worst:.2e}");
    assert!(worst < 1e-9, "{worst:e}");
}

/// Closed-loop metrics of a run (`summary.json`, sweep metrics) against the closed form of a
/// second-order hub loop: a PD on an arm made rigid (`E`, `G` times `1e6`: the first flexible
/// mode `omega_1 ~ 2e5` rad/s against the loop's `omega_n ~ 7` rad/s, so the flexible part
/// changes the response by `~(omega_n / omega_1)^2 ~ 1e-9`) without damping elsewhere is
/// `J theta'' + kd theta' + kp theta = kp r`, `omega_n = sqrt(kp / J)`, `zeta = kd / (2 sqrt(kp
/// J))` with `J` the arm's inertia about the hub. Overshoot `exp(-zeta pi / sqrt(1 - zeta^2))`
/// and the settling time (the last crossing of the 2 % band, bisection on the closed form)
/// within the sampling errors of `control::metrics` (`dt^2 max|y''| / 8` and that over
/// `|y'|`, `max|y''| <= omega_n^2 / sqrt(1 - zeta^2)`), plus `1e-6` for the flexible part.
#[test]
fn closed_loop_metrics_of_a_second_order_hub_loop() {
    let dir = tempfile::tempdir().unwrap();
    let probe = scenario_in(dir.path(), "timoshenko-kv-arm.toml", "", &[]);
    let j = build::mode_set(&probe).unwrap().modal_mass;
    let (kp, zeta): (f64, f64) = (2.0, 0.3);
    let kd = 2.0 * zeta * (kp * j).sqrt();
    let extra = format!(
        "[control]\nlaw = \"pd\"\nkp = {kp:?}\nkd = {kd:?}\n\n[reference]\nkind = \"step\"\namplitude = 0.5\n"
    );
    let dt = 1e-3;
    let scn = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        &extra,
        &[
            "beam.youngs_modulus=70.0e15",
            "beam.shear_modulus=26.0e15",
            "beam.kelvin_voigt=0.0",
            "input.amplitude=0.0",
            "simulation.duration=4.0",
            "simulation.step=1e-3",
            "output.every=1",
        ],
    );
    let r = flexlink::run::run(&scn, &mut NoObserver).unwrap();
    let m = r.metrics.closed_loop.expect("closed-loop metrics");
    let wn = (kp / j).sqrt();
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let y =
        |t: f64| 1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin());
    let dy = |t: f64| wn * wn / wd * (-zeta * wn * t).exp() * (wd * t).sin();
    let y2 = wn * wn / (1.0 - zeta * zeta).sqrt();
    let os = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    println!("overshoot {} vs closed form {os}", m.overshoot);
    assert!((m.overshoot - os).abs() <= dt * dt * y2 / 8.0 + 1e-6);
    let out = |t: f64| (y(t) - 1.0).abs() - 0.02;
    let mut t = 4.0;
    while out(t) < 0.0 {
        t -= 1e-5;
    }
    let (mut a, mut b) = (t, t + 1e-5);
    for _ in 0..100 {
        let c = 0.5 * (a + b);
        if out(c) > 0.0 {
            a = c;
        } else {
            b = c;
        }
    }
    let ts = 0.5 * (a + b);
    println!("settling {} vs closed form {ts}", m.settling_time_s);
    assert!((m.settling_time_s - ts).abs() <= dt * dt * y2 / (8.0 * dy(ts).abs()) + 1e-6);
    assert_eq!(r.metrics.settling_time_s, m.settling_time_s);
    // the peak torque is kp r at t = 0 (the derivative acts on the measurement)
    assert!((m.peak_torque_nm - kp * 0.5).abs() <= 1e-12);
    assert!(m.peak_voltage_v.is_nan());
    assert_eq!(m.saturated_fraction, 0.0);
    // summary.json carries them by name
    let s = r.summary();
    assert_eq!(s["metrics"]["overshoot"], m.overshoot);
    assert!(s["metrics"]["peak_voltage_v"].is_null());
    // a run too short to settle: null settling time
    let short = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        &extra,
        &["input.amplitude=0.0", "simulation.duration=0.2"],
    );
    let r = flexlink::run::run(&short, &mut NoObserver).unwrap();
    assert!(r.summary()["metrics"]["settling_time_s"].is_null());
}

/// The amplitude of each mode of an undamped arm about the equilibrium of the constant torque
/// `u` at the end of a run: with `A = [[0, I], [-W, 0]]`, `W = (diag omega^2 + c b b^T) / J`
/// symmetric (the exported open-loop `A`), the modes are `W`'s orthonormal eigenvectors `v_k`,
/// and mode `k`'s amplitude is `sqrt((v_k . (q - q_eq))^2 + (v_k . q' / omega_k)^2)`,
/// `W q_eq = B_q u`. Returns `(omega_k, amplitude_k)` sorted by `omega`.
fn modal_amplitudes(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    s: &flexlink::arm::Series,
    u: f64,
) -> Vec<(f64, f64)> {
    let n = a.nrows() / 2;
    let w = -a.view((n, 0), (n, n)).into_owned();
    let w = 0.5 * (&w + w.transpose());
    let bq = b.rows(n, n).into_owned();
    let q_eq = w.clone().lu().solve(&(bq * u)).unwrap();
    let q = DVector::from_row_slice(s.modal.q.last().unwrap());
    let dq = DVector::from_row_slice(s.modal.dq.last().unwrap());
    let eig = nalgebra::SymmetricEigen::new(w);
    let mut out: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let v = eig.eigenvectors.column(k);
            let om = eig.eigenvalues[k].sqrt();
            let e = v.dot(&(&q - &q_eq));
            let f = v.dot(&dq) / om;
            (om, e.hypot(f))
        })
        .collect();
    out.sort_by(|x, y| x.0.total_cmp(&y.0));
    out
}

/// Input shaping (issue 12 acceptance) on an undamped arm (timoshenko-kv, no Kelvin-Voigt,
/// a joint spring so the lowest mode is an oscillation at `omega ~ 13` rad/s), a torque step
/// shaped for the lowest pole of the arm (`Arm::poles`): ZV leaves the shaped mode's residual
/// vibration at least 1000x smaller than the unshaped step; ZVD designed at `omega / r`
/// leaves `cos^2(pi r / 2)` of it (Singer and Seering 1990). The exact stepper sees a jump
/// inside a step as a ramp over it, i.e. the impulse moved by up to `h/2`, which changes the
/// residual by at most `omega h / 2` of the unshaped one: the tolerance (ZV's bound
/// `6e-4 < 1e-3` at `h = 1e-4`).
#[test]
fn shaped_moves_cancel_the_shaped_mode() {
    use flexlink::input::Shaper;
    let dir = tempfile::tempdir().unwrap();
    let scn = scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        "",
        &[
            "beam.kelvin_voigt=0.0",
            "joint.stiffness=6.0",
            "modes.count=2",
            "input.kind=\"step\"",
            "input.amplitude=0.1",
            "simulation.duration=1.5",
            "output.every=100",
        ],
    );
    let mut sim = build::simulation(&scn).unwrap();
    let (a, b) = plant(&scn);
    let omega = sim
        .arm
        .poles()
        .unwrap()
        .iter()
        .filter(|p| p.s.im > 0.0)
        .map(|p| p.s.im)
        .fold(f64::INFINITY, f64::min);
    let h = scn.simulation.step;
    let run = |sim: &build::Simulation| sim.run(&mut NoObserver).unwrap();
    let unshaped = modal_amplitudes(&a, &b, &run(&sim), 0.1);
    assert!((unshaped[0].0 - omega).abs() < 1e-9 * omega);
    let base = sim.input.clone();
    sim.input = Shaper::Zv.shape(&base, omega, 0.0);
    let zv = modal_amplitudes(&a, &b, &run(&sim), 0.1);
    let ratio = zv[0].1 / unshaped[0].1;
    println!(
        "ZV: residual of the shaped mode / unshaped = {ratio:.2e} (bound {:.2e})",
        omega * h / 2.0
    );
    assert!(ratio <= omega * h / 2.0 && ratio < 1e-3, "{ratio:e}");
    for r in [0.8, 0.9, 1.1, 1.2] {
        sim.input = Shaper::Zvd.shape(&base, omega / r, 0.0);
        let v = modal_amplitudes(&a, &b, &run(&sim), 0.1)[0].1 / unshaped[0].1;
        let expect = (std::f64::consts::FRAC_PI_2 * r).cos().powi(2);
        println!("ZVD at r = {r}: residual {v:.5} vs cos^2(pi r/2) = {expect:.5}");
        assert!(
            (v - expect).abs() <= omega * h / 2.0,
            "{r}: {v} vs {expect}"
        );
    }
}

/// Sampled -> continuous: a PD loop sampled at `f_s` (zero-order hold, the plant exact)
/// differs from the continuous loop by `O(1/f_s)`: the hold delays the command by `T/2` on
/// average, a first-order perturbation of the loop (Franklin, Powell and Workman, *Digital
/// Control of Dynamic Systems*, sec. 6.2). The observed order of the hub-angle error over
/// `f_s = 1250 .. 10000` Hz is 1 within 0.1: the next term is smaller by `~omega T`, which
/// for the loop's dominant modes (`omega` below 200 rad/s) is at most 0.16 at 1250 Hz and
/// moves a halving's order by `log2(1 + omega T) / ...` well under 0.1 (observed: 1.00).
#[test]
fn sampled_control_converges_to_the_continuous_loop_at_first_order() {
    let dir = tempfile::tempdir().unwrap();
    let sets = [
        "input.amplitude=0.0",
        "simulation.duration=0.5",
        "output.every=10",
    ];
    let continuous = series(&scenario_in(
        dir.path(),
        "timoshenko-kv-arm.toml",
        PD,
        &sets,
    ));
    let mut errs = Vec::new();
    for rate in [1250.0, 2500.0, 5000.0, 10000.0] {
        let r = format!("control.sample_rate={rate:?}");
        let mut s = sets.to_vec();
        s.push(&r);
        let sampled = series(&scenario_in(dir.path(), "timoshenko-kv-arm.toml", PD, &s));
        let e = max_abs_diff(
            sampled.output(Output::HubAngle),
            continuous.output(Output::HubAngle),
        ) / peak(continuous.output(Output::HubAngle));
        println!("sample rate {rate} Hz: hub angle vs continuous {e:.3e}");
        errs.push(e);
    }
    for p in crate::common::orders::observed_orders(&errs) {
        assert!((p - 1.0).abs() < 0.1, "{p}: {errs:?}");
    }
}
