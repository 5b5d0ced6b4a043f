//! Measured tables kept as stored references, so that docs/design.md's tables are the
//! measurements and a change of a measured number is seen.
//!
//! A test builds a [`Table`] of what it measured and calls [`Table::check`], which
//! - writes it to `target/measured/NAME.json` (the measurement of this run);
//! - compares it with `tests/references/NAME.json` in both directions: every value must lie
//!   within the table's relative tolerance of the reference, so a sudden improvement fails
//!   like a regression (either means the code changed what it computes: look, then bless);
//! - checks that docs/design.md holds the reference rendered as Markdown between the lines
//!   `<!-- reference NAME -->` and `<!-- /reference NAME -->`.
//!
//! `RBCFLOW_BLESS=1` writes the measurement as the new reference and regenerates the docs
//! block instead of comparing.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// One measured table: a row per quantity, a column per setting (e.g. level).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub name: String,
    /// The heading of the first column and of each value column.
    pub columns: Vec<String>,
    pub rows: Vec<Row>,
    /// `|measured - reference| <= relative_tolerance |reference|` for every value.
    pub relative_tolerance: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub quantity: String,
    pub values: Vec<f64>,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn format_value(column: &str, v: f64) -> String {
    if column.starts_with("rate") {
        format!("{v:.1}")
    } else {
        format!("{v:.1e}")
    }
}

impl Table {
    pub fn new(name: &str, columns: &[&str], relative_tolerance: f64) -> Self {
        Table {
            name: name.into(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
            relative_tolerance,
        }
    }

    pub fn row(&mut self, quantity: &str, values: &[f64]) {
        assert_eq!(
            values.len() + 1,
            self.columns.len(),
            "{}: {quantity}",
            self.name
        );
        self.rows.push(Row {
            quantity: quantity.into(),
            values: values.to_vec(),
        });
    }

    /// The Markdown table (the docs block between the markers).
    pub fn markdown(&self) -> String {
        let mut s = format!("| {} |\n", self.columns.join(" | "));
        s += &format!("|{}\n", "---|".repeat(self.columns.len()));
        for r in &self.rows {
            let cells: Vec<String> = r
                .values
                .iter()
                .zip(&self.columns[1..])
                .map(|(v, c)| format_value(c, *v))
                .collect();
            s += &format!("| {} | {} |\n", r.quantity, cells.join(" | "));
        }
        s
    }

    fn markers(&self) -> (String, String) {
        (
            format!("<!-- reference {} -->\n", self.name),
            format!("<!-- /reference {} -->", self.name),
        )
    }

    /// The docs block, or `None` when design.md has no markers for this table.
    fn docs_block(docs: &str, open: &str, close: &str) -> Option<(usize, usize)> {
        let a = docs.find(open)? + open.len();
        let b = a + docs[a..].find(close)?;
        Some((a, b))
    }

    /// Writes, compares and checks the docs (module documentation).
    pub fn check(&self) {
        let measured = root().join("target/measured");
        std::fs::create_dir_all(&measured).unwrap();
        let json = serde_json::to_string_pretty(self).unwrap() + "\n";
        std::fs::write(measured.join(format!("{}.json", self.name)), &json).unwrap();
        let reference = root().join(format!("tests/references/{}.json", self.name));
        let docs_path = root().join("docs/design.md");
        let docs = std::fs::read_to_string(&docs_path).unwrap();
        let (open, close) = self.markers();
        let block = Self::docs_block(&docs, &open, &close)
            .unwrap_or_else(|| panic!("docs/design.md has no block {open:?} ... {close:?}"));
        if std::env::var_os("RBCFLOW_BLESS").is_some() {
            std::fs::create_dir_all(reference.parent().unwrap()).unwrap();
            std::fs::write(&reference, &json).unwrap();
            let new_docs = format!(
                "{}{}{}",
                &docs[..block.0],
                self.markdown(),
                &docs[block.1..]
            );
            std::fs::write(&docs_path, new_docs).unwrap();
            return;
        }
        let stored: Table = read(&reference);
        assert_eq!(
            (
                &stored.columns,
                stored.rows.iter().map(|r| &r.quantity).collect::<Vec<_>>()
            ),
            (
                &self.columns,
                self.rows.iter().map(|r| &r.quantity).collect::<Vec<_>>()
            ),
            "{}: the table's layout differs from its reference; RBCFLOW_BLESS=1 rewrites it",
            self.name
        );
        let mut off = Vec::new();
        for (m, r) in self.rows.iter().zip(&stored.rows) {
            for ((a, b), c) in m.values.iter().zip(&r.values).zip(&self.columns[1..]) {
                if (a - b).abs() > stored.relative_tolerance * b.abs() {
                    off.push(format!(
                        "{} at {c}: measured {a:.6e}, reference {b:.6e}",
                        m.quantity
                    ));
                }
            }
        }
        assert!(
            off.is_empty(),
            "{}: measured values off their reference by more than {} (relative; an improvement is as suspicious as a regression; RBCFLOW_BLESS=1 accepts the measurement):\n{}",
            self.name,
            stored.relative_tolerance,
            off.join("\n")
        );
        assert_eq!(
            &docs[block.0..block.1],
            stored.markdown(),
            "{}: docs/design.md's table is not the reference's (RBCFLOW_BLESS=1 regenerates it)",
            self.name
        );
    }
}

fn read(path: &Path) -> Table {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run the test once with RBCFLOW_BLESS=1 to store the measurement",
            path.display()
        )
    });
    serde_json::from_str(&text).unwrap()
}
