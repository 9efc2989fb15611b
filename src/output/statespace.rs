//! `flexlink statespace`: the linear model as named matrices for control design (SPEC.md).
//! The matrices come from the same code that the simulator steps
//! ([`crate::model::eb_fractional::EbFractionalModel::commensurate_state_space`]).

use std::path::Path;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::columns::statespace::{
    self as names, COMMENSURATE_OUTPUTS, MODAL_COORDINATE_UNIT, MODAL_RATE_UNIT, ODE_OUTPUTS,
    REFERENCE, TAU,
};
use super::{fmt_num, write_atomic, Column, OutputError};
use crate::model::eb_fractional::CommensurateStateSpace;
use crate::model::oustaloup::{Approximation, RangeError};
use crate::model::timoshenko_kv::LinearStateSpace;

/// Unit of a state of the Oustaloup filter (`statespace --approximate`).
const OUSTALOUP_UNIT: &str = "N m s^(1+alpha) (a cell of the Oustaloup filter, driven by d theta)";

/// The names of `columns` as owned strings.
fn owned_names(columns: &[Column]) -> Vec<String> {
    columns.iter().map(|c| c.name.to_owned()).collect()
}

/// A matrix with its name, row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NamedMatrix {
    /// File stem in CSV form, key in JSON.
    pub name: String,
    /// Rows.
    pub rows: Vec<Vec<f64>>,
}

impl NamedMatrix {
    /// From a nalgebra matrix.
    pub fn from_matrix(name: &str, m: &DMatrix<f64>) -> Self {
        NamedMatrix {
            name: name.to_owned(),
            rows: (0..m.nrows())
                .map(|i| m.row(i).iter().copied().collect())
                .collect(),
        }
    }
    /// A column vector as an n x 1 matrix.
    pub fn column(name: &str, v: &DVector<f64>) -> Self {
        NamedMatrix {
            name: name.to_owned(),
            rows: v.iter().map(|x| vec![*x]).collect(),
        }
    }
    /// A row vector as a 1 x n matrix.
    pub fn row(name: &str, v: &DVector<f64>) -> Self {
        NamedMatrix {
            name: name.to_owned(),
            rows: vec![v.iter().copied().collect()],
        }
    }
}

/// `matrices` as a JSON object `{name: rows}` in the order of the list (SPEC.md), read back
/// in the order written.
mod keyed {
    use super::NamedMatrix;
    use serde::de::{MapAccess, Visitor};
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(m: &[NamedMatrix], s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(m.iter().map(|m| (&m.name, &m.rows)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<NamedMatrix>, D::Error> {
        struct Keyed;
        impl<'de> Visitor<'de> for Keyed {
            type Value = Vec<NamedMatrix>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of matrices keyed by name")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some((name, rows)) = map.next_entry::<String, Vec<Vec<f64>>>()? {
                    out.push(NamedMatrix { name, rows });
                }
                Ok(out)
            }
        }
        d.deserialize_map(Keyed)
    }
}

/// An exported linear model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateSpaceExport {
    /// Scenario name.
    pub scenario: String,
    /// Model name.
    pub model: String,
    /// The equations the matrices belong to, in words.
    pub form: String,
    /// Fractional order `alpha` of the joint.
    pub order: f64,
    /// Base order `1/m` of the commensurate state (1 for an ODE).
    pub base_order: f64,
    /// Matrices in the order of `form`; in JSON an object keyed by name, each a row-major
    /// nested array (SPEC.md: `j["matrices"]["A"]`), keys in this order.
    #[serde(with = "keyed")]
    pub matrices: Vec<NamedMatrix>,
    /// State names.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Output names.
    pub outputs: Vec<String>,
    /// Units of states, inputs and outputs.
    pub units: Vec<(String, String)>,
    /// `statespace --approximate`: how `s^alpha` was replaced and the measured error; absent
    /// in the other forms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub approximation: Option<ApproximationReport>,
}

