//! Synthetic "measured" data made by flexlink itself (the shipped example log, the fit's
//! tests): a scenario's run or frequency response at known parameters, plus seeded noise of a
//! given size relative to each column's RMS, `y_k + noise * rms(y) * z_k`, `z_k` standard
//! normal.
//!
//! Uniforms from SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number
//! generators", OOPSLA 2014; every 64-bit seed gives a full-period sequence), 53 bits each, in
//! `(0, 1)`; normals by the Box-Muller transform `z = sqrt(-2 ln u1) cos(2 pi u2)` (Box and
//! Muller 1958), one per pair of uniforms.

use crate::integrate::NoObserver;
use crate::output::columns::{frf, tip};
use crate::output::run_files::series_table;
use crate::output::Table;
use crate::scenario::Scenario;

/// A seeded standard normal sequence.
#[derive(Clone, Debug)]
pub struct Gaussian {
    state: u64,
}

impl Gaussian {
    /// The sequence of `seed`.
    pub fn new(seed: u64) -> Self {
        Gaussian { state: seed }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in `(0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal number.
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The run of `scn` sampled every `every` steps (`time_s` first), the columns `columns` of
/// `tip.csv`, each with seeded noise of `noise` times its RMS (one [`Gaussian`] of `seed`
/// over the columns in order, row by row).
///
/// # Errors
/// The builder's or the run's error as text; an unknown column name.
pub fn time_log(scn: &Scenario, columns: &[&str], noise: f64, seed: u64) -> Result<Table, String> {
    let sim = crate::build::simulation(scn).map_err(|e| e.to_string())?;
    let series = sim.run(&mut NoObserver).map_err(|e| e.to_string())?;
    let full = series_table(&series);
    let mut picked = vec![full.column(&tip::TIME)];
    for c in columns {
        let j = full
            .position(c)
            .ok_or_else(|| format!("no column {c} in tip.csv"))?;
        picked.push(full.rows.iter().map(|r| r[j]).collect());
    }
    let mut header = vec![tip::TIME.name];
    header.extend_from_slice(columns);
    Ok(noisy(Table::new(header), picked, noise, seed))
}

/// The frequency response of `scn` (tip position over motor torque, [`crate::arm::Arm::frf`])
/// at `freqs` Hz as `frequency_hz, magnitude_db, phase_deg` (noise `noise` times the RMS of
/// each column) or, with `cartesian`, `frequency_hz, real, imag`.
///
/// # Errors
/// The builder's error as text, or an arm without a frequency response.
pub fn frequency_log(
    scn: &Scenario,
    freqs: &[f64],
    cartesian: bool,
    noise: f64,
    seed: u64,
) -> Result<Table, String> {
    let set = crate::build::mode_set(scn).map_err(|e| e.to_string())?;
    let arm = crate::build::linear_arm(scn, &set).map_err(|e| e.to_string())?;
    let frf_of = arm.frf().ok_or("the arm is not linear time-invariant")?;
    let h: Vec<num_complex::Complex64> = freqs
        .iter()
        .map(|f| {
            frf_of.eval(num_complex::Complex64::new(
                0.0,
                2.0 * std::f64::consts::PI * f,
            ))[1]
        })
        .collect();
    let (header, a, b): (Vec<&str>, Vec<f64>, Vec<f64>) = if cartesian {
        (
            vec![frf::FREQUENCY.name, super::data::REAL, super::data::IMAG],
            h.iter().map(|h| h.re).collect(),
            h.iter().map(|h| h.im).collect(),
        )
    } else {
        (
            vec![frf::FREQUENCY.name, frf::MAGNITUDE.name, frf::PHASE.name],
            h.iter().map(|h| 20.0 * h.norm().log10()).collect(),
            h.iter().map(|h| h.arg().to_degrees()).collect(),
        )
    };
    Ok(noisy(
        Table::new(header),
        vec![freqs.to_vec(), a, b],
        noise,
        seed,
    ))
}

/// `columns[0]` as is, the others with noise, as rows of `t`.
fn noisy(mut t: Table, mut columns: Vec<Vec<f64>>, noise: f64, seed: u64) -> Table {
    let mut g = Gaussian::new(seed);
    let rms: Vec<f64> = columns
        .iter()
        .map(|c| (c.iter().map(|v| v * v).sum::<f64>() / c.len().max(1) as f64).sqrt())
        .collect();
    let n = columns[0].len();
    for k in 0..n {
        for (j, c) in columns.iter_mut().enumerate().skip(1) {
            if noise > 0.0 {
                c[k] += noise * rms[j] * g.normal();
            }
        }
        t.rows.push(columns.iter().map(|c| c[k]).collect());
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and variance of 10^5 normals within 5 standard errors of 0 and 1 (the standard
    /// error of the mean is `1/sqrt(n)`, of the variance `sqrt(2/n)`).
    #[test]
    fn the_normals_have_unit_variance() {
        let mut g = Gaussian::new(7);
        let n = 100_000;
        let z: Vec<f64> = (0..n).map(|_| g.normal()).collect();
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        let nf = n as f64;
        assert!(mean.abs() < 5.0 / nf.sqrt(), "{mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / nf).sqrt(), "{var}");
        assert_eq!(Gaussian::new(7).normal(), z[0], "reproducible");
    }
}
