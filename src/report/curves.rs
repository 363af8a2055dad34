//! A run's learning curves (`curves.png`, written by every `imsim run` and
//! by `imsim plot RUN_DIR`): the mean learnable performance of each task
//! class over the evaluations, across the run's replications, with a 95%
//! band, drawn from the replications' MCAP logs.

use super::colours::{CLASS_SHADES, rgb};
use super::plot::font;
use crate::error::{Error, Result};
use crate::log::{LogIdentity, read_log_evals, replication_log_path};
use crate::outdir::layout::CURVES_PNG;
use imsim_systems::Params;
use imsim_systems::params::TaskClass;
use imsim_systems::records::EvalRecord;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::path::Path;

/// Size of `curves.png`, in pixels.
pub const CURVES_SIZE: (u32, u32) = (1200, 650);

/// Two-sided 97.5% quantiles of Student's t for 1 to 30 degrees of freedom.
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
    2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
];

/// The 97.5% quantile of Student's t with `df` degrees of freedom (beyond
/// 30, 1.96 + 2.4 / df, within 0.002 of it).
fn t975(df: usize) -> f64 {
    match df {
        0 => f64::NAN,
        1..=30 => T975[df - 1],
        _ => 1.96 + 2.4 / df as f64,
    }
}

/// One point of a class's curve: at `trial`, over the `n` replications
/// evaluated there, the mean of each one's mean performance on the class's
/// tasks, and its 95% t interval (`low..high`; the mean itself for n = 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Training trials at the evaluation.
    pub trial: u64,
    /// Replications evaluated at that trial.
    pub n: usize,
    /// The mean.
    pub mean: f64,
    /// The interval's lower end.
    pub low: f64,
    /// The interval's upper end.
    pub high: f64,
}

/// A learnable class's curve over the evaluations.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// The class.
    pub class: TaskClass,
    /// The points, by trial.
    pub points: Vec<Point>,
}

/// The curve of each learnable class of `params` (easy, then difficult)
/// over the evaluations of `replications` (each one's, in order), every sum
/// in replication order.
pub fn curves(params: &Params, replications: &[Vec<EvalRecord>]) -> Vec<Curve> {
    let mut out = Vec::new();
    for class in [TaskClass::Easy, TaskClass::Difficult] {
        let tasks: Vec<usize> =
            params.objects.iter().enumerate().filter(|(_, o)| o.class == class).map(|(i, _)| i).collect();
        if tasks.is_empty() {
            continue;
        }
        let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
        for evals in replications {
            for e in evals {
                let sum = tasks.iter().fold(0.0, |acc, &t| acc + e.performance[t]);
                at.entry(e.trial).or_default().push(sum / tasks.len() as f64);
            }
        }
        let points = at.into_iter().map(|(trial, xs)| point(trial, &xs)).collect();
        out.push(Curve { class, points });
    }
    out
}

fn point(trial: u64, xs: &[f64]) -> Point {
    let n = xs.len();
    let mean = crate::report::stats::mean(xs);
    if n < 2 {
        return Point { trial, n, mean, low: mean, high: mean };
    }
    let ss = xs.iter().fold(0.0, |acc, &x| acc + (x - mean) * (x - mean));
    let half = t975(n - 1) * (ss / (n - 1) as f64 / n as f64).sqrt();
    Point { trial, n, mean, low: mean - half, high: mean + half }
}

