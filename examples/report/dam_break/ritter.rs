//! Thin flow on a dry bed (issue 10): a shallow reservoir released at t = 0 onto a dry flume,
//! its water level at four gauges against Ritter's 1892 shallow-water solution
//! (tests/data/reference/ritter_1892_dry_bed_similarity.csv), with the distance method and with
//! the volume-map walls, beside the parent case's Martin & Moyce front with both.
//!
//! Setup: a reservoir h0 = 0.1 m deep (= the parent's column width a, so that both share the
//! spacings s) and 5 h0 long at the back wall of a closed quasi-2-D tank 20 h0 long, 2 h0 high,
//! one slab 8 particles thick, run by `simulation::run` ([`Tank`]: the scene default for every
//! value but the geometry, the spacing, the wall model and the gauges; one grid with the volume
//! map serves both wall models). Level gauges (`[[gauge]] kind = "level"`, the depth from the
//! fluid fraction's 1/2 down to the model's floor) mid-slab at ξ = (x − x_dam)/h0 = −2, 0, 2, 4,
//! sampled every step and averaged over bins of ΔT = 0.05 in T = t √(g/h0). Ritter's depth at a
//! gauge is `h/h0 = f(ξ/T)` from the reference file (1 upstream of the rarefaction, 0 beyond the
//! front).
//!
//! "The middle of the wave": T ∈ [3, 7] and −1 ≤ ξ/T ≤ 1. From T = 3 on the collapse's vertical
//! accelerations have decayed enough for shallow water (the level at the dam falls from h0 to
//! near Ritter's 4 h0/9 over the first T ≈ 2-3: dam_break_ritter_level.csv); up to T = 7 no reflection has reached a gauge (the rarefaction's head meets the
//! back wall at T = 5, and the C+ characteristic reflected there reaches ξ = −2 at T ≈ 7.7, the
//! dam at T ≈ 9.2); ξ/T ≤ 1 keeps Ritter's depth at or above h0/9, away from the tip, where
//! shallow water does not hold (the reference data's README) and a level is a particle or two.
//!
//! Not here: the intersection method; the volume-map walls' `friction` (no-slip, their default):
//! run by hand on tests/data/scenes/validation/ritter_dry_bed.toml (h0/s = 8) with `friction =
//! 0`, the levels at ξ = −2, 0, 2 over the window are the same to 0.1 % of h0, so the report
//! keeps the default.

use super::A;
use crate::flume::{self, G, SLAB_PARTICLES};
use crate::gauged_tank::{bin_means, GaugeRun, Tank};
use crate::page::{sig, Context, Figure, Section, Series, Style};
use floodsph::geometry::Vec3;

/// Reservoir depth h0, m: the parent's a, so that the spacings s = h0/n are the front runs'.
const H0: f64 = A;
/// Reservoir length, tank length and height, in h0.
const RESERVOIR: f64 = 5.0;
const TANK_LENGTH: f64 = 20.0;
const TANK_HEIGHT: f64 = 2.0;
/// The gauges' ξ = (x − x_dam) / h0.
const GAUGES: [f64; 4] = [-2.0, 0.0, 2.0, 4.0];
/// Compared over T = t √(g/h0) in this window (module doc).
const WINDOW: (f64, f64) = (3.0, 7.0);
/// ... and where Ritter's X = ξ/T lies in this range (module doc).
const X_RANGE: (f64, f64) = (-1.0, 1.0);
/// Bin width in T (a step is ΔT ≈ 0.002-0.006: the bins average out the gauge's flicker as a
/// particle crosses the fluid fraction's 1/2).
const BIN: f64 = 0.05;
/// The two wall models, as `collision.method` spells them.
const METHODS: [&str; 2] = ["distance", "volume-map"];

/// One run: a wall model at a resolution.
struct LevelRun {
    method: usize,
    h0_over_s: f64,
    /// What `simulation::run` gave (its wall seconds: the steps, gauges and frames; the time of
    /// a blow-up in s).
    run: GaugeRun,
    /// Per gauge, `(T at the bin centre, binned level / h0)`.
    signal: Vec<Vec<(f64, f64)>>,
    /// Per gauge, the RMS and mean of level/h0 − Ritter's over the compared bins, and their
    /// count.
    rms: Vec<f64>,
    bias: Vec<f64>,
    points: Vec<usize>,
}

/// The gauges' ξ, separated by `separator`.
fn gauge_list(separator: &str) -> String {
    GAUGES.map(|x| format!("{x}")).join(separator)
}

