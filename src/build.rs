//! The one Scenario -> physics builder: the only module below [`crate::run`] that reads a
//! [`Scenario`], and the only place that asks which model a scenario names (`model`,
//! `simulation.dynamics`, `hub.boundary`). It solves the mode basis, assembles the [`Arm`]
//! (MODEL.md sections 2 and 3), resolves `simulation.method` into the one [`Method`], and
//! translates `[initial]`, `[simulation]` and `output.every` into the steppers' types. Below it
//! the physics and the steppers see only their own types.
//!
//! A scenario built in code, simulated through the model interface, its tip deflection read:
//! ```
//! use flexlink::arm::Output;
//! use flexlink::integrate::NoObserver;
//! use flexlink::scenario::{load, Source};
//!
//! let scn = load(&Source::builtin(), &["simulation.duration=0.05".into()])?;
//! let sim = flexlink::build::simulation(&scn)?;
//! let series = sim.run(&mut NoObserver)?;
//! let deflection = series.output(Output::TipDeflection);
//! assert_eq!(deflection.len(), series.time().len());
//! let peak = deflection.iter().fold(0.0f64, |a, w| a.max(w.abs()));
//! println!("{}: peak tip deflection {peak:.3e} m ({})", scn.name, sim.options.method.name());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::arm::{Arm, ClosedLoop, Sensors};
use crate::beam::RootBoundary;
use crate::control::Controller;
use crate::input::Input;
use crate::integrate::nonlinear::{self, RotatingInitial, RotatingTrajectory};
use crate::integrate::{InitialState, Method, Observer, SimulationError, StepOptions};
use crate::joint::FractionalJoint;
use crate::model::eb_fractional::EbFractionalModel;
use crate::model::rotating::{RotatingError, RotatingModel, RotatingParameters};
use crate::model::timoshenko_kv::{TimoshenkoKvError, TimoshenkoKvModel};
use crate::modes::{self, ModeError, ModeSet};
use crate::scenario::{Control, ControlLaw, Dynamics, MethodChoice, ModelKind, Scenario};

/// Why a scenario cannot be turned into a model.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The mode solver failed.
    #[error(transparent)]
    Modes(#[from] ModeError),
    /// The linear timoshenko-kv model cannot be assembled.
    #[error(transparent)]
    TimoshenkoKv(#[from] TimoshenkoKvError),
    /// The rotating-frame model cannot be assembled (no `#[source]`: the message already holds
    /// the cause's, which the error chain would repeat).
    #[error("{}", rotating_message(.0))]
    Rotating(RotatingError),
    /// `simulation.method` names a method the scenario's model does not have.
    #[error("{}", method_message(*.method, *.model))]
    Method {
        /// `simulation.method`.
        method: MethodChoice,
        /// The scenario's model.
        model: ModelKind,
    },
    /// The closed loop of a scenario is not a linear time-invariant system (a sampled or
    /// saturating controller, a fractional damper with a derivative gain).
    #[error("{key}: {reason}")]
    NotRepresentable {
        /// The key that makes it so.
        key: &'static str,
        /// Why, and what to change.
        reason: String,
    },
    /// A `[control]` value that does not suit the system it is applied to (found when the
    /// system is built: it needs the poles): a shaper with no oscillatory pole to design on, a
    /// sample rate too slow for the loop. The user's input (exit 2).
    #[error("{key}: {reason}")]
    Design {
        /// The key.
        key: &'static str,
        /// Why, and what to change.
        reason: String,
    },
    /// A linearisation was asked of a model that is not linear time-invariant.
    #[error("{reason}")]
    NotLti {
        /// Why.
        reason: &'static str,
    },
}

impl From<RotatingError> for BuildError {
    fn from(e: RotatingError) -> Self {
        BuildError::Rotating(e)
    }
}

/// The message of a [`RotatingError`] in a run, as the stepper reports it.
fn rotating_message(e: &RotatingError) -> String {
    rotating_error(e.clone()).to_string()
}

fn method_message(method: MethodChoice, model: ModelKind) -> String {
    match model {
        ModelKind::EbFractional => {
            format!("method \"{}\" is for model timoshenko-kv", method.name())
        }
        ModelKind::TimoshenkoKv => format!(
            "simulation.method = \"{}\" is not available for model timoshenko-kv; use \
             \"auto\", \"exact\" (joint.order = 1) or \"trapezoidal\"",
            method.name()
        ),
    }
}

/// A [`RotatingError`] as the [`SimulationError`] of the rotating stepper: a fractional joint
/// damper is [`SimulationError::Unsupported`], the rest [`SimulationError::Invalid`].
fn rotating_error(e: RotatingError) -> SimulationError {
    match e {
        RotatingError::FractionalJoint { .. } => SimulationError::Unsupported {
            method: nonlinear::METHOD,
            reason: e.to_string(),
        },
        RotatingError::Invalid { key, .. } => SimulationError::Invalid {
            key,
            reason: e.to_string(),
        },
        RotatingError::Modes(m) => SimulationError::Invalid {
            key: "modes",
            reason: m.to_string(),
        },
    }
}

/// Everything a run needs, built from a scenario: the mode basis, the model, its input and
/// initial state, and the stepper options.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The mode basis (free-joint modes of the scenario's link).
    pub modes: ModeSet,
    /// The model.
    pub arm: Arm,
    /// The input signal (`[input]`): motor torque or prescribed hub angle.
    pub input: Input,
    /// The initial modal state (`[initial]`).
    pub initial: InitialState,
    /// The stepper and its options (`[simulation]`, `output.every`).
    pub options: StepOptions,
    /// The sensors (`[sensors]`, [`sensors`]).
    pub sensors: Sensors,
    /// The controller (`[control]`, [`controller`]); `None`: open loop, `input` is the motor
    /// torque. With a controller `input` is a disturbance torque added to its output.
    pub control: Option<Controller>,
    /// The hub-angle reference (`[reference]`), rad.
    pub reference: Input,
}

