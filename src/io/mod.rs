//! File formats. Only this module (and the CLI) touches files.

pub mod snapshot;
pub mod vtu;