/// Ritter's h/h0 at X = ξ/T (`curve`: the reference's `(X, h/h0)`).
fn ritter(curve: &[(f64, f64)], x: f64) -> f64 {
    match flume::interpolate(curve, x) {
        Some(h) => h,
        None if x < 0.0 => 1.0,
        None => 0.0,
    }
}

/// The bins of `signal` (gauge at `xi`) that are compared, as `(T, simulated, Ritter)`.
fn compared(curve: &[(f64, f64)], xi: f64, signal: &[(f64, f64)]) -> Vec<(f64, f64, f64)> {
    signal
        .iter()
        .filter(|(t, _)| *t >= WINDOW.0 && *t <= WINDOW.1)
        .filter(|(t, _)| (X_RANGE.0..=X_RANGE.1).contains(&(xi / t)))
        .map(|&(t, h)| (t, h, ritter(curve, xi / t)))
        .collect()
}

/// The `curve` column of the level CSV: run `run`'s gauge `gauge` (the plotter filters on one
/// column).
fn curve_key(run: usize, gauge: usize) -> f64 {
    (100 * run + gauge) as f64
}

/// Both wall models at `h0 / s = h0_over_s`, over one grid.
fn run_resolution(
    ctx: &Context,
    h0_over_s: f64,
    curve: &[(f64, f64)],
) -> Result<Vec<LevelRun>, String> {
    let s = H0 / h0_over_s;
    let scale = (G / H0).sqrt();
    let width = SLAB_PARTICLES * s;
    let dam = RESERVOIR * H0;
    let tank = Tank {
        size: Vec3::new(TANK_LENGTH * H0, width, TANK_HEIGHT * H0),
        column: Vec3::new(dam, width, H0),
        spacing: s,
        duration: WINDOW.1 / scale,
        gauges: Vec::new(),
        levels: GAUGES
            .iter()
            .enumerate()
            .map(|(k, xi)| (format!("level{k}"), [dam + xi * H0, 0.5 * width]))
            .collect(),
    };
    let scratch = ctx.scratch()?;
    tank.prepare(
        scratch.path(),
        "closed box tank of the report's Ritter flume",
    )?;
    let mut runs = Vec::new();
    for (method, name) in METHODS.iter().enumerate() {
        let run = tank.run(scratch.path(), name)?;
        let tau: Vec<f64> = run.time.iter().map(|t| t * scale).collect();
        let signal: Vec<Vec<(f64, f64)>> = run
            .level
            .iter()
            .map(|l| {
                let depth: Vec<f64> = l.iter().map(|d| d / H0).collect();
                bin_means(&tau, &depth, BIN)
            })
            .collect();
        let (mut rms, mut bias, mut points) = (Vec::new(), Vec::new(), Vec::new());
        for (xi, sig) in GAUGES.iter().zip(&signal) {
            let pairs = compared(curve, *xi, sig);
            let n = pairs.len().max(1) as f64;
            let d: Vec<f64> = pairs.iter().map(|p| p.1 - p.2).collect();
            rms.push((d.iter().map(|e| e * e).sum::<f64>() / n).sqrt());
            bias.push(d.iter().sum::<f64>() / n);
            points.push(pairs.len());
        }
        eprintln!(
            "dam_break: Ritter {name} h0/s = {h0_over_s}: {} particles, {} steps, {:.1} s",
            run.particles, run.steps, run.wall
        );
        runs.push(LevelRun {
            method,
            h0_over_s,
            run,
            signal,
            rms,
            bias,
            points,
        });
    }
    Ok(runs)
}

/// A Martin & Moyce front run, for the table beside the levels: wall model (index into
/// [`METHODS`]), a/s, RMS ΔZ over both series, wall seconds.
pub struct Front {
    pub method: usize,
    pub a_over_s: f64,
    pub rms: f64,
    pub wall: f64,
}

