//! `simulation.method = "exact"` for model `eb-fractional`: the response without time stepping,
//! static term + pole residues + branch-cut integral (MODEL.md section 4), evaluated at the
//! output times only.
//!
//! # The transfer functions of the modal coordinates (MODEL.md section 2)
//!
//! With `D_i(s) = s^2 + 2 xi_i omega_i s + omega_i^2`, `beta_i = b_i^2 / J`,
//! `G(s) = sum_i beta_i / D_i(s)`, `K(s) = c + d s^alpha` and `phi = 1 + K G`, the joint torque
//! is `T_j = tau / phi` and each modal coordinate obeys `D_i q_i = (b_i / J) T_j`:
//! ```text
//! Q_i(s) = (b_i / J) / (D_i(s) phi(s)),    T(s) = 1 / phi(s)     (per unit motor torque)
//! ```
//! From rest (Caputo and Riemann-Liouville agree), for a unit step at `t = 0` and `t > 0`:
//! ```text
//! y(t) = Y(0) + sum_k Res_{s_k} e^{st} Y(s)/s + ∫_0^inf f(r) e^{-rt} dr,   f(r) = -(1/pi) Im Y(r e^{-i pi}) / r
//! ```
//! (the Bromwich contour closed around the cut on the negative real axis; derivation in the
//! module docs of the tests' oracle, `tests/common/oracle/branch.rs`). `s_k` are the zeros of
//! `phi` on the principal sheet ([`crate::poles::all_poles`]); the residue of `Y` at a simple
//! zero is `num(s_k) / psi'(s_k)` in the regular form of [`crate::poles::Plant`].
//!
//! Every other input is built from that representation, term by term (the model is linear and
//! time invariant): the hub rate and modal velocities are its time derivative (`s` on the
//! poles, `-r` on the cut); the response to a unit ramp `t H(t)` its time integral
//! (`Y(0) t`, `(e^{s t} - 1)/s`, `(1 - e^{-rt})/r`); the response to `A sin(w t) + B cos(w t)`,
//! `U(s) = (A w + B s)/(s^2 + w^2)`, is `Im[(A + iB) Y(iw) e^{iwt}]` (the steady state, the
//! residues at `+-iw`) `+ sum_k Res_{s_k} Y U e^{st} + ∫ f(r) (-r U(-r)) e^{-rt} dr`. Step,
//! pulse and bang-bang inputs are sums of delayed steps, a table (linear interpolation, held
//! outside) a step at 0 plus delayed ramps, a sine one sine term.
//!
//! # Branch-cut quadrature
//!
//! In the variable `u = ln r` the integrand `r f(r)` is smooth and the kernel `e^{-e^u t}` has the
//! same shape for every `t`, only shifted; so one set of nodes serves every output time and every
//! kernel. Uniform panels of width 1/2 in `u`, 16-point Gauss-Legendre each; a panel is kept when
//! its rule agrees with the rules on its two halves to `1e-16` of the output's scale, else it is
//! split. On a panel the kernel `e^{-rt}` varies by `e^{0.65 r_a t}`; where it matters
//! (`r_a t < 40`) the 16-point rule's error is below `1e-25` of its size (the Taylor bound
//! `lambda^32/32!` with `lambda = 0.33 r_a t`). Below `r_lo` the integral is the leading power law
//! `∫_0^{r_lo} C r^{alpha-1} dr = r_lo f(r_lo) / alpha` (relative error `O(r_lo^alpha + r_lo t)`,
//! `r_lo` chosen so this is below `1e-15` of the scale); above `r_hi` the integrand (`O(r^{alpha-5})`
//! for the coordinates, `O(r^{alpha-3})` for the torque) is below `1e-17` of the scale for two
//! decades. Every response is checked at `t = 0+` against its known value (coordinates 0, joint
//! torque 1): a failed check is an error, not a result.
//!
//! # Accuracy and cost
//!
//! Stated accuracy [`ACCURACY`] = `1e-10` of the peak (poles refined to rounding, the quadrature
//! error above; `tests/physics/exact_method.rs` measures it against the matrix exponential at
//! `alpha = 1` and the trapezoidal stepper's Richardson extrapolation at `alpha < 1`). Setup:
//! the poles ([`crate::poles::all_poles`]) and `O(P n)` quadrature nodes for `P` panels. Per
//! output time: `O(pieces x (poles + nodes) x n)` for `n` modes and an input of `pieces` steps,
//! ramps or sines, independent of `simulation.step` (which only sets the output times).

