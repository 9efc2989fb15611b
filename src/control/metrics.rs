//! Closed-loop metrics (SPEC.md "Closed loop, sensors, motor"; README "Metrics") as an online
//! accumulator: [`LoopAccumulator::push`] once per kept sample, [`LoopAccumulator::finish`] at
//! the end, O(1) memory and O(1) work per sample (the time series need not be kept).
//!
//! The step is from the hub angle of the first sample `theta_0` to the final reference
//! `r_f = r(T)`, `Delta = r_f - theta_0`, and `y = (theta - theta_0) / Delta` the normalised
//! response (Franklin, Powell and Emami-Naeini, *Feedback Control of Dynamic Systems*, sec. 3.4):
//! - `rise_time_s`: from `y = 0.1` to `y = 0.9`, each the first crossing, linearly
//!   interpolated between the two samples around it (error `<= dt^2 max|y''| / (8 |y'|)`);
//! - `overshoot`: `max(0, max_k y_k - 1)`, a fraction (`0.163` for 16.3 %);
//! - `settling_time_s`: the instant after which `|theta - r_f| <= 0.02 |Delta|` holds to the
//!   end, the band's crossing interpolated as the rise; NaN (`null`) when the last sample is
//!   outside the band (it never settles within the run);
//! - `residual_tip_vibration_m`: `max |w(L) - L theta|` over the samples from the settling
//!   instant on (the vibration left once the move is over); NaN when it never settles;
//! - `peak_torque_nm`: `max |tau|` of the controller's torque after saturation;
//! - `peak_voltage_v`: with a motor, `max |V|` of the applied voltage `tau / g`; else NaN;
//! - `saturated_fraction`: the fraction of samples whose command exceeds the limit.
//!
//! Without a step (`Delta = 0`) the first four are NaN.

/// The closed-loop metrics of one run (module docs); NaN where a metric does not exist.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LoopMetrics {
    /// 10-90 % rise time of the hub angle, s.
    pub rise_time_s: f64,
    /// Overshoot of the hub angle past the final reference, a fraction of the step.
    pub overshoot: f64,
    /// 2 % settling time of the hub angle to the final reference, s.
    pub settling_time_s: f64,
    /// Peak tip deflection after settling, m.
    pub residual_tip_vibration_m: f64,
    /// Peak controller torque after saturation, N m.
    pub peak_torque_nm: f64,
    /// Peak applied motor voltage, V.
    pub peak_voltage_v: f64,
    /// Fraction of the samples saturated.
    pub saturated_fraction: f64,
}

/// One kept sample of a closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopSample {
    /// `t`, s.
    pub time: f64,
    /// `theta`, rad.
    pub hub_angle: f64,
    /// `w(L) - L theta`, m.
    pub tip_deflection: f64,
    /// The controller's command before saturation, as a hub torque, N m.
    pub command_nm: f64,
    /// The torque applied after saturation, N m.
    pub applied_nm: f64,
}

/// The online accumulator of [`LoopMetrics`] (module docs).
#[derive(Clone, Debug)]
pub struct LoopAccumulator {
    final_reference: f64,
    limit: Option<f64>,
    volts_per_nm: Option<f64>,
    theta0: Option<f64>,
    prev: Option<(f64, f64)>,
    t10: Option<f64>,
    t90: Option<f64>,
    peak_y: f64,
    settled_at: Option<f64>,
    residual: f64,
    peak_torque: f64,
    saturated: usize,
    samples: usize,
}

/// Half-width of the settling band, a fraction of the step.
const BAND: f64 = 0.02;

impl LoopAccumulator {
    /// An accumulator for a run whose reference ends at `final_reference` rad, with the
    /// torque limit `limit` N m (`None`: none) and, with a motor, `volts_per_nm = 1 / g`.
    pub fn new(final_reference: f64, limit: Option<f64>, volts_per_nm: Option<f64>) -> Self {
        LoopAccumulator {
            final_reference,
            limit,
            volts_per_nm,
            theta0: None,
            prev: None,
            t10: None,
            t90: None,
            peak_y: f64::NEG_INFINITY,
            settled_at: None,
            residual: 0.0,
            peak_torque: 0.0,
            saturated: 0,
            samples: 0,
        }
    }

