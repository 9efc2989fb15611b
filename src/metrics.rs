//! Run metrics of `summary.json` and `sweep.csv` (defined in the README, "Metrics").

use rustfft::{num_complex::Complex64, FftPlanner};

use crate::control::metrics::LoopMetrics;
use crate::output::columns::{metric, Column};

/// The metrics of one run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// `max |w(L,t) - L theta(t)|` over the kept samples, m.
    pub peak_tip_deflection_m: f64,
    /// `sqrt(mean (w(L,t) - L theta(t))^2)` over the kept samples, m.
    pub rms_tip_deflection_m: f64,
    /// 2% settling time of the hub angle, s (see [`settling_time`]); NaN (`null` in
    /// `summary.json`, empty in `sweep.csv`) for a run that does not settle.
    pub settling_time_s: f64,
    /// Hub angle at the last sample, rad.
    pub final_hub_angle_rad: f64,
    /// Frequency of the largest spectral peak of the tip deflection, Hz (see
    /// [`dominant_frequency`]); 0 for a series without oscillation.
    pub dominant_frequency_hz: f64,
    /// Smallest damping ratio `-Re s/|s|` of the closed-loop poles (NaN where poles are not
    /// computed).
    pub min_damping_ratio: f64,
    /// The closed-loop metrics of a run with a controller ([`Metrics::with_loop`]).
    pub closed_loop: Option<LoopMetrics>,
}

impl Metrics {
    /// The metric of column `column` ([`crate::output::columns::metric`]), `None` for a column
    /// that is not a metric.
    pub fn value(&self, column: &Column) -> Option<f64> {
        Some(match *column {
            metric::PEAK_TIP_DEFLECTION => self.peak_tip_deflection_m,
            metric::RMS_TIP_DEFLECTION => self.rms_tip_deflection_m,
            metric::SETTLING_TIME => self.settling_time_s,
            metric::FINAL_HUB_ANGLE => self.final_hub_angle_rad,
            metric::DOMINANT_FREQUENCY => self.dominant_frequency_hz,
            metric::MIN_DAMPING_RATIO => self.min_damping_ratio,
            c if metric::CLOSED_LOOP.contains(&c) => {
                let Some(l) = &self.closed_loop else {
                    return Some(f64::NAN);
                };
                match c {
                    metric::RISE_TIME => l.rise_time_s,
                    metric::OVERSHOOT => l.overshoot,
                    metric::RESIDUAL_TIP_VIBRATION => l.residual_tip_vibration_m,
                    metric::PEAK_TORQUE => l.peak_torque_nm,
                    metric::PEAK_VOLTAGE => l.peak_voltage_v,
                    _ => l.saturated_fraction,
                }
            }
            _ => return None,
        })
    }
}

impl Metrics {
    /// The metrics of a closed-loop run: `loop_metrics` added, and the settling time the
    /// loop's (2 % of the reference step, NaN when it never settles).
    pub fn with_loop(mut self, loop_metrics: LoopMetrics) -> Self {
        self.settling_time_s = loop_metrics.settling_time_s;
        self.closed_loop = Some(loop_metrics);
        self
    }
}

/// Peak of `|x|`.
pub fn peak_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Root mean square.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Share of the run, at its end, over which `y` must stay within the band to count as settled
/// ([`settling_time`]). The final value `y_end` is only known from the last sample: a hub still
/// oscillating at the end of the run (the seed arm over 5 s) is "within 2% of `y_end`" only
/// over the last fraction of a period, which says nothing about settling. Held over the last
/// tenth of the run, the band is a property of the response, not of where the run stopped.
pub const SETTLED_TAIL: f64 = 0.1;

