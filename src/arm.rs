//! The model interface: one enum, [`Arm`], through which every model is simulated, observed and
//! linearised (MODEL.md sections 2 and 3). Built from a scenario only by [`crate::build`].
//!
//! **Why an enum and not a trait.** The set of models is closed and small (eb-fractional,
//! timoshenko-kv linear, the rotating-frame model for the nonlinear pinned and the clamped hub),
//! they differ in what they can do (only the linear ones have poles, a transfer function and a
//! state space; the clamped one takes a prescribed hub angle instead of a motor torque), and the
//! callers need the answers as values (`Option`, typed errors), not as dynamic dispatch. An enum
//! makes every capability one `match` in this file, exhaustive by the compiler: adding a model
//! is a new variant here and one arm in [`crate::build::arm`]; every method that does not apply
//! returns `None`. A trait would spread each capability over the model files, need boxing and
//! object safety for `simulate` with its observer, and hide which models lack a linearisation.
//!
//! Input ([`InputKind`]): the motor torque, or the prescribed hub angle of a clamped hub.
//! State: the modal coordinates `q, q'` in the layout of the linear models (rigid coordinate
//! first for a pinned hub; [`InitialState`] at the start, [`Series::modal`] along the run); the
//! fractional models also carry the history of `theta`, internal to their steppers. Outputs per
//! kept sample ([`Series`], [`Output`]): hub angle, hub rate, tip position, tip deflection, joint
//! torque (SPEC.md `tip.csv`); the sensor outputs of MODEL.md section 6 are the next variants of
//! [`Output`]. Linearisation where LTI: [`Arm::poles`], [`Arm::frf`] / [`Arm::transfer`],
//! [`Arm::state_space`] (`None` for the rotating model; [`crate::build::linear_arm`] gives the
//! linearisation about rest of a nonlinear pinned arm).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::beam::RootBoundary;
use crate::control::metrics::{LoopAccumulator, LoopMetrics, LoopSample};
use crate::control::{ControlTrace, Controller};
use crate::input::Input;
use crate::integrate::closed_loop::{self, Plant};
use crate::integrate::nonlinear::{self, RotatingInitial, RotatingTrajectory};
use crate::integrate::{self, InitialState, Observer, SimulationError, StepOptions, Trajectory};
use crate::joint::FractionalJoint;
use crate::model::commensurate::CommensurateStateSpace;
use crate::model::eb_fractional::EbFractionalModel;
use crate::model::pole::Pole;
use crate::model::rotating::RotatingModel;
use crate::model::timoshenko_kv::{LinearStateSpace, TimoshenkoKvModel};
use crate::poles::PoleError;

/// Largest commensurate state for which poles are computed: `2 m (n + 1)` states.
pub const MAX_POLE_STATES: usize = 1600;

/// Largest denominator `m` of `alpha = k/m` for which poles come from the eigenvalues of the
/// commensurate `A_r`.
pub const MAX_POLE_DENOMINATOR: u32 = 100;

/// One model of the arm, assembled (module docs).
#[derive(Clone, Debug)]
pub enum Arm {
    /// Model `eb-fractional` (MODEL.md section 2): linear, torque-driven, pinned hub.
    EbFractional(EbFractionalModel),
    /// Model `timoshenko-kv`, linear dynamics, pinned hub (MODEL.md section 3).
    TimoshenkoKv(TimoshenkoKvModel),
    /// Model `timoshenko-kv` in the rotating frame (MODEL.md section 3): the nonlinear pinned
    /// hub (torque-driven), or a clamped hub whose angle the input prescribes (linear or
    /// nonlinear rotating-frame terms). Not linear time-invariant.
    Rotating(RotatingModel),
}

/// What the input signal of a run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// The motor torque `tau(t)`, N m.
    MotorTorque,
    /// The prescribed hub angle `theta(t)`, rad (clamped hub).
    HubAngle,
}

/// An output of the arm, one value per kept sample, with the sensor outputs of MODEL.md
/// section 6 (root strain, tip acceleration).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// Hub angle `theta`, rad.
    HubAngle,
    /// Hub rate `theta'`, rad/s.
    HubRate,
    /// Tip position `w(L)`, m.
    TipPosition,
    /// Tip deflection `w(L) - L theta`, m.
    TipDeflection,
    /// Joint torque `T_j` (torque-driven), or the motor torque a prescribed hub angle needs, N m.
    JointTorque,
    /// Surface bending strain at the gauge, `eps = (h/2) sum_i q_i Psi_i'(x_s)` (MODEL.md
    /// section 6; `Psi' = Phi''` for EB and Rayleigh links), 1 ([`Sensors`]).
    RootStrain,
    /// Transverse tip acceleration in the inertial frame, `d^2 w(L)/dt^2`, m/s^2, from the
    /// model's equations of motion at the sample ([`Arm::simulate`]).
    TipAcceleration,
    /// Inertial Cartesian tip coordinate along the hub's zero-angle axis, m ([`tip_xy`]).
    TipX,
    /// Inertial Cartesian tip coordinate normal to it, m ([`tip_xy`]).
    TipY,
}

pub use crate::model::rotating::tip_xy;

/// The sensors of a run: the strain gauge's gain on each modal coordinate,
/// `g_i = (h/2) Psi_i'(x_s)` (MODEL.md section 6), so that `eps = g . q`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sensors {
    /// `g_i`, one per modal coordinate (rigid mode first where there is one, `g_0 = 0`).
    pub strain_gain: Vec<f64>,
}

impl Sensors {
    /// `eps = g . q`.
    pub fn strain(&self, q: &[f64]) -> f64 {
        self.strain_gain.iter().zip(q).map(|(g, q)| g * q).sum()
    }
}

pub use crate::integrate::SampleOutputs;

impl SampleOutputs {
    /// `theta = theta(q)`, hub rate `theta(q')`, `w(L) = tip(q)`, deflection `w(L) - L theta`,
    /// [`tip_xy`], and `w(L)'' = tip(q'')` with `q'' = accel(q, q', T_j)` ([`Series::linear`]).
    fn linear(
        q: &[f64],
        dq: &[f64],
        joint_torque: f64,
        length: f64,
        theta: impl Fn(&[f64]) -> f64,
        tip: impl Fn(&[f64]) -> f64,
        accel: impl Fn(&[f64], &[f64], f64) -> Vec<f64>,
    ) -> Self {
        let th = theta(q);
        let w = tip(q);
        let (tip_x, tip_y) = tip_xy(length, th, w - length * th);
        SampleOutputs {
            hub_angle: th,
            hub_rate: theta(dq),
            tip_position: w,
            tip_deflection: w - length * th,
            tip_x,
            tip_y,
            tip_acceleration: tip(&accel(q, dq, joint_torque)),
        }
    }
}

/// The kept samples of a run: the outputs by name and the modal coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Modal coordinates in the layout of the linear models (`q = [eta, delta..]` for the
    /// rotating pinned hub, `delta` for a clamped one), the input and [`Output::JointTorque`]
    /// at each kept sample; `steps` the number of steps taken.
    pub modal: Trajectory,
    /// [`Output::HubAngle`].
    pub hub_angle: Vec<f64>,
    /// [`Output::HubRate`].
    pub hub_rate: Vec<f64>,
    /// [`Output::TipPosition`].
    pub tip_position: Vec<f64>,
    /// [`Output::TipDeflection`].
    pub tip_deflection: Vec<f64>,
    /// [`Output::RootStrain`].
    pub root_strain: Vec<f64>,
    /// [`Output::TipAcceleration`].
    pub tip_acceleration: Vec<f64>,
    /// [`Output::TipX`].
    pub tip_x: Vec<f64>,
    /// [`Output::TipY`].
    pub tip_y: Vec<f64>,
    /// The controller's trace of a closed-loop run ([`Arm::simulate_controlled`]).
    pub control: Option<ControlTrace>,
}

impl Series {
    /// Sample times, s.
    pub fn time(&self) -> &[f64] {
        &self.modal.time
    }

    /// The input at each sample (motor torque or prescribed hub angle, [`Arm::input_kind`]).
    pub fn input(&self) -> &[f64] {
        &self.modal.input
    }

