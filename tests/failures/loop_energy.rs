//! The energy balance of closed-loop linear runs (issue 15): the controller's torque is work
//! input `u theta'` like the open-loop motor torque, so a closed loop kept at every step
//! (`output.every = 1`; the trajectory's input is the total hub torque, controller included)
//! gets the same balance `E(t) - E(0) + W_d + W_m - W_in = 0` with the same tolerance rule as
//! the open-loop checks (`flexlink::sanity`: three times the Richardson estimate of the
//! trapezoid quadrature, plus round-off, never below 1 % of the run's largest energy). Valid
//! loops pass well inside it; the same runs with the controller's work left out (the input
//! zeroed: the energy the loop put in appears from nowhere) or with velocities corrupted by
//! 5 % in the second half fail.

use flexlink::arm::Arm;
use flexlink::build;
use flexlink::integrate::{with_sink, NoObserver, Sample, SampleSink, Trajectory};
use flexlink::sanity::{self, EnergyAccumulator, ModalSystem, SanityError};
use flexlink::scenario::{self, Source};

use crate::common::bin::scenario_with;

const PD: &str = "[control]\nlaw = \"pd\"\nkp = 3.0\nkd = 0.2\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
const MOTOR: &str = "[motor]\nresistance = 2.6\ntorque_constant = 7.68e-3\nback_emf_constant = 7.68e-3\ngear_ratio = 70.0\nefficiency = 0.621\n";

/// The seed arm's simulation (fractional damper) with `extra` appended and `sets`, 0.5 s,
/// every `every`-th step kept.
fn simulation(file: &str, extra: &str, sets: &[&str], every: usize) -> build::Simulation {
    let tmp = tempfile::tempdir().unwrap();
    let path = scenario_with(tmp.path(), file, extra);
    let mut all = vec!["simulation.duration=0.5".to_string()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let scn = scenario::load(&Source::read(&path).unwrap(), &all).unwrap();
    let mut sim = build::simulation(&scn).unwrap();
    sim.options.every = every;
    sim
}

/// The run of the seed arm (fractional damper) with `extra` appended and `sets`, 0.5 s, every
/// step kept.
fn every_step(file: &str, extra: &str, sets: &[&str]) -> (build::Simulation, Trajectory) {
    let sim = simulation(file, extra, sets, 1);
    let series = sim.run(&mut NoObserver).unwrap();
    (sim, series.modal)
}

fn check(sim: &build::Simulation, traj: &Trajectory) -> Result<(), SanityError> {
    sanity::check_energy(&sim.arm, traj, sim.options.method, sim.options.step)
}

/// `max |r| / tol` and the largest work of the controller (its input), J.
fn worst(sim: &build::Simulation, traj: &Trajectory) -> f64 {
    let m = match &sim.arm {
        Arm::EbFractional(m) => ModalSystem::eb(m),
        Arm::TimoshenkoKv(m) => ModalSystem::timoshenko(m),
        Arm::Rotating(_) => unreachable!(),
    };
    let first = matches!(
        sim.options.method,
        flexlink::integrate::Method::Gl | flexlink::integrate::Method::GlStateSpace
    );
    let b = sanity::modal_balance(&m, traj, first);
    (0..b.time.len())
        .map(|k| b.residual[k].abs() / b.tolerance[k])
        .fold(0.0, f64::max)
}

/// The loops: the seed arm's fractional PD (trapezoidal and gl), with a PID and a torque
/// limit, with a motor, sampled at 1 kHz, on a viscous joint (the exact ODE loop), and the
/// Quanser timoshenko-kv loop (motor, strain feedback, sampled, 10 V limit).
fn loops() -> Vec<(&'static str, String, Vec<&'static str>)> {
    let seed = "seed-eb-fractional.toml";
    let pd = PD.to_string();
    vec![
        (seed, pd.clone(), vec![]),
        (seed, pd.clone(), vec!["simulation.method=gl"]),
        (
            seed,
            pd.clone(),
            vec![
                "control.law=pid",
                "control.ki=5",
                "control.torque_limit=0.2",
            ],
        ),
        (seed, format!("{PD}\n{MOTOR}"), vec![]),
        (seed, pd.clone(), vec!["control.sample_rate=1000"]),
        (seed, pd, vec!["joint.order=1"]),
        ("quanser-closed-loop.toml", String::new(), vec![]),
    ]
}

#[test]
fn valid_closed_loops_pass_the_energy_balance() {
    for (file, extra, sets) in loops() {
        let (sim, traj) = every_step(file, &extra, &sets);
        check(&sim, &traj).unwrap_or_else(|e| panic!("{file} {sets:?}: {e}"));
        let w = worst(&sim, &traj);
        eprintln!("{file} {sets:?}: max |r| / tol = {w:.3}");
    }
}

#[test]
fn closed_loops_without_the_controllers_work_or_corrupted_fail() {
    for (file, extra, sets) in loops() {
        let (sim, traj) = every_step(file, &extra, &sets);
        let mut no_work = traj.clone();
        no_work.input.iter_mut().for_each(|u| *u = 0.0);
        let err = check(&sim, &no_work).unwrap_err();
        assert!(
            matches!(
                err,
                SanityError::Balance { .. } | SanityError::Active { .. }
            ),
            "{file} {sets:?}: {err}"
        );
        let mut corrupt = traj;
        let n = corrupt.dq.len();
        for dq in &mut corrupt.dq[n / 2..] {
            dq.iter_mut().for_each(|v| *v *= 1.05);
        }
        let err = check(&sim, &corrupt).unwrap_err();
        assert!(
            matches!(
                err,
                SanityError::Balance { .. } | SanityError::Active { .. }
            ),
            "{file} {sets:?}: {err}"
        );
    }
}

/// The run of [`every_step`] kept every 10 steps (the default of the seed arm's scenarios),
/// the energy balance fed at every step by `sink` ([`flexlink::integrate::with_sink`]).
fn every_ten(
    file: &str,
    extra: &str,
    sets: &[&str],
    sink: &mut dyn SampleSink,
) -> build::Simulation {
    let sim = simulation(file, extra, sets, 10);
    let series = with_sink(sink, || sim.run(&mut NoObserver))
        .unwrap()
        .unwrap();
    // the kept samples and the controller's values at them stay paired (every 10th step)
    let kept = series.modal.time.len();
    assert_eq!(
        kept,
        flexlink::run::kept_count(sim.options.steps(), 10),
        "{file} {sets:?}"
    );
    assert_eq!(
        series.control.as_ref().map(|c| c.applied.len()),
        Some(kept),
        "{file} {sets:?}"
    );
    sim
}

/// An [`EnergyAccumulator`] fed every step with the corruption of
/// `closed_loops_without_the_controllers_work_or_corrupted_fail`: the input zeroed
/// (`no_work`), or the velocities scaled by 1.05 from step `from` on.
struct Corrupt<'a> {
    acc: EnergyAccumulator<'a>,
    no_work: bool,
    from: usize,
}

