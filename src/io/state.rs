//! Versioned JSON state files (issue 6, item 2): the whole network (topology, positions,
//! half-angles, box, bubble targets), its physics (`theta`, `gamma`), where it came from
//! (scene; seeds: the perturbation's `seed` and a disordered foam's `foam_seed`; overrides;
//! program version) and how its solve ended.
//!
//! Format `wetfoam-state`, version [`FORMAT_VERSION`] = 1:
//!
//! ```json
//! {
//!   "format": "wetfoam-state",
//!   "version": 1,
//!   "provenance": {"scene": "hex-cell", "scene_file": "validation/scenes/hex-cell.toml",
//!                  "seed": 1, "overrides": [], "wetfoam_version": "0.1.0"},
//!   "physics": {"theta_deg": 10.0, "gamma": 0.5077133059428726},
//!   "solve": {"termination": "Converged", "converged": true, "valid": true, ...} or null,
//!   "box": {"l1": [1.07, 0.0], "l2": [0.53, 0.93]},
//!   "vertices": [
//!     [0.5372849659117368, 0.3102016197764536],
//!     ...
//!   ],
//!   "edges": [
//!     {"tail": 0, "head": 1, "shift": [0, 0], "alpha": 0.0, "next": [5, 2]},
//!     ...
//!   ],
//!   "faces": [
//!     {"kind": "bubble", "target": 1.0, "loops": [0]},
//!     {"kind": "border", "loops": [7]},
//!     ...
//!   ]
//! }
//! ```
//!
//! Edge `e` runs from `tail` to the image `head + shift.0 L1 + shift.1 L2` with signed
//! half-angle `alpha` (positive bulging left, DESIGN.md section 3); it owns the half-edges
//! `2e` (tail to head) and `2e + 1` (head to tail), and `next` gives the next half-edge around
//! the face on the left of each. A face lists the first half-edge of each boundary loop; the
//! face of every half-edge follows from the loops. Indices are 0-based.
//!
//! **Exactness.** Numbers are written in the shortest form that reads back to the same
//! `f64` and are read back with Rust's correctly rounded parser (the default float parser
//! of `serde_json` is off by an ulp for about one number in seven: measured on 2e6 random
//! values). A loaded state is the saved one bit for bit.
//!
//! **Checks on load.** The format name and version come first: a file of another version is
//! refused with [`StateError::Version`], naming the file, the version found and the one
//! expected, never read into a wrong foam. Then every index is range-checked, `next` must be
//! a permutation, the loops must cover every half-edge once, all numbers must be finite,
//! `|alpha| < pi`, and the network invariants ([`Network::check_invariants`]) must hold.
//! [`load_unchecked`] reads a state that breaks those invariants and says which (a stopped
//! sweep's `stopped-state.json`, to draw or export, never to solve).

use crate::energy::Tensions;
use crate::math::{cross, Lattice, Real, Shift, Vec2};
use crate::network::{Edge, Face, FaceId, FaceKind, HalfEdgeId, Network, VertexId};
use crate::solver::SolveReport;
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt::Write as _;
use std::path::Path;

/// The `format` field of every state file.
pub const FORMAT: &str = "wetfoam-state";
/// The state format this program writes and reads. Bump it on any change of the layout or
/// meaning of a field, and keep a reader (or a clear refusal) for the old one.
pub const FORMAT_VERSION: u64 = 1;

/// Largest relative mismatch accepted between the stored `gamma` and `1 / (2 cos theta)`:
/// both are written exactly, so they differ only by the rounding of `cos` (a few ulps).
pub const GAMMA_CONSISTENCY_RTOL: Real = 1e-12;

/// A bad state file, always with the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    #[error("{file}: cannot {action}: {message}")]
    Io { file: String, action: &'static str, message: String },
    #[error("{file}: malformed state JSON: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: not a wetfoam state file: field `format` is {found}, expected \"{FORMAT}\"")]
    NotAState { file: String, found: String },
    #[error("{file}: state format version {found}, expected version {expected}: {hint}")]
    Version { file: String, found: String, expected: u64, hint: String },
    #[error("{file}: invalid state: {what}")]
    Invalid { file: String, what: String },
}

/// The physics of a state, in units `2 gamma_f = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physics {
    /// Contact angle, degrees.
    pub theta_deg: Real,
    /// PB-side tension `gamma = 1 / (2 cos theta)`.
    pub gamma: Real,
}

