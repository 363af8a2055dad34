//! One file per subcommand.

pub mod calibrate;
pub mod experiment;
pub mod plot;
pub mod run;
