//! The report's figures, drawn once as SVG with plotters and rasterised to PNG by
//! resvg with the embedded DejaVu Sans, so that their text renders the same on every
//! machine (plotters' own text rendering would need the system's fonts).
//!
//! Every figure is written as `NAME.svg` and `NAME.png` by [`write_figure`], each with
//! rone's mark (a comment before the SVG's root, a PNG `tEXt` chunk `Software: rone`
//! after its header), so that rone replaces its own figures and never a file of the
//! same name that it did not draw.
//!
//! Box plots follow the paper's convention (Tukey): the box spans the quartiles, the
//! line inside is the median, the whiskers reach the most extreme values within 1.5 IQR
//! of the box, and the values beyond are drawn as points.

use plotters::prelude::*;
use resvg::{tiny_skia, usvg};
use rone::aggregation::Aggregation;
use rone::files::{FileKind, WriteError, write_atomically};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// DejaVu Sans (its licence is in `fonts/DejaVuSans-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The family name every figure's text uses.
pub(crate) const FAMILY: &str = "DejaVu Sans";

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FigureError {
    /// Drawing failed.
    #[error("cannot draw the figure: {why}")]
    Draw {
        /// What the drawing library or the figure's data said.
        why: String,
    },
    /// A group has no values to draw.
    #[error("group {group:?} has no values")]
    Empty {
        /// The group's name.
        group: String,
    },
    /// The figure's file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// The first line of an SVG figure rone drew.
const SVG_MARK: &str = "<!-- Drawn by rone. -->\n";

/// An SVG figure rone drew.
pub const SVG_KIND: FileKind = FileKind::starting_with("an SVG figure drawn by rone", SVG_MARK);

/// A PNG figure rone drew.
pub const PNG_KIND: FileKind = FileKind::recognised_by("a PNG figure drawn by rone", is_rones_png);

/// The `tEXt` chunk's data that marks a PNG as rone's.
const PNG_MARK: &[u8] = b"Software\0rone";

/// Where a PNG's first chunk after its header starts: the signature (8 bytes) and the
/// `IHDR` chunk (4 + 4 + 13 + 4 bytes).
const AFTER_HEADER: usize = 33;

/// Whether a PNG starting with `head` carries rone's `tEXt` chunk right after its
/// header.
fn is_rones_png(head: &[u8]) -> bool {
    head.starts_with(b"\x89PNG\r\n\x1a\n")
        && head.get(12..16) == Some(b"IHDR")
        && head.get(AFTER_HEADER + 4..AFTER_HEADER + 8) == Some(b"tEXt")
        && head
            .get(AFTER_HEADER + 8..)
            .is_some_and(|rest| rest.starts_with(PNG_MARK))
}

/// The CRC-32 of PNG chunks (ISO 3309, as the PNG specification defines it).
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in bytes {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                0xEDB8_8320 ^ (crc >> 1)
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// `png` with rone's `tEXt` chunk inserted after its header.
fn mark_png(png: &[u8]) -> Vec<u8> {
    let mut chunk = Vec::with_capacity(12 + PNG_MARK.len());
    chunk.extend_from_slice(&(PNG_MARK.len() as u32).to_be_bytes());
    chunk.extend_from_slice(b"tEXt");
    chunk.extend_from_slice(PNG_MARK);
    let crc = crc32(&chunk[4..]);
    chunk.extend_from_slice(&crc.to_be_bytes());
    let mut marked = Vec::with_capacity(png.len() + chunk.len());
    marked.extend_from_slice(&png[..AFTER_HEADER]);
    marked.extend_from_slice(&chunk);
    marked.extend_from_slice(&png[AFTER_HEADER..]);
    marked
}

/// Writes the figure `svg` into `dir` as `NAME.svg` and `NAME.png` (rasterised by
/// [`png`]), each marked as rone's; a file of either name that rone did not draw is
/// refused. Returns the paths of the SVG and the PNG.
pub fn write_figure(dir: &Path, name: &str, svg: &str) -> Result<(PathBuf, PathBuf), FigureError> {
    let (svg_path, png_path) = (
        dir.join(format!("{name}.svg")),
        dir.join(format!("{name}.png")),
    );
    rone::files::check_writable(&svg_path, &SVG_KIND)?;
    rone::files::check_writable(&png_path, &PNG_KIND)?;
    let png = mark_png(&png(svg)?);
    write_atomically(&png_path, &png, &PNG_KIND)?;
    write_atomically(&svg_path, format!("{SVG_MARK}{svg}").as_bytes(), &SVG_KIND)?;
    Ok((svg_path, png_path))
}

pub(crate) fn draw_error<E: std::fmt::Display>(e: E) -> FigureError {
    FigureError::Draw { why: e.to_string() }
}

/// `low..high` widened by 8% on each side (at least 10⁻³), so no mark sits on an edge.
fn padded(low: f64, high: f64) -> std::ops::Range<f64> {
    let pad = ((high - low) * 0.08).max(1e-3);
    (low - pad)..(high + pad)
}

/// A chart with linear axes on an SVG figure.
type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Writes `text` centred just below the pixel `(x, y)` (a category under the x axis).
fn label_under(
    root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    (x, y): (i32, i32),
    text: &str,
) -> Result<(), FigureError> {
    let style =
        TextStyle::from((FAMILY, 16).into_font()).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Top,
        ));
    root.draw(&Text::new(text.to_string(), (x, y + 12), style))
        .map_err(draw_error)
}

