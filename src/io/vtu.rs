//! Export of a triangle surface as a VTK XML `UnstructuredGrid` file (`.vtu`).
//!
//! The writer is pure formatting: it validates a borrowed [`TriangleSurface`] and writes
//! it into any [`std::io::Write`] the caller provides (a file, a `Vec<u8>`, a socket).
//! All data arrays are written in the XML `ascii` format, which `meshio` (Python),
//! ParaView and VTK read; no raw appended binary section is produced.
//!
//! Layout of the file:
//!
//! * `Points`: `Float64`, 3 components, one point per line;
//! * `Cells`: `connectivity` (`Int64`, three point indices per triangle), `offsets`
//!   (`Int64`, `3 (k + 1)` for triangle `k`) and `types` (`UInt8`, all equal to
//!   [`VTK_TRIANGLE`] = 5);
//! * `PointData`: the point vector arrays (`Float64`, 3 components) followed by the
//!   point scalar arrays (`Float64`, 1 component), in the order given;
//! * `FieldData`: one `Float64` array with a single tuple per global scalar, which
//!   `meshio` exposes as `mesh.field_data[name]` (a one-element array).
//!
//! Floating-point values are written with Rust's shortest representation that
//! round-trips exactly (`{:e}`, e.g. `1e-1`, `-2.5e3`), so reading the file back
//! reproduces every `f64` bit for bit.
//!
//! Validation happens before the first byte is written: an invalid surface leaves the
//! writer untouched. The checks are: every triangle index is smaller than the number of
//! points, every point array has one entry per point, every array name is non-empty,
//! made of XML-safe characters and unique within its section, and every value
//! (coordinates included) is finite. The writer does not judge the geometry (closedness,
//! orientation, degenerate triangles); `scripts/check_mesh.py` does.

use std::io::Write;

use thiserror::Error;

/// VTK cell type code of a linear triangle (`VTK_TRIANGLE`).
pub const VTK_TRIANGLE: u8 = 5;

/// Name used in error messages for the point coordinates.
const POINTS_NAME: &str = "Points";

/// Number of integer or scalar values written on one line of a one-component array.
const VALUES_PER_LINE: usize = 6;

/// A triangle surface together with the data to be exported with it, all borrowed.
///
/// `points[i]` are the Cartesian coordinates of point `i`; `triangles[k]` lists three
/// point indices, whose order defines the orientation of triangle `k` (counter-clockwise
/// seen from outside for an outward-oriented closed surface). Each entry of
/// `point_vectors` / `point_scalars` is `(name, values)` with `values[i]` belonging to
/// point `i`; `field_scalars` are global `(name, value)` pairs such as the enclosed
/// volume or the simulation time.
///
/// Build it either as a struct literal or with [`TriangleSurface::new`] and the
/// chaining helpers:
///
/// ```ignore
/// let surface = TriangleSurface::new(&points, &triangles)
///     .with_point_vectors("normal", &normals)
///     .with_point_scalars("mean_curvature", &h)
///     .with_field_scalar("time", t);
/// ```
#[derive(Debug, Clone)]
pub struct TriangleSurface<'a> {
    /// Point coordinates.
    pub points: &'a [[f64; 3]],
    /// Triangles as triples of indices into `points`.
    pub triangles: &'a [[usize; 3]],
    /// Point data with three components per point, as `(name, values)`.
    pub point_vectors: Vec<(&'a str, &'a [[f64; 3]])>,
    /// Point data with one component per point, as `(name, values)`.
    pub point_scalars: Vec<(&'a str, &'a [f64])>,
    /// Global scalars, written as VTK `FieldData`, as `(name, value)`.
    pub field_scalars: Vec<(&'a str, f64)>,
}

impl<'a> TriangleSurface<'a> {
    /// A surface with geometry only and no attached data.
    #[must_use]
    pub fn new(points: &'a [[f64; 3]], triangles: &'a [[usize; 3]]) -> Self {
        Self {
            points,
            triangles,
            point_vectors: Vec::new(),
            point_scalars: Vec::new(),
            field_scalars: Vec::new(),
        }
    }

