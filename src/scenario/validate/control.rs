//! `[control]`: the controller in the loop (SPEC.md "Closed loop, sensors, motor", MODEL.md
//! section 6).

use std::path::Path;

use super::{finite, non_negative, positive, Checked, Ctx};
use crate::scenario::raw::RawControl;
use crate::scenario::{Control, ControlLaw, MethodChoice, ModelKind, ShaperSpec, Simulation};

/// Whether a controller can close the loop on the scenario's model (`None`: not known, a key
/// it depends on is in error): `linear_ode` (the linear ODE models), or eb-fractional with a
/// fractional damper (`joint.order < 1`, `joint.damping > 0`), whose loop closes inside the
/// `trapezoidal` and `gl` steppers (MODEL.md section 6) but not in `gl-state-space` (it steps
/// the fractional `A_r` states) or `exact` (the step-free response of the open loop).
/// Nonlinear dynamics on a pinned hub closes inside the rotating model's implicit midpoint
/// step, with a viscous joint or a fractional damper (its convolution quadrature inside the
/// same step); timoshenko-kv with a fractional damper and linear dynamics inside its
/// `trapezoidal` stepper. A clamped hub stays refused with `linear_ode`'s reason.
pub(super) fn loop_fits<'a>(
    model: ModelKind,
    linear_ode: Option<Result<(), &'a str>>,
    simulation: Option<&Simulation>,
) -> Option<Result<(), &'a str>> {
    if matches!(linear_ode, Some(Err(why)) if why.contains("simulation.dynamics")) {
        // the pinned rotating-frame model: the loop closes inside its implicit midpoint step
        // (a clamped hub and a fractional damper are named before nonlinear dynamics)
        return Some(Ok(()));
    }
    let fractional = matches!(linear_ode, Some(Err(why)) if why.contains("fractional damper"));
    if fractional && model == ModelKind::TimoshenkoKv {
        // linear dynamics: the loop closes inside the trapezoidal stepper (`auto` is it;
        // the methods of the other models are refused by simulation.method's own check)
        return simulation.map(|s| match (s.dynamics, s.method) {
            // nonlinear dynamics: the loop closes inside the rotating model's implicit midpoint
            // step, the damper's convolution quadrature in the same step (issue 12)
            (crate::scenario::Dynamics::Nonlinear, _) => Ok(()),
            (_, MethodChoice::Exact) => Err(
                "simulation.method = \"exact\" is the propagator of a viscous joint's ODE; the \
                 loop on timoshenko-kv's fractional damper closes inside \"trapezoidal\" (or \
                 \"auto\")",
            ),
            _ => Ok(()),
        });
    }
    if !(fractional && model == ModelKind::EbFractional) {
        return linear_ode;
    }
    Some(match simulation.map(|s| s.method) {
        Some(MethodChoice::GlStateSpace) => Err(
            "simulation.method = \"gl-state-space\" steps the fractional A_r states of the \
             commensurate state space, which no sensor measures and the loop does not close on; \
             use \"trapezoidal\" (order 2) or \"gl\" (order 1)",
        ),
        Some(MethodChoice::Exact) => Err(
            "simulation.method = \"exact\" is the step-free response of the open loop; use \
             \"trapezoidal\" (order 2) or \"gl\" (order 1)",
        ),
        _ => Ok(()),
    })
}

