//! One file per subcommand.

pub mod calibrate;
pub mod run;
