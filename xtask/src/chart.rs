//! The charts' end of the harness: a [`Chart`] is drawn with plotters to SVG and PNG with the
//! bundled DejaVu Sans (no system fonts needed: the font is registered from the repository at
//! start); the header, log-log axes, labels, colours and legend samples every chart shares.
//! Each tool's chart is a module of its own (`fps_chart`, `heat_map`, `pareto_chart`, ...).

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::combinators::WithKeyPoints;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

/// The bundled font (see `assets/fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// The family the bundled font is registered under, for every chart's text.
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the bundled font under "sans-serif" (once).
pub fn register_fonts() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font(FAMILY, FontStyle::Bold, FONT).is_ok()
    });
    anyhow::ensure!(ok, "the bundled font DejaVuSans.ttf could not be loaded");
    Ok(())
}

/// Defines a chart module's `PlotResult`: `.plot()` turns plotters' errors into anyhow errors
/// that say what was being drawn (`plot_result!("heat map")`: "drawing the heat map failed: …").
macro_rules! plot_result {
    ($what:literal) => {
        trait PlotResult<T> {
            fn plot(self) -> anyhow::Result<T>;
        }

        impl<T, E: std::fmt::Debug> PlotResult<T> for std::result::Result<T, E> {
            fn plot(self) -> anyhow::Result<T> {
                self.map_err(|e| {
                    anyhow::anyhow!(concat!("drawing the ", $what, " failed: {:?}"), e)
                })
            }
        }
    };
}
pub(crate) use plot_result;

plot_result!("chart");

/// A chart: its size in pixels and how to draw it on any of plotters' backends.
pub trait Chart {
    /// What errors call it ("drawing the {WHAT} failed").
    const WHAT: &'static str;
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws the chart on `root`.
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// A chart of panels under a title and a caption (each chart module draws its own panels).
pub struct Panels<'a, P> {
    pub title: &'a str,
    /// Caption (machine, command, date).
    pub caption: &'a str,
    pub panels: &'a [P],
}

/// Registers the bundled font, then renders `chart` twice: to `svg` and to `png`.
pub fn save<C: Chart>(svg: &Path, png: &Path, chart: &C) -> Result<()> {
    register_fonts()?;
    let failed = |e: &dyn std::fmt::Debug| anyhow!("drawing the {} failed: {e:?}", C::WHAT);
    {
        let root = SVGBackend::new(svg, chart.size()).into_drawing_area();
        chart.render(&root)?;
        root.present().map_err(|e| failed(&e))?;
    }
    let root = BitMapBackend::new(png, chart.size()).into_drawing_area();
    chart.render(&root)?;
    root.present().map_err(|e| failed(&e))
}

/// Fills `root` white and draws a chart's header at its top left: the title in bold at
/// `title_size` pixels, the caption in grey at `caption_size` below it; returns the area below
/// the header's `height` pixels.
pub(crate) fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (title, title_size): (&str, u32),
    (caption, caption_size): (&str, u32),
    height: u32,
) -> Result<DrawingArea<DB, Shift>> {
    root.fill(&WHITE).plot()?;
    root.draw(&Text::new(
        title.to_owned(),
        (30, 16),
        (FAMILY, title_size).into_font().style(FontStyle::Bold),
    ))
    .plot()?;
    root.draw(&Text::new(
        caption.to_owned(),
        (30, 56),
        (FAMILY, caption_size)
            .into_font()
            .color(&RGBColor(70, 70, 70)),
    ))
    .plot()?;
    Ok(root.split_vertically(height).1)
}

/// The series colours every chart draws with, in order (blue, orange, green, purple, brown,
/// dark grey).
pub const SERIES_COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(230, 120, 0),
    RGBColor(44, 160, 44),
    RGBColor(148, 60, 189),
    RGBColor(140, 86, 75),
    RGBColor(60, 60, 60),
];
/// Every `m × 10^k` (m in `mults`) inside `range`: tick marks of a log axis.
pub(crate) fn decade_points(range: &std::ops::Range<f64>, mults: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut decade = 10f64.powf(range.start.log10().floor());
    while decade <= range.end {
        for m in mults {
            let v = m * decade;
            if range.contains(&v) {
                out.push(v);
            }
        }
        decade *= 10.0;
    }
    out
}

/// The smallest and largest x and y of the `points` that log axes can show (finite and
/// positive): `[(x_min, x_max), (y_min, y_max)]`, `None` for none.
pub(crate) fn log_extent(points: impl IntoIterator<Item = (f64, f64)>) -> Option<[(f64, f64); 2]> {
    let shown = |v: f64| v.is_finite() && v > 0.0;
    let points = points.into_iter().filter(|&(x, y)| shown(x) && shown(y));
    points.fold(None, |extent, (x, y)| {
        let [(x0, x1), (y0, y1)] = extent.unwrap_or([(x, x), (y, y)]);
        Some([(x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))])
    })
}

/// An axis of a log-log chart: key points at 1, 2, 5 × 10^k.
pub(crate) type LogAxis = WithKeyPoints<LogCoord<f64>>;

