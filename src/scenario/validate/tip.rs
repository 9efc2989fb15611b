//! `[tip]`: the payload.

use super::{non_negative, Checked, Ctx};
use crate::scenario::raw::RawTip;
use crate::scenario::Tip;

/// `[tip]`: `mass` and `inertia`, zero or positive, default 0.
pub(super) fn tip(ctx: &Ctx, raw: Option<RawTip>) -> Checked<Tip> {
    let Some(t) = raw else {
        return Ok(Tip {
            mass: 0.0,
            inertia: 0.0,
        });
    };
    let mass = non_negative(ctx, "tip.mass", t.mass, 0.0);
    let inertia = non_negative(ctx, "tip.inertia", t.inertia, 0.0);
    Ok(Tip {
        mass: mass?,
        inertia: inertia?,
    })
}
