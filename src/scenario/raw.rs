//! The scenario file as written (schema version 1, SPEC.md): every key optional here. Read
//! from the TOML document table by table, collecting every unknown key (with the nearest
//! valid name) and every value of the wrong type (in words: "a number", "a whole number")
//! before any validation. Defaults and validation are applied by [`super::validate`].

#![allow(missing_docs)] // the fields are the keys of SPEC.md, documented there and in the template

use toml_edit::{Item, TableLike, Value};

use super::diagnostic::{nearest, Problem};
use super::validate::{Ctx, Part};

/// Top level of a scenario file.
#[derive(Debug, Default)]
pub struct RawScenario {
    pub version: Option<i64>,
    pub model: Option<String>,
    pub name: Option<String>,
    pub beam: Option<RawBeam>,
    pub hub: Option<RawHub>,
    pub tip: Option<RawTip>,
    pub joint: Option<RawJoint>,
    pub modes: Option<RawModes>,
    pub input: Option<RawInput>,
    pub initial: Option<RawInitial>,
    pub simulation: Option<RawSimulation>,
    pub output: Option<RawOutput>,
    pub sensors: Option<RawSensors>,
    pub control: Option<RawControl>,
    pub reference: Option<RawInput>,
    pub motor: Option<RawMotor>,
}

/// `[motor]`.
#[derive(Debug, Default)]
pub struct RawMotor {
    pub resistance: Option<f64>,
    pub torque_constant: Option<f64>,
    pub back_emf_constant: Option<f64>,
    pub gear_ratio: Option<f64>,
    pub efficiency: Option<f64>,
    pub rotor_inertia: Option<f64>,
    pub voltage_limit: Option<f64>,
}

/// `[control]`.
#[derive(Debug, Default)]
pub struct RawControl {
    pub law: Option<String>,
    pub kp: Option<f64>,
    pub ki: Option<f64>,
    pub kd: Option<f64>,
    pub tip_gain: Option<f64>,
    pub strain_gain: Option<f64>,
    pub gains: Option<String>,
    pub reference_gain: Option<f64>,
    pub sample_rate: Option<f64>,
    pub torque_limit: Option<f64>,
    pub shaper: Option<String>,
    pub shaper_frequency: Option<f64>,
    pub shaper_damping: Option<f64>,
}

/// `[sensors]`.
#[derive(Debug, Default)]
pub struct RawSensors {
    pub strain_gauge: Option<f64>,
}

/// `[beam]`.
#[derive(Debug, Default)]
pub struct RawBeam {
    pub length: Option<f64>,
    pub density: Option<f64>,
    pub youngs_modulus: Option<f64>,
    pub area: Option<f64>,
    pub second_moment: Option<f64>,
    pub shear_modulus: Option<f64>,
    pub shear_coefficient: Option<f64>,
    pub theory: Option<String>,
    pub kelvin_voigt: Option<f64>,
    pub air_damping: Option<f64>,
    pub section: Option<RawSection>,
}

/// `[beam.section]`.
#[derive(Debug, Default)]
pub struct RawSection {
    pub shape: Option<String>,
    pub width: Option<f64>,
    pub thickness: Option<f64>,
    pub diameter: Option<f64>,
    pub wall: Option<f64>,
}

/// `[hub]`.
#[derive(Debug, Default)]
pub struct RawHub {
    pub inertia: Option<f64>,
    pub boundary: Option<String>,
}

/// `[tip]`.
#[derive(Debug, Default)]
pub struct RawTip {
    pub mass: Option<f64>,
    pub inertia: Option<f64>,
}

/// `[joint]`.
#[derive(Debug, Default)]
pub struct RawJoint {
    pub stiffness: Option<f64>,
    pub damping: Option<f64>,
    pub order: Option<f64>,
}

/// A number or a list of numbers (`modes.damping_ratio`).
#[derive(Debug)]
pub enum OneOrMany {
    /// One value for every mode.
    One(f64),
    /// One value per flexible mode.
    Many(Vec<f64>),
}

/// `[modes]`.
#[derive(Debug, Default)]
pub struct RawModes {
    pub count: Option<i64>,
    pub damping_ratio: Option<OneOrMany>,
}

/// `[input]`.
#[derive(Debug, Default)]
pub struct RawInput {
    pub kind: Option<String>,
    pub amplitude: Option<f64>,
    pub start: Option<f64>,
    pub duration: Option<f64>,
    pub frequency: Option<f64>,
    pub rate: Option<f64>,
    pub ramp_time: Option<f64>,
    pub file: Option<String>,
    pub columns: Option<Vec<String>>,
}

