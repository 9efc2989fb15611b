//! `--plot` figures as SVG (SPEC.md "Output files", issues 6 and 16): `tip.svg`, `modes.svg`, the
//! Bode plot of `frf`, the metric plot of `sweep` (a line plot, or a heat map for two varied
//! keys) and the animated link of `simulate --plot --animate` ([`link_svg`], SMIL, written
//! directly rather than through plotters).
//!
//! Every function takes the same [`Table`] that is written as CSV and returns the SVG document as
//! a `String`; the caller writes it with [`crate::output::write_atomic`]. Drawing uses plotters'
//! SVG backend only, without a font engine: text is emitted as SVG `<text>` elements (family
//! `sans-serif`) and rendered by the viewer, and label boxes are laid out with plotters' built-in
//! width estimate, so no font file or system library is needed.
//!
//! Robustness: a constant series, a single row or a single sweep run gives a padded axis range;
//! non-finite values, ranges too large to subtract in `f64`, missing columns, ragged rows and
//! non-positive frequencies on the log axis are reported as [`PlotError`], never a panic. Long
//! series are thinned per pixel column keeping each column's first, minimum, maximum and last
//! sample, so the drawn envelope (peaks included) is that of the full series.

use std::ops::Range;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::output::columns::{self, tip, SHAPE_X};
use crate::output::Table;

/// Errors of building a plot.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The table has no rows.
    #[error("cannot plot {what}: the table has no rows")]
    Empty {
        /// Which plot.
        what: &'static str,
    },
    /// Every run of a sweep has a null (non-numeric) value of the plotted metric.
    #[error(
        "cannot plot {what}: the metric `{metric}` is null in every run ({runs} runs; e.g. \
         overshoot without a step reference, or a failed run): choose another --metric"
    )]
    NullMetric {
        /// Which plot.
        what: &'static str,
        /// The metric.
        metric: String,
        /// Runs in the sweep.
        runs: usize,
    },
    /// A column the plot needs is not in the header.
    #[error("cannot plot {what}: no column `{column}` in the table")]
    MissingColumn {
        /// Which plot.
        what: &'static str,
        /// The column looked for.
        column: String,
    },
    /// A row is shorter than the header.
    #[error("cannot plot {what}: row {row} has {len} values, the header has {expected}")]
    RaggedRow {
        /// Which plot.
        what: &'static str,
        /// Row index (0-based, header not counted).
        row: usize,
        /// Values in that row.
        len: usize,
        /// Columns in the header.
        expected: usize,
    },
    /// A value is NaN or infinite.
    #[error("cannot plot {what}: `{column}` is {value} in row {row}")]
    NonFinite {
        /// Which plot.
        what: &'static str,
        /// Column name.
        column: String,
        /// Row index.
        row: usize,
        /// The value.
        value: f64,
    },
    /// The values span a range that cannot be represented on an axis.
    #[error("cannot plot {what}: `{column}` spans {lo:e} .. {hi:e}, too wide to draw")]
    RangeTooWide {
        /// Which plot.
        what: &'static str,
        /// Column name.
        column: String,
        /// Smallest value.
        lo: f64,
        /// Largest value.
        hi: f64,
    },
    /// A frequency for the log axis is not in `[MIN_FREQUENCY_HZ, MAX_FREQUENCY_HZ]`.
    #[error(
        "cannot plot {what}: frequency {value} Hz in row {row} is outside 1e-100 ..= 1e100 Hz \
         (log axis)"
    )]
    FrequencyOutOfRange {
        /// Which plot.
        what: &'static str,
        /// Row index.
        row: usize,
        /// The value.
        value: f64,
    },
    /// Inputs of different lengths.
    #[error("cannot plot {what}: {reason}")]
    Shape {
        /// Which plot.
        what: &'static str,
        /// What does not match.
        reason: String,
    },
    /// plotters failed to draw (should not happen with the in-memory SVG backend).
    #[error("cannot draw {what}: {reason}")]
    Draw {
        /// Which plot.
        what: &'static str,
        /// plotters' message.
        reason: String,
    },
}

/// Largest magnitude accepted on an axis: a wider range could overflow `hi - lo` in `f64`
/// (plotters' tick search divides by it).
const MAX_ABS: f64 = 1e150;

/// Frequencies accepted on the log axis: positive and far from underflow (plotters' log axis
/// divides by the lower end), a span of 200 decades at most.
const MIN_FREQUENCY_HZ: f64 = 1e-100;
const MAX_FREQUENCY_HZ: f64 = 1e100;

/// Series colours: Okabe-Ito palette (its black made dark grey, apart from the axes),
/// distinguishable with the common colour-vision deficiencies.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(68, 68, 68),
    RGBColor(240, 228, 66),
];

/// At most this many series get a legend entry; the rest are drawn and counted in the last entry.
const MAX_LEGEND: usize = 12;

const FONT: &str = "sans-serif";
/// Supersampling: plotters rounds every coordinate to a whole pixel, which makes dense curves
/// jagged; the figure is drawn at `S` times its size and the SVG `width`/`height` are set back
/// to the nominal size (the `viewBox` keeps the drawing), so coordinates are in 1/S pixel.
const S: u32 = 2;
const TITLE_SIZE: u32 = 22 * S;
const DESC_SIZE: u32 = 16 * S;
const LABEL_SIZE: u32 = 14 * S;
const LINE_WIDTH: u32 = 2 * S;
/// Length of a legend's line sample, nominal pixels.
const LEGEND_SAMPLE_PX: u32 = 22;
const LEGEND_MARGIN: u32 = 8 * S;
const LEGEND_AREA: u32 = 30 * S;

/// One line of a panel.
struct Series {
    label: Option<String>,
    points: Vec<(f64, f64)>,
    color: RGBColor,
    markers: bool,
}

/// A panel's content and axis descriptions.
struct Panel<'a> {
    x_desc: &'a str,
    y_desc: &'a str,
    series: Vec<Series>,
    /// Shown on this panel only (stacked panels share the x axis).
    x_labels: bool,
    legend_note: Option<String>,
}

fn draw_err<E: std::fmt::Debug>(what: &'static str) -> impl Fn(E) -> PlotError {
    move |e| PlotError::Draw {
        what,
        reason: format!("{e:?}"),
    }
}

/// Column `name` of `t`, checked finite and rectangular.
fn column(t: &Table, name: &str, what: &'static str) -> Result<Vec<f64>, PlotError> {
    let j = t
        .header
        .iter()
        .position(|h| h.trim() == name)
        .ok_or_else(|| PlotError::MissingColumn {
            what,
            column: name.to_owned(),
        })?;
    column_at(t, j, what)
}

fn column_at(t: &Table, j: usize, what: &'static str) -> Result<Vec<f64>, PlotError> {
    let mut out = Vec::with_capacity(t.rows.len());
    for (row, r) in t.rows.iter().enumerate() {
        if r.len() != t.header.len() {
            return Err(PlotError::RaggedRow {
                what,
                row,
                len: r.len(),
                expected: t.header.len(),
            });
        }
        let value = r[j];
        check_finite(value, &t.header[j], row, what)?;
        out.push(value);
    }
    Ok(out)
}

fn check_finite(value: f64, column: &str, row: usize, what: &'static str) -> Result<(), PlotError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(PlotError::NonFinite {
            what,
            column: column.to_owned(),
            row,
            value,
        })
    }
}

/// A linear axis: its range in units of `unit = 10^exp`, so that plotters always works on
/// numbers of order 1 (its tick search compares with an absolute `f64::EPSILON`, which breaks
/// down for spans like 1e-15 in SI units). Magnitudes in `[1e-2, 1e4)` keep `unit = 1`.
#[derive(Clone, Debug)]
struct Axis {
    range: Range<f64>,
    unit: f64,
    exp: i32,
    fixed: bool,
}