/// What `statespace --approximate` did ([`crate::model::oustaloup`]): the filter and the
/// measured worst relative FRF error of the exported `A, B, C, D` against the exact model's
/// transfer function (`Arm::transfer`), in the band and outside it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ApproximationReport {
    /// `oustaloup`, or `exact` where the arm has no fractional damper (`alpha = 1` or `d = 0`:
    /// the matrices are the exact ODE and there is nothing to approximate).
    pub method: String,
    /// `[w_b, w_h]`, Hz (`null` when exact).
    pub band_hz: Option<[f64; 2]>,
    /// The filter's order `N`: pole-zero pairs, states `oustaloup1..N` (0 when exact).
    pub filter_order: usize,
    /// `K = w_h^alpha`.
    pub gain: Option<f64>,
    /// `z_k`, rad/s: the filter's zeros are at `s = -z_k`.
    pub zeros_rad_s: Vec<f64>,
    /// `p_k`, rad/s: the filter's poles are at `s = -p_k`.
    pub poles_rad_s: Vec<f64>,
    /// The closed-form ripple `2 sin(pi alpha) e^{-pi^2 N / ln(w_h/w_b)}` of `H / s^alpha`
    /// in the middle of the band.
    pub ripple: Option<f64>,
    /// The worst relative FRF error over the whole band `[w_b, w_h]`.
    pub error_in_band: Option<RangeError>,
    /// ... over the arm's own frequencies (lowest to highest of its modes and joint corners).
    pub error_over_the_arm: Option<RangeError>,
    /// ... over the decade below the band.
    pub error_below_band: Option<RangeError>,
    /// ... over the decade above the band.
    pub error_above_band: Option<RangeError>,
    /// Largest real part of the eigenvalues of `A`, 1/s (negative: stable); `null` if the
    /// eigenvalues did not converge. Computed in double precision: its rounding is
    /// `~ u max|A|` ([`Self::max_abs_a`]).
    pub max_eigenvalue_real_part: Option<f64>,
    /// The approximated system's own worst relative FRF error over the arm's frequencies, by
    /// the identity `Y_a / Y - 1 = -d (H - s^alpha) / (1 / Y_theta + d (H - s^alpha))`
    /// ([`crate::model::oustaloup::filter_error`]): what the filter costs. The `error_*`
    /// fields measure the exported matrices through a (balanced) dense resolvent, which adds
    /// its rounding; they agree with this where that rounding is small (400 modes: both
    /// 3.5e-4).
    /// `null` when exact (or not given).
    #[serde(default)]
    pub filter_error_over_the_arm: Option<RangeError>,
    /// `max |A_ij|` of the exported `A` (the scale of the rounding of any dense evaluation of
    /// it); `null` when not given.
    #[serde(default)]
    pub max_abs_a: Option<f64>,
}

impl StateSpaceExport {
    /// The commensurate form of seed 000: `D^{1/m} x = A_r x + b tau`, `w(L) = c x`,
    /// `A_r = A - b r^T`.
    pub fn commensurate(scenario: &str, order: f64, ss: &CommensurateStateSpace) -> Self {
        let units = ss
            .state_names
            .iter()
            .map(|n| {
                let u = if n.starts_with('q') {
                    MODAL_COORDINATE_UNIT.to_owned()
                } else if n.starts_with("dq") {
                    MODAL_RATE_UNIT.to_owned()
                } else {
                    let p = n.trim_start_matches("D^").split(' ').next().unwrap_or("");
                    format!("rad/s^{p}")
                };
                (n.clone(), u)
            })
            .chain(names::units(&[TAU]))
            .chain(names::units(&COMMENSURATE_OUTPUTS))
            .collect();
        StateSpaceExport {
            scenario: scenario.to_owned(),
            model: "eb-fractional".to_owned(),
            form: format!(
                "D^(1/{m}) x = A_r x + b tau, tip_position = c x, A_r = A - b r (Caputo derivatives, from rest); joint torque T_j = tau - r x",
                m = ss.order_denominator
            ),
            order,
            base_order: 1.0 / ss.order_denominator as f64,
            matrices: vec![
                NamedMatrix::from_matrix("A_r", &ss.a_r),
                NamedMatrix::from_matrix("A", &ss.a),
                NamedMatrix::column("b", &ss.b),
                NamedMatrix::row("r", &ss.r),
                NamedMatrix::row("c", &ss.c),
            ],
            states: ss.state_names.clone(),
            inputs: owned_names(&[TAU]),
            outputs: owned_names(&COMMENSURATE_OUTPUTS),
            units,
            approximation: None,
        }
    }

