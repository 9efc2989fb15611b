//! Exact Euler-Bernoulli modes against answers computed another way: textbook tables, the plain
//! closed-form frequency equations solved here by bisection, the finite-element model (with its
//! convergence rate), a Wittrick-Williams count, Gauss-Legendre inner products, and the seed 000
//! Table 1 erratum (MODEL.md section 5).

use flexlink::beam::{Link, RootBoundary, Theory};
use flexlink::fem;
use flexlink::modes::{eb, Method, ModeSet, ModeShape};
use flexlink::quadrature::composite;
use std::f64::consts::PI;

/// The seed arm's beam (seed 000): L = 0.96 m, aluminium rho = 2710 kg/m^3, strip 38.0208 mm x
/// 1.6 mm (A = 6.08332e-5 m^2). E = 70 GPa is assumed (the paper gives none); `lambda L` does not
/// depend on E I.
fn arm(root: RootBoundary, hub_inertia: f64, tip_mass: f64, tip_inertia: f64) -> Link {
    Link {
        length: 0.96,
        density: 2710.0,
        youngs_modulus: 70e9,
        area: 6.08332e-5,
        second_moment: 0.0380208 * 0.0016f64.powi(3) / 12.0,
        shear_modulus: 26e9,
        shear_coefficient: 0.85,
        theory: Theory::EulerBernoulli,
        hub_inertia,
        tip_mass,
        tip_inertia,
        root,
    }
}

/// `mu L`, `mu L^3` of [`arm`].
fn mu_l() -> f64 {
    2710.0 * 6.08332e-5 * 0.96
}
fn mu_l3() -> f64 {
    mu_l() * 0.96 * 0.96
}

/// A pinned hub and tip payload of comparable size to the beam: eta_h = 0.5, m = 0.8,
/// eta_p = 0.05 (MODEL.md section 1 groups).
fn loaded(root: RootBoundary) -> Link {
    arm(root, 0.5 * mu_l3(), 0.8 * mu_l(), 0.05 * mu_l3())
}

/// Bisection to full precision: stops when the midpoint is one of the ends.
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let mut fa = f(a);
    assert!(fa * f(b) <= 0.0, "no sign change on [{a}, {b}]");
    loop {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            return m;
        }
        let fm = f(m);
        if fm == 0.0 {
            return m;
        }
        if (fm < 0.0) == (fa < 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
}

fn betas(set: &ModeSet) -> Vec<f64> {
    set.modes
        .iter()
        .map(|m| m.lambda * set.link.length)
        .collect()
}

/// The full inner product of MODEL.md section 1 (EB: no rotary inertia term) by composite
/// Gauss-Legendre with panels no wider than `1 / lambda_max` and 20 points each: the integrand
/// is entire and varies on the scale `1 / lambda`, so the rule (exact to degree 39 per panel)
/// is exact to round-off.
fn inner(link: &Link, u: &ModeShape, v: &ModeShape, lambda_max: f64) -> f64 {
    let l = link.length;
    let panels = ((lambda_max * l).ceil() as usize).max(4);
    let (x, w) = composite(0.0, l, panels, 20);
    let mu = link.mass_per_length();
    let integral: f64 = x
        .iter()
        .zip(&w)
        .map(|(&x, &w)| w * mu * u.eval(x).phi * v.eval(x).phi)
        .sum();
    let (u0, v0, ul, vl) = (u.eval(0.0), v.eval(0.0), u.eval(l), v.eval(l));
    integral
        + link.hub_inertia * u0.psi * v0.psi
        + link.tip_mass * ul.phi * vl.phi
        + link.tip_inertia * ul.psi * vl.psi
}

