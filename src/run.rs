//! One simulation run of a scenario, from the validated [`Scenario`] to a [`RunResult`]. Used
//! by `flexlink simulate` and by every run of `flexlink sweep`; the output files of a result
//! (SPEC.md "Output files") are in [`crate::output::run_files`].

use std::time::Instant;

use crate::beam::RootBoundary;
use crate::integrate::timoshenko_kv::{LinearMethod, LinearOptions};
use crate::integrate::{self, InitialState, Observer, StepOptions};
use crate::metrics::Metrics;
use crate::model::eb_fractional::{EbFractionalModel, FractionalJoint, Pole};
use crate::model::timoshenko_kv::TimoshenkoKvModel;
use crate::modes::{self, ModeSet};
use crate::output::run_files::{self, run_metrics, tables, timoshenko_tables};
use crate::output::{self, Table};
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
/// `1 + (c + d s^alpha) G(s)` found by [`crate::oracle::poles`] (continuation in `alpha` from a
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
        None => crate::oracle::poles(model)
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
/// ([`crate::oracle::characteristic`]). This removes the spurious eigenvalues that a badly
/// scaled `A_r` (extreme joint constants, e.g. `d = 1e12`) can produce. The pole at the origin
/// of a free rigid mode is kept as it is (and dropped if the joint has a spring).
fn refine_poles(model: &EbFractionalModel, poles: Vec<Pole>) -> Vec<Pole> {
    use crate::oracle::characteristic;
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
    let (tip, modal) = run_files::rotating_tables(&rt, scn.hub.boundary);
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
