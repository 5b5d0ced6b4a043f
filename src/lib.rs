//! rbcflow: red blood cell membrane models in Stokes flow, reproducing Puthumana et al.,
//! "Assessment of coupled bilayer-cytoskeleton modelling strategy for red blood cell
//! dynamics in flow" (JFM 2024), with an isogeometric boundary element method on Loop
//! subdivision surfaces.
//!
//! Layout (data flows downwards): [`mesh`] (control-mesh topology, subdivision) ->
//! [`surface`] (exact Loop evaluation, limit masks, differential geometry) ->
//! [`quadrature`] and [`tabulate`] (basis at quadrature points) -> [`measures`] (area,
//! volume, moments) -> [`shapes`] (sphere, spheroid, Evans-Fung discocyte) -> [`sample`]
//! (display triangulations) -> [`io`] (VTU). Physics modules do no I/O. [`plot`] draws
//! figures (PNG and SVG) from plain data and knows no physics.

pub mod bench;
pub mod error;
pub mod file_lock;
pub mod interrupt;
pub mod io;
pub mod linalg;
pub mod measures;
pub mod membrane;
pub mod mesh;
pub mod model;
pub mod observe;
pub mod pipeline;
pub mod plot;
pub mod quadrature;
pub mod sample;
pub mod scene;
pub mod shapes;
pub mod sim;
pub mod stokes;
pub mod surface;
pub mod tabulate;
pub mod validation;

pub use mesh::{ControlMesh, Point};
pub use surface::LoopSurface;
