//! Heat maps of `cargo xtask stability`: one panel per map, time steps across, the second
//! parameter down, each cell coloured by its outcome, with the textbook bound and the measured
//! edge of every row drawn over the cells. SVG and PNG with the bundled font.

use crate::chart::{self, Chart, FAMILY, Panels};
use crate::stability::{Cell, Edge, MapSpec};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

// Layout (pixels) and colours.
const WIDTH: u32 = 1400;
const HEADER: u32 = 86;
const LEGEND: u32 = 70;
const PANEL_TITLE: i32 = 40;
const ROW_HEIGHT: i32 = 50;
const X_LABELS: i32 = 64;
const LEFT: i32 = 250;
const RIGHT: i32 = 30;

/// Fill colours of the outcomes, in the order of `Outcome::class`: stable, inaccurate, gains
/// energy, blown up.
const CLASS_COLORS: [RGBColor; 4] = [
    RGBColor(166, 219, 160),
    RGBColor(253, 208, 120),
    RGBColor(196, 160, 230),
    RGBColor(239, 122, 110),
];
const BOUND: RGBColor = RGBColor(0, 0, 0);
const EDGE: RGBColor = RGBColor(30, 70, 200);

/// One map: its runs (the cells of map `map`, refinements left out) and its rows' edges.
#[derive(Clone, Copy, Debug)]
pub struct Panel<'a> {
    /// Index of the map (the cells' and edges' `map`).
    pub map: usize,
    pub spec: &'a MapSpec,
    pub cells: &'a [Cell],
    pub edges: &'a [Edge],
}

impl Panel<'_> {
    /// Height of the panel in pixels.
    fn height(&self) -> i32 {
        PANEL_TITLE + ROW_HEIGHT * self.spec.rows.len() as i32 + X_LABELS
    }
    fn edges(&self) -> impl Iterator<Item = &Edge> {
        self.edges.iter().filter(move |e| e.map == self.map)
    }
}

chart::plot_result!("heat map");

/// The maps stacked under the title.
impl Chart for Panels<'_, Panel<'_>> {
    const WHAT: &'static str = "heat map";
    fn size(&self) -> (u32, u32) {
        let panels = self.panels.iter().map(|p| p.height() as u32 + 20);
        (WIDTH, HEADER + LEGEND + panels.sum::<u32>())
    }
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (title, caption, panels) = (self.title, self.caption, self.panels);
        chart::frame(root, (title, 26), (caption, 15), HEADER)?;
        let mut y = HEADER as i32;
        for p in panels {
            render_panel(root, p, y)?;
            y += p.height() + 20;
        }
        legend(root, y, panels)?;
        Ok(())
    }
}

/// Fractional column position of a time step: linear in log Δt between column centres,
/// extrapolated beyond them and clamped to the grid.
pub fn column_position(columns: &[f64], dt: f64) -> f64 {
    let n = columns.len();
    if n == 0 || dt.is_nan() || dt <= 0.0 {
        return 0.0;
    }
    if n == 1 {
        return 0.5;
    }
    let logs: Vec<f64> = columns.iter().map(|c| c.ln()).collect();
    let x = dt.ln();
    let segment = logs.windows(2).position(|w| x <= w[1]).unwrap_or(n - 2);
    let (a, b) = (logs[segment], logs[segment + 1]);
    let t = (x - a) / (b - a);
    (segment as f64 + 0.5 + t).clamp(0.0, n as f64)
}

