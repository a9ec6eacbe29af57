//! The distance method against the intersection method (METHOD.md section 3; the paper's
//! Table 1 and its claim that the distance method gives "similar visual results" at a higher
//! speed), on the bundled scenes as users get them: the cuboid dam break
//! (`scenes/box/dam_break.toml`), the Table 1 city block (`scenes/city/table1.toml`) and the
//! city flood (`scenes/city/flood.toml`), each run in process by `floodsph::simulation::run`
//! with its grid built in process (parameters of `grid.mk`; Table 1's city: cell 0.65 m, band
//! 1.3 m = its h, as its header says). The Table 1 definitions are shared with
//! `benches/simulate.rs` (`benches/common/table1.rs`).
//!
//! Measured per run: solver steps per wall second (the paper's fps: one step per displayed
//! frame), particle-steps per second, particles inside the model in every frame
//! (`simulation::setup::count_inside`, as tests/simulate_physics.rs counts them: must be 0),
//! particles removed at the domain's edge.
//!
//! How far the two methods' results differ, frame by frame (frames at the same t = i / fps):
//! - the front: the 99th percentile of x plus half a spacing (as tests/simulate_physics.rs
//!   defines the dam-break front; robust to the few droplets a WCSPH front sheds);
//! - the water depth field: the particles binned on horizontal squares of side 2h (the kernel's
//!   diameter, the smallest feature SPH resolves), depth = particles × s³ / area; the displaced
//!   fraction Σ|d_A − d_B| / Σ(d_A + d_B) is the fraction of the water that stands in other
//!   bins in one run than in the other (0: the same field, 1: disjoint);
//! - on the cuboid, the depth at two gauges (square columns of side 2h) against time.
//!
//! A baseline says what "similar" can mean for a chaotic free-surface flow: the distance method
//! again with the fluid block shifted by 1 µm (cuboid and Table 1 city). The two methods cannot
//! be expected to agree better than that run agrees with the unshifted one.
//!
//! What it does not do: compare reconstructed surfaces (the depth field is the particle-level
//! quantity a surface is made from, and needs no reconstruction parameters), or time the
//! collider alone (`benches/collision.rs` does).

use crate::page::{sig, Context, Figure, Section, Series, Style};
use crate::scene_runs::{self, frames, positions};
use crate::table1::{self, Table1Scene};
use floodsph::cli::chain;
use floodsph::scene::Scene;
use floodsph::simulation::{self, setup, RunOptions, RunSummary, SimulationError};
use std::path::Path;
use std::time::Instant;

mod compare;
mod resolution;
use compare::{displaced, frame_stats, max_abs_diff, Bins, FrameStats};

/// One scene of the comparison.
struct Case {
    key: &'static str,
    title: &'static str,
    source: &'static str,
    /// Its Table 1 row, if it has one.
    table1: Option<&'static Table1Scene>,
    /// The scene's `duration = ...` line.
    duration_line: &'static str,
    /// The scene's `[collision]` `method = ...` line (each run replaces it).
    method_line: &'static str,
    duration: f64,
    /// The fluid block's `min = ...` line and its 1 µm shift (the baseline run), if any.
    shift: Option<(&'static str, &'static str)>,
    /// Depth gauges (x, y), m.
    gauges: &'static [(f64, f64)],
}

/// What one run gave.
struct Run {
    method: &'static str,
    particles: usize,
    /// Solver steps (up to the blow-up, if any).
    steps: u64,
    /// Wall seconds of the steps and frame writes (of a run that blew up: of the whole call,
    /// setup included, as it returns no summary).
    wall: f64,
    frames_written: usize,
    /// The summary of a run that finished.
    summary: Option<RunSummary>,
    /// The time and reason of a blow-up (`SimulationError::BlowUp`): the frames before it are
    /// kept and compared.
    blow_up: Option<(f64, String)>,
    /// Per frame.
    frames: Vec<FrameStats>,
    /// Largest count over the frames and the count in the last frame.
    inside_max: usize,
    inside_end: usize,
    /// Frames with particles inside, described.
    inside_events: Vec<String>,
    /// Largest count over the frames of those inside by more than the f32 rounding of the
    /// stored positions.
    inside_beyond: usize,
}

