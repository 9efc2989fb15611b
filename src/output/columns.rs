//! Every column set of SPEC.md "Output files", defined once: `tip.csv`, `modal.csv`,
//! `modes.csv`, `poles.csv`, `sweep.csv`, `frf.csv`, the `--shapes` file, the extra column of
//! `modes --spin`, and the input, output and unit names of `flexlink statespace`.
//!
//! A column is its name (the CSV header, the JSON key), its unit or meaning, and whether its
//! values are integers. Readers (the metrics, the plots) find a column by its name through these
//! definitions, never by position. To add a column (SPEC.md's sensor columns `root_strain,
//! tip_acceleration_m_s2, tip_x_m, tip_y_m` of `tip.csv`), add it here, to the set's row type,
//! and where the value is computed.

/// One output column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    /// Header name in CSV, key in JSON.
    pub name: &'static str,
    /// Unit, or what the column is where it has no unit.
    pub unit: &'static str,
    /// Written as an integer (`0`, not `0.0`).
    pub integer: bool,
}

impl Column {
    /// A real-valued column.
    pub const fn real(name: &'static str, unit: &'static str) -> Self {
        Column {
            name,
            unit,
            integer: false,
        }
    }
    /// An integer column (a row number).
    pub const fn integer(name: &'static str, unit: &'static str) -> Self {
        Column {
            name,
            unit,
            integer: true,
        }
    }
}

/// The names of a column set, in order.
pub fn names(columns: &[Column]) -> Vec<&'static str> {
    columns.iter().map(|c| c.name).collect()
}

