//! Figures for the analysis commands, drawn with plotters to PNG (and SVG for the report). The font is
//! built in (`assets/fonts/DejaVuSans.ttf`), so no system font is needed. Each function returns the axis
//! ranges it chose, which the tests compare with the data.

use std::ops::Range;

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

const FONT: &str = "sans-serif";

/// Registers the built-in font once.
pub fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        plotters::style::register_font(FONT, FontStyle::Normal, bytes).ok().expect("the built-in font loads");
    });
}

/// The axis ranges a figure used.
#[derive(Clone, Debug, PartialEq)]
pub struct Axes {
    pub x: Range<f64>,
    pub y: Range<f64>,
}

/// Draws a chart's series labels in the figures' common style, in the corner given (by default the upper
/// right).
macro_rules! legend {
    ($chart:expr) => {
        legend!($chart, SeriesLabelPosition::UpperRight)
    };
    ($chart:expr, $position:expr) => {
        $chart
            .configure_series_labels()
            .position($position)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT, 12))
            .draw()
            .map_err(plot_error)?
    };
}

/// The corner of the plot whose third of each axis holds the fewest of `points`: where a legend hides
/// the least data. Ranges are in the axes' own scale (`log` for a logarithmic axis).
fn emptiest_corner(points: &[(f64, f64)], x: &Range<f64>, y: &Range<f64>, log: (bool, bool)) -> SeriesLabelPosition {
    let unit = |v: f64, r: &Range<f64>, log: bool| {
        if log {
            (v.log10() - r.start.log10()) / (r.end.log10() - r.start.log10())
        } else {
            (v - r.start) / (r.end - r.start)
        }
    };
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let count = |right: bool, upper: bool| {
        points
            .iter()
            .filter(|p| {
                let (u, v) = (unit(p.0, x, log.0), unit(p.1, y, log.1));
                (if right { u > 0.6 } else { u < 0.4 }) && (if upper { v > 0.6 } else { v < 0.4 })
            })
            .count()
    };
    corners
        .into_iter()
        .min_by_key(|&(_, right, upper)| count(right, upper))
        .map_or(SeriesLabelPosition::UpperRight, |c| c.0)
}

/// Output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
}

/// Palette for series: [`crate::support::style::SERIES_COLORS`] as plotters colours.
pub const PALETTE: [RGBColor; crate::support::style::SERIES_COLORS.len()] = {
    let c = crate::support::style::SERIES_COLORS;
    let mut out = [RGBColor(0, 0, 0); crate::support::style::SERIES_COLORS.len()];
    let mut i = 0;
    while i < out.len() {
        out[i] = RGBColor(c[i][0], c[i][1], c[i][2]);
        i += 1;
    }
    out
};

/// The colour of run `label` ([`crate::support::style::run_color`]) as a plotters colour.
pub fn run_color(label: &str) -> RGBColor {
    let [r, g, b] = crate::support::style::run_color(label);
    RGBColor(r, g, b)
}

/// One line of a line plot.
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    /// Draw markers instead of a line (simulated points beside a prediction).
    pub markers: bool,
    pub dashed: bool,
}

impl Curve {
    /// A solid line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self { label: label.into(), points, color, markers: false, dashed: false }
    }
}

/// A padded range covering `values` (finite ones), never empty.
pub fn range_of(values: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return if log { 1e-3..1.0 } else { 0.0..1.0 };
    }
    if log {
        let (l, h) = (lo.log10(), hi.log10());
        let pad = ((h - l) * 0.05).max(0.05);
        10f64.powf(l - pad)..10f64.powf(h + pad)
    } else {
        let pad = ((hi - lo) * 0.05).max(1e-12 + hi.abs() * 1e-6);
        (lo - pad)..(hi + pad)
    }
}

/// Writes a figure to `path` (PNG or SVG by `format`) of `size` pixels: binds a white drawing area to
/// `$area`, evaluates `$body` (a `Result`), and moves the finished file into place. A macro because each
/// backend is its own type.
#[macro_export]
macro_rules! figure {
    ($path:expr, $format:expr, $size:expr, |$area:ident| $body:expr) => {{
        use plotters::prelude::*;
        let path: &std::path::Path = $path;
        $crate::analysis::plot::register_font();
        let temp = $crate::support::output::Partial::register($crate::analysis::plot::partial_image_path(path));
        let result = (|| -> anyhow::Result<_> {
            match $format {
                $crate::analysis::plot::Format::Png => {
                    let $area = BitMapBackend::new(temp.path(), $size).into_drawing_area();
                    $area.fill(&WHITE).map_err($crate::analysis::plot::plot_error)?;
                    let value = $body?;
                    $area.present().map_err($crate::analysis::plot::plot_error)?;
                    Ok(value)
                }
                $crate::analysis::plot::Format::Svg => {
                    let $area = SVGBackend::new(temp.path(), $size).into_drawing_area();
                    $area.fill(&WHITE).map_err($crate::analysis::plot::plot_error)?;
                    let value = $body?;
                    $area.present().map_err($crate::analysis::plot::plot_error)?;
                    Ok(value)
                }
            }
        })();
        match result {
            Ok(value) => temp
                .persist(path)
                .map(|()| value)
                .map_err(|e| anyhow::anyhow!("--out: cannot write {}: {e}", path.display())),
            Err(e) => Err(e.context(format!("cannot draw {}", path.display()))),
        }
    }};
}