impl Simulation {
    /// Run it.
    ///
    /// # Errors
    /// The stepper's [`SimulationError`].
    pub fn run(&self, observer: &mut dyn Observer) -> Result<crate::arm::Series, SimulationError> {
        let mut series = match &self.control {
            None => self
                .arm
                .simulate(&self.input, &self.initial, &self.options, observer)?,
            Some(ctl) => self.arm.simulate_controlled(
                ctl,
                &self.reference,
                &self.input,
                &self.initial,
                &self.options,
                observer,
            )?,
        };
        series.root_strain = series
            .modal
            .q
            .iter()
            .map(|q| self.sensors.strain(q))
            .collect();
        Ok(series)
    }

    /// The closed-loop poles of a run with a controller: those of the continuous,
    /// unsaturated loop ([`Arm::loop_poles`]); `None` for a sampled or saturating controller
    /// (not LTI: no poles rather than the open loop's), the rotating model, and a loop on a
    /// fractional damper other than a hub PD without kd (the reason: [`Arm::loop_poles`]). Open
    /// loop (no controller): `None` too; the arm's own poles are [`Arm::poles`].
    pub fn closed_loop_poles(&self) -> Option<Vec<crate::model::Pole>> {
        let ctl = self.control.as_ref()?;
        self.arm.loop_poles(ctl).ok()
    }
}

/// The closed loop of a scenario as an LTI system from the hub-angle reference (MODEL.md
/// section 6; `None` without `[control]`): the linear arm of [`linear_arm`] (the linearisation
/// about rest of a nonlinear pinned arm) and the continuous controller of [`controller`]
/// (in volts through [`Controller::with_motor`]), closed by [`Arm::closed_loop`].
///
/// # Errors
/// [`BuildError::NotRepresentable`] naming the key of a loop that is not LTI:
/// `control.sample_rate`, `control.torque_limit`, `motor.voltage_limit`, and `control.law`
/// on an arm that is not an ODE (a fractional damper, which validation refuses with a
/// controller already); else as [`linear_arm`].
pub fn closed_loop(scn: &Scenario, set: &ModeSet) -> Result<Option<ClosedLoop>, BuildError> {
    let Some(c) = &scn.control else {
        return Ok(None);
    };
    let refuse = |key: &'static str, why: &str| {
        Err(BuildError::NotRepresentable {
            key,
            reason: format!(
                "{why}, so the closed loop has no poles, frequency response or state space \
                 (remove {key} for those of the continuous, unsaturated loop)"
            ),
        })
    };
    if let Some(rate) = c.sample_rate {
        return refuse(
            "control.sample_rate",
            &format!("a controller sampled at {rate} Hz (zero-order hold) is not a continuous LTI system"),
        );
    }
    if let Some(limit) = c.torque_limit {
        return refuse(
            "control.torque_limit",
            &format!("a torque limited to {limit} N m saturates, which is not linear"),
        );
    }
    if let Some(v) = scn.motor.and_then(|m| m.voltage_limit) {
        return refuse(
            "motor.voltage_limit",
            &format!("a voltage limited to {v} V saturates, which is not linear"),
        );
    }
    let arm = linear_arm(scn, set)?;
    let sensors = sensors(scn, set);
    let mut ctl = controller(c, set, &sensors, scn.simulation.step);
    if let Some(m) = &scn.motor {
        ctl = ctl.with_motor(m.torque_per_volt(), None);
    }
    match arm.closed_loop(&ctl) {
        Ok(l) => Ok(Some(l)),
        Err(_) if fractional_damper(scn) => Err(BuildError::NotRepresentable {
            key: "control.law",
            reason: format!(
                "joint.order = {}: a loop on the fractional damper has no ODE state space \
                 (statespace --closed-loop exports its commensurate form, alpha = k/m with m <= \
                 16, and --approximate --closed-loop an integer-order approximation)",
                scn.joint.order
            ),
        }),
        Err(why) => refuse(
            "control.law",
            &format!("joint.order = {}: {why}", scn.joint.order),
        ),
    }
}