// Loops over the outputs `o` index several parallel arrays; they read better as index loops.
#![allow(clippy::needless_range_loop)]

mod cut;

use num_complex::Complex64;

use crate::input::Input;
use crate::integrate::{InitialState, Observer, SimulationError, StepOptions, Trajectory};
use crate::model::eb_fractional::EbFractionalModel;
use crate::poles::{self, Plant, PoleError};

/// The stated accuracy of the exact method, relative to the peak of each output.
pub const ACCURACY: f64 = 1e-10;

/// Why the exact method cannot answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactError {
    /// The poles cannot be found or verified.
    #[error("{0}")]
    Poles(#[from] PoleError),
    /// A free joint (`c = 0`) on a pinned hub: the response grows without bound, no static term.
    #[error("joint.stiffness = 0 leaves the rigid rotation free: the response has no final value")]
    FreeRotation,
    /// The input is not one the method represents.
    #[error("input kind \"{0}\" is not piecewise constant, piecewise linear or a sine")]
    Input(&'static str),
    /// The run does not start at rest.
    #[error("the arm does not start at rest ([initial] is not zero)")]
    NotAtRest,
    /// A sine input at an undamped closed-loop frequency (the response grows linearly).
    #[error("the sine input at {0} rad/s drives an undamped closed-loop pole (resonance)")]
    Resonance(f64),
    /// The response failed its own check at `t = 0+`.
    #[error(
        "the response fails its check at t = 0+ by {0:.1e} of its scale (poles or residues \
         inaccurate)"
    )]
    SelfCheck(f64),
    /// The branch cut's low-frequency tail, `O(r^alpha)`, cannot be resolved
    /// ([`cut::Cut::new`]).
    #[error(
        "joint.order = {0} is below the exact method's range: the branch cut's low-frequency \
         tail, of order r^alpha, does not fall below 1e-15 of the response before r = 1e-280 \
         (orders from about 0.05 are covered)"
    )]
    OrderTooSmall(f64),
}

impl ExactError {
    /// The error as the run reports it, with what to change.
    pub fn into_simulation_error(self) -> SimulationError {
        SimulationError::Unsupported {
            method: "exact",
            reason: format!("{self}; use simulation.method = \"trapezoidal\""),
        }
    }
}

/// One closed-loop pole with the residues of the outputs `[q_0 .. q_{n-1}, T_j]`.
#[derive(Clone, Debug)]
struct PoleTerm {
    s: Complex64,
    /// `Res_{s_k} Y_o`.
    residue: Vec<Complex64>,
    /// 2 for a complex pole (its conjugate), 1 for a real one.
    weight: f64,
}

/// The exact response of a model to unit inputs, prepared once: outputs `o = 0..n` are the
/// modal coordinates `q_o`, output `n` the joint torque `T_j`.
#[derive(Clone, Debug)]
pub struct ExactResponse {
    poles: Vec<PoleTerm>,
    /// `Y_o(0)`, the final value of the unit-step response.
    static_term: Vec<f64>,
    /// The constant of [`Self::fractional_forcing`]: nonzero on the rigid modes of a free
    /// spring only ([`Self::for_fractional_forcing`]).
    forcing_static: Vec<f64>,
    cut: Option<cut::Cut>,
    plant: Plant,
    /// `b_i / J`.
    gain: Vec<f64>,
}

/// One term of an input: `amplitude x` a unit step, ramp or sine starting at `start >= 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Piece {
    /// `H(t - start)`.
    Step { start: f64, amplitude: f64 },
    /// `(t - start) H(t - start)`.
    Ramp { start: f64, slope: f64 },
    /// `(A sin(w t') + B cos(w t')) H(t')`, `t' = t - start`.
    Sine { start: f64, w: f64, a: f64, b: f64 },
}