/// `[control]`: `law` one of `none | pd | pid | state-feedback`; the gains `kp, ki, kd` zero
/// or positive (a negative one feeds the hub error back with the sign that destabilises; `ki`
/// only with `pid`), `tip_gain, strain_gain` finite of either sign; `gains` (state feedback) a file of one
/// row of `2 n` numbers for the `n` modal coordinates, path relative to the scenario;
/// `reference_gain` finite; `sample_rate` positive with a sample period that is a whole
/// number of `simulation.step`s (the plant integrates at the step, the controller holds its
/// output over whole steps); `torque_limit` positive. A law on a model the closed loop does
/// not cover (`linear_ode`, from [`loop_fits`], says why: a method the fractional loop has
/// not) is refused on `control.law`; on
/// a clamped hub for good (its angle is prescribed: there is no torque to command). The shaper keys are [`shaper`]'s.
pub(super) fn control(
    ctx: &Ctx,
    raw: Option<RawControl>,
    coordinates: Option<usize>,
    step: Option<f64>,
    scenario_path: Option<&Path>,
    linear_ode: Option<Result<(), &str>>,
) -> Checked<Option<Control>> {
    let Some(c) = raw else {
        return Ok(None);
    };
    if let (Some(Err(why)), Some(l)) = (linear_ode, c.law.as_deref()) {
        if l != "none" {
            let reason = if why.contains("clamped") {
                // MODEL.md section 6: a controller commands the hub torque (or motor voltage);
                // the clamped model has no torque input, its [input] is the hub angle itself
                format!(
                    "{why} by [input]: the clamped model imposes theta(t) exactly, whatever torque \
                     that takes, so there is no motor torque for a controller to command (the \
                     ideal servo that tracks its reference perfectly is the clamped model itself: \
                     give the hub-angle trajectory as [input]); to close a loop on the torque use \
                     hub.boundary = \"pinned\""
                )
            } else if why.contains("simulation.method") {
                format!("a controller on a fractional joint damper: {why}")
            } else {
                format!(
                    "a controller in the loop is available for eb-fractional (any joint.order, \
                     simulation.method = \"trapezoidal\" or \"gl\") and for timoshenko-kv with \
                     simulation.dynamics = \"linear\" and a pinned hub (any joint.order) so far: \
                     {why}"
                )
            };
            return Err(ctx.err("control.law", reason));
        }
    }
    let law = c.law.as_deref().unwrap_or("none");
    let kp = non_negative(ctx, "control.kp", c.kp, 0.0);
    let ki = non_negative(ctx, "control.ki", c.ki, 0.0);
    let kd = non_negative(ctx, "control.kd", c.kd, 0.0);
    // the tip and strain gains may have either sign: which one damps depends on the sign of
    // the deflection and strain against the hub angle (u = ... - k_w w_def - k_s eps)
    let tip_gain = c
        .tip_gain
        .map_or(Ok(0.0), |v| finite(ctx, "control.tip_gain", v));
    let strain_gain = c
        .strain_gain
        .map_or(Ok(0.0), |v| finite(ctx, "control.strain_gain", v));
    let reference_gain = match c.reference_gain {
        None => Ok(1.0),
        Some(v) => finite(ctx, "control.reference_gain", v),
    };
    let torque_limit = positive(ctx, "control.torque_limit", c.torque_limit);
    let sample_rate =
        positive(ctx, "control.sample_rate", c.sample_rate).and_then(|r| match (r, step) {
            (Some(rate), Some(h)) => {
                let per = 1.0 / (rate * h);
                if per.round() < 1.0 || (per - per.round()).abs() > 1e-9 * per {
                    Err(ctx.err(
                        "control.sample_rate",
                        format!(
                            "the sample period 1/{} s must be a whole number of \
                             simulation.step = {} s (the plant integrates at the step); got \
                             {} steps",
                            short(rate),
                            short(h),
                            short(per)
                        ),
                    ))
                } else {
                    Ok(Some(rate))
                }
            }
            (r, _) => Ok(r),
        });
    // keys the law does not read are accepted (SPEC.md makes none an error) with a warning
    let unused: &[(&str, bool)] = &[
        ("control.kp", c.kp.is_some()),
        ("control.ki", c.ki.is_some()),
        ("control.kd", c.kd.is_some()),
        ("control.tip_gain", c.tip_gain.is_some()),
        ("control.strain_gain", c.strain_gain.is_some()),
        ("control.gains", c.gains.is_some()),
        ("control.reference_gain", c.reference_gain.is_some()),
    ];
    let read_by: &[&str] = match law {
        "pd" | "pid" => &[
            "control.kp",
            "control.ki",
            "control.kd",
            "control.tip_gain",
            "control.strain_gain",
        ],
        "state-feedback" => &["control.gains", "control.reference_gain"],
        _ => &[],
    };
    if matches!(law, "none" | "pd" | "pid" | "state-feedback") {
        for (key, given) in unused {
            if *given && !read_by.contains(key) {
                ctx.warn(key, format!("has no effect with control.law = \"{law}\""));
            }
        }
    }
    let law = match law {
        "none" => Ok(None),
        "pd" | "pid" => {
            let ki = ki?;
            if law == "pd" && ki != 0.0 {
                return Err(ctx.err(
                    "control.ki",
                    "an integral gain needs law = \"pid\" (law = \"pd\" has none)",
                ));
            }
            Ok(Some(ControlLaw::Pid {
                kp: kp?,
                ki,
                kd: kd?,
                tip_gain: tip_gain?,
                strain_gain: strain_gain?,
            }))
        }
        "state-feedback" => match c.gains.as_deref() {
            None => Err(ctx.err(
                "control.gains",
                "law = \"state-feedback\" needs gains = \"FILE\": one row of K",
            )),
            Some(file) => {
                let path = match scenario_path.and_then(Path::parent) {
                    Some(dir) => dir.join(file),
                    None => Path::new(file).to_path_buf(),
                };
                gains(ctx, &path, coordinates).map(|k| {
                    Some(ControlLaw::StateFeedback {
                        gains: k,
                        file: path.clone(),
                        reference_gain: reference_gain.unwrap_or(1.0),
                    })
                })
            }
        },
        other => Err(ctx.err(
            "control.law",
            format!("must be one of none, pd, pid, state-feedback; got \"{other}\""),
        )),
    };
    let (law, sample_rate, torque_limit) = (law?, sample_rate?, torque_limit?);
    reference_gain?;
    Ok(law.map(|law| Control {
        law,
        sample_rate,
        torque_limit,
    }))
}

