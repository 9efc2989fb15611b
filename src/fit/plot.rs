//! `fit.svg` (`flexlink fit --plot`): one panel per fitted column, the measured series (grey)
//! and the fitted model (colour) over `time_s`, or over `frequency_hz` on a log axis for a
//! frequency response (the panels `magnitude_db`, `phase_deg` or `real`, `imag` are then its
//! Bode or Cartesian plots). Plotters' SVG backend without a font engine, as
//! [`crate::plot`]. A series longer than [`MAX_POINTS`] is drawn every `k`-th point (so that
//! the file stays small; the CSV keeps every value).

use plotters::prelude::*;

use super::data::Domain;
use super::FitOutcome;
use crate::plot::PlotError;

/// Most points drawn per series.
pub const MAX_POINTS: usize = 4000;

const WHAT: &str = "fit.svg";

fn draw_err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw {
        what: WHAT,
        reason: format!("{e:?}"),
    }
}

/// A padded range of the values.
fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return 0.0..1.0;
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1e-300) * 0.05 + f64::MIN_POSITIVE
    };
    (lo - pad)..(hi + pad)
}

/// The SVG document.
///
/// # Errors
/// [`PlotError::Draw`] if plotters fails.
pub fn fit_svg(o: &FitOutcome) -> Result<String, PlotError> {
    let n = o.data.columns.len();
    let (w, h) = (1000u32, 60 + 280 * n as u32);
    let x = &o.data.abscissa;
    let stride = x.len().div_ceil(MAX_POINTS).max(1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let title = format!(
            "{}: fit to {}",
            o.fitted.name,
            o.data
                .path
                .file_name()
                .map_or_else(String::new, |f| f.to_string_lossy().into_owned())
        );
        let root = root.titled(&title, ("sans-serif", 22)).map_err(draw_err)?;
        let panels = root.split_evenly((n, 1));
        let xr = range(x.iter().copied());
        for (j, col) in o.data.columns.iter().enumerate() {
            let measured: Vec<(f64, f64)> = x
                .iter()
                .zip(&col.values)
                .step_by(stride)
                .map(|(a, b)| (*a, *b))
                .collect();
            let model: Vec<(f64, f64)> = x
                .iter()
                .zip(&o.model[j])
                .step_by(stride)
                .map(|(a, b)| (*a, *b))
                .collect();
            let yr = range(col.values.iter().chain(&o.model[j]).copied());
            let mut chart = ChartBuilder::on(&panels[j]);
            chart.margin(10).x_label_area_size(40).y_label_area_size(90);
            macro_rules! body {
                ($chart:expr, $xdesc:expr) => {{
                    let mut c = $chart;
                    c.configure_mesh()
                        .x_desc($xdesc)
                        .y_desc(col.name.as_str())
                        .draw()
                        .map_err(draw_err)?;
                    c.draw_series(LineSeries::new(measured, RGBColor(150, 150, 150)))
                        .map_err(draw_err)?
                        .label("measured")
                        .legend(|(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(150, 150, 150))
                        });
                    c.draw_series(LineSeries::new(
                        model,
                        RGBColor(31, 119, 180).stroke_width(2),
                    ))
                    .map_err(draw_err)?
                    .label("model")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(31, 119, 180))
                    });
                    c.configure_series_labels()
                        .background_style(WHITE.mix(0.8))
                        .border_style(BLACK)
                        .draw()
                        .map_err(draw_err)?;
                }};
            }
            match o.data.domain {
                Domain::Time => {
                    body!(
                        chart.build_cartesian_2d(xr.clone(), yr).map_err(draw_err)?,
                        "time (s)"
                    )
                }
                Domain::Frequency => {
                    let lo = x[0].max(f64::MIN_POSITIVE);
                    let hi = x[x.len() - 1].max(lo * 1.0001);
                    body!(
                        chart
                            .build_cartesian_2d((lo..hi).log_scale(), yr)
                            .map_err(draw_err)?,
                        "frequency (Hz)"
                    )
                }
            }
        }
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}