    /// Attaches a three-component point array (e.g. unit normals or velocities).
    #[must_use]
    pub fn with_point_vectors(mut self, name: &'a str, values: &'a [[f64; 3]]) -> Self {
        self.point_vectors.push((name, values));
        self
    }

    /// Attaches a one-component point array (e.g. mean curvature or tension).
    #[must_use]
    pub fn with_point_scalars(mut self, name: &'a str, values: &'a [f64]) -> Self {
        self.point_scalars.push((name, values));
        self
    }

    /// Attaches a global scalar written as `FieldData`.
    #[must_use]
    pub fn with_field_scalar(mut self, name: &'a str, value: f64) -> Self {
        self.field_scalars.push((name, value));
        self
    }
}

/// Why a surface could not be written.
#[derive(Debug, Error)]
pub enum VtuError {
    /// A triangle refers to a point that does not exist.
    #[error(
        "triangle {triangle} (corner {corner}) refers to point {index}, \
         but the surface has only {num_points} points"
    )]
    IndexOutOfRange {
        /// Index of the offending triangle.
        triangle: usize,
        /// Which of its three corners (0, 1 or 2).
        corner: usize,
        /// The point index found there.
        index: usize,
        /// Number of points of the surface.
        num_points: usize,
    },

    /// A point array does not have exactly one entry per point.
    #[error("point array `{name}` has {len} entries, but the surface has {num_points} points")]
    LengthMismatch {
        /// Name of the array.
        name: String,
        /// Number of entries it has.
        len: usize,
        /// Number of points of the surface.
        num_points: usize,
    },

    /// An array name is empty or contains characters outside `[A-Za-z0-9_.-]`.
    #[error(
        "array name {name:?} is not allowed: names must be non-empty and use only \
         ASCII letters, digits, '_', '-' and '.'"
    )]
    InvalidName {
        /// The rejected name.
        name: String,
    },

    /// Two arrays of the same section (`PointData` or `FieldData`) share a name;
    /// readers such as `meshio` would silently keep only one of them.
    #[error("array name `{name}` is used more than once in {section}")]
    DuplicateName {
        /// The repeated name.
        name: String,
        /// `"PointData"` or `"FieldData"`.
        section: &'static str,
    },

    /// A value is NaN or infinite. `index` is the point index for point arrays and
    /// `Points`, and 0 for a field scalar; `component` is `None` for scalars.
    #[error("array `{name}` has a non-finite value {value} at index {index}{}", component_suffix(*.component))]
    NonFinite {
        /// Name of the array (`Points` for the coordinates).
        name: String,
        /// Entry (point) index.
        index: usize,
        /// Component (0, 1 or 2) for three-component arrays, `None` for scalars.
        component: Option<usize>,
        /// The offending value.
        value: f64,
    },

    /// The underlying writer failed.
    #[error("I/O error while writing the VTU file: {0}")]
    Io(#[from] std::io::Error),
}

fn component_suffix(component: Option<usize>) -> String {
    match component {
        Some(c) => format!(", component {c}"),
        None => String::new(),
    }
}

/// Validates `surface` and writes it as an ASCII VTK XML `UnstructuredGrid` into `out`.
///
/// Nothing is written when validation fails (see the module documentation for the
/// list of checks). The output is buffered internally and flushed before returning,
/// so passing an unbuffered `std::fs::File` (or `&mut File`) is fine.
///
/// # Errors
///
/// A [`VtuError`] describing the first invalid entry found, or [`VtuError::Io`] when
/// `out` fails.
pub fn write_vtu<W: Write>(surface: &TriangleSurface, out: W) -> Result<(), VtuError> {
    validate(surface)?;
    let mut out = std::io::BufWriter::new(out);
    write_validated(surface, &mut out)?;
    out.flush()?;
    Ok(())
}

