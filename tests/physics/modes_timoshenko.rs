//! Exact Rayleigh, shear and Timoshenko modes against closed forms, limits and the FE model.

use crate::common::links::unit_link;
use flexlink::beam::{Link, RootBoundary, Theory};
use flexlink::fem::timoshenko as fe;
use flexlink::modes::integrals::ModalIntegrals;
use flexlink::modes::{timoshenko, ModeSet, ModeShape};
use std::f64::consts::PI;

const THEORIES: [Theory; 4] = [
    Theory::EulerBernoulli,
    Theory::Rayleigh,
    Theory::Shear,
    Theory::Timoshenko,
];
const ROOTS: [RootBoundary; 2] = [RootBoundary::Pinned, RootBoundary::Clamped];

/// A link with hub inertia, tip mass and tip inertia comparable to the beam's own.
fn loaded_link(theory: Theory, root: RootBoundary, slenderness: f64) -> Link {
    let mut link = unit_link(theory, root, slenderness, 3.0);
    link.hub_inertia = 0.3;
    link.tip_mass = 0.2;
    link.tip_inertia = 0.01;
    link
}

fn flexible(set: &ModeSet) -> Vec<f64> {
    let skip = usize::from(set.has_rigid_mode());
    set.modes.iter().skip(skip).map(|m| m.omega).collect()
}

#[test]
fn known_values_clamped_free_timoshenko() {
    // E/(kG) = 3.12, L/r = 10: the reference values are given to 5 decimals, so agreement is
    // to half a unit of the last digit.
    let link = unit_link(Theory::Timoshenko, RootBoundary::Clamped, 10.0, 3.12);
    let set = timoshenko::solve(&link, 4, 0.0).unwrap();
    let reference = [1.79642, 3.80380, 5.61271, 6.92163];
    for (m, r) in set.modes.iter().zip(reference) {
        assert!(
            (m.lambda * link.length - r).abs() <= 5e-6,
            "{} vs {r}",
            m.lambda
        );
    }
    let cut = link.lambda_of_omega(set.cutoff().unwrap()) * link.length;
    assert!((cut - 7.52422).abs() <= 5e-6, "cut-off {cut}");
}

/// Roots of `g` by Newton's method from `x0` (to round-off; `g` well conditioned).
fn newton(g: impl Fn(f64) -> (f64, f64), mut x: f64) -> f64 {
    for _ in 0..50 {
        let (v, d) = g(x);
        let dx = v / d;
        x -= dx;
        if dx.abs() < 1e-16 * x.abs() {
            break;
        }
    }
    x
}

#[test]
fn euler_bernoulli_limit_matches_closed_forms_for_100_modes() {
    // Clamped-free: 1 + cos x cosh x = 0  <=>  cos x + sech x = 0; pinned-free (free joint, no
    // hub): tan x = tanh x  <=>  sin x cosh x - cos x sinh x = 0, divided by cosh x:
    // sin x - cos x tanh x = 0. Both forms are O(1) with O(1) slopes at the roots, so Newton
    // gives the roots to ~1e-16 relative; the solver must match to 1e-12.
    let clamped = unit_link(Theory::EulerBernoulli, RootBoundary::Clamped, 50.0, 3.0);
    let set = timoshenko::solve(&clamped, 100, 0.0).unwrap();
    for (n, m) in set.modes.iter().enumerate() {
        let x0 = (n as f64 + 0.5) * PI;
        let x = newton(
            |x| (x.cos() + 1.0 / x.cosh(), -x.sin() - x.tanh() / x.cosh()),
            x0,
        );
        let got = m.lambda * clamped.length;
        assert!(
            (got - x).abs() <= 1e-12 * x,
            "clamped mode {n}: {got} vs {x}"
        );
    }
    assert!((set.modes[0].lambda - 1.875_104_068_711_961).abs() < 1e-13);
    let pinned = unit_link(Theory::EulerBernoulli, RootBoundary::Pinned, 50.0, 3.0);
    let set = timoshenko::solve(&pinned, 100, 0.0).unwrap();
    assert_eq!(set.modes[0].omega, 0.0);
    for (n, w) in flexible(&set).into_iter().enumerate() {
        let x0 = (n as f64 + 1.25) * PI;
        let x = newton(
            |x| {
                let t = x.tanh();
                (
                    x.sin() - x.cos() * t,
                    x.cos() + x.sin() * t - x.cos() * (1.0 - t * t),
                )
            },
            x0,
        );
        let got = pinned.lambda_of_omega(w) * pinned.length;
        assert!(
            (got - x).abs() <= 1e-12 * x,
            "pinned mode {n}: {got} vs {x}"
        );
    }
}

