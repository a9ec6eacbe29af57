//! The `reconstruct` binary as a user runs it, on real `simulate` output of the small tank
//! (tests/common/tank.rs): bad input (exit 2, one `error:` line naming the file and the problem,
//! no output left), empty frames, frame selection, pipes, determinism across thread counts, and
//! the fitted surface against the tank's analytic walls.

mod common;
#[path = "common/tank.rs"]
mod tank;

use common::{python, run_command, same_bytes, Run, Sandbox};
use floodsph::collision::FluidSide;
use floodsph::distance_grid::DistanceGrid;
use floodsph::geometry::Vec3;
use floodsph::ply::read_ply;
use tank::{tank_run, SUPPORT_RADIUS, TANK_MAX};

const RECONSTRUCT: &str = env!("CARGO_BIN_EXE_reconstruct");

fn reconstruct(sb: &Sandbox, args: &[&str]) -> Run {
    sb.run(RECONSTRUCT, args, None)
}

/// Runs the venv's Python on `script` with `args`; returns stdout.
fn py(script: &str, args: &[&str]) -> String {
    let mut command = std::process::Command::new(python());
    command.arg("-c").arg(script).args(args);
    run_command(command, None).ok()
}

/// The `(particles, triangles)` of `reconstruct`'s summary line on stderr.
fn summary_counts(run: &Run) -> (usize, usize) {
    let stderr = run.stderr();
    let line = stderr
        .lines()
        .rfind(|l| l.starts_with("reconstruct:"))
        .unwrap_or_else(|| panic!("no summary line in:\n{stderr}"));
    let number = |unit: &str| -> usize {
        let words: Vec<&str> = line.split([' ', ',']).filter(|w| !w.is_empty()).collect();
        let at = words.iter().position(|w| *w == unit).unwrap();
        words[at - 1].parse().unwrap()
    };
    (number("particles"), number("triangles"))
}

/// A bad run: exit 2, exactly one line on stderr (`-q`: no summary), naming every `needle`;
/// the line.
fn refused(run: &Run, needles: &[&str]) -> String {
    let line = run.bad_input(needles);
    assert_eq!(
        run.stderr().lines().count(),
        1,
        "more than one line:\n{}",
        run.stderr()
    );
    line
}

#[test]
fn bad_input_is_refused_with_one_line_and_no_output() {
    let sb = Sandbox::new();
    let run = tank_run(&sb, 0.04);
    let frames = run.frames.to_str().unwrap();
    let grid = run.grid.to_str().unwrap();
    let frame2 = run.frames.join("frame_000002.parquet");

    // Not a Parquet file.
    sb.write("notes.parquet", "x,y,z\n0,0,0\n");
    refused(
        &reconstruct(&sb, &["notes.parquet", "--grid", grid, "-o", "a.ply", "-q"]),
        &["notes.parquet", "not a Parquet"],
    );
    // A Parquet file without the column `x` (written by pyarrow, floodsph metadata kept).
    py(
        "import sys, pyarrow.parquet as pq; \
         pq.write_table(pq.read_table(sys.argv[1]).drop_columns(['x']), sys.argv[2])",
        &[
            frame2.to_str().unwrap(),
            sb.path("no_x.parquet").to_str().unwrap(),
        ],
    );
    refused(
        &reconstruct(&sb, &["no_x.parquet", "--grid", grid, "-o", "b.ply", "-q"]),
        &["no_x.parquet", "missing column `x`"],
    );
    // A frame that does not exist: the error says which do, naming the directory once.
    let line = refused(
        &reconstruct(
            &sb,
            &[frames, "--frame", "99", "--grid", grid, "-o", "c.ply", "-q"],
        ),
        &["frames", "frame 99 does not exist", "0..=4"],
    );
    assert_eq!(line.matches(frames).count(), 1, "{line}");
    let line = refused(
        &reconstruct(
            &sb,
            &[frames, "--frames", "7..9", "--grid", grid, "-o", "d", "-q"],
        ),
        &["frames", "no frames in 7..=9"],
    );
    assert_eq!(line.matches(frames).count(), 1, "{line}");
    // Frame 2 fitted onto `grid`, into `out`.
    let frame2_onto = |grid: &str, out: &str| {
        reconstruct(
            &sb,
            &[frames, "--frame", "2", "--grid", grid, "-o", out, "-q"],
        )
    };
    // A grid that cannot be read, named once.
    let line = refused(
        &frame2_onto("none.grid", "c.ply"),
        &["none.grid", "cannot read"],
    );
    assert_eq!(line.matches("none.grid").count(), 1, "{line}");
    // A grid built from another mesh (one vertex moved by 1 cm): the frames' recorded mesh
    // hash does not match it.
    let obj = std::fs::read_to_string(&run.mesh).unwrap();
    let other = obj.replace("\nv 0.4 0 0\n", "\nv 0.41 0 0\n");
    assert_ne!(obj, other);
    let other_mesh = sb.write("other.obj", other);
    let other_grid = tank::preprocess(&sb, &other_mesh, 0.01, 0.04, "other.grid");
    refused(
        &frame2_onto(other_grid.to_str().unwrap(), "e.ply"),
        &["other.grid", "another mesh", "preprocess"],
    );
    // Frames that collided with a model, without --grid.
    refused(
        &reconstruct(&sb, &[frames, "--frame", "2", "-o", "f.ply", "-q"]),
        &["frames", "--grid"],
    );
    // A malformed --frames range.
    refused(
        &reconstruct(
            &sb,
            &[frames, "--frames", "3..1", "--grid", grid, "-o", "g", "-q"],
        ),
        &["--frames", "3..1"],
    );
    // Several frames into a file name (existing or not), or to stdout.
    sb.write("h.ply", "");
    for output in ["h.ply", "i.ply", "-"] {
        refused(
            &reconstruct(&sb, &[frames, "--all", "--grid", grid, "-o", output, "-q"]),
            &[output, "several frames need a directory"],
        );
    }
    assert_eq!(std::fs::read(sb.path("h.ply")).unwrap(), b"");
    std::fs::remove_file(sb.path("h.ply")).unwrap();
    for name in [
        "a.ply", "b.ply", "c.ply", "d", "e.ply", "f.ply", "g", "i.ply",
    ] {
        assert!(!sb.path(name).exists(), "{name} was left behind");
    }
    // Nothing else appeared either (no temporary files).
    let files = sb.files();
    assert!(
        files
            .iter()
            .all(|f| !f.contains(".tmp") && !f.ends_with(".ply")),
        "{files:?}"
    );
}

