//! `default_scene`: the bundled city flood (`scenes/city/flood.toml`, what `make demo` runs) at
//! three particle spacings, the default 0.6 m among them: how fast, and how much the answer moves
//! with resolution.
//!
//! Speed: wall time, particle-steps per second, simulated seconds per wall second. Exact checks:
//! no particle inside a building or under the ground at any frame (counted with the driver's own
//! `count_inside`), mass lost only through the domain's edges. Resolution: the flood front (99th
//! percentile of x plus s/2, the surge runs east), the flooded area and the water-depth map, each against
//! the finest run. The depth of a 2 m × 2 m ground cell is the volume of its particles over the
//! cell's area (`N s³ / A`: each lattice particle stands for `s³` of water), which unlike the
//! top particle's height does not change with the spacing for the same water.
//!
//! What it does not do: there is no measured flood of this city, so this is a self-convergence
//! estimate of the discretisation error (the finest run as reference), not a validation; the
//! validation against experiments is in the dam-break and hydrostatic sections.

use crate::page::{power_law_exponent, sig, Context, Figure, Section, Series, Style};
use crate::scene_runs::{self, surge_front};
use floodsph::frames::{frame_path, list_frames, read_frame};
use floodsph::geometry::Vec3;
use floodsph::scene::Scene;
use floodsph::simulation::{self, setup, RunOptions, RunSummary};
use std::path::Path;

/// The bundled default scene.
const SCENE: &str = "scenes/city/flood.toml";
/// Ground cells of the depth map, m.
const CELL: f64 = 2.0;
/// The city's ground, m (scenes/city/flood.toml).
const GROUND: [f64; 2] = [170.0, 120.0];
/// A cell is flooded above this depth, m.
const WET: f64 = 0.05;

/// One frame of one run, reduced.
struct FrameSummary {
    time: f64,
    front: f64,
    area: f64,
    inside: usize,
    depth: Vec<f64>,
}

struct Run {
    spacing: f64,
    summary: RunSummary,
    frames: Vec<FrameSummary>,
}

fn cells() -> (usize, usize) {
    (
        (GROUND[0] / CELL).ceil() as usize,
        (GROUND[1] / CELL).ceil() as usize,
    )
}

/// Adds a particle's volume to the depth map, spread over the cells its `s × s` footprint
/// overlaps (by area): binning centres instead would alias (a 2 m cell holds one or two columns
/// of a 1.2 m lattice, so its depth would jump by a factor 2 from cell to cell).
fn spread(
    depth: &mut [f64],
    (nx, ny): (usize, usize),
    centre: [f64; 2],
    spacing: f64,
    volume: f64,
) {
    let (lo, hi) = (
        centre.map(|c| c - 0.5 * spacing),
        centre.map(|c| c + 0.5 * spacing),
    );
    let first = lo.map(|c| (c / CELL).floor().max(0.0) as usize);
    let last = hi.map(|c| (c / CELL).floor().max(0.0) as usize);
    for j in first[1]..=last[1].min(ny.saturating_sub(1)) {
        for i in first[0]..=last[0].min(nx.saturating_sub(1)) {
            let overlap = |axis: usize, k: usize| {
                let (a, b) = (k as f64 * CELL, (k + 1) as f64 * CELL);
                (hi[axis].min(b) - lo[axis].max(a)).max(0.0)
            };
            let fraction = overlap(0, i) * overlap(1, j) / (spacing * spacing);
            depth[j * nx + i] += fraction * volume / (CELL * CELL);
        }
    }
}

