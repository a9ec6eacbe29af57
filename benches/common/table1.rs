//! What `benches/simulate.rs` and the report's speed cases (`examples/report/collision_methods.rs`,
//! `examples/report/scaling.rs`) share: the paper's Table 1 scenes as bundled (METHOD.md
//! section 5), the edits that shorten them or switch the collision method, and the dam-break
//! set of the throughput runs. The bench runs them through the binaries, the report in process;
//! both start from the same scene text.

use std::path::Path;

/// The collision methods of Table 1, in its column order, as the scene file spells them.
pub const METHODS: [&str; 2] = ["distance", "intersection"];

/// One row of the paper's Table 1, as a bundled scene.
pub struct Table1Scene {
    pub name: &'static str,
    /// The scene file, relative to the repository.
    pub scene: &'static str,
    /// Its mesh, relative to the repository.
    pub mesh: &'static str,
    /// The mesh's up axis, as `preprocess --up-axis` spells it.
    pub up_axis: &'static str,
    /// Nearest-face grid cell and band, m (the band is the collision distance `d = h`).
    pub grid_cell: f64,
    pub grid_band: f64,
    /// The side of the model the water is on, as `preprocess --fluid-side` spells it (for a
    /// grid with the boundary volume map of the scene's support radius `h` = the band).
    pub fluid_side: &'static str,
    /// The scene's `duration = ...` line, replaced to shorten a run.
    pub duration_line: &'static str,
    /// The scene's `method = ...` line, replaced to choose the method.
    pub method_line: &'static str,
    /// The paper's particle count.
    pub paper_particles: u32,
    /// The paper's frames per second, distance and intersection method.
    pub paper_fps: [&'static str; 2],
    /// The paper's precomputation (grid) time.
    pub paper_precomputation: &'static str,
}

impl Table1Scene {
    /// The edits that make the run `duration` seconds long with collision method `method`.
    pub fn edits(&self, duration: f64, method: &str) -> Vec<(&'static str, String)> {
        vec![
            (self.duration_line, format!("duration = {duration}")),
            (self.method_line, format!("method = \"{method}\"")),
        ]
    }
}

/// The cuboid (fluid in a box tank) and the city rows of Table 1.
pub const TABLE1: [Table1Scene; 2] = [
    Table1Scene {
        name: "cuboid",
        scene: "scenes/box/dam_break.toml",
        mesh: "scenes/box/box.obj",
        up_axis: "y",
        grid_cell: 0.02,
        grid_band: 0.04,
        fluid_side: "inside",
        duration_line: "duration = 2.0",
        method_line: "method = \"distance\"       # or \"intersection\"",
        paper_particles: 5510,
        paper_fps: ["17-20", "5-6.5"],
        paper_precomputation: "5 s",
    },
    Table1Scene {
        name: "city",
        scene: "scenes/city/table1.toml",
        mesh: "scenes/city/city.obj",
        up_axis: "y",
        grid_cell: 0.65,
        grid_band: 1.3,
        fluid_side: "outside",
        duration_line: "duration = 4.0",
        method_line: "method = \"distance\"       # or \"intersection\"",
        paper_particles: 8892,
        paper_fps: ["10-13", "2-3.5"],
        paper_precomputation: "2 min 18 s",
    },
];

/// The text of the bundled scene `source` (relative to `repo`) with every `(from, to)` of
/// `edits` applied; a `from` the file does not contain is an error (the scene changed).
pub fn scene_text(repo: &Path, source: &str, edits: &[(&str, String)]) -> Result<String, String> {
    let path = repo.join(source);
    let mut text =
        std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    for (from, to) in edits {
        if !text.contains(from) {
            return Err(format!("{source}: no `{from}` to replace"));
        }
        text = text.replace(from, to);
    }
    Ok(text)
}

/// A dam break of about `target` particles, `steps` steps long: the cuboid scene's column
/// [0, 0.3] × [0, 0.3] × [0, 0.5] m at the spacing that gives that count, with its grid at
/// cell h / 2 and band h.
pub struct DamBreakRun {
    /// Particle spacing s, m.
    pub spacing: f64,
    /// h = 2 s, m.
    pub support_radius: f64,
    /// Simulated time of `steps` steps at the adaptive dt at rest (≈ 0.4 h / c), s.
    pub duration: f64,
}

impl DamBreakRun {
    pub fn new(target: f64, steps: u32) -> DamBreakRun {
        // The column holds (0.3/s)² (0.5/s) particles.
        let spacing = (0.045 / target).cbrt();
        let support_radius = 2.0 * spacing;
        let speed_of_sound = 10.0 * (2.0 * 9.81 * 0.5f64).sqrt();
        DamBreakRun {
            spacing,
            support_radius,
            duration: steps as f64 * 0.4 * support_radius / speed_of_sound,
        }
    }

    /// The edits of `scenes/box/dam_break.toml` (`TABLE1[0]`): spacing, duration, and one frame
    /// after t = 0 (frame writing is part of a run but not its bulk).
    pub fn edits(&self) -> Vec<(&'static str, String)> {
        vec![
            (
                TABLE1[0].duration_line,
                format!("duration = {}", self.duration),
            ),
            ("fps = 25", format!("fps = {}", 1.0001 / self.duration)),
            (
                "particle_spacing = 0.02",
                format!("particle_spacing = {}", self.spacing),
            ),
        ]
    }
}
