//! Animated pictures (GIF): the agent walking its path, one frame per step.
//!
//! Each frame is the still picture of [`draw`](super::draw) with the path
//! drawn up to where the agent is now and the agent marked there (a magenta
//! disc, [`AGENT`], in the cells; the arm itself in the
//! workspace, with the start and goal poses faint). An arm gets its
//! workspace and its configuration space side by side, so the arm moving
//! and the dot moving through the C-space can be watched together.
//!
//! The file stays small: one global palette of at most 255 colours (the
//! pictures are flat colours and a few anti-aliased edges; the most common
//! colours are kept and each other colour is drawn as its nearest), and
//! each frame after the first stores only the rectangle that changed, with
//! its unchanged pixels transparent.
//!
//! # Examples
//! ```
//! use asad::render::{Options, Route, View, animate};
//! let w = asad::world::load("grid:10x10:0.2:7").unwrap().world;
//! let (from, to) = (w.state_by_label("0,0").unwrap(), w.state_by_label("9,9").unwrap());
//! let route = Route::exact(&*w, from, to);
//! let mut options = Options::new("grid:10x10:0.2:7");
//! options.size = 160;
//! let gif = animate::animate(&*w, &[View::Cells], &route, &options).unwrap();
//! let moves = route.path.as_ref().unwrap().actions.len();
//! assert_eq!(gif.frames, moves + 1); // the start, then one frame per step
//! assert_eq!(&gif.bytes[..6], b"GIF89a");
//! ```

use std::collections::HashMap;
use std::path::Path;

use super::{
    AGENT, ARM, BACKGROUND, FREE, GOAL, INK, Image, OBSTACLE, Options, PATH, PROHIBITED, Picture, REACH, Rgb,
    Route, START, View, WORKSPACE, draw_at,
};
use crate::error::{Error, Result};
use crate::world::{Model, StateId};

/// The most frames an animation has: longer paths show evenly spaced steps
/// (always the start and the goal), so that a 3,000-step path on a big map
/// is still a file of reasonable size.
pub const MAX_FRAMES: usize = 400;

/// The palette index left transparent in frames after the first: pixels
/// that did not change.
const TRANSPARENT: u8 = 255;

/// Colours that keep an entry of their own in the palette whatever their
/// count: the ones the pictures' meaning is read from.
const KEEP: [Rgb; 13] = [
    BACKGROUND,
    INK,
    FREE,
    PROHIBITED,
    START,
    GOAL,
    PATH,
    AGENT,
    ARM,
    OBSTACLE,
    REACH,
    WORKSPACE,
    super::WRAP,
];

/// A GIF animation of a route, and where its frames show what.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Animation {
    /// The GIF file's bytes.
    pub bytes: Vec<u8>,
    /// Width of every frame in pixels.
    pub width: u32,
    /// Height of every frame in pixels.
    pub height: u32,
    /// How many frames the file holds.
    pub frames: usize,
    /// The state the agent is in at each frame: the path's states in order,
    /// or evenly spaced ones if the path has more than [`MAX_FRAMES`].
    pub states: Vec<StateId>,
    /// The panels side by side, left to right: the view, its left edge in
    /// the animation, and the still picture of its first frame (for
    /// [`cell_pixel`](Self::cell_pixel) and
    /// [`point_pixel`](Self::point_pixel)).
    panels: Vec<Panel>,
}

/// A panel of an animation: its view, its left edge, and its picture.
type Panel = (View, u32, Picture);

impl Animation {
    /// The pixel of the animation showing cell `(row, col)` of the cells
    /// panel (see [`Picture::cell_pixel`]); `None` without a cells panel.
    pub fn cell_pixel(&self, row: usize, col: usize) -> Option<(u32, u32)> {
        self.panels.iter().find_map(|(view, left, pic)| {
            (*view == View::Cells)
                .then(|| pic.cell_pixel(row, col))
                .flatten()
                .map(|(x, y)| (x + left, y))
        })
    }

    /// The pixel of the animation showing workspace point `p` (see
    /// [`Picture::point_pixel`]); `None` without a workspace panel.
    pub fn point_pixel(&self, p: crate::world::arm::Point) -> Option<(u32, u32)> {
        self.panels.iter().find_map(|(view, left, pic)| {
            (*view == View::Workspace)
                .then(|| pic.point_pixel(p))
                .flatten()
                .map(|(x, y)| (x + left, y))
        })
    }