/// Runs the Ritter flume at `resolutions` with both wall models and adds the comparison, with
/// the Martin & Moyce `fronts`, to `section`.
pub fn run(
    ctx: &Context,
    resolutions: &[f64],
    fronts: &[Front],
    section: &mut Section,
) -> Result<(), String> {
    let curve = flume::reference_curve(&ctx.data("reference/ritter_1892_dry_bed_similarity.csv"))?;
    let mut runs = Vec::new();
    for &r in resolutions {
        runs.extend(run_resolution(ctx, r, &curve)?);
    }

    // CSVs: the binned levels, Ritter's at the same bins, the errors.
    let mut rows = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        for (k, sig) in run.signal.iter().enumerate() {
            for &(t, h) in sig {
                rows.push(vec![
                    curve_key(i, k),
                    run.method as f64,
                    run.h0_over_s,
                    k as f64,
                    t,
                    h,
                ]);
            }
        }
    }
    // Ritter's depth at the bins' centres, as one more run (method -1).
    for (k, xi) in GAUGES.iter().enumerate() {
        for j in 1..=(WINDOW.1 / BIN).round() as usize {
            let t = (j as f64 - 0.5) * BIN;
            let key = curve_key(runs.len(), k);
            rows.push(vec![key, -1.0, 0.0, k as f64, t, ritter(&curve, xi / t)]);
        }
    }
    let level_csv = ctx.csv(
        "dam_break_ritter_level.csv",
        "floodsph thin flow on a dry bed: reservoir h0 = 0.1 m deep, 5 h0 long, quasi-2-D tank 20 h0 x 2 h0, slab 8 particles thick.\n\
         Level gauges (kind = \"level\") mid-slab at xi = (x - x_dam)/h0 = -2, 0, 2, 4 (gauge 0-3), every step, averaged over bins of 0.05 in T;\n\
         beside them (method -1) Ritter 1892's h/h0 = f(xi / T) at the bin centres, from tests/data/reference/ritter_1892_dry_bed_similarity.csv.\n\
         curve: 100 x run + gauge (one curve of a plot); method: 0 distance, 1 volume-map, -1 Ritter; h0_over_s: resolution (0 for Ritter);\n\
         T = t sqrt(g / h0) at the bin centre [-]; level_over_h0 [-].",
        &["curve", "method", "h0_over_s", "gauge", "T", "level_over_h0"],
        &rows,
    )?;
    let error_rows: Vec<Vec<f64>> = runs
        .iter()
        .flat_map(|r| {
            (0..GAUGES.len()).map(move |k| {
                vec![
                    r.method as f64,
                    r.h0_over_s,
                    GAUGES[k],
                    r.points[k] as f64,
                    r.bias[k],
                    r.rms[k],
                    r.run.wall,
                    r.run.particles as f64,
                    r.run.steps as f64,
                ]
            })
        })
        .collect();
    ctx.csv(
        "dam_break_ritter_errors.csv",
        "floodsph levels against Ritter 1892 over T in [3, 7] with -1 <= xi/T <= 1, per run and gauge.\n\
         method: 0 distance, 1 volume-map; xi: gauge position (x - x_dam)/h0; points: compared bins; mean, rms: of level/h0 - Ritter's h/h0 [-];\n\
         wall_s: wall time of simulation::run [s].",
        &[
            "method",
            "h0_over_s",
            "xi",
            "points",
            "mean",
            "rms",
            "wall_s",
            "particles",
            "steps",
        ],
        &error_rows,
    )?;

    section.text(format!(
        "**Thin flow on a dry bed: Ritter's solution, and the front with the walls that carry \
         pressure.** A reservoir h0 = {H0} m deep (the column width a above, so that the \
         spacings are the same) and {RESERVOIR} h0 long at the back wall of a closed tank \
         {TANK_LENGTH} h0 long, {TANK_HEIGHT} h0 high, one slab of 8 particles thick, released at \
         t = 0 onto the dry floor and run by `simulation::run` with each wall model: the \
         distance method as above (here through the nearest-face grid) and the volume-map walls \
         (`collision.method = \"volume-map\"`, Bender et al. 2019, with the scene defaults that \
         come with them: continuity density with δ-SPH, the lattice gradient correction, \
         no-slip walls), over one grid (cell h/2, band h, the volume map for h). Level gauges \
         (`[[gauge]] kind = \"level\"`: the depth from where the fluid fraction reaches 1/2 \
         down to the floor) mid-slab at ξ = (x − x_dam)/h0 = {}, every step, binned over \
         ΔT = {BIN}, T = t √(g/h0). Compared with Ritter's depth h/h0 = (2 − ξ/T)²/9 \
         (`ritter_1892_dry_bed_similarity.csv`) over the middle of the wave: T ∈ [{}, {}] \
         (after the collapse's vertical accelerations, before the rarefaction reflected at the \
         back wall reaches a gauge) where −1 ≤ ξ/T ≤ 1 (depth at least h0/9, away from the \
         tip). The Martin & Moyce column (as above, T ≥ {} and Z < {}) is run with the \
         volume-map walls too, by `box_tank::run_with_grid` (the steps of `simulate`, the front \
         read after every step); its RMS ΔZ is over both column sizes' points pooled, as the \
         headline. Errors of the level are RMS over the compared bins, in % of h0.",
        gauge_list(", "),
        WINDOW.0,
        WINDOW.1,
        super::T_START,
        super::Z_LIMIT,
    ));
    // The table: a row per wall model and spacing, levels and front side by side.
    let mut spacings: Vec<f64> = resolutions
        .iter()
        .copied()
        .chain(fronts.iter().map(|f| f.a_over_s))
        .collect();
    spacings.sort_by(f64::total_cmp);
    spacings.dedup();
    let mut table = Vec::new();
    for (method, name) in METHODS.iter().enumerate() {
        for &n in &spacings {
            let level = runs.iter().find(|r| r.method == method && r.h0_over_s == n);
            let front = fronts
                .iter()
                .find(|f| f.method == method && f.a_over_s == n);
            if level.is_none() && front.is_none() {
                continue;
            }
            let mut cells = vec![(*name).to_string(), format!("{} ({})", sig(H0 / n, 3), n)];
            match level {
                Some(r) => {
                    cells.extend(r.rms.iter().map(|e| format!("{:.1}", 100.0 * e)));
                    if let Some((t, reason)) = &r.run.blow_up {
                        let t = t * (G / H0).sqrt();
                        cells[0]
                            .push_str(&format!(" (Ritter run blew up at T = {t:.2}: {reason})"));
                    }
                }
                None => cells.extend(GAUGES.iter().map(|_| "–".to_string())),
            }
            cells.push(front.map_or("–".into(), |f| sig(f.rms, 2)));
            cells.push(level.map_or("–".into(), |r| format!("{:.1}", r.run.wall)));
            cells.push(front.map_or("–".into(), |f| format!("{:.1}", f.wall)));
            table.push(cells);
        }
    }
    let gauge_headers: Vec<String> = GAUGES
        .iter()
        .map(|x| format!("level RMS ξ = {x}, % h0"))
        .collect();
    let mut header = vec!["walls", "s, m (h0/s = a/s)"];
    header.extend(gauge_headers.iter().map(String::as_str));
    header.extend([
        "front RMS ΔZ vs Martin & Moyce",
        "Ritter run wall s",
        "front run wall s",
    ]);
    section.table(&header, table);
    section.text(verdict(&runs, fronts));

    let finest = resolutions.last().copied().unwrap_or(f64::NAN);
    let mut fig = Figure::new(
        "dam_break_ritter_level.png",
        "Thin flow on a dry bed: level at the gauges against Ritter",
        "T = t √(g/h0)",
        "level / h0",
    )
    .caption(&format!(
        "Level gauges at ξ = {} (one colour each) at h0/s = {finest}: distance method (points), \
         volume-map walls (lines), Ritter 1892 (dashed). Compared over T ∈ [{}, {}] where \
         −1 ≤ ξ/T ≤ 1.",
        gauge_list(", "),
        WINDOW.0,
        WINDOW.1,
    ));
    // The finest runs' gauges, then Ritter's depth at them.
    let mut curves = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        if run.h0_over_s == finest {
            for (k, xi) in GAUGES.iter().enumerate() {
                let label = format!("floodsph {}, ξ = {xi}", METHODS[run.method]);
                let style = [Style::Points, Style::Line][run.method];
                curves.push((curve_key(i, k), label, style, k));
            }
        }
    }
    for (k, xi) in GAUGES.iter().enumerate() {
        let label = format!("Ritter, ξ = {xi}");
        curves.push((curve_key(runs.len(), k), label, Style::Dashed, k));
    }
    for (key, label, style, k) in curves {
        fig = fig.series(
            Series::new(&level_csv, "T", "level_over_h0", &label, style)
                .filter("curve", key)
                .color(k),
        );
    }
    section.figure(fig);
    headlines(&runs, fronts, section);
    Ok(())
}

