//! `flexlink fit`'s files and exit codes (SPEC.md "Fitting") on a synthetic log of the seed arm
//! made by flexlink itself.

use std::path::Path;

use crate::common::bin::{flexlink, ok, run, seed};
use crate::common::fit::{quick_sets, seed_scenario, write_log};
use flexlink::fit::synthetic::time_log;

/// A noisy 1 kHz log of the seed arm (1 s) in `dir`, with the log's own header names.
fn log(dir: &Path) -> std::path::PathBuf {
    let mut t = time_log(
        &seed_scenario(&quick_sets(&[])),
        &["hub_angle_rad", "tip_deflection_m"],
        0.01,
        5,
    )
    .unwrap();
    t.header = vec!["t".into(), "theta".into(), "defl".into()];
    write_log(dir, "log.csv", &t)
}

fn args(data: &str, out: &str, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = ["fit", seed().to_str().unwrap(), "--data", data, "-o", out]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    let mut more = vec![
        "--column",
        "time_s=t",
        "--column",
        "hub_angle_rad=theta",
        "--column",
        "tip_deflection_m=defl",
        "--set",
        "simulation.duration=1.0",
        "--set",
        "simulation.step=1.0e-3",
        "--set",
        "joint.damping=0.3",
        "--free",
        "joint.damping",
        "--free",
        "joint.stiffness=1:4",
    ];
    more.extend_from_slice(extra);
    a.extend(more.iter().map(|s| (*s).to_owned()));
    a
}

fn strs(a: &[String]) -> Vec<&str> {
    a.iter().map(String::as_str).collect()
}

#[test]
fn a_fit_writes_fit_json_fitted_toml_fit_csv_and_the_plot() {
    let dir = tempfile::tempdir().unwrap();
    let data = log(dir.path());
    let out = dir.path().join("out");
    let (d, o) = (data.to_str().unwrap(), out.to_str().unwrap());
    ok(&strs(&args(d, o, &["--plot", "--quiet"])));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert_eq!(j["converged"], true);
    assert!(j["iterations"].as_u64().unwrap() >= 1);
    assert!(j["cost"].as_f64().unwrap() > 0.0);
    for c in ["hub_angle_rad", "tip_deflection_m"] {
        assert!(j["rms_residual"][c].as_f64().unwrap() > 0.0, "{c}");
    }
    let params = j["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 2);
    assert_eq!(params[0]["key"], "joint.damping");
    assert_eq!(params[0]["initial"], 0.3);
    assert_eq!(params[0]["lower"], 0.0);
    assert!(params[0]["upper"].is_null(), "no upper bound: null");
    assert_eq!(params[1]["lower"], 1.0);
    assert_eq!(params[1]["upper"], 4.0);
    let d_hat = params[0]["estimate"].as_f64().unwrap();
    let d_err = params[0]["std_error"].as_f64().unwrap();
    assert!((d_hat - 0.5).abs() <= 3.0 * d_err, "{d_hat} +- {d_err}");
    let corr = j["correlation"].as_array().unwrap();
    assert_eq!(corr.len(), 2);
    assert_eq!(corr[0][0], 1.0);
    assert_eq!(corr[0][1], corr[1][0]);
    assert!(j["warnings"].is_array());
    // fitted.toml is a scenario check accepts, with the estimate
    let fitted = out.join("fitted.toml");
    let checked = ok(&["check", fitted.to_str().unwrap()]);
    let table: toml::Table = checked.parse().unwrap();
    assert_eq!(table["joint"]["damping"].as_float().unwrap(), d_hat);
    // fit.csv: time_s, then measured, model, residual per column
    let csv = std::fs::read_to_string(out.join("fit.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "time_s,hub_angle_rad_measured,hub_angle_rad_model,hub_angle_rad_residual,\
         tip_deflection_m_measured,tip_deflection_m_model,tip_deflection_m_residual"
    );
    assert_eq!(csv.lines().count(), 1 + 1001);
    let svg = std::fs::read_to_string(out.join("fit.svg")).unwrap();
    roxmltree::Document::parse(&svg).unwrap();
    // fitted again without --plot: no fit.svg of the earlier fit survives beside the new results
    ok(&strs(&args(d, o, &["--quiet"])));
    assert!(out.join("fit.json").is_file());
    assert!(!out.join("fit.svg").exists(), "a stale fit.svg was left");
}

#[test]
fn a_fit_that_does_not_converge_exits_1_with_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let data = log(dir.path());
    let out = dir.path().join("out");
    let (d, o) = (data.to_str().unwrap(), out.to_str().unwrap());
    let (code, _, err) = run(&strs(&args(d, o, &["--max-iterations", "1"])));
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("did not converge"), "{err}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert_eq!(j["converged"], false);
    assert!(out.join("fitted.toml").is_file() && out.join("fit.csv").is_file());
}

#[test]
fn the_default_folder_is_named_after_the_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let data = log(dir.path());
    let a = args(data.to_str().unwrap(), "unused", &["--quiet"]);
    // drop `-o unused`
    let a: Vec<&str> = a
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != 4 && *i != 5)
        .map(|(_, s)| s.as_str())
        .collect();
    let st = flexlink()
        .current_dir(dir.path())
        .args(&a)
        .output()
        .unwrap();
    assert_eq!(
        st.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(dir
        .path()
        .join("flexlink-out/seed-arm-fit/fit.json")
        .is_file());
}

/// One free key of a model that cannot reproduce the data (stiffness and order held at the
/// scenario's values, 30-50 % off the log's truth): the fit has a minimum but a
/// forward-difference gradient never vanishes there, so the iteration stalls. A stall whose
/// remaining Gauss-Newton step is below 1e-3 standard errors is converged (exit 0), and two
/// starts on either side reach the same estimate to a hundredth of its standard error.
#[test]
fn a_stalled_fit_at_its_minimum_is_converged() {
    let dir = tempfile::tempdir().unwrap();
    let sc = crate::common::bin::scenario("fit-seed-arm.toml");
    let log = crate::common::bin::scenario("fit-seed-arm-log.csv");
    let mut est = Vec::new();
    for (i, start) in ["0.05", "0.6"].iter().enumerate() {
        let out = dir.path().join(format!("o{i}"));
        ok(&[
            "fit",
            sc.to_str().unwrap(),
            "--data",
            log.to_str().unwrap(),
            "--free",
            "joint.damping",
            "--set",
            &format!("joint.damping={start}"),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
        assert_eq!(j["converged"], true, "{j}");
        let p = &j["parameters"][0];
        est.push((
            p["estimate"].as_f64().unwrap(),
            p["std_error"].as_f64().unwrap(),
        ));
    }
    let ((a, sa), (b, _)) = (est[0], est[1]);
    assert!((a - b).abs() <= 0.01 * sa, "{est:?}");
}
