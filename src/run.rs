//! One simulation run of a scenario, from the validated [`Scenario`] to the output files
//! (SPEC.md "Output files"). Used by `flexlink simulate` and by every run of `flexlink sweep`.
//!
//! Nothing is written until the whole run has succeeded; each file is then written atomically.

use std::path::Path;
use std::time::Instant;

use crate::beam::RootBoundary;
use crate::integrate::timoshenko_kv::{LinearMethod, LinearOptions};
use crate::integrate::{self, InitialState, Observer, StepOptions, Trajectory};
use crate::metrics::{self, Metrics};
use crate::model::eb_fractional::{EbFractionalModel, FractionalJoint, Pole};
use crate::model::timoshenko_kv::TimoshenkoKvModel;
use crate::modes::{self, ModeSet};
use crate::output::{self, Table};
use crate::report;
use crate::scenario::{Dynamics, MethodChoice, ModelKind, Scenario};

/// Largest commensurate state for which poles are computed: `2 m (n + 1)` states.
pub const MAX_POLE_STATES: usize = 1600;

/// What can go wrong in a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Mode solver failure.
    #[error(transparent)]
    Modes(#[from] modes::ModeError),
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

/// The eb-fractional modal model of a scenario and its mode set (MODEL.md section 2):
/// `omega_i`, `xi_i`, `b_i = Phi_i'(0)`, `Phi_i(L)`, `J`, and the joint.
pub fn eb_model(scn: &Scenario, set: &ModeSet) -> EbFractionalModel {
    EbFractionalModel {
        omega: set.modes.iter().map(|m| m.omega).collect(),
        damping_ratio: scn.damping_ratios(),
        root_slope: set.modes.iter().map(|m| m.root_rotation()).collect(),
        tip_displacement: set
            .modes
            .iter()
            .map(|m| m.shape.eval(set.link.length).phi)
            .collect(),
        modal_mass: set.modal_mass,
        length: set.link.length,
        joint: FractionalJoint {
            stiffness: scn.joint.stiffness,
            damping: scn.joint.damping,
            order: scn.joint.order,
        },
        derivative: scn.simulation.derivative,
    }
}

/// Closed-loop poles of an eb-fractional model: for a commensurate order (`alpha = k/m`,
/// `m <= 100`, state not larger than [`MAX_POLE_STATES`]) the eigenvalues of `A_r` mapped by
/// `s = mu^m` (MODEL.md section 2); otherwise the principal-sheet zeros of
/// `1 + (c + d s^alpha) G(s)` found by [`crate::poles::poles`] (continuation in `alpha` from a
/// nearby commensurate order, with the argument principle checking the count). `None` where
/// neither applies (e.g. a free joint `c = 0` with a rigid mode for the continuation).
pub fn eb_poles(model: &EbFractionalModel) -> Option<Vec<Pole>> {
    if model.joint.damping == 0.0 && model.joint.order != 1.0 {
        // without the damper the order does not matter: the arm is an ODE (alpha = 1)
        let mut ode = model.clone();
        ode.joint.order = 1.0;
        return eb_poles(&ode);
    }
    let commensurate = model
        .commensurate_order(100)
        .filter(|(_, m)| 2 * *m as usize * model.mode_count() <= MAX_POLE_STATES)
        .and_then(|_| model.commensurate_state_space(100));
    let poles = match commensurate {
        Some(ss) => ss.poles()?,
        None => crate::poles::poles(model)
            .ok()
            .map(|v| v.into_iter().map(|s| Pole { s }).collect())?,
    };
    if model.joint.stiffness == 0.0 && model.joint.damping == 0.0 {
        // no joint element: the poles are the modes' own, exact eigenvalues (and the
        // characteristic function is identically 1)
        return Some(poles);
    }
    let found = poles.len();
    let refined = refine_poles(model, poles);
    // a pole that is not a zero of the characteristic function means the eigenvalues of a
    // badly scaled A_r are not to be trusted: report none rather than a partial list
    (refined.len() == found).then_some(refined)
}

/// Polish each pole by Newton's method on the characteristic function
/// `phi(s) = 1 + (c + d s^alpha) G_theta(s)` (derivative by a central difference), and drop
/// what is not a zero of it: `|phi| > 1e-6` of its rounding scale
/// ([`crate::poles::characteristic`]). This removes the spurious eigenvalues that a badly
/// scaled `A_r` (extreme joint constants, e.g. `d = 1e12`) can produce. The pole at the origin
/// of a free rigid mode is kept as it is (and dropped if the joint has a spring).
fn refine_poles(model: &EbFractionalModel, poles: Vec<Pole>) -> Vec<Pole> {
    use crate::poles::characteristic;
    poles
        .into_iter()
        .filter_map(|p| {
            if p.s.norm() == 0.0 {
                // only a free rigid mode (no joint spring) has a pole at the origin
                return (model.joint.stiffness == 0.0).then_some(p);
            }
            let mut s = p.s;
            for _ in 0..8 {
                let (f, _) = characteristic(model, s);
                let h = 1e-7 * s.norm();
                let df =
                    (characteristic(model, s + h).0 - characteristic(model, s - h).0) / (2.0 * h);
                if df.norm().is_nan() || df.norm() == 0.0 {
                    break;
                }
                let step = f / df;
                if !(step.re.is_finite() && step.im.is_finite()) {
                    break;
                }
                s -= step;
                if step.norm() <= 1e-15 * s.norm() {
                    break;
                }
            }
            let (f, scale) = characteristic(model, s);
            let on_sheet = s.arg().abs() < std::f64::consts::PI;
            (f.norm() <= 1e-6 * scale && on_sheet && s.im >= -1e-9 * s.norm()).then_some(Pole {
                s: if s.im.abs() <= 1e-12 * s.norm() {
                    num_complex::Complex64::new(s.re, 0.0)
                } else {
                    s
                },
            })
        })
        .collect()
}

/// Report the poles at the origin once: a free rigid mode is a double pole at `s = 0`, which
/// the eigenvalue solvers return as several (near-)zero values.
pub fn merge_origin(poles: Vec<Pole>) -> Vec<Pole> {
    let mut seen = false;
    poles
        .into_iter()
        .filter(|p| {
            let zero = p.s.norm() == 0.0;
            let keep = !(zero && seen);
            seen |= zero;
            keep
        })
        .collect()
}

/// Initial modal state of a scenario: `q = initial.modal_amplitudes` (or 0), with
/// `initial.hub_angle` added to the rigid coordinate `q_0` (`Phi_0'(0) = 1`), `dq` likewise.
pub fn initial_state(scn: &Scenario) -> InitialState {
    let n = scn.coordinates();
    let mut q = if scn.initial.modal_amplitudes.is_empty() {
        vec![0.0; n]
    } else {
        scn.initial.modal_amplitudes.clone()
    };
    if scn.hub.boundary == RootBoundary::Pinned {
        q[0] += scn.initial.hub_angle;
    }
    let dq = if scn.initial.modal_velocities.is_empty() {
        vec![0.0; n]
    } else {
        scn.initial.modal_velocities.clone()
    };
    InitialState { q, dq }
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

/// Run a scenario. `observer` sees the stepping (progress).
pub fn run(scn: &Scenario, observer: &mut dyn Observer) -> Result<RunResult, RunError> {
    let started = Instant::now();
    if scn.model == ModelKind::TimoshenkoKv {
        return run_timoshenko_kv(scn, observer, started);
    }
    let link = scn.link();
    let set = modes::solve_exact(&link, scn.modes.count, 0.0)?;
    let model = eb_model(scn, &set);
    let (method, name) = match scn.simulation.method {
        MethodChoice::Auto | MethodChoice::Trapezoidal => {
            (integrate::Method::Trapezoidal, "trapezoidal")
        }
        MethodChoice::Gl => (integrate::Method::Gl, "gl"),
        MethodChoice::GlStateSpace => (integrate::Method::GlStateSpace, "gl-state-space"),
        MethodChoice::Exact => {
            return Err(RunError::Unsupported(
                "method \"exact\" is for model timoshenko-kv".into(),
            ))
        }
    };
    let opts = StepOptions {
        step: scn.simulation.step,
        duration: scn.simulation.duration,
        method,
        history: scn.simulation.history,
        every: scn.output.every,
    };
    let traj = integrate::simulate(
        &model,
        &scn.input.signal,
        &initial_state(scn),
        &opts,
        observer,
    )?;
    let poles = eb_poles(&model);
    let (tip, modal) = tables(&model, &traj);
    let metrics = run_metrics(scn, &tip, poles.as_deref());
    Ok(RunResult {
        scenario: scn.clone(),
        modes: set,
        poles,
        method: name,
        tip,
        modal,
        metrics,
        steps: traj.steps,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The linear timoshenko-kv model of a scenario and its free-joint mode set (MODEL.md
/// section 3): `omega_i`, `Psi_i(0)`, `Phi_i(L)`, `J`, the damping matrix
/// `H = K_D I ∫Psi'Psi' + c_a ∫Phi Phi` and the joint.
///
/// # Errors
/// [`RunError::Unsupported`] for a clamped hub (the linear torque-driven model is pinned).
pub fn timoshenko_model(scn: &Scenario, set: &ModeSet) -> Result<TimoshenkoKvModel, RunError> {
    TimoshenkoKvModel::new(
        set,
        scn.beam.kelvin_voigt,
        scn.beam.air_damping,
        FractionalJoint {
            stiffness: scn.joint.stiffness,
            damping: scn.joint.damping,
            order: scn.joint.order,
        },
        scn.simulation.derivative,
    )
    .map_err(|e| RunError::Unsupported(e.to_string()))
}

/// The timoshenko-kv branch of [`run`]: linear dynamics, pinned hub (MODEL.md section 3).
fn run_timoshenko_kv(
    scn: &Scenario,
    observer: &mut dyn Observer,
    started: Instant,
) -> Result<RunResult, RunError> {
    if scn.simulation.dynamics == Dynamics::Nonlinear || scn.hub.boundary == RootBoundary::Clamped {
        return run_rotating(scn, observer, started);
    }
    let link = scn.link();
    let set = modes::solve_exact(&link, scn.modes.count, 0.0)?;
    let model = timoshenko_model(scn, &set)?;
    let method = match scn.simulation.method {
        MethodChoice::Auto => LinearMethod::auto(scn.joint.order),
        MethodChoice::Exact => LinearMethod::Exact,
        MethodChoice::Trapezoidal => LinearMethod::Trapezoidal,
        MethodChoice::Gl | MethodChoice::GlStateSpace => {
            return Err(RunError::Unsupported(format!(
                "simulation.method = \"{}\" is not available for model timoshenko-kv; use \
                 \"auto\", \"exact\" (joint.order = 1) or \"trapezoidal\"",
                scn.simulation.method.name()
            )))
        }
    };
    let opts = LinearOptions {
        step: scn.simulation.step,
        duration: scn.simulation.duration,
        method,
        history: scn.simulation.history,
        every: scn.output.every,
    };
    let traj = integrate::timoshenko_kv::simulate(
        &model,
        &scn.input.signal,
        &initial_state(scn),
        &opts,
        observer,
    )?;
    let poles = model.poles(100, MAX_POLE_STATES).map(merge_origin);
    let (tip, modal) = timoshenko_tables(&model, &traj);
    let metrics = run_metrics(scn, &tip, poles.as_deref());
    Ok(RunResult {
        scenario: scn.clone(),
        modes: set,
        poles,
        method: method.name(),
        tip,
        modal,
        metrics,
        steps: traj.steps,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The rotating-frame branch of [`run`] (MODEL.md section 3): nonlinear dynamics with a pinned
/// hub, or a clamped hub whose angle the input prescribes (linear or nonlinear), integrated by
/// [`crate::integrate::nonlinear::simulate_scenario`] (implicit midpoint). For a clamped hub
/// `input` is the prescribed hub angle and `joint_torque_nm` the motor torque the motion needs;
/// `modal.csv` holds `q = [eta, delta_1..]` (pinned) or `delta` (clamped). No poles: the
/// system is not linear time-invariant (`modes --spin` gives the constant-rate modes).
fn run_rotating(
    scn: &Scenario,
    observer: &mut dyn Observer,
    started: Instant,
) -> Result<RunResult, RunError> {
    let link = scn.link();
    let set = modes::solve_exact(&link, scn.modes.count, 0.0)?;
    let rt = integrate::nonlinear::simulate_scenario(scn, &set, observer)?;
    let clamped = scn.hub.boundary == RootBoundary::Clamped;
    let mut tip = Table::new(TIP_COLUMNS);
    for k in 0..rt.time.len() {
        let torque = if clamped {
            rt.motor_torque[k]
        } else {
            rt.joint_torque[k]
        };
        tip.rows.push(vec![
            rt.time[k],
            rt.hub_angle[k],
            rt.hub_rate[k],
            rt.tip_position[k],
            rt.tip_deflection[k],
            rt.input[k],
            torque,
        ]);
    }
    let modal = modal_table(&rt.to_trajectory(scn.hub.boundary));
    let metrics = run_metrics(scn, &tip, None);
    Ok(RunResult {
        scenario: scn.clone(),
        modes: set,
        poles: None,
        method: "implicit-midpoint",
        tip,
        modal,
        metrics,
        steps: rt.steps,
        wall_s: started.elapsed().as_secs_f64(),
    })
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
