//! Pictures: workspace slices, dexterity maps, main-effects plots, time series and a training
//! profile's phases (thresholds as bands, phase starts named), as SVG or PNG (plotters),
//! chosen by the file's extension.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Where to look for a TrueType font for the labels (the `TRISLIDE_FONT` environment
/// variable first).
const FONT_PATHS: [&str; 5] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Loads and registers the labels' font once.
fn ensure_font() -> Result<()> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            let candidates = std::env::var("TRISLIDE_FONT")
                .ok()
                .into_iter()
                .chain(FONT_PATHS.iter().map(|s| (*s).to_owned()));
            for path in candidates {
                if let Ok(bytes) = std::fs::read(&path) {
                    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                    if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                        .is_ok()
                    {
                        return Ok(());
                    }
                }
            }
            Err(
                "plots need a TrueType font for their labels: install fonts-dejavu-core, or \
                 set TRISLIDE_FONT to a .ttf file"
                    .into(),
            )
        })
        .clone()
        .map_err(|e| anyhow!(e))
}

/// Something that can draw itself on any plotters backend.
pub trait Figure {
    /// Draws on `area`.
    ///
    /// # Errors
    /// When drawing fails.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Renders `figure` to `path` (`.svg` or `.png`) at `size` pixels.
///
/// # Errors
/// For another extension, a missing font, or a drawing or file error.
pub fn render(path: &Path, size: (u32, u32), figure: &impl Figure) -> Result<()> {
    ensure_font()?;
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let fail = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    match extension.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            figure.draw(&root)?;
            root.present().map_err(|e| fail(&e))?;
        }
        Some("png") => {
            let mut rgb = vec![0; 3 * size.0 as usize * size.1 as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                figure.draw(&root)?;
                root.present().map_err(|e| fail(&e))?;
            }
            write_png(path, size, &rgb).map_err(|e| fail(&e))?;
        }
        _ => bail!(
            "{}: a picture's file name must end in .svg or .png",
            path.display()
        ),
    }
    Ok(())
}

/// Writes 8-bit RGB pixels (`size` = width, height; rows from the top) as a PNG file.
fn write_png(path: &Path, size: (u32, u32), rgb: &[u8]) -> Result<()> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, size.0, size.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
}

/// Turns a plotters drawing error into an anyhow error.
pub fn drawing<T, E: std::error::Error + Send + Sync + 'static>(
    r: std::result::Result<T, DrawingAreaErrorKind<E>>,
) -> Result<T> {
    r.map_err(|e| anyhow!("drawing failed: {e}"))
}

/// A figure's page: `area` filled white with `title` along its top; the area below it.
///
/// # Errors
/// When the backend cannot draw.
pub fn titled_page<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    drawing(area.fill(&WHITE))?;
    let (top, body) = area.split_vertically(40);
    drawing(top.titled(title, ("sans-serif", 22)))?;
    Ok(body)
}

/// A colour from green (1) through yellow to red (0), for values in [0, 1].
#[must_use]
pub fn green_to_red(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let r = (255.0 * (2.0 * (1.0 - t)).min(1.0)) as u8;
    let g = (200.0 * (2.0 * t).min(1.0)) as u8;
    RGBColor(r, g, 40)
}

/// One panel of points: a title, axis labels, the points `(u, v, value)` and the cell size.
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// Cell centres and their value in [0, 1] (for the colour; NaN draws the cell grey, for
    /// "outside the workspace"), in axis units.
    pub cells: Vec<(f64, f64, f64)>,
    /// Cell size, axis units.
    pub cell: f64,
    /// Per cell, whether it lies outside the region of interest (drawn faded); empty when
    /// none does.
    pub outside: Vec<bool>,
}

/// Panels of filled cells on a grid of `columns` columns.
pub struct PanelGrid {
    /// Title of the whole picture.
    pub title: String,
    /// The panels.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// What the colour means, shown under the title.
    pub legend: String,
}

