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
use plotters::element::DashedPathElement;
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
/// the colours of [`SERIES_COLORS`] and, so that overlapping curves stay
/// apart, in three dash patterns and four point markers, with a legend
/// beside the plot (never over a curve) naming each series. The ticks of an
/// axis all take one form: plain numbers (`0.25`, `10000`) for axes within
/// 0.001 to 100000, powers of ten (`10⁴`, `2×10⁵`, `10⁶`) for axes beyond.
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
    let axes = Axes {
        x_label,
        y_label,
        x_format: TickFormat::for_range(&xs),
        y_format: TickFormat::for_range(&ys),
    };
    let result = if log_x {
        chart(&mut img, title, &axes, &kept, xs.log_scale(), ys)
    } else {
        chart(&mut img, title, &axes, &kept, xs, ys)
    };
    result.map_err(|e| Error::Encode {
        what: "the plot",
        message: format!("drawing '{title}': {e}"),
    })?;
    Ok(img)
}

/// How series `k` is drawn besides its colour: a dash pattern (dash and
/// gap in pixels; `None` for a solid line) and a point marker. Patterns
/// repeat every 3 series and markers every 4, so that curves which overlap
/// (the paper rule under different explorers, say) stay apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LineStyle {
    dash: Option<(u32, u32)>,
    marker: Marker,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
}

impl LineStyle {
    fn of(k: usize) -> Self {
        const DASHES: [Option<(u32, u32)>; 3] = [None, Some((12, 6)), Some((3, 5))];
        const MARKERS: [Marker; 4] = [Marker::Circle, Marker::Triangle, Marker::Square, Marker::Cross];
        LineStyle {
            dash: DASHES[k % DASHES.len()],
            marker: MARKERS[k % MARKERS.len()],
        }
    }
}

/// Applies `$draw` (a closure-like macro argument taking one element
/// builder) with the marker `$m` of colour `$color`: one arm per marker
/// kind, since each is its own element type.
macro_rules! with_marker {
    ($m:expr, $color:expr, |$shape:ident| $draw:expr) => {
        match $m {
            Marker::Circle => {
                let $shape = |p| EmptyElement::at(p) + Circle::new((0, 0), 3, $color.filled());
                $draw
            }
            Marker::Triangle => {
                let $shape = |p| EmptyElement::at(p) + TriangleMarker::new((0, 0), 4, $color.filled());
                $draw
            }
            Marker::Square => {
                let $shape = |p| EmptyElement::at(p) + Rectangle::new([(-3, -3), (3, 3)], $color.filled());
                $draw
            }
            Marker::Cross => {
                let $shape = |p| EmptyElement::at(p) + Cross::new((0, 0), 3, $color.stroke_width(2));
                $draw
            }
        }
    };
}

/// Width of the legend beside the plot: the longest name, a line sample,
/// and margins.
fn legend_width(series: &[(&str, Vec<(f64, f64)>)]) -> u32 {
    let text = series
        .iter()
        .map(|(name, _)| super::text::width(name, LEGEND_FONT))
        .max()
        .unwrap_or(0);
    text + LEGEND_SAMPLE + 3 * LEGEND_PAD
}

const LEGEND_FONT: f64 = 15.0;
const LEGEND_SAMPLE: u32 = 40;
const LEGEND_PAD: u32 = 12;
const LEGEND_ROW: i32 = 24;

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// The axes' labels and tick formats.
struct Axes<'a> {
    x_label: &'a str,
    y_label: &'a str,
    x_format: TickFormat,
    y_format: TickFormat,
}

