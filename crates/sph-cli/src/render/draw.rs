//! Drawing one frame: the camera, the shaded disc sprite, text, the colour bar and the box.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use glam::Vec3;
use image::RgbImage;

/// Where the light comes from, in the camera's frame (right, up, toward the viewer): the same for
/// the particle sprites and the surfaces.
const LIGHT: Vec3 = Vec3::new(-0.45, 0.55, 0.70);

/// DejaVu Sans, bundled in the repository (free licence in `assets/fonts/LICENSE-DejaVu.txt`).
const FONT_BYTES: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");

/// Background gradient, top and bottom row (a light blue-grey: viridis reads well on it).
const BACKGROUND_TOP: [f32; 3] = [250.0, 251.0, 253.0];
const BACKGROUND_BOTTOM: [f32; 3] = [214.0, 219.0, 228.0];
/// Text and outlines.
const INK: [f32; 3] = [32.0, 36.0, 44.0];
/// Edges of the bounding box.
const BOX_INK: [f32; 3] = [120.0, 128.0, 142.0];

/// Share of the image width left to the particles; the colour bar lives right of it.
pub(crate) const PLOT_SHARE: f32 = 0.78;

/// The direction the camera looks from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum View {
    /// From above the front-right corner (30° azimuth, 30° elevation), orthographic.
    Iso,
    /// Along −z: x to the right, y up.
    Front,
    /// Down along −y: x to the right, −z up (the far side at the top).
    Top,
}

impl View {
    /// `(right, up, toward the viewer)`, orthonormal.
    fn basis(self) -> (Vec3, Vec3, Vec3) {
        match self {
            View::Front => (Vec3::X, Vec3::Y, Vec3::Z),
            View::Top => (Vec3::X, Vec3::NEG_Z, Vec3::Y),
            View::Iso => {
                let (az, el) = (30f32.to_radians(), 30f32.to_radians());
                let toward = Vec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos());
                let right = Vec3::Y.cross(toward).normalize();
                let up = toward.cross(right);
                (right, up, toward)
            }
        }
    }
}

/// Where things go in an image of a given size.
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    pub width: u32,
    pub height: u32,
    /// Font size (px) of the labels.
    pub font_px: f32,
    /// Plot area `[x0, x1) × [y0, y1)` (px).
    pub plot: [f32; 4],
}

impl Layout {
    pub fn new(width: u32, height: u32) -> Layout {
        let (w, h) = (width as f32, height as f32);
        let font_px = (w.min(h) / 28.0).clamp(10.0, 40.0);
        let pad = (font_px * 0.6).round();
        let top = (font_px * 1.8).round();
        Layout {
            width,
            height,
            font_px,
            plot: [pad, top, (w * PLOT_SHARE).floor() - pad, h - pad],
        }
    }
}

/// Orthographic camera: world → pixel coordinates and depth.
#[derive(Clone, Debug)]
pub(crate) struct Camera {
    right: Vec3,
    up: Vec3,
    toward: Vec3,
    /// Pixels per world unit.
    pub scale: f32,
    /// World (right, up) coordinates of the plot centre.
    centre_world: [f32; 2],
    /// Pixel coordinates of the plot centre.
    centre_px: [f32; 2],
    /// Disc radius (px).
    pub radius_px: f32,
    /// The eight corners of the framed box, in pixels, and which are at the back.
    corners: [[f32; 2]; 8],
}

impl Camera {
    /// Frames the box `[lo, hi]` (padded by half a spacing) in the plot area, centred, keeping
    /// the aspect ratio. Discs have a diameter of one `spacing`, and at least 1 px radius.
    pub fn new(view: View, lo: Vec3, hi: Vec3, spacing: f32, layout: &Layout) -> Camera {
        let (right, up, toward) = view.basis();
        let pad = Vec3::splat(0.5 * spacing);
        let (lo, hi) = (lo - pad, hi + pad);
        let corners_world: [Vec3; 8] = std::array::from_fn(|i| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        });
        let (mut umin, mut umax, mut vmin, mut vmax) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
        for c in corners_world {
            let (u, v) = (c.dot(right), c.dot(up));
            umin = umin.min(u);
            umax = umax.max(u);
            vmin = vmin.min(v);
            vmax = vmax.max(v);
        }
        let [x0, y0, x1, y1] = layout.plot;
        let (pw, ph) = ((x1 - x0).max(1.0), (y1 - y0).max(1.0));
        let du = (umax - umin).max(1e-12);
        let dv = (vmax - vmin).max(1e-12);
        let scale = (pw / du).min(ph / dv);
        let mut camera = Camera {
            right,
            up,
            toward,
            scale,
            centre_world: [0.5 * (umin + umax), 0.5 * (vmin + vmax)],
            centre_px: [0.5 * (x0 + x1), 0.5 * (y0 + y1)],
            radius_px: (0.5 * spacing * scale).max(1.0),
            corners: [[0.0; 2]; 8],
        };
        camera.corners = corners_world.map(|c| {
            let (x, y, _) = camera.project(c);
            [x, y]
        });
        camera
    }

    /// `(x, y, depth)`: pixel coordinates (y down) and depth (larger is nearer the viewer).
    #[inline]
    pub fn project(&self, p: Vec3) -> (f32, f32, f32) {
        let x = self.centre_px[0] + (p.dot(self.right) - self.centre_world[0]) * self.scale;
        let y = self.centre_px[1] - (p.dot(self.up) - self.centre_world[1]) * self.scale;
        (x, y, p.dot(self.toward))
    }
}

