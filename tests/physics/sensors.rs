//! The sensor outputs of `tip.csv` (issue 12 item 1, MODEL.md section 6) against answers
//! computed another way: the root strain of a static tip load against the beam-theory closed
//! form `eps = M(x) h / (2 E I)`, and the tip acceleration of the equations of motion against a
//! central difference of the tip velocity the stepper computes.

use flexlink::arm::Output;
use flexlink::build;
use flexlink::integrate::NoObserver;
use flexlink::scenario::{load, Scenario, Source};

fn scenario(file: &str, sets: &[&str]) -> Scenario {
    let path = crate::common::bin::scenario(file);
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
    load(&Source::read(&path).unwrap(), &sets).unwrap()
}

/// A cantilever (clamped hub) under a static tip force `P`: the modal expansion of the static
/// deflection is `q_i = Phi_i(L) P / (J omega_i^2)` (modes scaled to modal mass `J`), and the
/// surface strain at `x` is `(h/2) w''(x) = P (L - x) h / (2 E I)`. The modal series of the
/// curvature converges at least like the tail `sum_{i>n} 1/(lambda_i L)^2 ~ 1/n` of the point
/// load's expansion (measured: faster, 2.0e-3 at 10 modes, 1.3e-4 at 40), so the error must
/// fall by at least 2 from 10 to 40 modes (the 4 of `1/n`, halved), and be below 2 % at 40.
/// The run's `root_strain` is checked to be the same `g . q` at `t = 0`.
#[test]
fn root_strain_of_a_static_tip_load_is_the_beam_theory_moment() {
    let p = 1.0;
    let mut errs = Vec::new();
    for count in [10usize, 40] {
        for x_s in [0.0, 2.0] {
            let scn = scenario(
                "spin-up.toml",
                &[
                    &format!("modes.count={count}"),
                    &format!("sensors.strain_gauge={x_s}"),
                ],
            );
            let set = build::mode_set(&scn).unwrap();
            let sensors = build::sensors(&scn, &set);
            let q: Vec<f64> = set
                .modes
                .iter()
                .map(|m| {
                    m.shape.eval(scn.beam.length).phi * p / (set.modal_mass * m.omega * m.omega)
                })
                .collect();
            let eps = sensors.strain(&q);
            let b = &scn.beam;
            let h = (12.0 * b.geometry.second_moment() / b.geometry.area()).sqrt();
            let exact =
                p * (b.length - x_s) * h / (2.0 * b.youngs_modulus * b.geometry.second_moment());
            let err = ((eps - exact) / exact).abs();
            println!("modes {count}, x_s {x_s}: strain {eps:.6e}, closed form {exact:.6e}, rel. error {err:.2e}");
            if x_s == 0.0 {
                errs.push(err);
            }
            if count == 10 {
                // the run reports the same g . q
                let amps = q
                    .iter()
                    .map(|v| format!("{v:e}"))
                    .collect::<Vec<_>>()
                    .join(",");
                let scn = scenario(
                    "spin-up.toml",
                    &[
                        &format!("modes.count={count}"),
                        &format!("sensors.strain_gauge={x_s}"),
                        &format!("initial.modal_amplitudes=[{amps}]"),
                        "simulation.duration=0.01",
                    ],
                );
                let series = build::simulation(&scn)
                    .unwrap()
                    .run(&mut NoObserver)
                    .unwrap();
                let s0 = series.output(Output::RootStrain)[0];
                assert!((s0 - eps).abs() <= 1e-12 * eps.abs(), "{s0} vs {eps}");
            }
        }
    }
    assert!(errs[1] < 0.02, "{errs:?}");
    assert!(errs[0] / errs[1] > 2.0, "{errs:?}");
}