impl Figure for PanelGrid {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        drawing(area.fill(&WHITE))?;
        let (top, body) = area.split_vertically(60);
        drawing(top.titled(&self.title, ("sans-serif", 22)))?;
        drawing(top.draw_text(
            &self.legend,
            &("sans-serif", 14).into_text_style(&top),
            (10, 40),
        ))?;
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        let areas = body.split_evenly((rows, columns));
        for (panel, a) in self.panels.iter().zip(areas) {
            draw_panel(&a, panel)?;
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(u, v, _) in &panel.cells {
        x0 = x0.min(u);
        x1 = x1.max(u);
        y0 = y0.min(v);
        y1 = y1.max(v);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    let pad = panel.cell;
    let mut chart = drawing(
        ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), (y0 - pad)..(y1 + pad)),
    )?;
    drawing(
        chart
            .configure_mesh()
            .x_desc(&panel.x_label)
            .y_desc(&panel.y_label)
            .light_line_style(WHITE)
            .draw(),
    )?;
    let h = panel.cell / 2.0;
    drawing(
        chart.draw_series(panel.cells.iter().enumerate().map(|(k, &(u, v, t))| {
            let mut colour = if t.is_nan() {
                RGBColor(215, 215, 215)
            } else {
                green_to_red(t)
            };
            if panel.outside.get(k).copied().unwrap_or(false) {
                let fade = |c: u8| (f64::from(c) * 0.35 + 255.0 * 0.65) as u8;
                colour = RGBColor(fade(colour.0), fade(colour.1), fade(colour.2));
            }
            Rectangle::new([(u - h, v - h), (u + h, v + h)], colour.filled())
        })),
    )?;
    if panel.cells.is_empty() {
        drawing(area.draw_text(
            "no reachable point",
            &("sans-serif", 14).into_text_style(area),
            (60, 60),
        ))?;
    }
    Ok(())
}

/// One factor's panel of a main-effects plot: its label and `(level label, mean)` pairs
/// (`None` where no run at that level is valid).
pub type EffectPanel = (String, Vec<(String, Option<f64>)>);

/// A Minitab-style main-effects plot: one panel per factor, the mean response at each
/// level joined by lines, and the grand mean dashed across every panel.
pub struct MainEffects {
    /// Title of the picture.
    pub title: String,
    /// Response name for the vertical axis.
    pub response: String,
    /// One panel per factor.
    pub factors: Vec<EffectPanel>,
    /// The grand mean.
    pub grand_mean: f64,
}

impl Figure for MainEffects {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled_page(area, &self.title)?;
        let means: Vec<f64> = self
            .factors
            .iter()
            .flat_map(|(_, l)| l.iter().filter_map(|(_, m)| *m))
            .chain(std::iter::once(self.grand_mean))
            .collect();
        let lo = means.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let pad = ((hi - lo) * 0.1).max(1e-3);
        let panels = body.split_evenly((1, self.factors.len().max(1)));
        for (i, ((name, levels), a)) in self.factors.iter().zip(panels).enumerate() {
            let n = levels.len().max(1);
            let mut chart = drawing(
                ChartBuilder::on(&a)
                    .caption(name, ("sans-serif", 16))
                    .margin(8)
                    .x_label_area_size(30)
                    .y_label_area_size(if i == 0 { 55 } else { 10 })
                    .build_cartesian_2d(-0.5..(n as f64 - 0.5), (lo - pad)..(hi + pad)),
            )?;
            let labels: Vec<String> = levels.iter().map(|(l, _)| l.clone()).collect();
            let level_label = |x: &f64| {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 {
                    labels.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            };
            let blank = |_: &f64| String::new();
            let mut mesh = chart.configure_mesh();
            mesh.x_labels(n)
                .x_label_formatter(&level_label)
                .disable_x_mesh()
                .light_line_style(RGBColor(235, 235, 235));
            if i == 0 {
                mesh.y_desc(&self.response);
            } else {
                mesh.y_label_formatter(&blank);
            }
            drawing(mesh.draw())?;
            let grand = self.grand_mean;
            drawing(chart.draw_series(DashedLineSeries::new(
                [(-0.5, grand), (n as f64 - 0.5, grand)],
                6,
                4,
                RGBColor(150, 150, 150).stroke_width(1),
            )))?;
            let points: Vec<(f64, f64)> = levels
                .iter()
                .enumerate()
                .filter_map(|(k, (_, m))| m.map(|m| (k as f64, m)))
                .collect();
            drawing(chart.draw_series(LineSeries::new(points.clone(), BLUE.stroke_width(2))))?;
            drawing(chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, BLUE.filled()))))?;
        }
        Ok(())
    }
}