/// Draws the axes with their descriptions; with `categories`, the x axis has no mesh
/// and no numbers (the categories are labelled by [`label_under`]), else integer ticks.
fn draw_axes<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    (x_desc, y_desc): (&str, &str),
    categories: bool,
) -> Result<(), FigureError> {
    let integer = |x: &f64| format!("{x:.0}");
    let mut mesh = chart.configure_mesh();
    if categories {
        mesh.disable_x_mesh().x_labels(0);
    } else {
        mesh.x_label_formatter(&integer);
    }
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FAMILY, 16))
        .axis_desc_style((FAMILY, 18))
        .draw()
        .map_err(draw_error)
}

/// Draws the series' legend at the upper left and writes the figure out.
fn legend_and_present<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    root: &DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
) -> Result<(), FigureError> {
    chart
        .configure_series_labels()
        .label_font((FAMILY, 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(draw_error)?;
    root.present().map_err(draw_error)
}

/// Fills `root` white and puts on it `title` and a chart over `x` × `y`.
fn chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<Chart<'a, 'b>, FigureError> {
    root.fill(&WHITE).map_err(draw_error)?;
    ChartBuilder::on(root)
        .caption(title, (FAMILY, 22))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(80)
        .build_cartesian_2d(x, y)
        .map_err(draw_error)
}

/// Tukey's box of one group.
#[derive(Clone, Debug, PartialEq)]
pub struct TukeyBox {
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// The lowest value within 1.5 IQR below q1.
    pub low: f64,
    /// The highest value within 1.5 IQR above q3.
    pub high: f64,
    /// The values beyond the whiskers.
    pub outliers: Vec<f64>,
}

impl TukeyBox {
    /// The box of `values` (at least one).
    pub fn of(values: &[f64]) -> Self {
        let quantile = |q| Aggregation::Quantile(q).of(values);
        let (q1, median, q3) = (quantile(0.25), quantile(0.5), quantile(0.75));
        let (fence_low, fence_high) = (q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1));
        let inside = values
            .iter()
            .filter(|&&v| v >= fence_low && v <= fence_high);
        TukeyBox {
            q1,
            median,
            q3,
            low: inside.clone().copied().fold(f64::INFINITY, f64::min),
            high: inside.copied().fold(f64::NEG_INFINITY, f64::max),
            outliers: values
                .iter()
                .copied()
                .filter(|&v| v < fence_low || v > fence_high)
                .collect(),
        }
    }
}

/// The boxes of one category of a box plot: its label under the axis and its boxes,
/// each (series, values); a series with an empty name is drawn plain, and every series
/// with a name has its colour and an entry in the legend.
pub type BoxCategory = (String, Vec<(String, Vec<f64>)>);

/// A box plot of `categories` as SVG, `width`×`height` pixels: each category's boxes
/// side by side above its label.
pub fn box_plot(
    categories: &[BoxCategory],
    title: &str,
    y_label: &str,
    (width, height): (u32, u32),
) -> Result<String, FigureError> {
    let boxes = categories
        .iter()
        .flat_map(|(c, b)| b.iter().map(move |b| (c, b)));
    if let Some((category, (series, _))) = boxes.clone().find(|(_, (_, v))| v.is_empty()) {
        return Err(FigureError::Empty {
            group: format!("{category} {series}").trim().to_string(),
        });
    }
    // The named series in order of appearance: their colours and legend.
    let mut series: Vec<&str> = Vec::new();
    for (_, (name, _)) in boxes.clone() {
        if !name.is_empty() && !series.contains(&name.as_str()) {
            series.push(name);
        }
    }
    let all = boxes.flat_map(|(_, (_, v))| v.iter().copied());
    let (min, max) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    // With a legend, headroom above the boxes for it.
    let max = max + (max - min) * 0.08 * series.len() as f64;
    let y = padded(min, max);
    let y0 = y.start;
    let n = categories.len();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        let mut chart = chart(&root, title, -0.5f64..(n as f64 - 0.5), y)?;
        draw_axes(&mut chart, ("", y_label), true)?;
        let line = BLACK.stroke_width(2);
        let plain = RGBColor(170, 200, 235);
        for (c, (label, category)) in categories.iter().enumerate() {
            let step = 0.9 / category.len() as f64;
            for (k, (name, values)) in category.iter().enumerate() {
                let b = TukeyBox::of(values);
                let x = c as f64 - 0.45 + step * (k as f64 + 0.5);
                let half = (step * 0.35).min(0.3);
                let fill = match series.iter().position(|s| s == name) {
                    Some(i) => Palette99::pick(i).to_rgba(),
                    None => plain.to_rgba(),
                };
                chart
                    .draw_series([Rectangle::new(
                        [(x - half, b.q1), (x + half, b.q3)],
                        fill.filled(),
                    )])
                    .map_err(draw_error)?;
                let segments = [
                    [(x - half, b.q1), (x + half, b.q1)],
                    [(x - half, b.q3), (x + half, b.q3)],
                    [(x - half, b.q1), (x - half, b.q3)],
                    [(x + half, b.q1), (x + half, b.q3)],
                    [(x - half, b.median), (x + half, b.median)],
                    [(x, b.q3), (x, b.high)],
                    [(x, b.q1), (x, b.low)],
                    [(x - half / 2.0, b.high), (x + half / 2.0, b.high)],
                    [(x - half / 2.0, b.low), (x + half / 2.0, b.low)],
                ];
                chart
                    .draw_series(segments.map(|s| PathElement::new(s.to_vec(), line)))
                    .map_err(draw_error)?;
                chart
                    .draw_series(
                        b.outliers
                            .iter()
                            .map(|&v| Circle::new((x, v), 4, BLACK.stroke_width(1))),
                    )
                    .map_err(draw_error)?;
            }
            // The category's label under the axis, centred on its boxes.
            label_under(&root, chart.backend_coord(&(c as f64, y0)), label)?;
        }
        if series.is_empty() {
            root.present().map_err(draw_error)?;
        } else {
            for (i, name) in series.iter().enumerate() {
                let color = Palette99::pick(i);
                chart
                    .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
                    .map_err(draw_error)?
                    .label(name.to_string())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled())
                    });
            }
            legend_and_present(&mut chart, &root)?;
        }
    }
    Ok(svg)
}

