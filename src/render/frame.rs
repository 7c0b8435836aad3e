//! The furniture around a drawing: title lines, axes with ticks and labels,
//! and a legend.

use super::canvas::{Image, Rgb};
use super::text::{self, Align, LINE};
use super::{BACKGROUND, INK};

const MARGIN: f64 = 16.0;
const TITLE: f64 = 19.0;
const SUBTITLE: f64 = 14.0;
const TICK: f64 = 12.0;
const LABEL: f64 = 14.0;
const LEGEND: f64 = 14.0;
const TICK_LEN: f64 = 5.0;
/// The widest a picture grows to fit its title or legend.
const MAX_TEXT_WIDTH: u32 = 1100;

/// A legend entry's sample.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Swatch {
    /// A filled square.
    Fill(Rgb),
    /// A square fading from the first colour to the second.
    Fade(Rgb, Rgb),
    /// A short thick line.
    Line(Rgb),
    /// A thin circle.
    Ring(Rgb),
}

/// An axis along one side of the drawing.
#[derive(Clone, Debug, Default)]
pub(crate) struct Axis {
    pub label: String,
    /// Tick positions, in pixels from the drawing's left (x) or top (y)
    /// edge, and their labels.
    pub ticks: Vec<(f64, String)>,
}

/// What goes around a drawing of `body` pixels.
#[derive(Clone, Debug, Default)]
pub(crate) struct Frame {
    pub title: String,
    pub lines: Vec<String>,
    pub body: (u32, u32),
    pub x_axis: Option<Axis>,
    pub y_axis: Option<Axis>,
    pub legend: Vec<(Swatch, String)>,
    /// Draw a thin outline around the drawing.
    pub outline: bool,
}

/// Where things go.
struct Placement {
    width: u32,
    height: u32,
    body: (u32, u32),
    title_top: f64,
    legend_rows: Vec<Vec<usize>>,
    legend_top: f64,
    x_label_top: f64,
    y_label_x: f64,
}

const SWATCH: f64 = 14.0;
const ITEM_GAP: f64 = 22.0;

impl Frame {
    fn legend_item_width(&self, k: usize) -> f64 {
        SWATCH + 6.0 + text::width(&self.legend[k].1, LEGEND) as f64
    }

    fn place(&self) -> Placement {
        let (bw, bh) = (self.body.0 as f64, self.body.1 as f64);
        let tick_w = self
            .y_axis
            .iter()
            .flat_map(|a| &a.ticks)
            .map(|(_, t)| text::width(t, TICK))
            .max()
            .unwrap_or(0) as f64;
        let left = match &self.y_axis {
            Some(_) => MARGIN + LABEL * LINE + 6.0 + tick_w + 4.0 + TICK_LEN,
            None => MARGIN,
        };
        let right = if self.x_axis.is_some() {
            MARGIN + 12.0
        } else {
            MARGIN
        };
        let text_w = std::iter::once(text::width(&self.title, TITLE))
            .chain(self.lines.iter().map(|l| text::width(l, SUBTITLE)))
            .max()
            .unwrap_or(0)
            .min(MAX_TEXT_WIDTH) as f64
            + 2.0 * MARGIN;
        let legend_w: f64 = (0..self.legend.len())
            .map(|k| self.legend_item_width(k) + ITEM_GAP)
            .sum();
        let needed = (left + bw + right)
            .max(text_w)
            .max((legend_w + 2.0 * MARGIN).min(MAX_TEXT_WIDTH as f64));
        let width = needed.ceil();
        let body_x = left + ((width - left - bw - right) / 2.0).max(0.0);

        let title_top = MARGIN;
        let title_h = TITLE * LINE + self.lines.len() as f64 * SUBTITLE * LINE;
        let body_y = title_top + title_h + 12.0;
        let mut y = body_y + bh;
        let x_label_top = y + TICK_LEN + 3.0 + TICK * LINE;
        if self.x_axis.is_some() {
            y = x_label_top + LABEL * LINE;
        }
        // Legend rows that fit the width.
        let mut rows: Vec<Vec<usize>> = Vec::new();
        let mut row_w = f64::INFINITY;
        for k in 0..self.legend.len() {
            let w = self.legend_item_width(k) + ITEM_GAP;
            if row_w + w > width - 2.0 * MARGIN {
                rows.push(Vec::new());
                row_w = 0.0;
            }
            rows.last_mut().expect("a row was pushed").push(k);
            row_w += w;
        }
        let legend_top = y + 10.0;
        let height = legend_top + rows.len() as f64 * (LEGEND * LINE + 6.0) + MARGIN;
        Placement {
            width: width as u32,
            height: height.ceil() as u32,
            body: (body_x.round() as u32, body_y.round() as u32),
            title_top,
            legend_rows: rows,
            legend_top,
            x_label_top,
            // Beside the tick labels, however far the drawing was centred.
            y_label_x: body_x - left + MARGIN + LABEL * LINE / 2.0,
        }
    }

    /// A blank image of the whole picture and where the drawing's top-left
    /// corner goes.
    pub fn canvas(&self) -> (Image, (u32, u32)) {
        let p = self.place();
        (Image::new(p.width, p.height, BACKGROUND), p.body)
    }

