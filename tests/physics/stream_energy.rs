//! The energy balance fed at every step (`flexlink::sanity::EnergyAccumulator`, issue 15 item 3
//! without the every-step copy): its decision, and the sample and numbers it reports, are
//! those of the vector balance `sanity::check_modal` over the whole trajectory (the same sums in
//! the same order), for valid runs and for runs corrupted so that they fail the balance or the
//! damper's passivity.

use flexlink::arm::Arm;
use flexlink::build;
use flexlink::integrate::{NoObserver, Trajectory};
use flexlink::sanity::{self, ModalSystem};
use flexlink::scenario::{self, Source};

use crate::common::bin::{scenario as shipped, seed};

fn every_step(file: &std::path::Path, sets: &[&str]) -> (build::Simulation, Trajectory) {
    let src = Source::read(file).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scn = scenario::load(&src, &sets).unwrap();
    let mut sim = build::simulation(&scn).unwrap();
    sim.options.every = 1;
    let series = sim.run(&mut NoObserver).unwrap();
    (sim, series.modal)
}

/// The vector balance's decision ([`sanity::check_modal`]) for the run's model.
fn vector(sim: &build::Simulation, traj: &Trajectory) -> Result<(), sanity::SanityError> {
    let first_order = matches!(
        sim.options.method,
        flexlink::integrate::Method::Gl | flexlink::integrate::Method::GlStateSpace
    );
    let (m, derivative, first_order) = match &sim.arm {
        Arm::EbFractional(m) => (ModalSystem::eb(m), m.derivative, first_order),
        Arm::TimoshenkoKv(m) => (ModalSystem::timoshenko(m), m.derivative, false),
        Arm::Rotating(_) => unreachable!(),
    };
    sanity::check_modal(&m, traj, derivative, sim.options.step, first_order).map(|_| ())
}

fn accumulated(sim: &build::Simulation, traj: &Trajectory) -> Result<(), sanity::SanityError> {
    sanity::check_energy(&sim.arm, traj, sim.options.method, sim.options.step)
}

#[test]
fn the_accumulated_balance_decides_as_the_vector_balance() {
    let seed = seed();
    let timo = shipped("timoshenko-kv-arm.toml");
    let cases: [(&std::path::Path, &[&str]); 6] = [
        (&seed, &["simulation.duration=0.2", "initial.hub_angle=0.1"]),
        (&seed, &["simulation.duration=0.3"]),
        (
            &seed,
            &["simulation.duration=0.3", "simulation.method=\"gl\""],
        ),
        // an odd number of samples (the last odd sample takes its even neighbour only)
        (&seed, &["simulation.duration=0.3001"]),
        (
            &seed,
            &[
                "simulation.duration=0.2",
                "initial.hub_angle=0.1",
                "simulation.derivative=\"riemann-liouville\"",
            ],
        ),
        (&timo, &["simulation.duration=0.2"]),
    ];
    for (file, sets) in cases {
        let (sim, traj) = every_step(file, sets);
        assert_eq!(accumulated(&sim, &traj), vector(&sim, &traj), "{sets:?}");
        assert!(accumulated(&sim, &traj).is_ok(), "{sets:?}");
        // velocities 30 % off in the second half (kinetic energy 69 % off): the balance fails at the same sample
        let mut bad = traj.clone();
        let n = bad.dq.len();
        for dq in &mut bad.dq[n / 2..] {
            dq.iter_mut().for_each(|v| *v *= 1.3);
        }
        let (a, v) = (accumulated(&sim, &bad), vector(&sim, &bad));
        // (Riemann-Liouville from theta(0) != 0 is not checked: its damper power is singular)
        let unchecked = sets.iter().any(|s| s.contains("riemann"));
        assert!(
            a.is_err() || unchecked,
            "{sets:?}: the corruption must fail"
        );
        assert_eq!(a, v, "{sets:?}");
        // the joint torque shifted so that the damper produces energy
        let mut active = traj.clone();
        for (k, tj) in active.joint_torque.iter_mut().enumerate().skip(n / 3) {
            *tj += 0.5 * (k as f64 * 1e-3).sin();
        }
        assert_eq!(
            accumulated(&sim, &active),
            vector(&sim, &active),
            "{sets:?}"
        );
    }
}
