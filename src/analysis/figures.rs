//! The paper's Figs. 11–13, drawn with plotters on its bitmap backend. Text uses DejaVu Sans,
//! embedded in the binary and registered at run time: no system font, no fontconfig, the same
//! pixels on every machine. Each PNG is written to a temporary file beside its target and
//! renamed (atomic).

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

use super::PowerLawFit;

/// DejaVu Sans (its licence, which allows redistribution, is `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// What plotters reports when drawing on the bitmap backend fails.
pub type DrawError =
    plotters::drawing::DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// A figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FigureError {
    /// plotters failed.
    #[error("cannot draw {path}")]
    Draw {
        /// The figure's file.
        path: PathBuf,
        /// What plotters said.
        #[source]
        source: DrawError,
    },
    /// The file could not be moved into place.
    #[error("cannot write {path}")]
    Io {
        /// The figure's file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
}

impl FigureError {
    /// A drawing failure of the figure `path`.
    pub fn draw(path: &Path, source: DrawError) -> Self {
        Self::Draw {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Registers the embedded font (idempotent); for other modules that draw.
pub fn ensure_font() {
    register_font();
}

fn register_font() {
    REGISTER.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the embedded DejaVu Sans is a valid TTF"));
    });
}

/// Size of every figure (pixels): a two-column journal figure at 150 dpi.
pub const SIZE: (u32, u32) = (1200, 860);

const COLORS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// Draws the series labels in the figures' common style.
pub(crate) fn legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    size: u32,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .label_font(("sans-serif", size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
}

/// Renders with `draw` into `path` atomically.
fn render(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), DrawError>,
) -> Result<(), FigureError> {
    register_font();
    // The encoder picks the format from the extension, so the temporary name ends in .png.
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("figure");
    let tmp = path.with_file_name(format!(".{stem}.tmp{}.png", std::process::id()));
    {
        let root = BitMapBackend::new(&tmp, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| FigureError::draw(path, e))?;
        draw(&root).map_err(|e| FigureError::draw(path, e))?;
        root.present().map_err(|e| FigureError::draw(path, e))?;
    }
    std::fs::rename(&tmp, path).map_err(|source| FigureError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Fig. 11: trajectories `(x, z)` of the grains (one polyline each, in m, z in mm above the
/// crest level) with the grain–grain collisions marked.
pub fn trajectories(
    path: &Path,
    title: &str,
    grains: &[Vec<(f64, f64)>],
    collisions: &[(f64, f64)],
) -> Result<(), FigureError> {
    let x_max = grains.iter().flatten().map(|p| p.0).fold(0.1f64, f64::max);
    let z_max = grains.iter().flatten().map(|p| p.1).fold(1.0f64, f64::max) * 1.05;
    render(path, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 30))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..x_max, 0.0..z_max)?;
        chart
            .configure_mesh()
            .x_desc("streamwise distance x (m)")
            .y_desc("height of the grain bottom above the crests (mm)")
            .label_style(("sans-serif", 20))
            .axis_desc_style(("sans-serif", 22))
            .draw()?;
        for (i, g) in grains.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            chart.draw_series(LineSeries::new(g.iter().copied(), c.stroke_width(1)))?;
        }
        chart
            .draw_series(
                collisions
                    .iter()
                    .map(|&p| Circle::new(p, 5, BLACK.stroke_width(2))),
            )?
            .label("grain–grain collision")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2)));
        legend(&mut chart, 20, SeriesLabelPosition::UpperLeft)
    })
}

/// One point of Figs. 12–13.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// D*.
    pub d_star: f64,
    /// T*.
    pub t_star: f64,
    /// SH/D or SV/u*.
    pub value: f64,
    /// Its 95 % interval `(lo, hi)`, drawn as an error bar (none: no bar).
    pub interval: Option<(f64, f64)>,
}