/// 2% settling time: the first sample time `t_s` after which `y` stays within a band of
/// `±0.02 * scale` around its final value `y_end`, where `scale = |y_end - y_0|`, or, when the
/// output returns to where it started (`|y_end - y_0|` below 2% of the largest excursion
/// `max |y - y_0|`), that largest excursion. 0 for a constant series. NaN (`null`, "never
/// settles") when `t_s` is later than `t_0 + (1 - SETTLED_TAIL) (t_end - t_0)`: the run does
/// not show the output holding the band over its last tenth ([`SETTLED_TAIL`]).
pub fn settling_time(t: &[f64], y: &[f64]) -> f64 {
    let (Some(&y0), Some(&yend)) = (y.first(), y.last()) else {
        return 0.0;
    };
    let excursion = y.iter().fold(0.0f64, |m, v| m.max((v - y0).abs()));
    let change = (yend - y0).abs();
    let scale = if change >= 0.02 * excursion {
        change
    } else {
        excursion
    };
    if scale == 0.0 {
        return 0.0;
    }
    let band = 0.02 * scale;
    let ts = match y.iter().rposition(|v| (v - yend).abs() > band) {
        None => t[0],
        Some(i) => t[(i + 1).min(t.len() - 1)],
    };
    let (t0, tend) = (t[0], t[t.len() - 1]);
    if ts > t0 + (1.0 - SETTLED_TAIL) * (tend - t0) {
        f64::NAN
    } else {
        ts
    }
}

/// Frequency of the largest peak of the amplitude spectrum of `x` sampled every `dt` seconds:
/// mean removed, Hann window, zero-padded FFT to a power of two at least 4x the length, the
/// peak refined by parabolic interpolation of the log magnitude. The resolution is about
/// `1 / (4 N dt)` before interpolation. 0 when `x` is constant.
pub fn dominant_frequency(x: &[f64], dt: f64) -> f64 {
    let n = x.len();
    if n < 4 {
        return 0.0;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let size = (4 * n).next_power_of_two();
    let mut buf: Vec<Complex64> = (0..size)
        .map(|i| {
            if i < n {
                let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
                Complex64::new((x[i] - mean) * w, 0.0)
            } else {
                Complex64::new(0.0, 0.0)
            }
        })
        .collect();
    FftPlanner::new().plan_fft_forward(size).process(&mut buf);
    let mag: Vec<f64> = buf[..size / 2].iter().map(|c| c.norm()).collect();
    let (k, &peak) = mag
        .iter()
        .enumerate()
        .skip(1)
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap_or((0, &0.0));
    if peak <= 1e-300 || k == 0 {
        return 0.0;
    }
    let mut offset = 0.0;
    if k + 1 < mag.len() {
        let (a, b, c) = (
            mag[k - 1].max(1e-300).ln(),
            peak.ln(),
            mag[k + 1].max(1e-300).ln(),
        );
        let den = a - 2.0 * b + c;
        if den.abs() > 0.0 {
            offset = (0.5 * (a - c) / den).clamp(-0.5, 0.5);
        }
    }
    (k as f64 + offset) / (size as f64 * dt)
}

/// Largest number of kept samples [`MetricsAccumulator`] holds for the settling time and the
/// spectrum: `2^17 = 131 072` (3 MB of samples; the spectrum's padded FFT of `2^19` points
/// about 19 MB with its plan). Up to it the metrics are those of the whole series, bitwise.
pub const METRIC_SAMPLES: usize = 1 << 17;

/// The metrics of a run computed as its kept samples arrive (a streamed run,
/// [`crate::run::run_into`]). Peak and RMS tip deflection and the final hub angle are exact
/// (running max, running sum of squares in sample order: the numbers of [`peak_abs`], [`rms`]).
/// The settling time and the dominant frequency need the whole series: they are computed from
/// a bounded copy, all samples while there are at most [`METRIC_SAMPLES`] (then bitwise those
/// of [`settling_time`] and [`dominant_frequency`] over the whole series). Past it the copy is
/// halved each time it fills, so it holds between `METRIC_SAMPLES / 2` and `METRIC_SAMPLES`
/// samples `s` kept samples apart (`s` a power of two):
/// - hub angle and time: every `s`-th sample (and always the last), so the settling time is
///   resolved to `s` sample spacings;
/// - tip deflection for the spectrum: the mean of each block of `s` samples (the anti-alias
///   rule: a cascade of 2-point means, a sinc filter of first zero at the new sampling rate,
///   which attenuates a component at 3/4 of the decimated Nyquist frequency by 0.71 per halving
///   stage and is exact for DC), resolution `1 / (4 T)` unchanged, Nyquist `1 / (2 s dt)`.
///
/// Memory `O(METRIC_SAMPLES)`, `O(1)` work per sample (amortised).
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    dt: f64,
    count: usize,
    peak: f64,
    sum_squares: f64,
    last: (f64, f64),
    stride: usize,
    time: Vec<f64>,
    hub: Vec<f64>,
    deflection: Vec<f64>,
    /// Sum and count of the current block of the spectrum copy.
    block: (f64, usize),
}

