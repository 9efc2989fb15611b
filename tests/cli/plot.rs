//! `--plot` SVGs (issue 6 item 4): each figure parses as XML, holds the expected series and the
//! axis labels, and degenerate inputs give a picture or an error, never a panic.
//!
//! Set `FLEXLINK_PLOT_DIR=/some/dir` to keep the SVGs of the realistic cases for viewing.

use crate::common::bin::run;
use crate::common::data::parse_csv;
use flexlink::output::Table;
use flexlink::plot::{bode_svg, modes_svg, sweep_svg, tip_svg, InputKind, PlotError, Sweep};
use std::f64::consts::PI;

/// tip.csv of a realistic run: hub angle a smooth step to 0.05 rad (time constant 0.2 s), link
/// length 1 m, tip deflection a 6 Hz oscillation of amplitude 1e-3 m decaying with damping ratio
/// 0.02, over 5 s at 1 ms.
fn tip_table() -> Table {
    let mut t = Table::new([
        "time_s",
        "hub_angle_rad",
        "hub_rate_rad_s",
        "tip_position_m",
        "tip_deflection_m",
        "input",
        "joint_torque_nm",
    ]);
    let (tau, w, zeta, len) = (0.2, 2.0 * PI * 6.0, 0.02, 1.0);
    for k in 0..=5000 {
        let time = k as f64 * 1e-3;
        let hub = 0.05 * (1.0 - (-time / tau).exp() * (1.0 + time / tau));
        let rate = 0.05 * time / (tau * tau) * (-time / tau).exp();
        let defl = 1e-3 * (-zeta * w * time).exp() * (w * time).sin();
        t.rows.push(vec![
            time,
            hub,
            rate,
            len * hub + defl,
            defl,
            1.0,
            0.1 * hub,
        ]);
    }
    t
}

/// Pinned-free Euler-Bernoulli beam of length 1 m: the rigid mode `phi0 = x` and the first three
/// flexible modes `phi = sin(b x) + (sin b / sinh b) sinh(b x)` with `tan b = tanh b`
/// (b = 3.9266, 7.0686, 10.2102; Blevins, table 8-1), each scaled to unit tip value, and their
/// slopes `psi = phi'`. 201 points.
fn shapes_table() -> Table {
    let betas: [f64; 3] = [3.926_602, 7.068_583, 10.210_176];
    let mut header = vec!["x_m".to_owned(), "phi0".to_owned(), "psi0".to_owned()];
    for i in 1..=betas.len() {
        header.push(format!("phi{i}"));
        header.push(format!("psi{i}"));
    }
    let mut t = Table::new(header);
    for k in 0..=200 {
        let x = k as f64 / 200.0;
        let mut row = vec![x, x, 1.0];
        for b in betas {
            let r = b.sin() / b.sinh();
            let tip = b.sin() + r * b.sinh();
            row.push(((b * x).sin() + r * (b * x).sinh()) / tip);
            row.push(b * ((b * x).cos() + r * (b * x).cosh()) / tip);
        }
        t.rows.push(row);
    }
    t
}

/// Bode data of two lightly damped modes, `G(s) = 1/(s^2 + 2 z w1 s + w1^2) - 0.4/(s^2 + 2 z w2
/// s + w2^2)` with f1 = 6 Hz, f2 = 35 Hz, z = 0.02, 400 log-spaced points 0.1 .. 200 Hz, phase
/// unwrapped.
fn frf_table() -> Table {
    let mut t = Table::new(["frequency_hz", "magnitude_db", "phase_deg"]);
    let modes = [(1.0, 2.0 * PI * 6.0), (-0.4, 2.0 * PI * 35.0)];
    let z = 0.02;
    let mut last_phase: Option<f64> = None;
    for k in 0..400 {
        let f = 0.1 * (2000f64).powf(k as f64 / 399.0);
        let w = 2.0 * PI * f;
        let (mut re, mut im) = (0.0, 0.0);
        for (a, wn) in modes {
            // a / (wn^2 - w^2 + j 2 z wn w)
            let (dr, di) = (wn * wn - w * w, 2.0 * z * wn * w);
            let d2 = dr * dr + di * di;
            re += a * dr / d2;
            im -= a * di / d2;
        }
        let mag = 20.0 * (re * re + im * im).sqrt().log10();
        let mut phase = im.atan2(re).to_degrees();
        if let Some(p) = last_phase {
            while phase - p > 180.0 {
                phase -= 360.0;
            }
            while phase - p < -180.0 {
                phase += 360.0;
            }
        }
        last_phase = Some(phase);
        t.rows.push(vec![f, mag, phase]);
    }
    t
}