/// The comparison in words, with this run's numbers.
fn verdict(runs: &[LevelRun], fronts: &[Front]) -> String {
    let mut parts = Vec::new();
    let pairs: Vec<(&LevelRun, &LevelRun)> = runs
        .iter()
        .filter(|r| r.method == 0)
        .filter_map(|d| {
            runs.iter()
                .find(|v| v.method == 1 && v.h0_over_s == d.h0_over_s)
                .map(|v| (d, v))
        })
        .collect();
    let total = pairs.len() * GAUGES.len();
    let better = pairs
        .iter()
        .flat_map(|(d, v)| (0..GAUGES.len()).map(move |k| v.rms[k] < d.rms[k]))
        .filter(|&b| b)
        .count();
    parts.push(format!(
        "The volume-map walls' level is the closer to Ritter's at {better} of the {total} \
         gauge-resolution pairs."
    ));
    if let Some((d, v)) = pairs.last() {
        let bias = |r: &LevelRun| {
            r.bias
                .iter()
                .zip(GAUGES)
                .map(|(b, x)| format!("{:+.1} % at ξ = {x}", 100.0 * b))
                .collect::<Vec<_>>()
                .join(", ")
        };
        // The volume-map run's worst gauge, and how it was at the coarsest spacing.
        let k = (0..GAUGES.len())
            .max_by(|&a, &b| v.rms[a].total_cmp(&v.rms[b]))
            .unwrap_or(0);
        let coarser = match pairs.first() {
            Some((_, c)) if c.h0_over_s != v.h0_over_s => {
                format!(
                    ", against {:.1} % at h0/s = {}",
                    100.0 * c.rms[k],
                    c.h0_over_s
                )
            }
            _ => String::new(),
        };
        parts.push(format!(
            "At h0/s = {n}, the mean level error (simulated − Ritter, % of h0) is {} with the \
             distance method and {} with the volume-map walls; the volume-map run took {:.1} × \
             the distance run's wall time. The distance method's level stands high at every \
             gauge, upstream of the wave too: a likely cause is its push-out band d = h = 2s, \
             which holds the water up to 1.5 s off the floor (1.5 s/h0 = {:.1} % of h0 here), a \
             lift in proportion to s. The volume-map walls put the \
             floor into the SPH sums instead, so the water rests on it: where the wave is thin \
             (ξ = 4, Ritter's depth over the window h0/9 to {:.2} h0, {:.1} to {:.1} spacings \
             here) its RMS error is {:.1} % of h0. Its largest is at ξ = {worst}: {:.1} % \
             (mean {:+.1} %){}; the walls' friction does not change it (`friction = 0` gave the \
             same levels at h0/s = 8, run by hand: the module doc of \
             `examples/report/dam_break/ritter.rs`).",
            bias(d),
            bias(v),
            v.run.wall / d.run.wall,
            150.0 / d.h0_over_s,
            (2.0 - GAUGES[3] / WINDOW.1).powi(2) / 9.0,
            d.h0_over_s / 9.0,
            d.h0_over_s * (2.0 - GAUGES[3] / WINDOW.1).powi(2) / 9.0,
            100.0 * v.rms[3],
            100.0 * v.rms[k],
            100.0 * v.bias[k],
            coarser,
            n = d.h0_over_s,
            worst = GAUGES[k],
        ));
    }
    let front_pairs: Vec<String> = fronts
        .iter()
        .filter(|f| f.method == 1)
        .filter_map(|v| {
            fronts
                .iter()
                .find(|d| d.method == 0 && d.a_over_s == v.a_over_s)
                .map(|d| {
                    format!(
                        "a/s = {}: {} against {} ({:.1} × the wall time)",
                        v.a_over_s,
                        sig(v.rms, 2),
                        sig(d.rms, 2),
                        v.wall / d.wall
                    )
                })
        })
        .collect();
    parts.push(format!(
        "The Martin & Moyce front's RMS ΔZ (both sizes pooled), volume-map walls against the \
         distance method: {}.",
        front_pairs.join("; ")
    ));
    parts.join(" ")
}

