//! `modes --method fem` at its largest request (issue 15 item 4): 123 flexible modes on the
//! `8 (count + 2) = 1000` elements of the CLI's rule, solved by the banded Lanczos in well under
//! a second (it took 52 s and more with the dense reduction), and every frequency right to the
//! finite-element model's own discretisation error against the exact solver.

use crate::common::links::unit_link;
use flexlink::beam::{RootBoundary, Theory};
use flexlink::{fem, modes};

/// Rayleigh-Ritz: each Hermite-cubic frequency bounds the exact one from above, and the
/// eigenvalue's leading error is `(lambda h)^4 / 720` (consistent mass, Strang & Fix, An
/// Analysis of the Finite Element Method, section 6.3), so the frequency's is half of it;
/// the bound asserted is the eigenvalue's (a factor 2 for the hub and tip terms' higher-order
/// share). Both limits widen by the model's round-off floor `eps / (lambda h)^4`: the element
/// stiffness differences nodal values whose strain energy is `(lambda h)^4` of their size
/// (`flexlink::fem::eb`'s `strain_energy`), so the banded factor of `K - s M` that inverse
/// iteration solves with is that ill-conditioned for the mode (1.6e-5 for the first mode here,
/// where 1e-9 is seen at 1000 elements and 7e-13 at 800; 1e-14 for the 123rd, where the
/// discretisation error dominates).
#[test]
fn the_largest_fem_request_is_within_its_discretisation_error() {
    let (count, elements) = (123, 1000);
    let h = 1.0 / elements as f64;
    let mut link = unit_link(Theory::EulerBernoulli, RootBoundary::Pinned, 100.0, 1.0);
    link.tip_mass = 0.2;
    link.hub_inertia = 0.5;
    let fe = fem::solve(&link, count, 0.0, elements).unwrap();
    let exact = modes::solve_exact(&link, count, 0.0).unwrap();
    assert_eq!(fe.modes.len(), count + 1);
    for (k, (f, x)) in fe.modes.iter().zip(&exact.modes).enumerate().skip(1) {
        let rel = (f.omega - x.omega) / x.omega;
        let lh4 = (x.lambda * link.length * h).powi(4);
        let (bound, floor) = (lh4 / 720.0, f64::EPSILON / lh4);
        assert!(
            rel >= -floor && rel <= bound + floor,
            "mode {k}: FE {} vs exact {} rad/s, relative {rel:e}, bound {bound:e}",
            f.omega,
            x.omega
        );
    }
}
