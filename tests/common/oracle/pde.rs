//! The distributed beam PDE of model `eb-fractional` solved exactly in the Laplace domain: the
//! answer without modes, against which the modal truncation (`modes.count`) is measured (issue
//! 17 item 5). Test-only; written from MODEL.md sections 1-2, independently of `src/modes/eb.rs`
//! (its own basis, its own boundary rows, no frequency equation and no mode shapes).
//!
//! # The boundary-value problem at a complex `s` (zero initial state)
//!
//! `E I w'''' + rho A s^2 w = 0` on `0 < x < L` (timoshenko-kv with the Euler-Bernoulli theory:
//! `E I -> E I + K_D I s`, `rho A s^2 -> rho A s^2 + c_a s`, MODEL.md section 3), with the hub and the tip (MODEL.md sections 1-2;
//! `theta = w'(0)`, the joint impedance `K(s) = c + d s^alpha`, principal branch):
//! ```text
//! w(0) = 0
//! E I w''(0) - (J_h s^2 + K(s)) w'(0) = -tau          hub: J_h theta'' = tau - K theta + E I w''(0)
//! E I w''(L) + J_p s^2 w'(L) = 0                      tip moment
//! E I w'''(L) - M_p s^2 w(L) = 0                      tip shear (M_p w_tt(L) = E I w'''(L))
//! ```
//! (at `s = i omega`, `tau = 0` these are MODEL.md's free-vibration conditions). In `xi = x/L`
//! with `q = beta^4 = -rho A s^2 L^4 / (E I)` the field equation is `w'''' = q w`, and each row is
//! multiplied by `L^2 / (E I)` (`L^3 / (E I)` for the shear row) so that its entries are
//! dimensionless.
//!
//! # Two representations (each well conditioned where it is used)
//!
//! * `|beta| >= 2`: `beta` the fourth root of `q` in the closed first quadrant
//!   (`Re beta >= 0`, `Im beta >= 0`), the roots of `r^4 = q` are `beta, -beta, i beta,
//!   -i beta`, and the basis is written so that no function exceeds 1 on `[0, 1]`:
//!   `e^{beta (xi - 1)}, e^{-beta xi}, e^{-i beta (xi - 1)}, e^{i beta xi}` (the growing
//!   exponentials measured from the tip). The 4x4 system is solved by LU with partial pivoting
//!   after each row is divided by its largest entry.
//! * `|beta| < 2`: the Krylov functions as power series in `q` (entire, no branch):
//!   `w = theta_L T(xi) + C U(xi) + D V(xi)` with `T = sum q^n xi^{4n+1}/(4n+1)!`,
//!   `U = sum q^n xi^{4n+2}/(4n+2)!`, `V = sum q^n xi^{4n+3}/(4n+3)!` (`S` drops out with
//!   `w(0) = 0`); the hub row gives `C = (K_h L / EI) theta_L - tau L^2 / EI`, the two tip rows
//!   a 2x2 system for `theta_L = L theta` and `D`. At `|q| < 16` the terms fall below `1e-17`
//!   of the first by `n = 10`, with no cancellation worse than `cosh 2 = 3.8`.
//!
//! The two agree to round-off at `|beta| = 2` (tested), which checks both.
//!
//! # High frequencies: the semi-infinite beam
//!
//! For `|s| -> inf` off the imaginary axis the waves reflected at the tip are damped out and the
//! hub sees a semi-infinite beam: `w = a (e^{r_1 x} - e^{r_2 x})` with the two roots of negative
//! real part, `r_1 + r_2 = -(1 - i) mu`, `mu = (rho A / EI)^{1/4} s^{1/2} e^{i pi/4}`, so the beam's
//! root impedance is `-E I (r_1 + r_2) = b s^{1/2}`, `b = sqrt 2 (E I)^{3/4} (rho A)^{1/4}`, and
//! ```text
//! Y_inf(s) = theta / tau = 1 / (J_h s^2 + c + d s^alpha + b s^{1/2}).
//! ```
//! Its unit-step response has no pole on the principal sheet (for `J_h = 0`: every term has an
//! argument of the sign of `Im s`) and is `1/c - (1/pi) ∫_0^inf e^{-rt} Im Y_inf(r e^{-i pi}) / r dr`
//! ([`SemiInfinite::step`]): the closed form on which [`fourier_inverse`] is validated, with the
//! same `s^{-3/2}` decay as the PDE's hub angle (the slowest Fourier series of all the outputs).

