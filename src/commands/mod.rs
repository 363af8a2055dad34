//! One file per subcommand.

pub mod calibrate;
pub mod experiment;
pub mod export;
pub mod inspect;
pub mod merge;
pub mod plot;
pub mod resume;
pub mod run;
