//! The commensurate fractional state space `D^{1/m} x = A_r x + b tau` of a modal system with
//! a joint of order `alpha = k/m` (MODEL.md sections 2 and 3; seed 000 eq. 17-23 with the errata
//! of MODEL.md section 5 corrected), shared by models `eb-fractional` and `timoshenko-kv`, and
//! its eigenvalues and poles `s = mu^m`.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::pole::Pole;
use crate::control::Controller;
use crate::joint::FractionalJoint;

/// The commensurate state space of `alpha = k/m` for modal equations
/// `q_i'' + sum_j D_ij q_j' + omega_i^2 q_i = b_i / J T_j` (MODEL.md sections 2 and 3; seed 000
/// eq. 17-23 with the errata corrected). `damping(i, j)` is `D_ij`: `2 xi_i omega_i delta_ij`
/// for eb-fractional, `H_ij / J` for timoshenko-kv. Per mode the state is
/// `[q_i, D^{1/m} q_i, ..., D^{(2m-1)/m} q_i]`; ones on each block's super-diagonal; the last row
/// of mode `i` reads, in the block of mode `j`, `-omega_i^2 delta_ij - b_i b_j c / J` in slot 0,
/// `-b_i b_j d / J` in slot `k`, `-D_ij` in slot `m` (the slot of `q'`); `b` has `b_i / J` in
/// the last slot of mode `i`; `r^T x = c theta + d D^alpha theta`; `c` picks `Phi_i(L)`.
pub fn commensurate_form(
    (k, m): (u32, u32),
    omega: &[f64],
    damping: impl Fn(usize, usize) -> f64,
    root: &[f64],
    tip: &[f64],
    modal_mass: f64,
    joint: &FractionalJoint,
) -> CommensurateStateSpace {
    let (k, m) = (k as usize, m as usize);
    let per = 2 * m;
    let modes = omega.len();
    let n = per * modes;
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    let mut r = DVector::zeros(n);
    let mut c = DVector::zeros(n);
    for i in 0..modes {
        let base = per * i;
        for s in 0..per - 1 {
            a[(base + s, base + s + 1)] = 1.0;
        }
        let last = base + per - 1;
        a[(last, base)] = -omega[i] * omega[i];
        for j in 0..modes {
            a[(last, per * j + m)] -= damping(i, j);
        }
        b[last] = root[i] / modal_mass;
        r[base] = joint.stiffness * root[i];
        r[base + k] += joint.damping * root[i];
        c[base] = tip[i];
    }
    let a_r = &a - &b * r.transpose();
    let state_names = (0..modes)
        .flat_map(|i| (0..per).map(move |s| state_name(i, s, m)))
        .collect();
    CommensurateStateSpace {
        order_numerator: k as u32,
        order_denominator: m as u32,
        a,
        a_r,
        b,
        r,
        c,
        state_names,
    }
}

/// Name of slot `s` of mode `i` in a commensurate state of base order `1/m`:
/// `q0`, `D^1/2 q0`, `dq0`, `D^3/2 q0`, ... (SPEC.md `statespace`).
fn state_name(i: usize, s: usize, m: usize) -> String {
    if s == 0 {
        format!("q{i}")
    } else if s == m {
        format!("dq{i}")
    } else {
        let (num, den) = reduce(s, m);
        if den == 1 {
            format!("D^{num} q{i}")
        } else {
            format!("D^{num}/{den} q{i}")
        }
    }
}

fn reduce(a: usize, b: usize) -> (usize, usize) {
    let (mut x, mut y) = (a, b);
    while y != 0 {
        (x, y) = (y, x % y);
    }
    (a / x, b / x)
}

/// `D^{1/m} x = A_r x + b tau`, `w(L) = c^T x`: the commensurate fractional state space.
#[derive(Clone, Debug, PartialEq)]
pub struct CommensurateStateSpace {
    /// `k` of `alpha = k/m`.
    pub order_numerator: u32,
    /// `m` of `alpha = k/m`: the base order of the state space is `1/m`.
    pub order_denominator: u32,
    /// `A`, the system matrix without the joint element.
    pub a: DMatrix<f64>,
    /// `A_r = A - b r^T`.
    pub a_r: DMatrix<f64>,
    /// Input vector `b`.
    pub b: DVector<f64>,
    /// Static feedback vector `r` of the joint element.
    pub r: DVector<f64>,
    /// Output vector `c` (tip position).
    pub c: DVector<f64>,
    /// Names of the states.
    pub state_names: Vec<String>,
}

impl CommensurateStateSpace {
    /// Eigenvalues `mu_k` of `A_r` in the `s^{1/m}` plane, by a real Schur decomposition with an
    /// iteration cap (nalgebra's uncapped `complex_eigenvalues` can loop on the nilpotent blocks
    /// of a free rigid mode); `None` if it does not converge.
    pub fn eigenvalues(&self) -> Option<Vec<Complex64>> {
        let n = self.a_r.nrows();
        let schur =
            nalgebra::linalg::Schur::try_new(self.a_r.clone(), f64::EPSILON, 1000 * n.max(1))?;
        Some(schur.complex_eigenvalues().iter().copied().collect())
    }

    /// Matignon's stability test: stable iff every eigenvalue has `|arg mu| > pi / (2m)`
    /// (`None` if the eigenvalues could not be computed).
    pub fn is_stable(&self) -> Option<bool> {
        let lim = std::f64::consts::PI / (2.0 * self.order_denominator as f64);
        Some(self.eigenvalues()?.iter().all(|mu| mu.arg().abs() > lim))
    }

