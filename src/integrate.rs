//! Time steppers of the models (MODEL.md sections 2 and 3).
//!
//! For model `eb-fractional` ([`simulate`], steppers in [`eb_fractional`]) three implicit,
//! A-stable methods, selected by [`Method`] (`simulation.method`):
//!
//! | method | form | order | history |
//! |---|---|---|---|
//! | [`Method::Gl`] | backward Euler on the modal equations + Grunwald-Letnikov `D^alpha theta` (the CQ of backward Euler) | 1 | scalar |
//! | [`Method::GlStateSpace`] | the paper's `D^{1/m} x = A_r x + b tau`, GL on every state, implicit | 1 | vector, `2m(n+1)` |
//! | [`Method::Trapezoidal`] | trapezoidal rule on the modal equations + Lubich's trapezoidal CQ for `D^alpha theta`, with starting weights (together the CQ of the trapezoidal rule) | 2 | vector, 2 |
//!
//! None needs `omega_max h < 2`: the modal equations are solved implicitly each step, the
//! current-step term of the history sum inside the solve.

pub mod closed_loop;
pub(crate) mod cq;
pub mod eb_fractional;
pub mod nonlinear;
pub mod timoshenko_kv;

pub use eb_fractional::simulate;

use crate::control::ControlTrace;
use crate::fractional::HistoryMode;

/// The time stepper of a run, resolved from `simulation.method` by the builder
/// ([`crate::build::method`]); one enum for every model. Which model takes which method:
///
/// | method | eb-fractional | timoshenko-kv linear | rotating (nonlinear pinned, clamped) |
/// |---|---|---|---|
/// | [`Method::Gl`], [`Method::GlStateSpace`] | yes | no | no |
/// | [`Method::Trapezoidal`] | yes (`auto`) | yes (`auto`, `alpha < 1`) | no |
/// | [`Method::Exact`] | yes, from rest ([`crate::exact`]) | `alpha = 1` (`auto`) | no |
/// | [`Method::ImplicitMidpoint`] | no | no | yes (always) |
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// `gl`: backward Euler + Grunwald-Letnikov derivative of the hub angle; first order.
    Gl,
    /// `gl-state-space`: the commensurate state space of seed 000 eq. 17-23 (errata corrected),
    /// GL of order `1/m` on every state, implicit; `alpha = k/m`, `m <= 10` only. First order.
    GlStateSpace,
    /// `trapezoidal` (what `auto` picks for eb-fractional, and for timoshenko-kv with
    /// `alpha < 1`): trapezoidal rule + trapezoidal convolution quadrature with starting
    /// weights; second order.
    Trapezoidal,
    /// `exact`: the exact discrete propagator of the linear timoshenko-kv state space
    /// (`alpha = 1` only; [`timoshenko_kv::ExactPropagator`]); for eb-fractional the step-free
    /// response, static term + residues + branch cut, any `alpha` ([`crate::exact`]).
    Exact,
    /// `implicit-midpoint`: the implicit midpoint rule of the rotating-frame model
    /// ([`nonlinear`]); second order.
    ImplicitMidpoint,
}

impl Method {
    /// The eb-fractional method named by `simulation.method` (`auto` is
    /// [`Method::Trapezoidal`]).
    pub fn from_name(name: &str) -> Option<Method> {
        match name {
            "auto" | "trapezoidal" => Some(Method::Trapezoidal),
            "gl" => Some(Method::Gl),
            "gl-state-space" => Some(Method::GlStateSpace),
            "exact" => Some(Method::Exact),
            "implicit-midpoint" => Some(Method::ImplicitMidpoint),
            _ => None,
        }
    }

    /// The name of the method (`simulation.method`; `method` in `summary.json`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Gl => "gl",
            Method::GlStateSpace => "gl-state-space",
            Method::Trapezoidal => "trapezoidal",
            Method::Exact => "exact",
            Method::ImplicitMidpoint => "implicit-midpoint",
        }
    }

    /// Theoretical convergence order on smooth problems (`exact`: exact for piecewise-linear
    /// inputs, otherwise the `O(h^2)` of the input's interpolation).
    pub fn order(self) -> u32 {
        match self {
            Method::Gl | Method::GlStateSpace => 1,
            Method::Trapezoidal | Method::Exact | Method::ImplicitMidpoint => 2,
        }
    }

    /// [`SimulationError::Unsupported`] for this method on a stepper that does not have it.
    pub(crate) fn unsupported(self, reason: impl Into<String>) -> SimulationError {
        SimulationError::Unsupported {
            method: self.name(),
            reason: reason.into(),
        }
    }
}