/// One pixel of the disc sprite: offset, shading factor, specular highlight and coverage.
#[derive(Clone, Copy, Debug)]
struct SpritePixel {
    dx: i32,
    dy: i32,
    shade: f32,
    spec: f32,
    alpha: f32,
}

/// A shaded sphere impostor of a given radius, computed once (all discs have the same size in an
/// orthographic view).
#[derive(Clone, Debug)]
pub(crate) struct Sprite {
    pixels: Vec<SpritePixel>,
    extent: i32,
}

impl Sprite {
    pub fn new(radius: f32) -> Sprite {
        let light = LIGHT.normalize();
        let half = (light + Vec3::Z).normalize();
        let extent = (radius + 1.0).ceil() as i32;
        let mut pixels = Vec::new();
        let flat = radius < 1.6;
        for dy in -extent..=extent {
            for dx in -extent..=extent {
                let dist = ((dx * dx + dy * dy) as f32).sqrt();
                let alpha = (radius + 0.5 - dist).clamp(0.0, 1.0);
                if alpha <= 0.0 {
                    continue;
                }
                let (shade, spec) = if flat {
                    (0.92, 0.0)
                } else {
                    let nx = dx as f32 / radius;
                    let ny = -dy as f32 / radius;
                    let nz = (1.0 - nx * nx - ny * ny).max(0.0).sqrt();
                    let n = Vec3::new(nx, ny, nz);
                    let diffuse = n.dot(light).max(0.0);
                    let spec = n.dot(half).max(0.0).powi(48);
                    // Ambient, Lambert and a soft rim darkening to separate neighbours.
                    (0.32 + 0.78 * diffuse, 0.55 * spec)
                };
                pixels.push(SpritePixel {
                    dx,
                    dy,
                    shade,
                    spec,
                    alpha,
                });
            }
        }
        Sprite { pixels, extent }
    }
}

impl Sprite {
    /// `(shade, specular)` of the fully covered pixels.
    pub fn shades(&self) -> Vec<(f32, f32)> {
        self.pixels
            .iter()
            .filter(|p| p.alpha >= 1.0)
            .map(|p| (p.shade, p.spec))
            .collect()
    }
}

/// The colour of a disc pixel of colour `base` under `shade` and highlight `spec`.
#[inline]
pub(crate) fn shaded(base: [f32; 3], shade: f32, spec: f32) -> [u8; 3] {
    std::array::from_fn(|k| (base[k] * shade + 255.0 * spec).min(255.0).round() as u8)
}

/// A 256-entry table of the viridis colour map (0–255 per channel).
pub(crate) fn viridis_lut() -> Vec<[f32; 3]> {
    (0..256)
        .map(|i| {
            let c = colorous::VIRIDIS.eval_continuous(i as f64 / 255.0);
            [c.r as f32, c.g as f32, c.b as f32]
        })
        .collect()
}

/// The bundled font.
pub(crate) fn font() -> FontRef<'static> {
    FontRef::try_from_slice(FONT_BYTES).expect("the bundled DejaVu Sans font parses")
}