/// The hidden name an image is drawn under before it is renamed: the output's own partial name
/// (`.NAME.PID.N.partial`) with the image's extension again, since the bitmap backend picks its encoder by
/// extension.
pub fn partial_image_path(path: &std::path::Path) -> std::path::PathBuf {
    let ext = path.extension().map_or_else(|| "png".into(), |s| s.to_string_lossy().into_owned());
    let partial = crate::support::output::partial_path(path);
    partial
        .with_file_name(format!("{}.{ext}", partial.file_name().map_or_else(Default::default, |n| n.to_string_lossy())))
}

/// A tick label on a linear axis over `range`: as many decimals as a tenth of its span needs (plotters
/// draws about ten), and never "-0" (a tiny range around 1 reads 1.000004, not 1.0 on every tick); an axis
/// whose values are all below 1e-3 reads in powers of ten (8.0e-9). On a log axis, three significant digits.
pub fn tick_label(v: f64, range: (f64, f64), log: bool) -> String {
    if log {
        return format!("{}", crate::support::format::round_sig(v, 3));
    }
    let (lo, hi) = range;
    if lo.abs().max(hi.abs()) < 1e-3 {
        // A tick at zero may come out as rounding's 1e-27.
        // As many digits as tell a tenth of the span apart at the axis' magnitude.
        let magnitude = lo.abs().max(hi.abs()).log10().floor();
        let step = ((hi - lo) / 10.0).log10().floor();
        let digits = if (magnitude - step).is_finite() { (magnitude - step).clamp(1.0, 6.0) as usize } else { 1 };
        return if v.abs() <= 1e-9 * (hi - lo) { "0".to_string() } else { format!("{v:.digits$e}") };
    }
    let step = (hi - lo) / 10.0;
    let decimals = if step > 0.0 && step.is_finite() { (-step.log10().floor()).clamp(0.0, 10.0) as usize } else { 1 };
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

/// Converts a plotters error.
pub fn plot_error<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e:?}")
}

/// Draws a line chart of `curves` into `area`.
pub fn lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    log_x: bool,
    log_y: bool,
) -> Result<Axes> {
    let x = range_of(curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)), log_x);
    let y = range_of(curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)), log_y);
    let mut builder = ChartBuilder::on(area);
    builder.caption(title, (FONT, 18)).margin(12).x_label_area_size(42).y_label_area_size(70);
    macro_rules! draw_chart {
        ($chart:expr) => {{
            let mut chart = $chart;
            let (x_span, y_span) = ((x.start, x.end), (y.start, y.end));
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .x_label_formatter(&|v| tick_label(*v, x_span, log_x))
                .y_label_formatter(&|v| tick_label(*v, y_span, log_y))
                .label_style((FONT, 13))
                .draw()
                .map_err(plot_error)?;
            for c in curves {
                let color = c.color;
                let pts: Vec<(f64, f64)> = c
                    .points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0))
                    .collect();
                if c.markers {
                    // Overlapping markers of different curves stay apart: filled circles, open circles,
                    // crosses, triangles, in turn.
                    let shape =
                        curves.iter().take_while(|other| !std::ptr::eq(*other, c)).filter(|o| o.markers).count() % 4;
                    let marker = move |p: (f64, f64)| -> DynElement<'static, DB, (f64, f64)> {
                        match shape {
                            0 => Circle::new(p, 3, color.filled()).into_dyn(),
                            1 => Circle::new(p, 5, color.stroke_width(2)).into_dyn(),
                            2 => Cross::new(p, 5, color.stroke_width(2)).into_dyn(),
                            _ => TriangleMarker::new(p, 5, color.stroke_width(2)).into_dyn(),
                        }
                    };
                    chart
                        .draw_series(pts.iter().map(|p| marker(*p)))
                        .map_err(plot_error)?
                        .label(c.label.as_str())
                        .legend(move |(x, y)| marker_legend(shape, (x + 10, y), color));
                } else if c.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(2)))
                        .map_err(plot_error)?
                        .label(c.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                } else {
                    chart
                        .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                        .map_err(plot_error)?
                        .label(c.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                }
            }
            if curves.iter().any(|c| !c.label.is_empty()) {
                let all: Vec<(f64, f64)> = curves.iter().flat_map(|c| c.points.iter().copied()).collect();
                legend!(chart, emptiest_corner(&all, &x, &y, (log_x, log_y)));
            }
        }};
    }
    match (log_x, log_y) {
        (false, false) => draw_chart!(builder.build_cartesian_2d(x.clone(), y.clone()).map_err(plot_error)?),
        (true, false) => draw_chart!(builder.build_cartesian_2d(x.clone().log_scale(), y.clone()).map_err(plot_error)?),
        (false, true) => draw_chart!(builder.build_cartesian_2d(x.clone(), y.clone().log_scale()).map_err(plot_error)?),
        (true, true) => {
            draw_chart!(builder.build_cartesian_2d(x.clone().log_scale(), y.clone().log_scale()).map_err(plot_error)?)
        }
    }
    Ok(Axes { x, y })
}

