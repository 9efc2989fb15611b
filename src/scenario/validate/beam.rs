//! `[beam]` and `[beam.section]`: the link's material and cross-section.

use super::{choice, nearest, non_negative, not_for, positive, required, Checked, Ctx};
use crate::beam::{Section, Theory};
use crate::scenario::raw::{RawBeam, RawSection};
use crate::scenario::{Beam, Geometry, ModelKind};

/// `[beam]` (required): `length`, `density`, `youngs_modulus` positive; `area` +
/// `second_moment` or a `[beam.section]`; the timoshenko-kv keys (`shear_modulus`,
/// `shear_coefficient`, `theory`, `kelvin_voigt`, `air_damping`) refused for eb-fractional;
/// `G` required for a theory with shear, Poisson's ratio `E/(2G) - 1` in (-1, 0.5) for a
/// section's Cowper coefficient.
pub(super) fn beam(ctx: &Ctx, raw: Option<RawBeam>, model: ModelKind) -> Checked<Beam> {
    let eb = model == ModelKind::EbFractional;
    let rb = raw.ok_or_else(|| ctx.err(
        "beam",
        "the [beam] table is required (length, density, youngs_modulus, and area + second_moment or [beam.section])",
    ))?;
    let length = required(ctx, "beam.length", rb.length, "the link length L in m");
    let density = required(ctx, "beam.density", rb.density, "rho in kg/m^3");
    let youngs_modulus = required(ctx, "beam.youngs_modulus", rb.youngs_modulus, "E in Pa");
    let area = positive(ctx, "beam.area", rb.area);
    let second_moment = positive(ctx, "beam.second_moment", rb.second_moment);
    let geometry = geometry(ctx, rb.section, area?, second_moment?);
    for (key, given) in [
        ("beam.shear_modulus", rb.shear_modulus.is_some()),
        ("beam.shear_coefficient", rb.shear_coefficient.is_some()),
        ("beam.theory", rb.theory.is_some()),
        ("beam.kelvin_voigt", rb.kelvin_voigt.is_some()),
        ("beam.air_damping", rb.air_damping.is_some()),
    ] {
        not_for(ctx, key, eb && given, model)?;
    }
    let theory = if eb {
        Theory::EulerBernoulli
    } else {
        choice(
            ctx,
            "beam.theory",
            rb.theory.as_deref(),
            &[
                (Theory::Timoshenko, "timoshenko"),
                (Theory::Shear, "shear"),
                (Theory::Rayleigh, "rayleigh"),
                (Theory::EulerBernoulli, "euler-bernoulli"),
            ],
            Theory::Timoshenko,
        )?
    };
    let shear_modulus = positive(ctx, "beam.shear_modulus", rb.shear_modulus)?;
    if theory.has_shear() && shear_modulus.is_none() {
        return Err(ctx.err_because(
            "beam.shear_modulus",
            "beam.theory",
            format!(
                "is required for beam.theory = \"{}\" (G in Pa)",
                theory.name()
            ),
        ));
    }
    let shear_coefficient = positive(ctx, "beam.shear_coefficient", rb.shear_coefficient)?;
    if let Some(k) = shear_coefficient {
        if k > 1.0 {
            return Err(ctx.err(
                "beam.shear_coefficient",
                format!("must be in (0, 1], got {k}"),
            ));
        }
    }
    let (length, density, youngs_modulus, geometry) =
        (length?, density?, youngs_modulus?, geometry?);
    if let (Some(g), Geometry::Section(_)) = (shear_modulus, geometry) {
        let nu = youngs_modulus / (2.0 * g) - 1.0;
        if !(-1.0..0.5).contains(&nu) && shear_coefficient.is_none() {
            return Err(ctx.err(
                "beam.shear_modulus",
                format!("gives Poisson's ratio E/(2G) - 1 = {nu:.4}, outside (-1, 0.5); check E and G, or give beam.shear_coefficient"),
            ));
        }
    }
    let kelvin_voigt = non_negative(ctx, "beam.kelvin_voigt", rb.kelvin_voigt, 0.0);
    let air_damping = non_negative(ctx, "beam.air_damping", rb.air_damping, 0.0);
    Ok(Beam {
        length,
        density,
        youngs_modulus,
        geometry,
        shear_modulus,
        shear_coefficient,
        theory,
        kelvin_voigt: kelvin_voigt?,
        air_damping: air_damping?,
    })
}