use flexlink::quadrature::gauss_legendre;
use flexlink::scenario::Scenario;
use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use num_complex::Complex64;
use std::f64::consts::PI;

/// Below this `|beta|` the Krylov series are used (module docs).
pub const BETA_SWITCH: f64 = 2.0;

/// The distributed arm: link, hub, tip payload and joint (MODEL.md sections 1-2), SI units.
#[derive(Clone, Copy, Debug)]
pub struct PdeArm {
    /// `L`, m.
    pub length: f64,
    /// `rho A`, kg/m.
    pub mass_per_length: f64,
    /// `E I`, N m^2.
    pub flexural_rigidity: f64,
    /// `J_h`, kg m^2.
    pub hub_inertia: f64,
    /// `M_p`, kg.
    pub tip_mass: f64,
    /// `J_p`, kg m^2.
    pub tip_inertia: f64,
    /// `c`, N m/rad.
    pub stiffness: f64,
    /// `d`, N m s^alpha/rad.
    pub damping: f64,
    /// `alpha`.
    pub order: f64,
    /// `K_D I`, N m^2 s: Kelvin-Voigt damping, `E I -> E I + K_D I s` (timoshenko-kv, 0 for
    /// eb-fractional).
    pub kelvin_voigt: f64,
    /// `c_a`, N s/m^2: air damping, `rho A s^2 -> rho A s^2 + c_a s` (timoshenko-kv).
    pub air_damping: f64,
}

impl PdeArm {
    /// The arm of an eb-fractional scenario (its link, hub, tip and joint).
    pub fn of(scn: &Scenario) -> PdeArm {
        let link = scn.link();
        let joint = flexlink::build::joint(scn);
        PdeArm {
            length: link.length,
            mass_per_length: link.mass_per_length(),
            flexural_rigidity: link.flexural_rigidity(),
            hub_inertia: link.hub_inertia,
            tip_mass: link.tip_mass,
            tip_inertia: link.tip_inertia,
            stiffness: joint.stiffness,
            damping: joint.damping,
            order: joint.order,
            kelvin_voigt: if scn.model.name() == "timoshenko-kv" {
                scn.beam.kelvin_voigt * link.second_moment
            } else {
                0.0
            },
            air_damping: if scn.model.name() == "timoshenko-kv" {
                scn.beam.air_damping
            } else {
                0.0
            },
        }
    }

    /// `E I + K_D I s`, the bending rigidity in the Laplace domain.
    fn rigidity(&self, s: Complex64) -> Complex64 {
        self.flexural_rigidity + self.kelvin_voigt * s
    }

    /// `K_h(s) = J_h s^2 + c + d s^alpha`, the hub's impedance without the beam.
    fn hub_impedance(&self, s: Complex64) -> Complex64 {
        self.hub_inertia * s * s + self.stiffness + self.damping * s.powf(self.order)
    }

    /// `q = beta^4 = -(rho A s^2 + c_a s) L^4 / (E I + K_D I s)`.
    fn q(&self, s: Complex64) -> Complex64 {
        -(self.mass_per_length * s * s + self.air_damping * s) * self.length.powi(4)
            / self.rigidity(s)
    }

    /// `[theta(s), w(L, s)]` per unit motor torque `tau(s) = 1` (module docs), choosing the
    /// representation by `|beta|`.
    pub fn response(&self, s: Complex64) -> [Complex64; 2] {
        if self.q(s).norm().powf(0.25) < BETA_SWITCH {
            self.response_series(s)
        } else {
            self.response_exponential(s)
        }
    }