/// Draws one panel with its top at `top`.
fn render_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &Panel,
    top: i32,
) -> Result<()> {
    let (spec, rows) = (p.spec, p.spec.rows.len());
    // Time step of each column (ms), increasing.
    let columns: Vec<f64> = spec.dts.iter().map(|&d| d as f64 * 1e3).collect();
    let bold = (FAMILY, 19).into_font().style(FontStyle::Bold);
    let text = (FAMILY, 15).into_font();
    let small = (FAMILY, 12).into_font().color(&RGBColor(60, 60, 60));
    chart::text(root, spec.title(), (30, top + 8), bold)?;
    let grid_top = top + PANEL_TITLE;
    let ncols = columns.len().max(1) as i32;
    let cell_w = (WIDTH as i32 - LEFT - RIGHT) / ncols;
    let x_of = |col: f64| LEFT + (col * cell_w as f64).round() as i32;
    let y_of = |row: usize| grid_top + row as i32 * ROW_HEIGHT;

    for (r, row) in spec.rows.iter().enumerate() {
        let y = y_of(r) + ROW_HEIGHT / 2 - 8;
        chart::text(root, row.label(spec.method), (20, y), (FAMILY, 14))?;
    }
    for c in p.cells.iter().filter(|c| c.map == p.map && !c.refinement) {
        let Some(col) = spec.dts.iter().position(|&d| d == c.dt) else {
            continue;
        };
        let (x0, y0) = (x_of(col as f64), y_of(c.row));
        let corners = [(x0, y0), (x0 + cell_w, y0 + ROW_HEIGHT)];
        let fill = CLASS_COLORS[c.outcome.class()].filled();
        root.draw(&Rectangle::new(corners, fill)).plot()?;
        let (line, detail) = c.heat_map_text(spec.method);
        chart::text(root, line, (x0 + 6, y0 + 7), text.clone())?;
        if !detail.is_empty() {
            chart::text(root, detail, (x0 + 6, y0 + 29), small.clone())?;
        }
    }
    // Grid lines.
    let grid = RGBColor(255, 255, 255).stroke_width(2);
    for col in 0..=ncols {
        let x = LEFT + col * cell_w;
        chart::path(root, [(x, grid_top), (x, y_of(rows))], grid)?;
    }
    for r in 0..=rows {
        chart::path(
            root,
            [(LEFT, y_of(r)), (LEFT + ncols * cell_w, y_of(r))],
            grid,
        )?;
    }
    // Column labels and axis title.
    let bottom = y_of(rows);
    for (col, dt) in columns.iter().enumerate() {
        let label = format!("{}", (dt * 1e4).round() / 1e4);
        let at = (x_of(col as f64 + 0.5) - 8, bottom + 8);
        chart::text(root, label, at, text.clone())?;
    }
    let at = (LEFT + ncols * cell_w / 2 - 50, bottom + 32);
    chart::text(root, "time step (ms)", at, (FAMILY, 16))?;
    // Textbook bound: a black dashed line across each row; measured edge: a blue bar.
    for e in p.edges() {
        let x = x_of(column_position(&columns, e.bound * 1e3));
        let (y0, y1) = (y_of(e.row) + 2, y_of(e.row) + ROW_HEIGHT - 2);
        let mut y = y0;
        while y < y1 {
            chart::path(root, [(x, y), (x, (y + 6).min(y1))], BOUND.stroke_width(3))?;
            y += 10;
        }
    }
    let brackets = p
        .edges()
        .flat_map(|e| e.brackets().map(|(_, h, f)| (e.row, h, f)));
    for (row, held, blew) in brackets {
        let x = |dt: f64| x_of(column_position(&columns, dt));
        let (held, blew) = (held as f64 * 1e3, blew as f64 * 1e3);
        let (xa, xb, xm) = (x(held), x(blew), x((held * blew).sqrt()));
        let (y0, y1) = (y_of(row) + 6, y_of(row) + ROW_HEIGHT - 6);
        chart::path(root, [(xm, y0), (xm, y1)], EDGE.stroke_width(4))?;
        let ym = (y0 + y1) / 2;
        chart::path(
            root,
            [(xa.min(xm - 4), ym), (xb.max(xm + 4), ym)],
            EDGE.stroke_width(2),
        )?;
    }
    Ok(())
}

/// Draws the colour key and the bound and edge markers.
fn legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    top: i32,
    panels: &[Panel],
) -> Result<()> {
    let text = (FAMILY, 15).into_font();
    let mut x = 30;
    let y = top + 10;
    for (color, label) in CLASS_COLORS.into_iter().zip([
        "stable (mean compression)",
        "inaccurate (> 10 x tolerance)",
        "gains energy > 5 % (solver did not stop it)",
        "blown up: solver's detector (time, cause)",
    ]) {
        let corners = [(x, y), (x + 28, y + 20)];
        root.draw(&Rectangle::new(corners, color.filled())).plot()?;
        chart::text(root, label, (x + 36, y + 2), text.clone())?;
        x += 330;
    }
    let y2 = y + 32;
    let mut x = 30;
    // Each panel's bound (all of its rows share one).
    let bound_label = |p: &Panel| p.edges().next().map_or("", |e| e.bound_name);
    let mut labels: Vec<&str> = panels.iter().map(bound_label).collect();
    labels.dedup();
    for k in 0..3 {
        chart::path(
            root,
            [(x + 5, y2 - 2 + k * 8), (x + 5, y2 + 4 + k * 8)],
            BOUND.stroke_width(3),
        )?;
    }
    let bound = format!("textbook bound: {}", labels.join("; "));
    chart::text(root, bound, (x + 20, y2 + 2), text.clone())?;
    x += 600;
    chart::path(
        root,
        [(x + 5, y2 - 2), (x + 5, y2 + 20)],
        EDGE.stroke_width(4),
    )?;
    chart::text(
        root,
        "measured edge (bisection: held .. failed)",
        (x + 20, y2 + 2),
        text,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::column_position;

    #[test]
    fn columns_are_interpolated_in_log_dt() {
        let cols = [1.0, 2.0, 4.0, 8.0];
        assert!((column_position(&cols, 1.0) - 0.5).abs() < 1e-12);
        assert!((column_position(&cols, 8.0) - 3.5).abs() < 1e-12);
        assert!((column_position(&cols, 2f64.sqrt()) - 1.0).abs() < 1e-12);
        assert_eq!(column_position(&cols, 1e-3), 0.0);
        assert_eq!(column_position(&cols, 1e3), 4.0);
    }
}
