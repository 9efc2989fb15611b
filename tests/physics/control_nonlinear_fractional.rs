//! The controller in the loop of the nonlinear (rotating-frame) pinned arm on a fractional joint
//! damper (issue 12 with issue 17 item 1; `flexlink::integrate::nonlinear`: the law inside the
//! Newton residual of the implicit midpoint step, the damper's convolution quadrature in the same
//! step), through the scenario, its validation and `Arm::simulate_controlled`, against answers
//! computed another way: the small-motion limit against the linear timoshenko-kv fractional loop
//! (its `trapezoidal` stepper, an independent scheme); a PD without `kd` against the open-loop
//! nonlinear fractional arm with the joint spring `c + kp`; the sampled loop against the
//! continuous one; the saturated phase against the open loop under the limit torque; a motor's
//! back-EMF against the PD with `kd + b_e`; the energy balance with the controller's work, and
//! its order.

use flexlink::arm::{Output, Series};
use flexlink::build;
use flexlink::integrate::NoObserver;

use crate::common::orders::assert_orders;
use crate::common::scenarios::{
    assert_saturated_phase_is_open_loop, max_abs_diff, peak, scenario_in, series,
};

const FILE: &str = "timoshenko-kv-arm.toml";
const NONLINEAR: &str = "simulation.dynamics=\"nonlinear\"";
/// The fractional damper `d D^alpha theta`: `alpha = 0.5`, `d = 0.05` N m s^0.5/rad (its mode
/// `(d/J)^(1/(2-alpha)) ~ 1.2 rad/s`, `|s| h ~ 1e-4`: well resolved).
const DAMPER: [&str; 2] = ["joint.order=0.5", "joint.damping=0.05"];
const STIFFENING: [&str; 2] = [
    "simulation.geometric_stiffening=true",
    "simulation.geometric_stiffening=false",
];

/// A PD (or PID with `ki`) on a step reference of `r` rad with `more` lines in `[control]`.
fn pid_with(kp: f64, ki: f64, kd: f64, r: f64, more: &str) -> String {
    let law = if ki == 0.0 { "pd" } else { "pid" };
    let ki = if ki == 0.0 {
        String::new()
    } else {
        format!("ki = {ki}\n")
    };
    format!(
        "[control]\nlaw = \"{law}\"\nkp = {kp}\nkd = {kd}\n{ki}{more}\n[reference]\nkind = \"step\"\namplitude = {r}\n"
    )
}

/// The scenario of the arm with the fractional damper, `extra` TOML and `sets` (two flexible
/// modes, no open-loop input), written into `dir`.
fn scenario(dir: &std::path::Path, extra: &str, sets: &[&str]) -> flexlink::scenario::Scenario {
    let mut all = vec!["modes.count=2", "input.amplitude=0.0"];
    all.extend_from_slice(&DAMPER);
    all.extend_from_slice(sets);
    scenario_in(dir, FILE, extra, &all)
}

fn run(extra: &str, sets: &[&str]) -> Series {
    let dir = tempfile::tempdir().unwrap();
    series(&scenario(dir.path(), extra, sets))
}

fn rel(a: &Series, b: &Series, o: Output) -> f64 {
    max_abs_diff(a.output(o), b.output(o)) / peak(b.output(o))
}

/// The three laws of the small-motion tests on a reference `reference` (TOML of its table's
/// keys): a PID; a PD with tip and strain feedback; a state feedback from the gains file `K.csv`
/// in `statespace`'s order (the nonlinear loop reads `x = [eta, delta, eta', delta']`, the linear
/// model's `[q, q']`: a wrong order would not agree).
fn small_motion_laws(dir: &std::path::Path, reference: &str) -> Vec<(&'static str, String)> {
    // u = -K x + r: a hub spring and damper on eta and small modal gains
    std::fs::write(dir.join("K.csv"), "2.0,0.5,-0.3,0.05,0.01,0.002\n").unwrap();
    let with_ref = |control: &str| format!("[control]\n{control}[reference]\n{reference}\n");
    vec![
        (
            "pid",
            with_ref("law = \"pid\"\nkp = 2.0\nki = 1.0\nkd = 0.05\n"),
        ),
        (
            "pd + tip + strain",
            with_ref("law = \"pd\"\nkp = 2.0\nkd = 0.05\ntip_gain = 5.0\nstrain_gain = -200.0\n"),
        ),
        (
            "state feedback",
            with_ref("law = \"state-feedback\"\ngains = \"K.csv\"\n"),
        ),
    ]
}