    /// [`PdeArm::response`] in the scaled exponential basis.
    pub fn response_exponential(&self, s: Complex64) -> [Complex64; 2] {
        let (l, ei) = (self.length, self.rigidity(s));
        let q = self.q(s);
        // the fourth root in the closed first quadrant
        let mut beta = q.powf(0.25);
        let i = Complex64::i();
        while beta.re < 0.0 || beta.im < 0.0 {
            beta *= i;
        }
        // exponents r_k (in xi) and the basis values at xi = 0 and xi = 1
        let r = [beta, -beta, -i * beta, i * beta];
        let one = Complex64::new(1.0, 0.0);
        let at0 = [(-beta).exp(), one, (i * beta).exp(), one];
        let at1 = [one, (-beta).exp(), one, (i * beta).exp()];
        let kh = self.hub_impedance(s) * l / ei;
        let jp = self.tip_inertia * s * s * l / ei;
        let mp = self.tip_mass * s * s * l.powi(3) / ei;
        let mut m = Matrix4::<Complex64>::zeros();
        let mut rhs = Vector4::<Complex64>::zeros();
        for k in 0..4 {
            m[(0, k)] = at0[k];
            m[(1, k)] = (r[k] * r[k] - kh * r[k]) * at0[k];
            m[(2, k)] = (r[k] * r[k] + jp * r[k]) * at1[k];
            m[(3, k)] = (r[k] * r[k] * r[k] - mp) * at1[k];
        }
        rhs[1] = -l * l / ei;
        for row in 0..4 {
            let scale = (0..4).map(|k| m[(row, k)].norm()).fold(0.0f64, f64::max);
            for k in 0..4 {
                m[(row, k)] /= scale;
            }
            rhs[row] /= scale;
        }
        let a = m
            .lu()
            .solve(&rhs)
            .expect("the boundary system is regular off the poles");
        let slope: Complex64 = (0..4).map(|k| a[k] * r[k] * at0[k]).sum();
        let tip: Complex64 = (0..4).map(|k| a[k] * at1[k]).sum();
        [slope / l, tip]
    }

    /// [`PdeArm::response`] by the Krylov power series (module docs).
    pub fn response_series(&self, s: Complex64) -> [Complex64; 2] {
        let (l, ei) = (self.length, self.rigidity(s));
        let q = self.q(s);
        // the d-th derivative at xi = 1 of sum_n q^n xi^(4n+m)/(4n+m)! (m = 1, 2, 3 for T, U, V)
        let krylov = |offset: usize, d: usize| -> Complex64 {
            // sum_n q^n / (4n + offset - d)! over the terms with 4n + offset >= d
            let mut sum = Complex64::new(0.0, 0.0);
            let mut qn = Complex64::new(1.0, 0.0);
            for n in 0..24 {
                let p = 4 * n + offset;
                if p >= d {
                    sum += qn / factorial(p - d);
                }
                qn *= q;
            }
            sum
        };
        let (t, u, v) = (1usize, 2usize, 3usize);
        let kh = self.hub_impedance(s) * l / ei;
        let jp = self.tip_inertia * s * s * l / ei;
        let mp = self.tip_mass * s * s * l.powi(3) / ei;
        let c_tau = -l * l / ei;
        // w = theta_L T + C U + D V with C = kh theta_L + c_tau (hub row)
        let moment = |f: usize| krylov(f, 2) + jp * krylov(f, 1);
        let shear = |f: usize| krylov(f, 3) - mp * krylov(f, 0);
        let m = Matrix2::new(
            moment(t) + kh * moment(u),
            moment(v),
            shear(t) + kh * shear(u),
            shear(v),
        );
        let rhs = Vector2::new(-c_tau * moment(u), -c_tau * shear(u));
        let x = m
            .lu()
            .solve(&rhs)
            .expect("the tip system is regular off the poles");
        let (theta_l, d) = (x[0], x[1]);
        let c = kh * theta_l + c_tau;
        let tip = theta_l * krylov(t, 0) + c * krylov(u, 0) + d * krylov(v, 0);
        [theta_l / l, tip]
    }

