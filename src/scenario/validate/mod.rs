//! Defaults and validation: raw scenario -> [`Scenario`] (SPEC.md "Scenario file"), one module
//! per table, each a function from the raw table to the resolved one.
//!
//! Every value is checked: finite, in range, consistent with the others (`area` +
//! `second_moment` against `[beam.section]`, list lengths against `modes.count`), keys of the
//! other model refused, and an estimate of steps x states refused before anything is allocated.
//! Every problem is collected (the tables are independent; within a table, independent keys
//! are checked before `?`), sorted by line, and returned at once.

mod beam;
mod control;
mod hub;
mod initial;
mod input;
mod joint;
mod modes;
mod motor;
mod output;
mod reference;
mod sensors;
mod simulation;
mod tip;
mod top;

use std::cell::RefCell;

use toml_edit::ImDocument;

pub use input::{read_table, MAX_TABLE_BYTES};

use super::diagnostic::{nearest, Diagnostic, Diagnostics, Excerpt, Location, Problem};
use super::set::Edited;
use super::{locate, raw, ModelKind, Scenario, ScenarioError, Source};
use crate::beam::RootBoundary;

/// A problem was reported to the [`Ctx`]; the value it is about is unusable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reported;

/// The outcome of one check: the value, or [`Reported`].
pub type Checked<T> = Result<T, Reported>;

/// What part of an entry a diagnostic underlines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// The key (an unknown key).
    Key,
    /// The value (a wrong type, an unknown name).
    Value,
    /// `key = value` (a value out of range or inconsistent).
    Entry,
}

/// Where problems point, and the problems found so far.
pub struct Ctx<'a> {
    source: &'a Source,
    original: &'a ImDocument<String>,
    edited: &'a Edited,
    errors: RefCell<Vec<Diagnostic>>,
    warnings: RefCell<Vec<Diagnostic>>,
}

impl Ctx<'_> {
    /// The location of a dotted key: the edit that set it (`--set ...`, `--count ...`), else
    /// its position in the original text (or its deepest table's), else the file alone.
    fn location(&self, key: &str, part: Part) -> Location {
        if let Some((index, arg)) = self.edited.set_origin(key) {
            return Location::Argument {
                arg: arg.to_owned(),
                index,
            };
        }
        let label = self.source.label();
        let Some(found) = locate::find(self.original, key) else {
            return Location::Whole { label };
        };
        let span = match (part, found.key, found.value) {
            (Part::Value, _, Some(v)) if found.exact => Some(v),
            (Part::Entry, Some(k), Some(v)) if found.exact => Some(k.start..v.end.max(k.end)),
            (_, k, _) => k,
        };
        let Some(span) = span else {
            return Location::Whole { label };
        };
        let text = &self.source.text;
        let (line, column) = locate::line_col(text, span.start);
        Location::File {
            label,
            line,
            column,
            excerpt: Excerpt::of(text, span),
        }
    }

    /// Whether `key` itself is written somewhere (in the file or by an edit).
    fn is_written(&self, key: &str) -> bool {
        self.edited.set_origin(key).is_some()
            || locate::find(self.original, key).is_some_and(|f| f.exact)
    }

    /// Report `problem` about `key` (once per key: a key already in error is not reported again).
    pub fn report(&self, key: &str, part: Part, problem: Problem) -> Reported {
        self.push(key, problem, || self.location(key, part))
    }

    fn push(&self, key: &str, problem: Problem, location: impl FnOnce() -> Location) -> Reported {
        let mut errors = self.errors.borrow_mut();
        if !errors.iter().any(|d| d.key.as_deref() == Some(key)) {
            errors.push(Diagnostic {
                key: (!key.is_empty()).then(|| key.to_owned()),
                problem,
                location: location(),
            });
        }
        Reported
    }

    /// A failed check of `key`.
    pub fn err(&self, key: &str, message: impl Into<String>) -> Reported {
        self.report(key, Part::Entry, Problem::Check(message.into()))
    }

    /// A failed check of `key` that `cause` brought about (`input.frequency` is required
    /// because of `input.kind`): a key written nowhere is blamed on where `cause` was written
    /// when that is an edit.
    pub fn err_because(&self, key: &str, cause: &str, message: impl Into<String>) -> Reported {
        if !self.is_written(key) {
            if let Some((index, arg)) = self.edited.set_origin(cause) {
                let location = || Location::Argument {
                    arg: arg.to_owned(),
                    index,
                };
                return self.push(key, Problem::Check(message.into()), location);
            }
        }
        self.err(key, message)
    }

    /// A key that is accepted but has no effect.
    pub fn warn(&self, key: &str, message: impl Into<String>) {
        self.warnings.borrow_mut().push(Diagnostic {
            key: Some(key.to_owned()),
            problem: Problem::Check(message.into()),
            location: self.location(key, Part::Entry),
        });
    }
}

