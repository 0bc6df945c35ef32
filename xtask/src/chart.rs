//! Charts with plotters, rendered to SVG and PNG with the bundled DejaVu Sans (no system fonts
//! needed: the font is registered from the repository at start).

use crate::bench_sweep::{ConfigName, REAL_TIME_FPS};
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
    if ok {
        Ok(())
    } else {
        Err(anyhow!(
            "the bundled font DejaVuSans.ttf could not be loaded"
        ))
    }
}

/// Defines a chart module's `PlotResult`: `.plot()` turns plotters' errors into anyhow errors
/// that say what was being drawn (`plot_result!("heat map")`: "drawing the heat map failed: …").
macro_rules! plot_result {
    ($what:literal) => {
        /// Turns plotters' errors into anyhow errors.
        trait PlotResult<T> {
            /// The result, with the error described.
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

/// Registers the bundled font, then renders a chart of `size` pixels twice, with `svg_render`
/// to `svg` and with `png_render` to `png` (the same function: plotters' backends are types).
/// `what` names the chart in errors ("drawing the {what} failed").
pub(crate) fn save_svg_png(
    svg: &Path,
    png: &Path,
    size: (u32, u32),
    what: &str,
    svg_render: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
    png_render: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
    register_fonts()?;
    let failed = |e: &dyn std::fmt::Debug| anyhow!("drawing the {what} failed: {e:?}");
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        svg_render(&root)?;
        root.present().map_err(|e| failed(&e))?;
    }
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        png_render(&root)?;
        root.present().map_err(|e| failed(&e))?;
    }
    Ok(())
}

/// Draws a chart's header at the top left of `area`: the title in bold at `title_size` pixels,
/// the caption in grey at `caption_size` below it.
pub(crate) fn header<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (title, title_size): (&str, u32),
    (caption, caption_size): (&str, u32),
) -> Result<()> {
    area.draw(&Text::new(
        title.to_owned(),
        (30, 16),
        (FAMILY, title_size).into_font().style(FontStyle::Bold),
    ))
    .plot()?;
    area.draw(&Text::new(
        caption.to_owned(),
        (30, 56),
        (FAMILY, caption_size)
            .into_font()
            .color(&RGBColor(70, 70, 70)),
    ))
    .plot()?;
    Ok(())
}

/// One line of the chart: a case (its colour) in one configuration (its line and marker).
#[derive(Clone, Debug)]
pub struct ChartSeries {
    /// Index of the case, for its colour.
    pub case_index: usize,
    /// Configuration, for the line and marker style.
    pub config: ConfigName,
    /// Full name.
    pub label: String,
    /// (particles, steps per second, blew up).
    pub points: Vec<(f64, f64, bool)>,
}

