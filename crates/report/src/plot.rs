//! Plots: the cost matrix with the warping path (PNG or SVG), and the error histogram of the
//! paper's Fig. 2. Text uses a bundled DejaVu Sans font, so no system font library is needed.
use crate::ReportError as AppError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// The family the bundled font is registered under. plotters keeps its fonts in one
/// process-wide table; the name stays `sans-serif` because SVG output names the family and a
/// browser must find it.
pub const FONT_FAMILY: &str = "sans-serif";

/// Plot size in pixels.
pub const PLOT_SIZE: (u32, u32) = (900, 760);
/// A heat map shows at most this many cells per side (block-averaged above it): more is
/// invisible at this size and makes SVG files huge.
const MAX_CELLS_PNG: usize = 600;
const MAX_CELLS_SVG: usize = 150;

/// Registers the bundled font (idempotent); every plot calls it.
pub fn ensure_font() {
    register_font();
}

fn register_font() {
    REGISTER.call_once(|| {
        // The font is bundled and valid; a failure would only lose the labels.
        let _ = plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT);
    });
}

fn plot_err(file: &Path, e: impl std::fmt::Display) -> AppError {
    AppError::Plot {
        file: file.display().to_string(),
        message: e.to_string(),
    }
}

/// Viridis, sampled at 5 stops.
fn colormap(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let k = (t.floor() as usize).min(3);
    let u = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * u).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A plot's file format, named by the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PlotFormat {
    /// `.png`: a bitmap of [`PLOT_SIZE`].
    Png,
    /// `.svg`: vector graphics (heat maps block-averaged more coarsely).
    Svg,
}

impl PlotFormat {
    /// The format `path` names (`.png` or `.svg`, any case), or the error every plot function
    /// gives for it: commands call it before any work, so a bad name fails nothing half-written.
    pub fn of(path: &Path) -> Result<Self, AppError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(Self::Png),
            Some("svg") => Ok(Self::Svg),
            _ => Err(plot_err(path, "the plot file must end in .png or .svg")),
        }
    }
}