/// The arm and the continuous, unsaturated controller of a scenario whose loop acts on
/// eb-fractional or timoshenko-kv with a fractional damper (for [`Arm::loop_response`], the
/// loop's `frf`; the nonlinear model by its linearisation about rest, [`linear_arm`]);
/// `None` for any other scenario (then [`closed_loop`] answers).
///
/// # Errors
/// The refusals of [`closed_loop`] for a sampled or saturating loop (naming the key).
pub fn fractional_loop(
    scn: &Scenario,
    set: &ModeSet,
) -> Result<Option<(Arm, Controller)>, BuildError> {
    let (Some(c), true) = (&scn.control, fractional_damper(scn)) else {
        return Ok(None);
    };
    // the nonlinear model's loop answers by its linearisation about rest (the linear
    // timoshenko-kv loop), as its ODE loop does in [`closed_loop`]
    let arm = match linear_arm(scn, set) {
        Ok(arm) => arm,
        Err(BuildError::NotLti { .. }) => return Ok(None),
        Err(e) => return Err(e),
    };
    let limited = scn.motor.is_some_and(|m| m.voltage_limit.is_some());
    if c.sample_rate.is_some() || c.torque_limit.is_some() || limited {
        // the refusal naming the key
        return closed_loop(scn, set).map(|_| None);
    }
    let sensors = sensors(scn, set);
    let mut ctl = controller(c, set, &sensors, scn.simulation.step);
    if let Some(m) = &scn.motor {
        ctl = ctl.with_motor(m.torque_per_volt(), None);
        ctl.hub_damping = m.back_emf_damping();
    }
    Ok(Some((arm, ctl)))
}

/// The closed-loop poles of a scenario whose continuous, unsaturated controller acts on
/// eb-fractional or linear timoshenko-kv with a fractional damper ([`Arm::loop_poles`]: a hub
/// PD without kd is the arm with `c + kp`); `None` for any other scenario (then [`closed_loop`] answers).
///
/// # Errors
/// [`BuildError::NotRepresentable`] on `control.law` with [`Arm::loop_poles`]'s reason where
/// they are not computed; the refusals of [`closed_loop`] for a sampled or saturating loop.
pub fn fractional_loop_poles(
    scn: &Scenario,
    set: &ModeSet,
) -> Result<Option<Vec<crate::model::Pole>>, BuildError> {
    let Some((arm, ctl)) = fractional_loop(scn, set)? else {
        return Ok(None);
    };
    arm.loop_poles(&ctl)
        .map(Some)
        .map_err(|reason| BuildError::NotRepresentable {
            key: "control.law",
            reason,
        })
}

/// The mode basis of a scenario: the free-joint modes (`c = 0`) of its link, `modes.count`
/// flexible modes (MODEL.md section 1).
///
/// # Errors
/// The mode solver's [`ModeError`].
pub fn mode_set(scn: &Scenario) -> Result<ModeSet, ModeError> {
    modes::solve_exact(&scn.link(), scn.modes.count, 0.0)
}

