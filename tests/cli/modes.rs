//! `flexlink modes`, `statespace` and `frf` through the binary (SPEC.md).

use crate::common::bin::{ok, scenarios};
use crate::common::data::parse_csv;

#[test]
fn modes_csv_is_exactly_modes_csv() {
    let text = ok(&[
        "modes",
        "--format",
        "csv",
        "--set",
        "tip.mass=0",
        "--count",
        "3",
    ]);
    let (header, rows) = parse_csv(&text);
    assert_eq!(
        header,
        [
            "mode",
            "lambda_per_m",
            "lambda_l",
            "omega_rad_s",
            "frequency_hz"
        ]
    );
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[0][3], 0.0, "rigid mode first");
    // pinned-free textbook values (no hub, no tip): lambda L = 3.9266023120, 7.0685827456, 10.2101761228
    for (r, want) in rows[1..]
        .iter()
        .zip([3.9266023120, 7.0685827456, 10.2101761228])
    {
        assert!((r[2] - want).abs() < 1e-9 * want, "{} vs {want}", r[2]);
        // omega = lambda^2 sqrt(EI / rho A), f = omega / 2 pi
        assert!((r[4] - r[3] / (2.0 * std::f64::consts::PI)).abs() < 1e-12 * r[4]);
    }
}

#[test]
fn modes_json_and_table_and_output_file() {
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["modes", "--format", "json"])).unwrap();
    assert_eq!(json["model"], "eb-fractional");
    assert_eq!(json["modes"].as_array().unwrap().len(), 4);
    assert!(json["modal_mass_kg_m2"].as_f64().unwrap() > 0.0);
    let table = ok(&["modes"]);
    assert!(table.contains("modal mass J") && table.contains("joint spring"));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.csv");
    let shapes = dir.path().join("shapes.csv");
    let stdout = ok(&[
        "modes",
        "--format",
        "csv",
        "-o",
        p.to_str().unwrap(),
        "--shapes",
        shapes.to_str().unwrap(),
    ]);
    assert!(stdout.is_empty());
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        ok(&["modes", "--format", "csv"])
    );
    let (header, rows) = parse_csv(&std::fs::read_to_string(&shapes).unwrap());
    assert_eq!(header[..5], ["x_m", "phi0", "psi0", "phi1", "psi1"]);
    assert_eq!(rows.first().unwrap()[0], 0.0);
    assert!((rows.last().unwrap()[0] - 0.96).abs() < 1e-15);
    // rigid mode: phi0 = x, psi0 = 1
    for r in &rows {
        assert!((r[1] - r[0]).abs() < 1e-14 && (r[2] - 1.0).abs() < 1e-14);
    }
}

#[test]
fn quanser_free_and_locked_hub_as_documented() {
    let q = scenarios().join("quanser-flexgage.toml");
    let q = q.to_str().unwrap();
    let (_, free) = parse_csv(&ok(&["modes", q, "--format", "csv", "--count", "1"]));
    let (_, locked) = parse_csv(&ok(&[
        "modes",
        q,
        "--format",
        "csv",
        "--count",
        "1",
        "--set",
        "hub.boundary=clamped",
    ]));
    // The figures the scenario's comments state (4 digits).
    assert!((free[1][4] - 5.568).abs() < 5e-4, "{}", free[1][4]);
    assert!((locked[0][4] - 3.494).abs() < 5e-4, "{}", locked[0][4]);
    // locked hub = clamped-free: lambda L = 1.8751040687
    assert!((locked[0][2] - 1.8751040687).abs() < 1e-9);
}

/// `--method fem` runs the independent finite-element model: its frequencies lie above the
/// exact ones (Rayleigh-Ritz upper bounds) and within its O(h^4) discretisation error, which
/// for 64+ Hermite elements and the first modes is below 1e-6 relative.
#[test]
fn fem_method_agrees_with_exact() {
    let (_, exact) = parse_csv(&ok(&["modes", "--format", "csv", "--count", "3"]));
    let (_, fem) = parse_csv(&ok(&[
        "modes", "--format", "csv", "--count", "3", "--method", "fem",
    ]));
    assert_eq!(exact.len(), fem.len());
    for (e, f) in exact.iter().zip(&fem).skip(1) {
        assert!(
            f[3] >= e[3] * (1.0 - 1e-12),
            "FE below exact: {} < {}",
            f[3],
            e[3]
        );
        assert!((f[3] - e[3]) / e[3] < 1e-6, "{} vs {}", f[3], e[3]);
    }
    let q = scenarios().join("quanser-flexgage.toml");
    let q = q.to_str().unwrap();
    for theory in ["euler-bernoulli", "rayleigh", "shear", "timoshenko"] {
        let t = format!("beam.theory={theory}");
        let (_, exact) = parse_csv(&ok(&[
            "modes", q, "--format", "csv", "--count", "3", "--set", &t,
        ]));
        let (_, fem) = parse_csv(&ok(&[
            "modes", q, "--format", "csv", "--count", "3", "--set", &t, "--method", "fem",
        ]));
        for (e, f) in exact.iter().zip(&fem).skip(1) {
            // shear-deformable elements converge at O(h^2): 1e-4 relative at 64 elements
            assert!(
                (f[3] - e[3]).abs() / e[3] < 1e-4,
                "{theory}: {} vs {}",
                f[3],
                e[3]
            );
        }
    }
}
