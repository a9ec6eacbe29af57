//! Distributed `simulate`: the cost model of `docs/scaling.md` with this report's own
//! measurements, and its prediction of weak scaling to 64 ranks for a 50 M-particle city.
//!
//! Measured here, in process: `t_p`, one particle-step on one thread (the dam break of
//! `scaling.rs` stepped in a one-thread pool), and the halo slabs give that dam break at 2, 4
//! and 8 ranks (the library's own cuts and halo test, `distributed::Slabs`, on the particles
//! after the steps: the copies a run would send). As processes, when an MPI build is given
//! (`FLOODSPH_MPI_SIMULATE`, as `make report` sets it): `simulate` on 1 and on 2 ranks, one
//! thread each, the two in turn, the summary lines' wall and exchange figures against the
//! model's. Assumed (no network here): 2 µs latency, 10 GB/s.
//!
//! What it does not do: more ranks than cores, any network, boxes (the model's boxes are
//! arithmetic: floodsph cuts slabs).

use crate::page::{sig, Context, Section};
use crate::table1::{DamBreakRun, TABLE1};
use crate::{scaling, scene_runs};
use floodsph::distributed::Slabs;
use floodsph::particles::Particles;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The network the prediction assumes: latency, s, and bandwidth, B/s.
const LATENCY: f64 = 2e-6;
const BANDWIDTH: f64 = 10e9;
/// Bytes a halo copy or migrating particle travels as (9 f64).
const RECORD_BYTES: f64 = 72.0;

/// The scaling case's dam break at about `target` particles, `steps` steps on one thread:
/// the particles after them and the median time of a step.
fn step_one_thread(ctx: &Context, target: f64, steps: usize) -> Result<(Particles, f64), String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| e.to_string())?;
    let (point, particles) = pool.install(|| scaling::measure(ctx, target, steps))?;
    Ok((particles, point.seconds_per_step))
}

/// Halo copies over owned particles of the rank with the most work, for `ranks` slabs along
/// the domain's longest axis: `(n_max + g_max) / n`, the step's time on the slowest rank over
/// one rank's, and the copies of all ranks.
fn slab_load(
    scene_min: [f64; 3],
    scene_max: [f64; 3],
    h: f64,
    particles: &Particles,
    ranks: usize,
) -> (f64, f64, usize) {
    let axis = (0..3).fold(0, |a, b| {
        if scene_max[b] - scene_min[b] > scene_max[a] - scene_min[a] {
            b
        } else {
            a
        }
    });
    let (min, max) = (scene_min[axis], scene_max[axis]);
    let mut histogram = vec![0.0; floodsph::distributed::slabs::BINS];
    Slabs::histogram(&particles.position, (axis, min, max), 1.0, &mut histogram);
    let slabs = Slabs::balanced(ranks, axis, min, max, &histogram);
    let width = 2.0 * h * (1.0 + 1e-6);
    let mut owned = vec![0usize; ranks];
    let mut copies = vec![0usize; ranks];
    for x in &particles.position {
        owned[slabs.owner(x)] += 1;
        for r in slabs.halo_ranks(x, width) {
            if r != slabs.owner(x) {
                copies[r] += 1;
            }
        }
    }
    let n = particles.len() as f64;
    let slowest = (0..ranks)
        .map(|r| (owned[r] + copies[r]) as f64)
        .fold(0.0, f64::max);
    let all: usize = copies.iter().sum();
    (slowest / n, all as f64 / n, all)
}

/// What a distributed run's summary line adds: halo %, MB a step, % of the wall in MPI.
type Exchange = (f64, f64, f64);

/// What a summary line says: the wall, s, and a distributed run's [`Exchange`].
fn summary_figures(line: &str) -> Option<(f64, Option<Exchange>)> {
    let number_before = |key: &str| -> Option<f64> {
        let at = line.find(key)?;
        line[..at].split_whitespace().last()?.parse().ok()
    };
    let wall = number_before(" s wall")?;
    let exchange = (|| {
        let halo = line
            .split("halo ")
            .nth(1)?
            .split_whitespace()
            .next()?
            .parse()
            .ok()?;
        let mb = number_before(" MB and")?;
        let mpi = number_before(" % of the wall in MPI")?;
        Some((halo, mb, mpi))
    })();
    Some((wall, exchange))
}