/// The whole run of a scenario: modes, model, method, options, initial state.
///
/// # Errors
/// [`BuildError`] if the modes, the model or the method do not fit.
pub fn simulation(scn: &Scenario) -> Result<Simulation, BuildError> {
    let set = mode_set(scn)?;
    let arm = arm(scn, &set)?;
    let options = step_options(scn, method(scn, &arm)?);
    let sensors = sensors(scn, &set);
    let mut control = scn
        .control
        .as_ref()
        .map(|c| controller(c, &set, &sensors, scn.simulation.step));
    let mut input = scn.input.signal.clone();
    if let Some(m) = &scn.motor {
        let g = m.torque_per_volt();
        input = volts_to_torque(&input, g);
        control = control.map(|c| {
            let mut c = c.with_motor(g, m.voltage_limit);
            if fractional_damper(scn) {
                c.hub_damping = m.back_emf_damping();
            }
            c
        });
    }
    check_loop_resolution(scn, &set, &arm, &options, &sensors, control.as_ref())?;
    // a loop on the nonlinear pinned arm is checked and shaped on its linearisation about rest
    let linearised = match (&arm, &control) {
        (Arm::Rotating(_), Some(_)) if scn.hub.boundary == RootBoundary::Pinned => {
            Some(linear_arm(scn, &set)?)
        }
        _ => None,
    };
    let design = linearised.as_ref().unwrap_or(&arm);
    if let (Some(ctl), Some(rate)) = (&control, scn.control.as_ref().and_then(|c| c.sample_rate)) {
        check_sample_rate(design, ctl, rate)?;
    }
    let mut reference = scn.reference.signal.clone();
    if let Some(sh) = &scn.shaper {
        let (omega, zeta) = match sh.frequency_hz {
            Some(f) => (2.0 * std::f64::consts::PI * f, sh.damping),
            None => shaper_mode(design, control.as_ref())?,
        };
        if sh.kind == crate::input::Shaper::Ei && crate::input::ei_design(zeta).is_none() {
            return Err(BuildError::Design {
                key: "control.shaper",
                reason: format!(
                    "the EI shaper exists for a design damping ratio up to {}; the design pole has \
                     {zeta:.4}: use zv or zvd, or give control.shaper_frequency",
                    crate::input::EI_MAX_DAMPING
                ),
            });
        }
        // the reference of a closed loop, else the open-loop input
        match control {
            Some(_) => reference = sh.kind.shape(&reference, omega, zeta),
            None => input = sh.kind.shape(&input, omega, zeta),
        }
    }
    Ok(Simulation {
        modes: set,
        arm,
        input,
        initial: initial_state(scn),
        options,
        sensors,
        control,
        reference,
    })
}

/// The loop's fastest pole against the step (issue 15, [`crate::control::check_loop_resolution`]):
/// a continuous law's gains and the motor's back-EMF ([`crate::control::loop_terms`]) within
/// [`crate::control::STEPPER_RESOLVED`] of `1/h` where a stepper carries the loop (a fractional
/// damper, the rotating model, a saturated loop held at the step rate), within
/// [`crate::control::PROPAGATOR_RESOLVED`] where the exact propagator of the linear loop (or of
/// the open-loop ODE) does. A sampled law is checked by [`check_sample_rate`] (its back-EMF here).
///
/// # Errors
/// [`BuildError::Design`] on the key of the largest gain.
pub fn check_loop_resolution(
    scn: &Scenario,
    set: &ModeSet,
    arm: &Arm,
    options: &StepOptions,
    sensors: &Sensors,
    control: Option<&Controller>,
) -> Result<(), BuildError> {
    use crate::control::{self, PROPAGATOR_RESOLVED, STEPPER_RESOLVED};
    let ode = !fractional_damper(scn) && !matches!(arm, Arm::Rotating(_));
    let plant_exact = ode && (control.is_some() || options.method == Method::Exact);
    let (law, exact) = match (&scn.control, control) {
        (Some(c), Some(ctl)) if c.sample_rate.is_none() => {
            (Some(&c.law), plant_exact && ctl.limit.is_none())
        }
        _ => (None, plant_exact),
    };
    if law.is_none() && scn.motor.is_none() {
        return Ok(());
    }
    let hub: Vec<f64> = set.modes.iter().map(|m| m.root_rotation()).collect();
    let length = set.link.length;
    let tip: Vec<f64> = set.modes.iter().map(|m| m.shape.eval(length).phi).collect();
    let terms = control::loop_terms(
        law,
        &hub,
        &tip,
        length,
        &sensors.strain_gain,
        set.modal_mass,
        scn.motor.as_ref(),
    );
    let (bound, stepper) = if exact {
        (
            PROPAGATOR_RESOLVED,
            "the exact propagator of the linear loop".to_string(),
        )
    } else if ode && law.is_some() {
        (
            STEPPER_RESOLVED,
            "the hold at the step rate of the saturated loop".to_string(),
        )
    } else {
        (
            STEPPER_RESOLVED,
            format!("the {} stepper", options.method.name()),
        )
    };
    control::check_loop_resolution(&terms, options.step, bound, &stepper)
        .map_err(|(key, reason)| BuildError::Design { key, reason })
}

