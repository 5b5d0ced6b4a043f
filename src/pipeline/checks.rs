//! Evaluating the paper's conclusions on the measured quantities.
//!
//! A check's verdict is `holds` (its expression is true), `differs` (false) or
//! `not-evaluated`: a case it needs is missing from the cache, or the expression is
//! `unknown` because a quantity it needs has no value (a NaN, a failed run, an
//! `undetermined` regime, i.e. a run too short to classify) and the known parts do not
//! decide it (Kleene's logic, [`super::expr`]: one false conjunct makes a conjunction
//! false whatever the unknown ones are). A check that is not meaningful at the profile is
//! `skipped`. A check passes when its verdict equals its expectation; `rbcflow run` and
//! `rbcflow check` exit with 1 when a check expected to hold does not. A check expected
//! to differ that now holds is reported as such (exit 0): its expectation should be
//! updated, never the other way round.

use std::collections::BTreeMap;

use serde::Serialize;

use super::config::{CheckSpec, Expectation};
use super::expr::{Expr, Value};

/// One row of `checks.json` and of the report's table.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct CheckRow {
    pub study: String,
    pub id: String,
    pub statement: String,
    pub paper_line: u32,
    pub expr: String,
    pub tolerance: Option<f64>,
    /// Every quantity the expression refers to, with its measured value.
    pub measured: BTreeMap<String, String>,
    pub expectation: Expectation,
    /// "holds", "differs", "not-evaluated" or "skipped".
    pub verdict: String,
    /// Why it cannot be evaluated, or the recorded reason of a `differs` expectation.
    pub note: Option<String>,
    pub profile: String,
}

impl CheckRow {
    /// A check expected to hold that does not (what makes the exit code 1).
    pub fn fails(&self) -> bool {
        self.expectation == Expectation::Holds
            && self.verdict != "holds"
            && self.verdict != "skipped"
    }

    /// A check expected to differ that holds now.
    pub fn newly_holds(&self) -> bool {
        self.expectation == Expectation::Differs && self.verdict == "holds"
    }
}

