//! Intersection of two circular arcs (or segments) in the plane.
//!
//! An arc is given by its start `a`, chord `c` and half-angle `alpha` (see [`super::arc`]).
//! It is the part of its circle on the bulge side of the chord line, so a point `q` of the
//! circle lies on the arc iff `sign(alpha) * (c x (q - a)) >= 0`. Straight edges
//! (`|alpha|` below [`STRAIGHT_ALPHA`]) are segments.

use crate::math::{cross, Real, Vec2};

/// Below this `|alpha|` an arc is treated as its chord. Circle intersections lose accuracy
/// as the radius `l / (2 alpha)` grows (error `~ eps l / alpha`), while the chord differs
/// from the arc by the sagitta `l alpha / 2`; the two balance at `alpha ~ sqrt(2 eps)`
/// = 2e-8, where both are `~ 1e-8 l`, well inside the shared-vertex radius of the validity
/// check.
pub const STRAIGHT_ALPHA: Real = 2e-8;

/// A placed arc: start point, chord, half-angle.
#[derive(Clone, Copy, Debug)]
pub struct PlacedArc {
    pub a: Vec2,
    pub c: Vec2,
    pub alpha: Real,
}

impl PlacedArc {
    pub fn end(&self) -> Vec2 {
        self.a + self.c
    }

    fn is_straight(&self) -> bool {
        self.alpha.abs() < STRAIGHT_ALPHA
    }

