//! The experiment's figures as PNGs, drawn with `plotters` and the vendored
//! DejaVu Sans (`assets/`), so no build or run depends on system fonts:
//! Figure 3 (trials to criterion per condition and η_p, and the bars of
//! `fig-variants.png`); Figures 4–5 are [`super::fig45`]'s, the task
//! classes' colours [`super::colours`]'.

use super::cells::CellSummary;
use crate::error::{Error, Result};
use imsim_systems::Condition;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::OnceLock;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Size of `fig3.png` per panel, in pixels.
pub const FIG3_PANEL: (u32, u32) = (640, 480);

/// Height of the key under Figure 3's panels, in pixels.
pub const FIG3_KEY: u32 = 130;

/// The bars of trials to criterion.
const BAR_BLUE: RGBColor = RGBColor(70, 110, 170);
/// The bars of cells where no replication reached the criterion.
const BAR_GREY: RGBColor = RGBColor(200, 200, 200);
/// The dashed reference line of the `random` condition.
const REFERENCE_RED: RGBColor = RGBColor(200, 60, 60);

/// Registers the embedded font once; every figure draws in it.
pub(crate) fn font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(Error::Output("the embedded DejaVu Sans font does not load".into())) }
}

pub(crate) fn draw_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Output(format!("cannot draw {}: {e}", path.display()))
}

/// A rectangle of a figure in pixels: `x0..x1` × `y0..y1` (y down).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Bounds {
    /// Left edge.
    pub x0: i32,
    /// Top edge.
    pub y0: i32,
    /// Right edge.
    pub x1: i32,
    /// Bottom edge.
    pub y1: i32,
}

impl Bounds {
    /// The smallest rectangle holding both corners.
    fn around((ax, ay): (i32, i32), (bx, by): (i32, i32)) -> Self {
        Self { x0: ax.min(bx), y0: ay.min(by), x1: ax.max(bx), y1: ay.max(by) }
    }

    /// Whether the two rectangles share any pixel area.
    pub fn intersects(&self, other: &Bounds) -> bool {
        self.x0 < other.x1 && other.x0 < self.x1 && self.y0 < other.y1 && other.y0 < self.y1
    }
}

/// Where [`bar_panels`] drew the marks a label must leave clear (bars and
/// whiskers), the value labels and the tick labels, in pixels of the whole figure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawn {
    /// Each bar and each whisker (with its caps).
    pub marks: Vec<Bounds>,
    /// Each value label (its two lines, with their background).
    pub labels: Vec<Bounds>,
    /// The plotting area of each panel.
    pub panels: Vec<Bounds>,
    /// Each bar's tick label under the x axis, whole (flat, or upright
    /// where a flat one would not fit its bar's column).
    pub ticks: Vec<Bounds>,
    /// Each panel's x axis description, under its tick labels.
    pub x_descs: Vec<Bounds>,
    /// The figure: its panels' area, above the key.
    pub figure: Bounds,
}

/// Pixels per bar beyond [`FIG3_PANEL`]'s first few: a panel of many bars
/// widens to keep each one readable.
const BAR_COLUMN: u32 = 64;

/// Height of the x label area under a panel whose tick labels lie flat:
/// one line of them and the axis description.
const FLAT_TICKS: u32 = 60;

/// Tick labels' font size, flat and upright, and the axis descriptions'.
const TICK_PX: (u32, u32) = (22, 18);
const DESC_PX: u32 = 24;

/// Pixels between the x axis and the tick labels, and between the tick
/// labels and the axis description.
const TICK_GAP: i32 = 8;

/// The size of `fig3.png` (and `fig-variants.png`) for `conditions`
/// panels (three to a row) of at most `bars` bars each, with its key,
/// when each tick label fits flat under its bar (as Figure 3's η_p do;
/// upright ones make the panels taller by their length: [`bar_panels`]).
pub fn fig3_size(conditions: usize, bars: usize) -> (u32, u32) {
    panels_size(conditions, bars, FLAT_TICKS)
}

