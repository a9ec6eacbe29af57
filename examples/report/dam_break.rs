//! `dam_break`: the surge front of a collapsing water column against Martin & Moyce 1952 (both
//! column sizes, n² = 2) and Koshizuka & Oka 1996 (experiment; their MPS curve for comparison),
//! in non-dimensional time `T = t √(2 g / a)` and front `Z = x_front / a`.
//!
//! Setup: the quasi-2-D flume of tests/data/scenes/validation/dam_break_2d.toml (column a = 0.1 m
//! long, 2a high, tank 6a long, a slab 8 particles thick) at several resolutions `a / s`, run
//! in process with the project's defaults (`flume.rs`: Tait, the paper's distance collision
//! with the default push-out, METHOD.md sections 1-3). The front is measured as
//! tests/simulate_physics.rs does: the 99th percentile of x plus s/2 (a particle stands for a
//! cube of side s, so Z = 1 at t = 0), compared with each experiment at its points with T ≥ 1
//! (the gates' lift delays the measured start) and Z < 5 (the far wall is at Z = 6).
//!
//! Errors are absolute, in Z (units of a), RMS and max over the points; the relative RMS of
//! ΔZ/Z is given beside them. It does not model the gate, side-wall friction or air.
//!
//! Then issue 10's thin flow on a dry bed: the same front with the volume-map walls
//! ([`volume_map`]), and a shallow reservoir's levels against Ritter's solution with both wall
//! models ([`ritter`]), in one table.

use crate::flume::{self, Flume, G};
use crate::page::{keyed_rows, sig, Context, Figure, Section, Series, Style};

mod ritter;
mod solvers;
mod volume_map;

use volume_map::SolverChoice;

/// Column width a, m (2a high): dam_break_2d.toml.
const A: f64 = 0.1;
/// Compared up to this front position (the far wall is at Z = 6).
const Z_LIMIT: f64 = 5.0;
/// Compared from this time on (gate lift, README of the reference data).
const T_START: f64 = 1.0;
/// Simulated up to this T (Z ≈ 5 is reached near T ≈ 3.4).
const T_END: f64 = 4.0;
/// Sampling interval of the front in T.
const DT_SAMPLE: f64 = 0.05;

/// The reference curves: label, file, whether it is an experiment (the MPS curve is a peer's
/// simulation, plotted and tabulated but not in the headline).
const REFERENCES: [(&str, &str, bool); 4] = [
    (
        "Martin & Moyce 1952, a = 2.25 in",
        "martin_moyce_1952_front_n2_2_a2.25in.csv",
        true,
    ),
    (
        "Martin & Moyce 1952, a = 1.125 in",
        "martin_moyce_1952_front_n2_2_a1.125in.csv",
        true,
    ),
    (
        "Koshizuka & Oka 1996, experiment",
        "koshizuka_oka_1996_front_experiment.csv",
        true,
    ),
    (
        "Koshizuka & Oka 1996, MPS simulation",
        "koshizuka_oka_1996_front_MPS_numerical.csv",
        false,
    ),
];

/// A reference curve: label, file, experiment (not a simulation), its (T, Z) points.
type Reference = (&'static str, &'static str, bool, Vec<(f64, f64)>);

/// One resolution's run.
struct Run {
    a_over_s: f64,
    front: Vec<(f64, f64)>,
    stats: flume::RunStats,
}

/// The comparison of one run with one reference.
struct Score {
    points: usize,
    /// Mean ΔZ = Z_sph − Z_ref (positive: the simulated front is ahead).
    bias: f64,
    rms: f64,
    max: f64,
    rms_relative: f64,
    slope_reference: f64,
    slope_sph: f64,
    /// (ΔZ)² summed, for pooling.
    sum_sq: f64,
}

fn run_resolution(ctx: &Context, a_over_s: f64) -> Result<Run, String> {
    let s = A / a_over_s;
    let scale = (2.0 * G / A).sqrt();
    let setup = Flume {
        tank_length: 6.0 * A,
        tank_height: 3.0 * A,
        column_length: A,
        column_height: 2.0 * A,
        spacing: s,
        duration: T_END / scale,
    };
    let scratch = ctx.scratch()?;
    let mut front = Vec::new();
    let mut x = Vec::new();
    let stats = setup.run(
        scratch.path(),
        DT_SAMPLE / scale,
        None,
        |step, particles| {
            if !step.sample {
                return;
            }
            x.clear();
            x.extend(particles.position.iter().map(|p| p.x));
            // 1 % of the particles is two of the slab's front columns at a / s = 10.
            front.push((
                step.time * scale,
                crate::scene_runs::surge_front(&mut x, s) / A,
            ));
        },
    )?;
    eprintln!(
        "dam_break: a/s = {a_over_s}: {} particles, {} steps, {:.1} s",
        stats.particles, stats.steps, stats.wall_seconds
    );
    Ok(Run {
        a_over_s,
        front,
        stats,
    })
}

