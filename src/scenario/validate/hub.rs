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

/// Largest ratio of a hub or tip inertia (or tip mass) to the beam's own (`rho A L^3 / 3`,
/// `rho A L`) the model's arithmetic carries. Rates and coordinates fall as `1/R` against the
/// arm's own scale and the energies, modal masses and boundary terms square them (`J q'^2`,
/// `omega^2 J_h`): at `R = 1e300` the squares leave the double range (the energy balance of a
/// valid eb-fractional run then read `1e-301 J` against a stored energy that had underflowed to
/// 0, and the exact modes overflowed). `R <= 1e100` keeps them at `1e-200` of the arm's scale,
/// 1e108 above the smallest normal double (2.2e-308) for the scenario's own units.
pub(super) const MAX_INERTIA_RATIO: f64 = 1e100;

/// `hub.inertia`, the rotor's inertia at the hub, `tip.mass` and `tip.inertia` at most
/// [`MAX_INERTIA_RATIO`] times the beam's own inertia about the hub `rho A L^3 / 3` (its mass
/// `rho A L` for the tip mass); beyond it the hub or tip does not move relative to the arm in
/// double precision: the arm is then clamped there.
pub(super) fn inertia_scale(ctx: &Ctx, s: &crate::scenario::Scenario) -> Checked<()> {
    let b = &s.beam;
    let mass = b.density * b.geometry.area() * b.length;
    let own = mass * b.length * b.length / 3.0;
    // the rotor's inertia at the hub is K_g^2 J_m: J_m is measured against own / K_g^2
    let (rotor, gear2) = s.motor.map_or((0.0, 1.0), |m| {
        (m.rotor_inertia, m.gear_ratio * m.gear_ratio)
    });
    let clamp = if s.model == ModelKind::TimoshenkoKv {
        "hub.boundary = \"clamped\" models a hub that does not turn"
    } else {
        "the arm is then clamped at the hub"
    };
    let checks = [
        ("hub.inertia", s.hub.inertia, own, "kg m^2", "the beam's own inertia about the hub rho A L^3 / 3", clamp),
        (
            "motor.rotor_inertia",
            rotor,
            own / gear2,
            "kg m^2",
            "the beam's own inertia about the hub over K_g^2, rho A L^3 / (3 K_g^2) (the rotor's inertia at the hub is K_g^2 J_m)",
            clamp,
        ),
        ("tip.mass", s.tip.mass, mass, "kg", "the beam's own mass rho A L", "the tip is then a clamped end"),
        ("tip.inertia", s.tip.inertia, own, "kg m^2", "the beam's own inertia rho A L^3 / 3", "the tip is then a clamped end"),
    ];
    let mut result = Ok(());
    for (key, value, scale, unit, what, hint) in checks {
        let ratio = value / scale;
        if ratio > MAX_INERTIA_RATIO && scale > 0.0 {
            result = Err(ctx.err(
                key,
                format!(
                    "{value:e} {unit} is {ratio:.1e} times {what} ({scale:.3e} {unit}); the \
                     model's squared rates and energies leave double precision beyond \
                     {MAX_INERTIA_RATIO:e} times ({hint}): give a value at most \
                     {:.3e} {unit}",
                    MAX_INERTIA_RATIO * scale
                ),
            ));
        }
    }
    result
}