/// A point the seed paper reports.
#[derive(Clone, Debug)]
pub struct PaperPoint {
    /// The case it belongs to (its colour); `None` for the paper's general claim.
    pub case_index: Option<usize>,
    /// Particle count.
    pub particles: f64,
    /// Frames per second.
    pub fps: f64,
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
const CASE_NAMES: [&str; 4] = [
    "case 1 (block)",
    "case 2 (front collision)",
    "case 3 (side collision)",
    "dam break",
];
const REF_COLOR: RGBColor = RGBColor(200, 30, 30);

fn case_color(i: usize) -> RGBColor {
    SERIES_COLORS[i % CASE_NAMES.len()]
}

/// Draws the FPS-against-particles chart to `svg` and `png`.
pub fn draw(
    svg: &Path,
    png: &Path,
    title: &str,
    caption: &str,
    series: &[ChartSeries],
    paper: &[PaperPoint],
) -> Result<()> {
    save_svg_png(
        svg,
        png,
        (1500, 950),
        "chart",
        |root| render(root, title, caption, series, paper),
        |root| render(root, title, caption, series, paper),
    )
}

const LIGHT: [f64; 9] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];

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

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    caption: &str,
    series: &[ChartSeries],
    paper: &[PaperPoint],
) -> Result<()> {
    root.fill(&WHITE).plot()?;
    let (header_area, body) = root.split_vertically(86);
    header(&header_area, (title, 28), (caption, 16))?;
    let (plot_area, legend_area) = body.split_horizontally(1070);

    let all = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| (p.0, p.1)));
    let refs = paper.iter().map(|p| (p.particles, p.fps));
    let (mut xmin, mut xmax, mut ymin, mut ymax) =
        (f64::MAX, f64::MIN, REAL_TIME_FPS, REAL_TIME_FPS);
    for (x, y) in all.chain(refs) {
        if x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0 {
            xmin = xmin.min(x);
            xmax = xmax.max(x);
            ymin = ymin.min(y);
            ymax = ymax.max(y);
        }
    }
    if xmin > xmax {
        (xmin, xmax) = (100.0, 10_000.0);
    }
    let x_range = (xmin / 1.4)..(xmax * 1.4);
    let y_range = (ymin / 2.0)..(ymax * 2.0);

    let mut chart = log_log_chart(
        &plot_area,
        (&x_range, &y_range),
        &LIGHT,
        ("particles", "steps per second (FPS, simulation only)"),
    )?;

    // The 30 FPS real-time line.
    let real_time = ShapeStyle::from(&REF_COLOR).stroke_width(2);
    chart
        .draw_series(DashedLineSeries::new(
            [(x_range.start, REAL_TIME_FPS), (x_range.end, REAL_TIME_FPS)],
            12,
            8,
            real_time,
        ))
        .plot()?;
    chart
        .draw_series(std::iter::once(Text::new(
            "30 FPS: real time",
            (x_range.start * 1.08, REAL_TIME_FPS * 1.2),
            (FAMILY, 16).into_font().color(&REF_COLOR),
        )))
        .plot()?;

    for s in series {
        let color = case_color(s.case_index);
        let line: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.1)).collect();
        match s.config {
            ConfigName::AllPairs => {
                chart
                    .draw_series(DashedLineSeries::new(
                        line.clone(),
                        9,
                        6,
                        color.stroke_width(2),
                    ))
                    .plot()?;
                chart
                    .draw_series(
                        line.iter()
                            .map(|&p| TriangleMarker::new(p, 7, color.filled())),
                    )
                    .plot()?;
            }
            ConfigName::Grid1 => {
                chart
                    .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                    .plot()?;
                chart
                    .draw_series(line.iter().map(|&p| Circle::new(p, 5, WHITE.filled())))
                    .plot()?;
                chart
                    .draw_series(
                        line.iter()
                            .map(|&p| Circle::new(p, 5, color.stroke_width(2))),
                    )
                    .plot()?;
            }
            ConfigName::GridAll => {
                chart
                    .draw_series(LineSeries::new(line.clone(), color.stroke_width(4)))
                    .plot()?;
                chart
                    .draw_series(line.iter().map(|&p| Circle::new(p, 5, color.filled())))
                    .plot()?;
            }
        }
        chart
            .draw_series(
                s.points
                    .iter()
                    .filter(|p| p.2)
                    .map(|p| Cross::new((p.0, p.1), 8, BLACK.stroke_width(2))),
            )
            .plot()?;
    }

    // The paper's reported points: squares in the case's colour, black for the general claim.
    // Cases 2 and 3 report nearly the same FPS: their squares are nudged sideways (in pixels)
    // so that both stay visible.
    for p in paper {
        let fill = p.case_index.map_or(BLACK, case_color);
        let dx = match p.case_index {
            Some(1) => -8,
            Some(2) => 8,
            _ => 0,
        };
        let corners = [(dx - 7, -7), (dx + 7, 7)];
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((p.particles, p.fps))
                    + Rectangle::new(corners, fill.filled())
                    + Rectangle::new(corners, BLACK.stroke_width(1)),
            ))
            .plot()?;
    }

    legend(&legend_area, series, paper)?;
    Ok(())
}