/// `simulate` as a process (under `mpirun -np ranks` for more than one), one thread a rank:
/// the summary line.
fn run_simulate(
    binary: &Path,
    ranks: usize,
    scene: &Path,
    grid: &Path,
    out: &Path,
) -> Result<String, String> {
    let mut command = if ranks == 1 {
        Command::new(binary)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["-np", &ranks.to_string()]).arg(binary);
        c
    };
    command
        .arg(scene)
        .arg("-o")
        .arg(out)
        .arg("--grid")
        .arg(grid)
        .env("RAYON_NUM_THREADS", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    let output = command
        .output()
        .map_err(|e| format!("{}: {e}", binary.display()))?;
    let stderr = String::from_utf8_lossy(&output.stderr);
    if !output.status.success() {
        return Err(format!(
            "simulate on {ranks} ranks failed: {}",
            stderr.lines().last().unwrap_or("")
        ));
    }
    stderr
        .lines()
        .rev()
        .find(|l| l.starts_with("simulate: "))
        .map(str::to_string)
        .ok_or_else(|| "no summary line".into())
}

/// The same dam break as processes, 1 and 2 ranks in turn, `repeats` times: the summary lines.
fn measured_ranks(
    ctx: &Context,
    binary: &Path,
    run: &DamBreakRun,
    repeats: usize,
) -> Result<Vec<(String, String)>, String> {
    let dir = ctx.scratch()?;
    let mesh = ctx.repo.join(TABLE1[0].mesh);
    let mut edits = run.edits();
    edits.push((
        "mesh = \"box.obj\"",
        format!("mesh = \"{}\"", mesh.display()),
    ));
    let text = crate::table1::scene_text(&ctx.repo, TABLE1[0].scene, &edits)?;
    let scene_file = dir.path().join("dam_break.toml");
    std::fs::write(&scene_file, text).map_err(|e| e.to_string())?;
    let scene = scene_runs::scene(&ctx.repo, TABLE1[0].scene, &run.edits())?;
    let grid = dir.path().join("model.grid");
    let h = run.support_radius;
    scene_runs::build_grid(&scene, h / 2.0, h, &grid)?;
    let out: PathBuf = dir.path().join("frames");
    (0..repeats)
        .map(|_| {
            Ok((
                run_simulate(binary, 1, &scene_file, &grid, &out)?,
                run_simulate(binary, 2, &scene_file, &grid, &out)?,
            ))
        })
        .collect()
}