    /// Centre and radius of the circle (not for straight arcs).
    pub fn circle(&self) -> (Vec2, Real) {
        let l = self.c.norm();
        let mid = self.a + self.c * 0.5;
        let n_right = Vec2::new(self.c.y, -self.c.x) / l;
        let centre = mid + n_right * (0.5 * l / self.alpha.tan());
        (centre, 0.5 * l / self.alpha.sin().abs())
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bbox(&self) -> (Vec2, Vec2) {
        let b = self.end();
        let mut lo = self.a.inf(&b);
        let mut hi = self.a.sup(&b);
        if !self.is_straight() {
            let (o, r) = self.circle();
            for d in [Vec2::new(r, 0.0), Vec2::new(-r, 0.0), Vec2::new(0.0, r), Vec2::new(0.0, -r)]
            {
                let q = o + d;
                if self.contains_circle_point(&q) {
                    lo = lo.inf(&q);
                    hi = hi.sup(&q);
                }
            }
        }
        (lo, hi)
    }

    /// For a point on the arc's circle (or line): is it on the arc?
    ///
    /// On the bulge side of the chord line; for a straight or minor arc (`|alpha| <= pi/2`)
    /// also over the chord (projection within it), which every point of such an arc is. The
    /// second test is what rejects a computed point that round-off put beside the circle:
    /// two circles tangent at a vertex (a side leaving a film at theta = 0) meet in a double
    /// root found only to `sqrt(eps) R`, `3e-5` for a nearly straight film 2e-4 long (`R`
    /// about 2000); measured at theta = 0 (100 bubbles, phi = 0.069): such a point 1.1e-6
    /// behind the film's end, on the bulge side of its chord line, read as a crossing.
    fn contains_circle_point(&self, q: &Vec2) -> bool {
        let over_chord =
            || (0.0..=1.0).contains(&((q - self.a).dot(&self.c) / self.c.norm_squared()));
        if self.is_straight() {
            return over_chord();
        }
        self.alpha.signum() * cross(&self.c, &(q - self.a)) >= 0.0
            && (self.alpha.abs() > std::f64::consts::FRAC_PI_2 || over_chord())
    }

    /// Distance from point `q` to the arc.
    pub fn distance_to(&self, q: &Vec2) -> Real {
        let end_d = (q - self.a).norm().min((q - self.end()).norm());
        if self.is_straight() {
            let t = ((q - self.a).dot(&self.c) / self.c.norm_squared()).clamp(0.0, 1.0);
            return (q - (self.a + self.c * t)).norm();
        }
        let (o, r) = self.circle();
        let d = q - o;
        let dn = d.norm();
        if dn > 0.0 {
            let p = o + d * (r / dn);
            if self.contains_circle_point(&p) {
                return (dn - r).abs().min(end_d);
            }
        }
        end_d
    }
    /// The point of the arc nearest to `q`.
    pub fn closest_point(&self, q: &Vec2) -> Vec2 {
        let b = self.end();
        let end = if (q - self.a).norm_squared() <= (q - b).norm_squared() { self.a } else { b };
        if self.is_straight() {
            let t = ((q - self.a).dot(&self.c) / self.c.norm_squared()).clamp(0.0, 1.0);
            return self.a + self.c * t;
        }
        let (o, r) = self.circle();
        let d = q - o;
        let dn = d.norm();
        if dn > 0.0 {
            let p = o + d * (r / dn);
            if self.contains_circle_point(&p) && (q - p).norm() <= (q - end).norm() {
                return p;
            }
        }
        end
    }

    /// Where a point of the arc lies along it: 0 at the start, 1 at the end, in proportion
    /// to the angle turned (for straight arcs, to the distance along the chord).
    pub fn fraction_of(&self, x: &Vec2) -> Real {
        if self.is_straight() {
            return ((x - self.a).dot(&self.c) / self.c.norm_squared()).clamp(0.0, 1.0);
        }
        let (o, _) = self.circle();
        let (p, q) = (self.a - o, x - o);
        // The arc turns clockwise about its centre when it bulges left (alpha > 0).
        let turn = -self.alpha.signum() * cross(&p, &q).atan2(p.dot(&q));
        let turn = if turn < 0.0 { turn + 2.0 * std::f64::consts::PI } else { turn };
        (turn / (2.0 * self.alpha.abs())).clamp(0.0, 1.0)
    }

    /// Unit tangent (direction of travel) at fraction `s` (see [`PlacedArc::fraction_of`]).
    pub fn tangent_at(&self, s: Real) -> Vec2 {
        let ang = self.c.y.atan2(self.c.x) + self.alpha * (1.0 - 2.0 * s);
        Vec2::new(ang.cos(), ang.sin())
    }
}

/// The nearest points of two arcs and their distance: `(d, x_p, x_q)`. Crossing arcs have
/// `d = 0` at a crossing point. Candidates: crossings, each end against the other arc, and
/// the interior pairs on a common normal (the line of centres, or the perpendicular from a
/// centre to a segment).
pub fn closest_points(p: &PlacedArc, q: &PlacedArc) -> (Real, Vec2, Vec2) {
    if let Some(&x) = intersections(p, q).first() {
        return (0.0, x, x);
    }
    let mut best = (Real::INFINITY, p.a, q.a);
    let mut consider = |x: Vec2, y: Vec2| {
        let d = (x - y).norm();
        if d < best.0 {
            best = (d, x, y);
        }
    };
    for x in [p.a, p.end()] {
        consider(x, q.closest_point(&x));
    }
    for y in [q.a, q.end()] {
        consider(p.closest_point(&y), y);
    }
    match (p.is_straight(), q.is_straight()) {
        (true, true) => {}
        (false, false) => {
            let ((o1, r1), (o2, r2)) = (p.circle(), q.circle());
            let d = o2 - o1;
            let dn = d.norm();
            if dn > 0.0 {
                let u = d / dn;
                for s1 in [1.0, -1.0] {
                    for s2 in [1.0, -1.0] {
                        let (x, y) = (o1 + u * (s1 * r1), o2 + u * (s2 * r2));
                        if p.contains_circle_point(&x) && q.contains_circle_point(&y) {
                            consider(x, y);
                        }
                    }
                }
            }
        }
        (straight_p, _) => {
            let (seg, arc, swap) = if straight_p { (p, q, false) } else { (q, p, true) };
            let (o, r) = arc.circle();
            let t = (o - seg.a).dot(&seg.c) / seg.c.norm_squared();
            if (0.0..=1.0).contains(&t) {
                let x = seg.a + seg.c * t;
                let n = x - o;
                let nn = n.norm();
                if nn > 0.0 {
                    for s in [1.0, -1.0] {
                        let y = o + n * (s * r / nn);
                        if arc.contains_circle_point(&y) {
                            if swap {
                                consider(y, x);
                            } else {
                                consider(x, y);
                            }
                        }
                    }
                }
            }
        }
    }
    best
}

/// Intersection points of two arcs (up to two; tangencies return the touching point).
pub fn intersections(p: &PlacedArc, q: &PlacedArc) -> Vec<Vec2> {
    let mut cands: Vec<Vec2> = Vec::with_capacity(2);
    match (p.is_straight(), q.is_straight()) {
        (true, true) => {
            let den = cross(&p.c, &q.c);
            if den != 0.0 {
                let t = cross(&(q.a - p.a), &q.c) / den;
                cands.push(p.a + p.c * t);
            }
        }
        (true, false) => line_circle(p.a, p.c, q.circle(), &mut cands),
        (false, true) => line_circle(q.a, q.c, p.circle(), &mut cands),
        (false, false) => {
            let (o1, r1) = p.circle();
            let (o2, r2) = q.circle();
            let d = o2 - o1;
            let dd = d.norm();
            if dd > 0.0 && dd <= r1 + r2 && dd >= (r1 - r2).abs() {
                let x = (dd * dd + r1 * r1 - r2 * r2) / (2.0 * dd);
                let h2 = (r1 * r1 - x * x).max(0.0);
                let h = h2.sqrt();
                let u = d / dd;
                let n = Vec2::new(-u.y, u.x);
                cands.push(o1 + u * x + n * h);
                if h > 0.0 {
                    cands.push(o1 + u * x - n * h);
                }
            }
        }
    }
    cands.retain(|x| p.contains_circle_point(x) && q.contains_circle_point(x));
    cands
}

/// The other point where two arcs through a common point `v` meet, if it lies on both: the
/// reflection of `v` across their line of centres (for a segment, the circle's second
/// point on its line). Unlike [`intersections`], whose double root at a tangency is found
/// only to `sqrt(eps) R`, this is accurate to about `eps R^2 / |o1 - o2|`: two arcs tangent
/// at `v` give `v` itself.
pub fn second_intersection(p: &PlacedArc, q: &PlacedArc, v: Vec2) -> Option<Vec2> {
    let w = match (p.is_straight(), q.is_straight()) {
        (true, true) => return None,
        (true, false) | (false, true) => {
            let (line, arc) = if p.is_straight() { (p, q) } else { (q, p) };
            let (o, _) = arc.circle();
            let c = line.c;
            v - c * (2.0 * c.dot(&(v - o)) / c.norm_squared())
        }
        (false, false) => {
            let (o1, _) = p.circle();
            let (o2, _) = q.circle();
            let d = o2 - o1;
            let dd = d.norm();
            if dd == 0.0 {
                return None;
            }
            let n = Vec2::new(-d.y, d.x) / dd;
            v - n * (2.0 * (v - o1).dot(&n))
        }
    };
    (p.contains_circle_point(&w) && q.contains_circle_point(&w)).then_some(w)
}

fn line_circle(a: Vec2, c: Vec2, (o, r): (Vec2, Real), out: &mut Vec<Vec2>) {
    // |a + t c - o|^2 = r^2
    let f = a - o;
    let aa = c.norm_squared();
    let bb = 2.0 * f.dot(&c);
    let cc = f.norm_squared() - r * r;
    let disc = bb * bb - 4.0 * aa * cc;
    if disc < 0.0 {
        return;
    }
    let sq = disc.sqrt();
    // Numerically stable roots.
    let qq = -0.5 * (bb + bb.signum() * sq);
    let mut ts = Vec::with_capacity(2);
    if qq != 0.0 {
        ts.push(qq / aa);
        ts.push(cc / qq);
    } else {
        ts.push(0.0);
    }
    for t in ts {
        out.push(a + c * t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Plateau-border side leaving a short, nearly straight film at theta = 0 (the two
    /// tangent at their shared vertex, back to back): the state measured at phi = 0.069 on
    /// 100 bubbles (edges 71 and 754). The circles' double root is found only to
    /// `sqrt(eps) R` (`R` about 2000 for the film), and the computed point, 1.1e-6 behind
    /// the film's start on the bulge side of its chord line, was taken for a crossing.
    #[test]
    fn tangent_side_and_short_film_meet_only_at_their_vertex() {
        let v = Vec2::new(9.524784683361242, 7.267769390240687);
        let side = PlacedArc {
            a: Vec2::new(9.086225389041477, 7.197189573865157),
            c: v - Vec2::new(9.086225389041477, 7.197189573865157),
            alpha: 0.5220236236341187,
        };
        let film = PlacedArc {
            a: v,
            c: Vec2::new(0.00018700583257924563, -7.091416347559942e-5),
            alpha: -5.20953633249198e-8,
        };
        // Within round-off of the vertex (the validity check's shared-vertex radius for
        // these arcs is at least 2e-10), nowhere else.
        for x in intersections(&side, &film).into_iter().chain(intersections(&film, &side)) {
            assert!((x - v).norm() < 1e-9, "a crossing {:e} from the vertex", (x - v).norm());
        }
    }

    /// Through a shared vertex, the reflection gives the other meeting point that the general
    /// formula finds where it is well conditioned, and at a tangency the vertex itself.
    #[test]
    fn second_intersection_through_a_shared_vertex() {
        let v = Vec2::new(0.3, -0.2);
        let p = PlacedArc { a: v, c: Vec2::new(2.0, 0.0), alpha: 0.3 };
        let mut found = 0;
        for k in 0..24 {
            let turn = k as Real * std::f64::consts::PI / 12.0;
            for alpha in [-1.2, -0.4, 0.0, 0.5, 2.0] {
                let q = PlacedArc { a: v, c: 1.7 * Vec2::new(turn.cos(), turn.sin()), alpha };
                let general: Vec<Vec2> =
                    intersections(&p, &q).into_iter().filter(|x| (x - v).norm() > 1e-6).collect();
                let w = second_intersection(&p, &q, v).filter(|x| (x - v).norm() > 1e-6);
                match (general.as_slice(), w) {
                    ([], None) => {}
                    ([x], Some(w)) => {
                        assert!((x - w).norm() < 1e-12, "turn {turn} alpha {alpha}: {x} {w}");
                        found += 1;
                    }
                    (g, w) => panic!("turn {turn} alpha {alpha}: {g:?} against {w:?}"),
                }
            }
        }
        assert!(found >= 10, "{found} second points");
        // Tangent at v (equal angles to collinear chords): the circles meet only there.
        let q = PlacedArc { a: v, c: Vec2::new(1.0, 0.0), alpha: 0.3 };
        let w = second_intersection(&p, &q, v);
        assert!(w.is_none_or(|w| (w - v).norm() < 1e-14), "{w:?}");
    }

    /// Two minor arcs that do cross, away from their ends, are still seen (twice, in both
    /// orders), and a major arc keeps its points beyond its chord.
    #[test]
    fn crossings_of_minor_and_major_arcs_are_found() {
        let p = PlacedArc { a: Vec2::new(0.0, 0.0), c: Vec2::new(2.0, 0.0), alpha: 0.3 };
        let q = PlacedArc { a: Vec2::new(1.0, -1.0), c: Vec2::new(0.0, 2.0), alpha: -0.2 };
        assert_eq!(intersections(&p, &q).len(), 1);
        assert_eq!(intersections(&q, &p).len(), 1);
        // A major arc from (0, 0) to (1, 0) bulging to the left of its chord (up): its
        // circle (centre (0.5, 0.669), radius 0.835) reaches x = 1.335, so a vertical line
        // through x = 1.2, beyond the chord's end, meets the arc twice (y = 0.214, 1.124).
        let major = PlacedArc { a: Vec2::new(0.0, 0.0), c: Vec2::new(1.0, 0.0), alpha: 2.5 };
        let line = PlacedArc { a: Vec2::new(1.2, 2.0), c: Vec2::new(0.0, -10.0), alpha: 0.0 };
        let xs = intersections(&major, &line);
        assert_eq!(xs.len(), 2, "{xs:?}");
        assert!(xs.iter().all(|x| x.x > 1.0));
    }
}