/// Runs every check of [`write_vtu`] without writing anything.
///
/// # Errors
///
/// The first problem found, as a [`VtuError`] (never [`VtuError::Io`]).
pub fn validate(surface: &TriangleSurface) -> Result<(), VtuError> {
    let num_points = surface.points.len();

    check_vectors(POINTS_NAME, surface.points)?;

    for (triangle, corners) in surface.triangles.iter().enumerate() {
        for (corner, &index) in corners.iter().enumerate() {
            if index >= num_points {
                return Err(VtuError::IndexOutOfRange {
                    triangle,
                    corner,
                    index,
                    num_points,
                });
            }
        }
    }

    let point_names = surface
        .point_vectors
        .iter()
        .map(|(name, _)| *name)
        .chain(surface.point_scalars.iter().map(|(name, _)| *name));
    check_names(point_names, "PointData")?;
    check_names(
        surface.field_scalars.iter().map(|(name, _)| *name),
        "FieldData",
    )?;

    for &(name, values) in &surface.point_vectors {
        check_len(name, values.len(), num_points)?;
        check_vectors(name, values)?;
    }
    for &(name, values) in &surface.point_scalars {
        check_len(name, values.len(), num_points)?;
        check_scalars(name, values)?;
    }
    for &(name, value) in &surface.field_scalars {
        check_scalars(name, &[value])?;
    }
    Ok(())
}

fn check_len(name: &str, len: usize, num_points: usize) -> Result<(), VtuError> {
    if len == num_points {
        Ok(())
    } else {
        Err(VtuError::LengthMismatch {
            name: name.to_owned(),
            len,
            num_points,
        })
    }
}

fn check_vectors(name: &str, values: &[[f64; 3]]) -> Result<(), VtuError> {
    for (index, v) in values.iter().enumerate() {
        for (component, &value) in v.iter().enumerate() {
            if !value.is_finite() {
                return Err(VtuError::NonFinite {
                    name: name.to_owned(),
                    index,
                    component: Some(component),
                    value,
                });
            }
        }
    }
    Ok(())
}

fn check_scalars(name: &str, values: &[f64]) -> Result<(), VtuError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(VtuError::NonFinite {
            name: name.to_owned(),
            index,
            component: None,
            value: values[index],
        }),
    }
}

/// Names are written verbatim into XML attributes, so they are restricted to
/// characters that need no escaping anywhere: `[A-Za-z0-9_.-]`.
fn is_safe_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
}

fn check_names<'n>(
    names: impl Iterator<Item = &'n str>,
    section: &'static str,
) -> Result<(), VtuError> {
    let mut seen: Vec<&str> = Vec::new();
    for name in names {
        if !is_safe_name(name) {
            return Err(VtuError::InvalidName {
                name: name.to_owned(),
            });
        }
        if seen.contains(&name) {
            return Err(VtuError::DuplicateName {
                name: name.to_owned(),
                section,
            });
        }
        seen.push(name);
    }
    Ok(())
}

