//! A state as a Surface Evolver 2.70 datafile (issue 6, item 1), for foam physicists to load
//! and for the cross-check gate. Written from the Surface Evolver manual's datafile
//! conventions; no Surface Evolver code is used.
//!
//! * `STRING`, `SPACE_DIMENSION 2`, `TORUS` with `PERIODS` = the box's `L1`, `L2` (rows);
//! * `QUADRATIC` with `length_method_name "circular_arc_length"` and
//!   `area_method_name "circular_arc_area"`: every edge is the exact circular arc through its
//!   two end vertices and its midpoint vertex, so an arc of half-angle `alpha` and chord `l`
//!   is represented without discretisation error. The midpoint lies at the sagitta
//!   `h = (l / 2) tan(alpha / 2)` to the left of the chord's midpoint (DESIGN.md section 3:
//!   the tangent-chord angle `alpha` is half the arc's central angle, radius
//!   `l / (2 sin alpha)`, `h = r (1 - cos alpha)`), and takes the tail's periodic frame;
//! * edge wraps `s1 s2` in `{-, *, +}` are the image shift of the head; a shift outside
//!   `{-1, 0, 1}` is first removed by wrapping the vertices into the unit cell;
//! * films have `TENSION 1` (`2 gamma_f = 1`), Plateau-border sides `TENSION pb_tension`
//!   (`gamma = 1 / (2 cos theta)`, a `PARAMETER`) and colour blue;
//! * each bubble is a facet (its oriented edges counter-clockwise: wetfoam's half-edges keep
//!   the face on their left) and a body of that one facet with `VOLUME` = its target area;
//!   borders are neither facets nor bodies (they share one pressure, the reference 0). A dry
//!   foam (no borders) fills the torus: `TORUS_FILLED`.
//!
//! Example: the exact minimal hexagonal cell (one bubble, two triangular borders) at
//! theta = 10 deg, phi = 0.05 (comments and most lines left out):
//!
//! ```text
//! STRING
//! SPACE_DIMENSION 2
//! QUADRATIC
//! TORUS
//! PERIODS
//! 1.1024854878525738 0.0
//! 0.5512427439262869 0.9547804397840091
//! length_method_name "circular_arc_length"
//! area_method_name "circular_arc_area"
//! PARAMETER pb_tension = 0.5077133059428726
//!
//! VERTICES
//! 1 0.5512427439262869 0.13300419722208168
//! ...
//! 7 0.6069617064473579 0.2860907885841627       (midpoint of edge 1)
//! ...
//! EDGES
//! 1 1 2 7 * * TENSION pb_tension COLOR blue
//! ...
//! 7 3 5 13 * * TENSION 1
//! 8 1 6 14 + - TENSION 1
//! 9 2 4 15 + * TENSION 1
//!
//! FACES
//! 1 -1 8 -5 -7 -2 9 -6 -8 -3 7 -4 -9
//!
//! BODIES
//! 1 1 VOLUME 1.0
//! ```
//!
//! Vertices `1..=n` are wetfoam's vertices `0..n`, then one midpoint per edge; edge `k` is
//! wetfoam's edge `k - 1`, body `k` the `k`-th bubble in face order.

use super::state::State;
use crate::math::{perp_right, Real, Shift, Vec2};
use crate::network::{EdgeId, EdgeKind, FaceKind, HalfEdgeId, Network};
use std::fmt::Write as _;
use std::path::Path;

/// What cannot be written as a datafile.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeError {
    #[error("edge {edge}: image shift ({i}, {j}) cannot be expressed as a torus wrap (-1, 0 or 1 per period) even after wrapping the vertices into the unit cell")]
    Wrap { edge: u32, i: i32, j: i32 },
    #[error("bubble face {face} has {loops} boundary loops; a Surface Evolver facet has one")]
    MultiLoopBubble { face: u32, loops: usize },
    #[error("non-finite number in the state ({what})")]
    NonFinite { what: String },
    #[error("{file}: cannot write: {message}")]
    Io { file: String, message: String },
}

