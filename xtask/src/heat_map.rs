//! Heat maps of `cargo xtask stability`: one panel per map, time steps across, the second
//! parameter down, each cell coloured by its outcome, with the textbook bound and the measured
//! edge of every row drawn over the cells. SVG and PNG with the bundled font.

use crate::chart::{self, Chart, FAMILY, Panels};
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

const STABLE: RGBColor = RGBColor(166, 219, 160);
const INACCURATE: RGBColor = RGBColor(253, 208, 120);
const BLOWN_UP: RGBColor = RGBColor(239, 122, 110);
const GAINS_ENERGY: RGBColor = RGBColor(196, 160, 230);
const BOUND: RGBColor = RGBColor(0, 0, 0);
const EDGE: RGBColor = RGBColor(30, 70, 200);

/// A cell's outcome, for its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// Ran to the end, accurate.
    Stable,
    /// Ran to the end, density error over the threshold.
    Inaccurate,
    /// Gained energy, undetected by the solver.
    GainsEnergy,
    /// Blew up.
    BlownUp,
}

impl Class {
    /// Fill colour of the class (the variants' order).
    fn color(self) -> RGBColor {
        [STABLE, INACCURATE, GAINS_ENERGY, BLOWN_UP][self as usize]
    }
}

/// One cell of a panel.
#[derive(Clone, Debug)]
pub struct PanelCell {
    /// Column (time step index).
    pub col: usize,
    /// Row (top = 0).
    pub row: usize,
    pub class: Class,
    /// First line of text.
    pub text: String,
    /// Second, smaller line (may be empty).
    pub detail: String,
}

/// One map.
#[derive(Clone, Debug)]
pub struct Panel {
    pub title: String,
    /// Time step of each column (ms), increasing.
    pub columns: Vec<f64>,
    /// Row labels, top first.
    pub rows: Vec<String>,
    pub cells: Vec<PanelCell>,
    /// (row, textbook bound in ms).
    pub bounds: Vec<(usize, f64)>,
    /// What the bound is ("acoustic CFL 0.4 h/c").
    pub bound_label: String,
    /// (row, largest step that held, smallest that blew up), in ms, after bisection.
    pub edges: Vec<(usize, f64, f64)>,
}

impl Panel {
    /// Height of the panel in pixels.
    fn height(&self) -> i32 {
        PANEL_TITLE + ROW_HEIGHT * self.rows.len() as i32 + X_LABELS
    }
}

chart::plot_result!("heat map");

/// The maps stacked under the title.
impl Chart for Panels<'_, Panel> {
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
    let bold = (FAMILY, 19).into_font().style(FontStyle::Bold);
    let text = (FAMILY, 15).into_font();
    let small = (FAMILY, 12).into_font().color(&RGBColor(60, 60, 60));
    chart::text(root, p.title.clone(), (30, top + 8), bold)?;
    let grid_top = top + PANEL_TITLE;
    let ncols = p.columns.len().max(1) as i32;
    let cell_w = (WIDTH as i32 - LEFT - RIGHT) / ncols;
    let x_of = |col: f64| LEFT + (col * cell_w as f64).round() as i32;
    let y_of = |row: usize| grid_top + row as i32 * ROW_HEIGHT;

    for (r, label) in p.rows.iter().enumerate() {
        let y = y_of(r) + ROW_HEIGHT / 2 - 8;
        chart::text(root, label, (20, y), (FAMILY, 14))?;
    }
    for c in &p.cells {
        let (x0, y0) = (x_of(c.col as f64), y_of(c.row));
        let corners = [(x0, y0), (x0 + cell_w, y0 + ROW_HEIGHT)];
        root.draw(&Rectangle::new(corners, c.class.color().filled()))
            .plot()?;
        chart::text(root, c.text.clone(), (x0 + 6, y0 + 7), text.clone())?;
        if !c.detail.is_empty() {
            chart::text(root, c.detail.clone(), (x0 + 6, y0 + 29), small.clone())?;
        }
    }
    // Grid lines.
    let grid = RGBColor(255, 255, 255).stroke_width(2);
    for col in 0..=ncols {
        let x = LEFT + col * cell_w;
        chart::path(root, [(x, grid_top), (x, y_of(p.rows.len()))], grid)?;
    }
    for r in 0..=p.rows.len() {
        chart::path(
            root,
            [(LEFT, y_of(r)), (LEFT + ncols * cell_w, y_of(r))],
            grid,
        )?;
    }
    // Column labels and axis title.
    let bottom = y_of(p.rows.len());
    for (col, dt) in p.columns.iter().enumerate() {
        let label = format!("{}", (dt * 1e4).round() / 1e4);
        let at = (x_of(col as f64 + 0.5) - 8, bottom + 8);
        chart::text(root, label, at, text.clone())?;
    }
    let at = (LEFT + ncols * cell_w / 2 - 50, bottom + 32);
    chart::text(root, "time step (ms)", at, (FAMILY, 16))?;
    // Textbook bound: a black dashed line across each row; measured edge: a blue bar.
    for &(row, bound) in &p.bounds {
        let x = x_of(column_position(&p.columns, bound));
        let (y0, y1) = (y_of(row) + 2, y_of(row) + ROW_HEIGHT - 2);
        let mut y = y0;
        while y < y1 {
            chart::path(root, [(x, y), (x, (y + 6).min(y1))], BOUND.stroke_width(3))?;
            y += 10;
        }
    }
    for &(row, held, blew) in &p.edges {
        let (xa, xb) = (
            x_of(column_position(&p.columns, held)),
            x_of(column_position(&p.columns, blew)),
        );
        let xm = x_of(column_position(&p.columns, (held * blew).sqrt()));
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
    for (class, label) in [
        (Class::Stable, "stable (mean compression)"),
        (Class::Inaccurate, "inaccurate (> 10 x tolerance)"),
        (
            Class::GainsEnergy,
            "gains energy > 5 % (solver did not stop it)",
        ),
        (Class::BlownUp, "blown up: solver's detector (time, cause)"),
    ] {
        let corners = [(x, y), (x + 28, y + 20)];
        root.draw(&Rectangle::new(corners, class.color().filled()))
            .plot()?;
        chart::text(root, label, (x + 36, y + 2), text.clone())?;
        x += 330;
    }
    let y2 = y + 32;
    let mut x = 30;
    let mut labels: Vec<String> = panels.iter().map(|p| p.bound_label.clone()).collect();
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
