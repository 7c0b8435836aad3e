//! An RGB image with the few anti-aliased shapes the pictures need, and
//! PNG output.
//!
//! Shapes are drawn from their signed distance at each pixel centre: a pixel
//! half inside an edge gets half the colour. That is one distance per pixel
//! of a shape's bounding box, fast enough to draw a few hundred arm poses,
//! and smooth without supersampling.

use std::path::Path;

use crate::error::{Error, Result};

/// An RGB colour.
pub type Rgb = [u8; 3];

/// An 8-bit RGB image, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    /// `3 · width · height` bytes, row-major.
    data: Vec<u8>,
}

impl Image {
    /// A `width × height` image filled with `background`.
    pub fn new(width: u32, height: u32, background: Rgb) -> Self {
        let n = width as usize * height as usize;
        Image {
            width,
            height,
            data: background.repeat(n),
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, 3 bytes (R, G, B) each, row by row.
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    pub(crate) fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// The colour at `(x, y)`.
    ///
    /// # Panics
    /// If `(x, y)` is outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Rgb {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside {}x{}",
            self.width,
            self.height
        );
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// Number of pixels of exactly colour `c`.
    pub fn count(&self, c: Rgb) -> usize {
        self.data.chunks_exact(3).filter(|p| *p == c).count()
    }

    /// Sets one pixel; pixels outside the image are ignored.
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        self.blend(x, y, c, 1.0);
    }

    /// Mixes `c` into one pixel with weight `alpha` in `[0, 1]`; pixels
    /// outside the image are ignored.
    pub fn blend(&mut self, x: i64, y: i64, c: Rgb, alpha: f64) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 || alpha <= 0.0 {
            return;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        let a = alpha.min(1.0);
        for (p, &v) in self.data[i..i + 3].iter_mut().zip(&c) {
            let old = *p as f64;
            *p = (old + (v as f64 - old) * a).round() as u8;
        }
    }

