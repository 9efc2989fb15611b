//! The scenario file, schema version 1 (SPEC.md "Scenario file").
//!
//! Pipeline: text (file or the built-in seed arm) -> `--set` edits ([`set`], toml_edit, keeping
//! the rest of the document untouched) -> serde into [`raw::RawScenario`] (unknown keys and wrong
//! types refused, with toml's spans) -> [`validate`]: defaults, ranges, consistency, keys of the
//! other model -> a resolved [`Scenario`]. Every error names the dotted key and where it is: the
//! file, line and column with the source line and a caret under the span, or the `--set`
//! argument (or option, [`Override`]) that put it there. Every problem is reported at once,
//! sorted by line ([`diagnostic::Diagnostics`]); keys that are accepted but have no effect are
//! warnings ([`Loaded::warnings`]).

pub mod diagnostic;
pub mod locate;
pub mod raw;
pub mod render;
pub mod set;
pub mod template;
pub mod validate;

use std::path::{Path, PathBuf};

use toml_edit::ImDocument;

use crate::beam::{Link, RootBoundary, Section, Theory};
use crate::input::Input;
pub use diagnostic::{Diagnostic, Diagnostics, Location, Problem};
pub use set::{Edit, Override};

/// The built-in default scenario: the seed eb-fractional arm.
pub const DEFAULT_SCENARIO: &str = include_str!("../scenarios/seed-eb-fractional.toml");

/// Upper bound on `modes.count` (documented in the README).
pub const MAX_MODES: usize = 400;
/// Upper bound on time steps x states of one run, checked before anything is allocated
/// (documented in the README): 2e9 state values.
pub const MAX_STEP_STATES: f64 = 2.0e9;
/// Upper bound on the number of time steps of one run.
pub const MAX_STEPS: f64 = 1.0e8;
/// Upper bound on the states `2 m (n + 1)` of `simulation.method = "gl-state-space"` (the
/// commensurate `A_r` of order `1/m`, dense; documented in the README). Its set-up factorises
/// the dense `A_r` system (`O(N^3)`) and each step is `O(N^2)`: measured (release, this
/// 2-core machine) 7.2 s of set-up at 3220 states (161 modes, `m = 10`) and 57 s at 6420 (the
/// fuzzer's case: 321 modes, `m = 10`, 82 s for 500 steps); 5.2 s for 500 steps at 2040 states
/// (101 modes, `m = 10`). Beyond it `gl` (the same scheme on the modal equations, `O(n)` per step)
/// or `trapezoidal` covers the run.
pub const MAX_STATE_SPACE_STATES: usize = 2048;

/// The two models.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    /// Euler-Bernoulli link with a fractional Kelvin-Voigt joint (seed 000, MODEL.md section 2).
    EbFractional,
    /// Timoshenko-family link with Kelvin-Voigt and air damping (seed 001, MODEL.md section 3).
    TimoshenkoKv,
}

impl ModelKind {
    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::EbFractional => "eb-fractional",
            ModelKind::TimoshenkoKv => "timoshenko-kv",
        }
    }
}

/// Area and second moment, given directly or by a section shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Geometry {
    /// `area` and `second_moment` given.
    Explicit {
        /// m^2
        area: f64,
        /// m^4
        second_moment: f64,
    },
    /// `[beam.section]` given.
    Section(Section),
}

impl Geometry {
    /// `A`, m^2.
    pub fn area(&self) -> f64 {
        match self {
            Geometry::Explicit { area, .. } => *area,
            Geometry::Section(s) => s.area(),
        }
    }
    /// `I`, m^4.
    pub fn second_moment(&self) -> f64 {
        match self {
            Geometry::Explicit { second_moment, .. } => *second_moment,
            Geometry::Section(s) => s.second_moment(),
        }
    }
    /// The thickness `h` in the bending plane, m, of the surface strain `(h/2) w''`
    /// (MODEL.md section 6): a rectangle's `thickness`, a circle's or a tube's outer
    /// `diameter`. With `area` and `second_moment` given directly the section's shape is not
    /// known; the strain then takes the solid rectangle of that `A` and `I`,
    /// `h = sqrt(12 I / A)` (`I = b h^3/12`, `A = b h`).
    pub fn bending_thickness(&self) -> f64 {
        match self {
            Geometry::Explicit {
                area,
                second_moment,
            } => (12.0 * second_moment / area).sqrt(),
            Geometry::Section(Section::Rectangle { thickness, .. }) => *thickness,
            Geometry::Section(Section::Circle { diameter })
            | Geometry::Section(Section::Tube { diameter, .. }) => *diameter,
        }
    }
}

