//! The resume file of a sweep, `DIR/resume.json` (issue 6, item 3): what `wetfoam sweep
//! --resume` needs to continue a killed sweep from its last finished step and write the same
//! CSV as an uninterrupted run.
//!
//! One file holds everything, so that a single atomic rename ([`crate::io::write_atomic`])
//! moves the resume point: the sweep's identity (scene text, `--set` overrides, `--from`,
//! `--to`, `--step`, the sweep and solver settings, the program version), its status, the last
//! finished step, the wall time at that step, and the network after it, as the text of a
//! state file ([`crate::io::state`], exact to the last bit) embedded as a JSON string:
//!
//! ```json
//! {
//!   "format": "wetfoam-sweep-resume",
//!   "version": 1,
//!   "sweep": {"scene_file": "validation/scenes/hex-cell.toml", "scene_text": "name = ...",
//!             "sets": [], "from": "0.03", "to": "0.25", "step": "0.001",
//!             "critical_length": "0.0001", "solver": "SolverParams { .. }",
//!             "wetfoam_version": "0.1.0"},
//!   "status": "running",
//!   "stop": null,
//!   "last_step": 17,
//!   "wall_time_s": "0.5123",
//!   "state": "{\n  \"format\": \"wetfoam-state\", ..."
//! }
//! ```
//!
//! Numbers that must come back bit for bit are written as strings (Rust's shortest
//! round-trip form, read back with its correctly rounded parser; `serde_json`'s own float
//! parser is not exact). `status` is `running` (resumable), `completed` or `stopped` (`stop`
//! says why); `last_step` and `state` are `null` before the first step has finished.
//!
//! **Identity.** A resume must be the same sweep: [`SweepIdentity::mismatch`] compares the
//! scene table after the overrides key by key (so comments, the file's path and where a key
//! is set, file or `--set`, do not matter; its value does), then `--from`, `--to`, `--step`
//! bit for bit, then the settings fixed by the program, and names the first key that differs.

use super::scene;
use crate::io::state::{self, State};
use crate::math::Real;
use crate::network::Network;
use crate::solver::{SolverParams, CORRECTIONS_NEVER};
use crate::sweep::SweepParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The `format` field of every resume file.
pub const FORMAT: &str = "wetfoam-sweep-resume";
/// The resume format this program writes and reads.
pub const FORMAT_VERSION: u64 = 1;
/// The resume file's name in the sweep's output directory.
pub const FILE_NAME: &str = "resume.json";

/// What a sweep was started with; a resume must match it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepIdentity {
    /// The scene file as given on the command line (for messages; not compared).
    pub scene_file: String,
    /// The scene file's text.
    pub scene_text: String,
    /// The `--set` overrides, in order (without the sweep's own `physics.phi`).
    pub sets: Vec<String>,
    /// `--from`, `--to`, `--step`, exact (shortest round-trip form).
    pub from: String,
    pub to: String,
    pub step: String,
    /// `--events-at-step-end` ([`SweepParams::locate_events`] false); files written before
    /// the flag existed were all bisected sweeps.
    #[serde(default)]
    pub events_at_step_end: bool,
    /// `--start FILE`: the state the sweep started from instead of the scene's foam.
    #[serde(default)]
    pub start: Option<StartIdentity>,
    /// Settings fixed by the program rather than the command line: a resume by a program
    /// with other defaults would not continue the same sweep.
    pub critical_length: String,
    pub solver: String,
    /// [`SweepParams::event_location`] by its scene name; files written before the setting
    /// existed were all bisected sweeps.
    #[serde(default = "bisection")]
    pub event_location: String,
    /// [`SweepParams::inexact_steps`]. Files written before the setting existed are read as
    /// true, the program's behaviour since 76f231c; those written before it refined to the
    /// round-off floor and go on here inexact unless `sweep.inexact_steps=false` is set
    /// (nothing in such a file says which it was; at theta = 0 it makes no difference).
    #[serde(default = "inexact")]
    pub inexact_steps: bool,
    /// [`SweepParams::crossing_stop`] as it acts: on at theta = 0 only. `None` in files
    /// written before the field existed, which ran with the scene's `sweep.crossing_stop`,
    /// false unless set then ([`SweepIdentity::crossing_stop_acts`]).
    #[serde(default)]
    pub crossing_stop: Option<bool>,
    pub wetfoam_version: String,
}

