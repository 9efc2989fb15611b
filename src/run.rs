//! One simulation run of a scenario, from the validated [`Scenario`] to the output files
//! (SPEC.md "Output files"). Used by `flexlink simulate` and by every run of `flexlink sweep`.
//!
//! Nothing is written until the whole run has succeeded; each file is then written atomically.

use std::path::Path;
use std::time::Instant;

use crate::arm::Series;
use crate::build::{self, BuildError};
use crate::integrate::{self, Observer, Trajectory};
use crate::metrics::{self, Metrics};
use crate::model::eb_fractional::{EbFractionalModel, Pole};
use crate::model::timoshenko_kv::TimoshenkoKvModel;
use crate::modes::{self, ModeSet};
use crate::output::{self, Table};
use crate::report;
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
    let tip = tip_table(&series);
    let modal = modal_table(&series.modal);
    let metrics = run_metrics(scn, &tip, poles.as_deref());
    Ok(RunResult {
        scenario: scn.clone(),
        modes: sim.modes,
        poles,
        method: sim.options.method.name(),
        tip,
        modal,
        metrics,
        steps: series.steps(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// `tip.csv` of a run's series: rows `[t, theta, theta', w(L), w(L) - L theta, input, T_j]`
/// in the order of [`TIP_COLUMNS`].
fn tip_table(series: &Series) -> Table {
    let mut tip = Table::new(TIP_COLUMNS);
    let traj = &series.modal;
    for k in 0..traj.time.len() {
        tip.rows.push(vec![
            traj.time[k],
            series.hub_angle[k],
            series.hub_rate[k],
            series.tip_position[k],
            series.tip_deflection[k],
            traj.input[k],
            traj.joint_torque[k],
        ]);
    }
    tip
}

/// `tip.csv` and `modal.csv` of a trajectory: hub angle `theta = sum b_i q_i`, hub rate
/// `sum b_i dq_i`, tip position `w(L) = sum Phi_i(L) q_i`, tip deflection `w(L) - L theta`.
pub fn tables(model: &EbFractionalModel, traj: &Trajectory) -> (Table, Table) {
    series_tables(
        traj,
        model.length,
        |q| model.hub_angle(q),
        |q| model.tip_position(q),
    )
}

/// `tip.csv` and `modal.csv` of a timoshenko-kv trajectory, the same columns:
/// `theta = sum Psi_i(0) q_i`, hub rate `sum Psi_i(0) dq_i`, `w(L) = sum Phi_i(L) q_i`,
/// tip deflection `w(L) - L theta`.
pub fn timoshenko_tables(model: &TimoshenkoKvModel, traj: &Trajectory) -> (Table, Table) {
    series_tables(
        traj,
        model.length,
        |q| model.hub_angle(q),
        |q| model.tip_position(q),
    )
}

/// The column names of `tip.csv` (SPEC.md).
pub const TIP_COLUMNS: [&str; 7] = [
    "time_s",
    "hub_angle_rad",
    "hub_rate_rad_s",
    "tip_position_m",
    "tip_deflection_m",
    "input",
    "joint_torque_nm",
];

/// `modal.csv` with the header `time_s, q0.., dq0..`.
fn modal_table(traj: &Trajectory) -> Table {
    let n = traj.q.first().map_or(0, Vec::len);
    let mut header = vec!["time_s".to_owned()];
    header.extend((0..n).map(|i| format!("q{i}")));
    header.extend((0..n).map(|i| format!("dq{i}")));
    let mut modal = Table::new(header);
    for k in 0..traj.time.len() {
        let mut row = Vec::with_capacity(2 * n + 1);
        row.push(traj.time[k]);
        row.extend_from_slice(&traj.q[k]);
        row.extend_from_slice(&traj.dq[k]);
        modal.rows.push(row);
    }
    modal
}

/// `tip.csv` and `modal.csv` of a linear modal trajectory: hub angle `theta(q)` (linear in `q`,
/// so the hub rate is `theta(dq)`), tip position `w(L) = tip(q)`, tip deflection
/// `w(L) - L theta`.
fn series_tables(
    traj: &Trajectory,
    length: f64,
    theta: impl Fn(&[f64]) -> f64,
    tip_of: impl Fn(&[f64]) -> f64,
) -> (Table, Table) {
    let mut tip = Table::new(TIP_COLUMNS);
    for k in 0..traj.time.len() {
        let (q, dq) = (&traj.q[k], &traj.dq[k]);
        let th = theta(q);
        let w = tip_of(q);
        tip.rows.push(vec![
            traj.time[k],
            th,
            theta(dq),
            w,
            w - length * th,
            traj.input[k],
            traj.joint_torque[k],
        ]);
    }
    (tip, modal_table(traj))
}

/// The metrics of a run from its `tip.csv` table (README "Metrics").
fn run_metrics(scn: &Scenario, tip: &Table, poles: Option<&[Pole]>) -> Metrics {
    let time: Vec<f64> = tip.rows.iter().map(|r| r[0]).collect();
    let hub: Vec<f64> = tip.rows.iter().map(|r| r[1]).collect();
    let defl: Vec<f64> = tip.rows.iter().map(|r| r[4]).collect();
    let dt = scn.simulation.step * scn.output.every as f64;
    Metrics {
        peak_tip_deflection_m: metrics::peak_abs(&defl),
        rms_tip_deflection_m: metrics::rms(&defl),
        settling_time_s: metrics::settling_time(&time, &hub),
        final_hub_angle_rad: hub.last().copied().unwrap_or(0.0),
        dominant_frequency_hz: metrics::dominant_frequency(&defl, dt),
        min_damping_ratio: poles.map_or(f64::NAN, |p| {
            p.iter()
                .filter(|p| p.s.norm() > 1e-9)
                .map(|p| p.damping_ratio())
                .fold(f64::INFINITY, f64::min)
        }),
    }
}

impl RunResult {
    /// `summary.json`.
    pub fn summary(&self) -> serde_json::Value {
        let m = &self.metrics;
        let finite = |x: f64| {
            if x.is_finite() {
                serde_json::json!(x)
            } else {
                serde_json::Value::Null
            }
        };
        serde_json::json!({
            "flexlink_version": env!("CARGO_PKG_VERSION"),
            "scenario": self.scenario.name,
            "model": self.scenario.model.name(),
            "method": self.method,
            "history": self.scenario.simulation.history.name(),
            "step_s": self.scenario.simulation.step,
            "steps": self.steps,
            "wall_time_s": self.wall_s,
            "modal_mass_kg_m2": self.modes.modal_mass,
            "poles_computed": self.poles.is_some(),
            "metrics": {
                "peak_tip_deflection_m": m.peak_tip_deflection_m,
                "rms_tip_deflection_m": m.rms_tip_deflection_m,
                "settling_time_s": m.settling_time_s,
                "final_hub_angle_rad": m.final_hub_angle_rad,
                "dominant_frequency_hz": m.dominant_frequency_hz,
                "min_damping_ratio": finite(m.min_damping_ratio),
            }
        })
    }

    /// Write `tip.svg` (tip position, tip deflection and hub angle over time) and `modes.svg`
    /// (the mode shapes) into `dir`.
    pub fn write_plots(&self, dir: &Path) -> Result<(), RunError> {
        let title = &self.scenario.name;
        let tip = crate::plot::tip_svg(&self.tip, title)
            .map_err(|e| RunError::Unsupported(e.to_string()))?;
        let shapes = report::shape_table(&self.modes, 201);
        let modes = crate::plot::modes_svg(&shapes, title)
            .map_err(|e| RunError::Unsupported(e.to_string()))?;
        output::write_atomic(&dir.join("tip.svg"), |w| w.write_all(tip.as_bytes()))?;
        output::write_atomic(&dir.join("modes.svg"), |w| w.write_all(modes.as_bytes()))?;
        Ok(())
    }

    /// Write every output file into `dir` (created if needed).
    pub fn write(&self, dir: &Path) -> Result<(), RunError> {
        output::create_dir(dir)?;
        self.tip.save(&dir.join("tip.csv"), &[])?;
        self.modal.save(&dir.join("modal.csv"), &[])?;
        report::mode_table(&self.modes).save(&dir.join("modes.csv"), &[0])?;
        let poles = report::pole_table(self.poles.as_deref().unwrap_or(&[]));
        poles.save(&dir.join("poles.csv"), &[0])?;
        let toml = self.scenario.to_toml();
        output::write_atomic(&dir.join("scenario.toml"), |w| w.write_all(toml.as_bytes()))?;
        let summary = serde_json::to_string_pretty(&self.summary()).unwrap_or_default() + "\n";
        output::write_atomic(&dir.join("summary.json"), |w| {
            w.write_all(summary.as_bytes())
        })?;
        Ok(())
    }
}