fn score(front: &[(f64, f64)], reference: &[(f64, f64)]) -> Option<Score> {
    let pairs: Vec<(f64, f64, f64)> = reference
        .iter()
        .filter(|(t, _)| *t >= T_START)
        .filter_map(|&(t, z)| {
            flume::interpolate(front, t)
                .filter(|zs| *zs < Z_LIMIT)
                .map(|zs| (t, z, zs))
        })
        .collect();
    if pairs.len() < 2 {
        return None;
    }
    let n = pairs.len() as f64;
    let sum_sq: f64 = pairs.iter().map(|p| (p.2 - p.1).powi(2)).sum();
    let rel_sq: f64 = pairs.iter().map(|p| ((p.2 - p.1) / p.1).powi(2)).sum();
    let slope = |pick: fn(&(f64, f64, f64)) -> f64| {
        let pts: Vec<(f64, f64)> = pairs.iter().map(|p| (p.0, pick(p))).collect();
        flume::least_squares(&pts).map_or(f64::NAN, |f| f.0)
    };
    Some(Score {
        points: pairs.len(),
        bias: pairs.iter().map(|p| p.2 - p.1).sum::<f64>() / n,
        rms: (sum_sq / n).sqrt(),
        max: pairs.iter().map(|p| (p.2 - p.1).abs()).fold(0.0, f64::max),
        rms_relative: (rel_sq / n).sqrt(),
        slope_reference: slope(|p| p.1),
        slope_sph: slope(|p| p.2),
        sum_sq,
    })
}

/// The RMS ΔZ of `front` over the points of both Martin & Moyce series pooled (the first two
/// references), `None` where neither has a point.
fn martin_moyce_rms(front: &[(f64, f64)], references: &[Reference]) -> Option<f64> {
    let (sum_sq, points) = references[..2]
        .iter()
        .filter_map(|r| score(front, &r.3))
        .fold((0.0, 0), |(s, n), sc| (s + sc.sum_sq, n + sc.points));
    (points > 0).then(|| (sum_sq / points as f64).sqrt())
}