fn chart<X>(
    img: &mut Image,
    title: &str,
    axes: &Axes<'_>,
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
    let body = root
        .margin(12, 0, 0, 0)
        .titled(title, (FAMILY, 22).into_font().color(&BLACK))
        .map_err(|e| err(&e))?;
    // The legend goes beside the plot, never over a curve.
    let legend_w = legend_width(series).min(w / 3);
    let (plot, legend) = body.split_horizontally(w - legend_w);
    let mut chart = ChartBuilder::on(&plot)
        .margin(18)
        .margin_top(8)
        .margin_right(12)
        .x_label_area_size(52)
        .y_label_area_size(72)
        .build_cartesian_2d(x, y)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(axes.x_label)
        .y_desc(axes.y_label)
        .x_label_formatter(&|v| axes.x_format.tick(*v))
        .y_label_formatter(&|v| axes.y_format.tick(*v))
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .light_line_style(RGBColor(236, 236, 240))
        .bold_line_style(RGBColor(214, 214, 222))
        .draw()
        .map_err(|e| err(&e))?;
    for (k, (_, pts)) in series.iter().enumerate() {
        let (color, style) = (series_color(k), LineStyle::of(k));
        let line = color.stroke_width(2);
        match style.dash {
            None => chart.draw_series(LineSeries::new(pts.iter().copied(), line)),
            Some((dash, gap)) => {
                chart.draw_series(DashedLineSeries::new(pts.iter().copied(), dash, gap, line))
            }
        }
        .map_err(|e| err(&e))?;
        with_marker!(style.marker, color, |shape| chart
            .draw_series(pts.iter().map(|&p| shape(p)))
            .map_err(|e| err(&e))?);
    }
    draw_legend(&legend, series).map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

fn series_color(k: usize) -> RGBColor {
    let [r, g, b] = SERIES_COLORS[k % SERIES_COLORS.len()];
    RGBColor(r, g, b)
}

/// The legend, in its own area beside the plot: per series a sample of its
/// line and marker, and its name.
fn draw_legend(area: &Area<'_>, series: &[(&str, Vec<(f64, f64)>)]) -> std::result::Result<(), String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let (aw, ah) = area.dim_in_pixel();
    let rows = series.len() as i32;
    let top = ((ah as i32 - rows * LEGEND_ROW) / 2).max(LEGEND_PAD as i32);
    let left = 4;
    let box_w = aw as i32 - left - LEGEND_PAD as i32 / 2;
    area.draw(&Rectangle::new(
        [(left, top - 10), (left + box_w, top + rows * LEGEND_ROW + 6)],
        RGBColor(160, 160, 170).stroke_width(1),
    ))
    .map_err(|e| err(&e))?;
    let font = (FAMILY, LEGEND_FONT).into_font().color(&BLACK);
    for (k, (name, _)) in series.iter().enumerate() {
        let (color, style) = (series_color(k), LineStyle::of(k));
        let y = top + k as i32 * LEGEND_ROW + LEGEND_ROW / 2 - 4;
        let (x0, x1) = (
            left + LEGEND_PAD as i32 / 2,
            left + LEGEND_PAD as i32 / 2 + LEGEND_SAMPLE as i32,
        );
        let line = color.stroke_width(2);
        match style.dash {
            None => area.draw(&PathElement::new(vec![(x0, y), (x1, y)], line)),
            Some((dash, gap)) => area.draw(&DashedPathElement::new(vec![(x0, y), (x1, y)], dash, gap, line)),
        }
        .map_err(|e| err(&e))?;
        with_marker!(style.marker, color, |shape| area
            .draw(&shape(((x0 + x1) / 2, y)))
            .map_err(|e| err(&e))?);
        area.draw(&Text::new(
            name.to_string(),
            (x1 + LEGEND_PAD as i32 / 2, y - 8),
            font.clone(),
        ))
        .map_err(|e| err(&e))?;
    }
    Ok(())
}

/// How the ticks of one axis are written: all alike, so that `100000`
/// never stands beside `1e6`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TickFormat {
    /// `10`, `0.25`, `10000`: for axes within 0.001 to 100000.
    Plain,
    /// `10⁵`, `2×10⁶`, `2.5×10⁻⁵`: for axes that reach beyond.
    Powers,
}

impl TickFormat {
    /// The format for an axis over `range`.
    fn for_range(range: &Range<f64>) -> Self {
        let hi = range.start.abs().max(range.end.abs());
        let lo = [range.start.abs(), range.end.abs()]
            .into_iter()
            .filter(|&v| v > 0.0)
            .fold(f64::INFINITY, f64::min);
        if hi >= 1e5 || lo < 1e-3 {
            TickFormat::Powers
        } else {
            TickFormat::Plain
        }
    }

