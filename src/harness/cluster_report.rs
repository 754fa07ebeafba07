//! The report's `wet-cluster` section (issue 4, the flocculation of the paper's appendix):
//! a small disordered foam swept far past the paper's range until it comes apart, the
//! bubbles first a band that wraps the box, then a free cluster in its liquid
//! ([`Network::complement_face`]), and swept back down from there until it spans the box
//! again (`network::split`: the cut that joins the cluster to its own image). Judged: both
//! sweeps complete, every row converged and valid with its areas on target, and a free
//! cluster's osmotic pressure vanishes (the gate's bound). The rest is measured.

use super::report::{put_figure, ReportOptions, Section, Verdict};
use super::run;
use super::svg;
use super::wet_report::{scene_with, span, stop_text, totals};
use crate::energy::Tensions;
use crate::math::Real;
use crate::math::Shift;
use crate::network::Network;
use crate::sweep::{self, SweepRow, SweepStop};
use std::fmt::Write as _;
use std::time::Instant;

/// A free cluster's osmotic pressure bound: the gate's `PI_FREE_CLUSTER` (the virial of the
/// vertex forces at the solver's tolerance, with a factor 10: `tests/gate/events.rs`).
const PI_FREE_CLUSTER: Real = 1e-10;
/// Areas on target after each row's solve (the gate's bound).
const AREA_RTOL: Real = 1e-12;
const TITLE: &str = "A foam that comes apart, and back";

/// How the liquid lies in the box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Liquid {
    /// Borders between the bubbles, each a disc with holes: the foam spans the box.
    Borders,
    /// A border whose loops wind round the box: the bubbles are a band that wraps it.
    Band,
    /// The liquid surrounds the bubbles (the complement face): a free cluster.
    Cluster,
}

impl Liquid {
    pub fn of(net: &Network) -> Liquid {
        if net.complement_face().is_some() {
            return Liquid::Cluster;
        }
        let winds = net
            .faces
            .iter()
            .filter(|f| !f.is_bubble())
            .any(|f| f.loops.iter().any(|&h| net.loop_winding(h) != Shift::ZERO));
        if winds {
            Liquid::Band
        } else {
            Liquid::Borders
        }
    }

    fn name(self) -> &'static str {
        match self {
            Liquid::Borders => "borders (spans the box)",
            Liquid::Band => "band (wraps the box)",
            Liquid::Cluster => "free cluster",
        }
    }
}

/// One sweep of the section: its rows, the liquid's layout in each, and how it ended.
struct Leg {
    rows: Vec<SweepRow>,
    layout: Vec<Liquid>,
    stop: SweepStop,
    seconds: Real,
    /// The state of the first row of each layout met (phi, layout, state).
    firsts: Vec<(Real, Liquid, Network)>,
}

fn leg(net: &mut Network, t: &Tensions, from: Real, to: Real, step: Real) -> Leg {
    let t0 = Instant::now();
    let (mut rows, mut layout, mut firsts) = (Vec::new(), Vec::new(), Vec::new());
    let params = span(from, to, step);
    let stop = sweep::sweep(net, t, &params, |r, n| {
        let l = Liquid::of(n);
        if layout.last() != Some(&l) {
            firsts.push((r.phi, l, n.clone()));
        }
        rows.push(r.clone());
        layout.push(l);
    });
    Leg { rows, layout, stop, seconds: t0.elapsed().as_secs_f64(), firsts }
}

/// What the section judges of a leg: `None` if it holds, else what failed.
fn leg_fault(leg: &Leg) -> Option<String> {
    if leg.stop != SweepStop::Completed {
        return Some(format!("stopped: {}", stop_text(&leg.stop)));
    }
    for (r, l) in leg.rows.iter().zip(&leg.layout) {
        if !(r.converged && r.valid) {
            return Some(format!("phi {:.4}: converged {} valid {}", r.phi, r.converged, r.valid));
        }
        if r.max_area_error.is_nan() || r.max_area_error > AREA_RTOL {
            return Some(format!("phi {:.4}: area error {:e}", r.phi, r.max_area_error));
        }
        let pi = r.osmotic_pressure.abs();
        if *l == Liquid::Cluster && (pi.is_nan() || pi > PI_FREE_CLUSTER) {
            return Some(format!(
                "phi {:.4}: free cluster with Pi {:e}",
                r.phi, r.osmotic_pressure
            ));
        }
    }
    None
}