/// A directory without frame files (`--all`) says so, naming the directory once (it used to
/// say `no frames in 0..=4294967295`, the directory twice).
#[test]
fn a_directory_without_frames_is_refused_saying_so() {
    let sb = Sandbox::new();
    std::fs::create_dir(sb.path("empty")).unwrap();
    sb.write("empty/notes.txt", "not a frame");
    let line = refused(
        &reconstruct(&sb, &["empty", "--all", "--no-fit", "-o", "out", "-q"]),
        &["empty: the directory holds no frame_NNNNNN.parquet files"],
    );
    assert_eq!(line.matches("empty").count(), 1, "{line}");
    assert!(!line.contains("4294967295"), "{line}");
    assert!(!sb.path("out").exists());
}

#[test]
fn empty_frames_give_empty_meshes() {
    let sb = Sandbox::new();
    // A real run whose fluid falls out of the domain: 50 particles in frames 0 and 1 (t = 0,
    // 0.1 s: a fall of 5 cm, still inside), none in frame 2 (t = 0.2 s: 20 cm, below the
    // domain's floor at -5 cm), no model.
    sb.write(
        "fall.toml",
        "[simulation]\nduration = 0.2\nfps = 10\nparticle_spacing = 0.02\n\
         [domain]\nmin = [-0.05, -0.05, -0.05]\nmax = [0.15, 0.15, 0.15]\n\
         [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.1, 0.1, 0.04]\n",
    );
    sb.run(tank::SIMULATE, &["fall.toml", "-q", "-o", "fall"], None)
        .ok();
    let run = reconstruct(&sb, &["fall", "--all", "-o", "surfaces"]);
    run.ok();
    let (particles, _) = summary_counts(&run);
    assert_eq!(particles, 100, "50 + 50 + 0 particles");
    let empty = read_ply(&sb.path("surfaces/surface_000002.ply")).unwrap();
    assert!(empty.positions.is_empty() && empty.triangles.is_empty());
    let full = read_ply(&sb.path("surfaces/surface_000001.ply")).unwrap();
    assert!(!full.triangles.is_empty());

    // The same for a frame of a run with a model (rows removed by pyarrow, metadata kept),
    // fitted with the grid: an empty mesh, no error.
    let tank = tank_run(&sb, 0.04);
    std::fs::create_dir(sb.path("crafted")).unwrap();
    py(
        "import sys, pyarrow.parquet as pq; \
         pq.write_table(pq.read_table(sys.argv[1]).slice(0, 0), sys.argv[2])",
        &[
            tank.frames.join("frame_000003.parquet").to_str().unwrap(),
            sb.path("crafted/frame_000003.parquet").to_str().unwrap(),
        ],
    );
    let grid = tank.grid.to_str().unwrap();
    let run = reconstruct(
        &sb,
        &["crafted", "--frame", "3", "--grid", grid, "-o", "e.ply"],
    );
    run.ok();
    assert_eq!(summary_counts(&run), (0, 0));
    let empty = read_ply(&sb.path("e.ply")).unwrap();
    assert!(empty.positions.is_empty() && empty.triangles.is_empty());
}