    /// One output at each sample.
    pub fn output(&self, which: Output) -> &[f64] {
        match which {
            Output::HubAngle => &self.hub_angle,
            Output::HubRate => &self.hub_rate,
            Output::TipPosition => &self.tip_position,
            Output::TipDeflection => &self.tip_deflection,
            Output::JointTorque => &self.modal.joint_torque,
            Output::RootStrain => &self.root_strain,
            Output::TipAcceleration => &self.tip_acceleration,
            Output::TipX => &self.tip_x,
            Output::TipY => &self.tip_y,
        }
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.modal.steps
    }

    /// The outputs of a linear modal trajectory: `theta = theta(q)` (linear in `q`, so the hub
    /// rate is `theta(dq)`), `w(L) = tip(q)`, tip deflection `w(L) - L theta`.
    /// The tip acceleration is `w(L)'' = tip(q'')` with `q''` from `accel(q, q', T_j)`, the
    /// model's modal equations at the sample.
    fn linear(
        traj: Trajectory,
        length: f64,
        theta: impl Fn(&[f64]) -> f64,
        tip: impl Fn(&[f64]) -> f64,
        accel: impl Fn(&[f64], &[f64], f64) -> Vec<f64>,
    ) -> Self {
        let k = traj.time.len();
        let mut s = Series {
            hub_angle: Vec::with_capacity(k),
            hub_rate: Vec::with_capacity(k),
            tip_position: Vec::with_capacity(k),
            tip_deflection: Vec::with_capacity(k),
            tip_acceleration: Vec::with_capacity(k),
            tip_x: Vec::with_capacity(k),
            tip_y: Vec::with_capacity(k),
            ..Series::default()
        };
        for ((q, dq), tj) in traj.q.iter().zip(&traj.dq).zip(&traj.joint_torque) {
            let o = SampleOutputs::linear(q, dq, *tj, length, &theta, &tip, &accel);
            s.hub_angle.push(o.hub_angle);
            s.hub_rate.push(o.hub_rate);
            s.tip_position.push(o.tip_position);
            s.tip_deflection.push(o.tip_deflection);
            s.tip_x.push(o.tip_x);
            s.tip_y.push(o.tip_y);
            s.tip_acceleration.push(o.tip_acceleration);
        }
        s.modal = traj;
        s
    }

    /// The outputs of a rotating-model run; for a clamped hub the joint-torque output is the
    /// motor torque the prescribed motion needs.
    fn rotating(rt: RotatingTrajectory, root: RootBoundary, length: f64) -> Self {
        let (tip_x, tip_y) = rt
            .frame_angle
            .iter()
            .zip(&rt.frame_tip_deflection)
            .map(|(eta, w)| tip_xy(length, *eta, *w))
            .unzip();
        let mut modal = rt.to_trajectory(root);
        if root == RootBoundary::Clamped {
            modal.joint_torque = rt.motor_torque;
        }
        Series {
            modal,
            hub_angle: rt.hub_angle,
            hub_rate: rt.hub_rate,
            tip_position: rt.tip_position,
            tip_deflection: rt.tip_deflection,
            root_strain: Vec::new(),
            tip_acceleration: rt.tip_acceleration,
            tip_x,
            tip_y,
            control: None,
        }
    }
}

impl Series {
    /// The closed-loop metrics of a run with `controller` whose reference ends at
    /// `final_reference` rad ([`LoopAccumulator`], one push per kept sample); `None` for an
    /// open-loop series.
    pub fn loop_metrics(
        &self,
        controller: &Controller,
        final_reference: f64,
    ) -> Option<LoopMetrics> {
        let trace = self.control.as_ref()?;
        let motor = controller.motor.then_some(controller.command_unit);
        let mut acc = LoopAccumulator::new(final_reference, controller.limit, motor);
        for k in 0..trace.applied.len() {
            acc.push(LoopSample {
                time: self.modal.time[k],
                hub_angle: self.hub_angle[k],
                tip_deflection: self.tip_deflection[k],
                command_nm: trace.command[k] / controller.command_unit,
                applied_nm: trace.applied[k],
            });
        }
        Some(acc.finish())
    }
}

/// The frequency response of a linear arm, prepared once ([`Arm::frf`]).
#[derive(Clone, Debug)]
pub enum Frf<'a> {
    /// eb-fractional: the modal closed loop [`EbFractionalModel::closed_loop`].
    Modal(&'a EbFractionalModel),
    /// timoshenko-kv: `C (s I - A)^-1 B` of the state space the simulator steps (with the
    /// fractional damper's feedback for `alpha < 1`), [`LinearStateSpace::frequency_response`].
    StateSpace(Box<LinearStateSpace>),
}

impl Frf<'_> {
    /// `[theta, w(L), w(L) - L theta]` over the motor torque at `s`.
    pub fn eval(&self, s: Complex64) -> [Complex64; 3] {
        match self {
            Frf::Modal(m) => {
                let (th, tip) = m.closed_loop(s);
                [th, tip, tip - th * m.length]
            }
            Frf::StateSpace(ss) => ss.frequency_response(s),
        }
    }
}

/// The state space of a linear arm, for export (`flexlink statespace`).
#[derive(Clone, Debug)]
pub enum StateSpace {
    /// `dx/dt = A x + B tau` (timoshenko-kv; a fractional damper as a feedback).
    Ode(LinearStateSpace),
    /// `D^{1/m} x = A_r x + b tau` of the joint order `alpha = k/m` (eb-fractional).
    Commensurate {
        /// `alpha`.
        order: f64,
        /// The matrices.
        ss: CommensurateStateSpace,
    },
}

impl Arm {
    /// Whether the input is a motor torque or a prescribed hub angle.
    pub fn input_kind(&self) -> InputKind {
        match self {
            Arm::Rotating(m) if m.root == RootBoundary::Clamped => InputKind::HubAngle,
            _ => InputKind::MotorTorque,
        }
    }

    /// Whether the arm is linear time-invariant (has poles, a transfer function and a state
    /// space).
    pub fn is_lti(&self) -> bool {
        !matches!(self, Arm::Rotating(_))
    }

    /// The joint element.
    pub fn joint(&self) -> FractionalJoint {
        match self {
            Arm::EbFractional(m) => m.joint,
            Arm::TimoshenkoKv(m) => m.joint,
            Arm::Rotating(m) => m.joint(),
        }
    }

    /// Number of modal coordinates (rigid mode included where there is one).
    pub fn coordinates(&self) -> usize {
        match self {
            Arm::EbFractional(m) => m.mode_count(),
            Arm::TimoshenkoKv(m) => m.mode_count(),
            Arm::Rotating(m) => m.mode_count() + usize::from(m.root == RootBoundary::Pinned),
        }
    }

    /// The state at rest, `q = q' = 0`.
    pub fn at_rest(&self) -> InitialState {
        InitialState::at_rest(self.coordinates())
    }

    /// The outputs at one sample `q, q', T_j` of a linear arm (`None` for the rotating model,
    /// whose outputs come from its own state).
    pub fn sample_outputs(
        &self,
        q: &[f64],
        dq: &[f64],
        joint_torque: f64,
    ) -> Option<SampleOutputs> {
        Some(match self {
            Arm::EbFractional(m) => SampleOutputs::linear(
                q,
                dq,
                joint_torque,
                m.length,
                |q| m.hub_angle(q),
                |q| m.tip_position(q),
                |q, dq, tj| m.acceleration(q, dq, tj),
            ),
            Arm::TimoshenkoKv(m) => SampleOutputs::linear(
                q,
                dq,
                joint_torque,
                m.length,
                |q| m.hub_angle(q),
                |q| m.tip_position(q),
                |q, dq, tj| m.acceleration(q, dq, tj),
            ),
            Arm::Rotating(_) => return None,
        })
    }