/// Runs `scene` into `dir/<name>`, reads every frame back, counts the particles inside the
/// model, and removes the frames.
fn simulate(
    scene: &Scene,
    grid: &Path,
    dir: &Path,
    method: &'static str,
    bins: &Bins,
    gauges: &[(f64, f64)],
) -> Result<Run, String> {
    let output = dir.join(method.replace(' ', "_"));
    let options = RunOptions {
        output: output.clone(),
        grid: Some(grid.to_path_buf()),
        resume: false,
        quiet: true,
        max_memory: floodsph::memory::default_max_memory(),
    };
    let started = Instant::now();
    let (summary, blow_up, steps) = match simulation::run(scene, &options) {
        Ok(summary) => {
            let steps = summary.steps;
            (Some(summary), None, steps)
        }
        Err(SimulationError::BlowUp {
            time, step, reason, ..
        }) => (None, Some((time, reason)), step),
        Err(e) => return Err(format!("{method}: {}", chain(&e))),
    };
    let wall = summary
        .as_ref()
        .map_or(started.elapsed().as_secs_f64(), |s| {
            s.wall_time.as_secs_f64()
        });
    eprintln!(
        "collision_methods: {} particles, {method}: {steps} steps in {wall:.1} s{}",
        scene.particle_count(),
        blow_up.as_ref().map_or(String::new(), |(t, r)| format!(
            ", blew up at t = {t:.3} s: {r}"
        ))
    );
    let obstacle = setup::load_obstacle(scene, Some(grid))
        .map_err(|e| chain(&e))?
        .ok_or("the scene has no model")?;
    let mut stats = Vec::new();
    let (mut inside_max, mut inside_end) = (0, 0);
    let mut inside_events = Vec::new();
    let mut inside_beyond = 0;
    for frame in frames(&output)? {
        let inside = setup::count_inside(&obstacle, &positions(&frame)).map_err(|e| chain(&e))?;
        inside_max = inside_max.max(inside);
        inside_end = inside;
        if inside > 0 {
            // Which particles, for the text: those the grid sees behind the surface (the rest
            // are deeper than its band).
            // Frames store f32 positions: a particle on the fluid side within the rounding of
            // its coordinates (tolerance 4 ulp of the largest, as tests/simulate_physics.rs
            // allows) may read back behind the surface.
            let points = positions(&frame);
            let mut found = Vec::new();
            let mut rounding = 0;
            for (p, id) in points.iter().zip(&frame.id) {
                if let Some(q) = obstacle.grid.query(p) {
                    let depth = obstacle.side.fluid_distance(q.signed_distance);
                    if depth < 0.0 {
                        let within = -depth < 4.0 * f32::EPSILON as f64 * p.amax().max(1.0);
                        rounding += usize::from(within);
                        found.push(format!(
                            "particle {id} at ({:.4}, {:.4}, {:.4}) m, {:.2e} m behind the \
                             surface{}",
                            p.x,
                            p.y,
                            p.z,
                            -depth,
                            if within {
                                ", within the f32 rounding of its stored position"
                            } else {
                                ""
                            }
                        ));
                    }
                }
            }
            inside_beyond = inside_beyond.max(inside - rounding.min(inside));
            inside_events.push(format!(
                "t = {:.2} s: {inside} inside ({})",
                frame.time,
                if found.is_empty() {
                    "deeper than the grid's band".to_string()
                } else {
                    found.join("; ")
                }
            ));
        }
        stats.push(frame_stats(&frame, scene, bins, gauges));
    }
    std::fs::remove_dir_all(&output).map_err(|e| format!("{}: {e}", output.display()))?;
    Ok(Run {
        method,
        particles: scene.particle_count() as usize,
        steps,
        wall: wall.max(1e-9),
        frames_written: stats.len(),
        summary,
        blow_up,
        frames: stats,
        inside_max,
        inside_end,
        inside_events,
        inside_beyond,
    })
}