    /// `b = sqrt 2 (E I)^{3/4} (rho A)^{1/4}`: the root impedance `b s^{1/2}` of a semi-infinite
    /// beam (module docs).
    pub fn semi_infinite_impedance(&self) -> f64 {
        2f64.sqrt() * self.flexural_rigidity.powf(0.75) * self.mass_per_length.powf(0.25)
    }
}

fn factorial(n: usize) -> f64 {
    (1..=n).map(|k| k as f64).product()
}

/// The hub of a semi-infinite beam with the arm's joint (module docs).
#[derive(Clone, Copy, Debug)]
pub struct SemiInfinite {
    /// `J_h`.
    pub hub_inertia: f64,
    /// `c`.
    pub stiffness: f64,
    /// `d`.
    pub damping: f64,
    /// `alpha`.
    pub order: f64,
    /// `b` of the root impedance `b s^{1/2}`.
    pub beam: f64,
}

impl SemiInfinite {
    /// The semi-infinite counterpart of `arm`.
    pub fn of(arm: &PdeArm) -> SemiInfinite {
        SemiInfinite {
            hub_inertia: arm.hub_inertia,
            stiffness: arm.stiffness,
            damping: arm.damping,
            order: arm.order,
            beam: arm.semi_infinite_impedance(),
        }
    }

    /// `Y_inf(s) = 1 / (J_h s^2 + c + d s^alpha + b s^{1/2})`, principal branches.
    pub fn admittance(&self, s: Complex64) -> Complex64 {
        1.0 / (self.hub_inertia * s * s
            + self.stiffness
            + self.damping * s.powf(self.order)
            + self.beam * s.sqrt())
    }

    /// The unit-step response `1/c - (1/pi) ∫_0^inf e^{-rt} Im Y_inf(r e^{-i pi}) / r dr` at
    /// `t > 0` (needs `J_h = 0`, `c > 0`: no pole on the principal sheet). With `r = u^2` the
    /// integrand `2 Im Y_inf(-u^2) / u` is bounded at `u = 0` for `alpha >= 1/2` (it goes like
    /// `u^{2 alpha - 1}` and `u^0`); 24-point Gauss-Legendre on geometric panels of ratio 1.5
    /// from `u = 1e-9` to `e^{-u^2 t} < 1e-19`, the part below `1e-9` (`O(1e-9)` of a bounded
    /// integrand times `1e-9`) dropped.
    pub fn step(&self, t: f64) -> f64 {
        assert!(self.hub_inertia == 0.0 && self.stiffness > 0.0 && t > 0.0);
        let (x, w) = gauss_legendre(24);
        let f = |u: f64| {
            let r = u * u;
            let y = 1.0
                / (self.stiffness
                    + self.damping
                        * r.powf(self.order)
                        * Complex64::from_polar(1.0, -PI * self.order)
                    - Complex64::i() * self.beam * u);
            2.0 * (-r * t).exp() * y.im / u
        };
        let u_max = (44.0 / t).sqrt();
        let mut a = 1e-9;
        let mut integral = 0.0;
        while a < u_max {
            let b = (a * 1.5).min(u_max);
            let (mid, half) = ((a + b) / 2.0, (b - a) / 2.0);
            integral += x
                .iter()
                .zip(&w)
                .map(|(&xi, &wi)| wi * f(mid + half * xi))
                .sum::<f64>()
                * half;
            a = b;
        }
        1.0 / self.stiffness - integral / PI
    }
}

