//! `[sensors]`: where the strain gauge sits (SPEC.md "Closed loop, sensors, motor").

use super::{non_negative, Checked, Ctx};
use crate::scenario::raw::RawSensors;
use crate::scenario::Sensors;

/// `[sensors]`: `strain_gauge` in `[0, L]` m from the root (default 0, the root itself).
/// `length` is `beam.length` when `[beam]` is valid (the upper bound is checked only then).
pub(super) fn sensors(ctx: &Ctx, raw: Option<RawSensors>, length: Option<f64>) -> Checked<Sensors> {
    let Some(s) = raw else {
        return Ok(Sensors { strain_gauge: 0.0 });
    };
    let x = non_negative(ctx, "sensors.strain_gauge", s.strain_gauge, 0.0)?;
    if let Some(l) = length {
        if x > l {
            return Err(ctx.err(
                "sensors.strain_gauge",
                format!(
                    "must be on the link, at most beam.length = {l} m from the root, got {x} m"
                ),
            ));
        }
    }
    Ok(Sensors { strain_gauge: x })
}
