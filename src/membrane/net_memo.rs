//! What a [`super::MembraneQuadrature`] computed for the last few control nets it was
//! asked about: the surface points and the mass matrix.
//!
//! One evaluation of a model asks the same quadrature for the same surface points several
//! times: the hyperelastic and the bending forces, the area penalty, the volume and area
//! of the Stokes deflation, the per-step area and volume checks (5-7 passes over every
//! quadrature point at one state, measured on the capsule). Each pass recomputed
//! `x, a_1, a_2, a_11, a_12, a_22` from the control points through the tabulated basis,
//! a memory-bound sum (~0.26 us a point on one core at level 2), which was 16 % of a
//! level-2 capsule run. Likewise the mass matrix `M_ij = int N_i N_j dS` of a state was
//! assembled and factorised twice per implicit step, by the linearisation and by the
//! evaluation at the same state (5.5 % of a level-2 capsule run at the coarse rules). The
//! memo computes each once per control net.
//!
//! A hit needs the same control points bit for bit (`f64::to_bits`), and the computations
//! are deterministic, so a memoised result is the very value the computation would give:
//! no result changes, to the last bit.

use std::sync::{Arc, Mutex};

use crate::mesh::Point;

/// How many control nets are kept: the bilayer's and the cytoskeleton's of a double-layer
/// model at the two stages of a step fit.
const CAPACITY: usize = 4;

/// Most recent first: (control net, its value).
type Entries<T> = Vec<(Vec<Point>, Arc<T>)>;

/// The memo (module documentation). A clone starts empty.
#[derive(Debug)]
pub(super) struct NetMemo<T> {
    entries: Mutex<Entries<T>>,
}

impl<T> Default for NetMemo<T> {
    fn default() -> Self {
        Self {
            entries: Mutex::new(Vec::new()),
        }
    }
}

impl<T> Clone for NetMemo<T> {
    fn clone(&self) -> Self {
        Self::default()
    }
}

fn same_bits(a: &[Point], b: &[Point]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(p, q)| {
            p.x.to_bits() == q.x.to_bits()
                && p.y.to_bits() == q.y.to_bits()
                && p.z.to_bits() == q.z.to_bits()
        })
}

impl<T> NetMemo<T> {
    /// The value kept for `ctrl`, or `compute()` kept and returned. The lock is not held
    /// while computing (the computation runs in parallel); two threads that miss the same
    /// net at once both compute it, and both get a correct value.
    pub(super) fn get_or_try_insert<E>(
        &self,
        ctrl: &[Point],
        compute: impl FnOnce() -> Result<T, E>,
    ) -> Result<Arc<T>, E> {
        {
            let mut entries = self.entries.lock().expect("memo lock");
            if let Some(k) = entries.iter().position(|(c, _)| same_bits(c, ctrl)) {
                let hit = entries.remove(k);
                let value = hit.1.clone();
                entries.insert(0, hit);
                return Ok(value);
            }
        }
        let value = Arc::new(compute()?);
        let mut entries = self.entries.lock().expect("memo lock");
        entries.insert(0, (ctrl.to_vec(), value.clone()));
        entries.truncate(CAPACITY);
        Ok(value)
    }
}

#[cfg(test)]
mod tests {
    use crate::membrane::level1_discocyte as fixture;
    use crate::mesh::Point;

    /// Six nets, `control` scaled by 1.0, 1.1, ..., 1.5: more than the memo keeps.
    fn scaled_nets(control: &[Point]) -> Vec<Vec<Point>> {
        (0..6)
            .map(|k| control.iter().map(|p| p * (1.0 + 0.1 * k as f64)).collect())
            .collect()
    }

    /// Every answer of the points memo is what the basis gives directly, to the bit: for nets
    /// asked in turn (hits), after more nets than it keeps (evictions), and for a net one
    /// bit away from a kept one (a miss, not a near-hit).
    #[test]
    fn memoised_points_are_the_basis_sums_to_the_bit() {
        let (control, quad) = fixture();
        let direct = |ctrl: &[Point]| -> Vec<[u64; 18]> {
            let tab = quad.tabulation();
            tab.elements
                .iter()
                .flatten()
                .map(|q| bits(&q.basis.point(ctrl)))
                .collect()
        };
        let memo = |ctrl: &[Point]| -> Vec<[u64; 18]> {
            quad.surface_points(ctrl)
                .unwrap()
                .iter()
                .map(bits)
                .collect()
        };
        let nets = scaled_nets(&control);
        for round in 0..2 {
            for (k, c) in nets.iter().enumerate() {
                assert_eq!(memo(c), direct(c), "net {k}, round {round}");
                // Asked again at once: a hit.
                assert_eq!(memo(c), direct(c), "net {k} again");
            }
        }
        let mut near = nets[5].clone();
        near[7].x = f64::from_bits(near[7].x.to_bits() + 1);
        assert_ne!(direct(&near), direct(&nets[5]), "one bit moves some point");
        assert_eq!(memo(&near), direct(&near));
        assert!(quad.surface_points(&nets[0][1..]).is_err(), "wrong length");
    }

    /// The memoised mass matrix is the one assembled afresh, to the bit (matrix and
    /// solve), after hits and evictions.
    #[test]
    fn memoised_mass_matrix_is_the_assembled_one_to_the_bit() {
        use crate::membrane::MassMatrix;
        let (control, quad) = fixture();
        let rhs: Vec<Point> = (0..control.len())
            .map(|i| Point::new(1.0, i as f64, -0.5))
            .collect();
        let fingerprint = |m: &MassMatrix| -> Vec<u64> {
            let mut v = m
                .matrix()
                .values()
                .iter()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>();
            v.extend(
                m.solve(&rhs)
                    .iter()
                    .flat_map(|p| [p.x, p.y, p.z])
                    .map(f64::to_bits),
            );
            v
        };
        let nets = scaled_nets(&control);
        let fresh: Vec<Vec<u64>> = nets
            .iter()
            .map(|c| fingerprint(&MassMatrix::new(&quad, c).unwrap()))
            .collect();
        assert_ne!(fresh[0], fresh[1], "the nets give different matrices");
        for round in 0..2 {
            for (k, c) in nets.iter().enumerate() {
                assert_eq!(
                    fingerprint(&quad.mass_matrix(c).unwrap()),
                    fresh[k],
                    "net {k}, round {round}"
                );
                assert_eq!(
                    fingerprint(&quad.mass_matrix(c).unwrap()),
                    fresh[k],
                    "net {k} again"
                );
            }
        }
        assert!(quad.mass_matrix(&nets[0][1..]).is_err(), "wrong length");
    }

    fn bits(p: &crate::surface::SurfacePoint) -> [u64; 18] {
        let mut out = [0; 18];
        for (k, v) in [p.x, p.a1, p.a2, p.a11, p.a12, p.a22].iter().enumerate() {
            for c in 0..3 {
                out[3 * k + c] = v[c].to_bits();
            }
        }
        out
    }
}