/// [`fig3_size`] with an x label area `x_labels` pixels high.
fn panels_size(conditions: usize, bars: usize, x_labels: u32) -> (u32, u32) {
    let cols = conditions.clamp(1, 3) as u32;
    let rows = conditions.max(1).div_ceil(3) as u32;
    let width = FIG3_PANEL.0.max(BAR_COLUMN * bars as u32 + 130);
    let height = FIG3_PANEL.1 + x_labels - FLAT_TICKS;
    (width * cols, height * rows + FIG3_KEY)
}

/// The width and height in pixels of `text` in the figures' font at `px`.
fn text_size(text: &str, px: u32) -> (i32, i32) {
    let (w, h) = ("sans-serif", px).into_font().box_size(text).unwrap_or((0, 0));
    (w as i32, h as i32)
}

/// How a panel's tick labels stand: flat when each fits its bar's
/// `column` (pixels), else upright; and the x label area's height that
/// holds them whole and the axis description under them.
fn tick_layout(labels: &[String], column: i32, desc_h: i32) -> (bool, u32) {
    let flat = labels.iter().all(|l| text_size(l, TICK_PX.0).0 + 2 * TICK_GAP <= column);
    if flat {
        return (false, FLAT_TICKS);
    }
    let longest = labels.iter().map(|l| text_size(l, TICK_PX.1).0).max().unwrap_or(0);
    (true, (TICK_GAP + longest + 2 * TICK_GAP + desc_h).max(FLAT_TICKS as i32) as u32)
}

/// Draws Figure 3 to `path`: one panel per condition (in order of first
/// appearance), x = η_p, bars = mean trials to criterion over the
/// replications that reached it, whiskers = its 95% bootstrap interval.
/// Where not every replication reached the criterion, the mean final
/// learnable performance and reached/n stand above the bar; where none
/// did, a grey bar stands at the run length. A `random` cell that reached
/// the criterion is drawn instead as a dashed reference line (its mean
/// trials to criterion) across the other panels. A key under the panels
/// says all this. Returns where the bars and labels went.
pub fn fig3(path: &Path, cells: &[CellSummary]) -> Result<Drawn> {
    let random = cells.iter().find(|c| c.condition == Condition::Random);
    let reference = random.and_then(|c| c.trials_to_criterion.map(|t| (t, c.reached, c.n)));
    let label = reference.map(|(t, reached, n)| {
        format!("random: {:.0}k trials to 95% ({reached}/{n} reached)", t.mean / 1000.0)
    });
    let shown: Vec<CellSummary> =
        cells.iter().filter(|c| reference.is_none() || c.condition != Condition::Random).cloned().collect();
    let labels: Vec<String> = shown
        .iter()
        .map(|c| if c.condition.has_predictor() { c.predictor_lr.to_string() } else { "random".into() })
        .collect();
    let line = reference.zip(label.as_deref()).map(|((t, _, _), l)| (t.mean / 1000.0, l));
    bar_panels(path, &shown, &labels, ("predictor learning rate η_p", "no predictor"), line)
}

/// A value label: mean final learnable performance, then reached/n.
fn value_label(c: &CellSummary) -> [String; 2] {
    let perf = c.final_learnable.map_or("-".to_string(), |p| format!("{:.2}", p.mean));
    [perf, format!("{}/{}", c.reached, c.n)]
}

/// Pixels between a bar's (or whisker's) top and its label, and around a label's text.
const LABEL_GAP: i32 = 6;