fn finite(ctx: &Ctx, key: &str, v: f64) -> Checked<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ctx.err(key, format!("must be a finite number, got {v}")))
    }
}

fn positive(ctx: &Ctx, key: &str, v: Option<f64>) -> Checked<Option<f64>> {
    match v {
        None => Ok(None),
        Some(v) => {
            finite(ctx, key, v)?;
            if v > 0.0 {
                Ok(Some(v))
            } else {
                Err(ctx.err(key, format!("must be positive, got {v}")))
            }
        }
    }
}

fn non_negative(ctx: &Ctx, key: &str, v: Option<f64>, default: f64) -> Checked<f64> {
    match v {
        None => Ok(default),
        Some(v) => {
            finite(ctx, key, v)?;
            if v >= 0.0 {
                Ok(v)
            } else {
                Err(ctx.err(key, format!("must be zero or positive, got {v}")))
            }
        }
    }
}

fn required(ctx: &Ctx, key: &str, v: Option<f64>, what: &str) -> Checked<f64> {
    positive(ctx, key, v)?.ok_or_else(|| ctx.err(key, format!("is required: {what}")))
}

fn choice<T: Copy>(
    ctx: &Ctx,
    key: &str,
    v: Option<&str>,
    options: &[(T, &str)],
    default: T,
) -> Checked<T> {
    let Some(v) = v else { return Ok(default) };
    options
        .iter()
        .find(|(_, n)| *n == v)
        .map(|(t, _)| *t)
        .ok_or_else(|| {
            let names: Vec<&str> = options.iter().map(|(_, n)| *n).collect();
            ctx.report(
                key,
                Part::Value,
                Problem::UnknownValue {
                    value: v.to_owned(),
                    suggestion: nearest(v, &names).map(str::to_owned),
                    expected: names.into_iter().map(str::to_owned).collect(),
                },
            )
        })
}

fn not_for(ctx: &Ctx, key: &str, given: bool, model: ModelKind) -> Checked<()> {
    if given {
        let other = match model {
            ModelKind::EbFractional => "timoshenko-kv",
            ModelKind::TimoshenkoKv => "eb-fractional",
        };
        Err(ctx.err(
            key,
            format!(
                "is a key of model {other}; it does not apply to model {}",
                model.name()
            ),
        ))
    } else {
        Ok(())
    }
}

/// A validated scenario and its warnings (keys accepted that have no effect).
#[derive(Debug)]
pub struct Validated {
    /// The scenario.
    pub scenario: Scenario,
    /// One per key that has no effect, in file order.
    pub warnings: Vec<Diagnostic>,
}

/// Validate the edited text of `source` (whose own text parsed as `original`) into a
/// [`Scenario`], or every problem found.
pub fn validate(
    source: &Source,
    original: &ImDocument<String>,
    edited: &Edited,
) -> Result<Validated, ScenarioError> {
    let doc = ImDocument::parse(edited.text.clone()).map_err(|e| {
        ScenarioError::Invalid(Diagnostics(vec![Diagnostic {
            key: None,
            location: Location::Whole {
                label: source.label(),
            },
            problem: Problem::Syntax(e),
        }]))
    })?;
    let ctx = Ctx {
        source,
        original,
        edited,
        errors: RefCell::new(Vec::new()),
        warnings: RefCell::new(Vec::new()),
    };
    let raw = raw::read(&ctx, doc.as_item());
    let scenario = resolve(&ctx, raw);
    let errors = ctx.errors.into_inner();
    match scenario {
        Ok(scenario) if errors.is_empty() => {
            let mut warnings = ctx.warnings.into_inner();
            warnings.sort_by_key(|d| match &d.location {
                Location::File { line, column, .. } => (0, *line, *column),
                _ => (1, 0, 0),
            });
            Ok(Validated { scenario, warnings })
        }
        _ => Err(ScenarioError::Invalid(Diagnostics::sorted(errors))),
    }
}