/// `[initial]`.
#[derive(Debug, Default)]
pub struct RawInitial {
    pub hub_angle: Option<f64>,
    pub modal_amplitudes: Option<Vec<f64>>,
    pub modal_velocities: Option<Vec<f64>>,
}

/// `[simulation]`.
#[derive(Debug, Default)]
pub struct RawSimulation {
    pub duration: Option<f64>,
    pub step: Option<f64>,
    pub method: Option<String>,
    pub derivative: Option<String>,
    pub history: Option<String>,
    pub dynamics: Option<String>,
    pub geometric_stiffening: Option<bool>,
}

/// `[output]`.
#[derive(Debug, Default)]
pub struct RawOutput {
    pub directory: Option<String>,
    pub every: Option<i64>,
}

/// A table of the document being read: reports its unknown keys when made, then reads keys
/// by type.
struct Reader<'c, 'd> {
    ctx: &'c Ctx<'c>,
    path: String,
    table: Option<&'d dyn TableLike>,
}

impl<'c, 'd> Reader<'c, 'd> {
    /// The table at `path` (`""` for the top level) with its keys `keys`; an absent table
    /// reads as empty.
    fn new(
        ctx: &'c Ctx<'c>,
        path: &str,
        item: Option<&'d Item>,
        keys: &'static [&'static str],
    ) -> Option<Self> {
        let item = item?;
        let Some(table) = item.as_table_like() else {
            ctx.report(
                path,
                Part::Value,
                Problem::WrongType {
                    expected: "a table",
                    found: describe(item),
                },
            );
            return None;
        };
        for (k, _) in table.iter() {
            if !keys.contains(&k) {
                let name = if path.is_empty() {
                    "the top level".to_owned()
                } else {
                    format!("[{path}]")
                };
                ctx.report(
                    &join(path, k),
                    Part::Key,
                    Problem::UnknownKey {
                        key: k.to_owned(),
                        table: name,
                        expected: keys.to_vec(),
                        suggestion: nearest(k, keys),
                    },
                );
            }
        }
        Some(Reader {
            ctx,
            path: path.to_owned(),
            table: Some(table),
        })
    }

    fn get(&self, key: &str) -> Option<&'d Item> {
        self.table?.get(key).filter(|i| !i.is_none())
    }

    fn wrong(&self, key: &str, expected: &'static str, item: &Item) {
        self.ctx.report(
            &join(&self.path, key),
            Part::Value,
            Problem::WrongType {
                expected,
                found: describe(item),
            },
        );
    }

    /// A number (a TOML integer or float).
    fn number(&self, key: &str) -> Option<f64> {
        let item = self.get(key)?;
        let v = as_number(item);
        if v.is_none() {
            self.wrong(key, "a number", item);
        }
        v
    }

    /// A whole number: a TOML integer, or a float that is one exactly (`1e3`).
    fn whole(&self, key: &str) -> Option<i64> {
        let item = self.get(key)?;
        let v = match item.as_value() {
            Some(Value::Integer(i)) => Some(*i.value()),
            Some(Value::Float(f)) => {
                let x = *f.value();
                // exactly representable as i64: |x| < 2^63
                (x.is_finite() && x.fract() == 0.0 && x.abs() < 9.2e18).then_some(x as i64)
            }
            _ => None,
        };
        if v.is_none() {
            self.wrong(key, "a whole number", item);
        }
        v
    }

    /// A string.
    fn string(&self, key: &str) -> Option<String> {
        let item = self.get(key)?;
        let v = item.as_str().map(str::to_owned);
        if v.is_none() {
            self.wrong(key, "a name in quotes", item);
        }
        v
    }

    /// A list of names in quotes.
    fn strings(&self, key: &str) -> Option<Vec<String>> {
        let item = self.get(key)?;
        let v = item.as_array().and_then(|a| {
            a.iter()
                .map(|v| v.as_str().map(str::to_owned))
                .collect::<Option<Vec<_>>>()
        });
        if v.is_none() {
            self.wrong(key, "a list of names in quotes", item);
        }
        v
    }

    /// `true` or `false`.
    fn boolean(&self, key: &str) -> Option<bool> {
        let item = self.get(key)?;
        let v = item.as_bool();
        if v.is_none() {
            self.wrong(key, "true or false", item);
        }
        v
    }

    /// A list of numbers.
    fn numbers(&self, key: &str) -> Option<Vec<f64>> {
        let item = self.get(key)?;
        let v = numbers(item);
        if v.is_none() {
            self.wrong(key, "a list of numbers", item);
        }
        v
    }

    /// A number or a list of numbers.
    fn one_or_many(&self, key: &str) -> Option<OneOrMany> {
        let item = self.get(key)?;
        let v = as_number(item)
            .map(OneOrMany::One)
            .or_else(|| numbers(item).map(OneOrMany::Many));
        if v.is_none() {
            self.wrong(key, "a number or a list of numbers", item);
        }
        v
    }

    /// A sub-table.
    fn table(&self, key: &str, keys: &'static [&'static str]) -> Option<Reader<'c, 'd>> {
        Reader::new(self.ctx, &join(&self.path, key), self.get(key), keys)
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_owned()
    } else {
        format!("{path}.{key}")
    }
}