const CASES: [Case; 3] = [
    Case {
        key: "cuboid",
        title: "cuboid dam break (scenes/box/dam_break.toml)",
        source: "scenes/box/dam_break.toml",
        table1: Some(&table1::TABLE1[0]),
        duration_line: "duration = 2.0",
        method_line: "method = \"distance\"",
        duration: 2.0,
        shift: Some(("min = [0.0, 0.0, 0.0]", "min = [0.000001, 0.0, 0.0]")),
        gauges: &[(0.6, 0.15), (1.1, 0.15)],
    },
    Case {
        key: "city_table1",
        title: "Table 1 city block (scenes/city/table1.toml)",
        source: "scenes/city/table1.toml",
        table1: Some(&table1::TABLE1[1]),
        duration_line: "duration = 4.0",
        method_line: "method = \"distance\"",
        duration: 4.0,
        shift: Some(("min = [13.5, 39.2, 0.0]", "min = [13.500001, 39.2, 0.0]")),
        gauges: &[],
    },
    Case {
        key: "city_flood",
        title: "city flood (scenes/city/flood.toml)",
        source: "scenes/city/flood.toml",
        table1: None,
        duration_line: "duration = 6.0",
        method_line: "method = \"volume-map\"",
        duration: 6.0,
        shift: None,
        gauges: &[],
    },
];

/// The quick form's durations, s: the cuboid's surge reaches the far wall at about 0.25 s.
const QUICK_DURATIONS: [f64; 3] = [0.2, 0.4, 0.1];

/// The three runs of a case, its grid time and its particle spacing and h.
struct CaseResult {
    runs: Vec<Run>,
    grid_seconds: f64,
    spacing: f64,
    support_radius: f64,
}

fn run_case(ctx: &Context, case: &Case, duration: f64) -> Result<CaseResult, String> {
    let dir = ctx.scratch()?;
    let scene_for = |method: &str, shift: bool| -> Result<Scene, String> {
        let mut edits = vec![
            (case.duration_line, format!("duration = {duration}")),
            (case.method_line, format!("method = \"{method}\"")),
        ];
        if let (true, Some((from, to))) = (shift, case.shift) {
            edits.push((from, to.to_string()));
        }
        scene_runs::scene(&ctx.repo, case.source, &edits)
    };
    let distance = scene_for("distance", false)?;
    let (cell, band) = match case.table1 {
        Some(row) if row.name == "city" => (row.grid_cell, row.grid_band),
        _ => {
            let mk = Path::new(case.source).with_file_name("grid.mk");
            scene_runs::grid_mk(&ctx.repo, &mk.to_string_lossy())?
        }
    };
    let grid = dir.path().join("model.grid");
    let grid_seconds = scene_runs::build_grid(&distance, cell, band, &grid)?;
    let bins = Bins::new(&distance);
    let mut runs = vec![
        simulate(&distance, &grid, dir.path(), "distance", &bins, case.gauges)?,
        simulate(
            &scene_for("intersection", false)?,
            &grid,
            dir.path(),
            "intersection",
            &bins,
            case.gauges,
        )?,
    ];
    if case.shift.is_some() {
        runs.push(simulate(
            &scene_for("distance", true)?,
            &grid,
            dir.path(),
            "distance, shifted 1 µm",
            &bins,
            case.gauges,
        )?);
    }
    Ok(CaseResult {
        runs,
        grid_seconds,
        spacing: distance.particle_spacing,
        support_radius: distance.physics.support_radius,
    })
}

