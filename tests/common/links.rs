//! Links of the mode-solver tests.

use flexlink::beam::{Link, RootBoundary, Theory};

/// The unit link: `L = 1`, `A = 1`, `rho = 1`, `E = 1`, radius of gyration
/// `r = L / slenderness`, `k = 1`, `G = E / e_over_kg`, no hub or tip.
pub fn unit_link(theory: Theory, root: RootBoundary, slenderness: f64, e_over_kg: f64) -> Link {
    let r = 1.0 / slenderness;
    Link {
        length: 1.0,
        density: 1.0,
        youngs_modulus: 1.0,
        area: 1.0,
        second_moment: r * r,
        shear_modulus: 1.0 / e_over_kg,
        shear_coefficient: 1.0,
        theory,
        hub_inertia: 0.0,
        tip_mass: 0.0,
        tip_inertia: 0.0,
        root,
    }
}
