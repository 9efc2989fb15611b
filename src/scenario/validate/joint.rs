//! `[joint]`: the fractional Kelvin-Voigt joint `T_j = -c theta - d D^alpha theta`
//! (MODEL.md section 2).

use super::{finite, non_negative, Checked, Ctx};
use crate::scenario::raw::RawJoint;
use crate::scenario::{Joint, ModelKind};

/// `[joint]`: `stiffness` c and `damping` d zero or positive (default 0), `order` alpha in
/// (0, 1] (default 0.5 for eb-fractional, 1 for timoshenko-kv).
pub(super) fn joint(ctx: &Ctx, raw: Option<RawJoint>, model: ModelKind) -> Checked<Joint> {
    let default_order = if model == ModelKind::EbFractional {
        0.5
    } else {
        1.0
    };
    let Some(j) = raw else {
        return Ok(Joint {
            stiffness: 0.0,
            damping: 0.0,
            order: default_order,
        });
    };
    let order = match j.order {
        None => Ok(default_order),
        Some(a) => finite(ctx, "joint.order", a).and_then(|a| {
            if a > 0.0 && a <= 1.0 {
                Ok(a)
            } else {
                Err(ctx.err("joint.order", format!("alpha must be in (0, 1], got {a}")))
            }
        }),
    };
    let stiffness = non_negative(ctx, "joint.stiffness", j.stiffness, 0.0);
    let damping = non_negative(ctx, "joint.damping", j.damping, 0.0);
    Ok(Joint {
        stiffness: stiffness?,
        damping: damping?,
        order: order?,
    })
}
