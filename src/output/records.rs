//! The typed rows that the commands print and write, each a [`Record`] of the columns of
//! [`super::columns`]: the mode basis (`modes.csv`), the closed-loop poles (`poles.csv`), the
//! modes of a spinning link (`modes --spin`); and the numeric tables of the `--shapes` file and
//! `frf.csv`.

use super::columns::{self, Column, MODES, POLES};
use super::format::{Cell, Field, Listing, Row};
use super::Table;
use crate::beam::Link;
use crate::model::eb_fractional::Pole;
use crate::modes::{Mode, ModeSet};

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

/// Fields of every format for `columns`, with their table `(width, precision)`.
const fn styled<const N: usize>(columns: [Column; N], styles: [(usize, usize); N]) -> [Field; N] {
    let mut fields = [Field::all(columns[0], 0, 0); N];
    let mut j = 0;
    while j < N {
        fields[j] = Field::all(columns[j], styles[j].0, styles[j].1);
        j += 1;
    }
    fields
}

/// A numbered record: a row number (an integer column) and real-valued fields, one per
/// column of `$columns` with its table style.
macro_rules! numbered_record {
    ($(#[$doc:meta])* $name:ident of $columns:expr, $styles:expr;
     $index:ident $(, $(#[$fdoc:meta])* $field:ident)*) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct $name {
            /// Row number.
            pub $index: usize,
            $($(#[$fdoc])* pub $field: f64,)*
        }

        impl Record for $name {
            const FIELDS: &'static [Field] = &styled($columns, $styles);
            fn cells(&self) -> Vec<Cell> {
                vec![Cell::Int(self.$index as i64), $(Cell::Num(self.$field)),*]
            }
        }
    };
}

numbered_record! {
    /// One row of `modes.csv`: mode `i`, `lambda = (rho A omega^2/(E I))^(1/4)`, `lambda L`,
    /// `omega` and `omega / 2 pi` (MODEL.md section 1); row 0 the rigid mode where there is one.
    ModeRecord of MODES, [(5, 0), (14, 8), (14, 10), (16, 8), (16, 8)];
    mode,
    /// Wavenumber, 1/m.
    lambda_per_m,
    /// `lambda L`.
    lambda_l,
    /// Natural frequency, rad/s.
    omega_rad_s,
    /// Natural frequency, Hz.
    frequency_hz
}

impl ModeRecord {
    /// The rows of a mode set.
    pub fn of(set: &ModeSet) -> Vec<ModeRecord> {
        let length = set.link.length;
        let row = |(mode, m): (usize, &Mode)| ModeRecord {
            mode,
            lambda_per_m: m.lambda,
            lambda_l: m.lambda * length,
            omega_rad_s: m.omega,
            frequency_hz: m.omega / TWO_PI,
        };
        set.modes.iter().enumerate().map(row).collect()
    }
}

numbered_record! {
    /// One row of `poles.csv`: pole `s`, its frequency `Im s / 2 pi` and damping ratio
    /// `-Re s / |s|`.
    PoleRecord of POLES, [(5, 0), (16, 8), (16, 8), (14, 8), (14, 8)];
    index,
    /// `Re s`, 1/s.
    real_per_s,
    /// `Im s`, rad/s.
    imag_rad_s,
    /// `Im s / 2 pi`, Hz.
    frequency_hz,
    /// `-Re s / |s|`.
    damping_ratio
}

impl PoleRecord {
    /// The rows of a list of poles.
    pub fn of(poles: &[Pole]) -> Vec<PoleRecord> {
        let row = |(index, p): (usize, &Pole)| PoleRecord {
            index,
            real_per_s: p.s.re,
            imag_rad_s: p.s.im,
            frequency_hz: p.frequency_hz(),
            damping_ratio: p.damping_ratio(),
        };
        poles.iter().enumerate().map(row).collect()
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

/// Log-spaced frequencies from `from` to `to` Hz inclusive, `points` of them:
/// `f_k = 10^(e_k)`, `e_k = log10(from) + (log10(to) - log10(from)) k / (n - 1)`. The ends are
/// `from` and `to` themselves, and an exponent that is a whole number (within 1e-12, rounding of
/// `e_k`) gives the decade exactly (`0.1`, not `0.10000000000000002`).
pub fn log_space(from: f64, to: f64, points: usize) -> Vec<f64> {
    let (a, b) = (from.log10(), to.log10());
    let n = points.max(2);
    (0..n)
        .map(|k| {
            let e = a + (b - a) * k as f64 / (n - 1) as f64;
            if k == 0 {
                from
            } else if k == n - 1 {
                to
            } else if (e - e.round()).abs() <= 1e-12 && e.round().abs() <= 300.0 {
                let d = e.round() as i32;
                // 10^d exactly rounded: 1/10^|d| for negative d (10^|d| is exact up to 1e22)
                if d >= 0 {
                    10f64.powi(d)
                } else {
                    1.0 / 10f64.powi(-d)
                }
            } else {
                10f64.powf(e)
            }
        })
        .collect()
}

/// `frf.csv`: `frequency_hz, magnitude_db, phase_deg` of a transfer function `h(j omega)`
/// (tip position over motor torque, m/(N m)): `20 log10 |h|` and the phase in degrees, unwrapped
/// along the frequency axis so it is continuous, starting in `(-360, 0]` where the low-frequency
/// behaviour is a lag.
pub fn frf_table(freqs_hz: &[f64], h: impl Fn(f64) -> num_complex::Complex64) -> Table {
    let mut t = Table::of(&columns::frf::COLUMNS);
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

#[cfg(test)]
mod log_space_tests {
    use super::log_space;

    /// 0.1 .. 1000 Hz in 41 points: ten per decade, the decades exact, every ratio 10^(1/10).
    #[test]
    fn decades_are_exact() {
        let f = log_space(0.1, 1000.0, 41);
        assert_eq!(
            (f[0], f[10], f[20], f[30], f[40]),
            (0.1, 1.0, 10.0, 100.0, 1000.0)
        );
        let r = 10f64.powf(0.1);
        for w in f.windows(2) {
            assert!((w[1] / w[0] / r - 1.0).abs() < 1e-13, "{w:?}");
        }
    }
}
