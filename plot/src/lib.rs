//! spacehil's figures, as PNG and SVG: the end-effector errors of runs against time with
//! the thresholds (Fig. 4 of *Design of a versatile space manipulator functional
//! engineering simulator for IOS*), a histogram of settle times (both for a campaign), and
//! panels of time series (`spacehil log plot`).

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One run's error series `[t_s, axial_m, normal_m, attitude_deg]` and its verdict.
pub struct RunSeries {
    pub points: Vec<[f64; 4]>,
    pub success: bool,
}

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Registers a TrueType font for the plots' text: `SPACEHIL_FONT`, else a system one.
fn font() -> Result<()> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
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
    .map_err(|e| anyhow!(e))
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

struct Panel<'a> {
    label: &'a str,
    column: usize,
    threshold: f64,
    floor: f64,
}

fn draw_errors<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    runs: &[RunSeries],
    pos_thr: f64,
    att_thr: f64,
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
            threshold: pos_thr,
            floor: 1e-5,
        },
        Panel {
            label: "e_normal [m]",
            column: 2,
            threshold: pos_thr,
            floor: 1e-5,
        },
        Panel {
            label: "e_att [deg]",
            column: 3,
            threshold: att_thr,
            floor: 1e-3,
        },
    ];
    let t_max = runs
        .iter()
        .flat_map(|r| r.points.last().map(|p| p[0]))
        .fold(1.0, f64::max);
    let areas = root.split_evenly((3, 1));
    for (area, p) in areas.iter().zip(&panels) {
        let y_max = runs
            .iter()
            .flat_map(|r| r.points.iter().map(|x| x[p.column].abs()))
            .fold(p.threshold * 2.0, f64::max)
            * 1.5;
        let mut chart = ChartBuilder::on(area)
            .margin(8)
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
        for r in runs {
            let color = if r.success {
                RGBColor(31, 119, 180).mix(0.45)
            } else {
                RGBColor(214, 39, 40).mix(0.8)
            };
            chart.draw_series(LineSeries::new(
                r.points
                    .iter()
                    .map(|x| (x[0], x[p.column].abs().max(p.floor))),
                color.stroke_width(1),
            ))?;
        }
        chart
            .draw_series(LineSeries::new(
                [(0.0, p.threshold), (t_max, p.threshold)],
                RGBColor(230, 100, 0).stroke_width(2),
            ))?
            .label(format!("threshold {}", p.threshold))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(230, 100, 0)));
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
    // The span of the data, a little wider; the settle-by limit only if it falls inside.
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
    let limit_inside = settle_by <= hi;
    let caption = if limit_inside {
        format!(
            "Settle times of the {} settled runs — {title}",
            settles.len()
        )
    } else {
        format!(
            "Settle times of the {} settled runs, all before the {settle_by} s limit — {title}",
            settles.len()
        )
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(
            lo..hi.max(if limit_inside { settle_by * 1.02 } else { hi }),
            0u32..top,
        )?;
    chart
        .configure_mesh()
        .x_desc("settle time [s]")
        .y_desc("runs")
        .label_style(("sans-serif", 14))
        .draw()?;
    chart.draw_series(
        counts
            .iter()
            .enumerate()
            .filter(|(_, c)| **c > 0)
            .map(|(i, c)| {
                let x0 = lo + i as f64 * width;
                Rectangle::new(
                    [(x0, 0), (x0 + width * 0.92, *c)],
                    RGBColor(31, 119, 180).filled(),
                )
            }),
    )?;
    if !limit_inside {
        root.present()?;
        return Ok(());
    }
    chart
        .draw_series(LineSeries::new(
            [(settle_by, 0), (settle_by, top)],
            RGBColor(230, 100, 0).stroke_width(2),
        ))?
        .label(format!("settle by {settle_by} s"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(230, 100, 0)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.8))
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
    png(BitMapBackend::new(&p, size).into_drawing_area())
        .map_err(|e| anyhow!("{}: {e}", p.display()))?;
    svg(SVGBackend::new(&s, size).into_drawing_area())
        .map_err(|e| anyhow!("{}: {e}", s.display()))?;
    Ok(vec![format!("{stem}.png"), format!("{stem}.svg")])
}

/// `errors.png` and `errors.svg`.
pub fn plot_errors(
    dir: &Path,
    runs: &[RunSeries],
    pos_thr: f64,
    att_thr: f64,
    title: &str,
) -> Result<Vec<String>> {
    both(
        dir,
        "errors",
        (1200, 1100),
        |a| draw_errors(a, runs, pos_thr, att_thr, title),
        |a| draw_errors(a, runs, pos_thr, att_thr, title),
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
