//! `rbcflow bench membrane`: cost and finite-difference accuracy of each membrane part on
//! the perturbed Evans-Fung discocyte (every control point displaced by up to 0.02 per
//! component, deterministic; current state = perturbed shape scaled by 1.05, reference =
//! unperturbed shape), one record per level and part:
//!
//! | part | `seconds` | `fd_rel_error` |
//! |---|---|---|
//! | `mass` | assemble + factorise `M` | none (`null`); `roundtrip_rel_error` = `|M^-1 M c - c| / |c|` instead |
//! | `skalak` (G_s = 1, C = 2), `neo-hookean` (G_s = 1), `helfrich` (K = 5e-3, C0 = 4), `area` (k_s = 167) | one energy + nodal forces | central difference along `F` (h = 1e-5), relative |
//! | `tension` | one Schur-complement solve (drag mobility) | central difference of the nodal areas against `D d`, relative |
//! | `sliding` | one sliding velocity (projection + mass solve) | none (`null`); `normal_fraction` instead |
//!
//! Every record has `level`, `part`, `seconds`, `fd_rel_error`, `control_points`,
//! `quadrature_points`, plus part-specific fields.

use std::sync::Arc;

use serde_json::{json, Value};

use super::{check_level, median_time, BenchError};
use crate::membrane::check::{directional_check, Xorshift};
use crate::membrane::incompressibility::{nodal_areas, TensionParams};
use crate::membrane::*;
use crate::mesh::Point;
use crate::shapes::{Axis, ShapeKind, ShapeSpec};

/// Levels accepted by the benchmark.
pub const LEVELS: (usize, usize) = (1, 5);

/// Runs the benchmark at each level; returns the records in order.
pub fn run(levels: &[usize]) -> Result<Vec<Value>, BenchError> {
    let mut out = Vec::new();
    for &level in levels {
        check_level(level, LEVELS)?;
        out.extend(level_records(level)?);
    }
    Ok(out)
}

fn level_records(level: usize) -> Result<Vec<Value>, BenchError> {
    let shape = ShapeSpec {
        kind: ShapeKind::Biconcave,
        axis: Axis::Z,
        level,
    }
    .build()?;
    let (quad_s, quad) = median_time(1, || {
        MembraneQuadrature::new(&shape.surface, MechanicsParams::default())
    });
    let quad = quad?;
    let mut rng = Xorshift::new(7);
    let cur: Vec<Point> = shape
        .control
        .iter()
        .map(|p| (p + rng.point() * 0.02) * 1.05)
        .collect();
    let n = cur.len();
    let base = |part: &str, seconds: f64, fd: Option<f64>| -> Value {
        json!({
            "level": level,
            "part": part,
            "seconds": seconds,
            "fd_rel_error": fd,
            "control_points": n,
            "quadrature_points": quad.n_points(),
        })
    };
    let mut records = Vec::new();

    // Mass matrix.
    let (mass_s, mass) = median_time(3, || MassMatrix::new(&quad, &cur));
    let mass = Arc::new(mass?);
    let c = rng.points(n);
    let back = mass.solve(&mass.apply(&c));
    let proj_err = back
        .iter()
        .zip(&c)
        .map(|(a, b)| (a - b).norm_squared())
        .sum::<f64>()
        .sqrt()
        / c.iter().map(|v| v.norm_squared()).sum::<f64>().sqrt();
    let (solve_s, _) = median_time(5, || mass.solve(&c));
    let mut r = base("mass", mass_s, None);
    r["roundtrip_rel_error"] = json!(proj_err);
    r["solve_seconds"] = json!(solve_s);
    r["tabulation_seconds"] = json!(quad_s);
    r["nonzeros"] = json!(mass.matrix().nnz());
    records.push(r);

    // Energies.
    let s = area::area(&quad, &cur, None)?;
    let parts: Vec<Box<dyn MembraneEnergy>> = vec![
        Box::new(Hyperelastic::new(
            quad.clone(),
            HyperelasticLaw::Skalak {
                shear_modulus: 1.0,
                area_ratio: 2.0,
            },
            &shape.control,
        )?),
        Box::new(Hyperelastic::new(
            quad.clone(),
            HyperelasticLaw::NeoHookean { shear_modulus: 1.0 },
            &shape.control,
        )?),
        Box::new(Helfrich::new(quad.clone(), 5e-3, 4.0)?),
        Box::new(AreaConstraint::area(quad.clone(), 167.0, 0.98 * s)?),
    ];
    for part in &parts {
        let mut f = vec![Point::zeros(); n];
        let (secs, w) = median_time(5, || part.forces(&cur, &mut f));
        let w = w?;
        let fmax = f.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let dir: Vec<Point> = f.iter().map(|v| v / fmax).collect();
        let chk = directional_check(part.as_ref(), &cur, &dir, 1e-5)?;
        let (energy_s, _) = median_time(5, || part.energy(&cur));
        let mut r = base(part.name(), secs, Some(chk.rel_error));
        r["energy"] = json!(w);
        r["energy_only_seconds"] = json!(energy_s);
        records.push(r);
    }

    // Tension: D as the Jacobian of the nodal areas, and one Schur solve.
    let (setup_s, solver) = median_time(1, || {
        TensionSolver::new(&quad, &cur, mass.clone(), TensionParams::default())
    });
    let solver = solver?;
    let d = rng.points(n);
    let h = 1e-5;
    let shifted =
        |sgn: f64| -> Vec<Point> { cur.iter().zip(&d).map(|(x, v)| x + v * (sgn * h)).collect() };
    let (ap, am) = (
        nodal_areas(&quad, &shifted(1.0))?,
        nodal_areas(&quad, &shifted(-1.0))?,
    );
    let dd = solver.divergence().apply(&d);
    let (num, den) = ap
        .iter()
        .zip(&am)
        .zip(&dd)
        .fold((0.0, 0.0), |(nu, de), ((p, m), e)| {
            let fd = (p - m) / (2.0 * h);
            (nu + (fd - e) * (fd - e), de + e * e)
        });
    let v_free: Vec<Point> = cur
        .iter()
        .map(|x| Point::new(x.x * x.y, x.z * x.z, (2.0 * x.x).sin()))
        .collect();
    let drag = LocalDrag::new(1.0)?;
    let (solve_s, sol) = median_time(3, || solver.solve(&drag, &v_free, None));
    let sol = sol?;
    let mut r = base("tension", solve_s, Some((num / den).sqrt()));
    r["setup_seconds"] = json!(setup_s);
    r["mobility"] = json!("local drag (v = f)");
    r["report"] = serde_json::to_value(sol.report).unwrap_or(Value::Null);
    records.push(r);

    // Sliding.
    let sliding = Sliding::new(quad.clone(), &cur, mass.clone())?;
    let mut f = vec![Point::zeros(); n];
    parts[0].forces(&cur, &mut f)?;
    let q = mass.solve(&f);
    let (slide_s, w) = median_time(5, || sliding.sliding_velocity(&q, 1.0));
    let w = w?;
    let mut r = base("sliding", slide_s, None);
    r["normal_fraction"] = json!(sliding.normal_fraction(&w)?);
    r["force_normal_fraction"] = json!(sliding.normal_fraction(&q)?);
    records.push(r);
    Ok(records)
}
