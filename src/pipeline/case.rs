//! The cases of a study at a profile: the scene template with the profile's and the
//! case's overrides, the study point converted to the solver's parameters, and the
//! content-addressed key of the result.
//!
//! Order of application: the template `[studies.S.scene]`, then `[profiles.P] set`, then
//! `[profiles.P.study.S] set`, then the case's `unset` and `set`, then its `vary` value,
//! then, for the trade-off study, its setting ([`resolve_study_with`]).
//! Keys `point.*` change the study point (e.g. `point.friction_factor`); the point then
//! gives `flow.kind`, `flow.rate`, `flow.viscosity_ratio` and, for double layers that do
//! not set a friction themselves, `model.friction` ([`super::units`]). A template or
//! override that sets one of the point's flow keys is rejected: the point is the one
//! source of the flow.
//!
//! The key ([`CaseDef::key`]) is the SHA-256 of the JSON of the resolved scene (every
//! value, defaults filled in, the `[numerics]` included) and [`PHYSICS_VERSION`]; its
//! first 20 hex digits name the cache entry, and the full text is stored and compared on
//! load. Two studies that run the same scene share one entry.

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::config::{ConfigError, Pipeline, Study};
use super::units::{Derived, Point};
use crate::scene::overrides::{set_path, unset_path};
use crate::scene::{Resolved, Scene};

/// Bumped whenever a change of the code changes results (cache entries of another version
/// are not used). History: 1, the first pipeline; 2, the sliding velocity and the vesicle
/// mesh motion projected onto the discrete tangential fields (the bilayer keeps its area);
/// 3, the volume-mode deflation on for lambda < 1, GMRES for the velocity solve of the
/// capsule and capsule-capsule, and `W` reused within a relative 1e-9 of its step size
/// (all three waiting for a full recompute, which the loss of the cache of version 2
/// forced; docs/design.md "Physics version 3").
pub const PHYSICS_VERSION: &str = "3";

/// A case ready to run.
#[derive(Clone, Debug, Serialize)]
pub struct CaseDef {
    pub study: String,
    pub name: String,
    pub label: String,
    pub profile: String,
    /// The case this one is compared with by a time shift (`CaseSpec::partner`).
    pub partner: Option<String>,
    /// The `[tradeoff]` setting applied last (`None` for a study's own case).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variant: Option<String>,
    /// The study point after the case's `point.*` overrides.
    pub point: Point,
    /// What the point converts to.
    pub derived: Derived,
    /// The scene as run (a valid `rbcflow scene` file).
    #[serde(skip)]
    pub table: toml::Table,
    pub resolved: Resolved,
    /// What the key hashes.
    pub key_text: String,
    /// Hex SHA-256 of `key_text`.
    pub key: String,
}

impl CaseDef {
    /// `study/name`, or `study/name@setting` for a case of the trade-off study.
    pub fn id(&self) -> String {
        match &self.variant {
            Some(v) => format!("{}/{}@{v}", self.study, self.name),
            None => format!("{}/{}", self.study, self.name),
        }
    }

    /// The cache directory name.
    pub fn short_key(&self) -> &str {
        &self.key[..20]
    }

    /// The scene as TOML text.
    pub fn scene_toml(&self) -> String {
        toml::to_string(&self.table).expect("a TOML table serialises")
    }
}

/// The case names of a study (families expanded), in order.
pub fn case_names(study: &Study) -> Vec<String> {
    let mut out = Vec::new();
    for c in &study.cases {
        match &c.vary {
            Some(v) => out.extend(v.names.iter().map(|n| format!("{}_{n}", c.name))),
            None => out.push(c.name.clone()),
        }
    }
    out
}

/// The names matching `pattern`: equal, or starting with the prefix before a final `*`.
pub fn match_cases(names: &[String], pattern: &str) -> Vec<String> {
    match pattern.strip_suffix('*') {
        Some(prefix) => names
            .iter()
            .filter(|n| n.starts_with(prefix))
            .cloned()
            .collect(),
        None => names.iter().filter(|n| *n == pattern).cloned().collect(),
    }
}

/// Flow keys that come from the study point only.
const POINT_KEYS: [&str; 3] = ["flow.kind", "flow.rate", "flow.viscosity_ratio"];

fn apply(
    p: &Pipeline,
    where_: &str,
    table: &mut toml::Table,
    point: &mut toml::Table,
    set: &toml::Table,
) -> Result<(), ConfigError> {
    for (path, value) in set {
        let key = format!("{where_}.set.\"{path}\"");
        if let Some(rest) = path.strip_prefix("point.") {
            set_path(point, rest, value.clone()).map_err(|e| p.err(&key, e.to_string()))?;
        } else if POINT_KEYS.contains(&path.as_str()) {
            return Err(p.err(
                key,
                "comes from the study point (set point.eta_ext_mPa_s, point.shear_stress_Pa, point.rate_per_s or point.flow instead)",
            ));
        } else {
            set_path(table, path, value.clone()).map_err(|e| p.err(&key, e.to_string()))?;
        }
    }
    Ok(())
}

fn has_friction(table: &toml::Table) -> bool {
    let model = table.get("model").and_then(|m| m.as_table());
    model.is_some_and(|m| {
        m.contains_key("friction")
            || m.get("cytoskeleton")
                .and_then(|c| c.as_table())
                .is_some_and(|c| c.contains_key("friction"))
    })
}

fn is_double_layer(table: &toml::Table) -> bool {
    let kind = table
        .get("model")
        .and_then(|m| m.get("kind"))
        .and_then(|k| k.as_str());
    matches!(kind, Some("vesicle-capsule" | "capsule-capsule"))
}