fn as_number(item: &Item) -> Option<f64> {
    match item.as_value()? {
        Value::Integer(i) => Some(*i.value() as f64),
        Value::Float(f) => Some(*f.value()),
        _ => None,
    }
}

fn numbers(item: &Item) -> Option<Vec<f64>> {
    let a = item.as_array()?;
    a.iter()
        .map(|v| match v {
            Value::Integer(i) => Some(*i.value() as f64),
            Value::Float(f) => Some(*f.value()),
            _ => None,
        })
        .collect()
}

/// What a value is, in words, for "expected ..., found ...".
fn describe(item: &Item) -> String {
    match item {
        Item::Value(Value::String(s)) => format!("\"{}\" in quotes", s.value()),
        Item::Value(Value::Integer(i)) => format!("the whole number {}", i.value()),
        Item::Value(Value::Float(f)) => format!("the number {:?}", f.value()),
        Item::Value(Value::Boolean(b)) => format!("{}", b.value()),
        Item::Value(Value::Datetime(d)) => format!("the date {}", d.value()),
        Item::Value(Value::Array(_)) => "a list".to_owned(),
        Item::Value(Value::InlineTable(_)) | Item::Table(_) => "a table".to_owned(),
        Item::ArrayOfTables(_) => "a list of tables".to_owned(),
        Item::None => "nothing".to_owned(),
    }
}