/// The pieces of an input (module docs).
fn pieces(input: &Input) -> Result<Vec<Piece>, ExactError> {
    let step = |start: f64, amplitude: f64| Piece::Step {
        start: start.max(0.0),
        amplitude,
    };
    Ok(match input {
        Input::None => Vec::new(),
        Input::Step { amplitude, start } => vec![step(*start, *amplitude)],
        Input::Pulse {
            amplitude,
            start,
            duration,
        } => vec![step(*start, *amplitude), step(start + duration, -amplitude)],
        Input::BangBang {
            amplitude,
            start,
            duration,
        } => vec![
            step(*start, *amplitude),
            step(start + 0.5 * duration, -2.0 * amplitude),
            step(start + duration, *amplitude),
        ],
        Input::Sine {
            amplitude,
            start,
            frequency,
        } => {
            let w = 2.0 * std::f64::consts::PI * frequency;
            // started before t = 0: a sin(w t - w start) = A sin(w t) + B cos(w t)
            let p = -w * start.min(0.0);
            vec![Piece::Sine {
                start: start.max(0.0),
                w,
                a: amplitude * p.cos(),
                b: amplitude * p.sin(),
            }]
        }
        Input::Table { times, values } => {
            let mut out = vec![step(0.0, input.value(0.0))];
            // slopes of the segments; zero before the first and after the last point
            let k = times.len();
            let slope = |j: usize| (values[j + 1] - values[j]) / (times[j + 1] - times[j]);
            let mut at_zero = 0.0;
            for j in 0..k {
                let change =
                    if j + 1 < k { slope(j) } else { 0.0 } - if j > 0 { slope(j - 1) } else { 0.0 };
                if times[j] <= 0.0 {
                    at_zero += change;
                } else if change != 0.0 {
                    out.push(Piece::Ramp {
                        start: times[j],
                        slope: change,
                    });
                }
            }
            if at_zero != 0.0 {
                out.insert(
                    1,
                    Piece::Ramp {
                        start: 0.0,
                        slope: at_zero,
                    },
                );
            }
            out
        }
        Input::SpinUp { .. } => return Err(ExactError::Input("spin-up")),
        // (validation refuses `exact` with a [control] table, where shapers live)
        Input::Shaped { .. } => return Err(ExactError::Input("shaped")),
    })
}

impl ExactResponse {
    /// Find the poles and residues, the static term, and the branch-cut nodes for output times
    /// up to `t_max` (module docs).
    ///
    /// # Errors
    /// [`ExactError::Poles`] if the poles cannot be found, [`ExactError::FreeRotation`] for
    /// `c = 0` with a rigid mode, [`ExactError::SelfCheck`] if the response at `t = 0+` is off.
    pub fn new(model: &EbFractionalModel, t_max: f64) -> Result<Self, ExactError> {
        Self::reaching(model, t_max, 0.0)
    }