impl MetricsAccumulator {
    /// An accumulator for samples `dt` apart (`step * every`).
    pub fn new(dt: f64) -> Self {
        MetricsAccumulator {
            dt,
            count: 0,
            peak: 0.0,
            sum_squares: 0.0,
            last: (0.0, 0.0),
            stride: 1,
            time: Vec::new(),
            hub: Vec::new(),
            deflection: Vec::new(),
            block: (0.0, 0),
        }
    }

    /// The next kept sample: time, hub angle, tip deflection.
    pub fn push(&mut self, t: f64, hub_angle: f64, tip_deflection: f64) {
        self.peak = self.peak.max(tip_deflection.abs());
        self.sum_squares += tip_deflection * tip_deflection;
        self.last = (t, hub_angle);
        if self.count.is_multiple_of(self.stride) {
            self.time.push(t);
            self.hub.push(hub_angle);
        }
        self.count += 1;
        self.block.0 += tip_deflection;
        self.block.1 += 1;
        if self.block.1 == self.stride {
            let mean = if self.stride == 1 {
                self.block.0
            } else {
                self.block.0 / self.stride as f64
            };
            self.deflection.push(mean);
            self.block = (0.0, 0);
        }
        if self.time.len() > METRIC_SAMPLES {
            self.halve();
        }
    }

    /// Double the stride: every second picked sample, the mean of each pair of blocks.
    fn halve(&mut self) {
        let pick = |v: &mut Vec<f64>| {
            let kept: Vec<f64> = v.iter().step_by(2).copied().collect();
            *v = kept;
        };
        pick(&mut self.time);
        pick(&mut self.hub);
        let pairs: Vec<f64> = self
            .deflection
            .chunks_exact(2)
            .map(|p| 0.5 * (p[0] + p[1]))
            .collect();
        // an odd block left over is folded into the current partial block
        if self.deflection.len() % 2 == 1 {
            let odd = self.deflection[self.deflection.len() - 1];
            self.block = (
                self.block.0 + odd * self.stride as f64,
                self.block.1 + self.stride,
            );
        }
        self.deflection = pairs;
        self.stride *= 2;
    }

