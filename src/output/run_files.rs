//! The files of one run (SPEC.md "Output files"): `tip.csv` and `modal.csv` from a trajectory,
//! the metrics read from `tip.csv` by column name, `summary.json`, and the writing of the whole
//! set (`tip.csv, modal.csv, modes.csv, poles.csv, scenario.toml, summary.json`) and of the plots.
//!
//! Nothing is written until the whole run has succeeded; the set is then written as one
//! ([`super::files::write_set`]).

use std::io::Write;
use std::path::Path;

use super::columns::tip::{self, TipRow};
use super::columns::{self, metric};
use super::files::NewFile;
use super::format::csv::CsvExporter;
use super::format::Exporter;
use super::records::{self, listing, ModeRecord, PoleRecord};
use super::{format, write_new, write_set, OutputError, Table};
use crate::arm::{SampleOutputs, Sensors, Series};
use crate::integrate::{Sample, Trajectory};
use crate::metrics::{self, Metrics, MetricsAccumulator};
use crate::model::Pole;
use crate::run::{KeptSink, RunResult};
use crate::scenario::Scenario;

/// A `tip.csv` table of typed rows.
pub fn tip_table(rows: impl IntoIterator<Item = TipRow>) -> Table {
    let mut t = Table::of(tip::COLUMNS);
    t.rows.extend(rows.into_iter().map(|r| r.values()));
    t
}

/// `tip.csv` of a run's series (the outputs of the model interface, [`crate::arm::Output`]):
/// hub angle `theta`, hub rate, tip position `w(L)`, tip deflection `w(L) - L theta`, the
/// input and the joint torque `T_j` (MODEL.md sections 2 and 3; for a clamped hub the input is
/// the prescribed hub angle and the torque the motor torque the motion needs).
pub fn series_table(series: &Series) -> Table {
    let traj = &series.modal;
    tip_table((0..traj.time.len()).map(|k| TipRow {
        time_s: traj.time[k],
        hub_angle_rad: series.hub_angle[k],
        hub_rate_rad_s: series.hub_rate[k],
        tip_position_m: series.tip_position[k],
        tip_deflection_m: series.tip_deflection[k],
        input: traj.input[k],
        joint_torque_nm: traj.joint_torque[k],
        root_strain: series.root_strain.get(k).copied().unwrap_or(f64::NAN),
        tip_acceleration_m_s2: series.tip_acceleration.get(k).copied().unwrap_or(f64::NAN),
        tip_x_m: series.tip_x.get(k).copied().unwrap_or(f64::NAN),
        tip_y_m: series.tip_y.get(k).copied().unwrap_or(f64::NAN),
    }))
}

/// `control.csv` of a closed-loop run's series (`None` for an open-loop run).
pub fn control_table(series: &Series) -> Option<Table> {
    use super::columns::control::{self, ControlRow};
    let trace = series.control.as_ref()?;
    let mut t = Table::of(control::COLUMNS);
    t.rows.extend((0..trace.applied.len()).map(|k| {
        ControlRow {
            time_s: series.modal.time[k],
            reference_rad: trace.reference[k],
            error_rad: trace.error[k],
            command: trace.command[k],
            applied_torque_nm: trace.applied[k],
        }
        .values()
    }));
    Some(t)
}

/// `modal.csv`: `time_s, q0.., dq0..` of a trajectory.
pub fn modal_table(traj: &Trajectory) -> Table {
    let n = traj.q.first().map_or(0, Vec::len);
    let mut modal = Table::new(columns::modal_header(n));
    for k in 0..traj.time.len() {
        let mut row = Vec::with_capacity(2 * n + 1);
        row.push(traj.time[k]);
        row.extend_from_slice(&traj.q[k]);
        row.extend_from_slice(&traj.dq[k]);
        modal.rows.push(row);
    }
    modal
}

/// The metrics of a run from its `tip.csv` table, its columns found by name (README
/// "Metrics"): peak and RMS tip deflection, 2% settling time and final value of the hub angle,
/// dominant frequency of the tip deflection (sampled every `step * every`), and the smallest
/// damping ratio `-Re s/|s|` of the poles away from the origin (NaN without poles).
pub fn run_metrics(scn: &Scenario, tip: &Table, poles: Option<&[Pole]>) -> Metrics {
    let time = tip.column(&tip::TIME);
    let hub = tip.column(&tip::HUB_ANGLE);
    let defl = tip.column(&tip::TIP_DEFLECTION);
    let dt = scn.simulation.step * scn.output.every as f64;
    Metrics {
        peak_tip_deflection_m: metrics::peak_abs(&defl),
        rms_tip_deflection_m: metrics::rms(&defl),
        settling_time_s: metrics::settling_time(&time, &hub),
        final_hub_angle_rad: hub.last().copied().unwrap_or(0.0),
        dominant_frequency_hz: metrics::dominant_frequency(&defl, dt),
        min_damping_ratio: min_damping_ratio(poles),
        closed_loop: None,
    }
}