/// A 7 x 3 sweep over joint.alpha and hub.inertia_kg_m2 with a peak deflection of order 1e-3 m.
fn sweep_data() -> (Vec<String>, Vec<Vec<f64>>, Vec<f64>) {
    let keys = vec!["joint.alpha".to_owned(), "hub.inertia_kg_m2".to_owned()];
    let mut values = Vec::new();
    let mut metric = Vec::new();
    for j in [0.1, 0.2, 0.4] {
        for i in 0..7 {
            let alpha = 0.3 + 0.1 * i as f64;
            values.push(vec![alpha, j]);
            metric.push(1e-3 * (1.0 + alpha * alpha) / (1.0 + 5.0 * j));
        }
    }
    (keys, values, metric)
}

/// A sweep plot whose key labels are the keys.
fn sw(
    keys: &[String],
    values: &[Vec<f64>],
    metric: &str,
    metric_values: &[f64],
    title: &str,
) -> Result<String, PlotError> {
    sweep_svg(&Sweep {
        keys,
        key_labels: keys,
        values,
        metric,
        metric_values,
        title,
    })
}

fn keep(name: &str, svg: &str) {
    if let Ok(dir) = std::env::var("FLEXLINK_PLOT_DIR") {
        std::fs::write(std::path::Path::new(&dir).join(name), svg).unwrap();
    }
}

/// Parsed facts of an SVG: the data series (coloured polylines; axes and ticks are black
/// polylines, grid lines `<line>`), the legend samples among them (two-point horizontal
/// polylines) and all `<text>` contents.
struct Svg {
    series: usize,
    legend_samples: usize,
    texts: Vec<String>,
    /// Fill colours of the `<rect>`s other than the white background and legend box.
    fills: Vec<String>,
    /// Stroke colours of the data series.
    strokes: Vec<String>,
}