/// One panel of lines against time.
pub struct SeriesPanel {
    /// Title above the panel.
    pub title: String,
    /// Vertical axis label (with its unit).
    pub y_label: String,
    /// Named series of `(t, value)` points.
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

/// Panels of time series stacked one above the other.
pub struct TimeSeries {
    /// Title of the whole picture.
    pub title: String,
    /// The panels, top to bottom.
    pub panels: Vec<SeriesPanel>,
}

/// Six distinguishable line colours (the three slideways, then the three legs).
const SERIES_COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

impl Figure for TimeSeries {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled_page(area, &self.title)?;
        let areas = body.split_evenly((self.panels.len().max(1), 1));
        for (panel, a) in self.panels.iter().zip(areas) {
            let points = panel.series.iter().flat_map(|(_, p)| p.iter());
            let (mut t0, mut t1, mut y0, mut y1) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for &(t, y) in points.filter(|(t, y)| t.is_finite() && y.is_finite()) {
                t0 = t0.min(t);
                t1 = t1.max(t);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
            if !t0.is_finite() {
                (t0, t1, y0, y1) = (0.0, 1.0, -1.0, 1.0);
            }
            if t1 <= t0 {
                t1 = t0 + 1.0;
            }
            let pad = ((y1 - y0) * 0.05).max(1e-9);
            let mut chart = drawing(
                ChartBuilder::on(&a)
                    .caption(&panel.title, ("sans-serif", 16))
                    .margin(8)
                    .x_label_area_size(30)
                    .y_label_area_size(70)
                    .build_cartesian_2d(t0..t1, (y0 - pad)..(y1 + pad)),
            )?;
            drawing(
                chart
                    .configure_mesh()
                    .x_desc("t (s)")
                    .y_desc(&panel.y_label)
                    .draw(),
            )?;
            for (k, (name, points)) in panel.series.iter().enumerate() {
                let colour = SERIES_COLOURS[k % SERIES_COLOURS.len()];
                let line = points
                    .iter()
                    .copied()
                    .filter(|(t, y)| t.is_finite() && y.is_finite());
                drawing(chart.draw_series(LineSeries::new(line, colour.stroke_width(2))))?
                    .label(name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
                    });
            }
            drawing(
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw(),
            )?;
        }
        Ok(())
    }
}

/// A marked design on a front plot: its label, its objective values, whether it is feasible.
pub struct Marked {
    /// Its label in the legend.
    pub label: String,
    /// Its value of each objective, in the front's order.
    pub values: Vec<f64>,
    /// Whether it meets every requirement (drawn hollow when not).
    pub feasible: bool,
}

/// A Pareto front drawn pairwise: one panel per pair of objectives, the front's designs as
/// dots and the marked designs as large symbols.
pub struct FrontPlot {
    /// Title of the whole picture.
    pub title: String,
    /// The objectives' names (with "max" or "min").
    pub names: Vec<String>,
    /// The front's designs, each its objective values.
    pub designs: Vec<Vec<f64>>,
    /// Designs to mark (the paper's optima).
    pub marked: Vec<Marked>,
}

/// The colours of the marked designs: the series' red, green and purple.
const MARK_COLOURS: [RGBColor; 3] = [SERIES_COLOURS[3], SERIES_COLOURS[2], SERIES_COLOURS[4]];

