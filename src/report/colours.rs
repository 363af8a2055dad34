//! The colours of the task classes every figure and both Lichtblick
//! layouts share: a hue per class, a shade per task of it.

use imsim_systems::params::TaskClass;
use plotters::style::RGBColor;

/// Shades of each task class, darkest first: green for easy, orange for
/// difficult, grey for impossible. The figures and both Lichtblick
/// layouts (`schemas/foxglove-layout.json`, `schemas/foxglove-live-layout.json`)
/// draw the `k`-th task of a class in `CLASS_SHADES[class][k % 4]`.
pub const CLASS_SHADES: [[&str; 4]; 3] = [
    ["#2ca02c", "#98df8a", "#1b6e1b", "#c7ebc0"],
    ["#ff7f0e", "#ffbb78", "#b35600", "#ffdcb8"],
    ["#9e9e9e", "#b4b4b4", "#c8c8c8", "#dadada"],
];

/// The colour of task `t` of `classes` (every task's class, in order): its
/// class's shade for its rank among the tasks of that class.
pub fn task_colour(classes: &[TaskClass], t: usize) -> &'static str {
    let class = classes.get(t).copied().unwrap_or(TaskClass::Impossible);
    let rank = classes[..t.min(classes.len())].iter().filter(|&&c| c == class).count();
    let row = match class {
        TaskClass::Easy => 0,
        TaskClass::Difficult => 1,
        TaskClass::Impossible => 2,
    };
    CLASS_SHADES[row][rank % 4]
}

/// `#rrggbb` as a colour (black if malformed: the shades are constants).
pub(crate) fn rgb(hex: &str) -> RGBColor {
    let byte = |i: usize| hex.get(i..i + 2).and_then(|h| u8::from_str_radix(h, 16).ok()).unwrap_or(0);
    RGBColor(byte(1), byte(3), byte(5))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn every_task_class_has_one_hue_in_the_figures_and_both_layouts() {
        let classes = imsim_systems::Params::default().objects.iter().map(|o| o.class).collect::<Vec<_>>();
        for layout in ["foxglove-layout.json", "foxglove-live-layout.json"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas").join(layout);
            let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
            for panel in ["Plot!performance", "Plot!probability"] {
                let paths = json["configById"][panel]["paths"].as_array().unwrap();
                for p in paths {
                    let value = p["value"].as_str().unwrap();
                    let t: usize = value.rsplit('[').next().unwrap().trim_end_matches(']').parse().unwrap();
                    let colour = p["color"].as_str().unwrap();
                    assert_eq!(colour, task_colour(&classes, t), "{layout} {panel} {value}");
                    let class = classes[t].name();
                    assert!(p["label"].as_str().unwrap().ends_with(class), "{layout} {panel} {value}");
                }
            }
        }
        // The k-th task of a class takes the class's k-th shade.
        assert_eq!(task_colour(&classes, 0), CLASS_SHADES[0][0]);
        assert_eq!(task_colour(&classes, 3), CLASS_SHADES[1][1]);
        assert_eq!(task_colour(&classes, 7), CLASS_SHADES[2][3]);
    }
}
