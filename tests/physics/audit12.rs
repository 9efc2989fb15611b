//! Issue 12's closed-loop metrics that no other test checks against an answer computed another
//! way (the audit of issue 12): the rise time of a run, the peak voltage and torque of a motor
//! loop, and the saturated fraction under a voltage limit, each against the closed form of a
//! second-order hub loop; the residual tip vibration against its definition on the run's own
//! series (a wiring check: which samples, which signal); and the root strain of a tube, whose
//! extreme fibre is at `D / 2` (not the `sqrt(3 I / A)` of a rectangle).
//!
//! The arm: `scenarios/timoshenko-kv-arm.toml` made rigid (`E`, `G` times `1e6`, no
//! Kelvin-Voigt): its first flexible mode `omega_1 ~ 2e5` rad/s against the loop's
//! `omega_n ~ 10` rad/s, so the flexible part changes the hub response by
//! `~(omega_n / omega_1)^2 ~ 1e-9` (as in `control::closed_loop_metrics_of_a_second_order_hub_loop`),
//! and the loop is `J theta'' + b theta' + k theta = k r` with `J` the arm's inertia about the
//! hub (plus `K_g^2 J_m` with a motor).

use std::path::Path;

use flexlink::build;
use flexlink::integrate::NoObserver;
use flexlink::scenario::{load, Scenario, Source};

/// `scenarios/FILE` copied into `dir` with `extra` appended, loaded with `sets`.
fn scenario_in(dir: &Path, file: &str, extra: &str, sets: &[&str]) -> Scenario {
    let text = std::fs::read_to_string(crate::common::bin::scenario(file)).unwrap();
    let path = dir.join(file);
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
    load(&Source::read(&path).unwrap(), &sets).unwrap()
}

/// The rigid arm's sets (module docs), `duration` s at `dt` s, every step kept.
fn rigid(duration: f64, dt: f64) -> Vec<String> {
    vec![
        "beam.youngs_modulus=70.0e15".into(),
        "beam.shear_modulus=26.0e15".into(),
        "beam.kelvin_voigt=0.0".into(),
        "input.amplitude=0.0".into(),
        format!("simulation.duration={duration:?}"),
        format!("simulation.step={dt:?}"),
        "output.every=1".into(),
    ]
}

