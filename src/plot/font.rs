//! The one font of the figures, embedded in the binary.
//!
//! DejaVu Sans 2.37 (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera licence, see
//! `assets/fonts/README.md`) is registered with `plotters`' `ab_glyph` font table under
//! the generic family name [`FAMILY`] ("sans-serif"), the family `plotters` uses for
//! every text it draws by default (tick labels, legend), so no text can reach for
//! another font. The `ab_glyph` table knows only registered fonts: an unregistered
//! family is an error, never a system fallback.

use std::sync::OnceLock;

use plotters::style::FontStyle;

use super::PlotError;

/// The family every text of the figures uses.
pub const FAMILY: &str = "sans-serif";

/// The bytes of DejaVu Sans 2.37.
pub const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font under [`FAMILY`], once per process (later calls return
/// the first call's outcome). Every writer of this module calls it before drawing.
pub fn ensure_registered() -> Result<(), PlotError> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS)
            .map_err(|_| "DejaVu Sans bytes are not a usable TrueType font".to_string())
    })
    .clone()
    .map_err(PlotError::Font)
}