    /// Kept samples seen.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The metrics (the damping ratio from `poles` as [`crate::output::run_files::run_metrics`]
    /// takes it: NaN without poles).
    pub fn finish(mut self, min_damping_ratio: f64) -> Metrics {
        if self.count == 0 {
            return Metrics {
                peak_tip_deflection_m: 0.0,
                rms_tip_deflection_m: 0.0,
                settling_time_s: settling_time(&[], &[]),
                final_hub_angle_rad: 0.0,
                dominant_frequency_hz: 0.0,
                min_damping_ratio,
                closed_loop: None,
            };
        }
        // the last sample is always in the settling copy
        if !(self.count - 1).is_multiple_of(self.stride) {
            self.time.push(self.last.0);
            self.hub.push(self.last.1);
        }
        let dt = self.dt * self.stride as f64;
        Metrics {
            peak_tip_deflection_m: self.peak,
            rms_tip_deflection_m: (self.sum_squares / self.count as f64).sqrt(),
            settling_time_s: settling_time(&self.time, &self.hub),
            final_hub_angle_rad: self.last.1,
            dominant_frequency_hz: dominant_frequency(&self.deflection, dt),
            min_damping_ratio,
            closed_loop: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dominant_frequency_of_a_damped_sine() {
        let dt = 1e-3;
        let x: Vec<f64> = (0..5000)
            .map(|i| {
                let t = i as f64 * dt;
                (-0.3 * t).exp() * (2.0 * std::f64::consts::PI * 7.3 * t).sin() + 0.2
            })
            .collect();
        let f = dominant_frequency(&x, dt);
        // 5 s of data: bin 1/(4*5 s) = 0.05 Hz; interpolation is good to a fraction of that.
        assert!((f - 7.3).abs() < 0.02, "{f}");
        assert_eq!(dominant_frequency(&[1.0; 100], dt), 0.0);
    }

    /// A damped sine on a first-order rise, sampled `dt` apart: `(t, hub, deflection)`.
    fn signal(n: usize, dt: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let hub = t.iter().map(|t| 1.0 - (-t / 20.0).exp()).collect();
        let defl = t
            .iter()
            .map(|t| (-0.01 * t).exp() * (2.0 * std::f64::consts::PI * 7.3 * t).sin())
            .collect();
        (t, hub, defl)
    }

    fn accumulate(t: &[f64], hub: &[f64], defl: &[f64], dt: f64) -> Metrics {
        let mut acc = MetricsAccumulator::new(dt);
        for k in 0..t.len() {
            acc.push(t[k], hub[k], defl[k]);
        }
        assert_eq!(acc.count(), t.len());
        acc.finish(f64::NAN)
    }

    #[test]
    fn the_accumulator_gives_the_whole_series_metrics_up_to_its_cap() {
        let dt = 1e-3;
        let (t, hub, defl) = signal(METRIC_SAMPLES, dt);
        let m = accumulate(&t, &hub, &defl, dt);
        assert_eq!(m.peak_tip_deflection_m, peak_abs(&defl));
        assert_eq!(m.rms_tip_deflection_m, rms(&defl));
        assert_eq!(m.settling_time_s, settling_time(&t, &hub));
        assert_eq!(m.final_hub_angle_rad, hub[hub.len() - 1]);
        assert_eq!(m.dominant_frequency_hz, dominant_frequency(&defl, dt));
    }

    /// Past the cap (here 3 cap + 5 samples: the copy halved twice, stride 4): peak, RMS and
    /// final value still exact; the settling time within the copy's spacing `4 dt`; the
    /// dominant frequency within the spectrum's resolution `1 / (4 T)` of the whole series'.
    #[test]
    fn past_its_cap_the_metrics_come_from_a_halved_copy() {
        let dt = 1e-3;
        let n = 3 * METRIC_SAMPLES + 5;
        let (t, hub, defl) = signal(n, dt);
        let m = accumulate(&t, &hub, &defl, dt);
        assert_eq!(m.peak_tip_deflection_m, peak_abs(&defl));
        assert!((m.rms_tip_deflection_m - rms(&defl)).abs() <= 1e-12 * rms(&defl));
        assert_eq!(m.final_hub_angle_rad, hub[n - 1]);
        let ts = settling_time(&t, &hub);
        assert!(
            (m.settling_time_s - ts).abs() <= 4.0 * dt,
            "{} {ts}",
            m.settling_time_s
        );
        let f = dominant_frequency(&defl, dt);
        let resolution = 1.0 / (4.0 * n as f64 * dt);
        assert!(
            (m.dominant_frequency_hz - f).abs() <= resolution,
            "{} {f}",
            m.dominant_frequency_hz
        );
    }

    #[test]
    fn settling_of_a_first_order_step() {
        // y = 1 - exp(-t/tau): within 2% after t = tau ln 50 (ignoring that y_end < 1 slightly)
        let tau = 0.1;
        let t: Vec<f64> = (0..=20000).map(|i| i as f64 * 1e-4).collect();
        let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t / tau).exp()).collect();
        let yend = *y.last().unwrap();
        let expect = -tau * (0.02 * yend / (1.0)).ln();
        let ts = settling_time(&t, &y);
        assert!((ts - expect).abs() < 2e-4, "{ts} vs {expect}");
        assert_eq!(settling_time(&t, &vec![0.5; t.len()]), 0.0);
        // still oscillating at the end: y = cos(2 pi 3 t) e^(-t/10) over 2 s never holds the
        // 2% band over the last 0.2 s (it swings by about 2 e^-0.2 = 1.6 there)
        let y: Vec<f64> = t
            .iter()
            .map(|t| (6.0 * std::f64::consts::PI * t).cos() * (-t / 10.0).exp())
            .collect();
        assert!(settling_time(&t, &y).is_nan());
        // a ramp reaches its final value only at the end
        assert!(settling_time(&t, &t).is_nan());
        assert!((rms(&[3.0, -4.0]) - (12.5f64).sqrt()).abs() < 1e-15);
        assert_eq!(peak_abs(&[1.0, -3.0, 2.0]), 3.0);
    }
}