    /// Writes the GIF file atomically (see [`crate::atomic_file::write`]).
    ///
    /// # Errors
    /// [`Error::Io`] naming the path when it cannot be written.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::atomic_file::write(path, &self.bytes)
    }
}

/// How long each frame shows, in hundredths of a second: the start and the
/// goal a little longer, the steps so that a whole walk takes a few
/// seconds.
fn delays(frames: usize) -> (u16, u16, u16) {
    let step = (800 / frames.max(1)).clamp(4, 20) as u16;
    (step.max(60), step, step.max(200))
}

/// The frames' path indices: all of `0..n`, or [`MAX_FRAMES`] evenly
/// spaced ones from the first to the last.
fn frame_indices(n: usize) -> Vec<usize> {
    if n <= MAX_FRAMES {
        return (0..n).collect();
    }
    let last = (n - 1) as f64;
    let f = (MAX_FRAMES - 1) as f64;
    (0..MAX_FRAMES)
        .map(|i| (i as f64 * last / f).round() as usize)
        .collect()
}

/// Animates the agent walking `route`: one frame at the start, then one
/// per step (at most [`MAX_FRAMES`]), each with `views` side by side
/// (`[View::Workspace, View::Cells]` for an arm shows both), drawn at
/// `options.size` each. The animation plays in a loop.
///
/// # Errors
/// [`Error::Picture`] when there is no path to walk (`route.path` is an
/// error), `views` is empty, a view does not suit the world (as for
/// [`draw`](super::draw); graphs are not animated), or the frames would be
/// wider or taller than a GIF allows (65,535 pixels).
///
/// # Complexity
/// One still picture per frame, then O(pixels) per frame to encode.
pub fn animate(world: &dyn Model, views: &[View], route: &Route, options: &Options) -> Result<Animation> {
    let path = route.path.as_ref().map_err(|why| {
        Error::Picture(format!(
            "no path from {} to {} to animate: {why}",
            world.state_label(route.from),
            world.state_label(route.to)
        ))
    })?;
    if views.is_empty() {
        return Err(Error::Picture("an animation needs at least one view".into()));
    }
    let indices = frame_indices(path.states.len());
    let draw_frame = |k: usize| compose(world, views, route, k, options);
    // The palette from the first and the last frame: between them they
    // hold every colour the scene, the path and the agent are drawn in.
    let (first, panels) = draw_frame(indices[0])?;
    let (width, height) = (first.width(), first.height());
    let (w16, h16) = match (u16::try_from(width), u16::try_from(height)) {
        (Ok(w), Ok(h)) => (w, h),
        _ => {
            return Err(Error::Picture(format!(
                "an animation of {width} × {height} pixels is larger than a GIF allows (65,535 on a side); use a smaller size"
            )));
        }
    };
    let last_index = *indices.last().expect("a path has a state");
    let last = draw_frame(last_index)?.0;
    let mut palette = Palette::from_images(&[&first, &last]);

    let fail = |e: gif::EncodingError| Error::Encode {
        what: "a GIF",
        message: e.to_string(),
    };
    let mut bytes = Vec::new();
    let mut frames = 0usize;
    {
        let mut enc = gif::Encoder::new(&mut bytes, w16, h16, &palette.flat()).map_err(fail)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(fail)?;
        let (hold_first, step, hold_last) = delays(indices.len());
        let mut prev: Option<Vec<u8>> = None;
        for (n, &k) in indices.iter().enumerate() {
            let img = match n {
                0 => first.clone(),
                _ if k == last_index => last.clone(),
                _ => fit(draw_frame(k)?.0, width, height),
            };
            let indexed = palette.index(&img);
            let delay = match n {
                0 => hold_first,
                _ if n + 1 == indices.len() => hold_last,
                _ => step,
            };
            let frame = match &prev {
                None => gif::Frame {
                    width: w16,
                    height: h16,
                    buffer: indexed.as_slice().into(),
                    delay,
                    ..gif::Frame::default()
                },
                Some(before) => delta(before, &indexed, width, delay),
            };
            enc.write_frame(&frame).map_err(fail)?;
            frames += 1;
            prev = Some(indexed);
        }
    }
    Ok(Animation {
        bytes,
        width,
        height,
        frames,
        states: indices.iter().map(|&k| path.states[k]).collect(),
        panels,
    })
}