/// `[beam]`, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Beam {
    /// `L`, m.
    pub length: f64,
    /// `rho`, kg/m^3.
    pub density: f64,
    /// `E`, Pa.
    pub youngs_modulus: f64,
    /// `A` and `I`.
    pub geometry: Geometry,
    /// `G`, Pa (timoshenko-kv).
    pub shear_modulus: Option<f64>,
    /// `k` as given (timoshenko-kv).
    pub shear_coefficient: Option<f64>,
    /// Beam theory (euler-bernoulli for eb-fractional).
    pub theory: Theory,
    /// `K_D`, Pa s.
    pub kelvin_voigt: f64,
    /// `c_a`, N s/m^2.
    pub air_damping: f64,
}

impl Beam {
    /// The shear coefficient used: as given, else Cowper's for the section with
    /// `nu = E/(2G) - 1`, else 5/6.
    pub fn resolved_shear_coefficient(&self) -> f64 {
        if let Some(k) = self.shear_coefficient {
            return k;
        }
        match (self.geometry, self.shear_modulus) {
            (Geometry::Section(s), Some(g)) => {
                s.cowper_shear_coefficient(self.youngs_modulus / (2.0 * g) - 1.0)
            }
            _ => 5.0 / 6.0,
        }
    }
}

/// `[hub]`, `[tip]`, `[joint]` resolved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hub {
    /// `J_h`, kg m^2.
    pub inertia: f64,
    /// Root boundary.
    pub boundary: RootBoundary,
}

/// `[tip]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tip {
    /// `M_p`, kg.
    pub mass: f64,
    /// `J_p`, kg m^2.
    pub inertia: f64,
}

/// `[joint]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    /// `c`, N m/rad.
    pub stiffness: f64,
    /// `d`, N m s^alpha/rad.
    pub damping: f64,
    /// `alpha`.
    pub order: f64,
}

/// `modes.damping_ratio`.
#[derive(Clone, Debug, PartialEq)]
pub enum DampingRatio {
    /// The same `xi` for every flexible mode.
    Uniform(f64),
    /// `[xi_1, xi_2, ...]`.
    PerMode(Vec<f64>),
}

/// `[modes]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    /// Flexible modes.
    pub count: usize,
    /// Modal damping ratios (eb-fractional).
    pub damping_ratio: DampingRatio,
}

/// `input.kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// `none`
    None,
    /// `step`
    Step,
    /// `pulse`
    Pulse,
    /// `bang-bang`
    BangBang,
    /// `sine`
    Sine,
    /// `spin-up`
    SpinUp,
    /// `table`
    Table,
}

impl InputKind {
    /// Every kind with its name.
    pub const ALL: [(InputKind, &'static str); 7] = [
        (InputKind::None, "none"),
        (InputKind::Step, "step"),
        (InputKind::Pulse, "pulse"),
        (InputKind::BangBang, "bang-bang"),
        (InputKind::Sine, "sine"),
        (InputKind::SpinUp, "spin-up"),
        (InputKind::Table, "table"),
    ];
    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(k, _)| *k == self)
            .map(|(_, n)| *n)
            .unwrap_or("none")
    }

    /// Whether this kind reads key `key` of `[input]` (SPEC.md: `amplitude` for step, pulse,
    /// bang-bang and sine; `start` for every kind but none and table; `duration` for pulse and
    /// bang-bang; `frequency` for sine; `rate` and `ramp_time` for spin-up; `file` for table).
    pub fn uses(self, key: &str) -> bool {
        use InputKind::*;
        match key {
            "kind" => true,
            "amplitude" => matches!(self, Step | Pulse | BangBang | Sine),
            "start" => !matches!(self, None | Table),
            "duration" => matches!(self, Pulse | BangBang),
            "frequency" => self == Sine,
            "rate" | "ramp_time" => self == SpinUp,
            "file" | "columns" => self == Table,
            _ => false,
        }
    }
}

/// `[input]`, as given (for printing back) and resolved into a signal.
#[derive(Clone, Debug, PartialEq)]
pub struct InputSpec {
    /// The kind.
    pub kind: InputKind,
    /// Keys as given.
    pub amplitude: Option<f64>,
    /// s
    pub start: f64,
    /// s
    pub duration: Option<f64>,
    /// Hz
    pub frequency: Option<f64>,
    /// rad/s
    pub rate: Option<f64>,
    /// s
    pub ramp_time: Option<f64>,
    /// As written in the file.
    pub file: Option<String>,
    /// `input.columns`: the table's time and value column names, as given.
    pub columns: Option<Vec<String>>,
    /// The resolved signal (a table read once and validated).
    pub signal: Input,
}