/// The rule for `control.sample_rate` (Nyquist-Shannon): a sampled controller must sample at
/// least twice the natural frequency `|s| / (2 pi)` of the slowest non-zero pole of the
/// continuous, unsaturated loop it discretises, or it cannot even observe the dynamics it is
/// meant to control (the zero-order hold alone adds a lag of half a period, 90 degrees at
/// that frequency). A loop whose poles are not computed (not an ODE) is not checked here.
///
/// # Errors
/// [`BuildError::Design`] on `control.sample_rate`.
pub fn check_sample_rate(arm: &Arm, controller: &Controller, rate: f64) -> Result<(), BuildError> {
    let mut lti = controller.clone();
    lti.sample_steps = None;
    lti.limit = None;
    let Ok(poles) = arm.loop_poles(&lti) else {
        return Ok(());
    };
    let slowest = poles
        .iter()
        .map(|p| p.s.norm())
        .filter(|w| *w > 0.0)
        .fold(f64::INFINITY, f64::min);
    let f = slowest / (2.0 * std::f64::consts::PI);
    if slowest.is_finite() && rate < 2.0 * f {
        return Err(BuildError::Design {
            key: "control.sample_rate",
            reason: format!(
                "{rate} Hz is slower than twice the slowest pole of the continuous loop \
                 ({f:.6} Hz, |s| = {slowest:.6} rad/s): sample at {:.6} Hz or more",
                2.0 * f
            ),
        });
    }
    Ok(())
}

/// Largest damping ratio of a "lightly damped" pole a shaper is designed on: `1/sqrt(2)`,
/// the damping below which a second-order mode has a resonant peak.
pub const LIGHTLY_DAMPED: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The design mode `(omega_n, zeta)` of `control.shaper` without `shaper_frequency`: the
/// lowest (smallest `|s|`) pole with `Im s > 0` and damping ratio below [`LIGHTLY_DAMPED`] of
/// the system the shaper drives: the closed loop of `controller` (continuous and unsaturated:
/// sampling and saturation left out of the design) or, open loop, the arm ([`Arm::poles`]).
///
/// # Errors
/// [`BuildError::Design`] on `control.shaper` when there is no such pole, or no poles (a nonlinear arm).
pub fn shaper_mode(arm: &Arm, controller: Option<&Controller>) -> Result<(f64, f64), BuildError> {
    let poles = match controller {
        Some(c) => {
            let mut lti = c.clone();
            lti.sample_steps = None;
            lti.limit = None;
            arm.loop_poles(&lti).ok()
        }
        None => arm.poles(),
    };
    let none = |why: &str| BuildError::Design {
        key: "control.shaper",
        reason: format!(
            "{why}; give control.shaper_frequency (and shaper_damping), or remove control.shaper"
        ),
    };
    let poles = poles
        .ok_or_else(|| none("the driven system has no linear poles to design the shaper on"))?;
    poles
        .iter()
        .filter(|p| p.s.im > 0.0 && p.damping_ratio() < LIGHTLY_DAMPED)
        .min_by(|a, b| a.s.norm().total_cmp(&b.s.norm()))
        .map(|p| (p.s.norm(), p.damping_ratio()))
        .ok_or_else(|| {
            none(&format!(
                "the driven system has no oscillatory pole with damping ratio below {LIGHTLY_DAMPED:.3} \
                 (nothing to shape)"
            ))
        })
}

/// The controller of `[control]` on the mode basis `set` (MODEL.md section 6,
/// [`crate::control`]): PD / PID as the state feedback `K = [kp b + k_w (Phi(L) - L b) +
/// k_s g, kd b]`, `k_r = kp` with `b_i = Psi_i(0)`, `Phi_i(L)` and the strain gains `g` of
/// `sensors`; state feedback as given. The sample period in plant steps is
/// `round(1 / (sample_rate h))` (validation checked it is whole).
pub fn controller(c: &Control, set: &ModeSet, sensors: &Sensors, step: f64) -> Controller {
    let hub: Vec<f64> = set.modes.iter().map(|m| m.root_rotation()).collect();
    let sample_steps = c
        .sample_rate
        .map(|rate| ((1.0 / (rate * step)).round() as usize).max(1));
    match &c.law {
        ControlLaw::Pid {
            kp,
            ki,
            kd,
            tip_gain,
            strain_gain,
        } => {
            let tip: Vec<f64> = set
                .modes
                .iter()
                .map(|m| m.shape.eval(set.link.length).phi)
                .collect();
            Controller::pid(
                [*kp, *ki, *kd, *tip_gain, *strain_gain],
                &hub,
                &tip,
                set.link.length,
                &sensors.strain_gain,
                sample_steps,
                c.torque_limit,
            )
        }
        ControlLaw::StateFeedback {
            gains,
            reference_gain,
            ..
        } => Controller {
            state_gain: gains.clone(),
            reference_gain: *reference_gain,
            integral_gain: 0.0,
            hub,
            sample_steps,
            limit: c.torque_limit,
            command_unit: 1.0,
            motor: false,
            hub_damping: 0.0,
        },
    }
}

