//! The scene file: every key parsed, defaults derived as documented, and every kind of bad input
//! reported on one line naming the file, the line, the dotted key and what was expected.

mod common;

use floodsph::collision::FluidSide;
use floodsph::eos::EquationOfState;
use floodsph::geometry::Vec3;
use floodsph::kernels::Kernels;
use floodsph::mesh::UpAxis;
use floodsph::scene::{CollisionMethod, Column, Scene};
use floodsph::solver::{particle_mass_for_spacing, NeighbourMethod, TimeStepping};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    common::data(&format!("scenes/{name}"))
}

/// Relative difference small enough for values computed by one formula in two places.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn dam_break_gets_the_documented_defaults() {
    let scene = Scene::load(fixture("dam_break.toml")).unwrap();
    assert_eq!(scene.duration, 1.0);
    assert_eq!(scene.fps, 30.0);
    assert_eq!(scene.particle_spacing, 0.05);
    assert_eq!(scene.frame_count(), 31, "frames 0..=30 for 1 s at 30 fps");
    assert!(close(scene.frame_time(30), 1.0));
    let p = &scene.physics;
    assert_eq!(p.rest_density, 1000.0);
    assert_eq!(
        p.particle_mass,
        particle_mass_for_spacing(1000.0, 0.05, 0.1)
    );
    assert!(close(p.support_radius, 0.1), "2 × spacing");
    assert_eq!(p.viscosity, 1.0e-3);
    assert_eq!(p.artificial_viscosity, 0.05);
    assert_eq!(p.gravity, [0.0, 0.0, -9.81]);
    assert_eq!(p.surface_tension, None);
    // 10 × sqrt(2 g H) with H = 0.6 m, the height of the single block.
    let c = 10.0 * (2.0f64 * 9.81 * 0.6).sqrt();
    match p.equation_of_state {
        EquationOfState::Tait {
            speed_of_sound,
            gamma,
        } => {
            assert!(close(speed_of_sound, c), "{speed_of_sound} vs {c}");
            assert_eq!(gamma, 7.0);
        }
        other => panic!("expected Tait by default, got {other:?}"),
    }
    assert_eq!(
        scene.time_stepping,
        TimeStepping::Adaptive {
            cfl: 0.4,
            force_factor: 0.25,
            max_dt: 1.0 / 30.0
        }
    );
    assert_eq!(scene.model, None);
    assert_eq!(scene.collision, None);
    assert_eq!(scene.mesh_path(), None);
    assert_eq!(scene.neighbour_search, NeighbourMethod::CellIndex);
    assert_eq!(scene.output.columns, Column::ALL.to_vec());
}

#[test]
fn tank_sets_every_key() {
    let scene = Scene::load(fixture("tank.toml")).unwrap();
    assert_eq!(scene.frame_count(), 61, "2.5 s at 24 fps: frames 0..=60");
    assert_eq!(scene.domain.min, [-0.1, -0.1, -0.1]);
    assert_eq!(scene.fluid.len(), 2);
    let p = &scene.physics;
    assert_eq!(p.rest_density, 998.2);
    assert_eq!(
        p.particle_mass,
        particle_mass_for_spacing(998.2, 0.02, 0.045)
    );
    assert_eq!(p.support_radius, 0.045);
    assert_eq!(p.viscosity, 0.002);
    assert_eq!(p.artificial_viscosity, 0.08);
    assert_eq!(p.gravity, [0.0, 0.0, -9.80665]);
    assert_eq!(
        p.equation_of_state,
        EquationOfState::Linear { stiffness: 250.0 }
    );
    let st = p.surface_tension.unwrap();
    assert_eq!((st.coefficient, st.threshold), (0.07, 12.0));
    assert_eq!(scene.time_stepping, TimeStepping::Fixed { dt: 0.0005 });
    let model = scene.model.as_ref().unwrap();
    assert_eq!(model.mesh, Path::new("meshes/box_tank.obj"));
    assert_eq!(model.up_axis, UpAxis::Z);
    assert_eq!(model.scale, 1.0);
    assert_eq!(model.fluid_side, FluidSide::Inside);
    assert_eq!(model.grid, Path::new("cache/box_tank.grid"));
    let collision = scene.collision.unwrap();
    assert_eq!(collision.method, CollisionMethod::Intersection);
    assert_eq!(
        (
            collision.restitution,
            collision.push_out,
            collision.distance
        ),
        (0.3, 40.0, 0.04)
    );
    assert_eq!(scene.neighbour_search, NeighbourMethod::SpatialHash);
    use Column::*;
    assert_eq!(
        scene.output.columns,
        vec![Frame, Time, Id, X, Y, Z, Density]
    );
    // Paths are resolved against the scene file's directory, not the working directory.
    assert_eq!(
        scene.mesh_path().unwrap(),
        fixture("meshes/box_tank.obj"),
        "mesh resolved next to the scene"
    );
    assert_eq!(scene.grid_path().unwrap(), fixture("cache/box_tank.grid"));
}

