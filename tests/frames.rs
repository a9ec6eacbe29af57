//! Parquet frames and the checkpoint: round trips, atomicity, errors, and the directory as
//! pandas and pyarrow see it (through the test venv's Python).

mod common;

use floodsph::frames::{
    list_frames, read_frame, read_frame_bytes, Checkpoint, CheckpointRef, FrameWriter, FramesError,
    SolverStateRef, StateArray,
};
use floodsph::geometry::Vec3;
use floodsph::particles::Particles;
use floodsph::scene::Scene;
use std::path::Path;
use std::process::Command;

fn dam_break() -> Scene {
    Scene::load(common::data("scenes/dam_break.toml")).unwrap()
}

/// A deterministic, non-trivial state for frame `frame`: the dam break's lattice moved and
/// given velocities, density and pressure that differ per particle; particles with id % 7 == 3
/// already removed (ids have gaps), and the arrays in a scrambled order, as after the neighbour
/// search's sort.
fn state(scene: &Scene, frame: u32) -> Particles {
    let mut p = Particles::at_rest(scene.fluid_positions(), scene.physics.rest_density);
    let t = frame as f64 * 0.1;
    for i in 0..p.len() {
        let s = (i as f64 * 0.618_033_988_75).fract();
        p.position[i] += Vec3::new(t * (1.0 + s), 0.01 * s, -0.5 * t * t * s);
        p.velocity[i] = Vec3::new(1.0 + s, -s / 3.0, -t * s);
        p.density[i] = 1000.0 + 10.0 * s - t;
        p.pressure[i] = 1.0e4 * (s - 0.5) + t;
    }
    let keep: Vec<bool> = p.id.iter().map(|id| id.0 % 7 != 3).collect();
    p.retain(&keep);
    let n = p.len() as u32;
    // A permutation by construction: the indices sorted by a multiplicative hash.
    let mut order: Vec<u32> = (0..n).collect();
    order.sort_by_key(|&i| (i.wrapping_mul(2_654_435_761) ^ frame, i));
    let mut scratch = Default::default();
    p.permute(&order, &mut scratch);
    p
}

fn write_run(dir: &Path, scene: &Scene, frames: u32) -> Vec<Particles> {
    let mut writer = FrameWriter::new(dir, scene).unwrap();
    (0..frames)
        .map(|frame| {
            let p = state(scene, frame);
            writer
                .write_frame(frame, scene.frame_time(frame), &p)
                .unwrap();
            p
        })
        .collect()
}

/// The frame as the writer must have stored it: sorted by id, f64 rounded to f32 (`as f32`,
/// round-to-nearest: the reader must give back exactly these values).
fn assert_matches(frame: &floodsph::frames::FrameData, p: &Particles) {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&i| p.id[i]);
    assert_eq!(frame.len(), p.len());
    let velocity = frame.velocity.as_ref().unwrap();
    let density = frame.density.as_ref().unwrap();
    let pressure = frame.pressure.as_ref().unwrap();
    for (row, &i) in order.iter().enumerate() {
        assert_eq!(frame.id[row], p.id[i].0);
        let f = |v: &Vec3| [v.x as f32, v.y as f32, v.z as f32];
        assert_eq!(frame.position[row], f(&p.position[i]), "row {row}");
        assert_eq!(velocity[row], f(&p.velocity[i]));
        assert_eq!(density[row], p.density[i] as f32);
        assert_eq!(pressure[row], p.pressure[i] as f32);
    }
}

#[test]
fn three_frames_read_back_exactly_to_f32() {
    let scene = dam_break();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let states = write_run(&out, &scene, 3);
    assert_eq!(list_frames(&out).unwrap(), vec![0, 1, 2]);
    for (frame, p) in states.iter().enumerate() {
        let frame = frame as u32;
        let by_dir = read_frame(&out, Some(frame)).unwrap();
        assert_eq!(by_dir.frame, frame);
        assert_eq!(
            by_dir.time,
            scene.frame_time(frame),
            "time is stored as f64"
        );
        assert_matches(&by_dir, p);
        // The same frame read alone from its file, with or without the frame number, and
        // from bytes (standard input).
        let file = out.join(format!("frame_{frame:06}.parquet"));
        assert_eq!(read_frame(&file, None).unwrap(), by_dir);
        assert_eq!(read_frame(&file, Some(frame)).unwrap(), by_dir);
        let bytes = std::fs::read(&file).unwrap();
        assert_eq!(read_frame_bytes(bytes, "<stdin>", None).unwrap(), by_dir);
    }
    let metadata = read_frame(&out, Some(0)).unwrap().metadata;
    assert_eq!(metadata.format_version, Some(1));
    assert_eq!(
        metadata.toolkit_version.as_deref(),
        Some(env!("CARGO_PKG_VERSION"))
    );
    assert_eq!(metadata.scene_hash, Some(scene.hash().to_hex()));
    let recorded = metadata.scene().unwrap().unwrap();
    assert_eq!(recorded.to_json(), scene.to_json());
    assert_eq!(
        recorded.physics.support_radius,
        scene.physics.support_radius
    );
}