/// Figs. 12–13: `value` against T* (log–log), one colour per D*. Multi-particle points are
/// filled circles, single-particle points hollow triangles (drawn 4 % to the right in T* so
/// that the two error bars of a condition do not hide each other), with their intervals as
/// vertical error bars; our fit solid, the paper's regression dashed, each drawn at every D*
/// of the data.
#[allow(clippy::too_many_arguments)]
pub fn regression(
    path: &Path,
    title: &str,
    y_desc: &str,
    multi: &[Point],
    single: &[Point],
    ours: &PowerLawFit,
    paper: (f64, f64, f64),
    paper_label: &str,
) -> Result<(), FigureError> {
    let mut d_stars: Vec<f64> = multi.iter().chain(single).map(|p| p.d_star).collect();
    d_stars.sort_by(f64::total_cmp);
    d_stars.dedup_by(|a, b| (*a / *b - 1.0).abs() < 1e-6);
    let (t_lo, t_hi) = multi
        .iter()
        .chain(single)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
            (lo.min(p.t_star), hi.max(p.t_star))
        });
    let (t_lo, t_hi) = (t_lo / 1.3, t_hi * 1.3 * 1.04);
    let paper_at = |d: f64, t: f64| paper.0 * d.powf(paper.1) * t.powf(paper.2);
    let mut y_lo = f64::INFINITY;
    let mut y_hi = 0.0f64;
    for p in multi.iter().chain(single) {
        let (lo, hi) = p.interval.unwrap_or((p.value, p.value));
        y_lo = y_lo.min(p.value).min(lo);
        y_hi = y_hi.max(p.value).max(hi);
    }
    /// Shift of the single-particle points along T* (a factor).
    const SINGLE_SHIFT: f64 = 1.04;
    for &d in &d_stars {
        for t in [t_lo, t_hi] {
            y_lo = y_lo.min(paper_at(d, t)).min(ours.predict(d, t));
            y_hi = y_hi.max(paper_at(d, t)).max(ours.predict(d, t));
        }
    }
    let (y_lo, y_hi) = (y_lo / 1.5, y_hi * 1.5);
    let curve = |f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
        (0..=60)
            .map(|k| {
                let t = t_lo * (t_hi / t_lo).powf(k as f64 / 60.0);
                (t, f(t))
            })
            .collect()
    };
    let nearest = |d: f64| {
        d_stars
            .iter()
            .position(|x| (x / d - 1.0).abs() < 1e-6)
            .unwrap_or(0)
    };
    render(path, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 30))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(90)
            .build_cartesian_2d((t_lo..t_hi).log_scale(), (y_lo..y_hi).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("flow transport parameter T* = (u*² − u*c²)/u*c²")
            .y_desc(y_desc)
            .x_labels(10)
            .y_labels(10)
            .label_style(("sans-serif", 20))
            .axis_desc_style(("sans-serif", 22))
            .draw()?;
        for (i, &d) in d_stars.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    curve(&|t| ours.predict(d, t)),
                    c.stroke_width(2),
                ))?
                .label(format!("D* = {d:.1}: fit (solid), {paper_label} (dashed)"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 30, y)], c.stroke_width(2))
                });
            chart.draw_series(DashedLineSeries::new(
                curve(&|t| paper_at(d, t)),
                8,
                6,
                c.stroke_width(2),
            ))?;
        }
        // Error bars: a vertical line with short caps (in pixels) at each end.
        for (points, shift, width) in [(multi, 1.0, 2), (single, SINGLE_SHIFT, 1)] {
            for p in points {
                let Some((lo, hi)) = p
                    .interval
                    .filter(|(l, h)| l.is_finite() && h.is_finite() && *l > 0.0)
                else {
                    continue;
                };
                let c = COLORS[nearest(p.d_star) % COLORS.len()].stroke_width(width);
                let t = p.t_star * shift;
                chart.draw_series(std::iter::once(PathElement::new(vec![(t, lo), (t, hi)], c)))?;
                for y in [lo, hi] {
                    chart.draw_series(std::iter::once(
                        EmptyElement::at((t, y)) + PathElement::new(vec![(-5, 0), (5, 0)], c),
                    ))?;
                }
            }
        }
        chart
            .draw_series(multi.iter().map(|p| {
                Circle::new(
                    (p.t_star, p.value),
                    7,
                    COLORS[nearest(p.d_star) % COLORS.len()].filled(),
                )
            }))?
            .label("multi-particle model (collisions on)")
            .legend(|(x, y)| Circle::new((x + 15, y), 7, BLACK.filled()));
        chart
            .draw_series(single.iter().map(|p| {
                TriangleMarker::new(
                    (p.t_star * SINGLE_SHIFT, p.value),
                    9,
                    COLORS[nearest(p.d_star) % COLORS.len()].stroke_width(2),
                )
            }))?
            .label("single-particle model (collisions off)")
            .legend(|(x, y)| TriangleMarker::new((x + 15, y), 9, BLACK.stroke_width(2)));
        if multi.iter().chain(single).any(|p| p.interval.is_some()) {
            // A legend entry for the bars (an empty series carries it).
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label("bars: 95 % interval over seeds (none: fewer than 4 seeds)")
                .legend(|(x, y)| {
                    PathElement::new(
                        vec![(x + 15, y - 8), (x + 15, y + 8)],
                        BLACK.stroke_width(2),
                    )
                });
        }
        legend(&mut chart, 18, SeriesLabelPosition::UpperLeft)
    })
}