/// The root of `f` in `[a, b]` (a sign change) by bisection to round-off.
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    assert!((f(a) > 0.0) != (f(b) > 0.0), "no sign change in [{a}, {b}]");
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (f(m) > 0.0) == (f(a) > 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The first zero of `f` (negative at 0): scanned on a 1e-4 s grid, then bisected.
fn first_crossing(f: impl Fn(f64) -> f64) -> f64 {
    let mut t = 0.0;
    while f(t + 1e-4) < 0.0 {
        t += 1e-4;
        assert!(t < 100.0, "no crossing");
    }
    bisect(f, t, t + 1e-4)
}

/// The unit step response of `J y'' + b y' + k y = k` (underdamped), its derivative and the
/// bound `max |y''| <= omega_n^2 / sqrt(1 - zeta^2)`.
struct SecondOrder {
    zeta: f64,
    wn: f64,
}

impl SecondOrder {
    fn new(j: f64, b: f64, k: f64) -> Self {
        let wn = (k / j).sqrt();
        SecondOrder {
            zeta: b / (2.0 * (k * j).sqrt()),
            wn,
        }
    }
    fn wd(&self) -> f64 {
        self.wn * (1.0 - self.zeta * self.zeta).sqrt()
    }
    fn y(&self, t: f64) -> f64 {
        let (z, wn, wd) = (self.zeta, self.wn, self.wd());
        1.0 - (-z * wn * t).exp() * ((wd * t).cos() + z * wn / wd * (wd * t).sin())
    }
    fn dy(&self, t: f64) -> f64 {
        let (z, wn, wd) = (self.zeta, self.wn, self.wd());
        wn * wn / wd * (-z * wn * t).exp() * (wd * t).sin()
    }
    fn y2_bound(&self) -> f64 {
        self.wn * self.wn / (1.0 - self.zeta * self.zeta).sqrt()
    }
}

/// `rise_time_s` of a run (10-90 %, first crossings interpolated between samples) against the
/// closed form of the PD hub loop `J theta'' + kd theta' + kp theta = kp r` (bisection on the
/// analytic response), within the interpolation error `dt^2 max|y''| / (8 |y'|)` at each of the
/// two crossings (`control/metrics.rs`) plus `1e-6` s for the flexible part (`1e-9` of the
/// response over `|y'| >= 1` rad/s there). `residual_tip_vibration_m` is the largest
/// `|tip_deflection_m|` over the kept samples from `settling_time_s` on, recomputed here from
/// the run's series (the definition, README "Metrics"): equal to the bit.
#[test]
fn rise_time_is_the_closed_form_and_residual_vibration_is_read_after_settling() {
    let dir = tempfile::tempdir().unwrap();
    let probe = scenario_in(dir.path(), "timoshenko-kv-arm.toml", "", &[]);
    let j = build::mode_set(&probe).unwrap().modal_mass;
    let (kp, zeta, dt): (f64, f64, f64) = (2.0, 0.3, 1e-3);
    let kd = 2.0 * zeta * (kp * j).sqrt();
    let extra = format!(
        "[control]\nlaw = \"pd\"\nkp = {kp:?}\nkd = {kd:?}\n\n[reference]\nkind = \"step\"\namplitude = 0.5\n"
    );
    let sets = rigid(4.0, dt);
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    let scn = scenario_in(dir.path(), "timoshenko-kv-arm.toml", &extra, &sets);
    let r = flexlink::run::run(&scn, &mut NoObserver).unwrap();
    let m = r.metrics.closed_loop.expect("closed-loop metrics");
    let loop2 = SecondOrder::new(j, kd, kp);
    let t10 = first_crossing(|t| loop2.y(t) - 0.1);
    let t90 = first_crossing(|t| loop2.y(t) - 0.9);
    let tol = |t: f64| dt * dt * loop2.y2_bound() / (8.0 * loop2.dy(t)) + 1e-6;
    println!(
        "rise time {} s vs closed form {} s (tolerance {:.1e})",
        m.rise_time_s,
        t90 - t10,
        tol(t10) + tol(t90)
    );
    assert!((m.rise_time_s - (t90 - t10)).abs() <= tol(t10) + tol(t90));

    let s = build::simulation(&scn)
        .unwrap()
        .run(&mut NoObserver)
        .unwrap();
    let ts = m.settling_time_s;
    assert!(ts.is_finite() && ts < 4.0);
    let residual = s
        .time()
        .iter()
        .zip(&s.tip_deflection)
        .filter(|(t, _)| **t >= ts)
        .fold(0.0f64, |a, (_, w)| a.max(w.abs()));
    println!(
        "residual tip vibration {:e} m, from the series {residual:e} m",
        m.residual_tip_vibration_m
    );
    assert_eq!(m.residual_tip_vibration_m, residual);
    assert!(residual > 0.0, "the rigid arm still deflects a little");
}

const MOTOR: &str = "[motor]\nresistance = 2.6\ntorque_constant = 7.68e-3\nback_emf_constant = 7.68e-3\ngear_ratio = 70.0\nefficiency = 0.9\nrotor_inertia = 3.9e-7\n";

/// A PD commanding the motor voltage `V = kp (r - theta) - kd theta'` on the rigid arm:
/// `J_t theta'' + (b_e + g kd) theta' + g kp theta = g kp r`, `g = eta K_g k_t / R_m`,
/// `b_e = eta K_g^2 k_t k_m / R_m`, `J_t = J + K_g^2 J_m` (MODEL.md section 6).
/// Without a limit: `peak_voltage_v` is `kp r` (the command at `t = 0`, its largest magnitude
/// on the closed form, checked on a fine grid here) and `peak_torque_nm` is `g kp r`, both to
/// round-off; the overshoot is `exp(-zeta pi / sqrt(1 - zeta^2))` with the back-EMF in `zeta`
/// (tolerance as the rise time's peak, `dt^2 max|y''| / 8`, plus `1e-6`).
/// With `voltage_limit = kp r / 2` the arm first accelerates under the constant voltage:
/// `theta = (g V / b_e) (t - tau (1 - e^(-t/tau)))`, `tau = J_t / b_e`, until the command falls
/// to the limit at `t*` (bisection here); `saturated_fraction` is the share of the kept samples
/// before `t*` (one sample either way: the flexible part moves `t*` by `~1e-9` s, and the
/// sample at `t*` itself may fall either side), `peak_voltage_v` the limit.
#[test]
fn motor_loop_peak_voltage_torque_and_saturated_fraction_are_the_closed_forms() {
    let dir = tempfile::tempdir().unwrap();
    let probe = scenario_in(dir.path(), "timoshenko-kv-arm.toml", MOTOR, &[]);
    // the mode basis of an arm with a motor carries the rotor: J_t = J_h + K_g^2 J_m + ...
    let j = build::mode_set(&probe).unwrap().modal_mass;
    let bare = scenario_in(dir.path(), "timoshenko-kv-arm.toml", "", &[]);
    let rotor = j - build::mode_set(&bare).unwrap().modal_mass;
    assert!(
        (rotor - 70.0f64.powi(2) * 3.9e-7).abs() <= 1e-12 * j,
        "{rotor}"
    );
    let g = 0.9 * 70.0 * 7.68e-3 / 2.6;
    let be = 0.9 * 70.0f64.powi(2) * 7.68e-3 * 7.68e-3 / 2.6;
    let (kp, kd, r, dt, duration): (f64, f64, f64, f64, f64) = (20.0, 0.5, 0.1, 1e-3, 3.0);
    let pd = format!(
        "{MOTOR}\n[control]\nlaw = \"pd\"\nkp = {kp:?}\nkd = {kd:?}\n\n[reference]\nkind = \"step\"\namplitude = {r:?}\n"
    );
    let sets = rigid(duration, dt);
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();

    // no limit
    let scn = scenario_in(dir.path(), "timoshenko-kv-arm.toml", &pd, &sets);
    let m = flexlink::run::run(&scn, &mut NoObserver)
        .unwrap()
        .metrics
        .closed_loop
        .unwrap();
    let loop2 = SecondOrder::new(j, be + g * kd, g * kp);
    let command = |t: f64| kp * (r - r * loop2.y(t)) - kd * r * loop2.dy(t);
    let largest_later = (1..=300_000)
        .map(|i| command(i as f64 * 1e-5).abs())
        .fold(0.0f64, f64::max);
    assert!(largest_later < kp * r, "{largest_later} >= {}", kp * r);
    println!(
        "motor PD: peak voltage {} V vs kp r = {} V; peak torque {} N m vs g kp r = {} N m",
        m.peak_voltage_v,
        kp * r,
        m.peak_torque_nm,
        g * kp * r
    );
    assert!((m.peak_voltage_v - kp * r).abs() <= 1e-12 * kp * r);
    assert!((m.peak_torque_nm - g * kp * r).abs() <= 1e-12 * g * kp * r);
    let z = loop2.zeta;
    let os = (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp();
    println!(
        "motor PD: overshoot {} vs closed form {os} (zeta {z:.4}, of which the back-EMF {:.4})",
        m.overshoot,
        be / (2.0 * (g * kp * j).sqrt())
    );
    assert!((m.overshoot - os).abs() <= dt * dt * loop2.y2_bound() / 8.0 + 1e-6);
    assert_eq!(m.saturated_fraction, 0.0);

    // the voltage limit at half the first command
    let limit = 0.5 * kp * r;
    let sat = pd.replacen(
        "rotor_inertia = 3.9e-7\n",
        &format!("rotor_inertia = 3.9e-7\nvoltage_limit = {limit:?}\n"),
        1,
    );
    // a finer step for the saturating (stepped, not exact) loop: at 1e-3 s its energy balance
    // misses its 1 % tolerance by 7 % on the stiffened arm (omega h = 3.1e3 on the top mode)
    let dt = 2.5e-4;
    let sets = rigid(duration, dt);
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    let scn = scenario_in(dir.path(), "timoshenko-kv-arm.toml", &sat, &sets);
    let m = flexlink::run::run(&scn, &mut NoObserver)
        .unwrap()
        .metrics
        .closed_loop
        .unwrap();
    let tau = j / be;
    let theta = |t: f64| g * limit / be * (t - tau * (1.0 - (-t / tau).exp()));
    let rate = |t: f64| g * limit / be * (1.0 - (-t / tau).exp());
    let t_star = bisect(|t| kp * (r - theta(t)) - kd * rate(t) - limit, 0.0, 1.0);
    let series = build::simulation(&scn)
        .unwrap()
        .run(&mut NoObserver)
        .unwrap();
    let trace = series.control.as_ref().unwrap();
    // precondition: no saturation after t* (else the closed form of the first phase is not
    // the whole count)
    for (t, c) in series.time().iter().zip(&trace.command) {
        if *t > t_star + 2.0 * dt {
            assert!(c.abs() <= limit, "saturated again at {t} s: {c} V");
        }
    }
    let samples = series.time().len() as f64;
    let expect = series.time().iter().filter(|t| **t < t_star).count() as f64 / samples;
    println!(
        "voltage limit {limit} V: saturated until t* = {t_star:.6} s (closed form); saturated fraction {} vs {expect}",
        m.saturated_fraction
    );
    assert!((m.saturated_fraction - expect).abs() <= 1.0 / samples + 1e-15);
    assert!(
        m.saturated_fraction > 0.01,
        "the limit must act for the test to test it"
    );
    assert_eq!(m.peak_voltage_v, limit);
    assert!((m.peak_torque_nm - g * limit).abs() <= 1e-12 * g * limit);
}

/// `root_strain` of a tube (`[beam.section] shape = "tube"`): a cantilever (`spin-up.toml`,
/// clamped hub) under a static tip force `P` strains its surface by `P (L - x) (D / 2) / (E I)`
/// with `I = pi (D^4 - (D - 2 t)^4) / 64` computed here; the modal expansion of the static
/// deflection `q_i = Phi_i(L) P / (J omega_i^2)` converges to it as in
/// `sensors::root_strain_of_a_static_tip_load_is_the_beam_theory_moment` (2 % at 40 modes).
/// A wrong fibre distance (the rectangle's `sqrt(3 I / A)` = 11.1 mm here, against
/// `D / 2` = 10 mm) would be off by 11 %.
#[test]
fn root_strain_of_a_tube_is_read_at_its_outer_fibre() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(crate::common::bin::scenario("spin-up.toml")).unwrap();
    let (d, wall): (f64, f64) = (0.02, 0.002);
    // the explicit area and second moment replaced by a tube section
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("area =") && !l.starts_with("second_moment ="))
        .collect();
    let text = kept.join("\n").replacen(
        "[hub]",
        &format!("[beam.section]\nshape = \"tube\"\ndiameter = {d:?}\nwall = {wall:?}\n\n[hub]"),
        1,
    );
    let path = dir.path().join("tube.toml");
    std::fs::write(&path, text).unwrap();
    let scn = load(
        &Source::read(&path).unwrap(),
        &["modes.count=40".to_owned()],
    )
    .unwrap();
    let set = build::mode_set(&scn).unwrap();
    let sensors = build::sensors(&scn, &set);
    let p = 1.0;
    let q: Vec<f64> = set
        .modes
        .iter()
        .map(|m| m.shape.eval(scn.beam.length).phi * p / (set.modal_mass * m.omega * m.omega))
        .collect();
    let eps = sensors.strain(&q);
    let i = std::f64::consts::PI * (d.powi(4) - (d - 2.0 * wall).powi(4)) / 64.0;
    let exact = p * scn.beam.length * (d / 2.0) / (scn.beam.youngs_modulus * i);
    let err = ((eps - exact) / exact).abs();
    println!(
        "tube: root strain {eps:.6e} vs P L (D/2) / (E I) = {exact:.6e}: rel. error {err:.2e}"
    );
    assert!(err < 0.02, "{err:e}");
}

