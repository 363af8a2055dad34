//! What the table is: its columns, row-group size and formats (its file names are `crate::outdir::layout`'s).

/// Rows per row group (the last one holds the rest): 2¹⁷, about 41
/// replications of 401 evaluations × 8 tasks, so the paper matrix's
/// 1,668,160 rows are 13 groups (`imsim export` of it peaks at 38 MB).
pub const ROW_GROUP_ROWS: usize = 1 << 17;

/// The table's columns, in file order, with their Parquet types (the
/// schema of [`crate::table::parquet::SCHEMA`]; their meaning is in
/// `docs/tables.md`, whose schema table a test holds to this list).
pub const COLUMNS: [(&str, &str); 15] = [
    ("variant", "string"),
    ("condition", "string"),
    ("predictor_lr", "double"),
    ("replication", "int64"),
    ("seed", "uint64"),
    ("evaluation", "int64"),
    ("trial", "int64"),
    ("moves", "int64"),
    ("task", "uint8"),
    ("task_class", "string"),
    ("performance", "double"),
    ("probability", "double"),
    ("k", "double"),
    ("share", "double"),
    ("predictor", "double"),
];

/// A file format of the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Apache Parquet, zstd-compressed (default).
    Parquet,
    /// CSV with a header line, floats in shortest round-trip form.
    Csv,
}