#[test]
fn same_state_in_any_order_gives_identical_bytes() {
    let scene = dam_break();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let p = state(&scene, 2);
    FrameWriter::new(&a, &scene)
        .unwrap()
        .write_frame(2, 0.2, &p)
        .unwrap();
    let mut shuffled = p.clone();
    let n = p.len() as u32;
    let reverse: Vec<u32> = (0..n).rev().collect();
    shuffled.permute(&reverse, &mut Default::default());
    FrameWriter::new(&b, &scene)
        .unwrap()
        .write_frame(2, 0.2, &shuffled)
        .unwrap();
    assert!(common::same_bytes(
        &a.join("frame_000002.parquet"),
        &b.join("frame_000002.parquet")
    ));
}

#[test]
fn missing_frames_and_bad_files_are_named() {
    let scene = dam_break();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    write_run(&out, &scene, 3);
    let message = |e: FramesError| floodsph::cli::chain(&e);

    let error = message(read_frame(&out, Some(42)).unwrap_err());
    assert_eq!(
        error,
        format!(
            "{}: frame 42 does not exist: frames are 0..=2",
            out.display()
        )
    );
    let error = message(read_frame(&out, None).unwrap_err());
    assert!(
        error.contains("is a directory of frames (frames are 0..=2)"),
        "{error}"
    );
    let file = out.join("frame_000001.parquet");
    let error = message(read_frame(&file, Some(2)).unwrap_err());
    assert!(
        error.contains("frame 2 does not exist: frames are 1"),
        "{error}"
    );

    let garbage = dir.path().join("garbage.parquet");
    std::fs::write(&garbage, b"this is not parquet at all").unwrap();
    let error = message(read_frame(&garbage, None).unwrap_err());
    assert!(
        error.starts_with(&format!(
            "{}: not a Parquet frame file: ",
            garbage.display()
        )),
        "{error}"
    );
    // A frame cut short (what a non-atomic writer would leave) is refused, not misread.
    let bytes = std::fs::read(&file).unwrap();
    let error =
        message(read_frame_bytes(bytes[..bytes.len() / 2].to_vec(), "<stdin>", None).unwrap_err());
    assert!(
        error.starts_with("<stdin>: not a Parquet frame file"),
        "{error}"
    );
    let error = message(read_frame(dir.path().join("none.parquet"), None).unwrap_err());
    assert!(error.starts_with("reading "), "{error}");
}

/// Writes a Parquet file with the given columns (all f32 except as named) through the same
/// parquet crate, to check the reader's column checks.
fn foreign_parquet(path: &Path, columns: &[(&str, arrow_schema::DataType)]) {
    use arrow_array::{ArrayRef, Float32Array, Float64Array, RecordBatch, UInt32Array};
    use arrow_schema::{DataType, Field, Schema};
    use std::sync::Arc;
    let fields: Vec<Field> = columns
        .iter()
        .map(|(n, t)| Field::new(*n, t.clone(), false))
        .collect();
    let arrays: Vec<ArrayRef> = columns
        .iter()
        .map(|(_, t)| match t {
            DataType::UInt32 => Arc::new(UInt32Array::from(vec![0u32, 1])) as ArrayRef,
            DataType::Float64 => Arc::new(Float64Array::from(vec![0.0, 1.0])),
            _ => Arc::new(Float32Array::from(vec![0.0f32, 1.0])),
        })
        .collect();
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays).unwrap();
    let file = std::fs::File::create(path).unwrap();
    let mut writer = parquet::arrow::ArrowWriter::try_new(file, schema, None).unwrap();
    writer.write(&batch).unwrap();
    writer.close().unwrap();
}