/// A histogram of `values` over `range` in `bins` bins, as a probability density, with an
/// optional density curve drawn over it (for the paper's Figs. 4–8).
pub fn histogram(
    path: &Path,
    title: &str,
    x_desc: &str,
    values: &[f64],
    bins: usize,
    range: (f64, f64),
    curve: Option<(&str, &dyn Fn(f64) -> f64)>,
) -> Result<(), FigureError> {
    let (lo, hi) = range;
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for v in values.iter().filter(|v| **v >= lo && **v < hi) {
        counts[(((v - lo) / w) as usize).min(bins - 1)] += 1;
    }
    let n = values.len().max(1) as f64;
    let dens: Vec<f64> = counts.iter().map(|c| *c as f64 / (n * w)).collect();
    let mut y_max = dens.iter().copied().fold(0.0, f64::max);
    let pts: Vec<(f64, f64)> = match &curve {
        Some((_, f)) => (0..=200)
            .map(|i| lo + (hi - lo) * i as f64 / 200.0)
            .map(|x| (x, f(x)))
            .collect(),
        None => Vec::new(),
    };
    for p in &pts {
        if p.1.is_finite() {
            y_max = y_max.max(p.1);
        }
    }
    let y_max = y_max * 1.15 + 1e-12;
    render(path, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 30))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(lo..hi, 0.0..y_max)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("probability density")
            .label_style(("sans-serif", 20))
            .axis_desc_style(("sans-serif", 22))
            .draw()?;
        chart
            .draw_series(dens.iter().enumerate().map(|(i, d)| {
                let x0 = lo + i as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w, *d)], COLORS[0].mix(0.6).filled())
            }))?
            .label(format!("measured (n = {})", values.len()))
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], COLORS[0].mix(0.6).filled())
            });
        if let Some((label, _)) = curve {
            chart
                .draw_series(LineSeries::new(
                    pts.iter()
                        .copied()
                        .filter(|p| p.1.is_finite() && p.1 <= y_max),
                    COLORS[1].stroke_width(3),
                ))?
                .label(label)
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 30, y)], COLORS[1].stroke_width(3))
                });
        }
        legend(&mut chart, 20, SeriesLabelPosition::UpperRight)
    })
}

/// One series of [`ours_vs_predicted`]: `(predicted, ours)` pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Colour index (cycles through the palette).
    pub color: usize,
    /// Filled circles (true) or hollow triangles.
    pub filled: bool,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
}

