//! One simulation run of a scenario, from the validated [`Scenario`] to a [`RunResult`]. Used
//! by `flexlink simulate` and by every run of `flexlink sweep`; the output files of a result
//! (SPEC.md "Output files") are written by [`crate::output::run_files`].

use std::time::Instant;

use crate::arm::{Arm, SampleOutputs, Series};
use crate::build::{self, BuildError};
use crate::integrate::eb_fractional::RlSuperposition;
use crate::integrate::{self, Observer};
use crate::metrics::Metrics;
use crate::model::Pole;
use crate::modes::{self, ModeSet};
use crate::output::run_files::{
    control_table, min_damping_ratio, modal_table, run_metrics, series_table, SeriesWriter,
    StreamError,
};
use crate::output::{self, Table};
use crate::poles::PoleError;
use crate::sanity;
use crate::scenario::Scenario;

/// Longest time `simulate` waits for the closed-loop poles after a run: 10 s, 20 times the
/// 0.5 s the pole finder takes for the 40-mode arm at a non-commensurate order. Past it the run
/// is reported without poles (`summary.json`'s `poles_computed: false`).
pub const POLE_BUDGET: std::time::Duration = std::time::Duration::from_secs(10);

/// Environment variable that replaces [`POLE_BUDGET`], seconds ([`pole_budget`]): the test hook
/// of the budget (`0`: no poles are waited for), and a way to give a slow search more time.
pub const POLE_BUDGET_VAR: &str = "FLEXLINK_POLE_BUDGET";

/// [`POLE_BUDGET`], or the non-negative finite seconds of [`POLE_BUDGET_VAR`] where it is set
/// (any other value is ignored).
pub fn pole_budget() -> std::time::Duration {
    std::env::var(POLE_BUDGET_VAR)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0 && *s <= 1e9)
        .map_or(POLE_BUDGET, std::time::Duration::from_secs_f64)
}

/// Receives the kept samples of a streamed run with their outputs ([`run_into`]).
pub trait KeptSink {
    /// A kept sample, in order, with the arm's outputs at it.
    fn kept(&mut self, sample: &integrate::Sample<'_>, outputs: &SampleOutputs);
    /// The controller's values at the kept sample of time `time` (closed loop).
    fn control(&mut self, _time: f64, _values: &integrate::ControlSample) {}
    /// Whether a write has failed: the run stops at once ([`integrate::SampleSink::stop`]).
    fn failed(&self) -> bool {
        false
    }
}

/// The kept sample and the controller's values at it, which a closed-loop stepper hands over
/// in either order (the sample first, or the trace first), paired up: at most one of each
/// waits.
#[derive(Debug, Default)]
struct Pairing {
    sample: Option<(f64, f64, f64)>,
    control: Option<integrate::ControlSample>,
}

impl Pairing {
    /// `(time, hub angle, tip deflection)` of a kept sample; the pair if its values came first.
    fn sample(
        &mut self,
        x: (f64, f64, f64),
    ) -> Option<((f64, f64, f64), integrate::ControlSample)> {
        match self.control.take() {
            Some(c) => Some((x, c)),
            None => {
                self.sample = Some(x);
                None
            }
        }
    }

    /// The controller's values; the pair if its sample came first.
    fn control(
        &mut self,
        c: integrate::ControlSample,
    ) -> Option<((f64, f64, f64), integrate::ControlSample)> {
        match self.sample.take() {
            Some(x) => Some((x, c)),
            None => {
                self.control = Some(c);
                None
            }
        }
    }
}

/// The closed-loop side of a streamed run: the pairing of samples and controller values, and
/// the loop metrics accumulated over them ([`LoopAccumulator`], the pushes of
/// [`Series::loop_metrics`]).
struct LoopStream {
    pairing: Pairing,
    acc: crate::control::metrics::LoopAccumulator,
    command_unit: f64,
}

/// The largest `|tip deflection|` over the kept samples and the time of the first sample that
/// reaches it ([`validity_warnings`]' fold, kept on the fly for the rotating model).
#[derive(Clone, Copy, Debug, Default)]
struct LargestDeflection {
    value: f64,
    time: f64,
}

/// The sink of a run ([`integrate::with_sink`]): the energy balance fed at every step, and
/// the streamed output of the kept samples with the estimate's shared samples and the highest
/// mode's share ([`crate::convergence::ModeShare`]), the closed loop's control rows and metrics,
/// the rotating model's validity check and the plots' bounded copy.
///
/// **Riemann-Liouville from `theta(0) != 0`** (open loop, [`superposition`]): the stepper runs
/// the Caputo problem and the sink is split: the energy balance takes the Caputo samples as
/// stepped and checks the Caputo run's balance (passive: the Riemann-Liouville run's own has
/// the singular damper power `d theta(0) t^-alpha / Gamma(1 - alpha) theta'` at `t = 0`; as in
/// memory, where the superposition corrects the trajectory after the run), and every other
/// part the corrected ones ([`Correcting`]: the writer, the metrics, the estimate's
/// shared samples, the mode share, the plots).
struct RunSink<'a> {
    arm: &'a Arm,
    energy: Option<sanity::EnergyAccumulator<'a>>,
    rl: Option<Correcting>,
    stream: Option<&'a mut dyn KeptSink>,
    shared: Option<SharedCopy>,
    share: Option<crate::convergence::ModeShare>,
    closed: Option<LoopStream>,
    largest: Option<LargestDeflection>,
    plot: Option<crate::plot::PlotCopy>,
}

impl<'a> RunSink<'a> {
    /// A sink that keeps nothing but what `energy` takes.
    fn bare(arm: &'a Arm, energy: Option<sanity::EnergyAccumulator<'a>>) -> Self {
        RunSink {
            arm,
            energy,
            rl: None,
            stream: None,
            shared: None,
            share: None,
            closed: None,
            largest: None,
            plot: None,
        }
    }

    fn streams(&self) -> bool {
        self.stream.is_some()
            || self.shared.is_some()
            || self.share.is_some()
            || self.closed.is_some()
            || self.largest.is_some()
            || self.plot.is_some()
    }
}

impl integrate::SampleSink for RunSink<'_> {
    fn every_step(&self) -> bool {
        self.energy.is_some()
    }

    fn keeps_in_memory(&self) -> bool {
        self.stream.is_none()
    }

    fn sample(&mut self, s: &integrate::Sample<'_>, kept: bool) {
        if let Some(e) = &mut self.energy {
            e.push(s.time, s.q, s.dq, s.input, s.joint_torque);
        }
        if !(kept && self.streams()) {
            return;
        }
        match self.rl.take() {
            Some(mut c) => {
                self.kept_sample(&c.correct(s));
                self.rl = Some(c);
            }
            None => self.kept_sample(s),
        }
    }

    fn control(&mut self, values: &integrate::ControlSample) {
        let paired = self
            .closed
            .as_mut()
            .and_then(|c| c.pairing.control(*values));
        if let Some(pair) = paired {
            self.control_pair(pair);
        }
    }

    fn stop(&self) -> bool {
        self.stream.as_deref().is_some_and(|s| s.failed())
    }
}

