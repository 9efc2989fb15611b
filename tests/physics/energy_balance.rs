//! The energy balance of `flexlink::sanity` for the linear timoshenko-kv model (issue 15 item
//! 3): `E(t) - E(0) + W_d + W_m - W_in = 0` with `W_m = int q'^T H q' dt` (the dense
//! Kelvin-Voigt and air damping matrix), the same tolerance rule as eb-fractional. Valid runs
//! of every timoshenko-kv method pass; a run whose velocities are corrupted by 5 % in its second
//! half (kinetic energy off by about 10 %, far beyond the 1 % floor) fails.

use flexlink::build;
use flexlink::integrate::{NoObserver, Trajectory};
use flexlink::sanity::{self, SanityError};
use flexlink::scenario::{self, Source};

use crate::common::bin::scenario as shipped;

/// The run of the shipped timoshenko-kv scenario with `sets`, every step kept.
fn every_step(sets: &[&str]) -> (build::Simulation, Trajectory) {
    let mut all = vec!["simulation.duration=0.3".to_string()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let src = Source::read(&shipped("timoshenko-kv-arm.toml")).unwrap();
    let scn = scenario::load(&src, &all).unwrap();
    let mut sim = build::simulation(&scn).unwrap();
    sim.options.every = 1;
    let series = sim.run(&mut NoObserver).unwrap();
    (sim, series.modal)
}

fn check(sim: &build::Simulation, traj: &Trajectory) -> Result<(), SanityError> {
    sanity::check_energy(&sim.arm, traj, sim.options.method, sim.options.step)
}

#[test]
fn valid_timoshenko_runs_pass_the_balance() {
    for sets in [
        &[][..],
        &["simulation.method=\"trapezoidal\""][..],
        &[
            "joint.stiffness=2.0",
            "joint.damping=0.1",
            "joint.order=0.5",
        ][..],
        &["beam.theory=\"euler-bernoulli\"", "beam.air_damping=0.5"][..],
    ] {
        let (sim, traj) = every_step(sets);
        assert!(
            matches!(sim.arm, flexlink::arm::Arm::TimoshenkoKv(_)),
            "{sets:?}"
        );
        check(&sim, &traj).unwrap_or_else(|e| panic!("{sets:?}: {e}"));
        if let flexlink::arm::Arm::TimoshenkoKv(m) = &sim.arm {
            let b = sanity::modal_balance(&sanity::ModalSystem::timoshenko(m), &traj, false);
            let worst = (0..b.time.len())
                .map(|k| b.residual[k].abs() / b.tolerance[k])
                .fold(0.0, f64::max);
            let dissipated = b.residual.len();
            eprintln!(
                "{sets:?}: max |r| / tol = {worst:.3}, scale {:.3e} J over {dissipated} samples",
                b.scale
            );
        }
    }
}

#[test]
fn a_corrupted_timoshenko_run_fails_the_balance() {
    let (sim, mut traj) = every_step(&[]);
    let n = traj.dq.len();
    for dq in &mut traj.dq[n / 2..] {
        dq.iter_mut().for_each(|v| *v *= 1.05);
    }
    let err = check(&sim, &traj).unwrap_err();
    assert!(matches!(err, SanityError::Balance { .. }), "{err}");
}