/// Every table in turn, in the order of SPEC.md; a table that depends on another skips the
/// checks it cannot make when that one is in error.
fn resolve(ctx: &Ctx, raw: raw::RawScenario) -> Checked<Scenario> {
    let (model, name) = top::top(ctx, raw.version, raw.model, raw.name);
    let model = model?;
    let beam = beam::beam(ctx, raw.beam, model);
    let hub = hub::hub(ctx, raw.hub, model);
    let tip = tip::tip(ctx, raw.tip);
    let joint = joint::joint(ctx, raw.joint, model);
    let modes = modes::modes(ctx, raw.modes, model);
    let boundary = hub.as_ref().ok().map(|h| h.boundary);
    let coordinates = match (&modes, boundary) {
        (Ok(m), Some(b)) => Some(m.count + usize::from(b == RootBoundary::Pinned)),
        _ => None,
    };
    let order = joint.as_ref().ok().map(|j| j.order);
    let simulation = simulation::simulation(ctx, raw.simulation, model, order.zip(coordinates));
    let input = input::input(ctx, raw.input, boundary, ctx.source.path.as_deref());
    let initial = initial::initial(
        ctx,
        raw.initial,
        boundary.zip(modes.as_ref().ok().map(|m| m.count)),
    );
    let name = name?;
    let output = output::output(ctx, raw.output, &name);
    let length = beam.as_ref().ok().map(|b| b.length);
    let sensors = sensors::sensors(ctx, raw.sensors, length);
    let step = simulation.as_ref().ok().map(|s| s.step);
    let linear_ode = match (&joint, boundary, &simulation) {
        (Ok(j), Some(b), Ok(s)) => Some(if b == RootBoundary::Clamped {
            Err("a clamped hub's angle is prescribed")
        } else if j.order != 1.0 && j.damping != 0.0 {
            Err("the joint has a fractional damper (joint.order < 1)")
        } else if s.dynamics == super::Dynamics::Nonlinear {
            Err("simulation.dynamics = \"nonlinear\"")
        } else {
            Ok(())
        }),
        _ => None,
    };
    let shaper = control::shaper(ctx, raw.control.as_ref());
    let loop_fits = control::loop_fits(model, linear_ode, simulation.as_ref().ok());
    let has_law = raw
        .control
        .as_ref()
        .and_then(|c| c.law.as_deref())
        .is_some_and(|l| l != "none");
    let fractional_loop = has_law
        && matches!(model, ModelKind::EbFractional | ModelKind::TimoshenkoKv)
        && matches!(loop_fits, Some(Ok(())));
    let control = control::control(
        ctx,
        raw.control,
        coordinates,
        step,
        ctx.source.path.as_deref(),
        loop_fits,
    );
    if raw.reference.is_some() && !has_law {
        // an open-loop run: [input] drives it, a reference is never read
        ctx.warn(
            "reference",
            "has no effect without a control.law (the run is open loop)",
        );
    }
    let reference = reference::reference(ctx, raw.reference, ctx.source.path.as_deref());
    let motor = motor::motor(
        ctx,
        raw.motor,
        linear_ode,
        order.zip(joint.as_ref().ok().map(|j| j.damping)),
        fractional_loop,
    );
    let scenario = Scenario {
        version: 1,
        model,
        name,
        beam: beam?,
        hub: hub?,
        tip: tip?,
        joint: joint?,
        modes: modes?,
        input: input?,
        initial: initial?,
        simulation: simulation?,
        output: output?,
        sensors: sensors?,
        control: control?,
        shaper: shaper?,
        reference: reference?,
        motor: motor?,
    };
    hub::inertia_scale(ctx, &scenario)?;
    simulation::exact_fits(ctx, &scenario)?;
    Ok(scenario)
}

#[cfg(test)]
mod tests {
    use crate::scenario::{load, Source};

    fn errors(sets: &[&str]) -> Vec<(String, String)> {
        let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
        load(&Source::builtin(), &sets)
            .unwrap_err()
            .diagnostics()
            .iter()
            .map(|d| (d.key.clone().unwrap_or_default(), d.problem.to_string()))
            .collect()
    }

    #[test]
    fn whole_numbers_accept_exact_floats_only() {
        let ok = load(&Source::builtin(), &["modes.count=2e1".into()]).unwrap();
        assert_eq!(ok.modes.count, 20);
        let e = errors(&["modes.count=2.5"]);
        assert_eq!(e[0].1, "expected a whole number, found the number 2.5");
        let e = errors(&["output.every=1e30"]);
        assert_eq!(e[0].1, "expected a whole number, found the number 1e30");
    }

    #[test]
    fn independent_tables_are_all_checked_and_a_key_is_reported_once() {
        let e = errors(&[
            "tip.mass=-1",
            "joint.order=2",
            "joint.damping=-1",
            "simulation.history=\"fastt\"",
            "tip.mass=\"heavy\"",
        ]);
        let keys: Vec<&str> = e.iter().map(|(k, _)| k.as_str()).collect();
        // sorted by the --set that wrote each key (the last one for tip.mass)
        assert_eq!(
            keys,
            [
                "joint.order",
                "joint.damping",
                "simulation.history",
                "tip.mass"
            ]
        );
        assert!(e[2].1.contains("did you mean \"fast\"?"), "{e:?}");
    }
}
