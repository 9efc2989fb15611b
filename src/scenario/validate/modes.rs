//! `[modes]`: how many flexible modes, and their modal damping.

use super::{non_negative, not_for, Checked, Ctx};
use crate::scenario::raw::{OneOrMany, RawModes};
use crate::scenario::{DampingRatio, ModelKind, Modes, MAX_MODES};

/// `[modes]`: `count` in 1..=[`MAX_MODES`] (default 4); `damping_ratio` (eb-fractional only):
/// one `xi >= 0` for every flexible mode, or a list of `count` of them (default 0).
pub(super) fn modes(ctx: &Ctx, raw: Option<RawModes>, model: ModelKind) -> Checked<Modes> {
    let (count, damping_ratio) = match raw {
        None => (4, None),
        Some(m) => {
            let count = match m.count {
                None => 4,
                Some(c) if c < 1 => {
                    return Err(ctx.err("modes.count", format!("must be at least 1, got {c}")))
                }
                Some(c) if c as usize > MAX_MODES => {
                    return Err(ctx.err(
                        "modes.count",
                        format!("{c} modes is more than the limit of {MAX_MODES}"),
                    ))
                }
                Some(c) => c as usize,
            };
            (count, m.damping_ratio)
        }
    };
    not_for(
        ctx,
        "modes.damping_ratio",
        model != ModelKind::EbFractional && damping_ratio.is_some(),
        model,
    )?;
    let damping_ratio = match damping_ratio {
        None => DampingRatio::Uniform(0.0),
        Some(OneOrMany::One(x)) => {
            DampingRatio::Uniform(non_negative(ctx, "modes.damping_ratio", Some(x), 0.0)?)
        }
        Some(OneOrMany::Many(xs)) => {
            if xs.len() != count {
                return Err(ctx.err(
                    "modes.damping_ratio",
                    format!("has {} values but modes.count = {count}: give one per flexible mode, or a single number", xs.len()),
                ));
            }
            for x in &xs {
                non_negative(ctx, "modes.damping_ratio", Some(*x), 0.0)?;
            }
            DampingRatio::PerMode(xs)
        }
    };
    Ok(Modes {
        count,
        damping_ratio,
    })
}