/// The legend entry of marker `shape` (see `lines`).
fn marker_legend<DB: DrawingBackend>(
    shape: usize,
    at: (i32, i32),
    color: RGBColor,
) -> DynElement<'static, DB, (i32, i32)> {
    match shape {
        0 => Circle::new(at, 3, color.filled()).into_dyn(),
        1 => Circle::new(at, 5, color.stroke_width(2)).into_dyn(),
        2 => Cross::new(at, 5, color.stroke_width(2)).into_dyn(),
        _ => TriangleMarker::new(at, 5, color.stroke_width(2)).into_dyn(),
    }
}

/// True when the positive finite values of `curves` span more than two decades: a log axis shows them.
pub fn spans_decades(curves: &[Curve]) -> bool {
    let values = curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)).filter(|v| v.is_finite());
    let (lo, hi, all_positive) =
        values.fold((f64::INFINITY, f64::NEG_INFINITY, true), |(a, b, pos), v| (a.min(v), b.max(v), pos && v > 0.0));
    all_positive && lo.is_finite() && hi / lo > 100.0
}

/// A heat map of `values[i][j]` over the grid `xs[i]` × `ys[j]`, NaN drawn grey (diverged or undefined).
pub fn heat_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    (x_label, y_label, unit): (&str, &str, &str),
    xs: &[f64],
    ys: &[f64],
    values: &[Vec<f64>],
) -> Result<Axes> {
    let (plot, bar) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(110));
    let edges = |v: &[f64]| -> Vec<f64> {
        if v.len() == 1 {
            return vec![v[0] - 0.5, v[0] + 0.5];
        }
        let mut e = vec![v[0] - 0.5 * (v[1] - v[0])];
        e.extend(v.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        e.push(v[v.len() - 1] + 0.5 * (v[v.len() - 1] - v[v.len() - 2]));
        e
    };
    let (ex, ey) = (edges(xs), edges(ys));
    let x = ex[0]..ex[ex.len() - 1];
    let y = ey[0]..ey[ey.len() - 1];
    let finite: Vec<f64> = values.iter().flatten().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    // Values spanning more than two decades are coloured by their logarithm.
    let log = lo > 0.0 && hi / lo > 100.0;
    let scale = |v: f64| if log { v.log10() } else { v };
    let (lo, hi) = if lo.is_finite() { (scale(lo), scale(hi)) } else { (0.0, 1.0) };
    let (lo, hi) = if hi > lo { (lo, hi) } else { (lo, lo + 1.0) };
    let title = if log { format!("{title}; colour: log10") } else { title.to_string() };
    // One segment per grid value, ticked with the value itself: every cell is as wide as the next, on
    // linear and log grids alike.
    let (nx, ny) = (xs.len(), ys.len());
    let mut chart = ChartBuilder::on(&plot)
        .caption(&title, (FONT, 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(70)
        .build_cartesian_2d((0..nx.max(1) - 1).into_segmented(), (0..ny.max(1) - 1).into_segmented())
        .map_err(plot_error)?;
    let tick = |values: &[f64], v: &SegmentValue<usize>| match v {
        SegmentValue::CenterOf(i) if *i < values.len() => {
            format!("{}", crate::support::format::round_sig(values[*i], 3))
        }
        _ => String::new(),
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(nx)
        .y_labels(ny)
        .x_label_formatter(&|v| tick(xs, v))
        .y_label_formatter(&|v| tick(ys, v))
        .label_style((FONT, 13))
        .draw()
        .map_err(plot_error)?;
    for (i, row) in values.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            let color = if v.is_finite() {
                ViridisRGB::get_color_normalized(scale(*v), lo, hi)
            } else {
                RGBColor(170, 170, 170)
            };
            let corners = [
                (SegmentValue::Exact(i), SegmentValue::Exact(j)),
                (SegmentValue::Exact(i + 1), SegmentValue::Exact(j + 1)),
            ];
            chart.draw_series(std::iter::once(Rectangle::new(corners, color.filled()))).map_err(plot_error)?;
        }
    }
    // Colour bar.
    let mut legend = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(54)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(plot_error)?;
    // The colour bar says what its colours are: the metric's unit (its log10 where coloured so).
    let bar_unit = match (log, unit.is_empty()) {
        (true, false) => format!("log10 ({unit})"),
        (true, true) => "log10".to_string(),
        (false, _) => unit.to_string(),
    };
    legend
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(bar_unit)
        .y_label_formatter(&|v| tick_label(*v, (lo, hi), false))
        .label_style((FONT, 11))
        .draw()
        .map_err(plot_error)?;
    let steps = 64;
    for k in 0..steps {
        let (a, b) = (lo + (hi - lo) * k as f64 / steps as f64, lo + (hi - lo) * (k + 1) as f64 / steps as f64);
        let color = ViridisRGB::get_color_normalized(0.5 * (a + b), lo, hi);
        legend
            .draw_series(std::iter::once(Rectangle::new([(0.0, a), (1.0, b)], color.filled())))
            .map_err(plot_error)?;
    }
    Ok(Axes { x, y })
}

/// Overlaid histograms of several samples, `bins` bins over their common range.
pub fn histograms<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    samples: &[(String, Vec<f64>)],
    bins: usize,
) -> Result<Axes> {
    let x = range_of(samples.iter().flat_map(|(_, s)| s.iter().copied()), false);
    let width = (x.end - x.start) / bins as f64;
    let counts: Vec<Vec<usize>> = samples
        .iter()
        .map(|(_, s)| {
            let mut c = vec![0; bins];
            for v in s.iter().filter(|v| v.is_finite()) {
                c[(((v - x.start) / width) as usize).min(bins - 1)] += 1;
            }
            c
        })
        .collect();
    let top = counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
    let y = 0.0..top;
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(50)
        .build_cartesian_2d(x.clone(), y.clone())
        .map_err(plot_error)?;
    let span = (x.start, x.end);
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("runs")
        .x_label_formatter(&|v| tick_label(*v, span, false))
        // Counts are whole numbers.
        .y_label_formatter(&|v| if v.fract() == 0.0 { format!("{v:.0}") } else { String::new() })
        .label_style((FONT, 13))
        .draw()
        .map_err(plot_error)?;
    // Side by side within each bin, so that no colour mixes with another.
    let slot = width / samples.len().max(1) as f64;
    for (k, ((label, _), c)) in samples.iter().zip(&counts).enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(c.iter().enumerate().map(|(i, n)| {
                let x0 = x.start + i as f64 * width + k as f64 * slot;
                Rectangle::new([(x0, 0.0), (x0 + slot, *n as f64)], color.filled())
            }))
            .map_err(plot_error)?
            .label(label.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
    }
    legend!(chart);
    Ok(Axes { x, y })
}

/// A 3D view of paths (the paper's Figure 3).
pub fn paths3d<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    paths: &[(String, Vec<[f64; 3]>, RGBColor)],
) -> Result<()> {
    let all = || paths.iter().flat_map(|(_, p, _)| p.iter());
    let rx = range_of(all().map(|p| p[0]), false);
    let ry = range_of(all().map(|p| p[1]), false);
    let rz = range_of(all().map(|p| p[2]), false);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 18))
        .margin(10)
        .build_cartesian_3d(rx, rz, ry)
        .map_err(plot_error)?;
    chart.with_projection(|mut p| {
        p.pitch = 0.35;
        p.yaw = 0.7;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FONT, 11))
        .light_grid_style(BLACK.mix(0.08))
        .max_light_lines(3)
        .draw()
        .map_err(plot_error)?;
    for (label, path, color) in paths {
        let color = *color;
        chart
            .draw_series(LineSeries::new(path.iter().map(|p| (p[0], p[2], p[1])), color.stroke_width(2)))
            .map_err(plot_error)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    legend!(chart);
    Ok(())
}