impl RunSink<'_> {
    /// A kept sample (corrected where the run is superposed) to every part but the energy
    /// balance. `O(n)` (a closed loop's pairing and metrics `O(1)`).
    fn kept_sample(&mut self, s: &integrate::Sample<'_>) {
        let o = match s.outputs {
            Some(o) => *o,
            None => match self.arm.sample_outputs(s.q, s.dq, s.joint_torque) {
                Some(o) => o,
                None => return,
            },
        };
        if let Some(out) = self.stream.as_deref_mut() {
            out.kept(s, &o);
        }
        if let Some(c) = &mut self.shared {
            c.push(s.step, o.hub_angle, o.tip_deflection);
        }
        if let Some(m) = &mut self.share {
            m.observe(s.q, o.tip_deflection);
        }
        if let Some(l) = &mut self.largest {
            if o.tip_deflection.abs() > l.value {
                *l = LargestDeflection {
                    value: o.tip_deflection.abs(),
                    time: s.time,
                };
            }
        }
        if let Some(p) = &mut self.plot {
            let values = [
                o.tip_position,
                o.tip_deflection,
                o.hub_angle,
                s.input,
                s.joint_torque,
            ];
            p.push(s.time, values, s.q, s.dq);
        }
        let paired = self
            .closed
            .as_mut()
            .and_then(|c| c.pairing.sample((s.time, o.hub_angle, o.tip_deflection)));
        if let Some(pair) = paired {
            self.control_pair(pair);
        }
    }

    /// A kept sample of a closed loop with the controller's values at it: its `control.csv`
    /// row and the loop metrics' push (the command in N m as [`Series::loop_metrics`] takes it).
    fn control_pair(
        &mut self,
        ((time, hub_angle, tip_deflection), c): ((f64, f64, f64), integrate::ControlSample),
    ) {
        if let Some(out) = self.stream.as_deref_mut() {
            out.control(time, &c);
        }
        if let Some(l) = &mut self.closed {
            l.acc.push(crate::control::metrics::LoopSample {
                time,
                hub_angle,
                tip_deflection,
                command_nm: c.command / l.command_unit,
                applied_nm: c.applied,
            });
        }
    }
}

/// The correction of a superposed run's kept samples in a [`RunSink`]
/// ([`RlSuperposition::correct`] of each, into buffers of its own: `O(n)` memory).
struct Correcting {
    rl: RlSuperposition,
    q: Vec<f64>,
    dq: Vec<f64>,
}

impl Correcting {
    fn new(rl: RlSuperposition) -> Self {
        Correcting {
            rl,
            q: Vec::new(),
            dq: Vec::new(),
        }
    }

    /// The Riemann-Liouville sample of the Caputo sample `s`.
    fn correct<'s>(&'s mut self, s: &integrate::Sample<'_>) -> integrate::Sample<'s> {
        self.q.clear();
        self.q.extend_from_slice(s.q);
        self.dq.clear();
        self.dq.extend_from_slice(s.dq);
        let mut joint_torque = s.joint_torque;
        self.rl
            .correct(s.time, &mut self.q, &mut self.dq, &mut joint_torque);
        // (a linear arm: its outputs are `Arm::sample_outputs` of the corrected state)
        integrate::Sample {
            step: s.step,
            time: s.time,
            q: &self.q,
            dq: &self.dq,
            input: s.input,
            joint_torque,
            outputs: None,
        }
    }
}

/// The superposition of the run of `sim` where it is one (eb-fractional's open loop,
/// Riemann-Liouville from `theta(0) != 0`, [`RlSuperposition::of`]: the same decision as the
/// stepper's), else `None`.
fn superposition(sim: &build::Simulation) -> Option<RlSuperposition> {
    match (&sim.arm, &sim.control) {
        (Arm::EbFractional(m), None) => RlSuperposition::of(m, &sim.initial, &sim.options),
        _ => None,
    }
}

/// The simulation stepped for the superposed run of `sim` ([`superposition`]): its Caputo run
/// ([`RlSuperposition::caputo`]), whose samples the sink corrects ([`Correcting`]); the same
/// run the stepper makes inside the superposition in memory.
fn caputo_simulation(sim: &build::Simulation) -> build::Simulation {
    let mut caputo = sim.clone();
    if let Arm::EbFractional(m) = &sim.arm {
        caputo.arm = Arm::EbFractional(RlSuperposition::caputo(m));
    }
    caputo
}

/// The poles of `arm` ([`Arm::poles`]) if they are found within `budget`; `Ok(None)` where the
/// arm is not LTI (it has none), `Err` with the reason where the search failed ([`PoleError`]'s
/// text, the pole and the check it failed) or overran `budget`. They are computed on a thread
/// of their own with the same deadline ([`Arm::try_poles_until`]): one that overruns gives up
/// within one step of the search and its answer is dropped.
pub fn poles_within(arm: &Arm, budget: std::time::Duration) -> Result<Option<Vec<Pole>>, String> {
    if !arm.is_lti() {
        return Ok(None);
    }
    let arm = arm.clone();
    let until = std::time::Instant::now() + budget;
    let (tx, rx) = std::sync::mpsc::channel();
    let spawned = std::thread::Builder::new()
        .name("poles".into())
        .spawn(move || {
            // the receiver may have given up: nothing to do then
            let _ = tx.send(arm.try_poles_until(Some(until)).map_err(|e| e.to_string()));
        });
    received(spawned.map(|_| rx), budget)
}

/// The answer of a pole thread within `budget`: the poles, the search's error, or the budget.
fn received(
    rx: std::io::Result<std::sync::mpsc::Receiver<Result<Vec<Pole>, String>>>,
    budget: std::time::Duration,
) -> Result<Option<Vec<Pole>>, String> {
    let rx = rx.map_err(|e| format!("the pole thread could not start: {e}"))?;
    match rx.recv_timeout(budget) {
        Ok(Ok(poles)) => Ok(Some(poles)),
        Ok(Err(e)) => Err(budget_or(e, budget)),
        Err(_) => Err(budget_or(PoleError::Cancelled.to_string(), budget)),
    }
}

/// A search stopped by its deadline says which budget and how to give more.
fn budget_or(reason: String, budget: std::time::Duration) -> String {
    if reason == PoleError::Cancelled.to_string() {
        format!(
            "the search did not finish within its budget of {} s (set {POLE_BUDGET_VAR} to \
             the seconds to wait)",
            budget.as_secs_f64()
        )
    } else {
        reason
    }
}