    /// Take one sample (in time order).
    pub fn push(&mut self, s: LoopSample) {
        self.samples += 1;
        self.peak_torque = self.peak_torque.max(s.applied_nm.abs());
        if self.limit.is_some_and(|m| s.command_nm.abs() > m) {
            self.saturated += 1;
        }
        let theta0 = *self.theta0.get_or_insert(s.hub_angle);
        let step = self.final_reference - theta0;
        if step == 0.0 {
            return;
        }
        let y = (s.hub_angle - theta0) / step;
        self.peak_y = self.peak_y.max(y);
        // the time at which y crosses `level` between the previous sample and this one
        let cross = |(t0, _): (f64, f64), f0: f64, f1: f64| {
            if f1 == f0 {
                s.time
            } else {
                t0 + (s.time - t0) * (f0 / (f0 - f1))
            }
        };
        let outside = (y - 1.0).abs() > BAND;
        match self.prev {
            Some(p) => {
                for (level, slot) in [(0.1, &mut self.t10), (0.9, &mut self.t90)] {
                    if slot.is_none() && y >= level {
                        *slot = Some(cross(p, p.1 - level, y - level));
                    }
                }
                if outside {
                    self.settled_at = None;
                    self.residual = 0.0;
                } else if self.settled_at.is_none() {
                    let e0 = (p.1 - 1.0).abs() - BAND;
                    let e1 = (y - 1.0).abs() - BAND;
                    self.settled_at = Some(if e0 > 0.0 { cross(p, e0, e1) } else { s.time });
                }
            }
            None => {
                if !outside {
                    self.settled_at = Some(s.time);
                }
            }
        }
        if !outside {
            self.residual = self.residual.max(s.tip_deflection.abs());
        }
        self.prev = Some((s.time, y));
    }