impl Physics {
    /// The physics of contact angle `theta_deg` (degrees).
    pub fn from_theta_deg(theta_deg: Real) -> Self {
        Physics { theta_deg, gamma: Tensions::from_theta(theta_deg.to_radians()).side }
    }
    /// Film tension 1, PB-side tension `gamma`.
    pub fn tensions(&self) -> Tensions {
        Tensions { film: 1.0, side: self.gamma }
    }
}

/// Where a state came from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// Scene name (empty if the state did not come from a scene).
    pub scene: String,
    /// Scene file as given on the command line.
    pub scene_file: String,
    /// Seed of the scene's perturbation of its start (`perturb.seed`).
    pub seed: u64,
    /// Seed of the scene's disordered foam, its points and areas (`foam.seed`); `None` for a
    /// foam with no random choice (a hexagonal lattice) and in states written before it was
    /// recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub foam_seed: Option<u64>,
    /// `KEY=VALUE` overrides applied to the scene, in order.
    pub overrides: Vec<String>,
    /// Version of the program that wrote the state.
    pub wetfoam_version: String,
}

/// How the solve that produced a state ended (a copy of the report's headline numbers).
#[derive(Clone, Debug, PartialEq)]
pub struct SolveRecord {
    pub termination: String,
    pub converged: bool,
    pub valid: bool,
    pub certified_minimum: bool,
    pub iterations: usize,
    /// Total energy `sum_e gamma_e L_e`.
    pub energy: Real,
    pub max_force_residual: Real,
    pub max_area_error: Real,
    /// Pressure of every bubble over the liquid, in face order (a dry foam's gauge bubble,
    /// the last one, has pressure 0).
    pub pressures: Vec<Real>,
}

impl SolveRecord {
    /// The record of `report` for the network `net` it left, `valid` from the validity check.
    pub fn from_report(net: &Network, report: &SolveReport, valid: bool) -> Self {
        let mut pressures = report.pressures.clone();
        pressures.resize(net.n_bubbles(), 0.0);
        SolveRecord {
            termination: format!("{:?}", report.termination),
            converged: report.converged(),
            valid,
            certified_minimum: report.certified(),
            iterations: report.iterations,
            energy: report.energy,
            max_force_residual: report.max_force_residual,
            max_area_error: report.max_area_error,
            pressures,
        }
    }
}

/// Everything a state file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub network: Network,
    pub physics: Physics,
    pub provenance: Provenance,
    pub solve: Option<SolveRecord>,
}

/// Save `state` to `path` atomically (temporary file, then rename).
pub fn save(path: &Path, state: &State) -> Result<(), StateError> {
    super::write_atomic(path, state.to_json().as_bytes()).map_err(|e| StateError::Io {
        file: path.display().to_string(),
        action: "write",
        message: e.to_string(),
    })
}

/// Load and check a state file.
pub fn load(path: &Path) -> Result<State, StateError> {
    let (file, text) = read(path)?;
    State::from_json(&file, &text)
}

/// Load a state file whose network may break the invariants of DESIGN.md section 4 (a stopped
/// sweep's `stopped-state.json` after a topological change went wrong), with the first broken
/// invariant, if any. Everything else is checked as by [`load`]: the format, every index in
/// range, `next` a permutation, every half-edge on exactly one face loop, so that the
/// network can be walked (drawn, exported) but not solved or swept.
pub fn load_unchecked(path: &Path) -> Result<(State, Option<String>), StateError> {
    let (file, text) = read(path)?;
    State::from_json_unchecked(&file, &text)
}

/// The file's name for errors, and its text.
fn read(path: &Path) -> Result<(String, String), StateError> {
    let file = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((file, text)),
        Err(e) => Err(StateError::Io { file, action: "read", message: e.to_string() }),
    }
}

