//! The membrane terms of a model, listed once per layer.
//!
//! A term is an energy `W_h(X)` with its nodal forces `F = -dW_h/dX`, the way the
//! linearisation sees it (a local density with point Hessians, or a global constraint
//! split into a local part and rank-one terms, [`JacobianTerm`]) and the energy group it
//! reports under. The energies ([`Model::energies`]), the evaluation (the forces of each
//! layer, `F_BL` and `F_SC`) and the linearisation (`dF/dX`) all loop over
//! [`Model::terms`], so a term added to the model is in all three or in none.
//!
//! Order (the order of the sums, so the results are bitwise those of the hand-written
//! loops this replaces): the bilayer's elastic term (referred to the state's bilayer
//! reference map when it has one), bending, the global area constraint, then the
//! cytoskeleton's elastic term.

use std::borrow::Cow;

use super::{Energies, Model, ModelError, State};
use crate::membrane::{Hyperelastic, JacobianTerm, MembraneEnergy};

/// The energy group of a term ([`Energies`]); it also says on which layer the force acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    BilayerElastic,
    Bending,
    Area,
    CytoskeletonElastic,
}

impl Group {
    /// Whether the force acts on the cytoskeleton (else on the bilayer, or the single layer).
    pub fn on_cytoskeleton(self) -> bool {
        self == Group::CytoskeletonElastic
    }
}

/// One membrane term.
pub struct Term<'a> {
    pub group: Group,
    pub energy: &'a dyn MembraneEnergy,
    pub jacobian: JacobianTerm<'a>,
}

impl Energies {
    /// Adds `w` to the energy of `group`.
    pub fn add(&mut self, group: Group, w: f64) {
        match group {
            Group::BilayerElastic => self.bilayer_elastic += w,
            Group::Bending => self.bending += w,
            Group::Area => self.area += w,
            Group::CytoskeletonElastic => self.cytoskeleton_elastic += w,
        }
    }

    /// Sets `total` to the sum of the groups.
    pub fn finish(mut self) -> Self {
        self.total = self.bilayer_elastic + self.cytoskeleton_elastic + self.bending + self.area;
        self
    }
}

impl Model {
    /// The bilayer's elastic term with the reference of `state` (its reference map, if it
    /// carries one), to be passed to [`Self::terms`].
    pub(crate) fn bilayer_layer(
        &self,
        state: &State,
    ) -> Result<Option<Cow<'_, Hyperelastic>>, ModelError> {
        Ok(match (&self.bilayer_elastic, &state.bilayer_reference) {
            (None, _) => None,
            (Some(h), None) => Some(Cow::Borrowed(h)),
            (Some(h), Some(r)) => {
                let mut h = h.clone();
                h.set_reference(r)?;
                Some(Cow::Owned(h))
            }
        })
    }

    /// Every membrane term of the model (module documentation), with the bilayer's elastic
    /// term `bilayer` from [`Self::bilayer_layer`].
    pub(crate) fn terms<'a>(&'a self, bilayer: Option<&'a Hyperelastic>) -> Vec<Term<'a>> {
        let mut t = Vec::new();
        if let Some(h) = bilayer {
            t.push(Term {
                group: Group::BilayerElastic,
                energy: h,
                jacobian: JacobianTerm::Local(h),
            });
        }
        if let Some(h) = &self.helfrich {
            t.push(Term {
                group: Group::Bending,
                energy: h,
                jacobian: JacobianTerm::Local(h),
            });
        }
        if let Some(a) = &self.area {
            t.push(Term {
                group: Group::Area,
                energy: a,
                jacobian: JacobianTerm::Global(a),
            });
        }
        if let Some(h) = &self.cytoskeleton_elastic {
            t.push(Term {
                group: Group::CytoskeletonElastic,
                energy: h,
                jacobian: JacobianTerm::Local(h),
            });
        }
        t
    }
}