/// The datafile of `state`.
pub fn to_fe(state: &State) -> Result<String, FeError> {
    let mut net = state.network.clone();
    if net.edges.iter().any(|e| !wrap_ok(e.shift)) {
        wrap_vertices(&mut net);
    }
    if let Some((e, ed)) = net.edges.iter().enumerate().find(|(_, e)| !wrap_ok(e.shift)) {
        return Err(FeError::Wrap { edge: e as u32, i: ed.shift.i, j: ed.shift.j });
    }
    let num = |x: Real, what: &str| -> Result<String, FeError> {
        if x.is_finite() {
            Ok(format!("{x:?}"))
        } else {
            Err(FeError::NonFinite { what: what.to_string() })
        }
    };
    let nv = net.n_vertices();
    let ne = net.n_edges();
    let n_borders = net.faces.iter().filter(|f| !f.is_bubble()).count();
    let phi = {
        let sum: Real = net.faces.iter().filter_map(|f| f.target()).sum();
        1.0 - sum / net.lattice.area()
    };

    let mut s = String::new();
    let p = &state.provenance;
    let _ = writeln!(
        s,
        "// Surface Evolver 2.70 datafile written by wetfoam {}",
        env!("CARGO_PKG_VERSION")
    );
    if !p.scene.is_empty() {
        let _ = writeln!(
            s,
            "// state of scene {} (file {}, {}perturbation seed {}{}{}), saved by wetfoam {}",
            comment(&p.scene),
            comment(&p.scene_file),
            p.foam_seed.map_or_else(String::new, |f| format!("foam seed {f}, ")),
            p.seed,
            if p.overrides.is_empty() { "" } else { ", --set " },
            comment(&p.overrides.join(" --set ")),
            comment(&p.wetfoam_version)
        );
    }
    let _ = writeln!(
        s,
        "// {} bubbles, {} borders; theta = {} deg, gamma = 1/(2 cos theta) = {:?}; phi = {:?}",
        net.n_bubbles(),
        n_borders,
        state.physics.theta_deg,
        state.physics.gamma,
        phi
    );
    if let Some(r) = &state.solve {
        let _ = writeln!(
            s,
            "// wetfoam solve: {}, energy {:?}, {} iterations, force residual {:e}, area error {:e}, valid {}, certified minimum {}",
            comment(&r.termination), r.energy, r.iterations, r.max_force_residual, r.max_area_error, r.valid, r.certified_minimum
        );
    }
    let _ = writeln!(
        s,
        "// Films: tension 1 (2 gamma_f = 1). Plateau-border sides (blue): tension pb_tension."
    );
    let _ = writeln!(
        s,
        "// Every edge is the exact circular arc through its end points and its midpoint."
    );
    let _ = writeln!(
        s,
        "// Bubbles are area-constrained bodies; borders are not bodies (liquid pressure 0)."
    );
    if state.physics.theta_deg == 0.0 && n_borders > 0 {
        let _ = writeln!(
            s,
            "// theta = 0: border sides meet the films tangentially (cusps), a case Surface Evolver cannot run."
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "STRING");
    let _ = writeln!(s, "SPACE_DIMENSION 2");
    let _ = writeln!(s, "QUADRATIC");
    let _ = writeln!(s, "{}", if n_borders == 0 { "TORUS_FILLED" } else { "TORUS" });
    let _ = writeln!(s, "PERIODS");
    for l in [&net.lattice.l1, &net.lattice.l2] {
        let _ = writeln!(s, "{} {}", num(l.x, "box")?, num(l.y, "box")?);
    }
    let _ = writeln!(s, "length_method_name \"circular_arc_length\"");
    let _ = writeln!(s, "area_method_name \"circular_arc_area\"");
    let _ = writeln!(s, "PARAMETER pb_tension = {}", num(state.physics.gamma, "gamma")?);
    let _ = writeln!(s);

    let _ = writeln!(s, "VERTICES");
    for (v, x) in net.positions.iter().enumerate() {
        let _ = writeln!(s, "{} {} {}", v + 1, num(x.x, "vertex")?, num(x.y, "vertex")?);
    }
    for e in 0..ne {
        let m = arc_midpoint(&net, EdgeId(e as u32));
        let _ = writeln!(s, "{} {} {}", nv + e + 1, num(m.x, "midpoint")?, num(m.y, "midpoint")?);
    }
    let _ = writeln!(s);

    let _ = writeln!(s, "EDGES");
    let sign = |k: i32| match k {
        -1 => '-',
        0 => '*',
        _ => '+',
    };
    for (e, ed) in net.edges.iter().enumerate() {
        let kind = match net.edge_kind(EdgeId(e as u32)) {
            EdgeKind::Film => "TENSION 1",
            EdgeKind::Side => "TENSION pb_tension COLOR blue",
        };
        let _ = writeln!(
            s,
            "{} {} {} {} {} {} {kind}",
            e + 1,
            ed.tail.idx() + 1,
            ed.head.idx() + 1,
            nv + e + 1,
            sign(ed.shift.i),
            sign(ed.shift.j)
        );
    }
    let _ = writeln!(s);

    let _ = writeln!(s, "FACES");
    let mut bodies = Vec::new();
    for (f, face) in net.faces.iter().enumerate() {
        let FaceKind::Bubble { target } = face.kind else { continue };
        if face.loops.len() != 1 {
            return Err(FeError::MultiLoopBubble { face: f as u32, loops: face.loops.len() });
        }
        let k = bodies.len() + 1;
        let _ = write!(s, "{k}");
        for h in net.loop_iter(face.loops[0]) {
            let _ = write!(s, " {}", signed_edge(h));
        }
        let _ = writeln!(s);
        bodies.push(num(target, "target area")?);
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "BODIES");
    for (k, t) in bodies.iter().enumerate() {
        let _ = writeln!(s, "{} {} VOLUME {t}", k + 1, k + 1);
    }
    Ok(s)
}

/// Write the datafile of `state` to `path` atomically.
pub fn write(path: &Path, state: &State) -> Result<(), FeError> {
    write_noted(path, state, None)
}

/// [`write`], with `note` as a `//` comment after the datafile's first line (`wetfoam
/// export --unchecked` names there the invariant the state breaks).
pub fn write_noted(path: &Path, state: &State, note: Option<&str>) -> Result<(), FeError> {
    let mut text = to_fe(state)?;
    if let Some(note) = note {
        let at = text.find('\n').map_or(text.len(), |k| k + 1);
        text.insert_str(at, &format!("// {}\n", comment(note)));
    }
    super::write_atomic(path, text.as_bytes())
        .map_err(|e| FeError::Io { file: path.display().to_string(), message: e.to_string() })
}

/// Text from the state for a `//` comment: control characters (a newline would end the
/// comment and put the rest into the datafile) become spaces.
fn comment(text: &str) -> String {
    text.chars().map(|c| if c.is_control() { ' ' } else { c }).collect()
}

/// Surface Evolver's signed 1-based edge number of half-edge `h`.
fn signed_edge(h: HalfEdgeId) -> i64 {
    let k = i64::from(h.edge().0) + 1;
    if h.dir() == 0 {
        k
    } else {
        -k
    }
}

/// A torus wrap crosses each pair of identified cell sides at most once.
fn wrap_ok(s: Shift) -> bool {
    s.i.abs() <= 1 && s.j.abs() <= 1
}

/// Move every vertex into the unit cell, adjusting the edge shifts so that no chord changes.
fn wrap_vertices(net: &mut Network) {
    let ks: Vec<Shift> = net
        .positions
        .iter_mut()
        .map(|x| {
            let (w, k) = net.lattice.wrap(x);
            *x = w;
            k
        })
        .collect();
    for e in &mut net.edges {
        e.shift = e.shift + ks[e.head.idx()] - ks[e.tail.idx()];
    }
}

/// Midpoint of the arc of edge `e`, in the tail's periodic frame: chord midpoint plus the
/// sagitta `(l / 2) tan(alpha / 2)` along the chord's left normal.
pub fn arc_midpoint(net: &Network, e: EdgeId) -> Vec2 {
    let c = net.edge_chord(e);
    let a = net.positions[net.edges[e.idx()].tail.idx()];
    let left = -perp_right(&c); // left normal times l
    a + c * 0.5 + left * (0.5 * (0.5 * net.edges[e.idx()].alpha).tan())
}