#[test]
fn slender_timoshenko_approaches_euler_bernoulli() {
    // The shear and rotary-inertia corrections to lambda L are O((r/L)^2): the gap to the EB
    // value 1.8751040687... falls 100-fold per decade of slenderness (to 10 %).
    let eb = 1.875_104_068_711_961;
    let gap = |s: f64| {
        let link = unit_link(Theory::Timoshenko, RootBoundary::Clamped, s, 3.0);
        eb - timoshenko::solve(&link, 1, 0.0).unwrap().modes[0].lambda
    };
    let (g2, g3, g4) = (gap(1e2), gap(1e3), gap(1e4));
    assert!(g2 > 0.0 && g3 > 0.0 && g4 > 0.0);
    for ratio in [g2 / g3, g3 / g4] {
        assert!((90.0..110.0).contains(&ratio), "ratio {ratio}");
    }
    assert!(g4 < 1e-7);
}

#[test]
fn simply_supported_limit_gives_both_spectra_exactly() {
    // Pinned, J_h = c = 0 (so psi'(0) = 0), J_p = 0 and M_p -> inf (w(L) -> 0): the simply
    // supported beam, whose modes sin(n pi x / L) give both spectra in closed form:
    // rho A rho I W^2 - (rho A (E I k^2 + kGA) + rho I kGA k^2) W + kGA E I k^4 = 0, W = omega^2.
    // A finite tip mass M_p shifts omega^2 by at most (rho A L / M_p) / (k L)^2 ~ 1e-15 here
    // (measured: 9e-14 with M_p = 1e12, 9e-16 with 1e14), so 100 modes of both spectra must
    // match to 1e-12.
    let mut link = unit_link(Theory::Timoshenko, RootBoundary::Pinned, 5.0, 3.0);
    link.tip_mass = 1e14;
    let (mu, ei, ri, kga) = (
        link.mass_per_length(),
        link.flexural_rigidity(),
        link.rotary_inertia_per_length(),
        link.shear_rigidity(),
    );
    // n = 0 adds the second-spectrum mode w = 0, psi = const at omega_c itself: a true root at
    // the cut-off, which the solver must find (and not duplicate).
    let mut exact = vec![link.cutoff().unwrap()];
    for n in 1..200 {
        let k = n as f64 * PI / link.length;
        let (a, b, c) = (
            mu * ri,
            mu * (ei * k * k + kga) + ri * kga * k * k,
            kga * ei * k.powi(4),
        );
        let d = (b * b - 4.0 * a * c).sqrt();
        let big = (b + d) / (2.0 * a);
        exact.push((c / (a * big)).sqrt());
        exact.push(big.sqrt());
    }
    exact.sort_by(f64::total_cmp);
    let set = timoshenko::solve(&link, 100, 0.0).unwrap();
    let cut = link.cutoff().unwrap();
    assert!(
        exact[99] > 5.0 * cut,
        "the test must reach well into the second spectrum"
    );
    for (i, (w, e)) in flexible(&set).iter().zip(&exact).enumerate() {
        assert!((w - e).abs() <= 1e-12 * e, "mode {i}: {w} vs {e}");
    }
}

