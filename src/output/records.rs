//! The typed rows that the commands print and write, each a [`Record`] of the columns of
//! [`super::columns`]: the mode basis (`modes.csv`), the closed-loop poles (`poles.csv`), the
//! modes of a spinning link (`modes --spin`); and the numeric tables of the `--shapes` file and
//! `frf.csv`.

use super::columns::{self, MODES, POLES};
use super::format::{Cell, Field, Listing, Row};
use super::Table;
use crate::beam::Link;
use crate::model::eb_fractional::Pole;
use crate::modes::ModeSet;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// A typed row: its fields (one per cell, in order) and its cells.
pub trait Record {
    /// The fields of every row, with their table styles and formats.
    const FIELDS: &'static [Field];
    /// The cells, one per field.
    fn cells(&self) -> Vec<Cell>;
    /// The table's text after the first cell, where the row is not a line of numbers.
    fn note(&self) -> Option<String> {
        None
    }
}

/// A listing of `records`, its JSON array under `rows_key`.
pub fn listing<R: Record>(records: &[R], rows_key: &'static str) -> Listing {
    let rows = records
        .iter()
        .map(|r| Row {
            cells: r.cells(),
            note: r.note(),
        })
        .collect();
    Listing::new(R::FIELDS.to_vec(), rows, rows_key)
}

/// One row of `modes.csv`: mode `i`, `lambda = (rho A omega^2/(E I))^(1/4)`, `lambda L`,
/// `omega` and `omega / 2 pi` (MODEL.md section 1); row 0 the rigid mode where there is one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeRecord {
    /// Mode index.
    pub mode: usize,
    /// Wavenumber, 1/m.
    pub lambda_per_m: f64,
    /// `lambda L`.
    pub lambda_l: f64,
    /// Natural frequency, rad/s.
    pub omega_rad_s: f64,
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
}

impl ModeRecord {
    /// The rows of a mode set.
    pub fn of(set: &ModeSet) -> Vec<ModeRecord> {
        set.modes
            .iter()
            .enumerate()
            .map(|(mode, m)| ModeRecord {
                mode,
                lambda_per_m: m.lambda,
                lambda_l: m.lambda * set.link.length,
                omega_rad_s: m.omega,
                frequency_hz: m.omega / TWO_PI,
            })
            .collect()
    }
}

impl Record for ModeRecord {
    const FIELDS: &'static [Field] = &[
        Field::all(MODES[0], 5, 0),
        Field::all(MODES[1], 14, 8),
        Field::all(MODES[2], 14, 10),
        Field::all(MODES[3], 16, 8),
        Field::all(MODES[4], 16, 8),
    ];
    fn cells(&self) -> Vec<Cell> {
        vec![
            Cell::Int(self.mode as i64),
            Cell::Num(self.lambda_per_m),
            Cell::Num(self.lambda_l),
            Cell::Num(self.omega_rad_s),
            Cell::Num(self.frequency_hz),
        ]
    }
}

/// One row of `poles.csv`: pole `s`, its frequency `Im s / 2 pi` and damping ratio
/// `-Re s / |s|`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoleRecord {
    /// Pole index.
    pub index: usize,
    /// `Re s`, 1/s.
    pub real_per_s: f64,
    /// `Im s`, rad/s.
    pub imag_rad_s: f64,
    /// `Im s / 2 pi`, Hz.
    pub frequency_hz: f64,
    /// `-Re s / |s|`.
    pub damping_ratio: f64,
}

impl PoleRecord {
    /// The rows of a list of poles.
    pub fn of(poles: &[Pole]) -> Vec<PoleRecord> {
        poles
            .iter()
            .enumerate()
            .map(|(index, p)| PoleRecord {
                index,
                real_per_s: p.s.re,
                imag_rad_s: p.s.im,
                frequency_hz: p.frequency_hz(),
                damping_ratio: p.damping_ratio(),
            })
            .collect()
    }
}

impl Record for PoleRecord {
    const FIELDS: &'static [Field] = &[
        Field::all(POLES[0], 5, 0),
        Field::all(POLES[1], 16, 8),
        Field::all(POLES[2], 16, 8),
        Field::all(POLES[3], 14, 8),
        Field::all(POLES[4], 14, 8),
    ];
    fn cells(&self) -> Vec<Cell> {
        vec![
            Cell::Int(self.index as i64),
            Cell::Num(self.real_per_s),
            Cell::Num(self.imag_rad_s),
            Cell::Num(self.frequency_hz),
            Cell::Num(self.damping_ratio),
        ]
    }
}

/// One mode of a link spinning at a constant rate (`modes --spin`, MODEL.md section 3): its
/// eigenvalue `omega^2` of `(J W2 - Omega^2 M_e, J)`; for `omega^2 >= 0` the frequency
/// `omega`, wavenumber `lambda(omega)` and `omega sqrt(rho A L^4/(E I))`; a negative `omega^2`
/// is a divergent mode, growth rate `sqrt(-omega^2)` 1/s, with no frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinRecord {
    /// Mode index.
    pub mode: usize,
    /// `omega^2`, rad^2/s^2.
    pub omega_squared: f64,
    /// Wavenumber of `omega`, 1/m (NaN for a divergent mode).
    pub lambda_per_m: f64,
    /// Link length, m.
    pub length: f64,
    /// `sqrt(rho A L^4/(E I))`, s.
    pub time_scale: f64,
}

