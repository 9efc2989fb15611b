//! The resolved scenario as TOML: every default written out, only the keys of the chosen model,
//! numbers in shortest round-trip form, so that `check`'s output is itself a valid scenario
//! that resolves to the same thing.

use std::fmt::Write;

use super::{DampingRatio, Geometry, InputKind, InputSpec, ModelKind, Scenario};
use crate::beam::{RootBoundary, Section};

fn num(x: f64) -> String {
    // toml floats need a dot or an exponent; `{:?}` is Rust's shortest round-trip form.
    let s = format!("{x:?}");
    if s.contains(['.', 'e', 'E']) || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn list(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|x| num(*x)).collect();
    format!("[{}]", items.join(", "))
}

fn quote(s: &str) -> String {
    toml_edit::Value::from(s).to_string().trim().to_owned()
}

/// Render `s` as a TOML document.
pub fn render(s: &Scenario) -> String {
    let mut o = String::new();
    let eb = s.model == ModelKind::EbFractional;
    let _ = writeln!(o, "version = {}", s.version);
    let _ = writeln!(o, "model = {}", quote(s.model.name()));
    let _ = writeln!(o, "name = {}", quote(&s.name));
    let b = &s.beam;
    let _ = writeln!(o, "\n[beam]");
    let _ = writeln!(o, "length = {}", num(b.length));
    let _ = writeln!(o, "density = {}", num(b.density));
    let _ = writeln!(o, "youngs_modulus = {}", num(b.youngs_modulus));
    if let Geometry::Explicit {
        area,
        second_moment,
    } = b.geometry
    {
        let _ = writeln!(o, "area = {}", num(area));
        let _ = writeln!(o, "second_moment = {}", num(second_moment));
    }
    if !eb {
        if let Some(g) = b.shear_modulus {
            let _ = writeln!(o, "shear_modulus = {}", num(g));
        }
        let _ = writeln!(
            o,
            "shear_coefficient = {}",
            num(b.resolved_shear_coefficient())
        );
        let _ = writeln!(o, "theory = {}", quote(b.theory.name()));
        let _ = writeln!(o, "kelvin_voigt = {}", num(b.kelvin_voigt));
        let _ = writeln!(o, "air_damping = {}", num(b.air_damping));
    }
    if let Geometry::Section(sec) = b.geometry {
        let _ = writeln!(o, "\n[beam.section]");
        match sec {
            Section::Rectangle { width, thickness } => {
                let _ = writeln!(
                    o,
                    "shape = \"rectangle\"\nwidth = {}\nthickness = {}",
                    num(width),
                    num(thickness)
                );
            }
            Section::Circle { diameter } => {
                let _ = writeln!(o, "shape = \"circle\"\ndiameter = {}", num(diameter));
            }
            Section::Tube { diameter, wall } => {
                let _ = writeln!(
                    o,
                    "shape = \"tube\"\ndiameter = {}\nwall = {}",
                    num(diameter),
                    num(wall)
                );
            }
        }
        let _ = writeln!(
            o,
            "# resolved: area = {} m^2, second_moment = {} m^4",
            num(sec.area()),
            num(sec.second_moment())
        );
    }
    let _ = writeln!(o, "\n[hub]\ninertia = {}", num(s.hub.inertia));
    if !eb {
        let bnd = match s.hub.boundary {
            RootBoundary::Pinned => "pinned",
            RootBoundary::Clamped => "clamped",
        };
        let _ = writeln!(o, "boundary = \"{bnd}\"");
    }
    let _ = writeln!(
        o,
        "\n[tip]\nmass = {}\ninertia = {}",
        num(s.tip.mass),
        num(s.tip.inertia)
    );
    let j = &s.joint;
    let _ = writeln!(
        o,
        "\n[joint]\nstiffness = {}\ndamping = {}\norder = {}",
        num(j.stiffness),
        num(j.damping),
        num(j.order)
    );
    let _ = writeln!(o, "\n[modes]\ncount = {}", s.modes.count);
    if eb {
        match &s.modes.damping_ratio {
            DampingRatio::Uniform(x) => {
                let _ = writeln!(o, "damping_ratio = {}", num(*x));
            }
            DampingRatio::PerMode(xs) => {
                let _ = writeln!(o, "damping_ratio = {}", list(xs));
            }
        }
    }
    render_signal(&mut o, "input", &s.input);
    let ini = &s.initial;
    let _ = writeln!(o, "\n[initial]");
    if s.hub.boundary == RootBoundary::Pinned {
        let _ = writeln!(o, "hub_angle = {}", num(ini.hub_angle));
    }
    let _ = writeln!(
        o,
        "modal_amplitudes = {}\nmodal_velocities = {}",
        list(&ini.modal_amplitudes),
        list(&ini.modal_velocities)
    );
    let sim = &s.simulation;
    let _ = writeln!(
        o,
        "\n[simulation]\nduration = {}\nstep = {}",
        num(sim.duration),
        num(sim.step)
    );
    let _ = writeln!(o, "method = {}", quote(sim.method.name()));
    let der = match sim.derivative {
        super::Derivative::Caputo => "caputo",
        super::Derivative::RiemannLiouville => "riemann-liouville",
    };
    let his = sim.history.name();
    let _ = writeln!(o, "derivative = \"{der}\"\nhistory = \"{his}\"");
    if !eb {
        let dynm = match sim.dynamics {
            super::Dynamics::Linear => "linear",
            super::Dynamics::Nonlinear => "nonlinear",
        };
        let _ = writeln!(
            o,
            "dynamics = \"{dynm}\"\ngeometric_stiffening = {}",
            sim.geometric_stiffening
        );
    }
    let _ = writeln!(
        o,
        "\n[output]\ndirectory = {}\nevery = {}",
        quote(&s.output.directory.to_string_lossy()),
        s.output.every
    );
    if let Some(c) = &s.control {
        render_control(&mut o, c, s.shaper.as_ref(), &s.reference);
    } else if let Some(sh) = &s.shaper {
        let _ = writeln!(o, "\n[control]\nlaw = \"none\"");
        render_shaper(&mut o, sh);
    }
    if let Some(m) = &s.motor {
        let _ = writeln!(
            o,
            "\n[motor]\nresistance = {}\ntorque_constant = {}\nback_emf_constant = {}\n\
             gear_ratio = {}\nefficiency = {}\nrotor_inertia = {}",
            num(m.resistance),
            num(m.torque_constant),
            num(m.back_emf_constant),
            num(m.gear_ratio),
            num(m.efficiency),
            num(m.rotor_inertia)
        );
        if let Some(v) = m.voltage_limit {
            let _ = writeln!(o, "voltage_limit = {}", num(v));
        }
    }
    // written only when given a value other than the default, so that the files of a run
    // without sensors keep their text
    if s.sensors.strain_gauge != 0.0 {
        let _ = writeln!(
            o,
            "\n[sensors]\nstrain_gauge = {}",
            num(s.sensors.strain_gauge)
        );
    }
    o
}

