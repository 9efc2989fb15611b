//! `[hub]`: inertia and root boundary.

use super::{choice, non_negative, not_for, Checked, Ctx};
use crate::beam::RootBoundary;
use crate::scenario::raw::RawHub;
use crate::scenario::{Hub, ModelKind};

/// `[hub]`: `inertia` (zero or positive, default 0), `boundary` (timoshenko-kv only, default
/// pinned).
pub(super) fn hub(ctx: &Ctx, raw: Option<RawHub>, model: ModelKind) -> Checked<Hub> {
    let eb = model == ModelKind::EbFractional;
    let (inertia, boundary) = match raw {
        None => (Ok(0.0), None),
        Some(h) => (non_negative(ctx, "hub.inertia", h.inertia, 0.0), h.boundary),
    };
    not_for(ctx, "hub.boundary", eb && boundary.is_some(), model)?;
    let boundary = choice(
        ctx,
        "hub.boundary",
        boundary.as_deref(),
        &[
            (RootBoundary::Pinned, "pinned"),
            (RootBoundary::Clamped, "clamped"),
        ],
        RootBoundary::Pinned,
    )?;
    Ok(Hub {
        inertia: inertia?,
        boundary,
    })
}
