//! Line plots on log-log axes, described once and drawn two ways: as SVG text, and as a PNG
//! through a small rasteriser, [`Canvas`] (anti-aliased lines, text from the Ubuntu font egui
//! ships), on which the report also lays out its pictures.
//!
//! Not `plotters`: its bitmap text comes through font-kit and the system's fonts (or a font
//! registered by hand), its PNG encoder through the `image` crate, and the report would still
//! need a canvas of its own for its picture pages; the SVG and PNG here come from one
//! description of the plot, with the font already in the tree.

use std::fmt::Write as _;
use std::path::Path;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};

/// One curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub dashed: bool,
    /// (x, y), both positive (log axes).
    pub points: Vec<(f64, f64)>,
}

/// A plot with logarithmic x and y axes and a legend.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

const WIDTH: f64 = 960.0;
const HEIGHT: f64 = 600.0;
/// The plotting area: left, top, right, bottom.
const AREA: (f64, f64, f64, f64) = (80.0, 40.0, 700.0, 550.0);

/// A colour per series, distinct for fourteen (a report's runs).
fn colour(i: usize) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 14] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
        [0, 0, 0],
        [255, 187, 120],
        [152, 223, 138],
        [174, 199, 232],
    ];
    PALETTE[i % PALETTE.len()]
}

/// A polyline in pixels, with its colour, width and whether it is dashed.
type Line = (Vec<(f64, f64)>, [u8; 3], f64, bool);

/// Everything both renderings draw, in pixel coordinates: lines, and texts with their
/// position, size and anchor.
struct Layout {
    lines: Vec<Line>,
    texts: Vec<(String, f64, f64, f64, Anchor)>,
}

/// Where a text's anchor point lies along it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Anchor {
    Start,
    Middle,
    End,
}

fn decades(values: impl Iterator<Item = f64>) -> (i32, i32) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (0, 1);
    }
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (a, b.max(a + 1))
}

fn label(decade: i32) -> String {
    match decade {
        -2..=0 => format!("{}", 10f64.powi(decade)),
        1..=3 => format!("{}", 10f64.powi(decade) as u64),
        _ => format!("1e{decade}"),
    }
}

impl Plot {
    fn layout(&self) -> Layout {
        let all = || self.series.iter().flat_map(|s| s.points.iter());
        let (x0, x1) = decades(all().map(|p| p.0));
        let (y0, y1) = decades(all().map(|p| p.1));
        let (left, top, right, bottom) = AREA;
        let px = |x: f64| left + (x.log10() - x0 as f64) / (x1 - x0) as f64 * (right - left);
        let py = |y: f64| bottom - (y.log10() - y0 as f64) / (y1 - y0) as f64 * (bottom - top);
        let grey = [200, 200, 200];
        let mut layout = Layout { lines: Vec::new(), texts: Vec::new() };
        for d in x0..=x1 {
            let x = px(10f64.powi(d));
            layout.lines.push((vec![(x, top), (x, bottom)], grey, 1.0, false));
            layout.texts.push((label(d), x, bottom + 20.0, 14.0, Anchor::Middle));
        }
        for d in y0..=y1 {
            let y = py(10f64.powi(d));
            layout.lines.push((vec![(left, y), (right, y)], grey, 1.0, false));
            layout.texts.push((label(d), left - 8.0, y + 5.0, 14.0, Anchor::End));
        }
        layout.lines.push((vec![(left, top), (left, bottom), (right, bottom)], [0, 0, 0], 1.5, false));
        layout.texts.push((self.title.clone(), (left + right) / 2.0, 25.0, 18.0, Anchor::Middle));
        layout.texts.push((self.x_label.clone(), (left + right) / 2.0, bottom + 42.0, 15.0, Anchor::Middle));
        layout.texts.push((self.y_label.clone(), 10.0, top - 10.0, 15.0, Anchor::Start));
        for (i, s) in self.series.iter().enumerate() {
            let points: Vec<(f64, f64)> = s.points.iter().map(|&(x, y)| (px(x), py(y))).collect();
            if points.len() > 1 {
                layout.lines.push((points, colour(i), 2.0, s.dashed));
            }
            let y = top + 10.0 + 22.0 * i as f64;
            layout.lines.push((vec![(right + 20.0, y), (right + 50.0, y)], colour(i), 2.0, s.dashed));
            layout.texts.push((s.name.clone(), right + 58.0, y + 5.0, 14.0, Anchor::Start));
        }
        layout
    }