/// `[initial]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    /// rad, added to the rigid coordinate `q_0` (pinned hub).
    pub hub_angle: f64,
    /// `q_i(0)`, empty or one per coordinate (rigid mode first where there is one).
    pub modal_amplitudes: Vec<f64>,
    /// `q_i'(0)`, same layout.
    pub modal_velocities: Vec<f64>,
}

/// `simulation.method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodChoice {
    /// Pick the best method for the model (README).
    Auto,
    /// Grunwald-Letnikov derivative of the joint angle, implicit, first order.
    Gl,
    /// The paper's commensurate state space with GL on every state.
    GlStateSpace,
    /// Second order: trapezoidal rule + Lubich trapezoidal convolution quadrature.
    Trapezoidal,
    /// Exact discrete propagator (timoshenko-kv, linear, alpha = 1).
    Exact,
}

impl MethodChoice {
    /// Every method with its name.
    pub const ALL: [(MethodChoice, &'static str); 5] = [
        (MethodChoice::Auto, "auto"),
        (MethodChoice::Gl, "gl"),
        (MethodChoice::GlStateSpace, "gl-state-space"),
        (MethodChoice::Trapezoidal, "trapezoidal"),
        (MethodChoice::Exact, "exact"),
    ];
    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(k, _)| *k == self)
            .map(|(_, n)| *n)
            .unwrap_or("auto")
    }
}

/// `simulation.derivative`.
pub use crate::joint::Derivative;

/// `simulation.history`: the history mode of the steppers themselves.
pub use crate::fractional::HistoryMode;

/// `simulation.dynamics`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dynamics {
    /// Linear, inertial frame.
    Linear,
    /// Nonlinear rotating-frame terms (timoshenko-kv).
    Nonlinear,
}

/// `[simulation]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Simulation {
    /// s
    pub duration: f64,
    /// s
    pub step: f64,
    /// Method.
    pub method: MethodChoice,
    /// Caputo or Riemann-Liouville.
    pub derivative: Derivative,
    /// History sums.
    pub history: HistoryMode,
    /// Linear or nonlinear (timoshenko-kv).
    pub dynamics: Dynamics,
    /// Keep `K_g` (nonlinear).
    pub geometric_stiffening: bool,
}

impl Simulation {
    /// Number of time steps, `round(duration / step)`.
    pub fn steps(&self) -> usize {
        (self.duration / self.step).round() as usize
    }
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSpec {
    /// Output directory (relative paths are relative to the working directory).
    pub directory: PathBuf,
    /// Whether `directory` was given.
    pub directory_given: bool,
    /// Keep every k-th step.
    pub every: usize,
}

/// `[sensors]` (SPEC.md "Closed loop, sensors, motor").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensors {
    /// `strain_gauge`: distance from the root where `root_strain` is taken, m (default 0).
    pub strain_gauge: f64,
}

/// `control.law`.
#[derive(Clone, Debug, PartialEq)]
pub enum ControlLaw {
    /// `pd` (`ki = 0`) or `pid`: `u = kp (r - theta) + ki ∫(r - theta) - kd theta'
    /// - tip_gain w_def - strain_gain eps` (MODEL.md section 6).
    Pid {
        /// `kp`, N m/rad.
        kp: f64,
        /// `ki`, N m/(rad s) (0 for `pd`).
        ki: f64,
        /// `kd`, N m s/rad.
        kd: f64,
        /// `tip_gain`, N m/m.
        tip_gain: f64,
        /// `strain_gain`, N m.
        strain_gain: f64,
    },
    /// `state-feedback`: `u = -K x + reference_gain r`, `x = [q, q']`.
    StateFeedback {
        /// The row `K` (from `control.gains`), one entry per state.
        gains: Vec<f64>,
        /// The gains file, resolved against the scenario's folder.
        file: PathBuf,
        /// `reference_gain`.
        reference_gain: f64,
    },
}

/// `[motor]`: a DC servo driving the hub through a gearbox (MODEL.md section 6, armature
/// inductance neglected): `tau = eta K_g k_t (V - K_g k_m theta') / R_m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motor {
    /// `R_m`, ohm.
    pub resistance: f64,
    /// `k_t`, N m/A.
    pub torque_constant: f64,
    /// `k_m`, V s/rad.
    pub back_emf_constant: f64,
    /// `K_g`.
    pub gear_ratio: f64,
    /// `eta = eta_g eta_m`.
    pub efficiency: f64,
    /// `J_m`, kg m^2 at the motor shaft.
    pub rotor_inertia: f64,
    /// `voltage_limit`, V (`None`: none).
    pub voltage_limit: Option<f64>,
}