/// A log–log panel per `(x_desc, y_desc, series)`, side by side, each with the 1:1 line: our
/// statistics (y) against a regression's prediction (x).
pub fn ours_vs_predicted(
    path: &Path,
    title: &str,
    panels: &[(&str, &str, Vec<Series>)],
) -> Result<(), FigureError> {
    render(path, |root| {
        let root = root.titled(title, ("sans-serif", 28))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (area, (x_desc, y_desc, series)) in areas.iter().zip(panels) {
            let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
            for s in series {
                for &(x, y) in &s.points {
                    for v in [x, y] {
                        if v > 0.0 && v.is_finite() {
                            lo = lo.min(v);
                            hi = hi.max(v);
                        }
                    }
                }
            }
            if !(lo < hi) {
                (lo, hi) = (0.1, 10.0);
            }
            let (lo, hi) = (lo / 1.5, hi * 1.5);
            let mut chart = ChartBuilder::on(area)
                .margin(15)
                .x_label_area_size(55)
                .y_label_area_size(70)
                .build_cartesian_2d((lo..hi).log_scale(), (lo..hi).log_scale())?;
            chart
                .configure_mesh()
                .x_desc(*x_desc)
                .y_desc(*y_desc)
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 18))
                .draw()?;
            chart
                .draw_series(LineSeries::new(
                    vec![(lo, lo), (hi, hi)],
                    BLACK.stroke_width(1),
                ))?
                .label("1:1")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], BLACK));
            for s in series {
                let c = COLORS[s.color % COLORS.len()];
                let pts = s.points.iter().copied().filter(|p| p.0 > 0.0 && p.1 > 0.0);
                if s.filled {
                    chart
                        .draw_series(pts.map(|p| Circle::new(p, 6, c.filled())))?
                        .label(s.label.clone())
                        .legend(move |(x, y)| Circle::new((x + 15, y), 6, c.filled()));
                } else {
                    chart
                        .draw_series(pts.map(|p| TriangleMarker::new(p, 8, c.stroke_width(2))))?
                        .label(s.label.clone())
                        .legend(move |(x, y)| {
                            TriangleMarker::new((x + 15, y), 8, c.stroke_width(2))
                        });
                }
            }
            legend(&mut chart, 14, SeriesLabelPosition::UpperLeft)?;
        }
        Ok(())
    })
}

/// One row of [`interval_panels`]: a label, a value and its 95 % interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// Row label.
    pub label: String,
    /// The value (`NaN`: nothing drawn).
    pub value: f64,
    /// Its interval `(lo, hi)`.
    pub interval: Option<(f64, f64)>,
}

/// One panel of [`interval_panels`]: its x-axis text, its rows, an optional shaded band.
pub type BarPanel<'a> = (&'a str, Vec<Bar>, Option<(f64, f64)>);

