//! What the table is: its file name, columns, row-group size and formats.

/// The table's file name in a job's directory.
pub const EVALUATIONS: &str = "evaluations.parquet";

/// Rows per row group (the last one holds the rest): 2¹⁷, about 41
/// replications of 401 evaluations × 8 tasks, so the paper matrix's
/// 1,668,160 rows are 13 groups and a group's buffers stay near 20 MB.
pub const ROW_GROUP_ROWS: usize = 1 << 17;

/// The table's columns, in file order: name, Parquet type, meaning.
pub const COLUMNS: [(&str, &str, &str); 15] = [
    ("variant", "string", "the model variant (empty when the experiment has none)"),
    ("condition", "string", "the condition: tp, tp-pi, sp, sap, sp-td, sap-td, random"),
    ("predictor_lr", "double", "the predictor learning rate η_p (0 for random)"),
    ("replication", "int64", "the replication's index within its cell"),
    ("seed", "uint64", "the replication's seed (docs/model.md §7)"),
    ("evaluation", "int64", "the evaluation's index within the replication (0: before training)"),
    ("trial", "int64", "training trials done at the evaluation"),
    ("moves", "int64", "training moves done at the evaluation"),
    ("task", "uint8", "the task (object) index"),
    ("task_class", "string", "the task's class in the configuration: easy, difficult, impossible"),
    ("performance", "double", "touches / evaluation trials of the task's expert"),
    ("probability", "double", "the selector's probability of choosing the task"),
    ("k", "double", "the selector unit K of the task"),
    ("share", "double", "the task's share of the training trials since the previous evaluation"),
    (
        "predictor",
        "double",
        "tp, tp-pi: u; sp, sap, sp-td, sap-td: mean p of the task's trials since the previous evaluation",
    ),
];

/// A file format of the table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Apache Parquet, zstd-compressed (default).
    #[default]
    Parquet,
    /// CSV with a header line, floats in shortest round-trip form.
    Csv,
}
