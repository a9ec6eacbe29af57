//! `simulate` on several MPI ranks (`--features mpi`, `make mpi-test`): the same frame and
//! load bytes as one process at 2 and 3 ranks (each rank writing its part of the frames) and
//! the same checkpointed state, a rank
//! killed mid-run stopping the run with only complete frames and `--resume` (on ranks)
//! finishing it to the same bytes, and what a distributed run does not do refused.
//!
//! The ranks run under `mpirun --oversubscribe` (more ranks than this machine's 2 cores is
//! the point at 3), one thread each; the single process is the same binary without mpirun.
#![cfg(feature = "mpi")]

mod common;

use common::{data, same_bytes, Sandbox};
use floodsph::frames::Checkpoint;
use floodsph::scene::Scene;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");

/// A 0.2 × 0.1 × 0.2 m column at 1 cm in the small tank (4 000 particles), 0.3 s at 20 fps:
/// slabs along x of 0.1-0.25 m, so that the halo (2 h = 4 cm) reaches across a third of a
/// slab and, at 3 ranks, a particle can be a ghost of two ranks.
fn scene(sb: &Sandbox, collision: &str) -> PathBuf {
    std::fs::copy(
        data("scenes/validation/small_tank.obj"),
        sb.path("small_tank.obj"),
    )
    .unwrap();
    sb.write(
        "dam.toml",
        format!(
            "[simulation]\nduration = 0.3\nfps = 20\nparticle_spacing = 0.01\n\
             [domain]\nmin = [-0.05, -0.05, -0.05]\nmax = [0.45, 0.15, 0.35]\n\
             [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.1, 0.2]\n\
             [model]\nmesh = \"small_tank.obj\"\nup_axis = \"z\"\nfluid_side = \"inside\"\n\
             {collision}"
        ),
    )
}

fn grid(sb: &Sandbox) -> PathBuf {
    common::tank_grid_with_volume_map(sb, "small_tank.obj", 0.02, "tank.grid");
    sb.path("tank.grid")
}

/// `simulate` on `ranks` ranks (1: the binary alone, as a user without MPI runs it).
fn simulate(sb: &Sandbox, ranks: usize, out: &str, extra: &[&str]) -> Command {
    let mut command = if ranks == 1 {
        sb.bin(SIMULATE)
    } else {
        let mut c = sb.bin("mpirun");
        c.args(["--oversubscribe", "-np", &ranks.to_string(), SIMULATE]);
        c
    };
    command
        .args(["dam.toml", "-o", out, "--grid", "tank.grid"])
        .args(extra)
        // Root in a container: Open MPI refuses to start without these.
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("RAYON_NUM_THREADS", "1");
    command
}

fn run_ok(sb: &Sandbox, ranks: usize, out: &str, extra: &[&str]) {
    let mut command = simulate(sb, ranks, out, extra);
    command.arg("-q");
    common::run_command(command, None).ok();
}

fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Every frame of `b` is `a`'s bytes, and its checkpoint holds `a`'s state.
fn assert_same_frames(a: &Path, b: &Path) {
    let names: Vec<String> = files(a)
        .into_iter()
        .filter(|n| n.starts_with("frame_"))
        .collect();
    assert_eq!(names.len(), 7, "{names:?}");
    for name in &names {
        assert!(
            same_bytes(&a.join(name), &b.join(name)),
            "{name} of {} differs from {}",
            b.display(),
            a.display()
        );
    }
    assert_same_state(a, b);
}

/// Per particle by id, the bits of its position, velocity, density, pressure and acceleration;
/// the histories; the clock.
type State = (Vec<(u32, [u64; 11])>, Vec<f64>, String);

