//! spacehil's figures, as PNG and SVG: the end-effector errors of runs against time with
//! the thresholds (Fig. 4 of *Design of a versatile space manipulator functional
//! engineering simulator for IOS*), a histogram of settle times (both for a campaign), and
//! panels of time series (`spacehil log plot`).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

mod timing;
pub use timing::{plot_timing, TimingSeries};

/// One run's error series `[t_s, axial_m, normal_m, attitude_deg]`, its verdict and its
/// settle time [s] (None when it did not settle).
pub struct RunSeries {
    pub points: Vec<[f64; 4]>,
    pub success: bool,
    pub settle_time_s: Option<f64>,
    /// The faults injected: `(begin_s, end_s, what)`, shaded on a single run's plot.
    pub faults: Vec<(f64, f64, String)>,
}

/// Eq. 7's criterion, as the plots mark it: tolerances and the settle-by time.
#[derive(Clone, Copy, Debug)]
pub struct Criterion {
    pub position_m: f64,
    pub attitude_deg: f64,
    pub settle_by_s: f64,
}

const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);
const ORANGE: RGBColor = RGBColor(230, 100, 0);
const GREEN: RGBColor = RGBColor(44, 160, 44);
const GREY: RGBColor = RGBColor(90, 90, 90);
/// The shades of injected faults' intervals, in turn.
const FAULT_SHADES: [RGBColor; 3] = [
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// The 5th, 50th and 95th percentiles of `|column|` across the runs at each sample (the
/// runs of a campaign share their sample times); samples only some runs reached are left
/// out.
fn envelope(runs: &[RunSeries], column: usize, floor: f64) -> Vec<(f64, f64, f64, f64)> {
    let samples = runs.iter().map(|r| r.points.len()).min().unwrap_or(0);
    let mut values = Vec::with_capacity(runs.len());
    (0..samples)
        .map(|i| {
            values.clear();
            values.extend(runs.iter().map(|r| r.points[i][column].abs().max(floor)));
            values.sort_by(f64::total_cmp);
            let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
            (runs[0].points[i][0], at(0.05), at(0.5), at(0.95))
        })
        .collect()
}

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Why a figure could not be drawn.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PlotError {
    /// No TrueType font for the labels (what to install is in the text).
    NoFont(String),
    /// Drawing or writing `file` failed.
    Draw { file: PathBuf, error: String },
}

impl std::fmt::Display for PlotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlotError::NoFont(m) => f.write_str(m),
            PlotError::Draw { file, error } => write!(f, "{}: {error}", file.display()),
        }
    }
}

impl std::error::Error for PlotError {}

type Result<T> = std::result::Result<T, PlotError>;

/// Registers a TrueType font for the plots' text: `SPACEHIL_FONT`, else a system one.
fn font() -> Result<()> {
    static FONT: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<String> = std::env::var("SPACEHIL_FONT")
            .into_iter()
            .chain(FONT_PATHS.iter().map(|s| s.to_string()))
            .collect();
        for p in &candidates {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(format!(
            "no TrueType font found for the plot labels (looked at {}); install fonts-dejavu-core or set SPACEHIL_FONT=/path/to/font.ttf",
            FONT_PATHS.join(", ")
        ))
    })
    .clone()
    .map_err(PlotError::NoFont)
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

struct Panel<'a> {
    label: &'a str,
    column: usize,
    threshold: f64,
    unit: &'a str,
    floor: f64,
}