/// Draws bar panels like Figure 3 to `path`, one panel per condition (in order
/// of first appearance), bar i labelled `labels[i]` on the x axis (described
/// by `x_desc.0`, or `x_desc.1` for a condition without predictor), with an optional dashed reference line (thousands of trials,
/// label: it goes into the key) across every panel of another condition
/// than the reference's, and the key. A value label stands in its bar's
/// column above the bar and its whisker, in a font small enough for the
/// column, and the y axis is tall enough for the highest label: no label
/// covers a bar, a whisker or another label ([`Drawn`] says where each went).
pub fn bar_panels(
    path: &Path,
    cells: &[CellSummary],
    labels: &[String],
    x_desc: (&str, &str),
    reference: Option<(f64, &str)>,
) -> Result<Drawn> {
    font()?;
    let err = draw_err(path);
    let mut conditions: Vec<Condition> = Vec::new();
    for c in cells {
        if !conditions.contains(&c.condition) {
            conditions.push(c.condition);
        }
    }
    let most = conditions
        .iter()
        .map(|&c| cells.iter().filter(|x| x.condition == c).count())
        .max()
        .unwrap_or(1)
        .max(1);
    // A bar's column: a panel's width less its margins and y label area
    // (`ChartBuilder` below), over its bars.
    let column = (panels_size(conditions.len(), most, FLAT_TICKS).0 as i32
        / conditions.len().clamp(1, 3) as i32
        - 2 * 16
        - 80)
        / most as i32;
    let desc_h = text_size(x_desc.0, DESC_PX).1.max(text_size(x_desc.1, DESC_PX).1);
    let (upright, x_labels) = tick_layout(labels, column, desc_h);
    let size = panels_size(conditions.len(), most, x_labels);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let (plots, key) = root.split_vertically(size.1 - FIG3_KEY);
    let cols = conditions.len().clamp(1, 3);
    let rows = conditions.len().max(1).div_ceil(3);
    let panels = plots.split_evenly((rows, cols));
    // Every panel's plotting area has the same size: its margins and label
    // areas (`ChartBuilder` below) taken off a panel titled on a scratch
    // bitmap (a title is drawn when it is measured).
    let (plot_w, plot_h) = match panels.first() {
        Some(area) => {
            let (pw, ph) = area.dim_in_pixel();
            let mut scratch = vec![0u8; pw as usize * ph as usize * 3];
            let measure = BitMapBackend::with_buffer(&mut scratch, (pw, ph)).into_drawing_area();
            let (w, h) = measure.titled("x", ("sans-serif", 34)).map_err(&err)?.dim_in_pixel();
            ((w as i32 - 2 * 16 - 80).max(1), (h as i32 - 2 * 16 - x_labels as i32).max(1))
        }
        None => (1, 1),
    };
    // The value labels' font: two lines that fit a bar's column; whisker
    // caps within it too.
    let column = plot_w / most as i32;
    let cap_half = (column / 2 - 4).clamp(4, 22);
    let mut label_px = 20;
    while label_px > 10 {
        let widest = cells
            .iter()
            .flat_map(value_label)
            .map(|l| {
                root.estimate_text_size(&l, &TextStyle::from(("sans-serif", label_px).into_font()))
                    .map_or(0, |s| s.0)
            })
            .max()
            .unwrap_or(0);
        if (widest as i32) + 2 * LABEL_GAP <= column - 4 {
            break;
        }
        label_px -= 1;
    }
    let label_h = 2 * (label_px + 2) + 2 * LABEL_GAP;
    // The y axis: room above each bar's top for its label.
    let room = |c: &CellSummary| if c.reached < c.n { label_h + LABEL_GAP } else { 0 } + 8;
    let ymax = cells
        .iter()
        .map(|c| {
            let top = bar_top(c);
            top / (1.0 - f64::from(room(c)) / f64::from(plot_h)).max(0.2)
        })
        .fold(1.0, f64::max);
    let mut drawn = Drawn {
        figure: Bounds { x0: 0, y0: 0, x1: size.0 as i32, y1: (size.1 - FIG3_KEY) as i32 },
        ..Drawn::default()
    };
    for (condition, area) in conditions.iter().zip(panels.iter()) {
        let (of, of_labels): (Vec<&CellSummary>, Vec<&String>) =
            cells.iter().zip(labels).filter(|(c, _)| c.condition == *condition).unzip();
        let m = of.len() as i32;
        let area = area.titled(condition.name(), ("sans-serif", 34)).map_err(&err)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(16)
            .x_label_area_size(x_labels)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..f64::from(m.max(1)), 0.0..ymax)
            .map_err(&err)?;
        let desc = if condition.has_predictor() { x_desc.0 } else { x_desc.1 };
        // Bar i spans x = i..i + 1; its tick label is drawn below its middle.
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_label_formatter(&|_| String::new())
            .x_desc(desc)
            .y_desc("trials to 95% (thousands)")
            .y_label_formatter(&|y| format!("{y:.0}"))
            .label_style(("sans-serif", TICK_PX.0))
            .axis_desc_style(("sans-serif", DESC_PX))
            .draw()
            .map_err(&err)?;
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        drawn.panels.push(Bounds { x0: xs.start, y0: ys.start, x1: xs.end, y1: ys.end });
        // Plotters draws the description at the bottom of the x label area, centred.
        let (dw, dh) = text_size(desc, DESC_PX);
        let (mid, bottom) = ((xs.start + xs.end) / 2, ys.end + x_labels as i32);
        drawn.x_descs.push(Bounds { x0: mid - dw / 2, y0: bottom - dh, x1: mid + dw - dw / 2, y1: bottom });
        let plotting = chart.plotting_area().clone();
        let at = |x: f64, y: f64| plotting.map_coordinate(&(x, y));
        for (i, label) in of_labels.iter().enumerate() {
            let x = at(i as f64 + 0.5, 0.0).0;
            let y = ys.end + TICK_GAP;
            let (style, tick) = if upright {
                let (w, h) = text_size(label, TICK_PX.1);
                let font = ("sans-serif", TICK_PX.1).into_font().transform(FontTransform::Rotate90);
                let style = TextStyle::from(font).pos(Pos::new(HPos::Left, VPos::Center));
                (style, Bounds { x0: x - h / 2, y0: y, x1: x + h - h / 2, y1: y + w })
            } else {
                let (w, h) = text_size(label, TICK_PX.0);
                let style = TextStyle::from(("sans-serif", TICK_PX.0).into_font())
                    .pos(Pos::new(HPos::Center, VPos::Top));
                (style, Bounds { x0: x - w / 2, y0: y, x1: x + w - w / 2, y1: y + h })
            };
            root.draw(&Text::new(label.to_string(), (x, y), style)).map_err(&err)?;
            drawn.ticks.push(tick);
        }
        if let Some((y, _)) = reference.filter(|_| *condition != Condition::Random) {
            let dashes =
                DashedLineSeries::new([(0.0, y), (f64::from(m), y)], 12, 8, REFERENCE_RED.stroke_width(3));
            chart.draw_series(dashes).map_err(&err)?;
        }
        for (i, c) in of.iter().enumerate() {
            let i = i as i32;
            let fill = if c.trials_to_criterion.is_some() { BAR_BLUE } else { BAR_GREY };
            let height = bar_height(c);
            let (left, right) = (f64::from(i), f64::from(i + 1));
            let (l, r) = (at(left, 0.0), at(right, height));
            let mut bar = Rectangle::new([(left, 0.0), (right, height)], fill.filled());
            bar.set_margin(0, 0, 14, 14);
            chart.draw_series(std::iter::once(bar)).map_err(&err)?;
            drawn.marks.push(Bounds::around((l.0 + 14, l.1), (r.0 - 14, r.1)));
            let centre = (l.0 + r.0) / 2;
            let y_at = |y: f64| at(left, y).1;
            if let Some(t) = c.trials_to_criterion {
                let (lo, hi) = (t.low / 1000.0, t.high / 1000.0);
                let (top, bottom) = (y_at(hi), y_at(lo));
                let whisker = PathElement::new(vec![(centre, top), (centre, bottom)], BLACK.stroke_width(2));
                root.draw(&whisker).map_err(&err)?;
                for y in [top, bottom] {
                    let cap = PathElement::new(
                        vec![(centre - cap_half, y), (centre + cap_half, y)],
                        BLACK.stroke_width(2),
                    );
                    root.draw(&cap).map_err(&err)?;
                }
                drawn.marks.push(Bounds {
                    x0: centre - cap_half - 1,
                    y0: top - 1,
                    x1: centre + cap_half + 1,
                    y1: bottom + 1,
                });
            }
            if c.reached < c.n {
                let top = y_at(bar_top(c)) - 1;
                let lines = value_label(c);
                let font = ("sans-serif", label_px).into_font();
                let width = lines
                    .iter()
                    .map(|l| root.estimate_text_size(l, &TextStyle::from(font.clone())).map_or(0, |s| s.0))
                    .max();
                let half = width.unwrap_or(0) as i32 / 2 + LABEL_GAP;
                let b = Bounds {
                    x0: centre - half,
                    y0: top - LABEL_GAP - label_h,
                    x1: centre + half,
                    y1: top - LABEL_GAP,
                };
                let backdrop = Rectangle::new([(b.x0, b.y0), (b.x1, b.y1)], WHITE.mix(0.85).filled());
                root.draw(&backdrop).map_err(&err)?;
                let style = font.color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top));
                for (k, line) in lines.iter().enumerate() {
                    let y = b.y0 + LABEL_GAP + k as i32 * (label_px + 2);
                    root.draw(&Text::new(line.clone(), (centre, y), style.clone())).map_err(&err)?;
                }
                drawn.labels.push(b);
            }
        }
    }
    draw_bar_key(&key, reference.map(|(_, l)| l), &err)?;
    root.present().map_err(&err)?;
    Ok(drawn)
}