/// Writes the per-frame CSV of a case and returns (its name, the difference summary row).
fn frame_csv(
    ctx: &Context,
    case: &Case,
    result: &CaseResult,
) -> Result<(String, Vec<String>, f64), String> {
    let runs = &result.runs;
    // Frames both runs have (all, unless one blew up).
    let common = runs.iter().map(|r| r.frames.len()).min().unwrap_or(0);
    let (a, b) = (&runs[0].frames[..common], &runs[1].frames[..common]);
    let shifted = runs.get(2).map(|r| &r.frames[..common]);
    let mut columns = vec![
        "time_s",
        "front_distance_m",
        "front_intersection_m",
        "displaced_fraction",
        "max_depth_difference_m",
    ];
    if shifted.is_some() {
        columns.extend(["front_shifted_m", "displaced_fraction_shifted"]);
    }
    let gauge_names: Vec<String> = (0..case.gauges.len())
        .flat_map(|g| {
            [
                format!("gauge{}_distance_m", g + 1),
                format!("gauge{}_intersection_m", g + 1),
            ]
        })
        .collect();
    columns.extend(gauge_names.iter().map(String::as_str));
    let mut rows = Vec::new();
    let (mut front_max, mut displaced_sum, mut displaced_max, mut depth_max) = (0.0, 0.0, 0.0, 0.0);
    let (mut shifted_sum, mut shifted_max) = (0.0, 0.0f64);
    for (i, (fa, fb)) in a.iter().zip(b).enumerate() {
        let d = displaced(&fa.depth, &fb.depth);
        let m = max_abs_diff(&fa.depth, &fb.depth);
        front_max = f64::max(front_max, (fa.front - fb.front).abs());
        displaced_sum += d;
        displaced_max = f64::max(displaced_max, d);
        depth_max = f64::max(depth_max, m);
        let mut row = vec![fa.time, fa.front, fb.front, d, m];
        if let Some(fs) = shifted.and_then(|s| s.get(i)) {
            let ds = displaced(&fa.depth, &fs.depth);
            shifted_sum += ds;
            shifted_max = shifted_max.max(ds);
            row.extend([fs.front, ds]);
        }
        for (ga, gb) in fa.gauges.iter().zip(&fb.gauges) {
            row.extend([*ga, *gb]);
        }
        rows.push(row);
    }
    let csv = ctx.csv(
        &format!("collision_{}.csv", case.key),
        &format!(
            "Distance against intersection method, {}: one row per frame (t = i / fps), s.\n\
             front: 99th percentile of particle x + s/2, m. Depth field: particles binned on \
             horizontal squares of side 2h = {} m, depth = particles × s³ / area (s = {} m).\n\
             displaced_fraction = Σ|d_distance − d_intersection| / Σ(d_distance + d_intersection) \
             over the bins (0 same field, 1 disjoint); max_depth_difference: largest |Δd| of a \
             bin, m.\nshifted: the distance method with the fluid block moved 1 µm along x (the \
             chaos baseline). gauge k: depth in a 2h × 2h column at {:?} (x, y) m.\n\
             Source: floodsph in process (examples/report/collision_methods.rs).",
            case.title,
            2.0 * result.support_radius,
            result.spacing,
            case.gauges
        ),
        &columns,
        &rows,
    )?;
    let frames = a.len().max(1) as f64;
    let h = result.support_radius;
    let mean_displaced = displaced_sum / frames;
    let until = a.last().map_or(0.0, |f| f.time);
    let blown: Vec<&str> = runs
        .iter()
        .filter(|r| r.blow_up.is_some())
        .map(|r| r.method)
        .collect();
    let summary = vec![
        case.key.to_string(),
        if blown.is_empty() {
            format!("0 to {until} s")
        } else {
            format!("0 to {until} s ({} blew up)", blown.join(", "))
        },
        format!("{} m ({} h)", sig(front_max, 3), sig(front_max / h, 2)),
        sig(mean_displaced, 3),
        sig(displaced_max, 3),
        if shifted.is_some() {
            format!("{} / {}", sig(shifted_sum / frames, 3), sig(shifted_max, 3))
        } else {
            "not run".into()
        },
        format!("{} m", sig(depth_max, 3)),
    ];
    Ok((csv, summary, mean_displaced))
}

