//! `flexlink init`: commented templates, one per model, that `flexlink check` accepts.

use super::ModelKind;

/// The commented template of `model`.
pub fn template(model: ModelKind) -> &'static str {
    match model {
        ModelKind::EbFractional => include_str!("../../scenarios/template-eb-fractional.toml"),
        ModelKind::TimoshenkoKv => include_str!("../../scenarios/template-timoshenko-kv.toml"),
    }
}

/// The unit of a numeric scenario key, as the templates' comments give it (SI; `1` for a
/// dimensionless number), for axis labels (`sweep --plot`). `None` for a key not listed (a
/// text key, or one whose unit depends on other keys).
pub fn key_unit(key: &str) -> Option<&'static str> {
    const UNITS: &[(&str, &str)] = &[
        ("beam.length", "m"),
        ("beam.density", "kg/m^3"),
        ("beam.youngs_modulus", "Pa"),
        ("beam.shear_modulus", "Pa"),
        ("beam.shear_coefficient", "1"),
        ("beam.area", "m^2"),
        ("beam.second_moment", "m^4"),
        ("beam.kelvin_voigt", "Pa s"),
        ("beam.air_damping", "N s/m^2"),
        ("beam.section.width", "m"),
        ("beam.section.thickness", "m"),
        ("beam.section.diameter", "m"),
        ("beam.section.wall", "m"),
        ("hub.inertia", "kg m^2"),
        ("tip.mass", "kg"),
        ("tip.inertia", "kg m^2"),
        ("joint.stiffness", "N m/rad"),
        ("joint.damping", "N m s^alpha/rad"),
        ("joint.order", "1"),
        ("modes.count", "1"),
        ("modes.damping_ratio", "1"),
        ("input.start", "s"),
        ("input.duration", "s"),
        ("input.frequency", "Hz"),
        ("input.rate", "rad/s"),
        ("input.ramp_time", "s"),
        ("initial.hub_angle", "rad"),
        ("simulation.duration", "s"),
        ("simulation.step", "s"),
        ("output.every", "1"),
    ];
    UNITS.iter().find(|(k, _)| *k == key).map(|(_, u)| *u)
}