    /// Whether an open-loop run of the arm from `initial` with `method` hands every sample to
    /// the recorder's sink as it is stepped ([`crate::integrate::with_sink`]), so its outputs
    /// can be streamed: the linear arms, except eb-fractional's step-free `exact` (evaluated at
    /// the output times; it hands each to the sink itself, so [`crate::run::streams`] takes it
    /// first) and its Riemann-Liouville run from `theta(0) != 0` (a Caputo run corrected by
    /// superposition: the streaming sink corrects its samples, [`crate::run::streams`]); and
    /// the rotating model (its outputs from
    /// its own state, [`crate::integrate::nonlinear`]'s recorder).
    pub fn streams(&self, initial: &InitialState, method: integrate::Method) -> bool {
        match self {
            Arm::EbFractional(m) => {
                let j = m.joint;
                let superposed = m.derivative == crate::joint::Derivative::RiemannLiouville
                    && j.order < 1.0
                    && j.damping != 0.0
                    && m.hub_angle(&initial.q) != 0.0;
                method != integrate::Method::Exact && !superposed
            }
            Arm::TimoshenkoKv(_) => true,
            // its own recorder hands every kept sample over with its outputs
            Arm::Rotating(_) => true,
        }
    }

    /// Simulate from `initial` (modal coordinates in the layout of the linear models, hub
    /// angle included in `q_0` for a pinned hub) under `input` ([`Self::input_kind`]) with the
    /// stepper of `opts.method`.
    ///
    /// # Errors
    /// The stepper's [`SimulationError`] (a method the model does not have, invalid options,
    /// divergence).
    pub fn simulate(
        &self,
        input: &Input,
        initial: &InitialState,
        opts: &StepOptions,
        observer: &mut dyn Observer,
    ) -> Result<Series, SimulationError> {
        match self {
            Arm::EbFractional(m) => {
                let traj = integrate::simulate(m, input, initial, opts, observer)?;
                Ok(Series::linear(
                    traj,
                    m.length,
                    |q| m.hub_angle(q),
                    |q| m.tip_position(q),
                    |q, dq, tj| m.acceleration(q, dq, tj),
                ))
            }
            Arm::TimoshenkoKv(m) => {
                let traj = integrate::timoshenko_kv::simulate(m, input, initial, opts, observer)?;
                Ok(Series::linear(
                    traj,
                    m.length,
                    |q| m.hub_angle(q),
                    |q| m.tip_position(q),
                    |q, dq, tj| m.acceleration(q, dq, tj),
                ))
            }
            Arm::Rotating(m) => {
                let init = RotatingInitial::from_modal(m.root, initial, m.mode_count());
                let rt = match m.root {
                    RootBoundary::Pinned => {
                        nonlinear::simulate_pinned_nonlinear(m, input, &init, opts, observer)?
                    }
                    RootBoundary::Clamped => {
                        nonlinear::simulate_clamped(m, input, &init, opts, observer)?
                    }
                };
                rt.verify(m, opts.step)?;
                Ok(Series::rotating(rt, m.root, m.length))
            }
        }
    }

    /// Simulate the closed loop of the arm and `controller` ([`crate::integrate::closed_loop`]):
    /// the hub-angle `reference`, the disturbance torque `disturbance` (`[input]`). Where the
    /// arm is an ODE (a viscous joint, `alpha = 1`, or no damper: timoshenko-kv linear and
    /// eb-fractional) the loop is stepped exactly whatever `opts.method` (the closed loop has
    /// one exact propagator); eb-fractional with a fractional damper closes the loop inside
    /// its `trapezoidal` or `gl` stepper
    /// ([`crate::integrate::eb_fractional::simulate_controlled`]), timoshenko-kv linear with a
    /// fractional damper inside its `trapezoidal` stepper
    /// ([`crate::integrate::timoshenko_kv::simulate_controlled`]).
    /// The rotating model with a pinned hub (nonlinear dynamics, a viscous joint or a
    /// fractional damper) closes it inside its implicit midpoint step
    /// ([`nonlinear::simulate_pinned_controlled`]).
    ///
    /// # Errors
    /// [`SimulationError::Unsupported`] for the rotating model with a clamped hub,
    /// eb-fractional's `gl-state-space` and `exact` with a fractional damper, and
    /// timoshenko-kv's `exact` with one; the stepper's errors.
    pub fn simulate_controlled(
        &self,
        controller: &Controller,
        reference: &Input,
        disturbance: &Input,
        initial: &InitialState,
        opts: &StepOptions,
        observer: &mut dyn Observer,
    ) -> Result<Series, SimulationError> {
        let fractional = |j: &FractionalJoint| j.order != 1.0 && j.damping != 0.0;
        let (mut series, trace) = match self {
            Arm::EbFractional(m) if fractional(&m.joint) => {
                // a fractional damper: the loop closes inside the fractional stepper
                let (traj, trace) = integrate::eb_fractional::simulate_controlled(
                    m,
                    controller,
                    reference,
                    disturbance,
                    initial,
                    opts,
                    observer,
                )?;
                (self.linear_series(traj), trace)
            }
            Arm::TimoshenkoKv(m) if fractional(&m.joint) => {
                // a fractional damper: the loop closes inside the trapezoidal stepper
                let (traj, trace) = integrate::timoshenko_kv::simulate_controlled(
                    m,
                    controller,
                    reference,
                    disturbance,
                    initial,
                    opts,
                    observer,
                )?;
                (self.linear_series(traj), trace)
            }
            Arm::Rotating(m) if m.root == RootBoundary::Pinned => {
                // nonlinear dynamics (a viscous joint or a fractional damper): the loop closes
                // inside the implicit midpoint step
                let init = RotatingInitial::from_modal(m.root, initial, m.mode_count());
                let (rt, trace) = nonlinear::simulate_pinned_controlled(
                    m,
                    controller,
                    reference,
                    disturbance,
                    &init,
                    opts,
                    observer,
                )?;
                rt.verify(m, opts.step)?;
                (Series::rotating(rt, m.root, m.length), trace)
            }
            _ => {
                let (a, b, joint, sigma) =
                    self.ode_plant()
                        .map_err(|why| SimulationError::Unsupported {
                            method: opts.method.name(),
                            reason: format!(
                                "a controller in the loop ([control]) is available for the \
                                 linear models with a viscous joint (joint.order = 1, or \
                                 joint.damping = 0) so far; {why}"
                            ),
                        })?;
                let plant = Plant {
                    a: &a,
                    b: &b,
                    joint,
                    sigma: &sigma,
                };
                let (traj, trace) = closed_loop::simulate(
                    plant,
                    controller,
                    reference,
                    disturbance,
                    initial,
                    opts,
                    observer,
                )?;
                (self.linear_series(traj), trace)
            }
        };
        series.control = Some(trace);
        Ok(series)
    }

    /// The kept samples of a linear model's run as a [`Series`] ([`Series::linear`] with the
    /// model's hub angle, tip position and accelerations). Only for the linear models: the
    /// rotating model's runs are [`Series::rotating`] (its closed loop never reaches here,
    /// [`Arm::ode_plant`] refuses it first).
    fn linear_series(&self, traj: Trajectory) -> Series {
        match self {
            Arm::TimoshenkoKv(m) => Series::linear(
                traj,
                m.length,
                |q| m.hub_angle(q),
                |q| m.tip_position(q),
                |q, dq, tj| m.acceleration(q, dq, tj),
            ),
            Arm::EbFractional(m) => Series::linear(
                traj,
                m.length,
                |q| m.hub_angle(q),
                |q| m.tip_position(q),
                |q, dq, tj| m.acceleration(q, dq, tj),
            ),
            Arm::Rotating(_) => unreachable!("the rotating model's series is Series::rotating"),
        }
    }