/// One curve of a line plot: its label and points (x, mean, band low, band high).
pub type Curve = (String, Vec<(f64, f64, f64, f64)>);

/// Curves with shaded bands (`curves`: label, points) as SVG, `width` pixels wide and
/// at least `height` high (taller when the legend needs it), the legend at the upper
/// left.
pub fn band_plot(
    curves: &[Curve],
    title: &str,
    (x_label, y_label): (&str, &str),
    (width, height): (u32, u32),
) -> Result<String, FigureError> {
    if let Some((label, _)) = curves.iter().find(|(_, p)| p.is_empty()) {
        return Err(FigureError::Empty {
            group: label.clone(),
        });
    }
    let points = curves.iter().flat_map(|(_, p)| p.iter());
    let (x1, y0, y1) = points.fold(
        (f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
        |(x1, y0, y1), &(x, _, lo, hi)| (x1.max(x), y0.min(lo), y1.max(hi)),
    );
    let height = height.max(200 + 20 * curves.len() as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        let mut chart = chart(&root, title, 0.0..x1.max(1.0), padded(y0, y1))?;
        draw_axes(&mut chart, (x_label, y_label), false)?;
        for (i, (label, points)) in curves.iter().enumerate() {
            let color = Palette99::pick(i);
            let band: Vec<(f64, f64)> = points
                .iter()
                .map(|&(x, _, lo, _)| (x, lo))
                .chain(points.iter().rev().map(|&(x, _, _, hi)| (x, hi)))
                .collect();
            chart
                .draw_series([Polygon::new(band, color.mix(0.2).filled())])
                .map_err(draw_error)?;
            let line: Vec<(f64, f64)> = points.iter().map(|&(x, m, _, _)| (x, m)).collect();
            chart
                .draw_series([PathElement::new(line, color.stroke_width(2))])
                .map_err(draw_error)?
                .label(label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        legend_and_present(&mut chart, &root)?;
    }
    Ok(svg)
}

/// A grouped bar chart as SVG: for each of the `bins` (labelled), one bar per series
/// (label, one value per bin), side by side, with a legend; `width` pixels wide and at
/// least `height` high.
pub fn grouped_bars(
    series: &[(String, Vec<f64>)],
    bins: &[String],
    title: &str,
    (x_label, y_label): (&str, &str),
    (width, height): (u32, u32),
) -> Result<String, FigureError> {
    if let Some((label, _)) = series.iter().find(|(_, v)| v.len() != bins.len()) {
        return Err(FigureError::Draw {
            why: format!("series {label:?} does not have one value per bin"),
        });
    }
    let top = series
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .fold(0.0, f64::max);
    let height = height.max(200 + 20 * series.len() as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        let n = bins.len();
        let mut chart = chart(
            &root,
            title,
            -0.5f64..(n as f64 - 0.5),
            0.0..top.max(1e-9) * 1.15,
        )?;
        draw_axes(&mut chart, (x_label, y_label), true)?;
        let width_of_bar = 0.8 / series.len().max(1) as f64;
        for (k, (label, values)) in series.iter().enumerate() {
            let color = Palette99::pick(k);
            let left = |b: usize| b as f64 - 0.4 + k as f64 * width_of_bar;
            chart
                .draw_series(values.iter().enumerate().map(|(b, &v)| {
                    Rectangle::new(
                        [(left(b), 0.0), (left(b) + width_of_bar, v)],
                        color.filled(),
                    )
                }))
                .map_err(draw_error)?
                .label(label.clone())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled())
                });
        }
        for (b, bin) in bins.iter().enumerate() {
            label_under(&root, chart.backend_coord(&(b as f64, 0.0)), bin)?;
        }
        legend_and_present(&mut chart, &root)?;
    }
    Ok(svg)
}