pub fn run(ctx: &Context) -> Result<Section, String> {
    let resolutions: Vec<f64> = ctx.pick(vec![8.0, 12.0], vec![10.0, 20.0, 30.0, 40.0]);
    let mut references: Vec<Reference> = Vec::new();
    for (label, file, experiment) in REFERENCES {
        let curve = flume::reference_curve(&ctx.data(&format!("reference/{file}")))?;
        references.push((label, file, experiment, curve));
    }
    let runs: Vec<Run> = resolutions
        .iter()
        .map(|&r| run_resolution(ctx, r))
        .collect::<Result<_, _>>()?;
    // The volume-map walls at the three coarser spacings (a/s = 40 would add about twice the
    // distance run's 64 s).
    let volume_resolutions: Vec<f64> = ctx.pick(vec![8.0], vec![10.0, 20.0, 30.0]);
    let volume_runs: Vec<volume_map::FrontRun> = volume_resolutions
        .iter()
        .map(|&r| volume_map::run_resolution(ctx, r, SolverChoice::Wcsph))
        .collect::<Result<_, _>>()?;
    // DFSPH at the same spacings (issue 11), for the solvers' error against wall time.
    // A DFSPH run that breaks down is a result of the comparison, not the case's failure.
    let dfsph_runs: Vec<volume_map::DfsphRun> = volume_resolutions
        .iter()
        .map(|&r| (r, volume_map::run_resolution(ctx, r, SolverChoice::Dfsph)))
        .collect();

    // CSVs: the fronts, the references, the errors.
    let rows = keyed_rows(runs.iter().map(|r| (r.a_over_s, &r.front[..])));
    let front_csv = ctx.csv(
        "dam_break_front.csv",
        "floodsph dam-break surge front, quasi-2-D flume (column a = 0.1 m, 2a high, tank 6a, slab 8 particles thick).\n\
         a_over_s: resolution (particles across the column); T = t sqrt(2 g / a) [-]; Z = (99th percentile of x + s/2) / a [-].",
        &["a_over_s", "T", "Z"],
        &rows,
    )?;
    let mut rows = Vec::new();
    for (k, (_, _, _, curve)) in references.iter().enumerate() {
        // The simulated window only (the 2.25 in series runs on to T = 8.6, Z = 13).
        for &(t, z) in curve.iter().filter(|p| p.0 <= T_END + 0.5) {
            rows.push(vec![k as f64, t, z]);
        }
    }
    let reference_csv = ctx.csv(
        "dam_break_reference.csv",
        "Reference fronts up to T = 4.5 (the simulated window), copied from tests/data/reference/ (sources in their headers and README).\n\
         source: 0 Martin & Moyce 1952 a = 2.25 in, 1 the same a = 1.125 in, 2 Koshizuka & Oka 1996 experiment, 3 their MPS simulation.\n\
         T = t sqrt(2 g / a) [-], Z = x_front / a [-].",
        &["source", "T", "Z"],
        &rows,
    )?;

    let mut error_rows = Vec::new();
    let mut table = Vec::new();
    // Per reference: (s/a, rms) for the convergence rate.
    let mut by_reference: Vec<Vec<(f64, f64)>> = vec![Vec::new(); references.len()];
    for run in &runs {
        let st = &run.stats;
        for (k, (label, _, _, curve)) in references.iter().enumerate() {
            let Some(sc) = score(&run.front, curve) else {
                continue;
            };
            by_reference[k].push((1.0 / run.a_over_s, sc.rms));
            error_rows.push(vec![
                run.a_over_s,
                1.0 / run.a_over_s,
                k as f64,
                sc.points as f64,
                sc.bias,
                sc.rms,
                sc.max,
                sc.rms_relative,
                sc.slope_reference,
                sc.slope_sph,
                st.wall_seconds,
                st.particle_steps as f64,
                st.particles as f64,
                st.steps as f64,
            ]);
            table.push(vec![
                format!("{}", run.a_over_s),
                format!("{}", st.particles),
                (*label).to_string(),
                format!("{}", sc.points),
                format!("{:+.3}", sc.bias),
                sig(sc.rms, 2),
                sig(sc.max, 2),
                format!("{:.1} %", 100.0 * sc.rms_relative),
                format!("{:.2} / {:.2}", sc.slope_sph, sc.slope_reference),
                format!("{:.1}", st.wall_seconds),
                format!("{:.1}", st.particle_steps as f64 / 1e6),
            ]);
        }
    }
    let error_csv = ctx.csv(
        "dam_break_errors.csv",
        "floodsph dam-break front against each reference, per resolution. Points: the reference's points with T >= 1 and simulated Z < 5.\n\
         mean_dZ: mean of Z_sph - Z_ref (positive: simulated front ahead); rms_dZ, max_dZ: absolute error of Z = x/a [-]; rms_rel: RMS of dZ/Z [-]; slope_*: least-squares dZ/dT over those points;\n\
         wall_s: wall time of the run [s] (2 rayon threads, machine in the report); particle_steps: sum of particles over the steps.\n\
         source: 0 Martin & Moyce a = 2.25 in, 1 Martin & Moyce a = 1.125 in, 2 Koshizuka & Oka experiment, 3 Koshizuka & Oka MPS.",
        &[
            "a_over_s",
            "s_over_a",
            "source",
            "points",
            "mean_dZ",
            "rms_dZ",
            "max_dZ",
            "rms_rel",
            "slope_reference",
            "slope_sph",
            "wall_s",
            "particle_steps",
            "particles",
            "steps",
        ],
        &error_rows,
    )?;

    // Self-convergence: the difference of Z(T) to the finest run, over the finest run's samples
    // with T >= 1 and Z < 5 (the numerical error, without the experiments' own scatter).
    let finest = runs.last().ok_or("no resolution ran")?;
    let mut self_rows = Vec::new();
    for run in &runs[..runs.len() - 1] {
        let diffs: Vec<f64> = finest
            .front
            .iter()
            .filter(|(t, z)| *t >= T_START && *z < Z_LIMIT)
            .filter_map(|&(t, z)| flume::interpolate(&run.front, t).map(|zc| zc - z))
            .collect();
        if diffs.is_empty() {
            continue;
        }
        let rms = (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt();
        self_rows.push(vec![run.a_over_s, 1.0 / run.a_over_s, rms]);
    }
    let self_csv = ctx.csv(
        "dam_break_self_convergence.csv",
        &format!(
            "RMS difference of the front Z(T) to the finest run (a/s = {}) over its samples with T >= 1 and Z < 5 [-].",
            finest.a_over_s
        ),
        &["a_over_s", "s_over_a", "rms_dZ_to_finest"],
        &self_rows,
    )?;
    let self_rate =
        flume::convergence_rate(&self_rows.iter().map(|r| (r[1], r[2])).collect::<Vec<_>>());

    let mut section =
        Section::new("Dam break: surge front (Martin & Moyce 1952, Koshizuka & Oka 1996)");
    let scene = &finest.stats.scene;
    let c = scene.physics.equation_of_state.speed_of_sound();
    let collision = scene.collision.ok_or("no collision block")?;
    section.text(format!(
        "A water column a = 0.1 m wide and 2a high (Martin & Moyce's n² = 2) collapses at t = 0 in a \
         closed tank 6a long, one slab of 8 particles thick (the quasi-2-D flume of \
         `tests/data/scenes/validation/dam_break_2d.toml`, side walls included). Resolutions a/s = {}; \
         every other value is the scene default a user gets: h = 2s, Tait with c = 10 √(2g·2a) = {c:.1} m/s, \
         α = {}, adaptive time step, and the paper's distance collision (d = h, c_R = {}, push-out \
         spring c = 2g/d) on the tank walls, which here are the exact analytic box \
         (`collision::shapes::AabbField`) rather than the nearest-face grid. The front is the 99th \
         percentile of the particles' x plus s/2, as in `tests/simulate_physics.rs`, sampled every \
         ΔT = {DT_SAMPLE}. Each reference point with T ≥ {T_START} and simulated Z < {Z_LIMIT} is \
         compared with the simulated front interpolated at its T: the errors below are **absolute, in \
         Z = x/a** (RMS and max over those points), with the RMS of the relative error ΔZ/Z beside them; \
         the slope columns are the least-squares front speed dZ/dT, simulated / reference, over the \
         same points.",
        flume::list(&resolutions),
        scene.physics.artificial_viscosity,
        collision.restitution,
    ));
    section.table(
        &[
            "a/s",
            "particles",
            "reference",
            "points",
            "mean ΔZ",
            "RMS ΔZ",
            "max |ΔZ|",
            "RMS ΔZ/Z",
            "dZ/dT SPH / ref",
            "wall s",
            "M particle-steps",
        ],
        table,
    );
    let mut rates = Vec::new();
    for (k, (label, _, _, _)) in references.iter().enumerate() {
        let rate = flume::convergence_rate(&by_reference[k]);
        rates.push(format!(
            "{label}: {}",
            rate.map_or("n/a".into(), |r| format!("{r:.2}"))
        ));
    }
    section.text(format!(
        "Convergence rate, the slope of ln(RMS ΔZ) against ln(s/a) over the resolutions: {}. \
         Against the finest run itself (the numerical error alone, without the experiments' scatter), \
         the RMS difference of Z(T) is {} for a/s = {}, a rate of {}.",
        rates.join("; "),
        self_rows
            .iter()
            .map(|r| sig(r[2], 2))
            .collect::<Vec<_>>()
            .join(", "),
        self_rows
            .iter()
            .map(|r| format!("{}", r[0]))
            .collect::<Vec<_>>()
            .join(", "),
        self_rate.map_or("n/a (fewer than two coarser runs)".into(), |r| format!("{r:.2}")),
    ));

    let rows = keyed_rows(volume_runs.iter().map(|r| (r.a_over_s, &r.front[..])));
    let volume_csv = ctx.csv(
        "dam_break_front_volume_map.csv",
        "The front of dam_break_front.csv with the volume-map walls (box_tank::run_with_grid), sampled at the first step on or past each 0.05 in T.\n\
         a_over_s: resolution; T = t sqrt(2 g / a) [-]; Z = (99th percentile of x + s/2) / a [-].",
        &["a_over_s", "T", "Z"],
        &rows,
    )?;
    let mut front_fig = Figure::new(
        "dam_break_front.png",
        "Dam-break surge front Z(T)",
        "T = t √(2g/a)",
        "Z = x_front / a",
    )
    .caption(
        "Simulated fronts (lines, one per resolution a/s; with the volume-map walls, lines with \
         points) against Martin & Moyce 1952 (both column sizes) and Koshizuka & Oka 1996 \
         (points); Koshizuka & Oka's MPS simulation dashed. Compared for T ≥ 1 and Z < 5.",
    );
    // The distance method's fronts (lines), the volume-map walls' (lines with points).
    let curves = runs
        .iter()
        .map(|r| (&front_csv, "floodsph", Style::Line, r.a_over_s))
        .chain(volume_runs.iter().map(|r| {
            (
                &volume_csv,
                "floodsph volume-map walls,",
                Style::LinePoints,
                r.a_over_s,
            )
        }));
    for (csv, label, style, a_over_s) in curves {
        front_fig = front_fig.series(
            Series::new(csv, "T", "Z", &format!("{label} a/s = {a_over_s}"), style)
                .filter("a_over_s", a_over_s),
        );
    }
    for (k, (label, _, experiment, _)) in references.iter().enumerate() {
        let style = if *experiment {
            Style::Points
        } else {
            Style::Dashed
        };
        front_fig = front_fig
            .series(Series::new(&reference_csv, "T", "Z", label, style).filter("source", k as f64));
    }
    section.figure(front_fig);

    let mut speed_fig = Figure::new(
        "dam_break_speed_error.png",
        "Dam-break front: error against wall time",
        "wall time of the run, s",
        "RMS |ΔZ| over the reference points",
    )
    .log_log()
    .caption(
        "The speed-error curve: each point is one resolution (a/s increasing to the right), its RMS \
         front error against one reference and its wall time; the dashed curve is the difference to \
         the finest run (numerical error alone), plotted at the coarser runs' wall times.",
    );
    for (k, (label, _, experiment, _)) in references.iter().enumerate() {
        if *experiment {
            speed_fig = speed_fig.series(
                Series::new(&error_csv, "wall_s", "rms_dZ", label, Style::LinePoints)
                    .filter("source", k as f64),
            );
        }
    }
    // The self-convergence at the wall times of the coarser runs.
    let mut self_speed = Vec::new();
    for row in &self_rows {
        if let Some(run) = runs.iter().find(|r| r.a_over_s == row[0]) {
            self_speed.push(vec![row[0], run.stats.wall_seconds, row[2]]);
        }
    }
    let self_speed_csv = ctx.csv(
        "dam_break_self_speed.csv",
        "The self-convergence of dam_break_self_convergence.csv against each coarser run's wall time [s].",
        &["a_over_s", "wall_s", "rms_dZ_to_finest"],
        &self_speed,
    )?;
    speed_fig = speed_fig.series(Series::new(
        &self_speed_csv,
        "wall_s",
        "rms_dZ_to_finest",
        "difference to the finest run",
        Style::Dashed,
    ));
    section.figure(speed_fig);
    let _ = self_csv;
    solvers::compare(ctx, (&volume_runs, &dfsph_runs), &references, &mut section)?;

    // Headline: the finest run against both Martin & Moyce series, pooled.
    if let Some(rms) = martin_moyce_rms(&finest.front, &references) {
        section.headline(
            format!(
                "Dam-break front vs Martin & Moyce 1952 (both sizes, T ≥ 1), a/s = {}",
                finest.a_over_s
            ),
            format!(
                "RMS ΔZ = {} (Z = x/a), {:.1} s wall, {} particles",
                sig(rms, 2),
                finest.stats.wall_seconds,
                finest.stats.particles
            ),
        );
    }
    section.text(explanation(&runs, &references, self_rate));

    let fronts: Vec<ritter::Front> = runs
        .iter()
        .map(|r| (0, r.a_over_s, &r.front, r.stats.wall_seconds))
        .chain(
            volume_runs
                .iter()
                .map(|r| (1, r.a_over_s, &r.front, r.wall)),
        )
        .map(|(method, a_over_s, front, wall)| ritter::Front {
            method,
            a_over_s,
            rms: martin_moyce_rms(front, &references).unwrap_or(f64::NAN),
            wall,
        })
        .collect();
    // The Ritter flume (2.5 times the column's particles at a spacing, about twice the steps) at
    // the two coarser of the same spacings: a/s = 30 would add some 300 s of wall time.
    let ritter_resolutions = ctx.pick(vec![8.0], vec![10.0, 20.0]);
    ritter::run(ctx, &ritter_resolutions, &fronts, &mut section)?;
    Ok(section)
}

/// Where the error comes from, with this run's numbers.
fn explanation(runs: &[Run], references: &[Reference], self_rate: Option<f64>) -> String {
    // The experiments' own spread: their front speeds over T >= 1 (up to Z = 5).
    let slopes: Vec<f64> = references
        .iter()
        .filter(|r| r.2)
        .filter_map(|r| {
            let pts: Vec<(f64, f64)> =
                r.3.iter()
                    .copied()
                    .filter(|(t, z)| *t >= T_START && *z < Z_LIMIT)
                    .collect();
            flume::least_squares(&pts).map(|f| f.0)
        })
        .collect();
    let low = slopes.iter().copied().fold(f64::MAX, f64::min);
    let high = slopes.iter().copied().fold(f64::MIN, f64::max);
    let (coarsest, finest) = (&runs[0], &runs[runs.len() - 1]);
    let bias =
        |run: &Run, k: usize| score(&run.front, &references[k].3).map_or(f64::NAN, |s| s.bias);
    let max_compression = runs
        .iter()
        .map(|r| r.stats.max_compression)
        .fold(0.0, f64::max);
    let (a0, a1) = (coarsest.a_over_s, finest.a_over_s);
    format!(
        "Where the error comes from. (1) Resolution: the simulated front runs ahead of Martin & \
         Moyce (mean ΔZ against a = 2.25 in: {:+.3} at a/s = {a0}, {:+.3} at a/s = {a1}) and the \
         lead shrinks about as fast as the numerical error itself (rate {} against the finest run): \
         at the coarse resolutions the error is the discretisation's. A likely part of it is the \
         wall model: the column starts s/2 off the back wall and the floor, and the push-out band \
         d = h = 2s pushes it off them by up to 1.5s, a lead of order 1.5 s/a in Z that vanishes at \
         first order; the coarse front is ahead from the first instants (Z = {:.3} at T = 0.6 for \
         a/s = {a0}, {:.3} for a/s = {a1}), before the experiments are compared. (2) The experiments disagree with each other: their front speeds \
         dZ/dT over T ≥ 1 and Z < 5 range from {low:.2} to {high:.2} ({:.0} % spread); Koshizuka & \
         Oka's front is the slowest, so against it the error levels off (mean ΔZ {:+.3} at a/s = \
         {a1}) instead of converging, and their MPS simulation, an instantaneous release, is ahead \
         of both experiments (mean ΔZ of floodsph against it {:+.3} at a/s = {a1}). (3) The gate: the \
         measured columns were released by lifting a gate in finite time, so the measured fronts \
         start late; comparing from T = 1 leaves the start out, not the delay it left behind. \
         Martin & Moyce's two column sizes also differ by scale effects (surface tension, the gate) \
         that a Froude-scaled simulation cannot have. (4) The quasi-2-D flume: the slab is 8 \
         particles thick with the push-out band on both side walls, so half of it feels a wall; the \
         walls are frictionless (no boundary particles, no no-slip), and the fluid next to them \
         lacks the kernel's half behind the wall. (5) WCSPH: with c = 10 √(2gH) the fluid compresses \
         by up to {:.1} % (max over the runs), the tip sheds droplets (hence the 99th percentile, \
         which puts the front up to a spacing behind the foremost particle) and the artificial \
         viscosity acts on the thin tip. The finest run (a/s = {a1}, {} particles) took {:.1} s for \
         {:.1} M particle-steps ({:.2} M particle-steps/s).",
        bias(coarsest, 0),
        bias(finest, 0),
        self_rate.map_or("n/a".into(), |r| format!("{r:.2}")),
        flume::interpolate(&coarsest.front, 0.6).unwrap_or(f64::NAN),
        flume::interpolate(&finest.front, 0.6).unwrap_or(f64::NAN),
        100.0 * (high - low) / low,
        bias(finest, 2),
        bias(finest, 3),
        100.0 * max_compression,
        finest.stats.particles,
        finest.stats.wall_seconds,
        finest.stats.particle_steps as f64 / 1e6,
        finest.stats.particle_steps as f64 / 1e6 / finest.stats.wall_seconds.max(1e-9),
    )
}