/// Evaluates `check` with the quantities of the study's cases (`None`: the case is missing
/// from the cache).
pub fn evaluate(
    study: &str,
    profile: &str,
    check: &CheckSpec,
    quantities: &BTreeMap<String, Option<BTreeMap<&'static str, Value>>>,
) -> CheckRow {
    let mut row = CheckRow {
        study: study.into(),
        id: check.id.clone(),
        statement: check.statement.clone(),
        paper_line: check.line,
        expr: check.expr.clone(),
        tolerance: check.tolerance,
        measured: BTreeMap::new(),
        expectation: check.expectation_at(profile).0,
        verdict: String::new(),
        note: check.expectation_at(profile).1.map(str::to_string),
        profile: profile.into(),
    };
    if !check.profiles.iter().any(|p| p == profile) {
        row.verdict = "skipped".into();
        row.note = Some(format!(
            "not meaningful at profile {profile:?} (meaningful at: {})",
            check.profiles.join(", ")
        ));
        return row;
    }
    let expr = Expr::parse(&check.expr).expect("checked when the pipeline was read");
    let mut missing = Vec::new();
    let lookup = |r: &str| -> Result<Value, String> {
        if r == "tol" {
            return Ok(Value::Num(check.tolerance.unwrap_or(f64::NAN)));
        }
        let (case, q) = r.split_once('.').expect("a reference has one dot");
        match quantities.get(case) {
            Some(Some(qs)) => qs
                .get(q)
                .cloned()
                .ok_or_else(|| format!("{r}: not measured")),
            _ => Err(format!("case {case} is not in the cache")),
        }
    };
    // No number, a failed run, or a run too short to classify: unknown.
    let undetermined = |v: &Value| {
        matches!(v, Value::Num(x) if x.is_nan())
            || matches!(v, Value::Str(s) if s == "failed" || s == "undetermined")
    };
    let mut unknown = Vec::new();
    for r in expr.refs() {
        match lookup(&r) {
            Ok(v) => {
                if undetermined(&v) {
                    unknown.push(format!("{r} = {v}"));
                }
                row.measured.insert(r, v.to_string());
            }
            Err(e) => {
                missing.push(e.clone());
                row.measured.insert(r, "missing".into());
            }
        }
    }
    if !missing.is_empty() {
        row.verdict = "not-evaluated".into();
        row.note = Some(format!("no verdict: {}", missing.join("; ")));
        return row;
    }
    let tri = |r: &str| -> Result<Value, String> {
        let v = lookup(r)?;
        Ok(if undetermined(&v) { Value::Unknown } else { v })
    };
    match expr.eval(&tri) {
        Ok(Value::Bool(true)) => row.verdict = "holds".into(),
        Ok(Value::Bool(false)) => row.verdict = "differs".into(),
        Ok(Value::Unknown) => {
            row.verdict = "not-evaluated".into();
            row.note = Some(format!("no verdict: {}", unknown.join("; ")));
        }
        Ok(other) => {
            row.verdict = "not-evaluated".into();
            row.note = Some(format!("the expression gives {other}, not true or false"));
        }
        Err(e) => {
            row.verdict = "not-evaluated".into();
            row.note = Some(e);
        }
    }
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(expr: &str, expectation: Expectation) -> CheckSpec {
        CheckSpec {
            id: "x".into(),
            statement: "s".into(),
            line: 1,
            expr: expr.into(),
            tolerance: Some(0.1),
            expectation,
            reason: Some("r".into()),
            profiles: vec!["ci".into()],
            at: BTreeMap::new(),
        }
    }

    fn qs(f: f64) -> BTreeMap<String, Option<BTreeMap<&'static str, Value>>> {
        let mut m = BTreeMap::new();
        m.insert("frequency", Value::Num(f));
        m.insert("regime", Value::Str("tumbling".into()));
        let mut out = BTreeMap::new();
        out.insert("a".to_string(), Some(m));
        out.insert("gone".to_string(), None);
        out
    }

    #[test]
    fn expectation_logic() {
        let holds = evaluate(
            "s",
            "ci",
            &spec("abs(a.frequency - 1) < tol", Expectation::Holds),
            &qs(1.05),
        );
        assert_eq!(holds.verdict, "holds");
        assert!(!holds.fails());
        let fails = evaluate(
            "s",
            "ci",
            &spec("abs(a.frequency - 1) < tol", Expectation::Holds),
            &qs(1.5),
        );
        assert_eq!(fails.verdict, "differs");
        assert!(fails.fails());
        assert_eq!(fails.measured["a.frequency"], "1.5");
        let differs = evaluate(
            "s",
            "ci",
            &spec("a.frequency < 1", Expectation::Differs),
            &qs(1.5),
        );
        assert!(!differs.fails() && !differs.newly_holds());
        let now = evaluate(
            "s",
            "ci",
            &spec("a.frequency < 1", Expectation::Differs),
            &qs(0.5),
        );
        assert!(now.newly_holds() && !now.fails());
    }

    #[test]
    fn a_profile_can_have_its_own_expectation() {
        use crate::pipeline::config::ProfileExpectation;
        let mut c = spec("a.frequency < 1", Expectation::Differs);
        c.profiles.push("paper".into());
        c.at.insert(
            "paper".into(),
            ProfileExpectation {
                expectation: Expectation::Holds,
                reason: None,
            },
        );
        // The same measurement: as recorded at ci, expected to hold at paper.
        let ci = evaluate("s", "ci", &c, &qs(0.5));
        assert_eq!(ci.expectation, Expectation::Differs);
        assert_eq!(ci.note.as_deref(), Some("r"));
        assert!(ci.newly_holds());
        let paper = evaluate("s", "paper", &c, &qs(0.5));
        assert_eq!(paper.expectation, Expectation::Holds);
        assert_eq!(paper.note, None);
        assert!(!paper.fails() && !paper.newly_holds());
        assert!(evaluate("s", "paper", &c, &qs(1.5)).fails());
    }

    #[test]
    fn missing_nan_and_skipped() {
        let mut und = qs(1.0);
        und.get_mut("a")
            .unwrap()
            .as_mut()
            .unwrap()
            .insert("regime", Value::Str("undetermined".into()));
        let r = evaluate(
            "s",
            "ci",
            &spec("a.regime == \"tumbling\"", Expectation::Differs),
            &und,
        );
        assert_eq!(r.verdict, "not-evaluated");
        let nan = evaluate(
            "s",
            "ci",
            &spec("a.frequency < 1", Expectation::Holds),
            &qs(f64::NAN),
        );
        assert_eq!(nan.verdict, "not-evaluated");
        assert!(nan.fails());
        // A false conjunct decides whatever the NaN is; a true one does not.
        let decided = evaluate(
            "s",
            "ci",
            &spec(
                "a.frequency < 1 and a.regime == \"tank-treading\"",
                Expectation::Holds,
            ),
            &qs(f64::NAN),
        );
        assert_eq!(decided.verdict, "differs");
        let open = evaluate(
            "s",
            "ci",
            &spec(
                "a.frequency < 1 and a.regime == \"tumbling\"",
                Expectation::Holds,
            ),
            &qs(f64::NAN),
        );
        assert_eq!(open.verdict, "not-evaluated");
        assert!(open.note.unwrap().contains("a.frequency = NaN"));
        let gone = evaluate(
            "s",
            "ci",
            &spec("gone.frequency < 1", Expectation::Holds),
            &qs(1.0),
        );
        assert_eq!(gone.verdict, "not-evaluated");
        let skipped = evaluate(
            "s",
            "paper",
            &spec("a.frequency < 1", Expectation::Holds),
            &qs(1.0),
        );
        assert_eq!(skipped.verdict, "skipped");
        assert!(!skipped.fails());
    }
}
