//! One simulation run of a scenario, from the validated [`Scenario`] to a [`RunResult`]. Used
//! by `flexlink simulate` and by every run of `flexlink sweep`; the output files of a result
//! (SPEC.md "Output files") are written by [`crate::output::run_files`].

use std::time::Instant;

use crate::build::{self, BuildError};
use crate::integrate::{self, Observer};
use crate::metrics::Metrics;
use crate::model::Pole;
use crate::modes::{self, ModeSet};
use crate::output::run_files::{control_table, modal_table, run_metrics, series_table};
use crate::output::{self, Table};
use crate::scenario::Scenario;

// Their old homes, kept for the callers of the output layer (the model half moved to the
// builder and the model interface).
pub use crate::arm::{eb_poles, merge_origin, MAX_POLE_STATES};
pub use crate::build::{eb_model, initial_state, timoshenko_model};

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
    /// The scenario asks for something this model cannot do yet.
    #[error("{0}")]
    Unsupported(String),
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
pub fn run(scn: &Scenario, observer: &mut dyn Observer) -> Result<RunResult, RunError> {
    let started = Instant::now();
    let sim = build::simulation(scn)?;
    let series = sim.run(observer)?;
    let poles = sim.arm.poles();
    let tip = series_table(&series);
    let modal = modal_table(&series.modal);
    let metrics = run_metrics(scn, &tip, poles.as_deref());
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