    /// Fills the rectangle of `w × h` pixels with top-left corner `(x, y)`,
    /// clipped to the image.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: Rgb) {
        let (x0, y0) = (x.max(0), y.max(0));
        let (x1, y1) = ((x + w).min(self.width as i64), (y + h).min(self.height as i64));
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let width = self.width as usize;
        for yy in y0 as usize..y1 as usize {
            let row = &mut self.data[3 * (yy * width + x0 as usize)..3 * (yy * width + x1 as usize)];
            for p in row.chunks_exact_mut(3) {
                p.copy_from_slice(&c);
            }
        }
    }

    /// Outlines a rectangle with lines `t` pixels thick, inside its edge.
    pub fn stroke_rect(&mut self, x: i64, y: i64, w: i64, h: i64, t: i64, c: Rgb) {
        self.fill_rect(x, y, w, t, c);
        self.fill_rect(x, y + h - t, w, t, c);
        self.fill_rect(x, y, t, h, c);
        self.fill_rect(x + w - t, y, t, h, c);
    }

    /// Paints every pixel of the box `[x0, x1] × [y0, y1]` (pixel
    /// coordinates, a pixel's centre at `+0.5`) whose centre's signed
    /// distance `sd` to a shape is below half a pixel, weighted by coverage.
    fn paint(&mut self, bbox: [f64; 4], c: Rgb, alpha: f64, sd: impl Fn(f64, f64) -> f64) {
        let [x0, y0, x1, y1] = bbox;
        let xs = (x0 - 1.0).floor().max(0.0) as i64;
        let ys = (y0 - 1.0).floor().max(0.0) as i64;
        let xe = (x1 + 1.0).ceil().min(self.width as f64) as i64;
        let ye = (y1 + 1.0).ceil().min(self.height as f64) as i64;
        for y in ys..ye {
            for x in xs..xe {
                let d = sd(x as f64 + 0.5, y as f64 + 0.5);
                let coverage = (0.5 - d).clamp(0.0, 1.0);
                if coverage > 0.0 {
                    self.blend(x, y, c, alpha * coverage);
                }
            }
        }
    }

    /// A filled disc, anti-aliased.
    pub fn fill_circle(&mut self, cx: f64, cy: f64, r: f64, c: Rgb, alpha: f64) {
        self.paint([cx - r, cy - r, cx + r, cy + r], c, alpha, |x, y| {
            (x - cx).hypot(y - cy) - r
        });
    }

    /// A circle's outline, `width` pixels wide, anti-aliased.
    pub fn stroke_circle(&mut self, cx: f64, cy: f64, r: f64, width: f64, c: Rgb, alpha: f64) {
        let o = r + width / 2.0;
        self.paint([cx - o, cy - o, cx + o, cy + o], c, alpha, |x, y| {
            ((x - cx).hypot(y - cy) - r).abs() - width / 2.0
        });
    }

    /// A segment `width` pixels wide with round ends, anti-aliased.
    pub fn stroke_segment(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: Rgb, alpha: f64) {
        let h = width / 2.0;
        let bbox = [
            a.0.min(b.0) - h,
            a.1.min(b.1) - h,
            a.0.max(b.0) + h,
            a.1.max(b.1) + h,
        ];
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        self.paint(bbox, c, alpha, |x, y| {
            let t = if len2 > 0.0 {
                (((x - a.0) * dx + (y - a.1) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (x - a.0 - t * dx).hypot(y - a.1 - t * dy) - h
        });
    }

    /// A filled convex polygon (corners in order, either direction),
    /// anti-aliased. Fewer than three corners draw nothing.
    pub fn fill_convex(&mut self, points: &[(f64, f64)], c: Rgb, alpha: f64) {
        let n = points.len();
        if n < 3 {
            return;
        }
        let area2: f64 = (0..n)
            .map(|k| {
                let (p, q) = (points[k], points[(k + 1) % n]);
                p.0 * q.1 - q.0 * p.1
            })
            .sum();
        // Unit outward normals and offsets of each edge line.
        let sign = if area2 >= 0.0 { 1.0 } else { -1.0 };
        let edges: Vec<(f64, f64, f64)> = (0..n)
            .filter_map(|k| {
                let (p, q) = (points[k], points[(k + 1) % n]);
                let (ex, ey) = (q.0 - p.0, q.1 - p.1);
                let len = ex.hypot(ey);
                (len > 0.0).then(|| {
                    let (nx, ny) = (sign * ey / len, -sign * ex / len);
                    (nx, ny, nx * p.0 + ny * p.1)
                })
            })
            .collect();
        let bbox = points.iter().fold(
            [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY],
            |b, p| [b[0].min(p.0), b[1].min(p.1), b[2].max(p.0), b[3].max(p.1)],
        );
        // The largest signed distance to an edge line: exact inside and
        // beside edges, a little short of the truth just off a corner.
        self.paint(bbox, c, alpha, |x, y| {
            edges
                .iter()
                .map(|&(nx, ny, off)| nx * x + ny * y - off)
                .fold(f64::NEG_INFINITY, f64::max)
        });
    }

    /// The image as PNG bytes (8-bit RGB).
    ///
    /// # Errors
    /// [`Error::Encode`] if the encoder fails (it does not for a valid
    /// image).
    pub fn encode_png(&self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        let fail = |e: png::EncodingError| Error::Encode {
            what: "a PNG",
            message: e.to_string(),
        };
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Balanced);
            let mut w = enc.write_header().map_err(fail)?;
            w.write_image_data(&self.data).map_err(fail)?;
            w.finish().map_err(fail)?;
        }
        Ok(out)
    }

    /// Writes the image as a PNG file, atomically: to a temporary file in
    /// the same directory, then renamed over `path`, so that a reader never
    /// sees half a picture and a failed write leaves any old file as it was.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path (or its directory) when it cannot be
    /// written.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let bytes = self.encode_png()?;
        crate::atomic_file::write(path, &bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_cover_their_inside_and_blend_their_edge() {
        let mut img = Image::new(40, 40, [255, 255, 255]);
        img.fill_circle(10.0, 10.0, 5.0, [0, 0, 0], 1.0);
        assert_eq!(img.pixel(10, 10), [0, 0, 0]);
        assert_eq!(img.pixel(10, 17), [255, 255, 255]);
        // A pixel centre exactly on the rim is half covered.
        let mut img = Image::new(40, 40, [255, 255, 255]);
        img.fill_circle(10.5, 10.5, 4.0, [0, 0, 0], 1.0);
        assert_eq!(img.pixel(14, 10), [128, 128, 128]);

        let mut img = Image::new(40, 40, [255, 255, 255]);
        img.stroke_segment((5.0, 20.0), (35.0, 20.0), 4.0, [255, 0, 0], 1.0);
        assert_eq!(img.pixel(20, 19), [255, 0, 0]);
        assert_eq!(img.pixel(20, 23), [255, 255, 255]);
        img.fill_convex(&[(0.0, 0.0), (10.0, 0.0), (0.0, 10.0)], [0, 0, 255], 0.5);
        assert_eq!(img.pixel(2, 2), [128, 128, 255]);
        assert_eq!(img.pixel(8, 8), [255, 255, 255]);
        // Clockwise corners fill the same triangle.
        let mut cw = Image::new(40, 40, [255, 255, 255]);
        cw.stroke_segment((5.0, 20.0), (35.0, 20.0), 4.0, [255, 0, 0], 1.0);
        cw.fill_convex(&[(0.0, 0.0), (0.0, 10.0), (10.0, 0.0)], [0, 0, 255], 0.5);
        assert_eq!(cw, img);
    }

    #[test]
    fn rectangles_clip_and_png_round_trips() {
        let mut img = Image::new(7, 5, [1, 2, 3]);
        img.fill_rect(-3, 3, 100, 100, [9, 9, 9]);
        assert_eq!(img.count([9, 9, 9]), 14);
        let bytes = img.encode_png().unwrap();
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(
            (info.width, info.height, info.color_type),
            (7, 5, png::ColorType::Rgb)
        );
        assert_eq!(&buf[..info.buffer_size()], img.data());
    }
}