impl Motor {
    /// The back-EMF as a viscous damper at the hub, `eta K_g^2 k_t k_m / R_m`, N m s/rad.
    pub fn back_emf_damping(&self) -> f64 {
        self.efficiency * self.gear_ratio.powi(2) * self.torque_constant * self.back_emf_constant
            / self.resistance
    }
    /// The hub torque per volt, `eta K_g k_t / R_m`, N m/V.
    pub fn torque_per_volt(&self) -> f64 {
        self.efficiency * self.gear_ratio * self.torque_constant / self.resistance
    }
    /// The rotor's inertia at the hub, `K_g^2 J_m`, kg m^2.
    pub fn reflected_inertia(&self) -> f64 {
        self.gear_ratio.powi(2) * self.rotor_inertia
    }
}

/// `control.shaper` and its design mode (SPEC.md "Closed loop, sensors, motor"): the input
/// shaper of the reference, or of the open-loop `[input]` without a law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShaperSpec {
    /// `shaper`: zv, zvd, ei.
    pub kind: crate::input::Shaper,
    /// `shaper_frequency`, Hz (`None`: the lowest lightly damped pole of the driven system).
    pub frequency_hz: Option<f64>,
    /// `shaper_damping`, the damping ratio used with `shaper_frequency`.
    pub damping: f64,
}

/// `[control]` (SPEC.md "Closed loop, sensors, motor"), present only with a law other than
/// `none`.
#[derive(Clone, Debug, PartialEq)]
pub struct Control {
    /// The law and its gains.
    pub law: ControlLaw,
    /// `sample_rate`, Hz: `None` for a continuous controller.
    pub sample_rate: Option<f64>,
    /// `torque_limit`, N m: `None` for none.
    pub torque_limit: Option<f64>,
}

/// A validated scenario with every default applied.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Schema version (1).
    pub version: u32,
    /// Which model.
    pub model: ModelKind,
    /// Name (file stem, or `default` for the built-in one).
    pub name: String,
    /// `[beam]`.
    pub beam: Beam,
    /// `[hub]`.
    pub hub: Hub,
    /// `[tip]`.
    pub tip: Tip,
    /// `[joint]`.
    pub joint: Joint,
    /// `[modes]`.
    pub modes: Modes,
    /// `[input]`.
    pub input: InputSpec,
    /// `[initial]`.
    pub initial: Initial,
    /// `[simulation]`.
    pub simulation: Simulation,
    /// `[output]`.
    pub output: OutputSpec,
    /// `[sensors]`.
    pub sensors: Sensors,
    /// `[control]` (`None`: open loop, or `law = "none"`).
    pub control: Option<Control>,
    /// `control.shaper` (`None`: `"none"`).
    pub shaper: Option<ShaperSpec>,
    /// `[reference]`: the hub-angle reference `r(t)`, rad, with the kinds and keys of
    /// `[input]` (its `signal` is [`Input::None`] without it).
    pub reference: InputSpec,
    /// `[motor]` (`None`: `[input]` and the controller give the hub torque directly).
    pub motor: Option<Motor>,
}

impl Scenario {
    /// The physical link for the mode solvers.
    pub fn link(&self) -> Link {
        let b = &self.beam;
        Link {
            length: b.length,
            density: b.density,
            youngs_modulus: b.youngs_modulus,
            area: b.geometry.area(),
            second_moment: b.geometry.second_moment(),
            shear_modulus: b.shear_modulus.unwrap_or(f64::INFINITY),
            shear_coefficient: b.resolved_shear_coefficient(),
            theory: b.theory,
            hub_inertia: self.hub.inertia + self.motor.map_or(0.0, |m| m.reflected_inertia()),
            tip_mass: self.tip.mass,
            tip_inertia: self.tip.inertia,
            root: self.hub.boundary,
        }
    }

    /// Number of modal coordinates: the flexible modes plus the rigid mode of a pinned hub.
    pub fn coordinates(&self) -> usize {
        self.modes.count + usize::from(self.hub.boundary == RootBoundary::Pinned)
    }