fn draw_errors<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    runs: &[RunSeries],
    criterion: Criterion,
    title: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let whose = if runs.len() == 1 { "" } else { " of every run" };
    let root = root.titled(
        &format!("End-effector errors{whose} (log scale) — {title}"),
        ("sans-serif", 22),
    )?;
    let panels = [
        Panel {
            label: "|e_axial| [m]",
            column: 1,
            threshold: criterion.position_m,
            unit: "m",
            floor: 1e-5,
        },
        Panel {
            label: "e_normal [m]",
            column: 2,
            threshold: criterion.position_m,
            unit: "m",
            floor: 1e-5,
        },
        Panel {
            label: "e_att [deg]",
            column: 3,
            threshold: criterion.attitude_deg,
            unit: "deg",
            floor: 1e-3,
        },
    ];
    let t_max = runs
        .iter()
        .flat_map(|r| r.points.last().map(|p| p[0]))
        .fold(1.0, f64::max);
    let settle_by = criterion.settle_by_s;
    let single = match runs {
        [r] => Some(r),
        _ => None,
    };
    let failed = runs.iter().filter(|r| !r.success).count();
    let areas = root.split_evenly((3, 1));
    for (area, p) in areas.iter().zip(&panels) {
        let y_max = runs
            .iter()
            .flat_map(|r| r.points.iter().map(|x| x[p.column].abs()))
            .fold(p.threshold * 2.0, f64::max)
            * 1.5;
        // Room on the right so that the last time label is not cut.
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .margin_right(28)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_max, (p.floor..y_max).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(p.label)
            .label_style(("sans-serif", 14))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        // Under the lines: each injected fault's interval, shaded, named in the legend.
        for (i, (begin, end, what)) in single.iter().flat_map(|r| &r.faults).enumerate() {
            let shade = FAULT_SHADES[i % FAULT_SHADES.len()];
            let band = Rectangle::new([(*begin, p.floor), (*end, y_max)], shade.mix(0.18).filled());
            let shown = chart.draw_series(std::iter::once(band))?;
            if p.column == 1 {
                shown.label(format!("fault: {what}")).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], shade.mix(0.35).filled())
                });
            }
        }
        // Passed runs first and faint, failed ones on top in red.
        for r in runs
            .iter()
            .filter(|r| r.success)
            .chain(runs.iter().filter(|r| !r.success))
        {
            let color = match (r.success, single.is_some()) {
                (_, true) => BLUE.mix(1.0),
                (true, false) => BLUE.mix(0.25),
                (false, false) => RED.mix(0.8),
            };
            chart.draw_series(LineSeries::new(
                r.points
                    .iter()
                    .map(|x| (x[0], x[p.column].abs().max(p.floor))),
                color.stroke_width(1),
            ))?;
        }
        if failed > 0 && single.is_none() {
            chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
                .label(format!("failed runs ({failed})"))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
        }
        if runs.len() >= 5 {
            draw_envelope(&mut chart, runs, p)?;
        }
        chart
            .draw_series(LineSeries::new(
                [(0.0, p.threshold), (t_max, p.threshold)],
                ORANGE.stroke_width(2),
            ))?
            .label(format!("Eq. 7 tolerance {} {}", p.threshold, p.unit))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], ORANGE.stroke_width(2)));
        if settle_by <= t_max {
            chart
                .draw_series(DashedLineSeries::new(
                    [(settle_by, p.floor), (settle_by, y_max)],
                    6,
                    4,
                    ORANGE.stroke_width(2),
                ))?
                .label(format!("settle by {settle_by} s"))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], ORANGE));
        }
        if let Some(t) = single.and_then(|r| r.settle_time_s) {
            chart
                .draw_series(LineSeries::new(
                    [(t, p.floor), (t, y_max)],
                    GREEN.stroke_width(2),
                ))?
                .label(format!("settled at {t:.2} s"))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], GREEN.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.8))
            .border_style(GREY.mix(0.5))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// The median and the 5-95 % band of the runs' `|p.column|`, into `chart`.
fn draw_envelope<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, LogCoord<f64>>>,
    runs: &[RunSeries],
    p: &Panel,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let band = envelope(runs, p.column, p.floor);
    let outline: Vec<(f64, f64)> = band
        .iter()
        .map(|b| (b.0, b.3))
        .chain(band.iter().rev().map(|b| (b.0, b.1)))
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(outline, GREY.mix(0.18))))?
        .label("5-95 % of the runs")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], GREY.mix(0.3).filled()));
    chart
        .draw_series(LineSeries::new(
            band.iter().map(|b| (b.0, b.2)),
            BLACK.stroke_width(2),
        ))?
        .label("median")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    Ok(())
}

fn draw_settle<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    settles: &[f64],
    settle_by: f64,
    title: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    // The span of the data, a little wider (the axis then stretches to the settle-by limit).
    let (lo, hi) = settles
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    let (lo, hi) = if lo.is_finite() {
        ((lo - 1.0).max(0.0), hi + 1.0)
    } else {
        (0.0, settle_by * 1.1)
    };
    let bins = 30usize;
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for &t in settles {
        counts[(((t - lo) / width) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(0).max(1) + 1;
    let caption = format!(
        "Settle times of the {} settled runs — {title}",
        settles.len()
    );
    // The x axis always reaches the settle-by limit, drawn as a line.
    let x_max = hi.max(settle_by * 1.05);
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 20))
        .margin(10)
        .margin_right(28)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(lo.min(settle_by)..x_max, 0u32..top)?;
    chart
        .configure_mesh()
        .x_desc("settle time [s]")
        .y_desc("runs")
        .label_style(("sans-serif", 14))
        .draw()?;
    chart
        .draw_series(
            counts
                .iter()
                .enumerate()
                .filter(|(_, c)| **c > 0)
                .map(|(i, c)| {
                    let x0 = lo + i as f64 * width;
                    Rectangle::new([(x0, 0), (x0 + width * 0.92, *c)], BLUE.filled())
                }),
        )?
        .label(format!("runs per {width:.2} s bin"))
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], BLUE.filled()));
    chart
        .draw_series(LineSeries::new(
            [(settle_by, 0), (settle_by, top)],
            ORANGE.stroke_width(2),
        ))?
        .label(format!("Eq. 7: settle by {settle_by} s"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], ORANGE.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.8))
        .border_style(GREY.mix(0.5))
        .draw()?;
    root.present()?;
    Ok(())
}