fn inexact() -> bool {
    true
}

fn bisection() -> String {
    crate::sweep::EventLocation::Bisection.name().to_string()
}

/// The start state of a sweep given `--start`: its file (for messages) and a fingerprint of
/// its text (compared).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartIdentity {
    pub file: String,
    /// FNV-1a (64 bits) of the file's bytes, in hex.
    pub fingerprint: String,
}

impl StartIdentity {
    /// The identity of the start file `path` whose bytes are `bytes`.
    pub fn new(path: &Path, bytes: &[u8]) -> Self {
        let h =
            bytes.iter().fold(crate::math::FNV1A_OFFSET, |h, &b| crate::math::fnv1a(h, b.into()));
        StartIdentity { file: path.display().to_string(), fingerprint: format!("{h:016x}") }
    }
}

/// Where a sweep stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Started, not finished: resumable.
    Running,
    /// Reached `--to`.
    Completed,
    /// Ended early (solve failed, invalid state, ...): nothing to resume.
    Stopped,
}

/// The contents of a resume file.
#[derive(Clone, Debug, PartialEq)]
pub struct Resume {
    pub sweep: SweepIdentity,
    pub status: Status,
    /// Why the sweep stopped (with [`Status::Stopped`]).
    pub stop: Option<String>,
    /// The last finished step and the network after it (`None` before the first one).
    pub last: Option<(usize, Network)>,
    /// Wall time of the sweep at the last finished step, seconds (0 before it).
    pub wall_time_s: Real,
    /// Physics and provenance of the embedded state.
    pub physics: state::Physics,
    pub provenance: state::Provenance,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResumeWire {
    format: String,
    version: u64,
    sweep: SweepIdentity,
    status: Status,
    stop: Option<String>,
    last_step: Option<usize>,
    wall_time_s: String,
    state: Option<String>,
}

/// `x` in the shortest form that reads back to the same bits.
pub fn exact(x: Real) -> String {
    format!("{x:?}")
}

impl SweepIdentity {
    /// The identity of a sweep of the scene file `scene_path` (read here) with `sets`.
    pub fn new(
        scene_path: &Path,
        sets: &[String],
        params: &SweepParams,
        start: Option<StartIdentity>,
    ) -> Result<Self, String> {
        let scene_file = scene_path.display().to_string();
        let scene_text = std::fs::read_to_string(scene_path)
            .map_err(|e| format!("{scene_file}: cannot read: {e}"))?;
        let sc = scene::parse(&scene_file, &scene_text, sets).map_err(|e| e.to_string())?;
        let crossing_stop = params.crossing_stop && zero_angle(&sc);
        Ok(SweepIdentity {
            scene_file,
            scene_text,
            sets: sets.to_vec(),
            from: exact(params.phi_start),
            to: exact(params.phi_end),
            step: exact(params.step),
            events_at_step_end: !params.locate_events,
            start,
            critical_length: exact(params.critical_length),
            solver: solver_identity(&params.solver),
            event_location: params.event_location.name().to_string(),
            inexact_steps: params.inexact_steps,
            crossing_stop: Some(crossing_stop),
            wetfoam_version: env!("CARGO_PKG_VERSION").to_string(),
        })
    }