#[test]
fn frame_selection_writes_the_right_files() {
    let sb = Sandbox::new();
    let run = tank_run(&sb, 0.04);
    let frames = run.frames.to_str().unwrap();
    let grid = run.grid.to_str().unwrap();
    let listing = |dir: &str| -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(sb.path(dir))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    let names = |frames: &[u32]| -> Vec<String> {
        frames
            .iter()
            .map(|&f| format!("surface_{f:06}.ply"))
            .collect()
    };

    reconstruct(&sb, &[frames, "--all", "--grid", grid, "-o", "all", "-q"]).ok();
    assert_eq!(listing("all"), names(&tank::FRAMES));
    // A directory without a selection is every frame too.
    reconstruct(&sb, &[frames, "--grid", grid, "-o", "default", "-q"]).ok();
    assert_eq!(listing("default"), names(&tank::FRAMES));
    reconstruct(
        &sb,
        &[
            frames, "--frames", "1..3", "--grid", grid, "-o", "some", "-q",
        ],
    )
    .ok();
    assert_eq!(listing("some"), names(&[1, 2, 3]));
    // A range reaching past the last frame takes those that exist.
    reconstruct(
        &sb,
        &[
            frames, "--frames", "3..50", "--grid", grid, "-o", "tail", "-q",
        ],
    )
    .ok();
    assert_eq!(listing("tail"), names(&[3, 4]));
    reconstruct(
        &sb,
        &[
            frames, "--frame", "2", "--grid", grid, "-o", "two.ply", "-q",
        ],
    )
    .ok();
    // One frame file as input gives the same surface as the directory.
    let file = run.frames.join("frame_000004.parquet");
    reconstruct(
        &sb,
        &[
            file.to_str().unwrap(),
            "--grid",
            grid,
            "-o",
            "four.ply",
            "-q",
        ],
    )
    .ok();

    for (single, frame) in [("two.ply", 2), ("four.ply", 4)] {
        let from_all = sb.path("all").join(format!("surface_{frame:06}.ply"));
        assert!(same_bytes(&sb.path(single), &from_all), "{single}");
    }
    for frame in [1u32, 2, 3] {
        let name = format!("surface_{frame:06}.ply");
        assert!(same_bytes(
            &sb.path("some").join(&name),
            &sb.path("all").join(&name)
        ));
    }
    // The frames differ (the water moves): the selection really picked different frames.
    assert!(!same_bytes(
        &sb.path("all/surface_000000.ply"),
        &sb.path("all/surface_000002.ply")
    ));
}

#[test]
fn a_frame_through_pipes_reads_back_with_the_summary_counts() {
    let sb = Sandbox::new();
    let run = tank_run(&sb, 0.04);
    let grid = run.grid.to_str().unwrap();
    let frame = std::fs::read(run.frames.join("frame_000002.parquet")).unwrap();
    // `cat frame.parquet | reconstruct - -o - > s.ply`
    let piped = sb.run(RECONSTRUCT, &["-", "--grid", grid, "-o", "-"], Some(&frame));
    piped.ok();
    let ply = sb.write("s.ply", &piped.output.stdout);
    let (particles, triangles) = summary_counts(&piped);
    assert_eq!(particles, 250);
    let mesh = read_ply(&ply).unwrap();
    assert_eq!(mesh.triangles.len(), triangles);
    assert!(triangles > 100, "a real surface: {triangles} triangles");
    assert_eq!(mesh.normals.len(), mesh.positions.len());
    // trimesh, an independent PLY reader (process=False: no merging or repair).
    let counts = py(
        "import sys, trimesh; m = trimesh.load(sys.argv[1], process=False); \
         print(len(m.vertices), len(m.faces))",
        &[ply.to_str().unwrap()],
    );
    assert_eq!(
        counts.trim(),
        format!("{} {}", mesh.positions.len(), triangles)
    );
    // The same bytes as from the file.
    let file = run.frames.join("frame_000002.parquet");
    reconstruct(
        &sb,
        &[file.to_str().unwrap(), "--grid", grid, "-o", "f.ply", "-q"],
    )
    .ok();
    assert!(same_bytes(&ply, &sb.path("f.ply")));
}