    /// The arm as the ODE plant of a closed loop: `dx/dt = A x + B tau` on `x = [q, q']` with a
    /// viscous joint folded into `A` (timoshenko-kv linear; eb-fractional with `alpha = 1` or
    /// no damper), the joint with `alpha = 1`, and the balancing scale of `q`.
    ///
    /// # Errors
    /// Why the arm is not such an ODE (a fractional damper, the rotating model).
    #[allow(clippy::type_complexity)]
    fn ode_plant(
        &self,
    ) -> Result<(DMatrix<f64>, DVector<f64>, FractionalJoint, Vec<f64>), &'static str> {
        match self {
            Arm::TimoshenkoKv(m) if m.joint.is_viscous() || m.joint.damping == 0.0 => {
                let mut m1 = m.clone();
                m1.joint.order = 1.0;
                let ss = m1.state_space();
                Ok((ss.a, ss.b, m1.joint, m.balancing_scale()))
            }
            Arm::EbFractional(m) => {
                let (a, b) = m
                    .ode_state_space()
                    .ok_or("this joint has a fractional damper")?;
                let sigma = m
                    .omega
                    .iter()
                    .map(|w| if *w > 0.0 { *w } else { 1.0 })
                    .collect();
                let mut joint = m.joint;
                joint.order = 1.0;
                Ok((a, b, joint, sigma))
            }
            Arm::TimoshenkoKv(_) => Err("this joint has a fractional damper"),
            Arm::Rotating(_) => Err("nonlinear dynamics and a clamped hub are not linear"),
        }
    }

    /// `C` of the outputs `[theta, w(L), w(L) - L theta]` on `x = [q, q']` (`None` for the
    /// rotating model): `theta = b . q`, `w(L) = Phi(L) . q`.
    fn output_matrix(&self) -> Option<DMatrix<f64>> {
        let (b, tip, length) = match self {
            Arm::EbFractional(m) => (&m.root_slope, &m.tip_displacement, m.length),
            Arm::TimoshenkoKv(m) => (&m.root_rotation, &m.tip_displacement, m.length),
            Arm::Rotating(_) => return None,
        };
        let n = b.len();
        let mut c = DMatrix::zeros(3, 2 * n);
        for j in 0..n {
            c[(0, j)] = b[j];
            c[(1, j)] = tip[j];
            c[(2, j)] = tip[j] - length * b[j];
        }
        Some(c)
    }

    /// The closed loop of the arm and a continuous, unsaturated `controller` as one LTI
    /// system from the hub-angle reference ([`ClosedLoop`], MODEL.md section 6):
    /// `A_cl` of [`closed_loop::loop_matrices`] (with the integrator state where `k_i != 0`),
    /// `B_r = k_r [B; 0] + [0; 1]`, `C_cl = [C, 0]`.
    ///
    /// # Errors
    /// Why the loop is not such a system: a sampled or saturating controller (not LTI), or an
    /// arm that is not an ODE (a fractional damper, the rotating model).
    pub fn closed_loop(&self, controller: &Controller) -> Result<ClosedLoop, &'static str> {
        if controller.sample_steps.is_some() {
            return Err("a sampled controller (zero-order hold) is not a continuous LTI system");
        }
        if controller.limit.is_some() {
            return Err("a saturating controller is not linear");
        }
        let (a, b, joint, sigma) = self.ode_plant()?;
        let c = self
            .output_matrix()
            .ok_or("the rotating model is not linear")?;
        let plant = Plant {
            a: &a,
            b: &b,
            joint,
            sigma: &sigma,
        };
        let n = sigma.len();
        let mut names: Vec<String> = (0..n).map(|i| format!("q{i}")).collect();
        names.extend((0..n).map(|i| format!("dq{i}")));
        Ok(ClosedLoop::close(plant, &c, names, controller))
    }

    /// The closed loop of the integer-order approximation of the arm ([`Self::fractional_plant`]
    /// with its `s^alpha` replaced by `filter`, [`crate::model::oustaloup::approximate`]:
    /// `x = [q, dq, oustaloup1..N]`) and a continuous, unsaturated `controller`, closed by the
    /// same [`ClosedLoop::close`] as [`Self::closed_loop`] (the gains act on `[q, dq]`, the
    /// filter states feed the damper's torque only). A plant without a fractional damper is
    /// [`Self::closed_loop`] itself.
    ///
    /// # Errors
    /// As [`Self::closed_loop`]: a sampled or saturating controller, the rotating model.
    pub fn approximate_closed_loop(
        &self,
        filter: crate::model::oustaloup::Oustaloup,
        controller: &Controller,
    ) -> Result<ClosedLoop, &'static str> {
        if controller.sample_steps.is_some() {
            return Err("a sampled controller (zero-order hold) is not a continuous LTI system");
        }
        if controller.limit.is_some() {
            return Err("a saturating controller is not linear");
        }
        let (plant, _) = self
            .fractional_plant()
            .ok_or("nonlinear dynamics and a clamped hub are not linear")?;
        if plant.fractional_feedback.is_none() {
            return self.closed_loop(controller);
        }
        let sigma: Vec<f64> = match self {
            Arm::EbFractional(m) => m
                .omega
                .iter()
                .map(|w| if *w > 0.0 { *w } else { 1.0 })
                .collect(),
            Arm::TimoshenkoKv(m) => m.balancing_scale(),
            Arm::Rotating(_) => unreachable!("no fractional plant"),
        };
        let ss = crate::model::oustaloup::approximate(&plant, filter).system;
        let p = Plant {
            a: &ss.a,
            b: &ss.b,
            joint: self.joint(),
            sigma: &sigma,
        };
        Ok(ClosedLoop::close(
            p,
            &ss.c,
            ss.state_names.clone(),
            controller,
        ))
    }

    /// The poles of the closed loop of the arm and a continuous, unsaturated `controller`:
    /// the eigenvalues of `A_cl` where the arm is an ODE ([`Self::closed_loop`]); on
    /// a fractional damper, for a PD on the hub angle alone (`K = [kp b, 0]`, no integral:
    /// the loop is the arm with the joint spring `c + kp`), the arm's own pole finder on it:
    /// eb-fractional the zeros of `1 + (c + kp + d s^alpha) G(s)` ([`eb_try_poles`]),
    /// timoshenko-kv those of `det(J s^2 I + s H + J W2 + (c + kp + d s^alpha) b b^T)` at any
    /// order ([`tk_try_poles_until`]).
    ///
    /// # Errors
    /// Why they are not computed: a sampled or saturating controller; the pole finder's
    /// failure. On a fractional damper any other continuous law is taken: the zeros of the
    /// loop's characteristic function `1 + K_L G + H` (eb-fractional [`eb_loop_poles_until`],
    /// timoshenko-kv [`tk_loop_poles_until`], verified on the loop's `Z_L(s)`).
    pub fn loop_poles(&self, controller: &Controller) -> Result<Vec<Pole>, String> {
        self.loop_poles_until(controller, None)
    }

    /// [`Self::loop_poles`], given up once `until` has passed (the characteristic-function
    /// searches at every path step and contour piece; the closed-loop ODE before its one
    /// eigenproblem): `simulate`'s budget ([`crate::run::POLE_BUDGET`]).
    ///
    /// # Errors
    /// As [`Self::loop_poles`]; the search's [`PoleError::Cancelled`] in words.
    pub fn loop_poles_until(
        &self,
        controller: &Controller,
        until: Option<std::time::Instant>,
    ) -> Result<Vec<Pole>, String> {
        if until.is_some_and(|t| std::time::Instant::now() >= t) {
            return Err(PoleError::Cancelled.to_string());
        }
        let joint = self.joint();
        // the hub-angle row b of the linear models (the rotating model has no such loop)
        let b: &[f64] = match self {
            Arm::EbFractional(m) => &m.root_slope,
            Arm::TimoshenkoKv(m) => &m.root_rotation,
            Arm::Rotating(_) => &[],
        };
        match self {
            Arm::EbFractional(_) | Arm::TimoshenkoKv(_)
                if joint.order != 1.0 && joint.damping != 0.0 =>
            {
                if controller.sample_steps.is_some() {
                    return Err(
                        "a sampled controller (zero-order hold) is not a continuous LTI system"
                            .into(),
                    );
                }
                if controller.limit.is_some() {
                    return Err("a saturating controller is not linear".into());
                }
                let n = b.len();
                let kp = controller.reference_gain;
                let hub_pd = controller.integral_gain == 0.0
                    && controller.hub_damping == 0.0
                    && controller.state_gain.len() == 2 * n
                    && controller.state_gain[n..].iter().all(|k| *k == 0.0)
                    && (0..n).all(|i| controller.state_gain[i] == kp * b[i]);
                if !hub_pd {
                    return match self {
                        Arm::EbFractional(m) => {
                            eb_loop_poles_until(m, controller, until).map_err(|e| e.to_string())
                        }
                        Arm::TimoshenkoKv(m) => {
                            tk_loop_poles_until(m, controller, until).map_err(|e| e.to_string())
                        }
                        Arm::Rotating(_) => unreachable!("refused above"),
                    };
                }
                match self {
                    Arm::EbFractional(m) => {
                        let mut spring = m.clone();
                        spring.joint.stiffness += kp;
                        eb_try_poles_until(&spring, until).map_err(|e| e.to_string())
                    }
                    Arm::TimoshenkoKv(m) => {
                        let mut spring = m.clone();
                        spring.joint.stiffness += kp;
                        tk_try_poles_until(&spring, until).map_err(|e| e.to_string())
                    }
                    Arm::Rotating(_) => unreachable!("refused above"),
                }
            }
            _ => {
                let l = self.closed_loop(controller)?;
                l.try_poles().map_err(|e| e.to_string())
            }
        }
    }

    /// The frequency response of the continuous, unsaturated loop of eb-fractional and
    /// timoshenko-kv (any joint order) and `controller` at `s`: `[theta, w(L), w(L) - L theta]` over the hub-angle
    /// reference (MODEL.md sections 2 and 6), by transfer-function algebra on the modes. With
    /// the joint `Z(s) = c + d s^alpha` (and a back-EMF `b_e s`, [`Controller::hub_damping`]),
    /// the modal responses to the motor torque are
    /// `P_i(s) = b_i / (J D_i(s)) / (1 + Z(s) G_theta(s))`, `D_i = s^2 + 2 xi_i omega_i s + omega_i^2`;
    /// the law `u = -K_q q - K_v q' + k_r r + k_i (r - theta) / s` closes to
    /// ```text
    /// u / r = (k_r + k_i / s) / (1 + sum_i (K_q,i + s K_v,i) P_i(s) + (k_i / s) P_theta(s)),
    /// y / r = P_y(s) u / r,   P_theta = sum_i b_i P_i,  P_tip = sum_i Phi_i(L) P_i
    /// ```
    /// O(n) per frequency. Timoshenko-kv (any joint order): the same algebra on
    /// `P = Z(s)^-1 b`, `Z = s^2 J I + s H + J W2 + (c + d s^alpha + b_e s) b b^T` (its modes
    /// couple through `H`; one complex LU, O(n^3) per frequency). `None` for the rotating
    /// model (its loop is not linear) or a singular `Z(s)` (at a pole).
    pub fn loop_response(&self, controller: &Controller, s: Complex64) -> Option<[Complex64; 3]> {
        let zero = Complex64::new(0.0, 0.0);
        // the modal responses P_i(s) to the motor torque, the hub row b, Phi(L) and L
        let (p, b, tip, length): (Vec<Complex64>, &[f64], &[f64], f64) = match self {
            Arm::EbFractional(m) => {
                let (g_theta, _) = m.open_loop(s);
                let z = m.joint.impedance(s) + controller.hub_damping * s;
                let k = 1.0 + z * g_theta;
                let p = (0..m.mode_count())
                    .map(|i| {
                        let w = m.omega[i];
                        let den = (s * s + 2.0 * m.damping_ratio[i] * w * s + w * w) * m.modal_mass;
                        m.root_slope[i] / den / k
                    })
                    .collect();
                (p, &m.root_slope, &m.tip_displacement, m.length)
            }
            Arm::TimoshenkoKv(m) => {
                // Z(s) P = b, Z = s^2 J I + s H + J W2 + (c + d s^alpha + b_e s) b b^T
                // (the modal equations of [`TimoshenkoKvModel::transfer`], one complex LU)
                let n = m.mode_count();
                let (jm, b) = (m.modal_mass, &m.root_rotation);
                let k = m.joint.impedance(s) + controller.hub_damping * s;
                let zm = nalgebra::DMatrix::<Complex64>::from_fn(n, n, |i, j| {
                    let diag = if i == j {
                        (s * s + m.omega[i] * m.omega[i]) * jm
                    } else {
                        zero
                    };
                    diag + s * m.damping[(i, j)] + k * (b[i] * b[j])
                });
                let rhs = nalgebra::DVector::<Complex64>::from_fn(n, |i, _| b[i].into());
                let x = zm.lu().solve(&rhs)?;
                (
                    x.iter().copied().collect(),
                    b,
                    &m.tip_displacement,
                    m.length,
                )
            }
            Arm::Rotating(_) => return None,
        };
        let n = p.len();
        let mut loop_gain = zero;
        let (mut p_theta, mut p_tip) = (zero, zero);
        for i in 0..n {
            loop_gain += (controller.state_gain[i] + s * controller.state_gain[n + i]) * p[i];
            p_theta += b[i] * p[i];
            p_tip += tip[i] * p[i];
        }
        let ki = controller.integral_gain / s;
        let u = (controller.reference_gain + ki) / (1.0 + loop_gain + ki * p_theta);
        let (th, tip) = (p_theta * u, p_tip * u);
        Some([th, tip, tip - th * length])
    }

    /// Closed-loop poles (upper half plane and real axis; the origin once), `None` where the
    /// arm is not LTI or they cannot be verified ([`Self::try_poles`] says why).
    pub fn poles(&self) -> Option<Vec<Pole>> {
        self.try_poles().ok()
    }

    /// Closed-loop poles (upper half plane and real axis; the origin once). eb-fractional:
    /// [`eb_try_poles`]; timoshenko-kv: [`tk_try_poles_until`].
    ///
    /// # Errors
    /// [`PoleError::NotLti`] for the rotating model; otherwise the pole and the check it failed.
    pub fn try_poles(&self) -> Result<Vec<Pole>, PoleError> {
        self.try_poles_until(None)
    }

    /// [`Self::try_poles`], given up with [`PoleError::Cancelled`] once `until` has passed
    /// (at every path step and contour piece of the characteristic-function search; a viscous
    /// timoshenko-kv joint: before its one eigenproblem of `2 (n + 1)` states).
    ///
    /// # Errors
    /// As [`Self::try_poles`], and [`PoleError::Cancelled`].
    pub fn try_poles_until(
        &self,
        until: Option<std::time::Instant>,
    ) -> Result<Vec<Pole>, PoleError> {
        if until.is_some_and(|t| std::time::Instant::now() >= t) {
            return Err(PoleError::Cancelled);
        }
        match self {
            Arm::EbFractional(m) => eb_try_poles_until(m, until),
            Arm::TimoshenkoKv(m) => tk_try_poles_until(m, until),
            Arm::Rotating(_) => Err(PoleError::NotLti),
        }
    }

    /// How [`Self::poles`] computes the poles, for the reports: the eigenvalues of the ODE
    /// without a damper (or of a viscous joint), else the characteristic-function search.
    /// `None` where the arm is not LTI.
    pub fn pole_method(&self) -> Option<String> {
        if !self.is_lti() {
            return None;
        }
        let joint = self.joint();
        Some(match self {
            Arm::EbFractional(_) if joint.damping == 0.0 && joint.stiffness == 0.0 => {
                "no joint element: the modes' own poles".to_owned()
            }
            Arm::EbFractional(_) if joint.order == 1.0 || joint.damping == 0.0 => {
                "zeros of 1 + K G, alpha = 1: eigenvalues of the ODE refined by Newton".to_owned()
            }
            Arm::EbFractional(_) => {
                "zeros of 1 + K G: homotopy from the free joint, Newton, argument-principle count"
                    .to_owned()
            }
            _ if joint.damping == 0.0 => "no damper: eigenvalues of the ODE".to_owned(),
            _ if joint.order == 1.0 => "eigenvalues of the ODE".to_owned(),
            _ => "zeros of det(Z_0 + K b b^T): homotopy from the free joint, Newton, \
                  argument-principle count, backward error on Z(s)"
                .to_owned(),
        })
    }

    /// The frequency response from the motor torque, `None` where the arm is not LTI.
    pub fn frf(&self) -> Option<Frf<'_>> {
        match self {
            Arm::EbFractional(m) => Some(Frf::Modal(m)),
            Arm::TimoshenkoKv(m) => Some(Frf::StateSpace(Box::new(m.state_space()))),
            Arm::Rotating(_) => None,
        }
    }

    /// The transfer functions `[theta, w(L), w(L) - L theta]` over the motor torque at `s`
    /// (one evaluation of [`Self::frf`]), `None` where the arm is not LTI.
    pub fn transfer(&self, s: Complex64) -> Option<[Complex64; 3]> {
        self.frf().map(|f| f.eval(s))
    }

    /// The arm as an ODE plant with its fractional damper outside (`fractional_feedback`; `None`
    /// there for `alpha = 1` or `d = 0`), and the frequencies (rad/s) that set the default band
    /// of `statespace --approximate` ([`crate::model::oustaloup`]). `None` where not LTI.
    pub fn fractional_plant(&self) -> Option<(LinearStateSpace, Vec<f64>)> {
        use crate::model::oustaloup::{band_frequencies, eb_plant};
        match self {
            Arm::EbFractional(m) => Some((
                eb_plant(m),
                band_frequencies(&m.omega, &m.joint, m.modal_mass),
            )),
            Arm::TimoshenkoKv(m) => Some((
                m.state_space(),
                band_frequencies(&m.omega, &m.joint, m.modal_mass),
            )),
            Arm::Rotating(_) => None,
        }
    }

    /// The state space: timoshenko-kv's `dx/dt = A x + B tau`; eb-fractional's commensurate
    /// form for `alpha = k/m`, `m <= max_denominator`. `None` where the arm is not LTI or the
    /// order is not commensurate.
    pub fn state_space(&self, max_denominator: u32) -> Option<StateSpace> {
        match self {
            Arm::EbFractional(m) => {
                m.commensurate_state_space(max_denominator)
                    .map(|ss| StateSpace::Commensurate {
                        order: m.joint.order,
                        ss,
                    })
            }
            Arm::TimoshenkoKv(m) => Some(StateSpace::Ode(m.state_space())),
            Arm::Rotating(_) => None,
        }
    }
}