/// `[control]` and `[reference]` of a closed-loop scenario (absent from an open-loop one).
/// The `control.shaper` keys.
fn render_shaper(o: &mut String, sh: &crate::scenario::ShaperSpec) {
    use crate::input::Shaper;
    use std::fmt::Write as _;
    let kind = match sh.kind {
        Shaper::Zv => "zv",
        Shaper::Zvd => "zvd",
        Shaper::Ei => "ei",
    };
    let _ = writeln!(o, "shaper = \"{kind}\"");
    if let Some(f) = sh.frequency_hz {
        let _ = writeln!(
            o,
            "shaper_frequency = {}\nshaper_damping = {}",
            num(f),
            num(sh.damping)
        );
    }
}

fn render_control(
    o: &mut String,
    c: &crate::scenario::Control,
    shaper: Option<&crate::scenario::ShaperSpec>,
    r: &InputSpec,
) {
    use crate::scenario::ControlLaw;
    use std::fmt::Write as _;
    let _ = writeln!(o, "\n[control]");
    match &c.law {
        ControlLaw::Pid {
            kp,
            ki,
            kd,
            tip_gain,
            strain_gain,
        } => {
            let law = if *ki == 0.0 { "pd" } else { "pid" };
            let _ = writeln!(
                o,
                "law = \"{law}\"\nkp = {}\nki = {}\nkd = {}\ntip_gain = {}\nstrain_gain = {}",
                num(*kp),
                num(*ki),
                num(*kd),
                num(*tip_gain),
                num(*strain_gain)
            );
        }
        ControlLaw::StateFeedback {
            file,
            reference_gain,
            ..
        } => {
            let path = std::path::absolute(file).unwrap_or_else(|_| file.clone());
            let _ = writeln!(
                o,
                "law = \"state-feedback\"\ngains = {}\nreference_gain = {}",
                quote(&path.to_string_lossy()),
                num(*reference_gain)
            );
        }
    }
    if let Some(rate) = c.sample_rate {
        let _ = writeln!(o, "sample_rate = {}", num(rate));
    }
    if let Some(limit) = c.torque_limit {
        let _ = writeln!(o, "torque_limit = {}", num(limit));
    }
    if let Some(sh) = shaper {
        render_shaper(o, sh);
    }
    render_signal(o, "reference", r);
}

/// A signal table, `[input]` or `[reference]` (the same kinds and keys): the kind, the keys
/// it uses as given, the table's file and columns.
fn render_signal(o: &mut String, section: &str, i: &InputSpec) {
    let _ = writeln!(o, "\n[{section}]\nkind = {}", quote(i.kind.name()));
    let uses = |k: &str| i.kind.uses(k);
    if i.kind != InputKind::None && i.kind != InputKind::Table {
        let _ = writeln!(o, "start = {}", num(i.start));
    }
    for (k, v) in [
        ("amplitude", i.amplitude),
        ("duration", i.duration),
        ("frequency", i.frequency),
        ("rate", i.rate),
        ("ramp_time", i.ramp_time),
    ] {
        if let (true, Some(v)) = (uses(k), v) {
            let _ = writeln!(o, "{k} = {}", num(v));
        }
    }
    if let (InputKind::Table, Some(f)) = (i.kind, &i.file) {
        let _ = writeln!(o, "file = {}", quote(f));
    }
    if let (InputKind::Table, Some(c)) = (i.kind, &i.columns) {
        let names: Vec<String> = c.iter().map(|n| quote(n)).collect();
        let _ = writeln!(o, "columns = [{}]", names.join(", "));
    }
}