/// The inverse Laplace transform of `f(s)` (`N` outputs) at the times `times` in `[0, t_max]`
/// by the Fourier series on the Bromwich line `Re s = sigma` (Durbin 1974, Crump 1976):
/// ```text
/// f(t) ~ (e^{sigma t} / T) [ F(sigma)/2 + sum_{k=1..K} Re( F(sigma + i k pi/T) e^{i k pi t/T} ) ]
/// ```
/// with period `2T = 4 t_max` and `2 sigma T = 25`. Its two errors: the aliasing
/// `sum_{n >= 1} e^{-2 n sigma T} f(t + 2nT)`, at most `e^{-25} / (1 - e^{-25}) = 1.4e-11` of
/// `max |f|` for a bounded response; and the truncation at `K`, multiplied by
/// `e^{sigma t} <= e^{6.25} = 518` on `[0, t_max]`, for a transform decaying like `s^{-p}` of
/// order `K^{-p}` at `t` away from 0 (the terms oscillate with `e^{i k pi t / T}`). The truncation
/// is not bounded a priori: [`fourier_inverse`] is validated against closed forms (the
/// semi-infinite beam, the modal model's exact response) at the `K` it is used with, and its
/// convergence in `K` is measured (tests/physics/pde.rs). Cost: `K + 1` evaluations of `f`
/// and `K` multiply-adds per time and output (`O(K M)` for `M` times; no loop over time steps).
pub fn fourier_inverse<const N: usize>(
    f: impl Fn(Complex64) -> [Complex64; N],
    times: &[f64],
    t_max: f64,
    terms: usize,
) -> Vec<[f64; N]> {
    let big_t = 2.0 * t_max;
    let sigma = 12.5 / big_t;
    let dw = PI / big_t;
    let mut sums: Vec<[f64; N]> = vec![[0.0; N]; times.len()];
    let f0 = f(Complex64::new(sigma, 0.0));
    for (j, _) in times.iter().enumerate() {
        for o in 0..N {
            sums[j][o] = f0[o].re / 2.0;
        }
    }
    // phasors e^{i k dw t_j}, advanced by multiplication and renormalised every 1024 terms
    let steps: Vec<Complex64> = times
        .iter()
        .map(|&t| Complex64::from_polar(1.0, dw * t))
        .collect();
    let mut phasors = steps.clone();
    for k in 1..=terms {
        let fk = f(Complex64::new(sigma, k as f64 * dw));
        for (j, p) in phasors.iter_mut().enumerate() {
            for o in 0..N {
                sums[j][o] += (fk[o] * *p).re;
            }
            *p *= steps[j];
            if k % 1024 == 0 {
                *p = Complex64::from_polar(1.0, dw * times[j] * (k + 1) as f64);
            }
        }
    }
    times
        .iter()
        .zip(sums)
        .map(|(&t, s)| s.map(|v| v * (sigma * t).exp() / big_t))
        .collect()
}

/// The Timoshenko link of model `timoshenko-kv` (MODEL.md sections 1 and 3) in the Laplace
/// domain. With `E = E I + K_D I s`, `m = rho A s^2 + c_a s`, `j = rho I s^2`, the field
/// equations `kGA (w'' - psi') = m w`, `E psi'' + kGA (w' - psi) = j psi` have the solutions
/// `[w, psi] = [kGA r, kGA r^2 - m] e^{r x}` for the roots of
/// `kGA E z^2 - (kGA j + m E) z + m (kGA + j) = 0`, `z = r^2` (MODEL.md's dispersion relation
/// with `omega^2 = -s^2`). Of each pair `+-sqrt(z)` the root `r` with `Re r >= 0` is written
/// `e^{r (x - L)}` and its negative `e^{-r x}`, so no basis function exceeds 1 on `[0, L]`
/// however large the shear root (`|r| L ~ sqrt(kGA / EI) L`, 195 for the shipped arm, where a
/// transfer matrix `e^{AL}` would overflow). The rows, each divided by its largest entry:
/// ```text
/// w(0) = 0
/// E psi'(0) - K_h psi(0) = -tau                (hub, K_h = J_h s^2 + c + d s^alpha)
/// E psi'(L) + J_p s^2 psi(L) = 0               (tip moment)
/// kGA (w'(L) - psi(L)) + M_p s^2 w(L) = 0      (tip shear)
/// ```
/// It is used off `s = 0` (where `m = 0` and a root pair merges); checked against the
/// Euler-Bernoulli oracle in the slender limit and against the mode solver's frequencies.
#[derive(Clone, Copy, Debug)]
pub struct TimoshenkoPde {
    /// The Euler-Bernoulli data (length, `rho A`, `E I`, hub, tip, joint, `K_D I`, `c_a`).
    pub beam: PdeArm,
    /// `rho I`, kg m.
    pub rotary_inertia: f64,
    /// `k G A`, N.
    pub shear_rigidity: f64,
}