#[test]
fn each_theory_converges_to_exact_at_the_element_rate() {
    // IIE frequencies are Rayleigh-Ritz upper bounds converging as h^4 without shear
    // deformation (Hermite cubic) and h^2 with it (the element's shear strain is constant on
    // each element). The observed order from 32 -> 64 elements must be within 0.15 of it (the
    // next error term is smaller by (mode / elements)^2 ~ 1 %).
    for theory in THEORIES {
        let order = if theory.has_shear() { 2.0 } else { 4.0 };
        for root in ROOTS {
            for spring in [0.0, 2.0] {
                let link = loaded_link(theory, root, 20.0);
                let exact = flexible(&timoshenko::solve(&link, 5, spring).unwrap());
                let err = |n: usize| -> Vec<f64> {
                    let f = flexible(&fe::solve(&link, 5, spring, n).unwrap());
                    assert_eq!(f.len(), exact.len());
                    f.iter().zip(&exact).map(|(a, e)| (a - e) / e).collect()
                };
                // Without shear the h^4 error reaches round-off (~eps lambda_max / lambda_1 ~ 1e-9)
                // by 64 elements: measure on 16 -> 32 there.
                let (e32, e64) = if theory.has_shear() {
                    (err(32), err(64))
                } else {
                    (err(16), err(32))
                };
                for i in 0..exact.len() {
                    assert!(
                        e32[i] > 0.0 && e64[i] > 0.0,
                        "{theory:?} {root:?}: not an upper bound"
                    );
                    let observed = (e32[i] / e64[i]).log2();
                    println!("{theory:?} {root:?} c={spring} mode {i}: {:.3e} {:.3e} order {observed:.3}", e32[i], e64[i]);
                    assert!(
                        (observed - order).abs() < 0.15,
                        "{theory:?} {root:?} c={spring} mode {i}: order {observed}"
                    );
                }
            }
        }
    }
}

#[test]
fn root_counts_agree_with_fe_and_wittrick_williams_for_100_modes() {
    // Between consecutive exact roots the FE model (upper bounds, error far below half the gap
    // with these meshes: ~1e-7 (EB, Rayleigh, 2000 elements) or ~3e-6 (shear, 20000 elements)
    // relative at mode 100) must count exactly the roots below: no root missed or invented.
    for theory in THEORIES {
        let elements = if theory.has_shear() { 20000 } else { 2000 };
        for root in ROOTS {
            for slenderness in [50.0, 5.0] {
                let link = loaded_link(theory, root, slenderness);
                let set = timoshenko::solve(&link, 100, 0.0).unwrap();
                let w: Vec<f64> = set.modes.iter().map(|m| m.omega).collect();
                for k in 0..w.len() {
                    let probe = if k + 1 < w.len() {
                        0.5 * (w[k] + w[k + 1])
                    } else {
                        1.0001 * w[k]
                    };
                    if probe == 0.0 {
                        continue;
                    }
                    let fe = fe::count_below(&link, 0.0, elements, probe).unwrap();
                    let ww = timoshenko::count_below(&link, 0.0, probe).unwrap();
                    assert_eq!(
                        fe,
                        k + 1,
                        "{theory:?} {root:?} L/r={slenderness}: FE count at mode {k}"
                    );
                    assert_eq!(
                        ww,
                        k + 1,
                        "{theory:?} {root:?} L/r={slenderness}: WW count at mode {k}"
                    );
                }
            }
        }
    }
}