/// The nonlinear loop and the linear timoshenko-kv fractional loop (`trapezoidal`: the same CQ
/// weights and history, the law at the step's end inside its rank-one solve; an independent
/// implementation) of `law` at step `h` (output every `every`), with `stiff`: their largest
/// differences of hub angle and tip deflection, relative to the linear loop's peaks.
fn nonlinear_vs_linear(dir: &std::path::Path, law: &str, stiff: &str, h: f64) -> [f64; 2] {
    let every = format!("output.every={}", (4e-4 / h).round());
    let sets = [
        "simulation.duration=0.2",
        &format!("simulation.step={h}"),
        &every,
    ];
    let linear = series(&scenario(dir, law, &sets));
    let mut nl_sets = sets.to_vec();
    nl_sets.extend([NONLINEAR, stiff]);
    let nl = series(&scenario(dir, law, &nl_sets));
    [Output::HubAngle, Output::TipDeflection].map(|o| rel(&nl, &linear, o))
}

/// Small motion under a sine reference (`1e-4` rad at 5 Hz: the rotating-frame terms, relative
/// `~theta'^2 / omega_1^2` and `~theta^2`, are below `1e-8` of the linear ones): the nonlinear
/// loop on the fractional damper converges to the linear fractional loop. On a linear system the
/// implicit midpoint rule and the trapezoidal rule are the same map except for the forcing,
/// taken at the midpoint `r(t_n + h/2)` by the one and as the mean `(r(t_n) + r(t_n+1))/2` by the
/// other: for `r = A sin(w t)` the mean is exactly `cos(w h/2) r(t_n + h/2)`, so (the loop
/// linear, from rest) the linear loop's response is `cos(w h/2)` times the midpoint loop's and
/// the relative difference is the closed form `1 - cos(w h/2) = (w h)^2/8 + O(h^4)`: observed
/// orders at `h = 4e-4, 2e-4, 1e-4` within 0.3 of 2, and each difference within `1e-3` of the
/// closed form (what is left, the nonlinear terms `< 3e-11` and the Newton tolerance `1e-12`
/// of the peak, is `< 3e-5` of the smallest difference `1.2e-6`). Three laws (PID, tip and
/// strain feedback, state feedback), with and without geometric stiffening.
#[test]
fn small_motion_loop_is_the_linear_fractional_loop_to_second_order() {
    let dir = tempfile::tempdir().unwrap();
    let sine = "kind = \"sine\"\namplitude = 1e-4\nfrequency = 5.0\nstart = 0.0";
    for (name, law) in small_motion_laws(dir.path(), sine) {
        for stiff in STIFFENING {
            let errors: Vec<[f64; 2]> = [4e-4, 2e-4, 1e-4]
                .iter()
                .map(|h| nonlinear_vs_linear(dir.path(), &law, stiff, *h))
                .collect();
            for (i, out) in ["hub angle", "tip deflection"].iter().enumerate() {
                let e: Vec<f64> = errors.iter().map(|e| e[i]).collect();
                assert_orders(&e, 2.0, 0.3, &format!("sine, {name}, {stiff}, {out}"));
                for (e, h) in e.iter().zip([4e-4, 2e-4, 1e-4]) {
                    let closed_form = 1.0 - (std::f64::consts::PI * 5.0 * h).cos();
                    let dev = e / closed_form - 1.0;
                    assert!(dev.abs() < 1e-3, "{name} {stiff} {out} {h}: {dev:e}");
                }
            }
        }
    }
}