    /// Damping ratio of every coordinate (rigid mode first with 0 where there is one).
    pub fn damping_ratios(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.coordinates());
        if self.hub.boundary == RootBoundary::Pinned {
            v.push(0.0);
        }
        match &self.modes.damping_ratio {
            DampingRatio::Uniform(x) => v.extend(std::iter::repeat_n(*x, self.modes.count)),
            DampingRatio::PerMode(xs) => v.extend_from_slice(xs),
        }
        v
    }

    /// The resolved scenario as TOML (what `flexlink check` prints and `scenario.toml` holds).
    pub fn to_toml(&self) -> String {
        render::render(self)
    }
}

/// Where a scenario's text came from.
#[derive(Clone, Debug)]
pub struct Source {
    /// The TOML text.
    pub text: String,
    /// The file, if any (relative `input.file` paths resolve against its folder).
    pub path: Option<PathBuf>,
}

impl Source {
    /// The built-in default scenario.
    pub fn builtin() -> Self {
        Source {
            text: DEFAULT_SCENARIO.to_owned(),
            path: None,
        }
    }
    /// Read a scenario file.
    pub fn read(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_owned(),
            source,
        })?;
        Ok(Source {
            text,
            path: Some(path.to_owned()),
        })
    }
    /// How errors name this source.
    pub fn label(&self) -> String {
        self.path.as_ref().map_or_else(
            || "built-in scenario".to_owned(),
            |p| p.display().to_string(),
        )
    }
    /// The default `name`: the file stem, `default` for the built-in scenario.
    pub fn default_name(&self) -> String {
        self.path.as_ref().and_then(|p| p.file_stem()).map_or_else(
            || "default".to_owned(),
            |s| s.to_string_lossy().into_owned(),
        )
    }
}

/// A scenario error: what is wrong, which key, and where.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("cannot read scenario file {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A `--set` argument (or an option that sets a key) is malformed.
    #[error("{arg}: {reason}")]
    BadSet {
        /// The argument: `--set KEY=VALUE`, `--count 0`.
        arg: String,
        /// What is wrong.
        reason: String,
    },
    /// Keys missing, unknown, of the wrong type or out of range: every one found, sorted by
    /// line, each with its key and location.
    #[error("{0}")]
    Invalid(Diagnostics),
}

impl ScenarioError {
    /// The dotted key the (first) error is about, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid(d) => d.0.first().and_then(|d| d.key.as_deref()),
            _ => None,
        }
    }

    /// Every diagnostic (none for a file that cannot be read or a malformed `--set`).
    pub fn diagnostics(&self) -> &[Diagnostic] {
        match self {
            ScenarioError::Invalid(d) => &d.0,
            _ => &[],
        }
    }
}

/// A validated scenario and the warnings of its loading.
#[derive(Debug)]
pub struct Loaded {
    /// The scenario.
    pub scenario: Scenario,
    /// Keys accepted that have no effect (`input.frequency` with a step input), in file order.
    /// `Display` gives the full text with the source line; the binary prints each as
    /// `warning: {w}` on stderr unless `--quiet`.
    pub warnings: Vec<Diagnostic>,
}

/// Load, edit (`--set KEY=VALUE`, in order) and validate a scenario; the warnings are dropped
/// (see [`load_with`]).
pub fn load(source: &Source, sets: &[String]) -> Result<Scenario, ScenarioError> {
    load_with(source, sets, &[]).map(|l| l.scenario)
}

/// Load, edit (`sets`, then `overrides` such as `flexlink modes --count N`, each named by its
/// option in errors) and validate a scenario, with its warnings.
pub fn load_with(
    source: &Source,
    sets: &[String],
    overrides: &[Override],
) -> Result<Loaded, ScenarioError> {
    let original = ImDocument::parse(source.text.clone()).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let (line, column) = locate::line_col(&source.text, span.start);
        ScenarioError::Invalid(Diagnostics(vec![Diagnostic {
            key: None,
            location: Location::File {
                label: source.label(),
                line,
                column,
                excerpt: diagnostic::Excerpt::of(&source.text, span),
            },
            problem: Problem::Syntax(e),
        }]))
    })?;
    let mut edits = sets
        .iter()
        .map(|a| Edit::parse_set(a))
        .collect::<Result<Vec<_>, _>>()?;
    edits.extend(overrides.iter().map(Override::edit));
    let edited = if edits.is_empty() {
        set::Edited {
            text: source.text.clone(),
            set_keys: Vec::new(),
        }
    } else {
        set::apply(original.clone().into_mut(), &edits)?
    };
    let v = validate::validate(source, &original, &edited)?;
    Ok(Loaded {
        scenario: v.scenario,
        warnings: v.warnings,
    })
}
