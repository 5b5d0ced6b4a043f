//! `snapshot_NNN.json`: the state of a run at a snapshot time on the control points, from
//! which the limit surface and its fields can be evaluated again at any refinement (the
//! pipeline's sections and surface maps). The `.vtu` written beside it holds the same
//! state sampled for display.
//!
//! Fields (JSON object): `time` (t*), `positions` (control points, `R`),
//! `bilayer_velocity` and `cytoskeleton_velocity` (at the control points, `R/t*`; equal for
//! single layers), `area_change` (nodal `A_j/A_j^ref - 1` of the elastic layer, `A_j = int N_j
//! dS`).

use serde::{Deserialize, Serialize};

use crate::mesh::Point;

/// One snapshot on the control points (module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodalSnapshot {
    pub time: f64,
    pub positions: Vec<Point>,
    pub bilayer_velocity: Vec<Point>,
    pub cytoskeleton_velocity: Vec<Point>,
    pub area_change: Vec<f64>,
}

impl NodalSnapshot {
    /// Checks that every field has one value per control point and is finite.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        for (name, len) in [
            ("bilayer_velocity", self.bilayer_velocity.len()),
            ("cytoskeleton_velocity", self.cytoskeleton_velocity.len()),
            ("area_change", self.area_change.len()),
        ] {
            if len != n {
                return Err(format!("{name} has {len} values for {n} control points"));
            }
        }
        let finite = self
            .positions
            .iter()
            .chain(&self.bilayer_velocity)
            .chain(&self.cytoskeleton_velocity)
            .all(|p| p.iter().all(|v| v.is_finite()))
            && self.area_change.iter().all(|v| v.is_finite())
            && self.time.is_finite();
        if finite {
            Ok(())
        } else {
            Err("a value is not finite".into())
        }
    }
}

/// Writes `snap` as JSON.
pub fn write_json(snap: &NodalSnapshot, w: impl std::io::Write) -> serde_json::Result<()> {
    serde_json::to_writer(w, snap)
}

/// Reads a snapshot written by [`write_json`] and checks it ([`NodalSnapshot::validate`]).
pub fn read_json(r: impl std::io::Read) -> Result<NodalSnapshot, String> {
    let s: NodalSnapshot = serde_json::from_reader(r).map_err(|e| e.to_string())?;
    s.validate()?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact_and_bad_lengths_are_rejected() {
        let p = vec![
            Point::new(0.1, -2.0 / 3.0, 1e-300),
            Point::new(1.0, 2.0, 3.0),
        ];
        let s = NodalSnapshot {
            time: 1.0 / 3.0,
            positions: p.clone(),
            bilayer_velocity: p.clone(),
            cytoskeleton_velocity: p.clone(),
            area_change: vec![0.25, -1.0 / 7.0],
        };
        let mut buf = Vec::new();
        write_json(&s, &mut buf).unwrap();
        assert_eq!(read_json(&buf[..]).unwrap(), s);
        let bad = NodalSnapshot {
            area_change: vec![0.0],
            ..s
        };
        let mut buf = Vec::new();
        write_json(&bad, &mut buf).unwrap();
        let e = read_json(&buf[..]).unwrap_err();
        assert!(e.contains("area_change has 1 values for 2"), "{e}");
    }
}
