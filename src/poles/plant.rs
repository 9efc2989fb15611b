//! The closed-loop transfer functions of model `eb-fractional` (MODEL.md section 2) written so
//! that they can be evaluated, with their derivative, at and near the poles without overflow.
//!
//! With `beta_i = b_i^2 / J`, `gamma_i = b_i Phi_i(L) / J`, `D_i(s) = s^2 + 2 xi_i omega_i s + omega_i^2`
//! and `K(s) = c + d s^alpha`:
//! ```text
//! G(s)     = sum_i beta_i / D_i(s)          (torque -> hub angle, open loop)
//! G_tip(s) = sum_i gamma_i / D_i(s)         (torque -> tip position, open loop)
//! phi(s)   = 1 + K(s) G(s)                  (characteristic function)
//! Y_theta = G / phi,  Y_tip = G_tip / phi,  Y_torque = 1 / phi   (motor torque -> output)
//! ```
//! Near a zero of one `D_j` the form `phi` is singular; multiplying numerator and denominator by
//! `D_j` gives the equivalent, regular form
//! `psi_j = D_j + K (beta_j + D_j G_(j))`, numerators `beta_j + D_j G_(j)`,
//! `gamma_j + D_j G_tip,(j)` and `D_j`, where `G_(j)` omits mode `j`. Both forms have the same zeros
//! away from the open-loop poles, and the residues `num / psi'` are the same.
//!
//! The same form carries model `timoshenko-kv` ([`Plant::timoshenko`], `super::timoshenko`): its
//! damping matrix is dense, so `G(s) = b^T Z_0(s)^-1 b` (`Z_0 = J s^2 I + s H + J W2`) has first
//! order residues `r_k / (s - lambda_k)` at the eigenvalues of the quadratic pencil; a
//! conjugate (or real) pair of them is one term `(beta_i + eta_i s) / D_i(s)` with the rate
//! coefficient `eta_i = r_k + r_l` (`beta_rate`, `gamma_rate`; zero for eb-fractional, whose
//! numerators are constant). An overdamped pair (`D_i` with two real negative roots, Kelvin-Voigt
//! damping of the high modes) has its open-loop poles on the branch cut
//! ([`Plant::on_cut`]); the argument principle then takes `D_i phi` as one factor.

use num_complex::Complex64;

use crate::model::eb_fractional::EbFractionalModel;

use super::PoleError;

/// The closed-loop plant in the form used by the pole finder (and the exact step response of
/// the tests).
#[derive(Clone, Debug)]
pub struct Plant {
    /// `beta_i = b_i^2 / J` (`b_i = Phi_i'(0)`, `J` the modal mass).
    pub beta: Vec<f64>,
    /// `gamma_i = b_i Phi_i(L) / J`.
    pub gamma: Vec<f64>,
    /// `2 xi_i omega_i`, 1/s.
    pub two_xi_omega: Vec<f64>,
    /// `omega_i^2`, 1/s^2.
    pub omega2: Vec<f64>,
    /// Joint stiffness `c`, N m/rad.
    pub c: f64,
    /// Joint damping `d`, N m s^alpha/rad.
    pub d: f64,
    /// Joint order `alpha` in `(0, 1]`.
    pub alpha: f64,
    /// `eta_i`, the coefficient of `s` in the numerator of `G`'s term `i`,
    /// `(beta_i + eta_i s) / D_i(s)`; empty (all zero) for eb-fractional.
    pub beta_rate: Vec<f64>,
    /// The coefficient of `s` in the numerator of `G_tip`'s term `i`; empty (all zero) for
    /// eb-fractional.
    pub gamma_rate: Vec<f64>,
    /// A controller's gains around the joint ([`LoopGains`]); zero (the default) for the arm
    /// with its joint alone, whose evaluation is then the one above, bit for bit.
    pub feedback: LoopGains,
}

/// A continuous, unsaturated controller closing the loop around the joint, in the terms of the
/// characteristic function (MODEL.md section 6). The law
/// `u = -K_q . q - K_v . q' + k_i (r - theta) / s + k_r r`, a viscous hub term `b_e theta'`
/// (a motor's back-EMF) and the joint `c + d s^alpha` act on the modes through the one hub
/// torque, `J D_i(s) q_i = b_i tau`; eliminating `tau` gives the scalar (rank-one)
/// `det(I + K(s) P(s))` of the loop,
/// ```text
/// phi(s) = 1 + K_L(s) G(s) + H(s),   K_L(s) = c + d s^alpha + e s + k_i / s,
/// H(s)   = sum_i (a_i + g_i s) / D_i(s),   a_i = b_i K_q,i / J,   g_i = b_i K_v,i / J
/// ```
/// (`e = b_e`). A PD/PID on the hub angle alone has `K_q = k_p b`, `K_v = k_d b`, so
/// `H = (k_p + k_d s) G`: the scalar change `c -> c + k_p + k_d s + k_i / s` of the hub impedance;
/// tip, strain and state gains are the non-collocated `H`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoopGains {
    /// `e`, N m s/rad: viscous hub damping added to the joint's impedance (back-EMF).
    pub rate: f64,
    /// `k_i`, N m/(rad s): the integral gain on the hub-angle error.
    pub integral: f64,
    /// `a_i = b_i K_q,i / J`, 1/s^2 (empty: none).
    pub stiffness: Vec<f64>,
    /// `g_i = b_i K_v,i / J`, 1/s (empty: none).
    pub damping: Vec<f64>,
}

