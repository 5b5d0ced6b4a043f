//! The two schematic figures of the paper, drawn from primitives (no data):
//! - [`fig01_models`]: its figure 1, the four membrane models and the surface force
//!   densities on their layers;
//! - [`fig08_shear_frame`]: its figure 8, the shear-flow frame (x, y, z), the cell frame
//!   (X, Y, Z) and the angles θ and φ.

use std::path::Path;

use plotters::style::RGBColor;

use super::output;
use super::PlotError;

mod fig01;
mod fig08;

/// Writes figure 1: a 2 x 2 grid, one cell per membrane model in the paper's colour:
/// (a) vesicle — the lipid bilayer (BL) alone, fluid and incompressible, with the
///     bending force f^e⊥ and the tension force f^γ of the incompressibility constraint;
/// (b) capsule — one elastic layer, with the in-plane elastic force f^e∥ and f^e⊥;
/// (c) vesicle-capsule — a fluid incompressible BL (f^γ, f^e⊥) over an elastic
///     spectrin cytoskeleton (SC, f^e∥), joined by junctions with friction, so that the
///     layers slide: v^BL ≠ v^SC;
/// (d) capsule-capsule — the BL as a second, nearly shear-free capsule (f^e∥, f^e⊥)
///     over the elastic SC (f^e∥), sliding likewise.
///
/// Each cell shows a patch of membrane (outer fluid above, cytoplasm below): a
/// bilayer as two leaflets of lipid heads and tails, an elastic layer as a spring
/// network with junction nodes; forces are black arrows, velocities grey ones.
pub fn fig01_models(png: &Path, svg: &Path) -> Result<(), PlotError> {
    output::write_both(&fig01::Models, png, svg)
}

/// Writes figure 8: the shear flow v = γ̇ y e_x as its linear velocity profile in the
/// shear plane (x: flow, y: velocity gradient, z: vorticity), and a discocyte at the
/// origin with its symmetry axis Z. The dashed projection of Z onto the shear plane
/// makes the inclination angle θ with y; Z makes the orbit angle φ with z (θ = 35°,
/// φ = 55°). Oblique view with the shear plane as the page (θ at true size, z receding
/// to the lower left). The cell's in-plane axes X, Y are not drawn: in this view they
/// would fall onto x and y.
pub fn fig08_shear_frame(png: &Path, svg: &Path) -> Result<(), PlotError> {
    output::write_both(&fig08::ShearFrame, png, svg)
}

/// Black for arrows and labels; grey for secondary labels.
const INK: RGBColor = RGBColor(0, 0, 0);
const MUTED: RGBColor = RGBColor(105, 105, 105);