/// A log-log chart on `area` over `x_range` × `y_range` with its mesh drawn: key points at
/// 1, 2, 5 × 10^k, light lines at `light` × 10^k (none if empty), SI labels, the axis
/// descriptions `(x_desc, y_desc)`.
pub(crate) fn log_log_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    (x_range, y_range): (&std::ops::Range<f64>, &std::ops::Range<f64>),
    light: &[f64],
    (x_desc, y_desc): (&str, &str),
) -> Result<ChartContext<'a, DB, Cartesian2d<LogAxis, LogAxis>>> {
    let axis = |range: &std::ops::Range<f64>| {
        range
            .clone()
            .log_scale()
            .with_key_points(decade_points(range, &[1.0, 2.0, 5.0]))
            .with_light_points(decade_points(range, light))
    };
    let mut chart = ChartBuilder::on(area)
        .margin_left(20)
        .margin_right(10)
        .margin_top(10)
        .margin_bottom(10)
        .x_label_area_size(64)
        .y_label_area_size(96)
        .build_cartesian_2d(axis(x_range), axis(y_range))
        .plot()?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style((FAMILY, 20))
        .label_style((FAMILY, 16))
        .x_label_formatter(&|v| si(*v))
        .y_label_formatter(&|v| si(*v))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .plot()?;
    Ok(chart)
}

/// "250", "4k", "1.5M".
pub(crate) fn si(v: f64) -> String {
    let (scaled, suffix) = if v >= 1e6 {
        (v / 1e6, "M")
    } else if v >= 1e3 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let digits = if scaled >= 10.0 || (scaled - scaled.round()).abs() < 1e-6 {
        0
    } else {
        1
    };
    if v < 1.0 {
        format!("{v:.2}")
    } else {
        format!("{scaled:.digits$}{suffix}")
    }
}

/// Draws `content` in `style` with its top left at `at` (pixels of `area`).
pub(crate) fn text<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    content: impl AsRef<str>,
    at: (i32, i32),
    style: impl Into<TextStyle<'a>>,
) -> Result<()> {
    area.draw(&Text::new(content.as_ref(), at, style)).plot()
}

/// Draws a line through `points` (pixels of `area`).
pub(crate) fn path<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    points: impl Into<Vec<(i32, i32)>>,
    style: impl Into<ShapeStyle>,
) -> Result<()> {
    area.draw(&PathElement::new(points, style)).plot()
}

/// A legend drawn downwards on `area`: bold headings, entries (a sample left of one or more
/// lines of text) and gaps; `y` is the top of the next item.
pub(crate) struct Legend<'a, DB: DrawingBackend> {
    area: &'a DrawingArea<DB, Shift>,
    /// Where the next item starts.
    pub y: i32,
    /// Height of a heading and of an entry's last line.
    steps: (i32, i32),
}

impl<'a, DB: DrawingBackend> Legend<'a, DB> {
    /// Left edge of the samples and of the text beside them.
    const SAMPLE_X: i32 = 10;
    const TEXT_X: i32 = 68;

    /// A legend starting at `y`; a heading takes `heading_step` pixels, an entry `entry_step`.
    pub fn new(
        area: &'a DrawingArea<DB, Shift>,
        y: i32,
        (heading_step, entry_step): (i32, i32),
    ) -> Self {
        Self {
            area,
            y,
            steps: (heading_step, entry_step),
        }
    }

    pub fn heading(&mut self, title: &str) -> Result<()> {
        let font = (FAMILY, 18).into_font().style(FontStyle::Bold);
        text(self.area, title, (Self::SAMPLE_X, self.y), font)?;
        self.y += self.steps.0;
        Ok(())
    }

    /// `sample` drawn given the left end of its middle line, then `lines` of text (20 px apart).
    pub fn entry(
        &mut self,
        lines: &[&str],
        sample: impl FnOnce(&DrawingArea<DB, Shift>, (i32, i32)) -> Result<()>,
    ) -> Result<()> {
        sample(self.area, (Self::SAMPLE_X, self.y + 8))?;
        for (k, line) in lines.iter().enumerate() {
            if k > 0 {
                self.y += 20;
            }
            text(self.area, line, (Self::TEXT_X, self.y), (FAMILY, 15))?;
        }
        self.y += self.steps.1;
        Ok(())
    }

    pub fn gap(&mut self, pixels: i32) {
        self.y += pixels;
    }
}

/// A legend's sample of a dashed line: three dashes from `(x, y)`.
pub(crate) fn legend_dashes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    style: ShapeStyle,
) -> Result<()> {
    for k in 0..3 {
        let s = x + k * 17;
        area.draw(&PathElement::new([(s, y), (s + 10, y)], style))
            .plot()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::si;

    #[test]
    fn si_labels() {
        assert_eq!(si(250.0), "250");
        assert_eq!(si(4000.0), "4k");
        assert_eq!(si(1_500_000.0), "1.5M");
        assert_eq!(si(0.5), "0.50");
    }
}
