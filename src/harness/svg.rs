//! Standalone SVG pictures written by hand: foams on the torus ([`foam_svg`]) and XY plots
//! ([`Plot`]). No plotting crate and no fonts: text is left to the viewer.
//!
//! # Foams
//!
//! Every edge is a circular arc from its tail `a` to the image `b` of its head, chord
//! `c = b - a`, signed half-angle `alpha` (positive bulging to the left of `a -> b`), radius
//! `r = |c| / (2 |sin alpha|)`, centre `(a + b) / 2 - n (|c| / 2) cot alpha` and midpoint
//! `(a + b) / 2 + n (|c| / 2) tan(alpha / 2)`, with `n` the unit left normal of `c`
//! (DESIGN.md section 3). It subtends `2 |alpha|` at its centre and turns clockwise for
//! `alpha > 0`. The picture maps `y` to `-y` (SVG's axis points down), so an arc that looks
//! clockwise turns by a positive SVG angle: the arc is the path command
//! `A r r 0 large sweep b` with `large = |alpha| > pi/2` and `sweep = alpha > 0`. Arcs with
//! `|alpha| < 1e-6` are drawn as straight segments `L b`.
//!
//! Periodic images: a vertex `v` reached with image shift `k` is drawn at
//! `x_v + k_1 L1 + k_2 L2`; faces are walked loop by loop, accumulating the shifts of their
//! half-edges, and edges run from `(tail, k)` to `(head, k + shift)`. Fills and strokes use
//! the same expression for the same vertex image, so they meet without seams. Each face and
//! edge is then repeated at every lattice translation that can reach the viewport (its
//! bounding box against the viewport's, edges also by an exact arc/polygon intersection) and
//! the whole drawing is clipped to the viewport ([`Viewport`]: `m x n` cells of the box, a
//! parallelogram, or a rectangular window for close-ups).
//!
//! Faces that are not one polygon:
//!
//! * a face with loops that wind around the torus ([`Network::loop_winding`] non-zero) is an
//!   annulus: a periodic strip between one loop of winding `w` and one of winding `-w`. It is
//!   filled as a long polygon: the first loop repeated over enough periods that its ends lie
//!   outside the viewport, joined to the second loop run back over as many periods. Which
//!   image of the second loop bounds the strip is fixed by the strip's area per period, which
//!   must lie in `(0, |L1 x L2|]`. Its contractible loops (holes) go into the same path and
//!   the non-zero fill rule leaves them out. A face with winding loops other than one such
//!   pair is not filled (its arcs are still drawn) and the SVG says so in a comment;
//! * a face whose loops all bound holes (the liquid around isolated clusters: its signed loop
//!   areas sum to minus the others', so all faces together sum to 0 rather than the box
//!   area) is the background: the viewport is painted in its colour and every other face on
//!   top.
//!
//! # Plots
//!
//! [`Plot`] is a builder: title, axis labels, linear or logarithmic axes, [`Series`] drawn as
//! lines, markers or both, an optional inset, a legend. Axis ranges are widened to round tick
//! values (`{1, 2, 5} x 10^k` steps, decades on log axes) unless fixed. Points with a
//! non-finite coordinate, or a non-positive one on a log axis, are skipped: lines break
//! there, markers are left out.

use crate::geometry::arc;
use crate::math::{cross, Lattice, Real, Shift, Vec2};
use crate::network::{EdgeId, EdgeKind, FaceKind, HalfEdgeId, Network, VertexId};
use std::f64::consts::{FRAC_PI_2, TAU};
use std::fmt::Write;

/// Half-angles below this are drawn as straight segments: the sagitta `|c| |alpha| / 4` is
/// then below `2.5e-7 |c|`, far under a pixel of any picture of the arc.
const STRAIGHT_ALPHA: Real = 1e-6;

// ---------------------------------------------------------------------------------------------
// Foam pictures
// ---------------------------------------------------------------------------------------------

/// The part of the plane a foam picture shows.
#[derive(Clone, Debug, PartialEq)]
pub enum Viewport {
    /// `m x n` cells of the periodic box from the origin: the parallelogram spanned by
    /// `m L1` and `n L2` (`m, n >= 1`; 0 is read as 1). `Cells { m: 1, n: 1 }` is the box.
    Cells { m: u32, n: u32 },
    /// An axis-aligned rectangle in foam coordinates (close-ups). A window with a
    /// non-positive or non-finite extent falls back to the box.
    Window { min: Vec2, max: Vec2 },
}

impl Default for Viewport {
    fn default() -> Self {
        Viewport::Cells { m: 1, n: 1 }
    }
}

impl Viewport {
    /// The periodic box.
    pub fn cell() -> Self {
        Viewport::Cells { m: 1, n: 1 }
    }
    /// `k x k` cells of the box.
    pub fn tiles(k: u32) -> Self {
        Viewport::Cells { m: k, n: k }
    }
    /// The rectangle `[min, max]`.
    pub fn window(min: Vec2, max: Vec2) -> Self {
        Viewport::Window { min, max }
    }
    /// The square of half-width `half` centred on `centre`.
    pub fn around(centre: Vec2, half: Real) -> Self {
        let d = Vec2::new(half, half);
        Viewport::Window { min: centre - d, max: centre + d }
    }

    /// The viewport as a counter-clockwise convex polygon in foam coordinates.
    pub fn region(&self, lattice: &Lattice) -> Vec<Vec2> {
        match *self {
            Viewport::Window { min, max }
                if (max - min).iter().all(|d| d.is_finite() && *d > 0.0) =>
            {
                vec![min, Vec2::new(max.x, min.y), max, Vec2::new(min.x, max.y)]
            }
            Viewport::Window { .. } => Viewport::cell().region(lattice),
            Viewport::Cells { m, n } => {
                let a = lattice.l1 * Real::from(m.max(1));
                let b = lattice.l2 * Real::from(n.max(1));
                vec![Vec2::zeros(), a, a + b, b]
            }
        }
    }
}

/// How a foam is drawn. Colours are SVG colour strings; widths are in pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct FoamStyle {
    /// What to show (default: the periodic box).
    pub viewport: Viewport,
    /// Width of the viewport's bounding box in pixels, `> 0` (default 600); the height
    /// follows from its aspect ratio.
    pub width_px: Real,
    /// Blank margin around the drawing in pixels, `>= 0` (default 8).
    pub margin_px: Real,
    /// Stroke width of films (default 1.6).
    pub film_width: Real,
    /// Stroke width of Plateau-border sides (default 1.0).
    pub side_width: Real,
    pub film_colour: String,
    pub side_colour: String,
    /// Fill of the Plateau borders, the liquid (default mid grey, as in the paper).
    pub liquid_fill: String,
    /// Fill of the bubbles (default white; a light tint such as `#eef3fb` also works).
    /// `"none"` leaves bubbles unfilled, which is wrong when the liquid is the background
    /// face (see the module doc).
    pub bubble_fill: String,
    /// Colour of the page around the viewport, `"none"` for transparent (default white).
    pub page: String,
    /// Draw the outline of the periodic box (every cell of a `Cells` viewport).
    pub show_box: bool,
    pub box_colour: String,
    pub box_width: Real,
}

impl Default for FoamStyle {
    fn default() -> Self {
        FoamStyle {
            viewport: Viewport::default(),
            width_px: 600.0,
            margin_px: 8.0,
            film_width: 1.6,
            side_width: 1.0,
            film_colour: "#000000".into(),
            side_colour: "#000000".into(),
            liquid_fill: "#8c8c8c".into(),
            bubble_fill: "#ffffff".into(),
            page: "#ffffff".into(),
            show_box: false,
            box_colour: "#1f77b4".into(),
            box_width: 1.0,
        }
    }
}

impl FoamStyle {
    /// The default style on `m x n` cells of the box.
    pub fn cells(m: u32, n: u32) -> Self {
        FoamStyle { viewport: Viewport::Cells { m, n }, ..Default::default() }
    }
    /// The default style on the window `[min, max]`.
    pub fn window(min: Vec2, max: Vec2) -> Self {
        FoamStyle { viewport: Viewport::Window { min, max }, ..Default::default() }
    }
}

/// The map from foam coordinates to picture pixels: `X = margin + scale (x - min.x)`,
/// `Y = margin + scale (max.y - y)` (y flipped).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Lower-left corner of the viewport's bounding box (foam coordinates).
    pub min: Vec2,
    /// Upper-right corner of the viewport's bounding box.
    pub max: Vec2,
    /// Pixels per foam length unit.
    pub scale: Real,
    pub margin: Real,
}

impl Frame {
    /// Pixel coordinates of a foam point.
    #[inline]
    pub fn to_px(&self, p: &Vec2) -> (Real, Real) {
        (
            self.margin + self.scale * (p.x - self.min.x),
            self.margin + self.scale * (self.max.y - p.y),
        )
    }
    /// Foam coordinates of a pixel.
    pub fn from_px(&self, x: Real, y: Real) -> Vec2 {
        Vec2::new(
            self.min.x + (x - self.margin) / self.scale,
            self.max.y - (y - self.margin) / self.scale,
        )
    }
    pub fn width_px(&self) -> Real {
        self.scale * (self.max.x - self.min.x) + 2.0 * self.margin
    }
    pub fn height_px(&self) -> Real {
        self.scale * (self.max.y - self.min.y) + 2.0 * self.margin
    }
}

/// The pixel frame [`foam_svg`] uses for `net` and `opts` (for overlays and tests).
pub fn foam_frame(net: &Network, opts: &FoamStyle) -> Frame {
    let region = opts.viewport.region(&net.lattice);
    let bb = BBox::of_points(&region);
    let w = if opts.width_px.is_finite() && opts.width_px > 0.0 { opts.width_px } else { 600.0 };
    let margin = if opts.margin_px.is_finite() { opts.margin_px.max(0.0) } else { 0.0 };
    Frame { min: bb.min, max: bb.max, scale: w / (bb.max.x - bb.min.x), margin }
}

/// An SVG picture of `net` (see the module doc for what is drawn and how).
pub fn foam_svg(net: &Network, opts: &FoamStyle) -> String {
    let painter = Painter::new(net, opts);
    painter.paint()
}

/// A circular arc from `a` to `b` with signed half-angle `alpha`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Arc {
    a: Vec2,
    b: Vec2,
    alpha: Real,
}