impl LoopGains {
    /// Whether every gain is zero (the arm with its joint alone).
    pub fn is_zero(&self) -> bool {
        self.rate == 0.0
            && self.integral == 0.0
            && self.stiffness.iter().all(|a| *a == 0.0)
            && self.damping.iter().all(|g| *g == 0.0)
    }

    /// `a_i`, 0 where not given.
    pub fn a(&self, i: usize) -> f64 {
        self.stiffness.get(i).copied().unwrap_or(0.0)
    }

    /// `g_i`, 0 where not given.
    pub fn g(&self, i: usize) -> f64 {
        self.damping.get(i).copied().unwrap_or(0.0)
    }
}

/// Values of the characteristic function and of the numerators at one point.
#[derive(Clone, Copy, Debug)]
pub struct Eval {
    /// `psi` (either `phi` or `psi_j`).
    pub psi: Complex64,
    /// `d psi / ds`.
    pub dpsi_ds: Complex64,
    /// Numerators of `[Y_theta, Y_tip, Y_torque]` in the same form.
    pub num: [Complex64; 3],
    /// Sum of the magnitudes of the terms of `psi`: the scale of its rounding error.
    pub scale: f64,
    /// `d psi / dt` for the homotopy `K -> t K` ([`Plant::eval_gain`]): `K G` (form `phi`) or
    /// `K (beta_j + D_j G_(j))` (form `psi_j`), `K` unscaled.
    pub dpsi_dt: Complex64,
}

impl Plant {
    /// The plant of a model, its data checked: at least one mode, consistent lengths, `J > 0`,
    /// `0 < alpha <= 1`, finite joint constants, `omega_i >= 0` and `0 <= xi_i < 1`.
    pub fn new(model: &EbFractionalModel) -> Result<Self, PoleError> {
        let n = model.mode_count();
        if n == 0 {
            return Err(PoleError::InvalidModel("the model has no modes".into()));
        }
        if model.damping_ratio.len() != n
            || model.root_slope.len() != n
            || model.tip_displacement.len() != n
        {
            return Err(PoleError::InvalidModel(
                "omega, damping_ratio, root_slope and tip_displacement differ in length".into(),
            ));
        }
        check_joint(model.joint, model.modal_mass)?;
        let jm = model.modal_mass;
        let alpha = model.joint.order;
        let (c, d) = (model.joint.stiffness, model.joint.damping);
        for i in 0..n {
            let (w, xi) = (model.omega[i], model.damping_ratio[i]);
            if !(w.is_finite() && w >= 0.0 && xi.is_finite() && (0.0..1.0).contains(&xi)) {
                return Err(PoleError::InvalidModel(format!(
                    "mode {i}: omega = {w} must be >= 0 and damping ratio {xi} in [0, 1)"
                )));
            }
            if !(model.root_slope[i].is_finite() && model.tip_displacement[i].is_finite()) {
                return Err(PoleError::InvalidModel(format!(
                    "mode {i}: root slope and tip displacement must be finite"
                )));
            }
        }
        Ok(Plant {
            beta: model.root_slope.iter().map(|b| b * b / jm).collect(),
            gamma: model
                .root_slope
                .iter()
                .zip(&model.tip_displacement)
                .map(|(b, p)| b * p / jm)
                .collect(),
            two_xi_omega: model
                .omega
                .iter()
                .zip(&model.damping_ratio)
                .map(|(w, xi)| 2.0 * xi * w)
                .collect(),
            omega2: model.omega.iter().map(|w| w * w).collect(),
            c,
            d,
            alpha,
            beta_rate: Vec::new(),
            gamma_rate: Vec::new(),
            feedback: LoopGains::default(),
        })
    }

    /// The plant closed by a controller's `gains` ([`LoopGains`]) with finite gains of one
    /// per term (or none), and an integral gain only with a rigid mode (the integrator's pole
    /// then leaves the origin with the rigid pair's). The terms may carry rates
    /// ([`Self::beta_rate`]) and lie on the cut ([`Self::on_cut`]): the timoshenko-kv loop
    /// (`super::timoshenko::timoshenko_loop_plant`), whose `a_i + g_i s` are the residues of
    /// `(K_q + s K_v)^T Z_0^-1 b` paired like those of `G`.
    ///
    /// # Errors
    /// [`PoleError::InvalidModel`] naming what does not fit.
    pub fn with_loop(mut self, gains: LoopGains) -> Result<Self, PoleError> {
        let n = self.modes();
        if !(gains.stiffness.is_empty() || gains.stiffness.len() == n)
            || !(gains.damping.is_empty() || gains.damping.len() == n)
        {
            return Err(PoleError::InvalidModel(format!(
                "the loop has {} stiffness and {} damping gains for {n} modes",
                gains.stiffness.len(),
                gains.damping.len()
            )));
        }
        let finite = gains.rate.is_finite()
            && gains.integral.is_finite()
            && gains
                .stiffness
                .iter()
                .chain(&gains.damping)
                .all(|x| x.is_finite());
        if !finite {
            return Err(PoleError::InvalidModel(
                "the loop gains must be finite".into(),
            ));
        }
        if gains.integral != 0.0 && !self.omega2.contains(&0.0) {
            return Err(PoleError::InvalidModel(
                "an integral gain needs the rigid mode (omega = 0) of a pinned arm".into(),
            ));
        }
        self.feedback = gains;
        Ok(self)
    }