/// Options of a run (`[simulation]`, `output.every`), one struct for every stepper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOptions {
    /// Step `h`, s (for `exact` only the output rate).
    pub step: f64,
    /// Duration, s. The run takes `N = round(duration / step)` steps ([`Self::steps`]) and
    /// ends at `N h`.
    pub duration: f64,
    /// The stepper.
    pub method: Method,
    /// How the history sums are computed (fractional steppers; ignored by the others).
    pub history: HistoryMode,
    /// Keep every `every`-th step in the [`Trajectory`] (`t = 0` and the last step always).
    pub every: usize,
}

impl StepOptions {
    /// The number of steps `N = round(duration / step)`.
    pub fn steps(&self) -> usize {
        (self.duration / self.step).round() as usize
    }
}

/// Initial modal state `q(0)`, `q'(0)` (`[initial]`), rigid mode first.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialState {
    /// `q_i(0)`.
    pub q: Vec<f64>,
    /// `q_i'(0)`, 1/s.
    pub dq: Vec<f64>,
}

impl InitialState {
    /// At rest: `q = q' = 0` for `modes` coordinates.
    pub fn at_rest(modes: usize) -> Self {
        InitialState {
            q: vec![0.0; modes],
            dq: vec![0.0; modes],
        }
    }
}

/// Progress of a run, e.g. a progress bar; the stepper knows nothing of what it drives
/// (argmin-style observers).
pub trait Observer {
    /// Before the first step, with the number of steps to come.
    fn observe_init(&mut self, _total_steps: usize) {}
    /// After step `step`; called every 1024 steps only.
    fn observe_step(&mut self, _step: usize) {}
    /// After the last step (also when the run fails).
    fn observe_final(&mut self) {}
}

/// An observer that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl Observer for NoObserver {}

/// The kept time series of a run, one entry per kept step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// `t_n = n h`, s.
    pub time: Vec<f64>,
    /// `q[k]` = the modal coordinates `q_0..q_n` at `time[k]`.
    pub q: Vec<Vec<f64>>,
    /// `dq[k]` = `q_0'..q_n'` at `time[k]`, 1/s.
    pub dq: Vec<Vec<f64>>,
    /// Motor torque `tau(t)`, N m.
    pub input: Vec<f64>,
    /// Joint torque `T_j = tau - c theta - d D^alpha theta`, N m (Riemann-Liouville with
    /// `theta(0) != 0`: the singular term `theta(0) t^-alpha / Gamma(1 - alpha)` is left out at
    /// `t = 0`).
    pub joint_torque: Vec<f64>,
    /// Number of steps taken.
    pub steps: usize,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SimulationError {
    /// The state became NaN or infinite.
    #[error(
        "the state of the {method} stepper became non-finite at t = {time} s (step {step}); \
         reduce simulation.step, add damping (modal damping_ratio, joint damping), or check the \
         joint stiffness and the input amplitude (with [control]: the loop may be unstable; \
         lower its gains or raise control.sample_rate; with [motor]: check its constants)"
    )]
    NonFinite {
        /// Time of the step, s.
        time: f64,
        /// Step index.
        step: usize,
        /// `simulation.method`.
        method: &'static str,
    },
    /// The method cannot handle this model.
    #[error("simulation.method = \"{method}\" is not available here: {reason}")]
    Unsupported {
        /// `simulation.method`.
        method: &'static str,
        /// Why, and what to use instead.
        reason: String,
    },
    /// The implicit solve of a nonlinear step failed, or the state diverged, with advice
    /// ([`nonlinear`]).
    #[error("the {method} stepper failed at t = {time} s (step {step}): {reason}")]
    Failed {
        /// Time of the step, s.
        time: f64,
        /// Step index.
        step: usize,
        /// The stepper.
        method: &'static str,
        /// What happened and what to change.
        reason: String,
    },
    /// An option or the model is out of range.
    #[error("invalid {key}: {reason}")]
    Invalid {
        /// The scenario key (or model field).
        key: &'static str,
        /// Why.
        reason: String,
    },
}