    /// The physical poles `s = mu^m` for the eigenvalues on the principal sheet,
    /// `|arg mu| < pi/m` (every eigenvalue for `m = 1`, where `s^alpha = s` has no cut and a
    /// negative real eigenvalue is an overdamped pole), sorted by damped frequency, upper half plane and real axis only.
    /// Poles at the origin (a free rigid mode: no joint spring) come out of the eigenvalue
    /// solver as a scattered cluster of tiny `mu` (a Jordan block); they are reported once, as
    /// `s = 0`.
    pub fn poles(&self) -> Option<Vec<Pole>> {
        let m = self.order_denominator as f64;
        let lim = std::f64::consts::PI / m;
        let all: Vec<Complex64> = self
            .eigenvalues()?
            .into_iter()
            .map(|mu| mu.powf(m))
            .collect();
        let scale = all.iter().fold(1.0f64, |a, s| a.max(s.norm()));
        let mut origin = false;
        let mut out: Vec<Pole> = Vec::new();
        for mu in self.eigenvalues()? {
            let s = mu.powf(m);
            if s.norm() <= 1e-8 * scale {
                origin = true;
            } else if (m == 1.0 || mu.arg().abs() < lim - 1e-12)
                && s.im >= -1e-9 * s.norm().max(1.0)
            {
                out.push(Pole { s });
            }
        }
        if origin {
            out.push(Pole {
                s: Complex64::new(0.0, 0.0),
            });
        }
        out.sort_by(|a, b| a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re)));
        Some(out)
    }
}

/// The closed loop of a continuous, unsaturated controller in the commensurate form of its
/// arm ([`CommensurateStateSpace::close`], `statespace --closed-loop` on a fractional damper):
/// `D^{1/m} X = A_r X + b r`, `y = C X`, `r` the hub-angle reference,
/// `y = [theta, w(L), w(L) - L theta]`.
#[derive(Clone, Debug, PartialEq)]
pub struct CommensurateLoop {
    /// `k` of `alpha = k/m`.
    pub order_numerator: u32,
    /// `m`: the base order is `1/m`.
    pub order_denominator: u32,
    /// `A_r` of the loop.
    pub a_r: DMatrix<f64>,
    /// The reference input `b`.
    pub b: DVector<f64>,
    /// `C`, `3 x states`.
    pub c: DMatrix<f64>,
    /// The arm's states, then (with an integrator) `z, D^1/m z, ..., D^(m-1)/m z`.
    pub state_names: Vec<String>,
}

impl CommensurateStateSpace {
    /// Close `ctl` (continuous, unsaturated; its gains `K = [K_q, K_v]` on the modal state
    /// `[q, dq]`, `theta = hub . q`) around this arm, in its own commensurate form (MODEL.md
    /// section 6 on seed 000's state): with the torque `tau = k_r r - K_q q - K_v q' + k_i z`,
    /// `K_q,i` enters slot 0 (`q_i`) and `K_v,i + b_e b_i` slot `m` (`q_i' = D^1 q_i`, a state
    /// of the chain; `b_e` the hub damping the arm does not carry,
    /// [`Controller::hub_damping`]) of mode `i`: `A_r - b K_r^T`. An integral gain adds the
    /// chain `z_j = D^{j/m} z`, `j = 0..m-1`, with `D^{1/m} z_j = z_{j+1}` and
    /// `D^{1/m} z_{m-1} = z' = r - theta`, and `k_i b` on `z_0`. The reference enters as
    /// `k_r b` plus 1 on `z_{m-1}`. `C` has rows `hub`, the tip row `c` and `c - length hub`
    /// in the slots 0. The poles are the principal-sheet eigenvalues `mu` (`|arg mu| < pi/m`)
    /// mapped to `s = mu^m`, as for the open loop (Matignon).
    pub fn close(&self, ctl: &Controller, length: f64) -> CommensurateLoop {
        let m = self.order_denominator as usize;
        let per = 2 * m;
        let base = self.a_r.nrows();
        let modes = base / per;
        let integrator = ctl.integral_gain != 0.0;
        let size = base + if integrator { m } else { 0 };
        let mut a = DMatrix::zeros(size, size);
        a.view_mut((0, 0), (base, base)).copy_from(&self.a_r);
        let gain = |k: usize| ctl.state_gain.get(k).copied().unwrap_or(0.0);
        for i in 0..modes {
            let kq = gain(i);
            let kv = gain(modes + i) + ctl.hub_damping * ctl.hub.get(i).copied().unwrap_or(0.0);
            for r in 0..base {
                a[(r, per * i)] -= self.b[r] * kq;
                a[(r, per * i + m)] -= self.b[r] * kv;
            }
        }
        let mut b = DVector::zeros(size);
        for r in 0..base {
            b[r] = ctl.reference_gain * self.b[r];
        }
        let mut names = self.state_names.clone();
        if integrator {
            for j in 0..m - 1 {
                a[(base + j, base + j + 1)] = 1.0;
            }
            for (i, h) in ctl.hub.iter().enumerate().take(modes) {
                a[(base + m - 1, per * i)] = -h;
            }
            for r in 0..base {
                a[(r, base)] = ctl.integral_gain * self.b[r];
            }
            b[base + m - 1] = 1.0;
            names.extend((0..m).map(|j| {
                if j == 0 {
                    "z".to_owned()
                } else {
                    let (num, den) = reduce(j, m);
                    format!("D^{num}/{den} z")
                }
            }));
        }
        let mut c = DMatrix::zeros(3, size);
        for i in 0..modes {
            let (hub, tip) = (ctl.hub.get(i).copied().unwrap_or(0.0), self.c[per * i]);
            c[(0, per * i)] = hub;
            c[(1, per * i)] = tip;
            c[(2, per * i)] = tip - length * hub;
        }
        CommensurateLoop {
            order_numerator: self.order_numerator,
            order_denominator: self.order_denominator,
            a_r: a,
            b,
            c,
            state_names: names,
        }
    }
}