    /// The metrics of the samples pushed.
    pub fn finish(&self) -> LoopMetrics {
        let settled = self.settled_at;
        let stepped = self.prev.is_some();
        LoopMetrics {
            rise_time_s: match (self.t10, self.t90) {
                (Some(a), Some(b)) => b - a,
                _ => f64::NAN,
            },
            overshoot: if stepped {
                (self.peak_y - 1.0).max(0.0)
            } else {
                f64::NAN
            },
            settling_time_s: settled.unwrap_or(f64::NAN),
            residual_tip_vibration_m: if settled.is_some() {
                self.residual
            } else {
                f64::NAN
            },
            peak_torque_nm: self.peak_torque,
            peak_voltage_v: self.volts_per_nm.map_or(f64::NAN, |v| v * self.peak_torque),
            saturated_fraction: if self.samples == 0 {
                0.0
            } else {
                self.saturated as f64 / self.samples as f64
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit step response of `omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2)`.
    fn second_order(zeta: f64, wn: f64, t: f64) -> f64 {
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin())
    }

    /// The root of `f` in `[a, b]` (a sign change) by bisection to round-off.
    fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if (f(m) > 0.0) == (f(a) > 0.0) {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    }

    /// A second-order loop sampled every `dt`: overshoot `exp(-zeta pi / sqrt(1 - zeta^2))`
    /// (closed form); rise and settling times the roots of the analytic response (bisection;
    /// settling the last crossing of `|y - 1| = 0.02`, found from a dense scan, and below the
    /// envelope bound `-ln(0.02 sqrt(1 - zeta^2)) / (zeta omega_n)`). Sampling errors: the
    /// interpolated crossings `dt^2 max|y''| / (8 |y'|)`, the sampled peak `dt^2 max|y''| / 8`,
    /// with `max |y''| <= omega_n^2 / sqrt(1 - zeta^2)`.
    #[test]
    fn second_order_step_metrics_match_the_closed_form() {
        let (zeta, wn, dt): (f64, f64, f64) = (0.3, 10.0, 1e-3);
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let y2 = wn * wn / (1.0 - zeta * zeta).sqrt();
        let dy = |t: f64| wn * wn / wd * (-zeta * wn * t).exp() * (wd * t).sin();
        let mut acc = LoopAccumulator::new(0.5, Some(1.0), Some(2.0));
        let n = 5000;
        for k in 0..=n {
            let t = k as f64 * dt;
            let y = second_order(zeta, wn, t);
            acc.push(LoopSample {
                time: t,
                hub_angle: 0.5 * y,
                tip_deflection: 1e-3 * (1.0 - y),
                command_nm: 2.0 * (1.0 - y),
                applied_nm: (2.0 * (1.0 - y)).clamp(-1.0, 1.0),
            });
        }
        let m = acc.finish();
        let os = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        let tol_peak = dt * dt * y2 / 8.0;
        assert!(
            (m.overshoot - os).abs() <= tol_peak,
            "{} vs {os}",
            m.overshoot
        );
        let f = |level: f64| move |t: f64| second_order(zeta, wn, t) - level;
        let t10 = bisect(f(0.1), 0.0, 0.2);
        let t90 = bisect(f(0.9), 0.0, 0.2);
        let tol = |t: f64| dt * dt * y2 / (8.0 * dy(t));
        assert!(
            ((m.rise_time_s) - (t90 - t10)).abs() <= tol(t10) + tol(t90),
            "{} vs {}",
            m.rise_time_s,
            t90 - t10
        );
        // the last time outside the band: scan back from the end on a grid finer than dt
        let out = |t: f64| (second_order(zeta, wn, t) - 1.0).abs() - BAND;
        let mut t = 5.0;
        while out(t) < 0.0 {
            t -= 1e-5;
        }
        let ts = bisect(out, t, t + 1e-5);
        let tol_s = dt * dt * y2 / (8.0 * dy(ts).abs());
        assert!(
            (m.settling_time_s - ts).abs() <= tol_s,
            "{} vs {ts}",
            m.settling_time_s
        );
        let envelope = -(BAND * (1.0 - zeta * zeta).sqrt()).ln() / (zeta * wn);
        assert!(ts <= envelope);
        // after settling the deflection 1e-3 (1 - y) is at most 1e-3 of the band
        assert!(m.residual_tip_vibration_m <= 1e-3 * BAND * (1.0 + 1e-9));
        assert_eq!(m.peak_torque_nm, 1.0);
        assert_eq!(m.peak_voltage_v, 2.0);
        // saturated while |2 (1 - y)| > 1, i.e. y < 1/2 (y never exceeds 3/2): up to the first
        // crossing of 1/2
        let t23 = bisect(f(0.5), 0.0, 0.2);
        let expect = (t23 / dt).ceil() / (n + 1) as f64;
        assert!((m.saturated_fraction - expect).abs() <= 1.0 / (n + 1) as f64);
    }

    #[test]
    fn no_step_and_no_settling_are_nan() {
        let mut acc = LoopAccumulator::new(0.0, None, None);
        for k in 0..10 {
            let s = LoopSample {
                time: k as f64,
                hub_angle: 0.0,
                tip_deflection: 0.0,
                command_nm: 0.0,
                applied_nm: 0.0,
            };
            acc.push(s);
        }
        let m = acc.finish();
        assert!(m.rise_time_s.is_nan() && m.overshoot.is_nan() && m.settling_time_s.is_nan());
        assert!(m.peak_voltage_v.is_nan());
        assert_eq!(m.saturated_fraction, 0.0);
        // a ramp that never reaches the band: settling is NaN
        let mut acc = LoopAccumulator::new(1.0, None, None);
        for k in 0..10 {
            let s = LoopSample {
                time: k as f64,
                hub_angle: 0.05 * k as f64,
                tip_deflection: 0.0,
                command_nm: 0.0,
                applied_nm: 0.0,
            };
            acc.push(s);
        }
        let m = acc.finish();
        assert!(m.settling_time_s.is_nan() && m.residual_tip_vibration_m.is_nan());
        assert!(m.rise_time_s.is_nan());
    }
}
