//! The shared plotting style: every figure is drawn once as SVG and once as PNG from
//! the same description, axes labelled with symbols, legends, log scales where the paper has
//! them.
//!
//! Text needs a TrueType font (plotters' `ab_glyph` backend measures and renders glyphs with
//! it): `WRINKLING_FONT`, else DejaVu Sans where Debian puts it (`fonts-dejavu-core`).

use crate::error::Error;
use plotters::chart::SeriesAnno;
use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::path::PathBuf;
use std::sync::OnceLock;

pub const SIZE: (u32, u32) = (900, 640);

const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers the plot font once per process.
pub fn ensure_font() -> Result<(), Error> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let path = std::env::var_os("WRINKLING_FONT")
            .map(PathBuf::from)
            .or_else(|| {
                FONT_CANDIDATES
                    .iter()
                    .map(PathBuf::from)
                    .find(|p| p.exists())
            })
            .ok_or_else(|| {
                "no TrueType font for plot labels: install fonts-dejavu-core or set WRINKLING_FONT"
                    .to_string()
            })?;
        let bytes = std::fs::read(&path).map_err(|e| format!("font {}: {e}", path.display()))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("font {}: not a TrueType font", path.display()))
    })
    .clone()
    .map_err(Error::Other)
}

/// A palette that prints and reads well (Okabe-Ito).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    Line,
    Points,
    /// Open circles (a second kind of measurement on the same axes).
    Hollow,
    LinePoints,
    Dashed,
    /// Short dashes (a second reference line beside a `Dashed` one).
    Dotted,
}

/// One data series; `err` holds `(low, high)` error bars per point, `fit` a line drawn in the
/// same colour under the points (a fit to them, shown in the same legend entry).
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub err: Option<Vec<(f64, f64)>>,
    pub fit: Option<Vec<(f64, f64)>>,
    pub style: Style,
    pub color: RGBColor,
}

impl Series {
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style, c: usize) -> Self {
        Series {
            label: label.into(),
            points,
            err: None,
            fit: None,
            style,
            color: color(c),
        }
    }

    /// A mean curve `(x, mean, spread)`: the means, with error bars of one spread.
    pub fn mean(
        label: impl Into<String>,
        curve: &[(f64, f64, f64)],
        style: Style,
        c: usize,
    ) -> Self {
        Series::new(label, means(curve), style, c)
            .with_err(curve.iter().map(|&(_, m, s)| (m - s, m + s)).collect())
    }

    pub fn with_err(mut self, err: Vec<(f64, f64)>) -> Self {
        self.err = Some(err);
        self
    }

    pub fn with_fit(mut self, line: Vec<(f64, f64)>) -> Self {
        self.fit = Some(line);
        self
    }
}

/// The points `(x, mean)` of a mean curve `(x, mean, spread)`.
pub fn means(curve: &[(f64, f64, f64)]) -> Vec<(f64, f64)> {
    curve.iter().map(|&(x, m, _)| (x, m)).collect()
}

/// Where the legend sits in the plot area.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Corner {
    #[default]
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

impl Corner {
    fn position(self) -> SeriesLabelPosition {
        match self {
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::UpperRight => SeriesLabelPosition::UpperRight,
            Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
        }
    }
}

/// An x-y chart.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_log: bool,
    pub y_log: bool,
    pub series: Vec<Series>,
    /// Explicit ranges; default: the data's, padded.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub legend: Corner,
}

