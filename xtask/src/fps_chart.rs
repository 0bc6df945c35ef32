//! The chart of `cargo xtask bench-sweep`: steps per second (the seed paper's FPS) against
//! particle count on log-log axes, one colour per scene, one line and marker per configuration,
//! the paper's reported points and the 30 FPS real-time line.

use crate::chart::{self, Chart, FAMILY, Legend, SERIES_COLORS, legend_dashes, log_log_chart};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The paper's threshold for real time.
pub const REAL_TIME_FPS: f64 = 30.0;

crate::chart::plot_result!("chart");

/// How a configuration's line looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Style {
    /// Dashed, triangles (the paper's all-pairs search).
    DashedTriangles,
    /// Thin, hollow circles (the grid on one thread).
    ThinHollowCircles,
    /// Thick, filled circles (the grid on all threads).
    ThickDots,
}

/// One line of the chart: a case (its colour) in one configuration (its line and marker).
#[derive(Clone, Debug)]
pub struct ChartSeries {
    /// Index of the case, for its colour.
    pub case_index: usize,
    /// Line and marker (the configuration).
    pub style: Style,
    pub label: String,
    /// (particles, steps per second, blew up).
    pub points: Vec<(f64, f64, bool)>,
}

/// A point the seed paper reports.
#[derive(Clone, Debug)]
pub struct PaperPoint {
    /// The case it belongs to (its colour); `None` for the paper's general claim.
    pub case_index: Option<usize>,
    pub particles: f64,
    pub fps: f64,
}

const REF_COLOR: RGBColor = RGBColor(200, 30, 30);

fn case_color(i: usize) -> RGBColor {
    SERIES_COLORS[i % 4]
}

/// The chart: steps per second against particles, a line per case and configuration, with the
/// paper's points and the real-time line.
pub struct FpsChart<'a> {
    pub title: &'a str,
    /// Caption (machine, command, date).
    pub caption: &'a str,
    pub series: &'a [ChartSeries],
    pub paper: &'a [PaperPoint],
    /// Name of each case index, for the legend.
    pub case_names: &'a [&'a str],
}

impl Chart for FpsChart<'_> {
    const WHAT: &'static str = "chart";
    fn size(&self) -> (u32, u32) {
        (1500, 950)
    }
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (series, paper) = (self.series, self.paper);
        let body = chart::frame(root, (self.title, 28), (self.caption, 16), 86)?;
        let (plot_area, legend_area) = body.split_horizontally(1070);

        let all = series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| (p.0, p.1)));
        let refs = paper.iter().map(|p| (p.particles, p.fps));
        // The y range always includes the real-time line.
        let fps = REAL_TIME_FPS;
        let [(xmin, xmax), (ymin, ymax)] = chart::log_extent(all.chain(refs))
            .map_or([(100.0, 10_000.0), (fps, fps)], |[x, y]| {
                [x, (y.0.min(fps), y.1.max(fps))]
            });
        let x_range = (xmin / 1.4)..(xmax * 1.4);
        let y_range = (ymin / 2.0)..(ymax * 2.0);

        let mut plot = log_log_chart(
            &plot_area,
            (&x_range, &y_range),
            &LIGHT,
            ("particles", "steps per second (FPS, simulation only)"),
        )?;

        // The 30 FPS real-time line.
        let real_time = ShapeStyle::from(&REF_COLOR).stroke_width(2);
        plot.draw_series(DashedLineSeries::new(
            [(x_range.start, REAL_TIME_FPS), (x_range.end, REAL_TIME_FPS)],
            12,
            8,
            real_time,
        ))
        .plot()?;
        plot.draw_series(std::iter::once(Text::new(
            format!("{REAL_TIME_FPS} FPS: real time"),
            (x_range.start * 1.08, REAL_TIME_FPS * 1.2),
            (FAMILY, 16).into_font().color(&REF_COLOR),
        )))
        .plot()?;

        for s in series {
            let color = case_color(s.case_index);
            let line: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.1)).collect();
            match s.style {
                Style::DashedTriangles => {
                    plot.draw_series(DashedLineSeries::new(
                        line.clone(),
                        9,
                        6,
                        color.stroke_width(2),
                    ))
                    .plot()?;
                    plot.draw_series(
                        line.iter()
                            .map(|&p| TriangleMarker::new(p, 7, color.filled())),
                    )
                    .plot()?;
                }
                Style::ThinHollowCircles => {
                    plot.draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                        .plot()?;
                    plot.draw_series(line.iter().map(|&p| Circle::new(p, 5, WHITE.filled())))
                        .plot()?;
                    plot.draw_series(
                        line.iter()
                            .map(|&p| Circle::new(p, 5, color.stroke_width(2))),
                    )
                    .plot()?;
                }
                Style::ThickDots => {
                    plot.draw_series(LineSeries::new(line.clone(), color.stroke_width(4)))
                        .plot()?;
                    plot.draw_series(line.iter().map(|&p| Circle::new(p, 5, color.filled())))
                        .plot()?;
                }
            }
            plot.draw_series(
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
            plot.draw_series(std::iter::once(
                EmptyElement::at((p.particles, p.fps))
                    + Rectangle::new(corners, fill.filled())
                    + Rectangle::new(corners, BLACK.stroke_width(1)),
            ))
            .plot()?;
        }

        legend(&legend_area, self)?;
        Ok(())
    }
}