/// An input in volts as the hub torque of the motor, `tau = g V`, `g = eta K_g k_t / R_m`
/// (MODEL.md section 6; the back-EMF is the damper of [`joint`]). The hub-angle input of a
/// clamped hub has no motor (validation refuses one).
pub fn volts_to_torque(input: &Input, g: f64) -> Input {
    let mut out = input.clone();
    match &mut out {
        Input::None | Input::SpinUp { .. } => {}
        Input::Step { amplitude, .. }
        | Input::Pulse { amplitude, .. }
        | Input::BangBang { amplitude, .. }
        | Input::Sine { amplitude, .. } => *amplitude *= g,
        Input::Table { values, .. } => values.iter_mut().for_each(|v| *v *= g),
        Input::Shaped { base, .. } => **base = volts_to_torque(base, g),
    }
    out
}

/// The sensors of a scenario on its mode basis `set` (MODEL.md section 6): the strain gain
/// `g_i = (h/2) Psi_i'(x_s)` of each modal coordinate, `x_s = sensors.strain_gauge`, `h` the
/// thickness in the bending plane ([`crate::scenario::Geometry::bending_thickness`]). The mode
/// basis has one mode per modal coordinate of every model (the rigid mode, `Psi' = 0`, first
/// for a pinned hub; the rotating model's `q = [eta, delta..]` reads the same shapes).
pub fn sensors(scn: &Scenario, set: &ModeSet) -> Sensors {
    let half = 0.5 * scn.beam.geometry.bending_thickness();
    let x = scn.sensors.strain_gauge;
    Sensors {
        strain_gain: set
            .modes
            .iter()
            .map(|m| half * m.shape.eval(x).dpsi)
            .collect(),
    }
}

/// The model a scenario simulates, on the mode basis `set` ([`mode_set`]):
/// eb-fractional; timoshenko-kv with linear dynamics and a pinned hub; the rotating-frame model
/// for nonlinear dynamics or a clamped hub.
///
/// # Errors
/// [`BuildError::TimoshenkoKv`] or [`BuildError::Rotating`] if the model cannot be assembled.
pub fn arm(scn: &Scenario, set: &ModeSet) -> Result<Arm, BuildError> {
    Ok(match scn.model {
        ModelKind::EbFractional => Arm::EbFractional(eb_model(scn, set)),
        ModelKind::TimoshenkoKv if rotating(scn) => {
            Arm::Rotating(RotatingModel::new(set, &rotating_parameters(scn))?)
        }
        ModelKind::TimoshenkoKv => Arm::TimoshenkoKv(timoshenko_model(scn, set)?),
    })
}

/// The linear time-invariant model of a scenario, for poles, frequency response and state
/// space: the arm itself where it is LTI; for nonlinear dynamics with a pinned hub its
/// linearisation about rest, the linear timoshenko-kv model.
///
/// # Errors
/// [`BuildError::NotLti`] for a clamped hub (its angle is prescribed: no closed loop), else as
/// [`arm`].
pub fn linear_arm(scn: &Scenario, set: &ModeSet) -> Result<Arm, BuildError> {
    match scn.model {
        ModelKind::EbFractional => Ok(Arm::EbFractional(eb_model(scn, set))),
        ModelKind::TimoshenkoKv if scn.hub.boundary == RootBoundary::Clamped => {
            // the message of the linear model this asks for
            Err(BuildError::NotLti {
                reason: "the linear torque-driven timoshenko-kv model needs the free-joint modes \
                         of a pinned hub (rigid mode first)",
            })
        }
        ModelKind::TimoshenkoKv => Ok(Arm::TimoshenkoKv(timoshenko_model(scn, set)?)),
    }
}

/// Whether a timoshenko-kv scenario runs on the rotating-frame model.
fn rotating(scn: &Scenario) -> bool {
    scn.simulation.dynamics == Dynamics::Nonlinear || scn.hub.boundary == RootBoundary::Clamped
}