#[test]
fn textbook_pinned_free_and_clamped_free() {
    // Blevins, "Formulas for natural frequency and mode shape", Table 8-1, to 10 decimals:
    // rounding is <= 5e-11 absolute, far inside the 1e-9 relative of the acceptance criterion.
    let pinned = eb::solve(&arm(RootBoundary::Pinned, 0.0, 0.0, 0.0), 3, 0.0).unwrap();
    assert_eq!(pinned.method, Method::Exact);
    assert!(pinned.has_rigid_mode());
    assert!(matches!(pinned.modes[0].shape, ModeShape::Rigid { scale } if scale == 1.0));
    assert_eq!(pinned.modes[0].omega, 0.0);
    let b = betas(&pinned);
    for (got, want) in b[1..]
        .iter()
        .zip([3.9266023120, 7.0685827456, 10.2101761228])
    {
        assert!(
            (got - want).abs() < 1e-9 * want,
            "pinned-free {got} vs {want}"
        );
    }
    let clamped = eb::solve(&arm(RootBoundary::Clamped, 0.0, 0.0, 0.0), 3, 0.0).unwrap();
    assert_eq!(clamped.modes.len(), 3);
    for (got, want) in betas(&clamped)
        .iter()
        .zip([1.8751040687, 4.6940911330, 7.8547574382])
    {
        assert!(
            (got - want).abs() < 1e-9 * want,
            "clamped-free {got} vs {want}"
        );
    }
}

#[test]
fn hundred_modes_against_plain_closed_forms() {
    // Pinned-free: tan b = tanh b, written sin b - cos b tanh b = 0 (bounded, no overflow), one
    // root in each [n pi, n pi + pi/2]. Clamped-free: cos b cosh b = -1 written
    // cos b + 1/cosh b = 0, one root in each [(n-1) pi, n pi]. Bisection gives them to the last
    // bit (the functions have slope ~1 at the roots), so the 1e-12 relative asked of the solver
    // is what is tested.
    let n = 100;
    let mut worst: f64 = 0.0;
    let pinned = eb::solve(&arm(RootBoundary::Pinned, 0.0, 0.0, 0.0), n, 0.0).unwrap();
    assert_eq!(pinned.modes.len(), n + 1);
    for (i, got) in betas(&pinned)[1..].iter().enumerate() {
        let k = (i + 1) as f64;
        let want = bisect(|b| b.sin() - b.cos() * b.tanh(), k * PI, k * PI + PI / 2.0);
        worst = worst.max((got - want).abs() / want);
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "mode {k}: {got} vs {want}"
        );
    }
    let clamped = eb::solve(&arm(RootBoundary::Clamped, 0.0, 0.0, 0.0), n, 0.0).unwrap();
    assert_eq!(clamped.modes.len(), n);
    for (i, got) in betas(&clamped).iter().enumerate() {
        let k = (i + 1) as f64;
        let want = bisect(|b| b.cos() + 1.0 / b.cosh(), (k - 1.0) * PI, k * PI);
        worst = worst.max((got - want).abs() / want);
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "mode {k}: {got} vs {want}"
        );
    }
    eprintln!("plain modes: worst relative deviation {worst:.2e}");
}

#[test]
fn hundred_loaded_modes_against_closed_forms() {
    // With a tip mass m = M_p / (mu L) the plain equations are still closed forms:
    // pinned root (MODEL.md section 5, erratum 1), divided by cosh b:
    //   sin b - cos b tanh b + 2 m b sin b tanh b = 0, one root in each (n pi, n pi + pi/2);
    // clamped root (Blevins Table 8-1 / derived from phi = A (cosh - cos) + B (sinh - sin)):
    //   1 + cos b cosh b + m b (cos b sinh b - sin b cosh b) = 0, divided by cosh b, with the
    //   sign (-1)^k at b = k pi, so one root in each ((k-1) pi, k pi).
    // Both bisected to the last bit; the solver must match to 1e-12 relative for 100 modes.
    let mut worst: f64 = 0.0;
    for m in [0.05, 1.263714, 40.0] {
        let link = arm(RootBoundary::Pinned, 0.0, m * mu_l(), 0.0);
        let b = betas(&eb::solve(&link, 100, 0.0).unwrap());
        for n in 1..=100 {
            let np = n as f64 * PI;
            let want = bisect(
                |b| b.sin() - b.cos() * b.tanh() + 2.0 * m * b * b.sin() * b.tanh(),
                np + 1e-300_f64.max(np * f64::EPSILON),
                np + PI / 2.0,
            );
            worst = worst.max((b[n] - want).abs() / want);
            assert!((b[n] - want).abs() <= 1e-12 * want, "pinned m {m} mode {n}");
        }
        let link = arm(RootBoundary::Clamped, 0.0, m * mu_l(), 0.0);
        let b = betas(&eb::solve(&link, 100, 0.0).unwrap());
        for k in 1..=100 {
            let kf = k as f64;
            let want = bisect(
                |b| 1.0 / b.cosh() + b.cos() + m * b * (b.cos() * b.tanh() - b.sin()),
                (kf - 1.0) * PI,
                kf * PI,
            );
            worst = worst.max((b[k - 1] - want).abs() / want);
            assert!(
                (b[k - 1] - want).abs() <= 1e-12 * want,
                "clamped m {m} mode {k}: {} vs {want}",
                b[k - 1]
            );
        }
    }
    eprintln!("loaded modes: worst relative deviation {worst:.2e}");
}