/// `control.shaper`: `none | zv | zvd | ei`; `shaper_frequency` positive (Hz), `shaper_damping`
/// in `[0, 1)` and only with a `shaper_frequency` (without one the design mode is a pole of the
/// system, its damping included; checked when the system is built).
pub(super) fn shaper(ctx: &Ctx, raw: Option<&RawControl>) -> Checked<Option<ShaperSpec>> {
    use crate::input::Shaper;
    let Some(c) = raw else {
        return Ok(None);
    };
    let kind = match c.shaper.as_deref() {
        None | Some("none") => None,
        Some("zv") => Some(Shaper::Zv),
        Some("zvd") => Some(Shaper::Zvd),
        Some("ei") => Some(Shaper::Ei),
        Some(s) => {
            return Err(ctx.err(
                "control.shaper",
                format!("must be one of none, zv, zvd, ei; got \"{s}\""),
            ))
        }
    };
    let frequency_hz = positive(ctx, "control.shaper_frequency", c.shaper_frequency)?;
    let damping = match c.shaper_damping {
        None => 0.0,
        Some(z) => {
            let z = finite(ctx, "control.shaper_damping", z)?;
            if !(0.0..1.0).contains(&z) {
                return Err(ctx.err(
                    "control.shaper_damping",
                    format!("a damping ratio in [0, 1) (an oscillatory mode); got {z}"),
                ));
            }
            if kind == Some(Shaper::Ei) && z > crate::input::EI_MAX_DAMPING {
                return Err(ctx.err(
                    "control.shaper_damping",
                    format!(
                        "the EI shaper exists for damping ratios up to {}; got {z} (use zv or zvd)",
                        crate::input::EI_MAX_DAMPING
                    ),
                ));
            }
            if frequency_hz.is_none() {
                return Err(ctx.err(
                    "control.shaper_damping",
                    "needs control.shaper_frequency (without one the shaper takes the pole's own \
                     frequency and damping)",
                ));
            }
            z
        }
    };
    let Some(kind) = kind else {
        for (key, v) in [
            ("control.shaper_frequency", c.shaper_frequency),
            ("control.shaper_damping", c.shaper_damping),
        ] {
            if v.is_some() {
                ctx.warn(key, "has no effect without control.shaper");
            }
        }
        return Ok(None);
    };
    Ok(Some(ShaperSpec {
        kind,
        frequency_hz,
        damping,
    }))
}