/// A checkpoint's particles and their accelerations, by id, and its clock: what a resumed run
/// starts from. (A distributed run's checkpoint has a part per rank, each a range of ids, so
/// its bytes are not one process's; its state is, bit for bit.)
fn state(dir: &Path) -> State {
    let text = std::fs::read_to_string(dir.join("..").join("dam.toml")).unwrap();
    let scene = Scene::parse(&text, &dir.join("..").join("dam.toml")).unwrap();
    let checkpoint = Checkpoint::load(dir, &scene).unwrap();
    // Each part's blob: accelerations (a u64 count, then f64s), then the histories.
    let (mut accelerations, mut histories) = (Vec::new(), Vec::new());
    for blob in &checkpoint.solver_states {
        let mut at = 0;
        for array in 0..3 {
            let count = u64::from_le_bytes(blob[at..at + 8].try_into().unwrap()) as usize;
            let values = blob[at + 8..at + 8 + 8 * count]
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().unwrap()));
            if array == 0 {
                accelerations.extend(values);
            } else {
                histories.extend(values);
            }
            at += 8 + 8 * count;
        }
    }
    let p = &checkpoint.particles;
    let mut rows: Vec<(u32, [u64; 11])> = (0..p.len())
        .map(|i| {
            let a = &accelerations[3 * i..3 * i + 3];
            let v = [
                p.position[i].x,
                p.position[i].y,
                p.position[i].z,
                p.velocity[i].x,
                p.velocity[i].y,
                p.velocity[i].z,
                p.density[i],
                p.pressure[i],
                a[0],
                a[1],
                a[2],
            ];
            (p.id[i].0, v.map(f64::to_bits))
        })
        .collect();
    rows.sort_unstable_by_key(|r| r.0);
    let clock = format!(
        "{} {} {} {}",
        checkpoint.frame, checkpoint.time, checkpoint.step, checkpoint.removed
    );
    (rows, histories, clock)
}

fn assert_same_state(a: &Path, b: &Path) {
    let (rows_a, histories_a, clock_a) = state(a);
    let (rows_b, histories_b, clock_b) = state(b);
    assert_eq!(clock_a, clock_b, "checkpoint clocks");
    assert_eq!(rows_a.len(), rows_b.len(), "checkpoint particles");
    assert!(rows_a == rows_b, "the checkpoints' states differ");
    assert!(
        histories_a
            .iter()
            .map(|v| v.to_bits())
            .eq(histories_b.iter().map(|v| v.to_bits())),
        "histories differ"
    );
}

/// Runs the sandbox's scene alone (into `one`) and on 2 and 3 ranks: the frames, the
/// checkpoint and the `histories` of each are the single process's bytes.
fn assert_ranks_agree(sb: &Sandbox, histories: &[&str]) {
    grid(sb);
    run_ok(sb, 1, "one", &[]);
    for ranks in [2, 3] {
        let out = format!("ranks{ranks}");
        run_ok(sb, ranks, &out, &[]);
        assert_same_frames(&sb.path("one"), &sb.path(&out));
        for history in histories {
            assert!(
                same_bytes(&sb.path("one").join(history), &sb.path(&out).join(history)),
                "{history} differs at {ranks} ranks"
            );
        }
    }
}

#[test]
fn two_and_three_ranks_write_the_bytes_of_one_process() {
    let sb = Sandbox::new();
    scene(&sb, "[collision]\nmethod = \"distance\"\n");
    assert_ranks_agree(&sb, &[]);
    // The summary line (rank 0's alone) says what the ranks exchanged.
    let run = common::run_command(simulate(&sb, 2, "loud", &[]), None);
    run.ok();
    let stderr = run.stderr();
    let summaries: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("simulate: "))
        .collect();
    assert_eq!(summaries.len(), 1, "{stderr}");
    assert!(
        summaries[0].contains("4000 particles")
            && summaries[0].contains("2 ranks (slabs along x): halo"),
        "{}",
        summaries[0]
    );
}

#[test]
fn with_volume_map_walls_the_frames_loads_and_gauges_are_the_same() {
    let sb = Sandbox::new();
    // The volume-map walls, with the continuity density they need (the scene's default):
    // the ghosts' velocities at mid-step and densities, and the loads summed on rank 0. The
    // gauges sit on the slabs' cuts (x = 0.1 m at 2 ranks) and at the far wall the surge
    // reaches: their samples gather particles of several ranks.
    scene(
        &sb,
        "[collision]\nmethod = \"volume-map\"\n\
         [[gauge]]\nname = \"floor\"\nkind = \"pressure\"\nposition = [0.1, 0.05, 0.005]\n\
         [[gauge]]\nname = \"wall\"\nkind = \"pressure\"\nposition = [0.395, 0.05, 0.02]\n\
         [[gauge]]\nname = \"flow\"\nkind = \"velocity\"\nposition = [0.15, 0.05, 0.03]\n\
         [[gauge]]\nname = \"depth\"\nkind = \"level\"\nposition = [0.1, 0.05]\n",
    );
    assert_ranks_agree(&sb, &["_loads.parquet", "_gauges.parquet"]);
    let gauges = common::f64_columns(&sb.path("one/_gauges.parquet"));
    for (column, least) in [("floor", 500.0), ("wall", 100.0), ("depth", 0.05)] {
        let largest = gauges[column].iter().fold(0.0f64, |m, v| m.max(*v));
        // Wet gauges (about ρ g 0.2 m = 2 kPa under the column, 0.2 m of water there).
        assert!(largest > least, "gauge {column}: largest {largest}");
    }
    let loads = common::f64_columns(&sb.path("one/_loads.parquet"));
    let largest = loads["fz"].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // Not a vacuous comparison: the water (4 000 × 1 g) weighs on the tank's floor.
    assert!(largest > 20.0, "largest vertical load {largest} N");
}