/// `tip_acceleration_m_s2` (the equations of motion at the sample) against the central
/// difference `(v_{k+1} - v_{k-1}) / (2 h)` of the tip velocity `Phi(L) . q'` of the same run,
/// kept at every step. Both are second-order accurate in `h` (the stepper is, and the
/// difference is), so the largest difference over the run, relative to the peak acceleration,
/// must fall by about 4 when `h` halves (at least 3 required) and be below 1e-3 at the finer
/// step. Every model: eb-fractional (`alpha = 0.5`), timoshenko-kv linear (exact propagator)
/// and nonlinear (rotating frame, implicit midpoint), and the clamped rotating hub.
#[test]
fn tip_acceleration_is_the_derivative_of_the_tip_velocity() {
    let cases: [(&str, Vec<&str>, f64); 4] = [
        (
            "seed-eb-fractional.toml",
            vec![
                "input.kind=\"sine\"",
                "input.frequency=3.0",
                "initial.modal_velocities=[0.0,0.3,0.0,0.0]",
            ],
            2e-4,
        ),
        (
            "timoshenko-kv-arm.toml",
            vec![
                "input.kind=\"sine\"",
                "input.frequency=20.0",
                "initial.modal_velocities=[0.0,0.3,0.0,0.0,0.0]",
            ],
            2e-5,
        ),
        (
            "timoshenko-kv-arm.toml",
            vec![
                "simulation.dynamics=\"nonlinear\"",
                "input.kind=\"sine\"",
                "input.frequency=20.0",
                "initial.modal_velocities=[0.0,0.3,0.0,0.0,0.0]",
            ],
            4e-4,
        ),
        ("spin-up.toml", vec!["simulation.duration=2.0"], 1e-3),
    ];
    for (file, sets, h0) in cases {
        let mut errs = Vec::new();
        for h in [h0, h0 / 2.0] {
            let mut s = sets.clone();
            let step = format!("simulation.step={h}");
            s.push(&step);
            s.push("output.every=1");
            let dur;
            if !s.iter().any(|x| x.starts_with("simulation.duration")) {
                dur = format!("simulation.duration={}", 400.0 * h0);
                s.push(&dur);
            }
            let scn = scenario(file, &s);
            let sim = build::simulation(&scn).unwrap();
            let series = sim.run(&mut NoObserver).unwrap();
            let set = &sim.modes;
            let phi_l: Vec<f64> = set
                .modes
                .iter()
                .map(|m| m.shape.eval(scn.beam.length).phi)
                .collect();
            let v: Vec<f64> = series
                .modal
                .dq
                .iter()
                .map(|dq| phi_l.iter().zip(dq).map(|(p, d)| p * d).sum())
                .collect();
            let acc = series.output(Output::TipAcceleration);
            let eta: Vec<f64> = series.modal.dq.iter().map(|dq| dq[0]).collect();
            let w: Vec<f64> = series
                .modal
                .q
                .iter()
                .map(|q| phi_l.iter().zip(q).skip(1).map(|(p, d)| p * d).sum())
                .collect();
            let clamped = scn.hub.boundary == flexlink::beam::RootBoundary::Clamped;
            let nonlinear = sim.options.method.name() == "implicit-midpoint" && !clamped;
            let peak = acc.iter().fold(0.0f64, |m, a| m.max(a.abs()));
            let mut worst = 0.0f64;
            // from a tenth of the run on: the fractional damper's D^alpha theta ~ t^(1-alpha)
            // near t = 0 makes the velocity non-smooth there (the difference is then not
            // second order)
            for k in v.len() / 10..v.len() - 1 {
                let mut fd = (v[k + 1] - v[k - 1]) / (2.0 * h);
                if nonlinear {
                    // the inertial-frame acceleration adds the centripetal term -eta'^2 w
                    fd -= eta[k] * eta[k] * w[k];
                }
                if clamped {
                    // q = delta: add the frame's L theta'' (prescribed hub angle) and -theta'^2 w
                    let th = scn.input.signal.value_and_derivatives(series.time()[k]);
                    fd += scn.beam.length * th[2]
                        - th[1]
                            * th[1]
                            * phi_l
                                .iter()
                                .zip(&series.modal.q[k])
                                .map(|(p, d)| p * d)
                                .sum::<f64>();
                }
                worst = worst.max((acc[k] - fd).abs());
            }
            println!(
                "{file} {sets:?} h {h:e}: max |a - FD| / peak = {:.3e} (peak {peak:.3e} m/s^2)",
                worst / peak
            );
            errs.push(worst / peak);
        }
        assert!(errs[1] < 1e-3, "{file}: {errs:?}");
        assert!(errs[0] / errs[1] > 3.0, "{file}: {errs:?}");
    }
}
