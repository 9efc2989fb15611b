//! `[simulation]`: duration, step, method and the method's options.

use super::{choice, not_for, positive, Checked, Ctx};
use crate::fractional::{commensurate_order, MAX_STATE_SPACE_DENOMINATOR};
use crate::scenario::raw::RawSimulation;
use crate::scenario::{
    Derivative, Dynamics, HistoryMode, InputKind, MethodChoice, ModelKind, Scenario, Simulation,
    MAX_STATE_SPACE_STATES, MAX_STEPS, MAX_STEP_STATES,
};

/// `[simulation]`: `duration` and `step` positive (defaults 5 s, 1e-4 s), step at most the
/// duration and `duration / step` a whole number (within `1e-9` relative: a run takes
/// `round(duration / step)` steps and so ends exactly at the duration); a method of the model; at most [`MAX_STEPS`] steps and [`MAX_STEP_STATES`]
/// state values of history, estimated from the joint order and the number of coordinates
/// (`order_coordinates`, skipped when `[joint]`, `[hub]` or `[modes]` is in error).
pub(super) fn simulation(
    ctx: &Ctx,
    raw: Option<RawSimulation>,
    model: ModelKind,
    order_coordinates: Option<(f64, usize)>,
) -> Checked<Simulation> {
    let eb = model == ModelKind::EbFractional;
    let (duration, step, method, derivative, history, dynamics, stiffening) = match raw {
        None => (None, None, None, None, None, None, None),
        Some(s) => (
            s.duration,
            s.step,
            s.method,
            s.derivative,
            s.history,
            s.dynamics,
            s.geometric_stiffening,
        ),
    };
    not_for(ctx, "simulation.dynamics", eb && dynamics.is_some(), model)?;
    not_for(
        ctx,
        "simulation.geometric_stiffening",
        eb && stiffening.is_some(),
        model,
    )?;
    let duration = positive(ctx, "simulation.duration", duration).map(|d| d.unwrap_or(5.0));
    let step = positive(ctx, "simulation.step", step).map(|s| s.unwrap_or(1.0e-4));
    let methods: Vec<(MethodChoice, &str)> = MethodChoice::ALL
        .iter()
        .copied()
        .filter(|(m, _)| match model {
            ModelKind::EbFractional => true,
            ModelKind::TimoshenkoKv => !matches!(m, MethodChoice::GlStateSpace | MethodChoice::Gl),
        })
        .collect();
    let method = choice(
        ctx,
        "simulation.method",
        method.as_deref(),
        &methods,
        MethodChoice::Auto,
    );
    let derivative = choice(
        ctx,
        "simulation.derivative",
        derivative.as_deref(),
        &[
            (Derivative::Caputo, "caputo"),
            (Derivative::RiemannLiouville, "riemann-liouville"),
        ],
        Derivative::Caputo,
    );
    let history = choice(
        ctx,
        "simulation.history",
        history.as_deref(),
        &[
            (HistoryMode::Fast, "fast"),
            (HistoryMode::Direct, "direct"),
            (HistoryMode::Soe, "soe"),
            (HistoryMode::Fft, "fft"),
        ],
        HistoryMode::Fast,
    );
    let dynamics = choice(
        ctx,
        "simulation.dynamics",
        dynamics.as_deref(),
        &[
            (Dynamics::Linear, "linear"),
            (Dynamics::Nonlinear, "nonlinear"),
        ],
        Dynamics::Linear,
    );
    let (duration, step, method) = (duration?, step?, method?);
    if step > duration {
        return Err(ctx.err(
            "simulation.step",
            format!("{step} s is larger than simulation.duration = {duration} s"),
        ));
    }
    let ratio = duration / step;
    if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) {
        return Err(ctx.err(
            "simulation.duration",
            format!(
                "{duration} s is not a whole number of simulation.step = {step} s ({ratio:.6} steps): a run ends exactly at the duration, so make the duration a multiple of the step (e.g. {} s)",
                ratio.round().max(1.0) * step
            ),
        ));
    }
    if let Some((order, coordinates)) = order_coordinates {
        limits(ctx, duration, step, method, order, coordinates)?;
    }
    Ok(Simulation {
        duration,
        step,
        method,
        derivative: derivative?,
        history: history?,
        dynamics: dynamics?,
        geometric_stiffening: stiffening.unwrap_or(true),
    })
}

