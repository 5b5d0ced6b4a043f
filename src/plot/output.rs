//! Writing one picture twice, as PNG and as SVG, through the same drawing code.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::glyphs::GlyphText;
use super::{font, PlotError};

/// Something drawable on any `plotters` backend (the white background is already
/// painted when `draw` is called).
pub(crate) trait Picture {
    /// Picture size in pixels, `(width, height)`.
    fn size(&self) -> (u32, u32);
    /// Draws the picture on `root`, whose pixel (0, 0) is the picture's top-left.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

/// Writes `picture` to `png` and to `svg`, creating their parent directories. The PNG
/// path must end in `.png` (the encoder picks the format from it).
pub(crate) fn write_both<P: Picture>(picture: &P, png: &Path, svg: &Path) -> Result<(), PlotError> {
    font::ensure_registered()?;
    let is_png = png
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        return Err(PlotError::Path {
            file: png.to_path_buf(),
            reason: "a PNG path must end in .png".into(),
        });
    }
    let (w, h) = picture.size();
    if w == 0 || h == 0 {
        return Err(PlotError::Layout(format!("picture of {w} x {h} pixels")));
    }
    for file in [png, svg] {
        create_parent(file)?;
    }
    let failed = |file: &Path| {
        let file = file.to_path_buf();
        move |e: &dyn std::fmt::Display| PlotError::Draw {
            file,
            cause: e.to_string(),
        }
    };
    {
        let backend = GlyphText::new(BitMapBackend::new(png, (w, h))).ok_or_else(|| {
            PlotError::Font("DejaVu Sans bytes are not a usable TrueType font".into())
        })?;
        let root = backend.into_drawing_area();
        paint(&root, picture).map_err(|e| failed(png)(&e))?;
    }
    {
        let root = SVGBackend::new(svg, (w, h)).into_drawing_area();
        paint(&root, picture).map_err(|e| failed(svg)(&e))?;
    }
    Ok(())
}

/// White background, the picture, then the backend's flush (where the files are written).
fn paint<DB: DrawingBackend, P: Picture>(
    root: &DrawingArea<DB, Shift>,
    picture: &P,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    picture.draw(root)?;
    root.present()
}

fn create_parent(file: &Path) -> Result<(), PlotError> {
    match file.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => {
            std::fs::create_dir_all(dir).map_err(|source| PlotError::CreateDir {
                dir: dir.to_path_buf(),
                source,
            })
        }
        _ => Ok(()),
    }
}
