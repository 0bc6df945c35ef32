//! The scatter chart of `cargo xtask accuracy`: error against wall seconds per simulated second,
//! log-log, one panel per error measure, colour = method, marker = resolution, the Pareto front
//! (the points no other point beats on both axes) drawn as a black staircase with ringed points.
//! SVG and PNG with the bundled font.

use crate::accuracy::{Measure, Point, Solver, front_of};
use crate::chart::{self, Chart, FAMILY, Panels, decade_points};
use anyhow::Result;
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::ops::Range;

// Layout (pixels) and the series colours: the methods in the order of `Method::ALL`, then the
// peers.
const PANEL_W: u32 = 620;
const PANEL_H: u32 = 620;
const HEADER: u32 = 86;
const LEGEND: u32 = 110;
/// The axes' ticks: 1, 2, 5 × 10^k.
const TICKS: &[f64] = &[1.0, 2.0, 5.0];

const METHOD_COLORS: [RGBColor; 6] = chart::SERIES_COLORS;
const METHOD_NAMES: [&str; 6] = [
    "WCSPH",
    "PCISPH",
    "DFSPH",
    "PBF",
    "salva3d 0.11 DFSPH",
    "SPlisHSPlasH 2.16 (quoted)",
];
/// The series of salva3d's points (run by `cargo xtask accuracy --peers`).
const SALVA_SERIES: usize = 4;
/// The series of SPlisHSPlasH's quoted points.
const SPLISHSPLASH_SERIES: usize = 5;

/// One measured point as drawn.
#[derive(Clone, Debug)]
struct ChartPoint {
    /// Wall seconds per simulated second.
    cost: f64,
    /// Error (%).
    error: f64,
    /// Method index (colour), as in `Method::ALL`, then the peers.
    series: usize,
    /// Resolution rank (marker): 0 coarsest.
    resolution: usize,
    /// Whether the run is physically valid (drawn hollow and kept off the front if not).
    valid: bool,
    /// Time step label (ms), drawn next to the point.
    label: String,
}

/// One panel: an error measure of every point that has it.
#[derive(Clone, Copy, Debug)]
pub struct ScatterPanel<'a> {
    pub measure: Measure,
    pub points: &'a [Point],
}

impl ScatterPanel<'_> {
    /// The points that have the panel's measure, as drawn, and the Pareto front's (indices
    /// into them, cheapest first).
    fn chart_points(&self) -> (Vec<ChartPoint>, Vec<usize>) {
        let (measure, points) = (self.measure, self.points);
        let shown: Vec<(usize, f64)> = (points.iter().enumerate())
            .filter_map(|(i, p)| Some((i, measure.value(p)?)))
            .collect();
        let front = front_of(measure, points).into_iter();
        let front = front.filter_map(|f| shown.iter().position(|&(i, _)| i == f));
        let chart_points = shown.iter().map(|&(i, error)| {
            let p = &points[i];
            let series = match p.solver {
                // Its position in `Method::ALL` (the order of the variants).
                Solver::Sph => p.job.method as usize,
                Solver::Salva => SALVA_SERIES,
                Solver::SplishSplashQuoted => SPLISHSPLASH_SERIES,
            };
            let (resolution, label) = if p.solver == Solver::SplishSplashQuoted {
                let method = p.job.method.name().to_uppercase();
                (2, format!("{method} {}k, quoted", p.particles / 1000))
            } else {
                let dt_ms = (p.job.dt as f64 * 1e3 * 1e4).round() / 1e4;
                (resolution_rank(points, p), dt_ms.to_string())
            };
            ChartPoint {
                cost: p.cost(),
                error,
                series,
                resolution,
                valid: p.valid(),
                label,
            }
        });
        (chart_points.collect(), front.collect())
    }
}