impl Arc {
    fn chord(&self) -> Vec2 {
        self.b - self.a
    }
    fn is_straight(&self) -> bool {
        self.alpha.abs() < STRAIGHT_ALPHA || self.chord().norm_squared() == 0.0
    }
    fn radius(&self) -> Real {
        self.chord().norm() / (2.0 * self.alpha.sin().abs())
    }
    /// Left normal of the chord, scaled to half the chord length.
    fn half_left(&self) -> Vec2 {
        let c = self.chord();
        Vec2::new(-c.y, c.x) * 0.5
    }
    fn centre(&self) -> Vec2 {
        (self.a + self.b) * 0.5 - self.half_left() / self.alpha.tan()
    }
    #[cfg(test)]
    fn midpoint(&self) -> Vec2 {
        (self.a + self.b) * 0.5 + self.half_left() * (0.5 * self.alpha).tan()
    }
    fn is_finite(&self) -> bool {
        self.a.iter().chain(self.b.iter()).all(|x| x.is_finite()) && self.alpha.is_finite()
    }
    /// Whether the direction `phi` from the centre lies on the arc (not for straight arcs).
    fn covers_angle(&self, phi: Real) -> bool {
        let s = self.a - self.centre();
        let start = s.y.atan2(s.x);
        // Clockwise from the start for alpha > 0, counter-clockwise for alpha < 0.
        let off = if self.alpha > 0.0 { start - phi } else { phi - start };
        off.rem_euclid(TAU) <= 2.0 * self.alpha.abs()
    }
    fn bbox(&self) -> BBox {
        let mut bb = BBox::of_points(&[self.a, self.b]);
        if !self.is_straight() {
            let (o, r) = (self.centre(), self.radius());
            for k in 0..4 {
                let phi = Real::from(k) * FRAC_PI_2;
                if self.covers_angle(phi) {
                    bb.add(&(o + Vec2::new(phi.cos(), phi.sin()) * r));
                }
            }
        }
        bb
    }
    /// Whether the arc meets the closed convex counter-clockwise polygon `poly`.
    fn meets_convex(&self, poly: &[Vec2]) -> bool {
        if inside_convex(&self.a, poly) || inside_convex(&self.b, poly) {
            return true;
        }
        let n = poly.len();
        (0..n).any(|i| {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            if self.is_straight() {
                segments_meet(&self.a, &self.b, &p, &q)
            } else {
                let (o, r) = (self.centre(), self.radius());
                let d = q - p;
                let f = p - o;
                let (qa, qb, qc) = (d.dot(&d), 2.0 * f.dot(&d), f.dot(&f) - r * r);
                let disc = qb * qb - 4.0 * qa * qc;
                if disc < 0.0 || qa == 0.0 {
                    return false;
                }
                let sq = disc.sqrt();
                [(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)].iter().any(|&t| {
                    let x = f + d * t;
                    (0.0..=1.0).contains(&t) && self.covers_angle(x.y.atan2(x.x))
                })
            }
        })
    }
}

fn inside_convex(p: &Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    (0..n).all(|i| cross(&(poly[(i + 1) % n] - poly[i]), &(p - poly[i])) >= 0.0)
}

fn segments_meet(a: &Vec2, b: &Vec2, p: &Vec2, q: &Vec2) -> bool {
    let d1 = cross(&(b - a), &(p - a));
    let d2 = cross(&(b - a), &(q - a));
    let d3 = cross(&(q - p), &(a - p));
    let d4 = cross(&(q - p), &(b - p));
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0
}

/// Offset a convex counter-clockwise polygon outwards by `d`.
fn inflate_convex(poly: &[Vec2], d: Real) -> Vec<Vec2> {
    let n = poly.len();
    let normal = |i: usize| {
        let e = poly[(i + 1) % n] - poly[i];
        Vec2::new(e.y, -e.x) / e.norm()
    };
    (0..n)
        .map(|i| {
            let (n1, n2) = (normal((i + n - 1) % n), normal(i));
            poly[i] + (n1 + n2) * (d / (1.0 + n1.dot(&n2)))
        })
        .collect()
}

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
struct BBox {
    min: Vec2,
    max: Vec2,
}

impl BBox {
    fn empty() -> Self {
        BBox { min: Vec2::repeat(Real::INFINITY), max: Vec2::repeat(Real::NEG_INFINITY) }
    }
    fn of_points(ps: &[Vec2]) -> Self {
        let mut bb = BBox::empty();
        for p in ps {
            bb.add(p);
        }
        bb
    }
    fn add(&mut self, p: &Vec2) {
        self.min = self.min.inf(p);
        self.max = self.max.sup(p);
    }
    fn union(&mut self, o: &BBox) {
        self.min = self.min.inf(&o.min);
        self.max = self.max.sup(&o.max);
    }
    fn is_finite(&self) -> bool {
        self.min.iter().chain(self.max.iter()).all(|x| x.is_finite())
    }
    fn meets(&self, o: &BBox) -> bool {
        self.min.x <= o.max.x
            && o.min.x <= self.max.x
            && self.min.y <= o.max.y
            && o.min.y <= self.max.y
    }
    fn translated(&self, v: &Vec2) -> BBox {
        BBox { min: self.min + v, max: self.max + v }
    }
    fn inflated(&self, d: Real) -> BBox {
        BBox { min: self.min - Vec2::repeat(d), max: self.max + Vec2::repeat(d) }
    }
    fn corners(&self) -> [Vec2; 4] {
        [self.min, Vec2::new(self.max.x, self.min.y), self.max, Vec2::new(self.min.x, self.max.y)]
    }
}

fn times(s: Shift, n: i32) -> Shift {
    Shift::new(s.i * n, s.j * n)
}

/// Extended Euclid: `(g, x, y)` with `a x + b y = g = gcd(a, b)` up to sign.
fn ext_gcd(a: i32, b: i32) -> (i32, i32, i32) {
    if b == 0 {
        (a, 1, 0)
    } else {
        let (g, x, y) = ext_gcd(b, a % b);
        (g, y, x - (a / b) * y)
    }
}

/// How a face is filled.
#[derive(Clone, Debug, PartialEq)]
enum FaceFill {
    /// All loops contractible: one closed path per loop (holes by the non-zero rule).
    Loops,
    /// The face whose loops all bound holes: painted as the viewport's background.
    Background,
    /// An annulus winding around the torus.
    Strip(Strip),
    /// Not filled, with the reason.
    Unfilled(&'static str),
}

/// A face between the loop `a` of winding `w` and the loop `b` of winding `-w`; the image of
/// `b` shifted by `m u` bounds the strip with `a` (`u` completes `w` to a lattice basis with
/// `T x U = |L1 x L2|`, `T, U` the translations of `w, u`).
#[derive(Clone, Debug, PartialEq)]
struct Strip {
    a: HalfEdgeId,
    b: HalfEdgeId,
    w: Shift,
    u: Shift,
    m: i32,
    holes: Vec<HalfEdgeId>,
    /// Area of the strip per period (holes included), in `(0, |L1 x L2|]`.
    period_area: Real,
}

/// A vertex image: vertex `v` at `x_v + shift`.
#[inline]
fn place(net: &Network, v: VertexId, s: Shift) -> Vec2 {
    net.positions[v.idx()] + net.lattice.shift(s)
}

/// Push the arcs of the loop from `start`, unwrapped from the image `base` of its first
/// vertex, onto `out`; returns the image shift at which the loop ends.
fn loop_arcs(net: &Network, start: HalfEdgeId, base: Shift, out: &mut Vec<Arc>) -> Shift {
    let mut k = base;
    for h in net.loop_iter(start) {
        let k2 = k + net.shift(h);
        out.push(Arc {
            a: place(net, net.origin(h), k),
            b: place(net, net.target(h), k2),
            alpha: net.alpha(h),
        });
        k = k2;
    }
    k
}

fn arc_of_edge(net: &Network, e: EdgeId, base: Shift) -> Arc {
    let edge = &net.edges[e.idx()];
    Arc {
        a: place(net, edge.tail, base),
        b: place(net, edge.head, base + edge.shift),
        alpha: edge.alpha,
    }
}

/// Signed area of a closed chain of arcs whose consecutive ends are joined by straight
/// segments: shoelace of the ends (relative to the first point) minus the arc segments.
fn chain_area(arcs: &[Arc]) -> Real {
    let Some(o) = arcs.first().map(|a| a.a) else { return 0.0 };
    let mut twice = 0.0;
    let mut segs = 0.0;
    for (k, a) in arcs.iter().enumerate() {
        let next = arcs[(k + 1) % arcs.len()].a;
        twice += cross(&(a.a - o), &(a.b - o)) + cross(&(a.b - o), &(next - o));
        segs += a.chord().norm_squared() * arc::shape(a.alpha).g;
    }
    0.5 * twice - segs
}

/// The arcs of one period of a strip: loop `a` from `(origin(a), base)`, then loop `b` from
/// the image `base + w + m u` of its first vertex (back by `-w`).
fn strip_arcs(net: &Network, s: &Strip, base: Shift, periods: i32, out: &mut Vec<Arc>) {
    let mut k = base;
    for _ in 0..periods {
        k = loop_arcs(net, s.a, k, out);
    }
    let mut k = base + times(s.w, periods) + times(s.u, s.m);
    for _ in 0..periods {
        k = loop_arcs(net, s.b, k, out);
    }
}

fn plan_strip(net: &Network, loops: &[HalfEdgeId]) -> Result<Strip, &'static str> {
    let (mut winding, mut holes) = (Vec::new(), Vec::new());
    for &l in loops {
        let w = net.loop_winding(l);
        if w == Shift::ZERO {
            holes.push(l);
        } else {
            winding.push((l, w));
        }
    }
    let [(a, w), (b, wb)] = winding[..] else {
        return Err("winding loops are not one pair");
    };
    if wb != -w {
        return Err("the two winding loops do not have opposite windings");
    }
    let (g, x, y) = ext_gcd(w.i, w.j);
    if g.abs() != 1 {
        return Err("non-primitive winding");
    }
    // w.i (g x) + w.j (g y) = 1, so u = (-g y, g x) gives w.i u.j - w.j u.i = 1.
    let u = Shift::new(-g * y, g * x);
    let box_area = cross(&net.lattice.l1, &net.lattice.l2);
    let mut strip = Strip { a, b, w, u, m: 0, holes, period_area: 0.0 };
    let mut arcs = Vec::new();
    strip_arcs(net, &strip, Shift::ZERO, 1, &mut arcs);
    // Shifting loop b by U changes the area by T x U = box area: pick the image with
    // area in (0, box].
    let s0 = chain_area(&arcs);
    if !s0.is_finite() || box_area <= 0.0 {
        return Err("non-finite strip area");
    }
    strip.m = (-s0 / box_area).floor() as i32 + 1;
    strip.period_area = s0 + Real::from(strip.m) * box_area;
    Ok(strip)
}

fn plan_faces(net: &Network) -> Vec<FaceFill> {
    let mut plan: Vec<FaceFill> = net
        .faces
        .iter()
        .map(|face| {
            if face.loops.iter().all(|&l| net.loop_winding(l) == Shift::ZERO) {
                FaceFill::Loops
            } else {
                match plan_strip(net, &face.loops) {
                    Ok(s) => FaceFill::Strip(s),
                    Err(why) => FaceFill::Unfilled(why),
                }
            }
        })
        .collect();
    if plan.iter().all(|p| *p == FaceFill::Loops) && !plan.is_empty() {
        // Without a complement face the signed loop areas sum to the box area; with one
        // (all its loops holes) they sum to zero and it is the most negative face.
        let areas: Vec<Real> =
            net.faces.iter().map(|f| f.loops.iter().map(|&l| net.loop_area(l)).sum()).collect();
        let total: Real = areas.iter().sum();
        if total < 0.5 * net.lattice.area() {
            let worst = (0..areas.len()).min_by(|&i, &j| areas[i].total_cmp(&areas[j]));
            if let Some(f) = worst {
                plan[f] = FaceFill::Background;
            }
        }
    }
    plan
}

struct Painter<'a> {
    net: &'a Network,
    opts: &'a FoamStyle,
    frame: Frame,
    region: Vec<Vec2>,
    /// The region grown by the widest half stroke (edges are kept if they meet it).
    grown: Vec<Vec2>,
    view: BBox,
    /// Half the widest stroke in foam units.
    pad: Real,
}