/// The amplitude of the lowest mode of an undamped arm about the equilibrium of the constant
/// torque `u` at the end of a run (as `control::modal_amplitudes`): `A = [[0, I], [-W, 0]]`,
/// `W` symmetric, its orthonormal eigenvector `v` of the least eigenvalue `omega^2`,
/// amplitude `sqrt((v . (q - q_eq))^2 + (v . q' / omega)^2)`, `W q_eq = B_q u`.
fn lowest_mode_amplitude(
    a: &nalgebra::DMatrix<f64>,
    b: &nalgebra::DVector<f64>,
    s: &flexlink::arm::Series,
    u: f64,
) -> (f64, f64) {
    let n = a.nrows() / 2;
    let w = -a.view((n, 0), (n, n)).into_owned();
    let w = 0.5 * (&w + w.transpose());
    let q_eq = w.clone().lu().solve(&(b.rows(n, n) * u)).unwrap();
    let q = nalgebra::DVector::from_row_slice(s.modal.q.last().unwrap());
    let dq = nalgebra::DVector::from_row_slice(s.modal.dq.last().unwrap());
    let eig = nalgebra::SymmetricEigen::new(w);
    let k = eig.eigenvalues.imin();
    let v = eig.eigenvectors.column(k);
    let om = eig.eigenvalues[k].sqrt();
    (om, v.dot(&(&q - &q_eq)).hypot(v.dot(&dq) / om))
}

