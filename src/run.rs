//! One simulation run of a scenario, from the validated [`Scenario`] to a [`RunResult`]. Used
//! by `flexlink simulate` and by every run of `flexlink sweep`; the output files of a result
//! (SPEC.md "Output files") are written by [`crate::output::run_files`].

use std::time::Instant;

use crate::arm::{Arm, Series};
use crate::build::{self, BuildError};
use crate::control::ControlTrace;
use crate::integrate::Trajectory;
use crate::integrate::{self, Observer};
use crate::metrics::Metrics;
use crate::model::Pole;
use crate::modes::{self, ModeSet};
use crate::output::run_files::{control_table, modal_table, run_metrics, series_table};
use crate::output::{self, Table};
use crate::sanity;
use crate::scenario::Scenario;

/// Longest time `simulate` waits for the closed-loop poles after a run: 10 s, 20 times the
/// 0.5 s the pole finder takes for the 40-mode arm at a non-commensurate order. Past it the run
/// is reported without poles (`summary.json`'s `poles_computed: false`).
pub const POLE_BUDGET: std::time::Duration = std::time::Duration::from_secs(10);

/// Largest trajectory stepped with every step kept for the energy balance, bytes (64 MiB: a
/// sweep runs one per core);
/// a larger run keeps only every `output.every`-th step and its balance is not checked (the
/// samples would alias the high modes).
pub const CHECK_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// The samples `0, every, 2 every, ...` and the last of a series stepped with every step
/// kept: exactly the samples the stepper keeps with `output.every = every`
/// ([`crate::integrate`]'s recorder: `n mod every = 0` or the last step).
fn keep_every(s: Series, every: usize) -> Series {
    let n = s.modal.time.len();
    let keep = |k: usize| k.is_multiple_of(every) || k + 1 == n;
    fn pick<T: Clone>(v: &[T], keep: &dyn Fn(usize) -> bool) -> Vec<T> {
        v.iter()
            .enumerate()
            .filter(|(k, _)| keep(*k))
            .map(|(_, x)| x.clone())
            .collect()
    }
    let m = &s.modal;
    Series {
        modal: Trajectory {
            time: pick(&m.time, &keep),
            q: pick(&m.q, &keep),
            dq: pick(&m.dq, &keep),
            input: pick(&m.input, &keep),
            joint_torque: pick(&m.joint_torque, &keep),
            steps: m.steps,
        },
        hub_angle: pick(&s.hub_angle, &keep),
        hub_rate: pick(&s.hub_rate, &keep),
        tip_position: pick(&s.tip_position, &keep),
        tip_deflection: pick(&s.tip_deflection, &keep),
        root_strain: pick(&s.root_strain, &keep),
        tip_acceleration: pick(&s.tip_acceleration, &keep),
        control: s.control.as_ref().map(|c| ControlTrace {
            reference: pick(&c.reference, &keep),
            error: pick(&c.error, &keep),
            command: pick(&c.command, &keep),
            applied: pick(&c.applied, &keep),
        }),
    }
}

/// The poles of `arm` ([`Arm::poles`]) if they are found within `budget`, else `None`. They
/// are computed on a thread of their own; one that overruns is left to finish on its own
/// (the pole finder has no cancellation point) and its answer is dropped.
pub fn poles_within(arm: &Arm, budget: std::time::Duration) -> Option<Vec<Pole>> {
    if !arm.is_lti() {
        return None;
    }
    let arm = arm.clone();
    let (tx, rx) = std::sync::mpsc::channel();
    let spawned = std::thread::Builder::new()
        .name("poles".into())
        .spawn(move || {
            // the receiver may have given up: nothing to do then
            let _ = tx.send(arm.poles());
        });
    match spawned {
        Ok(_) => rx.recv_timeout(budget).ok().flatten(),
        Err(_) => None,
    }
}