impl SpinRecord {
    /// The rows of the eigenvalues `omega_squared` of a spinning `link`.
    pub fn of(link: &Link, omega_squared: &[f64]) -> Vec<SpinRecord> {
        let time_scale =
            (link.mass_per_length() * link.length.powi(4) / link.flexural_rigidity()).sqrt();
        omega_squared
            .iter()
            .enumerate()
            .map(|(mode, &v)| {
                let w = if v >= 0.0 { v.sqrt() } else { f64::NAN };
                SpinRecord {
                    mode,
                    omega_squared: v,
                    lambda_per_m: link.lambda_of_omega(w),
                    length: link.length,
                    time_scale,
                }
            })
            .collect()
    }

    /// `omega`, rad/s, NaN for a divergent mode.
    pub fn omega(&self) -> f64 {
        if self.omega_squared >= 0.0 {
            self.omega_squared.sqrt()
        } else {
            f64::NAN
        }
    }
}

impl Record for SpinRecord {
    const FIELDS: &'static [Field] = &[
        Field::all(MODES[0], 5, 0),
        Field::all(MODES[1], 0, 0).no_table().no_json(),
        Field::all(MODES[2], 0, 0).no_table().no_json(),
        Field::all(MODES[3], 16, 8),
        Field::all(MODES[4], 16, 8),
        Field::all(columns::SCALED_FREQUENCY, 22, 8)
            .no_csv()
            .no_json()
            .labelled("omega*sqrt(rhoAL^4/EI)"),
        Field::all(columns::OMEGA_SQUARED, 0, 0).no_table(),
        Field::all(columns::STABLE, 0, 0).no_table().no_csv(),
    ];
    fn cells(&self) -> Vec<Cell> {
        let w = self.omega();
        vec![
            Cell::Int(self.mode as i64),
            Cell::finite(self.lambda_per_m),
            Cell::finite(self.lambda_per_m * self.length),
            Cell::finite(w),
            Cell::finite(w / TWO_PI),
            Cell::finite(w * self.time_scale),
            Cell::finite(self.omega_squared),
            Cell::Bool(self.omega_squared >= 0.0),
        ]
    }
    fn note(&self) -> Option<String> {
        (self.omega_squared < 0.0).then(|| {
            format!(
                "UNSTABLE: divergence, growth rate {:.6} 1/s",
                (-self.omega_squared).sqrt()
            )
        })
    }
}

/// The `--shapes` file: `x_m, phi0, psi0, phi1, psi1, ...` at `samples` equally spaced points
/// on `[0, L]`, shapes normalised to modal mass `J` (MODEL.md section 1).
pub fn shape_table(set: &ModeSet, samples: usize) -> Table {
    let mut t = Table::new(columns::shapes_header(set.modes.len()));
    let n = samples.max(2);
    for k in 0..n {
        let x = set.link.length * k as f64 / (n - 1) as f64;
        let mut row = vec![x];
        for m in &set.modes {
            let p = m.shape.eval(x);
            row.push(p.phi);
            row.push(p.psi);
        }
        t.rows.push(row);
    }
    t
}

/// Log-spaced frequencies from `from` to `to` Hz inclusive, `points` of them.
pub fn log_space(from: f64, to: f64, points: usize) -> Vec<f64> {
    let (a, b) = (from.ln(), to.ln());
    let n = points.max(2);
    (0..n)
        .map(|k| {
            if k == n - 1 {
                to
            } else {
                (a + (b - a) * k as f64 / (n - 1) as f64).exp()
            }
        })
        .collect()
}

/// `frf.csv`: `frequency_hz, magnitude_db, phase_deg` of a transfer function `h(j omega)`
/// (tip position over motor torque, m/(N m)): `20 log10 |h|` and the phase in degrees, unwrapped
/// along the frequency axis so it is continuous, starting in `(-360, 0]` where the low-frequency
/// behaviour is a lag.
pub fn frf_table(freqs_hz: &[f64], h: impl Fn(f64) -> num_complex::Complex64) -> Table {
    let mut t = Table::of(&columns::FRF);
    let mut prev: Option<f64> = None;
    for &f in freqs_hz {
        let v = h(f);
        let mut ph = v.arg().to_degrees();
        if let Some(p) = prev {
            while ph - p > 180.0 {
                ph -= 360.0;
            }
            while ph - p < -180.0 {
                ph += 360.0;
            }
        } else if ph > 0.0 {
            ph -= 360.0;
        }
        prev = Some(ph);
        t.rows.push(vec![f, 20.0 * v.norm().log10(), ph]);
    }
    t
}