/// One stepped sample handed to a [`SampleSink`]: step `n`, `t_n = n h`, the modal state and
/// the input and joint torque at it (as in [`Trajectory`]).
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// The step index `n` (0 for the initial state).
    pub step: usize,
    /// `t_n`, s.
    pub time: f64,
    /// `q_0..q_n`.
    pub q: &'a [f64],
    /// `q_0'..q_n'`, 1/s.
    pub dq: &'a [f64],
    /// Motor torque (or prescribed hub angle), as [`Trajectory::input`].
    pub input: f64,
    /// Joint torque, as [`Trajectory::joint_torque`].
    pub joint_torque: f64,
    /// The outputs where the stepper computes them from its own state (the rotating model,
    /// [`nonlinear`]); `None` for the linear arms, whose outputs are
    /// `Arm::sample_outputs` of `q, q', T_j`.
    pub outputs: Option<&'a SampleOutputs>,
}

/// The outputs of a linear arm at one sample ([`crate::arm::Arm::sample_outputs`]): what
/// [`crate::arm::Series`] holds
/// per kept sample besides the modal state, computed by the same expressions, so a streamed
/// run ([`crate::run::run_into`]) writes the numbers of the in-memory one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampleOutputs {
    /// `Output::HubAngle`.
    pub hub_angle: f64,
    /// `Output::HubRate`.
    pub hub_rate: f64,
    /// `Output::TipPosition`.
    pub tip_position: f64,
    /// `Output::TipDeflection`.
    pub tip_deflection: f64,
    /// `Output::TipX`.
    pub tip_x: f64,
    /// `Output::TipY`.
    pub tip_y: f64,
    /// `Output::TipAcceleration`.
    pub tip_acceleration: f64,
}

/// The controller's values at one kept sample of a closed-loop run (`control.csv` after its
/// time): `r`, `r - theta`, the command before saturation (N m, or V with a motor) and the
/// applied torque, N m, as [`ControlTrace`] holds them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlSample {
    /// `r(t)`, rad.
    pub reference: f64,
    /// `r - theta`, rad.
    pub error: f64,
    /// The command before saturation, as [`ControlTrace::command`].
    pub command: f64,
    /// The applied torque, N m.
    pub applied: f64,
}

/// Why [`with_sink`] ended its stepper early: the sink asked to stop ([`SampleSink::stop`]),
/// e.g. at the first failed write of a streamed run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stopped;

/// The unwinding payload that carries [`Stopped`] out of a stepper ([`stop_if_asked`]).
struct StopPayload;