/// Draws `curves` to `path` under `title`: one line per class in its
/// colour (the darkest shade of [`CLASS_SHADES`]), its 95% band in a light
/// one, the legend beside the plot.
pub fn draw(path: &Path, title: &str, curves: &[Curve]) -> Result<()> {
    font()?;
    let err = |e: DrawingAreaErrorKind<_>| Error::Output(format!("cannot draw {}: {e}", path.display()));
    let root = BitMapBackend::new(path, CURVES_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 28)).map_err(err)?;
    let (area, legend) = root.split_horizontally(CURVES_SIZE.0 - 260);
    let last = curves.iter().flat_map(|c| c.points.last()).map(|p| p.trial).max().unwrap_or(1).max(1);
    let xmax = last as f64 / 1000.0;
    let mut chart = ChartBuilder::on(&area)
        .margin(16)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..xmax, 0.0..1.05)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("training trials (thousands)")
        .x_label_formatter(&|x| if xmax < 20.0 { format!("{x:.1}") } else { format!("{x:.0}") })
        .y_desc("mean performance")
        .label_style(("sans-serif", 22))
        .axis_desc_style(("sans-serif", 24))
        .draw()
        .map_err(err)?;
    let shade = |c: TaskClass| if c == TaskClass::Easy { CLASS_SHADES[0] } else { CLASS_SHADES[1] };
    for c in curves {
        let band: Vec<(f64, f64)> = c
            .points
            .iter()
            .map(|p| (p.trial as f64 / 1000.0, p.high.min(1.05)))
            .chain(c.points.iter().rev().map(|p| (p.trial as f64 / 1000.0, p.low.max(0.0))))
            .collect();
        let light = rgb(shade(c.class)[1]);
        chart.draw_series(std::iter::once(Polygon::new(band, light.mix(0.45).filled()))).map_err(err)?;
    }
    for c in curves {
        let dark = rgb(shade(c.class)[0]);
        let line = c.points.iter().map(|p| (p.trial as f64 / 1000.0, p.mean));
        chart.draw_series(LineSeries::new(line, dark.stroke_width(3))).map_err(err)?;
    }
    let style = ("sans-serif", 20).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = 60;
    for c in curves {
        let [dark, light, ..] = shade(c.class);
        legend
            .draw(&Rectangle::new([(10, y - 9), (40, y + 9)], rgb(light).mix(0.45).filled()))
            .map_err(err)?;
        legend.draw(&PathElement::new(vec![(10, y), (40, y)], rgb(dark).stroke_width(3))).map_err(err)?;
        legend.draw(&Text::new(format!("{} tasks", c.class.name()), (48, y), style.clone())).map_err(err)?;
        y += 34;
    }
    let note = ("sans-serif", 18).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    for line in ["line: mean over the", "replications; band:", "its 95% interval"] {
        y += 26;
        legend.draw(&Text::new(line, (10, y), note.clone())).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Writes `curves.png` into the run directory `dir` from the logs of the
/// replications `ids` (every one of the run's, in order) under `params`.
pub fn write_run(dir: &Path, params: &Params, ids: &[LogIdentity]) -> Result<()> {
    let mut replications = Vec::with_capacity(ids.len());
    for id in ids {
        let path = replication_log_path(dir, id.condition, id.predictor_lr, id.replication);
        let bytes = std::fs::read(&path).map_err(|e| Error::unreadable("log", &path, e))?;
        replications.push(read_log_evals(&path, &bytes)?.evals);
    }
    let Some(first) = ids.first() else { return Ok(()) };
    let lr = if first.condition.has_predictor() {
        format!(", η_p = {}", first.predictor_lr)
    } else {
        String::new()
    };
    let title =
        format!("{}{lr}: mean learnable performance of {} replications", first.condition.name(), ids.len());
    draw(&dir.join(CURVES_PNG), &title, &curves(params, &replications))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(trial: u64, performance: [f64; 4]) -> EvalRecord {
        let mut p = [0.0; 8];
        p[..4].copy_from_slice(&performance);
        EvalRecord {
            trial,
            moves: 0,
            n_tasks: 8,
            performance: p,
            probability: [0.0; 8],
            k: [0.0; 8],
            share: [0.0; 8],
            predictor: [0.0; 8],
        }
    }

    #[test]
    fn a_class_curve_is_the_mean_over_replications_with_a_t_interval() {
        let params = Params::default();
        let runs = vec![
            vec![eval(0, [0.0, 0.0, 0.0, 0.0]), eval(1000, [1.0, 0.5, 0.2, 0.0])],
            vec![eval(0, [0.0, 0.0, 0.0, 0.0]), eval(1000, [0.5, 0.5, 0.0, 0.0])],
            vec![eval(0, [0.0, 0.0, 0.0, 0.0])],
        ];
        let c = curves(&params, &runs);
        assert_eq!(c.iter().map(|c| c.class).collect::<Vec<_>>(), [TaskClass::Easy, TaskClass::Difficult]);
        let easy = &c[0].points;
        assert_eq!(easy[0], Point { trial: 0, n: 3, mean: 0.0, low: 0.0, high: 0.0 });
        // Tasks 0 and 1 are easy: 0.75 and 0.5, mean 0.625, s = 0.1768, t(1) = 12.706.
        let p = easy[1];
        assert_eq!((p.trial, p.n), (1000, 2));
        assert!((p.mean - 0.625).abs() < 1e-12);
        let half = 12.706 * (0.125f64 * 0.125 * 2.0 / 2.0).sqrt();
        assert!((p.high - p.mean - half).abs() < 1e-9 && (p.mean - p.low - half).abs() < 1e-9, "{p:?}");
        assert!((c[1].points[1].mean - 0.05).abs() < 1e-12, "difficult: tasks 2 and 3");
        assert!((t975(40) - 2.021).abs() < 0.002 && (t975(120) - 1.980).abs() < 0.002);
    }
}
