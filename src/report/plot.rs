//! The experiment's figures as PNGs, drawn with `plotters` and the vendored
//! DejaVu Sans (`assets/`), so no build or run depends on system fonts:
//! Figure 3 (trials to criterion per condition and η_p) and Figures 4–5
//! (one replication's learnable-task performance and selection probabilities).

use crate::error::{Error, Result};
use crate::experiment::RepKey;
use crate::experiment::cells::CellSummary;
use imsim_systems::Condition;
use imsim_systems::params::TaskClass;
use imsim_systems::records::EvalRecord;
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::OnceLock;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Size of `fig3.png` per panel, in pixels.
pub const FIG3_PANEL: (u32, u32) = (640, 480);

/// Size of a `fig4-5-<condition>.png`, in pixels.
pub const FIG45_SIZE: (u32, u32) = (1200, 900);

const TASK_COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Registers the embedded font once; every figure draws in it.
fn font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(Error::Output("the embedded DejaVu Sans font does not load".into())) }
}

fn draw_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Output(format!("cannot draw {}: {e}", path.display()))
}

/// The size of `fig3.png` for `conditions` panels (three to a row).
pub fn fig3_size(conditions: usize) -> (u32, u32) {
    let cols = conditions.clamp(1, 3) as u32;
    let rows = conditions.max(1).div_ceil(3) as u32;
    (FIG3_PANEL.0 * cols, FIG3_PANEL.1 * rows)
}

/// Draws Figure 3 to `path`: one panel per condition (in order of first
/// appearance), x = η_p, bars = mean trials to criterion over the
/// replications that reached it, whiskers = its 95% bootstrap interval.
/// Where not every replication reached the criterion, the mean final
/// learnable performance is written above the bar (with reached/n); where
/// none did, a hatched-grey bar stands at the run length.
/// A `random` cell that reached the criterion is drawn instead as a dashed
/// reference line (its mean trials to criterion) across the other panels.
pub fn fig3(path: &Path, cells: &[CellSummary]) -> Result<()> {
    let random = cells.iter().find(|c| c.condition == Condition::Random);
    let reference = random.and_then(|c| c.trials_to_criterion.map(|t| (t, c.reached, c.n)));
    let label = reference.map(|(t, reached, n)| format!("random: {:.0}k ({reached}/{n})", t.mean / 1000.0));
    let shown: Vec<CellSummary> =
        cells.iter().filter(|c| reference.is_none() || c.condition != Condition::Random).cloned().collect();
    let labels: Vec<String> = shown
        .iter()
        .map(|c| if c.condition.has_predictor() { c.predictor_lr.to_string() } else { "no predictor".into() })
        .collect();
    let line = reference.zip(label.as_deref()).map(|((t, _, _), l)| (t.mean / 1000.0, l));
    bar_panels(path, &shown, &labels, "predictor learning rate η", line)
}