impl TimoshenkoPde {
    /// The link of a timoshenko-kv scenario with shear (`rho I = 0` without rotary inertia).
    pub fn of(scn: &Scenario) -> TimoshenkoPde {
        let link = scn.link();
        TimoshenkoPde {
            beam: PdeArm::of(scn),
            rotary_inertia: if link.theory.has_rotary_inertia() {
                link.rotary_inertia_per_length()
            } else {
                0.0
            },
            shear_rigidity: link.shear_rigidity(),
        }
    }

    /// `[theta(s), w(L, s)]` per unit motor torque.
    pub fn response(&self, s: Complex64) -> [Complex64; 2] {
        let b = &self.beam;
        let l = b.length;
        let e = b.rigidity(s);
        let m = b.mass_per_length * s * s + b.air_damping * s;
        let j = self.rotary_inertia * s * s;
        let kga = self.shear_rigidity;
        // z^2 - (b/a) z + c/a = 0, a = kGA E
        let (bq, cq) = ((kga * j + m * e) / (kga * e), m * (kga + j) / (kga * e));
        let disc = (bq * bq - 4.0 * cq).sqrt();
        // the larger root without cancellation, the smaller from the product
        let z1 = if (bq + disc).norm() >= (bq - disc).norm() {
            (bq + disc) / 2.0
        } else {
            (bq - disc) / 2.0
        };
        let z2 = cq / z1;
        let root = |z: Complex64| {
            let r = z.sqrt();
            if r.re < 0.0 {
                -r
            } else {
                r
            }
        };
        let (r1, r2) = (root(z1), root(z2));
        let one = Complex64::new(1.0, 0.0);
        // (rho, value at 0, value at L) of the four basis functions
        let basis = [
            (r1, (-r1 * l).exp(), one),
            (-r1, one, (-r1 * l).exp()),
            (r2, (-r2 * l).exp(), one),
            (-r2, one, (-r2 * l).exp()),
        ];
        let kh = b.hub_impedance(s);
        let ms = b.tip_mass * s * s;
        let jps = b.tip_inertia * s * s;
        let mut mat = Matrix4::<Complex64>::zeros();
        let mut w_at = [Complex64::new(0.0, 0.0); 4];
        let mut psi_at = [Complex64::new(0.0, 0.0); 4];
        for (k, &(rho, f0, fl)) in basis.iter().enumerate() {
            let (w, psi) = (kga * rho, kga * rho * rho - m);
            // each column scaled by its eigenvector's size
            let scale = w.norm().max(psi.norm());
            let (w, psi) = (w / scale, psi / scale);
            mat[(0, k)] = w * f0;
            mat[(1, k)] = (e * rho - kh) * psi * f0;
            mat[(2, k)] = (e * rho + jps) * psi * fl;
            // kGA (rho W - P) = kGA m exactly for [W, P] = [kGA rho, kGA rho^2 - m]: written so,
            // not as the difference (which loses kGA rho^2 / m digits)
            mat[(3, k)] = (kga * m / scale + ms * w) * fl;
            w_at[k] = w * fl;
            psi_at[k] = psi * f0;
        }
        let mut rhs = Vector4::<Complex64>::zeros();
        rhs[1] = -one;
        for row in 0..4 {
            let scale = (0..4).map(|k| mat[(row, k)].norm()).fold(0.0f64, f64::max);
            for k in 0..4 {
                mat[(row, k)] /= scale;
            }
            rhs[row] /= scale;
        }
        let c = mat
            .lu()
            .solve(&rhs)
            .expect("the boundary system is regular off the poles");
        let theta: Complex64 = (0..4).map(|k| c[k] * psi_at[k]).sum();
        let tip: Complex64 = (0..4).map(|k| c[k] * w_at[k]).sum();
        [theta, tip]
    }
}