fn parse(svg: &str) -> Svg {
    let doc = roxmltree::Document::parse(svg).expect("SVG must be well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let mut series = 0;
    let mut legend_samples = 0;
    let mut texts = Vec::new();
    let mut fills = Vec::new();
    let mut strokes = Vec::new();
    for n in doc.descendants() {
        match n.tag_name().name() {
            "polyline" if !matches!(n.attribute("stroke"), Some("#000000" | "#FFFFFF")) => {
                let pts: Vec<(f64, f64)> = n
                    .attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').expect("x,y");
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect();
                let sample = pts.len() == 2 && pts[0].1 == pts[1].1 && pts[1].0 > pts[0].0;
                if sample {
                    legend_samples += 1;
                } else if !pts.is_empty() {
                    series += 1;
                    strokes.push(n.attribute("stroke").unwrap_or("").to_owned());
                }
            }
            "text" => texts.push(n.text().unwrap_or("").trim().to_owned()),
            "rect" => {
                if let Some(f) = n.attribute("fill") {
                    if f != "#FFFFFF" && f != "none" {
                        fills.push(f.to_owned());
                    }
                }
            }
            _ => {}
        }
    }
    Svg {
        series,
        legend_samples,
        texts,
        fills,
        strokes,
    }
}

fn has_text(s: &Svg, want: &str) -> bool {
    s.texts.iter().any(|t| t == want)
}

/// Keep a figure (`FLEXLINK_PLOT_DIR`), parse it, and check its number of data series and that
/// every label is among its texts.
fn checked(name: &str, svg: &str, series: usize, labels: &[&str]) -> Svg {
    keep(name, svg);
    let s = parse(svg);
    assert_eq!(s.series, series, "{name}");
    for label in labels {
        assert!(has_text(&s, label), "missing text {label:?}: {:?}", s.texts);
    }
    s
}

#[test]
fn tip_plot_has_four_panels_with_units_and_the_torques() {
    let title = "seed-arm (eb-fractional, trapezoidal)";
    let svg = tip_svg(&tip_table(), title, InputKind::MotorTorque).unwrap();
    let axes = [
        "time (s)",
        "tip position (m)",
        "tip deflection (m)",
        "hub angle (rad)",
        "torque (N m)",
        "motor torque (input)",
        "joint torque",
    ];
    // position, deflection, hub angle, and the two torques in one panel
    let s = checked("tip.svg", &svg, 5, &axes);
    assert!(has_text(&s, title), "{:?}", s.texts);
    assert_eq!(s.legend_samples, 2);
    // 1e-3 m deflection ticks carry a common exponent, not 0.000 or 0.001 rounding.
    assert!(s.texts.iter().any(|t| t.ends_with("e-3")), "{:?}", s.texts);
    // 5001 samples are thinned to at most 4 per pixel column of a 1000 px wide figure.
    assert!(svg.len() < 600_000, "SVG of {} bytes", svg.len());
}

/// A spin-up (clamped hub, prescribed hub angle up to 60 rad): no tip position panel (an arc
/// of 60 m), the prescribed hub angle and the joint torque alone.
#[test]
fn large_rotation_plots_deflection_and_hub_angle_not_the_arc() {
    let mut t = tip_table();
    for r in &mut t.rows {
        let time = r[0];
        r[1] = 12.0 * time; // hub angle, rad
        r[3] = r[1] + r[4]; // the arc L theta + w with L = 1 m
        r[5] = r[1]; // the input is the hub angle
    }
    let svg = tip_svg(&t, "spin-up", InputKind::HubAngle).unwrap();
    let labels = [
        "tip deflection (m)",
        "hub angle, prescribed (rad)",
        "joint torque (N m)",
    ];
    let s = checked("tip_spin.svg", &svg, 3, &labels);
    assert!(!has_text(&s, "tip position (m)"), "{:?}", s.texts);
    assert_eq!(s.legend_samples, 0);
}

#[test]
fn modes_plot_labels_each_mode_with_its_frequency_and_marks_the_rigid_mode() {
    // Frequencies of the test shapes for EI = rho A = 1: omega = b^2 (rad/s).
    let f: Vec<f64> = [0.0, 3.926_602_f64, 7.068_583, 10.210_176]
        .iter()
        .map(|b| b * b / (2.0 * PI))
        .collect();
    let svg = modes_svg(&shapes_table(), "pinned-free modes", &f, true).unwrap();
    let legend = [
        "mode 0: rigid (0 Hz)",
        "mode 1: 2.454 Hz",
        "mode 2: 7.952 Hz",
        "mode 3: 16.59 Hz",
    ];
    let s = checked("modes.svg", &svg, 4, &legend);
    for label in [
        "position along the link x (m)",
        "displacement shape phi_i(x) (m per unit q_i)",
    ] {
        assert!(has_text(&s, label), "missing text {label:?}: {:?}", s.texts);
    }
    assert_eq!(s.legend_samples, 4);
    assert!(!s.texts.iter().any(|t| t.starts_with("mode psi")));
    // Without frequencies (or a clamped hub): bare indices, no rigid mode.
    let s = parse(&modes_svg(&shapes_table(), "m", &[], false).unwrap());
    assert!(has_text(&s, "mode 0") && !s.texts.iter().any(|t| t.contains("rigid")));
}

#[test]
fn bode_plot_has_magnitude_and_phase_over_log_frequency() {
    let svg = bode_svg(&frf_table(), "seed-arm").unwrap();
    let labels = [
        "frequency (Hz)",
        "tip position / motor torque (dB re 1 m/(N m))",
        "phase (deg)",
        "0.1",
        "1",
        "10",
        "100",
    ];
    let s = checked("frf.svg", &svg, 2, &labels);
    // The axis ends where the data end (200 Hz), not at the next decade.
    assert!(!has_text(&s, "1000"), "{:?}", s.texts);
}

#[test]
fn two_key_sweep_is_a_heat_map_with_a_colour_bar() {
    let (keys, values, metric) = sweep_data();
    let labels = vec!["joint.alpha".to_owned(), "hub.inertia (kg m^2)".to_owned()];
    let svg = sweep_svg(&Sweep {
        keys: &keys,
        key_labels: &labels,
        values: &values,
        metric: "peak tip deflection (m)",
        metric_values: &metric,
        title: "sweep",
    })
    .unwrap();
    let s = checked(
        "sweep.svg",
        &svg,
        0,
        &[
            "joint.alpha",
            "hub.inertia (kg m^2)",
            "peak tip deflection (m)",
        ],
    );
    // 21 cells of distinct colours (the metric differs in every run), 64 colour-bar bands.
    let cells: std::collections::BTreeSet<&String> = s.fills.iter().collect();
    assert!(s.fills.len() >= 21 + 64, "{} rects", s.fills.len());
    assert!(cells.len() >= 21 + 60, "{} colours", cells.len());
    // A failed run: a grey cell, named in the title.
    let mut failed = metric.clone();
    failed[3] = f64::NAN;
    let s = parse(&sw(&keys, &values, "m", &failed, "sweep").unwrap());
    assert!(has_text(&s, "sweep (1 failed: grey)"), "{:?}", s.texts);
    assert!(s.fills.iter().any(|f| f == "#DDDDDD"), "{:?}", s.fills);
    // One key: one line, no legend.
    let one: Vec<Vec<f64>> = values[..7].iter().map(|v| vec![v[0]]).collect();
    let svg = sw(&keys[..1], &one, "peak_tip_deflection_m", &metric[..7], "s").unwrap();
    let s = parse(&svg);
    assert_eq!((s.series, s.legend_samples), (1, 0));
    // Three keys: one line per combination of the last two; a failed run (NaN) is left out and
    // breaks its line: the two lines of b=2 are drawn in two pieces each (single points give
    // one-point polylines).
    let keys3 = vec!["a".to_owned(), "b".to_owned(), "c".to_owned()];
    let mut v3 = Vec::new();
    let mut m3 = Vec::new();
    for b in [1.0, 2.0] {
        for c in [10.0, 20.0] {
            for a in [0.0, 1.0, 2.0] {
                v3.push(vec![a, b, c]);
                m3.push(if a == 1.0 && b == 2.0 {
                    f64::NAN
                } else {
                    a + b + c
                });
            }
        }
    }
    let svg = sw(&keys3, &v3, "m", &m3, "three keys").unwrap();
    keep("sweep3.svg", &svg);
    let s = parse(&svg);
    assert_eq!((s.series, s.legend_samples), (6, 4));
    assert!(has_text(&s, "b=2, c=20"), "{:?}", s.texts);
}

#[test]
fn many_sweep_lines_cap_the_legend_and_never_repeat_a_colour() {
    let keys = vec!["a".to_owned(), "b".to_owned(), "c".to_owned()];
    let mut v = Vec::new();
    let mut m = Vec::new();
    for b in 0..20 {
        for a in 0..3 {
            v.push(vec![a as f64, b as f64, 1.0]);
            m.push((a * b) as f64);
        }
    }
    let svg = sw(&keys, &v, "m", &m, "twenty lines").unwrap();
    keep("sweep20.svg", &svg);
    let s = parse(&svg);
    assert_eq!(s.series, 20);
    assert_eq!(s.legend_samples, 11);
    assert!(has_text(&s, "+ 9 more"), "{:?}", s.texts);
    let colours: std::collections::BTreeSet<&String> = s.strokes.iter().collect();
    assert_eq!(colours.len(), 20, "{:?}", s.strokes);
}

fn tip_rows(rows: Vec<[f64; 7]>) -> Table {
    let mut t = tip_table();
    t.rows = rows.into_iter().map(|r| r.to_vec()).collect();
    t
}

#[test]
fn degenerate_inputs_give_a_picture_or_an_error() {
    // Constant series (all zero: a run at rest) and a single row.
    let rest = tip_rows(
        (0..10)
            .map(|k| [k as f64, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .collect(),
    );
    let svg = tip_svg(&rest, "at rest", InputKind::MotorTorque).unwrap();
    keep("tip_rest.svg", &svg);
    let s = parse(&svg);
    assert_eq!(s.series, 5);
    let constant = tip_rows(
        (0..10)
            .map(|k| [k as f64, 0.05, 0.0, 0.05, 1e-3, 0.0, 0.0])
            .collect(),
    );
    parse(&tip_svg(&constant, "constant", InputKind::MotorTorque).unwrap());
    let single = tip_rows(vec![[0.0, 0.05, 0.0, 0.05, 1e-3, 0.0, 0.0]]);
    let svg = tip_svg(&single, "single row", InputKind::MotorTorque).unwrap();
    keep("tip_single.svg", &svg);
    parse(&svg);
    // Huge but drawable range, tiny range on a large offset.
    let huge = tip_rows(vec![
        [0.0, -1e100, 0.0, 1e-300, 1e6, 0.0, 0.0],
        [1.0, 1e100, 0.0, 0.0, 1e6 + 1e-10, 0.0, 0.0],
    ]);
    let svg = tip_svg(&huge, "huge", InputKind::MotorTorque).unwrap();
    keep("tip_huge.svg", &svg);
    parse(&svg);
    // Too wide to subtract, non-finite, empty, ragged, missing columns: errors.
    let too_wide = tip_rows(vec![
        [0.0, -1e300, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0, 1e300, 0.0, 0.0, 0.0, 0.0, 0.0],
    ]);
    assert!(matches!(
        tip_svg(&too_wide, "x", InputKind::MotorTorque),
        Err(PlotError::RangeTooWide { .. })
    ));
    let nan = tip_rows(vec![[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]]);
    assert!(matches!(
        tip_svg(&nan, "x", InputKind::MotorTorque),
        Err(PlotError::NonFinite { row: 0, .. })
    ));
    assert!(matches!(
        tip_svg(&tip_rows(vec![]), "x", InputKind::MotorTorque),
        Err(PlotError::Empty { .. })
    ));
    let mut ragged = tip_table();
    ragged.rows[3].pop();
    assert!(matches!(
        tip_svg(&ragged, "x", InputKind::MotorTorque),
        Err(PlotError::RaggedRow { row: 3, .. })
    ));
    assert!(matches!(
        tip_svg(&frf_table(), "x", InputKind::MotorTorque),
        Err(PlotError::MissingColumn { .. })
    ));
    assert!(matches!(
        modes_svg(&tip_table(), "x", &[], false),
        Err(PlotError::MissingColumn { .. })
    ));

    // Modes: one sample point; Bode: one frequency, a frequency on a power of ten, zero Hz.
    let mut shapes = shapes_table();
    shapes.rows.truncate(1);
    parse(&modes_svg(&shapes, "one point", &[], false).unwrap());
    let mut frf = frf_table();
    frf.rows = vec![vec![10.0, -3.0, -90.0]];
    parse(&bode_svg(&frf, "one frequency").unwrap());
    frf.rows = vec![vec![5.0, -3.0, -90.0], vec![5.5, -3.0, -90.0]];
    let svg = bode_svg(&frf, "narrow band").unwrap();
    keep("frf_narrow.svg", &svg);
    parse(&svg);
    frf.rows = vec![vec![1e-100, -3.0, -90.0], vec![1e100, -3.0, -90.0]];
    parse(&bode_svg(&frf, "200 decades").unwrap());
    frf.rows = vec![vec![0.0, -3.0, -90.0], vec![1.0, -3.0, -90.0]];
    assert!(matches!(
        bode_svg(&frf, "x"),
        Err(PlotError::FrequencyOutOfRange { row: 0, .. })
    ));

    // Sweeps: one run, all runs failed, mismatched lengths, no key.
    let keys = vec!["joint.alpha".to_owned()];
    let svg = sw(&keys, &[vec![0.5]], "m", &[1e-3], "one run").unwrap();
    keep("sweep_one.svg", &svg);
    parse(&svg);
    assert!(matches!(
        sw(&keys, &[vec![0.5]], "m", &[f64::NAN], "x"),
        Err(PlotError::NullMetric { runs: 1, .. })
    ));
    assert!(matches!(
        sw(&keys, &[vec![0.5]], "m", &[], "x"),
        Err(PlotError::Shape { .. })
    ));
    assert!(matches!(
        sw(&[], &[], "m", &[], "x"),
        Err(PlotError::Shape { .. })
    ));
}

#[test]
fn titles_and_labels_are_escaped() {
    let title = "alpha < 1 & D^α — \"quoted\"";
    let s = parse(&tip_svg(&tip_table(), title, InputKind::MotorTorque).unwrap());
    assert!(has_text(&s, title), "{:?}", s.texts);
    let keys = vec!["a<b".to_owned()];
    let s = parse(&sw(&keys, &[vec![1.0], vec![2.0]], "m&n", &[1.0, 2.0], "t").unwrap());
    assert!(has_text(&s, "a<b") && has_text(&s, "m&n"), "{:?}", s.texts);
}

const POOL: [f64; 15] = [
    0.0,
    -0.0,
    5e-324,
    1e-300,
    -1e-12,
    1e-3,
    1.0,
    -7.5,
    1e6,
    1e6 + 1e-9,
    1.5e149,
    -1.5e149,
    1e151,
    f64::NAN,
    f64::INFINITY,
];

/// Tables of `cols` columns and 1..6 rows drawn from awkward values (zeros, subnormals, 1e-300,
/// +-1.5e149, too large, NaN, inf, repeats, unsorted), 300 cases from a fixed xorshift seed.
fn awkward_tables(cols: usize) -> Vec<Vec<Vec<f64>>> {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d + cols as u64;
    let mut next = |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    (0..300)
        .map(|_| {
            let rows = 1 + next(6);
            (0..rows)
                .map(|_| (0..cols).map(|_| POOL[next(POOL.len())]).collect())
                .collect()
        })
        .collect()
}

// Each awkward table gives a well-formed SVG or an error, never a panic or a hang.

#[test]
fn awkward_tip_tables() {
    for rows in awkward_tables(7) {
        let mut tip = tip_table();
        tip.rows = rows;
        if let Ok(svg) = tip_svg(&tip, "awkward", InputKind::MotorTorque) {
            parse(&svg);
        }
    }
}

#[test]
fn awkward_shape_tables() {
    for rows in awkward_tables(5) {
        let mut shapes = Table::new(["x_m", "phi0", "psi0", "phi1", "psi1"]);
        shapes.rows = rows;
        if let Ok(svg) = modes_svg(&shapes, "awkward", &[], false) {
            parse(&svg);
        }
    }
}

#[test]
fn awkward_frf_tables() {
    for rows in awkward_tables(3) {
        let mut frf = frf_table();
        frf.rows = rows
            .into_iter()
            .map(|r| r.into_iter().map(f64::abs).collect())
            .collect();
        if let Ok(svg) = bode_svg(&frf, "awkward") {
            parse(&svg);
        }
    }
}

#[test]
fn awkward_sweeps() {
    let keys = vec!["a".to_owned(), "b".to_owned()];
    for rows in awkward_tables(3) {
        let values: Vec<Vec<f64>> = rows.iter().map(|r| r[..2].to_vec()).collect();
        let metric: Vec<f64> = rows.iter().map(|r| r[2]).collect();
        if let Ok(svg) = sw(&keys, &values, "m", &metric, "awkward") {
            parse(&svg);
        }
    }
}

/// `simulate --plot --animate`: link.svg animates the link's points with SMIL, one frame per
/// sampled time, and the tip of each frame is the tip of tip.csv: `(L cos theta - k v sin
/// theta, L sin theta + k v cos theta)` with `v = tip_deflection_m` and the exaggeration `k` of
/// the file. The points are written to 6 significant digits of `L`, so they agree to
/// `1e-5 L`.
#[test]
fn animation_frames_end_at_the_tip_of_tip_csv() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = out.to_str().unwrap();
    let args = [
        "simulate",
        "-q",
        "-o",
        o,
        "--plot",
        "--animate",
        "--set",
        "simulation.duration=0.5",
        "--set",
        "simulation.step=1e-3",
        "--set",
        "output.every=1",
    ];
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(0), "{err}");
    let text = std::fs::read_to_string(out.join("link.svg")).unwrap();
    keep("link.svg", &text);
    let doc = roxmltree::Document::parse(&text).unwrap();
    let link = doc
        .descendants()
        .find(|n| n.attribute("data-exaggeration").is_some())
        .expect("the animated link");
    let k: f64 = link
        .attribute("data-exaggeration")
        .unwrap()
        .parse()
        .unwrap();
    let len: f64 = link.attribute("data-length-m").unwrap().parse().unwrap();
    let anim = link.children().find(|n| n.has_tag_name("animate")).unwrap();
    assert_eq!(anim.attribute("attributeName"), Some("points"));
    assert_eq!(anim.attribute("repeatCount"), Some("indefinite"));
    let frames: Vec<&str> = anim.attribute("values").unwrap().split(';').collect();
    let (header, rows) = parse_csv(&std::fs::read_to_string(out.join("tip.csv")).unwrap());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (th, v) = (col("hub_angle_rad"), col("tip_deflection_m"));
    // 501 samples: 200 frames at rows k * 500 / 199
    assert_eq!(frames.len(), 200);
    let mut largest = 0.0f64;
    for (f, frame) in frames.iter().enumerate() {
        let row = &rows[f * (rows.len() - 1) / 199];
        let (s, c) = row[th].sin_cos();
        let want = (len * c - k * row[v] * s, len * s + k * row[v] * c);
        let tip = frame.split_whitespace().last().unwrap();
        let (x, y) = tip.split_once(',').unwrap();
        let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
        assert!(
            (x - want.0).abs() <= 1e-5 * len && (y - want.1).abs() <= 1e-5 * len,
            "frame {f}: tip ({x}, {y}), tip.csv gives {want:?}"
        );
        largest = largest.max((k * row[v]).abs());
    }
    // the exaggeration makes the largest deflection 5 .. 15 % of L, or is 1
    assert!(
        k == 1.0 || (0.05 * len..=0.15 * len).contains(&largest),
        "{k} {largest}"
    );
    let texts = parse(&text).texts;
    assert!(
        texts
            .iter()
            .any(|t| t == &format!("deflection x {k}; 0.5 s of motion played in 2 s")),
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("seed-arm (eb-fractional")),
        "{texts:?}"
    );
    // --animate needs --plot
    let (code, _, err) = run(&["simulate", "-o", o, "--animate"]);
    assert_eq!(code, Some(2), "{err}");
}