/// Renders to `path` (`.png` or `.svg`) through a temporary file, so a failure leaves nothing.
fn render(
    path: &Path,
    draw: impl Fn(DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
    draw_svg: impl Fn(DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
) -> Result<(), AppError> {
    register_font();
    match PlotFormat::of(path)? {
        PlotFormat::Png => {
            let dir = path
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            let tmp = viewsync_io::atomic::temp_builder(false)
                .suffix(".png")
                .tempfile_in(dir)
                .map_err(|e| plot_err(path, viewsync_io::atomic::without_temp_path(e)))?;
            {
                let root = BitMapBackend::new(tmp.path(), PLOT_SIZE).into_drawing_area();
                draw(root.clone()).map_err(|e| plot_err(path, e))?;
                root.present().map_err(|e| plot_err(path, e))?;
            }
            tmp.persist(path).map_err(|e| plot_err(path, e.error))?;
            Ok(())
        }
        PlotFormat::Svg => {
            let mut s = String::new();
            {
                let root = SVGBackend::with_string(&mut s, PLOT_SIZE).into_drawing_area();
                draw_svg(root.clone()).map_err(|e| plot_err(path, e))?;
                root.present().map_err(|e| plot_err(path, e))?;
            }
            viewsync_io::atomic::write_bytes(path, s.as_bytes())?;
            Ok(())
        }
    }
}

/// What the heat map shows.
pub struct Heatmap<'a> {
    /// Title.
    pub title: String,
    /// `n × m` local costs, row-major (rows = frames of A).
    pub costs: &'a [f64],
    /// Rows.
    pub n: usize,
    /// Columns.
    pub m: usize,
    /// The warping path `(i, j)`.
    pub path: &'a [(usize, usize)],
    /// Optional true B time of each frame of A.
    pub truth: Option<&'a [f64]>,
}

fn draw_heatmap<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, h: &Heatmap, max_cells: usize) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (n, m) = (h.n, h.m);
    let bi = n.div_ceil(max_cells).max(1);
    let bj = m.div_ceil(max_cells).max(1);
    let (rn, rm) = (n.div_ceil(bi), m.div_ceil(bj));
    let mut blocks = vec![0.0; rn * rm];
    let mut counts = vec![0.0; rn * rm];
    for i in 0..n {
        for j in 0..m {
            let v = h.costs[i * m + j];
            if v.is_finite() {
                blocks[(i / bi) * rm + j / bj] += v;
                counts[(i / bi) * rm + j / bj] += 1.0;
            }
        }
    }
    // Log scale: costs span orders of magnitude, and the valley of the true path is what matters.
    let logs: Vec<f64> = blocks
        .iter()
        .zip(&counts)
        .map(|(s, c)| {
            if *c > 0.0 {
                (s / c).max(1e-300).log10()
            } else {
                f64::NAN
            }
        })
        .collect();
    let mut finite: Vec<f64> = logs.iter().copied().filter(|v| v.is_finite()).collect();
    finite.sort_by(f64::total_cmp);
    let (lo, hi) = if finite.is_empty() {
        (0.0, 1.0)
    } else {
        (
            finite[finite.len() / 100],
            finite[finite.len() - 1 - finite.len() / 100],
        )
    };
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut chart = ChartBuilder::on(&root)
        .caption(&h.title, (FONT_FAMILY, 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(0f64..m as f64, n as f64..0f64)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("frame of B")
        .y_desc("frame of A")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT_FAMILY, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series((0..rn).flat_map(|r| (0..rm).map(move |c| (r, c))).map(|(r, c)| {
            let v = logs[r * rm + c];
            let color = if v.is_finite() {
                colormap((v - lo) / span)
            } else {
                RGBColor(200, 200, 200)
            };
            Rectangle::new(
                [
                    ((c * bj) as f64, (r * bi) as f64),
                    (((c + 1) * bj).min(m) as f64, ((r + 1) * bi).min(n) as f64),
                ],
                color.filled(),
            )
        }))
        .map_err(|e| e.to_string())?;
    if let Some(t) = h.truth {
        chart
            .draw_series(LineSeries::new(
                t.iter().enumerate().map(|(i, &b)| (b + 0.5, i as f64 + 0.5)),
                WHITE.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("ground truth")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], WHITE.stroke_width(2)));
    }
    chart
        .draw_series(LineSeries::new(
            h.path.iter().map(|&(i, j)| (j as f64 + 0.5, i as f64 + 0.5)),
            RED.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("warping path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT_FAMILY, 14))
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Writes the cost-matrix heat map with the path.
pub fn heatmap(path: &Path, h: &Heatmap) -> Result<(), AppError> {
    render(
        path,
        |root| draw_heatmap(root, h, MAX_CELLS_PNG),
        |root| draw_heatmap(root, h, MAX_CELLS_SVG),
    )
}

fn draw_histogram<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, errors: &[f64]) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    // Integer-frame bins, as the paper's Fig. 2: bin k holds errors that round to k.
    let bins: Vec<u32> = errors.iter().map(|e| e.round().max(0.0) as u32).collect();
    let max_bin = bins.iter().copied().max().unwrap_or(0).max(5);
    let mut counts = vec![0u32; max_bin as usize + 1];
    for b in &bins {
        counts[*b as usize] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT_FAMILY, 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d((0u32..max_bin).into_segmented(), 0u32..top + top / 10 + 1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc("error (frames)")
        .y_desc("frames of A")
        .label_style((FONT_FAMILY, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(
            Histogram::vertical(&chart)
                .style(RGBColor(59, 82, 139).filled())
                .margin(2)
                .data(bins.iter().map(|&b| (b, 1))),
        )
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Writes the histogram of per-frame errors (the paper's Fig. 2).
pub fn histogram(path: &Path, title: &str, errors: &[f64]) -> Result<(), AppError> {
    render(
        path,
        |root| draw_histogram(root, title, errors),
        |root| draw_histogram(root, title, errors),
    )
}

/// Draws a confusion matrix: rows = true labels, columns = predicted, each cell shaded by the
/// share of its row and printed with its count.
fn draw_confusion<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    labels: &[String],
    counts: &[Vec<usize>],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (w, h) = root.dim_in_pixel();
    let k = labels.len().max(1) as i32;
    let (left, top) = (215i32, 90i32);
    let cell = ((w as i32 - left - 20).min(h as i32 - top - 20) / k).max(8);
    root.draw_text(title, &(FONT_FAMILY, 22).into_font().color(&BLACK), (12, 10))
        .map_err(|e| e.to_string())?;
    root.draw_text("predicted →", &(FONT_FAMILY, 15).into_font().color(&BLACK), (left, 40))
        .map_err(|e| e.to_string())?;
    root.draw_text("true ↓", &(FONT_FAMILY, 15).into_font().color(&BLACK), (12, 60))
        .map_err(|e| e.to_string())?;
    let label_size = (cell as f64 * 0.45).clamp(9.0, 15.0);
    for (i, l) in labels.iter().enumerate() {
        let y = top + i as i32 * cell + cell / 2 - label_size as i32 / 2;
        root.draw_text(l, &(FONT_FAMILY, label_size).into_font().color(&BLACK), (12, y))
            .map_err(|e| e.to_string())?;
        // Column headings: the row's index (as in the text table), keyed by the row labels.
        let x = left + i as i32 * cell + cell / 2 - 4;
        root.draw_text(
            &i.to_string(),
            &(FONT_FAMILY, label_size).into_font().color(&BLACK),
            (x, top - 22),
        )
        .map_err(|e| e.to_string())?;
        root.draw_text(
            &i.to_string(),
            &(FONT_FAMILY, label_size).into_font().color(&BLACK),
            (left - 26, y),
        )
        .map_err(|e| e.to_string())?;
    }
    for (i, row) in counts.iter().enumerate() {
        let total: usize = row.iter().sum();
        for (j, &c) in row.iter().enumerate() {
            let share = if total > 0 { c as f64 / total as f64 } else { 0.0 };
            let (x0, y0) = (left + j as i32 * cell, top + i as i32 * cell);
            let colour = if c == 0 {
                RGBColor(245, 245, 245)
            } else if i == j {
                RGBColor(
                    (255.0 - 200.0 * share) as u8,
                    (255.0 - 90.0 * share) as u8,
                    (255.0 - 200.0 * share) as u8,
                )
            } else {
                RGBColor(255, (255.0 - 200.0 * share) as u8, (255.0 - 200.0 * share) as u8)
            };
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + cell - 1, y0 + cell - 1)],
                colour.filled(),
            ))
            .map_err(|e| e.to_string())?;
            if c > 0 {
                root.draw_text(
                    &c.to_string(),
                    &(FONT_FAMILY, label_size).into_font().color(&BLACK),
                    (x0 + cell / 2 - 4, y0 + cell / 2 - label_size as i32 / 2),
                )
                .map_err(|e| e.to_string())?;
            }
        }
    }
    Ok(())
}

/// Writes a confusion matrix as `.png` or `.svg` (`viewsync recognize --plot`).
pub fn confusion(path: &Path, title: &str, labels: &[String], counts: &[Vec<usize>]) -> Result<(), AppError> {
    render(
        path,
        |root| draw_confusion(root, title, labels, counts),
        |root| draw_confusion(root, title, labels, counts),
    )
}
