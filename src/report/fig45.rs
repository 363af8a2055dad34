//! Figures 4–5 of one replication (`fig4-5-<condition>.png`, and
//! `imsim plot FILE.mcap`): its learnable tasks' performance (top) and
//! their experts' selection probabilities (bottom) over its evaluations,
//! spanning its criterion, the legend beside the panels.

use super::colours::{CLASS_SHADES, rgb, task_colour};
use super::plot::{draw_err, font};
use super::representatives::RepKey;
use crate::error::Result;
use crate::experiment::{FIG45_TRIALS, learnable_tasks};
use crate::log::{LogIdentity, trials_to_criterion};
use imsim_systems::Params;
use imsim_systems::params::TaskClass;
use imsim_systems::records::EvalRecord;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Size of a `fig4-5-<condition>.png`, in pixels.
pub const FIG45_SIZE: (u32, u32) = (1200, 900);

/// Width of the legend column right of Figures 4–5's panels, in pixels.
const LEGEND_W: u32 = 230;

/// The trials Figures 4–5 span: the first `horizon` trials, or up to the
/// criterion (and a tenth beyond) when it comes later; with no criterion,
/// the whole run. Never past the last evaluation.
pub fn fig45_span(evals: &[EvalRecord], criterion: Option<u64>, horizon: u64) -> u64 {
    let last = evals.iter().map(|e| e.trial).max().unwrap_or(horizon);
    let want = match criterion {
        Some(c) => horizon.max(c + c / 10),
        None => last,
    };
    want.min(last).max(1)
}

/// Draws Figures 4–5 for one replication to `path`: the performance of each
/// of `tasks` (index, class; `classes` gives every task's class, for the
/// colours) over the evaluations up to `span` trials ([`fig45_span`]) (top)
/// and the selection probability of their experts (bottom), with the
/// criterion (if reached) as a dotted vertical line and the legend beside
/// the panels, off the data.
pub fn fig45(
    path: &Path,
    evals: &[EvalRecord],
    tasks: &[(usize, TaskClass)],
    classes: &[TaskClass],
    title: &str,
    criterion: Option<u64>,
    span: u64,
) -> Result<()> {
    font()?;
    let err = draw_err(path);
    let root = BitMapBackend::new(path, FIG45_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(&err)?;
    let (plots, legend) = root.split_horizontally(FIG45_SIZE.0 - LEGEND_W);
    let (top, bottom) = plots.split_vertically(plots.dim_in_pixel().1 / 2);
    let xmax = span as f64 / 1000.0;
    let shown: Vec<&EvalRecord> = evals.iter().filter(|e| e.trial <= span).collect();
    // Thick light shades first, the thin dark ones over them.
    let mut order: Vec<(usize, TaskClass)> = tasks.to_vec();
    order.reverse();
    let width = |t: usize| {
        let colour = task_colour(classes, t);
        if CLASS_SHADES.iter().any(|row| row[0] == colour) { 2 } else { 5 }
    };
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
        if let Some(c) = criterion.filter(|&c| c <= span) {
            let x = c as f64 / 1000.0;
            let dots = DashedLineSeries::new([(x, 0.0), (x, 1.05)], 4, 6, BLACK.stroke_width(2));
            chart.draw_series(dots).map_err(&err)?;
        }
        for &(t, _) in &order {
            let colour = rgb(task_colour(classes, t));
            let points = shown.iter().map(|e| (e.trial as f64 / 1000.0, value(e, t)));
            chart.draw_series(LineSeries::new(points, colour.stroke_width(width(t)))).map_err(&err)?;
        }
    }
    // The legend: one line per task, and the criterion's line.
    let mut y = 60;
    let style = ("sans-serif", 20).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    for &(t, class) in tasks {
        let colour = rgb(task_colour(classes, t));
        legend
            .draw(&PathElement::new(vec![(10, y), (40, y)], colour.stroke_width(width(t))))
            .map_err(&err)?;
        legend
            .draw(&Text::new(format!("task {t} ({})", class.name()), (48, y), style.clone()))
            .map_err(&err)?;
        y += 30;
    }
    if criterion.is_some_and(|c| c <= span) {
        for x in [10, 20, 30] {
            legend.draw(&PathElement::new(vec![(x, y), (x + 4, y)], BLACK.stroke_width(2))).map_err(&err)?;
        }
        legend.draw(&Text::new("95% reached", (48, y), style.clone())).map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// Draws one replication's Figures 4–5 to `path` from its evaluations
/// under `params`, titled after `id` ([`fig45_title`]), spanning
/// [`fig45_span`] of [`FIG45_TRIALS`].
pub fn replication_figure(
    path: &Path,
    params: &Params,
    id: &LogIdentity,
    evals: &[EvalRecord],
) -> Result<()> {
    let criterion = trials_to_criterion(params, evals);
    let tasks = learnable_tasks(params);
    let last = evals.last().map(|e| &e.performance);
    let perf: Vec<f64> = tasks.iter().map(|&(t, _)| last.map_or(0.0, |p| p[t])).collect();
    let final_learnable = crate::report::stats::mean(&perf);
    let classes: Vec<TaskClass> = params.objects.iter().map(|o| o.class).collect();
    let title = fig45_title(id, criterion, final_learnable);
    let span = fig45_span(evals, criterion, FIG45_TRIALS);
    fig45(path, evals, &tasks, &classes, &title, criterion, span)
}

/// The title of one replication's Figures 4–5: its condition, η_p,
/// replication and seed, and whether (when) it reached the criterion.
pub fn fig45_title(id: &LogIdentity, criterion: Option<u64>, final_learnable: f64) -> String {
    let outcome = criterion.map_or_else(
        || format!("95% not reached (final {final_learnable:.2})"),
        |t| format!("95% at {} trials", crate::console::progress::grouped(t)),
    );
    let lr =
        if id.condition.has_predictor() { format!(", η_p = {}", id.predictor_lr) } else { String::new() };
    format!("{}{lr}, replication {} (seed {}): {outcome}", id.condition.name(), id.replication, id.seed)
}

/// The file name of a representative replication's Figures 4–5.
pub fn fig45_name(key: &RepKey) -> String {
    crate::outdir::layout::fig45_file(key.condition)
}