    /// The label of a tick at `v`.
    fn tick(self, v: f64) -> String {
        match self {
            TickFormat::Plain => {
                let s = format!("{v:.3}");
                let s = s.trim_end_matches('0').trim_end_matches('.');
                if s == "-0" { "0".to_string() } else { s.to_string() }
            }
            TickFormat::Powers => power_of_ten(v),
        }
    }
}

/// `v` as a mantissa times a power of ten: `10⁶`, `2×10⁵`, `-2.5×10⁻³`, `0`.
fn power_of_ten(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() { "0".into() } else { v.to_string() };
    }
    let mut exp = v.abs().log10().floor() as i32;
    let mut mantissa = v / 10f64.powi(exp);
    // Three significant digits; 9.999 rounds up into the next power.
    mantissa = (mantissa * 100.0).round() / 100.0;
    if mantissa.abs() >= 10.0 {
        mantissa /= 10.0;
        exp += 1;
    }
    let sup: String = exp
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
        })
        .collect();
    match mantissa {
        1.0 => format!("10{sup}"),
        -1.0 => format!("-10{sup}"),
        m => {
            let m = format!("{m:.2}");
            let m = m.trim_end_matches('0').trim_end_matches('.');
            format!("{m}×10{sup}")
        }
    }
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
    fn ticks_are_short_and_alike_along_an_axis() {
        let plain = TickFormat::Plain;
        assert_eq!(plain.tick(10000.0), "10000");
        assert_eq!(plain.tick(0.25), "0.25");
        assert_eq!(plain.tick(-0.0), "0");
        // An axis that reaches a million writes every tick as a power of
        // ten, not "100000" beside "1e6".
        let steps = TickFormat::for_range(&(1.0..1e6));
        assert_eq!(steps, TickFormat::Powers);
        let ticks: Vec<String> = [1.0, 10.0, 100.0, 1e5, 1e6, 2e5].map(|v| steps.tick(v)).into();
        assert_eq!(ticks, ["10⁰", "10¹", "10²", "10⁵", "10⁶", "2×10⁵"]);
        assert_eq!(steps.tick(2.5e-5), "2.5×10⁻⁵");
        assert_eq!(steps.tick(-0.0), "0");
        assert_eq!(steps.tick(9.999e4), "10⁵");
        assert_eq!(TickFormat::for_range(&(10.0..99999.0)), TickFormat::Plain);
        assert_eq!(TickFormat::for_range(&(0.0..1.0)), TickFormat::Plain);
        assert_eq!(TickFormat::for_range(&(0.0..1e-4)), TickFormat::Powers);
    }

    #[test]
    fn the_legend_stays_beside_the_curves() {
        // Curves into the lower right corner, where a legend used to sit.
        let series: Vec<(&str, Vec<(f64, f64)>)> = vec![
            ("paper / least-tried, a long name", vec![(1.0, 1.0), (1e6, 0.0)]),
            ("paper / frontier", vec![(1.0, 0.5), (1e6, 0.0)]),
        ];
        let img = line_plot_image("t", "steps", "exact", &series, true, PLOT_SIZE).unwrap();
        let (w, h) = PLOT_SIZE;
        let strip = w - legend_width(&series);
        let in_box = |c: Rgb, xs: std::ops::Range<u32>, ys: std::ops::Range<u32>| {
            xs.flat_map(|x| ys.clone().map(move |y| (x, y)))
                .filter(|&(x, y)| img.pixel(x, y) == c)
                .count()
        };
        for c in [SERIES_COLORS[0], SERIES_COLORS[1]] {
            // Drawn in its own colour in the plot's lower right quarter ...
            assert!(in_box(c, w / 2..strip, h / 2..h) > 50, "{c:?} in the corner");
            // ... and sampled in the legend, beside the plot.
            assert!(in_box(c, strip..w, 0..h) > 20, "{c:?} in the legend");
        }
    }

    #[test]
    fn series_differ_in_line_style_as_well_as_colour() {
        let styles: Vec<LineStyle> = (0..12).map(LineStyle::of).collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert_ne!(a, b, "12 series, 12 line styles");
            }
        }
        // The three paper-rule curves of `compare`'s default run.
        assert!(styles[0].dash.is_none() && styles[1].dash.is_some() && styles[2].dash.is_some());
        assert_ne!(styles[1].dash, styles[2].dash);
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
