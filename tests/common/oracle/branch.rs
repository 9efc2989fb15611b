//! The branch-cut term of the step response for `alpha < 1` (MODEL.md section 4).
//!
//! # Derivation
//!
//! The step response is the Bromwich integral `y(t) = (1/2 pi i) ∫_{c - i inf}^{c + i inf}
//! e^{st} H(s) ds` with `H(s) = Y(s)/s`. `H` is analytic in the plane cut along the negative real
//! axis except at the poles `s_k`; for `t > 0` the contour closes to the left (Jordan's lemma:
//! `H -> 0` uniformly as `|s| -> inf`) around the cut: along its upper side `s = r e^{i pi}`
//! inwards, a small clockwise circle `|s| = eps`, and its lower side `s = r e^{-i pi}` outwards.
//! The closed contour encircles the poles counter-clockwise, so
//! ```text
//! y(t) = sum_k Res_{s_k} e^{st} H  -  (1/2 pi i) [upper + circle + lower].
//! upper + lower = ∫_0^inf e^{-rt} [H(r e^{i pi}) - H(r e^{-i pi})] dr = -2i ∫_0^inf e^{-rt} Im H(r e^{-i pi}) dr
//! ```
//! (`ds = -dr` on both sides; `H(conj s) = conj H(s)` since the system is real). On the small
//! circle `H = Y(0)/s + O(|s|^{alpha - 1})`: it gives `-2 pi i Y(0)` plus `O(eps^alpha) -> 0`.
//! Hence
//! ```text
//! y(t) = Y(0) + sum_k Res_{s_k} e^{st} Y(s)/s + (1/pi) ∫_0^inf e^{-rt} Im[ Y(r e^{-i pi}) / (r e^{-i pi}) ] dr
//!      = Y(0) + sum_k ...  -  (1/pi) ∫_0^inf e^{-rt} Im Y(r e^{-i pi}) / r  dr.
//! ```
//! On the cut `s = -r`: `D_i(-r) = r^2 - 2 xi_i omega_i r + omega_i^2 > 0` (`xi_i < 1`), so `G`
//! and `G_tip` are real, `G > 0`, and only `s^alpha = r^alpha e^{-i pi alpha}` is complex:
//! `Y_theta = 1/(1/G + K)`, `Im Y_theta = d r^alpha sin(pi alpha) / |1/G + K|^2`,
//! `Y_tip = (G_tip/G) Y_theta`, `Y_torque = (1/G) Y_theta`. These are evaluated in the forms given,
//! free of cancellation (also as `alpha -> 1`, where `sin(pi alpha) -> 0`).
//!
//! # Behaviour of the integrand `f(r) = -(1/pi) Im Y(-r)/r` and the quadrature
//!
//! * `r -> 0`: `f ~ f_0 r^{alpha - 1}` (integrable; for the hub angle `f_0 = -d sin(pi alpha) /
//!   (pi c^2)`). Below `r_lo` the integral is taken as `r_lo f(r_lo) / alpha` (the leading
//!   power), relative error `O(r_lo^alpha + r_lo t)`; `r_lo` is chosen so that this error is
//!   below `1e-17` of the output scale.
//! * `r -> inf`: `f = O(r^{alpha - 5})` (angle, tip), `O(r^{alpha - 3})` (torque); the range
//!   stops at `r_hi` where `r |f|` has fallen below `1e-18` of the scale for two decades; the
//!   neglected tail `r_hi |f(r_hi)| / (p - 1) <= r_hi |f(r_hi)|` (`f ~ r^{-p}`, `p >= 3 - alpha`)
//!   is added to the error estimate.
//! * between: geometric panels, 4 per decade, each with 16-point Gauss-Legendre. On a panel
//!   `[a, 1.78 a]` the nearest singularity of `r^{alpha-1}` (at 0) lies 2.7 half-widths from the
//!   centre, so the 16-point rule converges like `rho^{-32}`, `rho ≈ 5.2` (~1e-23); the factor
//!   `e^{-rt}` stays resolved (`(r_b - r_a) t / 2 < 15` wherever `e^{-r_a t} > 1e-17`). Each
//!   panel is compared with the 8-point rule and bisected (geometrically) while they differ by
//!   more than `1e-16` of the scale; the sum of the differences, `|I_8 - I_16|`, is reported as
//!   the error estimate (an upper estimate: it is the error of the 8-point rule).

use flexlink::poles::Plant;
use flexlink::quadrature::gauss_legendre;
use num_complex::Complex64;

/// Nodes, weighted integrand values, and error estimate of the branch-cut integral.
#[derive(Clone, Debug)]
pub struct BranchCut {
    /// Quadrature nodes `r_k` (ascending).
    nodes: Vec<f64>,
    /// `w_k f(r_k)` for the three outputs.
    wf: Vec<[f64; 3]>,
    /// `∫_0^{r_lo} f dr` (leading power law), for the three outputs.
    low_tail: [f64; 3],
    /// Estimated absolute error for each output.
    pub error: [f64; 3],
}