impl Figure for FrontPlot {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled_page(area, &self.title)?;
        let m = self.names.len();
        let pairs: Vec<(usize, usize)> = if m == 1 {
            vec![(0, 0)]
        } else {
            (0..m)
                .flat_map(|a| (a + 1..m).map(move |b| (a, b)))
                .collect()
        };
        let columns = (pairs.len() as f64).sqrt().ceil() as usize;
        let rows = pairs.len().div_ceil(columns);
        let areas = body.split_evenly((rows, columns));
        for (&(a, b), panel) in pairs.iter().zip(areas) {
            let range = |k: usize| {
                let values = self
                    .designs
                    .iter()
                    .map(|d| d[k])
                    .chain(self.marked.iter().map(|d| d.values[k]))
                    .filter(|v| v.is_finite());
                let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
                if !lo.is_finite() {
                    return (0.0, 1.0);
                }
                let pad = ((hi - lo) * 0.06).max(1e-9 + lo.abs() * 1e-3);
                (lo - pad, hi + pad)
            };
            let ((x0, x1), (y0, y1)) = (range(a), range(b));
            let mut chart = drawing(
                ChartBuilder::on(&panel)
                    .margin(10)
                    .x_label_area_size(36)
                    .y_label_area_size(64)
                    .build_cartesian_2d(x0..x1, y0..y1),
            )?;
            drawing(
                chart
                    .configure_mesh()
                    .x_desc(&self.names[a])
                    .y_desc(&self.names[b])
                    .draw(),
            )?;
            let front = self
                .designs
                .iter()
                .filter(|d| d[a].is_finite() && d[b].is_finite())
                .map(|d| Circle::new((d[a], d[b]), 3, RGBColor(31, 119, 180).filled()));
            drawing(chart.draw_series(front))?
                .label(format!("front ({} designs)", self.designs.len()))
                .legend(|(x, y)| Circle::new((x + 8, y), 3, RGBColor(31, 119, 180).filled()));
            for (k, mark) in self.marked.iter().enumerate() {
                let (u, v) = (mark.values[a], mark.values[b]);
                if !(u.is_finite() && v.is_finite()) {
                    continue;
                }
                let colour = MARK_COLOURS[k % MARK_COLOURS.len()];
                let style = if mark.feasible {
                    colour.filled()
                } else {
                    colour.stroke_width(2)
                };
                let label = if mark.feasible {
                    mark.label.clone()
                } else {
                    format!("{} (infeasible)", mark.label)
                };
                drawing(chart.draw_series(std::iter::once(TriangleMarker::new((u, v), 9, style))))?
                    .label(label)
                    .legend(move |(x, y)| TriangleMarker::new((x + 8, y), 6, style));
            }
            drawing(
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 12))
                    .draw(),
            )?;
        }
        Ok(())
    }
}

/// A line on a [`PhasePanel`]: its name, its points `(t, value)`, its colour (an index into
/// the series colours) and whether it is dashed.
pub struct Trace {
    /// Its name in the legend.
    pub name: String,
    /// Its points, time increasing.
    pub points: Vec<(f64, f64)>,
    /// The colour's index.
    pub colour: usize,
    /// Drawn dashed (the perceived traces are solid, what the machine does dashed).
    pub dashed: bool,
}

/// One panel of a [`PhasePlot`].
pub struct PhasePanel {
    /// Title above the panel.
    pub title: String,
    /// The vertical axis's unit.
    pub y_label: String,
    /// Its lines.
    pub traces: Vec<Trace>,
    /// A threshold drawn as a shaded band `±band` about `centre` (below it nothing is felt).
    pub band: Option<f64>,
    /// Where the band is centred (0, or g for the vertical specific force).
    pub centre: f64,
    /// The smallest span of the vertical axis: noise stays flat instead of filling the panel.
    pub min_span: f64,
}

/// Panels over a common time axis with a profile's phases marked: each phase's start drawn as
/// a vertical line in every panel and named above the first.
pub struct PhasePlot {
    /// Title of the whole picture.
    pub title: String,
    /// Each phase's start (s) and name.
    pub phases: Vec<(f64, String)>,
    /// The panels, top to bottom.
    pub panels: Vec<PhasePanel>,
}

/// At most about `2 · buckets` points of `points`: each bucket's first, lowest and highest,
/// so that peaks survive.
fn thin(points: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    let size = points.len().div_ceil(buckets.max(1)).max(1);
    if size <= 2 {
        return points.to_vec();
    }
    let mut out = Vec::with_capacity(3 * buckets);
    for chunk in points.chunks(size) {
        let low = chunk
            .iter()
            .copied()
            .fold(chunk[0], |m, p| if p.1 < m.1 { p } else { m });
        let high = chunk
            .iter()
            .copied()
            .fold(chunk[0], |m, p| if p.1 > m.1 { p } else { m });
        let (a, b) = if low.0 <= high.0 {
            (low, high)
        } else {
            (high, low)
        };
        out.push(chunk[0]);
        out.push(a);
        out.push(b);
    }
    if let Some(last) = points.last() {
        out.push(*last);
    }
    out
}

