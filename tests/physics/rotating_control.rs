//! The controller in the loop of the nonlinear (rotating-frame) pinned model (issue 12, MODEL.md
//! section 6; `flexlink::integrate::nonlinear::simulate_pinned_controlled`), against answers
//! computed another way: a PD against the open-loop nonlinear arm whose joint carries the PD's
//! spring and damper; the small-motion loop against the linear timoshenko-kv loop (its exact
//! propagator); the order of the midpoint loop by step halving; the sampled loop against the
//! continuous one; the saturated phase against the open-loop run under the limit torque; the
//! energy balance with the controller's work; the loop's linearisation about rest.

use flexlink::arm::{Output, Series};
use flexlink::build;

use crate::common::orders::observed_orders;
use crate::common::scenarios::{
    assert_saturated_phase_is_open_loop, max_abs_diff, peak, scenario_in, series,
};

const FILE: &str = "timoshenko-kv-arm.toml";

/// A PD (or PID with `ki`) on a step reference of `r` rad, no open-loop input.
fn pid(kp: f64, ki: f64, kd: f64, r: f64) -> String {
    pid_with(kp, ki, kd, r, "")
}

/// [`pid`] with `more` lines in `[control]`.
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

/// The run of the arm with `extra` TOML and `sets` (two flexible modes, no open-loop input).
fn run(extra: &str, sets: &[&str]) -> Series {
    let dir = tempfile::tempdir().unwrap();
    let mut all = vec!["modes.count=2", "input.amplitude=0.0"];
    all.extend_from_slice(sets);
    series(&scenario_in(dir.path(), FILE, extra, &all))
}

const NONLINEAR: &str = "simulation.dynamics=\"nonlinear\"";

/// PD with `kd` on a step `r` (a 0.5 rad slew: the nonlinear terms matter) equals the open-loop
/// nonlinear arm with the joint `c + kp`, `d + kd` driven by `kp r`: the law `kp (r - theta) -
/// kd theta'` at the step's midpoint is the joint torque `kp r - kp theta - kd theta'` there,
/// so both runs solve the same midpoint equations with the terms grouped differently. They
/// differ by the Newton tolerance `1e-12` of a component's peak per step carried by a stable
/// recurrence over `N = 3000` steps: `1e-8` of the peak allows `N 1e-12` with a factor 3.
#[test]
fn nonlinear_pd_is_the_open_loop_arm_with_the_pd_in_the_joint() {
    let (kp, kd, r) = (2.0, 0.05, 0.5);
    let sets = [NONLINEAR, "simulation.duration=0.3"];
    let closed = run(&pid(kp, 0.0, kd, r), &sets);
    let open = run(
        "",
        &[
            NONLINEAR,
            "simulation.duration=0.3",
            "joint.stiffness=2.0",
            "joint.damping=0.05",
            "input.kind=\"step\"",
            "input.amplitude=1.0",
        ],
    );
    for out in [Output::HubAngle, Output::TipDeflection, Output::RootStrain] {
        let d = max_abs_diff(closed.output(out), open.output(out)) / peak(open.output(out));
        println!("nonlinear PD vs open loop, {out:?}: max difference / peak = {d:.2e}");
        assert!(d < 1e-8, "{out:?}: {d:e}");
    }
    // the trace: the applied torque at the samples is kp (r - theta) - kd theta'
    let trace = closed.control.as_ref().unwrap();
    let (th, rate) = (
        closed.output(Output::HubAngle),
        closed.output(Output::HubRate),
    );
    for k in 1..closed.time().len() {
        let u = kp * (r - th[k]) - kd * rate[k];
        assert!((trace.applied[k] - u).abs() < 1e-12 * kp * r, "{k}");
        assert_eq!(trace.reference[k], r);
    }
}