/// `f(r) = -(1/pi) Im Y(r e^{-i pi}) / r` for `[theta, tip, torque]`.
pub fn integrand(plant: &Plant, r: f64) -> [f64; 3] {
    // G = sum beta_i / D_i(-r) is accumulated as (dmin / G, G_tip / G) with dmin = min_i D_i, so
    // that nothing overflows when r^2 (the rigid mode's D) underflows.
    let den = |i: usize| r * r - plant.two_xi_omega[i] * r + plant.omega2[i];
    let dmin = (0..plant.modes()).map(den).fold(f64::INFINITY, f64::min);
    let (mut h, mut ht) = (0.0, 0.0);
    for i in 0..plant.modes() {
        let di = den(i);
        let q = if di == dmin { 1.0 } else { dmin / di };
        h += plant.beta[i] * q;
        ht += plant.gamma[i] * q;
    }
    let ginv = dmin / h;
    let gt = ht / h; // G_tip / G
    let k = plant.c
        + plant.d * Complex64::from_polar(r.powf(plant.alpha), -std::f64::consts::PI * plant.alpha);
    let y = 1.0 / (ginv + k);
    let scale = -1.0 / (std::f64::consts::PI * r);
    [scale * y.im, scale * gt * y.im, scale * ginv * y.im]
}

impl BranchCut {
    /// Build the quadrature for a plant with `alpha < 1`; `scale` is the magnitude of each
    /// output (for the tolerances).
    pub fn new(plant: &Plant, scale: [f64; 3]) -> BranchCut {
        let alpha = plant.alpha;
        let tiny = |v: [f64; 3], r: f64, factor: f64, tol: f64| {
            (0..3).all(|o| (r * v[o]).abs() * factor <= tol * scale[o])
        };
        // lower end: r f(r)/alpha * r^alpha below 1e-17 of the scale (and r_lo <= 1e-12, so that e^{-r t} = 1 below it for any practical t)
        let mut r_lo: f64 = 1e-12;
        while r_lo > 1e-250 {
            let v = integrand(plant, r_lo);
            if tiny(v, r_lo, r_lo.powf(alpha) / alpha, 1e-17) && tiny(v, r_lo, 1.0, 1e-2) {
                break;
            }
            r_lo *= 0.1;
        }
        // upper end: r |f| below 1e-18 of the scale at two successive decades
        let mut r_hi = (plant.outer_radius() * 10.0).max(1.0);
        let mut quiet = 0;
        while quiet < 2 && r_hi < 1e250 {
            let v = integrand(plant, r_hi);
            if tiny(v, r_hi, 1.0, 1e-18) {
                quiet += 1;
            } else {
                quiet = 0;
            }
            r_hi *= 10.0;
        }
        let v_lo = integrand(plant, r_lo);
        let low_tail = [0, 1, 2].map(|o| r_lo * v_lo[o] / alpha);
        let v_hi = integrand(plant, r_hi);
        let mut error =
            [0, 1, 2].map(|o| (r_hi * v_hi[o]).abs() + (low_tail[o] * r_lo.powf(alpha)).abs());

        let (x16, w16) = gauss_legendre(16);
        let (x8, w8) = gauss_legendre(8);
        let decades = (r_hi / r_lo).log10();
        let panels = (4.0 * decades).ceil() as usize;
        let ratio = (r_hi / r_lo).powf(1.0 / panels as f64);
        let mut nodes = Vec::new();
        let mut wf = Vec::new();
        let mut stack: Vec<(f64, f64, u32)> = (0..panels)
            .rev()
            .map(|p| {
                (
                    r_lo * ratio.powi(p as i32),
                    r_lo * ratio.powi(p as i32 + 1),
                    0,
                )
            })
            .collect();
        while let Some((a, b, depth)) = stack.pop() {
            let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
            let mut i16 = [0.0; 3];
            let mut local_nodes = Vec::with_capacity(16);
            let mut local_wf = Vec::with_capacity(16);
            for (x, w) in x16.iter().zip(&w16) {
                let r = mid + half * x;
                let v = integrand(plant, r);
                let wr = half * w;
                local_nodes.push(r);
                local_wf.push(v.map(|f| wr * f));
                for o in 0..3 {
                    i16[o] += wr * v[o];
                }
            }
            let mut i8 = [0.0; 3];
            for (x, w) in x8.iter().zip(&w8) {
                let v = integrand(plant, mid + half * x);
                for o in 0..3 {
                    i8[o] += half * w * v[o];
                }
            }
            let ok = (0..3).all(|o| (i16[o] - i8[o]).abs() <= 1e-16 * scale[o]);
            if ok || depth >= 12 {
                for o in 0..3 {
                    error[o] += (i16[o] - i8[o]).abs();
                }
                nodes.extend(local_nodes);
                wf.extend(local_wf);
            } else {
                let g = (a * b).sqrt();
                stack.push((g, b, depth + 1));
                stack.push((a, g, depth + 1));
            }
        }
        BranchCut {
            nodes,
            wf,
            low_tail,
            error,
        }
    }

    /// `∫_0^inf e^{-rt} f(r) dr` for the three outputs, `t >= 0`.
    pub fn at(&self, t: f64) -> [f64; 3] {
        let mut sum = self.low_tail;
        // e^{-60} ~ 1e-26: later nodes contribute nothing at double precision
        let cut = if t > 0.0 { 60.0 / t } else { f64::INFINITY };
        for (r, wf) in self.nodes.iter().zip(&self.wf) {
            if *r > cut {
                break;
            }
            let e = (-r * t).exp();
            sum[0] += wf[0] * e;
            sum[1] += wf[1] * e;
            sum[2] += wf[2] * e;
        }
        sum
    }

    /// Number of quadrature nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
}