    /// Whether the sweep's solves make the crossing stop ([`SweepParams::crossing_stop`] at
    /// theta = 0): as the file says, or for a file from before the field, whether its scene
    /// set `sweep.crossing_stop = true` at theta = 0 (the default was false then).
    pub fn crossing_stop_acts(&self) -> bool {
        self.crossing_stop.unwrap_or_else(|| {
            let set = scene_keys(&self.scene_file, &self.scene_text, &self.sets)
                .is_ok_and(|k| k.get("sweep.crossing_stop").is_some_and(|v| v == "true"));
            set && scene::parse(&self.scene_file, &self.scene_text, &self.sets)
                .is_ok_and(|sc| zero_angle(&sc))
        })
    }

    /// `None` if `now` continues the sweep `self` started, else what differs, naming the key
    /// and both values.
    pub fn mismatch(&self, now: &SweepIdentity) -> Option<String> {
        let saved_scene = scene_keys(&self.scene_file, &self.scene_text, &self.sets);
        let now_scene = scene_keys(&now.scene_file, &now.scene_text, &now.sets);
        match (saved_scene, now_scene) {
            (Ok(saved), Ok(now_keys)) => {
                let keys: std::collections::BTreeSet<&String> =
                    saved.keys().chain(now_keys.keys()).collect();
                for k in keys.into_iter().filter(|k| !BY_EFFECT.contains(&k.as_str())) {
                    let (a, b) = (saved.get(k), now_keys.get(k));
                    if a != b {
                        let show = |v: Option<&String>| v.map_or("not set".into(), |v| v.clone());
                        return Some(format!(
                            "scene key `{k}` (scene file {} with --set) is {} now, {} when the sweep started",
                            now.scene_file,
                            show(b),
                            show(a)
                        ));
                    }
                }
            }
            (Err(e), _) => return Some(format!("the saved scene does not parse: {e}")),
            (_, Err(e)) => return Some(e.to_string()),
        }
        for (key, a, b) in [
            ("--from", &self.from, &now.from),
            ("--to", &self.to, &now.to),
            ("--step", &self.step, &now.step),
        ] {
            let bits = |s: &str| s.parse::<Real>().map(Real::to_bits).ok();
            if bits(a).is_none() || bits(a) != bits(b) {
                return Some(format!("{key} is {b} now, {a} when the sweep started"));
            }
        }
        if self.events_at_step_end != now.events_at_step_end {
            let said = |on: bool| if on { "given" } else { "not given" };
            return Some(format!(
                "--events-at-step-end is {} now, {} when the sweep started",
                said(now.events_at_step_end),
                said(self.events_at_step_end)
            ));
        }
        if self.start.as_ref().map(|s| &s.fingerprint) != now.start.as_ref().map(|s| &s.fingerprint)
        {
            let said = |s: &Option<StartIdentity>| {
                s.as_ref().map_or("not given".to_string(), |s| {
                    format!("{} (fingerprint {})", s.file, s.fingerprint)
                })
            };
            return Some(format!(
                "--start is {} now, {} when the sweep started",
                said(&now.start),
                said(&self.start)
            ));
        }
        if self.inexact_steps != now.inexact_steps {
            return Some(format!(
                "sweep setting `inexact_steps` (scene key `sweep.inexact_steps`) is {} now, {} when the sweep started",
                now.inexact_steps, self.inexact_steps
            ));
        }
        let needed = self.restoring_sets(now);
        let (stop_then, stop_now) = (self.crossing_stop_acts(), now.crossing_stop_acts());
        if stop_then != stop_now {
            let hint = if needed.contains(&CROSSING_STOP_OFF) {
                let sets: Vec<String> = needed.iter().map(|s| format!("--set '{s}'")).collect();
                format!(" (the sweep goes on with {})", sets.join(" "))
            } else {
                String::new()
            };
            return Some(format!(
                "sweep setting `crossing_stop` (scene key `sweep.crossing_stop`, at theta = 0) is {stop_now} now, {stop_then} when the sweep started{hint}"
            ));
        }
        for (key, a, b) in [
            ("critical_length", &self.critical_length, &now.critical_length),
            ("solver", &self.solver, &now.solver),
            ("event_location", &self.event_location, &now.event_location),
            ("wetfoam_version", &self.wetfoam_version, &now.wetfoam_version),
        ] {
            if a != b {
                let hint = if needed.is_empty() || !matches!(key, "solver" | "event_location") {
                    String::new()
                } else {
                    let sets: Vec<String> = needed.iter().map(|s| format!("--set '{s}'")).collect();
                    format!(" (the sweep goes on with {})", sets.join(" "))
                };
                return Some(format!(
                    "sweep setting `{key}` of this wetfoam is {b}, {a} in the one that started the sweep{hint}"
                ));
            }
        }
        None
    }