const LIGHT: [f64; 9] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];

/// The key: colours are scenes, lines and markers are configurations.
fn legend<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &FpsChart<'a>,
) -> Result<()> {
    let (series, paper) = (chart.series, chart.paper);
    let mut cases: Vec<usize> = series.iter().map(|s| s.case_index).collect();
    cases.extend(paper.iter().filter_map(|p| p.case_index));
    cases.sort_unstable();
    cases.dedup();
    // Each configuration with the label of its first series ("case, configuration").
    let label = |s: &'a ChartSeries| {
        s.label
            .split_once(", ")
            .map_or(s.label.as_str(), |(_, l)| l)
    };
    let mut configs: Vec<(Style, &str)> = series.iter().map(|s| (s.style, label(s))).collect();
    configs.sort_by_key(|(c, _)| *c);
    configs.dedup_by_key(|(c, _)| *c);
    const SAMPLE_W: i32 = 46;
    let line = |color: RGBColor, width: u32| {
        move |area: &DrawingArea<DB, Shift>, (x, y): (i32, i32)| {
            chart::path(area, [(x, y), (x + SAMPLE_W, y)], color.stroke_width(width))
        }
    };
    let mid = |(x, y): (i32, i32)| (x + SAMPLE_W / 2, y);
    let square = |color: RGBColor| {
        move |area: &DrawingArea<DB, Shift>, at: (i32, i32)| {
            let (x, y) = mid(at);
            let corners = [(x - 7, y - 7), (x + 7, y + 7)];
            area.draw(&Rectangle::new(corners, color.filled())).plot()?;
            area.draw(&Rectangle::new(corners, BLACK.stroke_width(1)))
                .plot()
        }
    };

    let mut legend = Legend::new(area, 30, (30, 26));
    legend.heading("Scene (colour)")?;
    for &c in &cases {
        let name = chart.case_names.get(c).copied().unwrap_or("scene");
        legend.entry(&[name], line(case_color(c), 4))?;
    }
    legend.gap(14);
    legend.heading("Configuration (line, marker)")?;
    let grey = RGBColor(60, 60, 60);
    for &(style, label) in &configs {
        legend.entry(&[label], |area, at| {
            let centre = mid(at);
            match style {
                Style::DashedTriangles => {
                    legend_dashes(area, at, grey.stroke_width(2))?;
                    area.draw(&TriangleMarker::new(centre, 7, grey.filled()))
                        .plot()
                }
                Style::ThinHollowCircles => {
                    line(grey, 2)(area, at)?;
                    area.draw(&Circle::new(centre, 5, WHITE.filled())).plot()?;
                    area.draw(&Circle::new(centre, 5, grey.stroke_width(2)))
                        .plot()
                }
                Style::ThickDots => {
                    line(grey, 4)(area, at)?;
                    area.draw(&Circle::new(centre, 5, grey.filled())).plot()
                }
            }
        })?;
    }
    legend.gap(14);
    legend.heading("Reference")?;
    let real_time = format!("{REAL_TIME_FPS} FPS (real time)");
    legend.entry(&[&real_time], |area, at| {
        legend_dashes(area, at, REF_COLOR.stroke_width(2))
    })?;
    if let Some(c) = paper.iter().find_map(|p| p.case_index) {
        let lines = [
            "seed paper (Unity, C#): min FPS",
            "at 1000 particles, per case",
        ];
        legend.entry(&lines, square(case_color(c)))?;
    }
    if paper.iter().any(|p| p.case_index.is_none()) {
        let lines = ["seed paper: real time below", "about 700 particles"];
        legend.entry(&lines, square(BLACK))?;
    }
    if series.iter().any(|s| s.points.iter().any(|p| p.2)) {
        legend.entry(&["blew up (timed from restarts)"], |area, at| {
            area.draw(&Cross::new(mid(at), 8, BLACK.stroke_width(2)))
                .plot()
        })?;
    }
    Ok(())
}