impl<'a> Painter<'a> {
    fn new(net: &'a Network, opts: &'a FoamStyle) -> Self {
        let frame = foam_frame(net, opts);
        let region = opts.viewport.region(&net.lattice);
        let widest = opts.film_width.max(opts.side_width).max(0.0);
        let pad = if widest.is_finite() { widest / frame.scale } else { 0.0 };
        let grown = inflate_convex(&region, pad);
        let view = BBox::of_points(&grown);
        Painter { net, opts, frame, region, grown, view, pad }
    }

    /// Lattice shifts `k` with `bb + k` meeting the viewport's bounding box.
    fn images(&self, bb: &BBox) -> Vec<Shift> {
        let lat = &self.net.lattice;
        let bb = bb.inflated(self.pad);
        if !bb.is_finite() || !self.view.is_finite() {
            return Vec::new();
        }
        let frac = |b: &BBox| {
            let (mut u0, mut u1, mut v0, mut v1) =
                (Real::INFINITY, -Real::INFINITY, Real::INFINITY, -Real::INFINITY);
            for c in b.corners() {
                let (u, v) = lat.to_fractional(&c);
                (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
            }
            (u0, u1, v0, v1)
        };
        let (ou0, ou1, ov0, ov1) = frac(&bb);
        let (vu0, vu1, vv0, vv1) = frac(&self.view);
        let (i0, i1) = ((vu0 - ou1).ceil() as i32, (vu1 - ou0).floor() as i32);
        let (j0, j1) = ((vv0 - ov1).ceil() as i32, (vv1 - ov0).floor() as i32);
        let mut out = Vec::new();
        for i in i0..=i1 {
            for j in j0..=j1 {
                let k = Shift::new(i, j);
                if bb.translated(&lat.shift(k)).meets(&self.view) {
                    out.push(k);
                }
            }
        }
        out
    }

    fn move_to(&self, d: &mut String, p: &Vec2) {
        let (x, y) = self.frame.to_px(p);
        let _ = write!(d, "M{x:.3} {y:.3}");
    }

    fn arc_to(&self, d: &mut String, a: &Arc) {
        let (x, y) = self.frame.to_px(&a.b);
        if a.is_straight() {
            let _ = write!(d, " L{x:.3} {y:.3}");
        } else {
            let r = a.radius() * self.frame.scale;
            let large = u8::from(a.alpha.abs() > FRAC_PI_2);
            // Clockwise in the plane is clockwise on screen too, which is SVG's positive angle
            // direction (its y axis points down).
            let sweep = u8::from(a.alpha > 0.0);
            let _ = write!(d, " A{r:.3} {r:.3} 0 {large} {sweep} {x:.3} {y:.3}");
        }
    }

    /// One closed sub-path through the arcs (consecutive ends joined straight if apart).
    fn closed_path(&self, d: &mut String, arcs: &[Arc]) {
        let Some(first) = arcs.first() else { return };
        if !d.is_empty() {
            d.push(' ');
        }
        self.move_to(d, &first.a);
        for (k, a) in arcs.iter().enumerate() {
            if k > 0 && arcs[k - 1].b != a.a {
                let (x, y) = self.frame.to_px(&a.a);
                let _ = write!(d, " L{x:.3} {y:.3}");
            }
            self.arc_to(d, a);
        }
        d.push_str(" Z");
    }

    /// Append every image of the contractible loop `l` that can reach the viewport.
    fn loop_images(&self, d: &mut String, l: HalfEdgeId) {
        let mut arcs = Vec::new();
        loop_arcs(self.net, l, Shift::ZERO, &mut arcs);
        let mut bb = BBox::empty();
        arcs.iter().for_each(|a| bb.union(&a.bbox()));
        if !arcs.iter().all(Arc::is_finite) {
            return;
        }
        for k in self.images(&bb) {
            arcs.clear();
            loop_arcs(self.net, l, k, &mut arcs);
            self.closed_path(d, &arcs);
        }
    }

    /// Append the long polygons of every image of a strip that crosses the viewport.
    fn strip_images(&self, d: &mut String, s: &Strip) {
        let net = self.net;
        let lat = &net.lattice;
        let t = lat.shift(s.w);
        let tl = t.norm();
        let normal = Vec2::new(-t.y, t.x) / tl;
        let mut period = Vec::new();
        strip_arcs(net, s, Shift::ZERO, 1, &mut period);
        if !period.iter().all(Arc::is_finite) {
            return;
        }
        let origin = place(net, net.origin(s.a), Shift::ZERO);
        let mut bb = BBox::empty();
        period.iter().for_each(|a| bb.union(&a.bbox()));
        let (mut t0, mut t1, mut reach) = (Real::INFINITY, -Real::INFINITY, 0.0 as Real);
        for c in bb.corners() {
            let x = normal.dot(&c);
            (t0, t1) = (t0.min(x), t1.max(x));
            reach = reach.max((c - origin).norm());
        }
        let (mut v0, mut v1) = (Real::INFINITY, -Real::INFINITY);
        for c in &self.grown {
            (v0, v1) = (v0.min(normal.dot(c)), v1.max(normal.dot(c)));
        }
        let centre = (self.view.min + self.view.max) * 0.5;
        let half_diag = 0.5 * (self.view.max - self.view.min).norm();
        // Caps lie beyond K periods on either side of the copy's middle.
        let k_periods = ((half_diag + reach) / tl + 0.5).ceil() as i32 + 1;
        // Strip images are translates by j U; U moves them across by (T x U) / |T|.
        let du = cross(&t, &lat.shift(s.u)) / tl;
        let (j0, j1) = (((v0 - t1) / du).ceil() as i32, ((v1 - t0) / du).floor() as i32);
        let mut arcs = Vec::new();
        for j in j0..=j1 {
            let cj = origin + lat.shift(times(s.u, j));
            let along = ((centre - cj).dot(&t) / (tl * tl)).round() as i32;
            let base = times(s.u, j) + times(s.w, along - k_periods);
            arcs.clear();
            strip_arcs(net, s, base, 2 * k_periods, &mut arcs);
            self.closed_path(d, &arcs);
        }
        for &h in &s.holes {
            self.loop_images(d, h);
        }
    }

    fn paint(&self) -> String {
        let (net, o, fr) = (self.net, self.opts, &self.frame);
        let (w, h) = (fr.width_px(), fr.height_px());
        let mut s = String::new();
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.1}\" height=\"{h:.1}\" \
             viewBox=\"0 0 {w:.3} {h:.3}\">"
        );
        let mut region_d = String::new();
        self.closed_path(
            &mut region_d,
            &(0..self.region.len())
                .map(|i| Arc {
                    a: self.region[i],
                    b: self.region[(i + 1) % self.region.len()],
                    alpha: 0.0,
                })
                .collect::<Vec<_>>(),
        );
        let _ = writeln!(
            s,
            "<defs><clipPath id=\"foam-clip\"><path d=\"{region_d}\"/></clipPath></defs>"
        );
        if o.page != "none" {
            let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"{}\"/>", esc(&o.page));
        }
        let _ = writeln!(s, "<g clip-path=\"url(#foam-clip)\">");
        let plan = plan_faces(net);
        let fill_of = |k: &FaceKind| match k {
            FaceKind::Bubble { .. } => &o.bubble_fill,
            FaceKind::Border => &o.liquid_fill,
        };
        if let Some(f) = plan.iter().position(|p| *p == FaceFill::Background) {
            let fill = esc(fill_of(&net.faces[f].kind));
            let _ = writeln!(
                s,
                "<path class=\"background\" data-face=\"{f}\" fill=\"{fill}\" d=\"{region_d}\"/>"
            );
        }
        let (mut borders, mut bubbles) = (String::new(), String::new());
        for (f, (face, p)) in net.faces.iter().zip(&plan).enumerate() {
            let d = if face.is_bubble() { &mut bubbles } else { &mut borders };
            match p {
                FaceFill::Loops => face.loops.iter().for_each(|&l| self.loop_images(d, l)),
                FaceFill::Strip(strip) => self.strip_images(d, strip),
                FaceFill::Background => {}
                FaceFill::Unfilled(why) => {
                    let _ = writeln!(s, "<!-- face {f} not filled: {why} -->");
                }
            }
        }
        for (class, d, fill) in
            [("borders", &borders, &o.liquid_fill), ("bubbles", &bubbles, &o.bubble_fill)]
        {
            if !d.is_empty() {
                let _ = writeln!(
                    s,
                    "<path class=\"{class}\" fill=\"{}\" stroke=\"none\" d=\"{d}\"/>",
                    esc(fill)
                );
            }
        }
        let (mut films, mut sides) = (String::new(), String::new());
        for e in 0..net.n_edges() {
            let e = EdgeId(e as u32);
            let base = arc_of_edge(net, e, Shift::ZERO);
            if !base.is_finite() {
                continue;
            }
            let d = if net.edge_kind(e) == EdgeKind::Film { &mut films } else { &mut sides };
            for k in self.images(&base.bbox()) {
                let a = arc_of_edge(net, e, k);
                if a.meets_convex(&self.grown) {
                    if !d.is_empty() {
                        d.push(' ');
                    }
                    self.move_to(d, &a.a);
                    self.arc_to(d, &a);
                }
            }
        }
        for (class, d, colour, width) in [
            ("sides", &sides, &o.side_colour, o.side_width),
            ("films", &films, &o.film_colour, o.film_width),
        ] {
            if !d.is_empty() && width > 0.0 {
                let _ = writeln!(
                    s,
                    "<path class=\"{class}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\" \
                     stroke-linecap=\"round\" stroke-linejoin=\"round\" d=\"{d}\"/>",
                    esc(colour)
                );
            }
        }
        if o.show_box {
            // Cell edges as whole lines across the tiling (each drawn once, so the dashes
            // of neighbouring cells do not overlap).
            let (m, n) = match o.viewport {
                Viewport::Cells { m, n } => (m.max(1), n.max(1)),
                Viewport::Window { .. } => (1, 1),
            };
            let (l1, l2) = (net.lattice.l1, net.lattice.l2);
            let (fm, fn_) = (Real::from(m), Real::from(n));
            let mut d = String::new();
            let mut line = |p: Vec2, q: Vec2| {
                if !d.is_empty() {
                    d.push(' ');
                }
                self.move_to(&mut d, &p);
                self.arc_to(&mut d, &Arc { a: p, b: q, alpha: 0.0 });
            };
            for i in 0..=m {
                let p = l1 * Real::from(i);
                line(p, p + l2 * fn_);
            }
            for j in 0..=n {
                let p = l2 * Real::from(j);
                line(p, p + l1 * fm);
            }
            let _ = writeln!(
                s,
                "<path class=\"box\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" \
                 stroke-dasharray=\"6 4\" d=\"{d}\"/>",
                esc(&o.box_colour),
                o.box_width
            );
        }
        s.push_str("</g>\n</svg>\n");
        s
    }
}

/// Escape text for SVG content and attribute values.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Plots
// ---------------------------------------------------------------------------------------------

/// Marker shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    TriangleDown,
    Diamond,
    Cross,
    Plus,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeriesStyle {
    Line,
    Markers(Marker),
    LineMarkers(Marker),
}

/// One data series. An empty `name` keeps it out of the legend; `colour: None` takes the
/// next colour of the palette (matplotlib's "tab10").
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(Real, Real)>,
    pub style: SeriesStyle,
    pub colour: Option<String>,
}

