//! Text in pictures: the committed DejaVu Sans font, registered once with
//! plotters' `ab_glyph` backend (for [`plot`](super::plot)'s charts), and
//! rasterised with `ab_glyph` itself for titles, axes and legends.
//!
//! Why not through plotters for those too: plotters 0.3.7's `ab_glyph`
//! backend places each glyph's bounding box at the pen position, dropping
//! the glyph's side bearing, so letters such as `j` and `f` sit unevenly
//! ("Di jkstra"). Laying the glyphs out here, from the same font and the
//! same advances and kerning, gives even text.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters::style::FontStyle;

use super::canvas::{Image, Rgb};
use crate::error::{Error, Result};

/// DejaVu Sans; see `assets/README.md` for its licence.
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The family name the font is registered under with plotters.
pub(crate) const FAMILY: &str = "asad-dejavu-sans";

/// Height of a line of text, as a multiple of the font size.
pub(crate) const LINE: f64 = 1.25;

/// Where the baseline sits below the top of a line, as a multiple of the
/// font size: DejaVu's ascender is 0.80 of the size, below half the
/// line's spare height.
const BASELINE: f64 = 0.8 + (LINE - 1.0) / 2.0;

/// Registers the font with plotters, once per process.
///
/// # Errors
/// [`Error::Encode`] if the font file cannot be parsed (it is compiled in,
/// so this means a broken build).
pub(crate) fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "the built-in font assets/DejaVuSans.ttf does not parse".to_string())
        })
        .clone()
        .map_err(|message| Error::Encode {
            what: "text (the compiled-in font)",
            message,
        })
}

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("the built-in font parses"))
}

/// Pen positions of each glyph of `text` at `size`, starting at `x0`, and
/// where the pen ends.
fn layout(text: &str, size: f64, x0: f32) -> (Vec<(ab_glyph::GlyphId, f32)>, f32) {
    let sf = font().as_scaled(PxScale::from(size as f32));
    let mut x = x0;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            x += sf.kern(p, id);
        }
        glyphs.push((id, x));
        x += sf.h_advance(id);
        prev = Some(id);
    }
    (glyphs, x)
}

/// Width in pixels of `text` at `size`.
pub(crate) fn width(text: &str, size: f64) -> u32 {
    layout(text, size, 0.0).1.ceil().max(0.0) as u32
}

/// Horizontal anchor of a text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Align {
    Left,
    Center,
    Right,
}

/// Coverage of each pixel of `text` at `size`, in a box `width × height`
/// whose top is the top of the line.
fn raster(text: &str, size: f64) -> (u32, u32, Vec<f32>) {
    let w = width(text, size) + 2;
    let h = (size * LINE).ceil() as u32 + 2;
    let mut cov = vec![0f32; (w * h) as usize];
    let baseline = (size * BASELINE) as f32;
    let scale = PxScale::from(size as f32);
    for (id, x) in layout(text, size, 1.0).0 {
        let Some(outline) = font().outline_glyph(id.with_scale_and_position(scale, point(x, baseline)))
        else {
            continue; // a space
        };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, c| {
            let (x, y) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
            if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                let p = &mut cov[(y as u32 * w + x as u32) as usize];
                *p = (*p + c).min(1.0);
            }
        });
    }
    (w, h, cov)
}

/// Draws one line of text with its top at `y`, anchored at `x`.
pub(crate) fn draw(img: &mut Image, text: &str, x: f64, y: f64, size: f64, color: Rgb, align: Align) {
    let (w, h, cov) = raster(text, size);
    let left = match align {
        Align::Left => x,
        Align::Center => x - w as f64 / 2.0,
        Align::Right => x - w as f64,
    }
    .round() as i64;
    let top = y.round() as i64;
    for yy in 0..h {
        for xx in 0..w {
            let c = cov[(yy * w + xx) as usize];
            if c > 0.0 {
                img.blend(left + xx as i64, top + yy as i64, color, c as f64);
            }
        }
    }
}

/// Draws one line of text turned a quarter left (reading upwards), centred
/// on `(cx, cy)`.
pub(crate) fn draw_vertical(img: &mut Image, text: &str, cx: f64, cy: f64, size: f64, color: Rgb) {
    let (w, h, cov) = raster(text, size);
    let left = (cx - h as f64 / 2.0).round() as i64;
    let top = (cy - w as f64 / 2.0).round() as i64;
    for yy in 0..h {
        for xx in 0..w {
            let c = cov[(yy * w + xx) as usize];
            if c > 0.0 {
                img.blend(left + yy as i64, top + (w - 1 - xx) as i64, color, c as f64);
            }
        }
    }
}