impl State {
    /// The state file's text. Top-level fields one per line, one vertex, edge or face per line.
    pub fn to_json(&self) -> String {
        let net = &self.network;
        let mut s = String::new();
        let _ = writeln!(s, "{{");
        let _ = writeln!(s, "  \"format\": {},", json(&FORMAT));
        let _ = writeln!(s, "  \"version\": {FORMAT_VERSION},");
        let _ = writeln!(s, "  \"provenance\": {},", json(&self.provenance));
        let physics =
            PhysicsWire { theta_deg: X(self.physics.theta_deg), gamma: X(self.physics.gamma) };
        let _ = writeln!(s, "  \"physics\": {},", json(&physics));
        let solve = self.solve.as_ref().map(SolveWire::from);
        let _ = writeln!(s, "  \"solve\": {},", json(&solve));
        let bx = BoxWire { l1: vec2(&net.lattice.l1), l2: vec2(&net.lattice.l2) };
        let _ = writeln!(s, "  \"box\": {},", json(&bx));
        let vertices: Vec<String> = net.positions.iter().map(|p| json(&vec2(p))).collect();
        list(&mut s, "vertices", &vertices, false);
        let edges: Vec<String> = net
            .edges
            .iter()
            .enumerate()
            .map(|(e, ed)| {
                json(&EdgeWire {
                    tail: ed.tail.0,
                    head: ed.head.0,
                    shift: [ed.shift.i, ed.shift.j],
                    alpha: X(ed.alpha),
                    next: [net.next[2 * e].0, net.next[2 * e + 1].0],
                })
            })
            .collect();
        list(&mut s, "edges", &edges, false);
        let faces: Vec<String> = net
            .faces
            .iter()
            .map(|f| {
                let (kind, target) = match f.kind {
                    FaceKind::Bubble { target } => (FaceKindWire::Bubble, Some(X(target))),
                    FaceKind::Border => (FaceKindWire::Border, None),
                };
                json(&FaceWire { kind, target, loops: f.loops.iter().map(|h| h.0).collect() })
            })
            .collect();
        let no_forces = net.hold_forces.is_empty();
        let last = net.held_films.is_empty() && no_forces;
        list(&mut s, "faces", &faces, last);
        if !net.held_films.is_empty() {
            let held: Vec<String> = net.held_films.iter().map(json).collect();
            list(&mut s, "held_films", &held, no_forces);
        }
        if !no_forces {
            let forces: Vec<String> =
                net.hold_forces.iter().map(|(pair, f)| json(&(pair, X(*f)))).collect();
            list(&mut s, "hold_forces", &forces, true);
        }
        let _ = writeln!(s, "}}");
        s
    }

    /// Parse and check a state file's text (`file` names it in errors).
    pub fn from_json(file: &str, text: &str) -> Result<State, StateError> {
        match State::from_json_unchecked(file, text)? {
            (_, Some(what)) => Err(StateError::Invalid { file: file.to_string(), what }),
            (state, None) => Ok(state),
        }
    }

    /// [`State::from_json`] without the network's invariants: the state, and the first
    /// invariant it breaks ([`load_unchecked`]).
    pub fn from_json_unchecked(
        file: &str,
        text: &str,
    ) -> Result<(State, Option<String>), StateError> {
        let parse_err = |e: serde_json::Error| StateError::Parse {
            file: file.to_string(),
            message: e.to_string(),
        };
        // Header first, from the text as it is: the version decides how to read the rest.
        let value: serde_json::Value = serde_json::from_str(text).map_err(parse_err)?;
        check_header(file, &value)?;
        // The quoted text has the same lines but longer ones: give the line, not the column.
        let wire: FileWire = serde_json::from_str(&quote_floats(text)).map_err(|e| {
            let full = e.to_string();
            let what = full.rsplit_once(" at line ").map_or(full.as_str(), |(w, _)| w);
            StateError::Parse {
                file: file.to_string(),
                message: format!("{what} at line {}", e.line()),
            }
        })?;
        wire.into_state(file)
    }
}

/// Check `format` and `version` of a parsed file.
fn check_header(file: &str, value: &serde_json::Value) -> Result<(), StateError> {
    let format = value.get("format");
    if format.and_then(|f| f.as_str()) != Some(FORMAT) {
        return Err(StateError::NotAState {
            file: file.to_string(),
            found: format.map_or_else(|| "missing".into(), |f| f.to_string()),
        });
    }
    let version = value.get("version");
    match version.and_then(|v| v.as_u64()) {
        Some(FORMAT_VERSION) => Ok(()),
        found => {
            let hint = match found {
                Some(v) if v < FORMAT_VERSION => format!(
                    "the file is older than this wetfoam ({}); no reader for version {v} exists, re-create the state with the wetfoam that wrote it or from its scene",
                    env!("CARGO_PKG_VERSION")
                ),
                Some(_) => format!(
                    "the file was written by a newer wetfoam than this one ({}); upgrade wetfoam",
                    env!("CARGO_PKG_VERSION")
                ),
                None => "the version must be a non-negative integer".to_string(),
            };
            Err(StateError::Version {
                file: file.to_string(),
                found: version.map_or_else(|| "missing".into(), |v| v.to_string()),
                expected: FORMAT_VERSION,
                hint,
            })
        }
    }
}