#[test]
fn stubby_link_past_the_cutoff_matches_fe_one_to_one() {
    let link = loaded_link(Theory::Timoshenko, RootBoundary::Pinned, 4.0);
    let cut = link.cutoff().unwrap();
    let n = 30;
    let exact = timoshenko::solve(&link, n, 0.0).unwrap();
    let w = flexible(&exact);
    assert!(
        w.iter().filter(|&&x| x > cut).count() >= 20,
        "modes must run well past omega_c"
    );
    // One-to-one: the FE count between consecutive roots is the index (see the count test).
    for k in 0..w.len() {
        let probe = if k + 1 < w.len() {
            0.5 * (w[k] + w[k + 1])
        } else {
            1.0001 * w[k]
        };
        assert_eq!(fe::count_below(&link, 0.0, 20000, probe).unwrap(), k + 2);
    }
    // None at omega_c: the counts just below and above it agree, and the determinant keeps its
    // sign through it.
    for d in [1e-9, 1e-6] {
        let (lo, hi) = (cut * (1.0 - d), cut * (1.0 + d));
        assert_eq!(
            timoshenko::count_below(&link, 0.0, lo),
            timoshenko::count_below(&link, 0.0, hi)
        );
        assert_eq!(
            fe::count_below(&link, 0.0, 20000, lo).unwrap(),
            fe::count_below(&link, 0.0, 20000, hi).unwrap()
        );
        let s = timoshenko::frequency_determinant(&link, 0.0, cut).signum();
        assert_eq!(
            timoshenko::frequency_determinant(&link, 0.0, lo).signum(),
            s
        );
        assert_eq!(
            timoshenko::frequency_determinant(&link, 0.0, hi).signum(),
            s
        );
    }
    assert!(w.iter().all(|x| (x - cut).abs() > 1e-6 * cut));
    // Frequencies: with the h^2 rate the error at 2N is a third of the change from N to 2N, so
    // the error bound |f(2N) - f(N)| holds with a margin of 3.
    let f1 = flexible(&fe::solve(&link, n, 0.0, 100).unwrap());
    let f2 = flexible(&fe::solve(&link, n, 0.0, 200).unwrap());
    for k in 0..n {
        assert!(f2[k] >= w[k] * (1.0 - 1e-12), "FE below exact at mode {k}");
        assert!(
            f2[k] - w[k] <= (f1[k] - f2[k]).abs(),
            "mode {k}: {} {} {}",
            w[k],
            f1[k],
            f2[k]
        );
    }
}

#[test]
fn reduced_theories_are_limits_of_timoshenko() {
    // G -> inf: Timoshenko -> Rayleigh; rho I -> 0 at fixed E I (E s, I / s): Timoshenko ->
    // shear beam. Both perturbations are first order in 1/s: the gap must fall 10-fold (to 5 %)
    // per decade of s.
    let base = loaded_link(Theory::Timoshenko, RootBoundary::Pinned, 8.0);
    let mut rayleigh = base.clone();
    rayleigh.theory = Theory::Rayleigh;
    let mut shear = base.clone();
    shear.theory = Theory::Shear;
    let reference = [
        flexible(&timoshenko::solve(&rayleigh, 6, 0.0).unwrap()),
        flexible(&timoshenko::solve(&shear, 6, 0.0).unwrap()),
    ];
    let gaps = |s: f64| -> [f64; 2] {
        let mut stiff = base.clone();
        stiff.shear_modulus *= s;
        let mut light = base.clone();
        light.youngs_modulus *= s;
        light.second_moment /= s;
        [stiff, light].map(|l| {
            let f = flexible(&timoshenko::solve(&l, 6, 0.0).unwrap());
            let idx = if l.shear_modulus != base.shear_modulus {
                0
            } else {
                1
            };
            f.iter()
                .zip(&reference[idx])
                .map(|(a, b)| ((a - b) / b).abs())
                .fold(0.0, f64::max)
        })
    };
    let (g4, g5) = (gaps(1e4), gaps(1e5));
    for t in 0..2 {
        let ratio = g4[t] / g5[t];
        assert!((9.5..10.5).contains(&ratio), "limit {t}: ratio {ratio}");
        assert!(g5[t] < 1e-4);
    }
}