/// The PNG of `svg`, its text in the embedded font.
pub fn png(svg: &str) -> Result<Vec<u8>, FigureError> {
    let mut fonts = usvg::fontdb::Database::new();
    fonts.load_font_data(FONT.to_vec());
    fonts.set_sans_serif_family(FAMILY);
    let options = usvg::Options {
        font_family: FAMILY.into(),
        fontdb: Arc::new(fonts),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).map_err(draw_error)?;
    let size = tree.size().to_int_size();
    let mut pixmap =
        tiny_skia::Pixmap::new(size.width(), size.height()).ok_or_else(|| FigureError::Draw {
            why: "an empty figure".into(),
        })?;
    resvg::render(
        &tree,
        tiny_skia::Transform::identity(),
        &mut pixmap.as_mut(),
    );
    pixmap.encode_png().map_err(draw_error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_carries_rones_mark_and_stays_a_valid_png_and_svg() {
        assert_eq!(crc32(b"IEND"), 0xAE42_6082);
        let dir = tempfile::tempdir().unwrap();
        let svg = grouped_bars(
            &[("a".into(), vec![0.5, 0.5])],
            &["1".into(), "2".into()],
            "t",
            ("x", "y"),
            (300, 200),
        )
        .unwrap();
        let (svg_path, png_path) = write_figure(dir.path(), "f", &svg).unwrap();
        let png_bytes = std::fs::read(&png_path).unwrap();
        assert!(is_rones_png(&png_bytes));
        // Every chunk's CRC holds, and it still decodes.
        let mut at = 8;
        while at < png_bytes.len() {
            let length = u32::from_be_bytes(png_bytes[at..at + 4].try_into().unwrap()) as usize;
            let crc = u32::from_be_bytes(
                png_bytes[at + 8 + length..at + 12 + length]
                    .try_into()
                    .unwrap(),
            );
            assert_eq!(crc32(&png_bytes[at + 4..at + 8 + length]), crc);
            at += 12 + length;
        }
        // It decodes to the very pixels of the figure without the mark.
        let decoded = tiny_skia::Pixmap::decode_png(&png_bytes).unwrap();
        let unmarked = tiny_skia::Pixmap::decode_png(&png(&svg).unwrap()).unwrap();
        assert_eq!(decoded, unmarked);
        let written = std::fs::read_to_string(&svg_path).unwrap();
        assert!(written.starts_with(SVG_MARK));
        assert!(usvg::Tree::from_str(&written, &usvg::Options::default()).is_ok());
        // Drawn again: replaced. A file of the user's of that name: refused, kept.
        write_figure(dir.path(), "f", &svg).unwrap();
        std::fs::write(&png_path, "my picture").unwrap();
        assert!(write_figure(dir.path(), "f", &svg).is_err());
        assert_eq!(std::fs::read(&png_path).unwrap(), b"my picture");
    }

    #[test]
    fn a_band_plot_draws_every_curve_with_its_legend() {
        let curve = |label: &str, shift: f64| {
            let points = (0..20)
                .map(|i| {
                    let x = f64::from(i) * 1000.0;
                    let m = shift + (1.0 - libm::exp(-f64::from(i) / 5.0)) * 0.5;
                    (x, m, m - 0.05, m + 0.05)
                })
                .collect();
            (label.to_string(), points)
        };
        let curves = vec![curve("xNES", 0.1), curve("CMA-ES", 0.0)];
        let svg = band_plot(
            &curves,
            "Best so far",
            ("evaluations", "best performance"),
            (800, 500),
        )
        .unwrap();
        for label in [
            "xNES",
            "CMA-ES",
            "Best so far",
            "evaluations",
            "best performance",
        ] {
            assert!(svg.contains(label), "{label} missing");
        }
        assert!(svg.matches("<polygon").count() >= 2, "no bands");
        let image = tiny_skia::Pixmap::decode_png(&png(&svg).unwrap()).unwrap();
        assert_eq!((image.width(), image.height()), (800, 500));
    }

    #[test]
    fn grouped_bars_draw_one_bar_per_series_and_bin() {
        let bins: Vec<String> = (1..=3).map(|b| format!("{b}/3")).collect();
        let series = vec![
            ("a".to_string(), vec![0.2, 0.3, 0.5]),
            ("b".to_string(), vec![0.0, 0.5, 0.5]),
        ];
        let svg = grouped_bars(&series, &bins, "When", ("tenth", "fraction"), (600, 400)).unwrap();
        for text in ["1/3", "3/3", "When", "fraction", "a", "b"] {
            assert!(svg.contains(text), "{text} missing");
        }
        // The background, 6 bars, the legend's fill and border, and its 2 swatches.
        assert_eq!(svg.matches("<rect").count(), 1 + 6 + 2 + 2, "{svg}");
        let bad = vec![("a".to_string(), vec![0.2])];
        assert!(grouped_bars(&bad, &bins, "t", ("x", "y"), (100, 100)).is_err());
    }

    #[test]
    fn tukey_whiskers_stop_at_the_last_value_within_the_fences() {
        // Quartiles 2 and 4 (IQR 2): fences −1 and 7; 20 is an outlier, 7 is not.
        let b = TukeyBox::of(&[1.0, 2.0, 3.0, 4.0, 7.0, 20.0, 2.0, 3.0, 4.0]);
        assert_eq!((b.q1, b.median, b.q3), (2.0, 3.0, 4.0));
        assert_eq!((b.low, b.high), (1.0, 7.0));
        assert_eq!(b.outliers, [20.0]);
    }

    #[test]
    fn a_box_plot_draws_every_group_and_renders_with_its_text() {
        let plain =
            |label: &str, values: Vec<f64>| (label.to_string(), vec![(String::new(), values)]);
        let groups = vec![
            plain("xNES", vec![0.5, 0.55, 0.6, 0.52, 0.58, 0.1]),
            plain("CMA-ES", vec![0.4, 0.45, 0.5, 0.42]),
            plain("SSS", vec![0.3]),
        ];
        let svg = box_plot(&groups, "Performance", "best performance", (800, 500)).unwrap();
        for label in ["xNES", "CMA-ES", "SSS", "Performance", "best performance"] {
            assert!(svg.contains(label), "{label} missing");
        }
        // One filled box per group, and xNES's 0.1 drawn as an outlier.
        assert_eq!(svg.matches("<rect").count() - 1, 3, "{svg}");
        assert_eq!(svg.matches("<circle").count(), 1);
        let png = png(&svg).unwrap();
        let image = tiny_skia::Pixmap::decode_png(&png).unwrap();
        assert_eq!((image.width(), image.height()), (800, 500));
        // Dark pixels: axes, lines and text (the text alone adds thousands).
        let dark = image
            .pixels()
            .iter()
            .filter(|p| p.red() < 80 && p.green() < 80 && p.blue() < 80)
            .count();
        assert!(dark > 3000, "{dark} dark pixels");
        let empty = vec![plain("none", vec![])];
        assert!(box_plot(&empty, "t", "y", (100, 100)).is_err());
    }

    #[test]
    fn a_grouped_box_plot_colours_each_series_and_names_it_in_the_legend() {
        let category = |label: &str, shift: f64| {
            let boxes = ["SSS", "xNES"]
                .iter()
                .enumerate()
                .map(|(k, s)| {
                    let values = (0..5)
                        .map(|i| shift + k as f64 + f64::from(i) * 0.1)
                        .collect();
                    (s.to_string(), values)
                })
                .collect();
            (label.to_string(), boxes)
        };
        let categories = vec![category("F 0.0", 0.0), category("F 1.0", 0.5)];
        let svg = box_plot(&categories, "By F", "best performance", (800, 500)).unwrap();
        for text in ["F 0.0", "F 1.0", "SSS", "xNES", "By F"] {
            assert!(svg.contains(text), "{text} missing");
        }
        // The background, 4 boxes, the legend's fill and border, and its 2 swatches.
        assert_eq!(svg.matches("<rect").count(), 1 + 4 + 2 + 2, "{svg}");
        let sss = Palette99::pick(0).to_rgba();
        let colour = format!("#{:02X}{:02X}{:02X}", sss.0, sss.1, sss.2);
        assert!(
            svg.matches(&colour).count() >= 3,
            "{colour} is not SSS's fill"
        );
    }
}