    /// Whether a controller closes the loop ([`Self::feedback`] not zero).
    pub fn has_loop(&self) -> bool {
        !self.feedback.is_zero()
    }

    /// `K_L(s) = c + d s^alpha + e s + k_i / s`, its derivative and the sum of the magnitudes
    /// of its terms (its rounding scale), with `sa = s^alpha`, `dsa = d s^alpha / ds`.
    fn loop_impedance(
        &self,
        s: Complex64,
        sa: Complex64,
        dsa: Complex64,
    ) -> (Complex64, Complex64, f64) {
        let f = &self.feedback;
        let inv_s = 1.0 / s;
        let k = self.c + self.d * sa + f.rate * s + f.integral * inv_s;
        let dk = self.d * dsa + f.rate - f.integral * inv_s * inv_s;
        let terms = self.c.abs()
            + self.d.abs() * sa.norm()
            + f.rate.abs() * s.norm()
            + f.integral.abs() * inv_s.norm();
        (k, dk, terms)
    }

    /// [`Self::eval_gain`] of a closed loop ([`Self::has_loop`]): `phi_t = 1 + g(t) (K_L G + H)`
    /// ([`LoopGains`]) or its regular form near mode `j`,
    /// `psi_j = D_j + g(t) (K_L (beta_j + D_j G_(j)) + a_j + g_j s + D_j H_(j))`, along the
    /// complex gain path `g(t)` of [`loop_gain_path`] (`dpsi_dt` is `g'(t)` times the bracket). The numerators
    /// are those of the open loop ([`Eval::num`]; the pole finder does not use them).
    fn eval_loop(
        &self,
        s: Complex64,
        sa: Complex64,
        dsa: Complex64,
        j: Option<usize>,
        t: f64,
    ) -> Eval {
        let (k1, dk1, kt) = self.loop_impedance(s, sa, dsa);
        let fb = &self.feedback;
        let zero = Complex64::default();
        let (mut g, mut gt, mut dg, mut h, mut dh) = (zero, zero, zero, zero, zero);
        let (mut spread, mut spread_h) = (0.0, 0.0);
        for i in 0..self.modes() {
            if Some(i) == j {
                continue;
            }
            let di = self.den(i, s);
            let ddi = 2.0 * s + self.two_xi_omega[i];
            let inv = 1.0 / di;
            let q = ddi * inv * inv;
            let (a, gi) = (fb.a(i), fb.g(i));
            let m = a + gi * s;
            let w = self.den_terms(i, s) * inv.norm_sqr();
            let (eta, tip_eta) = (self.rate(i), self.tip_rate(i));
            if eta == 0.0 && tip_eta == 0.0 {
                g += self.beta[i] * inv;
                gt += self.gamma[i] * inv;
                dg -= self.beta[i] * q;
                spread += self.beta[i].abs() * w;
            } else {
                // (beta + eta s) / D (timoshenko-kv): derivative eta / D - (beta + eta s) D' / D^2
                let (n, nt) = (self.beta[i] + eta * s, self.gamma[i] + tip_eta * s);
                g += n * inv;
                gt += nt * inv;
                dg += eta * inv - n * q;
                spread += (self.beta[i].abs() + eta.abs() * s.norm()) * w;
            }
            h += m * inv;
            dh += gi * inv - m * q;
            spread_h += (a.abs() + gi.abs() * s.norm()) * w;
        }
        let (gt_, dg_dt) = loop_gain_path(t);
        let ta = gt_.norm();
        match j {
            None => Eval {
                psi: 1.0 + gt_ * (k1 * g + h),
                dpsi_ds: gt_ * (dk1 * g + k1 * dg + dh),
                num: [g, gt, Complex64::new(1.0, 0.0)],
                scale: 1.0 + ta * (kt * g.norm() + kt * spread + h.norm() + spread_h),
                dpsi_dt: dg_dt * (k1 * g + h),
            },
            Some(j) => {
                let (a, gj) = (fb.a(j), fb.g(j));
                let (dj, ddj, n, dn, nt) = self.deflated(j, s, g, dg, gt);
                let m = a + gj * s + dj * h;
                let dm = gj + ddj * h + dj * dh;
                Eval {
                    psi: dj + gt_ * (k1 * n + m),
                    dpsi_ds: ddj + gt_ * (dk1 * n + k1 * dn + dm),
                    num: [n, nt, dj],
                    scale: self.den_terms(j, s) * (1.0 + ta * (kt * g.norm() + h.norm()))
                        + ta * (kt * n.norm() + m.norm())
                        + ta * dj.norm() * (kt * spread + spread_h)
                        + ta * (a.abs() + gj.abs() * s.norm()),
                    dpsi_dt: dg_dt * (k1 * n + m),
                }
            }
        }
    }