/// Under a step reference the forcing is constant over every step, so on the linearised loop
/// the midpoint and trapezoidal steps are the same map (the law `u(y_m)` of the midpoint rule is
/// the mean of `u(y_n)` and `u(y_n+1)` for a linear law, the damper's midpoint torque the mean
/// of its grid values, the PID integral `z_n+1 = z_n + h e_m` the trapezoid sum): the nonlinear
/// loop differs from the linear fractional loop only by the rotating-frame terms, at every
/// step. Those are cubic in the motion (`eta'^2 M_e delta`, `delta^T M_e delta eta''`), so the
/// difference relative to the motion is `~ r^2`: below `1e-8` at `r = 1e-4` (`theta^2`) at
/// every `h`, and 100 times larger at `r = 1e-3` (between 30 and 300: the tip deflection, whose
/// difference at `r = 1e-4`, `~1e-11`, is above the Newton tolerance `1e-12` that floors the
/// hub angle's).
#[test]
fn small_motion_step_response_differs_by_the_cubic_terms_only() {
    let dir = tempfile::tempdir().unwrap();
    let step = |r: f64| format!("kind = \"step\"\namplitude = {r}");
    let small = small_motion_laws(dir.path(), &step(1e-4));
    let large = small_motion_laws(dir.path(), &step(1e-3));
    for ((name, law), (_, law_large)) in small.iter().zip(&large) {
        for stiff in STIFFENING {
            for h in [4e-4, 1e-4] {
                let e = nonlinear_vs_linear(dir.path(), law, stiff, h);
                println!("step 1e-4, {name}, {stiff}, h = {h}: {e:?}");
                assert!(e.iter().all(|e| *e < 1e-8), "{name} {stiff} {h}: {e:?}");
            }
            let e_small = nonlinear_vs_linear(dir.path(), law, stiff, 2e-4)[1];
            let e_large = nonlinear_vs_linear(dir.path(), law_large, stiff, 2e-4)[1];
            let ratio = e_large / e_small;
            println!(
                "{name}, {stiff}: tip deflection difference x{ratio:.1} from r = 1e-4 to 1e-3"
            );
            assert!((30.0..300.0).contains(&ratio), "{name} {stiff}: {ratio}");
        }
    }
}

/// A PD without `kd` on a step `r` (a 0.5 rad slew: the rotating-frame terms matter) is the
/// open-loop nonlinear fractional arm with the joint spring `c + kp` driven by `kp r`: the law
/// `kp (r - theta_m)` at the step's midpoint is the joint torque `kp r - kp theta_m` there, and
/// the damper's history is the same sum over the same hub angles, so both runs solve the same
/// midpoint equations with the terms grouped differently. They differ by the Newton tolerance
/// `1e-12` of a component's peak per step carried by a stable recurrence over `N = 3000` steps:
/// `1e-8` of the peak allows `N 1e-12` with a factor 3. With and without geometric stiffening.
#[test]
fn pd_without_kd_is_the_open_loop_arm_with_the_spring_c_plus_kp() {
    let (kp, r) = (2.0, 0.5);
    for stiff in STIFFENING {
        let sets = [NONLINEAR, stiff, "simulation.duration=0.3"];
        let closed = run(&pid_with(kp, 0.0, 0.0, r, ""), &sets);
        let open = run(
            "",
            &[
                NONLINEAR,
                stiff,
                "simulation.duration=0.3",
                &format!("joint.stiffness={kp}"),
                "input.kind=\"step\"",
                &format!("input.amplitude={}", kp * r),
            ],
        );
        for out in [Output::HubAngle, Output::TipDeflection, Output::RootStrain] {
            let d = rel(&closed, &open, out);
            println!("{stiff}: PD (kd = 0) vs open loop c + kp, {out:?}: {d:.2e} of peak");
            assert!(d < 1e-8, "{stiff} {out:?}: {d:e}");
        }
        // the trace: the applied torque at the samples is kp (r - theta)
        let trace = closed.control.as_ref().unwrap();
        let th = closed.output(Output::HubAngle);
        assert_eq!(trace.applied.len(), th.len());
        for (k, (u, th)) in trace.applied.iter().zip(th).enumerate() {
            assert!((u - kp * (r - th)).abs() < 1e-12 * kp * r, "{k}");
        }
    }
}

/// The second-order convergence of the large-motion loop by itself: a PID slew of 0.5 rad with
/// tip feedback, the runs at `h` and `h/2` against the run at `h/4`. For a second-order method
/// `e(h) / e(h/2) = (1 - 1/16) / (1/4 - 1/16) = 5`, `p = log2(ratio - 1)`; accepted within 0.3
/// of 2 (as the small-motion test).
#[test]
fn large_motion_pid_loop_is_second_order_against_a_quarter_step() {
    let law = pid_with(2.0, 1.0, 0.05, 0.5, "tip_gain = 5.0\n");
    for stiff in STIFFENING {
        let at = |h: &str, every: &str| {
            run(
                &law,
                &[
                    NONLINEAR,
                    stiff,
                    "simulation.duration=0.2",
                    &format!("simulation.step={h}"),
                    &format!("output.every={every}"),
                ],
            )
        };
        let fine = at("1e-4", "4");
        let e: Vec<f64> = [("4e-4", "1"), ("2e-4", "2")]
            .iter()
            .map(|(h, every)| rel(&at(h, every), &fine, Output::TipDeflection))
            .collect();
        let p = (e[0] / e[1] - 1.0).log2();
        println!("{stiff}: errors {e:?} against h/4, order {p:.3}");
        assert!((p - 2.0).abs() < 0.3, "{stiff}: {p}");
    }
}