/// `x` in its shortest round-trip form, in exponent form outside `[1e-4, 1e15)` (a
/// `sample_rate = 1e300` is `1e300`, not 301 digits).
fn short(x: f64) -> String {
    if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The row `K` of a gains file: numbers separated by commas or white space, on one line
/// (lines starting with `#` are skipped); `2 n` of them for `n` modal coordinates. A first row
/// that is not all numbers is a header, and must name the state exactly as `flexlink
/// statespace` prints it for the gains' `[q, dq]` order (SPEC.md `control.gains`):
/// `q0..q(n-1), dq0..dq(n-1)`; any other header (`dq0.., q0..`, say) is refused, since the
/// gains are applied by position and a reordered header would apply them to the wrong states.
fn gains(ctx: &Ctx, path: &Path, coordinates: Option<usize>) -> Checked<Vec<f64>> {
    // a regular file of at most 64 MiB only, as `input.file`: a FIFO would block the run
    let bytes = super::input::read_capped(path).map_err(|e| {
        let why = match e {
            crate::scenario::diagnostic::TableError::Open(io) => {
                format!("cannot read {}: {io}", path.display())
            }
            other => format!("{} {other}", path.display()),
        };
        ctx.err("control.gains", why)
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        ctx.err(
            "control.gains",
            format!("cannot read {}: not UTF-8 text ({e})", path.display()),
        )
    })?;
    let words = |l: &'_ str| -> Vec<String> {
        l.split([',', ' ', '\t'])
            .filter(|w| !w.is_empty())
            .map(str::to_owned)
            .collect()
    };
    let numeric = |l: &str| words(l).iter().all(|w| w.parse::<f64>().is_ok());
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .peekable();
    if let Some(first) = lines.next_if(|l| !numeric(l)) {
        let found = words(first);
        if let Some(n) = coordinates {
            // the state `flexlink statespace` names ([q0.., dq0..], its `states`, as
            // `output::columns::modal_header` writes it; the scenario layer does not import
            // output: tests/cli/audit12.rs reads the names from statespace's own states.csv)
            let expected: Vec<String> = (0..n)
                .map(|i| format!("q{i}"))
                .chain((0..n).map(|i| format!("dq{i}")))
                .collect();
            if found != expected {
                return Err(ctx.err(
                    "control.gains",
                    format!(
                        "{}: its header row [{}] is not the state `flexlink statespace` names \
                         for this model, [{}] (the gains apply by position: give them in that \
                         order, or leave the header out)",
                        path.display(),
                        found.join(", "),
                        expected.join(", ")
                    ),
                ));
            }
        }
    }
    let mut rows = lines;
    let Some(row) = rows.next() else {
        return Err(ctx.err(
            "control.gains",
            format!("{} has no row of numbers", path.display()),
        ));
    };
    if rows.next().is_some() {
        return Err(ctx.err(
            "control.gains",
            format!("{} must hold one row of K (a single input)", path.display()),
        ));
    }
    let k: Vec<f64> = row
        .split([',', ' ', '\t'])
        .filter(|w| !w.is_empty())
        .map(|w| w.parse::<f64>().unwrap_or(f64::NAN))
        .collect();
    if let Some(bad) = k.iter().find(|v| !v.is_finite()) {
        return Err(ctx.err(
            "control.gains",
            format!("{}: every gain must be finite, got {bad}", path.display()),
        ));
    }
    if let Some(n) = coordinates {
        if k.len() != 2 * n {
            return Err(ctx.err(
                "control.gains",
                format!(
                    "{} has {} gains; the state [q0..q{m}, dq0..dq{m}] of {n} modal coordinates \
                     needs {}",
                    path.display(),
                    k.len(),
                    2 * n,
                    m = n - 1
                ),
            ));
        }
    }
    Ok(k)
}
