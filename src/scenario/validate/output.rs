//! `[output]`: where and how often.

use std::path::PathBuf;

use super::{Checked, Ctx};
use crate::scenario::raw::RawOutput;
use crate::scenario::OutputSpec;

/// `[output]`: `directory` (not empty, default `flexlink-out/<name>`), `every` (at least 1,
/// default 10).
pub(super) fn output(ctx: &Ctx, raw: Option<RawOutput>, name: &str) -> Checked<OutputSpec> {
    let (directory, every) = match raw {
        None => (None, None),
        Some(o) => (o.directory, o.every),
    };
    let directory_given = directory.is_some();
    let directory = match directory {
        Some(d) if d.trim().is_empty() => Err(ctx.err("output.directory", "must not be empty")),
        Some(d) => Ok(PathBuf::from(d)),
        None => Ok(PathBuf::from("flexlink-out").join(name)),
    };
    let every = match every {
        None => Ok(10),
        Some(k) if k < 1 => Err(ctx.err("output.every", format!("must be at least 1, got {k}"))),
        Some(k) => Ok(k as usize),
    };
    Ok(OutputSpec {
        directory: directory?,
        directory_given,
        every: every?,
    })
}