/// Panels side by side, each a column of labelled values with interval bars (a forest plot),
/// with an optional shaded target band `(lo, hi)` and a reference line at 1.
pub fn interval_panels(
    path: &Path,
    title: &str,
    panels: &[BarPanel<'_>],
) -> Result<(), FigureError> {
    render(path, |root| {
        let root = root.titled(title, ("sans-serif", 28))?;
        let n = panels.len().max(1);
        // The first panel carries the row labels: give it more room.
        let label_px = 300u32;
        let w = (SIZE.0 - label_px) / n as u32;
        let mut rest = root.clone();
        for (k, (x_desc, bars, band)) in panels.iter().enumerate() {
            let width = if k == 0 { w + label_px } else { w };
            let (area, r) = if k + 1 < n {
                rest.split_horizontally(width)
            } else {
                (rest.clone(), rest.clone())
            };
            rest = r;
            let mut hi = 1.2f64;
            let mut lo = 0.8f64;
            for b in bars {
                let (l, h) = b.interval.unwrap_or((b.value, b.value));
                for v in [b.value, l, h] {
                    if v.is_finite() {
                        hi = hi.max(v);
                        lo = lo.min(v);
                    }
                }
            }
            if let Some((bl, bh)) = band {
                lo = lo.min(*bl);
                hi = hi.max(*bh);
            }
            let pad = 0.08 * (hi - lo);
            let (lo, hi) = ((lo - pad).max(0.0), hi + pad);
            let rows = bars.len();
            let labels: Vec<String> = bars.iter().map(|b| b.label.clone()).collect();
            let mut chart = ChartBuilder::on(&area)
                .margin(12)
                .x_label_area_size(55)
                .y_label_area_size(if k == 0 { label_px } else { 10 })
                .build_cartesian_2d(lo..hi, -0.5f64..(rows as f64 - 0.5))?;
            chart
                .configure_mesh()
                .x_desc(*x_desc)
                .y_labels(rows.max(1))
                .y_label_formatter(&|y| {
                    let i = y.round();
                    if k == 0 && (y - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < rows {
                        labels[rows - 1 - i as usize].clone()
                    } else {
                        String::new()
                    }
                })
                .disable_y_mesh()
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 17))
                .draw()?;
            if let Some((bl, bh)) = band {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(*bl, -0.5), (*bh, rows as f64 - 0.5)],
                    COLORS[4].mix(0.25).filled(),
                )))?;
            }
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(1.0, -0.5), (1.0, rows as f64 - 0.5)],
                BLACK.stroke_width(1),
            )))?;
            for (i, b) in bars.iter().enumerate() {
                let y = (rows - 1 - i) as f64;
                if let Some((l, h)) = b.interval.filter(|(l, h)| l.is_finite() && h.is_finite()) {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(l, y), (h, y)],
                        COLORS[0].stroke_width(3),
                    )))?;
                }
                if b.value.is_finite() {
                    chart.draw_series(std::iter::once(Circle::new(
                        (b.value, y),
                        6,
                        COLORS[0].filled(),
                    )))?;
                }
            }
        }
        Ok(())
    })
}

/// One factor of [`morris`]: μ* and σ of its elementary effects, with μ*'s interval.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisPoint {
    /// The factor.
    pub label: String,
    /// μ* (mean absolute elementary effect).
    pub mu_star: f64,
    /// σ (standard deviation of the elementary effects).
    pub sigma: f64,
    /// 95 % interval of μ*.
    pub interval: Option<(f64, f64)>,
}

/// Morris's μ*–σ plane, one panel per output, each factor a labelled point with μ*'s interval
/// as a horizontal bar.
pub fn morris(
    path: &Path,
    title: &str,
    panels: &[(&str, Vec<MorrisPoint>)],
) -> Result<(), FigureError> {
    render(path, |root| {
        let root = root.titled(title, ("sans-serif", 28))?;
        let cols = panels.len().clamp(1, 3);
        let rows = panels.len().div_ceil(cols).max(1);
        let areas = root.split_evenly((rows, cols));
        for (area, (desc, pts)) in areas.iter().zip(panels) {
            let x_hi = pts
                .iter()
                .map(|p| p.interval.map_or(p.mu_star, |i| i.1).max(p.mu_star))
                .filter(|v| v.is_finite())
                .fold(1e-12f64, f64::max)
                * 1.25;
            let y_hi = pts
                .iter()
                .map(|p| p.sigma)
                .filter(|v| v.is_finite())
                .fold(1e-12f64, f64::max)
                * 1.25;
            let mut chart = ChartBuilder::on(area)
                .caption(*desc, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..x_hi, 0.0..y_hi)?;
            chart
                .configure_mesh()
                .x_desc("μ*")
                .y_desc("σ")
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15))
                .draw()?;
            for (i, p) in pts.iter().enumerate() {
                let c = COLORS[i % COLORS.len()];
                if let Some((l, h)) = p.interval {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(l, p.sigma), (h, p.sigma)],
                        c.stroke_width(2),
                    )))?;
                }
                chart.draw_series(std::iter::once(
                    EmptyElement::at((p.mu_star, p.sigma))
                        + Circle::new((0, 0), 5, c.filled())
                        + Text::new(p.label.clone(), (7, -14), ("sans-serif", 13)),
                ))?;
            }
        }
        Ok(())
    })
}