/// Resolves every case of `study` at `profile` (in case order, restricted to the
/// profile's selection).
pub fn resolve_study(
    p: &Pipeline,
    profile: &str,
    study_name: &str,
) -> Result<Vec<CaseDef>, ConfigError> {
    resolve_study_with(p, profile, study_name, None)
}

/// A setting of the trade-off study: its name and the overrides applied after everything
/// else (so that a setting `shape.level = 1` is level 1 whatever the case sets).
pub type Setting<'a> = (&'a str, &'a toml::Table);

/// The cases of a study at a profile, with a [`Setting`] applied last when given.
pub fn resolve_study_with(
    p: &Pipeline,
    profile: &str,
    study_name: &str,
    setting: Option<Setting>,
) -> Result<Vec<CaseDef>, ConfigError> {
    let study = p.study(study_name)?;
    let prof = p.profile(profile)?;
    let pstudy = prof.study.get(study_name).cloned().unwrap_or_default();
    let selected = |n: &str| {
        pstudy
            .cases
            .as_ref()
            .is_none_or(|c| c.iter().any(|x| x == n))
    };
    let skey = format!("studies.{study_name}");
    for k in POINT_KEYS {
        let (sec, name) = k.split_once('.').expect("dotted");
        if study.scene.get(sec).and_then(|t| t.get(name)).is_some() {
            return Err(p.err(
                format!("{skey}.scene.{k}"),
                "comes from the study point ([studies.NAME.point])",
            ));
        }
    }
    let base_point = toml::Table::try_from(study.point).expect("a point serialises");
    let mut out = Vec::new();
    for c in &study.cases {
        let ckey = format!("{skey}.cases.{}", c.name);
        let members: Vec<(String, Option<(String, toml::Value)>)> = match &c.vary {
            Some(v) => v
                .names
                .iter()
                .zip(&v.values)
                .map(|(n, val)| {
                    (
                        format!("{}_{n}", c.name),
                        Some((v.key.clone(), val.clone())),
                    )
                })
                .collect(),
            None => vec![(c.name.clone(), None)],
        };
        for (name, vary) in members {
            if !selected(&name) {
                continue;
            }
            let mut table = study.scene.clone();
            let mut point = base_point.clone();
            apply(
                p,
                &format!("profiles.{profile}"),
                &mut table,
                &mut point,
                &prof.set,
            )?;
            apply(
                p,
                &format!("profiles.{profile}.study.{study_name}"),
                &mut table,
                &mut point,
                &pstudy.set,
            )?;
            for u in &c.unset {
                unset_path(&mut table, u)
                    .map_err(|e| p.err(format!("{ckey}.unset"), e.to_string()))?;
            }
            apply(p, &ckey, &mut table, &mut point, &c.set)?;
            if let Some((k, v)) = vary {
                let mut one = toml::Table::new();
                one.insert(k, v);
                apply(p, &format!("{ckey}.vary"), &mut table, &mut point, &one)?;
            }
            if let Some((sname, set)) = setting {
                apply(
                    p,
                    &format!("tradeoff.settings.{sname}"),
                    &mut table,
                    &mut point,
                    set,
                )?;
            }
            let point: Point =
                toml::Value::Table(point)
                    .try_into()
                    .map_err(|e: toml::de::Error| {
                        p.err(format!("{ckey} (point)"), e.to_string().trim().to_string())
                    })?;
            let derived = point
                .derive(&p.file.constants)
                .map_err(|(k, m)| p.err(format!("{skey}.point.{k}"), m))?;
            let set = |t: &mut toml::Table, k: &str, v: toml::Value| {
                set_path(t, k, v).expect("a scene section is a table")
            };
            set(
                &mut table,
                "flow.kind",
                toml::Value::String(point.flow.scene_kind().into()),
            );
            set(&mut table, "flow.rate", toml::Value::Float(derived.rate));
            set(
                &mut table,
                "flow.viscosity_ratio",
                toml::Value::Float(derived.viscosity_ratio),
            );
            if is_double_layer(&table) && !has_friction(&table) {
                set(
                    &mut table,
                    "model.friction",
                    toml::Value::Float(derived.friction),
                );
            }
            let scene = Scene::from_table(table.clone())
                .map_err(|e| p.err(format!("{ckey} (scene {name})"), e.to_string()))?;
            let resolved = scene
                .resolve()
                .map_err(|e| p.err(format!("{ckey} (scene {name})"), e.to_string()))?;
            let key_text = key_text(&resolved);
            let key = hex(&Sha256::digest(key_text.as_bytes()));
            out.push(CaseDef {
                study: study_name.to_string(),
                label: c.label.clone().unwrap_or_else(|| name.clone()),
                partner: c.partner.clone(),
                variant: setting.map(|(n, _)| n.to_string()),
                name,
                profile: profile.to_string(),
                point,
                derived,
                table,
                resolved,
                key_text,
                key,
            });
        }
    }
    Ok(out)
}

/// What determines a result: the resolved scene (with its numerics, `Resolved::numerics`)
/// and the physics version.
fn key_text(resolved: &Resolved) -> String {
    let doc = serde_json::json!({
        "physics_version": PHYSICS_VERSION,
        "scene": resolved,
    });
    serde_json::to_string(&doc).expect("the key serialises")
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_matching() {
        let names: Vec<String> = ["vc_cf1", "vc_cf10", "capsule"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(match_cases(&names, "vc_cf*").len(), 2);
        assert_eq!(match_cases(&names, "capsule"), vec!["capsule"]);
        assert!(match_cases(&names, "caps").is_empty());
    }
}
