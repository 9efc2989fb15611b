//! Inputs of `[input]` (SPEC.md): motor torque (N m) for a pinned hub, prescribed hub angle
//! (rad) for a clamped hub.

/// An input signal `u(t)`.
#[derive(Clone, Debug, PartialEq)]
pub enum Input {
    /// `u = 0`.
    None,
    /// `u = a` for `t >= start`.
    Step {
        /// a
        amplitude: f64,
        /// s
        start: f64,
    },
    /// `u = a` for `start <= t < start + duration`.
    Pulse {
        /// a
        amplitude: f64,
        /// s
        start: f64,
        /// s
        duration: f64,
    },
    /// `+a` for `duration/2`, then `-a` for `duration/2`, from `start`.
    BangBang {
        /// a
        amplitude: f64,
        /// s
        start: f64,
        /// s
        duration: f64,
    },
    /// `u = a sin(2 pi f (t - start))` for `t >= start`.
    Sine {
        /// a
        amplitude: f64,
        /// s
        start: f64,
        /// Hz
        frequency: f64,
    },
    /// The spin-up hub angle of MODEL.md section 3 (Kane-Ryan-Banerjee), from `start`:
    /// `theta = (W/T)[tau^2/2 + (T/(2 pi))^2 (cos(2 pi tau/T) - 1)]` for `tau = t - start < T`,
    /// then `W (tau - T/2)`.
    SpinUp {
        /// Final rate `W`, rad/s.
        rate: f64,
        /// Ramp time `T`, s.
        ramp_time: f64,
        /// s
        start: f64,
    },
    /// Linear interpolation in a table of `(time_s, value)`, held constant outside it.
    Table {
        /// Strictly increasing times, s.
        times: Vec<f64>,
        /// Values at those times.
        values: Vec<f64>,
    },
}

impl Input {
    /// `u(t)`.
    pub fn value(&self, t: f64) -> f64 {
        self.value_and_derivatives(t)[0]
    }

    /// The left limit `u(t^-)`: differs from [`Input::value`] only at the jumps of `step`,
    /// `pulse` and `bang-bang`. A one-step method whose rule samples the input at both ends of
    /// a step must use the left limit at the end and the right limit at the start, or a jump on
    /// the grid costs it one order.
    pub fn left_value(&self, t: f64) -> f64 {
        let inside = |a: f64, b: f64| t > a && t <= b;
        match self {
            Input::Step { amplitude, start } => {
                if t > *start {
                    *amplitude
                } else {
                    0.0
                }
            }
            Input::Pulse {
                amplitude,
                start,
                duration,
            } => {
                if inside(*start, start + duration) {
                    *amplitude
                } else {
                    0.0
                }
            }
            Input::BangBang {
                amplitude,
                start,
                duration,
            } => {
                if inside(*start, start + 0.5 * duration) {
                    *amplitude
                } else if inside(start + 0.5 * duration, start + duration) {
                    -amplitude
                } else {
                    0.0
                }
            }
            _ => self.value(t),
        }
    }

    /// `[u(t), u'(t), u''(t)]` (right derivatives at the breakpoints; impulses at jumps are
    /// not represented).
    pub fn value_and_derivatives(&self, t: f64) -> [f64; 3] {
        use std::f64::consts::PI;
        match self {
            Input::None => [0.0; 3],
            Input::Step { amplitude, start } => {
                if t >= *start {
                    [*amplitude, 0.0, 0.0]
                } else {
                    [0.0; 3]
                }
            }
            Input::Pulse {
                amplitude,
                start,
                duration,
            } => {
                if t >= *start && t < start + duration {
                    [*amplitude, 0.0, 0.0]
                } else {
                    [0.0; 3]
                }
            }
            Input::BangBang {
                amplitude,
                start,
                duration,
            } => {
                if t >= *start && t < start + 0.5 * duration {
                    [*amplitude, 0.0, 0.0]
                } else if t >= start + 0.5 * duration && t < start + duration {
                    [-amplitude, 0.0, 0.0]
                } else {
                    [0.0; 3]
                }
            }
            Input::Sine {
                amplitude,
                start,
                frequency,
            } => {
                if t >= *start {
                    let w = 2.0 * PI * frequency;
                    let p = w * (t - start);
                    [
                        amplitude * p.sin(),
                        amplitude * w * p.cos(),
                        -amplitude * w * w * p.sin(),
                    ]
                } else {
                    [0.0; 3]
                }
            }
            Input::SpinUp {
                rate,
                ramp_time,
                start,
            } => {
                let tau = t - start;
                let (w, tt) = (*rate, *ramp_time);
                if tau < 0.0 {
                    [0.0; 3]
                } else if tau < tt {
                    let k = 2.0 * PI / tt;
                    [
                        (w / tt) * (tau * tau / 2.0 + ((k * tau).cos() - 1.0) / (k * k)),
                        (w / tt) * (tau - (k * tau).sin() / k),
                        (w / tt) * (1.0 - (k * tau).cos()),
                    ]
                } else {
                    [w * (tau - tt / 2.0), w, 0.0]
                }
            }
            Input::Table { times, values } => {
                let n = times.len();
                if n == 0 {
                    return [0.0; 3];
                }
                if t <= times[0] {
                    return [values[0], 0.0, 0.0];
                }
                if t >= times[n - 1] {
                    return [values[n - 1], 0.0, 0.0];
                }
                let i = times.partition_point(|&x| x <= t) - 1;
                let slope = (values[i + 1] - values[i]) / (times[i + 1] - times[i]);
                [values[i] + slope * (t - times[i]), slope, 0.0]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spin_up_is_smooth_and_reaches_rate() {
        let u = Input::SpinUp {
            rate: 4.0,
            ramp_time: 15.0,
            start: 0.0,
        };
        let a = u.value_and_derivatives(15.0 - 1e-9);
        let b = u.value_and_derivatives(15.0);
        for k in 0..3 {
            assert!(
                (a[k] - b[k]).abs() < 1e-7,
                "derivative {k} jumps: {a:?} {b:?}"
            );
        }
        assert!((b[0] - 4.0 * 7.5).abs() < 1e-12);
        // finite-difference check of the derivatives at mid-ramp
        let h = 1e-5;
        let (m, p, c) = (
            u.value(7.0 - h),
            u.value(7.0 + h),
            u.value_and_derivatives(7.0),
        );
        assert!(((p - m) / (2.0 * h) - c[1]).abs() < 1e-8);
    }

    #[test]
    fn table_interpolates() {
        let u = Input::Table {
            times: vec![0.0, 1.0, 3.0],
            values: vec![0.0, 2.0, 0.0],
        };
        assert_eq!(u.value(0.5), 1.0);
        assert_eq!(u.value(2.0), 1.0);
        assert_eq!(u.value(5.0), 0.0);
        assert_eq!(u.value(-1.0), 0.0);
    }
}
