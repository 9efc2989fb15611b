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
    /// An input convolved with an impulse sequence (an input shaper, [`Shaper`]):
    /// `u(t) = sum_i A_i base(t - t_i)`.
    Shaped {
        /// The unshaped input.
        base: Box<Input>,
        /// `(t_i, A_i)`, `t_0 = 0`, `sum A_i = 1`.
        impulses: Vec<(f64, f64)>,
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
            Input::Shaped { base, impulses } => impulses
                .iter()
                .map(|(ti, ai)| ai * base.left_value(t - ti))
                .sum(),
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
            Input::Shaped { base, impulses } => {
                let mut out = [0.0; 3];
                for (ti, ai) in impulses {
                    let v = base.value_and_derivatives(t - ti);
                    out.iter_mut().zip(v).for_each(|(o, v)| *o += ai * v);
                }
                out
            }
        }
    }
}

/// The input shapers of `control.shaper` (Singer and Seering 1990, "Preshaping command
/// inputs to reduce system vibration", J. Dyn. Sys. Meas. Control 112; Singhose, Seering and
/// Singer 1994 for EI): impulse sequences that cancel the vibration of a mode of frequency
/// `omega` and damping ratio `zeta`. With `K = exp(-zeta pi / sqrt(1 - zeta^2))` and the half
/// damped period `D = pi / (omega sqrt(1 - zeta^2))`:
/// - ZV: `A = [1, K] / (1 + K)` at `t = [0, D]` (zero residual vibration at the design mode);
/// - ZVD: `A = [1, 2K, K^2] / (1 + K)^2` at `[0, D, 2D]` (ZV convolved with itself: zero
///   residual and zero derivative with respect to the frequency); undamped, its residual
///   vibration at a mode `r omega` is `V(r) = cos^2(pi r / 2)`;
/// - EI (extra-insensitive, tolerable vibration `V = 0.05`): `A = [(1 + V)/4, (1 - V)/2,
///   (1 + V)/4]` at `[0, D, 2D]`, exact for `zeta = 0` (residual `V` at the design
///   frequency, zero at `r = 1 +- ...` either side); for `zeta > 0` the amplitudes are
///   weighted by `K^i` and renormalised, an approximation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shaper {
    /// Zero vibration.
    Zv,
    /// Zero vibration and derivative.
    Zvd,
    /// Extra insensitive, `V = 5 %`.
    Ei,
}

/// The tolerable residual vibration of the EI shaper.
pub const EI_VIBRATION: f64 = 0.05;

impl Shaper {
    /// The impulses `(t_i, A_i)` for a mode of `omega` rad/s and damping ratio `zeta` in
    /// `[0, 1)` (type docs).
    pub fn impulses(self, omega: f64, zeta: f64) -> Vec<(f64, f64)> {
        let root = (1.0 - zeta * zeta).sqrt();
        let k = (-zeta * std::f64::consts::PI / root).exp();
        let d = std::f64::consts::PI / (omega * root);
        let raw: Vec<f64> = match self {
            Shaper::Zv => vec![1.0, k],
            Shaper::Zvd => vec![1.0, 2.0 * k, k * k],
            Shaper::Ei => vec![
                0.25 * (1.0 + EI_VIBRATION),
                0.5 * (1.0 - EI_VIBRATION) * k,
                0.25 * (1.0 + EI_VIBRATION) * k * k,
            ],
        };
        let sum: f64 = raw.iter().sum();
        raw.iter()
            .enumerate()
            .map(|(i, a)| (i as f64 * d, a / sum))
            .collect()
    }

    /// `input` shaped for the mode (`omega`, `zeta`).
    pub fn shape(self, input: &Input, omega: f64, zeta: f64) -> Input {
        Input::Shaped {
            base: Box::new(input.clone()),
            impulses: self.impulses(omega, zeta),
        }
    }

    /// The transfer function of a shaper's impulse sequence at `s`,
    /// `S(s) = sum_i A_i exp(-s t_i)` (the Laplace transform of the impulses the signal is
    /// convolved with, MODEL.md section 6): a shaped input's response is `S(s)` times the
    /// unshaped one. O(number of impulses).
    pub fn transfer(impulses: &[(f64, f64)], s: num_complex::Complex64) -> num_complex::Complex64 {
        impulses.iter().map(|(t, a)| *a * (-s * *t).exp()).sum()
    }

    /// The residual vibration of an undamped mode of `r` times the design frequency after a
    /// shaped step, relative to the unshaped step: `|sum_i A_i exp(j r omega t_i)|`.
    pub fn sensitivity(self, r: f64) -> f64 {
        let imp = self.impulses(1.0, 0.0);
        let (c, s) = imp.iter().fold((0.0, 0.0), |(c, s), (t, a)| {
            (c + a * (r * t).cos(), s + a * (r * t).sin())
        });
        c.hypot(s)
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

    /// ZV and ZVD cancel the design mode (`V(1) = 0`); undamped ZVD follows the closed form
    /// `cos^2(pi r / 2)` and ZV `|cos(pi r / 2)|`; EI leaves `V = 5 %` at the design frequency.
    #[test]
    fn shaper_sensitivity_closed_forms() {
        for r in [0.5, 0.8, 0.9, 1.0, 1.1, 1.3, 1.7] {
            let c = (std::f64::consts::FRAC_PI_2 * r).cos();
            assert!((Shaper::Zv.sensitivity(r) - c.abs()).abs() < 1e-14);
            assert!((Shaper::Zvd.sensitivity(r) - c * c).abs() < 1e-14);
        }
        assert!((Shaper::Ei.sensitivity(1.0) - EI_VIBRATION).abs() < 1e-14);
        // a damped ZV: sum A_i exp(-zeta omega (t_n - t_i)) exp(j omega_d t_i) = 0
        let (w, z) = (10.0, 0.1);
        let imp = Shaper::Zv.impulses(w, z);
        let wd = w * (1.0 - z * z).sqrt();
        let (c, s) = imp.iter().fold((0.0, 0.0), |(c, s), (t, a)| {
            let e = a * (z * w * t).exp();
            (c + e * (wd * t).cos(), s + e * (wd * t).sin())
        });
        assert!(c.hypot(s) < 1e-14);
        // the shaped input is the sum of the delayed inputs, and keeps the final value
        let step = Input::Step {
            amplitude: 2.0,
            start: 0.0,
        };
        let shaped = Shaper::Zvd.shape(&step, w, z);
        assert!((shaped.value(10.0) - 2.0).abs() < 1e-14);
        assert_eq!(shaped.left_value(0.0), 0.0);
    }
}