fn write_validated<W: Write>(s: &TriangleSurface, out: &mut W) -> std::io::Result<()> {
    let num_points = s.points.len();
    let num_cells = s.triangles.len();

    writeln!(out, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        out,
        r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">"#
    )?;
    writeln!(out, "  <UnstructuredGrid>")?;

    if !s.field_scalars.is_empty() {
        writeln!(out, "    <FieldData>")?;
        for &(name, value) in &s.field_scalars {
            writeln!(
                out,
                r#"      <DataArray type="Float64" Name="{name}" NumberOfTuples="1" format="ascii">{value:e}</DataArray>"#
            )?;
        }
        writeln!(out, "    </FieldData>")?;
    }

    writeln!(
        out,
        r#"    <Piece NumberOfPoints="{num_points}" NumberOfCells="{num_cells}">"#
    )?;

    if !s.point_vectors.is_empty() || !s.point_scalars.is_empty() {
        writeln!(out, "      <PointData>")?;
        for &(name, values) in &s.point_vectors {
            open_array(out, "Float64", name, 3)?;
            write_triples(out, values, |x, w| write!(w, "{x:e}"))?;
            close_array(out)?;
        }
        for &(name, values) in &s.point_scalars {
            open_array(out, "Float64", name, 1)?;
            write_rows(out, values, |x, w| write!(w, "{x:e}"))?;
            close_array(out)?;
        }
        writeln!(out, "      </PointData>")?;
    }

    writeln!(out, "      <Points>")?;
    open_array(out, "Float64", POINTS_NAME, 3)?;
    write_triples(out, s.points, |x, w| write!(w, "{x:e}"))?;
    close_array(out)?;
    writeln!(out, "      </Points>")?;

    writeln!(out, "      <Cells>")?;
    open_array(out, "Int64", "connectivity", 1)?;
    write_triples(out, s.triangles, |i, w| write!(w, "{i}"))?;
    close_array(out)?;
    open_array(out, "Int64", "offsets", 1)?;
    let offsets: Vec<usize> = (1..=num_cells).map(|k| 3 * k).collect();
    write_rows(out, &offsets, |o, w| write!(w, "{o}"))?;
    close_array(out)?;
    open_array(out, "UInt8", "types", 1)?;
    let types = vec![VTK_TRIANGLE; num_cells];
    write_rows(out, &types, |t, w| write!(w, "{t}"))?;
    close_array(out)?;
    writeln!(out, "      </Cells>")?;

    writeln!(out, "    </Piece>")?;
    writeln!(out, "  </UnstructuredGrid>")?;
    writeln!(out, "</VTKFile>")?;
    Ok(())
}

fn open_array<W: Write>(
    out: &mut W,
    vtk_type: &str,
    name: &str,
    components: usize,
) -> std::io::Result<()> {
    writeln!(
        out,
        r#"        <DataArray type="{vtk_type}" Name="{name}" NumberOfComponents="{components}" format="ascii">"#
    )
}

fn close_array<W: Write>(out: &mut W) -> std::io::Result<()> {
    writeln!(out, "        </DataArray>")
}

/// One triple per line, values separated by single spaces.
fn write_triples<T: Copy, W: Write>(
    out: &mut W,
    rows: &[[T; 3]],
    mut fmt: impl FnMut(T, &mut W) -> std::io::Result<()>,
) -> std::io::Result<()> {
    for row in rows {
        out.write_all(b"          ")?;
        fmt(row[0], out)?;
        out.write_all(b" ")?;
        fmt(row[1], out)?;
        out.write_all(b" ")?;
        fmt(row[2], out)?;
        out.write_all(b"\n")?;
    }
    Ok(())
}