/// What can go wrong in a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Mode solver failure.
    #[error(transparent)]
    Modes(#[from] modes::ModeError),
    /// The scenario cannot be turned into a model (model parameters, method).
    #[error(transparent)]
    Build(#[from] BuildError),
    /// Stepper failure (divergence, non-finite state, unsupported method).
    #[error(transparent)]
    Simulation(#[from] integrate::SimulationError),
    /// Writing outputs.
    #[error(transparent)]
    Output(#[from] output::OutputError),
    /// The finished run fails a physical sanity check ([`crate::sanity`]).
    #[error(transparent)]
    Sanity(#[from] crate::sanity::SanityError),
}

/// A finished run: everything the output files hold.
#[derive(Debug)]
pub struct RunResult {
    /// The scenario as run.
    pub scenario: Scenario,
    /// The mode basis.
    pub modes: ModeSet,
    /// Closed-loop poles (where computed).
    pub poles: Option<Vec<Pole>>,
    /// Method actually used.
    pub method: &'static str,
    /// Time series.
    pub tip: Table,
    /// Modal coordinates.
    pub modal: Table,
    /// `control.csv` of a closed-loop run.
    pub control: Option<Table>,
    /// Metrics.
    pub metrics: Metrics,
    /// Time steps taken.
    pub steps: usize,
    /// Wall time of the whole run, s.
    pub wall_s: f64,
}

/// Run a scenario. `observer` sees the stepping (progress). The builder makes the model
/// ([`build::simulation`]); the model interface ([`crate::arm::Arm`]) steps it and gives its
/// poles (`None` where the arm is not LTI: `modes --spin` gives the constant-rate modes of the
/// rotating model).
///
/// Before anything is returned the run is checked ([`crate::sanity`]): every value of the
/// tables and metrics finite, and the energy balance of the model within its tolerance; the
/// poles get at most [`POLE_BUDGET`] ([`poles_within`]).
pub fn run(scn: &Scenario, observer: &mut dyn Observer) -> Result<RunResult, RunError> {
    let started = Instant::now();
    let mut sim = build::simulation(scn)?;
    // the energy balance needs every step (kept samples alias the high modes): step with
    // every = 1 when the whole trajectory fits in CHECK_BYTES, check, then keep every k-th
    let every = sim.options.every;
    let values = (sim.options.steps() as f64 + 1.0) * (2 * sim.arm.coordinates() + 6) as f64;
    // (open loop only: the balance of a closed loop needs the controller's work, not built yet)
    let open_loop = sim.control.is_none();
    let full = open_loop && every > 1 && values * 8.0 <= CHECK_BYTES;
    if full {
        sim.options.every = 1;
    }
    let series = sim.run(observer)?;
    sim.options.every = every;
    if full || (open_loop && every == 1) {
        sanity::check_energy(
            &sim.arm,
            &series.modal,
            sim.options.method,
            scn.simulation.step,
        )?;
    }
    let series = if full {
        keep_every(series, every)
    } else {
        series
    };
    let tip = series_table(&series);
    let modal = modal_table(&series.modal);
    sanity::finite_table(&tip, "tip.csv")?;
    sanity::finite_table(&modal, "modal.csv")?;
    // a closed loop's poles are its own (none where it is sampled or saturates), never the arm's
    let poles = match sim.control {
        Some(_) => sim.closed_loop_poles(),
        None => poles_within(&sim.arm, POLE_BUDGET),
    };
    let mut metrics = run_metrics(scn, &tip, poles.as_deref());
    if let Some(l) = sim
        .control
        .as_ref()
        .and_then(|c| series.loop_metrics(c, sim.reference.value(scn.simulation.duration)))
    {
        metrics = metrics.with_loop(l);
    }
    let finite_metrics = [
        ("peak_tip_deflection_m", metrics.peak_tip_deflection_m),
        ("rms_tip_deflection_m", metrics.rms_tip_deflection_m),
        ("final_hub_angle_rad", metrics.final_hub_angle_rad),
        ("dominant_frequency_hz", metrics.dominant_frequency_hz),
    ];
    if let Some((name, v)) = finite_metrics.iter().find(|(_, v)| !v.is_finite()) {
        return Err(sanity::SanityError::NonFinite {
            what: "summary.json".into(),
            column: (*name).into(),
            row: 1,
            value: *v,
        }
        .into());
    }
    Ok(RunResult {
        scenario: scn.clone(),
        modes: sim.modes,
        poles,
        method: sim.options.method.name(),
        tip,
        modal,
        control: control_table(&series),
        metrics,
        steps: series.steps(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}