impl RunResult {
    /// `summary.json`.
    pub fn summary(&self) -> serde_json::Value {
        // each metric by its column; one that is not finite (a hub that never settles, no
        // poles) is null
        let loop_columns = match self.metrics.closed_loop {
            Some(_) => &metric::CLOSED_LOOP[..],
            None => &[],
        };
        let metrics: serde_json::Map<String, serde_json::Value> = metric::COLUMNS
            .iter()
            .chain(loop_columns)
            .map(|c| (c.name.to_owned(), self.metrics.value(c).into()))
            .collect();
        serde_json::json!({
            "flexlink_version": env!("CARGO_PKG_VERSION"),
            "scenario": self.scenario.name,
            "model": self.scenario.model.name(),
            "method": self.method,
            "history": self.scenario.simulation.history.name(),
            "step_s": self.scenario.simulation.step,
            "steps": self.steps,
            "wall_time_s": self.wall_s,
            "modal_mass_kg_m2": self.modes.modal_mass,
            "poles_computed": self.poles.is_some(),
            "metrics": metrics,
            "warnings": self.warnings,
            "estimated_error": self.estimated_error,
            "highest_mode_share": self.highest_mode_share,
        })
    }

    /// Write every output file into `dir` (created if needed) as one set (README
    /// "Guarantees"): the set is written into a fresh temporary folder beside `dir` and swapped
    /// in, so `dir` holds the complete old set or the complete new one; own names the run did
    /// not produce (an old `tip.svg`) are removed, files of other names stay. With `plots`,
    /// also `tip.svg` (tip position, tip deflection and hub angle over time) and `modes.svg`
    /// (the mode shapes).
    ///
    /// # Errors
    /// [`OutputError`] for the first file that cannot be drawn or written; `dir` is then as
    /// before.
    pub fn write(&self, dir: &Path, plots: bool) -> Result<(), OutputError> {
        self.write_with(dir, plots, false)
    }

    /// [`Self::write`], and with `animate` (and `plots`) also `link.svg`, the animated
    /// deflected link ([`crate::plot::link_svg`]).
    ///
    /// # Errors
    /// As [`Self::write`].
    pub fn write_with(&self, dir: &Path, plots: bool, animate: bool) -> Result<(), OutputError> {
        // draw before writing anything
        let svgs = if plots {
            self.plots(None, animate)?
        } else {
            Vec::new()
        };
        let others = self.other_files()?;
        write_set(dir, |d| {
            let text = |name: &str, t: &str| write_new(d, name, |w| w.write_all(t.as_bytes()));
            write_new(d, "tip.csv", |w| format::csv::write_table(w, &self.tip))?;
            write_new(d, "modal.csv", |w| format::csv::write_table(w, &self.modal))?;
            if let Some(control) = &self.control {
                write_new(d, "control.csv", |w| format::csv::write_table(w, control))?;
            }
            for (name, t) in &others {
                text(name, t)?;
            }
            for (name, t) in &svgs {
                text(name, t)?;
            }
            Ok(())
        })
    }

    /// The plots of `--plot`, in the order they are written: `tip.svg` (tip position, tip
    /// deflection and hub angle over time), `modes.svg` (the mode shapes), and with `animate`
    /// `link.svg` (the animated deflected link, [`crate::plot::link_svg`]; drawn first). The
    /// time series come from the result's tables, or for a streamed run (whose tables hold
    /// their headers only) from the bounded copy built while it streamed
    /// ([`crate::plot::PlotCopy`]): the same curves and frames.
    ///
    /// # Errors
    /// [`OutputError`] of the first figure that cannot be drawn.
    pub fn plots(
        &self,
        copy: Option<&crate::plot::PlotCopy>,
        animate: bool,
    ) -> Result<Vec<(&'static str, String)>, OutputError> {
        use crate::plot::{mode_frequencies_hz, run_title, InputKind};
        let (scn, modes) = (&self.scenario, &self.modes);
        let title = &run_title(&scn.name, scn.model.name(), self.method);
        let input = InputKind::of(modes);
        let shapes = records::shape_table(modes, 201);
        let empty_modal = Table::new(columns::modal_header(0));
        let link = if animate {
            let (tip, modal) = match copy {
                Some(c) => {
                    let (tip, modal) = c.frames();
                    (tip, modal.unwrap_or(&empty_modal))
                }
                None => (&self.tip, &self.modal),
            };
            Some(crate::plot::link_svg(tip, modal, &shapes, title, input)?)
        } else {
            None
        };
        let curves = match copy {
            Some(c) => c
                .curves()
                .ok_or(crate::plot::PlotError::Empty { what: "tip.svg" })?,
            None => crate::plot::TipCurves::of(&self.tip)?,
        };
        let tip = crate::plot::tip_curves_svg(&curves, title, input)?;
        let freqs = mode_frequencies_hz(modes);
        let rigid = modes.has_rigid_mode();
        let mut out = vec![
            ("tip.svg", tip),
            (
                "modes.svg",
                crate::plot::modes_svg(&shapes, title, &freqs, rigid)?,
            ),
        ];
        out.extend(link.map(|l| ("link.svg", l)));
        Ok(out)
    }