/// Blends `color` with coverage `alpha` into pixel `(x, y)`; outside the image is ignored.
#[inline]
fn blend(img: &mut RgbImage, x: i32, y: i32, color: [f32; 3], alpha: f32) {
    if x < 0 || y < 0 || x >= img.width() as i32 || y >= img.height() as i32 {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    for (channel, c) in p.0.iter_mut().zip(color) {
        let v = *channel as f32 * (1.0 - alpha) + c * alpha;
        *channel = v.round().clamp(0.0, 255.0) as u8;
    }
}

/// The background gradient.
pub(crate) fn background(width: u32, height: u32) -> RgbImage {
    let mut img = RgbImage::new(width, height);
    for (y, row) in img.rows_mut().enumerate() {
        let t = y as f32 / (height.max(2) - 1) as f32;
        let c: [u8; 3] = std::array::from_fn(|k| {
            (BACKGROUND_TOP[k] * (1.0 - t) + BACKGROUND_BOTTOM[k] * t).round() as u8
        });
        for p in row {
            p.0 = c;
        }
    }
    img
}

/// Draws an anti-aliased line of about 1 px (sampled along its length).
fn line(img: &mut RgbImage, a: [f32; 2], b: [f32; 2], color: [f32; 3], alpha: f32) {
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let steps = (len * 2.0).ceil().max(1.0) as i32;
    let mut last = (i32::MIN, i32::MIN);
    for s in 0..=steps {
        let t = s as f32 / steps as f32;
        let x = a[0] + (b[0] - a[0]) * t;
        let y = a[1] + (b[1] - a[1]) * t;
        let (xi, yi) = (x.floor() as i32, y.floor() as i32);
        if (xi, yi) != last {
            blend(img, xi, yi, color, alpha);
            last = (xi, yi);
        }
    }
}

/// Draws the twelve edges of the framed box, faintly.
pub(crate) fn draw_box(img: &mut RgbImage, camera: &Camera) {
    for i in 0..8usize {
        for bit in [1usize, 2, 4] {
            let j = i | bit;
            if j != i {
                line(img, camera.corners[i], camera.corners[j], BOX_INK, 0.55);
            }
        }
    }
}

/// Width (px) of `text` at `size` px.
pub(crate) fn text_width(font: &FontRef<'_>, size: f32, text: &str) -> f32 {
    let scaled = font.as_scaled(PxScale::from(size));
    let mut width = 0.0;
    let mut previous = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            width += scaled.kern(p, id);
        }
        width += scaled.h_advance(id);
        previous = Some(id);
    }
    width
}

/// Draws `text` with its left end at `x` and its baseline at `baseline`.
pub(crate) fn draw_text(
    img: &mut RgbImage,
    font: &FontRef<'_>,
    size: f32,
    x: f32,
    baseline: f32,
    text: &str,
) {
    let scaled = font.as_scaled(PxScale::from(size));
    let mut caret = x;
    let mut previous = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            caret += scaled.kern(p, id);
        }
        let glyph = id.with_scale_and_position(size, point(caret, baseline));
        caret += scaled.h_advance(id);
        previous = Some(id);
        if let Some(outline) = font.outline_glyph(glyph) {
            let bounds = outline.px_bounds();
            outline.draw(|gx, gy, coverage| {
                blend(
                    img,
                    bounds.min.x as i32 + gx as i32,
                    bounds.min.y as i32 + gy as i32,
                    INK,
                    coverage.clamp(0.0, 1.0),
                );
            });
        }
    }
}

/// Ascent (px) of the font at `size`.
pub(crate) fn ascent(font: &FontRef<'_>, size: f32) -> f32 {
    font.as_scaled(PxScale::from(size)).ascent()
}

/// What the colour bar shows.
pub(crate) struct ColorBar<'a> {
    /// Quantity name (`speed`).
    pub name: &'a str,
    /// Unit (`m/s`).
    pub unit: &'a str,
    /// Colour range.
    pub range: (f32, f32),
    /// Whether data lie below / above the range (the end labels then say ≤ / ≥).
    pub clipped: (bool, bool),
}

/// Formats a colour-bar value with about three significant digits.
pub(crate) fn format_value(v: f32) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if (1e-3..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).clamp(0, 5) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    } else {
        format!("{v:.2e}")
    }
}