/// The stepper `simulation.method` resolves to for `arm`: `auto` is `trapezoidal` for
/// eb-fractional (`exact`, the step-free response, on request: [`crate::exact`]), `exact` (`alpha = 1`) or `trapezoidal` for linear timoshenko-kv; the
/// rotating-frame model always takes the implicit midpoint rule.
///
/// # Errors
/// [`BuildError::Method`] for a method of another model.
pub fn method(scn: &Scenario, arm: &Arm) -> Result<Method, BuildError> {
    let choice = scn.simulation.method;
    let refused = Err(BuildError::Method {
        method: choice,
        model: scn.model,
    });
    match arm {
        Arm::EbFractional(_) => match choice {
            MethodChoice::Auto | MethodChoice::Trapezoidal => Ok(Method::Trapezoidal),
            MethodChoice::Gl => Ok(Method::Gl),
            MethodChoice::GlStateSpace => Ok(Method::GlStateSpace),
            MethodChoice::Exact => Ok(Method::Exact),
        },
        Arm::TimoshenkoKv(m) => match choice {
            MethodChoice::Auto if m.joint.is_viscous() => Ok(Method::Exact),
            MethodChoice::Auto | MethodChoice::Trapezoidal => Ok(Method::Trapezoidal),
            MethodChoice::Exact => Ok(Method::Exact),
            MethodChoice::Gl | MethodChoice::GlStateSpace => refused,
        },
        Arm::Rotating(_) => Ok(Method::ImplicitMidpoint),
    }
}

/// The stepper options of a scenario (`simulation.step`, `duration`, `history`,
/// `output.every`) with the resolved `method`.
pub fn step_options(scn: &Scenario, method: Method) -> StepOptions {
    StepOptions {
        step: scn.simulation.step,
        duration: scn.simulation.duration,
        method,
        history: scn.simulation.history,
        every: scn.output.every,
    }
}

/// The joint element of a scenario (`[joint]`), with a motor's back-EMF as a viscous damper
/// in parallel, `eta K_g^2 k_t k_m / R_m` (MODEL.md section 6; validation refuses a motor on a
/// fractional damper, so the two dampers add with `alpha = 1`, or the joint had none).
pub fn joint(scn: &Scenario) -> FractionalJoint {
    if fractional_damper(scn) {
        // the back-EMF goes to the loop's `Controller::hub_damping` ([`simulation`])
        return FractionalJoint {
            stiffness: scn.joint.stiffness,
            damping: scn.joint.damping,
            order: scn.joint.order,
        };
    }
    let emf = scn.motor.map_or(0.0, |m| m.back_emf_damping());
    FractionalJoint {
        stiffness: scn.joint.stiffness,
        damping: scn.joint.damping + emf,
        order: if emf > 0.0 { 1.0 } else { scn.joint.order },
    }
}

/// Whether the scenario's joint has a fractional damper (`joint.order < 1`, `joint.damping >
/// 0`), with which a motor's back-EMF cannot be folded into the joint (validation allows the
/// pair in a closed loop of eb-fractional only, whose stepper adds the back-EMF).
fn fractional_damper(scn: &Scenario) -> bool {
    scn.joint.order != 1.0 && scn.joint.damping != 0.0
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
        joint: joint(scn),
        derivative: scn.simulation.derivative,
    }
}

/// The linear timoshenko-kv model of a scenario and its free-joint mode set (MODEL.md
/// section 3): `omega_i`, `Psi_i(0)`, `Phi_i(L)`, `J`, the damping matrix
/// `H = K_D I ∫Psi'Psi' + c_a ∫Phi Phi` and the joint.
///
/// # Errors
/// [`TimoshenkoKvError::NotFreeJointModes`] for a clamped hub (the linear torque-driven model is
/// pinned), [`TimoshenkoKvError::Invalid`] for parameters out of range.
pub fn timoshenko_model(
    scn: &Scenario,
    set: &ModeSet,
) -> Result<TimoshenkoKvModel, TimoshenkoKvError> {
    TimoshenkoKvModel::new(
        set,
        scn.beam.kelvin_voigt,
        scn.beam.air_damping,
        joint(scn),
        scn.simulation.derivative,
    )
}

/// The parameters of the rotating-frame model of a scenario besides the modes (`[beam]`
/// damping, `[joint]`, `[simulation]` stiffening and dynamics).
pub fn rotating_parameters(scn: &Scenario) -> RotatingParameters {
    RotatingParameters {
        kelvin_voigt: scn.beam.kelvin_voigt,
        air_damping: scn.beam.air_damping,
        joint_stiffness: scn.joint.stiffness,
        joint_damping: joint(scn).damping,
        joint_order: joint(scn).order,
        derivative: scn.simulation.derivative,
        geometric_stiffening: scn.simulation.geometric_stiffening,
        nonlinear: scn.simulation.dynamics == Dynamics::Nonlinear,
    }
}

/// Initial modal state of a scenario: `q = initial.modal_amplitudes` (or 0), with
/// `initial.hub_angle` added to the rigid coordinate `q_0` of a pinned hub
/// (`Phi_0'(0) = 1`), `dq` likewise.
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

