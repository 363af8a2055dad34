//! What reaches the terminal: stdout that never panics and one-line
//! messages (`print.rs`, the `out!`/`outln!` macros), the lines for a
//! person on stderr (`notice.rs`, the one stderr writer), and the progress
//! bar (`progress.rs`).

pub mod notice;
pub mod print;
pub mod progress;