/// FE frequencies of `link` with `elements` elements, `count` flexible modes.
fn fe_omegas(link: &Link, count: usize, c: f64, elements: usize) -> Vec<f64> {
    let set = fem::solve(link, count, c, elements).unwrap();
    assert_eq!(set.method, Method::Fem);
    set.modes.iter().map(|m| m.omega).collect()
}

#[test]
fn finite_elements_converge_to_exact_at_fourth_order() {
    // Hermite cubics with consistent mass: Rayleigh-Ritz upper bounds whose error falls as h^4,
    // e = C h^4 (1 + O((lambda h)^2)). Doubling the elements divides it by 16 (1 + O((lambda h)^2));
    // with lambda h <= 0.5 on the pairs tested the factor stays within 16 (1 +- 0.2).
    let cases = [
        (loaded(RootBoundary::Pinned), 0.0),
        (loaded(RootBoundary::Clamped), 0.0),
        (loaded(RootBoundary::Pinned), 5.0),
    ];
    for (link, c) in &cases {
        let exact: Vec<f64> = eb::solve(link, 3, *c)
            .unwrap()
            .modes
            .iter()
            .map(|m| m.omega)
            .collect();
        let meshes = [8usize, 16, 32, 64];
        let fe: Vec<Vec<f64>> = meshes.iter().map(|&n| fe_omegas(link, 3, *c, n)).collect();
        for (k, &w) in exact.iter().enumerate() {
            if w == 0.0 {
                assert_eq!(fe[0][k], 0.0);
                continue;
            }
            let errs: Vec<f64> = fe.iter().map(|f| (f[k] - w) / w).collect();
            for (e, n) in errs.iter().zip(meshes) {
                // Upper bound up to round-off of the dense eigensolver (~1e-13 relative).
                assert!(*e > -1e-12, "mode {k} with {n} elements below exact: {e}");
            }
            let beta = w.sqrt()
                * (link.mass_per_length() / link.flexural_rigidity()).powf(0.25)
                * link.length;
            for i in 0..meshes.len() - 1 {
                let lambda_h = beta / meshes[i] as f64;
                // Above 1e-11 the error is discretisation, not round-off.
                if lambda_h <= 0.5 && errs[i + 1] > 1e-11 {
                    let ratio = errs[i] / errs[i + 1];
                    eprintln!(
                        "root {:?} c {c} mode {k} N {}->{}: err {:.3e} ratio {ratio:.3}",
                        link.root,
                        meshes[i],
                        meshes[i + 1],
                        errs[i + 1]
                    );
                    assert!((ratio - 16.0).abs() < 3.2, "mode {k}: ratio {ratio}");
                }
            }
            // 64 elements: error below 1e-8 for these low modes (C (lambda h)^4 with
            // lambda h < 0.2 and C < 1e-2 from the ratios above).
            assert!(errs[3] < 1e-7, "mode {k}: {}", errs[3]);
        }
    }
}