/// The closed-loop gains of `controller` on an eb-fractional model in the terms of the
/// characteristic function ([`crate::poles::LoopGains`]): `a_i = b_i K_q,i / J`,
/// `g_i = b_i K_v,i / J` (`b_i = Phi_i'(0)`, `J` the modal mass, `K = [K_q, K_v]` the state
/// gain), the integral gain `k_i` on the hub-angle error and the motor's back-EMF `b_e` as
/// the hub rate term `e`.
pub fn eb_loop_gains(
    model: &EbFractionalModel,
    controller: &Controller,
) -> crate::poles::LoopGains {
    let n = model.mode_count();
    let jm = model.modal_mass;
    let b = &model.root_slope;
    let k = &controller.state_gain;
    crate::poles::LoopGains {
        rate: controller.hub_damping,
        integral: controller.integral_gain,
        stiffness: (0..n)
            .map(|i| b[i] * k.get(i).copied().unwrap_or(0.0) / jm)
            .collect(),
        damping: (0..n)
            .map(|i| b[i] * k.get(n + i).copied().unwrap_or(0.0) / jm)
            .collect(),
    }
}

/// The poles of the continuous, unsaturated loop of an eb-fractional model (any joint order)
/// and `controller` (upper half plane and real axis, sorted by imaginary then real part; the
/// origin once where the loop leaves the rigid rotation free): the principal-sheet zeros of
/// `det(I + K(s) P(s)) = 1 + K_L(s) G(s) + H(s)` ([`crate::poles::LoopGains`], MODEL.md
/// section 6), found by the joint's pole finder on the closed plant
/// ([`crate::poles::loop_poles_until`]: homotopy from the free-joint poles, Newton,
/// argument-principle count for `alpha < 1`; the rank-one closed-loop ODE's eigenvalues
/// refined by Newton for `alpha = 1` or `d = 0`).
///
/// # Errors
/// The [`PoleError`] naming the pole and the check it failed, or [`PoleError::Cancelled`].
pub fn eb_loop_poles_until(
    model: &EbFractionalModel,
    controller: &Controller,
    until: Option<std::time::Instant>,
) -> Result<Vec<Pole>, PoleError> {
    let mut m = model.clone();
    if m.joint.damping == 0.0 {
        m.joint.order = 1.0;
    }
    let gains = eb_loop_gains(&m, controller);
    let (poles, free) = crate::poles::loop_poles_until(&m, gains, until)?;
    let mut out: Vec<Pole> = poles.into_iter().map(|s| Pole { s }).collect();
    if free {
        out.push(Pole {
            s: Complex64::new(0.0, 0.0),
        });
    }
    out.sort_by(|a, b| a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re)));
    Ok(out)
}