    /// The `--set`s with which the sweep `self` started goes on where `now` differs from it
    /// only in the settings added since resume files were first written: one for each such
    /// setting that `self` ran without (its file says so by the absence of the field, or by
    /// the old value) and `now` has on.
    pub fn restoring_sets(&self, now: &SweepIdentity) -> Vec<&'static str> {
        let field = "corrections_after_poor_steps";
        let before_corrections = !self.solver.contains(field) && now.solver.contains(field);
        let secant = crate::sweep::EventLocation::Secant.name();
        let bisected = self.event_location != secant && now.event_location == secant;
        let without_stop = !self.crossing_stop_acts() && now.crossing_stop_acts();
        [
            (before_corrections, BEFORE_CORRECTIONS),
            (bisected, BISECTED),
            (without_stop, CROSSING_STOP_OFF),
        ]
        .into_iter()
        .filter_map(|(needed, set)| needed.then_some(set))
        .collect()
    }
}

/// The `--set` that a sweep started before second-order corrections were the sweeps'
/// default needs to go on (its resume file's `solver` has no `corrections_after_poor_steps`,
/// see [`solver_identity`]).
pub const BEFORE_CORRECTIONS: &str = "sweep.corrections_after_poor_steps=\"never\"";

/// The `--set` with which a sweep whose events were located by bisection (its resume file
/// has no `event_location`, or `"bisection"`) goes on where the secant is set or the default
/// ([`crate::sweep::EventLocation`]).
pub const BISECTED: &str = "sweep.event_location=\"bisection\"";

/// The `--set` with which a theta = 0 sweep started without the crossing stop (the default
/// before December 25, 2026: its resume file has no `crossing_stop`, or false) goes on
/// ([`SweepParams::crossing_stop`]).
pub const CROSSING_STOP_OFF: &str = "sweep.crossing_stop=false";

/// The `--set` with which a sweep refines its KKT solves to the round-off floor, as every
/// sweep did before 76f231c ([`SweepParams::inexact_steps`]).
pub const EXACT_STEPS: &str = "sweep.inexact_steps=false";

/// Scene keys that a resume compares through their effect, the sweep's `solver` settings
/// ([`solver_identity`]), its `event_location`, its `inexact_steps` and its `crossing_stop`
/// (which acts at theta = 0 only), and not as written: the same solves are the same sweep whether a
/// value is the default or set (a file that set `corrections_after_poor_steps = 2` before
/// that was the default resumes without it, and one from before the setting existed resumes
/// with `"never"`).
const BY_EFFECT: [&str; 6] = [
    "sweep.tolerance",
    "sweep.max_iterations",
    "sweep.corrections_after_poor_steps",
    "sweep.event_location",
    "sweep.inexact_steps",
    "sweep.crossing_stop",
];

/// Whether the scene's contact angle is zero, where the crossing stop acts.
fn zero_angle(sc: &scene::Scene) -> bool {
    crate::energy::Tensions::from_theta(sc.theta()).zero_contact_angle()
}

