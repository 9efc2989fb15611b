//! `[initial]`: the initial state.

use super::{finite, Checked, Ctx};
use crate::beam::RootBoundary;
use crate::scenario::raw::RawInitial;
use crate::scenario::Initial;

/// Largest `|initial.hub_angle|`, rad (about 160 000 turns): the tip deflection is then still
/// resolved to `2.2e-10 L` m.
pub const MAX_HUB_ANGLE: f64 = 1e6;

/// `[initial]`: `hub_angle` finite and at most [`MAX_HUB_ANGLE`] (not with a clamped hub); `modal_amplitudes` and
/// `modal_velocities` empty or one finite value per coordinate (rigid mode first for a pinned
/// hub). `boundary_count` is the hub's boundary and `modes.count`, `None` when `[hub]` or
/// `[modes]` is in error (the checks that need them are skipped).
pub(super) fn initial(
    ctx: &Ctx,
    raw: Option<RawInitial>,
    boundary_count: Option<(RootBoundary, usize)>,
) -> Checked<Initial> {
    let Some(i) = raw else {
        return Ok(Initial {
            hub_angle: 0.0,
            modal_amplitudes: vec![],
            modal_velocities: vec![],
        });
    };
    let hub_angle = match i.hub_angle {
        None => Ok(0.0),
        Some(a) => finite(ctx, "initial.hub_angle", a).and_then(|a| {
            // the tip deflection w(L) - L theta is a difference of terms of size L |theta|,
            // resolved only to L |theta| eps: |theta| <= 1e6 rad keeps it to 2.2e-10 L m
            if a.abs() > MAX_HUB_ANGLE {
                Err(ctx.err("initial.hub_angle", format!(
                    "{a:e} rad is beyond {MAX_HUB_ANGLE:e} rad: the tip deflection would be lost to round-off (it is resolved to |hub_angle| x length x 2.2e-16); give the angle modulo 2 pi"
                )))
            } else {
                Ok(a)
            }
        }),
    };
    if let (Ok(a), Some((RootBoundary::Clamped, _))) = (hub_angle, boundary_count) {
        if a != 0.0 {
            return Err(ctx.err(
                "initial.hub_angle",
                "does not apply to a clamped hub: the input prescribes the hub angle",
            ));
        }
    }
    let mut lists = Vec::new();
    for (key, v) in [
        ("initial.modal_amplitudes", i.modal_amplitudes),
        ("initial.modal_velocities", i.modal_velocities),
    ] {
        let v = v.unwrap_or_default();
        if let Some((boundary, count)) = boundary_count {
            let coordinates = count + usize::from(boundary == RootBoundary::Pinned);
            if !v.is_empty() && v.len() != coordinates {
                let what = if boundary == RootBoundary::Pinned {
                    format!("{coordinates} (the rigid mode first, then modes.count = {count})")
                } else {
                    format!("modes.count = {count}")
                };
                lists.push(Err(
                    ctx.err(key, format!("has {} values; give none or {what}", v.len()))
                ));
                continue;
            }
        }
        lists.push(
            v.iter()
                .try_for_each(|x| finite(ctx, key, *x).map(drop))
                .map(|()| v),
        );
    }
    let modal_velocities = lists.pop().unwrap_or(Ok(vec![]));
    let modal_amplitudes = lists.pop().unwrap_or(Ok(vec![]));
    Ok(Initial {
        hub_angle: hub_angle?,
        modal_amplitudes: modal_amplitudes?,
        modal_velocities: modal_velocities?,
    })
}