    /// [`Self::new`] with branch-cut nodes up to at least `r_min_hi` (for
    /// [`Self::fractional_forcing`] at times down to `60 / r_min_hi`, where `e^{-rt}` has
    /// fallen below `e^-60`).
    ///
    /// # Errors
    /// As [`Self::new`].
    pub fn reaching(
        model: &EbFractionalModel,
        t_max: f64,
        r_min_hi: f64,
    ) -> Result<Self, ExactError> {
        let plant = Plant::new(model)?;
        let n = plant.modes();
        let gain = gains(model);
        let static_term = static_term(&plant, &gain)?;
        let terms = pole_terms(&plant, &gain)?;
        // scales of the outputs (tolerances): the magnitudes of the step response's terms
        let mut scale: Vec<f64> = static_term.iter().map(|a| a.abs()).collect();
        let mut rate_scale = vec![0.0; n + 1];
        for t in &terms {
            for o in 0..=n {
                scale[o] += t.weight * (t.residue[o] / t.s).norm();
                rate_scale[o] += t.weight * t.residue[o].norm();
            }
        }
        scale[n] = scale[n].max(1.0);
        let cut = match plant.alpha < 1.0 {
            true => Some(
                cut::Cut::new(&plant, &gain, &scale, t_max, r_min_hi, cut::Kernel::Step)
                    .ok_or(ExactError::OrderTooSmall(plant.alpha))?,
            ),
            false => None,
        };
        let response = ExactResponse {
            poles: terms,
            static_term,
            forcing_static: vec![0.0; n + 1],
            cut,
            plant,
            gain,
        };
        // t = 0+: q = 0 (and q' = 0), T_j = 1
        let (v, d) = response.unit(Piece::step_at_zero(), 0.0, None);
        let mut worst: f64 = 0.0;
        for o in 0..=n {
            let want = if o == n { 1.0 } else { 0.0 };
            worst = worst.max((v[o] - want).abs() / scale[o]);
            if o < n && rate_scale[o] > 0.0 {
                worst = worst.max(d[o].abs() / rate_scale[o]);
            }
        }
        if worst > 0.1 * ACCURACY {
            return Err(ExactError::SelfCheck(worst));
        }
        Ok(response)
    }

    /// The response to the Riemann-Liouville term alone ([`Self::fractional_forcing`]), with
    /// branch-cut nodes up to at least `r_min_hi`, for any joint spring: [`Self::reaching`] for
    /// `c != 0` or no rigid mode; for a free spring (`c = 0`) with a rigid mode, where the step
    /// response has no final value but this one does, built here.
    ///
    /// **The free spring's rigid term.** With rigid modes `R` (`D_i = s^2`) and `c = 0`,
    /// `phi = 1 + d s^alpha G = d beta_R s^(alpha-2) (1 + O(s^(2-alpha)))` at `s -> 0`, so the
    /// transform of rigid coordinate `i`, `Y_i(s) s^(alpha-1) = (b_i/J) s^(alpha-1) / (s^2 phi)`,
    /// is `(b_i/J) / (d beta_R s) (1 + O(s^(2-alpha)))`: a simple pole at the branch point with
    /// residue `(b_i/J) / (d beta_R)` (the small circle of the Bromwich contour around the
    /// origin picks it up whole; its next term `s^(1-alpha)` has a jump on the cut, integrable).
    /// Every other output has no pole there (`Y_i s^(alpha-1) = O(s)` for flexible modes and the
    /// torque). So the response is that constant + the residues at the zeros of `phi` + the cut,
    /// whose nodes are chosen on the integrand of this input ([`cut::Kernel::Fractional`]):
    /// the step's, `O(r^-alpha)` at the origin for the rigid mode, is not integrable. For
    /// `b_0 = 1` the constant times the term's amplitude `-d theta(0)` is `-theta(0)`: the arm
    /// returns to `theta = 0`, as `Theta = theta(0) / (s phi) -> 0` requires.
    ///
    /// # Errors
    /// As [`Self::new`] (no step self-check for the free spring: its step response is unbounded;
    /// tests/physics/fidelity_rl.rs checks this response against a Bromwich inversion).
    pub fn for_fractional_forcing(
        model: &EbFractionalModel,
        t_max: f64,
        r_min_hi: f64,
    ) -> Result<Self, ExactError> {
        let plant = Plant::new(model)?;
        let free = plant.c == 0.0 && plant.omega2.contains(&0.0);
        if !free || plant.alpha >= 1.0 || plant.d == 0.0 {
            return Self::reaching(model, t_max, r_min_hi);
        }
        let n = plant.modes();
        let gain = gains(model);
        let beta_r: f64 = (0..n)
            .filter(|&i| plant.omega2[i] == 0.0)
            .map(|i| plant.beta[i])
            .sum();
        if beta_r == 0.0 {
            return Err(ExactError::FreeRotation);
        }
        let mut forcing_static = vec![0.0; n + 1];
        for i in 0..n {
            if plant.omega2[i] == 0.0 {
                forcing_static[i] = gain[i] / (plant.d * beta_r);
            }
        }
        let terms = pole_terms(&plant, &gain)?;
        // scales: the magnitudes of this response's terms (`Res s^(alpha-1)` at the poles)
        let mut scale: Vec<f64> = forcing_static.iter().map(|a| a.abs()).collect();
        for t in &terms {
            let u = t.s.powf(plant.alpha - 1.0);
            for o in 0..=n {
                scale[o] += t.weight * (t.residue[o] * u).norm();
            }
        }
        let cut = cut::Cut::new(
            &plant,
            &gain,
            &scale,
            t_max,
            r_min_hi,
            cut::Kernel::Fractional,
        )
        .ok_or(ExactError::OrderTooSmall(plant.alpha))?;
        Ok(ExactResponse {
            poles: terms,
            static_term: vec![0.0; n + 1],
            forcing_static,
            cut: Some(cut),
            plant,
            gain,
        })
    }