/// The axis covering `values` with 5% margins (none when `tight`). A constant series (span
/// below 1e-9 of its magnitude: rounding noise) gets `+-10%` of its value, or `+-1` about zero,
/// so that the axis has a span.
fn axis(
    values: impl IntoIterator<Item = f64>,
    column: &str,
    what: &'static str,
    tight: bool,
) -> Result<Axis, PlotError> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(PlotError::Empty { what });
    }
    if lo.abs() > MAX_ABS || hi.abs() > MAX_ABS {
        return Err(PlotError::RangeTooWide {
            what,
            column: column.to_owned(),
            lo,
            hi,
        });
    }
    let scale = lo.abs().max(hi.abs());
    let (lo, hi) = if hi - lo <= 1e-9 * scale {
        let pad = if scale > 0.0 { 0.1 * scale } else { 1.0 };
        (lo - pad, hi + pad)
    } else {
        let m = if tight { 0.0 } else { 0.05 * (hi - lo) };
        (lo - m, hi + m)
    };
    // The exponent of the padded range, so that the end ticks do not read 10e-4.
    let scale = lo.abs().max(hi.abs());
    let fixed = (1e-2..1e4).contains(&scale);
    let exp = if fixed {
        0
    } else {
        (scale.log10().floor() as i32).clamp(-200, 200)
    };
    let unit = 10f64.powi(exp);
    let (lo, hi) = (lo / unit, hi / unit);
    // Only reachable with the exponent clamped (|values| < 1e-200): keep plotters' span >> eps.
    let range = if hi - lo < 1e-12 {
        lo - 1.0..hi + 1.0
    } else {
        lo..hi
    };
    Ok(Axis {
        range,
        unit,
        exp,
        fixed,
    })
}

/// Log-axis range: the data's `[lo, hi]` (nudged outwards by 1e-9 so that rounding does not
/// drop a tick on an end), as long as it holds a power of ten (plotters labels only those);
/// otherwise whole decades around it, widened by a decade each side when the data sit on one
/// frequency.
fn log_range(lo: f64, hi: f64) -> Range<f64> {
    let (a, b) = (lo * (1.0 - 1e-9), hi * (1.0 + 1e-9));
    let first_decade = 10f64.powf(a.log10().ceil());
    if hi > lo && first_decade <= b {
        return a..b;
    }
    let a = lo.log10().floor();
    let mut b = hi.log10().ceil();
    if b <= a {
        b = a + 1.0;
    }
    10f64.powf(a) * (1.0 - 1e-9)..10f64.powf(b) * (1.0 + 1e-9)
}

/// Tick label text for `axis` with at most `n` labels: fixed decimals for magnitudes in
/// `[1e-2, 1e4)`, otherwise the mantissa with the axis' common exponent (`-0.5e-3, 0, 0.5e-3,
/// 1.0e-3`), with as many decimals as the tick step needs. Takes values in axis units.
fn tick_formatter(axis: &Axis, n: usize) -> impl Fn(&f64) -> String {
    let span = (axis.range.end - axis.range.start).abs();
    let (fixed, exp) = (axis.fixed, axis.exp);
    // plotters puts its ticks at multiples of the smallest step in {1, 2, 5} x 10^k with
    // `floor(span / step) + 1 <= n`; the labels need the decimals of that step.
    let n = n.max(2) as f64;
    let mut k = (span / n).log10().floor() - 1.0;
    if !(k.is_finite() && span.is_finite()) {
        // Unreachable with ranges from `axis` (finite, positive span); stay total anyway.
        k = 0.0;
    }
    let step = loop {
        let p = 10f64.powf(k);
        if let Some(s) = [p, 2.0 * p, 5.0 * p]
            .into_iter()
            .find(|s| (span / s).floor() + 1.0 <= n)
        {
            break s;
        }
        k += 1.0;
        if k > 400.0 {
            break 1.0;
        }
    };
    let decimals = ((-step.log10() - 1e-9).ceil().max(0.0) as usize).min(12);
    move |v: &f64| {
        let m = *v;
        if m.abs() < 0.5 * 10f64.powi(-(decimals as i32)) {
            // No "-0.0"; a bare 0 on an axis of mantissas.
            return if fixed {
                format!("{:.decimals$}", 0.0)
            } else {
                "0".to_owned()
            };
        }
        let s = format!("{m:.decimals$}");
        if fixed {
            s
        } else {
            format!("{s}e{exp}")
        }
    }
}

/// Labels for a log axis: plain numbers with up to 4 significant digits in `[1e-3, 1e5)`,
/// otherwise `1e6` style.
fn log_tick(v: &f64) -> String {
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{:.4}", v);
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_owned()
    } else {
        format!("{v:e}")
    }
}

/// Keep at most about `4 * buckets` points of `pts` (sorted by x): per bucket of equal x width,
/// the first, minimum, maximum and last samples in x order.
fn thin(pts: Vec<(f64, f64)>, buckets: usize) -> Vec<(f64, f64)> {
    if pts.len() <= 4 * buckets || buckets == 0 {
        return pts;
    }
    let x0 = pts[0].0;
    let x1 = pts[pts.len() - 1].0;
    let w = (x1 - x0) / buckets as f64;
    if w.is_nan() || w <= 0.0 {
        return pts;
    }
    let mut out = Vec::with_capacity(4 * buckets + 4);
    let mut i = 0;
    while i < pts.len() {
        let b = (((pts[i].0 - x0) / w) as usize).min(buckets - 1);
        let mut j = i;
        let (mut imin, mut imax) = (i, i);
        while j < pts.len() && (((pts[j].0 - x0) / w) as usize).min(buckets - 1) == b {
            if pts[j].1 < pts[imin].1 {
                imin = j;
            }
            if pts[j].1 > pts[imax].1 {
                imax = j;
            }
            j += 1;
        }
        let mut keep = [i, imin, imax, j - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(pts[k]);
                last = k;
            }
        }
        i = j;
    }
    out
}