/// 0 for the coarsest spacing of the point's scene, 1 for the next, ...
fn resolution_rank(points: &[Point], p: &Point) -> usize {
    let mut spacings: Vec<f32> = points
        .iter()
        .filter(|q| q.job.case == p.job.case && q.solver != Solver::SplishSplashQuoted)
        .map(|q| q.job.spacing)
        .collect();
    spacings.sort_by(|a, b| b.total_cmp(a));
    spacings.dedup();
    spacings
        .iter()
        .position(|&s| s == p.job.spacing)
        .unwrap_or(0)
}

chart::plot_result!("scatter chart");

/// The panels side by side under the title.
impl Chart for Panels<'_, ScatterPanel<'_>> {
    const WHAT: &'static str = "scatter chart";
    fn size(&self) -> (u32, u32) {
        let width = (PANEL_W * self.panels.len().max(1) as u32).max(1200);
        (width, HEADER + PANEL_H + LEGEND)
    }
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (title, caption, panels) = (self.title, self.caption, self.panels);
        let rest = chart::frame(root, (title, 26), (caption, 14), HEADER)?;
        let (body, legend_area) = rest.split_vertically(PANEL_H);
        let areas = body.split_evenly((1, panels.len().max(1)));
        for (area, panel) in areas.iter().zip(panels) {
            render_panel(area, panel)?;
        }
        legend(&legend_area, panels)?;
        Ok(())
    }
}

/// An axis label: `0.05`, `2`, `20`.
fn number(v: f64) -> String {
    if v >= 10.0 {
        format!("{v:.0}")
    } else if v >= 1.0 {
        format!("{v:.1}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_owned()
    } else {
        let digits = (-v.log10().floor()) as usize;
        format!("{v:.digits$}")
    }
}

/// Draws the markers of resolution rank `resolution` at `points` of `area` (a panel's plotting
/// area, or a legend's pixels), each in its style: circles, triangles or squares.
fn markers<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    resolution: usize,
    points: impl IntoIterator<Item = (CT::From, ShapeStyle)>,
) -> Result<()> {
    for (p, style) in points {
        let at = EmptyElement::at(p);
        match resolution {
            0 => area.draw(&(at + Circle::new((0, 0), 6, style))),
            1 if style.filled => area.draw(&(at + TriangleMarker::new((0, 0), 8, style))),
            // (plotters' TriangleMarker always fills: hollow triangles are closed paths.)
            1 => area.draw(&(at + PathElement::new([(0, -8), (7, 4), (-7, 4), (0, -8)], style))),
            _ => area.draw(&(at + Rectangle::new([(-6, -6), (6, 6)], style))),
        }
        .plot()?;
    }
    Ok(())
}