    /// The closed-loop poles used (upper half plane and real axis).
    pub fn poles(&self) -> Vec<Complex64> {
        self.poles.iter().map(|p| p.s).collect()
    }

    /// Number of branch-cut nodes (zero for `alpha = 1`).
    pub fn cut_nodes(&self) -> usize {
        self.cut.as_ref().map_or(0, cut::Cut::len)
    }

    /// Estimated absolute error of the branch-cut quadrature of each output (zero for
    /// `alpha = 1`).
    pub fn cut_error(&self) -> Vec<f64> {
        self.cut
            .as_ref()
            .map_or(vec![0.0; self.static_term.len()], |c| c.error.clone())
    }

    /// The response of the modal coordinates (values and rates) and of the joint torque less
    /// its direct feedthrough to the input `t^-alpha / Gamma(1 - alpha)` (transform
    /// `s^(alpha - 1)`), from rest, at `t > 0`: `sum_k Res Y s_k^(alpha-1) e^{s_k t}` + the branch
    /// cut of `Y(-r) (-r)^(alpha - 1)` (no static term: `Y(0) s^(alpha-1)` has no pole). The
    /// Riemann-Liouville derivative from `theta(0)` adds `-d theta(0)` times this input to the
    /// Caputo problem. For a free spring the rigid modes add a constant
    /// ([`Self::for_fractional_forcing`]) (module docs of [`crate::integrate::eb_fractional`]).
    pub fn fractional_forcing(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let m = self.static_term.len();
        let (mut v, mut d) = (self.forcing_static.clone(), vec![0.0; m]);
        let alpha = self.plant.alpha;
        for p in &self.poles {
            let e = (p.s * t).exp() * p.s.powf(alpha - 1.0);
            for o in 0..m {
                let r = p.residue[o] * e;
                v[o] += p.weight * r.re;
                d[o] += p.weight * (r * p.s).re;
            }
        }
        if let Some(c) = &self.cut {
            c.add_fractional(alpha, t, &mut v, &mut d);
        }
        (v, d)
    }

    /// `Y_o(iw)` of every output.
    fn frequency_response(&self, w: f64) -> Result<Vec<Complex64>, ExactError> {
        let p = &self.plant;
        let n = p.modes();
        let s = Complex64::new(0.0, w);
        let k = p.c + p.d * s.powf(p.alpha);
        let den: Vec<Complex64> = (0..n).map(|i| p.den(i, s)).collect();
        // E_i = D_i phi = D_i + K (beta_i + D_i G_(i)), regular where D_i vanishes
        let mut out = Vec::with_capacity(n + 1);
        let mut phi = None;
        for i in 0..n {
            let mut rest = Complex64::default();
            for (j, dj) in den.iter().enumerate() {
                if j != i {
                    rest += p.beta[j] / dj;
                }
            }
            let e = den[i] + k * (p.beta[i] + den[i] * rest);
            if e.norm() == 0.0 || !e.is_finite() {
                return Err(ExactError::Resonance(w));
            }
            out.push(self.gain[i] / e);
            if den[i].norm() > 0.0 && phi.is_none() {
                phi = Some(e / den[i]);
            }
        }
        let phi = phi.ok_or(ExactError::Resonance(w))?;
        out.push(1.0 / phi);
        Ok(out)
    }