impl SampleSink for Corrupt<'_> {
    fn every_step(&self) -> bool {
        true
    }
    fn keeps_in_memory(&self) -> bool {
        true
    }
    fn sample(&mut self, s: &Sample<'_>, _kept: bool) {
        let input = if self.no_work { 0.0 } else { s.input };
        let dq: Vec<f64> = if s.step >= self.from {
            s.dq.iter().map(|v| v * 1.05).collect()
        } else {
            s.dq.to_vec()
        };
        self.acc.push(s.time, s.q, &dq, input, s.joint_torque);
    }
}

fn accumulator(sim_of: &build::Simulation) -> EnergyAccumulator<'_> {
    EnergyAccumulator::of(
        &sim_of.arm,
        sim_of.options.method,
        sim_of.options.step,
        sim_of.options.steps() + 1,
    )
    .unwrap()
}

/// Closed loops kept every 10 steps get the balance at every step (the same samples as
/// `every = 1`: the stepping does not depend on `output.every`), and pass; `run` and the
/// streamed `run_into` accept them.
#[test]
fn closed_loops_kept_every_ten_steps_pass_the_energy_balance() {
    for (file, extra, sets) in loops() {
        // the accumulator of the run, built from its own simulation (same arm, method, step)
        let (reference, traj) = every_step(file, &extra, &sets);
        let mut acc = accumulator(&reference);
        let sim = every_ten(file, &extra, &sets, &mut acc);
        acc.finish()
            .unwrap_or_else(|e| panic!("{file} {sets:?}: {e}"));
        // the every-step trajectory's margin: the accumulator computes the same numbers
        // (sanity's `accumulator_matches_the_vector_balance`)
        let w = worst(&reference, &traj);
        eprintln!("{file} {sets:?} every = 10: max |r| / tol = {w:.3}");
        assert!(w < 1.0, "{file} {sets:?}: {w}");
        assert_eq!(sim.options.steps(), reference.options.steps());
    }
}

/// The same runs with the controller's work left out or the velocities corrupted by 5 % in
/// the second half fail the every-step balance of an `every = 10` run.
#[test]
fn closed_loops_kept_every_ten_steps_corrupted_fail() {
    for (file, extra, sets) in loops() {
        let (reference, _) = every_step(file, &extra, &sets);
        let half = reference.options.steps() / 2;
        for (no_work, from) in [(true, usize::MAX), (false, half)] {
            let mut c = Corrupt {
                acc: accumulator(&reference),
                no_work,
                from,
            };
            every_ten(file, &extra, &sets, &mut c);
            let err = c.acc.finish().unwrap_err();
            assert!(
                matches!(
                    err,
                    SanityError::Balance { .. } | SanityError::Active { .. }
                ),
                "{file} {sets:?} no_work {no_work}: {err}"
            );
        }
    }
}

/// `run` (in memory) and `run_into` (streamed) of a closed loop kept every 10 steps: the
/// balance runs (no panic pairing the control trace) and passes.
#[test]
fn closed_loop_runs_kept_every_ten_steps_are_checked_and_pass() {
    let tmp = tempfile::tempdir().unwrap();
    let path = scenario_with(tmp.path(), "seed-eb-fractional.toml", PD);
    let sets = vec![
        "simulation.duration=0.5".to_string(),
        "output.every=10".to_string(),
    ];
    let scn = scenario::load(&Source::read(&path).unwrap(), &sets).unwrap();
    let r = flexlink::run::run(&scn, &mut NoObserver).unwrap();
    assert_eq!(
        r.control.as_ref().map(|c| c.rows.len()),
        Some(r.tip.rows.len())
    );
    let out = tmp.path().join("out");
    flexlink::run::run_into(&scn, &mut NoObserver, &out).unwrap();
}