/// The key: colours are scenes, lines and markers are configurations.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    series: &[ChartSeries],
    paper: &[PaperPoint],
) -> Result<()> {
    let heading = (FAMILY, 18).into_font().style(FontStyle::Bold);
    let text = (FAMILY, 15).into_font();
    let (x0, sample_w, text_x) = (10, 46, 68);
    let mut y = 30;
    let mut cases: Vec<usize> = series.iter().map(|s| s.case_index).collect();
    cases.extend(paper.iter().filter_map(|p| p.case_index));
    cases.sort_unstable();
    cases.dedup();
    let mut configs: Vec<(ConfigName, String)> = Vec::new();
    for s in series {
        if !configs.iter().any(|(c, _)| *c == s.config) {
            let label = s
                .label
                .split_once(", ")
                .map_or(s.label.as_str(), |(_, l)| l);
            configs.push((s.config, label.to_owned()));
        }
    }
    configs.sort_by_key(|(c, _)| *c as usize);

    area.draw(&Text::new("Scene (colour)", (x0, y), heading.clone()))
        .plot()?;
    y += 30;
    for &c in &cases {
        let color = case_color(c);
        area.draw(&PathElement::new(
            [(x0, y + 8), (x0 + sample_w, y + 8)],
            color.stroke_width(4),
        ))
        .plot()?;
        area.draw(&Text::new(
            CASE_NAMES.get(c).copied().unwrap_or("scene"),
            (text_x, y),
            text.clone(),
        ))
        .plot()?;
        y += 26;
    }
    y += 14;
    area.draw(&Text::new(
        "Configuration (line, marker)",
        (x0, y),
        heading.clone(),
    ))
    .plot()?;
    y += 30;
    let grey = RGBColor(60, 60, 60);
    for (config, label) in &configs {
        let (a, b, mid) = (
            (x0, y + 8),
            (x0 + sample_w, y + 8),
            (x0 + sample_w / 2, y + 8),
        );
        match config {
            ConfigName::AllPairs => {
                for k in 0..3 {
                    let s = x0 + k * 17;
                    area.draw(&PathElement::new(
                        [(s, y + 8), (s + 10, y + 8)],
                        grey.stroke_width(2),
                    ))
                    .plot()?;
                }
                area.draw(&TriangleMarker::new(mid, 7, grey.filled()))
                    .plot()?;
            }
            ConfigName::Grid1 => {
                area.draw(&PathElement::new([a, b], grey.stroke_width(2)))
                    .plot()?;
                area.draw(&Circle::new(mid, 5, WHITE.filled())).plot()?;
                area.draw(&Circle::new(mid, 5, grey.stroke_width(2)))
                    .plot()?;
            }
            ConfigName::GridAll => {
                area.draw(&PathElement::new([a, b], grey.stroke_width(4)))
                    .plot()?;
                area.draw(&Circle::new(mid, 5, grey.filled())).plot()?;
            }
        }
        area.draw(&Text::new(label.clone(), (text_x, y), text.clone()))
            .plot()?;
        y += 26;
    }
    y += 14;
    area.draw(&Text::new("Reference", (x0, y), heading))
        .plot()?;
    y += 30;
    for k in 0..3 {
        let s = x0 + k * 17;
        area.draw(&PathElement::new(
            [(s, y + 8), (s + 10, y + 8)],
            REF_COLOR.stroke_width(2),
        ))
        .plot()?;
    }
    area.draw(&Text::new("30 FPS (real time)", (text_x, y), text.clone()))
        .plot()?;
    y += 26;
    let square = |area: &DrawingArea<DB, Shift>, y: i32, color: RGBColor| -> Result<()> {
        let c = (x0 + sample_w / 2, y + 8);
        area.draw(&Rectangle::new(
            [(c.0 - 7, c.1 - 7), (c.0 + 7, c.1 + 7)],
            color.filled(),
        ))
        .plot()?;
        area.draw(&Rectangle::new(
            [(c.0 - 7, c.1 - 7), (c.0 + 7, c.1 + 7)],
            BLACK.stroke_width(1),
        ))
        .plot()
    };
    if let Some(p) = paper.iter().find(|p| p.case_index.is_some()) {
        square(area, y, case_color(p.case_index.unwrap_or(0)))?;
        area.draw(&Text::new(
            "seed paper (Unity, C#): min FPS",
            (text_x, y),
            text.clone(),
        ))
        .plot()?;
        y += 20;
        area.draw(&Text::new(
            "at 1000 particles, per case",
            (text_x, y),
            text.clone(),
        ))
        .plot()?;
        y += 26;
    }
    if paper.iter().any(|p| p.case_index.is_none()) {
        square(area, y, BLACK)?;
        area.draw(&Text::new(
            "seed paper: real time below",
            (text_x, y),
            text.clone(),
        ))
        .plot()?;
        y += 20;
        area.draw(&Text::new("about 700 particles", (text_x, y), text.clone()))
            .plot()?;
        y += 26;
    }
    if series.iter().any(|s| s.points.iter().any(|p| p.2)) {
        area.draw(&Cross::new(
            (x0 + sample_w / 2, y + 8),
            8,
            BLACK.stroke_width(2),
        ))
        .plot()?;
        area.draw(&Text::new(
            "blew up (timed from restarts)",
            (text_x, y),
            text,
        ))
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