    /// Values and time derivatives of every output `t` after the start of a unit `piece`
    /// (`t >= 0`). `steady` is `Y(iw)` for a sine piece.
    fn unit(&self, piece: Piece, t: f64, steady: Option<&[Complex64]>) -> (Vec<f64>, Vec<f64>) {
        let m = self.static_term.len();
        let (mut v, mut d) = (vec![0.0; m], vec![0.0; m]);
        match piece {
            Piece::Step { .. } => {
                v.copy_from_slice(&self.static_term);
                for p in &self.poles {
                    let e = (p.s * t).exp();
                    for o in 0..m {
                        let r = p.residue[o] * e;
                        v[o] += p.weight * (r / p.s).re;
                        d[o] += p.weight * r.re;
                    }
                }
            }
            Piece::Ramp { .. } => {
                for o in 0..m {
                    v[o] = self.static_term[o] * t;
                    d[o] = self.static_term[o];
                }
                for p in &self.poles {
                    let e = (p.s * t).exp();
                    for o in 0..m {
                        let c = p.residue[o] / p.s;
                        v[o] += p.weight * (c * (e - 1.0) / p.s).re;
                        d[o] += p.weight * (c * e).re;
                    }
                }
            }
            Piece::Sine { w, a, b, .. } => {
                let u = |s: Complex64| (a * w + b * s) / (s * s + w * w);
                let rot = Complex64::new(a, b) * Complex64::from_polar(1.0, w * t);
                if let Some(y) = steady {
                    for o in 0..m {
                        let z = rot * y[o];
                        v[o] += z.im;
                        d[o] += (Complex64::new(0.0, w) * z).im;
                    }
                }
                for p in &self.poles {
                    let e = (p.s * t).exp() * u(p.s);
                    for o in 0..m {
                        let r = p.residue[o] * e;
                        v[o] += p.weight * r.re;
                        d[o] += p.weight * (r * p.s).re;
                    }
                }
            }
        }
        if let Some(c) = &self.cut {
            c.add(piece, t, &mut v, &mut d);
        }
        (v, d)
    }
}

impl Piece {
    fn step_at_zero() -> Piece {
        Piece::Step {
            start: 0.0,
            amplitude: 1.0,
        }
    }

    fn start(self) -> f64 {
        match self {
            Piece::Step { start, .. } | Piece::Ramp { start, .. } | Piece::Sine { start, .. } => {
                start
            }
        }
    }

    fn amplitude(self) -> f64 {
        match self {
            Piece::Step { amplitude, .. } => amplitude,
            Piece::Ramp { slope, .. } => slope,
            Piece::Sine { .. } => 1.0,
        }
    }
}

/// `b_i / J`.
fn gains(model: &EbFractionalModel) -> Vec<f64> {
    model
        .root_slope
        .iter()
        .map(|b| b / model.modal_mass)
        .collect()
}

/// The closed-loop poles (upper half plane and real axis) with the residues of every output
/// (module docs).
fn pole_terms(plant: &Plant, gain: &[f64]) -> Result<Vec<PoleTerm>, ExactError> {
    let n = plant.modes();
    let mut terms = Vec::new();
    for root in poles::all_poles(plant)? {
        let real = poles::is_real(plant, &root);
        if !real && root.z.im < 0.0 {
            continue;
        }
        let j = plant.nearest_mode(root.s);
        let e = if plant.alpha == 1.0 {
            plant.eval(root.s, root.s, Complex64::new(1.0, 0.0), j)
        } else {
            plant.eval_z(root.z, j).1
        };
        let s = root.s;
        // Res Q_i = (b_i/J) (D_j / D_i) / psi_j'  (form psi_j), (b_i/J) / (D_i phi') (form phi)
        let dj = j.map_or(Complex64::new(1.0, 0.0), |j| plant.den(j, s));
        let mut residue: Vec<Complex64> = (0..n)
            .map(|i| {
                if Some(i) == j {
                    gain[i] / e.dpsi_ds
                } else {
                    gain[i] * dj / (plant.den(i, s) * e.dpsi_ds)
                }
            })
            .collect();
        residue.push(dj / e.dpsi_ds);
        let (s, weight) = if real {
            residue.iter_mut().for_each(|r| r.im = 0.0);
            (Complex64::new(s.re, 0.0), 1.0)
        } else {
            (s, 2.0)
        };
        terms.push(PoleTerm { s, residue, weight });
    }
    Ok(terms)
}