/// Draw one panel into `area` with x coordinate spec `x`, the y range from the data.
fn draw_panel<DB, X>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    x: X,
    x_unit: f64,
    x_fmt: &dyn Fn(&f64) -> String,
    mut panel: Panel<'_>,
    what: &'static str,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let y_axis = axis(
        panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .filter(|y| y.is_finite()),
        panel.y_desc,
        what,
        false,
    )?;
    for s in &mut panel.series {
        for p in &mut s.points {
            *p = (p.0 / x_unit, p.1 / y_axis.unit);
        }
    }
    const Y_LABELS: usize = 8;
    let y_fmt = tick_formatter(&y_axis, Y_LABELS);
    let y_range = y_axis.range;
    let mut chart = ChartBuilder::on(area)
        .margin_top(8 * S)
        .margin_right(24 * S)
        .margin_left(8 * S)
        .x_label_area_size(if panel.x_labels { 48 * S } else { 14 * S })
        .y_label_area_size(90 * S)
        .build_cartesian_2d(x, y_range)
        .map_err(draw_err(what))?;
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(panel.y_desc)
        .y_labels(Y_LABELS)
        .y_label_formatter(&y_fmt)
        .x_labels(10)
        .x_label_formatter(x_fmt)
        .label_style((FONT, LABEL_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        .axis_style(ShapeStyle::from(BLACK).stroke_width(S))
        .set_all_tick_mark_size(5 * S)
        .max_light_lines(4)
        .light_line_style(RGBColor(238, 238, 238).stroke_width(S))
        .bold_line_style(RGBColor(205, 205, 205).stroke_width(S));
    if panel.x_labels {
        mesh.x_desc(panel.x_desc);
    } else {
        mesh.x_label_formatter(&|_| String::new());
    }
    mesh.draw().map_err(draw_err(what))?;

    // A legend whenever a series is labelled: several lines, or one line of a sweep whose label
    // says which value of the other keys it is.
    let labels: Vec<&str> = panel
        .series
        .iter()
        .filter_map(|s| s.label.as_deref())
        .chain(panel.legend_note.as_deref())
        .collect();
    let corner = if labels.is_empty() {
        None
    } else {
        Some(legend_corner(&chart, &panel.series, &labels))
    };
    for s in &panel.series {
        let style = ShapeStyle::from(s.color).stroke_width(LINE_WIDTH);
        // A NaN y (a failed sweep run) breaks the line; the legend goes with the first piece.
        let mut label = s.label.clone();
        for piece in s.points.split(|p| !p.1.is_finite()) {
            if piece.is_empty() {
                continue;
            }
            let line = chart
                .draw_series(LineSeries::new(piece.iter().copied(), style))
                .map_err(draw_err(what))?;
            if let Some(label) = label.take() {
                let c = s.color;
                line.label(label).legend(move |(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + (LEGEND_SAMPLE_PX * S) as i32, y)],
                        c.stroke_width(LINE_WIDTH),
                    )
                });
            }
        }
        if s.markers {
            chart
                .draw_series(
                    s.points
                        .iter()
                        .filter(|p| p.1.is_finite())
                        .map(|p| Circle::new(*p, 4 * S, ShapeStyle::from(s.color).filled())),
                )
                .map_err(draw_err(what))?;
        }
    }
    if let Some(note) = &panel.legend_note {
        chart
            .draw_series(std::iter::once(PathElement::new(
                Vec::<(f64, f64)>::new(),
                WHITE,
            )))
            .map_err(draw_err(what))?
            .label(note.clone())
            .legend(|(x, y)| Text::new("", (x, y), (FONT, LABEL_SIZE)));
    }
    if let Some(corner) = corner {
        chart
            .configure_series_labels()
            .position(corner)
            .margin(LEGEND_MARGIN)
            .legend_area_size(LEGEND_AREA)
            .label_font((FONT, LABEL_SIZE))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(draw_err(what))?;
    }
    Ok(())
}

/// The corner of the plotting area where a legend of `labels` covers the fewest data: each
/// series is sampled every few pixels along its segments and the samples inside each corner's
/// legend box (sized as plotters lays it out) are counted. Ties go to upper right, upper left,
/// lower right, lower left, in that order.
fn legend_corner<DB, X>(
    chart: &ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    series: &[Series],
    labels: &[&str],
) -> SeriesLabelPosition
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
{
    let font = (FONT, LABEL_SIZE).into_font();
    let text_w = labels
        .iter()
        .map(|l| font.box_size(l).map(|b| b.0).unwrap_or(0))
        .max()
        .unwrap_or(0) as i32;
    let font_h = font.box_size("Xg").map(|b| b.1).unwrap_or(LABEL_SIZE) as i32;
    let w = text_w + (LEGEND_AREA + 2 * LEGEND_MARGIN) as i32;
    let h = (font_h as f64 * 1.25 * labels.len() as f64) as i32 + 2 * LEGEND_MARGIN as i32;
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (left, right) = (xr.start + 5, xr.end - 5);
    let (top, bottom) = (yr.start + 5, yr.end - 5);
    let corners = [
        (SeriesLabelPosition::UpperRight, right - w, top),
        (SeriesLabelPosition::UpperLeft, left, top),
        (SeriesLabelPosition::LowerRight, right - w, bottom - h),
        (SeriesLabelPosition::LowerLeft, left, bottom - h),
    ];
    let mut counts = [0usize; 4];
    let step = (4 * S) as f64;
    for s in series {
        let px: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.1.is_finite())
            .map(|p| {
                let (x, y) = chart.backend_coord(p);
                (x as f64, y as f64)
            })
            .collect();
        let mut visit = |x: f64, y: f64| {
            for (k, &(_, cx, cy)) in corners.iter().enumerate() {
                if x >= cx as f64 && x <= (cx + w) as f64 && y >= cy as f64 && y <= (cy + h) as f64
                {
                    counts[k] += 1;
                }
            }
        };
        if let Some(&(x, y)) = px.first() {
            visit(x, y);
        }
        for seg in px.windows(2) {
            let ((x0, y0), (x1, y1)) = (seg[0], seg[1]);
            let n = (((x1 - x0).hypot(y1 - y0) / step).ceil() as usize).clamp(1, 10_000);
            for i in 1..=n {
                let t = i as f64 / n as f64;
                visit(x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            }
        }
    }
    let best = (0..4).min_by_key(|&k| (counts[k], k)).unwrap_or(0);
    corners[best].0.clone()
}

/// A blank canvas of `w x h` with `title` on top; `body` draws into the area below the title.
fn figure(
    w: u32,
    h: u32,
    title: &str,
    what: &'static str,
    body: impl FnOnce(&DrawingArea<SVGBackend<'_>, plotters::coord::Shift>) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w * S, h * S)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(what))?;
        let area = root
            .titled(title, (FONT, TITLE_SIZE))
            .map_err(draw_err(what))?;
        body(&area)?;
        root.present().map_err(draw_err(what))?;
    }
    let drawn = format!("<svg width=\"{}\" height=\"{}\"", w * S, h * S);
    let shown = format!("<svg width=\"{w}\" height=\"{h}\"");
    Ok(svg.replacen(&drawn, &shown, 1))
}

fn xy(x: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    thin(x.iter().copied().zip(y.iter().copied()).collect(), buckets)
}

/// What the `input` column of `tip.csv` holds (SPEC.md `tip.csv`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// Motor torque `tau`, N m (pinned hub).
    MotorTorque,
    /// The prescribed hub angle, rad (clamped hub): the same curve as `hub_angle_rad`.
    HubAngle,
}

impl InputKind {
    /// The input of an arm with the mode basis `modes`: the hub angle for a clamped hub, else
    /// the motor torque.
    pub fn of(modes: &crate::modes::ModeSet) -> Self {
        if modes.link.root == crate::beam::RootBoundary::Clamped {
            InputKind::HubAngle
        } else {
            InputKind::MotorTorque
        }
    }
}

/// The frequencies `omega_i / (2 pi)` (Hz) of `modes`, in mode order, for [`modes_svg`].
pub fn mode_frequencies_hz(modes: &crate::modes::ModeSet) -> Vec<f64> {
    modes
        .modes
        .iter()
        .map(|m| m.omega / (2.0 * std::f64::consts::PI))
        .collect()
}

/// Beyond this hub angle (rad) the tip position `w(L,t) = L theta + w` of `tip.csv` is an arc
/// length, not a transverse position (`theta - sin theta` is 16 % of `theta` at 1 rad), so
/// [`tip_svg`] draws the tip deflection and the hub angle only.
pub const LARGE_ROTATION_RAD: f64 = 1.0;

/// The title of a run's figures: `"<scenario> (<model>, <method>)"`, from `summary.json`'s
/// `scenario`, `model` and `method`.
pub fn run_title(scenario: &str, model: &str, method: &str) -> String {
    format!("{scenario} ({model}, {method})")
}

/// Time history of `tip.csv` (columns `time_s, hub_angle_rad, tip_position_m,
/// tip_deflection_m, input, joint_torque_nm` are read by name): stacked panels sharing the time
/// axis, tip position `w(L,t)` (m), tip deflection `w(L,t) - L theta(t)` (m, usually orders of
/// magnitude smaller, hence its own panel), hub angle `theta(t)` (rad) and the torques (N m):
/// the motor torque input `tau` with the joint torque `T_j = tau - c theta - d D^alpha theta`
/// (MODEL.md section 2) in one panel for a torque input, the joint torque alone for a
/// prescribed hub angle (`input` is then the hub angle, already drawn). When `|theta|` exceeds
/// [`LARGE_ROTATION_RAD`] the tip position panel is left out (an arc length, see there).
pub fn tip_svg(tip: &Table, title: &str, input: InputKind) -> Result<String, PlotError> {
    tip_curves_svg(&TipCurves::of(tip)?, title, input)
}