/// The sampled loop (zero-order hold at `f_s`) converges to the continuous loop at first order
/// in the sample period (the hold delays the torque by `T/2` on average): observed orders
/// within 0.3 of 1 at `f_s` = 1, 2, 4 kHz, plant step 5e-5 s.
#[test]
fn sampled_loop_converges_to_the_continuous_at_first_order() {
    let law = pid_with(2.0, 0.0, 0.05, 0.5, "");
    let sets = [NONLINEAR, "simulation.duration=0.2", "simulation.step=5e-5"];
    let cont = run(&law, &sets);
    let errors: Vec<f64> = [1000.0, 2000.0, 4000.0]
        .iter()
        .map(|rate| {
            let key = format!("control.sample_rate={rate}");
            let mut with_rate = sets.to_vec();
            with_rate.push(&key);
            rel(&run(&law, &with_rate), &cont, Output::HubAngle)
        })
        .collect();
    assert_orders(&errors, 1.0, 0.3, "sampled to continuous");
}

/// A torque limit reached from rest: while saturated the loop is the open-loop nonlinear
/// fractional arm under the constant limit torque (the same midpoint equations and damper
/// history, to the Newton tolerance: `1e-9`, as [`pd_without_kd_is_the_open_loop_arm_with_the_spring_c_plus_kp`]
/// over fewer steps); the applied torque never exceeds the limit and leaves it later.
#[test]
fn saturated_phase_is_the_open_loop_arm_under_the_limit_torque() {
    let limit = 0.3;
    let law = pid_with(2.0, 1.0, 0.05, 0.5, &format!("torque_limit = {limit}\n"));
    let closed = run(&law, &[NONLINEAR, "simulation.duration=0.3"]);
    let open = run(
        "",
        &[
            NONLINEAR,
            "simulation.duration=0.3",
            "input.kind=\"step\"",
            &format!("input.amplitude={limit}"),
        ],
    );
    assert_saturated_phase_is_open_loop(&closed, &open, limit);
}

/// A motor's back-EMF on the fractional joint is the viscous hub damper `b_e` in parallel with
/// it ([`flexlink::control::Controller::hub_damping`], implicit in the midpoint step): the loop
/// with PD `kp, kd` and the back-EMF `b_e` is the same system as the PD with `kd + b_e` and no
/// back-EMF, so the runs agree to the Newton tolerance (`1e-8`, as the `c + kp` test), and
/// the applied torques differ by `b_e theta'`. A scenario with a `[motor]` runs (validation
/// takes it), and its energy balance closes (the run verifies it).
#[test]
fn the_back_emf_on_the_fractional_damper_is_a_viscous_hub_damper() {
    let dir = tempfile::tempdir().unwrap();
    let sets = [NONLINEAR, "simulation.duration=0.3"];
    let b_e = 0.15;
    let sim = |kd: f64, emf: f64| {
        let scn = scenario(dir.path(), &pid_with(2.0, 0.0, kd, 0.5, ""), &sets);
        let mut s = build::simulation(&scn).unwrap();
        s.control.as_mut().unwrap().hub_damping = emf;
        s.run(&mut NoObserver).unwrap()
    };
    let with_emf = sim(0.05, b_e);
    let folded = sim(0.05 + b_e, 0.0);
    for out in [Output::HubAngle, Output::TipDeflection] {
        let d = rel(&with_emf, &folded, out);
        println!("back-EMF vs kd + b_e, {out:?}: {d:.2e} of peak");
        assert!(d < 1e-8, "{out:?}: {d:e}");
    }
    let (a, b) = (
        &with_emf.control.as_ref().unwrap().applied,
        &folded.control.as_ref().unwrap().applied,
    );
    let rate = with_emf.output(Output::HubRate);
    let du: Vec<f64> = a.iter().zip(b).map(|(a, b)| a - b).collect();
    let emf: Vec<f64> = rate.iter().map(|w| b_e * w).collect();
    let e = max_abs_diff(&du, &emf) / peak(b);
    println!("applied torque difference vs b_e theta': {e:.2e} of peak");
    assert!(e < 1e-8, "{e}");
    // the motor through the scenario: voltage out of the controller, voltage limit
    let motor = "[motor]\nresistance = 2.6\ntorque_constant = 7.68e-3\n\
                 back_emf_constant = 7.68e-3\ngear_ratio = 70.0\nefficiency = 0.621\n\
                 rotor_inertia = 3.9e-7\nvoltage_limit = 10.0\n";
    let s = run(
        &format!("{}{motor}", pid_with(20.0, 0.0, 1.0, 0.5, "")),
        &sets,
    );
    assert!(peak(s.output(Output::HubAngle)) > 0.25);
}

