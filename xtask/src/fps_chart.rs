//! The chart of `cargo xtask bench-sweep`: steps per second (the seed paper's FPS) against
//! particle count on log-log axes, one colour per scene, one line and marker per configuration,
//! the paper's reported points and the 30 FPS real-time line.

use crate::bench_sweep::{CaseName, Point, Series};
use crate::chart::{self, Chart, FAMILY, Legend, SERIES_COLORS, legend_dashes, log_log_chart};
use anyhow::Result;
use plotters::coord::{CoordTranslate, Shift};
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

impl Style {
    /// Width of its line.
    fn width(self) -> u32 {
        [2, 2, 4][self as usize]
    }

    /// Draws its markers at `points` of `area` (a chart's plotting area, or a legend's pixels):
    /// triangles, hollow circles (the white fills, then the rings) or dots.
    fn marks<DB: DrawingBackend, CT: CoordTranslate>(
        self,
        area: &DrawingArea<DB, CT>,
        points: &[CT::From],
        color: RGBColor,
    ) -> Result<()>
    where
        CT::From: Copy,
    {
        let each = |draw: &dyn Fn(CT::From) -> Result<()>| points.iter().try_for_each(|&p| draw(p));
        match self {
            Style::DashedTriangles => {
                each(&|p| area.draw(&TriangleMarker::new(p, 7, color.filled())).plot())
            }
            Style::ThinHollowCircles => {
                each(&|p| area.draw(&Circle::new(p, 5, WHITE.filled())).plot())?;
                each(&|p| area.draw(&Circle::new(p, 5, color.stroke_width(2))).plot())
            }
            Style::ThickDots => each(&|p| area.draw(&Circle::new(p, 5, color.filled())).plot()),
        }
    }
}

/// A point the seed paper reports: the case it belongs to (its colour; `None` for the paper's
/// general claim), particles and FPS.
type PaperPoint = (Option<CaseName>, f64, f64);

const REF_COLOR: RGBColor = RGBColor(200, 30, 30);

fn case_color(case: CaseName) -> RGBColor {
    SERIES_COLORS[case as usize % 4]
}

/// The chart: steps per second against particles, a line per case and configuration, with the
/// paper's points and the real-time line.
pub struct FpsChart<'a> {
    pub title: &'a str,
    /// Caption (machine, command, date).
    pub caption: &'a str,
    /// Every case and configuration's ladder (those without points are not drawn).
    pub series: &'a [Series],
    /// The cases swept: the paper's points are drawn for those it reports.
    pub cases: &'a [CaseName],
}

impl FpsChart<'_> {
    fn drawn(&self) -> impl Iterator<Item = &Series> {
        self.series.iter().filter(|s| !s.points.is_empty())
    }

    /// The paper's points: the minimum FPS at 1000 particles of each case swept that it
    /// reports, and its general claim (real time below about 700 particles).
    fn paper(&self) -> Vec<PaperPoint> {
        let cases = self.cases.iter();
        let cases = cases.filter_map(|&c| Some((Some(c), 1000.0, c.paper_fps()?)));
        cases.chain([(None, 700.0, REAL_TIME_FPS)]).collect()
    }
}

/// A point's particles and steps per second.
fn xy(p: &Point) -> (f64, f64) {
    (p.particles as f64, p.steps_per_s())
}

impl Chart for FpsChart<'_> {
    const WHAT: &'static str = "chart";
    fn size(&self) -> (u32, u32) {
        (1500, 950)
    }
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let paper = self.paper();
        let body = chart::frame(root, (self.title, 28), (self.caption, 16), 86)?;
        let (plot_area, legend_area) = body.split_horizontally(1070);

        let all = self.drawn().flat_map(|s| s.points.iter().map(xy));
        let refs = paper.iter().map(|p| (p.1, p.2));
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

        for s in self.drawn() {
            let color = case_color(s.case);
            let line: Vec<(f64, f64)> = s.points.iter().map(xy).collect();
            let style = s.config.style();
            let stroke = color.stroke_width(style.width());
            if style == Style::DashedTriangles {
                plot.draw_series(DashedLineSeries::new(line.clone(), 9, 6, stroke))
                    .plot()?;
            } else {
                plot.draw_series(LineSeries::new(line.clone(), stroke))
                    .plot()?;
            }
            style.marks(plot.plotting_area(), &line, color)?;
            plot.draw_series(
                s.points
                    .iter()
                    .filter(|p| p.blow_up.is_some())
                    .map(|p| Cross::new(xy(p), 8, BLACK.stroke_width(2))),
            )
            .plot()?;
        }

        // The paper's reported points: squares in the case's colour, black for the general claim.
        // Cases 2 and 3 report nearly the same FPS: their squares are nudged sideways (in pixels)
        // so that both stay visible.
        for &(case, particles, fps) in &paper {
            let fill = case.map_or(BLACK, case_color);
            let dx = match case {
                Some(CaseName::Case2) => -8,
                Some(CaseName::Case3) => 8,
                _ => 0,
            };
            let corners = [(dx - 7, -7), (dx + 7, 7)];
            plot.draw_series(std::iter::once(
                EmptyElement::at((particles, fps))
                    + Rectangle::new(corners, fill.filled())
                    + Rectangle::new(corners, BLACK.stroke_width(1)),
            ))
            .plot()?;
        }

        legend(&legend_area, self, &paper)?;
        Ok(())
    }
}

const LIGHT: [f64; 9] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];

/// The key: colours are scenes, lines and markers are configurations.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &FpsChart,
    paper: &[PaperPoint],
) -> Result<()> {
    let mut cases: Vec<CaseName> = chart.drawn().map(|s| s.case).collect();
    cases.extend(paper.iter().filter_map(|p| p.0));
    cases.sort_unstable_by_key(|&c| c as usize);
    cases.dedup();
    // Each configuration with its label.
    let configs = chart.drawn().map(|s| (s.config.style(), s.config.label()));
    let mut configs: Vec<(Style, String)> = configs.collect();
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
        legend.entry(&[c.label()], line(case_color(c), 4))?;
    }
    legend.gap(14);
    legend.heading("Configuration (line, marker)")?;
    let grey = RGBColor(60, 60, 60);
    for (style, label) in configs {
        legend.entry(&[label.as_str()], |area, at| {
            if style == Style::DashedTriangles {
                legend_dashes(area, at, grey.stroke_width(2))?;
            } else {
                line(grey, style.width())(area, at)?;
            }
            style.marks(area, &[mid(at)], grey)
        })?;
    }
    legend.gap(14);
    legend.heading("Reference")?;
    let real_time = format!("{REAL_TIME_FPS} FPS (real time)");
    legend.entry(&[&real_time], |area, at| {
        legend_dashes(area, at, REF_COLOR.stroke_width(2))
    })?;
    if let Some(c) = paper.iter().find_map(|p| p.0) {
        let lines = [
            "seed paper (Unity, C#): min FPS",
            "at 1000 particles, per case",
        ];
        legend.entry(&lines, square(case_color(c)))?;
    }
    if paper.iter().any(|p| p.0.is_none()) {
        let lines = ["seed paper: real time below", "about 700 particles"];
        legend.entry(&lines, square(BLACK))?;
    }
    if chart
        .drawn()
        .any(|s| s.points.iter().any(|p| p.blow_up.is_some()))
    {
        legend.entry(&["blew up (timed from restarts)"], |area, at| {
            area.draw(&Cross::new(mid(at), 8, BLACK.stroke_width(2)))
                .plot()
        })?;
    }
    Ok(())
}