/// Draws the colour bar and its labels in the strip right of the plot area.
pub(crate) fn draw_color_bar(
    img: &mut RgbImage,
    font: &FontRef<'_>,
    layout: &Layout,
    lut: &[[f32; 3]],
    bar: &ColorBar<'_>,
) {
    let (w, h) = (layout.width as f32, layout.height as f32);
    let strip_x0 = (w * PLOT_SHARE).floor();
    let strip_w = w - strip_x0;
    let pad = (layout.font_px * 0.6).round();
    let unit = format!("[{}]", bar.unit);
    let (lo, hi) = bar.range;
    let label_lo = format!(
        "{}{}",
        if bar.clipped.0 { "≤ " } else { "" },
        format_value(lo)
    );
    let label_hi = format!(
        "{}{}",
        if bar.clipped.1 { "≥ " } else { "" },
        format_value(hi)
    );
    let label_mid = format_value(0.5 * (lo + hi));
    // Shrink the font until the title and the labels fit the strip.
    let mut size = layout.font_px;
    let bar_width = |size: f32| (size * 1.1).round().max(6.0);
    loop {
        let labels = [&label_lo, &label_hi, &label_mid]
            .iter()
            .map(|s| text_width(font, size, s))
            .fold(0.0f32, f32::max);
        let title = text_width(font, size, bar.name).max(text_width(font, size, &unit));
        let needed = (bar_width(size) + 0.4 * size + labels).max(title) + 2.0 * pad;
        if needed <= strip_w || size <= 6.0 {
            break;
        }
        size = (size * 0.92).max(6.0);
    }
    let line_h = (size * 1.25).round();
    let asc = ascent(font, size);
    let title_top = (layout.font_px * 0.6).round();
    let x = strip_x0 + pad;
    draw_text(img, font, size, x, title_top + asc, bar.name);
    draw_text(img, font, size, x, title_top + line_h + asc, &unit);
    let bw = bar_width(size);
    let y0 = (title_top + 2.0 * line_h + 0.6 * size).round();
    let y1 = (h - pad - 0.5 * size).round().max(y0 + 2.0);
    for y in y0 as i32..y1 as i32 {
        let t = 1.0 - (y as f32 + 0.5 - y0) / (y1 - y0);
        let c = lut[((t * 255.0).round() as usize).min(255)];
        for xi in x as i32..(x + bw) as i32 {
            blend(img, xi, y, c, 1.0);
        }
    }
    // Outline and ticks with labels at the ends and the middle.
    line(img, [x - 1.0, y0 - 1.0], [x + bw, y0 - 1.0], INK, 0.8);
    line(img, [x - 1.0, y1], [x + bw, y1], INK, 0.8);
    line(img, [x - 1.0, y0 - 1.0], [x - 1.0, y1], INK, 0.8);
    line(img, [x + bw, y0 - 1.0], [x + bw, y1], INK, 0.8);
    let x_label = x + bw + 0.4 * size;
    let cap = 0.36 * size; // half the height of digits: centres the label on its tick
    for (y, label) in [
        (y0, &label_hi),
        (0.5 * (y0 + y1), &label_mid),
        (y1, &label_lo),
    ] {
        line(img, [x + bw, y], [x + bw + 0.25 * size, y], INK, 0.9);
        draw_text(img, font, size, x_label, (y + cap).round(), label);
    }
}

/// Draws the particles back to front as shaded discs.
///
/// `colors[i]` is the viridis index (0–255) of particle `i`; particles whose position is not
/// finite are skipped.
pub(crate) fn draw_particles(
    img: &mut RgbImage,
    camera: &Camera,
    sprite: &Sprite,
    lut: &[[f32; 3]],
    positions: &[glam::Vec3],
    colors: &[u8],
) {
    let (w, h) = (img.width() as i32, img.height() as i32);
    let mut order: Vec<(f32, u32, i32, i32)> = positions
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let (x, y, depth) = camera.project(*p);
            if !(x.is_finite() && y.is_finite() && depth.is_finite()) {
                return None;
            }
            let (xi, yi) = (x.floor(), y.floor());
            let e = sprite.extent as f32;
            if xi + e < 0.0 || yi + e < 0.0 || xi - e >= w as f32 || yi - e >= h as f32 {
                return None;
            }
            Some((depth, i as u32, xi as i32, yi as i32))
        })
        .collect();
    order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let stride = w as usize * 3;
    let buffer: &mut [u8] = img.as_mut();
    for &(_, i, cx, cy) in &order {
        let base = lut[colors[i as usize] as usize];
        let inside = cx - sprite.extent >= 0
            && cy - sprite.extent >= 0
            && cx + sprite.extent < w
            && cy + sprite.extent < h;
        for p in &sprite.pixels {
            let (x, y) = (cx + p.dx, cy + p.dy);
            if !inside && (x < 0 || y < 0 || x >= w || y >= h) {
                continue;
            }
            let o = y as usize * stride + x as usize * 3;
            let px = &mut buffer[o..o + 3];
            let highlight = 255.0 * p.spec;
            for k in 0..3 {
                let c = (base[k] * p.shade + highlight).min(255.0);
                let v = px[k] as f32 + (c - px[k] as f32) * p.alpha;
                px[k] = (v + 0.5) as u8;
            }
        }
    }
}