/// Read the document `root` into a [`RawScenario`], reporting unknown keys and wrong types to
/// `ctx`; a key in error reads as absent.
pub(super) fn read(ctx: &Ctx, root: &Item) -> RawScenario {
    const TOP: &[&str] = &[
        "version",
        "model",
        "name",
        "beam",
        "hub",
        "tip",
        "joint",
        "modes",
        "input",
        "initial",
        "simulation",
        "output",
        "sensors",
        "control",
        "reference",
        "motor",
    ];
    let Some(top) = Reader::new(ctx, "", Some(root), TOP) else {
        return RawScenario::default();
    };
    let beam = top
        .table(
            "beam",
            &[
                "length",
                "density",
                "youngs_modulus",
                "area",
                "second_moment",
                "shear_modulus",
                "shear_coefficient",
                "theory",
                "kelvin_voigt",
                "air_damping",
                "section",
            ],
        )
        .map(|t| RawBeam {
            length: t.number("length"),
            density: t.number("density"),
            youngs_modulus: t.number("youngs_modulus"),
            area: t.number("area"),
            second_moment: t.number("second_moment"),
            shear_modulus: t.number("shear_modulus"),
            shear_coefficient: t.number("shear_coefficient"),
            theory: t.string("theory"),
            kelvin_voigt: t.number("kelvin_voigt"),
            air_damping: t.number("air_damping"),
            section: t
                .table(
                    "section",
                    &["shape", "width", "thickness", "diameter", "wall"],
                )
                .map(|s| RawSection {
                    shape: s.string("shape"),
                    width: s.number("width"),
                    thickness: s.number("thickness"),
                    diameter: s.number("diameter"),
                    wall: s.number("wall"),
                }),
        });
    RawScenario {
        version: top.whole("version"),
        model: top.string("model"),
        name: top.string("name"),
        beam,
        hub: top.table("hub", &["inertia", "boundary"]).map(|t| RawHub {
            inertia: t.number("inertia"),
            boundary: t.string("boundary"),
        }),
        tip: top.table("tip", &["mass", "inertia"]).map(|t| RawTip {
            mass: t.number("mass"),
            inertia: t.number("inertia"),
        }),
        joint: top
            .table("joint", &["stiffness", "damping", "order"])
            .map(|t| RawJoint {
                stiffness: t.number("stiffness"),
                damping: t.number("damping"),
                order: t.number("order"),
            }),
        modes: top
            .table("modes", &["count", "damping_ratio"])
            .map(|t| RawModes {
                count: t.whole("count"),
                damping_ratio: t.one_or_many("damping_ratio"),
            }),
        input: top
            .table(
                "input",
                &[
                    "kind",
                    "amplitude",
                    "start",
                    "duration",
                    "frequency",
                    "rate",
                    "ramp_time",
                    "file",
                    "columns",
                ],
            )
            .map(|t| RawInput {
                kind: t.string("kind"),
                amplitude: t.number("amplitude"),
                start: t.number("start"),
                duration: t.number("duration"),
                frequency: t.number("frequency"),
                rate: t.number("rate"),
                ramp_time: t.number("ramp_time"),
                file: t.string("file"),
                columns: t.strings("columns"),
            }),
        initial: top
            .table(
                "initial",
                &["hub_angle", "modal_amplitudes", "modal_velocities"],
            )
            .map(|t| RawInitial {
                hub_angle: t.number("hub_angle"),
                modal_amplitudes: t.numbers("modal_amplitudes"),
                modal_velocities: t.numbers("modal_velocities"),
            }),
        simulation: top
            .table(
                "simulation",
                &[
                    "duration",
                    "step",
                    "method",
                    "derivative",
                    "history",
                    "dynamics",
                    "geometric_stiffening",
                ],
            )
            .map(|t| RawSimulation {
                duration: t.number("duration"),
                step: t.number("step"),
                method: t.string("method"),
                derivative: t.string("derivative"),
                history: t.string("history"),
                dynamics: t.string("dynamics"),
                geometric_stiffening: t.boolean("geometric_stiffening"),
            }),
        output: top
            .table("output", &["directory", "every"])
            .map(|t| RawOutput {
                directory: t.string("directory"),
                every: t.whole("every"),
            }),
        sensors: top.table("sensors", &["strain_gauge"]).map(|t| RawSensors {
            strain_gauge: t.number("strain_gauge"),
        }),
        control: top
            .table(
                "control",
                &[
                    "law",
                    "kp",
                    "ki",
                    "kd",
                    "tip_gain",
                    "strain_gain",
                    "gains",
                    "reference_gain",
                    "sample_rate",
                    "torque_limit",
                    "shaper",
                    "shaper_frequency",
                    "shaper_damping",
                ],
            )
            .map(|t| RawControl {
                law: t.string("law"),
                kp: t.number("kp"),
                ki: t.number("ki"),
                kd: t.number("kd"),
                tip_gain: t.number("tip_gain"),
                strain_gain: t.number("strain_gain"),
                gains: t.string("gains"),
                reference_gain: t.number("reference_gain"),
                sample_rate: t.number("sample_rate"),
                torque_limit: t.number("torque_limit"),
                shaper: t.string("shaper"),
                shaper_frequency: t.number("shaper_frequency"),
                shaper_damping: t.number("shaper_damping"),
            }),
        reference: top
            .table(
                "reference",
                &[
                    "kind",
                    "amplitude",
                    "start",
                    "duration",
                    "frequency",
                    "rate",
                    "ramp_time",
                    "file",
                    "columns",
                ],
            )
            .map(|t| RawInput {
                kind: t.string("kind"),
                amplitude: t.number("amplitude"),
                start: t.number("start"),
                duration: t.number("duration"),
                frequency: t.number("frequency"),
                rate: t.number("rate"),
                ramp_time: t.number("ramp_time"),
                file: t.string("file"),
                columns: t.strings("columns"),
            }),
        motor: top
            .table(
                "motor",
                &[
                    "resistance",
                    "torque_constant",
                    "back_emf_constant",
                    "gear_ratio",
                    "efficiency",
                    "rotor_inertia",
                    "voltage_limit",
                ],
            )
            .map(|t| RawMotor {
                resistance: t.number("resistance"),
                torque_constant: t.number("torque_constant"),
                back_emf_constant: t.number("back_emf_constant"),
                gear_ratio: t.number("gear_ratio"),
                efficiency: t.number("efficiency"),
                rotor_inertia: t.number("rotor_inertia"),
                voltage_limit: t.number("voltage_limit"),
            }),
    }
}