/// The sweep's solver settings as a resume compares them: their `Debug` form, without the
/// settings added since resume files were first written while they are at the value that
/// behaves as before them (`corrections_after_poor_steps` never, `crossing_stop` false,
/// `stall_review` true), so that a file written before such a setting existed still
/// resumes, and one that set it differs.
pub(super) fn solver_identity(p: &SolverParams) -> String {
    let mut full = format!("{p:?}");
    if p.corrections_after_poor_steps == CORRECTIONS_NEVER {
        full = full.replace(&format!(", corrections_after_poor_steps: {CORRECTIONS_NEVER}"), "");
    }
    if !p.crossing_stop {
        // (A sweep's own setting is `SweepParams::crossing_stop`, a scene key.)
        full = full.replace(", crossing_stop: false", "");
    }
    if p.stall_review {
        full = full.replace(", stall_review: true", "");
    }
    full
}

/// Every leaf of the scene's table after `sets`, as `dotted.key -> TOML value`.
fn scene_keys(
    file: &str,
    text: &str,
    sets: &[String],
) -> Result<BTreeMap<String, String>, scene::SceneError> {
    let mut table: toml::Table =
        text.parse().map_err(|e: toml::de::Error| scene::SceneError::Parse {
            file: file.to_string(),
            message: e.to_string().trim().replace('\n', " "),
        })?;
    scene::apply_overrides(file, &mut table, sets)?;
    fn walk(prefix: &str, t: &toml::Table, out: &mut BTreeMap<String, String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            match v {
                toml::Value::Table(sub) => walk(&key, sub, out),
                _ => {
                    out.insert(key, show(v));
                }
            }
        }
    }
    // Floats in their shortest round-trip form (`1e-9`, not `toml`'s `0.000000001`).
    fn show(v: &toml::Value) -> String {
        match v {
            toml::Value::Float(x) => format!("{x:?}"),
            toml::Value::Array(a) => {
                format!("[{}]", a.iter().map(show).collect::<Vec<_>>().join(", "))
            }
            _ => v.to_string(),
        }
    }
    let mut out = BTreeMap::new();
    walk("", &table, &mut out);
    Ok(out)
}