/// The closed-loop gains of `controller` on a timoshenko-kv model in modal coordinates
/// ([`crate::poles::timoshenko::HubLoop`]): `K_q`, `K_v` the halves of the state gain
/// (`[q, q']`, the order `statespace` prints), the integral gain and the back-EMF `b_e`.
pub fn tk_loop_gains(
    model: &TimoshenkoKvModel,
    controller: &Controller,
) -> crate::poles::timoshenko::HubLoop {
    let n = model.mode_count();
    let k = &controller.state_gain;
    crate::poles::timoshenko::HubLoop {
        rate: controller.hub_damping,
        integral: controller.integral_gain,
        position: (0..n).map(|i| k.get(i).copied().unwrap_or(0.0)).collect(),
        velocity: (0..n)
            .map(|i| k.get(n + i).copied().unwrap_or(0.0))
            .collect(),
    }
}

/// The poles of the continuous, unsaturated loop of a timoshenko-kv model with a fractional
/// damper (`0 < alpha < 1`, `d != 0`) and `controller` (upper half plane and real axis, sorted
/// by imaginary then real part; the origin once where the loop leaves the rigid rotation
/// free): the principal-sheet zeros of `det(J s^2 I + s H + J W2 + b (K_L b + K_q + s K_v)^T)`,
/// `K_L = c + d s^alpha + b_e s + k_i / s` (MODEL.md sections 3 and 6), by
/// [`crate::poles::timoshenko_loop_poles_until`] (the joint's homotopy on the loop's
/// `1 + K_L G + H`, argument-principle count, each pole verified by its backward error on the
/// loop's matrix). Air damping on the rigid mode is refused (the finder needs a rigid mode
/// without damping).
///
/// # Errors
/// The [`PoleError`] naming the pole and the check it failed, or [`PoleError::Cancelled`].
pub fn tk_loop_poles_until(
    model: &TimoshenkoKvModel,
    controller: &Controller,
    until: Option<std::time::Instant>,
) -> Result<Vec<Pole>, PoleError> {
    let hub = tk_loop_gains(model, controller);
    let (poles, free) = crate::poles::timoshenko_loop_poles_until(model, &hub, until)?;
    let mut out: Vec<Pole> = poles.into_iter().map(|s| Pole { s }).collect();
    if free {
        out.push(Pole {
            s: Complex64::new(0.0, 0.0),
        });
    }
    out.sort_by(|a, b| a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re)));
    Ok(out)
}

/// Closed-loop poles of an eb-fractional model, `None` where they cannot be verified
/// ([`eb_try_poles`] says why).
pub fn eb_poles(model: &EbFractionalModel) -> Option<Vec<Pole>> {
    eb_try_poles(model).ok()
}

