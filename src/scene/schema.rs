//! The scene file as written: the TOML schema, before defaults are derived and ranges checked.
//!
//! Why it exists: the file and the resolved [`Scene`](super::Scene) differ. In the file a value
//! may be left out so that it is derived from the rest of the scene (the support radius from the
//! spacing, the speed of sound from the fluid height, ...); the resolved scene holds every value
//! the run actually uses. Keeping the file's shape here lets serde report unknown keys and wrong
//! types with the span of the offending key, which `locate` turns into `file:line: key`.
//!
//! Every table denies unknown keys: a misspelt key is an error, never silently ignored.
//! Parameters that belong to one method only (`stiffness` for `linear`, `dt` for `fixed`) are
//! flat keys of the method's table; `validate` rejects those the chosen method does not use.
//!
//! Documented field by field in `docs/scene.md`. It does not hold defaults: `validate` does.

use serde::Deserialize;
use std::path::PathBuf;

use super::{CollisionMethod, Column, GradientCorrection};
use crate::collision::FluidSide;
use crate::mesh::UpAxis;
use crate::neighbours::NeighbourMethod;
use crate::solver::DensityModel;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SceneFile {
    pub simulation: SimulationFile,
    pub domain: BoxFile,
    #[serde(default)]
    pub fluid: Vec<BoxFile>,
    #[serde(default)]
    pub physics: PhysicsFile,
    #[serde(default)]
    pub time_stepping: TimeSteppingFile,
    #[serde(default)]
    pub solver: SolverFile,
    pub model: Option<ModelFile>,
    #[serde(default)]
    pub collision: CollisionFile,
    #[serde(default)]
    pub neighbour_search: NeighbourSearchFile,
    #[serde(default)]
    pub output: OutputFile,
    #[serde(default)]
    pub gauge: Vec<GaugeFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GaugeFile {
    pub name: String,
    pub kind: crate::gauges::GaugeKind,
    pub position: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SimulationFile {
    pub duration: f64,
    pub fps: f64,
    pub particle_spacing: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BoxFile {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PhysicsFile {
    pub rest_density: Option<f64>,
    pub support_radius: Option<f64>,
    pub viscosity: Option<f64>,
    pub artificial_viscosity: Option<f64>,
    pub gravity: Option<[f64; 3]>,
    #[serde(default)]
    pub equation_of_state: EquationOfStateFile,
    pub surface_tension: Option<SurfaceTensionFile>,
    pub density: Option<DensityModel>,
    pub density_diffusion: Option<f64>,
    pub gradient_correction: Option<GradientCorrection>,
}

#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum EquationOfStateKind {
    Linear,
    #[default]
    Tait,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EquationOfStateFile {
    #[serde(default)]
    pub kind: EquationOfStateKind,
    pub stiffness: Option<f64>,
    pub speed_of_sound: Option<f64>,
    pub gamma: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SurfaceTensionFile {
    pub coefficient: Option<f64>,
    pub threshold: Option<f64>,
}

#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum TimeSteppingKind {
    Fixed,
    #[default]
    Adaptive,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TimeSteppingFile {
    pub method: Option<TimeSteppingKind>,
    pub dt: Option<f64>,
    pub cfl: Option<f64>,
    pub force_factor: Option<f64>,
    pub max_dt: Option<f64>,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum SolverKindName {
    Wcsph,
    Dfsph,
}

/// `[solver]`: the kind, and DFSPH's settings (flat keys, refused for `wcsph`).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SolverFile {
    pub kind: Option<SolverKindName>,
    pub density_tolerance: Option<f64>,
    pub divergence_tolerance: Option<f64>,
    /// Signed, so that a negative count gets the range message rather than toml's.
    pub max_iterations: Option<i64>,
    pub cfl: Option<f64>,
    pub min_time_step: Option<f64>,
    pub max_time_step: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ModelFile {
    pub mesh: PathBuf,
    pub up_axis: Option<UpAxis>,
    pub scale: Option<f64>,
    pub fluid_side: FluidSide,
    pub grid: Option<PathBuf>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CollisionFile {
    pub method: Option<CollisionMethod>,
    pub restitution: Option<f64>,
    pub push_out: Option<f64>,
    pub distance: Option<f64>,
    pub friction: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct NeighbourSearchFile {
    pub method: Option<NeighbourMethod>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct OutputFile {
    pub columns: Option<Vec<Column>>,
    pub gauge_rate: Option<f64>,
}