impl Figure for PhasePlot {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled_page(area, &self.title)?;
        let areas = body.split_evenly((self.panels.len().max(1), 1));
        let all = self
            .panels
            .iter()
            .flat_map(|p| p.traces.iter().flat_map(|t| t.points.iter()));
        let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(t, _) in all.filter(|(t, y)| t.is_finite() && y.is_finite()) {
            t0 = t0.min(t);
            t1 = t1.max(t);
        }
        if !t0.is_finite() {
            (t0, t1) = (0.0, 1.0);
        }
        if t1 <= t0 {
            t1 = t0 + 1.0;
        }
        for (index, (panel, a)) in self.panels.iter().zip(areas).enumerate() {
            let values = panel
                .traces
                .iter()
                .flat_map(|t| t.points.iter().map(|p| p.1))
                .filter(|v| v.is_finite());
            let (mut y0, mut y1) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v), h.max(v))
            });
            let empty = !y0.is_finite() || (y1 - y0).abs() < 1e-6 * (1.0 + y0.abs());
            if !y0.is_finite() {
                (y0, y1) = (panel.centre, panel.centre);
            }
            if let Some(b) = panel.band {
                y0 = y0.min(panel.centre - b);
                y1 = y1.max(panel.centre + b);
            }
            let span = (y1 - y0).max(panel.min_span);
            let middle = 0.5 * (y0 + y1);
            let top_room = if index == 0 { 0.8 } else { 0.55 };
            let (y0, y1) = (middle - 0.55 * span, middle + top_room * span);
            let title = if empty {
                format!("{} (none)", panel.title)
            } else {
                panel.title.clone()
            };
            let mut chart = drawing(
                ChartBuilder::on(&a)
                    .caption(&title, ("sans-serif", 16))
                    .margin(8)
                    .x_label_area_size(30)
                    .y_label_area_size(70)
                    .build_cartesian_2d(t0..t1, y0..y1),
            )?;
            // Tick labels with the decimals the span needs, and never "-0.0".
            let decimals = (1.0 - (y1 - y0).log10().floor()).clamp(0.0, 6.0) as usize;
            let tiny = (y1 - y0) * 1e-9;
            let label = move |v: &f64| {
                let v = if v.abs() < tiny { 0.0 } else { *v };
                format!("{v:.decimals$}")
            };
            let mut mesh = chart.configure_mesh();
            mesh.x_desc("t (s)")
                .y_desc(&panel.y_label)
                .y_label_formatter(&label)
                .light_line_style(WHITE);
            if empty {
                mesh.y_labels(0);
            }
            drawing(mesh.draw())?;
            if let Some(b) = panel.band {
                drawing(chart.draw_series(std::iter::once(Rectangle::new(
                    [(t0, panel.centre - b), (t1, panel.centre + b)],
                    RGBColor(200, 200, 200).mix(0.35).filled(),
                ))))?
                .label("threshold (not felt inside)")
                .legend(|(x, y)| {
                    Rectangle::new(
                        [(x, y - 5), (x + 16, y + 5)],
                        RGBColor(200, 200, 200).mix(0.6).filled(),
                    )
                });
            }
            // The phases: a line at each start, its name above the first panel.
            for (k, (start, name)) in self.phases.iter().enumerate() {
                drawing(chart.draw_series(std::iter::once(PathElement::new(
                    vec![(*start, y0), (*start, y1)],
                    RGBColor(120, 120, 120).stroke_width(1),
                ))))?;
                if index == 0 {
                    // Inside the panel's top edge, alternating two rows so neighbours do not
                    // overlap.
                    let (x, y) = chart.backend_coord(&(*start, y1));
                    let drop = if k % 2 == 0 { 3 } else { 18 };
                    let (ox, oy) = a.get_base_pixel();
                    drawing(a.draw_text(
                        name,
                        &("sans-serif", 13).into_text_style(&a).color(&BLACK),
                        (x - ox + 3, y - oy + drop),
                    ))?;
                }
            }
            for trace in &panel.traces {
                let colour = SERIES_COLOURS[trace.colour % SERIES_COLOURS.len()];
                let points: Vec<(f64, f64)> = thin(
                    &trace
                        .points
                        .iter()
                        .copied()
                        .filter(|(t, y)| t.is_finite() && y.is_finite())
                        .collect::<Vec<_>>(),
                    1500,
                );
                let drawn = if trace.dashed {
                    drawing(chart.draw_series(DashedLineSeries::new(
                        points,
                        8,
                        5,
                        colour.stroke_width(2),
                    )))?
                } else {
                    drawing(chart.draw_series(LineSeries::new(points, colour.stroke_width(2))))?
                };
                drawn.label(trace.name.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
                });
            }
            drawing(
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw(),
            )?;
        }
        Ok(())
    }
}