/// The top of a cell's bar in thousands of trials: the mean trials to
/// criterion, or the run length where none reached it.
fn bar_height(c: &CellSummary) -> f64 {
    c.trials_to_criterion.map_or(c.trials as f64, |t| t.mean) / 1000.0
}

/// The top of a cell's bar and whisker, in thousands of trials.
fn bar_top(c: &CellSummary) -> f64 {
    bar_height(c).max(c.trials_to_criterion.map_or(0.0, |t| t.high / 1000.0))
}

/// Figure 3's key: what a blue bar, its whisker, a grey bar and a label
/// mean, and the reference line's label.
fn draw_bar_key<DB: DrawingBackend>(
    key: &DrawingArea<DB, plotters::coord::Shift>,
    reference: Option<&str>,
    err: &impl Fn(DrawingAreaErrorKind<DB::ErrorType>) -> Error,
) -> Result<()> {
    let mut items: Vec<(Option<RGBColor>, String)> = vec![
        (Some(BAR_BLUE), "mean trials to 95% of the replications that reached it; whisker: its 95% interval".into()),
        (Some(BAR_GREY), "no replication reached 95%: the bar stands at the run length".into()),
        (None, "0.89 over 11/20 above a bar: mean final learnable performance, reached/n (no label: all reached)".into()),
    ];
    if let Some(r) = reference {
        items.push((Some(REFERENCE_RED), format!("dashed line: {r}")));
    }
    let (w, _) = key.dim_in_pixel();
    let line = (FIG3_KEY as i32 - 10) / 4;
    let mut px = 20;
    let widest = |px: u32| {
        items
            .iter()
            .map(|(_, t)| {
                key.estimate_text_size(t, &TextStyle::from(("sans-serif", px).into_font())).map_or(0, |s| s.0)
            })
            .max()
    };
    while px > 10 && widest(px).unwrap_or(0) as i32 + 70 > w as i32 {
        px -= 1;
    }
    for (k, (colour, text)) in items.iter().enumerate() {
        let y = 6 + k as i32 * line;
        match colour {
            Some(c) if *c == REFERENCE_RED => {
                let mid = y + line / 2;
                key.draw(&PathElement::new(vec![(20, mid), (34, mid)], c.stroke_width(3))).map_err(err)?;
                key.draw(&PathElement::new(vec![(42, mid), (56, mid)], c.stroke_width(3))).map_err(err)?;
            }
            Some(c) => {
                key.draw(&Rectangle::new([(20, y + 3), (56, y + line - 3)], c.filled())).map_err(err)?
            }
            None => {}
        }
        let style = ("sans-serif", px).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
        key.draw(&Text::new(text.clone(), (66, y + line / 2), style)).map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::stats::MeanCi;

    fn cell(
        condition: Condition,
        lr: f64,
        reached: usize,
        ttc: Option<(f64, f64, f64)>,
        trials: u64,
    ) -> CellSummary {
        CellSummary {
            condition,
            predictor_lr: lr,
            n: 20,
            reached,
            trials,
            trials_to_criterion: ttc.map(|(mean, low, high)| MeanCi { mean, low, high }),
            final_learnable: Some(MeanCi { mean: 0.885, low: 0.8, high: 0.95 }),
        }
    }

    /// Asserts the layout rule: no label box meets another, a bar or a
    /// whisker, and each stays inside a panel's plotting area.
    fn assert_clear(drawn: &Drawn, labels: usize) {
        assert_eq!(drawn.labels.len(), labels);
        for (i, a) in drawn.labels.iter().enumerate() {
            for b in &drawn.labels[i + 1..] {
                assert!(!a.intersects(b), "labels {a:?} and {b:?} meet");
            }
            for m in &drawn.marks {
                assert!(!a.intersects(m), "label {a:?} covers the bar or whisker {m:?}");
            }
            assert!(
                drawn.panels.iter().any(|p| p.x0 <= a.x0 && a.x1 <= p.x1 && p.y0 <= a.y0 && a.y1 <= p.y1),
                "label {a:?} leaves its panel"
            );
        }
    }

    #[test]
    fn no_label_covers_a_bar_a_whisker_or_another_label() {
        let dir = std::env::temp_dir().join(format!("imsim-fig3-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let lrs = [0.005, 0.01, 0.02, 0.05, 0.1];
        // The paper's case: neighbours of nearly equal height with long
        // whiskers, a reference line under them, labels on most bars.
        let mut cells = vec![cell(Condition::Random, 0.0, 20, Some((140e3, 130e3, 150e3)), 400_000)];
        for (k, &lr) in lrs.iter().enumerate() {
            let mean = 220e3 + 20e3 * (k % 2) as f64;
            cells.push(cell(Condition::SpTd, lr, 10 + k, Some((mean, mean - 45e3, mean + 70e3)), 400_000));
            cells.push(cell(Condition::Sap, lr, 0, None, 400_000));
            cells.push(cell(Condition::Tp, lr, 20, Some((90e3, 75e3, 110e3)), 400_000));
            // A whisker reaching the run length.
            cells.push(cell(Condition::SapTd, lr, 19, Some((300e3, 200e3, 400e3)), 400_000));
        }
        let drawn = fig3(&dir.join("fig3.png"), &cells).unwrap();
        assert_clear(&drawn, 15);
        assert_eq!(drawn.panels.len(), 4, "random is the reference line, not a panel");
        // The quick look: every bar grey at the cap, random a panel of its own.
        let quick: Vec<CellSummary> = std::iter::once(cell(Condition::Random, 0.0, 0, None, 20_000))
            .chain(lrs.iter().map(|&lr| cell(Condition::Tp, lr, 0, None, 20_000)))
            .collect();
        let drawn = fig3(&dir.join("quick.png"), &quick).unwrap();
        assert_clear(&drawn, 6);
        // Nothing reached, random last (a panel of one bar): each label over its own bar.
        let none: Vec<CellSummary> = [Condition::Sap, Condition::SpTd, Condition::Tp]
            .iter()
            .flat_map(|&c| lrs.iter().map(move |&lr| cell(c, lr, 0, None, 400_000)))
            .chain(std::iter::once(cell(Condition::Random, 0.0, 0, None, 400_000)))
            .collect();
        let drawn = fig3(&dir.join("none.png"), &none).unwrap();
        assert_clear(&drawn, 16);
        for (label, bar) in drawn.labels.iter().zip(&drawn.marks) {
            let off = (label.x0 + label.x1 - bar.x0 - bar.x1).abs();
            assert!(off <= 2, "label {label:?} centred over its bar {bar:?}");
            assert!(label.y1 <= bar.y0, "label {label:?} above its bar {bar:?}");
        }
        // Many narrow bars: the labels' font shrinks to their columns.
        let many: Vec<CellSummary> = (0..12)
            .map(|k| cell(Condition::Sp, 0.001 * f64::from(k + 1), 3, Some((50e3, 40e3, 60e3)), 100_000))
            .collect();
        let labels: Vec<String> = many.iter().map(|c| c.predictor_lr.to_string()).collect();
        let drawn = bar_panels(&dir.join("many.png"), &many, &labels, ("η_p", ""), None).unwrap();
        assert_clear(&drawn, 12);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Asserts the tick labels' layout rule: one per bar, each whole in the
    /// figure under its panel's plotting area, none meeting another or an
    /// axis description. Returns whether they stand upright.
    fn assert_ticks_clear(drawn: &Drawn, bars: usize) -> bool {
        assert_eq!(drawn.ticks.len(), bars);
        let f = drawn.figure;
        for (i, t) in drawn.ticks.iter().enumerate() {
            assert!(
                f.x0 <= t.x0 && t.x1 <= f.x1 && f.y0 <= t.y0 && t.y1 <= f.y1,
                "tick {t:?} leaves the figure {f:?}"
            );
            assert!(
                drawn.panels.iter().any(|p| p.x0 <= t.x0 && t.x1 <= p.x1 && p.y1 <= t.y0),
                "tick {t:?} under no panel"
            );
            for u in &drawn.ticks[i + 1..] {
                assert!(!t.intersects(u), "ticks {t:?} and {u:?} meet");
            }
            for d in &drawn.x_descs {
                assert!(!t.intersects(d), "tick {t:?} meets the axis description {d:?}");
            }
        }
        let upright = drawn.ticks.iter().all(|t| t.y1 - t.y0 > t.x1 - t.x0);
        assert!(upright || drawn.ticks.iter().all(|t| t.y1 - t.y0 < t.x1 - t.x0), "all flat or all upright");
        upright
    }

    #[test]
    fn tick_labels_stand_whole_clear_of_each_other_and_the_axis_description() {
        let dir = std::env::temp_dir().join(format!("imsim-ticks-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let lrs = [0.005, 0.01, 0.02, 0.05, 0.1];
        // Figure 3's η_p: flat under their bars.
        let cells: Vec<CellSummary> = [Condition::Tp, Condition::Sp]
            .iter()
            .flat_map(|&c| lrs.iter().map(move |&lr| cell(c, lr, 20, Some((90e3, 75e3, 110e3)), 400_000)))
            .collect();
        let drawn = fig3(&dir.join("fig3.png"), &cells).unwrap();
        assert!(!assert_ticks_clear(&drawn, 10), "η_p flat");
        // The predictor-semantics study: 25 variant × η_p bars a panel,
        // their names upright; and names twice as long, the panels taller.
        for long in [false, true] {
            let names = ["h1-reached", "h2-first", "h2-mean-error", "h3-trial", "h4-trial-first"];
            let (mut cells, mut labels) = (Vec::new(), Vec::new());
            for c in [Condition::Sap, Condition::Sp] {
                for name in names {
                    for &lr in &lrs {
                        cells.push(cell(c, lr, 0, None, 400_000));
                        let name = if long { format!("{name}-with-a-longer-name") } else { name.to_string() };
                        labels.push(format!("{name} η={lr}"));
                    }
                }
            }
            let path = dir.join(format!("variants-{long}.png"));
            let drawn = bar_panels(&path, &cells, &labels, ("variant", "variant"), None).unwrap();
            assert!(assert_ticks_clear(&drawn, 50), "25 names upright");
            assert_clear(&drawn, 50);
        }
        // Four bars whose names do not fit flat stand upright too.
        let few: Vec<CellSummary> =
            lrs[..4].iter().map(|&lr| cell(Condition::Tp, lr, 20, None, 100_000)).collect();
        let labels: Vec<String> =
            lrs[..4].iter().map(|lr| format!("a rather long variant name at η={lr}")).collect();
        let drawn = bar_panels(&dir.join("few.png"), &few, &labels, ("variant", "variant"), None).unwrap();
        assert!(assert_ticks_clear(&drawn, 4), "long names upright");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
