//! The physics and numerics tests in one binary (fewer binaries to link): exact answers and
//! convergence tables against stored references (geometry, surface, stokes, membrane,
//! tracer, reference), dynamics and the validation cases. Run one part with its module
//! name as the filter, e.g. `cargo test --release --test physics stokes::`.

mod common;

#[path = "physics/dynamics.rs"]
mod dynamics;
#[path = "physics/geometry.rs"]
mod geometry;
#[path = "physics/membrane.rs"]
mod membrane;
#[path = "physics/reference.rs"]
mod reference;
#[path = "physics/stokes.rs"]
mod stokes;
#[path = "physics/surface.rs"]
mod surface;
#[path = "physics/tracer.rs"]
mod tracer;
#[path = "physics/validation.rs"]
mod validation;
