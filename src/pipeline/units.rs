//! From the paper's physical inputs to the solver's dimensionless parameters.
//!
//! The paper gives each flow point as an external viscosity `eta_ext` and a shear stress
//! `tau` (or a rate); the solver's units (DESIGN.md) are the volume radius `R`, the
//! membrane shear modulus `mu_s` and the time `t* = eta_ext R / mu_s`. The conversions,
//! recorded in every resolved case ([`Derived`]):
//!
//! - `R = (3 V / 4 pi)^(1/3)` (`V = 94 um^3`: `R = 2.8206 um`);
//! - `lambda = eta_int / eta_ext` (L378);
//! - shear: `gamma_dot = tau / eta_ext` when `tau` is given, and
//!   `Ca = eta_ext gamma_dot R / mu_s` (L381; `= tau R / mu_s`);
//! - extension: the dimensionless rate `eps_dot eta_ext R / mu_s` (`eps_dot t*`);
//! - friction: `C_f* = C_f R / eta_ext` (the sliding law `v_SC - v_BL = (1/C_f) f^SC`
//!   with forces in `mu_s / R` and velocities in `R / t*`), times an optional factor of
//!   the study point (the paper's "factor of ten", L614).
//!
//! Units in the names: `um` micrometres, `mPa_s` millipascal seconds, `uN_per_m`
//! micronewtons per metre, `pN_s_per_um3` piconewton seconds per cubic micrometre.

use serde::{Deserialize, Serialize};

/// Physical constants of the paper (Table 1, L110, L378).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)] // units in the names: mPa_s, uN_per_m
pub struct Constants {
    /// Cell volume `V` (um^3); 94 (L110).
    pub cell_volume_um3: f64,
    /// Membrane shear modulus `mu_s` (uN/m); 6 (Table 1).
    pub shear_modulus_uN_per_m: f64,
    /// Internal viscosity (mPa s); 10 in every run (L378).
    pub eta_int_mPa_s: f64,
    /// Bilayer-cytoskeleton friction `C_f` (pN s um^-3); 144 (Table 1, Peng et al. 2011).
    pub friction_pN_s_per_um3: f64,
}

impl Constants {
    /// `R = (3V/4pi)^(1/3)` in um.
    pub fn radius_um(&self) -> f64 {
        (3.0 * self.cell_volume_um3 / (4.0 * std::f64::consts::PI)).cbrt()
    }

    /// Checks that every constant is finite and positive, naming the key.
    pub fn validate(&self) -> Result<(), (String, f64)> {
        for (k, v) in [
            ("cell_volume_um3", self.cell_volume_um3),
            ("shear_modulus_uN_per_m", self.shear_modulus_uN_per_m),
            ("eta_int_mPa_s", self.eta_int_mPa_s),
            ("friction_pN_s_per_um3", self.friction_pN_s_per_um3),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((format!("constants.{k}"), v));
            }
        }
        Ok(())
    }
}

/// The flow of a study point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PointFlow {
    Shear,
    AxisymmetricExtension,
    PlanarExtension,
}

impl PointFlow {
    /// The scene's `flow.kind` string.
    pub fn scene_kind(self) -> &'static str {
        match self {
            PointFlow::Shear => "shear",
            PointFlow::AxisymmetricExtension => "axisymmetric-extension",
            PointFlow::PlanarExtension => "planar-extension",
        }
    }
}

/// A flow point as the paper gives it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)] // units in the names: mPa_s, Pa
pub struct Point {
    pub flow: PointFlow,
    /// External viscosity (mPa s).
    pub eta_ext_mPa_s: f64,
    /// Shear stress `tau` (Pa; shear only; give this or `rate_per_s`).
    pub shear_stress_Pa: Option<f64>,
    /// Shear rate `gamma_dot` or extension rate `eps_dot` (1/s).
    pub rate_per_s: Option<f64>,
    /// Multiplies the Table 1 friction (default 1).
    pub friction_factor: Option<f64>,
}

/// What a point resolves to, with the intermediate physical values, for the record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    pub radius_um: f64,
    /// `t* = eta_ext R / mu_s` (s).
    pub time_unit_s: f64,
    /// Shear or extension rate (1/s).
    pub rate_per_s: f64,
    /// `lambda = eta_int / eta_ext`.
    pub viscosity_ratio: f64,
    /// `Ca` (shear) or `eps_dot t*` (extension): the scene's `flow.rate`.
    pub rate: f64,
    /// `C_f* = factor C_f R / eta_ext`.
    pub friction: f64,
    /// The formulas used.
    pub formulas: &'static str,
}

/// The formulas of [`Point::derive`], as recorded.
pub const FORMULAS: &str = "R = (3V/4pi)^(1/3); t* = eta_ext R/mu_s; lambda = eta_int/eta_ext; gamma_dot = tau/eta_ext; rate = gamma_dot t* (Ca = eta_ext gamma_dot R/mu_s); C_f* = friction_factor C_f R/eta_ext";