/// In the small-motion limit (a 1e-4 rad step: the nonlinear terms, relative `~theta'^2`, are
/// `~1e-8` of the linear ones) the nonlinear loop is the linear timoshenko-kv loop (exact
/// propagator, no step error) plus the midpoint rule's error `C h^2`: the difference falls by
/// about 4 when the step halves (observed order within 0.3 of 2: the next term is `O(h^4)`,
/// `(omega_2 h)^2 / 12 < 1e-2` at the coarsest step).
#[test]
fn small_motion_nonlinear_loop_is_the_linear_loop_to_second_order() {
    let law = pid(2.0, 1.0, 0.05, 1e-4);
    let linear = run(
        &law,
        &[
            "simulation.duration=0.2",
            "simulation.step=4e-4",
            "output.every=1",
        ],
    );
    let mut errors = Vec::new();
    for (h, every) in [("4e-4", "1"), ("2e-4", "2"), ("1e-4", "4")] {
        let nl = run(
            &law,
            &[
                NONLINEAR,
                "simulation.duration=0.2",
                &format!("simulation.step={h}"),
                &format!("output.every={every}"),
            ],
        );
        let e = [Output::HubAngle, Output::TipDeflection]
            .map(|o| max_abs_diff(nl.output(o), linear.output(o)) / peak(linear.output(o)));
        println!("h = {h}: hub {:.3e}, tip deflection {:.3e}", e[0], e[1]);
        errors.push(e);
    }
    for i in 0..2 {
        let orders = observed_orders(&errors.iter().map(|e| e[i]).collect::<Vec<_>>());
        println!("observed orders {orders:?}");
        assert!(orders.iter().all(|p| (p - 2.0).abs() < 0.3), "{orders:?}");
    }
}

/// A PID slew of 0.5 rad (nonlinear): the runs at `h` and `h/2` against the run at `h/4`.
/// For a second-order method `e(h) / e(h/2) = (1 - 1/16) / (1/4 - 1/16) = 5` (observed order
/// `log2 5 = 2.32`); accepted within 0.3 of it.
#[test]
fn nonlinear_pid_loop_is_second_order_against_a_quarter_step() {
    let law = pid(2.0, 1.0, 0.05, 0.5);
    let at = |h: &str, every: &str| {
        run(
            &law,
            &[
                NONLINEAR,
                "simulation.duration=0.2",
                &format!("simulation.step={h}"),
                &format!("output.every={every}"),
            ],
        )
    };
    let fine = at("1e-4", "4");
    let mut errors = Vec::new();
    for (h, every) in [("4e-4", "1"), ("2e-4", "2")] {
        let s = at(h, every);
        let o = Output::TipDeflection;
        errors.push(max_abs_diff(s.output(o), fine.output(o)) / peak(fine.output(o)));
    }
    let ratio = errors[0] / errors[1];
    let errors_: Vec<String> = errors.iter().map(|e| format!("{e:.3e}")).collect();
    println!("errors {errors_:?}, ratio {ratio:.3} (5 for order 2)");
    assert!((ratio.log2() - 5f64.log2()).abs() < 0.3, "{ratio}");
}

/// The sampled loop (zero-order hold at `f_s`) converges to the continuous loop at first order
/// in the sample period `T`: the hold delays the torque by `T/2` on average, so the difference
/// halves with `T` (observed order within 0.3 of 1). Plant step `5e-5`, `f_s` = 1, 2, 4 kHz.
#[test]
fn nonlinear_sampled_loop_converges_to_the_continuous_at_first_order() {
    let law = pid(2.0, 0.0, 0.05, 0.5);
    let sets = [NONLINEAR, "simulation.duration=0.2", "simulation.step=5e-5"];
    let cont = run(&law, &sets);
    let mut errors = Vec::new();
    for rate in [1000.0, 2000.0, 4000.0] {
        let key = format!("control.sample_rate={rate}");
        let mut with_rate = sets.to_vec();
        with_rate.push(&key);
        let s = run(&law, &with_rate);
        let o = Output::HubAngle;
        errors.push(max_abs_diff(s.output(o), cont.output(o)) / peak(cont.output(o)));
    }
    let orders = observed_orders(&errors);
    let errors_: Vec<String> = errors.iter().map(|e| format!("{e:.3e}")).collect();
    println!("errors {errors_:?}, orders {orders:?}");
    assert!(orders.iter().all(|p| (p - 1.0).abs() < 0.3), "{orders:?}");
}