    /// The plot as an SVG document.
    pub fn svg(&self) -> String {
        let layout = self.layout();
        let mut svg = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{HEIGHT}\" font-family=\"sans-serif\">\n\
             <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
        );
        for (points, [r, g, b], width, dashed) in &layout.lines {
            let path: Vec<String> = points.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
            let dash = if *dashed { " stroke-dasharray=\"8 5\"" } else { "" };
            let _ = writeln!(
                svg,
                "<polyline fill=\"none\" stroke=\"rgb({r},{g},{b})\" stroke-width=\"{width}\"{dash} points=\"{}\"/>",
                path.join(" ")
            );
        }
        for (text, x, y, size, anchor) in &layout.texts {
            let anchor = match anchor {
                Anchor::Start => "start",
                Anchor::Middle => "middle",
                Anchor::End => "end",
            };
            let text = text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
            let _ = writeln!(
                svg,
                "<text x=\"{x:.1}\" y=\"{y:.1}\" font-size=\"{size}\" text-anchor=\"{anchor}\">{text}</text>"
            );
        }
        svg.push_str("</svg>\n");
        svg
    }

    /// The plot as an RGB PNG of the same layout.
    pub fn write_png(&self, path: &Path) -> std::io::Result<()> {
        let layout = self.layout();
        let mut canvas = Canvas::new(WIDTH as usize, HEIGHT as usize);
        for (points, colour, width, dashed) in &layout.lines {
            canvas.polyline(points, *colour, *width, *dashed);
        }
        for (text, x, y, size, anchor) in &layout.texts {
            canvas.text(text, *x, *y, *size, *anchor)?;
        }
        canvas.write_png(path)
    }
}

/// An RGB pixel buffer, white to begin with.
pub struct Canvas {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

impl Canvas {
    pub fn new(width: usize, height: usize) -> Canvas {
        Canvas { width, height, pixels: vec![255; width * height * 3] }
    }

    /// Copies an RGB image of `width x height` with its top left at (x, y), clipped.
    pub fn paste(&mut self, x: usize, y: usize, width: usize, height: usize, rgb: &[u8]) {
        for row in 0..height.min(self.height.saturating_sub(y)) {
            let count = width.min(self.width.saturating_sub(x)) * 3;
            let to = ((y + row) * self.width + x) * 3;
            self.pixels[to..to + count].copy_from_slice(&rgb[row * width * 3..row * width * 3 + count]);
        }
    }

    pub fn write_png(&self, path: &Path) -> std::io::Result<()> {
        let mut file = crate::files::Partial::create(path)?;
        let mut encoder = png::Encoder::new(&mut file, self.width as u32, self.height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer.write_image_data(&self.pixels).map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)?;
        file.commit()
    }

    /// Blends `colour` into pixel (x, y) with coverage `alpha`.
    fn blend(&mut self, x: i64, y: i64, colour: [u8; 3], alpha: f64) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 || alpha <= 0.0 {
            return;
        }
        let i = (y as usize * self.width + x as usize) * 3;
        for (c, &target) in self.pixels[i..i + 3].iter_mut().zip(&colour) {
            *c = (*c as f64 + (target as f64 - *c as f64) * alpha.min(1.0)).round() as u8;
        }
    }

    /// A line of `width` pixels: every pixel within reach of the segment, covered by its
    /// distance from it (a one-pixel soft edge). Dashed lines draw 8 pixels of every 13.
    fn polyline(&mut self, points: &[(f64, f64)], colour: [u8; 3], width: f64, dashed: bool) {
        let mut travelled = 0.0;
        for pair in points.windows(2) {
            let ((ax, ay), (bx, by)) = (pair[0], pair[1]);
            let length = ((bx - ax).powi(2) + (by - ay).powi(2)).sqrt();
            let reach = width / 2.0 + 1.0;
            let (x0, x1) = ((ax.min(bx) - reach).floor() as i64, (ax.max(bx) + reach).ceil() as i64);
            let (y0, y1) = ((ay.min(by) - reach).floor() as i64, (ay.max(by) + reach).ceil() as i64);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
                    let t = if length > 0.0 {
                        (((cx - ax) * (bx - ax) + (cy - ay) * (by - ay)) / (length * length)).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    if dashed && (travelled + t * length) % 13.0 > 8.0 {
                        continue;
                    }
                    let distance = ((cx - ax - t * (bx - ax)).powi(2) + (cy - ay - t * (by - ay)).powi(2)).sqrt();
                    self.blend(x, y, colour, width / 2.0 + 0.5 - distance);
                }
            }
            travelled += length;
        }
    }

    /// Black text of `size` on a baseline at `y`, anchored at `x`.
    pub fn text(&mut self, text: &str, x: f64, y: f64, size: f64, anchor: Anchor) -> std::io::Result<()> {
        let font = FontRef::try_from_slice(epaint_default_fonts::UBUNTU_LIGHT).map_err(std::io::Error::other)?;
        let scaled = font.as_scaled(PxScale::from(size as f32 * 1.3));
        let advance: f32 = text.chars().map(|c| scaled.h_advance(scaled.glyph_id(c))).sum();
        let mut pen = match anchor {
            Anchor::Start => x as f32,
            Anchor::Middle => x as f32 - advance / 2.0,
            Anchor::End => x as f32 - advance,
        };
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            let glyph = id.with_scale_and_position(scaled.scale(), ab_glyph::point(pen, y as f32));
            pen += scaled.h_advance(id);
            if let Some(outline) = font.outline_glyph(glyph) {
                let bounds = outline.px_bounds();
                outline.draw(|gx, gy, coverage| {
                    let (px, py) = (bounds.min.x as i64 + gx as i64, bounds.min.y as i64 + gy as i64);
                    self.blend(px, py, [0, 0, 0], coverage as f64);
                });
            }
        }
        Ok(())
    }
}