impl Series {
    pub fn line(name: impl Into<String>, points: Vec<(Real, Real)>) -> Self {
        Series { name: name.into(), points, style: SeriesStyle::Line, colour: None }
    }
    pub fn markers(name: impl Into<String>, points: Vec<(Real, Real)>, marker: Marker) -> Self {
        Series { name: name.into(), points, style: SeriesStyle::Markers(marker), colour: None }
    }
    pub fn line_markers(
        name: impl Into<String>,
        points: Vec<(Real, Real)>,
        marker: Marker,
    ) -> Self {
        Series { name: name.into(), points, style: SeriesStyle::LineMarkers(marker), colour: None }
    }
    pub fn with_colour(mut self, colour: impl Into<String>) -> Self {
        self.colour = Some(colour.into());
        self
    }
    fn marker(&self) -> Option<Marker> {
        match self.style {
            SeriesStyle::Line => None,
            SeriesStyle::Markers(m) | SeriesStyle::LineMarkers(m) => Some(m),
        }
    }
    fn has_line(&self) -> bool {
        !matches!(self.style, SeriesStyle::Markers(_))
    }
}

/// Where the legend goes (inside the axes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Legend {
    #[default]
    TopRight,
    TopLeft,
    BottomRight,
    BottomLeft,
    Hidden,
}

/// The matplotlib "tab10" palette.
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// The opening of a plot's SVG, `w` x `h` pixels, on a white page ([`Plot::to_svg`],
/// [`Plot::panels_svg`]; the caller closes it).
fn plot_page(w: Real, h: Real) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" \
         viewBox=\"0 0 {w:.2} {h:.2}\" font-family=\"DejaVu Sans, Arial, Helvetica, sans-serif\">"
    );
    let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>");
    s
}

/// An XY plot, built by chaining (`Plot::new(title).x_label(..).series(..)`), drawn by
/// [`Plot::to_svg`].
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_log: bool,
    pub y_log: bool,
    /// Fixed axis ranges (otherwise from the data, widened to round ticks).
    pub x_range: Option<(Real, Real)>,
    pub y_range: Option<(Real, Real)>,
    pub series: Vec<Series>,
    pub legend: Legend,
    /// Line width in pixels (default 1.6).
    pub line_width: Real,
    /// Marker half-size in pixels (default 4).
    pub marker_size: Real,
    /// Font size of labels in pixels (default 13); ticks are 0.85 and the title 1.15 of it.
    pub font_size: Real,
    /// Light grid lines at the major ticks (default on).
    pub grid: bool,
    pub inset: Option<Box<Inset>>,
}

/// A plot drawn inside another's axes, at `[left, top, width, height]` given as fractions
/// of the host's axes area from its top-left corner.
#[derive(Clone, Debug, PartialEq)]
pub struct Inset {
    pub plot: Plot,
    pub at: [Real; 4],
}

impl Plot {
    pub fn new(title: impl Into<String>) -> Self {
        Plot {
            title: title.into(),
            x_label: String::new(),
            y_label: String::new(),
            x_log: false,
            y_log: false,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            legend: Legend::default(),
            line_width: 1.6,
            marker_size: 4.0,
            font_size: 13.0,
            grid: true,
            inset: None,
        }
    }
    pub fn x_label(mut self, s: impl Into<String>) -> Self {
        self.x_label = s.into();
        self
    }
    pub fn y_label(mut self, s: impl Into<String>) -> Self {
        self.y_label = s.into();
        self
    }
    pub fn x_log(mut self, on: bool) -> Self {
        self.x_log = on;
        self
    }
    pub fn y_log(mut self, on: bool) -> Self {
        self.y_log = on;
        self
    }
    pub fn x_range(mut self, lo: Real, hi: Real) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    pub fn y_range(mut self, lo: Real, hi: Real) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    pub fn legend(mut self, at: Legend) -> Self {
        self.legend = at;
        self
    }
    pub fn line_width(mut self, w: Real) -> Self {
        self.line_width = w;
        self
    }
    pub fn marker_size(mut self, s: Real) -> Self {
        self.marker_size = s;
        self
    }
    pub fn grid(mut self, on: bool) -> Self {
        self.grid = on;
        self
    }
    /// Draw `plot` inside this plot's axes at `[left, top, width, height]` (fractions of
    /// the axes area from its top-left corner).
    pub fn inset(mut self, plot: Plot, at: [Real; 4]) -> Self {
        self.inset = Some(Box::new(Inset { plot, at }));
        self
    }

    /// The plot as a standalone SVG document of `width x height` pixels.
    pub fn to_svg(&self, width: Real, height: Real) -> String {
        let w = if width.is_finite() && width > 0.0 { width } else { 640.0 };
        let h = if height.is_finite() && height > 0.0 { height } else { 480.0 };
        let mut s = plot_page(w, h);
        self.render(&mut s, [0.0, 0.0, w, h], self.font_size, "p");
        s.push_str("</svg>\n");
        s
    }

    /// Plots as panels of one picture, `columns` to a row, each `width` x `height` pixels,
    /// under a figure title (none if empty). Each panel is drawn as [`Plot::to_svg`] would
    /// draw it alone; their ids are `p0`, `p1`, ... so that their clip paths stay apart.
    pub fn panels_svg(
        plots: &[Plot],
        columns: usize,
        width: Real,
        height: Real,
        title: &str,
    ) -> String {
        let cols = columns.clamp(1, plots.len().max(1));
        let rows = plots.len().div_ceil(cols).max(1);
        let w = if width.is_finite() && width > 0.0 { width } else { 420.0 };
        let h = if height.is_finite() && height > 0.0 { height } else { 300.0 };
        let font = plots.first().map_or(13.0, |p| p.font_size);
        let head = if title.is_empty() { 0.0 } else { 2.2 * font };
        let (tw, th) = (w * cols as Real, head + h * rows as Real);
        let mut s = plot_page(tw, th);
        if !title.is_empty() {
            let _ = writeln!(
                s,
                "<text x=\"{:.2}\" y=\"{:.2}\" font-size=\"{:.1}\" text-anchor=\"middle\" font-weight=\"bold\">{}</text>",
                0.5 * tw,
                1.4 * font,
                1.15 * font,
                esc(title)
            );
        }
        for (k, plot) in plots.iter().enumerate() {
            let (c, r) = ((k % cols) as Real, (k / cols) as Real);
            plot.render(&mut s, [c * w, head + r * h, w, h], plot.font_size, &format!("p{k}"));
        }
        s.push_str("</svg>\n");
        s
    }

    fn valid(&self, p: &(Real, Real)) -> bool {
        p.0.is_finite()
            && p.1.is_finite()
            && (!self.x_log || p.0 > 0.0)
            && (!self.y_log || p.1 > 0.0)
    }

    /// Draw into the pixel rectangle `[x0, y0, w, h]` with base font size `font`; `id`
    /// prefixes the element ids (insets get their own).
    fn render(&self, s: &mut String, [x0, y0, w, h]: [Real; 4], font: Real, id: &str) {
        let font = if font.is_finite() && font > 0.0 { font } else { 13.0 };
        let tick_font = 0.85 * font;
        let (mut xmin, mut xmax, mut ymin, mut ymax) =
            (Real::INFINITY, Real::NEG_INFINITY, Real::INFINITY, Real::NEG_INFINITY);
        for p in self.series.iter().flat_map(|s| s.points.iter()).filter(|p| self.valid(p)) {
            (xmin, xmax, ymin, ymax) = (xmin.min(p.0), xmax.max(p.0), ymin.min(p.1), ymax.max(p.1));
        }
        let xt = axis_ticks(xmin, xmax, self.x_log, self.x_range);
        let yt = axis_ticks(ymin, ymax, self.y_log, self.y_range);
        let ylabels: Vec<TickLabel> = yt.major.iter().map(|&v| yt.label(v)).collect();
        let ylab_w = ylabels.iter().map(|l| l.width(tick_font)).fold(0.0, Real::max);
        let tick = 5.0;
        let top = if self.title.is_empty() { 0.8 * font } else { 2.0 * font };
        let bottom =
            tick + 1.5 * tick_font + if self.x_label.is_empty() { 0.4 * font } else { 1.7 * font };
        let left =
            tick + 4.0 + ylab_w + if self.y_label.is_empty() { 0.4 * font } else { 1.8 * font };
        let right = 1.2 * font;
        let (ax, ay) = (x0 + left, y0 + top);
        let (aw, ah) = ((w - left - right).max(10.0), (h - top - bottom).max(10.0));
        let xm = AxisMap::new(&xt, ax, ax + aw);
        let ym = AxisMap::new(&yt, ay + ah, ay);
        let _ = writeln!(s, "<g class=\"plot\" id=\"{id}\">");
        let _ = writeln!(
            s,
            "<defs><clipPath id=\"{id}-clip\"><rect x=\"{ax:.2}\" y=\"{ay:.2}\" width=\"{aw:.2}\" \
             height=\"{ah:.2}\"/></clipPath></defs>"
        );
        // Grid and ticks.
        let mut grid = String::new();
        let mut ticks = String::new();
        for (ticks_of, map, is_x) in [(&xt, &xm, true), (&yt, &ym, false)] {
            let axis = if is_x { "x" } else { "y" };
            for (minor, values) in [(false, &ticks_of.major), (true, &ticks_of.minor)] {
                for &v in values {
                    let p = map.px(v);
                    let len = if minor { 0.6 * tick } else { tick };
                    let (x1, y1, x2, y2) =
                        if is_x { (p, ay + ah, p, ay + ah + len) } else { (ax - len, p, ax, p) };
                    let class = if minor { format!("{axis}minor") } else { format!("{axis}tick") };
                    let _ = write!(
                        ticks,
                        "<g class=\"{class}\" data-value=\"{v:e}\"><line x1=\"{x1:.2}\" y1=\"{y1:.2}\" \
                         x2=\"{x2:.2}\" y2=\"{y2:.2}\" stroke=\"#000\" stroke-width=\"1\"/>"
                    );
                    if !minor {
                        let label = ticks_of.label(v).svg(tick_font);
                        if is_x {
                            let _ = write!(
                                ticks,
                                "<text x=\"{p:.2}\" y=\"{:.2}\" font-size=\"{tick_font:.1}\" \
                                 text-anchor=\"middle\">{label}</text>",
                                ay + ah + tick + 1.05 * tick_font
                            );
                        } else {
                            let _ = write!(
                                ticks,
                                "<text x=\"{:.2}\" y=\"{:.2}\" font-size=\"{tick_font:.1}\" \
                                 text-anchor=\"end\">{label}</text>",
                                ax - tick - 3.0,
                                p + 0.35 * tick_font
                            );
                        }
                        if self.grid {
                            let (g1, g2) = if is_x {
                                ((p, ay), (p, ay + ah))
                            } else {
                                ((ax, p), (ax + aw, p))
                            };
                            let _ = write!(
                                grid,
                                "<line x1=\"{:.2}\" y1=\"{:.2}\" x2=\"{:.2}\" y2=\"{:.2}\"/>",
                                g1.0, g1.1, g2.0, g2.1
                            );
                        }
                    }
                    ticks.push_str("</g>\n");
                }
            }
        }
        if !grid.is_empty() {
            let _ =
                writeln!(s, "<g class=\"grid\" stroke=\"#e6e6e6\" stroke-width=\"1\">{grid}</g>");
        }
        // Series.
        for (i, ser) in self.series.iter().enumerate() {
            let colour = esc(ser.colour.as_deref().unwrap_or(PALETTE[i % PALETTE.len()]));
            let _ = writeln!(s, "<g class=\"series\" data-name=\"{}\">", esc(&ser.name));
            if ser.has_line() {
                let mut d = String::new();
                let mut pen_down = false;
                for p in &ser.points {
                    if !self.valid(p) {
                        pen_down = false;
                        continue;
                    }
                    let (x, y) = (clamp_px(xm.px(p.0)), clamp_px(ym.px(p.1)));
                    let _ = write!(d, "{}{x:.2} {y:.2} ", if pen_down { "L" } else { "M" });
                    pen_down = true;
                }
                if !d.is_empty() {
                    let _ = writeln!(
                        s,
                        "<path class=\"line\" clip-path=\"url(#{id}-clip)\" fill=\"none\" stroke=\"{colour}\" \
                         stroke-width=\"{:.2}\" stroke-linejoin=\"round\" stroke-linecap=\"round\" d=\"{}\"/>",
                        self.line_width,
                        d.trim_end()
                    );
                }
            }
            if let Some(m) = ser.marker() {
                for p in ser.points.iter().filter(|p| self.valid(p)) {
                    let (x, y) = (xm.px(p.0), ym.px(p.1));
                    let inside =
                        |v: Real, a: Real, b: Real| v >= a.min(b) - 0.5 && v <= a.max(b) + 0.5;
                    if inside(x, ax, ax + aw) && inside(y, ay, ay + ah) {
                        marker_svg(s, "marker", m, x, y, self.marker_size, &colour);
                    }
                }
            }
            s.push_str("</g>\n");
        }
        // Frame, ticks, labels, title.
        let _ = writeln!(
            s,
            "<rect class=\"frame\" x=\"{ax:.2}\" y=\"{ay:.2}\" width=\"{aw:.2}\" height=\"{ah:.2}\" \
             fill=\"none\" stroke=\"#000\" stroke-width=\"1\"/>"
        );
        s.push_str(&ticks);
        if !self.x_label.is_empty() {
            let _ = writeln!(
                s,
                "<text class=\"xlabel\" x=\"{:.2}\" y=\"{:.2}\" font-size=\"{font:.1}\" \
                 text-anchor=\"middle\">{}</text>",
                ax + 0.5 * aw,
                y0 + h - 0.45 * font,
                esc(&self.x_label)
            );
        }
        if !self.y_label.is_empty() {
            let (lx, ly) = (x0 + 1.1 * font, ay + 0.5 * ah);
            let _ = writeln!(
                s,
                "<text class=\"ylabel\" x=\"{lx:.2}\" y=\"{ly:.2}\" font-size=\"{font:.1}\" \
                 text-anchor=\"middle\" transform=\"rotate(-90 {lx:.2} {ly:.2})\">{}</text>",
                esc(&self.y_label)
            );
        }
        if !self.title.is_empty() {
            let _ = writeln!(
                s,
                "<text class=\"title\" x=\"{:.2}\" y=\"{:.2}\" font-size=\"{:.1}\" font-weight=\"bold\" \
                 text-anchor=\"middle\">{}</text>",
                ax + 0.5 * aw,
                y0 + 1.35 * font,
                1.15 * font,
                esc(&self.title)
            );
        }
        self.legend_svg(s, ax, ay, aw, ah, tick_font);
        if let Some(inset) = &self.inset {
            let [l, t, iw, ih] = inset.at;
            if [l, t, iw, ih].iter().all(|v| v.is_finite()) && iw > 0.0 && ih > 0.0 {
                let (ix, iy, iw, ih) = (ax + l * aw, ay + t * ah, iw * aw, ih * ah);
                let _ = writeln!(
                    s,
                    "<rect class=\"inset\" x=\"{ix:.2}\" y=\"{iy:.2}\" width=\"{iw:.2}\" height=\"{ih:.2}\" \
                     fill=\"#ffffff\" stroke=\"none\"/>"
                );
                inset.plot.render(s, [ix, iy, iw, ih], 0.8 * font, &format!("{id}i"));
            }
        }
        s.push_str("</g>\n");
    }

