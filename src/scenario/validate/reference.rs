//! `[reference]`: the hub-angle reference `r(t)` of a closed loop, rad.

use std::path::Path;

use super::{Checked, Ctx};
use crate::scenario::raw::RawInput;
use crate::scenario::InputSpec;

/// `[reference]`: the kinds and keys of `[input]` (SPEC.md "Closed loop, sensors, motor"):
/// `none | step | pulse | bang-bang | sine | spin-up | table`, validated as `[input]` is
/// ([`super::input::signal`], every error naming `reference.KEY`; `file` relative to the
/// scenario's folder). Two defaults of its own, kept from the first version of the section:
/// `kind` defaults to `step` and `amplitude` to 0. A `spin-up` is allowed on any hub: as a
/// reference it is only the smooth profile `theta(t)` to follow. Absent: `r = 0`.
pub(super) fn reference(
    ctx: &Ctx,
    raw: Option<RawInput>,
    scenario_path: Option<&Path>,
) -> Checked<InputSpec> {
    let raw = raw.map(|mut r| {
        let kind = r.kind.get_or_insert_with(|| "step".to_owned());
        let amplitude_kind = matches!(kind.as_str(), "step" | "pulse" | "bang-bang" | "sine");
        if amplitude_kind && r.amplitude.is_none() {
            r.amplitude = Some(0.0);
        }
        r
    });
    super::input::signal(ctx, "reference", raw, None, scenario_path)
}