/// `Y_o(0)` for a unit step: with rigid modes `R` (`omega_i = 0`), `q_i -> (b_i/J) / (c beta_R)`
/// on `R` and 0 elsewhere, `T_j -> 0` (the spring holds the torque); without, `q_i -> (b_i/J) /
/// (omega_i^2 phi(0))`, `T_j -> 1/phi(0)`, `phi(0) = 1 + c sum beta_i / omega_i^2`.
fn static_term(plant: &Plant, gain: &[f64]) -> Result<Vec<f64>, ExactError> {
    let n = plant.modes();
    let beta_r: f64 = (0..n)
        .filter(|&i| plant.omega2[i] == 0.0)
        .map(|i| plant.beta[i])
        .sum();
    let rigid = plant.omega2.contains(&0.0);
    let mut out = vec![0.0; n + 1];
    if rigid {
        if plant.c == 0.0 || beta_r == 0.0 {
            return Err(ExactError::FreeRotation);
        }
        for i in 0..n {
            if plant.omega2[i] == 0.0 {
                out[i] = gain[i] / (plant.c * beta_r);
            }
        }
    } else {
        let g0: f64 = (0..n).map(|i| plant.beta[i] / plant.omega2[i]).sum();
        let phi0 = 1.0 + plant.c * g0;
        if phi0 == 0.0 {
            return Err(PoleError::PoleAtOrigin.into());
        }
        for i in 0..n {
            out[i] = gain[i] / (plant.omega2[i] * phi0);
        }
        out[n] = 1.0 / phi0;
    }
    Ok(out)
}

/// Simulate with the exact method: the state and joint torque at the kept output times
/// `t = n h` (`n` a multiple of `opts.every`, and the last step) of a run from rest.
///
/// Cost: `O(K x pieces x (poles + nodes) x n)` for `K = N / every + 1` kept samples (module
/// docs); no loop over the `N` time steps. Memory `O(K n)` kept in the trajectory, or `O(n)`
/// where a streaming sink is installed ([`crate::integrate::with_sink`]: each sample is handed
/// to it as it is evaluated, [`crate::integrate::sink_sample`], and the trajectory holds only
/// `steps`).
///
/// # Errors
/// [`SimulationError::Unsupported`] naming `exact` with the [`ExactError`] and the advice to use
/// `trapezoidal`.
pub fn simulate(
    model: &EbFractionalModel,
    input: &Input,
    initial: &InitialState,
    opts: &StepOptions,
    observer: &mut dyn Observer,
) -> Result<Trajectory, SimulationError> {
    run(model, input, initial, opts, observer).map_err(ExactError::into_simulation_error)
}