/// The poles of the continuous, unsaturated loop of `arm` and `controller`
/// ([`Arm::loop_poles`]) as [`poles_within`] gives the arm's: on a thread of their own with the
/// same deadline ([`Arm::loop_poles_until`]), so `simulate` never waits on a closed loop's
/// poles beyond [`POLE_BUDGET`] either (`summary.json`'s `poles_computed: false`). A sampled or
/// saturating loop has none (`Ok(None)`: it is not LTI, SPEC.md).
pub fn loop_poles_within(
    arm: &Arm,
    controller: &crate::control::Controller,
    budget: std::time::Duration,
) -> Result<Option<Vec<Pole>>, String> {
    if !arm.is_lti() || controller.sample_steps.is_some() || controller.limit.is_some() {
        return Ok(None);
    }
    let (arm, controller) = (arm.clone(), controller.clone());
    let until = std::time::Instant::now() + budget;
    let (tx, rx) = std::sync::mpsc::channel();
    let spawned = std::thread::Builder::new()
        .name("loop-poles".into())
        .spawn(move || {
            let _ = tx.send(arm.loop_poles_until(&controller, Some(until)));
        });
    received(spawned.map(|_| rx), budget)
}

/// The poles of a run (its loop's where it has a controller, never the arm's) within
/// [`pole_budget`], and the warning `poles not computed: <why>` where an LTI run has none
/// (issue 18 item 3: `simulate` succeeds and says so).
fn run_poles(
    arm: &Arm,
    control: Option<&crate::control::Controller>,
    warnings: &mut Vec<String>,
) -> Option<Vec<Pole>> {
    let found = match control {
        Some(c) => loop_poles_within(arm, c, pole_budget()),
        None => poles_within(arm, pole_budget()),
    };
    found.unwrap_or_else(|why| {
        warnings.push(format!("poles not computed: {why}"));
        None
    })
}

/// Environment variable that replaces the machine's available memory, bytes, in
/// [`available_memory`]: the test hook of the size check (a run is refused without allocating
/// anything), and a way to hold a run to less than the machine has.
pub const MEMORY_LIMIT_VAR: &str = "FLEXLINK_MEMORY_LIMIT";

/// Bytes a process of flexlink holds before a run's own data (the binary, the mode basis, the
/// allocator's arenas): 16 MiB, above the 6-9 MB peak RSS measured for a 10-step run.
pub const BASE_BYTES: u64 = 16 << 20;

/// The estimated peak memory of a run, bytes, by part ([`memory_estimate`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// The history sums ([`crate::fractional::history_bytes`] of the history the stepper
    /// builds, plus its weight vector where it holds one).
    pub history: u64,
    /// The kept samples: the series, and the tip/modal tables built from them.
    pub samples: u64,
    /// The energy balance's failing samples held until the run's end ([`memory_estimate_streamed`];
    /// the energy check is an accumulator and holds no copy of the run).
    pub check: u64,
    /// [`BASE_BYTES`].
    pub base: u64,
}

impl MemoryEstimate {
    /// The whole estimate.
    pub fn total(&self) -> u64 {
        self.history + self.samples + self.check + self.base
    }
}

/// The peak memory of running `sim` (of scenario `scn`), estimated from its sizes before
/// anything is allocated:
/// - history: eb-fractional `gl` one value per step, `trapezoidal` two (timoshenko-kv too),
///   `gl-state-space` the `2 m n` states of the commensurate order `k/m`, none for an integer
///   order, `exact` or the rotating model; its bytes by [`crate::fractional::history_bytes`] of
///   the mode [`HistoryMode::resolved`] picks (which counts the weights it holds), plus
///   `8 (N + 1)` for timoshenko-kv's weight vector, built whole before the soe keeps 64.
/// - samples: `N / every + 1` kept samples, each held in the series (time, `q`, `q'`, input,
///   joint torque, six outputs, four control values: `8 (2 n + 15)`) and again in the tables
///   (`tip.csv`'s row of 10 and `modal.csv`'s `2 n + 1`), four `Vec`s of 40 B overhead; the
///   series is freed before the metrics' copies and spectrum (36 B per point of the padded
///   FFT, 4 to 8 per sample) are allocated, so the larger of the two counts.
///   Measured against peak RSS (release, seed arm, default `every = 10`, `/usr/bin/time`,
///   when `simulate` ran in memory with an every-step energy copy): 1e5 steps estimate 38 MB,
///   RSS 33 MB; 1e6 66 MB, 59 MB; 1e7 513 MB, 433 MB. `simulate` now streams
///   ([`memory_estimate_streamed`]).
/// - check: none; the energy balance is an accumulator ([`sanity::EnergyAccumulator`]) and
///   holds no copy, and the error estimate compares at the kept samples.
///   The coarse run of the error estimate ([`crate::estimate`], `N / 4` steps) runs while the
///   series is held: its samples (one every `lcm(every, 4)` steps, `every` as stepped) are
///   added to the series; its history is at most the run's own, freed before it starts.
pub fn memory_estimate(scn: &Scenario, sim: &build::Simulation) -> MemoryEstimate {
    let steps = sim.options.steps() as u64;
    let n = sim.arm.coordinates() as u64;
    let history = history_estimate(scn, sim);
    let kept = steps / sim.options.every.max(1) as u64 + 2;
    // two Vec rows a sample in the series (q, q') and two in the tables: 24 B header + 16 B of
    // allocator each
    let series = 8 * (2 * n + 15) + 2 * (24 + 16);
    let tables = 8 * (10 + 2 * n + 1) + 2 * (24 + 16);
    // the metrics: three columns of tip.csv, and the spectrum of the dominant frequency
    // (metrics::dominant_frequency: size = next power of two >= 4 kept, its 16-byte buffer,
    // 8-byte magnitudes of half, and the FFT plan's twiddles, about 16 size)
    let size = (4 * kept).next_power_of_two();
    let metrics = 3 * 8 * kept + 16 * size + 4 * size + 16 * size;
    let check = 0;
    // the coarse run of the error estimate ([`crate::estimate`]) while the series is held: its
    // history is at most the run's own (freed before), its samples every lcm(every, 4) steps
    let stepped = sim.options.every.max(1) as u64;
    let r = crate::estimate::COARSENING as u64;
    let coarse = (steps / (stepped / gcd(stepped, r) * r) + 2) * series;
    MemoryEstimate {
        history,
        // the series is freed before the metrics are computed ([`run`])
        samples: kept * tables + (kept * series + coarse).max(metrics),
        check,
        base: BASE_BYTES,
    }
}

/// The peak memory of [`run_into`]'s streamed run of `sim`, estimated before anything is
/// allocated (the parts of [`memory_estimate`]; `O(1)` in the number of kept samples):
/// [`memory_estimate_streamed_with`] without plots.
pub fn memory_estimate_streamed(scn: &Scenario, sim: &build::Simulation) -> MemoryEstimate {
    memory_estimate_streamed_with(scn, sim, false)
}

/// Bytes of the plots of a streamed run ([`crate::plot::PlotCopy`] and the drawing): 5 curves
/// of at most `4 x 2000` points kept whole and as many thinned (16 B each, twice for the
/// `Vec`s' doubling: 2.6 MB), the SVG text of `tip.svg` (about 30 B a drawn point, built and
/// then copied once by the width rewrite: 2.4 MB) and of `link.svg` (200 frames of 41 points:
/// 0.3 MB), 6 MiB in all; the frames' modal rows are counted apart (`8 (2 n + 1)` B each).
pub const PLOT_BYTES: u64 = 6 << 20;