/// Write `"name": [\n    item,\n ...\n  ]` (with a trailing comma unless `last`).
fn list(s: &mut String, name: &str, items: &[String], last: bool) {
    let _ = write!(s, "  \"{name}\": [");
    for (k, item) in items.iter().enumerate() {
        let sep = if k + 1 == items.len() { "" } else { "," };
        let _ = write!(s, "\n    {item}{sep}");
    }
    let _ = writeln!(
        s,
        "{}]{}",
        if items.is_empty() { "" } else { "\n  " },
        if last { "" } else { "," }
    );
}

/// Rewrite every JSON number that has a fraction or an exponent as a JSON string holding
/// the same characters, so that [`X`] reads it with Rust's correctly rounded `f64` parser.
/// Strings (with their escapes) are copied unchanged; integers stay numbers.
fn quote_floats(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len() + text.len() / 8);
    let mut k = 0;
    while k < b.len() {
        let c = b[k];
        if c == b'"' {
            let start = k;
            k += 1;
            while k < b.len() && b[k] != b'"' {
                k += if b[k] == b'\\' { 2 } else { 1 };
            }
            k = (k + 1).min(b.len());
            out.push_str(&text[start..k]);
        } else if c == b'-' || c.is_ascii_digit() {
            let start = k;
            while k < b.len() && matches!(b[k], b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E') {
                k += 1;
            }
            let tok = &text[start..k];
            if tok.contains(['.', 'e', 'E']) {
                out.push('"');
                out.push_str(tok);
                out.push('"');
            } else {
                out.push_str(tok);
            }
        } else {
            // Copy one whole UTF-8 character.
            let len = text[k..].chars().next().map_or(1, char::len_utf8);
            out.push_str(&text[k..k + len]);
            k += len;
        }
    }
    out
}

/// An `f64` on the wire: written as the shortest JSON number that reads back to it (`null`
/// if not finite), read exactly from the string [`quote_floats`] makes of it (or from an
/// integer, or `null` as NaN).
#[derive(Clone, Copy, Debug, PartialEq)]
struct X(Real);

impl Serialize for X {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f64(self.0)
        } else {
            s.serialize_none()
        }
    }
}