/// The section.
pub fn section(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let (n, theta, top, step): (usize, Real, Real, Real) =
        if opts.quick { (30, 6.26, 0.45, 0.001) } else { (30, 6.26, 0.9, 0.002) };
    let mut body = format!(
        "A decorated Poisson-Voronoi foam of {n} bubbles (seed 1, theta = {theta} deg, \
`voronoi-wet.toml`) swept from phi = 0.03 up to {top} in steps of {step}, far past the paper's \
0.25, and from there back down to 0.03: as the box grows the bubbles adhere (the osmotic \
pressure turns negative) and merges leave them a band that wraps the box, then one free \
cluster in its liquid (the liquid a face of genus 1, `Network::complement_face`); on the way \
down the cluster meets its own image and the foam spans the box again. Judged: both sweeps \
complete, every row converged and valid with its areas within {AREA_RTOL:e} of their \
targets, and a free cluster's osmotic pressure within {PI_FREE_CLUSTER:e} (the gate's bound: \
the virial of the vertex forces at the solver's tolerance). Where the layouts change depends \
strongly on the step at such liquid fractions (the cluster forms at 0.427 in steps of 0.001 \
and at 0.75 in steps of 0.01, README).\n\n"
    );
    let sets = vec![
        format!("foam.n_bubbles={n}"),
        "foam.seed=1".into(),
        format!("physics.theta_deg={theta}"),
        "physics.phi=0.03".into(),
    ];
    let built = scene_with("voronoi-wet.toml", &sets).and_then(|sc| run::sweep_start(&sc));
    let mut net = match built {
        Ok(net) => net,
        Err(e) => {
            return Section {
                name: "wet-cluster",
                title: TITLE.into(),
                verdict: Verdict::Fail,
                headline: format!("could not build the foam: {e}"),
                tolerance: String::new(),
                body,
                seconds: t0.elapsed().as_secs_f64(),
            };
        }
    };
    let t = Tensions::from_theta(theta.to_radians());
    let up = leg(&mut net, &t, 0.03, top, step);
    let down = leg(&mut net, &t, top, 0.03, -step);
    let _ = writeln!(
        body,
        "| sweep | rows | layouts met (from phi) | merges / splits / holds | E/N at the start | E/N at the end | largest \\|Pi\\| of a free cluster | s | outcome |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut ok = true;
    let mut faults = Vec::new();
    for (name, l) in [("up", &up), ("down", &down)] {
        let fault = leg_fault(l);
        ok &= fault.is_none();
        let [m, s, _, h] = totals(&l.rows);
        let met: Vec<String> =
            l.firsts.iter().map(|(p, k, _)| format!("{} ({p:.3})", k.name())).collect();
        let pi_cluster = l
            .rows
            .iter()
            .zip(&l.layout)
            .filter(|(_, k)| **k == Liquid::Cluster)
            .map(|(r, _)| r.osmotic_pressure.abs())
            .fold(None, |a: Option<Real>, x| Some(a.map_or(x, |a| a.max(x))));
        let e_at =
            |r: Option<&SweepRow>| r.map_or("-".into(), |r| format!("{:.6}", r.energy_per_bubble));
        let _ = writeln!(
            body,
            "| {name} | {} | {} | {m} / {s} / {h} | {} | {} | {} | {:.1} | {} |",
            l.rows.len(),
            met.join(", "),
            e_at(l.rows.first()),
            e_at(l.rows.last()),
            pi_cluster.map_or("none".into(), |p| format!("{p:.1e}")),
            l.seconds,
            fault.clone().unwrap_or_else(|| "pass".into())
        );
        if let Some(f) = fault {
            faults.push(format!("{name}: {f}"));
        }
    }
    body.push('\n');
    // One quantity of the rows, up and down, as a figure.
    let mut figure = |file: &str, title: &str, y: &str, caption: &str, f: fn(&SweepRow) -> Real| {
        let series = |l: &Leg| -> Vec<(Real, Real)> {
            l.rows.iter().filter(|r| r.converged).map(|r| (r.phi, f(r))).collect()
        };
        let plot = svg::Plot::new(title)
            .x_label("liquid fraction phi")
            .y_label(y)
            .legend(svg::Legend::TopRight)
            .series(svg::Series::line("up", series(&up)))
            .series(svg::Series::line("down", series(&down)));
        put_figure(&opts.out_dir, file, caption, &plot.to_svg(640.0, 400.0), &mut body);
    };
    figure(
        "fig-cluster-energy.svg",
        "Energy per bubble, up and back down",
        "E/N",
        "Energy per bubble of the foam swept up until it comes apart and back down",
        |r| r.energy_per_bubble,
    );
    figure(
        "fig-cluster-pressure.svg",
        "Osmotic pressure, up and back down",
        "Pi sqrt(<A>) / (2 gamma_f)",
        "Osmotic pressure of the same sweeps (zero for a free cluster)",
        |r| r.osmotic_pressure,
    );
    // The first state of each layout on the way up, and the foam back at the start.
    let mut pictures: Vec<(String, &Network)> = up
        .firsts
        .iter()
        .map(|(p, k, n)| (format!("Up: {} from phi = {p:.3}", k.name()), n))
        .collect();
    pictures.push(("Back down at phi = 0.03".into(), &net));
    for (k, (caption, n)) in pictures.iter().enumerate() {
        let name = format!("fig-cluster-{k}.svg");
        let style = svg::FoamStyle { width_px: 360.0, ..svg::FoamStyle::default() };
        put_figure(&opts.out_dir, &name, caption, &svg::foam_svg(n, &style), &mut body);
    }
    let up_layouts: Vec<&str> = up.firsts.iter().map(|(_, k, _)| k.name()).collect();
    Section {
        name: "wet-cluster",
        title: TITLE.into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: if ok {
            format!(
                "{n} bubbles to phi = {top} and back: {}; both ways converged and valid",
                up_layouts.join(" -> ")
            )
        } else {
            faults.join("; ")
        },
        tolerance: format!("area {AREA_RTOL:e}; free cluster \\|Pi\\| {PI_FREE_CLUSTER:e}"),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A decorated hexagonal foam spans the box: its borders are discs, none winds, and
    /// there is no complement face. (The band and the free cluster are the gate's,
    /// `a_foam_that_comes_apart_leaves_a_cluster_in_its_liquid`, on the sweep itself.)
    #[test]
    fn a_decorated_lattice_has_borders_between_its_bubbles() {
        let net = crate::network::hex::wet_network(1.0, 4, 4, 0.05, 0.4).expect("decorated");
        assert_eq!(Liquid::of(&net), Liquid::Borders);
    }
}