#[test]
fn model_defaults_follow_the_support_radius() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("city.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let text = std::fs::read_to_string(fixture("dam_break.toml")).unwrap()
        + "\n[model]\nmesh = \"city.obj\"\nfluid_side = \"outside\"\n";
    let path = dir.path().join("city.toml");
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load(&path).unwrap();
    let model = scene.model.as_ref().unwrap();
    let h = scene.physics.support_radius;
    assert_eq!(model.up_axis, UpAxis::Y, "the OBJ convention by default");
    assert_eq!(model.grid, Path::new("city.grid"));
    let collision = scene.collision.unwrap();
    assert_eq!(collision.method, CollisionMethod::Distance);
    assert_eq!(collision.restitution, 0.45);
    assert!(close(collision.distance, h));
    // Spring stiffness 2 g / d (d = h here).
    assert!(close(collision.push_out, 2.0 * 9.81 / h));
    assert_eq!(scene.grid_path().unwrap(), dir.path().join("city.grid"));
}

#[test]
fn dam_break_lattice_fills_the_block_cell_centred() {
    let scene = Scene::load(fixture("dam_break.toml")).unwrap();
    let positions = scene.fluid_positions();
    // [0, 0.5] × [0, 1] × [0, 0.6] at 0.05 m: 10 × 20 × 12 layers.
    assert_eq!(positions.len(), 10 * 20 * 12);
    assert_eq!(scene.particle_count(), positions.len() as u64);
    let s = 0.05;
    assert!((positions[0] - Vec3::new(s / 2.0, s / 2.0, s / 2.0)).norm() < 1e-12);
    assert!(
        (positions[1] - positions[0] - Vec3::new(s, 0.0, 0.0)).norm() < 1e-12,
        "x fastest"
    );
    let last = positions.last().unwrap();
    assert!((last - Vec3::new(0.5 - s / 2.0, 1.0 - s / 2.0, 0.6 - s / 2.0)).norm() < 1e-12);
}

/// A cube of `layers`³ lattice sites at `spacing` (from the scene loader) with `ratio` × spacing
/// as support radius and a non-round rest density.
fn cube_scene(layers: u32, spacing: f64, ratio: f64) -> Scene {
    let side = f64::from(layers) * spacing;
    let text = format!(
        "[simulation]\nduration = 1\nfps = 10\nparticle_spacing = {spacing}\n\
         [domain]\nmin = [-1.0, -1.0, -1.0]\nmax = [2.0, 2.0, 2.0]\n\
         [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [{side}, {side}, {side}]\n\
         [physics]\nrest_density = 998.2\nsupport_radius = {}\n",
        ratio * spacing
    );
    Scene::parse(&text, Path::new("cube.toml")).unwrap()
}