/// A receiver of a run's samples as they are stepped ([`with_sink`]): the energy balance
/// ([`crate::sanity::EnergyAccumulator`], every step) and the streaming output of `simulate`
/// (the kept samples written as the run goes, [`crate::run::run_into`]).
pub trait SampleSink {
    /// Whether it wants every step (`true`: the energy balance) or only the kept samples.
    fn every_step(&self) -> bool;
    /// Whether the stepper should still keep the kept samples in its [`Trajectory`]
    /// (`false`: the sink takes them, and the trajectory holds only `steps`).
    fn keeps_in_memory(&self) -> bool;
    /// A sample, in step order; `kept` whether it is one of the kept samples (`n mod every = 0`
    /// or the last step).
    fn sample(&mut self, sample: &Sample<'_>, kept: bool);
    /// The controller's values at the kept sample handed to [`Self::sample`] just before or
    /// just after this call (closed-loop runs; [`record_control`]).
    fn control(&mut self, _values: &ControlSample) {}
    /// Whether the run is to stop now (a streamed file could not be written): the stepper is
    /// then left at once and [`with_sink`] returns [`Stopped`].
    fn stop(&self) -> bool {
        false
    }
}

thread_local! {
    /// The sink of the run being stepped on this thread ([`with_sink`]); `None` outside.
    static SINK: std::cell::Cell<Option<*mut (dyn SampleSink + 'static)>> =
        const { std::cell::Cell::new(None) };
    /// Whether the sample a closed-loop stepper is recording is a kept one (set by
    /// [`Recorder::new`] and [`Recorder::wants`]; `true` outside a stepper): with a sink that
    /// takes every step (the energy balance) the steppers record every step, their
    /// controller's values only at the kept ones ([`record_control`]).
    static KEPT: std::cell::Cell<bool> = const { std::cell::Cell::new(true) };
}

// [`with_sink`] stops a stepper by unwinding out of it: with `panic = "abort"` a failed write
// would abort the process instead of ending the run with its error, so refuse to build so.
#[cfg(panic = "abort")]
compile_error!(
    "flexlink needs panic = \"unwind\": a streamed run stops by unwinding (integrate::with_sink)"
);

/// Run `f` (a stepper) with `sink` receiving the samples of every [`Recorder`] created inside
/// it on this thread. The steppers keep their call shape (`Recorder::new`, `wants`,
/// `record`); the sink is found by the recorder, so a stepper needs no parameter for it. The
/// sink is installed for the duration of `f` only (restored when `f` returns or unwinds), and
/// a recorder never outlives the stepper that made it.
///
/// A sink that asks to stop ([`SampleSink::stop`], checked after every sample it is handed)
/// ends the stepper at that sample: the recorder unwinds out of it with a private payload
/// ([`std::panic::resume_unwind`], which runs no panic hook and prints nothing), caught here,
/// so no stepper needs an error path for it; `f`'s state is dropped as on any early return.
/// Any other panic of `f` goes on unwinding.
///
/// # Errors
/// [`Stopped`] when the sink stopped the run.
pub fn with_sink<R>(sink: &mut dyn SampleSink, f: impl FnOnce() -> R) -> Result<R, Stopped> {
    struct Restore(Option<*mut (dyn SampleSink + 'static)>, bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            SINK.with(|s| s.set(self.0));
            KEPT.with(|k| k.set(self.1));
        }
    }
    let ptr: *mut (dyn SampleSink + '_) = sink;
    // SAFETY: only the lifetime is erased; the pointer is removed from the slot (by `Restore`)
    // before `with_sink` returns, while `sink` is still mutably borrowed by this call, and it
    // is dereferenced only by the recorders of `f` on this thread, one access at a time.
    let ptr: *mut (dyn SampleSink + 'static) = unsafe { std::mem::transmute(ptr) };
    let _restore = Restore(
        SINK.with(|s| s.replace(Some(ptr))),
        KEPT.with(|k| k.replace(true)),
    );
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => Ok(r),
        Err(payload) if payload.is::<StopPayload>() => Err(Stopped),
        Err(payload) => std::panic::resume_unwind(payload),
    }
}

/// The sink installed on this thread ([`with_sink`]), if any.
fn installed() -> Option<*mut (dyn SampleSink + 'static)> {
    SINK.with(|s| s.get())
}

/// Leave the stepper if the installed sink asks to ([`with_sink`]).
fn stop_if_asked(p: *mut (dyn SampleSink + 'static)) {
    // SAFETY: as in `Recorder::record`
    if unsafe { (*p).stop() } {
        std::panic::resume_unwind(Box::new(StopPayload));
    }
}

/// Whether the kept samples of the stepper about to run go into its own arrays: no sink is
/// installed, or the installed one does not take them ([`SampleSink::keeps_in_memory`]).
pub(crate) fn keeps_in_memory() -> bool {
    // SAFETY: a pointer in the slot is live for the whole stepper ([`with_sink`])
    installed().is_none_or(|p| unsafe { (*p).keeps_in_memory() })
}

/// A kept sample computed by a stepper outside [`Recorder`] (the rotating model, which has
/// its own trajectory, [`nonlinear::RotatingTrajectory`]) handed to the installed sink; `false`
/// (nothing done) without one.
pub(crate) fn sink_sample(sample: &Sample<'_>) -> bool {
    let Some(p) = installed() else {
        return false;
    };
    // SAFETY: as in `Recorder::record`; no other reference to the sink is live during the call
    unsafe { (*p).sample(sample, true) };
    stop_if_asked(p);
    true
}

/// The controller's values at a kept sample of a closed-loop stepper: handed to the installed
/// sink ([`SampleSink::control`]), and appended to `trace` where the kept samples are kept in
/// memory ([`keeps_in_memory`]). Memory `O(1)` per sample with a streaming sink. Nothing is
/// done at a step that is not kept (recorded only for a sink that takes every step, the
/// energy balance): the trace and the sink's controller values stay paired with the kept
/// samples.
pub(crate) fn record_control(trace: &mut ControlTrace, values: ControlSample) {
    if !KEPT.with(|k| k.get()) {
        return;
    }
    if let Some(p) = installed() {
        // SAFETY: as in `Recorder::record`
        unsafe { (*p).control(&values) };
        stop_if_asked(p);
    }
    if keeps_in_memory() {
        trace.reference.push(values.reference);
        trace.error.push(values.error);
        trace.command.push(values.command);
        trace.applied.push(values.applied);
    }
}

/// Collects the kept steps (every `every`-th, plus `t = 0` and the last) into its
/// [`Trajectory`], and hands the samples to the sink of [`with_sink`] where there is one
/// (every step where the sink asks for it: [`Self::wants`] is then true at every step).
/// Memory: `O(kept)` in memory, `O(1)` with a sink that takes the samples.
#[derive(Debug)]
struct Recorder {
    every: usize,
    last: usize,
    traj: Trajectory,
    /// A sink is installed ([`with_sink`]).
    sink: bool,
    /// The sink wants every step.
    all: bool,
    /// The kept samples go into `traj`.
    memory: bool,
    /// The step of the next [`Self::record`] (the last asked by [`Self::wants`]).
    pending: usize,
}

impl Recorder {
    fn new(every: usize, last: usize) -> Self {
        let installed = SINK.with(|s| s.get());
        // SAFETY: a pointer in the slot is live for the whole stepper ([`with_sink`])
        let (all, memory) = installed.map_or((false, true), |p| unsafe {
            ((*p).every_step(), (*p).keeps_in_memory())
        });
        let kept = if memory { last / every + 2 } else { 0 };
        // (step 0, recorded without `wants`, is kept)
        KEPT.with(|k| k.set(true));
        Recorder {
            every,
            last,
            traj: Trajectory {
                time: Vec::with_capacity(kept),
                q: Vec::with_capacity(kept),
                dq: Vec::with_capacity(kept),
                input: Vec::with_capacity(kept),
                joint_torque: Vec::with_capacity(kept),
                steps: last,
            },
            sink: installed.is_some(),
            all,
            memory,
            pending: 0,
        }
    }

    fn kept(&self, n: usize) -> bool {
        n.is_multiple_of(self.every) || n == self.last
    }

    fn wants(&mut self, n: usize) -> bool {
        self.pending = n;
        let kept = self.kept(n);
        if self.all {
            KEPT.with(|k| k.set(kept));
        }
        self.all || kept
    }

    fn record(&mut self, t: f64, q: &[f64], dq: &[f64], input: f64, torque: f64) {
        let n = self.pending;
        let kept = self.kept(n);
        if self.sink {
            let sample = Sample {
                step: n,
                time: t,
                q,
                dq,
                input,
                joint_torque: torque,
                outputs: None,
            };
            if let Some(p) = installed() {
                // SAFETY: as in `new`; no other reference to the sink is live during the call
                unsafe { (*p).sample(&sample, kept) };
                stop_if_asked(p);
            }
        }
        if kept && self.memory {
            self.traj.time.push(t);
            self.traj.q.push(q.to_vec());
            self.traj.dq.push(dq.to_vec());
            self.traj.input.push(input);
            self.traj.joint_torque.push(torque);
        }
    }
}

/// `SimulationError::Invalid` for `key`.
pub(crate) fn invalid(key: &'static str, reason: impl Into<String>) -> SimulationError {
    SimulationError::Invalid {
        key,
        reason: reason.into(),
    }
}

/// The checks every modal stepper makes before allocating: each array in `lengths` has the
/// model's `n` entries, the modal mass is positive, `0 < alpha <= 1`, step, duration and
/// decimation are usable (at most 1e9 steps), and the initial state is finite.
pub(crate) fn validate_common(
    n: usize,
    lengths: &[(&'static str, usize)],
    modal_mass: f64,
    order: f64,
    (step, duration, every): (f64, f64, usize),
    initial: &InitialState,
) -> Result<(), SimulationError> {
    if n == 0 {
        return Err(invalid("model", "no modes"));
    }
    for &(key, len) in lengths.iter().chain(&[
        ("initial.q", initial.q.len()),
        ("initial.dq", initial.dq.len()),
    ]) {
        if len != n {
            return Err(invalid(
                key,
                format!("has {len} entries, the model {n} modes"),
            ));
        }
    }
    if !(modal_mass > 0.0 && modal_mass.is_finite()) {
        return Err(invalid("model.modal_mass", "must be positive"));
    }
    if !(order > 0.0 && order <= 1.0) {
        return Err(invalid("joint.order", format!("{order} is not in (0, 1]")));
    }
    if !(step > 0.0 && step.is_finite()) {
        return Err(invalid("simulation.step", "must be positive"));
    }
    if !(duration >= 0.0 && duration.is_finite()) {
        return Err(invalid("simulation.duration", "must be non-negative"));
    }
    if duration / step > 1e9 {
        return Err(invalid(
            "simulation.step",
            "more than 1e9 steps: use a larger step or a shorter duration",
        ));
    }
    if every == 0 {
        return Err(invalid("output.every", "must be at least 1"));
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(&initial.q) || !finite(&initial.dq) {
        return Err(invalid("initial", "non-finite value"));
    }
    Ok(())
}