    fn legend_svg(&self, s: &mut String, ax: Real, ay: Real, aw: Real, ah: Real, font: Real) {
        let named: Vec<(usize, &Series)> =
            self.series.iter().enumerate().filter(|(_, s)| !s.name.is_empty()).collect();
        if named.is_empty() || self.legend == Legend::Hidden {
            return;
        }
        let row = 1.35 * font;
        let sample = 26.0;
        let text_w = named.iter().map(|(_, s)| text_width(&s.name, font)).fold(0.0, Real::max);
        let (lw, lh) = (sample + 18.0 + text_w, row * named.len() as Real + 0.6 * font);
        let pad = 8.0;
        let lx = match self.legend {
            Legend::TopLeft | Legend::BottomLeft => ax + pad,
            _ => ax + aw - pad - lw,
        };
        let ly = match self.legend {
            Legend::BottomLeft | Legend::BottomRight => ay + ah - pad - lh,
            _ => ay + pad,
        };
        let _ = writeln!(
            s,
            "<g class=\"legend\"><rect x=\"{lx:.2}\" y=\"{ly:.2}\" width=\"{lw:.2}\" height=\"{lh:.2}\" \
             fill=\"#ffffff\" fill-opacity=\"0.85\" stroke=\"#bbbbbb\" stroke-width=\"0.8\"/>"
        );
        for (row_k, (i, ser)) in named.iter().enumerate() {
            let colour = esc(ser.colour.as_deref().unwrap_or(PALETTE[i % PALETTE.len()]));
            let cy = ly + 0.3 * font + row * (row_k as Real + 0.5);
            let (sx0, sx1) = (lx + 6.0, lx + 6.0 + sample);
            if ser.has_line() {
                let _ = write!(
                    s,
                    "<line x1=\"{sx0:.2}\" y1=\"{cy:.2}\" x2=\"{sx1:.2}\" y2=\"{cy:.2}\" stroke=\"{colour}\" \
                     stroke-width=\"{:.2}\"/>",
                    self.line_width
                );
            }
            if let Some(m) = ser.marker() {
                marker_svg(s, "legend-marker", m, 0.5 * (sx0 + sx1), cy, self.marker_size, &colour);
            }
            let _ = writeln!(
                s,
                "<text x=\"{:.2}\" y=\"{:.2}\" font-size=\"{font:.1}\">{}</text>",
                sx1 + 6.0,
                cy + 0.35 * font,
                esc(&ser.name)
            );
        }
        s.push_str("</g>\n");
    }
}

/// Keep far-off points (outside a fixed range) at sane pixel coordinates.
fn clamp_px(v: Real) -> Real {
    v.clamp(-1e6, 1e6)
}

fn text_width(s: &str, font: Real) -> Real {
    0.6 * font * s.chars().count() as Real
}

/// One marker of half-size `r` at `(x, y)`; `class` tags it (`marker` or `legend-marker`).
fn marker_svg(s: &mut String, class: &str, m: Marker, x: Real, y: Real, r: Real, colour: &str) {
    let fill = format!("fill=\"{colour}\" stroke=\"{colour}\" stroke-width=\"0.8\"");
    let _ = match m {
        Marker::Circle => writeln!(s, "<circle class=\"{class}\" cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"{r:.2}\" {fill}/>"),
        Marker::Square => {
            let a = 0.85 * r;
            writeln!(
                s,
                "<rect class=\"{class}\" x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" {fill}/>",
                x - a,
                y - a,
                2.0 * a,
                2.0 * a
            )
        }
        Marker::Triangle | Marker::TriangleDown => {
            let sg = if m == Marker::Triangle { 1.0 } else { -1.0 };
            writeln!(
                s,
                "<path class=\"{class}\" d=\"M{:.2} {:.2} L{:.2} {:.2} L{:.2} {:.2} Z\" {fill}/>",
                x,
                y - sg * 1.15 * r,
                x + r,
                y + sg * 0.75 * r,
                x - r,
                y + sg * 0.75 * r
            )
        }
        Marker::Diamond => writeln!(
            s,
            "<path class=\"{class}\" d=\"M{x:.2} {:.2} L{:.2} {y:.2} L{x:.2} {:.2} L{:.2} {y:.2} Z\" {fill}/>",
            y - 1.2 * r,
            x + r,
            y + 1.2 * r,
            x - r
        ),
        Marker::Cross | Marker::Plus => {
            let a = if m == Marker::Cross { 0.85 * r } else { 1.1 * r };
            let d = if m == Marker::Cross {
                format!("M{:.2} {:.2} L{:.2} {:.2} M{:.2} {:.2} L{:.2} {:.2}", x - a, y - a, x + a, y + a, x - a, y + a, x + a, y - a)
            } else {
                format!("M{:.2} {y:.2} L{:.2} {y:.2} M{x:.2} {:.2} L{x:.2} {:.2}", x - a, x + a, y - a, y + a)
            };
            writeln!(s, "<path class=\"{class}\" d=\"{d}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.6\"/>")
        }
    };
}

/// Axis range and tick positions, in data units.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    pub lo: Real,
    pub hi: Real,
    pub log: bool,
    /// Labelled ticks: multiples of `step` (linear) or decades (log).
    pub major: Vec<Real>,
    /// Unlabelled ticks between them.
    pub minor: Vec<Real>,
    /// Spacing of the major ticks (linear), or decades between them (log).
    pub step: Real,
}

/// The ticks of an axis showing data in `[data_min, data_max]` (non-finite bounds, e.g.
/// from no data, give a default range), or the fixed range `fixed`. Linear axes step by
/// `{1, 2, 5} x 10^k` with about 5 intervals and widen an automatic range to whole steps;
/// log axes widen it to whole decades and tick every decade (every `k`-th beyond 8).
pub fn axis_ticks(data_min: Real, data_max: Real, log: bool, fixed: Option<(Real, Real)>) -> Ticks {
    let fixed =
        fixed.filter(|&(a, b)| a.is_finite() && b.is_finite() && b > a && (!log || a > 0.0));
    if log {
        return log_ticks(data_min, data_max, fixed);
    }
    let (mut lo, mut hi) = match fixed {
        Some(r) => r,
        None if data_min.is_finite() && data_max.is_finite() => (data_min, data_max),
        None => (0.0, 1.0),
    };
    if hi <= lo {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo, hi) = (lo - d, hi + d);
    }
    let step = nice_step((hi - lo) / 5.0);
    // Relative slack so that data on a tick is not widened a whole step by round-off.
    let eps = 1e-9;
    if fixed.is_none() {
        lo = (lo / step + eps).floor() * step;
        hi = (hi / step - eps).ceil() * step;
    }
    let (k0, k1) = ((lo / step - eps).ceil() as i64, (hi / step + eps).floor() as i64);
    let major: Vec<Real> = (k0..=k1).map(|k| clean(k as Real * step, step)).collect();
    let mantissa = step / 10f64.powf(step.log10().floor());
    let sub = if (mantissa - 2.0).abs() < 0.5 { 4 } else { 5 };
    let ms = step / Real::from(sub);
    let (m0, m1) = ((lo / ms - eps).ceil() as i64, (hi / ms + eps).floor() as i64);
    let minor = (m0..=m1).filter(|k| k % i64::from(sub) != 0).map(|k| k as Real * ms).collect();
    Ticks { lo, hi, log: false, major, minor, step }
}

/// Snap values within round-off of zero to zero (no "-0" or "1e-17" labels).
fn clean(v: Real, step: Real) -> Real {
    if v.abs() < 1e-9 * step {
        0.0
    } else {
        v
    }
}

