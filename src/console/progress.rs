//! The progress bar: drawn on a terminal, hidden otherwise (indicatif hides
//! its stderr target when stderr is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `total` training trials with the given label (and a message
/// the caller may set, e.g. the replications done).
pub fn trials_bar(total: u64, label: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix} {bar:40} {msg}  {human_pos}/{human_len} trials  {per_sec}  eta {eta}",
    ) {
        bar.set_style(style);
    }
    bar.set_prefix(label.to_string());
    bar
}