#[test]
fn root_count_matches_finite_elements() {
    // Count of natural frequencies below omega: exact solver, Wittrick-Williams, and a fine FE
    // model (Rayleigh-Ritz upper bounds within ~1e-4 relative for the 15 lowest modes at 120
    // elements, lambda h < 0.4) at the midpoints between consecutive exact frequencies.
    for (link, c) in [
        (loaded(RootBoundary::Pinned), 0.0),
        (loaded(RootBoundary::Clamped), 0.0),
        (loaded(RootBoundary::Pinned), 50.0),
        (arm(RootBoundary::Pinned, 0.0, 0.2, 0.0), 0.0),
    ] {
        let exact = eb::solve(&link, 16, c).unwrap();
        let fe = fem::solve(&link, 30, c, 120).unwrap();
        let w: Vec<f64> = exact.modes.iter().map(|m| m.omega).collect();
        for k in 0..15 {
            let probe = if w[k] == 0.0 {
                0.5 * w[k + 1]
            } else {
                (w[k] * w[k + 1]).sqrt()
            };
            let n_exact = w.iter().filter(|&&x| x < probe).count();
            let n_fe = fe.modes.iter().filter(|m| m.omega < probe).count();
            let n_ww = eb::count_below(&link, c, probe).unwrap();
            assert_eq!(n_exact, k + 1);
            assert_eq!(n_fe, n_exact, "{:?} c {c} at {probe}", link.root);
            assert_eq!(n_ww, n_exact);
        }
    }
}

#[test]
fn shapes_agree_with_finite_elements() {
    // FE eigenvectors converge at fourth order too (L2 / nodal error O(h^4) for cubic elements):
    // on the nodes of the coarsest mesh the largest deviation from the exact shape (same
    // normalisation and sign convention) must fall by ~16 when the elements double; asserted
    // > 12 (order > 3.5) while the error is above the round-off floor of the FE eigenvectors
    // (inverse iteration with K - s M, whose condition grows as 1 / h^4: eps * 250 / h^4 ~ 1e-9
    // at 64 elements), i.e. where the finer error exceeds 1e-9.
    for link in [loaded(RootBoundary::Pinned), loaded(RootBoundary::Clamped)] {
        let exact = eb::solve(&link, 4, 0.0).unwrap();
        let amp = (link.modal_mass() / (link.mass_per_length() * link.length)).sqrt();
        let meshes = [8usize, 16, 32, 64];
        let errs: Vec<Vec<f64>> = meshes
            .iter()
            .map(|&n| {
                let fe = fem::solve(&link, 4, 0.0, n).unwrap();
                exact
                    .modes
                    .iter()
                    .zip(&fe.modes)
                    .map(|(a, b)| {
                        // Sign convention: Phi'(0) > 0 (pinned), Phi(L) > 0 (clamped).
                        let key = |m: &flexlink::modes::Mode| match link.root {
                            RootBoundary::Pinned => m.root_rotation(),
                            RootBoundary::Clamped => m.shape.eval(link.length).phi,
                        };
                        assert!(key(a) > 0.0 && key(b) > 0.0);
                        (0..=8)
                            .map(|i| {
                                let x = link.length * i as f64 / 8.0;
                                let (pa, pb) = (a.shape.eval(x), b.shape.eval(x));
                                ((pa.phi - pb.phi).abs() / amp)
                                    .max((pa.psi - pb.psi).abs() * link.length / amp)
                            })
                            .fold(0.0, f64::max)
                    })
                    .collect()
            })
            .collect();
        for k in 0..exact.modes.len() {
            for i in 0..meshes.len() - 1 {
                let (e0, e1) = (errs[i][k], errs[i + 1][k]);
                if e1 > 1e-9 {
                    eprintln!(
                        "shape {:?} mode {k} N {}->{}: {e1:.2e} ratio {:.2}",
                        link.root,
                        meshes[i],
                        meshes[i + 1],
                        e0 / e1
                    );
                    assert!(e0 / e1 > 12.0, "mode {k}: {e0} -> {e1}");
                }
            }
            // Over three doublings: at least 12^3 down, or at the floor.
            assert!(
                errs[3][k] <= errs[0][k] / 1728.0 + 1e-9,
                "mode {k}: {:?}",
                errs.iter().map(|e| e[k]).collect::<Vec<_>>()
            );
        }
    }
}