/// The `{1, 2, 5} x 10^k` value nearest above `raw` (1 for a non-positive or non-finite
/// `raw`).
fn nice_step(raw: Real) -> Real {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let e = raw.log10().floor();
    let f = raw / 10f64.powf(e);
    let m = if f <= 1.0 + 1e-9 {
        1.0
    } else if f <= 2.0 + 1e-9 {
        2.0
    } else if f <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    decade_value(m, e as i32)
}

/// `m x 10^e` as the nearest double (parsed, so that `1e-3` is exactly the literal).
fn decade_value(m: Real, e: i32) -> Real {
    format!("{m}e{e}").parse().unwrap_or(m * 10f64.powi(e))
}

fn log_ticks(data_min: Real, data_max: Real, fixed: Option<(Real, Real)>) -> Ticks {
    let eps = 1e-9;
    let (lo, hi, d0, d1) = match fixed {
        Some((a, b)) => (a, b, (a.log10() - eps).ceil() as i32, (b.log10() + eps).floor() as i32),
        None => {
            let ok = data_min.is_finite() && data_max.is_finite() && data_min > 0.0;
            let (mut d0, mut d1) = if ok {
                ((data_min.log10() + eps).floor() as i32, (data_max.log10() - eps).ceil() as i32)
            } else {
                (0, 1)
            };
            if d1 <= d0 {
                (d0, d1) = (d0 - 1, d1 + 1);
            }
            (decade_value(1.0, d0), decade_value(1.0, d1), d0, d1)
        }
    };
    let every = ((d1 - d0) / 8 + 1).max(1);
    let mut major: Vec<Real> =
        (d0..=d1).filter(|d| (d - d0) % every == 0).map(|d| decade_value(1.0, d)).collect();
    let mut minor = Vec::new();
    for d in (d0 - 1)..=d1 {
        if every == 1 {
            for m in 2..=9 {
                let v = decade_value(Real::from(m), d);
                if v >= lo * (1.0 - eps) && v <= hi * (1.0 + eps) {
                    minor.push(v);
                }
            }
        } else if (d - d0) % every != 0 && d >= d0 {
            minor.push(decade_value(1.0, d));
        }
    }
    if major.is_empty() {
        // A fixed range inside one decade: label the in-between ticks instead.
        major = std::mem::take(&mut minor);
    }
    Ticks { lo, hi, log: true, major, minor, step: Real::from(every) }
}

/// A tick label: plain text or `10^e`.
enum TickLabel {
    Plain(String),
    Power(i32),
}

impl TickLabel {
    fn width(&self, font: Real) -> Real {
        match self {
            TickLabel::Plain(t) => text_width(t, font),
            TickLabel::Power(e) => text_width("10", font) + 0.75 * text_width(&e.to_string(), font),
        }
    }
    fn svg(&self, font: Real) -> String {
        let minus = |s: String| s.replace('-', "\u{2212}");
        match self {
            TickLabel::Plain(t) => minus(esc(t)),
            TickLabel::Power(e) => format!(
                "10<tspan dy=\"{:.1}\" font-size=\"{:.1}\">{}</tspan>",
                -0.45 * font,
                0.75 * font,
                minus(e.to_string())
            ),
        }
    }
}

impl Ticks {
    fn label(&self, v: Real) -> TickLabel {
        if self.log {
            let e = v.log10().round() as i32;
            if (v / decade_value(1.0, e) - 1.0).abs() < 1e-9 {
                return TickLabel::Power(e);
            }
            return TickLabel::Plain(format!("{v}"));
        }
        let step = self.step;
        let big = self.major.iter().fold(0.0 as Real, |a, &b| a.max(b.abs()));
        if big >= 1e5 || step < 1e-4 {
            // Scientific: as many mantissa digits as the step needs.
            let digits = if big > 0.0 {
                (big.log10().floor() - step.log10().floor()).max(0.0) as usize
            } else {
                0
            };
            let t = format!("{:.*e}", digits, v);
            let (mant, exp) = t.split_once('e').unwrap_or((&t, "0"));
            let mant = if mant.contains('.') {
                mant.trim_end_matches('0').trim_end_matches('.')
            } else {
                mant
            };
            return TickLabel::Plain(if v == 0.0 { "0".into() } else { format!("{mant}e{exp}") });
        }
        let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
        TickLabel::Plain(format!("{:.*}", decimals, v))
    }
}

/// Data to pixels along one axis.
struct AxisMap {
    t0: Real,
    t1: Real,
    p0: Real,
    p1: Real,
    log: bool,
}