#[test]
fn particle_mass_gives_the_rest_density_inside_the_lattice() {
    // 15 layers: the centre site is 7 spacings from the outermost sites, farther than any h
    // below, so its density sum sees the full (infinite-lattice) support.
    let s = 0.05;
    for ratio in [1.5, 2.0, 2.5, 3.0, 4.0] {
        let scene = cube_scene(15, s, ratio);
        let positions = scene.fluid_positions();
        let centre = Vec3::repeat(7.5 * s);
        let i = positions
            .iter()
            .position(|p| (p - centre).norm() < 1e-9)
            .expect("a site at the centre");
        // Eq 4 by brute force over every particle of the block, the particle itself included.
        let h = scene.physics.support_radius;
        let kernels = Kernels::new(h);
        let density: f64 = positions
            .iter()
            .map(|p| (p - positions[i]).norm_squared())
            .filter(|&r_sq| r_sq < h * h)
            .map(|r_sq| scene.particle_mass() * kernels.poly6(r_sq))
            .sum();
        // The loader's lattice sum and this one add the same ≤ 729 positive terms in another
        // order: they agree to round-off, ~1e-15 relative; 1e-12 leaves room and still catches
        // any missing or extra neighbour (the smallest nonzero term here is 6e-6 of the sum).
        let rho0 = scene.physics.rest_density;
        assert!(
            (density - rho0).abs() <= 1e-12 * rho0,
            "h = {ratio} s: density {density} vs rest density {rho0}"
        );
    }
    // The calibration is not a no-op: at h = 2 s the uncalibrated mass ρ0 s³ is larger by the
    // poly6 lattice sum s³ Σ W = 1.00977516689 (computed independently, in Python, over the
    // integer points closer than 2), i.e. the box dam break's frame-0 median of 1009.8 kg/m³.
    let scene = cube_scene(15, s, 2.0);
    let uncalibrated = scene.physics.rest_density * s.powi(3);
    let ratio = uncalibrated / scene.particle_mass();
    assert!((ratio - 1.00977516689).abs() < 1e-10, "{ratio}");
}

#[test]
fn overlapping_blocks_share_their_sites_once() {
    let scene = Scene::load(fixture("tank.toml")).unwrap();
    let positions = scene.fluid_positions();
    // Independent count: every site of the lattice anchored at the first block's min corner,
    // over the whole domain, kept when its centre is inside a block (half-open boxes).
    let s = scene.particle_spacing;
    let origin = scene.fluid[0].min;
    let range = |a: usize| {
        let low = ((scene.domain.min[a] - origin[a]) / s).floor() as i64;
        let high = ((scene.domain.max[a] - origin[a]) / s).ceil() as i64;
        low..high
    };
    let mut expected = 0;
    for k in range(2) {
        for j in range(1) {
            for i in range(0) {
                let c = [i, j, k].map(|v| v as f64 + 0.5);
                let p: Vec<f64> = (0..3).map(|a| origin[a] + c[a] * s).collect();
                let inside = scene
                    .fluid
                    .iter()
                    .any(|b| (0..3).all(|a| p[a] >= b.min[a] - 1e-9 && p[a] < b.max[a] - 1e-9));
                expected += inside as usize;
            }
        }
    }
    assert_eq!(positions.len(), expected);
    assert_eq!(
        expected,
        15 * 25 * 20 + 5 * 25 * 10,
        "hand count from the fixture"
    );
    // No duplicates: every pair of positions is at least a spacing apart on the lattice.
    let mut keys: Vec<[i64; 3]> = positions
        .iter()
        .map(|p| [0, 1, 2].map(|a| ((p[a] - origin[a]) / s - 0.5).round() as i64))
        .collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), positions.len());
    // Deterministic.
    assert_eq!(positions, scene.fluid_positions());
}