impl Chart {
    fn range(&self, pick: impl Fn(&(f64, f64)) -> f64, log: bool, errs: bool) -> (f64, f64) {
        let mut v: Vec<f64> = Vec::new();
        for s in &self.series {
            v.extend(s.points.iter().map(&pick));
            if errs {
                if let Some(e) = &s.err {
                    v.extend(e.iter().flat_map(|&(a, b)| [a, b]));
                }
            }
        }
        let v: Vec<f64> = v
            .into_iter()
            .filter(|x| x.is_finite() && (!log || *x > 0.0))
            .collect();
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        if !lo.is_finite() {
            return if log { (0.1, 10.0) } else { (0.0, 1.0) };
        }
        if log {
            (lo / 1.3, hi * 1.3)
        } else {
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1e-12)
            };
            (lo - pad, hi + pad)
        }
    }

    /// Draws into `area`.
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), Error> {
        let (x0, x1) = self
            .x_range
            .unwrap_or_else(|| self.range(|p| p.0, self.x_log, false));
        let (y0, y1) = self
            .y_range
            .unwrap_or_else(|| self.range(|p| p.1, self.y_log, true));
        macro_rules! body {
            ($x:expr, $y:expr) => {{
                let mut chart = ChartBuilder::on(area)
                    .caption(&self.title, ("sans-serif", 22))
                    .margin(12)
                    .x_label_area_size(48)
                    .y_label_area_size(72)
                    .build_cartesian_2d($x, $y)
                    .map_err(plot_err)?;
                chart
                    .configure_mesh()
                    .x_desc(&self.x_label)
                    .y_desc(&self.y_label)
                    .label_style(("sans-serif", 15))
                    .axis_desc_style(("sans-serif", 18))
                    .light_line_style(WHITE)
                    .x_label_formatter(&|v| tick(*v))
                    .y_label_formatter(&|v| tick(*v))
                    .draw()
                    .map_err(plot_err)?;
                for s in &self.series {
                    let c = s.color;
                    if let Some(fit) = &s.fit {
                        chart
                            .draw_series(LineSeries::new(finite(fit), c.stroke_width(2)))
                            .map_err(plot_err)?;
                    }
                    let pts = finite(&s.points);
                    let anno = match s.style {
                        Style::Line | Style::LinePoints => chart
                            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                            .map_err(plot_err)?,
                        Style::Dashed | Style::Dotted => {
                            let (dash, gap) = dashes(s.style);
                            chart
                                .draw_series(DashedLineSeries::new(
                                    pts.clone(),
                                    dash,
                                    gap,
                                    c.stroke_width(2),
                                ))
                                .map_err(plot_err)?
                        }
                        Style::Points => chart
                            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                            .map_err(plot_err)?,
                        Style::Hollow => chart
                            .draw_series(pts.iter().map(|&p| Circle::new(p, 6, c.stroke_width(2))))
                            .map_err(plot_err)?,
                    };
                    if !s.label.is_empty() {
                        legend(anno.label(&s.label), s);
                    }
                    if s.style == Style::LinePoints {
                        chart
                            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                            .map_err(plot_err)?;
                    }
                    if let Some(err) = &s.err {
                        chart
                            .draw_series(
                                s.points
                                    .iter()
                                    .zip(err)
                                    .filter(|(p, e)| {
                                        p.0.is_finite() && e.0.is_finite() && e.1.is_finite()
                                    })
                                    .map(|(p, e)| {
                                        ErrorBar::new_vertical(
                                            p.0,
                                            e.0,
                                            p.1,
                                            e.1,
                                            c.stroke_width(1),
                                            6,
                                        )
                                    }),
                            )
                            .map_err(plot_err)?;
                    }
                }
                chart
                    .configure_series_labels()
                    .label_font(("sans-serif", 15))
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .position(self.legend.position())
                    .draw()
                    .map_err(plot_err)?;
            }};
        }
        let xl = || (x0..x1).log_scale().with_key_points(log_ticks(x0, x1));
        let yl = || (y0..y1).log_scale().with_key_points(log_ticks(y0, y1));
        match (self.x_log, self.y_log) {
            (false, false) => body!(x0..x1, y0..y1),
            (true, false) => body!(xl(), y0..y1),
            (false, true) => body!(x0..x1, yl()),
            (true, true) => body!(xl(), yl()),
        }
        Ok(())
    }
}

/// The points of `v` with both coordinates finite.
fn finite(v: &[(f64, f64)]) -> Vec<(f64, f64)> {
    v.iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect()
}

/// Dash and gap lengths in pixels of a dashed style.
fn dashes(style: Style) -> (u32, u32) {
    if style == Style::Dotted {
        (3, 4)
    } else {
        (8, 5)
    }
}

/// The legend entry of series `s`: a sample drawn as the series is (line, dashes, points,
/// open circles; points on a line for a fit), so that every entry can be told apart as its
/// curve can.
fn legend<'a, DB: DrawingBackend + 'a>(anno: &mut SeriesAnno<'a, DB>, s: &Series) {
    let c = s.color;
    let line = c.stroke_width(2);
    let at = |(x, y): (i32, i32)| EmptyElement::at((x, y));
    let segment = move || PathElement::new(vec![(0, 0), (20, 0)], line);
    match (s.style, s.fit.is_some()) {
        (Style::Line, false) => {
            anno.legend(move |p| at(p) + segment());
        }
        (Style::Line | Style::LinePoints, _) => {
            anno.legend(move |p| at(p) + segment() + Circle::new((10, 0), 3, c.filled()));
        }
        (Style::Points, true) => {
            anno.legend(move |p| at(p) + segment() + Circle::new((10, 0), 4, c.filled()));
        }
        (Style::Points, false) => {
            anno.legend(move |p| at(p) + Circle::new((10, 0), 4, c.filled()));
        }
        (Style::Hollow, _) => {
            anno.legend(move |p| at(p) + Circle::new((10, 0), 6, line));
        }
        (Style::Dashed | Style::Dotted, _) => {
            let (dash, gap) = dashes(s.style);
            anno.legend(move |(x, y)| {
                DashedPathElement::new(vec![(x, y), (x + 24, y)], dash, gap, line)
            });
        }
    }
}

/// Ticks of a log axis over `[lo, hi]`: the decades inside it, and 2 and 5 (and 3 when
/// less than a decade is inside) times them when there are fewer than three decades.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let inside = |v: &f64| *v >= lo && *v <= hi;
    let decades = (e0..=e1).map(|e| 10f64.powi(e)).filter(inside).count();
    let mantissas: &[f64] = match decades {
        0 | 1 => &[1.0, 2.0, 3.0, 5.0],
        2 => &[1.0, 2.0, 5.0],
        _ => &[1.0],
    };
    (e0..=e1)
        .flat_map(|e| mantissas.iter().map(move |m| m * 10f64.powi(e)))
        .filter(inside)
        .collect()
}