/// Closed-loop poles of an eb-fractional model (upper half plane and real axis, sorted by
/// imaginary then real part; the origin once): the principal-sheet zeros of
/// `phi(s) = 1 + (c + d s^alpha) G(s)` found by [`crate::poles::poles`] for any order in
/// `(0, 1]` (homotopy from the free-joint poles, Newton's method with the analytic derivative,
/// the count proved by the argument principle; MODEL.md sections 2 and 4), independent of how
/// `alpha` is written as a fraction. Without the damper (`d = 0`) the order does not matter and
/// the arm is the ODE of `alpha = 1`; without any joint element (`c = d = 0`) the poles are the
/// modes' own, `s_i = -xi_i omega_i + i omega_i sqrt(1 - xi_i^2)`. A free joint spring (`c = 0`)
/// leaves the rigid rotation free: a pole at `s = 0`.
///
/// # Errors
/// The [`PoleError`] naming the pole and the check it failed.
pub fn eb_try_poles(model: &EbFractionalModel) -> Result<Vec<Pole>, PoleError> {
    eb_try_poles_until(model, None)
}

/// [`eb_try_poles`], given up with [`PoleError::Cancelled`] once `until` has passed.
///
/// # Errors
/// As [`eb_try_poles`], and [`PoleError::Cancelled`].
pub fn eb_try_poles_until(
    model: &EbFractionalModel,
    until: Option<std::time::Instant>,
) -> Result<Vec<Pole>, PoleError> {
    if model.joint.damping == 0.0 && model.joint.order != 1.0 {
        let mut ode = model.clone();
        ode.joint.order = 1.0;
        return eb_try_poles_until(&ode, until);
    }
    let (c, d) = (model.joint.stiffness, model.joint.damping);
    let mut out: Vec<Pole> = if c == 0.0 && d == 0.0 {
        model
            .omega
            .iter()
            .zip(&model.damping_ratio)
            .filter(|(w, _)| **w > 0.0)
            .map(|(w, xi)| Pole {
                s: Complex64::new(-xi * w, w * (1.0 - xi * xi).sqrt()),
            })
            .collect()
    } else {
        crate::poles::poles_until(model, until)?
            .into_iter()
            .map(|s| Pole { s })
            .collect()
    };
    if c == 0.0 && model.omega.contains(&0.0) {
        out.push(Pole {
            s: Complex64::new(0.0, 0.0),
        });
    }
    out.sort_by(|a, b| a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re)));
    Ok(out)
}

/// Closed-loop poles of a timoshenko-kv model (upper half plane and real axis, sorted by
/// imaginary then real part; the origin once). With a viscous joint (`alpha = 1`) or no
/// damper (`d = 0`): the eigenvalues of the ODE's `A` ([`TimoshenkoKvModel::poles`]). At a
/// fractional order: the principal-sheet zeros of
/// `det(J s^2 I + s H + J W2 + (c + d s^alpha) b b^T)` found by
/// [`crate::poles::timoshenko_poles_until`] for any order in `(0, 1)` (the commensurate `A_r`
/// stays the exported form, not the pole finder), and without a joint spring (`c = 0`) the
/// free rigid rotation's pole at `s = 0`.
///
/// # Errors
/// The [`PoleError`] naming the pole and the check it failed, or [`PoleError::Cancelled`].
pub fn tk_try_poles_until(
    model: &TimoshenkoKvModel,
    until: Option<std::time::Instant>,
) -> Result<Vec<Pole>, PoleError> {
    let ode = model.joint.order == 1.0 || model.joint.damping == 0.0;
    if ode {
        // the ODE
        let poles = model
            .poles(MAX_POLE_DENOMINATOR, MAX_POLE_STATES)
            .map(merge_origin)
            .ok_or_else(|| {
                PoleError::RootFinding(format!(
                    "the eigenvalues of the {}-state A of the viscous joint did not converge",
                    2 * model.mode_count()
                ))
            })?;
        return tk_verify_ode_poles(model, poles);
    }
    let mut out: Vec<Pole> = crate::poles::timoshenko_poles_until(model, until)?
        .into_iter()
        .map(|s| Pole { s })
        .collect();
    if model.joint.stiffness == 0.0 && model.omega.contains(&0.0) {
        out.push(Pole {
            s: Complex64::new(0.0, 0.0),
        });
    }
    out.sort_by(|a, b| a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re)));
    Ok(out)
}

/// Most Newton steps of [`tk_verify_ode_poles`]' polish: quadratic convergence takes a start
/// within a small fraction of its basin to rounding in a few; a stiff joint's eigenvalues of
/// `A` were off by up to `5e-7` in backward error (`c = 1e9`, 5 modes).
const ODE_POLISH_STEPS: usize = 8;

/// Verify the ODE path's eigenvalues of `A` on `Z(s) = J s^2 I + s H + J W2 + K(s) b b^T`
/// (`K = c + d s`, or `c` without a damper; issue 18: every pole a zero of the characteristic
/// function): each pole's backward error
/// ([`crate::poles::timoshenko::backward_error`], the fractional path's measure) with the
/// vector `x` of two steps of inverse iteration on `Z(s)` ([`ode_newton`]) at most
/// [`crate::poles::timoshenko::BACKWARD_TOL`]. A pole verified at once is returned unchanged
/// (to the bit); one above it is polished by Newton's method on `det Z` (at most
/// [`ODE_POLISH_STEPS`] steps, each accepted only if the backward error falls and the point
/// stays within [`crate::poles::timoshenko::polish_reach`] of the start, half the distance to
/// the nearest other eigenvalue, so that no two poles merge; a real pole stays real, a complex
/// one in its half plane) and verified again. The origin is kept without a check where it is
/// exact: no joint spring (`c = 0`) and a rigid mode (`omega_r = 0`), whose column of
/// `Z(0) = J W2` is then zero. Cost: one complex LU and inverse of `Z` per point (O(N^3)), at
/// most `1 + ODE_POLISH_STEPS` per pole: O(N^4) for the `2N` poles; no loop over time steps.
///
/// # Errors
/// [`PoleError::Unverified`] naming the pole that stays above the tolerance.
fn tk_verify_ode_poles(
    model: &TimoshenkoKvModel,
    poles: Vec<Pole>,
) -> Result<Vec<Pole>, PoleError> {
    use crate::poles::timoshenko as tk;
    let exact_origin = model.joint.stiffness == 0.0 && model.omega.contains(&0.0);
    let values: Vec<Complex64> = poles.iter().map(|p| p.s).collect();
    let measure = |s: Complex64| {
        // at an eigenvalue to the last bit (an undamped free joint's exact +-i omega): the
        // null vector from its neighbour
        [0.0, 4.0, 64.0, 1024.0]
            .iter()
            .find_map(|&k| ode_newton(model, s * (1.0 + k * f64::EPSILON)))
            .map(|(x, step)| (tk::backward_error(model, s, &x), step))
    };
    let mut out = Vec::with_capacity(poles.len());
    for (i, p) in poles.iter().enumerate() {
        if p.s.norm() == 0.0 && exact_origin {
            out.push(*p);
            continue;
        }
        let reach = tk::polish_reach(&values, &[], i);
        let mut best = (p.s, f64::INFINITY);
        let mut at = measure(p.s);
        let mut s = p.s;
        for _ in 0..=ODE_POLISH_STEPS {
            let Some((err, step)) = at else {
                break;
            };
            if err >= best.1 {
                break;
            }
            best = (s, err);
            if err <= tk::BACKWARD_TOL {
                break;
            }
            let next = s - step;
            let next = if s.im == 0.0 {
                Complex64::new(next.re, 0.0)
            } else {
                next
            };
            if !next.is_finite()
                || (s.im != 0.0 && next.im * s.im <= 0.0)
                || (next - p.s).norm() > reach
            {
                break;
            }
            s = next;
            at = measure(s);
        }
        let (s, err) = best;
        if err > tk::BACKWARD_TOL {
            return Err(PoleError::Unverified {
                pole: s,
                check: format!(
                    "its backward error in Z(s) = J s^2 I + s H + J W2 + K(s) b b^T is \
                     {err:.3e}, above {:e} (eigenvalue of A, then Newton's method on det Z)",
                    tk::BACKWARD_TOL
                ),
            });
        }
        out.push(Pole { s });
    }
    out.sort_by(|a, b| a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re)));
    Ok(out)
}