/// A column set whose rows are a struct of `f64` fields, each field named as its column:
/// the constants of the columns, `COLUMNS` in order, and the row type with `values()` in the
/// same order, from one list `CONSTANT = field: "unit"`.
macro_rules! row_columns {
    ($(#[$doc:meta])* $row:ident { $( $(#[$fdoc:meta])* $konst:ident = $field:ident : $unit:literal ),* $(,)? }) => {
        $(
            $(#[$fdoc])*
            pub const $konst: Column = Column::real(stringify!($field), $unit);
        )*

        /// The columns, in order.
        pub const COLUMNS: &[Column] = &[$($konst),*];

        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct $row {
            $(
                $(#[$fdoc])*
                pub $field: f64,
            )*
        }

        impl $row {
            /// The values in the order of [`COLUMNS`].
            pub fn values(&self) -> Vec<f64> {
                vec![$(self.$field),*]
            }
        }
    };
}

/// `tip.csv` (SPEC.md): the sampled outputs of a run. A new column (SPEC.md's sensor columns
/// `root_strain, tip_acceleration_m_s2, tip_x_m, tip_y_m`) is one more line here, and its
/// value where the rows are computed ([`crate::output::run_files`]).
pub mod tip {
    use super::Column;

    row_columns! {
        /// One row of `tip.csv`, one field per column of [`COLUMNS`].
        TipRow {
            /// Sample time.
            TIME = time_s: "s",
            /// Hub angle `theta`.
            HUB_ANGLE = hub_angle_rad: "rad",
            /// Hub rate `dtheta/dt`.
            HUB_RATE = hub_rate_rad_s: "rad/s",
            /// Tip position `w(L, t)` in the inertial frame.
            TIP_POSITION = tip_position_m: "m",
            /// Tip deflection `w(L, t) - L theta(t)`.
            TIP_DEFLECTION = tip_deflection_m: "m",
            /// Motor torque (N m) or prescribed hub angle (rad, clamped hub).
            INPUT = input: "N m, or rad for a prescribed hub angle",
            /// Joint torque `T_j` (the motor torque the motion needs, clamped hub).
            JOINT_TORQUE = joint_torque_nm: "N m",
            /// Surface bending strain `(h/2) w''(x_s)` at `sensors.strain_gauge`.
            ROOT_STRAIN = root_strain: "1",
            /// Transverse tip acceleration in the inertial frame.
            TIP_ACCELERATION = tip_acceleration_m_s2: "m/s^2",
            /// Inertial Cartesian tip coordinate `L cos(theta) - w sin(theta)`
            /// ([`crate::arm::tip_xy`]).
            TIP_X = tip_x_m: "m",
            /// Inertial Cartesian tip coordinate `L sin(theta) + w cos(theta)`.
            TIP_Y = tip_y_m: "m",
        }
    }
}

/// `control.csv` (SPEC.md "Closed loop, sensors, motor"): the controller's trace of a
/// closed-loop run.
pub mod control {
    use super::Column;

    row_columns! {
        /// One row of `control.csv`, one field per column of [`COLUMNS`].
        ControlRow {
            /// Sample time.
            TIME = time_s: "s",
            /// Hub-angle reference `r(t)`.
            REFERENCE = reference_rad: "rad",
            /// `r - theta`.
            ERROR = error_rad: "rad",
            /// The controller's command before saturation.
            COMMAND = command: "N m",
            /// The torque applied after saturation (without the `[input]` disturbance).
            APPLIED_TORQUE = applied_torque_nm: "N m",
        }
    }
}

/// `modal.csv`: `time_s, q0, ..., q(n-1), dq0, ..., dq(n-1)` for `n` modal coordinates.
pub fn modal_header(n: usize) -> Vec<String> {
    let mut header = vec![tip::TIME.name.to_owned()];
    header.extend((0..n).map(|i| format!("q{i}")));
    header.extend((0..n).map(|i| format!("dq{i}")));
    header
}

/// The `--shapes` file: `x_m, phi0, psi0, phi1, psi1, ...` for `n` modes.
pub fn shapes_header(n: usize) -> Vec<String> {
    let mut header = vec![SHAPE_X.name.to_owned()];
    for i in 0..n {
        header.push(format!("phi{i}"));
        header.push(format!("psi{i}"));
    }
    header
}

/// Position along the link in the `--shapes` file.
pub const SHAPE_X: Column = Column::real("x_m", "m");

/// `modes.csv` (and `flexlink modes`): the mode basis.
pub const MODES: [Column; 5] = [
    Column::integer("mode", "index, 0 the rigid mode where there is one"),
    Column::real("lambda_per_m", "1/m"),
    Column::real("lambda_l", "1"),
    Column::real("omega_rad_s", "rad/s"),
    Column::real("frequency_hz", "Hz"),
];

/// The extra column of `modes --spin`: `omega^2`, negative for a divergent mode.
pub const OMEGA_SQUARED: Column = Column::real("omega_squared_rad2_s2", "rad^2/s^2");

/// Whether a spinning mode is stable (`omega^2 >= 0`), JSON of `modes --spin` only (a truth
/// value, neither real nor integer).
pub const STABLE: Column = Column::real("stable", "true or false");

/// The dimensionless frequency `omega sqrt(rho A L^4/(E I))` of a spinning mode, in the table
/// of `modes --spin` only.
pub const SCALED_FREQUENCY: Column = Column::real("omega_scaled", "omega sqrt(rho A L^4/(E I)), 1");

/// `poles.csv` (and `modes --poles`): the closed-loop poles.
pub const POLES: [Column; 5] = [
    Column::integer("index", "index"),
    Column::real("real_per_s", "1/s"),
    Column::real("imag_rad_s", "rad/s"),
    Column::real("frequency_hz", "Hz"),
    Column::real("damping_ratio", "1"),
];

/// `frf.csv`: tip position over motor torque.
pub mod frf {
    use super::Column;

    /// Frequency.
    pub const FREQUENCY: Column = Column::real("frequency_hz", "Hz");
    /// `20 log10 |h(j omega)|`.
    pub const MAGNITUDE: Column = Column::real("magnitude_db", "dB re 1 m/(N m)");
    /// Phase of `h(j omega)`, unwrapped along the frequency axis.
    pub const PHASE: Column = Column::real("phase_deg", "degree, unwrapped");
    /// The columns of `frf.csv`, in order.
    pub const COLUMNS: [Column; 3] = [FREQUENCY, MAGNITUDE, PHASE];
}

/// `sweep.csv`: the first column, then one per varied key (named by the key), then
/// [`SWEEP_METRICS`], then [`SWEEP_ERROR`].
pub const SWEEP_RUN: Column = Column::integer("run", "1-based over the whole sweep");

/// The metrics of a run (README "Metrics"): columns of `sweep.csv`, keys of `summary.json`'s
/// `metrics`.
pub mod metric {
    use super::Column;

    /// `max |w(L,t) - L theta(t)|`.
    pub const PEAK_TIP_DEFLECTION: Column = Column::real("peak_tip_deflection_m", "m");
    /// RMS of the tip deflection.
    pub const RMS_TIP_DEFLECTION: Column = Column::real("rms_tip_deflection_m", "m");
    /// 2% settling time of the hub angle.
    pub const SETTLING_TIME: Column = Column::real("settling_time_s", "s, empty if never");
    /// Hub angle at the last sample.
    pub const FINAL_HUB_ANGLE: Column = Column::real("final_hub_angle_rad", "rad");
    /// Largest spectral peak of the tip deflection.
    pub const DOMINANT_FREQUENCY: Column = Column::real("dominant_frequency_hz", "Hz");
    /// Smallest damping ratio of the closed-loop poles.
    pub const MIN_DAMPING_RATIO: Column =
        Column::real("min_damping_ratio", "1, empty where poles are not computed");
    /// 10-90 % rise time of the hub angle of a closed loop ([`crate::control::metrics`]).
    pub const RISE_TIME: Column = Column::real("rise_time_s", "s, empty if never or open loop");
    /// Overshoot past the final reference, a fraction of the step.
    pub const OVERSHOOT: Column = Column::real("overshoot", "1, empty for an open loop");
    /// Peak tip deflection after the closed loop settles.
    pub const RESIDUAL_TIP_VIBRATION: Column =
        Column::real("residual_tip_vibration_m", "m, empty if it never settles");
    /// Peak controller torque after saturation.
    pub const PEAK_TORQUE: Column = Column::real("peak_torque_nm", "N m, empty for an open loop");
    /// Peak applied motor voltage.
    pub const PEAK_VOLTAGE: Column = Column::real("peak_voltage_v", "V, empty without a motor");
    /// Fraction of the samples saturated.
    pub const SATURATED_FRACTION: Column =
        Column::real("saturated_fraction", "1, empty for an open loop");
    /// The closed-loop metrics besides [`SETTLING_TIME`] (which a closed loop measures to its
    /// final reference), in order.
    pub const CLOSED_LOOP: [Column; 6] = [
        RISE_TIME,
        OVERSHOOT,
        RESIDUAL_TIP_VIBRATION,
        PEAK_TORQUE,
        PEAK_VOLTAGE,
        SATURATED_FRACTION,
    ];
    /// The metrics, in order.
    pub const COLUMNS: [Column; 6] = [
        PEAK_TIP_DEFLECTION,
        RMS_TIP_DEFLECTION,
        SETTLING_TIME,
        FINAL_HUB_ANGLE,
        DOMINANT_FREQUENCY,
        MIN_DAMPING_RATIO,
    ];
}

/// The wall time of a run in `sweep.csv`.
pub const WALL: Column = Column::real("wall_s", "s");

/// The run's a-posteriori error estimate in `sweep.csv`, as `summary.json`'s `estimated_error`
/// ([`crate::estimate::estimated_error`]: Richardson against the run at `4 h`, relative to
/// peak).
pub const ESTIMATED_ERROR: Column =
    Column::real("estimated_error", "1 (of peak), empty where none is taken");

/// The metric columns of `sweep.csv`: [`metric::COLUMNS`], the run's wall time ([`WALL`]),
/// then [`metric::CLOSED_LOOP`] (after the wall time, so the columns of before keep their
/// places; empty for an open-loop run), then [`ESTIMATED_ERROR`] (last, for the same reason).
pub const SWEEP_METRICS: [Column; 14] = [
    metric::PEAK_TIP_DEFLECTION,
    metric::RMS_TIP_DEFLECTION,
    metric::SETTLING_TIME,
    metric::FINAL_HUB_ANGLE,
    metric::DOMINANT_FREQUENCY,
    metric::MIN_DAMPING_RATIO,
    WALL,
    metric::RISE_TIME,
    metric::OVERSHOOT,
    metric::RESIDUAL_TIP_VIBRATION,
    metric::PEAK_TORQUE,
    metric::PEAK_VOLTAGE,
    metric::SATURATED_FRACTION,
    ESTIMATED_ERROR,
];

/// The last column of `sweep.csv`: the error of a run that failed, empty otherwise.
pub const SWEEP_ERROR: Column = Column::real("error", "text");

/// `sweep.csv`'s header for the varied `keys`.
pub fn sweep_header(keys: &[String]) -> Vec<String> {
    let mut header = vec![SWEEP_RUN.name.to_owned()];
    header.extend(keys.iter().cloned());
    header.extend(SWEEP_METRICS.iter().map(|c| c.name.to_owned()));
    header.push(SWEEP_ERROR.name.to_owned());
    header
}

/// Names and units of `flexlink statespace` (SPEC.md): the input and the outputs.
pub mod statespace {
    use super::Column;

    /// The input: motor torque.
    pub const TAU: Column = Column::real("tau", "N m (motor torque)");
    /// The input of a closed loop (`statespace --closed-loop`): the hub-angle reference.
    pub const REFERENCE: Column = Column::real("reference", "rad (hub-angle reference)");
    /// The hub angle output.
    pub const HUB_ANGLE: Column = Column::real("hub_angle", "rad");
    /// The tip position output.
    pub const TIP_POSITION: Column = Column::real("tip_position", "m");
    /// The tip deflection output.
    pub const TIP_DEFLECTION: Column = Column::real("tip_deflection", "m");
    /// Outputs of the commensurate eb-fractional form.
    pub const COMMENSURATE_OUTPUTS: [Column; 1] = [TIP_POSITION];
    /// Outputs of the timoshenko-kv ODE form.
    pub const ODE_OUTPUTS: [Column; 3] = [HUB_ANGLE, TIP_POSITION, TIP_DEFLECTION];
    /// Unit of a modal coordinate `q_i`.
    pub const MODAL_COORDINATE_UNIT: &str = "rad (modal coordinate, scaled to modal mass J)";
    /// Unit of a modal rate `dq_i`.
    pub const MODAL_RATE_UNIT: &str = "rad/s";

    /// `(name, unit)` pairs of columns.
    pub fn units(columns: &[Column]) -> Vec<(String, String)> {
        columns
            .iter()
            .map(|c| (c.name.to_owned(), c.unit.to_owned()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tip_row_values_follow_the_columns() {
        let r = tip::TipRow {
            time_s: 0.0,
            hub_angle_rad: 1.0,
            hub_rate_rad_s: 2.0,
            tip_position_m: 3.0,
            tip_deflection_m: 4.0,
            input: 5.0,
            joint_torque_nm: 6.0,
            root_strain: 7.0,
            tip_acceleration_m_s2: 8.0,
            tip_x_m: 9.0,
            tip_y_m: 10.0,
        };
        assert_eq!(r.values().len(), tip::COLUMNS.len());
        assert_eq!(r.values()[4], 4.0);
        assert_eq!(tip::COLUMNS[4], tip::TIP_DEFLECTION);
        assert_eq!(
            names(tip::COLUMNS),
            [
                "time_s",
                "hub_angle_rad",
                "hub_rate_rad_s",
                "tip_position_m",
                "tip_deflection_m",
                "input",
                "joint_torque_nm",
                "root_strain",
                "tip_acceleration_m_s2",
                "tip_x_m",
                "tip_y_m"
            ]
        );
    }

    #[test]
    fn headers() {
        assert_eq!(modal_header(2), ["time_s", "q0", "q1", "dq0", "dq1"]);
        assert_eq!(shapes_header(1), ["x_m", "phi0", "psi0"]);
        assert_eq!(sweep_header(&["a".into()])[..2], ["run", "a"]);
        assert_eq!(sweep_header(&[]).last().map(String::as_str), Some("error"));
    }
}