fn test_links() -> Vec<(Link, f64)> {
    let mut out = vec![];
    for theory in THEORIES {
        for root in ROOTS {
            out.push((loaded_link(theory, root, 5.0), 0.0));
        }
    }
    out.push((
        loaded_link(Theory::Timoshenko, RootBoundary::Pinned, 4.0),
        3.0,
    ));
    out.push((
        loaded_link(Theory::Rayleigh, RootBoundary::Pinned, 20.0),
        3.0,
    ));
    out
}

#[test]
fn modes_are_orthonormal_under_the_full_inner_product() {
    // Quadrature is exact to round-off (see integrals); the shapes' own error is ~1e-14, so
    // <i, j> = J delta_ij to 1e-10 J, and the strain energy J omega_i^2 delta_ij to
    // 1e-10 J omega_max^2.
    for (link, c) in test_links() {
        let set = timoshenko::solve(&link, 40, c).unwrap();
        let q = ModalIntegrals::new(&set);
        let m = q.mass_matrix();
        let k = q.stiffness_matrix();
        let j = set.modal_mass;
        let top = set.modes.last().unwrap().omega.powi(2);
        for a in 0..set.modes.len() {
            for b in 0..set.modes.len() {
                let (em, ek) = if a == b {
                    (j, j * set.modes[a].omega.powi(2))
                } else {
                    (0.0, 0.0)
                };
                assert!(
                    (m[(a, b)] - em).abs() < 1e-10 * j,
                    "{:?} M[{a},{b}] = {}",
                    link.theory,
                    m[(a, b)]
                );
                assert!(
                    (k[(a, b)] - ek).abs() < 1e-10 * j * top,
                    "{:?} K[{a},{b}]",
                    link.theory
                );
            }
        }
    }
}

#[test]
fn shapes_satisfy_every_boundary_condition() {
    // Each condition's residual against the size of its terms over the link (sampled); the
    // coefficients come from an SVD null vector, exact to ~1e-15 times the growth of the basis.
    for (link, c) in test_links() {
        let set = timoshenko::solve(&link, 40, c).unwrap();
        let (ei, ri, l) = (
            link.flexural_rigidity(),
            link.rotary_inertia_per_length(),
            link.length,
        );
        for m in &set.modes {
            let ModeShape::Timoshenko(s) = &m.shape else {
                continue;
            };
            let w2 = m.omega * m.omega;
            let shear = |x: f64| {
                let p = s.eval(x);
                if link.theory.has_shear() {
                    link.shear_rigidity() * (p.dphi - p.psi)
                } else {
                    -(ei * s.ddpsi(x) + ri * w2 * p.psi)
                }
            };
            let xs: Vec<f64> = (0..=64).map(|i| l * i as f64 / 64.0).collect();
            let pts: Vec<_> = xs.iter().map(|&x| s.eval(x)).collect();
            let max = |f: &dyn Fn(&flexlink::modes::ShapePoint) -> f64| {
                pts.iter().map(|p| f(p).abs()).fold(0.0, f64::max)
            };
            let (wmax, psimax, mmax) = (max(&|p| p.phi), max(&|p| p.psi), max(&|p| ei * p.dpsi));
            let vmax = xs.iter().map(|&x| shear(x).abs()).fold(0.0, f64::max);
            let (p0, pl) = (s.eval(0.0), s.eval(l));
            let tol = 1e-11;
            assert!(p0.phi.abs() < tol * wmax, "w(0)");
            match link.root {
                RootBoundary::Pinned => {
                    let r = ei * p0.dpsi - (c - w2 * link.hub_inertia) * p0.psi;
                    assert!(
                        r.abs() < tol * (mmax + (c + w2 * link.hub_inertia) * psimax),
                        "hub moment"
                    );
                    assert!(p0.psi > 0.0, "sign convention Psi(0) > 0");
                }
                RootBoundary::Clamped => {
                    assert!(p0.psi.abs() < tol * psimax, "psi(0)");
                    assert!(pl.phi > 0.0, "sign convention Phi(L) > 0");
                }
            }
            let rm = ei * pl.dpsi - w2 * link.tip_inertia * pl.psi;
            assert!(
                rm.abs() < tol * (mmax + w2 * link.tip_inertia * psimax),
                "{:?} {:?} omega {}: tip moment {rm} vs {mmax}",
                link.theory,
                link.root,
                m.omega
            );
            let rv = shear(l) - w2 * link.tip_mass * pl.phi;
            assert!(
                rv.abs() < tol * (vmax + w2 * link.tip_mass * wmax),
                "{:?} tip shear {rv} {vmax}",
                link.theory
            );
            if !link.theory.has_shear() {
                assert!(
                    pts.iter().all(|p| (p.dphi - p.psi).abs() < 1e-12 * psimax),
                    "psi = w'"
                );
            }
        }
    }
}