/// Tick labels: plain for moderate magnitudes, otherwise a short scientific form (`1e-4`,
/// `2.5e-3`), never a long float representation.
fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        let s = format!("{v:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

pub fn plot_err<E: std::fmt::Display>(e: E) -> Error {
    Error::Other(format!("plot: {e}"))
}

/// Something that draws itself on any plotters backend.
pub trait Drawing {
    fn draw_on<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), Error>;
}

impl Drawing for Chart {
    fn draw_on<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), Error> {
        self.draw(area)
    }
}

/// Panels side by side.
pub struct Row<'a, D: Drawing>(pub &'a [D]);

impl<D: Drawing> Drawing for Row<'_, D> {
    fn draw_on<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), Error> {
        let parts = area.split_evenly((1, self.0.len().max(1)));
        for (d, a) in self.0.iter().zip(parts.iter()) {
            d.draw_on(a)?;
        }
        Ok(())
    }
}

/// Where a figure is drawn: `stem.svg` and `stem.png`, with `footer` written in a strip under
/// the drawing, so that the image itself says what its data cost.
pub struct Canvas {
    pub stem: PathBuf,
    pub footer: String,
}

/// Height of the footer strip, in pixels.
const FOOTER: u32 = 24;

fn paint<DB: DrawingBackend, D: Drawing>(
    root: &DrawingArea<DB, Shift>,
    d: &D,
    footer: &str,
) -> Result<(), Error> {
    root.fill(&WHITE).map_err(plot_err)?;
    let height = root.dim_in_pixel().1;
    let (body, strip) = root.split_vertically(height.saturating_sub(FOOTER));
    d.draw_on(&body)?;
    let style = ("sans-serif", 13).into_font().color(&RGBColor(90, 90, 90));
    strip.draw_text(footer, &style, (10, 4)).map_err(plot_err)?;
    root.present().map_err(plot_err)
}

/// Writes `canvas.stem` `.svg` and `.png` (each atomically, `size` in pixels including the
/// footer); returns their paths.
pub fn save<D: Drawing>(d: &D, canvas: &Canvas, size: (u32, u32)) -> Result<Vec<PathBuf>, Error> {
    ensure_font()?;
    let stem = canvas.stem.as_path();
    let svg_path = stem.with_extension("svg");
    let png_path = stem.with_extension("png");
    let mut svg = String::new();
    paint(
        &SVGBackend::with_string(&mut svg, size).into_drawing_area(),
        d,
        &canvas.footer,
    )?;
    crate::io::write_atomic(&svg_path, svg.as_bytes())?;
    // The bitmap backend encodes by file extension and writes in place: draw to a temporary
    // `.png` beside the target, then rename it over (atomic, like every other write).
    let tmp = png_path.with_file_name(format!(
        ".{}.tmp{}.png",
        stem.file_name()
            .map_or("plot".into(), |s| s.to_string_lossy()),
        std::process::id()
    ));
    paint(
        &BitMapBackend::new(&tmp, size).into_drawing_area(),
        d,
        &canvas.footer,
    )?;
    std::fs::rename(&tmp, &png_path).map_err(|e| Error::write(&png_path, e))?;
    Ok(vec![svg_path, png_path])
}

/// Viridis-like colour map on `t in [0, 1]` (five anchor colours, linear in between).
pub fn colormap(t: f64) -> RGBColor {
    const A: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let (a, b) = (A[i], A[i + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_short() {
        let t: Vec<String> = [1e-4, 2.5e-3, 1.0e-3, 0.2, 0.05, 12.5, 3e5, -2e-5, 0.0]
            .into_iter()
            .map(tick)
            .collect();
        assert_eq!(
            t,
            ["1e-4", "2.5e-3", "1e-3", "0.2", "0.05", "12.5", "3e5", "-2e-5", "0"]
        );
    }

    #[test]
    fn log_ticks_label_decades_and_fill_a_narrow_range() {
        let labels = |lo, hi| log_ticks(lo, hi).into_iter().map(tick).collect::<Vec<_>>();
        // Over three decades and more: the decades only.
        assert_eq!(labels(2e-6, 1.3e-3), ["1e-5", "1e-4", "1e-3"]);
        // One decade inside: 1, 2, 3 and 5 times the decades.
        assert_eq!(
            labels(1.9e-4, 3.3e-3),
            ["2e-4", "3e-4", "5e-4", "1e-3", "2e-3", "3e-3"]
        );
        assert_eq!(labels(0.04, 0.45), ["0.05", "0.1", "0.2", "0.3"]);
        // Two decades: 1, 2 and 5 times them.
        assert_eq!(labels(0.5, 60.0), ["0.5", "1", "2", "5", "10", "20", "50"]);
    }
}