impl Point {
    /// Converts to the solver's parameters. Errors name the key (relative to the point) and
    /// the value.
    pub fn derive(&self, c: &Constants) -> Result<Derived, (String, String)> {
        let positive = |k: &str, v: f64| -> Result<f64, (String, String)> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err((k.to_string(), format!("{v} (allowed: finite, > 0)")))
            }
        };
        let eta = positive("eta_ext_mPa_s", self.eta_ext_mPa_s)? * 1e-3;
        let rate_per_s = match (self.flow, self.shear_stress_Pa, self.rate_per_s) {
            (PointFlow::Shear, Some(tau), None) => positive("shear_stress_Pa", tau)? / eta,
            (_, None, Some(r)) => positive("rate_per_s", r)?,
            (PointFlow::Shear, Some(_), Some(_)) => {
                return Err((
                    "shear_stress_Pa".into(),
                    "given together with rate_per_s (give one)".into(),
                ))
            }
            (PointFlow::Shear, None, None) => {
                return Err((
                    "shear_stress_Pa".into(),
                    "missing (give it or rate_per_s)".into(),
                ))
            }
            (_, Some(_), _) => {
                return Err((
                    "shear_stress_Pa".into(),
                    "applies to flow = \"shear\" only (give rate_per_s)".into(),
                ))
            }
            (_, None, None) => return Err(("rate_per_s".into(), "missing".into())),
        };
        let factor = positive("friction_factor", self.friction_factor.unwrap_or(1.0))?;
        let r = c.radius_um() * 1e-6;
        let mu_s = c.shear_modulus_uN_per_m * 1e-6;
        let time_unit_s = eta * r / mu_s;
        let c_f = c.friction_pN_s_per_um3 * 1e-12 / 1e-18;
        Ok(Derived {
            radius_um: r * 1e6,
            time_unit_s,
            rate_per_s,
            viscosity_ratio: c.eta_int_mPa_s * 1e-3 / eta,
            rate: rate_per_s * time_unit_s,
            friction: factor * c_f * r / eta,
            formulas: FORMULAS,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Constants {
        Constants {
            cell_volume_um3: 94.0,
            shear_modulus_uN_per_m: 6.0,
            eta_int_mPa_s: 10.0,
            friction_pN_s_per_um3: 144.0,
        }
    }

    /// The paper's points (L398, L422, L512, L297) against the inventory's arithmetic.
    #[test]
    fn paper_points_convert_to_the_stated_numbers() {
        let c = paper();
        assert!((c.radius_um() - 2.8206).abs() < 1e-4);
        let shear = |eta: f64, tau: f64| Point {
            flow: PointFlow::Shear,
            eta_ext_mPa_s: eta,
            shear_stress_Pa: Some(tau),
            rate_per_s: None,
            friction_factor: None,
        };
        let p1 = shear(1.5, 0.01).derive(&c).unwrap();
        assert!((p1.viscosity_ratio - 6.667).abs() < 1e-3);
        assert!((p1.rate - 0.0047).abs() < 1e-4, "{}", p1.rate);
        assert!((p1.friction - 2.71e5).abs() < 0.01e5);
        let p3 = shear(24.0, 0.24).derive(&c).unwrap();
        assert!((p3.rate - 0.1128).abs() < 1e-4 && (p3.viscosity_ratio - 0.4167).abs() < 1e-4);
        assert!((p3.rate_per_s - 10.0).abs() < 1e-12);
        assert!((p3.friction - 1.69e4).abs() < 0.01e4);
        let ext = Point {
            flow: PointFlow::AxisymmetricExtension,
            eta_ext_mPa_s: 25.0,
            shear_stress_Pa: None,
            rate_per_s: Some(55.0),
            friction_factor: Some(10.0),
        }
        .derive(&c)
        .unwrap();
        assert!((ext.rate - 0.646).abs() < 1e-3 && (ext.viscosity_ratio - 0.4).abs() < 1e-12);
        assert!((ext.friction - 1.62e5).abs() < 0.01e5);
    }

    #[test]
    fn bad_points_name_the_key() {
        let c = paper();
        let mut p = Point {
            flow: PointFlow::Shear,
            eta_ext_mPa_s: f64::NAN,
            shear_stress_Pa: Some(1.0),
            rate_per_s: None,
            friction_factor: None,
        };
        assert_eq!(p.derive(&c).unwrap_err().0, "eta_ext_mPa_s");
        p.eta_ext_mPa_s = 25.0;
        p.rate_per_s = Some(3.0);
        assert_eq!(p.derive(&c).unwrap_err().0, "shear_stress_Pa");
        p.shear_stress_Pa = None;
        p.rate_per_s = Some(-1.0);
        assert_eq!(p.derive(&c).unwrap_err().0, "rate_per_s");
    }
}