/// The pids of `parent`'s child processes (the ranks mpirun started).
fn children(parent: u32) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // pid (comm) state ppid ...: the fields after the command's closing parenthesis.
        let after = &stat[stat.rfind(')').unwrap_or(0) + 1..];
        if after.split_whitespace().nth(1) == Some(&parent.to_string()) {
            pids.push(pid);
        }
    }
    pids
}

#[test]
fn a_rank_killed_mid_run_stops_it_and_resume_on_ranks_finishes_it() {
    let sb = Sandbox::new();
    // The volume-map walls: the resumed ranks' ghosts need the checkpoint's accelerations.
    scene(&sb, "[collision]\nmethod = \"volume-map\"\n");
    grid(&sb);
    run_ok(&sb, 1, "reference", &[]);

    let mut command = simulate(&sb, 2, "killed", &[]);
    command.stdout(Stdio::null()).stderr(Stdio::piped());
    let mut mpirun = command.spawn().unwrap();
    let killed = sb.path("killed");
    let started = Instant::now();
    while !killed.join("frame_000002.parquet").exists() {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no frame 2 after 2 min"
        );
        assert!(mpirun.try_wait().unwrap().is_none(), "run ended early");
        std::thread::sleep(Duration::from_millis(2));
    }
    let ranks = children(mpirun.id());
    assert_eq!(ranks.len(), 2, "mpirun's children: {ranks:?}");
    // The last rank (rank 0 writes the frames; any rank's death must stop the run).
    let victim = *ranks.iter().max().unwrap();
    Command::new("kill")
        .args(["-KILL", &victim.to_string()])
        .status()
        .unwrap();
    let output = mpirun.wait_with_output().unwrap();
    assert!(!output.status.success(), "the run went on without a rank");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("signal 9") || stderr.contains("Killed"),
        "mpirun names the dead rank's signal:\n{stderr}"
    );
    // Only complete frames: each one reads whole, and nothing temporary is left.
    let frames: Vec<String> = files(&killed)
        .into_iter()
        .filter(|n| n.starts_with("frame_"))
        .collect();
    assert!(
        frames.len() < 7,
        "the run finished before the kill: {frames:?}"
    );
    for name in &frames {
        let read = floodsph::frames::read_frame(killed.join(name), None)
            .unwrap_or_else(|e| panic!("{name} unreadable after the kill: {e}"));
        assert_eq!(read.len(), 4000, "{name}");
    }
    // A rank killed inside a shared write leaves its temporary (hidden from pyarrow by its
    // dot); the next run's start removes it.
    assert!(
        files(&killed)
            .iter()
            .all(|n| !n.contains(".tmp") || (n.starts_with('.') && n.ends_with(".shared.tmp"))),
        "{:?}",
        files(&killed)
    );
    run_ok(&sb, 2, "killed", &["--resume"]);
    assert!(
        files(&killed).iter().all(|n| !n.contains(".tmp")),
        "{:?}",
        files(&killed)
    );
    assert_same_frames(&sb.path("reference"), &killed);
}

#[test]
fn what_a_distributed_run_does_not_do_is_refused_before_any_output() {
    let sb = Sandbox::new();
    scene(&sb, "");
    grid(&sb);
    for (collision, needles) in [
        (
            "[collision]\nmethod = \"volume-map\"\n[solver]\nkind = \"dfsph\"\n",
            &["solver.kind", "\"wcsph\""][..],
        ),
        (
            "[collision]\nmethod = \"distance\"\n[neighbour_search]\nmethod = \"hash\"\n",
            &["neighbour_search.method", "\"cell-index\""][..],
        ),
    ] {
        scene(&sb, collision);
        let run = common::run_command(simulate(&sb, 2, "out", &[]), None);
        assert_ne!(run.code(), 0, "{collision}");
        let line = run
            .stderr()
            .lines()
            .find(|l| l.starts_with("error: "))
            .unwrap_or_else(|| panic!("no error line:\n{}", run.stderr()))
            .to_string();
        for needle in needles {
            assert!(line.contains(needle), "`{needle}` not in `{line}`");
        }
        assert!(!sb.path("out").exists(), "{collision}: output written");
    }
}