/// At `s`, from one LU of `Z(s) = J s^2 I + s H + J W2 + K b b^T` (`K = c + d s`; `c` without
/// a damper, whose order then does not matter): the approximate null vector `x` of two steps
/// of inverse iteration from a fixed generic vector, and Newton's step on `det Z`,
/// `1 / tr(Z^-1 Z')` with `Z' = 2 J s I + H + K' b b^T` (Jacobi's formula,
/// `(det Z)' / det Z = tr(Z^-1 Z')`). Unlike `1/G + K` on the free-joint `Z_0`, nothing here
/// cancels at a stiff joint's pole. O(N^3). `None` if `Z(s)` is singular to the last bit
/// (the caller then takes `x` at a neighbour `s (1 + k u)`, `k` up to 1024).
fn ode_newton(model: &TimoshenkoKvModel, s: Complex64) -> Option<(DVector<Complex64>, Complex64)> {
    let n = model.mode_count();
    let jm = model.modal_mass;
    let b = &model.root_rotation;
    let (c, d) = (model.joint.stiffness, model.joint.damping);
    let ode_d = if model.joint.order == 1.0 { d } else { 0.0 };
    let k = c + ode_d * s;
    let z = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
        let diag = if i == j {
            jm * (s * s + model.omega[i] * model.omega[i])
        } else {
            Complex64::new(0.0, 0.0)
        };
        diag + s * model.damping[(i, j)] + k * (b[i] * b[j])
    });
    let lu = z.lu();
    let inv = lu.try_inverse()?;
    let mut x = DVector::<Complex64>::from_fn(n, |i, _| {
        Complex64::new(
            1.0 + 0.618 * ((i * 7 + 3) % 11) as f64,
            0.25 * (i % 5) as f64,
        )
    });
    for _ in 0..2 {
        x = &inv * &x;
        let norm = x.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        x /= Complex64::new(norm, 0.0);
    }
    let mut trace = Complex64::new(0.0, 0.0);
    for i in 0..n {
        for j in 0..n {
            let dz = if i == j {
                2.0 * jm * s
            } else {
                Complex64::new(0.0, 0.0)
            } + model.damping[(j, i)]
                + ode_d * b[j] * b[i];
            trace += inv[(i, j)] * dz;
        }
    }
    // (no step where the trace is not finite: the point is then kept as it is)
    let step = 1.0 / trace;
    let step = if step.is_finite() {
        step
    } else {
        Complex64::new(0.0, 0.0)
    };
    Some((x, step))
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

/// A closed loop as an LTI system from the hub-angle reference `r` ([`Arm::closed_loop`]):
/// `dX/dt = A X + B r`, `y = C X` with `y = [theta, w(L), w(L) - L theta]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedLoop {
    /// `A_cl`.
    pub a: DMatrix<f64>,
    /// `B_r`.
    pub b: DVector<f64>,
    /// `C_cl`, `3 x states`.
    pub c: DMatrix<f64>,
    /// The balancing scale of the states (`omega_i` on the displacement of mode `i`, else 1).
    pub scale: Vec<f64>,
    /// `q0..qn, dq0..dqn` and `z` (the error integral) where the loop has an integrator.
    pub state_names: Vec<String>,
}

impl ClosedLoop {
    /// Close a continuous, unsaturated `controller` around the ODE `plant`
    /// (`dx/dt = A x + B tau`, `y = c x`, named `names`), whose first `2n` states are `[q, dq]`
    /// (`n = controller.hub.len()`) and any further ones (an approximation's filter cells) are
    /// internal to the plant: `A_cl` of [`closed_loop::loop_matrices`] with the gains `K` on
    /// `[q, dq]` and 0 on the rest, plus a hub viscous damping the plant does not carry
    /// (`b_e`, [`Controller::hub_damping`]: `K_v += b_e b`), then the integrator state `z`
    /// where `k_i != 0`; `B_r = k_r [B; 0] + [0; 1]`, `C_cl = [c, 0]`. The balancing scale is
    /// `plant.sigma` on `q`, 1 elsewhere. MODEL.md section 6.
    pub fn close(
        plant: Plant<'_>,
        c: &DMatrix<f64>,
        mut names: Vec<String>,
        controller: &Controller,
    ) -> ClosedLoop {
        let dim = plant.a.nrows();
        let n = controller.hub.len();
        // the gains on every state of the plant: K on [q, dq], the back-EMF on dq, 0 beyond
        let mut ctl = controller.clone();
        ctl.state_gain.resize(dim.max(ctl.state_gain.len()), 0.0);
        if ctl.hub_damping != 0.0 {
            for i in 0..n {
                ctl.state_gain[n + i] += ctl.hub_damping * controller.hub[i];
            }
        }
        // loop_matrices reads the hub row on the first dim / 2 states: 0 past q
        ctl.hub.resize((dim / 2).max(n), 0.0);
        let integrator = controller.integral_gain != 0.0;
        let (a_cl, b_cl) = closed_loop::loop_matrices(plant, &ctl, integrator);
        let size = a_cl.nrows();
        let b_r = DVector::from_fn(size, |i, _| {
            controller.reference_gain * b_cl[(i, 0)] + b_cl[(i, 1)]
        });
        let c_cl = DMatrix::from_fn(
            c.nrows(),
            size,
            |i, j| {
                if j < c.ncols() {
                    c[(i, j)]
                } else {
                    0.0
                }
            },
        );
        let mut scale: Vec<f64> = plant.sigma.to_vec();
        scale.resize(size, 1.0);
        if integrator {
            names.push("z".into());
        }
        ClosedLoop {
            a: a_cl,
            b: b_r,
            c: c_cl,
            scale,
            state_names: names,
        }
    }

    /// The closed-loop poles (upper half plane and real axis, sorted by imaginary then real
    /// part; the origin once): the eigenvalues of `A_cl`, computed on the balanced
    /// `S A_cl S^-1` (`S = diag(scale)`, eigenvalues unchanged) by the real Schur form with at
    /// most `100 n` iterations; values below `100 eps |S A S^-1|` are the origin. `None` if the
    /// Schur iteration does not converge.
    pub fn poles(&self) -> Option<Vec<Pole>> {
        let s = &self.scale;
        let n = self.a.nrows();
        let a = DMatrix::from_fn(n, n, |i, j| self.a[(i, j)] * s[i] / s[j]);
        let floor = 100.0 * f64::EPSILON * a.norm();
        let schur = nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 100 * n.max(1))?;
        let mut poles: Vec<Pole> = schur
            .complex_eigenvalues()
            .iter()
            .map(|s| {
                if s.norm() < floor {
                    Complex64::new(0.0, 0.0)
                } else {
                    *s
                }
            })
            .filter(|s| s.im >= -1e-9 * s.norm().max(1.0))
            .map(|s| Pole { s })
            .collect();
        poles.sort_by(|a, b| a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re)));
        Some(merge_origin(poles))
    }

    /// [`Self::poles`] as the result of a pole finder.
    ///
    /// # Errors
    /// [`PoleError::RootFinding`] if the Schur iteration did not converge.
    pub fn try_poles(&self) -> Result<Vec<Pole>, PoleError> {
        self.poles().ok_or_else(|| {
            PoleError::RootFinding(
                "the Schur iteration on the closed-loop A did not converge".into(),
            )
        })
    }

    /// How the poles are computed, in words.
    pub fn pole_method(&self) -> String {
        "closed loop: eigenvalues of A - B K".to_owned()
    }

    /// The frequency response `C (s I - A)^-1 B` of the three outputs over the reference at
    /// `s` (one complex LU).
    pub fn frequency_response(&self, s: Complex64) -> [Complex64; 3] {
        let n = self.a.nrows();
        let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let v = Complex64::new(-self.a[(i, j)], 0.0);
            if i == j {
                v + s
            } else {
                v
            }
        });
        let rhs = DVector::<Complex64>::from_fn(n, |i, _| Complex64::new(self.b[i], 0.0));
        let nan = Complex64::new(f64::NAN, f64::NAN);
        let x = m
            .lu()
            .solve(&rhs)
            .unwrap_or_else(|| DVector::from_element(n, nan));
        let mut y = [nan; 3];
        for (k, yk) in y.iter_mut().enumerate() {
            *yk = (0..n).map(|j| x[j] * self.c[(k, j)]).sum();
        }
        y
    }
}