    /// The files of the set after the time series, rendered: `modes.csv`, `poles.csv`,
    /// `scenario.toml`, `summary.json` (in this order).
    ///
    /// # Errors
    /// [`OutputError`] of the rendering.
    pub fn other_files(&self) -> Result<[(&'static str, String); 4], OutputError> {
        let modes = CsvExporter.render(&listing(&ModeRecord::of(&self.modes), "modes"))?;
        let poles = PoleRecord::of(self.poles.as_deref().unwrap_or(&[]));
        let poles = CsvExporter.render(&listing(&poles, "poles"))?;
        let summary = serde_json::to_string_pretty(&self.summary())? + "\n";
        Ok([
            ("modes.csv", modes),
            ("poles.csv", poles),
            ("scenario.toml", self.scenario.to_toml()),
            ("summary.json", summary),
        ])
    }
}

/// The time series of a streamed run ([`crate::run::run_into`]), written as its kept samples
/// arrive into `tip.csv` and `modal.csv` of the set's fresh folder, with the metrics
/// accumulated on the way ([`MetricsAccumulator`]). Memory `O(n)` and the accumulator's bounded
/// copy, whatever the number of samples; `O(n)` work per kept sample. The first failure (a
/// write error, a non-finite value) is kept and reported by [`Self::finish`]; later samples
/// are then ignored.
pub struct SeriesWriter<'a> {
    tip: NewFile,
    modal: NewFile,
    /// `control.csv` of a closed loop.
    control: Option<NewFile>,
    sensors: &'a Sensors,
    tip_integer: Vec<usize>,
    line: String,
    row: Vec<f64>,
    rows: usize,
    metrics: MetricsAccumulator,
    failure: Option<StreamError>,
}

/// Why a streamed series failed.
#[derive(Debug)]
pub enum StreamError {
    /// Writing a file.
    Output(OutputError),
    /// A non-finite value in a table.
    Sanity(crate::sanity::SanityError),
}

impl<'a> SeriesWriter<'a> {
    /// Create `tip.csv` (then `modal.csv`, then with `control` `control.csv`: the order of
    /// [`RunResult::write`]) in the fresh folder `dir` for `n` modal coordinates;
    /// `dt = step * every` for the spectrum.
    ///
    /// # Errors
    /// [`OutputError`] of creating or starting a file.
    pub fn create(
        dir: &Path,
        n: usize,
        sensors: &'a Sensors,
        dt: f64,
        control: bool,
    ) -> Result<Self, OutputError> {
        let tip_table = Table::of(tip::COLUMNS);
        let mut tip_file = NewFile::create(dir, "tip.csv")?;
        let mut modal = NewFile::create(dir, "modal.csv")?;
        writeln!(tip_file, "{}", tip_table.header.join(",")).map_err(|e| tip_file.error(e))?;
        writeln!(modal, "{}", columns::modal_header(n).join(",")).map_err(|e| modal.error(e))?;
        let control = if control {
            let mut f = NewFile::create(dir, "control.csv")?;
            let header = Table::of(columns::control::COLUMNS).header.join(",");
            writeln!(f, "{header}").map_err(|e| f.error(e))?;
            Some(f)
        } else {
            None
        };
        Ok(SeriesWriter {
            tip: tip_file,
            modal,
            control,
            sensors,
            tip_integer: tip_table.integer_columns,
            line: String::new(),
            row: Vec::with_capacity(2 * n + 1),
            rows: 0,
            metrics: MetricsAccumulator::new(dt),
            failure: None,
        })
    }