impl Resume {
    /// The file's text.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        let state = self.last.as_ref().map(|(_, net)| {
            State {
                network: net.clone(),
                physics: self.physics,
                provenance: self.provenance.clone(),
                solve: None,
            }
            .to_json()
        });
        let wire = ResumeWire {
            format: FORMAT.to_string(),
            version: FORMAT_VERSION,
            sweep: self.sweep.clone(),
            status: self.status,
            stop: self.stop.clone(),
            last_step: self.last.as_ref().map(|(k, _)| *k),
            wall_time_s: exact(self.wall_time_s),
            state,
        };
        let mut s = serde_json::to_string_pretty(&wire)?;
        s.push('\n');
        Ok(s)
    }

    /// Parse and check a resume file's text (`file` names it in errors).
    pub fn from_json(file: &str, text: &str) -> Result<Resume, String> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| format!("{file}: malformed resume JSON: {e}"))?;
        let format = value.get("format");
        if format.and_then(|f| f.as_str()) != Some(FORMAT) {
            return Err(format!(
                "{file}: not a wetfoam sweep resume file: field `format` is {}, expected \"{FORMAT}\"",
                format.map_or_else(|| "missing".into(), |f| f.to_string())
            ));
        }
        let version = value.get("version");
        if version.and_then(|v| v.as_u64()) != Some(FORMAT_VERSION) {
            return Err(format!(
                "{file}: resume format version {}, expected version {FORMAT_VERSION}: rerun the sweep without --resume",
                version.map_or_else(|| "missing".into(), |v| v.to_string())
            ));
        }
        let wire: ResumeWire = serde_json::from_value(value)
            .map_err(|e| format!("{file}: invalid resume file: {e}"))?;
        let wall_time_s = wire
            .wall_time_s
            .parse::<Real>()
            .ok()
            .filter(|t| t.is_finite() && *t >= 0.0)
            .ok_or_else(|| {
                format!(
                    "{file}: key `wall_time_s` = {:?}: expected a non-negative number in a string",
                    wire.wall_time_s
                )
            })?;
        let (last, physics, provenance) = match (wire.last_step, wire.state) {
            (Some(k), Some(text)) => {
                let st = State::from_json(&format!("{file} (key `state`)"), &text)
                    .map_err(|e| e.to_string())?;
                (Some((k, st.network)), st.physics, st.provenance)
            }
            (None, None) => (None, state::Physics::from_theta_deg(0.0), Default::default()),
            (k, _) => {
                return Err(format!(
                    "{file}: key `last_step` = {k:?} and key `state` must be both null or both set"
                ))
            }
        };
        if wire.status == Status::Stopped && wire.stop.is_none() {
            return Err(format!("{file}: status `stopped` without key `stop`"));
        }
        Ok(Resume {
            sweep: wire.sweep,
            status: wire.status,
            stop: wire.stop,
            last,
            wall_time_s,
            physics,
            provenance,
        })
    }

    /// Save atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<(), String> {
        let text = self.to_json().map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
        crate::io::write_atomic(path, text.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))
    }

    /// Load and check `path`.
    pub fn load(path: &Path) -> Result<Resume, String> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| format!("{file}: cannot read: {e}"))?;
        Resume::from_json(&file, &text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity(sets: &[&str], step: Real) -> SweepIdentity {
        SweepIdentity {
            scene_file: "a.toml".into(),
            scene_text: "name = \"a\"\n[physics]\ntheta_deg = 10.0 # a comment\n".into(),
            sets: sets.iter().map(|s| s.to_string()).collect(),
            from: exact(0.03),
            to: exact(0.25),
            step: exact(step),
            events_at_step_end: false,
            start: None,
            critical_length: exact(1e-4),
            solver: "S".into(),
            event_location: "secant".into(),
            inexact_steps: true,
            crossing_stop: Some(false),
            wetfoam_version: "0".into(),
        }
    }

    /// A sweep started with `sweep.inexact_steps=false` goes on only with it, and the refusal
    /// names the key and both values; a file written before the setting existed (no field)
    /// reads as true, and a scene that sets the default is the same sweep.
    #[test]
    fn the_inexact_steps_setting_is_part_of_a_sweep() {
        let exact = SweepIdentity { inexact_steps: false, ..identity(&[EXACT_STEPS], 0.001) };
        let default = identity(&[], 0.001);
        let m = exact.mismatch(&default).unwrap_or_default();
        assert!(m.contains("sweep.inexact_steps") && m.contains("true now, false"), "{m}");
        assert_eq!(exact.mismatch(&exact.clone()), None);
        let set_true = identity(&["sweep.inexact_steps=true"], 0.001);
        assert_eq!(set_true.mismatch(&default), None);
        let mut fields = serde_json::to_value(&default).unwrap();
        let fields = fields.as_object_mut().unwrap();
        assert!(fields.remove("inexact_steps").is_some());
        let back: SweepIdentity = serde_json::from_value(fields.clone().into()).unwrap();
        assert!(back.inexact_steps);
    }

    /// A theta = 0 sweep started without the crossing stop (a file from before the field, or
    /// one that says false) goes on only with `sweep.crossing_stop=false`, and the refusal
    /// says so; one whose scene set it on goes on with the default; at theta > 0 the setting
    /// does not act, and a file from before it goes on as it is.
    #[test]
    fn the_crossing_stop_is_part_of_a_theta_0_sweep() {
        let hex = include_str!("../../validation/scenes/hex-cell.toml");
        assert!(hex.contains("theta_deg = 6.26"), "the scene this test edits");
        let at = |theta: &str, sets: &[&str], stop: Option<bool>| SweepIdentity {
            scene_text: hex.replace("theta_deg = 6.26", &format!("theta_deg = {theta}")),
            crossing_stop: stop,
            ..identity(sets, 0.001)
        };
        let now = at("0.0", &[], Some(true));
        for old in [at("0.0", &[], None), at("0.0", &[], Some(false))] {
            assert!(!old.crossing_stop_acts());
            let m = old.mismatch(&now).unwrap_or_default();
            assert!(m.contains("sweep.crossing_stop") && m.contains("true now, false"), "{m}");
            assert!(m.contains(CROSSING_STOP_OFF), "{m}");
            assert_eq!(old.restoring_sets(&now), vec![CROSSING_STOP_OFF]);
            let off = at("0.0", &[CROSSING_STOP_OFF], Some(false));
            assert_eq!(old.mismatch(&off), None);
        }
        let set_on = at("0.0", &["sweep.crossing_stop=true"], None);
        assert!(set_on.crossing_stop_acts());
        assert_eq!(set_on.mismatch(&now), None);
        let wet = at("10.0", &[], None);
        assert!(!wet.crossing_stop_acts());
        assert_eq!(wet.mismatch(&at("10.0", &[], Some(false))), None);
        let mut fields = serde_json::to_value(&now).unwrap();
        let fields = fields.as_object_mut().unwrap();
        assert_eq!(fields.remove("crossing_stop"), Some(serde_json::Value::Bool(true)));
        let back: SweepIdentity = serde_json::from_value(fields.clone().into()).unwrap();
        assert_eq!(back.crossing_stop, None);
    }

    /// A bisected file from before the corrections resumes with both `--set`s where the
    /// secant is set, and the refusal names both; a bisected file with the corrections needs
    /// one.
    #[test]
    fn a_bisected_file_resumes_where_the_secant_is_set() {
        let never = SolverParams {
            corrections_after_poor_steps: CORRECTIONS_NEVER,
            ..SweepParams::default().solver
        };
        let on = SweepParams::default().solver;
        let old = SweepIdentity {
            solver: solver_identity(&never),
            event_location: "bisection".into(),
            ..identity(&[], 0.001)
        };
        let now = SweepIdentity { solver: solver_identity(&on), ..identity(&[], 0.001) };
        assert_eq!(now.event_location, "secant", "the secant set");
        let m = old.mismatch(&now).unwrap_or_default();
        let both = format!("--set '{BEFORE_CORRECTIONS}' --set '{BISECTED}'");
        assert!(m.contains("`solver`") && m.contains(&both), "{m}");
        let with_both = SweepIdentity {
            event_location: "bisection".into(),
            ..identity(&[BEFORE_CORRECTIONS, BISECTED], 0.001)
        };
        let with_both = SweepIdentity { solver: solver_identity(&never), ..with_both };
        assert_eq!(old.mismatch(&with_both), None);
        let bisected = SweepIdentity { solver: solver_identity(&on), ..old.clone() };
        let m = bisected.mismatch(&now).unwrap_or_default();
        assert!(
            m.contains("`event_location`") && m.contains(&format!("--set '{BISECTED}'")),
            "{m}"
        );
        assert!(!m.contains(BEFORE_CORRECTIONS), "{m}");
        // A file without the field was bisected.
        let mut v = serde_json::to_value(identity(&[], 0.001)).unwrap_or_else(|e| panic!("{e}"));
        let fields = v.as_object_mut().unwrap_or_else(|| panic!("an object"));
        assert!(fields.remove("event_location").is_some());
        let back: SweepIdentity = serde_json::from_value(v).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back.event_location, "bisection");
    }

    #[test]
    fn mismatch_names_the_key() {
        let a = identity(&[], 0.001);
        assert_eq!(a.mismatch(&a), None);
        let m = a.mismatch(&identity(&[], 0.002)).unwrap_or_default();
        assert!(m.contains("--step") && m.contains("0.002") && m.contains("0.001"), "{m}");
        let m = a.mismatch(&identity(&["solver.tolerance=1e-9"], 0.001)).unwrap_or_default();
        assert!(m.contains("`solver.tolerance`") && m.contains("not set"), "{m}");
        let m = a.mismatch(&identity(&["physics.theta_deg=11.0"], 0.001)).unwrap_or_default();
        assert!(m.contains("`physics.theta_deg`") && m.contains("11.0"), "{m}");
        let at_end = SweepIdentity { events_at_step_end: true, ..a.clone() };
        let m = a.mismatch(&at_end).unwrap_or_default();
        assert!(m.contains("--events-at-step-end is given now, not given"), "{m}");
        // The same value set by --set instead of the file, or comments changed: the same sweep.
        let mut b = identity(&["physics.theta_deg=10.0"], 0.001);
        b.scene_text = "name = \"a\"\n".into();
        b.scene_file = "elsewhere/a.toml".into();
        assert_eq!(a.mismatch(&b), None);
    }

    /// A resume file written before `corrections_after_poor_steps` existed (its `solver` as
    /// the 1500-bubble sweeps' files of December 2026 have it) resumes with `"never"`, and
    /// not with the default (the corrections after 2 poor steps): that message says how.
    #[test]
    fn a_file_from_before_the_corrections_setting_resumes() {
        let sweep = SolverParams {
            corrections_after_poor_steps: CORRECTIONS_NEVER,
            ..SweepParams::default().solver
        };
        let set = [BEFORE_CORRECTIONS];
        let now = SweepIdentity { solver: solver_identity(&sweep), ..identity(&set, 0.001) };
        let before =
            "SolverParams { tolerance: 1e-10, area_tolerance: 1e-13, max_iterations: 1000, \
max_alpha_step: 0.5, max_chord_change: 0.5, certify: false, film_stop: 0.0, hold_films: [], \
hold_new_films: 0.0, hold_new_only: None, collapse_stop: 0.0, side_collapse_stop: 0.0, \
free_vertices: None, border_inversion_stop: false, second_order_correction: false }";
        let old = SweepIdentity { solver: before.into(), ..now.clone() };
        assert_eq!(old.mismatch(&now), None);
        let on = SweepParams::default().solver;
        assert_eq!(on.corrections_after_poor_steps, 2);
        let with = SweepIdentity { solver: solver_identity(&on), ..identity(&[], 0.001) };
        let m = old.mismatch(&with).unwrap_or_default();
        assert!(m.contains("`solver`") && m.contains("corrections_after_poor_steps: 2"), "{m}");
        assert!(m.contains(&format!("--set '{BEFORE_CORRECTIONS}'")), "{m}");
        // A file that set the value that is now the default resumes without setting it.
        let set2 = identity(&["sweep.corrections_after_poor_steps=2"], 0.001);
        let set2 = SweepIdentity { solver: solver_identity(&on), ..set2 };
        assert_eq!(set2.mismatch(&with), None);
    }

    #[test]
    fn a_file_from_before_the_step_end_flag_is_a_bisected_sweep() {
        let mut v = serde_json::to_value(identity(&[], 0.001)).unwrap_or_else(|e| panic!("{e}"));
        let fields = v.as_object_mut().unwrap_or_else(|| panic!("an object"));
        assert!(fields.remove("events_at_step_end").is_some());
        let back: SweepIdentity = serde_json::from_value(v).unwrap_or_else(|e| panic!("{e}"));
        assert!(!back.events_at_step_end);
    }

    #[test]
    fn round_trip_without_state() {
        let r = Resume {
            sweep: identity(&["x=1"], 0.1 + 0.2),
            status: Status::Running,
            stop: None,
            last: None,
            wall_time_s: 0.1 + 0.7,
            physics: state::Physics::from_theta_deg(0.0),
            provenance: Default::default(),
        };
        let text = r.to_json().unwrap_or_else(|e| panic!("{e}"));
        let back = Resume::from_json("f", &text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back, r);
        assert_eq!(back.wall_time_s.to_bits(), (0.1f64 + 0.7).to_bits());
        let bad = text.replace("\"version\": 1", "\"version\": 2");
        let e = Resume::from_json("f", &bad).err().unwrap_or_default();
        assert!(e.contains("version 2"), "{e}");
    }
}
