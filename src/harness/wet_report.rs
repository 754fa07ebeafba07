//! The report's wet-sweep sections (issues 4 and 5): sweeps with topological changes on the
//! hexagonal lattice (through phim; displaced just above phi0: the paper's figure 7) and on
//! small decorated disordered foams (how far they get, Plateau-border growth, a picture of
//! the wet foam: the paper's figures 1a and 9 over the range we reach).

use super::report::{put_figure, ReportOptions, Section, Verdict};
use super::{run, scene, svg, theory};
use crate::energy::Tensions;
use crate::math::Real;
use crate::network::Network;
use crate::sweep::{self, SweepParams, SweepRow, SweepStop};
use std::fmt::Write as _;
use std::time::Instant;

struct Outcome {
    rows: Vec<SweepRow>,
    stop: SweepStop,
    net: Network,
    seconds: Real,
}

fn scene_with(name: &str, sets: &[String]) -> Result<scene::Scene, String> {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation/scenes").join(name);
    scene::load(&path, sets).map_err(|e| e.to_string())
}

/// The sweep parameters of the report: `from` to `to` in `step`, the rest default.
fn span(from: Real, to: Real, step: Real) -> SweepParams {
    SweepParams { phi_start: from, phi_end: to, step, ..SweepParams::default() }
}

/// Build a scene at `params.phi_start` (perturbed as the scene says) and sweep it.
fn sweep_scene(name: &str, sets: &[String], params: &SweepParams) -> Result<Outcome, String> {
    let mut sets = sets.to_vec();
    sets.push(format!("physics.phi={}", params.phi_start));
    let sc = scene_with(name, &sets)?;
    let mut net = run::build(&sc)?;
    run::perturb_start(&sc, &mut net);
    let t = Tensions::from_theta(sc.theta());
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let stop = sweep::sweep(&mut net, &t, params, |r, _| rows.push(r.clone()));
    Ok(Outcome { rows, stop, net, seconds: t0.elapsed().as_secs_f64() })
}

fn totals(rows: &[SweepRow]) -> [usize; 4] {
    rows.iter().fold([0; 4], |a, r| {
        [a[0] + r.merges, a[1] + r.splits, a[2] + r.detachments, a[3] + r.holds]
    })
}

fn median_step_time(rows: &[SweepRow]) -> Real {
    let mut d: Vec<Real> = rows.windows(2).map(|w| w[1].wall_time_s - w[0].wall_time_s).collect();
    d.sort_by(|a, b| a.total_cmp(b));
    d.get(d.len() / 2).copied().unwrap_or(Real::NAN)
}

fn stop_text(stop: &SweepStop) -> String {
    match stop {
        SweepStop::Completed => "completed".into(),
        other => format!("{other:?}").chars().take(160).collect(),
    }
}