impl<'de> Deserialize<'de> for X {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<X, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = X;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<X, E> {
                v.parse::<Real>().map(X).map_err(|_| E::custom(format!("`{v}` is not a number")))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<X, E> {
                Ok(X(v as Real))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<X, E> {
                Ok(X(v as Real))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<X, E> {
                Ok(X(v))
            }
            fn visit_unit<E: de::Error>(self) -> Result<X, E> {
                Ok(X(Real::NAN))
            }
            fn visit_none<E: de::Error>(self) -> Result<X, E> {
                Ok(X(Real::NAN))
            }
        }
        d.deserialize_any(V)
    }
}

fn vec2(v: &Vec2) -> [X; 2] {
    [X(v.x), X(v.y)]
}

/// One wire value as compact JSON.
fn json<T: Serialize + ?Sized>(v: &T) -> String {
    // The wire types are plain structs, sequences and numbers whose serialisers never fail.
    serde_json::to_string(v).expect("wire values always serialise")
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PhysicsWire {
    theta_deg: X,
    gamma: X,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SolveWire {
    termination: String,
    converged: bool,
    valid: bool,
    certified_minimum: bool,
    iterations: usize,
    energy: X,
    max_force_residual: X,
    max_area_error: X,
    pressures: Vec<X>,
}

impl From<&SolveRecord> for SolveWire {
    fn from(r: &SolveRecord) -> Self {
        SolveWire {
            termination: r.termination.clone(),
            converged: r.converged,
            valid: r.valid,
            certified_minimum: r.certified_minimum,
            iterations: r.iterations,
            energy: X(r.energy),
            max_force_residual: X(r.max_force_residual),
            max_area_error: X(r.max_area_error),
            pressures: r.pressures.iter().map(|&p| X(p)).collect(),
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxWire {
    l1: [X; 2],
    l2: [X; 2],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EdgeWire {
    tail: u32,
    head: u32,
    shift: [i32; 2],
    alpha: X,
    next: [u32; 2],
}

#[derive(Serialize, Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum FaceKindWire {
    Bubble,
    Border,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FaceWire {
    kind: FaceKindWire,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    target: Option<X>,
    loops: Vec<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileWire {
    #[allow(dead_code)]
    format: String,
    #[allow(dead_code)]
    version: u64,
    provenance: Provenance,
    physics: PhysicsWire,
    solve: Option<SolveWire>,
    #[serde(rename = "box")]
    bx: BoxWire,
    vertices: Vec<[X; 2]>,
    edges: Vec<EdgeWire>,
    faces: Vec<FaceWire>,
    /// Bubble pairs whose film is held at the critical scale (absent when none).
    #[serde(default)]
    held_films: Vec<[u32; 2]>,
    /// The floor's force on each held film when its merge was last tried (absent when none).
    #[serde(default)]
    hold_forces: Vec<([u32; 2], X)>,
}

impl FileWire {
    fn into_state(self, file: &str) -> Result<(State, Option<String>), StateError> {
        let bad = |what: String| StateError::Invalid { file: file.to_string(), what };
        let finite2 = |v: &[X; 2]| v[0].0.is_finite() && v[1].0.is_finite();

        let (theta_deg, gamma) = (self.physics.theta_deg.0, self.physics.gamma.0);
        if !(theta_deg.is_finite() && (0.0..90.0).contains(&theta_deg)) {
            return Err(bad(format!("physics.theta_deg = {theta_deg}: expected 0 <= theta < 90")));
        }
        let expected_gamma = Physics::from_theta_deg(theta_deg).gamma;
        // Written so that a NaN gamma is refused too.
        let consistent = (gamma - expected_gamma).abs() <= GAMMA_CONSISTENCY_RTOL * expected_gamma;
        if !consistent {
            return Err(bad(format!(
                "physics.gamma = {gamma} disagrees with physics.theta_deg = {theta_deg} (1 / (2 cos theta) = {expected_gamma})"
            )));
        }

        if !finite2(&self.bx.l1) || !finite2(&self.bx.l2) {
            return Err(bad("box: non-finite lattice vector".into()));
        }
        let lattice = Lattice::new(
            Vec2::new(self.bx.l1[0].0, self.bx.l1[1].0),
            Vec2::new(self.bx.l2[0].0, self.bx.l2[1].0),
        );
        let det = cross(&lattice.l1, &lattice.l2);
        if !(det.is_finite() && det > 0.0) {
            return Err(bad("box: l1 x l2 must be positive (counter-clockwise lattice)".into()));
        }

        let nv = self.vertices.len();
        let mut positions = Vec::with_capacity(nv);
        for (v, p) in self.vertices.iter().enumerate() {
            if !finite2(p) {
                return Err(bad(format!("vertex {v}: non-finite position")));
            }
            positions.push(Vec2::new(p[0].0, p[1].0));
        }

        let ne = self.edges.len();
        let nh = 2 * ne;
        let mut edges = Vec::with_capacity(ne);
        let mut next = Vec::with_capacity(nh);
        for (e, ed) in self.edges.iter().enumerate() {
            if ed.tail as usize >= nv || ed.head as usize >= nv {
                return Err(bad(format!(
                    "edge {e}: vertex {} or {} out of range (there are {nv} vertices)",
                    ed.tail, ed.head
                )));
            }
            let alpha = ed.alpha.0;
            if !(alpha.is_finite() && alpha.abs() < std::f64::consts::PI) {
                return Err(bad(format!("edge {e}: half-angle {alpha}: expected |alpha| < pi")));
            }
            for &n in &ed.next {
                if n as usize >= nh {
                    return Err(bad(format!(
                        "edge {e}: next half-edge {n} out of range (there are {nh} half-edges)"
                    )));
                }
                next.push(HalfEdgeId(n));
            }
            edges.push(Edge {
                tail: VertexId(ed.tail),
                head: VertexId(ed.head),
                shift: Shift::new(ed.shift[0], ed.shift[1]),
                alpha,
            });
        }
        let mut hit = vec![false; nh];
        for &n in &next {
            if std::mem::replace(&mut hit[n.idx()], true) {
                return Err(bad(format!("half-edge {} is the next of two half-edges", n.0)));
            }
        }

        // Faces, and the face of every half-edge from the loops (`next` is a permutation, so
        // every loop closes within `nh` steps).
        let mut face_of = vec![FaceId(u32::MAX); nh];
        let mut faces = Vec::with_capacity(self.faces.len());
        for (f, fw) in self.faces.iter().enumerate() {
            let kind = match (fw.kind, fw.target) {
                (FaceKindWire::Bubble, Some(X(t))) if t.is_finite() && t > 0.0 => {
                    FaceKind::Bubble { target: t }
                }
                (FaceKindWire::Bubble, t) => {
                    return Err(bad(format!(
                        "face {f}: a bubble needs a positive finite target area, found {:?}",
                        t.map(|x| x.0)
                    )));
                }
                (FaceKindWire::Border, None) => FaceKind::Border,
                (FaceKindWire::Border, Some(_)) => {
                    return Err(bad(format!("face {f}: a border has no target area")));
                }
            };
            if fw.loops.is_empty() {
                return Err(bad(format!("face {f}: no boundary loop")));
            }
            let mut loops = Vec::with_capacity(fw.loops.len());
            for &start in &fw.loops {
                if start as usize >= nh {
                    return Err(bad(format!("face {f}: loop half-edge {start} out of range")));
                }
                let mut h = HalfEdgeId(start);
                loop {
                    if face_of[h.idx()].0 != u32::MAX {
                        return Err(bad(format!(
                            "half-edge {} lies on two loops (faces {} and {f})",
                            h.0,
                            face_of[h.idx()].0
                        )));
                    }
                    face_of[h.idx()] = FaceId(f as u32);
                    h = next[h.idx()];
                    if h.0 == start {
                        break;
                    }
                }
                loops.push(HalfEdgeId(start));
            }
            faces.push(Face { kind, loops });
        }
        if let Some(h) = face_of.iter().position(|f| f.0 == u32::MAX) {
            return Err(bad(format!("half-edge {h} lies on no face loop")));
        }

        let n_faces = faces.len() as u32;
        if let Some(p) = self.held_films.iter().find(|p| p.iter().any(|&f| f >= n_faces)) {
            return Err(bad(format!("held film between faces {p:?}: face out of range")));
        }
        if let Some((p, _)) = self.hold_forces.iter().find(|(p, _)| p.iter().any(|&f| f >= n_faces))
        {
            return Err(bad(format!("hold force between faces {p:?}: face out of range")));
        }
        if let Some((p, f)) = self.hold_forces.iter().find(|(_, f)| f.0.is_nan()) {
            return Err(bad(format!("hold force between faces {p:?}: {} is not a number", f.0)));
        }
        let held_films = self.held_films;
        let hold_forces = self.hold_forces.into_iter().map(|(p, f)| (p, f.0)).collect();
        let network =
            Network { lattice, positions, edges, next, face_of, faces, held_films, hold_forces };
        let broken = network.check_invariants().err().map(|e| e.to_string());
        let solve = self.solve.map(|s| SolveRecord {
            termination: s.termination,
            converged: s.converged,
            valid: s.valid,
            certified_minimum: s.certified_minimum,
            iterations: s.iterations,
            energy: s.energy.0,
            max_force_residual: s.max_force_residual.0,
            max_area_error: s.max_area_error.0,
            pressures: s.pressures.iter().map(|p| p.0).collect(),
        });
        let state = State {
            network,
            physics: Physics { theta_deg, gamma },
            provenance: self.provenance,
            solve,
        };
        Ok((state, broken))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Every finite `f64` (random bit patterns: all exponents, subnormals, signed zeros)
    /// survives writing and reading bit for bit.
    #[test]
    fn numbers_round_trip_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let mut xs: Vec<Real> = vec![0.0, -0.0, Real::MIN_POSITIVE, 5e-324, Real::MAX, -Real::MAX];
        while xs.len() < 200_000 {
            let x = Real::from_bits(rng.random::<u64>());
            if x.is_finite() {
                xs.push(x);
            }
        }
        let text = json(&xs.iter().map(|&x| X(x)).collect::<Vec<_>>());
        let back: Vec<X> = serde_json::from_str(&quote_floats(&text)).unwrap();
        for (x, y) in xs.iter().zip(&back) {
            assert_eq!(x.to_bits(), y.0.to_bits(), "{x:e} read back as {:e}", y.0);
        }
    }

    #[test]
    fn quoting_leaves_strings_and_integers() {
        let t = r#"{"a": "x\"1.5", "b": -2, "c": [1.5e-3, 0.25], "d": "\\"}"#;
        assert_eq!(
            quote_floats(t),
            r#"{"a": "x\"1.5", "b": -2, "c": ["1.5e-3", "0.25"], "d": "\\"}"#
        );
    }
}