/// The finest runs' numbers for the summary at the top of the report.
fn headlines(runs: &[LevelRun], fronts: &[Front], section: &mut Section) {
    if let Some(last) = runs.last() {
        let n = last.h0_over_s;
        let cells: Vec<String> = METHODS
            .iter()
            .enumerate()
            .filter_map(|(m, name)| {
                let r = runs.iter().find(|r| r.method == m && r.h0_over_s == n)?;
                let rms: Vec<String> = r.rms.iter().map(|e| format!("{:.1}", 100.0 * e)).collect();
                Some(format!(
                    "{name} {} % ({:.1} s)",
                    rms.join(" / "),
                    r.run.wall
                ))
            })
            .collect();
        section.headline(
            format!(
                "Thin flow on a dry bed vs Ritter 1892, level RMS at ξ = {} (% of h0), h0/s = {n}",
                gauge_list(" / ")
            ),
            cells.join("; "),
        );
    }
    if let Some(v) = fronts.iter().rfind(|f| f.method == 1) {
        section.headline(
            format!(
                "Dam-break front vs Martin & Moyce 1952, volume-map walls, a/s = {}",
                v.a_over_s
            ),
            format!("RMS ΔZ = {} (Z = x/a), {:.1} s wall", sig(v.rms, 2), v.wall),
        );
    }
}
