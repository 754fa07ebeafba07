//! Regression checking against `reference-data/baselines.json`.
//!
//! A baseline is a scene (file and `--set` overrides), a quantity of its JSON summary
//! ([`super::run::RunSummary`]), the value it had when blessed and a tolerance (relative or
//! absolute) with a one-line justification. `regress` reruns every scene once, compares,
//! prints `quantity / baseline / now / tolerance / verdict` and fails on any regression;
//! `--bless` rewrites the values on purpose and appends a line to `CHANGES.md`.

use super::run;
use super::scene;
use crate::math::Real;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How a quantity is compared.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tolerance {
    /// `|now - baseline| <= rel * |baseline|`.
    Relative(Real),
    /// `|now - baseline| <= abs`.
    Absolute(Real),
    /// `now <= baseline + slack` (iteration counts: fewer is never a regression).
    AtMost(Real),
    /// Booleans and exact values.
    Exact,
}

/// One baseline quantity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    pub scene: String,
    #[serde(default)]
    pub sets: Vec<String>,
    pub quantity: String,
    pub value: serde_json::Value,
    pub tolerance: Tolerance,
    pub why: String,
}

/// Where the baselines came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub solver_version: String,
    pub blessed: String,
    pub note: String,
}

/// The baseline file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baselines {
    pub provenance: Provenance,
    pub baselines: Vec<Baseline>,
}

/// The outcome for one quantity.
#[derive(Clone, Debug)]
pub struct Check {
    pub label: String,
    pub baseline: serde_json::Value,
    pub now: serde_json::Value,
    pub tolerance: Tolerance,
    pub ok: bool,
}

fn as_real(v: &serde_json::Value) -> Option<Real> {
    v.as_f64()
}

fn compare(base: &serde_json::Value, now: &serde_json::Value, tol: &Tolerance) -> bool {
    match tol {
        Tolerance::Exact => base == now,
        Tolerance::Relative(r) => match (as_real(base), as_real(now)) {
            (Some(b), Some(n)) => (n - b).abs() <= r * b.abs(),
            _ => false,
        },
        Tolerance::Absolute(a) => match (as_real(base), as_real(now)) {
            (Some(b), Some(n)) => (n - b).abs() <= *a,
            _ => false,
        },
        Tolerance::AtMost(s) => match (as_real(base), as_real(now)) {
            (Some(b), Some(n)) => n <= b + s,
            _ => false,
        },
    }
}

/// Path of the baseline file in this checkout.
pub fn default_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("reference-data/baselines.json")
}

/// Load the baselines.
pub fn load(path: &Path) -> Result<Baselines, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Rerun every baseline scene (each distinct scene + overrides once), with `extra` overrides
/// appended to each (to see what a setting change does), and compare.
pub fn check(b: &Baselines, extra: &[String]) -> Result<Vec<Check>, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut cache: BTreeMap<(String, Vec<String>), serde_json::Value> = BTreeMap::new();
    let mut out = Vec::new();
    for base in &b.baselines {
        let key = (base.scene.clone(), base.sets.clone());
        if !cache.contains_key(&key) {
            let mut sets = base.sets.clone();
            sets.extend(extra.iter().cloned());
            let sc = scene::load(&root.join(&base.scene), &sets).map_err(|e| e.to_string())?;
            let o = run::run(&sc).map_err(|e| format!("{}: {e}", base.scene))?;
            let v = serde_json::to_value(&o.summary).map_err(|e| e.to_string())?;
            cache.insert(key.clone(), v);
        }
        let summary = &cache[&key];
        let now = summary.get(&base.quantity).cloned().unwrap_or(serde_json::Value::Null);
        let ok = compare(&base.value, &now, &base.tolerance);
        out.push(Check {
            label: format!("{} [{}] {}", base.scene, base.sets.join(" "), base.quantity),
            baseline: base.value.clone(),
            now,
            tolerance: base.tolerance.clone(),
            ok,
        });
    }
    Ok(out)
}

/// A printable table of checks.
pub fn table(checks: &[Check]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<70} {:>24} {:>24} {:>16} verdict",
        "quantity", "baseline", "now", "tolerance"
    );
    for c in checks {
        let tol = match &c.tolerance {
            Tolerance::Relative(r) => format!("rel {r:.0e}"),
            Tolerance::Absolute(a) => format!("abs {a:.0e}"),
            Tolerance::AtMost(x) => format!("<= +{x}"),
            Tolerance::Exact => "exact".into(),
        };
        let _ = writeln!(
            s,
            "{:<70} {:>24} {:>24} {:>16} {}",
            c.label,
            c.baseline.to_string(),
            c.now.to_string(),
            tol,
            if c.ok { "ok" } else { "REGRESSION" }
        );
    }
    s
}

/// Rewrite the baseline values from a fresh run and record why in `CHANGES.md`.
pub fn bless(path: &Path, reason: &str) -> Result<usize, String> {
    let mut b = load(path)?;
    let checks = check(&b, &[])?;
    let mut changed = 0;
    for (base, c) in b.baselines.iter_mut().zip(&checks) {
        if base.value != c.now {
            changed += 1;
        }
        base.value = c.now.clone();
    }
    b.provenance.solver_version = env!("CARGO_PKG_VERSION").to_string();
    b.provenance.blessed = reason.to_string();
    let text = serde_json::to_string_pretty(&b).map_err(|e| e.to_string())?;
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text + "\n").map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))?;
    let changes = Path::new(env!("CARGO_MANIFEST_DIR")).join("CHANGES.md");
    let mut log = std::fs::read_to_string(&changes)
        .unwrap_or_else(|_| "# Changes that move reference numbers\n\n".into());
    let _ = writeln!(
        log,
        "- wetfoam {}: baselines blessed ({changed} values changed): {reason}",
        env!("CARGO_PKG_VERSION")
    );
    std::fs::write(&changes, log).map_err(|e| format!("{}: {e}", changes.display()))?;
    Ok(changed)
}