    /// The monomials `(p, a_p)` of the rigid terms' numerator (modes with `omega = 0`,
    /// `D = s^2`) of a closed loop, `sum_rigid (K_L beta_0 + a_0 + g_0 s) = sum_p a_p s^p`:
    /// `p = -1` (`k_i beta_0`), `0` (`c beta_0 + a_0`), `alpha` (`d beta_0`), `1`
    /// (`e beta_0 + g_0`); zero coefficients left out. The small-`|s|` behaviour of
    /// `s^2 phi` (pole starts and the argument principle's inner radius).
    pub(super) fn rigid_monomials(&self) -> Vec<(f64, f64)> {
        let fb = &self.feedback;
        let (mut m1, mut m0, mut ma, mut me) = (0.0, 0.0, 0.0, 0.0);
        for i in (0..self.modes()).filter(|&i| self.omega2[i] == 0.0) {
            let b = self.beta[i];
            m1 += fb.integral * b;
            m0 += self.c * b + fb.a(i);
            ma += self.d * b;
            me += fb.rate * b + fb.g(i);
        }
        [(-1.0, m1), (0.0, m0), (self.alpha, ma), (1.0, me)]
            .into_iter()
            .filter(|(_, a)| *a != 0.0)
            .collect()
    }

    /// The monomials `(p, a_p)` of the drag term `i`'s numerator ([`Self::is_drag`], air
    /// damping; `D = s (s + p)`) in a closed loop, `K_L (beta + eta s) + a + g s = sum_p a_p s^p`
    /// with `K_L = c + d s^alpha + e s + k_i / s`: `p = -1` (`k_i beta`), `0`
    /// (`c beta + a + k_i eta`), `alpha` (`d beta`), `1` (`e beta + g + c eta`), `1 + alpha`
    /// (`d eta`), `2` (`e eta`); zero coefficients left out. With `s (s + p)` itself, the
    /// small-`|s|` behaviour of `s (s + p) phi` (the loop's drag starts and inner radius,
    /// `super::roots`), as [`Self::rigid_monomials`] is for `D = s^2`.
    pub(super) fn drag_monomials(&self, i: usize) -> Vec<(f64, f64)> {
        let fb = &self.feedback;
        let (b, eta) = (self.beta[i], self.rate(i));
        let (a, g) = (fb.a(i), fb.g(i));
        [
            (-1.0, fb.integral * b),
            (0.0, self.c * b + a + fb.integral * eta),
            (self.alpha, self.d * b),
            (1.0, fb.rate * b + g + self.c * eta),
            (1.0 + self.alpha, self.d * eta),
            (2.0, fb.rate * eta),
        ]
        .into_iter()
        .filter(|(_, a)| *a != 0.0)
        .collect()
    }

    /// `eta_i` ([`Self::beta_rate`]), 0 where not given.
    pub fn rate(&self, i: usize) -> f64 {
        self.beta_rate.get(i).copied().unwrap_or(0.0)
    }

    /// The tip rate coefficient of term `i` ([`Self::gamma_rate`]), 0 where not given.
    pub fn tip_rate(&self, i: usize) -> f64 {
        self.gamma_rate.get(i).copied().unwrap_or(0.0)
    }

    /// Whether the open-loop poles of term `i` lie on the branch cut: `D_i` has real negative
    /// roots, `(2 xi omega)^2 >= 4 omega^2 > 0` (an overdamped pair). Never for eb-fractional
    /// (`xi < 1`) nor for a rigid term `D = s^2` (its double root is the branch point).
    pub fn on_cut(&self, i: usize) -> bool {
        let (p, q) = (self.two_xi_omega[i], self.omega2[i]);
        q > 0.0 && p * p >= 4.0 * q
    }

    /// Whether term `i` is the drag term of an arm with air damping (timoshenko-kv,
    /// `super::timoshenko`): `D_i = s (s + p)`, `omega_i = 0` with `p = 2 xi omega > 0`, the
    /// rigid rotation's pole at the branch point and the drag pole `-p` on the cut.
    pub fn is_drag(&self, i: usize) -> bool {
        self.omega2[i] == 0.0 && self.two_xi_omega[i] > 0.0
    }

    /// Whether the homotopy of [`Self::eval_gain`] follows the complex gain path
    /// `loop_gain_path` rather than the real `t`: with a drag term ([`Self::is_drag`]). Along a
    /// real gain the drag pole `-p` and the rigid rotation's pole meet on the cut
    /// (`s^2 + p s + t beta_0 c` has a double root at `t = p^2 / (4 beta_0 c)`; measured: the
    /// path from `-p` was lost at `air_damping = 1e-4`); off the real axis a double root needs
    /// two real conditions and is almost surely never met. Both halves of the strip are then
    /// tracked ([`super::all_poles`]). O(N).
    pub fn complex_path(&self) -> bool {
        !self.has_loop() && (0..self.modes()).any(|i| self.is_drag(i))
    }

    /// The roots of `D_i` on the branch cut: the two of an overdamped pair ([`Self::on_cut`],
    /// as [`Self::open_loop_roots`]), the drag pole `-p` of [`Self::is_drag`], else none.
    pub fn cut_roots(&self, i: usize) -> Vec<Complex64> {
        if self.on_cut(i) {
            self.open_loop_roots(i)
        } else if self.is_drag(i) {
            vec![Complex64::new(-self.two_xi_omega[i], 0.0)]
        } else {
            Vec::new()
        }
    }

