//! The geometry-independent half of the adaptive split of a near-singular element (the
//! solver's `adaptive_plan`, [`super::StokesSolver`]): the Loop basis at the centre of each
//! part and at the near rule's points on each final part, kept for the solver's lifetime.
//!
//! A split halves the parametric triangle of element `e` into four parts, again and again,
//! while a part's centre lies closer to the collocation point than `near_factor` times its
//! size. *Which* parts are visited depends on the geometry; the basis at a part's points
//! does not: it depends only on the element, on the part (its path of quarter splits from
//! the whole element) and on the rule. So the basis is evaluated the first time a part is
//! visited and read afterwards. Exact: the same numbers as evaluating it anew, bit for bit
//! (tests in `operator_tests.rs`: every remembered part against the basis of its triangle;
//! every adaptive plan of two level-3 assemblies against the split without the memo).
//!
//! Why: two sheets of a membrane closer than an element (the dimples of a discocyte at
//! level 3) make the split run at every collocation point of one sheet for the elements of
//! the other; each part's basis is a Loop evaluation (the box splines, or the subdivision of
//! an irregular patch). A profile of the paper extension's capsule (level 3, `perf record`
//! of `rbcflow case extension/capsule_prolx --profile paper`) put 19 % of the run in the
//! split, 14.5 % of it in `LoopSurface::basis`. Measured with the memo (`farm-bench -n 5`,
//! the same case resumed at t* = 10 for 6 steps, 1 thread, two pipeline jobs beside it):
//! CPU time 0.917 of before (median; 0.83-0.96), wall 0.95, the run's outputs identical,
//! peak memory unchanged (652 MB); a fresh process pays the first visit of every part, so
//! a whole run saves more. Memory: about 0.6 kB a part and 4 kB more for a final part at the
//! default near rule (degree 5, 7 points); the level-3 discocyte and a flattened copy left
//! 1890 parts, 1440 of them final (~7 MB).
//!
//! A part is keyed by its path: `1` for the whole element, `4 k + c` for child `c` of the
//! part `k` (so depth `d` uses `2 d + 1` bits: a split deeper than 31 would overflow the
//! key; the default `adaptive_depth` is 6, and neither a scene nor a profile can set it).

use std::collections::HashMap;
use std::sync::{Arc, OnceLock, RwLock};

use crate::surface::BasisAt;

/// The root part's key (the whole element).
pub(super) const ROOT: u64 = 1;

/// The key of child `c` (0..4) of the part keyed `key`.
pub(super) fn child_key(key: u64, c: usize) -> u64 {
    4 * key + c as u64
}

/// One part of an element's split.
pub(super) struct Part {
    /// The basis at the part's centre (first derivatives kept, second ones dropped).
    pub centre: BasisAt,
    /// The near rule's weights and basis on the part, once it has been a final part.
    leaf: OnceLock<Vec<(f64, BasisAt)>>,
}

impl Part {
    /// The near rule on this part: its weights and the basis at its points, made by `make`
    /// the first time.
    pub fn leaf(&self, make: impl FnOnce() -> Vec<(f64, BasisAt)>) -> &[(f64, BasisAt)] {
        self.leaf.get_or_init(make)
    }

    /// The near rule on this part if it has been made.
    pub fn leaf_if_made(&self) -> Option<&[(f64, BasisAt)]> {
        self.leaf.get().map(Vec::as_slice)
    }
}

/// The parts visited so far, per element.
pub(super) struct PartBasis {
    elements: Vec<RwLock<HashMap<u64, Arc<Part>>>>,
}

impl PartBasis {
    /// Empty, for a surface of `n_elements` elements.
    pub fn new(n_elements: usize) -> Self {
        Self {
            elements: (0..n_elements).map(|_| RwLock::default()).collect(),
        }
    }

    /// The part `key` of element `e`; `centre` makes the basis at its centre the first time.
    pub fn part(&self, e: usize, key: u64, centre: impl FnOnce() -> BasisAt) -> Arc<Part> {
        let map = &self.elements[e];
        if let Some(p) = map.read().expect("no panic while held").get(&key) {
            return p.clone();
        }
        let made = Arc::new(Part {
            centre: centre(),
            leaf: OnceLock::new(),
        });
        map.write()
            .expect("no panic while held")
            .entry(key)
            .or_insert(made)
            .clone()
    }

    /// Parts remembered, and how many of them hold the rule's points: a diagnostic.
    pub fn counts(&self) -> (usize, usize) {
        let (mut parts, mut leaves) = (0, 0);
        self.for_each(|_, _, p| {
            parts += 1;
            leaves += usize::from(p.leaf_if_made().is_some());
        });
        (parts, leaves)
    }

    /// `f(element, key, part)` for every part remembered.
    pub fn for_each(&self, mut f: impl FnMut(usize, u64, &Part)) {
        for (e, m) in self.elements.iter().enumerate() {
            for (&key, p) in m.read().expect("no panic while held").iter() {
                f(e, key, p);
            }
        }
    }
}

impl std::fmt::Debug for PartBasis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (parts, leaves) = self.counts();
        f.debug_struct("PartBasis")
            .field("parts", &parts)
            .field("leaves", &leaves)
            .finish()
    }
}