pub fn run(ctx: &Context) -> Result<Section, String> {
    let (target, steps) = ctx.pick((2e4, 6), (1e6, 5));
    let run = DamBreakRun::new(target, steps as u32 + 1);
    let scene = scene_runs::scene(&ctx.repo, TABLE1[0].scene, &run.edits())?;
    let (particles, seconds) = step_one_thread(ctx, target, steps)?;
    let n = particles.len();
    let t_p = seconds / n as f64;
    let h = run.support_radius;
    let (lo, hi) = (scene.domain.min(), scene.domain.max());
    let (lo, hi) = ([lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z]);
    let loads: Vec<(usize, (f64, f64, usize))> = [2, 4, 8]
        .into_iter()
        .map(|r| (r, slab_load(lo, hi, h, &particles, r)))
        .collect();
    let mut section = Section::new("Distributed simulate: cost model and prediction");
    section.text(format!(
        "The model of [scaling.md](scaling.md): a step of rank r costs t_p (n_r + g_r) / \
         threads + messages × latency + bytes / bandwidth + waiting. Measured here: t_p = {} µs \
         (the dam break of the scaling case at {n} particles, median of {steps} steps on one \
         thread), and the halo copies g that slabs along the domain's longest axis give it \
         (floodsph's own cuts and halo test on the particles after the steps, width 2h = {} \
         mm, {} B a copy). Assumed: latency {} µs, bandwidth {} GB/s (no network here).",
        sig(t_p * 1e6, 3),
        sig(2.0 * h * 1e3, 3),
        RECORD_BYTES,
        LATENCY * 1e6,
        BANDWIDTH / 1e9
    ));
    let model_speedup = |ranks: usize, slowest: f64, copies: usize| {
        let messages = ranks as f64 + 2.0 * (ranks as f64).log2();
        let step = t_p * n as f64 * slowest
            + messages * LATENCY
            + copies as f64 * RECORD_BYTES / ranks as f64 / BANDWIDTH;
        t_p * n as f64 / step
    };
    section.table(
        &[
            "ranks",
            "halo copies / particles",
            "slowest rank's work / one rank's",
            "model speed-up",
        ],
        loads
            .iter()
            .map(|&(r, (slowest, halo, copies))| {
                vec![
                    r.to_string(),
                    format!("{} %", sig(100.0 * halo, 3)),
                    sig(slowest, 3),
                    format!("{}×", sig(model_speedup(r, slowest, copies), 3)),
                ]
            })
            .collect(),
    );
    let two = loads[0].1;
    let predicted = model_speedup(2, two.0, two.2);
    let binary = std::env::var_os("FLOODSPH_MPI_SIMULATE").map(PathBuf::from);
    let measured = match &binary {
        // 20 steps: the process start and the two frames are then a fifth of the wall.
        Some(binary) if !ctx.quick => Some(measured_ranks(
            ctx,
            binary,
            &DamBreakRun::new(target, 20),
            2,
        )?),
        _ => None,
    };
    let mut measured_ratio = None;
    if let Some(pairs) = &measured {
        let mut ratios = Vec::new();
        let mut rows = Vec::new();
        for (one, two_ranks) in pairs {
            let (a, _) = summary_figures(one).ok_or("unreadable summary line")?;
            let (b, exchange) = summary_figures(two_ranks).ok_or("unreadable summary line")?;
            let (halo, mb, mpi) = exchange.ok_or("the 2-rank summary has no exchange clause")?;
            ratios.push(a / b);
            rows.push(vec![
                format!("{} s", sig(a, 3)),
                format!("{} s", sig(b, 3)),
                format!("{}×", sig(a / b, 3)),
                format!("{halo} %"),
                format!("{mb} MB"),
                format!("{mpi} %"),
            ]);
        }
        ratios.sort_by(f64::total_cmp);
        measured_ratio = Some(ratios[ratios.len() / 2]);
        section.text(format!(
            "Measured as processes (`simulate` alone and under `mpirun -np 2`, one thread a \
             rank, in turn; the summary lines' wall, which leaves out the process start): the \
             model gives {}× at 2 ranks.",
            sig(predicted, 3)
        ));
        section.table(
            &[
                "1 rank",
                "2 ranks",
                "speed-up",
                "halo",
                "sent a step",
                "wall in MPI calls",
            ],
            rows,
        );
    } else {
        section.text(
            "The 2-rank run as processes was not measured: `FLOODSPH_MPI_SIMULATE` names the \
             MPI build's `simulate` (`make report` builds it with `make mpi-build` and sets it; \
             the quick report does not).",
        );
    }
    // Weak scaling of a 50 M-particle city at s = 0.2 m, 1 m deep: 125 particles a m².
    let (spacing, per_area, per_rank) = (0.2, 125.0, 50e6 / 64.0);
    let h_city = 2.0 * spacing;
    let threads = 32.0;
    let mut rows = Vec::new();
    let mut efficiency_64 = (0.0, 0.0);
    for ranks in [1usize, 4, 16, 64] {
        let r = ranks as f64;
        let side = (per_rank * r / per_area).sqrt();
        // An inner piece's cuts (an end slab has one; a box of a 2 × 2 grid two), each adding
        // the particles within 2h of it.
        let slab_cuts = (ranks - 1).min(2) as f64;
        let slab_halo = slab_cuts * 2.0 * h_city / (side / r);
        let box_side = side / r.sqrt();
        let box_cuts = 2.0 * (r.sqrt() - 1.0).min(2.0);
        let box_halo = box_cuts * 2.0 * h_city / box_side;
        let step = |halo: f64| {
            let messages = if ranks == 1 { 0.0 } else { r + 2.0 * r.log2() };
            t_p * per_rank * (1.0 + halo) / threads
                + messages * LATENCY
                + per_rank * halo * RECORD_BYTES / BANDWIDTH
        };
        let one = t_p * per_rank / threads;
        let (slabs, boxes) = (one / step(slab_halo), one / step(box_halo));
        if ranks == 64 {
            efficiency_64 = (slabs, boxes);
        }
        rows.push(vec![
            ranks.to_string(),
            format!("{} m", sig(side, 3)),
            format!("{} %", sig(100.0 * slab_halo, 3)),
            format!("{} %", sig(100.0 * slabs, 3)),
            format!("{} %", sig(100.0 * box_halo, 3)),
            format!("{} %", sig(100.0 * boxes, 3)),
        ]);
    }
    section.text(
        "Predicted weak scaling for a city at s = 0.2 m flooded 1 m deep (125 particles a m²), \
         781 000 particles a rank (50 M at 64 ranks), one rank per 32-thread node, the inner \
         ranks' halo (two cuts a slab, four a box; fewer where the pieces are the ends), \
         before load imbalance:",
    );
    section.table(
        &[
            "ranks",
            "city side",
            "slab halo",
            "slabs' efficiency",
            "box halo",
            "boxes' efficiency",
        ],
        rows,
    );
    section.headline(
        "Distributed: 2 ranks against 1 on the dam break (model; measured), and predicted \
         weak-scaling efficiency of a 50 M-particle city at 64 ranks (slabs; boxes)",
        format!(
            "{}×; {}; {} %; {} %",
            sig(predicted, 3),
            measured_ratio.map_or("not measured".into(), |m| format!("{}×", sig(m, 3))),
            sig(100.0 * efficiency_64.0, 3),
            sig(100.0 * efficiency_64.1, 3)
        ),
    );
    Ok(section)
}