    /// The roots of `D_i` with `Im >= 0`: one (complex, or the double root of `s^2`) or two
    /// (real, [`Self::on_cut`]).
    pub fn open_loop_roots(&self, i: usize) -> Vec<Complex64> {
        let (p, q) = (self.two_xi_omega[i], self.omega2[i]);
        let disc = 0.25 * p * p - q;
        if q > 0.0 && disc >= 0.0 {
            // -p/2 -+ sqrt(disc) without cancellation: the larger from the sum, the smaller
            // from the product q
            let big = -0.5 * p - disc.sqrt();
            vec![Complex64::new(q / big, 0.0), Complex64::new(big, 0.0)]
        } else {
            vec![Complex64::new(-0.5 * p, disc.min(0.0).abs().sqrt())]
        }
    }

    /// Number of modes `N`.
    pub fn modes(&self) -> usize {
        self.beta.len()
    }

    /// The evaluation with term `j` deflated (`g`, `dg`, `gt`: `G`, `G'` and the tip transfer
    /// summed without it): `(D_j, D_j', N, N', N_tip)` of `G = N / D_j`,
    /// `N = beta_j + eta_j s + D_j g`, `N_tip = gamma_j + eta_tip,j s + D_j g_tip` (the rate
    /// terms left out where both are zero, as in the sums), shared by the open and the closed
    /// loop's evaluations.
    fn deflated(
        &self,
        j: usize,
        s: Complex64,
        g: Complex64,
        dg: Complex64,
        gt: Complex64,
    ) -> (Complex64, Complex64, Complex64, Complex64, Complex64) {
        let dj = self.den(j, s);
        let ddj = 2.0 * s + self.two_xi_omega[j];
        let (eta, tip_eta) = (self.rate(j), self.tip_rate(j));
        let (n, dn, nt) = if eta == 0.0 && tip_eta == 0.0 {
            (
                self.beta[j] + dj * g,
                ddj * g + dj * dg,
                self.gamma[j] + dj * gt,
            )
        } else {
            (
                self.beta[j] + eta * s + dj * g,
                eta + ddj * g + dj * dg,
                self.gamma[j] + tip_eta * s + dj * gt,
            )
        };
        (dj, ddj, n, dn, nt)
    }

    /// `D_i(s)`.
    pub fn den(&self, i: usize, s: Complex64) -> Complex64 {
        s * s + self.two_xi_omega[i] * s + self.omega2[i]
    }

    /// `|s|^2 + 2 xi_i omega_i |s| + omega_i^2`: the scale of the rounding error of `D_i(s)`.
    fn den_terms(&self, i: usize, s: Complex64) -> f64 {
        s.norm_sqr() + self.two_xi_omega[i] * s.norm() + self.omega2[i]
    }