/// The width of `tip.svg`, px.
const TIP_WIDTH: u32 = 1000;
/// The pixel columns `tip.svg`'s curves are thinned to ([`thin`]).
const TIP_BUCKETS: usize = (TIP_WIDTH * S) as usize;

/// What [`tip_svg`] draws of `tip.csv`: the time range, the number of samples, whether the hub
/// angle exceeds [`LARGE_ROTATION_RAD`], and the five curves (tip position, tip deflection, hub
/// angle, input, joint torque) each thinned to [`TIP_BUCKETS`] pixel columns ([`thin`]). Built
/// from the whole table ([`Self::of`]) or while a run streams ([`PlotCopy`]): the same curves.
#[derive(Clone, Debug, PartialEq)]
pub struct TipCurves {
    t_lo: f64,
    t_hi: f64,
    count: usize,
    large: bool,
    curves: [Vec<(f64, f64)>; 5],
}

impl TipCurves {
    /// The curves of a `tip.csv` table (columns by name).
    ///
    /// # Errors
    /// [`PlotError`] for an empty table, a missing column, a ragged row, a non-finite value.
    pub fn of(tip: &Table) -> Result<Self, PlotError> {
        const WHAT: &str = "tip.svg";
        if tip.rows.is_empty() {
            return Err(PlotError::Empty { what: WHAT });
        }
        let t = column(tip, tip::TIME.name, WHAT)?;
        let pos = column(tip, tip::TIP_POSITION.name, WHAT)?;
        let defl = column(tip, tip::TIP_DEFLECTION.name, WHAT)?;
        let hub = column(tip, tip::HUB_ANGLE.name, WHAT)?;
        let tau = column(tip, tip::INPUT.name, WHAT)?;
        let joint = column(tip, tip::JOINT_TORQUE.name, WHAT)?;
        let (t_lo, t_hi) = t
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        Ok(TipCurves {
            t_lo,
            t_hi,
            count: t.len(),
            large: hub.iter().any(|h| h.abs() > LARGE_ROTATION_RAD),
            curves: [&pos, &defl, &hub, &tau, &joint].map(|y| xy(&t, y, TIP_BUCKETS)),
        })
    }
}

/// [`tip_svg`] of the curves `c`.
///
/// # Errors
/// [`PlotError`] of the time axis or of drawing.
pub fn tip_curves_svg(c: &TipCurves, title: &str, input: InputKind) -> Result<String, PlotError> {
    const WHAT: &str = "tip.svg";
    let x_axis = axis([c.t_lo, c.t_hi], tip::TIME.name, WHAT, true)?;
    let x_fmt = tick_formatter(&x_axis, 10);
    let large = c.large;
    let w = TIP_WIDTH;
    let [pos, defl, hub, tau, joint] = &c.curves;
    let line = |label: Option<&str>, y: &Vec<(f64, f64)>, color| Series {
        label: label.map(str::to_owned),
        points: y.clone(),
        color,
        markers: c.count == 1,
    };
    let mut panels: Vec<(&str, Vec<Series>)> = Vec::new();
    if !large {
        panels.push(("tip position (m)", vec![line(None, pos, PALETTE[0])]));
    }
    panels.push(("tip deflection (m)", vec![line(None, defl, PALETTE[1])]));
    let hub_desc = match input {
        InputKind::MotorTorque => "hub angle (rad)",
        InputKind::HubAngle => "hub angle, prescribed (rad)",
    };
    panels.push((hub_desc, vec![line(None, hub, PALETTE[2])]));
    panels.push(match input {
        InputKind::MotorTorque => (
            "torque (N m)",
            vec![
                line(Some("motor torque (input)"), tau, PALETTE[3]),
                line(Some("joint torque"), joint, PALETTE[6]),
            ],
        ),
        InputKind::HubAngle => ("joint torque (N m)", vec![line(None, joint, PALETTE[6])]),
    });
    let n = panels.len();
    let h = 60 + 230 * n as u32;
    figure(w, h, title, WHAT, |area| {
        let areas = area.split_evenly((n, 1));
        for (k, (y_desc, series)) in panels.into_iter().enumerate() {
            draw_panel(
                &areas[k],
                x_axis.range.clone(),
                x_axis.unit,
                &x_fmt,
                Panel {
                    x_desc: "time (s)",
                    y_desc,
                    series,
                    x_labels: k == n - 1,
                    legend_note: None,
                },
                WHAT,
            )?;
        }
        Ok(())
    })
}

/// [`thin`] of a series handed over point by point, for a series whose first and last `x` are
/// known in advance (`x0`, `x1`): the same pixel columns `floor((x - x0) / w)`,
/// `w = (x1 - x0) / buckets`, and per run of one column its first, smallest (first of equal),
/// largest and last point; and every point while there are at most `4 buckets` (where [`thin`]
/// keeps them all). Memory `O(buckets)`, `O(1)` work per point.
#[derive(Clone, Debug)]
struct Thinner {
    x0: f64,
    w: f64,
    buckets: usize,
    count: usize,
    /// Every point while `count <= 4 buckets`.
    all: Option<Vec<(f64, f64)>>,
    /// The kept points of the closed columns.
    out: Vec<(f64, f64)>,
    /// The open column: its index, and the `(index, point)` of its first, minimum, maximum and
    /// last point.
    open: Option<(usize, [Indexed; 4])>,
}

/// A point of a [`Thinner`]'s series with its index.
type Indexed = (usize, (f64, f64));

impl Thinner {
    fn new(x0: f64, x1: f64, buckets: usize) -> Self {
        Thinner {
            x0,
            w: (x1 - x0) / buckets as f64,
            buckets,
            count: 0,
            all: Some(Vec::new()),
            out: Vec::new(),
            open: None,
        }
    }

    fn push(&mut self, p: (f64, f64)) {
        let k = self.count;
        self.count += 1;
        if let Some(all) = &mut self.all {
            if self.count > 4 * self.buckets {
                self.all = None;
            } else {
                all.push(p);
            }
        }
        if self.w.is_nan() || self.w <= 0.0 || self.buckets == 0 {
            return;
        }
        let b = (((p.0 - self.x0) / self.w) as usize).min(self.buckets - 1);
        match &mut self.open {
            Some((ob, keep)) if *ob == b => {
                if p.1 < keep[1].1 .1 {
                    keep[1] = (k, p);
                }
                if p.1 > keep[2].1 .1 {
                    keep[2] = (k, p);
                }
                keep[3] = (k, p);
            }
            _ => {
                self.close();
                self.open = Some((b, [(k, p); 4]));
            }
        }
    }

    fn close(&mut self) {
        if let Some((_, mut keep)) = self.open.take() {
            keep.sort_by_key(|e| e.0);
            let mut last = usize::MAX;
            for (i, p) in keep {
                if i != last {
                    self.out.push(p);
                    last = i;
                }
            }
        }
    }

    /// The thinned series ([`thin`] of all the points pushed).
    fn finish(mut self) -> Vec<(f64, f64)> {
        match self.all.take() {
            Some(all) => all,
            None if self.w.is_nan() || self.w <= 0.0 => Vec::new(),
            None => {
                self.close();
                self.out
            }
        }
    }
}