fn run(
    model: &EbFractionalModel,
    input: &Input,
    initial: &InitialState,
    opts: &StepOptions,
    observer: &mut dyn Observer,
) -> Result<Trajectory, ExactError> {
    if initial.q.iter().chain(&initial.dq).any(|x| *x != 0.0) {
        return Err(ExactError::NotAtRest);
    }
    let pieces = pieces(input)?;
    let steps = opts.steps();
    let h = opts.step;
    let response = ExactResponse::new(model, steps as f64 * h)?;
    let steady: Vec<Option<Vec<Complex64>>> = pieces
        .iter()
        .map(|p| match p {
            Piece::Sine { w, .. } => response.frequency_response(*w).map(Some),
            _ => Ok(None),
        })
        .collect::<Result<_, _>>()?;
    if let Some(w) = pieces.iter().find_map(|p| match p {
        Piece::Sine { w, .. } => Some(*w),
        _ => None,
    }) {
        if response
            .poles
            .iter()
            .any(|p| (p.s - Complex64::new(0.0, w)).norm() <= 1e-12 * w.max(1.0))
        {
            return Err(ExactError::Resonance(w));
        }
    }
    let n = model.mode_count();
    // the kept steps in order: every `every`-th and the last (`kept_count` of them), never
    // collected (memory independent of their number)
    let every = opts.every.max(1);
    let kept_count = steps / every + 1 + usize::from(!steps.is_multiple_of(every));
    let kept = (0..=steps).filter(|k| k % every == 0 || *k == steps);
    // a streaming sink takes each sample as it is evaluated ([`crate::integrate::with_sink`]):
    // the trajectory then holds only `steps`
    let memory = crate::integrate::keeps_in_memory();
    let room = if memory { kept_count } else { 0 };
    observer.observe_init(kept_count);
    let mut traj = Trajectory {
        time: Vec::with_capacity(room),
        q: Vec::with_capacity(room),
        dq: Vec::with_capacity(room),
        input: Vec::with_capacity(room),
        joint_torque: Vec::with_capacity(room),
        steps,
    };
    let (mut q, mut dq) = (vec![0.0; n], vec![0.0; n]);
    for (count, k) in kept.enumerate() {
        let t = k as f64 * h;
        q.fill(0.0);
        dq.fill(0.0);
        let mut torque = 0.0;
        for (piece, y) in pieces.iter().zip(&steady) {
            let tau = t - piece.start();
            if tau < 0.0 {
                continue;
            }
            let a = piece.amplitude();
            let (v, d) = response.unit(*piece, tau, y.as_deref());
            for i in 0..n {
                q[i] += a * v[i];
                dq[i] += a * d[i];
            }
            torque += a * v[n];
        }
        if !(q.iter().chain(&dq).all(|x| x.is_finite()) && torque.is_finite()) {
            observer.observe_final();
            return Err(ExactError::SelfCheck(f64::INFINITY));
        }
        let u = input.value(t);
        if memory {
            traj.time.push(t);
            traj.q.push(q.clone());
            traj.dq.push(dq.clone());
            traj.input.push(u);
            traj.joint_torque.push(torque);
        } else {
            crate::integrate::sink_sample(&crate::integrate::Sample {
                step: k,
                time: t,
                q: &q,
                dq: &dq,
                input: u,
                joint_torque: torque,
                outputs: None,
            });
        }
        if count % 64 == 63 {
            observer.observe_step(k);
        }
    }
    observer.observe_final();
    Ok(traj)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_is_a_step_and_ramps() {
        let u = Input::Table {
            times: vec![-1.0, 1.0, 3.0],
            values: vec![0.0, 2.0, 0.0],
        };
        let p = pieces(&u).unwrap();
        // u(0) = 1, slope 1 from 0, slope -1 from 1 (change -2), 0 from 3 (change +1)
        assert_eq!(
            p,
            vec![
                Piece::Step {
                    start: 0.0,
                    amplitude: 1.0
                },
                Piece::Ramp {
                    start: 0.0,
                    slope: 1.0
                },
                Piece::Ramp {
                    start: 1.0,
                    slope: -2.0
                },
                Piece::Ramp {
                    start: 3.0,
                    slope: 1.0
                },
            ]
        );
        // the pieces reproduce the interpolation
        for t in [0.0, 0.5, 1.0, 2.2, 3.0, 4.0] {
            let sum: f64 = p
                .iter()
                .map(|q| match *q {
                    Piece::Step { start, amplitude } if t >= start => amplitude,
                    Piece::Ramp { start, slope } if t >= start => slope * (t - start),
                    _ => 0.0,
                })
                .sum();
            assert!((sum - u.value(t)).abs() < 1e-15, "t = {t}");
        }
    }
}