#[test]
fn wrong_columns_are_refused_by_name() {
    use arrow_schema::DataType::{Float32, Float64, UInt32};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("foreign.parquet");
    let base = [
        ("frame", UInt32),
        ("time", Float64),
        ("id", UInt32),
        ("y", Float32),
        ("z", Float32),
    ];
    foreign_parquet(&path, &base);
    let error = floodsph::cli::chain(&read_frame(&path, None).unwrap_err());
    assert_eq!(error, format!("{}: missing column `x`", path.display()));

    let mut with_x64 = base.to_vec();
    with_x64.push(("x", Float64));
    foreign_parquet(&path, &with_x64);
    let error = floodsph::cli::chain(&read_frame(&path, None).unwrap_err());
    assert_eq!(
        error,
        format!(
            "{}: column `x` is Float64, expected Float32",
            path.display()
        )
    );

    // The right columns without floodsph metadata (a file re-saved by another tool) are read;
    // dropped optional columns come back as None.
    let mut good = base.to_vec();
    good.push(("x", Float32));
    foreign_parquet(&path, &good);
    // Its `frame` column is [0, 1]: two frames in one file, each readable by number.
    let error = floodsph::cli::chain(&read_frame(&path, None).unwrap_err());
    assert!(error.ends_with("holds several frames (frames are 0..=1): say which frame to read"));
    let frame = read_frame(&path, Some(1)).unwrap();
    assert_eq!((frame.frame, frame.time), (1, 1.0));
    assert_eq!(frame.id, vec![1]);
    assert_eq!(frame.position, vec![[1.0, 1.0, 1.0]]);
    assert_eq!(frame.velocity, None);
    assert_eq!(frame.density, None);
    assert_eq!(frame.metadata.scene_json, None);
}

#[test]
fn a_killed_write_leaves_earlier_frames_readable() {
    let scene = dam_break();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let states = write_run(&out, &scene, 2);
    // What a kill during frame 2 leaves: a half-written dot-prefixed temporary (the rename
    // into place never happened), next to the checkpoint.
    let full = std::fs::read(out.join("frame_000001.parquet")).unwrap();
    std::fs::write(
        out.join(".frame_000002.parquet.4242.tmp"),
        &full[..full.len() / 3],
    )
    .unwrap();
    // The driver saves without copying its state.
    CheckpointRef {
        scene_hash: scene.hash(),
        frame: 1,
        time: 0.1,
        step: 10,
        removed: 0,
        particles: &states[1],
        solver_state: SolverStateRef::Arrays(&[
            StateArray::Vectors(&[Vec3::new(1.0, 2.0, 3.0)]),
            StateArray::Scalars(&[0.5]),
        ]),
    }
    .save(&out)
    .unwrap();
    let resumed = Checkpoint::load(&out, &scene).unwrap();
    assert_eq!((resumed.frame, resumed.step), (1, 10));
    assert_eq!(resumed.particles, states[1]);
    // The solver's arrays, written straight into the file: each its value count, its values.
    let mut blob = Vec::new();
    for values in [&[1.0f64, 2.0, 3.0][..], &[0.5]] {
        blob.extend_from_slice(&(values.len() as u64).to_le_bytes());
        values
            .iter()
            .for_each(|v| blob.extend_from_slice(&v.to_le_bytes()));
    }
    assert_eq!(resumed.solver_states, vec![blob]);
    // The state from the checkpoint writes the same frame, byte for byte.
    let again = dir.path().join("again");
    FrameWriter::new(&again, &scene)
        .unwrap()
        .write_frame(1, scene.frame_time(1), &resumed.particles)
        .unwrap();
    assert!(common::same_bytes(
        &again.join("frame_000001.parquet"),
        &out.join("frame_000001.parquet")
    ));
    assert_eq!(list_frames(&out).unwrap(), vec![0, 1]);
    assert_matches(&read_frame(&out, Some(1)).unwrap(), &states[1]);
    let error = floodsph::cli::chain(&read_frame(&out, Some(2)).unwrap_err());
    assert!(
        error.ends_with("frame 2 does not exist: frames are 0..=1"),
        "{error}"
    );
    // pyarrow sees exactly the two whole frames.
    let script = "import pandas as pd, sys; df = pd.read_parquet(sys.argv[1]); \
                  print(len(df), sorted(df.frame.unique().tolist()))";
    let run = common::run_command(
        {
            let mut c = Command::new(common::python());
            c.args(["-c", script, out.to_str().unwrap()]);
            c
        },
        None,
    );
    assert_eq!(run.ok().trim(), format!("{} [0, 1]", 2 * states[0].len()));

    // Resuming after frame 1 keeps frames 0 and 1 and the checkpoint, and clears the
    // temporary; a fresh run clears everything of the old run.
    FrameWriter::resume(&out, &scene, 2).unwrap();
    assert_eq!(list_frames(&out).unwrap(), vec![0, 1]);
    assert!(out.join("_checkpoint.bin").exists());
    assert!(!out.join(".frame_000002.parquet.4242.tmp").exists());
    FrameWriter::resume(&out, &scene, 1).unwrap();
    assert_eq!(list_frames(&out).unwrap(), vec![0]);
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    FrameWriter::new(&out, &scene).unwrap();
    assert_eq!(list_frames(&out).unwrap(), Vec::<u32>::new());
    assert!(!out.join("_checkpoint.bin").exists());
    assert!(
        out.join("notes.txt").exists(),
        "files that are not ours are left alone"
    );
}