    fn write(&mut self, s: &Sample<'_>, o: &SampleOutputs) -> Result<(), StreamError> {
        let values = TipRow {
            time_s: s.time,
            hub_angle_rad: o.hub_angle,
            hub_rate_rad_s: o.hub_rate,
            tip_position_m: o.tip_position,
            tip_deflection_m: o.tip_deflection,
            input: s.input,
            joint_torque_nm: s.joint_torque,
            root_strain: self.sensors.strain(s.q),
            tip_acceleration_m_s2: o.tip_acceleration,
            tip_x_m: o.tip_x,
            tip_y_m: o.tip_y,
        }
        .values();
        self.rows += 1;
        finite_row(
            &values,
            tip::COLUMNS.iter().map(|c| c.name),
            "tip.csv",
            self.rows,
        )?;
        self.row.clear();
        self.row.push(s.time);
        self.row.extend_from_slice(s.q);
        self.row.extend_from_slice(s.dq);
        let n = s.q.len();
        if let Some(j) = self.row.iter().position(|v| !v.is_finite()) {
            let header = columns::modal_header(n);
            return Err(StreamError::Sanity(crate::sanity::SanityError::NonFinite {
                what: "modal.csv".into(),
                column: header[j].clone(),
                row: self.rows,
                value: self.row[j],
            }));
        }
        format::csv::write_row(&mut self.tip, &values, &self.tip_integer, &mut self.line)
            .map_err(|e| stopped(&self.tip, e, s.time))?;
        format::csv::write_row(&mut self.modal, &self.row, &[], &mut self.line)
            .map_err(|e| stopped(&self.modal, e, s.time))?;
        self.metrics.push(s.time, o.hub_angle, o.tip_deflection);
        Ok(())
    }

    /// Flush both files and give the metrics (`min_damping_ratio` from the poles).
    ///
    /// # Errors
    /// The first failure of the stream, or of the flush.
    pub fn finish(self) -> Result<MetricsAccumulator, StreamError> {
        if let Some(f) = self.failure {
            return Err(f);
        }
        self.tip.finish(Ok(())).map_err(StreamError::Output)?;
        self.modal.finish(Ok(())).map_err(StreamError::Output)?;
        if let Some(c) = self.control {
            c.finish(Ok(())).map_err(StreamError::Output)?;
        }
        Ok(self.metrics)
    }
}

/// The error of a streamed write into `file` at the sample of time `t`: the file, the OS
/// error, and that the run stopped there.
fn stopped(file: &NewFile, e: std::io::Error, t: f64) -> StreamError {
    StreamError::Output(match file.error(e) {
        OutputError::Io { path, reason } => OutputError::Io {
            path,
            reason: format!(
                "{reason}; the run was stopped at t = {t} s, at this first failed write \
                 (free space on the device or choose another output folder with -o)"
            ),
        },
        other => other,
    })
}

impl KeptSink for SeriesWriter<'_> {
    fn kept(&mut self, sample: &Sample<'_>, outputs: &SampleOutputs) {
        if self.failure.is_some() {
            return;
        }
        if let Err(e) = self.write(sample, outputs) {
            self.failure = Some(e);
        }
    }

    /// The `control.csv` row of the kept sample at `time`.
    fn control(&mut self, time: f64, c: &crate::integrate::ControlSample) {
        use super::columns::control::ControlRow;
        if self.failure.is_some() {
            return;
        }
        let Some(file) = self.control.as_mut() else {
            return;
        };
        let values = ControlRow {
            time_s: time,
            reference_rad: c.reference,
            error_rad: c.error,
            command: c.command,
            applied_torque_nm: c.applied,
        }
        .values();
        if let Err(e) = format::csv::write_row(file, &values, &[], &mut self.line) {
            self.failure = Some(stopped(file, e, time));
        }
    }

    /// A write failed: the run is stopped ([`crate::integrate::SampleSink::stop`]). A
    /// non-finite value is reported at the end, as the in-memory run's check does.
    fn failed(&self) -> bool {
        matches!(self.failure, Some(StreamError::Output(_)))
    }
}

/// Every value of one row finite ([`crate::sanity::finite_table`]'s error for it).
fn finite_row<'n>(
    values: &[f64],
    names: impl Iterator<Item = &'n str>,
    what: &str,
    row: usize,
) -> Result<(), StreamError> {
    match values.iter().zip(names).find(|(v, _)| !v.is_finite()) {
        None => Ok(()),
        Some((v, name)) => Err(StreamError::Sanity(crate::sanity::SanityError::NonFinite {
            what: what.into(),
            column: name.into(),
            row,
            value: *v,
        })),
    }
}

/// The smallest damping ratio `-Re s/|s|` of the poles away from the origin (NaN without
/// poles), as in [`run_metrics`].
pub fn min_damping_ratio(poles: Option<&[Pole]>) -> f64 {
    poles.map_or(f64::NAN, |p| {
        p.iter()
            .filter(|p| p.s.norm() > 1e-9)
            .map(|p| p.damping_ratio())
            .fold(f64::INFINITY, f64::min)
    })
}