/// The bounded copy of a streamed run that its plots are drawn from
/// ([`crate::run::run_into_with`]): [`TipCurves`] built point by point ([`Thinner`], at most
/// `4 x 2000` points a curve), and the rows of `tip.csv` (time, hub angle) and `modal.csv` at
/// the frames [`link_svg`] picks of the `kept` samples (at most [`LINK_FRAMES`]). Memory
/// `O(buckets + frames n)` whatever the run's length; `O(1)` work per kept sample (`O(n)` at a
/// frame).
#[derive(Clone, Debug)]
pub struct PlotCopy {
    curves: Vec<Thinner>,
    count: usize,
    t_lo: f64,
    t_hi: f64,
    large: bool,
    /// The kept-sample indices of the animation's frames, ascending.
    frames: Vec<usize>,
    frame_tip: Table,
    frame_modal: Option<Table>,
}

impl PlotCopy {
    /// The copy of a run of `kept` kept samples whose last is at `t_last` s (the first at 0).
    pub fn new(kept: usize, t_last: f64) -> Self {
        let nf = LINK_FRAMES.min(kept);
        let frames = (0..nf)
            .map(|k| k * (kept.max(1) - 1) / (nf.max(1) - 1).max(1))
            .collect();
        PlotCopy {
            curves: (0..5)
                .map(|_| Thinner::new(0.0, t_last, TIP_BUCKETS))
                .collect(),
            count: 0,
            t_lo: f64::INFINITY,
            t_hi: f64::NEG_INFINITY,
            large: false,
            frames,
            frame_tip: Table::new(vec![tip::TIME.name, tip::HUB_ANGLE.name]),
            frame_modal: None,
        }
    }

    /// The next kept sample: its `tip.csv` values (time, tip position, tip deflection, hub
    /// angle, input, joint torque) and its modal state `q, q'`.
    pub fn push(&mut self, t: f64, values: [f64; 5], q: &[f64], dq: &[f64]) {
        let k = self.count;
        self.count += 1;
        self.t_lo = self.t_lo.min(t);
        self.t_hi = self.t_hi.max(t);
        self.large |= values[2].abs() > LARGE_ROTATION_RAD;
        for (c, y) in self.curves.iter_mut().zip(values) {
            c.push((t, y));
        }
        if self.frames.binary_search(&k).is_ok() {
            self.frame_tip.rows.push(vec![t, values[2]]);
            let modal = self
                .frame_modal
                .get_or_insert_with(|| Table::new(columns::modal_header(q.len())));
            let mut row = Vec::with_capacity(1 + q.len() + dq.len());
            row.push(t);
            row.extend_from_slice(q);
            row.extend_from_slice(dq);
            modal.rows.push(row);
        }
    }

    /// The curves of [`tip_svg`] (`None` before the first sample).
    pub fn curves(&self) -> Option<TipCurves> {
        if self.count == 0 {
            return None;
        }
        let mut curves = self.curves.iter().cloned().map(Thinner::finish);
        let mut next = || curves.next().unwrap_or_default();
        Some(TipCurves {
            t_lo: self.t_lo,
            t_hi: self.t_hi,
            count: self.count,
            large: self.large,
            curves: [next(), next(), next(), next(), next()],
        })
    }

    /// The `tip.csv` (time, hub angle) and `modal.csv` rows of the animation's frames, for
    /// [`link_svg`] (which then takes every row as a frame).
    pub fn frames(&self) -> (&Table, Option<&Table>) {
        (&self.frame_tip, self.frame_modal.as_ref())
    }
}

/// A frequency for a legend: 4 significant digits, `0` exactly for the rigid mode.
fn hz(f: f64) -> String {
    if f == 0.0 {
        return "0".to_owned();
    }
    let digits = (3 - f.abs().log10().floor() as i32).clamp(0, 12) as usize;
    if (1e-3..1e6).contains(&f.abs()) {
        format!("{f:.digits$}")
    } else {
        format!("{f:.3e}")
    }
}

/// Mode shapes of `modes --shapes` (columns `x_m, phi0, psi0, phi1, psi1, ...`): the
/// displacement shapes `phi_i(x)` over `x`, one line per `phi` column (MODEL.md "Mode
/// normalisation": scaled to modal mass `J`, rigid mode `phi_0 = x`, so `phi_i` is in m per unit
/// modal coordinate `q_i`). `frequencies_hz[i]` is the frequency of mode `i` (column `phi<i>`),
/// written in its legend entry `mode i: f Hz`; with `rigid`, mode 0 is the rigid mode, drawn in
/// grey and labelled `mode 0: rigid (0 Hz)`. A mode without a frequency in the list is
/// labelled `mode i`. The `psi` (slope or rotation) columns are not drawn.
pub fn modes_svg(
    shapes: &Table,
    title: &str,
    frequencies_hz: &[f64],
    rigid: bool,
) -> Result<String, PlotError> {
    const WHAT: &str = "modes.svg";
    if shapes.rows.is_empty() {
        return Err(PlotError::Empty { what: WHAT });
    }
    let x = column(shapes, SHAPE_X.name, WHAT)?;
    let mut series = Vec::new();
    for (j, name) in shapes.header.iter().enumerate() {
        let name = name.trim();
        let Some(index) = name.strip_prefix("phi") else {
            continue;
        };
        let y = column_at(shapes, j, WHAT)?;
        let mut pts: Vec<(f64, f64)> = x.iter().copied().zip(y).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let i = index.parse::<usize>().ok();
        let is_rigid = rigid && i == Some(0);
        let label = match i.and_then(|i| frequencies_hz.get(i)) {
            _ if is_rigid => format!("mode {index}: rigid (0 Hz)"),
            Some(&f) => format!("mode {index}: {} Hz", hz(f)),
            None => format!("mode {index}"),
        };
        let k = if rigid {
            series.len().saturating_sub(1)
        } else {
            series.len()
        };
        let color = if is_rigid {
            RGBColor(150, 150, 150)
        } else {
            color(k)
        };
        series.push(Series {
            label: Some(label),
            points: thin(pts, (1000 * S) as usize),
            color,
            markers: x.len() == 1,
        });
    }
    if series.is_empty() {
        return Err(PlotError::MissingColumn {
            what: WHAT,
            column: "phi0".to_owned(),
        });
    }
    let legend_note = cap_legend(&mut series);
    let x_axis = axis(x.iter().copied(), SHAPE_X.name, WHAT, true)?;
    let x_fmt = tick_formatter(&x_axis, 10);
    figure(1000, 560, title, WHAT, |area| {
        draw_panel(
            area,
            x_axis.range.clone(),
            x_axis.unit,
            &x_fmt,
            Panel {
                x_desc: "position along the link x (m)",
                y_desc: "displacement shape phi_i(x) (m per unit q_i)",
                series,
                x_labels: true,
                legend_note,
            },
            WHAT,
        )
    })
}

/// Series colour `k`: the [`PALETTE`] first, then hues spaced by the golden angle (never the
/// same colour twice in one figure).
fn color(k: usize) -> RGBColor {
    if let Some(c) = PALETTE.get(k) {
        return *c;
    }
    let hue = ((k - PALETTE.len()) as f64 * 0.618_033_988_75 + 0.1).fract();
    let (r, g, b) = HSLColor(hue, 0.7, 0.42).rgb();
    RGBColor(r, g, b)
}

/// Keep legend entries for the first `MAX_LEGEND - 1` labelled series when there are more than
/// `MAX_LEGEND`; returns the note counting the others.
fn cap_legend(series: &mut [Series]) -> Option<String> {
    let n = series.len();
    if n <= MAX_LEGEND {
        return None;
    }
    for s in series.iter_mut().skip(MAX_LEGEND - 1) {
        s.label = None;
    }
    Some(format!("+ {} more", n - (MAX_LEGEND - 1)))
}

