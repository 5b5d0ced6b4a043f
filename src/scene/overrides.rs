//! Study templates: a scene held as a TOML table, changed key by key (`"flow.rate"`,
//! `"model.cytoskeleton.friction"`) and then parsed like a scene file.
//!
//! No TOML text is assembled by hand: an override sets a value in the
//! [`toml::Table`] at a dot-separated path, creating the intermediate tables, and the
//! result goes through the same serde parsing as a file ([`Scene::from_table`], which is
//! [`Scene::from_toml_value`]), so an
//! override of a key the scene format does not have is rejected by
//! `deny_unknown_fields`, naming it.

use super::{Scene, SceneError};

/// Sets `path` (dot-separated keys) of `table` to `value`, creating missing tables. Fails
/// when a path segment is empty or an intermediate key holds a non-table value.
pub fn set_path(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), SceneError> {
    let keys = split(path)?;
    let (last, parents) = keys.split_last().expect("split returns at least one key");
    let mut t = table;
    for (i, k) in parents.iter().enumerate() {
        let entry = t
            .entry(k.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            other => {
                return Err(SceneError::Inconsistent {
                    key: path.to_string(),
                    message: format!(
                        "{} is a {} ({other}), not a table: the override path does not exist",
                        keys[..=i].join("."),
                        other.type_str()
                    ),
                })
            }
        };
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// Removes `path` from `table`; a path that is not set is an error (a misspelt key would
/// otherwise change nothing, silently).
pub fn unset_path(table: &mut toml::Table, path: &str) -> Result<(), SceneError> {
    let keys = split(path)?;
    let (last, parents) = keys.split_last().expect("split returns at least one key");
    let absent = || SceneError::Inconsistent {
        key: path.to_string(),
        message: "nothing to unset: the scene does not set it (a misspelt key?)".into(),
    };
    let mut t = table;
    for k in parents {
        match t.get_mut(*k) {
            Some(toml::Value::Table(inner)) => t = inner,
            _ => return Err(absent()),
        }
    }
    t.remove(*last).map(|_| ()).ok_or_else(absent)
}

fn split(path: &str) -> Result<Vec<&str>, SceneError> {
    let keys: Vec<&str> = path.split('.').collect();
    if keys.iter().any(|k| k.is_empty()) {
        return Err(SceneError::Inconsistent {
            key: path.to_string(),
            message: "an override path is dot-separated keys, e.g. \"flow.rate\"".into(),
        });
    }
    Ok(keys)
}

impl Scene {
    /// Parses a scene held as a TOML table (unknown keys are rejected, as from a file; the
    /// error names the key path).
    pub fn from_table(table: toml::Table) -> Result<Self, SceneError> {
        Scene::from_toml_value(toml::Value::Table(table))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> toml::Table {
        toml::from_str(crate::scene::tests::BASE).unwrap()
    }

    #[test]
    fn override_sets_an_existing_and_a_new_key() {
        let mut t = base();
        set_path(&mut t, "flow.rate", toml::Value::Float(0.25)).unwrap();
        set_path(&mut t, "flow.viscosity_ratio", toml::Value::Float(4.0)).unwrap();
        set_path(&mut t, "output.every", toml::Value::Float(0.5)).unwrap();
        let s = Scene::from_table(t).unwrap();
        assert_eq!(s.flow.rate, Some(0.25));
        assert_eq!(s.flow.viscosity_ratio, Some(4.0));
        assert_eq!(s.output.every, Some(0.5));
    }

    #[test]
    fn unknown_override_key_is_rejected_by_name() {
        let mut t = base();
        set_path(&mut t, "flow.rat", toml::Value::Float(0.25)).unwrap();
        let e = Scene::from_table(t).unwrap_err().to_string();
        assert!(e.contains("rat"), "{e}");
    }

    #[test]
    fn override_through_a_value_is_rejected() {
        let mut t = base();
        let e = set_path(&mut t, "flow.rate.x", toml::Value::Float(1.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("flow.rate") && e.contains("not a table"), "{e}");
        assert!(set_path(&mut t, "flow..rate", toml::Value::Float(1.0)).is_err());
    }

    #[test]
    fn unset_removes_a_key() {
        let mut t = base();
        unset_path(&mut t, "flow.rate").unwrap();
        for absent in ["nothing.here", "flow.rate", "flow.nope"] {
            let e = unset_path(&mut t, absent).unwrap_err().to_string();
            assert!(e.contains(absent) && e.contains("nothing to unset"), "{e}");
        }
        let s = Scene::from_table(t).unwrap();
        assert_eq!(s.flow.rate, None);
    }
}