/// Run a `timoshenko-kv` scenario on the rotating-frame model (nonlinear pinned hub, or a
/// clamped hub with any `simulation.dynamics`) on the mode basis `set`, returning the
/// rotating model's own series, verified ([`RotatingTrajectory::verify`]: energy balance,
/// divergence). A fractional joint damper on a clamped hub is refused as
/// [`SimulationError::Unsupported`], other model errors as [`SimulationError::Invalid`].
///
/// # Errors
/// As described, and the stepper's errors.
pub fn simulate_scenario(
    scn: &Scenario,
    set: &ModeSet,
    observer: &mut dyn Observer,
) -> Result<RotatingTrajectory, SimulationError> {
    let model = RotatingModel::new(set, &rotating_parameters(scn)).map_err(rotating_error)?;
    let init = RotatingInitial::from_modal(model.root, &initial_state(scn), model.mode_count());
    let opts = step_options(scn, Method::ImplicitMidpoint);
    let rt = match model.root {
        RootBoundary::Pinned => {
            nonlinear::simulate_pinned_nonlinear(&model, &scn.input.signal, &init, opts, observer)
        }
        RootBoundary::Clamped => {
            nonlinear::simulate_clamped(&model, &scn.input.signal, &init, opts, observer)
        }
    }?;
    rt.verify(&model, opts.step)?;
    Ok(rt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::{InputKind, Output};
    use crate::integrate::NoObserver;
    use crate::scenario::{load, Source};

    fn scenario(file: &str, sets: &[&str]) -> Scenario {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(file);
        let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
        load(&Source::read(&path).unwrap(), &sets).unwrap()
    }

    /// Every model is reached through the one interface: the builder picks the arm, the
    /// method and the options; the arm says what it takes and whether it is LTI.
    #[test]
    fn the_builder_picks_the_arm_method_and_input() {
        let cases = [
            ("seed-eb-fractional.toml", vec![], "trapezoidal", true),
            ("timoshenko-kv-arm.toml", vec![], "exact", true),
            (
                "timoshenko-kv-arm.toml",
                vec!["simulation.dynamics=\"nonlinear\""],
                "implicit-midpoint",
                false,
            ),
            ("spin-up.toml", vec![], "implicit-midpoint", false),
        ];
        for (file, sets, method, lti) in cases {
            let scn = scenario(file, &sets);
            let sim = simulation(&scn).unwrap();
            assert_eq!(sim.options.method.name(), method, "{file} {sets:?}");
            assert_eq!(sim.arm.is_lti(), lti, "{file} {sets:?}");
            assert_eq!(sim.arm.poles().is_some(), lti, "{file} {sets:?}");
            assert_eq!(sim.arm.frf().is_some(), lti, "{file} {sets:?}");
            assert_eq!(sim.options.steps(), scn.simulation.steps());
            // the linearisation of a pinned nonlinear arm is the linear timoshenko-kv model
            let linear = linear_arm(&scn, &sim.modes);
            assert_eq!(
                linear.is_ok(),
                scn.hub.boundary == RootBoundary::Pinned,
                "{file} {sets:?}"
            );
        }
        let clamped = simulation(&scenario("spin-up.toml", &[])).unwrap();
        assert_eq!(clamped.arm.input_kind(), InputKind::HubAngle);
    }

    /// The interface gives the numbers of the stepper it wraps, and the outputs it derives
    /// are those of the model: `theta = b . q`, `w(L) - L theta`.
    #[test]
    fn the_arm_simulates_as_its_stepper() {
        let scn = scenario(
            "seed-eb-fractional.toml",
            &["simulation.duration=0.05", "output.every=5"],
        );
        let sim = simulation(&scn).unwrap();
        let series = sim.run(&mut NoObserver).unwrap();
        let Arm::EbFractional(model) = &sim.arm else {
            panic!("eb-fractional scenario")
        };
        let traj = crate::integrate::simulate(
            model,
            &sim.input,
            &sim.initial,
            &sim.options,
            &mut NoObserver,
        )
        .unwrap();
        assert_eq!(series.modal, traj);
        for (k, q) in traj.q.iter().enumerate() {
            let th = model.hub_angle(q);
            assert_eq!(series.output(Output::HubAngle)[k], th);
            assert_eq!(
                series.output(Output::TipDeflection)[k],
                model.tip_position(q) - model.length * th
            );
        }
        // a method of another model (validation refuses it; built by hand) is a typed error
        let mut scn = scn;
        scn.simulation.method = MethodChoice::Exact;
        assert_eq!(simulation(&scn).unwrap().options.method.name(), "exact");
        let mut tk = scenario("timoshenko-kv-arm.toml", &[]);
        tk.simulation.method = MethodChoice::Gl;
        assert!(matches!(simulation(&tk), Err(BuildError::Method { .. })));
    }
}