fn reduce(
    frames_dir: &Path,
    spacing: f64,
    scene: &Scene,
    grid: &Path,
) -> Result<Vec<FrameSummary>, String> {
    let obstacle = setup::load_obstacle(scene, Some(grid))
        .map_err(|e| e.to_string())?
        .ok_or("the city scene has no model")?;
    let (nx, ny) = cells();
    let volume = spacing.powi(3);
    let mut out = Vec::new();
    for frame in list_frames(frames_dir).map_err(|e| e.to_string())? {
        let data =
            read_frame(frame_path(frames_dir, frame), Some(frame)).map_err(|e| e.to_string())?;
        let points: Vec<Vec3> = data
            .position
            .iter()
            .map(|p| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            .collect();
        let inside = setup::count_inside(&obstacle, &points).map_err(|e| e.to_string())?;
        let mut depth = vec![0.0; nx * ny];
        for p in &data.position {
            spread(
                &mut depth,
                (nx, ny),
                [p[0] as f64, p[1] as f64],
                spacing,
                volume,
            );
        }
        let wet = depth.iter().filter(|&&d| d > WET).count();
        out.push(FrameSummary {
            time: data.time,
            front: if data.position.is_empty() {
                0.0
            } else {
                let mut x: Vec<f64> = data.position.iter().map(|p| p[0] as f64).collect();
                surge_front(&mut x, spacing)
            },
            area: wet as f64 * CELL * CELL,
            inside,
            depth,
        });
    }
    Ok(out)
}

fn simulate(
    ctx: &Context,
    spacing: f64,
    duration: f64,
    grid: &Path,
    scratch: &Path,
) -> Result<Run, String> {
    let scene = scene_runs::scene(
        &ctx.repo,
        SCENE,
        &[
            (
                "particle_spacing = 0.6 ",
                format!("particle_spacing = {spacing} "),
            ),
            ("duration = 6.0 ", format!("duration = {duration} ")),
            // One grid serves every spacing only without a volume map (a map is built for
            // one support radius): the resolution study runs the paper's distance method.
            (
                "method = \"volume-map\"",
                "method = \"distance\"".to_string(),
            ),
        ],
    )?;
    let output = scratch.join(format!("frames_{spacing}"));
    let summary = simulation::run(
        &scene,
        &RunOptions {
            output: output.clone(),
            grid: Some(grid.to_path_buf()),
            resume: false,
            quiet: true,
            max_memory: floodsph::memory::default_max_memory(),
        },
    )
    .map_err(|e| format!("s = {spacing} m: {e}"))?;
    eprintln!("  s = {spacing} m: {}", summary.line());
    let frames = reduce(&output, spacing, &scene, grid)?;
    std::fs::remove_dir_all(&output).map_err(|e| format!("{}: {e}", output.display()))?;
    Ok(Run {
        spacing,
        summary,
        frames,
    })
}

/// RMS over frames with t >= 1 s of the depth difference over cells wet in either run, the
/// largest front difference, and the mean relative area difference.
fn against(run: &Run, reference: &Run) -> (f64, f64, f64) {
    let (mut sum, mut count, mut front, mut area, mut frames) = (0.0, 0usize, 0.0f64, 0.0, 0usize);
    for (a, b) in run.frames.iter().zip(&reference.frames) {
        front = front.max((a.front - b.front).abs());
        if a.time < 1.0 - 1e-9 {
            continue;
        }
        for (da, db) in a.depth.iter().zip(&b.depth) {
            if *da > WET || *db > WET {
                sum += (da - db) * (da - db);
                count += 1;
            }
        }
        area += (a.area - b.area).abs() / b.area.max(CELL * CELL);
        frames += 1;
    }
    (
        (sum / count.max(1) as f64).sqrt(),
        front,
        area / frames.max(1) as f64,
    )
}

pub fn run(ctx: &Context) -> Result<Section, String> {
    // Spacings that divide the fluid block's 4.8 m depth and 30 m length (the lattice fills the
    // block with whole particles only, so other spacings change the water volume a little).
    let spacings = ctx.pick(vec![1.2, 0.8], vec![1.2, 0.8, 0.6, 0.4]);
    let duration = ctx.pick(1.5, 6.0);
    let scratch = ctx.scratch()?;
    // One grid for every spacing: cell 0.6 m as scenes/city/grid.mk, band the largest collision
    // distance d = h = 2 s (the driver refuses a narrower band).
    let band = 2.0 * spacings.iter().cloned().fold(0.0, f64::max);
    let grid_path = scratch.path().join("city.grid");
    scene_runs::build_grid(
        &scene_runs::scene(&ctx.repo, SCENE, &[])?,
        0.6,
        band,
        &grid_path,
    )?;

    let mut runs = Vec::new();
    for &s in &spacings {
        runs.push(simulate(ctx, s, duration, &grid_path, scratch.path())?);
    }
    let finest = runs.last().ok_or("no run")?;

    let mut rows = Vec::new();
    let mut table = Vec::new();
    let mut errors = Vec::new();
    for run in &runs {
        let sum = &run.summary;
        let wall = sum.wall_time.as_secs_f64();
        let inside = run.frames.iter().map(|f| f.inside).max().unwrap_or(0);
        for f in &run.frames {
            rows.push(vec![run.spacing, f.time, f.front, f.area, f.inside as f64]);
        }
        let (depth, front, area) = if std::ptr::eq(run, finest) {
            (f64::NAN, f64::NAN, f64::NAN)
        } else {
            against(run, finest)
        };
        if !depth.is_nan() {
            errors.push(vec![run.spacing, wall, depth, front]);
        }
        let diff = |x: f64, digits: usize| {
            if x.is_nan() {
                "(reference)".to_string()
            } else {
                sig(x, digits)
            }
        };
        table.push(vec![
            format!("{}", run.spacing),
            format!("{}", sum.particles_initial),
            format!("{:.0}", sum.particles_initial as f64 * run.spacing.powi(3)),
            format!("{}", sum.steps),
            sig(wall, 3),
            sig(sum.particle_steps as f64 / wall / 1e6, 3),
            sig(duration / wall, 3),
            sig(100.0 * sum.max_compression, 3),
            format!(
                "{} ({:.2} %)",
                sum.removed,
                100.0 * sum.removed as f64 / sum.particles_initial as f64
            ),
            format!("{inside}"),
            diff(depth, 3),
            diff(front, 3),
            if area.is_nan() {
                diff(area, 2)
            } else {
                format!("{:.1} %", 100.0 * area)
            },
        ]);
    }
    let csv = ctx.csv(
        "default_scene.csv",
        "The bundled city flood (scenes/city/flood.toml) at several particle spacings.\n\
         spacing_m: particle spacing s; time_s: frame time; front_m: 99th percentile of x;\n\
         flooded_area_m2: ground cells of 2 m x 2 m with more than 0.05 m of water (N s^3 / A);\n\
         inside: particles inside the model (count_inside), must be 0.",
        &[
            "spacing_m",
            "time_s",
            "front_m",
            "flooded_area_m2",
            "inside",
        ],
        &rows,
    )?;

    let errors_csv = ctx.csv(
        "default_scene_error.csv",
        "The city flood: difference from the finest run against spacing and wall time.\n\
         spacing_m: s; wall_s: wall time of the run; rms_depth_m: RMS water-depth difference\n\
         (2 m ground cells, wet in either run, frames t >= 1 s); max_front_m: largest front difference.",
        &["spacing_m", "wall_s", "rms_depth_m", "max_front_m"],
        &errors,
    )?;
    let rate = power_law_exponent(&errors.iter().map(|r| (r[0], r[2])).collect::<Vec<_>>());

    let mut section = Section::new("The default scene: the city flood at several resolutions");
    section.text(format!(
        "The bundled scene `make demo` runs ({} s of flow here), with its defaults (Tait \
         equation of state, distance collision method, adaptive time step), at particle spacings \
         {} m; the default is 0.6 m. There is no measured flood of this city, so the error is \
         estimated against the finest run (a self-convergence study, not a validation): the \
         water depth on a 2 m ground grid (volume of the cell's particles over its area), RMS \
         over the cells wet in either run and the frames from 1 s on; the largest difference \
         of the front; the mean relative difference of the flooded area (cells deeper than \
         5 cm). The water volume differs a little between spacings: the lattice fills the \
         scene's fluid block with whole particles only.",
        duration,
        spacings
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ));
    section.table(
        &[
            "s (m)",
            "particles",
            "water (m³)",
            "steps",
            "wall (s)",
            "M particle-steps/s",
            "simulated s per wall s",
            "max compression (%)",
            "removed at the edges",
            "max inside the model",
            "RMS depth vs finest (m)",
            "max front vs finest (m)",
            "flooded area vs finest",
        ],
        table,
    );
    let mut front = Figure::new(
        "default_scene_front.png",
        "City flood: front position",
        "t (s)",
        "front x (m), 99th percentile",
    );
    let mut area = Figure::new(
        "default_scene_area.png",
        "City flood: flooded area",
        "t (s)",
        "flooded area (m², depth > 5 cm)",
    );
    for run in &runs {
        let label = format!(
            "s = {} m ({} particles)",
            run.spacing, run.summary.particles_initial
        );
        front = front.series(
            Series::new(&csv, "time_s", "front_m", &label, Style::LinePoints)
                .filter("spacing_m", run.spacing),
        );
        area = area.series(
            Series::new(&csv, "time_s", "flooded_area_m2", &label, Style::LinePoints)
                .filter("spacing_m", run.spacing),
        );
    }
    section.figure(front.caption(
        "The surge front (99th percentile of the particles' x: the water runs east from the \
         reservoir, x < 32 m, into the streets beyond x = 50 m) at each spacing.",
    ));
    section.figure(area.caption("Ground area under more than 5 cm of water at each spacing."));
    section.figure(
        Figure::new(
            "default_scene_error.png",
            "City flood: difference from the finest run against wall time",
            "wall time of the run (s)",
            "difference from the finest run (m)",
        )
        .log_log()
        .series(Series::new(
            &errors_csv,
            "wall_s",
            "rms_depth_m",
            "RMS depth",
            Style::LinePoints,
        ))
        .series(Series::new(
            &errors_csv,
            "wall_s",
            "max_front_m",
            "max front",
            Style::LinePoints,
        ))
        .caption(&format!(
            "The speed-error curve of the default scene: each point one spacing, the finest run \
             ({} m) as reference. RMS depth difference against spacing: slope {} (log-log least \
             squares; the order of convergence, measured against a run that itself has an error).",
            finest.spacing,
            rate.map_or("n/a (fewer than two points)".into(), |r| sig(r, 2))
        )),
    );
    if let Some(default) = runs.iter().find(|r| (r.spacing - 0.6).abs() < 1e-9) {
        let s = &default.summary;
        let wall = s.wall_time.as_secs_f64();
        section.headline(
            "City flood (default scene, 77 200 particles), speed",
            format!(
                "{} M particle-steps/s, {} s of wall time per simulated second",
                sig(s.particle_steps as f64 / wall / 1e6, 3),
                sig(wall / duration, 3)
            ),
        );
        let (depth, front, _) = against(default, finest);
        section.headline(
            "City flood, default spacing 0.6 m against 0.4 m",
            format!(
                "RMS depth difference {} m, front within {} m",
                sig(depth, 2),
                sig(front, 2)
            ),
        );
    }
    Ok(section)
}