/// Steps `round(duration / step)` at most [`MAX_STEPS`]; steps x states kept in the history at
/// most [`MAX_STEP_STATES`]: 2 states per coordinate (`[q, q']`), or 2m for the commensurate
/// state of `alpha = k/m` with gl-state-space (m up to the stepper's limit).
fn limits(
    ctx: &Ctx,
    duration: f64,
    step: f64,
    method: MethodChoice,
    order: f64,
    coordinates: usize,
) -> Checked<()> {
    let steps = (duration / step).round();
    if method == MethodChoice::GlStateSpace
        && commensurate_order(order, MAX_STATE_SPACE_DENOMINATOR).is_none()
    {
        return Err(ctx.err("simulation.method", format!(
            "\"gl-state-space\" needs a commensurate order joint.order = k/m with m <= {MAX_STATE_SPACE_DENOMINATOR}, and {order} is not; use \"gl\" (the same scheme on the modal equations) or \"trapezoidal\""
        )));
    }
    let per_coordinate = if method == MethodChoice::GlStateSpace {
        commensurate_order(order, MAX_STATE_SPACE_DENOMINATOR).map_or(2, |(_, m)| 2 * m as usize)
    } else {
        2
    };
    let states_per_step = per_coordinate * coordinates;
    if method == MethodChoice::GlStateSpace && states_per_step > MAX_STATE_SPACE_STATES {
        return Err(ctx.err("simulation.method", format!(
            "\"gl-state-space\" at joint.order = {order} has {states_per_step} states (2 m (n + 1) with m = {}, n + 1 = {coordinates} modes), more than its limit of {MAX_STATE_SPACE_STATES} (a dense A_r: O(N^3) set-up, O(N^2) per step); use \"gl\" (the same scheme on the modal equations, O(n) per step), \"trapezoidal\", or fewer modes",
            per_coordinate / 2
        )));
    }
    if steps > MAX_STEPS {
        return Err(ctx.err("simulation.step", format!(
            "{duration} s in steps of {step} s is {steps:.3e} steps, more than the limit of {MAX_STEPS:.0e}; use a larger step"
        )));
    }
    if steps * states_per_step as f64 > MAX_STEP_STATES {
        return Err(ctx.err("simulation.step", format!(
            "{steps:.3e} steps x {states_per_step} states = {:.3e} values, more than the limit of {MAX_STEP_STATES:.0e} (about {:.0} GB of history); use a larger step, a shorter duration or fewer modes",
            steps * states_per_step as f64, steps * states_per_step as f64 * 8.0 / 1e9
        )));
    }
    Ok(())
}

/// `simulation.method = "exact"` (eb-fractional; MODEL.md section 4): the step-free response
/// represents a run from rest under a piecewise-constant, piecewise-linear or sine motor torque
/// with a joint spring (`c != 0`, else the free rigid rotation has no final value) and modal
/// damping ratios below 1 (no open-loop pole on the branch cut). Anything else is refused here,
/// naming `simulation.method`, with the method that covers it.
pub(super) fn exact_fits(ctx: &Ctx, scn: &Scenario) -> Checked<()> {
    if scn.model != ModelKind::EbFractional || scn.simulation.method != MethodChoice::Exact {
        return Ok(());
    }
    let refuse = |why: String| {
        Err(ctx.err(
            "simulation.method",
            format!(
                "\"exact\" (the step-free response of eb-fractional) {why}; use \"trapezoidal\" \
                 (or \"auto\"), which covers every case"
            ),
        ))
    };
    if scn.input.kind == InputKind::SpinUp {
        return refuse(
            "needs a piecewise-constant, piecewise-linear or sine input, not input.kind = \
             \"spin-up\""
                .into(),
        );
    }
    let i = &scn.initial;
    if i.hub_angle != 0.0
        || i.modal_amplitudes
            .iter()
            .chain(&i.modal_velocities)
            .any(|x| *x != 0.0)
    {
        return refuse("starts from rest only, and [initial] is not zero".into());
    }
    if scn.joint.stiffness == 0.0 {
        return refuse(
            "needs a joint spring: with joint.stiffness = 0 the rigid rotation is free and the \
             response has no final value"
                .into(),
        );
    }
    if let Some(xi) = scn.damping_ratios().into_iter().find(|x| *x >= 1.0) {
        return refuse(format!(
            "needs modal damping ratios below 1 (modes.damping_ratio = {xi} puts an open-loop \
             pole on the branch cut)"
        ));
    }
    if scn.control.is_some() {
        return refuse("is for open-loop runs ([control] steps its own closed loop)".into());
    }
    Ok(())
}
