//! The loop on eb-fractional's fractional damper as a linear system through the binary (issue
//! 12 item 6): `modes --poles`, `poles.csv`, `min_damping_ratio` and the shaper's automatic
//! design use the loop's poles with kd, ki, tip and strain gains (their values are checked in
//! tests/physics/control_poles.rs), and `frf` includes a shaper's transfer function
//! `S(s) = sum_i A_i exp(-s t_i)`, checked against its closed form.

use num_complex::Complex64;

use crate::common::bin::{run, scenario};
use crate::common::data::{parse_csv, read_csv_numbers};

/// `scenarios/seed-eb-fractional.toml` (alpha = 1/2) with `extra` appended, in `dir`.
fn with(dir: &std::path::Path, extra: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(scenario("seed-eb-fractional.toml")).unwrap();
    let path = dir.join("loop.toml");
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    path
}

const LOOP: &str = "[control]\nlaw = \"pid\"\nkp = 4.0\nki = 1.5\nkd = 0.3\ntip_gain = 20.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";

/// `frf` of `path` with `sets`, rows `[f, |h| dB, phase deg]`.
fn frf(path: &std::path::Path, sets: &[&str]) -> Vec<Vec<f64>> {
    let p = path.to_str().unwrap();
    let mut args = vec!["frf", p, "--from", "0.5", "--to", "40", "--points", "60"];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let (code, out, stderr) = run(&args);
    assert_eq!(code, Some(0), "{stderr}");
    parse_csv(&out).1
}

fn complex(row: &[f64]) -> Complex64 {
    Complex64::from_polar(10f64.powf(row[1] / 20.0), row[2].to_radians())
}

#[test]
fn a_pid_with_tip_feedback_on_the_fractional_damper_has_its_poles_everywhere() {
    // modes --poles, simulate's poles.csv and summary.json's min_damping_ratio agree, and the
    // shaper designed on the loop's lowest lightly damped pole equals the shaper given that
    // pole's frequency and damping by hand (the same frf to print precision)
    let dir = tempfile::tempdir().unwrap();
    let path = with(dir.path(), LOOP);
    let p = path.to_str().unwrap();
    let (code, listed, stderr) = run(&["modes", "--poles", "--format", "csv", p]);
    assert_eq!(code, Some(0), "{stderr}");
    let (_, poles) = parse_csv(&listed);
    assert!(poles.len() >= 4, "{listed}");
    let out = dir.path().join("run");
    let (code, _, stderr) = run(&[
        "simulate",
        "-q",
        "-o",
        out.to_str().unwrap(),
        p,
        "--set",
        "simulation.duration=0.05",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(read_csv_numbers(&out.join("poles.csv")), poles);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let min_zeta = poles.iter().map(|r| r[4]).fold(f64::INFINITY, f64::min);
    let reported = summary["metrics"]["min_damping_ratio"]
        .as_f64()
        .or_else(|| summary["min_damping_ratio"].as_f64())
        .unwrap_or_else(|| panic!("{summary}"));
    assert!(
        (reported - min_zeta).abs() <= 1e-12,
        "{reported} vs {min_zeta}"
    );
    // the lowest pole with Im > 0 and damping ratio below 1/sqrt(2)
    let design = poles
        .iter()
        .filter(|r| r[2] > 0.0 && r[4] < std::f64::consts::FRAC_1_SQRT_2)
        .min_by(|a, b| a[1].hypot(a[2]).total_cmp(&b[1].hypot(b[2])))
        .unwrap();
    let f0 = design[1].hypot(design[2]) / (2.0 * std::f64::consts::PI);
    let auto = frf(&path, &["control.shaper=\"zvd\""]);
    let by_hand = frf(
        &path,
        &[
            "control.shaper=\"zvd\"",
            &format!("control.shaper_frequency={f0:e}"),
            &format!("control.shaper_damping={:e}", design[4]),
        ],
    );
    for (a, b) in auto.iter().zip(&by_hand) {
        let (ha, hb) = (complex(a), complex(b));
        // the printed pole carries ~1e-16 relative; the shaper's delays move the phase by
        // omega t_i, t_i ~ 1/f0: well inside 1e-9
        assert!((ha - hb).norm() <= 1e-9 * hb.norm(), "{a:?} vs {b:?}");
    }
}

#[test]
fn frf_with_a_shaper_is_the_unshaped_frf_times_the_shapers_transfer_function() {
    // ZV for (omega0, zeta): S(j omega) = (1 + K exp(-j omega T_d / 2)) / (1 + K),
    // K = exp(-zeta pi / sqrt(1 - zeta^2)), T_d / 2 = pi / (omega0 sqrt(1 - zeta^2))
    // (MODEL.md section 6), on the closed loop (shaped reference) and on the open loop (shaped
    // input). The two FRFs are printed to round-trip precision: 1e-10 relative leaves room
    // for the dB and degree conversions and |S| >= (1 - K)/(1 + K) = 0.08.
    let dir = tempfile::tempdir().unwrap();
    let (f0, zeta) = (3.0, 0.05);
    let shaper = [
        "control.shaper=\"zv\"".to_owned(),
        format!("control.shaper_frequency={f0}"),
        format!("control.shaper_damping={zeta}"),
    ];
    let shaper: Vec<&str> = shaper.iter().map(String::as_str).collect();
    let root = (1.0f64 - zeta * zeta).sqrt();
    let k = (-zeta * std::f64::consts::PI / root).exp();
    let half = std::f64::consts::PI / (2.0 * std::f64::consts::PI * f0 * root);
    for extra in [LOOP, "[control]\nlaw = \"none\"\n"] {
        let path = with(dir.path(), extra);
        let plain = frf(&path, &[]);
        let shaped = frf(&path, &shaper);
        assert_eq!(plain.len(), shaped.len());
        for (a, b) in plain.iter().zip(&shaped) {
            let w = 2.0 * std::f64::consts::PI * a[0];
            let s = (1.0 + k * Complex64::new(0.0, -w * half).exp()) / (1.0 + k);
            let want = complex(a) * s;
            assert!(
                (complex(b) - want).norm() <= 1e-10 * want.norm(),
                "{extra}: at {} Hz {} vs {want}",
                a[0],
                complex(b)
            );
        }
    }
}