    /// The ODE form of model timoshenko-kv (linear): `dx/dt = A x + B u`, `y = C x + D u`,
    /// `x = [q, dq]`, `u = [tau]`, `y = [hub_angle, tip_position, tip_deflection]`
    /// ([`crate::model::timoshenko_kv::TimoshenkoKvModel::state_space`]). For `alpha < 1` the
    /// fractional damper is the extra row `F`: the plant input is `tau - D^alpha (F x)`.
    pub fn ode(scenario: &str, ss: &LinearStateSpace) -> Self {
        let n = ss.states() / 2;
        let mut units: Vec<(String, String)> = ss
            .state_names
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let u = if k < n {
                    MODAL_COORDINATE_UNIT
                } else {
                    MODAL_RATE_UNIT
                };
                (name.clone(), u.to_owned())
            })
            .collect();
        units.extend(names::units(&[TAU]));
        units.extend(names::units(&ODE_OUTPUTS));
        let mut matrices = vec![
            NamedMatrix::from_matrix("A", &ss.a),
            NamedMatrix::column("B", &ss.b),
            NamedMatrix::from_matrix("C", &ss.c),
            NamedMatrix::column("D", &ss.d),
        ];
        let form = match &ss.fractional_feedback {
            None => "dx/dt = A x + B u, y = C x + D u, x = [q, dq], u = [tau], y = [hub_angle, tip_position, tip_deflection]; viscous joint (alpha = 1) and joint spring folded into A".to_owned(),
            Some(f) => {
                matrices.push(NamedMatrix::row("F", f));
                format!(
                    "dx/dt = A x + B (u - D^{alpha} (F x)), y = C x + D u, x = [q, dq], u = [tau], y = [hub_angle, tip_position, tip_deflection]; joint spring folded into A, the fractional damper d D^{alpha} theta = D^{alpha} (F x) outside (Caputo, from rest)",
                    alpha = ss.order
                )
            }
        };
        StateSpaceExport {
            scenario: scenario.to_owned(),
            model: "timoshenko-kv".to_owned(),
            form,
            order: ss.order,
            base_order: 1.0,
            matrices,
            states: ss.state_names.clone(),
            inputs: owned_names(&[TAU]),
            outputs: owned_names(&ODE_OUTPUTS),
            units,
            approximation: None,
        }
    }

    /// The closed loop of a continuous, unsaturated controller ([`crate::arm::ClosedLoop`],
    /// `statespace --closed-loop`): `dX/dt = A X + B r`, `y = C X + D r`, `X = [q, dq]` (and
    /// `z`, the hub-angle error integral, with an integrator), `r` the hub-angle reference.
    pub fn closed_loop(
        scenario: &str,
        model: &str,
        order: f64,
        l: &crate::arm::ClosedLoop,
    ) -> Self {
        let filter = l
            .state_names
            .iter()
            .filter(|s| s.starts_with("oustaloup"))
            .count();
        let mut units: Vec<(String, String)> = l
            .state_names
            .iter()
            .map(|name| {
                let u = if name.starts_with('q') {
                    MODAL_COORDINATE_UNIT
                } else if name.starts_with("dq") {
                    MODAL_RATE_UNIT
                } else if name.starts_with("oustaloup") {
                    OUSTALOUP_UNIT
                } else {
                    "rad s (integral of the hub-angle error)"
                };
                (name.clone(), u.to_owned())
            })
            .collect();
        units.extend(names::units(&[REFERENCE]));
        units.extend(names::units(&ODE_OUTPUTS));
        let has_z = l.state_names.last().is_some_and(|s| s == "z");
        let integrator = if has_z {
            ", z = integral of (r - hub_angle)"
        } else {
            ""
        };
        let cells = if filter > 0 {
            format!(", oustaloup1..{filter}")
        } else {
            String::new()
        };
        StateSpaceExport {
            scenario: scenario.to_owned(),
            model: model.to_owned(),
            form: format!(
                "closed loop: dx/dt = A x + B u, y = C x + D u, x = [q, dq{cells}{}], u = [reference], \
                 y = [hub_angle, tip_position, tip_deflection]; A = A_open - B_open K (the \
                 controller's gains on the states{integrator}), B = reference_gain B_open",
                if integrator.is_empty() { "" } else { ", z" }
            ),
            order,
            base_order: 1.0,
            matrices: vec![
                NamedMatrix::from_matrix("A", &l.a),
                NamedMatrix::column("B", &l.b),
                NamedMatrix::from_matrix("C", &l.c),
                NamedMatrix::column("D", &DVector::zeros(3)),
            ],
            states: l.state_names.clone(),
            inputs: owned_names(&[REFERENCE]),
            outputs: owned_names(&ODE_OUTPUTS),
            units,
            approximation: None,
        }
    }

    /// `statespace --closed-loop` on a fractional damper of order `alpha = k/m`: the loop in
    /// its commensurate form ([`crate::model::commensurate::CommensurateStateSpace::close`]),
    /// `D^{1/m} x = A_r x + b u`, `y = C x`, `u = [reference]`.
    pub fn commensurate_closed_loop(
        scenario: &str,
        model: &str,
        order: f64,
        l: &crate::model::commensurate::CommensurateLoop,
    ) -> Self {
        let units = l
            .state_names
            .iter()
            .map(|n| {
                let u = if n.starts_with('q') {
                    MODAL_COORDINATE_UNIT.to_owned()
                } else if n.starts_with("dq") {
                    MODAL_RATE_UNIT.to_owned()
                } else if n == "z" {
                    "rad s (integral of the hub-angle error)".to_owned()
                } else {
                    let p = n.trim_start_matches("D^").split(' ').next().unwrap_or("");
                    if n.ends_with(" z") {
                        format!("rad s^(1-{p})")
                    } else {
                        format!("rad/s^{p}")
                    }
                };
                (n.clone(), u)
            })
            .chain(names::units(&[REFERENCE]))
            .chain(names::units(&ODE_OUTPUTS))
            .collect();
        let m = l.order_denominator;
        let z = if l
            .state_names
            .last()
            .is_some_and(|s| s.ends_with(" z") || s == "z")
        {
            format!(
                "; z = integral of (r - hub_angle) as the chain z, D^1/{m} z, .., D^{}/{m} z",
                m - 1
            )
        } else {
            String::new()
        };
        StateSpaceExport {
            scenario: scenario.to_owned(),
            model: model.to_owned(),
            form: format!(
                "closed loop: D^(1/{m}) x = A_r x + b u, y = C x, u = [reference], y = [hub_angle, \
                 tip_position, tip_deflection] (Caputo derivatives, from rest); A_r = the open \
                 loop's A_r - b_open K_r (the controller's gains on q and on dq = D^1 q{z}), \
                 b = reference_gain b_open"
            ),
            order,
            base_order: 1.0 / m as f64,
            matrices: vec![
                NamedMatrix::from_matrix("A_r", &l.a_r),
                NamedMatrix::column("b", &l.b),
                NamedMatrix::from_matrix("C", &l.c),
            ],
            states: l.state_names.clone(),
            inputs: owned_names(&[REFERENCE]),
            outputs: owned_names(&ODE_OUTPUTS),
            units,
            approximation: None,
        }
    }

    /// `statespace --approximate --closed-loop`: [`Self::closed_loop`] of the approximation's
    /// loop `l` ([`crate::arm::Arm::approximate_closed_loop`]) with `report`.
    pub fn approximate_closed_loop(
        scenario: &str,
        model: &str,
        alpha: f64,
        l: &crate::arm::ClosedLoop,
        report: ApproximationReport,
    ) -> Self {
        let mut export = Self::closed_loop(scenario, model, alpha, l);
        if let (Some([lo, hi]), Some(n)) = (
            report.band_hz,
            (report.filter_order > 0).then_some(report.filter_order),
        ) {
            export.form.push_str(&format!(
                "; an integer-order approximation: the joint's s^{alpha} replaced by Oustaloup's \
                 filter K prod (s + z_k)/(s + p_k) of order {n} over [{}, {}] Hz",
                fmt_num(lo),
                fmt_num(hi)
            ));
        }
        export.approximation = Some(report);
        export
    }

    /// `statespace --approximate`: the integer-order `A, B, C, D` of `approx`
    /// ([`crate::model::oustaloup::approximate`]), `x = [q, dq, oustaloup1..N]`, with `report`.
    pub fn approximate(
        scenario: &str,
        model: &str,
        alpha: f64,
        approx: &Approximation,
        report: ApproximationReport,
    ) -> Self {
        let ss = &approx.system;
        let mut export = Self::ode(scenario, ss);
        export.model = model.to_owned();
        export.order = alpha;
        export.units = ss
            .state_names
            .iter()
            .map(|name| {
                let u = if name.starts_with('q') {
                    MODAL_COORDINATE_UNIT
                } else if name.starts_with("dq") {
                    MODAL_RATE_UNIT
                } else {
                    OUSTALOUP_UNIT
                };
                (name.clone(), u.to_owned())
            })
            .chain(names::units(&[TAU]))
            .chain(names::units(&ODE_OUTPUTS))
            .collect();
        export.form = match &approx.filter {
            Some(f) => format!(
                "dx/dt = A x + B u, y = C x + D u, x = [q, dq, oustaloup1..{n}], u = [tau], \
                 y = [hub_angle, tip_position, tip_deflection]; an integer-order approximation: \
                 the joint's s^{alpha} replaced by Oustaloup's filter K prod (s + z_k)/(s + p_k) \
                 over [{lo}, {hi}] rad/s (a cascade of first-order cells), joint spring folded \
                 into A",
                n = f.order(),
                lo = fmt_num(f.low),
                hi = fmt_num(f.high),
            ),
            None => "dx/dt = A x + B u, y = C x + D u, x = [q, dq], u = [tau], y = [hub_angle, \
                     tip_position, tip_deflection]; exact: the joint has no fractional damper \
                     (alpha = 1 or d = 0), joint spring and damper folded into A"
                .to_owned(),
        };
        export.approximation = Some(report);
        export
    }

    /// The matrix called `name`.
    pub fn matrix(&self, name: &str) -> Option<&NamedMatrix> {
        self.matrices.iter().find(|m| m.name == name)
    }

    /// Write one JSON object to `path`.
    pub fn save_json(&self, path: &Path) -> Result<(), OutputError> {
        let text = self.to_json();
        write_atomic(path, |w| w.write_all(text.as_bytes()))
    }

    /// The JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// Write one headerless CSV file per matrix (`A_r.csv`, ...) into `dir`, plus `states.csv`
    /// listing the state names in order.
    pub fn save_csv(&self, dir: &Path) -> Result<(), OutputError> {
        super::create_dir(dir)?;
        for m in &self.matrices {
            write_atomic(&dir.join(format!("{}.csv", m.name)), |w| {
                for row in &m.rows {
                    let line: Vec<String> = row.iter().map(|x| fmt_num(*x)).collect();
                    writeln!(w, "{}", line.join(","))?;
                }
                Ok(())
            })?;
        }
        write_atomic(&dir.join("states.csv"), |w| {
            for s in &self.states {
                writeln!(w, "{s}")?;
            }
            Ok(())
        })
    }
}