impl AxisMap {
    fn new(t: &Ticks, p0: Real, p1: Real) -> Self {
        let f = |v: Real| if t.log { v.log10() } else { v };
        AxisMap { t0: f(t.lo), t1: f(t.hi), p0, p1, log: t.log }
    }
    fn px(&self, v: Real) -> Real {
        let t = if self.log { v.log10() } else { v };
        self.p0 + (t - self.t0) / (self.t1 - self.t0) * (self.p1 - self.p0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::graph::{GraphEdge, PeriodicGraph};
    use crate::network::{hex, Face};

    /// Pixel coordinates are printed with 3 decimals: half a unit of the last place, plus
    /// round-off of the map.
    const PX_TOL: Real = 6e-4;
    /// Arc radii are printed with 3 decimals too; the midpoint recovered from the printed
    /// endpoint parameterisation inherits errors of a few print units.
    const MID_TOL_PX: Real = 1e-2;
    /// Area of a strip per period against its closed form: sums of a few products.
    const AREA_TOL: Real = 1e-12;

    /// A tiny XML well-formedness checker: balanced, properly nested tags, quoted
    /// attributes, known entities, one root element, no text outside it.
    fn check_xml(s: &str) -> Result<usize, String> {
        let mut stack: Vec<&str> = Vec::new();
        let (mut roots, mut elements) = (0, 0);
        let mut i = 0;
        let b = s.as_bytes();
        let check_text = |t: &str| -> Result<(), String> {
            let mut rest = t;
            while let Some(k) = rest.find('&') {
                let tail = &rest[k..];
                let end = tail.find(';').ok_or_else(|| format!("bare & in {t:?}"))?;
                let ent = &tail[1..end];
                let ok = matches!(ent, "amp" | "lt" | "gt" | "quot" | "apos")
                    || (ent.starts_with('#')
                        && ent[1..].chars().all(|c| c.is_ascii_alphanumeric()));
                if !ok {
                    return Err(format!("unknown entity &{ent};"));
                }
                rest = &tail[end..];
            }
            if t.contains('<') {
                return Err(format!("raw < in {t:?}"));
            }
            Ok(())
        };
        while i < b.len() {
            if b[i] != b'<' {
                let j = s[i..].find('<').map_or(b.len(), |k| i + k);
                let text = &s[i..j];
                check_text(text)?;
                if stack.is_empty() && !text.trim().is_empty() {
                    return Err(format!("text outside the root: {text:?}"));
                }
                i = j;
                continue;
            }
            let rest = &s[i..];
            if rest.starts_with("<?") {
                i += rest.find("?>").ok_or("unclosed <?")? + 2;
                continue;
            }
            if rest.starts_with("<!--") {
                i += rest.find("-->").ok_or("unclosed comment")? + 3;
                continue;
            }
            // Find the closing '>' outside quotes.
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, b'"') | (None, b'\'') => quote = Some(b[j]),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    (None, b'<') => return Err(format!("< inside a tag at {i}")),
                    _ => {}
                }
                j += 1;
            }
            if j >= b.len() {
                return Err(format!("unclosed tag at {i}"));
            }
            let inner = &s[i + 1..j];
            i = j + 1;
            if let Some(name) = inner.strip_prefix('/') {
                let name = name.trim();
                match stack.pop() {
                    Some(open) if open == name => continue,
                    other => return Err(format!("</{name}> closes {other:?}")),
                }
            }
            let self_closing = inner.ends_with('/');
            let inner = inner.trim_end_matches('/');
            let name_end = inner.find(|c: char| c.is_whitespace()).unwrap_or(inner.len());
            let name = &inner[..name_end];
            if name.is_empty()
                || !name.chars().all(|c| c.is_ascii_alphanumeric() || ":_-".contains(c))
            {
                return Err(format!("bad tag name {name:?}"));
            }
            // Attributes: name="value" pairs.
            let mut attrs = inner[name_end..].trim();
            while !attrs.is_empty() {
                let eq = attrs
                    .find('=')
                    .ok_or_else(|| format!("attribute without value in <{name}>"))?;
                let an = attrs[..eq].trim();
                if an.is_empty()
                    || !an.chars().all(|c| c.is_ascii_alphanumeric() || ":_-".contains(c))
                {
                    return Err(format!("bad attribute name {an:?} in <{name}>"));
                }
                let after = attrs[eq + 1..].trim_start();
                let q = after.chars().next().ok_or("missing value")?;
                if q != '"' && q != '\'' {
                    return Err(format!("unquoted attribute {an} in <{name}>"));
                }
                let close = after[1..].find(q).ok_or("unterminated attribute")?;
                check_text(&after[1..1 + close])?;
                attrs = after[close + 2..].trim_start();
            }
            elements += 1;
            if stack.is_empty() {
                roots += 1;
            }
            if !self_closing {
                stack.push(name);
            }
        }
        if !stack.is_empty() {
            return Err(format!("unclosed elements {stack:?}"));
        }
        if roots != 1 {
            return Err(format!("{roots} root elements"));
        }
        Ok(elements)
    }

    /// The `d` attribute of the element with `class="{class}"`, if any.
    fn path_d<'s>(svg: &'s str, class: &str) -> Option<&'s str> {
        let at = svg.find(&format!("class=\"{class}\""))?;
        let tag_end = at + svg[at..].find('>')?;
        let d0 = at + svg[at..tag_end].find(" d=\"")? + 4;
        let d1 = d0 + svg[d0..].find('"')?;
        Some(&svg[d0..d1])
    }

    /// Path commands with their numbers.
    fn commands(d: &str) -> Vec<(char, Vec<Real>)> {
        let mut out: Vec<(char, Vec<Real>)> = Vec::new();
        for tok in d.split_whitespace() {
            let mut t = tok;
            if let Some(c) = t.chars().next().filter(|c| c.is_ascii_alphabetic()) {
                out.push((c, Vec::new()));
                t = &t[1..];
            }
            if !t.is_empty() {
                out.last_mut()
                    .expect("number before any command")
                    .1
                    .push(t.parse().expect("number"));
            }
        }
        out
    }

    /// Sub-paths of a stroke path: `M` followed by exactly one `A` or `L`.
    fn strokes(d: &str) -> Vec<((Real, Real), char, Vec<Real>)> {
        let c = commands(d);
        assert_eq!(c.len() % 2, 0, "stroke path is M + segment pairs");
        c.chunks(2)
            .map(|p| {
                assert_eq!(p[0].0, 'M');
                assert!(p[1].0 == 'A' || p[1].0 == 'L', "segment {:?}", p[1].0);
                ((p[0].1[0], p[0].1[1]), p[1].0, p[1].1.clone())
            })
            .collect()
    }

    fn end_of(cmd: char, nums: &[Real]) -> (Real, Real) {
        if cmd == 'A' {
            (nums[5], nums[6])
        } else {
            (nums[0], nums[1])
        }
    }

    /// Point at arc length `s` along the arc leaving `a` with tangent angle
    /// `arg(c) + alpha` and curvature `2 sin(alpha) / |c|` turning clockwise for
    /// `alpha > 0`: an independent parameterisation of the arc.
    fn arc_point(a: &Vec2, c: &Vec2, alpha: Real, t: Real) -> Vec2 {
        let l = c.norm();
        if alpha.abs() < 1e-12 {
            return a + c * t;
        }
        let kappa = 2.0 * alpha.sin() / l;
        let len = l * alpha / alpha.sin();
        let s = t * len;
        let th0 = c.y.atan2(c.x) + alpha;
        let th = th0 - kappa * s;
        a + Vec2::new(th0.sin() - th.sin(), th.cos() - th0.cos()) / kappa
    }

    /// The arc midpoint (foam coordinates) recovered from an SVG `A` command by the
    /// endpoint-to-centre conversion of the SVG specification (implementation notes
    /// B.2.4), for `rx = ry`, no rotation.
    fn svg_arc_midpoint(fr: &Frame, p1: (Real, Real), a: &[Real]) -> Vec2 {
        let (r, fa, fs, x2, y2) = (a[0], a[3] != 0.0, a[4] != 0.0, a[5], a[6]);
        let (x1, y1) = p1;
        let (xp, yp) = ((x1 - x2) / 2.0, (y1 - y2) / 2.0);
        let r = r.max((xp * xp + yp * yp).sqrt());
        let k = ((r * r - xp * xp - yp * yp).max(0.0) / (xp * xp + yp * yp)).sqrt();
        let sign = if fa != fs { 1.0 } else { -1.0 };
        let (cxp, cyp) = (sign * k * yp, -sign * k * xp);
        let (cx, cy) = (cxp + (x1 + x2) / 2.0, cyp + (y1 + y2) / 2.0);
        let th1 = ((y1 - cy) / r).atan2((x1 - cx) / r);
        let th2 = ((y2 - cy) / r).atan2((x2 - cx) / r);
        let mut dth = th2 - th1;
        if fs && dth < 0.0 {
            dth += TAU;
        } else if !fs && dth > 0.0 {
            dth -= TAU;
        }
        let mid = th1 + 0.5 * dth;
        fr.from_px(cx + r * mid.cos(), cy + r * mid.sin())
    }

    fn hex22() -> Network {
        hex::wet_network(1.0, 2, 2, 0.05, 0.4).expect("decorated hexagonal foam")
    }

    fn close(p: (Real, Real), q: (Real, Real)) -> bool {
        (p.0 - q.0).abs() < PX_TOL && (p.1 - q.1).abs() < PX_TOL
    }

    /// Match every drawn stroke to one edge image `(e, k)`; check endpoints, flags and the
    /// bulge, and return the set of matched images.
    fn match_strokes(net: &Network, opts: &FoamStyle, svg: &str) -> Vec<(usize, Shift)> {
        let fr = foam_frame(net, opts);
        let mut seen = Vec::new();
        for (class, kind) in [("films", EdgeKind::Film), ("sides", EdgeKind::Side)] {
            let Some(d) = path_d(svg, class) else { continue };
            for (p0, cmd, nums) in strokes(d) {
                let p1 = end_of(cmd, &nums);
                let mut hit = None;
                'search: for e in 0..net.n_edges() {
                    let edge = &net.edges[e];
                    for i in -4..=4 {
                        for j in -4..=4 {
                            let k = Shift::new(i, j);
                            let a = place(net, edge.tail, k);
                            let b = place(net, edge.head, k + edge.shift);
                            if close(p0, fr.to_px(&a)) && close(p1, fr.to_px(&b)) {
                                hit = Some((e, k, a, b));
                                break 'search;
                            }
                        }
                    }
                }
                let (e, k, a, b) = hit
                    .unwrap_or_else(|| panic!("{class} stroke {p0:?} -> {p1:?} is no edge image"));
                assert_eq!(net.edge_kind(EdgeId(e as u32)), kind, "edge {e} in the {class} path");
                let alpha = net.edges[e].alpha;
                if alpha.abs() < STRAIGHT_ALPHA {
                    assert_eq!(cmd, 'L', "straight edge {e} drawn as a line");
                } else {
                    assert_eq!(cmd, 'A', "curved edge {e} drawn as an arc");
                    let chord = (b - a).norm();
                    let r_px = chord / (2.0 * alpha.sin().abs()) * fr.scale;
                    assert!(
                        (nums[0] - r_px).abs() < PX_TOL && nums[1] == nums[0],
                        "radius of edge {e}"
                    );
                    assert_eq!(
                        nums[3] != 0.0,
                        alpha.abs() > FRAC_PI_2,
                        "large-arc flag of edge {e}"
                    );
                    assert_eq!(nums[4] != 0.0, alpha > 0.0, "sweep flag of edge {e}");
                    // The arc the SVG viewer draws passes through the true arc's midpoint.
                    let mid = svg_arc_midpoint(&fr, p0, &nums);
                    let want = arc_point(&a, &(b - a), alpha, 0.5);
                    assert!(
                        (mid - want).norm() * fr.scale < MID_TOL_PX,
                        "edge {e} (alpha {alpha}): drawn midpoint {mid:?}, arc midpoint {want:?}"
                    );
                }
                assert!(!seen.contains(&(e, k)), "edge {e} image {k:?} drawn twice");
                seen.push((e, k));
            }
        }
        seen
    }

    /// Edge images with a point strictly inside `region` (sampled along the arc).
    fn visible_images(net: &Network, region: &[Vec2]) -> Vec<(usize, Shift)> {
        let strictly_inside = |p: &Vec2| {
            (0..region.len()).all(|i| {
                cross(&(region[(i + 1) % region.len()] - region[i]), &(p - region[i])) > 0.0
            })
        };
        let mut out = Vec::new();
        for (e, edge) in net.edges.iter().enumerate() {
            for i in -4..=4 {
                for j in -4..=4 {
                    let k = Shift::new(i, j);
                    let a = place(net, edge.tail, k);
                    let c = place(net, edge.head, k + edge.shift) - a;
                    if (0..=400).any(|q| {
                        strictly_inside(&arc_point(&a, &c, edge.alpha, Real::from(q) / 400.0))
                    }) {
                        out.push((e, k));
                    }
                }
            }
        }
        out
    }

    fn sorted(mut v: Vec<(usize, Shift)>) -> Vec<(usize, i32, i32)> {
        let mut w: Vec<_> = v.drain(..).map(|(e, k)| (e, k.i, k.j)).collect();
        w.sort_unstable();
        w
    }

    #[test]
    fn arc_parameterisation_reaches_the_head() {
        // The test oracle itself: the curvature parameterisation ends at b for any alpha.
        let a = Vec2::new(0.3, -0.2);
        let c = Vec2::new(0.7, 0.4);
        for alpha in [-2.8, -2.0, -1.0, -0.3, 0.2, 1.2, 1.9, 2.9] {
            let end = arc_point(&a, &c, alpha, 1.0);
            assert!((end - (a + c)).norm() < 1e-12, "alpha {alpha}");
            let arc = Arc { a, b: a + c, alpha };
            assert!(
                (arc.midpoint() - arc_point(&a, &c, alpha, 0.5)).norm() < 1e-12,
                "alpha {alpha}"
            );
            assert!((arc.centre() - arc.a).norm() - arc.radius() < 1e-12);
        }
    }

    #[test]
    fn hex_foam_is_well_formed_and_draws_every_visible_edge_image_once() {
        let net = hex22();
        for opts in [
            FoamStyle::default(),
            FoamStyle { show_box: true, ..FoamStyle::cells(2, 3) },
            FoamStyle::window(Vec2::new(0.3, -0.4), Vec2::new(1.9, 0.7)),
        ] {
            let svg = foam_svg(&net, &opts);
            check_xml(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
            let drawn = match_strokes(&net, &opts, &svg);
            let region = opts.viewport.region(&net.lattice);
            let expected = visible_images(&net, &region);
            assert!(!expected.is_empty());
            assert_eq!(sorted(drawn), sorted(expected), "{:?}", opts.viewport);
        }
    }

    #[test]
    fn hex_fills_walk_each_face_loop() {
        let net = hex22();
        let svg = foam_svg(&net, &FoamStyle::default());
        // Borders are three PB sides, bubbles six films and six sides.
        for (class, arcs, lines) in [("borders", 3, 0), ("bubbles", 6, 6)] {
            let d = path_d(&svg, class).expect(class);
            let cmds = commands(d);
            let subpaths = cmds.split(|c| c.0 == 'Z').filter(|s| !s.is_empty());
            let mut n = 0;
            for sp in subpaths {
                n += 1;
                assert_eq!(sp[0].0, 'M');
                assert_eq!(sp.iter().filter(|c| c.0 == 'A').count(), arcs, "{class}");
                assert_eq!(sp.iter().filter(|c| c.0 == 'L').count(), lines, "{class}");
            }
            assert!(n > 0, "{class}");
        }
    }

    #[test]
    fn pb_sides_bulge_into_their_borders() {
        // Concave borders: each side's midpoint lies inside its border's chord triangle.
        let net = hex22();
        for f in net.faces.iter().filter(|f| !f.is_bubble()) {
            let mut arcs = Vec::new();
            loop_arcs(&net, f.loops[0], Shift::ZERO, &mut arcs);
            assert_eq!(arcs.len(), 3);
            let tri: Vec<Vec2> = arcs.iter().map(|a| a.a).collect();
            for a in &arcs {
                assert!(a.alpha > 0.0);
                assert!(inside_convex(&a.midpoint(), &tri), "side midpoint outside its border");
            }
        }
    }

    #[test]
    fn large_and_negative_half_angles_get_the_right_flags() {
        let mut net = hex22();
        let sides: Vec<usize> = (0..net.n_edges())
            .filter(|&e| net.edge_kind(EdgeId(e as u32)) == EdgeKind::Side)
            .collect();
        // Beyond a semicircle both ways, and a plain negative one.
        for (&e, alpha) in sides.iter().zip([2.3, -2.3, -0.7, 1.7]) {
            net.edges[e].alpha = alpha;
        }
        let opts = FoamStyle::cells(2, 2);
        let svg = foam_svg(&net, &opts);
        check_xml(&svg).unwrap();
        let drawn = match_strokes(&net, &opts, &svg);
        for e in &sides[..4] {
            assert!(drawn.iter().any(|(d, _)| d == e), "edge {e} drawn");
        }
        let large = strokes(path_d(&svg, "sides").unwrap())
            .iter()
            .filter(|s| s.1 == 'A' && s.2[3] != 0.0)
            .count();
        assert!(large >= 3, "{large} large arcs");
    }

    /// Two wavy horizontal lines on a sheared box: a bubble strip `0.3 < y < 0.6` and a
    /// liquid strip above it, each an annulus bounded by loops of winding `(1, 0)` and
    /// `(-1, 0)`.
    fn lamellae(alphas: [Real; 4]) -> Network {
        let lattice = Lattice::new(Vec2::new(1.0, 0.0), Vec2::new(0.4, 1.0));
        let graph = PeriodicGraph {
            lattice,
            positions: vec![
                Vec2::new(0.1, 0.3),
                Vec2::new(0.55, 0.3),
                Vec2::new(0.2, 0.6),
                Vec2::new(0.7, 0.6),
            ],
            edges: vec![
                GraphEdge { tail: 0, head: 1, shift: Shift::ZERO, alpha: alphas[0] },
                GraphEdge { tail: 1, head: 0, shift: Shift::new(1, 0), alpha: alphas[1] },
                GraphEdge { tail: 2, head: 3, shift: Shift::ZERO, alpha: alphas[2] },
                GraphEdge { tail: 3, head: 2, shift: Shift::new(1, 0), alpha: alphas[3] },
            ],
        };
        let mut net = Network::from_graph(&graph, |_, _| FaceKind::Border);
        // The strip lies left of the lower line run forward and of the upper line run back.
        let (lower_fwd, upper_back) = (HalfEdgeId(0), HalfEdgeId(5));
        let (lower_back, upper_fwd) = (HalfEdgeId(1), HalfEdgeId(4));
        net.faces = vec![
            Face { kind: FaceKind::Bubble { target: 0.3 }, loops: vec![lower_fwd, upper_back] },
            Face { kind: FaceKind::Border, loops: vec![upper_fwd, lower_back] },
        ];
        for (f, face) in net.faces.clone().iter().enumerate() {
            for &l in &face.loops {
                for h in net.loop_iter(l).collect::<Vec<_>>() {
                    net.face_of[h.idx()] = crate::network::FaceId(f as u32);
                }
            }
        }
        net
    }

    #[test]
    fn winding_faces_are_filled_as_strips() {
        let alphas = [0.3, -0.2, 0.25, 0.1];
        let net = lamellae(alphas);
        let plan = plan_faces(&net);
        let seg = |c: Vec2, a: Real| c.norm_squared() * arc::shape(a).g;
        let (lo, hi) = (0.3, 0.7);
        // Per period: the band height times |L1| = 1, less the segments bulging into it.
        let chords = [
            net.edge_chord(EdgeId(0)),
            net.edge_chord(EdgeId(1)),
            net.edge_chord(EdgeId(2)),
            net.edge_chord(EdgeId(3)),
        ];
        let bubble = lo - seg(chords[0], alphas[0]) - seg(chords[1], alphas[1])
            + seg(chords[2], alphas[2])
            + seg(chords[3], alphas[3]);
        let liquid = hi + seg(chords[0], alphas[0]) + seg(chords[1], alphas[1])
            - seg(chords[2], alphas[2])
            - seg(chords[3], alphas[3]);
        for (p, want) in plan.iter().zip([bubble, liquid]) {
            let FaceFill::Strip(s) = p else { panic!("{p:?}") };
            assert!((s.period_area - want).abs() < AREA_TOL, "{} vs {want}", s.period_area);
        }
        for opts in [
            FoamStyle::default(),
            FoamStyle::cells(3, 2),
            FoamStyle::window(Vec2::new(-2.0, -1.5), Vec2::new(3.0, 2.5)),
        ] {
            let svg = foam_svg(&net, &opts);
            check_xml(&svg).unwrap();
            assert!(!svg.contains("not filled"));
            assert!(path_d(&svg, "bubbles").is_some() && path_d(&svg, "borders").is_some());
            match_strokes(&net, &opts, &svg);
        }
    }

    /// A triangular bubble (sides bulging out by 0.3) in a liquid sea: the liquid face has one
    /// contractible clockwise loop.
    fn island() -> Network {
        let lattice = Lattice::new(Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0));
        let graph = PeriodicGraph {
            lattice,
            positions: vec![Vec2::new(0.3, 0.3), Vec2::new(0.7, 0.3), Vec2::new(0.5, 0.7)],
            edges: (0..3)
                .map(|k| GraphEdge { tail: k, head: (k + 1) % 3, shift: Shift::ZERO, alpha: 0.3 })
                .collect(),
        };
        Network::from_graph(&graph, |_, area| {
            if area > 0.0 {
                FaceKind::Bubble { target: area }
            } else {
                FaceKind::Border
            }
        })
    }

    #[test]
    fn liquid_around_an_island_is_the_background() {
        let net = island();
        let plan = plan_faces(&net);
        assert_eq!(plan.iter().filter(|p| **p == FaceFill::Background).count(), 1);
        let opts = FoamStyle { liquid_fill: "#123456".into(), ..FoamStyle::cells(2, 2) };
        let svg = foam_svg(&net, &opts);
        check_xml(&svg).unwrap();
        assert!(svg.contains("class=\"background\" data-face=\"1\" fill=\"#123456\""), "{svg}");
        assert!(path_d(&svg, "borders").is_none());
        assert!(path_d(&svg, "bubbles").is_some());
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let net = hex22();
        for viewport in [
            Viewport::Window { min: Vec2::new(1.0, 1.0), max: Vec2::new(1.0, 2.0) },
            Viewport::Window { min: Vec2::new(Real::NAN, 0.0), max: Vec2::new(1.0, 1.0) },
            Viewport::Cells { m: 0, n: 0 },
        ] {
            let opts = FoamStyle { viewport, width_px: -3.0, ..Default::default() };
            check_xml(&foam_svg(&net, &opts)).unwrap();
        }
        let mut bad = net.clone();
        bad.positions[0].x = Real::NAN;
        let svg = foam_svg(&bad, &FoamStyle::default());
        check_xml(&svg).unwrap();
        assert!(!svg.contains("NaN"));
    }

    // ---- plots ----

    fn tick_values(svg: &str, class: &str) -> Vec<Real> {
        let pat = format!("class=\"{class}\" data-value=\"");
        svg.match_indices(&pat)
            .map(|(k, _)| {
                let v = &svg[k + pat.len()..];
                v[..v.find('"').unwrap()].parse().unwrap()
            })
            .collect()
    }

    #[test]
    fn log_axes_tick_at_decades() {
        let t = axis_ticks(3e-4, 2e2, true, None);
        assert_eq!(t.major, vec![1e-4, 1e-3, 1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3]);
        assert_eq!((t.lo, t.hi), (1e-4, 1e3));
        assert!(t.minor.contains(&2e-4) && t.minor.contains(&9e2) && !t.minor.contains(&1e-2));
        let plot =
            Plot::new("growth").x_label("phi").y_label("A_max / <A>").y_log(true).series(
                Series::line("theta = 2.6 deg", vec![(0.04, 3e-4), (0.1, 2.0), (0.24, 2e2)]),
            );
        let svg = plot.to_svg(640.0, 480.0);
        check_xml(&svg).unwrap();
        assert_eq!(tick_values(&svg, "ytick"), t.major);
        // Many decades: every other one labelled, the rest minor.
        let wide = axis_ticks(1e-14, 1e2, true, None);
        assert!(wide.major.len() <= 9, "{:?}", wide.major);
        assert!(wide.major.iter().all(|v| (v.log10() - v.log10().round()).abs() < 1e-12));
        // Log-log work-precision diagram.
        let svg = Plot::new("work-precision")
            .x_log(true)
            .y_log(true)
            .series(Series::line_markers(
                "newton",
                vec![(1e-3, 1e-2), (1e-2, 1e-8), (5e-2, 1e-14)],
                Marker::Circle,
            ))
            .to_svg(500.0, 400.0);
        check_xml(&svg).unwrap();
        assert_eq!(tick_values(&svg, "xtick"), vec![1e-3, 1e-2, 1e-1]);
    }

    #[test]
    fn linear_ticks_are_round_and_cover_the_data() {
        for (lo, hi) in [(0.0, 0.093), (-3.7, 12.2), (1e6, 1.3e6), (5.0, 5.0), (-1e-5, 2e-5)] {
            let t = axis_ticks(lo, hi, false, None);
            assert!(t.lo <= lo && t.hi >= hi, "{lo}..{hi}: {t:?}");
            let m = t.step / 10f64.powf(t.step.log10().floor());
            assert!([1.0, 2.0, 5.0].iter().any(|x| (m - x).abs() < 1e-9), "step {}", t.step);
            for v in &t.major {
                assert!(
                    (v / t.step - (v / t.step).round()).abs() < 1e-9,
                    "{v} not a multiple of {}",
                    t.step
                );
            }
            assert!((3..=12).contains(&t.major.len()), "{:?}", t.major);
        }
        let t = axis_ticks(0.0, 0.093, false, None);
        assert_eq!(t.major, vec![0.0, 0.02, 0.04, 0.06, 0.08, 0.1]);
    }

    #[test]
    fn non_finite_points_are_skipped() {
        let pts = vec![
            (1.0, 1.0),
            (2.0, 2.0),
            (Real::NAN, 3.0),
            (3.0, Real::INFINITY),
            (4.0, 3.0),
            (5.0, 2.0),
        ];
        let svg = Plot::new("nan")
            .series(Series::line_markers("data", pts.clone(), Marker::Square))
            .series(Series::markers("log-invalid", vec![(1.0, -1.0), (2.0, 0.5)], Marker::Triangle))
            .to_svg(400.0, 300.0);
        check_xml(&svg).unwrap();
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
        let first = &svg[svg.find("data-name=\"data\"").unwrap()..];
        let first = &first[..first.find("</g>").unwrap()];
        assert_eq!(first.matches("class=\"marker\"").count(), 4);
        let d = path_d(first, "line").unwrap();
        // Broken at the skipped points: two runs.
        assert_eq!(d.matches('M').count(), 2, "{d}");
        assert_eq!(d.matches('L').count(), 2, "{d}");
        // On a log y axis the non-positive point is skipped as well.
        let svg = Plot::new("")
            .y_log(true)
            .series(Series::markers("s", vec![(1.0, -1.0), (2.0, 0.0), (3.0, 0.5)], Marker::Circle))
            .to_svg(300.0, 200.0);
        check_xml(&svg).unwrap();
        assert_eq!(svg.matches("class=\"marker\"").count(), 1);
    }

    #[test]
    fn empty_and_degenerate_plots_do_not_panic() {
        let plots = [
            Plot::new("empty"),
            Plot::new("no points").series(Series::line("a", vec![])),
            Plot::new("all nan")
                .x_log(true)
                .y_log(true)
                .series(Series::line("a", vec![(Real::NAN, 1.0), (-1.0, 2.0)])),
            Plot::new("one point").series(Series::markers("a", vec![(2.0, 3.0)], Marker::Diamond)),
            Plot::new("fixed")
                .x_range(0.0, 0.3)
                .y_range(1.0, 1.0)
                .series(Series::line("", vec![(0.1, 0.2), (1e300, 0.3)])),
            Plot::new("tiny <&> \"escaped\"")
                .x_label("φ")
                .series(Series::line("x<y", vec![(0.0, 0.0), (1.0, 1.0)])),
        ];
        for p in plots {
            for (w, h) in [(640.0, 480.0), (20.0, 10.0), (Real::NAN, 0.0)] {
                let svg = p.to_svg(w, h);
                check_xml(&svg).unwrap_or_else(|e| panic!("{}: {e}\n{svg}", p.title));
                assert!(!svg.contains("NaN"), "{}", p.title);
            }
        }
    }

    #[test]
    fn insets_are_nested_plots() {
        let inner =
            Plot::new("").x_label("phi").series(Series::line("", vec![(0.0, 1.0), (0.2, 1.5)]));
        let svg = Plot::new("main")
            .y_log(true)
            .series(Series::line("a", vec![(0.0, 1.0), (0.2, 1e3)]))
            .inset(inner, [0.08, 0.08, 0.4, 0.4])
            .to_svg(640.0, 480.0);
        check_xml(&svg).unwrap();
        assert!(svg.contains("id=\"p-clip\"") && svg.contains("id=\"pi-clip\""));
        assert_eq!(svg.matches("class=\"plot\"").count(), 2);
    }
}