/// `A` and `I`: given, or from `[beam.section]`, never both.
fn geometry(
    ctx: &Ctx,
    section: Option<RawSection>,
    area: Option<f64>,
    second_moment: Option<f64>,
) -> Checked<Geometry> {
    match (section, area, second_moment) {
        (Some(_), Some(_), _) => Err(ctx.err(
            "beam.area",
            "give either area + second_moment or a [beam.section], not both",
        )),
        (Some(_), None, Some(_)) => Err(ctx.err(
            "beam.second_moment",
            "give either area + second_moment or a [beam.section], not both",
        )),
        (Some(s), None, None) => section_of(ctx, s).map(Geometry::Section),
        (None, Some(a), Some(i)) => Ok(Geometry::Explicit {
            area: a,
            second_moment: i,
        }),
        (None, None, _) => Err(ctx.err(
            "beam.area",
            "is required (with beam.second_moment), or give a [beam.section]",
        )),
        (None, Some(_), None) => Err(ctx.err(
            "beam.second_moment",
            "is required with beam.area (I in m^4), or give a [beam.section]",
        )),
    }
}

/// `[beam.section]`: a rectangle (`width`, `thickness`), a circle (`diameter`) or a tube
/// (`diameter`, `wall` at most half the diameter); the keys of the other shapes refused.
fn section_of(ctx: &Ctx, s: RawSection) -> Checked<Section> {
    let shape = s.shape.as_deref().ok_or_else(|| {
        ctx.err(
            "beam.section.shape",
            "is required: \"rectangle\", \"circle\" or \"tube\"",
        )
    })?;
    match shape {
        "rectangle" => {
            for (k, v) in [("diameter", s.diameter), ("wall", s.wall)] {
                if v.is_some() {
                    return Err(ctx.err(
                        &format!("beam.section.{k}"),
                        "does not apply to shape \"rectangle\" (width, thickness)",
                    ));
                }
            }
            let width = required(
                ctx,
                "beam.section.width",
                s.width,
                "m, out of the bending plane",
            );
            let thickness = required(
                ctx,
                "beam.section.thickness",
                s.thickness,
                "m, in the bending plane",
            );
            Ok(Section::Rectangle {
                width: width?,
                thickness: thickness?,
            })
        }
        "circle" | "tube" => {
            for (k, v) in [("width", s.width), ("thickness", s.thickness)] {
                if v.is_some() {
                    return Err(ctx.err(
                        &format!("beam.section.{k}"),
                        format!("does not apply to shape \"{shape}\""),
                    ));
                }
            }
            let diameter = required(
                ctx,
                "beam.section.diameter",
                s.diameter,
                "outer diameter in m",
            )?;
            if shape == "circle" {
                if s.wall.is_some() {
                    return Err(ctx.err(
                        "beam.section.wall",
                        "does not apply to shape \"circle\"; use shape = \"tube\"",
                    ));
                }
                Ok(Section::Circle { diameter })
            } else {
                let wall = required(ctx, "beam.section.wall", s.wall, "wall thickness in m")?;
                if wall > diameter / 2.0 {
                    return Err(ctx.err(
                        "beam.section.wall",
                        format!("{wall} m is more than half the diameter {diameter} m"),
                    ));
                }
                Ok(Section::Tube { diameter, wall })
            }
        }
        other => {
            let hint = nearest(other, &["rectangle", "circle", "tube"])
                .map(|s| format!(": did you mean \"{s}\"? (expected"))
                .unwrap_or_else(|| "; expected".to_owned());
            let close = if hint.starts_with(':') { ")" } else { "" };
            Err(ctx.err(
                "beam.section.shape",
                format!(
                    "unknown shape \"{other}\"{hint} \"rectangle\", \"circle\" or \"tube\"{close}"
                ),
            ))
        }
    }
}