/// [`VALUES_PER_LINE`] values per line, separated by single spaces.
fn write_rows<T: Copy, W: Write>(
    out: &mut W,
    values: &[T],
    mut fmt: impl FnMut(T, &mut W) -> std::io::Result<()>,
) -> std::io::Result<()> {
    for line in values.chunks(VALUES_PER_LINE) {
        out.write_all(b"          ")?;
        for (k, &v) in line.iter().enumerate() {
            if k > 0 {
                out.write_all(b" ")?;
            }
            fmt(v, out)?;
        }
        out.write_all(b"\n")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tetrahedron connectivity (faces counter-clockwise seen from outside for a regular
    /// placement) on coordinates chosen to stress float formatting: -0.0, a subnormal,
    /// 1e300, 1/3, pi and 1 - eps. The writer does not judge geometry.
    fn tetrahedron() -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
        let points = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.1, -0.0],
            [1.0 / 3.0, 1e300, 5e-324],
            [-2.5e-17, std::f64::consts::PI, 1.0 - f64::EPSILON],
        ];
        let triangles = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        (points, triangles)
    }

    fn to_string(surface: &TriangleSurface) -> String {
        let mut buf = Vec::new();
        write_vtu(surface, &mut buf).expect("valid surface must be written");
        String::from_utf8(buf).expect("output must be UTF-8")
    }

    /// A minimal XML well-formedness check for the subset this writer produces:
    /// balanced, properly nested elements, a single root, no stray `<` or `&`.
    /// Returns the sequence of start tags (name and raw attribute text).
    fn parse_tags(xml: &str) -> Vec<(String, String)> {
        let body = xml
            .strip_prefix(r#"<?xml version="1.0"?>"#)
            .expect("XML declaration first");
        let mut stack: Vec<String> = Vec::new();
        let mut starts = Vec::new();
        let mut roots = 0;
        let mut rest = body;
        while let Some(lt) = rest.find('<') {
            let text = &rest[..lt];
            assert!(
                !text.contains('&') && !text.contains('>'),
                "bad text {text:?}"
            );
            if stack.is_empty() {
                assert!(text.trim().is_empty(), "text outside the root: {text:?}");
            }
            let gt = rest[lt..].find('>').expect("unterminated tag") + lt;
            let tag = &rest[lt + 1..gt];
            assert!(!tag.contains('<'), "nested '<' in tag {tag:?}");
            if let Some(name) = tag.strip_prefix('/') {
                let open = stack.pop().expect("closing tag without opening tag");
                assert_eq!(open, name.trim(), "mismatched closing tag");
            } else {
                let self_closing = tag.ends_with('/');
                let tag = tag.trim_end_matches('/');
                let (name, attrs) = tag.split_once(' ').unwrap_or((tag, ""));
                assert!(!name.is_empty(), "empty tag name");
                assert_eq!(attrs.matches('"').count() % 2, 0, "unbalanced quotes");
                if stack.is_empty() {
                    roots += 1;
                }
                starts.push((name.to_owned(), attrs.to_owned()));
                if !self_closing {
                    stack.push(name.to_owned());
                }
            }
            rest = &rest[gt + 1..];
        }
        assert!(rest.trim().is_empty(), "trailing text {rest:?}");
        assert!(stack.is_empty(), "unclosed elements {stack:?}");
        assert_eq!(roots, 1, "exactly one root element");
        starts
    }

    fn attr<'x>(attrs: &'x str, key: &str) -> Option<&'x str> {
        let pat = format!("{key}=\"");
        let start = attrs.find(&pat)? + pat.len();
        let len = attrs[start..].find('"')?;
        Some(&attrs[start..start + len])
    }

    /// The whitespace-separated text content of the `DataArray` named `name`.
    fn array_text<'x>(xml: &'x str, name: &str) -> &'x str {
        let pat = format!("Name=\"{name}\"");
        let at = xml.find(&pat).unwrap_or_else(|| panic!("no array {name}"));
        let start = xml[at..].find('>').unwrap() + at + 1;
        let end = xml[start..].find("</DataArray>").unwrap() + start;
        &xml[start..end]
    }

    fn floats(xml: &str, name: &str) -> Vec<f64> {
        array_text(xml, name)
            .split_whitespace()
            .map(|t| t.parse().unwrap_or_else(|e| panic!("{name}: {t:?}: {e}")))
            .collect()
    }

    fn ints(xml: &str, name: &str) -> Vec<usize> {
        array_text(xml, name)
            .split_whitespace()
            .map(|t| t.parse().unwrap_or_else(|e| panic!("{name}: {t:?}: {e}")))
            .collect()
    }

    #[test]
    fn tetrahedron_is_well_formed_and_round_trips() {
        let (points, triangles) = tetrahedron();
        let normals: Vec<[f64; 3]> = points.iter().map(|p| [p[0], -p[1], 0.5]).collect();
        let h = [-1.0, 0.25, 1e-12, -7.0e22];
        let surface = TriangleSurface::new(&points, &triangles)
            .with_point_vectors("normal", &normals)
            .with_point_scalars("mean_curvature", &h)
            .with_field_scalar("volume", 1.0 / 6.0)
            .with_field_scalar("time", -0.0);
        let xml = to_string(&surface);
        let starts = parse_tags(&xml);

        let root = &starts[0];
        assert_eq!(root.0, "VTKFile");
        assert_eq!(attr(&root.1, "type"), Some("UnstructuredGrid"));

        let pieces: Vec<_> = starts.iter().filter(|(n, _)| n == "Piece").collect();
        assert_eq!(pieces.len(), 1);
        assert_eq!(attr(&pieces[0].1, "NumberOfPoints"), Some("4"));
        assert_eq!(attr(&pieces[0].1, "NumberOfCells"), Some("4"));

        let arrays: Vec<_> = starts.iter().filter(|(n, _)| n == "DataArray").collect();
        let names: Vec<_> = arrays.iter().filter_map(|(_, a)| attr(a, "Name")).collect();
        assert_eq!(
            names,
            [
                "volume",
                "time",
                "normal",
                "mean_curvature",
                "Points",
                "connectivity",
                "offsets",
                "types"
            ]
        );
        for (_, a) in &arrays {
            assert_eq!(attr(a, "format"), Some("ascii"));
        }

        // Bit-exact round trip of every float, including -0.0 and a subnormal.
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let flat = |v: &[[f64; 3]]| v.iter().flatten().copied().collect::<Vec<_>>();
        assert_eq!(bits(&floats(&xml, "Points")), bits(&flat(&points)));
        assert_eq!(bits(&floats(&xml, "normal")), bits(&flat(&normals)));
        assert_eq!(bits(&floats(&xml, "mean_curvature")), bits(&h));
        assert_eq!(bits(&floats(&xml, "volume")), bits(&[1.0 / 6.0]));
        assert_eq!(bits(&floats(&xml, "time")), bits(&[-0.0]));

        let connectivity: Vec<usize> = triangles.iter().flatten().copied().collect();
        assert_eq!(ints(&xml, "connectivity"), connectivity);
        assert_eq!(ints(&xml, "offsets"), [3, 6, 9, 12]);
        assert_eq!(ints(&xml, "types"), [5, 5, 5, 5]);
    }

    #[test]
    fn geometry_only_surface_has_no_data_sections() {
        let (points, triangles) = tetrahedron();
        let xml = to_string(&TriangleSurface::new(&points, &triangles));
        parse_tags(&xml);
        assert!(!xml.contains("PointData"));
        assert!(!xml.contains("FieldData"));
    }

    #[test]
    fn long_arrays_wrap_and_keep_their_count() {
        // 20 triangles over 12 points (the connectivity need not form a surface for
        // the writer): offsets and types span several lines.
        let points: Vec<[f64; 3]> = (0..12).map(|i| [f64::from(i), 0.0, 0.0]).collect();
        let triangles: Vec<[usize; 3]> = (0..20)
            .map(|k| [k % 12, (k + 1) % 12, (k + 5) % 12])
            .collect();
        let xml = to_string(&TriangleSurface::new(&points, &triangles));
        parse_tags(&xml);
        let offsets = ints(&xml, "offsets");
        assert_eq!(offsets, (1..=20).map(|k| 3 * k).collect::<Vec<_>>());
        assert_eq!(ints(&xml, "types").len(), 20);
        assert!(array_text(&xml, "offsets").trim().lines().count() > 1);
    }

    #[test]
    fn bad_index_is_reported_with_its_position() {
        let (points, mut triangles) = tetrahedron();
        triangles[2][1] = 4;
        let mut buf = Vec::new();
        let err = write_vtu(&TriangleSurface::new(&points, &triangles), &mut buf).unwrap_err();
        match err {
            VtuError::IndexOutOfRange {
                triangle,
                corner,
                index,
                num_points,
            } => assert_eq!((triangle, corner, index, num_points), (2, 1, 4, 4)),
            other => panic!("unexpected error {other:?}"),
        }
        assert!(buf.is_empty(), "nothing is written for an invalid surface");
        let msg = write_vtu(&TriangleSurface::new(&points, &triangles), Vec::new())
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("triangle 2") && msg.contains("point 4"),
            "{msg}"
        );
    }

    #[test]
    fn nan_is_reported_with_array_name_and_index() {
        let (points, triangles) = tetrahedron();
        let mut h = [0.0; 4];
        h[3] = f64::NAN;
        let surface = TriangleSurface::new(&points, &triangles).with_point_scalars("tension", &h);
        let err = write_vtu(&surface, Vec::new()).unwrap_err();
        match &err {
            VtuError::NonFinite {
                name,
                index,
                component,
                value,
            } => {
                assert_eq!((name.as_str(), *index, *component), ("tension", 3, None));
                assert!(value.is_nan());
            }
            other => panic!("unexpected error {other:?}"),
        }
        let msg = err.to_string();
        assert!(
            msg.contains("`tension`") && msg.contains("index 3"),
            "{msg}"
        );
    }

    #[test]
    fn non_finite_coordinates_vectors_and_field_scalars_are_rejected() {
        let (mut points, triangles) = tetrahedron();
        let normals = vec![[0.0, 0.0, 1.0]; 4];
        let mut bad_normals = normals.clone();
        bad_normals[1][2] = f64::INFINITY;

        let s =
            TriangleSurface::new(&points, &triangles).with_point_vectors("normal", &bad_normals);
        let err = write_vtu(&s, Vec::new()).unwrap_err();
        assert!(
            matches!(&err, VtuError::NonFinite { name, index: 1, component: Some(2), .. } if name == "normal"),
            "{err:?}"
        );
        assert!(err.to_string().contains("component 2"), "{err}");

        let s = TriangleSurface::new(&points, &triangles).with_field_scalar("time", f64::NAN);
        let err = write_vtu(&s, Vec::new()).unwrap_err();
        assert!(
            matches!(&err, VtuError::NonFinite { name, .. } if name == "time"),
            "{err:?}"
        );

        points[2][0] = f64::NEG_INFINITY;
        let err = write_vtu(&TriangleSurface::new(&points, &triangles), Vec::new()).unwrap_err();
        assert!(
            matches!(&err, VtuError::NonFinite { name, index: 2, component: Some(0), .. } if name == "Points"),
            "{err:?}"
        );
    }

    #[test]
    fn length_mismatch_is_reported_with_both_sizes() {
        let (points, triangles) = tetrahedron();
        let h = [1.0; 3];
        let s = TriangleSurface::new(&points, &triangles).with_point_scalars("h", &h);
        let err = write_vtu(&s, Vec::new()).unwrap_err();
        assert!(
            matches!(&err, VtuError::LengthMismatch { name, len: 3, num_points: 4 } if name == "h"),
            "{err:?}"
        );
    }

    #[test]
    fn unsafe_empty_and_duplicate_names_are_rejected() {
        let (points, triangles) = tetrahedron();
        let h = [1.0; 4];
        let n = [[0.0, 0.0, 1.0]; 4];
        for bad in ["", "a\"b", "x<y", "a&b", "two words", "é"] {
            let s = TriangleSurface::new(&points, &triangles).with_point_scalars(bad, &h);
            let err = write_vtu(&s, Vec::new()).unwrap_err();
            assert!(
                matches!(&err, VtuError::InvalidName { name } if name == bad),
                "{err:?}"
            );
        }
        let s = TriangleSurface::new(&points, &triangles)
            .with_point_vectors("u", &n)
            .with_point_scalars("u", &h);
        let err = write_vtu(&s, Vec::new()).unwrap_err();
        assert!(
            matches!(&err, VtuError::DuplicateName { name, section: "PointData" } if name == "u"),
            "{err:?}"
        );
        // The same name in different sections is fine.
        let s = TriangleSurface::new(&points, &triangles)
            .with_point_scalars("area", &h)
            .with_field_scalar("area", 1.0);
        assert!(validate(&s).is_ok());
        let s = s.with_field_scalar("area", 2.0);
        assert!(matches!(
            validate(&s),
            Err(VtuError::DuplicateName {
                section: "FieldData",
                ..
            })
        ));
    }

    #[test]
    fn io_failure_is_reported() {
        struct Broken;
        impl Write for Broken {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(std::io::Error::other("disk full"))
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let (points, triangles) = tetrahedron();
        let err = write_vtu(&TriangleSurface::new(&points, &triangles), Broken).unwrap_err();
        assert!(matches!(err, VtuError::Io(_)), "{err:?}");
        assert!(err.to_string().contains("disk full"), "{err}");
    }
}