#[test]
fn orthonormal_under_the_full_inner_product() {
    // <Phi_i, Phi_j> = J delta_ij to 1e-10 (quadrature and closed-form normalisation are
    // independent; both are exact to round-off, ~1e-14 here).
    let cases = [
        (loaded(RootBoundary::Pinned), 0.0),
        (loaded(RootBoundary::Clamped), 0.0),
        (loaded(RootBoundary::Pinned), 50.0),
        (arm(RootBoundary::Pinned, 0.0, 0.0, 0.0), 0.0),
    ];
    let mut worst: f64 = 0.0;
    for (link, c) in &cases {
        let set = eb::solve(link, 30, *c).unwrap();
        let j = set.modal_mass;
        assert_eq!(j, link.modal_mass());
        let lmax = set.modes.last().unwrap().lambda;
        for (i, a) in set.modes.iter().enumerate() {
            for (k, b) in set.modes.iter().enumerate().skip(i) {
                let g = inner(link, &a.shape, &b.shape, lmax) / j;
                let want = if i == k { 1.0 } else { 0.0 };
                worst = worst.max((g - want).abs());
                assert!(
                    (g - want).abs() < 1e-10,
                    "{:?} c {c} <{i},{k}> = {g}",
                    link.root
                );
            }
        }
        // Finite elements: the same normalisation.
        let fe = fem::solve(link, 5, *c, 40).unwrap();
        for m in &fe.modes {
            let g = inner(link, &m.shape, &m.shape, 40.0 / link.length) / j;
            assert!((g - 1.0).abs() < 1e-10, "FE norm {g}");
        }
    }
    eprintln!("orthonormality: worst |<i,j>/J - delta_ij| = {worst:.2e}");
    // The rigid mode Phi = x: mu L^3/3 + J_h + M_p L^2 + J_p = J.
    let link = loaded(RootBoundary::Pinned);
    let rigid = ModeShape::Rigid { scale: 1.0 };
    let g = inner(&link, &rigid, &rigid, 1.0);
    assert!((g - link.modal_mass()).abs() < 1e-14 * link.modal_mass());
}

#[test]
fn shapes_satisfy_every_boundary_condition() {
    // Each condition is one row of the scaled boundary matrix, divided by 1 + |coefficient|
    // (g = beta^3 eta_h, p = beta^3 eta_p, r = beta m). The null vector leaves a residual of
    // order sigma_min ~ eps * beta per scaled row (eps from the SVD, beta from the root's own
    // round-off, |dD/dbeta| ~ 1). Unscaled and relative to the terms that must cancel, the
    // residual is then below a few eps (1 + beta) (1 + coefficient): asserted with factor 16.
    let eps = f64::EPSILON;
    let mut worst: f64 = 0.0;
    for (link, c) in [
        (loaded(RootBoundary::Pinned), 0.0),
        (loaded(RootBoundary::Pinned), 20.0),
        (loaded(RootBoundary::Clamped), 0.0),
        (arm(RootBoundary::Clamped, 0.0, 1e3 * mu_l(), 0.0), 0.0),
    ] {
        let set = eb::solve(&link, 100, c).unwrap();
        let (l, ei) = (link.length, link.flexural_rigidity());
        let mu = link.mass_per_length();
        for m in &set.modes {
            let ModeShape::EulerBernoulli(s) = &m.shape else {
                continue;
            };
            let w2 = m.omega * m.omega;
            let [p0, d0, dd0, _] = s.derivatives(0.0);
            let [pl, dl, ddl, dddl] = s.derivatives(l);
            let lam = m.lambda;
            let beta = lam * l;
            let amp = (link.modal_mass() / (mu * l)).sqrt();
            let mut check = |lhs: f64, rhs: f64, scale: f64, coef: f64, what: &str| {
                let r = (lhs - rhs).abs() / (lhs.abs() + rhs.abs() + scale);
                let bound = eps * (1.0 + beta) * (1.0 + coef);
                worst = worst.max(r / bound);
                assert!(
                    r <= 16.0 * bound,
                    "{what}: {lhs} vs {rhs} (lambda L {beta})"
                );
            };
            check(p0, 0.0, amp, 0.0, "root displacement");
            match link.root {
                RootBoundary::Pinned => check(
                    ei * dd0,
                    (c - w2 * link.hub_inertia) * d0,
                    ei * lam * lam * amp,
                    (c * l / ei / beta - beta.powi(3) * link.hub_inertia / (mu * l.powi(3))).abs(),
                    "root moment",
                ),
                RootBoundary::Clamped => check(d0, 0.0, lam * amp, 0.0, "root slope"),
            }
            check(
                ei * ddl,
                w2 * link.tip_inertia * dl,
                ei * lam * lam * amp,
                beta.powi(3) * link.tip_inertia / (mu * l.powi(3)),
                "tip moment",
            );
            check(
                -ei * dddl,
                w2 * link.tip_mass * pl,
                ei * lam.powi(3) * amp,
                beta * link.tip_mass / (mu * l),
                "tip shear",
            );
        }
    }
    eprintln!("boundary residuals: worst {worst:.2} x eps (1 + beta) (1 + coefficient)");
}