/// Draws bar panels like Figure 3 to `path`, one panel per condition (in order
/// of first appearance), bar i labelled `labels[i]` on the x axis (described
/// by `x_desc`), with an optional dashed reference line (thousands of trials,
/// label) across every panel of another condition than the reference's.
pub fn bar_panels(
    path: &Path,
    cells: &[CellSummary],
    labels: &[String],
    x_desc: &str,
    reference: Option<(f64, &str)>,
) -> Result<()> {
    font()?;
    let err = draw_err(path);
    let mut conditions: Vec<Condition> = Vec::new();
    for c in cells {
        if !conditions.contains(&c.condition) {
            conditions.push(c.condition);
        }
    }
    let size = fig3_size(conditions.len());
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let ymax = cells.iter().map(|c| c.trials).max().unwrap_or(1) as f64 / 1000.0 * 1.18;
    let cols = conditions.len().clamp(1, 3);
    let rows = conditions.len().max(1).div_ceil(3);
    let panels = root.split_evenly((rows, cols));
    for (condition, area) in conditions.iter().zip(panels.iter()) {
        let (of, of_labels): (Vec<&CellSummary>, Vec<&String>) =
            cells.iter().zip(labels).filter(|(c, _)| c.condition == *condition).unzip();
        let m = of.len() as i32;
        let mut chart = ChartBuilder::on(area)
            .caption(condition.name(), ("sans-serif", 34))
            .margin(16)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d((0..m - 1).into_segmented(), 0.0..ymax)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc(if condition.has_predictor() { x_desc } else { "" })
            .y_desc("trials to 95% (thousands)")
            .y_label_formatter(&|y| format!("{y:.0}"))
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => {
                    of_labels.get(*i as usize).map_or(String::new(), |l| l.to_string())
                }
                _ => String::new(),
            })
            .label_style(("sans-serif", 22))
            .axis_desc_style(("sans-serif", 24))
            .draw()
            .map_err(&err)?;
        for (i, c) in of.iter().enumerate() {
            let i = i as i32;
            let (height, fill) = match c.trials_to_criterion {
                Some(t) => (t.mean / 1000.0, RGBColor(70, 110, 170).filled()),
                None => (c.trials as f64 / 1000.0, RGBColor(200, 200, 200).filled()),
            };
            let left = SegmentValue::Exact(i);
            let right = if i + 1 == m { SegmentValue::Last } else { SegmentValue::Exact(i + 1) };
            let mut bar = Rectangle::new([(left, 0.0), (right, height)], fill);
            bar.set_margin(0, 0, 14, 14);
            chart.draw_series(std::iter::once(bar)).map_err(&err)?;
            let mut top = height;
            if let Some(t) = c.trials_to_criterion {
                let (lo, hi) = (t.low / 1000.0, t.high / 1000.0);
                let x = SegmentValue::CenterOf(i);
                let whisker = PathElement::new(vec![(x.clone(), lo), (x.clone(), hi)], BLACK.stroke_width(2));
                chart.draw_series(std::iter::once(whisker)).map_err(&err)?;
                for y in [lo, hi] {
                    let mut cap = Rectangle::new([(x.clone(), y), (x.clone(), y)], BLACK.stroke_width(2));
                    cap.set_margin(0, 0, 22, 22);
                    chart.draw_series(std::iter::once(cap)).map_err(&err)?;
                }
                top = top.max(hi);
            }
            if c.reached < c.n {
                let perf = c.final_learnable.map_or("-".to_string(), |p| format!("{:.2}", p.mean));
                let style = ("sans-serif", 20).into_font().color(&BLACK).pos(text_anchor_bottom());
                let label = format!("{perf} ({}/{})", c.reached, c.n);
                let text = Text::new(label, (SegmentValue::CenterOf(i), top + ymax * 0.02), style);
                chart.draw_series(std::iter::once(text)).map_err(&err)?;
            }
        }
        if let Some((y, name)) = reference.filter(|_| *condition != Condition::Random) {
            let grey = RGBColor(200, 60, 60);
            let (first, last) = (SegmentValue::Exact(0), SegmentValue::Last);
            let dashes = DashedLineSeries::new([(first.clone(), y), (last, y)], 12, 8, grey.stroke_width(3));
            let first = SegmentValue::Exact(0);
            chart.draw_series(dashes).map_err(&err)?;
            let left_bottom = plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Bottom,
            );
            let style = ("sans-serif", 20).into_font().color(&grey).pos(left_bottom);
            let text = Text::new(format!(" {name}"), (first, y + ymax * 0.01), style);
            chart.draw_series(std::iter::once(text)).map_err(&err)?;
        }
    }
    root.present().map_err(&err)?;
    Ok(())
}

fn text_anchor_bottom() -> plotters::style::text_anchor::Pos {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    Pos::new(HPos::Center, VPos::Bottom)
}

/// Draws Figures 4–5 for one replication to `path`: the performance of each
/// of `tasks` (index, class) over the evaluations up to `horizon` trials
/// (top) and the selection probability of their experts (bottom).
pub fn fig45(
    path: &Path,
    evals: &[EvalRecord],
    tasks: &[(usize, TaskClass)],
    title: &str,
    horizon: u64,
) -> Result<()> {
    font()?;
    let err = draw_err(path);
    let root = BitMapBackend::new(path, FIG45_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, ("sans-serif", 32)).map_err(&err)?;
    let (top, bottom) = root.split_vertically(FIG45_SIZE.1 / 2 - 20);
    let last = evals.iter().map(|e| e.trial).max().unwrap_or(horizon);
    let xmax = last.min(horizon).max(1) as f64 / 1000.0;
    let shown: Vec<&EvalRecord> = evals.iter().filter(|e| e.trial <= horizon).collect();
    for (area, what, value) in [
        (&top, "performance", (|e: &EvalRecord, t: usize| e.performance[t]) as fn(&EvalRecord, usize) -> f64),
        (&bottom, "selection probability", |e: &EvalRecord, t: usize| e.probability[t]),
    ] {
        let mut chart = ChartBuilder::on(area)
            .margin(16)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..xmax, 0.0..1.05)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("training trials (thousands)")
            .x_label_formatter(&|x| if xmax < 20.0 { format!("{x:.1}") } else { format!("{x:.0}") })
            .y_desc(what)
            .label_style(("sans-serif", 22))
            .axis_desc_style(("sans-serif", 24))
            .draw()
            .map_err(&err)?;
        for &(t, class) in tasks {
            let colour = TASK_COLOURS[t % TASK_COLOURS.len()];
            let points = shown.iter().map(|e| (e.trial as f64 / 1000.0, value(e, t)));
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(3)))
                .map_err(&err)?
                .label(format!("task {t} ({})", class.name()))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 20))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// The file name of a representative replication's Figures 4–5.
pub fn fig45_name(key: &RepKey) -> String {
    format!("fig4-5-{}.png", key.condition.name())
}

/// The title of a representative replication's Figures 4–5.
pub fn fig45_title(key: &RepKey) -> String {
    let outcome = key.trials_to_criterion.map_or_else(
        || format!("95% not reached (final {:.2})", key.final_learnable_mean),
        |t| format!("95% at {t} trials"),
    );
    format!("{}, η = {}, replication {}: {outcome}", key.condition.name(), key.predictor_lr, key.replication)
}