/// The energy balance of the closed loop (`E(t) - E(0) + W_d + W_m - W_in = 0`, `W_d` the work of
/// the fractional damper and of a back-EMF, `W_in` that of the hub torque with the controller's
/// `u theta'`) closes within its own tolerance for a continuous, a saturated and a sampled loop
/// and with a motor's back-EMF; the controller's work (trapezoid sum over the trace) reaches the
/// scale of the run (`> S / 2`), so a balance that left it out would miss by far more than its
/// 1 % floor. Its worst residual is the scheme's accuracy: for the continuous loop it falls at
/// order 2 (the midpoint rule's energy error and the trapezoid sums, both `O(h^2)`: observed
/// order within 0.3 of 2 over `h = 2e-4, 1e-4, 5e-5`).
#[test]
fn the_energy_balance_closes_with_the_controllers_work() {
    use flexlink::arm::Arm;
    use flexlink::integrate::nonlinear::{
        simulate_pinned_controlled, RotatingInitial, RotatingTrajectory,
    };
    use flexlink::integrate::NoObserver;
    let dir = tempfile::tempdir().unwrap();
    let balance = |more: &str, sets: &[&str], emf: f64| -> (RotatingTrajectory, f64) {
        let mut all = vec![NONLINEAR, "simulation.duration=0.3", "output.every=1"];
        all.extend_from_slice(sets);
        let scn = scenario(dir.path(), &pid_with(2.0, 1.0, 0.05, 0.5, more), &all);
        let sim = build::simulation(&scn).unwrap();
        let Arm::Rotating(m) = &sim.arm else {
            panic!("not the rotating model")
        };
        let mut ctl = sim.control.clone().unwrap();
        ctl.hub_damping = emf;
        let init = RotatingInitial::from_modal(m.root, &sim.initial, m.mode_count());
        let (traj, trace) = simulate_pinned_controlled(
            m,
            &ctl,
            &sim.reference,
            &sim.input,
            &init,
            &sim.options,
            &mut NoObserver,
        )
        .unwrap();
        let b = traj.balance;
        assert!(b.checked && b.failure.is_none(), "{more} {sets:?}: {b:?}");
        let (mut work, mut most) = (0.0f64, 0.0f64);
        for k in 1..traj.time.len() {
            let dt = traj.time[k] - traj.time[k - 1];
            work += 0.5
                * dt
                * (trace.applied[k] * traj.hub_rate[k]
                    + trace.applied[k - 1] * traj.hub_rate[k - 1]);
            most = most.max(work.abs());
        }
        println!(
            "{more:?} {sets:?} b_e {emf}: worst residual {:.2e} of S = {:.3e} J, \
             max |W_u| = {most:.3e} J",
            b.worst_residual / b.scale,
            b.scale
        );
        assert!(most > 0.5 * b.scale, "{most} {}", b.scale);
        (traj, most)
    };
    for (more, sets, emf) in [
        ("torque_limit = 0.3\n", vec![], 0.0),
        (
            "",
            vec!["simulation.step=1e-4", "control.sample_rate=1000"],
            0.0,
        ),
        ("", vec![], 0.15),
    ] {
        let (traj, _) = balance(more, &sets, emf);
        assert!(traj.balance.worst_residual < 1e-3 * traj.balance.scale);
    }
    let residuals: Vec<f64> = ["2e-4", "1e-4", "5e-5"]
        .iter()
        .map(|h| {
            let step = format!("simulation.step={h}");
            let (traj, _) = balance("", &[&step], 0.0);
            traj.balance.worst_residual / traj.balance.scale
        })
        .collect();
    assert_orders(&residuals, 2.0, 0.3, "energy balance residual");
}