#[test]
fn checkpoint_round_trip_is_exact_and_refuses_another_scene() {
    let scene = dam_break();
    let dir = tempfile::tempdir().unwrap();
    let mut particles = state(&scene, 5);
    // Values that a lossy encoding would change.
    particles.position[0] = Vec3::new(0.1 + 0.2, -0.0, 1e-300);
    particles.velocity[1] = Vec3::new(f64::MIN_POSITIVE, f64::MAX, -1.0 / 3.0);
    let checkpoint = Checkpoint {
        scene_hash: scene.hash(),
        frame: 5,
        time: 5.0 / 30.0,
        step: 1234,
        removed: 17,
        particles,
        solver_states: vec![(0..=255u8).collect()],
    };
    checkpoint.save(dir.path()).unwrap();
    let back = Checkpoint::load(dir.path(), &scene).unwrap();
    assert_eq!(back, checkpoint);
    assert_eq!(back.particles.position[0].y.to_bits(), (-0.0f64).to_bits());
    assert_eq!(back.particles.id[0], checkpoint.particles.id[0]);

    // Another scene: refused with the remedy.
    let other = Scene::parse(
        &std::fs::read_to_string(common::data("scenes/dam_break.toml"))
            .unwrap()
            .replace("fps = 30", "fps = 25"),
        &common::data("scenes/dam_break.toml"),
    )
    .unwrap();
    let error = floodsph::cli::chain(&Checkpoint::load(dir.path(), &other).unwrap_err());
    assert!(
        error.contains("_checkpoint.bin: written for another scene"),
        "{error}"
    );
    assert!(
        error.contains(&format!(
            "delete {} or run without --resume",
            dir.path().display()
        )),
        "{error}"
    );
    assert!(!error.contains('\n'));

    // A damaged checkpoint: refused, not misread.
    let path = dir.path().join("_checkpoint.bin");
    let mut bytes = std::fs::read(&path).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 1;
    std::fs::write(&path, &bytes).unwrap();
    let error = floodsph::cli::chain(&Checkpoint::load(dir.path(), &scene).unwrap_err());
    assert!(error.contains("corrupt (checksum mismatch"), "{error}");
    std::fs::write(&path, &bytes[..100]).unwrap();
    let error = floodsph::cli::chain(&Checkpoint::load(dir.path(), &scene).unwrap_err());
    assert!(error.contains("corrupt"), "{error}");
    std::fs::remove_file(&path).unwrap();
    let error = floodsph::cli::chain(&Checkpoint::load(dir.path(), &scene).unwrap_err());
    assert!(error.contains("no checkpoint to resume from"), "{error}");
    assert_eq!(
        floodsph::cli::Classify::exit_kind(&Checkpoint::load(dir.path(), &scene).unwrap_err()),
        floodsph::cli::ExitKind::BadInput
    );
}

