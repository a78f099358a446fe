//! The PNG plot of a run: what the paper's Figs.3–6 show (link positions against q_d, ω with
//! ‖f_e‖, motor torque, observer error), drawn with plotters.

use anyhow::{anyhow, Context, Result};
use fjr_core::sim::Sample;
use plotters::prelude::*;
use std::path::Path;

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
];

fn register_font() -> Result<()> {
    let path = std::env::var("FJR_PLOT_FONT").ok();
    let candidates = path
        .iter()
        .map(String::as_str)
        .chain(FONT_PATHS.iter().copied());
    for p in candidates {
        if let Ok(bytes) = std::fs::read(p) {
            // plotters keeps a reference for the life of the process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| anyhow!("{p} is not a usable TrueType font"))?;
            return Ok(());
        }
    }
    Err(anyhow!(
        "no TrueType font found for the plot (looked for DejaVuSans.ttf; install the Debian package \
         fonts-dejavu-core or set FJR_PLOT_FONT=/path/to/font.ttf)"
    ))
}

type Series<'a> = (&'a str, RGBColor, Box<dyn Fn(&Sample) -> f64 + 'a>);

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    y_label: &str,
    samples: &[Sample],
    series: Vec<Series<'_>>,
    dashed: Vec<Series<'_>>,
) -> Result<()> {
    let t_end = samples.last().map_or(1.0, |s| s.t).max(1e-3);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, _, f) in series.iter().chain(dashed.iter()) {
        for s in samples {
            let v = f(s);
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    if hi - lo < 1e-9 {
        // A constant series (e.g. e_o of a baseline without observer): give the axis a readable span.
        (lo, hi) = (lo - 1.0, hi + 1.0);
    }
    let pad = (hi - lo) * 0.08;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(8)
        .x_label_area_size(34)
        .y_label_area_size(62)
        .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
        .context("plot")?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .context("plot")?;
    // Decimate to at most ~4000 points per series: a 12 s run at 1 kHz has 12000.
    let stride = (samples.len() / 4000).max(1);
    for (name, color, f) in &series {
        let color = *color;
        chart
            .draw_series(LineSeries::new(
                samples.iter().step_by(stride).map(|s| (s.t, f(s))),
                color.stroke_width(2),
            ))
            .context("plot")?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    for (name, color, f) in &dashed {
        let color = *color;
        let pts: Vec<(f64, f64)> = samples
            .iter()
            .step_by(stride)
            .map(|s| (s.t, f(s)))
            .collect();
        chart
            .draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(1)))
            .context("plot")?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(1))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .context("plot")?;
    Ok(())
}

/// Draws the four panels of a run into `path` (PNG, 1400×1000).
pub fn plot_run(
    path: &Path,
    title: &str,
    samples: &[Sample],
    q_d: [f64; 2],
    radius: f64,
) -> Result<()> {
    register_font()?;
    let root = BitMapBackend::new(path, (1400, 1000)).into_drawing_area();
    root.fill(&WHITE).context("plot")?;
    let root = root.titled(title, ("sans-serif", 24)).context("plot")?;
    let areas = root.split_evenly((2, 2));
    let c1 = RGBColor(31, 119, 180);
    let c2 = RGBColor(214, 39, 40);
    let c3 = RGBColor(44, 160, 44);
    panel(
        &areas[0],
        "(a) link positions q against q_d",
        "rad",
        samples,
        vec![
            ("q1", c1, Box::new(|s| s.state.q.x)),
            ("q2", c2, Box::new(|s| s.state.q.y)),
        ],
        vec![
            ("q_d1", c1, Box::new(move |_| q_d[0])),
            ("q_d2", c2, Box::new(move |_| q_d[1])),
        ],
    )?;
    panel(
        &areas[1],
        "(b) weight factor ω and force ‖f_e‖ / R",
        "",
        samples,
        vec![
            ("ω", c3, Box::new(|s| s.out.terms.omega)),
            ("‖f_e‖/R", c1, Box::new(move |s| s.f_e.norm() / radius)),
        ],
        vec![],
    )?;
    panel(
        &areas[2],
        "(c) motor torque τ",
        "N·m",
        samples,
        vec![
            ("τ1", c1, Box::new(|s| s.out.tau.x)),
            ("τ2", c2, Box::new(|s| s.out.tau.y)),
        ],
        vec![],
    )?;
    panel(
        &areas[3],
        "(d) observer error e_o = θ_d − θ̂_d",
        "rad",
        samples,
        vec![
            ("e_o1", c1, Box::new(|s| s.out.terms.e_o.x)),
            ("e_o2", c2, Box::new(|s| s.out.terms.e_o.y)),
        ],
        vec![],
    )?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
