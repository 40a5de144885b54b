//! `timing.png` and `timing.svg`: a run's timing on the wall clock, the flight software's
//! response times as a histogram with their quantiles, then response and (realtime) the
//! bench clock's wake-up lateness against time.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::{both, DrawResult, Result, BLUE, GREY, ORANGE, RED};

/// Each tick's timing: `[t_s, response_us (NaN on a deadline miss), wake_late_us]`.
pub struct TimingSeries {
    pub title: String,
    pub points: Vec<[f64; 3]>,
    /// Whether the run was paced to the wall clock (the wake-up lateness is drawn).
    pub realtime: bool,
}

/// The nearest-rank `q` quantile of sorted `v`.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => 0.0,
        n => sorted[((q * n as f64).ceil() as usize).clamp(1, n) - 1],
    }
}

fn draw_timing<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, ts: &TimingSeries) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(&ts.title, ("sans-serif", 22))?;
    let (top, bottom) = root.split_vertically(420);
    let mut response: Vec<f64> = ts
        .points
        .iter()
        .map(|p| p[1])
        .filter(|v| v.is_finite())
        .collect();
    response.sort_by(f64::total_cmp);
    let (p50, p99, p999) = (
        quantile(&response, 0.5),
        quantile(&response, 0.99),
        quantile(&response, 0.999),
    );
    let max = response.last().copied().unwrap_or(1.0);
    // Bins up to a little past p99.9; the rare slower ones go in the last bin.
    let hi = (p999 * 1.2).max(max.min(p999 * 1.2)).max(1e-3);
    let bins = 60usize;
    let width = hi / bins as f64;
    let mut counts = vec![0u32; bins];
    for &r in &response {
        counts[((r / width) as usize).min(bins - 1)] += 1;
    }
    let peak = counts.iter().copied().max().unwrap_or(1).max(1);
    let mut hist = ChartBuilder::on(&top)
        .caption(
            format!(
                "response time over {} ticks: p50 {p50:.1} us, p99 {p99:.1} us, p99.9 {p999:.1} us, max {max:.1} us",
                response.len()
            ),
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..hi, 0u32..(peak + peak / 10 + 1))?;
    hist.configure_mesh()
        .x_desc("Measurement out to Command in [us] (the last bin holds the slower ones)")
        .y_desc("ticks")
        .label_style(("sans-serif", 14))
        .draw()?;
    hist.draw_series(
        counts
            .iter()
            .enumerate()
            .filter(|(_, c)| **c > 0)
            .map(|(i, c)| {
                let x0 = i as f64 * width;
                Rectangle::new([(x0, 0), (x0 + width * 0.9, *c)], BLUE.filled())
            }),
    )?;
    for (q, v, color) in [
        ("p50", p50, GREY),
        ("p99", p99, ORANGE),
        ("p99.9", p999, RED),
    ] {
        hist.draw_series(LineSeries::new(
            [(v, 0), (v, peak + peak / 10)],
            color.stroke_width(2),
        ))?
        .label(format!("{q} {v:.1} us"))
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
    }
    hist.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.8))
        .draw()?;
    let t_max = ts.points.last().map(|p| p[0]).unwrap_or(1.0).max(1e-9);
    let y_max = ts
        .points
        .iter()
        .flat_map(|p| [p[1], if ts.realtime { p[2] } else { 0.0 }])
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(1e-3)
        * 1.1;
    let mut series = ChartBuilder::on(&bottom)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, 0.0..y_max)?;
    series
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("[us]")
        .label_style(("sans-serif", 14))
        .draw()?;
    series
        .draw_series(
            ts.points
                .iter()
                .filter(|p| p[1].is_finite())
                .map(|p| Circle::new((p[0], p[1]), 1, BLUE.filled())),
        )?
        .label("response time")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
    if ts.realtime {
        series
            .draw_series(
                ts.points
                    .iter()
                    .map(|p| Circle::new((p[0], p[2]), 1, ORANGE.filled())),
            )?
            .label("wake-up lateness of the bench clock")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, ORANGE.filled()));
        let misses: Vec<f64> = ts
            .points
            .iter()
            .filter(|p| !p[1].is_finite())
            .map(|p| p[0])
            .collect();
        if !misses.is_empty() {
            series
                .draw_series(
                    misses
                        .iter()
                        .map(|&t| Cross::new((t, y_max * 0.95), 4, RED.stroke_width(2))),
                )?
                .label(format!("deadline miss ({})", misses.len()))
                .legend(|(x, y)| Cross::new((x + 10, y), 4, RED.stroke_width(2)));
        }
    }
    series
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.8))
        .draw()?;
    root.present()?;
    Ok(())
}

/// `timing.png` and `timing.svg` in `dir`.
pub fn plot_timing(dir: &Path, ts: &TimingSeries) -> Result<Vec<String>> {
    both(
        dir,
        "timing",
        (1200, 900),
        |a| draw_timing(a, ts),
        |a| draw_timing(a, ts),
    )
}
