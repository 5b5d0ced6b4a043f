//! The system tests in one binary: the command line, the pipeline end to end, the
//! parsers under random input, nothing lost (processes and signals), Slurm. Run one part
//! with its module name as the filter, e.g. `cargo test --release --test system pipeline::`.

mod common;

#[path = "system/cli.rs"]
mod cli;
#[path = "system/parsers.rs"]
mod parsers;
#[path = "system/pipeline.rs"]
mod pipeline;
#[path = "system/reliability.rs"]
mod reliability;
#[path = "system/slurm.rs"]
mod slurm;