/// [`memory_estimate_streamed`], with `plots` the bounded copy the plots are drawn from
/// ([`PLOT_BYTES`] and `200` frames of `modal.csv` rows). Any run that streams ([`streams`]:
/// open and closed loops, the rotating model):
/// - history: as [`memory_estimate`], the rotating model's fractional damper included, plus
///   that of the error estimate's coarse run of `N / r` steps, which runs beside the run
///   ([`SharedCopy`]);
/// - samples: the metrics' bounded copy (3 columns of at most
///   [`crate::metrics::METRIC_SAMPLES`] values, twice while a copy is halved) and the spectrum
///   of the dominant frequency over it (36 B per point of the padded FFT, as in
///   [`memory_estimate`]), the 8 KiB buffers of `tip.csv`, `modal.csv` and a closed loop's
///   `control.csv`; the error estimate's channel of [`COARSE_CHANNEL`] coarse samples and
///   its thread's stack (256 KiB touched) ([`SharedCopy`]); the plots' copy. A closed loop's pairing of samples and controller
///   values and its loop metrics are `O(1)` ([`crate::control::metrics::LoopAccumulator`]).
/// - check: the energy balance's failing samples (at most 2 [`sanity::MAX_CANDIDATES`] of
///   24 B; none in a valid run);
/// - base: [`BASE_BYTES`].
///
/// A superposed Riemann-Liouville run ([`superposition`]) is its Caputo run (the same parts)
/// plus the exact response it corrects the samples with, not counted: `8 + 16 (n + 1)` B per
/// cut node, 2288 nodes (0.2 MB) for the seed arm at 1e7 steps (`cargo bench --bench memory`,
/// `rl`: peak RSS 36.6 MB, estimate 45.4 MB).
///
/// Measured against peak RSS (release, seed arm, default `every = 10`, `wait4` of the child,
/// `cargo bench --bench memory`): 1e5 steps estimate 30.1 MB, RSS 12.7 MB (2.36x); 1e6
/// 43.9 MB, 34.7 MB (1.26x); 1e7 45.4 MB, 35.5 MB (1.28x); 1e8 45.4 MB, 35.7 MB (1.27x); a PD
/// loop at 1e7 steps 45.4 MB, 35.8 MB (`every = 1`: 35.7 MB); the spin-up at 3e5 steps kept
/// every step 45.4 MB, 35.2 MB; `--plot --animate` at 1e6 steps 50.3 MB, 35.1 MB (1.43x);
/// eb-fractional's step-free `exact`, 1e6 output samples (`every = 1`, `/usr/bin/time -v`):
/// 45.1 MB (no history, no coarse run), 35.1 MB (1.28x; 452 MB in memory before). The
/// margin is mostly the base (the process holds 6-9 MB before a run) and the balance's
/// candidate room, which a valid run does not use.
pub fn memory_estimate_streamed_with(
    scn: &Scenario,
    sim: &build::Simulation,
    plots: bool,
) -> MemoryEstimate {
    let steps = sim.options.steps() as u64;
    let every = sim.options.every.max(1) as u64;
    let kept = steps / every + 2;
    let copy = kept.min(crate::metrics::METRIC_SAMPLES as u64);
    let size = (4 * copy).next_power_of_two();
    let files = if sim.control.is_some() { 3 } else { 2 };
    let metrics = 2 * 3 * 8 * copy + 36 * size + files * 8192;
    // the estimate's coarse run beside the run: its channel, its thread (the stack it
    // touches), its history (that of N / r steps) and the buffers of its stepper
    let (shared, coarse_history) = match coarse_simulation(sim) {
        Some((coarse, _, _)) => (
            COARSE_CHANNEL as u64 * 32 + (256 << 10),
            history_estimate(scn, &coarse),
        ),
        None => (0, 0),
    };
    let n = sim.arm.coordinates() as u64;
    let plot = if plots {
        PLOT_BYTES + crate::plot::LINK_FRAMES as u64 * (8 * (2 * n + 3) + 2 * (24 + 16))
    } else {
        0
    };
    let check = 2 * 24 * sanity::MAX_CANDIDATES as u64;
    MemoryEstimate {
        history: history_estimate(scn, sim) + coarse_history,
        samples: metrics + shared + plot,
        check,
        base: BASE_BYTES,
    }
}

/// The memory this process may still use, bytes: [`MEMORY_LIMIT_VAR`] if set, else the smaller
/// of `MemAvailable` of `/proc/meminfo` and the room left under the cgroup's limit
/// (`memory.max - memory.current` of cgroup v2, `memory.limit_in_bytes - memory.usage_in_bytes`
/// of v1); `None` where none of these can be read (the check is then skipped).
pub fn available_memory() -> Option<u64> {
    if let Ok(v) = std::env::var(MEMORY_LIMIT_VAR) {
        return v.trim().parse().ok();
    }
    let read = |p: &str| std::fs::read_to_string(p).ok();
    let num = |p: &str| read(p).and_then(|s| s.trim().parse::<u64>().ok());
    let meminfo = read("/proc/meminfo").and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let v2 = num("/sys/fs/cgroup/memory.max")
        .zip(num("/sys/fs/cgroup/memory.current"))
        .map(|(max, cur)| max.saturating_sub(cur));
    let v1 = num("/sys/fs/cgroup/memory/memory.limit_in_bytes")
        .zip(num("/sys/fs/cgroup/memory/memory.usage_in_bytes"))
        .map(|(max, cur)| max.saturating_sub(cur));
    [meminfo, v2, v1].into_iter().flatten().min()
}