fn both(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    png: impl FnOnce(DrawingArea<BitMapBackend, Shift>) -> DrawResult,
    svg: impl FnOnce(DrawingArea<SVGBackend, Shift>) -> DrawResult,
) -> Result<Vec<String>> {
    font()?;
    let (p, s) = (
        dir.join(format!("{stem}.png")),
        dir.join(format!("{stem}.svg")),
    );
    let failed = |file: &Path, e: Box<dyn std::error::Error>| PlotError::Draw {
        file: file.to_path_buf(),
        error: e.to_string(),
    };
    png(BitMapBackend::new(&p, size).into_drawing_area()).map_err(|e| failed(&p, e))?;
    svg(SVGBackend::new(&s, size).into_drawing_area()).map_err(|e| failed(&s, e))?;
    Ok(vec![format!("{stem}.png"), format!("{stem}.svg")])
}

/// `errors.png` and `errors.svg`: every run's errors against time with Eq. 7's
/// tolerances and settle-by time; for one run its settle time, for five or more the median
/// and the 5-95 % envelope; failed runs in red.
pub fn plot_errors(
    dir: &Path,
    runs: &[RunSeries],
    criterion: Criterion,
    title: &str,
) -> Result<Vec<String>> {
    both(
        dir,
        "errors",
        (1200, 1100),
        |a| draw_errors(a, runs, criterion, title),
        |a| draw_errors(a, runs, criterion, title),
    )
}

/// Quantities of one run against time, in stacked panels: `points` rows are
/// `[t_s, column 1, column 2, ...]`; each panel draws some columns.
pub struct TimePanels {
    pub title: String,
    /// (y axis label, [(legend name, column)]).
    pub panels: Vec<(String, Vec<(String, usize)>)>,
    pub points: Vec<Vec<f64>>,
}

fn draw_panels<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, tp: &TimePanels) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(&tp.title, ("sans-serif", 22))?;
    let t_max = tp.points.last().map(|p| p[0]).unwrap_or(1.0).max(1e-9);
    let areas = root.split_evenly((tp.panels.len(), 1));
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    for (area, (label, columns)) in areas.iter().zip(&tp.panels) {
        let y_max = tp
            .points
            .iter()
            .flat_map(|p| columns.iter().map(|&(_, c)| p[c]))
            .fold(0.0, f64::max)
            .max(1e-9)
            * 1.1;
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_max, 0.0..y_max)?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(label.as_str())
            .label_style(("sans-serif", 14))
            .y_label_formatter(&|v| format!("{v:.3}"))
            .draw()?;
        for (k, (name, c)) in columns.iter().enumerate() {
            let color = colors[k % colors.len()];
            chart
                .draw_series(LineSeries::new(
                    tp.points.iter().map(|p| (p[0], p[*c])),
                    color.stroke_width(1),
                ))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.8))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// `<name>.png` and `<name>.svg` of stacked time panels.
pub fn plot_panels(dir: &Path, name: &str, tp: &TimePanels) -> Result<Vec<String>> {
    let height = 400 * tp.panels.len() as u32;
    both(
        dir,
        name,
        (1200, height),
        |a| draw_panels(a, tp),
        |a| draw_panels(a, tp),
    )
}

/// `settle_times.png` and `settle_times.svg`.
pub fn plot_settle_times(
    dir: &Path,
    settles: &[f64],
    settle_by: f64,
    title: &str,
) -> Result<Vec<String>> {
    both(
        dir,
        "settle_times",
        (1000, 600),
        |a| draw_settle(a, settles, settle_by, title),
        |a| draw_settle(a, settles, settle_by, title),
    )
}