#[test]
fn modal_integrals_match_boundary_identities_and_closed_forms() {
    // Integrating V' = -rho A omega^2 w and M' = -V - rho I omega^2 psi over the link with the
    // tip conditions gives omega^2 r_i = E I Psi_i'(0): for a clamped root r_i = E I Psi_i'(0) /
    // omega_i^2, and for a pinned free joint r_i = -J_h Psi_i(0) (orthogonality to the rigid mode).
    for theory in THEORIES {
        for root in ROOTS {
            let link = loaded_link(theory, root, 6.0);
            let set = timoshenko::solve(&link, 30, 0.0).unwrap();
            let q = ModalIntegrals::new(&set);
            let r = q.coupling_vector();
            let j = set.modal_mass;
            for (i, m) in set.modes.iter().enumerate() {
                let p0 = m.shape.eval(0.0);
                let expect = match (root, m.omega == 0.0) {
                    (RootBoundary::Pinned, true) => j - link.hub_inertia,
                    (RootBoundary::Pinned, false) => -link.hub_inertia * p0.psi,
                    (RootBoundary::Clamped, _) => {
                        link.flexural_rigidity() * p0.dpsi / (m.omega * m.omega)
                    }
                };
                assert!(
                    (r[i] - expect).abs() < 1e-11 * j.sqrt() * link.length,
                    "{theory:?} {root:?} r[{i}]"
                );
            }
            // Rigid mode (x, 1): M_w = K_g = rho A L^3/3 + M_p L^2, so M_e has no rigid part.
            if root == RootBoundary::Pinned {
                let exact = link.mass_per_length() / 3.0 + link.tip_mass;
                assert!((q.centrifugal_matrix()[(0, 0)] - exact).abs() < 1e-14);
                assert!((q.geometric_stiffness_matrix()[(0, 0)] - exact).abs() < 1e-14);
                let fm = q.first_moment()[0];
                assert!((fm - link.mass_per_length() / 3.0).abs() < 1e-15);
            }
            // Quadrature converged: quadruple the panels and raise the points; every integral
            // must be unchanged to round-off.
            let fine = ModalIntegrals::with_rule(&set, 4 * 31 + 7, 20);
            let pairs = [
                (q.curvature_matrix(), fine.curvature_matrix()),
                (q.displacement_matrix(), fine.displacement_matrix()),
                (q.centrifugal_matrix(), fine.centrifugal_matrix()),
                (
                    q.geometric_stiffness_matrix(),
                    fine.geometric_stiffness_matrix(),
                ),
            ];
            for (a, b) in pairs {
                assert!((&a - &b).amax() <= 1e-13 * b.amax(), "{theory:?} {root:?}");
            }
        }
    }
}