#[test]
fn json_round_trip_and_hash() {
    let scene = Scene::load(fixture("tank.toml")).unwrap();
    let json = scene.to_json();
    let back = Scene::from_json(&json).unwrap();
    assert_eq!(back.to_json(), json);
    assert_eq!(back.hash(), scene.hash());
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(value["neighbour_search"], "hash");
    assert_eq!(value["physics"]["equation_of_state"]["kind"], "linear");
    assert_eq!(value["model"]["fluid_side"], "inside");
    assert_eq!(value["model"]["up_axis"], "z");
    assert_eq!(value["time_stepping"]["method"], "fixed");
    assert_eq!(value["physics"]["surface_tension"]["threshold"], 12.0);
    assert_eq!(
        value["model"]["mesh"], "meshes/box_tank.obj",
        "paths as written"
    );

    // A default spelt out gives the same scene and hash; a changed value does not.
    let dam = Scene::load(fixture("dam_break.toml")).unwrap();
    let text = std::fs::read_to_string(fixture("dam_break.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let explicit = dir.path().join("explicit.toml");
    std::fs::write(
        &explicit,
        format!("{text}\n[physics]\nrest_density = 1000\n"),
    )
    .unwrap();
    assert_eq!(Scene::load(&explicit).unwrap().hash(), dam.hash());
    std::fs::write(&explicit, format!("{text}\n[physics]\nviscosity = 0.01\n")).unwrap();
    assert_ne!(Scene::load(&explicit).unwrap().hash(), dam.hash());
    assert_eq!(dam.hash().to_hex().len(), 64);
}

/// Loads the dam break with `edit` applied to its text (in a temporary directory) and returns
/// the error line, after checking it is one line naming the file.
fn error_of(edit: impl FnOnce(String) -> String) -> String {
    let text = edit(std::fs::read_to_string(fixture("dam_break.toml")).unwrap());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, &text).unwrap();
    let error = Scene::load(&path).expect_err("the scene should be refused");
    let message = floodsph::cli::chain(&error);
    assert!(!message.contains('\n'), "one line: {message}");
    assert!(
        message.starts_with(&path.display().to_string()),
        "names the file: {message}"
    );
    assert_eq!(
        floodsph::cli::Classify::exit_kind(&error),
        floodsph::cli::ExitKind::BadInput
    );
    message
}

/// The 1-based line of the first line of the edited dam break containing `needle`.
fn line_of(edit: impl FnOnce(String) -> String, needle: &str) -> usize {
    let text = edit(std::fs::read_to_string(fixture("dam_break.toml")).unwrap());
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

fn check(edit: fn(String) -> String, line_needle: &str, needles: &[&str]) {
    let message = error_of(edit);
    let line = line_of(edit, line_needle);
    assert!(
        message.contains(&format!("bad.toml:{line}: ")),
        "expected line {line}: {message}"
    );
    for needle in needles {
        assert!(message.contains(needle), "`{needle}` not in `{message}`");
    }
}

fn append(extra: &str) -> impl Fn(String) -> String + '_ {
    move |text| format!("{text}\n{extra}\n")
}

#[test]
fn unknown_key_names_its_dotted_path() {
    check(
        |t| t + "\n[physics]\nviscosty = 0.01\n",
        "viscosty",
        &[
            "physics.viscosty: unknown field `viscosty`",
            "expected one of",
            "`viscosity`",
        ],
    );
    check(
        |t| t.replace("max = [0.5, 1.0, 0.6]", "max = [0.5, 1.0, 0.6]\nvolume = 3"),
        "volume",
        &["fluid[0].volume: unknown field `volume`"],
    );
    check(
        |t| t + "\n[physics.equation_of_state]\nkind = \"tait\"\ngama = 7\n",
        "gama",
        &["physics.equation_of_state.gama: unknown field"],
    );
    check(
        |t| t + "\n[render]\nsamples = 4\n",
        "[render]",
        &["render: unknown field `render`"],
    );
}

#[test]
fn wrong_type_names_key_and_expectation() {
    check(
        |t| t + "\n[physics]\nviscosity = \"high\"\n",
        "\"high\"",
        &["physics.viscosity: invalid type: string \"high\", expected f64"],
    );
    check(
        |t| t.replace("fps = 30 ", "fps = [30] "),
        "fps",
        &["simulation.fps: invalid type"],
    );
    check(
        |t| {
            t.replace(
                "min = [0.0, 0.0, 0.0]\nmax = [0.5",
                "min = [0.0, 0.0]\nmax = [0.5",
            )
        },
        "min = [0.0, 0.0]",
        &["fluid[0].min", "expected an array of length 3"],
    );
    check(
        |t| t + "\n[neighbour_search]\nmethod = \"octree\"\n",
        "octree",
        &[
            "neighbour_search.method: unknown variant `octree`",
            "`cell-index`, `hash`, `grid`, `all-pairs`",
        ],
    );
    check(
        |t| t + "\n[time_stepping]\nmethod = 2\n",
        "method = 2",
        &["time_stepping.method: expected one of `fixed`, `adaptive` (a string)"],
    );
}

#[test]
fn values_out_of_range_are_refused() {
    check(
        |t| t + "\n[physics]\nviscosity = -1.0\n",
        "viscosity",
        &["physics.viscosity: expected a number >= 0 (Pa·s), got -1"],
    );
    check(
        |t| t.replace("particle_spacing = 0.05", "particle_spacing = -0.05"),
        "particle_spacing",
        &["simulation.particle_spacing: expected a positive number (m), got -0.05"],
    );
    check(
        |t| t.replace("fps = 30", "fps = 0"),
        "fps",
        &["simulation.fps: expected a positive number"],
    );
    check(
        |t| t.replace("duration = 1.0", "duration = 0.0"),
        "duration",
        &["simulation.duration: expected a positive number (s), got 0"],
    );
    check(
        |t| t.replace("max = [2.0, 1.0, 1.0]", "max = [2.0, 1.0, -1.0]"),
        "max = [2.0, 1.0, -1.0]",
        &["domain.max: expected max > min on every axis", "on z"],
    );
    check(
        |t| t.replace("max = [0.5, 1.0, 0.6]", "max = [0.5, 1.5, 0.6]"),
        "[[fluid]]",
        &["fluid[0]: expected the block inside the domain"],
    );
    check(
        |t| t.replace("max = [0.5, 1.0, 0.6]", "max = [0.5, 1.0, 0.01]"),
        "[[fluid]]",
        &["fluid[0]: the block holds no lattice site"],
    );
    check(
        |t| t + "\n[physics]\nsupport_radius = 0.04\n",
        "support_radius",
        &["physics.support_radius: expected more than simulation.particle_spacing"],
    );
    check(
        |t| t + "\n[physics]\nsupport_radius = 1.5\n",
        "support_radius",
        &["physics.support_radius: expected at most 20 × simulation.particle_spacing"],
    );
    check(
        |t| t.replace("fps = 30", "fps = 2000000"),
        "fps",
        &["simulation.fps", "at most 1000000 are written"],
    );
    check(
        |t| t + "\n[time_stepping]\nmethod = \"adaptive\"\ncfl = 1.5\n",
        "cfl",
        &["time_stepping.cfl: expected a number in (0, 1], got 1.5"],
    );
    check(
        |t| t + "\n[physics.equation_of_state]\nkind = \"tait\"\ngamma = 0.5\n",
        "gamma",
        &["physics.equation_of_state.gamma: expected a number in [1, 20], got 0.5"],
    );
}

#[test]
fn collision_constants_are_checked() {
    // A mesh in the temporary directory of `error_of` does not exist: use an absolute path.
    let mesh = fixture("meshes/box_tank.obj");
    let model = format!(
        "[model]\nmesh = {:?}\nfluid_side = \"inside\"\n",
        mesh.display().to_string()
    );
    let message = error_of(append(&format!("{model}[collision]\nrestitution = 1.5\n")));
    assert!(
        message.contains(": collision.restitution: expected a number in [0, 1], got 1.5"),
        "{message}"
    );
    // The grid records its own cell size and band (the pipelines keep them in grid.mk; simulate
    // checks the band against collision.distance when it loads the grid): not scene keys.
    for (key, option) in [("grid_band", "--band"), ("grid_cell_size", "--cell-size")] {
        let message = error_of(append(&format!("{model}{key} = 0.02\n")));
        assert!(
            message.contains(&format!(
                "model.{key}: not a scene key: the grid file records it; give it to \
                 `preprocess {option}`"
            )),
            "{message}"
        );
    }
    let message = error_of(append("[collision]\nrestitution = 0.5\n"));
    assert!(
        message.contains("collision: the scene has no [model]"),
        "{message}"
    );
}

#[test]
fn missing_mesh_and_missing_keys() {
    check(
        |t| t + "\n[model]\nmesh = \"nowhere/city.obj\"\nfluid_side = \"outside\"\n",
        "nowhere",
        &["model.mesh: mesh file", "nowhere/city.obj does not exist"],
    );
    check(
        |t| t + "\n[model]\nmesh = \"city.obj\"\n",
        "[model]",
        &["model: missing field `fluid_side`"],
    );
    check(
        |t| t + "\n[model]\nmesh = \"city.obj\"\nfluid_side = \"above\"\n",
        "above",
        &["model.fluid_side: unknown variant `above`, expected `outside` or `inside`"],
    );
    check(
        |t| t.replace("max = [2.0, 1.0, 1.0]\n", ""),
        "[domain]",
        &["domain: missing field `max`"],
    );
    let message = error_of(|t| {
        t.replace(
            "[[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.5, 1.0, 0.6]\n",
            "",
        )
    });
    assert!(
        message.contains("fluid: the scene has no fluid"),
        "{message}"
    );
}

#[test]
fn method_specific_keys_are_not_silently_ignored() {
    check(
        |t| t + "\n[physics.equation_of_state]\nkind = \"linear\"\ngamma = 7\n",
        "gamma",
        &["physics.equation_of_state.gamma: not used by kind = \"linear\""],
    );
    check(
        |t| t + "\n[physics.equation_of_state]\nstiffness = 100\n",
        "stiffness",
        &["physics.equation_of_state.stiffness: not used by kind = \"tait\""],
    );
    check(
        |t| t + "\n[time_stepping]\nmethod = \"fixed\"\n",
        "[time_stepping]",
        &["time_stepping.dt: method = \"fixed\" needs dt"],
    );
    check(
        |t| t + "\n[time_stepping]\ndt = 0.001\n",
        "dt",
        &["time_stepping.dt: not used by method = \"adaptive\""],
    );
    check(
        |t| t + "\n[time_stepping]\nmethod = \"fixed\"\ndt = 0.1\n",
        "dt",
        &["time_stepping.dt: expected at most the frame interval"],
    );
    check(
        |t| t + "\n[physics]\ngravity = [0, 0, 0]\n",
        "[physics]",
        &["physics.equation_of_state.speed_of_sound: cannot be derived"],
    );
}

#[test]
fn output_columns_are_validated() {
    check(
        |t| t + "\n[output]\ncolumns = [\"frame\", \"time\", \"id\", \"x\", \"y\"]\n",
        "columns",
        &["output.columns: `z` is missing"],
    );
    check(
        |t| {
            t + "\n[output]\ncolumns = [\"frame\", \"time\", \"id\", \"x\", \"y\", \"z\", \"vx\"]\n"
        },
        "columns",
        &["output.columns: vx, vy, vz are written together"],
    );
    check(
        |t| {
            t + "\n[output]\ncolumns = [\"frame\", \"time\", \"id\", \"x\", \"y\", \"z\", \"temperature\"]\n"
        },
        "columns",
        &["output.columns", "unknown variant `temperature`"],
    );
}

#[test]
fn syntax_error_and_missing_file() {
    check(|t| t.replace("fps = 30", "fps = = 30"), "fps", &[": "]);
    let error = Scene::load("/nonexistent/scene.toml").unwrap_err();
    let message = floodsph::cli::chain(&error);
    assert!(
        message.starts_with("reading /nonexistent/scene.toml: "),
        "{message}"
    );
    assert_eq!(
        floodsph::cli::Classify::exit_kind(&error),
        floodsph::cli::ExitKind::BadInput
    );
}

#[test]
fn blocks_off_the_lattice_take_the_sites_whose_centres_are_inside() {
    // The lattice is anchored at the first block's corner (x = 0): centres at (i + ½) 0.05.
    let text = "[simulation]\nduration = 1\nfps = 10\nparticle_spacing = 0.05\n\
                [domain]\nmin = [-1.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n\
                [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.1, 0.05, 0.05]\n\
                [[fluid]]\nmin = [0.33, 0.0, 0.0]\nmax = [0.46, 0.05, 0.05]\n";
    let scene = Scene::parse(text, Path::new("inline.toml")).unwrap();
    let positions = scene.fluid_positions();
    // First block: 0.025, 0.075. Second: 0.325 (outside), 0.375, 0.425 (inside), 0.475 (outside).
    let x: Vec<f64> = positions.iter().map(|p| p.x).collect();
    let expected = [0.025, 0.075, 0.375, 0.425];
    assert_eq!(x.len(), expected.len(), "{x:?}");
    for (got, want) in x.iter().zip(expected) {
        assert!((got - want).abs() < 1e-12, "{x:?}");
    }
    assert_eq!(scene.particle_count(), 4);
}

#[test]
fn the_commented_scene_of_the_docs_is_valid() {
    let doc = std::fs::read_to_string(common::repo().join("docs/scene.md")).unwrap();
    let start = doc
        .find("```toml\n")
        .expect("a toml block in docs/scene.md")
        + 8;
    let text = &doc[start..start + doc[start..].find("```").unwrap()];
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("models")).unwrap();
    std::fs::write(
        dir.path().join("models/city.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let path = dir.path().join("city.toml");
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load(&path).unwrap();
    assert_eq!(scene.frame_count(), 121);
    assert!(scene.physics.surface_tension.is_some());
    assert_eq!(scene.model.as_ref().unwrap().fluid_side, FluidSide::Outside);
    // The example's values are the defaults, rounded in the text: check they are close.
    let h = scene.physics.support_radius;
    let c = 10.0 * (2.0f64 * 9.81 * 1.2).sqrt();
    match scene.physics.equation_of_state {
        EquationOfState::Tait { speed_of_sound, .. } => assert!((speed_of_sound - c).abs() < 0.05),
        other => panic!("{other:?}"),
    }
    let collision = scene.collision.unwrap();
    // Spring stiffness 2 |g| / d with d = h; the text rounds it to 0.1.
    let push_out = 2.0 * 9.81 / collision.distance;
    assert!(
        (collision.push_out - push_out).abs() < 0.05,
        "{} vs {push_out}",
        collision.push_out
    );
    assert!((scene.physics.surface_tension.unwrap().threshold - 0.5 / h).abs() < 1e-9);
}

/// DFSPH takes no equation of state, so a scene without gravity (where the free-fall speed
/// of the blow-up check is 0) must still load: its blow-up speed is then the one at which the
/// CFL step `cfl s / v` falls below `min_time_step` (docs/scene.md).
#[test]
fn dfsph_without_gravity_loads_with_the_cfl_speed_limit() {
    let text = std::fs::read_to_string(fixture("dam_break.toml")).unwrap()
        + "\n[physics]\ngravity = [0, 0, 0]\n\n[solver]\nkind = \"dfsph\"\n";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("zero_g.toml");
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load(&path).unwrap();
    let settings = match scene.solver {
        floodsph::solver::SolverKind::Dfsph(settings) => settings,
        other => panic!("expected DFSPH, got {other:?}"),
    };
    let expected = settings.cfl * scene.particle_spacing / settings.min_time_step;
    let speed = scene.physics.equation_of_state.speed_of_sound();
    assert!(close(speed, expected), "{speed} vs {expected}");
}