/// Sweeps of the hexagonal lattice with topological changes.
pub fn ordered(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let mut body = String::new();
    let mut ok = true;
    let th = 10.0_f64.to_radians();
    let (phi0, phim) = (theory::phi0(th), theory::phim(th));
    // 1. Through phim, three steps.
    let _ = writeln!(
        body,
        "**Through phim.** The unperturbed 4 x 4 foam at theta = 10 deg (phim = {phim:.6}) swept \
from 0.14 to 0.156: films vanish at phim and their borders merge. Events are located by \
bisecting the step 8 times.\n\n| step | first merges at row phi | merges | E/N before | E/N after | \
E/N at 0.156 | median s/step |\n|---|---|---|---|---|---|---|"
    );
    let mut finals = Vec::new();
    let sets = |cells: u32, amp: Real, seed: u64| {
        vec![
            format!("foam.cells=[{cells},{cells}]"),
            "physics.theta_deg=10".to_string(),
            "topology.enabled=true".to_string(),
            format!("perturb.amplitude={amp}"),
            format!("perturb.seed={seed}"),
        ]
    };
    for step in [0.004, 0.002, 0.001] {
        match sweep_scene("hex-lattice.toml", &sets(4, 0.0, 1), &span(0.14, 0.156, step)) {
            Ok(o) => {
                let k = o.rows.iter().position(|r| r.merges > 0);
                let [m, ..] = totals(&o.rows);
                let last = o.rows.last().map_or(Real::NAN, |r| r.energy_per_bubble);
                finals.push(last);
                let (at, before, after) = match k {
                    Some(k) if k > 0 => (
                        format!("{:.4}", o.rows[k].phi),
                        o.rows[k - 1].energy_per_bubble,
                        o.rows[k].energy_per_bubble,
                    ),
                    _ => {
                        ok = false;
                        ("none".into(), Real::NAN, Real::NAN)
                    }
                };
                ok &= o.stop == SweepStop::Completed;
                let _ = writeln!(
                    body,
                    "| {step} | {at} | {m} | {before:.10} | {after:.10} | {last:.13} | {:.4} |",
                    median_step_time(&o.rows)
                );
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(body, "| {step} | failed: {e} | | | | | |");
            }
        }
    }
    let spread = finals.iter().fold(0.0_f64, |a, x| a.max((x / finals[0] - 1.0).abs()));
    let _ = writeln!(
        body,
        "\nThe energy after the event does not depend on the step: largest relative difference \
of E/N at 0.156 across the three steps {}.\n",
        super::report::e(spread)
    );
    ok &= spread <= 1e-12;
    // The critical length: how the result moves with L_c.
    let _ = writeln!(
        body,
        "**The critical length.** The same sweep (step 0.002) with `L_c` from 1e-6 to 1e-3: where \
the first merges come and the state after them.\n\n| L_c | first merges at row phi | merges | \
E/N there | E/N at 0.156 | relative to L_c = 1e-4 |\n|---|---|---|---|---|---|"
    );
    let reference = finals.get(1).copied().unwrap_or(Real::NAN);
    for lc in [1e-6, 1e-5, 1e-4, 1e-3] {
        match sweep_scene(
            "hex-lattice.toml",
            &sets(4, 0.0, 1),
            &SweepParams { critical_length: lc, ..span(0.14, 0.156, 0.002) },
        ) {
            Ok(o) => {
                let k = o.rows.iter().position(|r| r.merges > 0);
                let [m, ..] = totals(&o.rows);
                let last = o.rows.last().map_or(Real::NAN, |r| r.energy_per_bubble);
                let (at, there) = k.map_or(("none".into(), Real::NAN), |k| {
                    (format!("{:.4}", o.rows[k].phi), o.rows[k].energy_per_bubble)
                });
                let _ = writeln!(
                    body,
                    "| {lc:.0e} | {at} | {m} | {there:.10} | {last:.13} | {} | {}",
                    super::report::e(last / reference - 1.0),
                    if o.stop == SweepStop::Completed {
                        "".to_string()
                    } else {
                        stop_text(&o.stop)
                    }
                );
            }
            Err(e) => {
                let _ = writeln!(body, "| {lc:.0e} | failed: {e} | | | | |");
            }
        }
    }
    let _ = writeln!(body);
    // 2. Ordered instability (figure 7).
    let cells = if opts.quick { 8 } else { 16 };
    let _ = writeln!(
        body,
        "**Ordered instability (paper figure 7).** The {cells} x {cells} foam at theta = 10 deg \
(phi0 = {phi0:.4}), its vertices displaced at phi = 0.075 by a fraction of the shortest edge \
(seed 1), swept to 0.14 in steps of 0.005.\n\n| displacement | merges | splits | holds | borders at \
the end | E/N at 0.14 | homogeneous E/N | E(phi0)/N | stop | time (s) |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let e_hom = theory::energy_per_bubble(0.14, th, 1.0);
    let e_phi0 = theory::energy_per_bubble(phi0, th, 1.0);
    let mut plot = svg::Plot::new(format!(
        "{cells} x {cells} hexagonal foam, theta = 10 deg: displaced just above phi0 (paper figure 7)"
    ))
    .x_label("liquid fraction phi")
    .y_label("energy per bubble")
    .legend(svg::Legend::TopLeft)
    .series(svg::Series::line(
        "Princen, homogeneous",
        (0..=60).map(|k| 0.06 + 0.09 * k as Real / 60.0).map(|p| (p, theory::energy_per_bubble(p, th, 1.0))).collect(),
    ))
    .series(svg::Series::line("E(phi0)", vec![(phi0, e_phi0), (0.15, e_phi0)]));
    let mut cracked: Option<Network> = None;
    for (amp, marker) in [(0.05, svg::Marker::Circle), (0.3, svg::Marker::Triangle)] {
        match sweep_scene("hex-lattice.toml", &sets(cells, amp, 1), &span(0.075, 0.14, 0.005)) {
            Ok(o) => {
                let [m, s, _, h] = totals(&o.rows);
                let last = o.rows.last();
                let _ = writeln!(
                    body,
                    "| {amp} | {m} | {s} | {h} | {} | {:.6} | {e_hom:.6} | {e_phi0:.6} | {} | {:.1} |",
                    last.map_or(0, |r| r.n_borders),
                    last.map_or(Real::NAN, |r| r.energy_per_bubble),
                    stop_text(&o.stop),
                    o.seconds
                );
                plot = plot.series(svg::Series::markers(
                    format!("displaced by {amp} of the shortest edge"),
                    o.rows.iter().map(|r| (r.phi, r.energy_per_bubble)).collect(),
                    marker,
                ));
                if amp > 0.1 {
                    cracked = Some(o.net);
                }
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(body, "| {amp} | failed: {e} | | | | | | | | |");
            }
        }
    }
    let put = |name: &str, caption: &str, text: String, body: &mut String| {
        body.push('\n');
        put_figure(&opts.out_dir, name, caption, &text, body);
    };
    put("fig7-ordered-instability.svg", "Energy per bubble along the two sweeps: the small displacement follows the homogeneous branch, the large one cracks and stays near E(phi0)", plot.to_svg(760.0, 480.0), &mut body);
    if let Some(net) = cracked {
        let style = svg::FoamStyle { width_px: 600.0, ..svg::FoamStyle::default() };
        put(
            "fig7-cracked-lattice.svg",
            "The displaced lattice at phi = 0.14: merged borders (cracks) between ordered domains",
            svg::foam_svg(&net, &style),
            &mut body,
        );
    }
    Section {
        name: "wet-ordered",
        title: "Wet topological changes on the hexagonal lattice".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: format!(
            "merges at phim, step-independent to {}; displaced lattice cracks above phi0",
            super::report::e(spread)
        ),
        tolerance: "1e-12 (step)".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// Sweeps of small decorated Voronoi foams: how far they get.
pub fn disordered(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let mut body = String::new();
    let cases: &[(Real, u64)] =
        if opts.quick { &[(6.26, 1)] } else { &[(6.26, 1), (6.26, 2), (15.9, 1), (15.9, 2)] };
    let to = if opts.quick { 0.02 } else { 0.05 };
    // Seconds per sweep (a sweep that meets many vanishing films slows down: see the table).
    let limit = if opts.quick { 20.0 } else { 60.0 };
    let _ = writeln!(
        body,
        "Decorated Poisson-Voronoi foams of 100 bubbles (relaxed dry, decorated at phi = 0.001) \
swept up in steps of 0.001 towards {to}. The paper's protocol (1500 bubbles, 0.03 to 0.25) is \
**not reached**: every vanishing film we meet at these liquid fractions has no valid merged \
state (the joined sides of the merged border cross: the borders' corners are too thin), so \
it is held at 2 L_c as a point contact (`holds`), and after some tens of holds a solve fails. \
The table says where each sweep stops and why (each is given {limit} s).\n\n| theta | seed | rows | last phi | merges | \
splits | holds | borders at the end | median s/step | stop |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut plot = svg::Plot::new("Plateau-border growth over the range reached (paper figure 9)")
        .x_label("liquid fraction phi")
        .y_label("A_pb / <A_pb>_pred")
        .legend(svg::Legend::TopLeft);
    let mut picture: Option<Network> = None;
    for &(theta, seed) in cases {
        let sets = vec![
            "foam.n_bubbles=100".to_string(),
            format!("foam.seed={seed}"),
            format!("physics.theta_deg={theta}"),
        ];
        match sweep_scene(
            "voronoi-wet.toml",
            &sets,
            &SweepParams { time_limit_s: limit, ..span(0.001, to, 0.001) },
        ) {
            Ok(o) => {
                let [m, s, _, h] = totals(&o.rows);
                let good: Vec<&SweepRow> =
                    o.rows.iter().filter(|r| r.converged && r.valid).collect();
                let last = good.last();
                let _ = writeln!(
                    body,
                    "| {theta} | {seed} | {} | {:.3} | {m} | {s} | {h} | {} | {:.3} | {} |",
                    o.rows.len(),
                    last.map_or(Real::NAN, |r| r.phi),
                    last.map_or(0, |r| r.n_borders),
                    median_step_time(&o.rows),
                    stop_text(&o.stop)
                );
                plot = plot
                    .series(svg::Series::line(
                        format!("max, theta {theta} seed {seed}"),
                        good.iter()
                            .map(|r| (r.phi, r.max_border_area / r.pred_border_area))
                            .collect(),
                    ))
                    .series(svg::Series::line(
                        format!("mean, theta {theta} seed {seed}"),
                        good.iter()
                            .map(|r| (r.phi, r.mean_border_area / r.pred_border_area))
                            .collect(),
                    ));
                if picture.is_none() && o.stop == SweepStop::Completed {
                    picture = Some(o.net);
                }
            }
            Err(e) => {
                let _ = writeln!(body, "| {theta} | {seed} | failed: {e} | | | | | | | |");
            }
        }
    }
    let put = |name: &str, caption: &str, text: String, body: &mut String| {
        body.push('\n');
        put_figure(&opts.out_dir, name, caption, &text, body);
    };
    put("fig9-pb-growth.svg", "Largest and mean border area over the predicted mean, against phi, up to where each sweep stops", plot.to_svg(760.0, 480.0), &mut body);
    if picture.is_none() {
        // Draw the first case's last state even when its sweep stopped early.
        let sets = vec![
            "foam.n_bubbles=100".to_string(),
            "foam.seed=1".to_string(),
            "physics.theta_deg=6.26".to_string(),
        ];
        if let Ok(o) = sweep_scene("voronoi-wet.toml", &sets, &span(0.001, 0.015, 0.001)) {
            picture = Some(o.net);
        }
    }
    if let Some(net) = picture {
        let phi = sweep::liquid_fraction(&net);
        let style = svg::FoamStyle { width_px: 600.0, ..svg::FoamStyle::default() };
        put("fig1a-wet-disordered.svg", &format!("A wet disordered foam from our sweep (100 bubbles, phi = {phi:.3}; paper figure 1a)"), svg::foam_svg(&net, &style), &mut body);
    }
    Section {
        name: "wet-disordered",
        title: "Wet sweeps of disordered foams".into(),
        verdict: Verdict::Fail,
        headline: "paper range 0.03-0.25 not reached: sweeps stop at phi ~ 0.02-0.05 (see table)"
            .into(),
        tolerance: "–".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// Stiff disordered cases of issue 5: bubble areas differing 100-fold (dry, and wet at a tiny
/// liquid fraction) and, in the full report, the 10^4-bubble dry relaxation.
pub fn stiff(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let mut body = String::new();
    let mut ok = true;
    let _ = writeln!(
        body,
        "Bidisperse Poisson-Voronoi foams (areas 1 : 100, 30 % large) and large foams, run \
through `wetfoam run` (dry: relaxation with T1s to a certified minimum; wet: decorated, one \
fixed-topology solve).\n\n| case | converged | certified | valid | iterations | max area error \
| polydispersity | time (s) | note |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut cases: Vec<(&str, &str, Vec<String>)> = vec![
        (
            "100-fold areas, dry, N = 400",
            "voronoi-dry.toml",
            vec![
                "foam.n_bubbles=400".into(),
                "foam.area_distribution=\"bidisperse\"".into(),
                "foam.ratio=100".into(),
            ],
        ),
        (
            "100-fold areas, wet phi = 0.001, N = 100",
            "voronoi-wet.toml",
            vec![
                "foam.n_bubbles=100".into(),
                "foam.area_distribution=\"bidisperse\"".into(),
                "foam.ratio=100".into(),
                "physics.phi=0.001".into(),
            ],
        ),
    ];
    if !opts.quick {
        cases.push((
            "N = 10^4, dry (tolerance 1e-11)",
            "voronoi-dry.toml",
            vec!["foam.n_bubbles=10000".into(), "solver.tolerance=1e-11".into()],
        ));
    }
    for (label, file, sets) in cases {
        let t = Instant::now();
        let out = scene_with(file, &sets).and_then(|sc| run::run(&sc));
        match out {
            Ok(o) => {
                let s = &o.summary;
                let dry = file.contains("dry");
                if dry {
                    ok &= s.converged && s.valid && s.certified_minimum;
                }
                let note = if s.converged {
                    String::new()
                } else {
                    format!("fixed topology: shortest film {:.1e} (films vanish: a wet sweep with events is needed)", s.min_film_length)
                };
                let _ = writeln!(
                    body,
                    "| {label} | {} | {} | {} | {} | {} | {:.3} | {:.2} | {note} |",
                    s.converged,
                    s.certified_minimum,
                    s.valid,
                    s.iterations,
                    super::report::e(s.max_area_error),
                    s.polydispersity,
                    t.elapsed().as_secs_f64()
                );
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(body, "| {label} | failed: {e} | | | | | | | |");
            }
        }
    }
    Section {
        name: "stiff-disordered",
        title: "Stiff disordered cases".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: "100-fold areas and large N, dry: certified minima; wet 100-fold at fixed topology: films vanish".into(),
        tolerance: "certified".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}