/// One frame: `views` drawn with the agent at path index `k`, side by
/// side, and each panel's left edge and picture.
fn compose(
    world: &dyn Model,
    views: &[View],
    route: &Route,
    k: usize,
    options: &Options,
) -> Result<(Image, Vec<Panel>)> {
    let pics = views
        .iter()
        .map(|&v| draw_at(world, v, Some(route), Some(k), options).map(|p| (v, p)))
        .collect::<Result<Vec<_>>>()?;
    let width = pics.iter().map(|(_, p)| p.image.width()).sum();
    let height = pics.iter().map(|(_, p)| p.image.height()).max().unwrap_or(1);
    let mut img = Image::new(width, height, BACKGROUND);
    let mut left = 0;
    let mut panels = Vec::new();
    for (v, p) in pics {
        paste(&mut img, &p.image, left);
        let w = p.image.width();
        panels.push((v, left, p));
        left += w;
    }
    Ok((img, panels))
}

/// Copies `src` into `dst` with its left edge at `left`, cropped to `dst`.
fn paste(dst: &mut Image, src: &Image, left: u32) {
    let (dw, dh) = (dst.width() as usize, dst.height() as usize);
    let (sw, sh) = (src.width() as usize, src.height() as usize);
    let left = left as usize;
    if left >= dw {
        return;
    }
    let w = sw.min(dw - left);
    let data = dst.data_mut();
    for y in 0..sh.min(dh) {
        let s = &src.data()[3 * y * sw..3 * (y * sw + w)];
        data[3 * (y * dw + left)..3 * (y * dw + left + w)].copy_from_slice(s);
    }
}

/// `img` on a `width × height` canvas: a frame whose text came out a
/// little wider or narrower than the first frame's keeps the first frame's
/// size (cropped or padded at the right and bottom).
fn fit(img: Image, width: u32, height: u32) -> Image {
    if img.width() == width && img.height() == height {
        return img;
    }
    let mut out = Image::new(width, height, BACKGROUND);
    paste(&mut out, &img, 0);
    out
}

/// The frame after `before`: the rectangle of pixels that changed, with
/// the unchanged ones in it transparent. A frame that changed nothing is a
/// single transparent pixel (it still shows for its delay).
fn delta<'a>(before: &[u8], now: &[u8], width: u32, delay: u16) -> gif::Frame<'a> {
    let w = width as usize;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, (a, b)) in before.iter().zip(now).enumerate() {
        if a != b {
            let (x, y) = (i % w, i / w);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    let (left, top, fw, fh, buffer) = if x0 == usize::MAX {
        (0, 0, 1, 1, vec![TRANSPARENT])
    } else {
        let (fw, fh) = (x1 - x0 + 1, y1 - y0 + 1);
        let mut buf = Vec::with_capacity(fw * fh);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * w + x;
                buf.push(if before[i] == now[i] { TRANSPARENT } else { now[i] });
            }
        }
        (x0, y0, fw, fh, buf)
    };
    // The image is at most 65,535 pixels on a side (checked), so these fit.
    gif::Frame {
        left: left as u16,
        top: top as u16,
        width: fw as u16,
        height: fh as u16,
        buffer: buffer.into(),
        delay,
        transparent: Some(TRANSPARENT),
        dispose: gif::DisposalMethod::Keep,
        ..gif::Frame::default()
    }
}

/// The animation's colours: at most 255 (index 255 is transparent), and
/// the nearest of them for each colour drawn.
struct Palette {
    colors: Vec<Rgb>,
    nearest: HashMap<Rgb, u8>,
}

impl Palette {
    /// The colours of [`KEEP`], then the most common other colours of
    /// `images` (ties by colour, so the same pictures give the same file).
    fn from_images(images: &[&Image]) -> Palette {
        let mut counts: HashMap<Rgb, u64> = HashMap::new();
        for img in images {
            for p in img.data().chunks_exact(3) {
                *counts.entry([p[0], p[1], p[2]]).or_default() += 1;
            }
        }
        let mut colors: Vec<Rgb> = Vec::with_capacity(255);
        for c in KEEP {
            if !colors.contains(&c) {
                colors.push(c);
            }
        }
        let mut rest: Vec<(Rgb, u64)> = counts.into_iter().filter(|(c, _)| !colors.contains(c)).collect();
        rest.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        colors.extend(rest.into_iter().take(255 - colors.len()).map(|(c, _)| c));
        let nearest = colors.iter().enumerate().map(|(i, &c)| (c, i as u8)).collect();
        Palette { colors, nearest }
    }