/// A torque limit reached from rest: while saturated the loop is the open-loop nonlinear arm
/// under the constant limit torque (the same midpoint equations, to the Newton tolerance); the
/// applied torque never exceeds the limit; the run's energy balance (with the controller's
/// work `u theta'`) closes (`Arm::simulate_controlled` verifies it; a run that did not would be
/// an error here).
#[test]
fn saturated_phase_is_the_open_loop_arm_under_the_limit_torque() {
    let limit = 0.3;
    let law = pid_with(2.0, 0.0, 0.05, 0.5, &format!("torque_limit = {limit}\n"));
    let sets = [NONLINEAR, "simulation.duration=0.3"];
    let closed = run(&law, &sets);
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

/// The closed loop of a nonlinear arm as a linear system is its linearisation about rest: the
/// closed-loop state space of `simulation.dynamics = "nonlinear"` is that of the linear model.
#[test]
fn nonlinear_loop_state_space_is_the_linear_loop() {
    let dir = tempfile::tempdir().unwrap();
    let law = pid(2.0, 1.0, 0.05, 0.1);
    let nl = scenario_in(dir.path(), FILE, &law, &["modes.count=2", NONLINEAR]);
    let li = scenario_in(dir.path(), FILE, &law, &["modes.count=2"]);
    let a = build::closed_loop(&nl, &build::mode_set(&nl).unwrap())
        .unwrap()
        .unwrap();
    let b = build::closed_loop(&li, &build::mode_set(&li).unwrap())
        .unwrap()
        .unwrap();
    assert_eq!(a.a, b.a);
    assert_eq!(a.b, b.b);
    assert_eq!(a.c, b.c);
}

/// The energy balance of a closed loop (`balance.rs`: `E(t) - E(0) + W_d + W_m - W_in = 0`
/// with `W_in` the work of the hub torque, the controller's `u theta'` included) closes for a
/// continuous, a saturated and a sampled loop on a 0.5 rad slew: within the balance's own
/// tolerance (`failure` is `None`), and its worst residual is small against the run's scale.
/// The controller's work, computed here from the trace by the trapezoid rule, reaches the
/// scale of the run (`max |W_u| > S / 2`), so a balance that left it out would miss by far more
/// than its 1 % floor.
#[test]
fn the_energy_balance_closes_with_the_controllers_work() {
    use flexlink::arm::Arm;
    use flexlink::integrate::nonlinear::{simulate_pinned_controlled, RotatingInitial};
    use flexlink::integrate::NoObserver;
    let dir = tempfile::tempdir().unwrap();
    let base = ["modes.count=2", "input.amplitude=0.0", NONLINEAR];
    for (more, sets) in [
        ("", vec!["simulation.duration=0.3"]),
        ("torque_limit = 0.3\n", vec!["simulation.duration=0.3"]),
        (
            "",
            vec![
                "simulation.duration=0.3",
                "simulation.step=1e-4",
                "control.sample_rate=1000",
            ],
        ),
    ] {
        let mut all = base.to_vec();
        all.extend(sets);
        all.push("output.every=1");
        let law = pid_with(2.0, 1.0, 0.05, 0.5, more);
        let scn = scenario_in(dir.path(), FILE, &law, &all);
        let sim = build::simulation(&scn).unwrap();
        let Arm::Rotating(m) = &sim.arm else {
            panic!("not the rotating model")
        };
        let init = RotatingInitial::from_modal(m.root, &sim.initial, m.mode_count());
        let (traj, trace) = simulate_pinned_controlled(
            m,
            sim.control.as_ref().unwrap(),
            &sim.reference,
            &sim.input,
            &init,
            &sim.options,
            &mut NoObserver,
        )
        .unwrap();
        let b = traj.balance;
        assert!(b.checked && b.failure.is_none(), "{more} {all:?}: {b:?}");
        let mut work = 0.0f64;
        let mut most = 0.0f64;
        for k in 1..traj.time.len() {
            let dt = traj.time[k] - traj.time[k - 1];
            work += 0.5
                * dt
                * (trace.applied[k] * traj.hub_rate[k]
                    + trace.applied[k - 1] * traj.hub_rate[k - 1]);
            most = most.max(work.abs());
        }
        println!(
            "{more:?} {all:?}: worst residual {:.2e} of S = {:.3e} J, max |W_u| = {most:.3e} J; \
             {} steps, (Newton iterations, LU factorisations) = {:?}",
            b.worst_residual / b.scale,
            b.scale,
            traj.steps,
            traj.newton
        );
        assert!(b.worst_residual < 1e-3 * b.scale);
        assert!(most > 0.5 * b.scale, "{most} {}", b.scale);
    }
}