/// `control.shaper = "zv"` in a closed loop, designed automatically on the lowest lightly
/// damped pole of the loop (not of the open-loop arm): a hub P loop (`kd = 0`) on the undamped
/// arm is the open-loop arm with the joint spring `kp` driven by `kp r` (MODEL.md section 6),
/// so its lowest mode is that arm's, from `W` of its exported `A` here. The ZV-shaped step
/// reference must leave that mode's residual at least 1000x below the unshaped step's (issue
/// 12), within the exact stepper's `omega h / 2` for a jump inside a step
/// (`control::shaped_moves_cancel_the_shaped_mode`). A shaper designed on the open loop's
/// lowest pole (the rigid mode: none; here the first flexible one) would leave `|cos(pi r/2)|`.
#[test]
fn a_zv_shaped_reference_cancels_the_closed_loops_lowest_mode() {
    let dir = tempfile::tempdir().unwrap();
    let (kp, r) = (6.0, 0.1);
    let sets = [
        "beam.kelvin_voigt=0.0",
        "modes.count=2",
        "input.amplitude=0.0",
        "simulation.duration=1.5",
        "output.every=100",
    ];
    let pd = |shaper: &str| {
        format!("[control]\nlaw = \"pd\"\nkp = {kp:?}\n{shaper}\n[reference]\nkind = \"step\"\namplitude = {r:?}\n")
    };
    let run = |extra: &str| {
        let scn = scenario_in(dir.path(), "timoshenko-kv-arm.toml", extra, &sets);
        build::simulation(&scn)
            .unwrap()
            .run(&mut NoObserver)
            .unwrap()
    };
    let unshaped = run(&pd(""));
    let shaped = run(&pd("shaper = \"zv\"\n"));
    let mut spring_sets = sets.to_vec();
    let spring = format!("joint.stiffness={kp:?}");
    spring_sets.push(&spring);
    let arm = scenario_in(dir.path(), "timoshenko-kv-arm.toml", "", &spring_sets);
    let sim = build::simulation(&arm).unwrap();
    let flexlink::arm::StateSpace::Ode(ss) = sim.arm.state_space(100).unwrap() else {
        panic!("timoshenko-kv exports an ODE")
    };
    let (om, before) = lowest_mode_amplitude(&ss.a, &ss.b, &unshaped, kp * r);
    let (_, after) = lowest_mode_amplitude(&ss.a, &ss.b, &shaped, kp * r);
    let bound = om * arm.simulation.step / 2.0;
    println!(
        "closed-loop ZV: lowest loop mode {om:.4} rad/s, residual {after:.3e} vs unshaped {before:.3e}: ratio {:.2e} (bound {bound:.2e})",
        after / before
    );
    assert!(
        after / before <= bound && after / before < 1e-3,
        "{}",
        after / before
    );
}