/// `sweep --plot --metric NAME` over two keys: a heat map of that metric, axes and colour bar
/// labelled with units; an unknown metric is refused before any run (exit 2, nearest name);
/// `--metric` needs `--plot`.
#[test]
fn sweep_metric_heat_map_through_the_binary() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = crate::common::bin::seed();
    let o = tmp.path().join("sw");
    let base = [
        "sweep",
        seed.to_str().unwrap(),
        "--vary",
        "joint.stiffness=1,2",
        "--vary",
        "joint.damping=0.1,0.5",
        "--set",
        "simulation.duration=0.2",
        "--set",
        "simulation.step=1e-3",
        "--no-series",
        "-q",
        "-o",
        o.to_str().unwrap(),
    ];
    let mut args = base.to_vec();
    args.extend(["--plot", "--metric", "rms_tip_deflection_m"]);
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(0), "{err}");
    let svg = std::fs::read_to_string(o.join("sweep.svg")).unwrap();
    keep("sweep_binary.svg", &svg);
    let s = parse(&svg);
    for label in [
        "joint.stiffness (N m/rad)",
        "joint.damping (N m s^alpha/rad)",
        "rms tip deflection (m)",
    ] {
        assert!(has_text(&s, label), "missing {label:?}: {:?}", s.texts);
    }
    // four cells and the 64 bands of the colour bar
    assert!(s.fills.len() >= 4 + 64, "{}", s.fills.len());
    let mut args = base.to_vec();
    args.extend(["--plot", "--metric", "rms_tip_deflection"]);
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("did you mean `rms_tip_deflection_m`"), "{err}");
    let mut args = base.to_vec();
    args.extend(["--metric", "wall_s"]);
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(2), "{err}");
}