/// `text`, shortened with `…` until it is at most `max` pixels wide: the
/// longest prefix that fits with the `…` after it (or `text` whole, if it
/// fits; or nothing, if not even `…` does).
pub(crate) fn fit(text: &str, size: f64, max: u32) -> String {
    let sf = font().as_scaled(PxScale::from(size as f32));
    let fits = |pen: f32| pen.ceil().max(0.0) as u32 <= max;
    // Each prefix's pen end is summed once, in the order `layout` sums it,
    // so that every candidate's width is the very f32 `width` would give
    // for it: cutting a label of n characters takes O(n), not O(n²).
    let ids: Vec<ab_glyph::GlyphId> = text.chars().map(|c| sf.glyph_id(c)).collect();
    let mut pens = Vec::with_capacity(ids.len() + 1);
    let mut pen = 0.0f32;
    pens.push(pen);
    for (k, &id) in ids.iter().enumerate() {
        if k > 0 {
            pen += sf.kern(ids[k - 1], id);
        }
        pen += sf.h_advance(id);
        pens.push(pen);
    }
    if fits(pen) {
        return text.to_string();
    }
    let ellipsis = sf.glyph_id('…');
    // Kerning can make a longer prefix narrower than a shorter one, so the
    // cut is searched from the longest down rather than by bisection.
    for k in (0..ids.len()).rev() {
        let mut pen = pens[k];
        if k > 0 {
            pen += sf.kern(ids[k - 1], ellipsis);
        }
        pen += sf.h_advance(ellipsis);
        if fits(pen) {
            return text.chars().take(k).chain(['…']).collect();
        }
    }
    String::new()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_where_asked() {
        ensure_font().unwrap();
        assert!(width("mmmm", 20.0) > width("ii", 20.0));
        let mut img = Image::new(200, 60, [255, 255, 255]);
        draw(&mut img, "Hello", 100.0, 10.0, 20.0, [0, 0, 0], Align::Center);
        // Ink only inside the line box, around the anchor.
        let ink: Vec<(u32, u32)> = (0..60)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| img.pixel(x, y) != [255, 255, 255])
            .collect();
        assert!(ink.len() > 50, "{} ink pixels", ink.len());
        assert!(
            ink.iter()
                .all(|&(x, y)| (10..36).contains(&y) && (60..140).contains(&x)),
            "{ink:?}"
        );
        assert!(fit("a long title that does not fit", 16.0, 80).ends_with('…'));
        assert!(width(&fit("a long title that does not fit", 16.0, 80), 16.0) <= 80);
        assert_eq!(fit("short", 16.0, 800), "short");
    }

    /// `fit` as it was first written: drop a character, measure the whole
    /// text again. Quadratic, but plainly right.
    fn fit_by_remeasuring(text: &str, size: f64, max: u32) -> String {
        if width(text, size) <= max {
            return text.to_string();
        }
        let mut chars: Vec<char> = text.chars().collect();
        while !chars.is_empty() {
            chars.pop();
            let s: String = chars.iter().collect::<String>() + "…";
            if width(&s, size) <= max {
                return s;
            }
        }
        String::new()
    }

    #[test]
    fn fit_cuts_where_remeasuring_cuts() {
        let texts = [
            "",
            "x",
            "a long title that does not fit",
            // Kerned pairs, which make widths not grow one-for-one.
            "AVAVAVAVAVAV To Ty Wa Yo LT LV AWAY",
            "T.T.T.T.Y.Y.Y.V.V.V.",
            "ÅÆØ ß ĳ ﬁ ǅ 漢字 𝔘𝔫𝔦 🙂🙂 e\u{301}e\u{301}",
            "\u{2026}\u{2026}\u{2026}\u{2026}",
            "iiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiiii",
            "WWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWWW",
        ];
        for text in texts {
            for size in [9.0, 12.5, 16.0, 20.0] {
                for max in (0..=120).chain([200, 400, 1000]) {
                    assert_eq!(
                        fit(text, size, max),
                        fit_by_remeasuring(text, size, max),
                        "{text:?} at {size} px in {max} px"
                    );
                }
            }
        }
    }

    #[test]
    fn a_very_long_label_is_cut_to_the_longest_prefix_that_fits() {
        let label = "x".repeat(200_000);
        let fitted = fit(&label, 16.0, 300);
        let kept = fitted.strip_suffix('…').expect("cut with an ellipsis");
        assert!(label.starts_with(kept) && !kept.is_empty());
        assert!(width(&fitted, 16.0) <= 300);
        assert!(width(&format!("{kept}x…"), 16.0) > 300);
    }
}