#[test]
fn euler_bernoulli_integrals_closed_forms() {
    // A bare EB link: mass = rho A ∫ Phi_i Phi_j (no lumped terms) and strain energy
    // E I ∫ Psi_i' Psi_j', so the displacement and curvature matrices are J/(rho A) delta_ij and
    // J omega_i^2 / (E I) delta_ij.
    let link = unit_link(Theory::EulerBernoulli, RootBoundary::Clamped, 50.0, 3.0);
    let set = timoshenko::solve(&link, 30, 0.0).unwrap();
    let q = ModalIntegrals::new(&set);
    let (d, c) = (q.displacement_matrix(), q.curvature_matrix());
    let j = set.modal_mass;
    let top = set.modes.last().unwrap().omega.powi(2);
    for a in 0..30 {
        for b in 0..30 {
            let (ed, ec) = if a == b {
                (
                    j / link.mass_per_length(),
                    j * set.modes[a].omega.powi(2) / link.flexural_rigidity(),
                )
            } else {
                (0.0, 0.0)
            };
            assert!((d[(a, b)] - ed).abs() < 1e-11 * j);
            assert!((c[(a, b)] - ec).abs() < 1e-11 * j * top / link.flexural_rigidity());
        }
    }
}

#[test]
fn fe_shapes_integrate_and_orthonormalise() {
    // FE modes are M-orthonormal in the FE mass matrix; integrated exactly (panels on the
    // elements) the full inner product must reproduce J delta_ij to round-off.
    let link = loaded_link(Theory::Timoshenko, RootBoundary::Clamped, 5.0);
    let set = fe::solve(&link, 10, 0.0, 40).unwrap();
    let q = ModalIntegrals::new(&set);
    let m = q.mass_matrix();
    for a in 0..10 {
        for b in 0..10 {
            let e = if a == b { set.modal_mass } else { 0.0 };
            assert!((m[(a, b)] - e).abs() < 1e-11 * set.modal_mass);
        }
    }
}

#[test]
#[ignore = "timing: run with --release -- --ignored"]
fn timing_100_timoshenko_modes() {
    let link = loaded_link(Theory::Timoshenko, RootBoundary::Pinned, 20.0);
    let runs = 20;
    let t = std::time::Instant::now();
    for _ in 0..runs {
        std::hint::black_box(timoshenko::solve(&link, 100, 0.0).unwrap());
    }
    let per = t.elapsed() / runs;
    println!("100 Timoshenko modes: {per:?} per solve");
    assert!(per.as_millis() < 50);
}

/// An aluminium link in SI units (frequencies up to ~1e6 rad/s): nothing in the solvers may
/// depend on unit scaling.
fn aluminium(theory: Theory, root: RootBoundary) -> Link {
    let (b, t) = (0.02, 0.004);
    Link {
        length: 0.3,
        density: 2700.0,
        youngs_modulus: 70e9,
        area: b * t,
        second_moment: b * t.powi(3) / 12.0,
        shear_modulus: 26e9,
        shear_coefficient: 10.0 * 1.33 / (12.0 + 11.0 * 0.33),
        theory,
        hub_inertia: 2e-4,
        tip_mass: 0.05,
        tip_inertia: 1e-6,
        root,
    }
}

#[test]
fn counts_agree_in_si_units_and_with_a_joint_spring() {
    // As in the count test: FE counts (upper bounds far closer than half a gap) and the
    // Wittrick-Williams count between consecutive roots must equal the index.
    for theory in THEORIES {
        let elements = if theory.has_shear() { 20000 } else { 2000 };
        for root in ROOTS {
            let link = aluminium(theory, root);
            for c in [0.0, 50.0] {
                let set = timoshenko::solve(&link, 60, c).unwrap();
                let w: Vec<f64> = set.modes.iter().map(|m| m.omega).collect();
                let offset = usize::from(set.has_rigid_mode());
                assert_eq!(w.len(), 60 + usize::from(root == RootBoundary::Pinned));
                for k in offset..w.len() {
                    let probe = if k + 1 < w.len() {
                        0.5 * (w[k] + w[k + 1])
                    } else {
                        1.0001 * w[k]
                    };
                    let fe = fe::count_below(&link, c, elements, probe).unwrap();
                    let ww = timoshenko::count_below(&link, c, probe).unwrap();
                    assert_eq!(
                        (fe, ww),
                        (k + 1, k + 1),
                        "{theory:?} {root:?} c={c} mode {k}"
                    );
                }
            }
        }
    }
}