/// Bode plot of `frf.csv` (columns `frequency_hz, magnitude_db, phase_deg`): magnitude (dB) and
/// phase (deg) panels over a logarithmic frequency axis ending where the data end. Rows are sorted
/// by frequency; every frequency must be positive.
pub fn bode_svg(frf: &Table, title: &str) -> Result<String, PlotError> {
    const WHAT: &str = "frf.svg";
    if frf.rows.is_empty() {
        return Err(PlotError::Empty { what: WHAT });
    }
    let f = column(frf, columns::frf::FREQUENCY.name, WHAT)?;
    let mag = column(frf, columns::frf::MAGNITUDE.name, WHAT)?;
    let phase = column(frf, columns::frf::PHASE.name, WHAT)?;
    for (row, &value) in f.iter().enumerate() {
        if !(MIN_FREQUENCY_HZ..=MAX_FREQUENCY_HZ).contains(&value) {
            return Err(PlotError::FrequencyOutOfRange {
                what: WHAT,
                row,
                value,
            });
        }
    }
    let mut order: Vec<usize> = (0..f.len()).collect();
    order.sort_by(|&a, &b| f[a].total_cmp(&f[b]));
    let fs: Vec<f64> = order.iter().map(|&i| f[i]).collect();
    let (lo, hi) = (fs[0], fs[fs.len() - 1]);
    let x_range = log_range(lo, hi);
    let single = f.len() == 1;
    figure(1000, 720, title, WHAT, |area| {
        let panels = area.split_evenly((2, 1));
        let specs = [
            (
                "tip position / motor torque (dB re 1 m/(N m))",
                &mag,
                PALETTE[0],
            ),
            ("phase (deg)", &phase, PALETTE[1]),
        ];
        for (k, (y_desc, y, color)) in specs.into_iter().enumerate() {
            // Thinning in log f: bucket on log10 of the frequency.
            let pts: Vec<(f64, f64)> = order.iter().map(|&i| (f[i].log10(), y[i])).collect();
            let pts = thin(pts, (1000 * S) as usize)
                .into_iter()
                .map(|(lf, v)| (10f64.powf(lf), v))
                .collect();
            draw_panel(
                &panels[k],
                x_range.clone().log_scale(),
                1.0,
                &log_tick,
                Panel {
                    x_desc: "frequency (Hz)",
                    y_desc,
                    series: vec![Series {
                        label: None,
                        points: pts,
                        color,
                        markers: single,
                    }],
                    x_labels: k == 1,
                    legend_note: None,
                },
                WHAT,
            )?;
        }
        Ok(())
    })
}

/// What a sweep plot draws: the varied keys, their values per run, and one metric.
#[derive(Clone, Copy, Debug)]
pub struct Sweep<'a> {
    /// The varied keys in `--vary` order.
    pub keys: &'a [String],
    /// The axis label of each key (with its unit, `joint.stiffness (N m/rad)`).
    pub key_labels: &'a [String],
    /// `values[r][k]`: the value of `keys[k]` in run `r`.
    pub values: &'a [Vec<f64>],
    /// The metric's axis label (with its unit).
    pub metric: &'a str,
    /// `metric_values[r]`: the metric of run `r`, NaN for a failed run.
    pub metric_values: &'a [f64],
    /// The figure's title.
    pub title: &'a str,
}

