//! `[reference]`: the hub-angle reference `r(t)` of a closed loop, rad.

use super::{finite, non_negative, positive, Checked, Ctx};
use crate::input::Input;
use crate::scenario::raw::RawReference;

/// `[reference]`: `kind` one of `none | step | pulse | sine` with the keys of `[input]`
/// (`amplitude` finite, default 0; `start` zero or positive; `duration` of a pulse and
/// `frequency` of a sine positive and required). Absent: `r = 0`.
pub(super) fn reference(ctx: &Ctx, raw: Option<RawReference>) -> Checked<Input> {
    let Some(r) = raw else {
        return Ok(Input::None);
    };
    let amplitude = match r.amplitude {
        None => Ok(0.0),
        Some(a) => finite(ctx, "reference.amplitude", a),
    };
    let start = non_negative(ctx, "reference.start", r.start, 0.0);
    let duration = positive(ctx, "reference.duration", r.duration);
    let frequency = positive(ctx, "reference.frequency", r.frequency);
    let need = |key: &str, v: Checked<Option<f64>>, what: &str| -> Checked<f64> {
        v?.ok_or_else(|| ctx.err(key, format!("is required by this reference.kind ({what})")))
    };
    match r.kind.as_deref().unwrap_or("step") {
        "none" => Ok(Input::None),
        "step" => Ok(Input::Step {
            amplitude: amplitude?,
            start: start?,
        }),
        "pulse" => {
            let d = need("reference.duration", duration, "pulse length in s");
            Ok(Input::Pulse {
                amplitude: amplitude?,
                start: start?,
                duration: d?,
            })
        }
        "sine" => {
            let f = need("reference.frequency", frequency, "Hz");
            Ok(Input::Sine {
                amplitude: amplitude?,
                start: start?,
                frequency: f?,
            })
        }
        other => Err(ctx.err(
            "reference.kind",
            format!("must be one of none, step, pulse, sine; got \"{other}\""),
        )),
    }
}