    /// The index of the mode whose `D_j(s)` is relatively smallest, if it is small enough for
    /// the regular form `psi_j` to be the better one.
    pub fn nearest_mode(&self, s: Complex64) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for i in 0..self.modes() {
            if self.omega2[i] == 0.0 && !self.is_drag(i) {
                continue; // D = s^2: the rigid mode is never "near" except at s = 0
            }
            // (a drag term, D = s (s + p): |D| / |s|^2 = |s + p| / |s|, small near -p only)
            let ratio = self.den(i, s).norm() / (s.norm_sqr() + self.omega2[i]);
            if best.is_none_or(|(_, r)| ratio < r) {
                best = Some((i, ratio));
            }
        }
        best.filter(|&(_, r)| r < 0.25).map(|(i, _)| i)
    }

    /// Evaluate at `s` with `sa = s^alpha` on the wanted sheet and `dsa = d s^alpha / ds`.
    pub fn eval(&self, s: Complex64, sa: Complex64, dsa: Complex64, j: Option<usize>) -> Eval {
        self.eval_gain(s, sa, dsa, j, 1.0)
    }

    /// [`Self::eval`] for the joint impedance scaled by `t`, `K_t = t (c + d s^alpha)`: the
    /// homotopy `phi_t = 1 + t K G` from the free joint (`t = 0`, zeros the open-loop poles) to
    /// the closed loop (`t = 1`) along which [`super::all_poles`] tracks the poles.
    pub fn eval_gain(
        &self,
        s: Complex64,
        sa: Complex64,
        dsa: Complex64,
        j: Option<usize>,
        t: f64,
    ) -> Eval {
        if self.has_loop() {
            return self.eval_loop(s, sa, dsa, j, t);
        }
        let k1 = self.c + self.d * sa;
        // the gain path: real, t K; or, with a drag term, the complex g(t) K of
        // [`loop_gain_path`] ([`Self::complex_path`]), `dpsi_dt` then times g'(t)
        let (k, dk, path_rate) = if self.complex_path() {
            let (g0, dg0) = loop_gain_path(t);
            (g0 * k1, g0 * (self.d * dsa), Some(dg0))
        } else {
            (t * k1, t * self.d * dsa, None)
        };
        let along = |x: Complex64| path_rate.map_or(x, |r| r * x);
        let zero = Complex64::default();
        let (mut g, mut gt, mut dg, mut dgt) = (zero, zero, zero, zero);
        // rounding scale of G: each D_i carries an error ~u (sum of its terms' magnitudes),
        // which beta_i / D_i amplifies by beta_i / |D_i|^2
        let mut spread = 0.0;
        for i in 0..self.modes() {
            if Some(i) == j {
                continue;
            }
            let di = self.den(i, s);
            let ddi = 2.0 * s + self.two_xi_omega[i];
            let inv = 1.0 / di;
            let q = ddi * inv * inv;
            let (eta, tip_eta) = (self.rate(i), self.tip_rate(i));
            if eta == 0.0 && tip_eta == 0.0 {
                g += self.beta[i] * inv;
                gt += self.gamma[i] * inv;
                dg -= self.beta[i] * q;
                dgt -= self.gamma[i] * q;
                spread += self.beta[i].abs() * self.den_terms(i, s) * inv.norm_sqr();
            } else {
                // (beta + eta s) / D: derivative eta / D - (beta + eta s) D' / D^2
                let (n, nt) = (self.beta[i] + eta * s, self.gamma[i] + tip_eta * s);
                g += n * inv;
                gt += nt * inv;
                dg += eta * inv - n * q;
                dgt += tip_eta * inv - nt * q;
                spread += (self.beta[i].abs() + eta.abs() * s.norm())
                    * self.den_terms(i, s)
                    * inv.norm_sqr();
            }
        }
        match j {
            None => Eval {
                psi: 1.0 + k * g,
                dpsi_ds: dk * g + k * dg,
                num: [g, gt, Complex64::new(1.0, 0.0)],
                scale: 1.0 + (k * g).norm() + k.norm() * spread,
                dpsi_dt: along(k1 * g),
            },
            Some(j) => {
                let (dj, ddj, n, dn, nt) = self.deflated(j, s, g, dg, gt);
                Eval {
                    psi: dj + k * n,
                    dpsi_ds: ddj + dk * n + k * dn,
                    num: [n, nt, dj],
                    scale: self.den_terms(j, s) * (1.0 + k.norm() * g.norm())
                        + (k * n).norm()
                        + k.norm() * dj.norm() * spread,
                    dpsi_dt: along(k1 * n),
                }
            }
        }
    }

    /// Evaluate at `s = e^z` with `s^alpha = e^{alpha z}` (the sheet is chosen by `Im z`). The
    /// rounding scale grows by `1 + |z|` (relative error of `e^z`).
    pub fn eval_z(&self, z: Complex64, j: Option<usize>) -> (Complex64, Eval) {
        self.eval_z_gain(z, j, 1.0)
    }

    /// [`Self::eval_z`] with the joint impedance scaled by `t` ([`Self::eval_gain`]).
    pub fn eval_z_gain(&self, z: Complex64, j: Option<usize>, t: f64) -> (Complex64, Eval) {
        let s = z.exp();
        let mut e = if self.alpha == 1.0 {
            self.eval_gain(s, s, Complex64::new(1.0, 0.0), j, t)
        } else {
            let sa = (self.alpha * z).exp();
            self.eval_gain(s, sa, self.alpha * sa / s, j, t)
        };
        e.scale *= 1.0 + z.norm();
        (s, e)
    }

    /// The factors of the argument principle ([`super::count_zeros`]) at `s = e^z`, pushed
    /// onto `out`: `D_i(s)` of every mode, then `phi(s) = 1 + K(s) G(s)` with
    /// `s^alpha = e^{alpha z}`, computed by the same operations as `psi` of
    /// [`Self::eval_z`]`(z, None)` (so bitwise equal to it) without the derivatives, the
    /// numerators and the rounding scale the contour does not use. O(N) for `N` modes.
    /// Terms whose `D_j` vanishes on the cut ([`Self::on_cut`], and the drag term
    /// [`Self::is_drag`], `D = s (s + p)`) are not pushed: their `D_j`
    /// are folded into the last factor, `phi prod_j D_j / |.|` (a zero of `D_j` on the banks is
    /// a pole of `phi`; the product is regular there and has the same argument as `F`'s
    /// factors; the drag term's other zero, `s = 0`, is inside the inner circle, where the
    /// folded factor `s (s + p) phi -> K(0) beta_0` stays regular).
    pub fn factors_z(&self, z: Complex64, out: &mut Vec<Complex64>) {
        let s = z.exp();
        let sa = if self.alpha == 1.0 {
            s
        } else {
            (self.alpha * z).exp()
        };
        if self.has_loop() {
            self.loop_factors_z(s, sa, out);
            return;
        }
        let k = 1.0 * (self.c + self.d * sa);
        let mut g = Complex64::default();
        let mut cut = false;
        for i in 0..self.modes() {
            let di = self.den(i, s);
            if self.on_cut(i) || self.is_drag(i) {
                cut = true;
                continue;
            }
            out.push(di);
            let inv = 1.0 / di;
            let eta = self.rate(i);
            if eta == 0.0 {
                g += self.beta[i] * inv;
            } else {
                g += (self.beta[i] + eta * s) * inv;
            }
        }
        if !cut {
            out.push(1.0 + k * g);
            return;
        }
        // the terms on the cut: phi prod_j D_j (regular where a D_j vanishes on the banks),
        // each D_j divided by the positive den_terms_j (same argument, no overflow):
        // prod_j D^_j (1 + K g) + K sum_j N^_j prod_(l != j) D^_l
        let cut_terms: Vec<(Complex64, Complex64)> = (0..self.modes())
            .filter(|&i| self.on_cut(i) || self.is_drag(i))
            .map(|i| {
                let w = 1.0 / self.den_terms(i, s);
                (self.den(i, s) * w, (self.beta[i] + self.rate(i) * s) * w)
            })
            .collect();
        let m = cut_terms.len();
        // prefix and suffix products of the D^_j: sum_j N^_j prod_(l != j) D^_l in O(m)
        let mut prefix = vec![Complex64::new(1.0, 0.0); m + 1];
        for j in 0..m {
            prefix[j + 1] = prefix[j] * cut_terms[j].0;
        }
        let mut suffix = Complex64::new(1.0, 0.0);
        let mut others = Complex64::default();
        for j in (0..m).rev() {
            others += cut_terms[j].1 * prefix[j] * suffix;
            suffix *= cut_terms[j].0;
        }
        out.push(prefix[m] * (1.0 + k * g) + k * others);
    }

    /// [`Self::factors_z`] of a closed loop ([`Self::has_loop`]) at `s` with `sa = s^alpha`:
    /// `D_i(s)` of every term off the cut, then `phi = 1 + K_L G + H` as in
    /// [`Self::eval_loop`] (`t = 1`, rates `(beta_i + eta_i s)` where the plant has them); the
    /// terms on the cut ([`Self::on_cut`], timoshenko-kv, and the drag term [`Self::is_drag`] of
    /// air damping, whose other zero `s = 0` is inside the inner circle) folded into the last factor as for the
    /// joint alone, `phi prod_j D^_j = prod_j D^_j (1 + K_L g + h) + sum_j (K_L N^_j + M^_j)
    /// prod_(l != j) D^_l` with `N_j = beta_j + eta_j s`, `M_j = a_j + g_j s` and each hat the
    /// value over the positive `den_terms_j` (same argument, no overflow). O(N).
    fn loop_factors_z(&self, s: Complex64, sa: Complex64, out: &mut Vec<Complex64>) {
        let fb = &self.feedback;
        let (k, _, _) = self.loop_impedance(s, sa, Complex64::default());
        let (mut g, mut h) = (Complex64::default(), Complex64::default());
        let mut cut = false;
        for i in 0..self.modes() {
            let di = self.den(i, s);
            if self.on_cut(i) || self.is_drag(i) {
                cut = true;
                continue;
            }
            out.push(di);
            let inv = 1.0 / di;
            let eta = self.rate(i);
            if eta == 0.0 {
                g += self.beta[i] * inv;
            } else {
                g += (self.beta[i] + eta * s) * inv;
            }
            h += (fb.a(i) + fb.g(i) * s) * inv;
        }
        if !cut {
            out.push(1.0 + (k * g + h));
            return;
        }
        let cut_terms: Vec<(Complex64, Complex64)> = (0..self.modes())
            .filter(|&i| self.on_cut(i) || self.is_drag(i))
            .map(|i| {
                let w = 1.0 / self.den_terms(i, s);
                let n = self.beta[i] + self.rate(i) * s;
                let m = fb.a(i) + fb.g(i) * s;
                (self.den(i, s) * w, (k * n + m) * w)
            })
            .collect();
        let m = cut_terms.len();
        let mut prefix = vec![Complex64::new(1.0, 0.0); m + 1];
        for j in 0..m {
            prefix[j + 1] = prefix[j] * cut_terms[j].0;
        }
        let mut suffix = Complex64::new(1.0, 0.0);
        let mut others = Complex64::default();
        for j in (0..m).rev() {
            others += cut_terms[j].1 * prefix[j] * suffix;
            suffix *= cut_terms[j].0;
        }
        out.push(prefix[m] * (1.0 + k * g + h) + others);
    }

    /// A radius beyond which `|K(s) G(s)| < 1/2` and no `D_i` vanishes, so `phi` has no zeros
    /// there: `|D_i(s)| >= |s|^2 - 2 xi omega |s| - omega^2`, `|beta_i + eta_i s| <= |beta_i| +
    /// |eta_i| |s|` and `|K| <= |c| + |d| |s|^alpha`; with a loop ([`LoopGains`])
    /// `|K_L G + H| < 1/2` by `|K_L| <= |c| + |d| |s|^alpha + |e| |s| + |k_i| / |s|` and
    /// `|a_i + g_i s| <= |a_i| + |g_i| |s|`. With a drag term ([`Self::complex_path`]) the rate
    /// terms, whose residues sum to zero (`super::timoshenko`: `G ~ 1/s^2`), are bounded by
    /// `(beta + eta s) / D = beta / D + eta / s - eta (p s + q) / (s D)`, so
    /// `|G| <= sum_i (|beta_i| + |eta_i| (p_i r + q_i) / r) / lower_i + |sum_i eta_i| / r`, which
    /// falls as `1/r^2` rather than `1/r` (at `alpha = 0.99` the `1/r` bound put `R` at 1e77,
    /// where the contour failed: 45 modes, air damping 208, `d = 4099`). A loop with a drag
    /// term bounds `G` so and `H` by the same splitting with `|sum_i g_i| / r` (air damping 500,
    /// `alpha = 0.99`, 10 and 20 modes: the contour failed near `|s| = 1e77`).
    pub fn outer_radius(&self) -> f64 {
        let wmax = self.omega2.iter().fold(0.0_f64, |a, &w| a.max(w.sqrt()));
        let mut r = 3.0 * wmax + 1.0;
        let fb = &self.feedback;
        if self.complex_path() {
            let eta_sum: f64 = (0..self.modes()).map(|i| self.rate(i)).sum();
            loop {
                let k = self.c.abs() + self.d.abs() * r.powf(self.alpha);
                let mut g = eta_sum.abs() / r;
                let mut ok = true;
                for i in 0..self.modes() {
                    let (p, q) = (self.two_xi_omega[i], self.omega2[i]);
                    let lower = r * r - p * r - q;
                    if lower <= 0.0 {
                        ok = false;
                        break;
                    }
                    g += (self.beta[i].abs() + self.rate(i).abs() * (p * r + q) / r) / lower;
                }
                if ok && k * g < 0.5 {
                    return r;
                }
                r *= 2.0;
            }
        }
        if self.has_loop() && (0..self.modes()).any(|i| self.is_drag(i)) {
            // a loop with a drag term: the rates of G and of H by the same splitting,
            // (a + g s) / D = a / D + g / s - g (p s + q) / (s D), |sum_i g_i| / r for the sum
            let eta_sum: f64 = (0..self.modes()).map(|i| self.rate(i)).sum();
            let g_sum: f64 = (0..self.modes()).map(|i| fb.g(i)).sum();
            loop {
                let k = self.c.abs()
                    + self.d.abs() * r.powf(self.alpha)
                    + fb.rate.abs() * r
                    + fb.integral.abs() / r;
                let (mut g, mut h) = (eta_sum.abs() / r, g_sum.abs() / r);
                let mut ok = true;
                for i in 0..self.modes() {
                    let (p, q) = (self.two_xi_omega[i], self.omega2[i]);
                    let lower = r * r - p * r - q;
                    if lower <= 0.0 {
                        ok = false;
                        break;
                    }
                    g += (self.beta[i].abs() + self.rate(i).abs() * (p * r + q) / r) / lower;
                    h += (fb.a(i).abs() + fb.g(i).abs() * (p * r + q) / r) / lower;
                }
                if ok && k * g + h < 0.5 {
                    return r;
                }
                r *= 2.0;
            }
        }
        loop {
            // |K_L| <= |c| + |d| r^alpha + |e| r + |k_i| / r, |a_i + g_i s| <= |a_i| + |g_i| r
            let k = self.c.abs()
                + self.d.abs() * r.powf(self.alpha)
                + fb.rate.abs() * r
                + fb.integral.abs() / r;
            let mut g = 0.0;
            let mut h = 0.0;
            let mut ok = true;
            for i in 0..self.modes() {
                let lower = r * r - self.two_xi_omega[i] * r - self.omega2[i];
                if lower <= 0.0 {
                    ok = false;
                    break;
                }
                g += (self.beta[i].abs() + self.rate(i).abs() * r) / lower;
                h += (fb.a(i).abs() + fb.g(i).abs() * r) / lower;
            }
            if ok && k * g + h < 0.5 {
                return r;
            }
            r *= 2.0;
        }
    }
}

