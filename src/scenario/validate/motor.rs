//! `[motor]`: the DC servo (MODEL.md section 6).

use super::{non_negative, positive, Checked, Ctx};
use crate::scenario::raw::RawMotor;
use crate::scenario::Motor;

/// `[motor]`: `resistance`, `torque_constant`, `back_emf_constant`, `gear_ratio` positive and
/// required; `efficiency` in (0, 1] (default 1); `rotor_inertia` zero or positive (default
/// 0); `voltage_limit` positive (absent: none). The back-EMF is a viscous damper at the hub:
/// refused on a joint with a fractional damper (`joint` = `(order, damping)`) unless the
/// controller closes the loop inside the fractional stepper (`fractional_loop`), and where the
/// hub torque is not the input (`linear_ode` names why: a clamped hub).
pub(super) fn motor(
    ctx: &Ctx,
    raw: Option<RawMotor>,
    linear_ode: Option<Result<(), &str>>,
    joint: Option<(f64, f64)>,
    fractional_loop: bool,
) -> Checked<Option<Motor>> {
    let Some(m) = raw else {
        return Ok(None);
    };
    let need = |key: &str, v: Option<f64>| -> Checked<f64> {
        positive(ctx, key, v)?.ok_or_else(|| ctx.err(key, "is required in [motor]"))
    };
    let resistance = need("motor.resistance", m.resistance);
    let torque_constant = need("motor.torque_constant", m.torque_constant);
    let back_emf_constant = need("motor.back_emf_constant", m.back_emf_constant);
    let gear_ratio = need("motor.gear_ratio", m.gear_ratio);
    let efficiency = positive(ctx, "motor.efficiency", m.efficiency).and_then(|e| match e {
        Some(e) if e > 1.0 => {
            Err(ctx.err("motor.efficiency", format!("must be in (0, 1], got {e}")))
        }
        e => Ok(e.unwrap_or(1.0)),
    });
    let rotor_inertia = non_negative(ctx, "motor.rotor_inertia", m.rotor_inertia, 0.0);
    let voltage_limit = positive(ctx, "motor.voltage_limit", m.voltage_limit);
    if let Some((order, damping)) = joint {
        if order != 1.0 && damping != 0.0 && !fractional_loop {
            return Err(ctx.err(
                "motor.resistance",
                "the motor's back-EMF is a viscous damper at the hub in parallel with the \
                 fractional joint damper (joint.order < 1 with joint.damping > 0): available in \
                 the closed loop of eb-fractional or linear timoshenko-kv ([control] with a \
                 law), whose stepper adds it; \
                 not in an open-loop run, whose joint carries c, d and alpha only",
            ));
        }
    }
    if let Some(Err(why)) = linear_ode {
        if why.contains("clamped") {
            return Err(ctx.err(
                "motor.resistance",
                format!("a motor drives a torque-driven hub: {why}"),
            ));
        }
    }
    Ok(Some(Motor {
        resistance: resistance?,
        torque_constant: torque_constant?,
        back_emf_constant: back_emf_constant?,
        gear_ratio: gear_ratio?,
        efficiency: efficiency?,
        rotor_inertia: rotor_inertia?,
        voltage_limit: voltage_limit?,
    }))
}