/// The colour of water in `--surface` images (before shading).
pub(crate) const WATER: [f32; 3] = [62.0, 139.0, 214.0];

/// The shade (diffuse, with ambient) and specular highlight of a surface whose normal, in the
/// camera's frame (right, up, toward the viewer), is `n`, under the unit `light` with the
/// half-way vector `half` (those of the particle sprites).
fn surface_shade(n: Vec3, light: Vec3, half: Vec3) -> (f32, f32) {
    let diffuse = n.dot(light).max(0.0);
    let specular = n.dot(half).max(0.0).powi(40) * 0.45;
    (0.28 + 0.72 * diffuse, specular)
}

/// Shades `WATER` would take on a surface, for the GIF palette.
pub(crate) fn surface_shades() -> Vec<[u8; 3]> {
    let mut out = Vec::new();
    for i in 0..=40 {
        for j in 0..=8 {
            let shade = 0.28 + 0.72 * i as f32 / 40.0;
            out.push(shaded(WATER, shade, 0.45 * j as f32 / 8.0));
        }
    }
    out
}

/// Draws a triangle mesh as a smooth-shaded surface with a depth buffer (`sph render
/// --surface`): vertex normals are the area-weighted means of the faces around each vertex,
/// turned toward the viewer (the surface is lit from the front whichever way a triangle winds),
/// interpolated across each triangle.
pub(crate) fn draw_surface(img: &mut RgbImage, camera: &Camera, mesh: &sph_io::SurfaceMesh) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let vertices = &mesh.vertices;
    let mut normals = vec![Vec3::ZERO; vertices.len()];
    let valid = |t: &[u32; 3]| t.iter().all(|&k| (k as usize) < vertices.len());
    for t in mesh.triangles.iter().filter(|t| valid(t)) {
        let [a, b, c] = t.map(|k| vertices[k as usize]);
        let face = (b - a).cross(c - a); // length: twice the area
        for &k in t {
            normals[k as usize] += face;
        }
    }
    // Screen position, depth and camera-frame normal of every vertex.
    let projected: Vec<(f32, f32, f32, Vec3)> = vertices
        .iter()
        .zip(&normals)
        .map(|(p, n)| {
            let (x, y, depth) = camera.project(*p);
            let n = n.normalize_or_zero();
            let n = Vec3::new(n.dot(camera.right), n.dot(camera.up), n.dot(camera.toward));
            (x, y, depth, n)
        })
        .collect();
    let light = LIGHT.normalize();
    let half = (light + Vec3::Z).normalize();
    let mut depth_buffer = vec![f32::NEG_INFINITY; w * h];
    let stride = w * 3;
    let buffer: &mut [u8] = img.as_mut();
    for t in mesh.triangles.iter().filter(|t| valid(t)) {
        let [a, b, c] = t.map(|k| projected[k as usize]);
        if ![a, b, c]
            .iter()
            .all(|v| v.0.is_finite() && v.1.is_finite() && v.2.is_finite())
        {
            continue;
        }
        let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = a.0.min(b.0).min(c.0).floor().max(0.0) as usize;
        let x1 = (a.0.max(b.0).max(c.0).ceil() as isize).min(w as isize - 1);
        let y0 = a.1.min(b.1).min(c.1).floor().max(0.0) as usize;
        let y1 = (a.1.max(b.1).max(c.1).ceil() as isize).min(h as isize - 1);
        if x1 < 0 || y1 < 0 {
            continue;
        }
        for y in y0..=y1 as usize {
            let py = y as f32 + 0.5;
            for x in x0..=x1 as usize {
                let px = x as f32 + 0.5;
                // Barycentric weights by edge functions (either winding).
                let wa = ((b.0 - px) * (c.1 - py) - (b.1 - py) * (c.0 - px)) / area;
                let wb = ((c.0 - px) * (a.1 - py) - (c.1 - py) * (a.0 - px)) / area;
                let wc = 1.0 - wa - wb;
                if wa < -1e-4 || wb < -1e-4 || wc < -1e-4 {
                    continue;
                }
                let depth = wa * a.2 + wb * b.2 + wc * c.2;
                let slot = &mut depth_buffer[y * w + x];
                if depth <= *slot {
                    continue;
                }
                *slot = depth;
                let mut n = (a.3 * wa + b.3 * wb + c.3 * wc).normalize_or_zero();
                if n.z < 0.0 {
                    n = -n;
                }
                let (shade, spec) = surface_shade(n, light, half);
                let o = y * stride + x * 3;
                buffer[o..o + 3].copy_from_slice(&shaded(WATER, shade, spec));
            }
        }
    }
}