    /// The palette as the GIF wants it: 256 RGB triples (the transparent
    /// entry and any unused ones white).
    fn flat(&self) -> Vec<u8> {
        let mut v: Vec<u8> = self.colors.iter().flatten().copied().collect();
        v.resize(256 * 3, 255);
        v
    }

    /// `img` as palette indices, each pixel its nearest colour.
    fn index(&mut self, img: &Image) -> Vec<u8> {
        let mut out = Vec::with_capacity(img.data().len() / 3);
        // The pictures are flat colours: most pixels are their left
        // neighbour's colour, and need no look-up (which was half the time
        // of an animation).
        let mut run: Option<(Rgb, u8)> = None;
        for p in img.data().chunks_exact(3) {
            let c = [p[0], p[1], p[2]];
            let i = match run {
                Some((rc, ri)) if rc == c => ri,
                _ => {
                    let i = match self.nearest.get(&c) {
                        Some(&i) => i,
                        None => {
                            let i = self.closest(c);
                            self.nearest.insert(c, i);
                            i
                        }
                    };
                    run = Some((c, i));
                    i
                }
            };
            out.push(i);
        }
        out
    }

    /// The index of the colour nearest `c` (squared RGB distance, weighted
    /// roughly as the eye weighs red, green and blue).
    fn closest(&self, c: Rgb) -> u8 {
        let d = |p: &Rgb| {
            let [dr, dg, db] = [0, 1, 2].map(|i| p[i] as i32 - c[i] as i32);
            3 * dr * dr + 4 * dg * dg + 2 * db * db
        };
        self.colors
            .iter()
            .enumerate()
            .min_by_key(|(_, p)| d(p))
            .map_or(0, |(i, _)| i as u8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_paths_are_sampled_ends_included() {
        assert_eq!(frame_indices(3), vec![0, 1, 2]);
        let v = frame_indices(1000);
        assert_eq!(v.len(), MAX_FRAMES);
        assert_eq!((v[0], *v.last().unwrap()), (0, 999));
        assert!(v.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn the_palette_keeps_the_meaningful_colours_exactly() {
        let mut img = Image::new(300, 2, BACKGROUND);
        for x in 0..300 {
            img.set(x, 0, [x as u8, (x / 2) as u8, 7]);
        }
        img.set(0, 1, AGENT);
        let mut p = Palette::from_images(&[&img]);
        assert!(p.colors.len() <= 255);
        let idx = p.index(&img);
        assert_eq!(p.colors[idx[300] as usize], AGENT);
        assert!(idx.iter().all(|&i| i != TRANSPARENT));
    }

    /// Runs of one colour reuse its index; every pixel still gets the
    /// nearest palette colour of its own, in a picture of runs and of
    /// colours the palette does not hold.
    #[test]
    fn every_pixel_is_indexed_as_its_own_colour() {
        let mut img = Image::new(64, 64, BACKGROUND);
        for y in 0..64i64 {
            for x in 0..64i64 {
                if (x / 3 + y) % 5 != 0 {
                    img.set(x, y, [(x * 4) as u8, (y * 4) as u8, ((x ^ y) * 3) as u8]);
                }
            }
        }
        let small = Image::new(2, 2, AGENT);
        let mut p = Palette::from_images(&[&small]);
        let idx = p.index(&img);
        for (i, px) in img.data().chunks_exact(3).enumerate() {
            assert_eq!(idx[i], p.closest([px[0], px[1], px[2]]), "pixel {i}");
        }
    }

    #[test]
    fn a_delta_covers_only_what_changed() {
        let before = vec![0u8; 20];
        let mut now = before.clone();
        now[6] = 3; // (1, 1) in a 5-wide image
        now[13] = 4; // (3, 2)
        let f = delta(&before, &now, 5, 7);
        assert_eq!((f.left, f.top, f.width, f.height), (1, 1, 3, 2));
        assert_eq!(&*f.buffer, &[3, 255, 255, 255, 255, 4]);
        let same = delta(&before, &before, 5, 7);
        assert_eq!((same.width, same.height), (1, 1));
    }
}
