//! The inertial Cartesian tip coordinates `tip_x_m, tip_y_m` (issue 17 item 3,
//! `flexlink::arm::tip_xy`): against the closed form of a rigid rotation by a known angle, and
//! along the spin-up, where the arc `tip_position_m` climbs to hundreds of metres while the tip
//! stays on a circle of radius about `L` around the hub.

use flexlink::arm::Output;
use flexlink::build;
use flexlink::integrate::NoObserver;
use flexlink::scenario::{load, Source};

fn series(file: &str, sets: &[&str]) -> flexlink::arm::Series {
    let path = crate::common::bin::scenario(file);
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
    let scn = load(&Source::read(&path).unwrap(), &sets).unwrap();
    build::simulation(&scn)
        .unwrap()
        .run(&mut NoObserver)
        .unwrap()
}

/// A link at rest, turned by `theta_0` about a free joint (no spring, no damper, no input):
/// the tip is at `(L cos theta_0, L sin theta_0)` for all time (rounding only).
#[test]
fn a_rigidly_turned_link_has_its_tip_at_the_closed_form() {
    for theta0 in [0.3f64, 2.0, -4.0] {
        let angle = format!("initial.hub_angle={theta0}");
        let s = series(
            "seed-eb-fractional.toml",
            &[
                &angle,
                "joint.stiffness=0.0",
                "joint.damping=0.0",
                "input.kind=\"none\"",
                "simulation.duration=0.01",
            ],
        );
        let l: f64 = 0.96;
        for k in 0..s.time().len() {
            let (x, y) = (s.output(Output::TipX)[k], s.output(Output::TipY)[k]);
            assert!((x - l * theta0.cos()).abs() <= 1e-14, "x = {x}");
            assert!((y - l * theta0.sin()).abs() <= 1e-14, "y = {y}");
        }
    }
}

/// The spin-up (scenarios/spin-up.toml, clamped hub, `theta(t)` prescribed): the tip lies at
/// the distance `|w|` (the frame deflection, `tip_deflection_m` for a clamped hub) from the tip
/// of the rigid link turned by the prescribed angle, normal to it, while `tip_position_m` is the
/// arc `L theta + w`.
#[test]
fn along_the_spin_up_the_tip_circles_the_hub() {
    let s = series("spin-up.toml", &[]);
    let l: f64 = 8.0;
    let (theta, w) = (s.output(Output::HubAngle), s.output(Output::TipDeflection));
    let (x, y) = (s.output(Output::TipX), s.output(Output::TipY));
    let arc = s.output(Output::TipPosition);
    for k in 0..s.time().len() {
        let (rx, ry) = (l * theta[k].cos(), l * theta[k].sin());
        // offset from the rigid tip: along the normal (-sin, cos) by w
        let along = (x[k] - rx) * theta[k].cos() + (y[k] - ry) * theta[k].sin();
        let normal = -(x[k] - rx) * theta[k].sin() + (y[k] - ry) * theta[k].cos();
        let tol = 1e-12 * l.max(arc[k].abs());
        assert!(along.abs() <= tol, "t = {}: along {along}", s.time()[k]);
        assert!((normal - w[k]).abs() <= tol, "t = {}", s.time()[k]);
        assert!(((x[k].hypot(y[k])) - l.hypot(w[k])).abs() <= tol);
    }
    let last = arc.len() - 1;
    // the prescribed angle ends at W (t - T/2) = 4 (30 - 7.5) = 90 rad: an arc of 720 m
    assert!((arc[last] - 720.0).abs() < 1.0, "arc {}", arc[last]);
    assert!(x[last].hypot(y[last]) < 8.01);
}