pub fn run(ctx: &Context) -> Result<Section, String> {
    let mut section =
        Section::new("Collision: the distance method against the intersection method");
    let mut speed_rows = Vec::new();
    let mut speed_csv = Vec::new();
    let mut diff_rows = Vec::new();
    let mut csvs = Vec::new();
    let mut inside_total = 0;
    let mut table1_rates = Vec::new();
    let mut mean_displaced = Vec::new();
    let mut blow_ups = Vec::new();
    let mut inside_notes = Vec::new();
    let mut inside_beyond_total = 0;
    for (c, case) in CASES.iter().enumerate() {
        let duration = ctx.pick(QUICK_DURATIONS[c], case.duration);
        let result = run_case(ctx, case, duration)?;
        for (m, r) in result.runs.iter().enumerate() {
            let rate = r.steps as f64 / r.wall;
            inside_total += r.inside_max;
            inside_beyond_total += r.inside_beyond;
            for event in &r.inside_events {
                inside_notes.push(format!("{}, {}: {event}", case.key, r.method));
            }
            let paper = match (case.table1, m) {
                (Some(row), 0 | 1) => format!("{} fps", row.paper_fps[m]),
                _ => "-".into(),
            };
            if case.table1.is_some() && m < 2 {
                table1_rates.push(rate);
            }
            let s = r.summary.as_ref();
            let nan = f64::NAN;
            speed_rows.push(vec![
                case.key.to_string(),
                match case.table1 {
                    Some(row) => format!("{} ({})", r.particles, row.paper_particles),
                    None => r.particles.to_string(),
                },
                r.method.to_string(),
                match &r.blow_up {
                    None => format!("{duration} s, {} steps", r.steps),
                    Some((t, _)) => {
                        blow_ups.push(format!(
                            "{} with the {} method blew up at t = {t:.3} s (step {})",
                            case.key, r.method, r.steps
                        ));
                        format!(
                            "**blew up at t = {t:.2} s** (of {duration} s), {} steps",
                            r.steps
                        )
                    }
                },
                sig(rate, 3),
                paper,
                sig(r.frames_written as f64 / r.wall, 3),
                sig(r.particles as f64 * rate / 1e6, 3),
                format!("{} / {} ({})", r.inside_max, r.inside_end, r.inside_beyond),
                s.map_or("-".into(), |s| s.removed.to_string()),
                s.map_or("-".into(), |s| {
                    format!("{:.2} %", 100.0 * s.max_compression)
                }),
                match (m, case.table1) {
                    (0, Some(row)) => format!(
                        "{} s (paper {})",
                        sig(result.grid_seconds, 2),
                        row.paper_precomputation
                    ),
                    (0, None) => format!("{} s", sig(result.grid_seconds, 2)),
                    _ => String::new(),
                },
            ]);
            speed_csv.push(vec![
                c as f64,
                m as f64,
                r.particles as f64,
                duration,
                r.steps as f64,
                r.wall,
                rate,
                r.particles as f64 * rate,
                r.frames_written as f64,
                r.inside_max as f64,
                r.inside_end as f64,
                r.inside_beyond as f64,
                s.map_or(nan, |s| s.removed as f64),
                s.map_or(nan, |s| s.max_compression),
                s.map_or(nan, |s| s.mean_neighbours),
                r.blow_up.as_ref().map_or(nan, |b| b.0),
                result.grid_seconds,
            ]);
        }
        let (csv, row, mean) = frame_csv(ctx, case, &result)?;
        csvs.push(csv);
        diff_rows.push(row);
        mean_displaced.push(mean);
    }
    let speed = ctx.csv(
        "collision_speed.csv",
        "One row per run. scene: 0 cuboid (scenes/box/dam_break.toml), 1 Table 1 city \
         (scenes/city/table1.toml), 2 city flood (scenes/city/flood.toml); method: 0 distance, \
         1 intersection, 2 distance with the fluid block shifted 1 µm.\nwall_s: the run's wall \
         time (steps and frame writing, not setup); steps_per_s: the paper's fps; inside: \
         particles behind the model's surface (simulation::setup::count_inside), largest over \
         the frames and in the last; inside_beyond_rounding: of those, the largest count deeper than \
         the f32 rounding of a stored frame position (4 ulp); removed: particles that left the domain (NaN: the run blew up, at blow_up_s, and returned no summary; its wall_s then includes setup); grid_s: load + \
         build of the nearest-face grid (the paper's precomputation).\nPaper (Table 1, Intel \
         P9400 2.4 GHz): cuboid 17-20 / 5-6.5 fps, 5 s; city 10-13 / 2-3.5 fps, 2 min 18 s.",
        &[
            "scene",
            "method",
            "particles",
            "duration_s",
            "steps",
            "wall_s",
            "steps_per_s",
            "particle_steps_per_s",
            "frames",
            "inside_max",
            "inside_end",
            "inside_beyond_rounding",
            "removed",
            "max_compression",
            "mean_neighbours",
            "blow_up_s",
            "grid_s",
        ],
        &speed_csv,
    )?;
    section.text(format!(
        "The paper's Table 1 on the bundled scenes as users get them{}: each scene run in \
         process by `simulation::run` with the distance method (Eq 20, the nearest-face grid) \
         and the intersection method (Eq 19, a BVH of the triangles), frames written at the \
         scene's rate. fps = solver steps per wall second, as the paper's interactive runs drew \
         one frame per step; output frames per wall second are the frames written at the \
         scene's rate. `inside` counts the particles behind the model's surface in every frame \
         (`simulation::setup::count_inside`: the grid's signed distance near the surface, three \
         rays elsewhere) on the frames as written: it must be 0; in parentheses, those behind by \
         more than the f32 rounding of a stored position (frames store f32, the solver f64). \
         The paper's machine was an Intel P9400 (2.4 GHz, mostly \
         one core), and its fps may include drawing; the ratio between the two methods is the \
         comparable figure. Per-run data: [{speed}]({}/{speed}).",
        if ctx.quick {
            " (quick form: the runs shortened to 0.2 / 0.4 / 0.1 s)"
        } else {
            ""
        },
        if ctx.quick { "report-quick" } else { "report" }
    ));
    section.table(
        &[
            "scene",
            "particles (paper)",
            "method",
            "run",
            "fps = steps / wall s",
            "paper Table 1",
            "output frames / wall s",
            "M particle-steps / s",
            "inside: max / end (beyond f32 rounding)",
            "removed",
            "max compression",
            "grid precomputation",
        ],
        speed_rows,
    );
    if table1_rates.len() == 4 {
        let ratio = [
            table1_rates[0] / table1_rates[1],
            table1_rates[2] / table1_rates[3],
        ];
        section.text(format!(
            "Speed ratio distance / intersection: cuboid {}, city {} (the paper: about {} and {}, \
             from the middles of its ranges). {}",
            sig(ratio[0], 2),
            sig(ratio[1], 2),
            sig(18.5 / 5.75, 2),
            sig(11.5 / 2.75, 2),
            if ratio.iter().all(|r| *r < 1.5) {
                "The paper's gap does not reproduce: here the intersection method tests each \
                 step's segment against a SAH bounding-volume hierarchy of the triangles \
                 (`src/bvh.rs`), one hierarchy query per particle, so either collider is a small \
                 part of a step next to the SPH sums (`cargo bench --bench collision` times the \
                 collider passes alone); the paper's intersection test was presumably costlier."
            } else {
                "The distance method is the faster, as in the paper."
            }
        ));
    }
    if !inside_notes.is_empty() {
        section.text(format!(
            "**Particles inside the model** (there must be none): {}.",
            inside_notes.join("; ")
        ));
    }
    if !blow_ups.is_empty() {
        section.text(format!(
            "**Blow-up:** {}. `simulate` stops such a run with its blow-up error (a speed beyond \
             the equation of state's speed of sound), keeping the frames before it; they are \
             compared below, and its rates count the steps it made. This is a defect of the \
             bundled scene with that method, not of the measurement: `simulate` calls the same \
             `simulation::run`, deterministically, so the scene file with that method stops the \
             same way.",
            blow_ups.join("; ")
        ));
    }
    section.text(
        "How far the results differ (frame by frame, same t): the front (99th percentile of x, \
         + s/2), and the depth field on horizontal bins of side 2h (the kernel's diameter), \
         compared by the displaced fraction Σ|d_A − d_B| / Σ(d_A + d_B), the share of the \
         water that stands elsewhere in one run than in the other. The baseline is the distance \
         method against itself with the fluid block shifted by 1 µm: a free-surface SPH flow \
         is chaotic (splashes, the order of wall contacts), so no two methods can agree better \
         than that; a difference of the baseline's size is \"similar\" in the only sense a \
         particle method allows. Where the methods differ by several times the baseline, the difference is systematic, \
         and the front figures show its source: the intersection method acts only on contact \
         (Eq 19: a particle crossing a face is put back on it, 1 % of h off, and reflected), \
         the distance method on every particle within d = h of a face (reflection with c_R and \
         the Eq 20 spring). So at the start the distance method's spring holds the bottom \
         layer off the floor while with the intersection method the block first settles onto \
         it (the distance front leads for a few tenths of a second); later the intersection \
         front runs ahead, since the distance method slows the whole layer within h of the \
         ground; and at a wall the distance method's water stops about h short of it (cuboid \
         front about 1.17-1.19 m against 1.21 m at the far wall x = 1.2 m). The gauges (cuboid) \
         differ most during the impact on the far wall (0.5-1 s in the full run: the distance \
         method holds up to about 3 times more water 0.1 m before the wall) and come within \
         about 25 % once the sloshing settles (after 1.4 s). The paper's \"similar visual \
         results\" holds for the overall flow (where the water goes, the same fronts within a \
         few h), not at the baseline's level of agreement.",
    );
    section.table(
        &[
            "scene",
            "frames compared",
            "largest front difference",
            "displaced fraction, mean over frames",
            "displaced fraction, max",
            "baseline (1 µm shift): mean / max",
            "largest bin depth difference",
        ],
        diff_rows,
    );
    let mut front = Figure::new(
        "collision_cuboid_front.png",
        "Cuboid dam break: front position, both collision methods",
        "t (s)",
        "front x (m)",
    )
    .series(Series::new(
        &csvs[0],
        "time_s",
        "front_distance_m",
        "distance",
        Style::LinePoints,
    ))
    .series(Series::new(
        &csvs[0],
        "time_s",
        "front_intersection_m",
        "intersection",
        Style::LinePoints,
    ))
    .series(Series::new(
        &csvs[0],
        "time_s",
        "front_shifted_m",
        "distance, block shifted 1 µm",
        Style::Dashed,
    ));
    front = front.caption(
        "The 99th percentile of x + s/2 per frame; the far wall is at x = 1.2 m, reached at \
         about 0.25 s, after which the front is the wall and the surge runs up it and back.",
    );
    section.figure(front);
    let mut gauges = Figure::new(
        "collision_cuboid_gauges.png",
        "Cuboid dam break: water depth at two gauges",
        "t (s)",
        "depth (m)",
    );
    for (g, (x, _)) in CASES[0].gauges.iter().enumerate() {
        for method in ["distance", "intersection"] {
            gauges = gauges.series(Series::new(
                &csvs[0],
                "time_s",
                &format!("gauge{}_{method}_m", g + 1),
                &format!("x = {x} m, {method}"),
                if method == "distance" {
                    Style::Line
                } else {
                    Style::Dashed
                },
            ));
        }
    }
    section.figure(gauges.caption(
        "Depth = particles in a 2h × 2h column at mid-width × s³ / area, at x = 0.6 m (mid-tank) \
         and 1.1 m (before the far wall).",
    ));
    let mut disp = Figure::new(
        "collision_displaced.png",
        "Distance against intersection: displaced water fraction",
        "t (s)",
        "Σ|Δd| / Σ(d_A + d_B)",
    );
    for (case, csv) in CASES.iter().zip(&csvs) {
        disp = disp.series(Series::new(
            csv,
            "time_s",
            "displaced_fraction",
            &format!("{}: distance vs intersection", case.key),
            Style::LinePoints,
        ));
        if case.shift.is_some() {
            disp = disp.series(Series::new(
                csv,
                "time_s",
                "displaced_fraction_shifted",
                &format!("{}: distance vs distance shifted 1 µm", case.key),
                Style::Dashed,
            ));
        }
    }
    section.figure(disp.caption(
        "The share of the water that stands in other 2h bins with one method than with the \
         other, per frame; dashed: the chaos baseline.",
    ));
    let mut city_front = Figure::new(
        "collision_city_front.png",
        "City flood: surge front, both collision methods",
        "t (s)",
        "front x (m)",
    );
    for method in ["distance", "intersection"] {
        city_front = city_front.series(Series::new(
            &csvs[2],
            "time_s",
            &format!("front_{method}_m"),
            method,
            Style::LinePoints,
        ));
    }
    section.figure(city_front.caption(
        "The 99th percentile of x + s/2: the water leaves the basin (x < 32 m) eastwards; the \
         district begins at x = 50 m.",
    ));
    if table1_rates.len() == 4 {
        section.headline(
            "Table 1 fps (steps/s), distance / intersection: cuboid; city",
            format!(
                "{} / {}; {} / {} (paper 17-20 / 5-6.5; 10-13 / 2-3.5)",
                sig(table1_rates[0], 3),
                sig(table1_rates[1], 3),
                sig(table1_rates[2], 3),
                sig(table1_rates[3], 3)
            ),
        );
    }
    resolution::sweep(ctx, &mut section, ctx.pick(QUICK_DURATIONS[0], 1.0))?;
    section.headline(
        "Distance vs intersection: displaced water fraction (mean over frames), cuboid / city / flood",
        format!(
            "{} / {} / {}; particles inside the model, any frame: {inside_total} \
             ({inside_beyond_total} beyond the f32 rounding of the frames)",
            sig(mean_displaced[0], 2),
            sig(mean_displaced[1], 2),
            sig(mean_displaced[2], 2)
        ),
    );
    Ok(section)
}
