//! Diagnostic of the timoshenko-kv FRF floor (issue 17): the modal model's FRF against the
//! Laplace-domain Timoshenko PDE (`common::oracle::pde::TimoshenkoPde`) stops converging near
//! 1e-8 of peak at 4-16 modes (tests/physics/pde.rs). Printed here, per theory and mode count,
//! with the frequency of the worst error and the error at the lowest frequency, so that the
//! floor can be located (shear terms, resonances, or the static data). Ignored: a measurement.

use crate::common::oracle::pde::TimoshenkoPde;
use flexlink::scenario::{load, Source};
use num_complex::Complex64;

#[test]
#[ignore]
fn timoshenko_kv_frf_floor_diagnostic() {
    let source = Source::read(&crate::common::bin::scenario("timoshenko-kv-arm.toml")).unwrap();
    let s_of = |f: f64| Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
    let freqs: Vec<f64> = (0..300)
        .map(|k| 0.1 * 2e3f64.powf(k as f64 / 299.0))
        .collect();
    let kv = load(&source, &[]).unwrap().beam.kelvin_voigt;
    for sets in [
        vec![],
        vec!["beam.theory=\"shear\"".to_owned()],
        vec!["beam.kelvin_voigt=0.0".to_owned()],
        vec![format!("beam.kelvin_voigt={}", kv * 0.1)],
        vec![format!("beam.kelvin_voigt={}", kv * 10.0)],
        vec!["beam.shear_modulus=26.0e12".to_owned()],
        vec!["beam.theory=\"euler-bernoulli\"".to_owned()],
    ] {
        let counts: &[usize] = if sets.is_empty() || sets[0].contains("shear\"") {
            &[4, 8, 16, 32, 64, 128]
        } else {
            &[4, 8, 16]
        };
        for &n in counts {
            let mut all = sets.clone();
            all.push(format!("modes.count={n}"));
            let Ok(scn) = load(&source, &all) else {
                eprintln!("{sets:?}: not loadable");
                continue;
            };
            let pde = TimoshenkoPde::of(&scn);
            let eb = sets.iter().any(|s| s.contains("euler"));
            let oracle = |s: Complex64| {
                if eb {
                    pde.beam.response(s)
                } else {
                    pde.response(s)
                }
            };
            let set = flexlink::build::mode_set(&scn).unwrap();
            if n == 8 {
                let ints = flexlink::modes::integrals::ModalIntegrals::new(&set);
                let (k, c, mm) = (
                    ints.stiffness_matrix(),
                    ints.curvature_matrix(),
                    ints.mass_matrix(),
                );
                let ei = scn.link().flexural_rigidity();
                let (mut off_k, mut off_m, mut off_c, mut shear) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
                for i in 1..k.nrows() {
                    shear = shear.max(1.0 - ei * c[(i, i)] / k[(i, i)]);
                    for j in 1..k.ncols() {
                        if i != j {
                            let d = (k[(i, i)] * k[(j, j)]).sqrt();
                            off_k = off_k.max(k[(i, j)].abs() / d);
                            off_c = off_c.max(c[(i, j)].abs() / (c[(i, i)] * c[(j, j)]).sqrt());
                            off_m = off_m.max(mm[(i, j)].abs() / (mm[(i, i)] * mm[(j, j)]).sqrt());
                        }
                    }
                }
                eprintln!(
                    "{sets:?} N = 8: stiffness off-diagonal {off_k:.2e}, mass {off_m:.2e}, \
                     curvature {off_c:.2e}, largest shear share of strain energy {shear:.2e}"
                );
            }
            let m = flexlink::build::timoshenko_model(&scn, &set).unwrap();
            let exact: Vec<[Complex64; 2]> = freqs.iter().map(|&f| oracle(s_of(f))).collect();
            let peak = exact.iter().fold(0.0f64, |a, p| a.max(p[0].norm()));
            let (mut worst, mut at) = (0.0f64, 0.0);
            let mut low = 0.0;
            for (k, (p, &f)) in exact.iter().zip(&freqs).enumerate() {
                let y = m.transfer(s_of(f));
                let e = (y[0] - p[0]).norm() / peak;
                if k == 0 {
                    low = e;
                }
                if e > worst {
                    (worst, at) = (e, f);
                }
            }
            // off the imaginary axis (Re s = 20 1/s damps every resonance)
            let shifted = |f: f64| s_of(f) + 20.0;
            let ex2: Vec<[Complex64; 2]> = freqs.iter().map(|&f| oracle(shifted(f))).collect();
            let peak2 = ex2.iter().fold(0.0f64, |a, p| a.max(p[0].norm()));
            let off = ex2
                .iter()
                .zip(&freqs)
                .map(|(p, &f)| (m.transfer(shifted(f))[0] - p[0]).norm() / peak2)
                .fold(0.0f64, f64::max);
            eprintln!(
                "{sets:?} N = {n}: Re s = 20: {off:.2e}; worst {worst:.2e} at {at:.2} Hz, at 0.1 Hz {low:.2e} \
                 (relative to its own |Y| there {:.2e})",
                low * peak / exact[0][0].norm()
            );
        }
    }
}