/// Sweep plot of one metric over the varied keys.
///
/// With one key: the metric over it, one line. With two keys: a heat map of the metric over the
/// grid of the two keys (first key on x, second on y; each run a cell reaching half way to its
/// neighbours) with a colour bar; a failed run is a light grey cell, named in a note. With more
/// than two keys: one line per distinct combination of all keys after the first (legend
/// `key2=v2, key3=v3, ...`, colours never repeated); beyond 12 lines the legend lists the first
/// 11 and counts the rest, and a failed run leaves its point out and breaks its line there.
/// Points are marked, since sweeps have few runs.
pub fn sweep_svg(sw: &Sweep<'_>) -> Result<String, PlotError> {
    const WHAT: &str = "sweep.svg";
    let keys = sw.keys;
    if keys.is_empty() {
        return Err(PlotError::Shape {
            what: WHAT,
            reason: "no varied key".to_owned(),
        });
    }
    if sw.key_labels.len() != keys.len() {
        return Err(PlotError::Shape {
            what: WHAT,
            reason: format!("{} keys but {} key labels", keys.len(), sw.key_labels.len()),
        });
    }
    if sw.values.len() != sw.metric_values.len() {
        return Err(PlotError::Shape {
            what: WHAT,
            reason: format!(
                "{} runs of key values but {} metric values",
                sw.values.len(),
                sw.metric_values.len()
            ),
        });
    }
    for (row, v) in sw.values.iter().enumerate() {
        if v.len() != keys.len() {
            return Err(PlotError::RaggedRow {
                what: WHAT,
                row,
                len: v.len(),
                expected: keys.len(),
            });
        }
        for (k, &x) in v.iter().enumerate() {
            check_finite(x, &keys[k], row, WHAT)?;
        }
    }
    if sw.metric_values.is_empty() {
        return Err(PlotError::Empty { what: WHAT });
    }
    if !sw.metric_values.iter().any(|m| m.is_finite()) {
        return Err(PlotError::NullMetric {
            what: WHAT,
            metric: sw.metric.to_string(),
            runs: sw.metric_values.len(),
        });
    }
    if keys.len() == 2 {
        return heat_map(sw);
    }
    // Group the runs by the values of keys[1..]: (values of keys[1..], points) per line.
    type Line = (Vec<f64>, Vec<(f64, f64)>);
    let mut groups: Vec<Line> = Vec::new();
    for (v, &m) in sw.values.iter().zip(sw.metric_values) {
        let m = if m.is_finite() { m } else { f64::NAN };
        let rest = &v[1..];
        match groups.iter_mut().find(|g| g.0.as_slice() == rest) {
            Some(g) => g.1.push((v[0], m)),
            None => groups.push((rest.to_vec(), vec![(v[0], m)])),
        }
    }
    groups.sort_by(|a, b| {
        a.0.iter()
            .zip(&b.0)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let x_axis = axis(
        groups.iter().flat_map(|g| g.1.iter().map(|p| p.0)),
        &keys[0],
        WHAT,
        false,
    )?;
    let mut series: Vec<Series> = groups
        .into_iter()
        .enumerate()
        .map(|(i, (rest, mut pts))| {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let label = (!rest.is_empty()).then(|| {
                keys[1..]
                    .iter()
                    .zip(&rest)
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            });
            Series {
                label,
                points: pts,
                color: color(i),
                markers: true,
            }
        })
        .collect();
    let legend_note = cap_legend(&mut series);
    let x_fmt = tick_formatter(&x_axis, 10);
    figure(1000, 600, sw.title, WHAT, |area| {
        draw_panel(
            area,
            x_axis.range.clone(),
            x_axis.unit,
            &x_fmt,
            Panel {
                x_desc: &sw.key_labels[0],
                y_desc: sw.metric,
                series,
                x_labels: true,
                legend_note,
            },
            WHAT,
        )
    })
}

/// Colour of `v` in `[0, 1]` on the viridis map (perceptually uniform, readable in grey and with
/// the common colour-vision deficiencies): linear between its values at 0, 1/8, ..., 1.
fn viridis(v: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = v * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Cell edges of sorted distinct values `v`: half way between neighbours, the ends half a gap
/// out (a single value gets `+-10%` of itself, or `+-0.5` at zero).
fn cell_edges(v: &[f64]) -> Vec<f64> {
    if v.len() == 1 {
        let pad = if v[0] == 0.0 { 0.5 } else { 0.1 * v[0].abs() };
        return vec![v[0] - pad, v[0] + pad];
    }
    let mut e = Vec::with_capacity(v.len() + 1);
    e.push(v[0] - 0.5 * (v[1] - v[0]));
    e.extend(v.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    let n = v.len();
    e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
    e
}

fn distinct_sorted(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The two-key sweep plot of [`sweep_svg`]: one filled cell per run, coloured by its metric on
/// [`viridis`] between the smallest and largest finite metric, and a colour bar.
fn heat_map(sw: &Sweep<'_>) -> Result<String, PlotError> {
    const WHAT: &str = "sweep.svg";
    let xs = distinct_sorted(sw.values.iter().map(|v| v[0]));
    let ys = distinct_sorted(sw.values.iter().map(|v| v[1]));
    let (xe, ye) = (cell_edges(&xs), cell_edges(&ys));
    let x_axis = axis(xe.iter().copied(), &sw.keys[0], WHAT, true)?;
    let y_axis = axis(ye.iter().copied(), &sw.keys[1], WHAT, true)?;
    let m_axis = axis(
        sw.metric_values.iter().copied().filter(|m| m.is_finite()),
        sw.metric,
        WHAT,
        true,
    )?;
    let (m_lo, m_hi) = (m_axis.range.start, m_axis.range.end);
    let failed = sw.metric_values.iter().filter(|m| !m.is_finite()).count();
    let x_fmt = tick_formatter(&x_axis, 10);
    let y_fmt = tick_formatter(&y_axis, 8);
    let m_fmt = tick_formatter(&m_axis, 8);
    let title = if failed > 0 {
        format!("{} ({failed} failed: grey)", sw.title)
    } else {
        sw.title.to_owned()
    };
    figure(1000, 700, &title, WHAT, |area| {
        let (main, bar) = area.split_horizontally(800 * S);
        let mut chart = ChartBuilder::on(&main)
            .margin_top(8 * S)
            .margin_right(16 * S)
            .margin_left(8 * S)
            .x_label_area_size(48 * S)
            .y_label_area_size(90 * S)
            .build_cartesian_2d(x_axis.range.clone(), y_axis.range.clone())
            .map_err(draw_err(WHAT))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&sw.key_labels[0])
            .y_desc(&sw.key_labels[1])
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .axis_style(ShapeStyle::from(BLACK).stroke_width(S))
            .set_all_tick_mark_size(5 * S)
            .draw()
            .map_err(draw_err(WHAT))?;
        let cell = |v: &[f64], m: f64| {
            let i = xs.partition_point(|x| *x < v[0]);
            let j = ys.partition_point(|y| *y < v[1]);
            let style = if m.is_finite() {
                viridis((m / m_axis.unit - m_lo) / (m_hi - m_lo)).filled()
            } else {
                RGBColor(221, 221, 221).filled()
            };
            Rectangle::new(
                [
                    (xe[i] / x_axis.unit, ye[j] / y_axis.unit),
                    (xe[i + 1] / x_axis.unit, ye[j + 1] / y_axis.unit),
                ],
                style,
            )
        };
        chart
            .draw_series(
                sw.values
                    .iter()
                    .zip(sw.metric_values)
                    .map(|(v, &m)| cell(v, m)),
            )
            .map_err(draw_err(WHAT))?;
        // the colour bar: 64 bands over the metric range, its axis labelled with the metric
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(8 * S)
            .margin_right(8 * S)
            .x_label_area_size(48 * S)
            .y_label_area_size(110 * S)
            .build_cartesian_2d(0.0..1.0, m_lo..m_hi)
            .map_err(draw_err(WHAT))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(sw.metric)
            .y_labels(8)
            .y_label_formatter(&m_fmt)
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .axis_style(ShapeStyle::from(BLACK).stroke_width(S))
            .set_all_tick_mark_size(5 * S)
            .draw()
            .map_err(draw_err(WHAT))?;
        const BANDS: usize = 64;
        cb.draw_series((0..BANDS).map(|k| {
            let (a, b) = (k as f64 / BANDS as f64, (k + 1) as f64 / BANDS as f64);
            Rectangle::new(
                [
                    (0.0, m_lo + a * (m_hi - m_lo)),
                    (1.0, m_lo + b * (m_hi - m_lo)),
                ],
                viridis(0.5 * (a + b)).filled(),
            )
        }))
        .map_err(draw_err(WHAT))?;
        Ok(())
    })
}

/// Escape `s` for SVG text and attribute values.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The largest `{1, 2, 5} x 10^k` not above `x` (`x > 0`).
fn nice_floor(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|v| *v <= x * (1.0 + 1e-12))
        .unwrap_or(p)
}

/// At most this many frames in [`link_svg`].
pub const LINK_FRAMES: usize = 200;
/// Points along the link per frame of [`link_svg`].
const LINK_POINTS: usize = 41;

/// The animated link of `simulate --plot --animate` (`link.svg`): the deflected link drawn in
/// the plane, in metres, from the modal coordinates `q_i(t)` of `modal.csv` and the mode shapes
/// `phi_i(x)` of the `--shapes` table (the same modes, sampled at the same times as `tip.csv`).
///
/// The displacement is `w(x,t) = sum_i phi_i(x) q_i(t)` (MODEL.md section 3, modal expansion);
/// the deflection from the hub's line is `v = w - x theta` for a torque-driven (pinned) hub,
/// whose basis holds the rigid mode, and `v = w` for a prescribed hub angle (clamped-free modes
/// in the rotating frame). The point at `x` is `(x cos theta - k v sin theta, x sin theta + k v
/// cos theta)`, where `k` (1, or the largest 1-2-5 number that makes the largest deflection at
/// most 15 % of `L` visible as such) exaggerates the deflection; `k` is in the caption and in
/// the `data-exaggeration` attribute. At `x = L`, `v` is `tip.csv`'s `tip_deflection_m`.
///
/// The link is one `<polyline>` whose `points` are animated with SMIL (`<animate>`, up to
/// [`LINK_FRAMES`] frames evenly spaced in time, looped), played in the run's duration clamped
/// to 2 .. 20 s, with a time bar; six faint snapshots (t = 0, T/5, ..., T) stay in the picture,
/// so a viewer without animation still shows the motion. `O(frames x points x modes)`.
pub fn link_svg(
    tip: &Table,
    modal: &Table,
    shapes: &Table,
    title: &str,
    input: InputKind,
) -> Result<String, PlotError> {
    const WHAT: &str = "link.svg";
    if tip.rows.is_empty() || shapes.rows.is_empty() {
        return Err(PlotError::Empty { what: WHAT });
    }
    if modal.rows.len() != tip.rows.len() {
        return Err(PlotError::Shape {
            what: WHAT,
            reason: format!(
                "{} rows of modal coordinates but {} of tip.csv",
                modal.rows.len(),
                tip.rows.len()
            ),
        });
    }
    let t = column(tip, tip::TIME.name, WHAT)?;
    let theta = column(tip, tip::HUB_ANGLE.name, WHAT)?;
    let x = column(shapes, SHAPE_X.name, WHAT)?;
    let mut phi = Vec::new();
    let mut q = Vec::new();
    for i in 0.. {
        let name = format!("phi{i}");
        if !shapes.header.iter().any(|h| h.trim() == name) {
            break;
        }
        phi.push(column(shapes, &name, WHAT)?);
        q.push(column(modal, &format!("q{i}"), WHAT)?);
    }
    if phi.is_empty() {
        return Err(PlotError::MissingColumn {
            what: WHAT,
            column: "phi0".to_owned(),
        });
    }
    let len = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(len > 0.0 && len <= MAX_ABS) {
        return Err(PlotError::Shape {
            what: WHAT,
            reason: format!("link length {len} m from the shapes"),
        });
    }
    // sample points along the link and frames in time
    let np = LINK_POINTS.min(x.len());
    let pts: Vec<usize> = (0..np)
        .map(|k| k * (x.len() - 1) / (np - 1).max(1))
        .collect();
    let nf = LINK_FRAMES.min(t.len());
    let frames: Vec<usize> = (0..nf)
        .map(|k| k * (t.len() - 1) / (nf - 1).max(1))
        .collect();
    let deflection = |r: usize, j: usize| {
        let w: f64 = phi.iter().zip(&q).map(|(p, q)| p[j] * q[r]).sum();
        match input {
            InputKind::MotorTorque => w - x[j] * theta[r],
            InputKind::HubAngle => w,
        }
    };
    let v: Vec<Vec<f64>> = frames
        .iter()
        .map(|&r| pts.iter().map(|&j| deflection(r, j)).collect())
        .collect();
    let vmax = v.iter().flatten().fold(0.0f64, |m, d| m.max(d.abs()));
    if !vmax.is_finite() || vmax > MAX_ABS {
        return Err(PlotError::RangeTooWide {
            what: WHAT,
            column: "deflection".to_owned(),
            lo: -vmax,
            hi: vmax,
        });
    }
    let k = if vmax > 0.0 && vmax < 0.05 * len {
        nice_floor(0.15 * len / vmax)
    } else {
        1.0
    };
    let world: Vec<Vec<(f64, f64)>> = frames
        .iter()
        .zip(&v)
        .map(|(&r, vr)| {
            let (s, c) = theta[r].sin_cos();
            pts.iter()
                .zip(vr)
                .map(|(&j, d)| (x[j] * c - k * d * s, x[j] * s + k * d * c))
                .collect()
        })
        .collect();
    // the view: all frames, equal scale on both axes, 5 % margins
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for p in world.iter().flatten() {
        (x0, x1, y0, y1) = (x0.min(p.0), x1.max(p.0), y0.min(p.1), y1.max(p.1));
    }
    let m = 0.05 * (x1 - x0).max(y1 - y0).max(len);
    let (x0, x1, y0, y1) = (x0 - m, x1 + m, y0 - m, y1 + m);
    let (w_px, top, plot_h) = (900.0, 70.0, 560.0);
    let scale = ((w_px - 40.0) / (x1 - x0)).min(plot_h / (y1 - y0));
    let (cx, cy) = (
        20.0 + 0.5 * (w_px - 40.0 - scale * (x1 - x0)),
        top + 0.5 * (plot_h - scale * (y1 - y0)),
    );
    let h_px = top + plot_h + 60.0;
    // coordinates in metres, 6 significant digits of L
    let decimals = (5 - len.log10().floor() as i32).clamp(0, 15) as usize;
    let fmt = |f: &[(f64, f64)]| {
        f.iter()
            .map(|p| format!("{:.decimals$},{:.decimals$}", p.0 + 0.0, p.1 + 0.0))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let t_end = t[t.len() - 1] - t[0];
    let play = if t_end.is_finite() && t_end > 0.0 {
        t_end.clamp(2.0, 20.0)
    } else {
        2.0
    };
    let speed = if (play - t_end).abs() <= 1e-9 * play {
        "real time".to_owned()
    } else {
        format!("{t_end} s of motion played in {play} s")
    };
    let caption = if k == 1.0 {
        format!("deflection to scale; {speed}")
    } else {
        format!("deflection x {k}; {speed}")
    };
    let mut svg = String::new();
    use std::fmt::Write as _;
    let _ = write!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w_px}\" height=\"{h_px}\" \
         viewBox=\"0 0 {w_px} {h_px}\">\n<rect width=\"{w_px}\" height=\"{h_px}\" \
         fill=\"#FFFFFF\"/>\n<text x=\"{}\" y=\"30\" text-anchor=\"middle\" \
         font-family=\"{FONT}\" font-size=\"22\">{}</text>\n<text x=\"{}\" y=\"54\" \
         text-anchor=\"middle\" font-family=\"{FONT}\" font-size=\"15\">{}</text>\n",
        w_px / 2.0,
        xml_escape(title),
        w_px / 2.0,
        xml_escape(&caption)
    );
    // metres to pixels, y up
    let _ = writeln!(
        svg,
        "<g transform=\"matrix({scale} 0 0 {} {} {})\">",
        -scale,
        cx - scale * x0,
        cy + scale * y1
    );
    let stroke = |c: RGBColor| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
    for s in 0..6 {
        let f = s * (nf - 1) / 5;
        let _ = writeln!(
            svg,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"#B4B4B4\" stroke-width=\"{}\" \
             data-time-s=\"{}\"/>",
            fmt(&world[f]),
            1.5 / scale,
            t[frames[f]]
        );
    }
    let values: Vec<String> = world.iter().map(|f| fmt(f)).collect();
    let _ = writeln!(
        svg,
        "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" \
         stroke-linecap=\"round\" \
         data-exaggeration=\"{k}\" data-length-m=\"{len}\">\n<animate attributeName=\"points\" \
         dur=\"{play}s\" repeatCount=\"indefinite\" values=\"{}\"/>\n</polyline>",
        values[0],
        stroke(PALETTE[0]),
        4.0 / scale,
        values.join(";")
    );
    let _ = writeln!(
        svg,
        "<circle cx=\"0\" cy=\"0\" r=\"{}\" fill=\"#444444\"/>\n</g>",
        6.0 / scale
    );
    // the snapshots' times beside their tips, in pixels
    for s in 1..6 {
        let f = s * (nf - 1) / 5;
        let (tx, ty) = world[f][world[f].len() - 1];
        let _ = writeln!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-family=\"{FONT}\" font-size=\"12\" \
             fill=\"#777777\">{} s</text>",
            cx + scale * (tx - x0) + 4.0,
            cy + scale * (y1 - ty) - 4.0,
            t[frames[f]]
        );
    }
    // the time bar
    let (bx, by, bw) = (60.0, h_px - 36.0, w_px - 120.0);
    let _ = write!(
        svg,
        "<rect x=\"{bx}\" y=\"{by}\" width=\"{bw}\" height=\"8\" fill=\"#EEEEEE\"/>\n\
         <rect x=\"{bx}\" y=\"{by}\" width=\"0\" height=\"8\" fill=\"{}\">\
         <animate attributeName=\"width\" dur=\"{play}s\" repeatCount=\"indefinite\" \
         values=\"0;{bw}\"/></rect>\n<text x=\"{bx}\" y=\"{}\" font-family=\"{FONT}\" \
         font-size=\"14\">time {} s</text>\n<text x=\"{}\" y=\"{}\" text-anchor=\"end\" \
         font-family=\"{FONT}\" font-size=\"14\">{} s</text>\n</svg>\n",
        stroke(PALETTE[0]),
        by + 26.0,
        t[0],
        bx + bw,
        by + 26.0,
        t[t.len() - 1]
    );
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_of_small_numbers_share_an_exponent() {
        let a = axis([-1e-3, 1e-3], "y", "test", true).unwrap();
        assert_eq!((a.exp, a.unit), (-3, 1e-3));
        let f = tick_formatter(&a, 6);
        assert_eq!(f(&0.5), "0.5e-3");
        assert_eq!(f(&-1.0), "-1.0e-3");
        assert_eq!(f(&1e-16), "0");
        let g = tick_formatter(&axis([0.0, 5.0], "t", "test", true).unwrap(), 10);
        assert_eq!((g(&2.0), g(&0.0)), ("2".to_owned(), "0".to_owned()));
        let h = tick_formatter(&axis([0.3, 0.9], "k", "test", true).unwrap(), 10);
        assert_eq!((h(&0.3), h(&0.0)), ("0.3".to_owned(), "0.0".to_owned()));
    }

    #[test]
    fn thinning_keeps_the_extremes() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| {
                let t = i as f64 * 1e-4;
                (t, (60.0 * t).sin() * (-t).exp())
            })
            .collect();
        let max = pts.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = pts.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        let th = thin(pts, 500);
        assert!(th.len() <= 2000);
        assert_eq!(th.iter().map(|p| p.1).fold(f64::MIN, f64::max), max);
        assert_eq!(th.iter().map(|p| p.1).fold(f64::MAX, f64::min), min);
        assert!(th.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