mod random_links {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        /// Random geometry, hub and payload: no root missed or invented (FE count), and the
        /// modes orthonormal under the full inner product.
        #[test]
        fn counts_and_orthogonality(
            theory in 0usize..4,
            pinned in any::<bool>(),
            slenderness in 3.0f64..200.0,
            e_over_kg in 1.0f64..6.0,
            hub in 0.0f64..2.0,
            tip in 0.0f64..2.0,
            tip_inertia in 0.0f64..0.05,
            spring in prop_oneof![Just(0.0), 0.1f64..100.0],
        ) {
            let root = if pinned { RootBoundary::Pinned } else { RootBoundary::Clamped };
            let mut link = unit_link(THEORIES[theory], root, slenderness, e_over_kg);
            link.hub_inertia = hub;
            link.tip_mass = tip;
            link.tip_inertia = tip_inertia;
            let set = timoshenko::solve(&link, 20, spring).unwrap();
            let w: Vec<f64> = set.modes.iter().map(|m| m.omega).collect();
            let elements = if link.theory.has_shear() { 20000 } else { 1000 };
            for k in usize::from(set.has_rigid_mode())..w.len() {
                let probe = if k + 1 < w.len() { 0.5 * (w[k] + w[k + 1]) } else { 1.0001 * w[k] };
                prop_assert_eq!(fe::count_below(&link, spring, elements, probe).unwrap(), k + 1);
            }
            let m = ModalIntegrals::new(&set).mass_matrix();
            let j = set.modal_mass;
            for a in 0..w.len() {
                for b in 0..w.len() {
                    let e = if a == b { j } else { 0.0 };
                    prop_assert!((m[(a, b)] - e).abs() < 1e-10 * j);
                }
            }
        }
    }
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let good = loaded_link(Theory::Timoshenko, RootBoundary::Pinned, 10.0);
    let mut bad = good.clone();
    bad.tip_mass = -1.0;
    assert!(timoshenko::solve(&bad, 3, 0.0).is_err());
    assert!(fe::solve(&bad, 3, 0.0, 10).is_err());
    let mut bad = good.clone();
    bad.shear_modulus = 0.0;
    assert!(timoshenko::solve(&bad, 3, 0.0).is_err());
    assert!(fe::count_below(&bad, 0.0, 10, 1.0).is_err());
    let mut bad = good.clone();
    bad.length = f64::NAN;
    assert!(timoshenko::solve(&bad, 3, 0.0).is_err());
    assert!(timoshenko::solve(&good, 3, -1.0).is_err());
    assert!(timoshenko::solve(&good, usize::MAX, 1.0).is_err());
    assert!(fe::solve(&good, 3, 0.0, 0).is_err());
    assert!(fe::solve(&good, 3, 0.0, usize::MAX).is_err());
    assert!(fe::solve(&good, usize::MAX, 0.0, 10).is_err());
    assert!(fe::count_below(&good, 0.0, usize::MAX, 1.0).is_err());
    // Zero flexible modes: the rigid mode only (pinned, free joint), the spring mode with one.
    assert_eq!(timoshenko::solve(&good, 0, 0.0).unwrap().modes.len(), 1);
    assert_eq!(timoshenko::solve(&good, 0, 2.0).unwrap().modes.len(), 1);
    let mut clamped = good.clone();
    clamped.root = RootBoundary::Clamped;
    assert!(timoshenko::solve(&clamped, 0, 0.0)
        .unwrap()
        .modes
        .is_empty());
}
