//! What reaches the terminal: stdout that never panics and one-line
//! messages (`print.rs`, the `out!`/`outln!` macros), and the progress bar
//! (`progress.rs`).

pub mod print;
pub mod progress;