/// Refuse a run whose estimate does not fit in `available` bytes (none: not checked).
///
/// # Errors
/// [`RunError::TooLarge`] with the estimate and what to change.
pub fn check_fits(estimate: &MemoryEstimate, available: Option<u64>) -> Result<(), RunError> {
    match available {
        Some(avail) if estimate.total() > avail => Err(RunError::TooLarge {
            estimate: *estimate,
            available: avail,
        }),
        _ => Ok(()),
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

fn mb(b: u64) -> f64 {
    b as f64 / 1e6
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
    /// The run would not fit in the available memory (refused before it starts: exit 2).
    #[error("the run needs about {:.1} MB (history {:.1} MB, kept samples {:.1} MB, error-estimate copy {:.1} MB, base {:.1} MB) and {:.1} MB are available; use a larger output.every (fewer kept samples), a larger simulation.step or a shorter simulation.duration, or simulation.history = \"fast\" or \"soe\" (bounded memory) instead of \"direct\" or \"fft\"", mb(estimate.total()), mb(estimate.history), mb(estimate.samples), mb(estimate.check), mb(estimate.base), mb(*available))]
    TooLarge {
        /// The estimate.
        estimate: MemoryEstimate,
        /// Bytes available.
        available: u64,
    },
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
    /// Warnings on the validity of the result (`summary.json` `warnings`, stderr).
    pub warnings: Vec<String>,
    /// The a-posteriori estimate of the time-discretisation error relative to peak
    /// ([`crate::estimate::estimated_error`]; `summary.json` `estimated_error`, `null` where
    /// none can be taken).
    pub estimated_error: Option<f64>,
    /// The highest mode's share of the peak tip deflection ([`crate::convergence`];
    /// `summary.json` `highest_mode_share`, `null` where there is none).
    pub highest_mode_share: Option<f64>,
}

/// Run a scenario. `observer` sees the stepping (progress). The builder makes the model
/// ([`build::simulation`]); the model interface ([`crate::arm::Arm`]) steps it and gives its
/// poles (`None` where the arm is not LTI: `modes --spin` gives the constant-rate modes of the
/// rotating model).
///
/// Before anything is returned the run is checked ([`crate::sanity`]): every value of the
/// tables and metrics finite, and the energy balance of the model within its tolerance (of
/// the Caputo run a superposed Riemann-Liouville run is made of, [`superposition`]); the
/// poles get at most [`POLE_BUDGET`] ([`poles_within`]).
pub fn run(scn: &Scenario, observer: &mut dyn Observer) -> Result<RunResult, RunError> {
    let started = Instant::now();
    let sim = build::simulation(scn)?;
    check_fits(&memory_estimate(scn, &sim), available_memory())?;
    // the energy balance needs every step (kept samples alias the high modes): an accumulator
    // fed at every step ([`sanity::EnergyAccumulator`]), open and closed loops alike (a closed
    // loop's input is the total hub torque, controller included, so the controller's work
    // `u theta'` is counted as input; its controller values are recorded at the kept samples
    // only, [`integrate::record_control`])
    // (not for eb-fractional's open-loop step-free `exact`: its samples are the output times
    // only; its closed loop steps)
    let checked = !step_free(&sim);
    let samples = sim.options.steps() + 1;
    // (Riemann-Liouville from theta(0) != 0 superposed: the samples the balance takes are
    // those of the Caputo run inside the superposition, whose balance is checked; the
    // Riemann-Liouville run's own has a singular damper power at t = 0)
    let caputo = superposition(&sim).map(|_| caputo_simulation(&sim));
    let balanced = caputo.as_ref().map_or(&sim.arm, |c| &c.arm);
    let mut sink = RunSink::bare(
        &sim.arm,
        checked
            .then(|| {
                sanity::EnergyAccumulator::of(
                    balanced,
                    sim.options.method,
                    scn.simulation.step,
                    samples,
                )
            })
            .flatten(),
    );
    // (a sink without a stream never stops the run)
    let series = integrate::with_sink(&mut sink, || sim.run(observer)).unwrap_or(Err(
        integrate::SimulationError::Invalid {
            key: "output",
            reason: "the run was stopped".into(),
        },
    ))?;
    let RunSink { energy, .. } = sink;
    // the a-posteriori error estimate against a run at 4 h ([`crate::estimate`]), at the
    // samples the user keeps (the coarse run records only those)
    let estimated_error = crate::estimate::estimated_error(&sim, &series);
    if let Some(e) = energy {
        e.finish()?;
    } else if sim.options.every == 1 {
        // (step-free `exact` kept at every step: its trajectory is the balance's input)
        sanity::check_energy(
            &sim.arm,
            &series.modal,
            sim.options.method,
            scn.simulation.step,
        )?;
    }
    let highest_mode_share = crate::convergence::highest_mode_share(&sim.arm, &series);
    let mut warnings = validity_warnings(&sim.arm, &series);
    warnings.extend(crate::estimate::warning(
        estimated_error,
        sim.options.step,
        crate::estimate::run_order(&sim),
    ));
    warnings.extend(shaper_warnings(&sim, scn.simulation.duration));
    let tip = series_table(&series);
    let control = control_table(&series);
    let modal = modal_table(&series.modal);
    sanity::finite_table(&tip, "tip.csv")?;
    sanity::finite_table(&modal, "modal.csv")?;
    let steps = series.steps();
    let loop_metrics = sim
        .control
        .as_ref()
        .and_then(|c| series.loop_metrics(c, sim.reference.value(scn.simulation.duration)));
    // the series is copied into the tables: free it before the metrics' spectrum is allocated
    drop(series);
    // a closed loop's poles are its own (none where it is sampled or saturates), never the arm's
    let poles = run_poles(&sim.arm, sim.control.as_ref(), &mut warnings);
    let mut metrics = run_metrics(scn, &tip, poles.as_deref());
    if let Some(l) = loop_metrics {
        metrics = metrics.with_loop(l);
    }
    finite_metrics(&metrics)?;
    Ok(RunResult {
        scenario: scn.clone(),
        modes: sim.modes,
        poles,
        method: sim.options.method.name(),
        tip,
        modal,
        control,
        metrics,
        steps,
        wall_s: started.elapsed().as_secs_f64(),
        warnings,
        estimated_error,
        highest_mode_share,
    })
}

/// Warnings on `control.shaper` (accepted, but without the effect asked, audit item 4): the
/// shaped signal (the reference of a closed loop, else the open-loop input) is zero, so there
/// is nothing to shape; or the shaper's last impulse `t_n` falls after the run's end
/// `duration`, so the shaped signal never reaches its value within the run (`sum A_i = 1` only
/// once every impulse has arrived).
fn shaper_warnings(sim: &build::Simulation, duration: f64) -> Vec<String> {
    let shaped = if sim.control.is_some() {
        &sim.reference
    } else {
        &sim.input
    };
    let crate::input::Input::Shaped { base, impulses } = shaped else {
        return Vec::new();
    };
    let mut w = Vec::new();
    if matches!(**base, crate::input::Input::None) {
        w.push(if sim.control.is_some() {
            "control.shaper has no effect: the loop has no [reference] to shape".to_owned()
        } else {
            "control.shaper has no effect: the open-loop run has no [input] to shape".to_owned()
        });
    } else if let Some(&(last, _)) = impulses.last() {
        if last > duration {
            w.push(format!(
                "control.shaper's last impulse is at t = {last:.6} s, after the run's end \
                 (simulation.duration = {duration} s): the shaped signal never reaches its \
                 value within the run; give a longer simulation.duration"
            ));
        }
    }
    w
}

/// The rotating-frame model's validity check: its largest tip deflection against
/// [`crate::model::rotating::VALID_DEFLECTION`] of the length.
fn validity_warnings(arm: &Arm, series: &Series) -> Vec<String> {
    let Arm::Rotating(m) = arm else {
        return Vec::new();
    };
    let (k, w) = series
        .tip_deflection
        .iter()
        .enumerate()
        .fold(
            (0, 0.0f64),
            |(k, w), (j, v)| if v.abs() > w { (j, v.abs()) } else { (k, w) },
        );
    crate::model::rotating::validity_warning(
        w,
        series.time().get(k).copied().unwrap_or(0.0),
        m.length,
    )
    .into_iter()
    .collect()
}

/// The metrics `summary.json` reports as numbers must be finite.
fn finite_metrics(metrics: &Metrics) -> Result<(), RunError> {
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
    Ok(())
}

/// Whether `run_into` streams the run of `sim`: every run does. A closed loop (every
/// closed-loop stepper hands its kept samples and controller values to the recorder), an open
/// loop on an arm whose stepper hands every sample to the recorder ([`Arm::streams`]),
/// eb-fractional's step-free `exact` ([`step_free`]), and its Riemann-Liouville run from
/// `theta(0) != 0`, whose Caputo run hands its samples to the recorder and whose sink corrects
/// them ([`superposition`], [`Correcting`]; where the superposition is not available the
/// stepper's own term is stepped, which streams).
pub fn streams(sim: &build::Simulation) -> bool {
    let superposed = sim.control.is_none()
        && matches!(sim.arm, Arm::EbFractional(_))
        && sim.options.method != integrate::Method::Exact;
    sim.control.is_some()
        || step_free(sim)
        || superposed
        || sim.arm.streams(&sim.initial, sim.options.method)
}

/// Whether `sim` is eb-fractional's open-loop step-free `exact` run
/// ([`crate::exact::simulate`]): its samples are the output times only, each handed to a
/// streaming sink as it is evaluated (its closed loop steps).
fn step_free(sim: &build::Simulation) -> bool {
    sim.control.is_none()
        && sim.options.method == integrate::Method::Exact
        && matches!(sim.arm, Arm::EbFractional(_))
}

/// Run a scenario and write its set of files into `dir` (as [`RunResult::write`]), the time
/// series streamed: `tip.csv` and `modal.csv` are written into the set's fresh temporary
/// folder as the samples are stepped ([`SeriesWriter`]), the metrics accumulated on the way
/// ([`crate::metrics::MetricsAccumulator`]), the energy balance fed at every step, then the
/// other files written and the set swapped in ([`output::write_set`]: all-new or all-old,
/// also when the run fails or is interrupted midway). Memory does not grow with the number of
/// kept samples: the error estimate's coarse run runs beside it and is compared in lockstep
/// ([`SharedCopy`]). The result holds the metrics and
/// everything of `summary.json`, but its `tip` and `modal` tables only their headers.
///
/// A closed loop streams `control.csv` too, its loop metrics accumulated on the way; the
/// rotating model streams from its own recorder. A write that fails stops the run at that
/// sample ([`integrate::SampleSink::stop`]): the error names the file, the OS error and the
/// time, and the folder keeps its old set. eb-fractional's step-free `exact` streams its output
/// times as they are evaluated ([`crate::exact::simulate`]). Riemann-Liouville from
/// `theta(0) != 0` in open loop streams its Caputo run, each kept sample corrected by the sink
/// before it is written ([`superposition`], [`RunSink`]); the estimate's coarse run is
/// corrected the same way by its own step's response. A run that does not stream
/// ([`streams`]: none today) would be [`run`] in memory and written.
///
/// # Errors
/// As [`run`], and [`RunError::Output`] for a file that cannot be written (the folder is then
/// as before).
pub fn run_into(
    scn: &Scenario,
    observer: &mut dyn Observer,
    dir: &std::path::Path,
) -> Result<RunResult, RunError> {
    run_into_with(scn, observer, dir, (false, false))
}

/// [`run_into`], and with `plots.0` also `tip.svg` and `modes.svg`, with `plots.1` (and
/// `plots.0`) `link.svg`, as [`RunResult::write_with`]: a streamed run draws them from the
/// bounded copy built while it streams ([`crate::plot::PlotCopy`]: per pixel column of the
/// time axis the first, smallest, largest and last sample of each drawn column, and the
/// animation's frames), the same figures as from the whole series.
///
/// # Errors
/// As [`run_into`]; a plot that cannot be drawn is [`RunError::Output`] (the folder is then
/// as before).
pub fn run_into_with(
    scn: &Scenario,
    observer: &mut dyn Observer,
    dir: &std::path::Path,
    plots: (bool, bool),
) -> Result<RunResult, RunError> {
    let started = Instant::now();
    let sim = build::simulation(scn)?;
    if !streams(&sim) {
        let result = run(scn, observer)?;
        result.write_with(dir, plots.0, plots.1)?;
        return Ok(result);
    }
    check_fits(
        &memory_estimate_streamed_with(scn, &sim, plots.0),
        available_memory(),
    )?;
    let mut outcome = None;
    let written = output::write_set(dir, |d| {
        match stream(scn, &sim, observer, d, started, plots.0) {
            Ok((result, plot)) => {
                // drawn before the other files are written (as `write_with`), written after
                let svgs = match &plot {
                    Some(p) => result.plots(Some(p), plots.1)?,
                    None => Vec::new(),
                };
                for (name, text) in result.other_files()? {
                    output::write_new(d, name, |w| w.write_all(text.as_bytes()))?;
                }
                for (name, text) in &svgs {
                    output::write_new(d, name, |w| w.write_all(text.as_bytes()))?;
                }
                outcome = Some(Ok(result));
                Ok(())
            }
            Err(RunError::Output(e)) => Err(e),
            Err(e) => {
                outcome = Some(Err(e));
                // (not reported: the run's own error is)
                Err(output::OutputError::Io {
                    path: d.to_owned(),
                    reason: "the run failed".into(),
                })
            }
        }
    });
    match outcome {
        Some(Err(e)) => Err(e),
        Some(Ok(result)) => written.map(|()| result).map_err(RunError::from),
        None => Err(written.err().map_or_else(
            || {
                RunError::Output(output::OutputError::Io {
                    path: dir.to_owned(),
                    reason: "nothing was written".into(),
                })
            },
            RunError::from,
        )),
    }
}

/// The streamed run of [`run_into`] into the fresh folder `d` (with `plots`, the plots' bounded
/// copy is built on the way and returned with the result). Work `O(N)` for `N` steps besides
/// the stepper's own, memory independent of `N` (the estimate's coarse run beside it).
fn stream(
    scn: &Scenario,
    sim: &build::Simulation,
    observer: &mut dyn Observer,
    d: &std::path::Path,
    started: Instant,
    plots: bool,
) -> Result<(RunResult, Option<crate::plot::PlotCopy>), RunError> {
    let every = sim.options.every;
    let steps = sim.options.steps();
    let dt = scn.simulation.step * scn.output.every as f64;
    let control = sim.control.as_ref();
    let mut writer = SeriesWriter::create(
        d,
        sim.arm.coordinates(),
        &sim.sensors,
        dt,
        control.is_some(),
    )?;
    // the energy balance at every step, of open and closed loops ([`run`]: a closed loop's
    // input is the total hub torque, the controller's work counted); of the step-free `exact`
    // only where it keeps every step (its samples are the output times), as [`run`]'s balance
    // over its trajectory
    // Riemann-Liouville from theta(0) != 0: the Caputo run stepped, its kept samples corrected
    // by the sink; the energy balance takes them as stepped and is the Caputo run's, as in
    // memory ([`run`])
    let rl = superposition(sim);
    let caputo = rl.as_ref().map(|_| caputo_simulation(sim));
    let stepping = caputo.as_ref().unwrap_or(sim);
    let energy = (!step_free(sim) || every == 1)
        .then(|| {
            sanity::EnergyAccumulator::of(
                &stepping.arm,
                sim.options.method,
                scn.simulation.step,
                steps + 1,
            )
        })
        .flatten();
    let mut sink = RunSink {
        arm: &sim.arm,
        energy,
        rl: rl.map(Correcting::new),
        stream: Some(&mut writer),
        shared: Some(SharedCopy::new(sim)),
        share: crate::convergence::ModeShare::of(&sim.arm),
        closed: control.map(|c| LoopStream {
            pairing: Pairing::default(),
            acc: crate::control::metrics::LoopAccumulator::new(
                sim.reference.value(scn.simulation.duration),
                c.limit,
                c.motor.then_some(c.command_unit),
            ),
            command_unit: c.command_unit,
        }),
        largest: matches!(sim.arm, Arm::Rotating(_)).then(LargestDeflection::default),
        plot: plots.then(|| {
            crate::plot::PlotCopy::new(kept_count(steps, every), steps as f64 * sim.options.step)
        }),
    };
    let stepped = integrate::with_sink(&mut sink, || stepping.run(observer));
    let RunSink {
        energy,
        shared,
        share,
        closed,
        largest,
        plot,
        ..
    } = sink;
    let stepped = match stepped {
        Ok(stepped) => stepped?,
        // the sink stopped the run: a file could not be written (the writer says which)
        Err(integrate::Stopped) => {
            return Err(match writer.finish() {
                Err(StreamError::Output(e)) => RunError::Output(e),
                Err(StreamError::Sanity(e)) => RunError::Sanity(e),
                Ok(_) => RunError::Output(output::OutputError::Io {
                    path: d.to_owned(),
                    reason: "the run was stopped".into(),
                }),
            });
        }
    };
    let estimated_error = shared.and_then(|c| c.estimate(sim));
    let highest_mode_share = share.and_then(|m| m.share());
    if let Some(e) = energy {
        e.finish()?;
    }
    let accumulated = writer.finish().map_err(|e| match e {
        StreamError::Output(e) => RunError::Output(e),
        StreamError::Sanity(e) => RunError::Sanity(e),
    })?;
    let mut warnings: Vec<String> = match (&sim.arm, largest) {
        (Arm::Rotating(m), Some(l)) => {
            crate::model::rotating::validity_warning(l.value, l.time, m.length)
                .into_iter()
                .collect()
        }
        _ => Vec::new(),
    };
    warnings.extend(crate::estimate::warning(
        estimated_error,
        sim.options.step,
        crate::estimate::run_order(sim),
    ));
    warnings.extend(shaper_warnings(sim, scn.simulation.duration));
    // a closed loop's poles are its own (none where it is sampled or saturates), never the arm's
    let poles = run_poles(&sim.arm, control, &mut warnings);
    let mut metrics = accumulated.finish(min_damping_ratio(poles.as_deref()));
    if let Some(l) = closed {
        metrics = metrics.with_loop(l.acc.finish());
    }
    finite_metrics(&metrics)?;
    let result = RunResult {
        scenario: scn.clone(),
        modes: sim.modes.clone(),
        poles,
        method: sim.options.method.name(),
        tip: Table::of(crate::output::columns::tip::COLUMNS),
        modal: Table::new(crate::output::columns::modal_header(sim.arm.coordinates())),
        control: control.map(|_| Table::of(crate::output::columns::control::COLUMNS)),
        metrics,
        steps: stepped.steps(),
        wall_s: started.elapsed().as_secs_f64(),
        warnings,
        estimated_error,
        highest_mode_share,
    };
    Ok((result, plot))
}

/// The number of kept samples of a run of `steps` steps kept every `every`: the multiples of
/// `every` from 0, and the last step where it is not one.
pub fn kept_count(steps: usize, every: usize) -> usize {
    let every = every.max(1);
    steps / every + 1 + usize::from(!steps.is_multiple_of(every))
}

/// The coarse run of the error estimate of `sim` ([`crate::estimate`]: `N / r` steps of
/// `r h`, kept every `lcm(every, r) / r` coarse steps, a sampled controller's period in coarse
/// steps; a closed loop's every [`crate::estimate::loop_thinning`] times that:
/// [`crate::estimate::coarse_simulation`], the same run as the in-memory estimate's), or
/// `None` where no estimate is taken by a coarse run beside this one (a step-free run, a
/// sampled loop without a coarsening, fewer than 2 coarse steps, or too few shared samples:
/// [`crate::estimate::too_few_shared`], estimated by two coarse runs at the end instead).
fn coarse_simulation(sim: &build::Simulation) -> Option<(build::Simulation, usize, usize)> {
    let (r, lcm) = coarse_grid(sim)?;
    let steps = sim.options.steps();
    if crate::estimate::too_few_shared(steps, lcm) {
        return None;
    }
    // (a closed loop's coarse run records a sub-grid of the compared samples)
    let m = crate::estimate::loop_thinning(sim, steps, lcm);
    let coarse = crate::estimate::coarse_simulation(sim, r, lcm / r * m)?;
    Some((coarse, r, lcm))
}

/// The coarsening `r` of the error estimate of `sim` and the fine steps `lcm(every, r)` at
/// which the run and its coarse run share samples; `None` where no estimate is taken by a
/// coarse run (a step-free run, a sampled loop without a coarsening).
fn coarse_grid(sim: &build::Simulation) -> Option<(usize, usize)> {
    crate::estimate::run_order(sim)?;
    let r = crate::estimate::coarsening(sim)?;
    let every = sim.options.every.max(1);
    Some((r, every / gcd(every as u64, r as u64) as usize * r))
}

/// Coarse samples in flight between the coarse run's thread and the fine run
/// ([`SharedCopy`]): at most this many (24 B each).
const COARSE_CHANNEL: usize = 1024;

/// The error estimate of a streamed run ([`crate::estimate::estimated_error`]'s numbers),
/// taken in lockstep with the run: the coarse run at `r h` runs on a thread of its own
/// ([`coarse_simulation`]) and sends its kept samples (fine step index `k = round(t / h)`,
/// hub angle, tip deflection) through a channel of [`COARSE_CHANNEL`]; the fine run, at each
/// kept sample the comparison uses (`k` a multiple of `lcm(every, r)`, or the last step: the
/// coarse samples the in-memory comparison finds in the fine series), takes the coarse samples
/// up to `k` and keeps `max |y_h - y_rh|` per output, and the peaks `max |y_h|` over all kept
/// samples. Memory `O(1)` whatever `N` (the channel, and the coarse run's own history, at most
/// that of `N / r` steps); the coarse run, `1 / r` of the work, runs beside the fine one.
/// A fine run that fails drops the receiver, and the coarse run stops at its next sample.
#[derive(Debug)]
struct SharedCopy {
    steps: usize,
    lcm: usize,
    r: usize,
    peak: [f64; 2],
    diff: [f64; 2],
    coarse: Option<CoarseThread>,
    /// A coarse sample received beyond the fine run's current step.
    pending: Option<(usize, [f64; 2])>,
}

/// The coarse run's thread and the receiving end of its samples.
#[derive(Debug)]
struct CoarseThread {
    rx: Option<std::sync::mpsc::Receiver<(usize, [f64; 2])>>,
    handle: std::thread::JoinHandle<bool>,
}

impl SharedCopy {
    /// Start the coarse run of `sim` (where an estimate is taken by one).
    fn new(sim: &build::Simulation) -> Self {
        let steps = sim.options.steps();
        let coarse = coarse_simulation(sim).and_then(|(coarse, r, lcm)| {
            let h = sim.options.step;
            let (tx, rx) = std::sync::mpsc::sync_channel(COARSE_CHANNEL);
            let handle = std::thread::Builder::new()
                .name("estimate".into())
                .spawn(move || {
                    let mut send = CoarseSend {
                        tx,
                        h,
                        closed: false,
                    };
                    // (superposed as the fine run, with the coarse step's own response)
                    let rl = superposition(&coarse);
                    let caputo = rl.as_ref().map(|_| caputo_simulation(&coarse));
                    let stepping = caputo.as_ref().unwrap_or(&coarse);
                    let mut sink = RunSink::bare(&coarse.arm, None);
                    sink.rl = rl.map(Correcting::new);
                    sink.stream = Some(&mut send);
                    let ran = integrate::with_sink(&mut sink, || {
                        stepping.run(&mut integrate::NoObserver)
                    });
                    matches!(ran, Ok(Ok(_)))
                })
                .ok()?;
            Some((
                CoarseThread {
                    rx: Some(rx),
                    handle,
                },
                r,
                lcm,
            ))
        });
        let (coarse, r, lcm) = match coarse {
            Some((c, r, lcm)) => (Some(c), r, lcm),
            None => (None, crate::estimate::COARSENING, usize::MAX),
        };
        SharedCopy {
            steps,
            lcm,
            r,
            peak: [0.0; 2],
            diff: [0.0; 2],
            coarse,
            pending: None,
        }
    }

    /// A kept sample of step `k`.
    fn push(&mut self, k: usize, hub_angle: f64, tip_deflection: f64) {
        let v = [hub_angle, tip_deflection];
        self.peak = [self.peak[0].max(v[0].abs()), self.peak[1].max(v[1].abs())];
        if !(k == self.steps || k.is_multiple_of(self.lcm)) {
            return;
        }
        let Some(rx) = self.coarse.as_mut().and_then(|c| c.rx.as_ref()) else {
            return;
        };
        loop {
            let next = match self.pending.take() {
                Some(c) => c,
                None => match rx.recv() {
                    Ok(c) => c,
                    // the coarse run has ended
                    Err(_) => return,
                },
            };
            match next.0.cmp(&k) {
                // a coarse sample the fine run does not keep
                std::cmp::Ordering::Less => continue,
                std::cmp::Ordering::Equal => {
                    let c = next.1;
                    self.diff[0] = self.diff[0].max((v[0] - c[0]).abs());
                    self.diff[1] = self.diff[1].max((v[1] - c[1]).abs());
                    return;
                }
                std::cmp::Ordering::Greater => {
                    self.pending = Some(next);
                    return;
                }
            }
        }
    }

    /// The estimate of [`crate::estimate::estimated_error`] (`r` of its coarsening):
    /// `max_o max_t |y_h - y_rh| / ((r^p - 1) peak_o)` over the coarse samples the fine run
    /// kept, the same numbers as the in-memory comparison; `None` where the coarse run failed.
    fn estimate(mut self, sim: &build::Simulation) -> Option<f64> {
        let Some(p) = crate::estimate::run_order(sim) else {
            return Some(crate::estimate::EXACT_ACCURACY);
        };
        if let Some((_, lcm)) = coarse_grid(sim) {
            if crate::estimate::too_few_shared(self.steps, lcm) {
                // (no coarse run beside this one: [`coarse_simulation`])
                return crate::estimate::estimated_error_by_coarse_pair(sim, self.peak);
            }
        }
        let mut coarse = self.coarse.take()?;
        // (the last fine sample has drained the coarse run's samples: it has ended)
        drop(coarse.rx.take());
        if !coarse.handle.join().unwrap_or(false) {
            return None;
        }
        let denominator = (self.r as f64).powi(p) - 1.0;
        let mut worst = 0.0f64;
        for (d, peak) in self.diff.iter().zip(self.peak) {
            if peak == 0.0 {
                continue;
            }
            worst = worst.max(d / (denominator * peak));
        }
        Some(worst)
    }
}

/// The coarse run's side of [`SharedCopy`]: its kept samples sent to the fine run; a closed
/// channel (the fine run has ended or failed) stops the coarse run.
struct CoarseSend {
    tx: std::sync::mpsc::SyncSender<(usize, [f64; 2])>,
    h: f64,
    closed: bool,
}

impl KeptSink for CoarseSend {
    fn kept(&mut self, s: &integrate::Sample<'_>, o: &SampleOutputs) {
        let k = (s.time / self.h).round() as usize;
        if self.tx.send((k, [o.hub_angle, o.tip_deflection])).is_err() {
            self.closed = true;
        }
    }

    fn failed(&self) -> bool {
        self.closed
    }
}

/// The history sums of the run of `sim` ([`memory_estimate`]), bytes.
fn history_estimate(scn: &Scenario, sim: &build::Simulation) -> u64 {
    use crate::fractional::{commensurate_order, history_bytes, HistoryMode};
    // (HistoryMode::resolved picks soe or the FFT for the GL weights)
    use crate::integrate::Method;
    let steps = sim.options.steps() as u64;
    let n = sim.arm.coordinates() as u64;
    let alpha = scn.joint.order;
    let fractional = alpha > 0.0 && alpha < 1.0 && scn.joint.damping != 0.0;
    let mode = sim.options.history;
    let gl_history = |dim: u64, weights: bool| {
        let m = mode.resolved(steps as usize + 1, true);
        history_bytes(steps + 1, dim, m) + if weights { 8 * (steps + 2) } else { 0 }
    };
    match (&sim.arm, sim.options.method) {
        _ if !fractional => 0,
        (Arm::EbFractional(_), Method::Gl) => gl_history(1, false),
        (Arm::EbFractional(_), Method::Trapezoidal) => gl_history(2, false),
        // timoshenko-kv passes the whole weight vector in, also where it keeps only NEAR
        (Arm::TimoshenkoKv(_), Method::Trapezoidal) => gl_history(2, true),
        // the nonlinear model's damper: two values a step, and its starting weights' vector
        // of `N + 1` trapezoidal weights where the hub starts turning
        (Arm::Rotating(_), Method::ImplicitMidpoint) => gl_history(2, true),
        (Arm::EbFractional(_), Method::GlStateSpace) => {
            let m = commensurate_order(alpha, 10).map_or(1, |(_, m)| u64::from(m));
            history_bytes(steps + 1, 2 * m * n, HistoryMode::Fft)
        }
        _ => 0,
    }
}
