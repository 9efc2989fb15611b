//! The top-level keys: `version`, `model`, `name`.

use super::{choice, Checked, Ctx};
use crate::scenario::ModelKind;

/// `version` (1 or absent), `model` (required), `name` (default: the file stem).
pub(super) fn top(
    ctx: &Ctx,
    version: Option<i64>,
    model: Option<String>,
    name: Option<String>,
) -> (Checked<ModelKind>, Checked<String>) {
    if let Some(v) = version.filter(|v| *v != 1) {
        ctx.err(
            "version",
            format!("schema version {v} is not supported; this flexlink reads version 1"),
        );
    }
    let model = match model.as_deref() {
        None => Err(ctx.err(
            "model",
            "is required: model = \"eb-fractional\" or \"timoshenko-kv\"",
        )),
        m => choice(
            ctx,
            "model",
            m,
            &[
                (ModelKind::EbFractional, "eb-fractional"),
                (ModelKind::TimoshenkoKv, "timoshenko-kv"),
            ],
            ModelKind::EbFractional,
        ),
    };
    let name = match name {
        Some(n) if n.trim().is_empty() => Err(ctx.err("name", "must not be empty")),
        Some(n) if n.contains(['/', '\\']) => {
            Err(ctx.err("name", "must not contain a path separator"))
        }
        Some(n) => Ok(n),
        None => Ok(ctx.source.default_name()),
    };
    (model, name)
}
