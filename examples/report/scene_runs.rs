//! What the report's simulation cases share: a bundled scene, edited (`benches/common/table1.rs`)
//! and parsed as if it were the bundled file (its mesh resolves beside it), its nearest-face
//! grid built in process as `preprocess` builds it (with or without its volume map), and frames
//! and gauges read back.

use crate::table1;
use floodsph::cli::chain;
use floodsph::collision::FluidSide;
use floodsph::distance_grid::{BuildOptions, DistanceGrid, GridParams};
use floodsph::frames::{frame_path, list_frames, read_frame, FrameData};
use floodsph::geometry::Vec3;
use floodsph::mesh::{load_obj, ObjOptions};
use floodsph::scene::Scene;
use floodsph::volume_map::build::pseudonormal_winding;
use std::path::Path;
use std::time::Instant;

/// The surge front as `tests/simulate_physics.rs` defines it: the 99th percentile of the
/// particles' `x` (robust to the few droplets a WCSPH front sheds) plus half a spacing (a
/// particle stands for a cube of side `s`, so at t = 0 this is the fluid block's face). Reorders
/// `x`; NaN for no particles.
pub fn surge_front(x: &mut [f64], spacing: f64) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let k = ((x.len() - 1) as f64 * 0.99).round() as usize;
    *x.select_nth_unstable_by(k, f64::total_cmp).1 + 0.5 * spacing
}

/// The bundled scene `source` (relative to the repository) with `edits` applied.
pub fn scene(repo: &Path, source: &str, edits: &[(&str, String)]) -> Result<Scene, String> {
    let text = table1::scene_text(repo, source, edits)?;
    Scene::parse(&text, &repo.join(source)).map_err(|e| format!("{source}: {}", chain(&e)))
}

/// `GRID_CELL_SIZE` and `GRID_BAND` of a scene directory's `grid.mk` (what `make` passes to
/// `preprocess`), m.
pub fn grid_mk(repo: &Path, file: &str) -> Result<(f64, f64), String> {
    let path = repo.join(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let value = |name: &str| -> Result<f64, String> {
        text.lines()
            .find_map(|l| {
                l.strip_prefix(name)?
                    .trim()
                    .strip_prefix(":=")?
                    .trim()
                    .parse()
                    .ok()
            })
            .ok_or_else(|| format!("{file}: no `{name} := <number>` line"))
    };
    Ok((value("GRID_CELL_SIZE")?, value("GRID_BAND")?))
}

/// Builds the nearest-face grid of `scene`'s model (cell and band in m) into `path`, as
/// `preprocess` does; returns the wall seconds of loading the mesh and building the grid.
pub fn build_grid(scene: &Scene, cell_size: f64, band: f64, path: &Path) -> Result<f64, String> {
    build_grid_with_map(scene, GridParams { cell_size, band }, None, path)
}

/// [`build_grid`] with, for `Some(side)`, the boundary volume map of the scene's support radius
/// for the fluid on `side` (`preprocess --support-radius h --fluid-side SIDE`; the volume-map
/// walls read it, the other methods ignore it); the seconds include the map's build.
pub fn build_grid_with_map(
    scene: &Scene,
    params: GridParams,
    map_side: Option<FluidSide>,
    path: &Path,
) -> Result<f64, String> {
    let model = scene.model.as_ref().ok_or("the scene has no model")?;
    let mesh = scene.mesh_path().ok_or("the scene has no mesh")?;
    let started = Instant::now();
    let options = ObjOptions {
        scale: model.scale,
        up_axis: model.up_axis,
    };
    let loaded = load_obj(&mesh, &options).map_err(|e| chain(&e))?;
    let (mut grid, _) = DistanceGrid::build(loaded.mesh, &params, &BuildOptions::default())
        .map_err(|e| format!("grid of {}: {}", mesh.display(), chain(&e)))?;
    if let Some(side) = map_side {
        let h = scene.physics.support_radius;
        grid.build_volume_map(h, Some(side), &pseudonormal_winding, None)
            .map_err(|e| format!("volume map of {}: {}", mesh.display(), chain(&e)))?;
    }
    let seconds = started.elapsed().as_secs_f64();
    grid.save(path).map_err(|e| chain(&e))?;
    Ok(seconds)
}

/// Every frame of an output directory, in order.
pub fn frames(dir: &Path) -> Result<Vec<FrameData>, String> {
    list_frames(dir)
        .map_err(|e| chain(&e))?
        .into_iter()
        .map(|f| read_frame(frame_path(dir, f), Some(f)).map_err(|e| chain(&e)))
        .collect()
}

/// The positions of a frame, m.
pub fn positions(frame: &FrameData) -> Vec<Vec3> {
    frame
        .position
        .iter()
        .map(|p| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect()
}

/// The gauges' history of an output directory (`OUT/_gauges.parquet`): `time` (s) and one
/// column per gauge, by name.
pub fn gauges(dir: &Path) -> Result<std::collections::HashMap<String, Vec<f64>>, String> {
    floodsph::gauges::files::read_f64_columns(&floodsph::gauges::files::gauges_path(dir))
        .map_err(|e| chain(&e))
}