/// Draws one panel: log-log axes, the front's staircase, the points and their rings.
fn render_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &ScatterPanel) -> Result<()> {
    let (points, front) = p.chart_points();
    let [(xmin, xmax), (ymin, ymax)] = chart::log_extent(points.iter().map(|c| (c.cost, c.error)))
        .unwrap_or([(0.1, 10.0), (0.1, 10.0)]);
    let x_range = (xmin / 1.6)..(xmax * 1.6);
    let y_range = (ymin / 1.6)..(ymax * 1.6);
    let axis = |r: &Range<f64>| {
        r.clone()
            .log_scale()
            .with_key_points(decade_points(r, TICKS))
    };
    let mut chart = ChartBuilder::on(area)
        .caption(
            p.measure.title(),
            (FAMILY, 17).into_font().style(FontStyle::Bold),
        )
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(axis(&x_range), axis(&y_range))
        .plot()?;
    chart
        .configure_mesh()
        .x_desc("wall seconds per simulated second")
        .y_desc("error (%)")
        .axis_desc_style((FAMILY, 16))
        .label_style((FAMILY, 13))
        .x_label_formatter(&|v| number(*v))
        .y_label_formatter(&|v| number(*v))
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(210, 210, 210))
        .draw()
        .plot()?;
    // The front: a staircase (each front point is the best error at its cost and above).
    let mut stairs = Vec::new();
    for (k, &i) in front.iter().enumerate() {
        let c = &points[i];
        stairs.push((c.cost, c.error));
        let next_x = front.get(k + 1).map_or(x_range.end, |&j| points[j].cost);
        stairs.push((next_x, c.error));
    }
    chart
        .draw_series(LineSeries::new(stairs, BLACK.stroke_width(2)))
        .plot()?;
    let label_font = (FAMILY, 10).into_font().color(&RGBColor(90, 90, 90));
    let color = |c: &ChartPoint| {
        let rgb = METHOD_COLORS[c.series % METHOD_COLORS.len()];
        if c.valid {
            rgb.filled()
        } else {
            rgb.stroke_width(2)
        }
    };
    // By marker: circles, filled triangles, hollow ones, squares.
    for (resolution, valid) in [(0, None), (1, Some(true)), (1, Some(false)), (2, None)] {
        let drawn = points.iter().filter(|c| c.resolution.min(2) == resolution);
        let drawn = drawn.filter(|c| valid.is_none_or(|v| c.valid == v));
        let drawn = drawn.map(|c| ((c.cost, c.error), color(c)));
        markers(chart.plotting_area(), resolution, drawn)?;
    }
    chart
        .draw_series(points.iter().map(|c| {
            EmptyElement::at((c.cost, c.error))
                + Text::new(c.label.clone(), (8, -14), label_font.clone())
        }))
        .plot()?;
    chart
        .draw_series(front.iter().map(|&i| {
            let c = &points[i];
            EmptyElement::at((c.cost, c.error)) + Circle::new((0, 0), 11, BLACK.stroke_width(2))
        }))
        .plot()?;
    Ok(())
}

/// Draws the method colours, the resolution markers and the front's key.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panels: &[ScatterPanel],
) -> Result<()> {
    let text = (FAMILY, 15).into_font();
    let mut methods: Vec<usize> = panels
        .iter()
        .flat_map(|p| p.chart_points().0.into_iter().map(|c| c.series))
        .collect();
    methods.sort_unstable();
    methods.dedup();
    let mut x = 30;
    let y = 20;
    for &m in &methods {
        let color = METHOD_COLORS[m % METHOD_COLORS.len()];
        area.draw(&Circle::new((x + 8, y + 8), 7, color.filled()))
            .plot()?;
        let name = METHOD_NAMES.get(m).copied().unwrap_or("method");
        chart::text(area, name, (x + 22, y), text.clone())?;
        x += 50 + 9 * name.len() as i32;
    }
    let grey = RGBColor(80, 80, 80);
    x += 30;
    for (rank, label) in [(0, "coarse"), (1, "medium"), (2, "fine")] {
        markers(area, rank, [((x + 8, y + 8), grey.filled())])?;
        chart::text(area, label, (x + 22, y), text.clone())?;
        x += 110;
    }
    let y2 = y + 34;
    area.draw(&Circle::new((38, y2 + 8), 11, BLACK.stroke_width(2)))
        .plot()?;
    chart::path(area, [(20, y2 + 8), (56, y2 + 8)], BLACK.stroke_width(2))?;
    chart::text(
        area,
        "Pareto front: no other point is both cheaper and more accurate (ringed; staircase). Hollow: gained > 5 % energy, kept off the front",
        (60, y2),
        text.clone(),
    )?;
    chart::text(
        area,
        "resolution: dam break a/10, a/14, a/20 (1000, 2744, 8000 particles); tank 0.04 m, 0.03 m (1500, 3380); numbers: time step in ms",
        (60, y2 + 24),
        text,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{TICKS, decade_points, number};

    #[test]
    fn ticks_and_labels() {
        let ticks = decade_points(&(0.3..30.0), TICKS);
        assert_eq!(ticks, vec![0.5, 1.0, 2.0, 5.0, 10.0, 20.0]);
        assert_eq!(number(0.05), "0.05");
        assert_eq!(number(2.0), "2");
        assert_eq!(number(20.0), "20");
    }
}