#[test]
fn surfaces_are_identical_with_one_and_two_threads() {
    let sb = Sandbox::new();
    let run = tank_run(&sb, 0.04);
    for threads in ["1", "2"] {
        let mut command = sb.bin(RECONSTRUCT);
        command.env("RAYON_NUM_THREADS", threads).args([
            run.frames.to_str().unwrap(),
            "--all",
            "--smoothing",
            "3",
            "--grid",
            run.grid.to_str().unwrap(),
            "-o",
            &format!("threads{threads}"),
            "-q",
        ]);
        run_command(command, None).ok();
    }
    for frame in tank::FRAMES {
        let name = format!("surface_{frame:06}.ply");
        assert!(
            same_bytes(
                &sb.path("threads1").join(&name),
                &sb.path("threads2").join(&name)
            ),
            "{name} differs between 1 and 2 threads"
        );
    }
}

/// Distance from `p` to the tank's nearest wall, positive inside (the fluid side): for a point
/// inside a box the nearest surface point lies on the nearest face plane.
fn wall_distance(p: &[f32; 3]) -> f64 {
    (0..3)
        .map(|a| (p[a] as f64).min(TANK_MAX[a] - p[a] as f64))
        .fold(f64::INFINITY, f64::min)
}

/// After fitting (Eq 21) no vertex is behind a wall, and every vertex that ends within the
/// fitting distance d_s = h of a wall lies on it. The grid's band (8 cm) reaches past d_s, so
/// vertices between d_s and the band's edge are where the grid answers but fitting must leave
/// them alone.
#[test]
fn fitted_surfaces_lie_on_the_walls_and_never_behind_them() {
    let sb = Sandbox::new();
    let run = tank_run(&sb, 0.08);
    let grid_path = run.grid.to_str().unwrap();
    reconstruct(
        &sb,
        &[
            run.frames.to_str().unwrap(),
            "--all",
            "--grid",
            grid_path,
            "-o",
            "fit",
            "-q",
        ],
    )
    .ok();
    reconstruct(
        &sb,
        &[
            run.frames.to_str().unwrap(),
            "--all",
            "--no-fit",
            "-o",
            "raw",
            "-q",
        ],
    )
    .ok();
    let grid = DistanceGrid::load(&run.grid).unwrap();
    // Tolerances. On the wall: the brief's 1e-5 m; the closest point is exact in f64 and the
    // PLY stores f32, whose rounding (half an ulp of 0.4, 1.5e-8 m) is far below it. Behind the
    // wall: 4 ulp of the largest coordinate (f32 rounding of a vertex that sits on the wall).
    let on_wall = 1e-5;
    let behind = 4.0 * f32::EPSILON as f64;
    let (mut on, mut off, mut raw_near) = (0, 0, 0);
    for frame in tank::FRAMES {
        let name = format!("surface_{frame:06}.ply");
        let fitted = read_ply(&sb.path("fit").join(&name)).unwrap();
        assert!(!fitted.triangles.is_empty());
        for p in &fitted.positions {
            let d = wall_distance(p);
            assert!(
                d >= -behind,
                "frame {frame}: vertex {p:?} {d} m behind a wall"
            );
            let q = grid
                .query(&Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
                .expect("every point of the tank is within 5 cm (its half-width in y) of a wall, inside the 8 cm band");
            assert!(
                FluidSide::Inside.fluid_distance(q.signed_distance) >= -behind,
                "frame {frame}: grid puts {p:?} behind the model"
            );
            if d < SUPPORT_RADIUS * (1.0 - 1e-6) {
                assert!(
                    d <= on_wall,
                    "frame {frame}: vertex {p:?} {d} m from a wall, within d_s but not on it"
                );
                on += 1;
            } else {
                off += 1;
            }
        }
        // Without fitting, the colour field's surface floats in front of the walls.
        let raw = read_ply(&sb.path("raw").join(&name)).unwrap();
        raw_near += raw
            .positions
            .iter()
            .filter(|p| (on_wall..SUPPORT_RADIUS).contains(&wall_distance(p)))
            .count();
    }
    eprintln!(
        "fitted: {on} vertices on walls, {off} farther than d_s; unfitted near walls: {raw_near}"
    );
    assert!(on > 100 && off > 100, "on {on}, off {off}");
    assert!(
        raw_near > 100,
        "the unfitted surface was already on the walls"
    );
}