#[test]
fn dropped_columns_are_not_written() {
    let text = std::fs::read_to_string(common::data("scenes/dam_break.toml")).unwrap()
        + "\n[output]\ncolumns = [\"frame\", \"time\", \"id\", \"x\", \"y\", \"z\", \"pressure\"]\n";
    let scene = Scene::parse(&text, &common::data("scenes/dam_break.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = state(&scene, 1);
    FrameWriter::new(dir.path(), &scene)
        .unwrap()
        .write_frame(1, 0.1, &p)
        .unwrap();
    let frame = read_frame(dir.path(), Some(1)).unwrap();
    assert_eq!(frame.velocity, None);
    assert_eq!(frame.density, None);
    assert_eq!(frame.pressure.as_ref().unwrap().len(), p.len());
}

#[test]
fn pandas_reads_the_directory_as_one_table() {
    let scene = dam_break();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let states = write_run(&out, &scene, 3);
    // Files pyarrow must ignore: a checkpoint and a leftover temporary.
    Checkpoint {
        scene_hash: scene.hash(),
        frame: 2,
        time: 0.2,
        step: 3,
        removed: 0,
        particles: states[2].clone(),
        solver_states: vec![vec![1, 2, 3]],
    }
    .save(&out)
    .unwrap();
    std::fs::write(out.join(".frame_000003.parquet.1.tmp"), b"PAR1 half").unwrap();
    let n = states[0].len();
    let run = common::run_command(
        {
            let mut c = Command::new(common::python());
            c.arg(common::repo().join("tests/python/check_frames.py"));
            c.args([
                out.to_str().unwrap(),
                "3",
                &n.to_string(),
                &scene.hash().to_hex(),
            ]);
            c
        },
        None,
    );
    let stdout = run.ok();
    // Python's max x per frame, compared with Rust's own: the same f32 values, so equal.
    for (frame, p) in states.iter().enumerate() {
        let max = p
            .position
            .iter()
            .map(|v| v.x as f32)
            .fold(f32::MIN, f32::max);
        let line = format!("frame {frame} {n} {:?}", max as f64);
        assert!(
            stdout.lines().any(|l| l == line),
            "`{line}` not in\n{stdout}"
        );
    }
}

#[test]
fn surge_front_example_prints_the_front_per_frame() {
    let scene = dam_break();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let states = write_run(&out, &scene, 3);
    let run = common::run_command(
        {
            let mut c = Command::new(common::python());
            c.arg(common::repo().join("examples/surge_front.py"));
            c.arg(&out);
            c
        },
        None,
    );
    let stdout = run.ok();
    let mut lines = stdout.lines();
    assert_eq!(lines.next(), Some("frame time_s front_x_m"));
    for (frame, p) in states.iter().enumerate() {
        let front = p
            .position
            .iter()
            .map(|v| v.x as f32)
            .fold(f32::MIN, f32::max);
        let expected = format!(
            "{frame} {:.6} {:.6}",
            scene.frame_time(frame as u32),
            front as f64
        );
        assert_eq!(lines.next(), Some(expected.as_str()));
    }
    assert_eq!(lines.next(), None);
}

/// Measurement, not a check: frame size and write time for a million particles.
/// `cargo test --release --test frames measure -- --ignored --nocapture`
#[test]
#[ignore]
fn measure_frame_size_and_speed() {
    use std::time::Instant;
    let text = std::fs::read_to_string(common::data("scenes/dam_break.toml"))
        .unwrap()
        .replace("particle_spacing = 0.05", "particle_spacing = 0.006");
    let scene = Scene::parse(&text, &common::data("scenes/dam_break.toml")).unwrap();
    let dir = match std::env::var_os("FLOODSPH_MEASURE_DIR") {
        Some(dir) => std::path::PathBuf::from(dir),
        None => tempfile::tempdir().unwrap().keep(),
    };
    let p = state(&scene, 3);
    let mut writer = FrameWriter::new(&dir, &scene).unwrap();
    let start = Instant::now();
    let path = writer.write_frame(3, 0.1, &p).unwrap();
    let write = start.elapsed();
    let bytes = std::fs::metadata(&path).unwrap().len();
    let start = Instant::now();
    let frame = read_frame(&path, None).unwrap();
    let read = start.elapsed();
    let checkpoint = Checkpoint {
        scene_hash: scene.hash(),
        frame: 3,
        time: 0.1,
        step: 0,
        removed: 0,
        particles: p.clone(),
        solver_states: vec![vec![]],
    };
    let start = Instant::now();
    checkpoint.save(&dir).unwrap();
    let save = start.elapsed();
    let start = Instant::now();
    Checkpoint::load(&dir, &scene).unwrap();
    let load = start.elapsed();
    println!(
        "{} particles: frame {} bytes ({:.2} B/particle, raw 36), write {:.0} ms, read {:.0} ms; \
         checkpoint {} bytes, save {:.0} ms, load {:.0} ms; blake3 {}",
        frame.len(),
        bytes,
        bytes as f64 / frame.len() as f64,
        write.as_secs_f64() * 1e3,
        read.as_secs_f64() * 1e3,
        std::fs::metadata(Checkpoint::path(&dir)).unwrap().len(),
        save.as_secs_f64() * 1e3,
        load.as_secs_f64() * 1e3,
        blake3::hash(&std::fs::read(&path).unwrap()).to_hex()
    );
}
