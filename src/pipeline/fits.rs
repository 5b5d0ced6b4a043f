//! Fits over the cases of a study (`[[studies.S.fits]]`): a power law `y = a x^b` of two
//! measured quantities across cases (`observe::fit::power_law`, least squares in log-log
//! with Student's t interval of the exponent), e.g. the tank-treading frequency against
//! the shear rate (paper figure 20, L549-L551). A fit's quantities are referred to in checks
//! as `NAME.exponent` etc., like a case's.
//!
//! A case whose `x` or `y` is not a finite positive number (a run that tumbles has no
//! tank-treading frequency) is left out of the fit and named in `left_out`; a fit with a
//! matched case missing from the cache is missing too (no verdict), a fit with fewer than
//! three usable points has NaN quantities (unknown).

use std::collections::BTreeMap;

use super::case::match_cases;
use super::config::FitSpec;
use super::expr::Value;
use crate::observe::fit::power_law;

/// The quantities of a fit, with their meaning.
pub const FIT_QUANTITIES: [(&str, &str); 6] = [
    ("exponent", "the fitted exponent b of y = a x^b"),
    (
        "exponent_lo",
        "lower end of the 95 % confidence interval of b (Student's t, n - 2 degrees of freedom)",
    ),
    ("exponent_hi", "upper end of that interval"),
    (
        "prefactor",
        "the fitted a (in the units of y over those of x^b)",
    ),
    (
        "r_squared",
        "coefficient of determination of the log-log fit",
    ),
    ("points", "the number of cases fitted"),
];

/// The result of a fit: its quantities and the cases left out (no finite positive value).
#[derive(Clone, Debug)]
pub struct FitOutcome {
    pub quantities: BTreeMap<&'static str, Value>,
    pub left_out: Vec<String>,
}

/// Evaluates `spec` over the study's cases `names` with their quantities (`None`: missing
/// from the cache); `None` when a matched case is missing.
pub fn evaluate(
    spec: &FitSpec,
    names: &[String],
    quantities: &BTreeMap<String, Option<BTreeMap<&'static str, Value>>>,
) -> Option<FitOutcome> {
    let num = |q: &BTreeMap<&'static str, Value>, k: &str| match q.get(k) {
        Some(Value::Num(v)) => *v,
        _ => f64::NAN,
    };
    let (mut xs, mut ys, mut left_out) = (Vec::new(), Vec::new(), Vec::new());
    for n in match_cases(names, &spec.cases) {
        let q = quantities.get(&n)?.as_ref()?;
        let (x, y) = (num(q, &spec.x), num(q, &spec.y));
        if x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0 {
            xs.push(x);
            ys.push(y);
        } else {
            left_out.push(n);
        }
    }
    let mut out = BTreeMap::new();
    let fit = power_law(&xs, &ys).ok();
    let get = |f: fn(&crate::observe::fit::PowerLawFit) -> f64| fit.as_ref().map_or(f64::NAN, f);
    out.insert("exponent", Value::Num(get(|f| f.b)));
    out.insert("exponent_lo", Value::Num(get(|f| f.b_ci95.0)));
    out.insert("exponent_hi", Value::Num(get(|f| f.b_ci95.1)));
    out.insert("prefactor", Value::Num(get(|f| f.a)));
    out.insert("r_squared", Value::Num(get(|f| f.r_squared)));
    out.insert("points", Value::Num(xs.len() as f64));
    Some(FitOutcome {
        quantities: out,
        left_out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(x: f64, y: f64) -> Option<BTreeMap<&'static str, Value>> {
        let mut m = BTreeMap::new();
        m.insert("shear_rate_per_s", Value::Num(x));
        m.insert("tt_frequency_hz", Value::Num(y));
        Some(m)
    }

    fn spec() -> FitSpec {
        FitSpec {
            name: "f".into(),
            cases: "c_*".into(),
            x: "shear_rate_per_s".into(),
            y: "tt_frequency_hz".into(),
        }
    }

    /// An exact power law over the matched cases; a NaN case is left out and named; a
    /// missing case makes the fit missing; other cases are not matched.
    #[test]
    fn power_law_over_matched_cases() {
        let mut qs = BTreeMap::new();
        let names: Vec<String> = ["c_1", "c_2", "c_3", "c_4", "other"]
            .map(String::from)
            .into();
        for (n, x) in [("c_1", 5.0), ("c_2", 10.0), ("c_3", 40.0)] {
            qs.insert(n.to_string(), q(x, 0.3 * f64::powf(x, 0.92)));
        }
        qs.insert("c_4".into(), q(20.0, f64::NAN));
        qs.insert("other".into(), q(1.0, 100.0));
        let f = evaluate(&spec(), &names, &qs).unwrap();
        let v = |k: &str| match f.quantities[k] {
            Value::Num(x) => x,
            _ => panic!(),
        };
        assert!((v("exponent") - 0.92).abs() < 1e-12);
        assert!((v("prefactor") - 0.3).abs() < 1e-12);
        assert_eq!(v("points"), 3.0);
        assert_eq!(f.left_out, vec!["c_4".to_string()]);
        qs.insert("c_2".into(), None);
        assert!(evaluate(&spec(), &names, &qs).is_none());
    }
}