#[test]
fn heavy_tip_mass_tends_to_n_pi() {
    // Pinned root, no hub inertia: MODEL.md section 5 erratum 1,
    // sin b cosh b - cos b sinh b + 2 m b sin b sinh b = 0, i.e. with b = n pi + d exactly
    // tan d (1 + 2 m b tanh b) = tanh b: d -> 0 like 1 / (2 m n pi). Seed 000's Table 1
    // (0, pi, 2 pi, 3 pi) is this infinitely heavy limit, not the paper's arm.
    for m in [1e2, 1e4, 1e6] {
        let link = arm(RootBoundary::Pinned, 0.0, m * mu_l(), 0.0);
        let b = betas(&eb::solve(&link, 3, 0.0).unwrap());
        assert_eq!(b[0], 0.0);
        for (n, &bn) in b.iter().enumerate().skip(1) {
            let np = n as f64 * PI;
            let d = bn - np;
            let t = bn.tanh();
            let want = (t / (1.0 + 2.0 * m * bn * t)).atan();
            assert!((d - want).abs() < 1e-12 * bn, "m {m} n {n}: {d} vs {want}");
            assert!(d > 0.0 && d < 1.0 / (2.0 * m * np), "m {m} n {n}: {d}");
        }
    }
}

#[test]
fn paper_arm_against_the_corrected_seed_equation() {
    // Seed 000's arm: L = 0.96 m, rho = 2710, a = 6.08332e-5 m^2, tip mass 0.2 kg, no hub
    // inertia, pinned, free joint. Independent roots of the corrected equation (erratum 1),
    // divided by cosh b: sin b - cos b tanh b + 2 (M_p / (mu L)) b sin b tanh b = 0; one root
    // in each (n pi, n pi + pi/2) (the tip mass pulls tan = tanh roots towards n pi).
    let link = arm(RootBoundary::Pinned, 0.0, 0.2, 0.0);
    let m = 0.2 / mu_l();
    let set = eb::solve(&link, 6, 0.0).unwrap();
    let b = betas(&set);
    for n in 1..=6 {
        let np = n as f64 * PI;
        let want = bisect(
            |b| b.sin() - b.cos() * b.tanh() + 2.0 * m * b * b.sin() * b.tanh(),
            np + 1e-9,
            np + PI / 2.0,
        );
        assert!(
            (b[n] - want).abs() < 1e-12 * want,
            "mode {n}: {} vs {want}",
            b[n]
        );
        println!(
            "paper arm mode {n}: lambda L = {:.10}  (n pi = {np:.10}), f = {:.4} Hz at E = 70 GPa",
            b[n],
            set.modes[n].omega / (2.0 * PI)
        );
    }
    println!(
        "paper arm: M_p / (mu L) = {m:.6}, J = {:.6e} kg m^2",
        set.modal_mass
    );
}

