//! imsim's integration tests: one binary (ripgrep's layout), one module per
//! subject. A new test goes into the module of what it guards, named for the
//! behaviour it checks; the issue that asked for it goes in that module's
//! `//!` header (or the test's doc comment), not in a file name. Helpers
//! shared by several modules live in `common/`; data in `bad-inputs/`.
//! Unit tests stay inline in `src/` and `systems/`, next to their code.

// Helpers: the command under test, scratch directories, small runs.
mod common;

// The code itself: the layer order of `src/`, no import circle, no file
// over 600 lines, `unsafe` only where allowed, the README's map.
mod architecture;

// The model's bits: a replication depends on its seed and parameters
// alone (threads, batches, grouping); the pinned digests; the schedule's
// one declared order.
mod determinism;
mod golden;
mod schedule;

// The command line: parsing, exit codes, its messages, and every broken
// config, experiment file and checkpoint manifest of `bad-inputs/`
// refused in one line.
mod bad_inputs;
mod cli;
mod command_line;

// Jobs: `imsim experiment` and `imsim plot`; checkpoint and resume (any
// stop, any signal, a full disk); shards and `imsim merge`, and a shard
// run again.
mod experiment;
mod resume;
mod shard_rerun;
mod shards;

// What a job writes: the MCAP logs (schemas, read-back, `inspect`), their
// bytes whatever made them, what a viewer needs of them; the evaluations
// table; the live view, which changes no file, and its server.
mod evaluations_table;
mod live;
mod live_server;
mod log_bytes;
mod logs;
mod viewer_logs;

// Hostile input and hostile conditions: closed stdout, a second process,
// damaged logs, tampered manifests, names that would leave `--out`
// (`reliability`); what may write near a job's files (`job_files`); two
// signals at once (`signals`); one command's finished results never
// overwritten by another's, `--force`, and what merge refuses (`refusals`).
mod job_files;
mod refusals;
mod reliability;
mod signals;
