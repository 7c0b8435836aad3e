//! Line plots with a legend, for learning curves and comparisons, drawn
//! with plotters on a bitmap and written as PNG.
//!
//! # Examples
//! ```no_run
//! use asad::render::plot::line_plot;
//! let curves = [
//!     ("bellman", vec![(10.0, 0.1), (100.0, 0.6), (1000.0, 1.0)]),
//!     ("paper", vec![(10.0, 0.05), (100.0, 0.3), (1000.0, 0.8)]),
//! ];
//! line_plot(
//!     "curves.png".as_ref(),
//!     "paper-graph: fraction of pairs exact",
//!     "exploration steps",
//!     "fraction exact",
//!     &curves,
//!     true,
//! )
//! .unwrap();
//! ```

use std::ops::Range;
use std::path::Path;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use super::canvas::{Image, Rgb};
use super::text::{FAMILY, ensure_font};
use crate::error::{Error, Result};

/// Colours of the series, in order (then repeating): the "tab10" palette.
pub const SERIES_COLORS: [Rgb; 10] = [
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
];

/// Size of the pictures [`line_plot`] writes.
pub const PLOT_SIZE: (u32, u32) = (960, 600);

/// Writes a line plot as a PNG file (atomically): one line per series, in
/// the colours of [`SERIES_COLORS`], with a legend naming each series.
/// With `log_x` the x axis is logarithmic and points with `x ≤ 0` are left
/// out; points with a coordinate that is not finite are always left out.
///
/// # Errors
/// [`Error::Picture`] when no series has a point to draw; [`Error::Io`]
/// naming `path` when it cannot be written.
pub fn line_plot<S: AsRef<str>>(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(S, Vec<(f64, f64)>)],
    log_x: bool,
) -> Result<()> {
    line_plot_image(title, x_label, y_label, series, log_x, PLOT_SIZE)?.save_png(path)
}

/// The picture [`line_plot`] writes, `size` pixels (width, height), as an
/// image.
///
/// # Errors
/// As [`line_plot`], but never [`Error::Io`].
pub fn line_plot_image<S: AsRef<str>>(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(S, Vec<(f64, f64)>)],
    log_x: bool,
    size: (u32, u32),
) -> Result<Image> {
    ensure_font()?;
    let kept: Vec<(&str, Vec<(f64, f64)>)> = series
        .iter()
        .map(|(name, pts)| {
            let pts = pts
                .iter()
                .copied()
                .filter(|&(x, y)| x.is_finite() && y.is_finite() && (!log_x || x > 0.0))
                .collect();
            (name.as_ref(), pts)
        })
        .collect();
    let all = || kept.iter().flat_map(|(_, p)| p.iter().copied());
    if all().next().is_none() {
        return Err(Error::Picture(format!(
            "plot '{title}' has no point to draw{}",
            if log_x {
                " (a logarithmic x axis shows only x > 0)"
            } else {
                ""
            }
        )));
    }
    let span = |v: Vec<f64>, log: bool| -> Range<f64> {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if log {
            if hi > lo { lo..hi } else { lo / 2.0..hi * 2.0 }
        } else if hi > lo {
            let pad = (hi - lo) * 0.04;
            lo - pad..hi + pad
        } else {
            lo - 1.0..hi + 1.0
        }
    };
    let xs = span(all().map(|p| p.0).collect(), log_x);
    let ys = span(all().map(|p| p.1).collect(), false);
    let mut img = Image::new(size.0, size.1, [255, 255, 255]);
    let result = if log_x {
        chart(&mut img, title, x_label, y_label, &kept, xs.log_scale(), ys)
    } else {
        chart(&mut img, title, x_label, y_label, &kept, xs, ys)
    };
    result.map_err(|e| Error::Encode {
        what: "the plot",
        message: format!("drawing '{title}': {e}"),
    })?;
    Ok(img)
}

fn chart<X>(
    img: &mut Image,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(&str, Vec<(f64, f64)>)],
    x: X,
    y: Range<f64>,
) -> std::result::Result<(), String>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let (w, h) = (img.width(), img.height());
    let root = BitMapBackend::with_buffer(img.data_mut(), (w, h)).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 22).into_font().color(&BLACK))
        .margin(18)
        .margin_right(36)
        .x_label_area_size(52)
        .y_label_area_size(72)
        .build_cartesian_2d(x, y)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .light_line_style(RGBColor(236, 236, 240))
        .bold_line_style(RGBColor(214, 214, 222))
        .draw()
        .map_err(|e| err(&e))?;
    for (k, (name, pts)) in series.iter().enumerate() {
        let [r, g, b] = SERIES_COLORS[k % SERIES_COLORS.len()];
        let color = RGBColor(r, g, b);
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)).point_size(3))
            .map_err(|e| err(&e))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 15))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(160, 160, 170))
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// A tick label: `10`, `0.25`, `1e6`.
fn tick(v: f64) -> String {
    let a = v.abs();
    if v != 0.0 && !(1e-3..1e6).contains(&a) {
        let s = format!("{v:e}");
        return s.replace("e0", "");
    }
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
        let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
        let mut reader = png::Decoder::new(file).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    fn count(data: &[u8], c: Rgb) -> usize {
        data.chunks_exact(3).filter(|p| *p == c).count()
    }

    #[test]
    fn writes_a_png_with_every_series_colour() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("curves.png");
        let series = vec![
            (
                "bellman".to_string(),
                vec![(10.0, 0.1), (100.0, 0.6), (1000.0, 1.0), (10000.0, 1.0)],
            ),
            (
                "paper".to_string(),
                vec![(0.0, 0.0), (10.0, 0.05), (100.0, 0.3), (10000.0, 0.8)],
            ),
        ];
        line_plot(&path, "learning curves", "steps", "fraction exact", &series, true).unwrap();
        let (w, h, data) = decode(&path);
        assert_eq!((w, h), PLOT_SIZE);
        let (blue, orange, green) = (
            count(&data, SERIES_COLORS[0]),
            count(&data, SERIES_COLORS[1]),
            count(&data, SERIES_COLORS[2]),
        );
        assert!(blue > 100 && orange > 100, "blue {blue}, orange {orange}");
        assert_eq!(green, 0, "no third series");
        // Text is drawn: dark pixels beyond the axes' lines.
        assert!(count(&data, [0, 0, 0]) > 500);
        // The linear axis draws too, and x = 0 is kept there.
        let img = line_plot_image("t", "x", "y", &series, false, (400, 300)).unwrap();
        assert!(img.count(SERIES_COLORS[1]) > 50);
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(10000.0), "10000");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(1e6), "1e6");
        assert_eq!(tick(2.5e-5), "2.5e-5");
        assert_eq!(tick(-0.0), "0");
    }

    #[test]
    fn nothing_to_draw_is_an_error() {
        let only_zero = [("a", vec![(0.0, 1.0)])];
        let e = line_plot_image("t", "x", "y", &only_zero, true, (300, 200)).unwrap_err();
        assert!(e.to_string().contains("logarithmic"), "{e}");
        let e = line_plot(
            Path::new("/nonexistent-dir/x.png"),
            "t",
            "x",
            "y",
            &[("a", vec![(1.0, 1.0), (2.0, 3.0)])],
            false,
        )
        .unwrap_err();
        assert!(e.to_string().contains("/nonexistent-dir"), "{e}");
    }
}