#[test]
fn joint_spring_interlaces_free_and_locked_spectra() {
    // Rayleigh's theorem for a positive rank-one stiffness c psi(0)^2: the spectrum rises
    // monotonically with c from the free joint (c = 0) to the locked joint (c -> inf, the
    // clamped root) and interlaces: free_k <= spring_k <= clamped_k <= free_{k+1}.
    let free = eb::solve(&loaded(RootBoundary::Pinned), 10, 0.0).unwrap();
    let locked = eb::solve(&loaded(RootBoundary::Clamped), 10, 0.0).unwrap();
    for c in [1e-3, 1.0, 30.0, 1e4] {
        let spring = eb::solve(&loaded(RootBoundary::Pinned), 10, c).unwrap();
        assert_eq!(spring.modes.len(), 11);
        assert!(!spring.has_rigid_mode());
        for k in 0..10 {
            let (f, s, cl, f1) = (
                free.modes[k].omega,
                spring.modes[k].omega,
                locked.modes[k].omega,
                free.modes[k + 1].omega,
            );
            assert!(f < s && s < cl && cl < f1, "c {c} k {k}: {f} {s} {cl} {f1}");
        }
    }
    // A soft spring: the spring mode is the rigid body on the spring, omega^2 = c / J (1 + O(kappa)),
    // kappa = c L / (E I) ~ 1e-8 here (first-order coefficient below 1: measured ~0.08), found in
    // the Krylov representation at lambda L ~ 0.007.
    let link = loaded(RootBoundary::Pinned);
    let c = 1e-8;
    let kappa = c * link.length / link.flexural_rigidity();
    let spring = eb::solve(&link, 2, c).unwrap();
    let want = (c / link.modal_mass()).sqrt();
    assert!(((spring.modes[0].omega - want) / want).abs() < kappa);
    assert!(spring.modes[0].lambda * link.length < 0.01);
}

#[test]
fn small_roots_agree_with_finite_elements() {
    // A clamped root with a very heavy tip (first lambda L ~ 0.1), a soft joint spring: the
    // Krylov representation; FE to its discretisation error (32 elements: ~1e-9 at lambda h
    // < 0.1).
    for (link, c) in [
        (arm(RootBoundary::Clamped, 0.0, 1e4 * mu_l(), 0.0), 0.0),
        (
            arm(RootBoundary::Clamped, 0.0, 30.0 * mu_l(), 2.0 * mu_l3()),
            0.0,
        ),
        (loaded(RootBoundary::Pinned), 1e-3),
    ] {
        let exact = eb::solve(&link, 2, c).unwrap();
        let fe = fem::solve(&link, 2, c, 32).unwrap();
        let w = exact.modes[0].omega;
        let rel = (fe.modes[0].omega - w) / w;
        assert!(rel > -1e-12 && rel < 1e-8, "{rel}");
        assert!(exact.modes[0].lambda * link.length < 2.0);
    }
}

#[test]
fn high_modes_with_hub_and_tip_are_evenly_spaced() {
    // At high frequency the hub inertia and the tip mass and inertia act as clamps (their rows
    // are dominated by beta^3 eta_h, beta m, beta^3 eta_p), so the roots tend to the
    // clamped-clamped ones, (n + 1/2) pi, with a shift O(1 / (beta m)) ~ 3e-4 at beta ~ 600
    // (m = 5) and a spacing pi + O(1 / (beta^2 m)): asserted to 1e-3. 300 modes, the count
    // checked by Wittrick-Williams.
    let link = arm(RootBoundary::Pinned, 10.0 * mu_l3(), 5.0 * mu_l(), mu_l3());
    let set = eb::solve(&link, 300, 0.0).unwrap();
    let b = betas(&set);
    for w in b[200..].windows(2) {
        assert!(((w[1] - w[0]) - PI).abs() < 1e-3, "{w:?}");
    }
    let last = b[300];
    assert!(((last / PI).fract() - 0.5).abs() < 1e-3, "{last}");
    let top = set.modes[300].omega * 1.0001;
    assert_eq!(eb::count_below(&link, 0.0, top), Some(301));
}

