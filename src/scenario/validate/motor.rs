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
    let motor = Motor {
        resistance: resistance?,
        torque_constant: torque_constant?,
        back_emf_constant: back_emf_constant?,
        gear_ratio: gear_ratio?,
        efficiency: efficiency?,
        rotor_inertia: rotor_inertia?,
        voltage_limit: voltage_limit?,
    };
    derived(ctx, &motor)?;
    Ok(Some(motor))
}

/// The motor's derived constants (MODEL.md section 6) must be numbers the model can use:
/// the back-EMF damping `eta K_g^2 k_t k_m / R_m` and the torque per volt `eta K_g k_t / R_m`
/// finite and non-zero (a product that overflows to inf or underflows to 0 of constants that
/// are each fine), the rotor's inertia at the hub `K_g^2 J_m` finite. The key named is the
/// constant of the product farthest from 1 (in decades). How large a damping the stepper
/// resolves is checked once the modes are known (`build::check_loop_resolution`).
fn derived(ctx: &Ctx, m: &Motor) -> Checked<()> {
    let farthest = |shares: &[(&'static str, f64)]| {
        shares
            .iter()
            .max_by(|a, b| a.1.ln().abs().total_cmp(&b.1.ln().abs()))
            .map_or("motor.resistance", |s| s.0)
    };
    let checks = [
        (
            "the back-EMF damping eta K_g^2 k_t k_m / R_m",
            "N m s/rad",
            m.back_emf_damping(),
            true,
            farthest(&[
                ("motor.resistance", 1.0 / m.resistance),
                ("motor.torque_constant", m.torque_constant),
                ("motor.back_emf_constant", m.back_emf_constant),
                ("motor.gear_ratio", m.gear_ratio * m.gear_ratio),
            ]),
        ),
        (
            "the hub torque per volt eta K_g k_t / R_m",
            "N m/V",
            m.torque_per_volt(),
            true,
            farthest(&[
                ("motor.resistance", 1.0 / m.resistance),
                ("motor.torque_constant", m.torque_constant),
                ("motor.gear_ratio", m.gear_ratio),
            ]),
        ),
        (
            "the rotor's inertia at the hub K_g^2 J_m",
            "kg m^2",
            m.reflected_inertia(),
            false,
            farthest(&[
                ("motor.rotor_inertia", m.rotor_inertia),
                ("motor.gear_ratio", m.gear_ratio * m.gear_ratio),
            ]),
        ),
    ];
    for (what, unit, value, nonzero, key) in checks {
        if !value.is_finite() || (nonzero && value == 0.0) {
            return Err(ctx.err(
                key,
                format!(
                    "makes {what} = {value:e} {unit}, which is not a finite, non-zero number \
                     (the constants are fine one by one, their product is not): give \
                     the motor's constants in SI units (ohm, N m/A, V s/rad, kg m^2)"
                ),
            ));
        }
    }
    Ok(())
}