    /// Draws title, axes and legend around a drawing already painted at the
    /// position [`canvas`](Self::canvas) gave.
    pub fn decorate(&self, img: &mut Image) {
        let p = self.place();
        let (bx, by) = (p.body.0 as f64, p.body.1 as f64);
        let (bw, bh) = (self.body.0 as f64, self.body.1 as f64);
        let cx = p.width as f64 / 2.0;
        let max_text = p.width.saturating_sub(2 * MARGIN as u32);
        let mut y = p.title_top;
        text::draw(
            img,
            &text::fit(&self.title, TITLE, max_text),
            cx,
            y,
            TITLE,
            INK,
            Align::Center,
        );
        y += TITLE * LINE;
        for line in &self.lines {
            text::draw(
                img,
                &text::fit(line, SUBTITLE, max_text),
                cx,
                y,
                SUBTITLE,
                INK,
                Align::Center,
            );
            y += SUBTITLE * LINE;
        }
        if self.outline {
            img.stroke_rect(bx as i64 - 1, by as i64 - 1, bw as i64 + 2, bh as i64 + 2, 1, INK);
        }
        if let Some(axis) = &self.x_axis {
            for (pos, label) in &axis.ticks {
                let x = (bx + pos).floor() as i64;
                img.fill_rect(x, (by + bh) as i64 + 1, 1, TICK_LEN as i64, INK);
                text::draw(
                    img,
                    label,
                    x as f64 + 0.5,
                    by + bh + TICK_LEN + 2.0,
                    TICK,
                    INK,
                    Align::Center,
                );
            }
            text::draw(
                img,
                &axis.label,
                bx + bw / 2.0,
                p.x_label_top,
                LABEL,
                INK,
                Align::Center,
            );
        }
        if let Some(axis) = &self.y_axis {
            for (pos, label) in &axis.ticks {
                let y = (by + pos).floor() as i64;
                img.fill_rect(bx as i64 - 1 - TICK_LEN as i64, y, TICK_LEN as i64, 1, INK);
                let top = y as f64 + 0.5 - TICK * LINE / 2.0;
                text::draw(img, label, bx - TICK_LEN - 4.0, top, TICK, INK, Align::Right);
            }
            text::draw_vertical(img, &axis.label, p.y_label_x, by + bh / 2.0, LABEL, INK);
        }
        for (r, row) in p.legend_rows.iter().enumerate() {
            let row_w: f64 = row.iter().map(|&k| self.legend_item_width(k)).sum::<f64>()
                + ITEM_GAP * (row.len().saturating_sub(1)) as f64;
            let mut x = (p.width as f64 - row_w) / 2.0;
            let top = p.legend_top + r as f64 * (LEGEND * LINE + 6.0);
            let sy = top + (LEGEND * LINE - SWATCH) / 2.0;
            for &k in row {
                let (swatch, label) = &self.legend[k];
                draw_swatch(img, *swatch, x, sy);
                text::draw(img, label, x + SWATCH + 6.0, top, LEGEND, INK, Align::Left);
                x += self.legend_item_width(k) + ITEM_GAP;
            }
        }
    }
}

fn draw_swatch(img: &mut Image, swatch: Swatch, x: f64, y: f64) {
    let (x, y, s) = (x.round() as i64, y.round() as i64, SWATCH as i64);
    match swatch {
        Swatch::Fill(c) => {
            img.fill_rect(x, y, s, s, c);
            img.stroke_rect(x, y, s, s, 1, INK);
        }
        Swatch::Fade(from, to) => {
            for k in 0..s {
                let t = k as f64 / (s - 1) as f64;
                let c =
                    [0, 1, 2].map(|i| (from[i] as f64 + (to[i] as f64 - from[i] as f64) * t).round() as u8);
                img.fill_rect(x + k, y, 1, s, c);
            }
            img.stroke_rect(x, y, s, s, 1, INK);
        }
        Swatch::Line(c) => {
            let mid = y as f64 + s as f64 / 2.0;
            img.stroke_segment((x as f64, mid), ((x + s) as f64, mid), 4.0, c, 1.0);
        }
        Swatch::Ring(c) => {
            let half = s as f64 / 2.0;
            img.stroke_circle(x as f64 + half, y as f64 + half, half - 1.5, 2.0, c, 1.0);
        }
    }
}

/// A step of 1, 2 or 5 times a power of ten giving at most `max` ticks
/// over `range`.
pub(crate) fn nice_step(range: f64, max: usize) -> f64 {
    if range <= 0.0 || !range.is_finite() {
        return 1.0;
    }
    let rough = range / max.max(1) as f64;
    let mag = 10f64.powf(rough.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&s| s >= rough)
        .unwrap_or(10.0 * mag)
}

/// Ticks at multiples of `step` within `[lo, hi]`, with their values.
pub(crate) fn ticks_between(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_round() {
        assert_eq!(nice_step(9.0, 10), 1.0);
        assert_eq!(nice_step(255.0, 8), 50.0);
        assert_eq!(nice_step(24.0, 8), 5.0);
        assert_eq!(ticks_between(-1.0, 10.0, 5.0), vec![0.0, 5.0, 10.0]);
    }

    #[test]
    fn the_drawing_is_placed_inside_the_picture() {
        super::super::text::ensure_font().unwrap();
        let f = Frame {
            title: "a title".into(),
            lines: vec!["a line".into()],
            body: (300, 200),
            x_axis: Some(Axis {
                label: "x".into(),
                ticks: vec![(0.5, "0".into()), (299.5, "9".into())],
            }),
            y_axis: Some(Axis {
                label: "y".into(),
                ticks: vec![(0.5, "0".into())],
            }),
            legend: vec![(Swatch::Fill([1, 2, 3]), "free".into())],
            outline: true,
        };
        let (mut img, (bx, by)) = f.canvas();
        assert!(bx + 300 < img.width() && by + 200 < img.height());
        img.fill_rect(bx as i64, by as i64, 300, 200, [9, 9, 9]);
        f.decorate(&mut img);
        // The decoration stays off the drawing.
        assert_eq!(img.count([9, 9, 9]), 300 * 200);
        assert!(img.count([1, 2, 3]) > 0, "legend swatch");
    }
}