/// The complex gain path `g(t) = t + i kappa t (1 - t)`, `kappa = 0.618...`, of a closed
/// loop's homotopy `phi = 1 + g(t) (K_L G + H)`, and `g'(t)`: `g(0) = 0` (the free joint),
/// `g(1) = 1` exactly (the loop). A real gain path would meet the double roots a real
/// one-parameter family has generically (two real poles merging into a pair, as the
/// integrator's pole and its neighbours do); off the real axis a double root needs two real
/// conditions, so the paths almost surely never meet (the "gamma trick" of polynomial
/// homotopy continuation, Sommese and Wampler 2005, ch. 8). The paths are then not symmetric
/// under conjugation: both halves of the strip are tracked.
pub(super) fn loop_gain_path(t: f64) -> (Complex64, Complex64) {
    const KAPPA: f64 = 0.618_033_988_749_894_8;
    (
        Complex64::new(t, KAPPA * t * (1.0 - t)),
        Complex64::new(1.0, KAPPA * (1.0 - 2.0 * t)),
    )
}

/// The joint and modal mass every plant needs: `0 < alpha <= 1`, finite `c` and `d`, and a
/// positive, finite modal mass `J` (the eb-fractional and the timoshenko-kv plants).
///
/// # Errors
/// [`PoleError::InvalidOrder`] or [`PoleError::InvalidModel`] naming the value.
pub(super) fn check_joint(joint: crate::joint::FractionalJoint, jm: f64) -> Result<(), PoleError> {
    if !(jm.is_finite() && jm > 0.0) {
        return Err(PoleError::InvalidModel(format!(
            "modal mass J = {jm} must be positive"
        )));
    }
    let alpha = joint.order;
    if !(alpha > 0.0 && alpha <= 1.0) {
        return Err(PoleError::InvalidOrder(alpha));
    }
    let (c, d) = (joint.stiffness, joint.damping);
    if !(c.is_finite() && d.is_finite()) {
        return Err(PoleError::InvalidModel(format!(
            "joint stiffness {c} and damping {d} must be finite"
        )));
    }
    Ok(())
}