#[test]
fn bad_links_are_errors_not_panics() {
    let mut link = arm(RootBoundary::Pinned, 0.0, 0.0, 0.0);
    link.tip_mass = -1.0;
    assert!(eb::solve(&link, 3, 0.0).is_err());
    assert!(fem::solve(&link, 3, 0.0, 10).is_err());
    let mut link = arm(RootBoundary::Pinned, 0.0, 0.0, 0.0);
    link.youngs_modulus = f64::NAN;
    assert!(eb::solve(&link, 3, 0.0).is_err());
    let link = arm(RootBoundary::Pinned, 0.0, 0.0, 0.0);
    assert!(eb::solve(&link, 3, -1.0).is_err());
    let mut link = arm(RootBoundary::Pinned, 0.0, 0.0, 0.0);
    link.theory = Theory::Timoshenko;
    assert!(eb::solve(&link, 3, 0.0).is_err());
    let link = arm(RootBoundary::Pinned, 0.0, 0.0, 0.0);
    assert!(eb::solve(&link, eb::MAX_MODES + 1, 0.0).is_err());
    assert!(eb::solve(&link, usize::MAX, 1.0).is_err());
    assert!(fem::solve(&link, 3, 0.0, 0).is_err());
    assert!(fem::solve(&link, 3, 0.0, usize::MAX).is_err());
    assert!(fem::solve(&link, usize::MAX, 0.0, 10).is_err());
    // Zero modes: the rigid mode only.
    let link = arm(RootBoundary::Pinned, 0.0, 0.0, 0.0);
    assert_eq!(eb::solve(&link, 0, 0.0).unwrap().modes.len(), 1);
}

mod random_links {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
        /// Across hub, tip and spring values spanning eight decades (log-uniform in
        /// `[1e-4, 1e4]` of the beam's own mass and stiffness), the exact spectrum has exactly
        /// the modes the FE model has below each probe and agrees with it to its discretisation
        /// error: the FE eigenvalue is a Rayleigh-Ritz upper bound within C (lambda h)^4,
        /// C < 0.1, (lambda h)^4 < 0.012 for the ten lowest modes at 100 elements.
        #[test]
        fn exact_and_fe_spectra_agree(
            lh in -8.0f64..8.0, lm in -8.0f64..8.0, lp in -8.0f64..8.0, lc in -8.0f64..8.0,
            clamped in any::<bool>(), spring in any::<bool>(),
        ) {
            let root = if clamped { RootBoundary::Clamped } else { RootBoundary::Pinned };
            let link = arm(root, 10f64.powf(lh) * mu_l3(), 10f64.powf(lm) * mu_l(),
                10f64.powf(lp) * mu_l3());
            let ei_l = link.flexural_rigidity() / link.length;
            let c = if spring { 10f64.powf(lc) * ei_l } else { 0.0 };
            let exact = eb::solve(&link, 12, c).unwrap();
            let fe = fem::solve(&link, 12, c, 100).unwrap();
            prop_assert_eq!(exact.modes.len(), fe.modes.len());
            for k in 0..10 {
                let (we, wf) = (exact.modes[k].omega, fe.modes[k].omega);
                if we == 0.0 {
                    prop_assert_eq!(wf, 0.0);
                    continue;
                }
                let rel = (wf - we) / we;
                prop_assert!(rel > -1e-9 && rel < 1e-3, "mode {} exact {} fe {}", k, we, wf);
                let probe = (we * exact.modes[k + 1].omega).sqrt();
                prop_assert_eq!(eb::count_below(&link, c, probe), Some(k + 1));
            }
            // High modes over the same parameter space: 300 found, none missed below the top.
            let high = eb::solve(&link, 300, c).unwrap();
            let w: Vec<f64> = high.modes.iter().map(|m| m.omega).collect();
            prop_assert!(w.windows(2).all(|p| p[0] < p[1]));
            let top = w[w.len() - 1] * (1.0 + 1e-9);
            prop_assert_eq!(eb::count_below(&link, c, top), Some(w.len()));
        }
    }
}
