//! From the scene file's text to a resolved [`Scene`]: parse, derive defaults, check ranges.
//!
//! Why it exists: every value the run uses is decided here, once, with its default documented
//! in `docs/scene.md`:
//! - `physics.support_radius` = 2 × `particle_spacing` (about 33 neighbours in the poly6 support
//!   of a cubic lattice);
//! - Tait `speed_of_sound` c = 10 × sqrt(2 |g| H), H the height of the fluid column (highest
//!   block top minus lowest block bottom): the fastest flow is about sqrt(2 g H), and a Mach
//!   number of 0.1 keeps the density error near (v/c)² = 1%;
//! - `linear` `stiffness` = c² with that same c (dp/dρ = c²);
//! - adaptive time stepping by CFL 0.4 and force factor 0.25 (Monaghan 1992), at most one frame
//!   interval;
//! - collision distance d = h (METHOD.md section 3), c_R = 0.45, push-out spring
//!   c = 2 |g| / d in 1/s² (at the band's edge it holds a particle against gravity, no more: see
//!   src/collision/distance.rs for the measurements behind it);
//! - the particle mass calibrated on the initial lattice
//!   ([`crate::solver::particle_mass_for_spacing`]: a particle inside it starts at exactly ρ0).
//!
//! Each check names the full dotted key and what was expected, on one line.

mod stepping;

use std::path::{Path, PathBuf};

use super::locate;
use super::schema::{
    BoxFile, EquationOfStateFile, EquationOfStateKind, ModelFile, PhysicsFile, SceneFile,
};
use super::{
    frame_count, lattice, Aabb, Collision, CollisionMethod, Column, GradientCorrection, Model,
    Output, Physics, Scene, SceneError, MAX_FRAMES,
};
use crate::eos::EquationOfState;
use crate::gauges::{Gauge, GaugeKind};
use crate::mesh::UpAxis;
use crate::solver::{
    particle_mass_for_spacing, DensityModel, NeighbourMethod, SolverKind, SurfaceTension,
};
use stepping::{resolve_solver, resolve_time_stepping};

/// Water at 20 °C.
const WATER_DENSITY: f64 = 1000.0;
const WATER_VISCOSITY: f64 = 1.0e-3;
const WATER_SURFACE_TENSION: f64 = 0.0728;
const STANDARD_GRAVITY: f64 = 9.81;
/// δ of the density diffusion with the continuity equation: DualSPHysics' default (Fourtakas
/// et al. 2019 use 0.1); measured on a 0.4 m column at rest (h = 2 s, 10 particles across): the
/// layer-mean pressure within 1 % of ρ g (H − z) with 0.1, within 2.2 % with 0.
const DEFAULT_DENSITY_DIFFUSION: f64 = 0.1;

/// The largest support radius, in particle spacings: a particle then has about
/// 4/3 π 20³ ≈ 33 500 neighbours, far beyond any useful SPH resolution (2 to 4 spacings are
/// usual), and the lattice mass sum already takes 41³ kernel evaluations.
const MAX_SUPPORT_RATIO: f64 = 20.0;

pub(crate) fn parse(text: &str, file: &Path) -> Result<Scene> {
    let raw: SceneFile = toml::from_str(text).map_err(|error| {
        let span = error.span();
        let key = span.as_ref().and_then(|s| locate::key_at(text, s));
        let mut message = error.message().to_string();
        // toml's message for a named choice given as a number or a boolean does not list
        // the choices.
        if message.starts_with("wanted string") {
            if let Some(names) = key.as_deref().and_then(choices) {
                message = format!("expected one of {names} (a string)");
            }
        }
        // Scene files written before the grid recorded its own parameters.
        if let Some(option) = key.as_deref().and_then(moved_to_preprocess) {
            message = format!(
                "not a scene key: the grid file records it; give it to `preprocess {option}` \
                 (the pipelines keep it in scenes/*/grid.mk)"
            );
        }
        SceneError::Invalid {
            file: file.to_path_buf(),
            line: span.as_ref().map(|s| locate::line_of_offset(text, s.start)),
            key,
            message,
        }
    })?;
    let checker = Checker { text, file };
    let directory = file.parent().map(Path::to_path_buf).unwrap_or_default();
    resolve(raw, &checker, directory)
}

/// The `preprocess` option that replaced a former scene key.
fn moved_to_preprocess(key: &str) -> Option<&'static str> {
    match key {
        "model.grid_cell_size" => Some("--cell-size"),
        "model.grid_band" => Some("--band"),
        _ => None,
    }
}

/// The names a choice key accepts (for toml's errors that do not list them).
fn choices(key: &str) -> Option<&'static str> {
    Some(match key {
        "physics.equation_of_state.kind" => "`linear`, `tait`",
        "time_stepping.method" => "`fixed`, `adaptive`",
        "solver.kind" => "`wcsph`, `dfsph`",
        "model.up_axis" => "`y`, `z`",
        "model.fluid_side" => "`outside`, `inside`",
        "collision.method" => "`distance`, `intersection`, `volume-map`",
        "physics.density" => "`summation`, `continuity`",
        "physics.gradient_correction" => "`none`, `lattice`, `kernel`",
        "neighbour_search.method" => "`cell-index`, `hash`, `grid`, `all-pairs`",
        _ if key.starts_with("gauge") && key.ends_with(".kind") => {
            "`pressure`, `velocity`, `level`"
        }
        _ if key.starts_with("output.columns") => {
            "`frame`, `time`, `id`, `x`, `y`, `z`, `vx`, `vy`, `vz`, `density`, `pressure`"
        }
        _ => return None,
    })
}

struct Checker<'a> {
    text: &'a str,
    file: &'a Path,
}

type Result<T> = std::result::Result<T, SceneError>;

impl Checker<'_> {
    fn fail(&self, key: &str, message: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            file: self.file.to_path_buf(),
            line: locate::line_of_key(self.text, key),
            key: Some(key.to_string()),
            message: message.into(),
        }
    }

    fn finite(&self, key: &str, value: f64, unit: &str) -> Result<f64> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.fail(
                key,
                format!("expected a finite number ({unit}), got {value}"),
            ))
        }
    }

    fn positive(&self, key: &str, value: f64, unit: &str) -> Result<f64> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.fail(
                key,
                format!("expected a positive number ({unit}), got {value}"),
            ))
        }
    }

    fn non_negative(&self, key: &str, value: f64, unit: &str) -> Result<f64> {
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(self.fail(key, format!("expected a number >= 0 ({unit}), got {value}")))
        }
    }

    fn within(&self, key: &str, value: f64, low: f64, high: f64, open_low: bool) -> Result<f64> {
        let above = if open_low { value > low } else { value >= low };
        if value.is_finite() && above && value <= high {
            Ok(value)
        } else {
            let bracket = if open_low { '(' } else { '[' };
            Err(self.fail(
                key,
                format!("expected a number in {bracket}{low}, {high}], got {value}"),
            ))
        }
    }

    /// A key that the chosen method does not use: an error, so that no setting is silently
    /// ignored.
    fn unused(&self, key: &str, value: Option<f64>, reason: &str) -> Result<()> {
        match value {
            Some(_) => Err(self.fail(key, format!("not used {reason}: remove it"))),
            None => Ok(()),
        }
    }

    fn aabb(&self, key: &str, raw: &BoxFile) -> Result<Aabb> {
        for axis in 0..3 {
            self.finite(&format!("{key}.min"), raw.min[axis], "m")?;
            self.finite(&format!("{key}.max"), raw.max[axis], "m")?;
            if raw.min[axis] >= raw.max[axis] {
                return Err(self.fail(
                    &format!("{key}.max"),
                    format!(
                        "expected max > min on every axis, got {} <= {} on {}",
                        raw.max[axis],
                        raw.min[axis],
                        ["x", "y", "z"][axis]
                    ),
                ));
            }
        }
        Ok(Aabb {
            min: raw.min,
            max: raw.max,
        })
    }
}

fn resolve(raw: SceneFile, check: &Checker<'_>, directory: PathBuf) -> Result<Scene> {
    let simulation = &raw.simulation;
    let duration = check.positive("simulation.duration", simulation.duration, "s")?;
    let fps = check.positive("simulation.fps", simulation.fps, "frames per second")?;
    let frames = frame_count(duration, fps);
    if frames > MAX_FRAMES {
        return Err(check.fail(
            "simulation.fps",
            format!(
                "duration × fps asks for {frames} frames; at most {MAX_FRAMES} are written \
                 (six-digit frame file names)"
            ),
        ));
    }
    let spacing = check.positive(
        "simulation.particle_spacing",
        simulation.particle_spacing,
        "m",
    )?;

    let domain = check.aabb("domain", &raw.domain)?;
    if raw.fluid.is_empty() {
        return Err(check.fail(
            "fluid",
            "the scene has no fluid: add at least one [[fluid]] block with min and max",
        ));
    }
    let mut fluid = Vec::with_capacity(raw.fluid.len());
    for (index, block) in raw.fluid.iter().enumerate() {
        let key = format!("fluid[{index}]");
        let block = check.aabb(&key, block)?;
        for axis in 0..3 {
            if block.min[axis] < domain.min[axis] || block.max[axis] > domain.max[axis] {
                return Err(check.fail(
                    &key,
                    format!(
                        "expected the block inside the domain {:?}..{:?}, got {:?}..{:?}",
                        domain.min, domain.max, block.min, block.max
                    ),
                ));
            }
        }
        fluid.push(block);
    }

    // The wall model decides the physics defaults (see `resolve_physics`).
    let method = raw
        .model
        .as_ref()
        .map(|_| raw.collision.method.unwrap_or(CollisionMethod::Distance));
    let frame_interval = 1.0 / fps;
    let solver = resolve_solver(&raw.solver, &raw.time_stepping, check, frame_interval)?;
    let physics = resolve_physics(&raw.physics, check, spacing, &fluid, (method, &solver))?;
    let time_stepping = resolve_time_stepping(&raw.time_stepping, check, frame_interval)?;

    let (model, collision) = match raw.model {
        Some(model) => {
            let collision = resolve_collision(&raw.collision, check, &physics)?;
            let model = resolve_model(model, check, &directory)?;
            (Some(model), Some(collision))
        }
        None => {
            let c = &raw.collision;
            if c.method.is_some()
                || c.restitution.is_some()
                || c.push_out.is_some()
                || c.distance.is_some()
                || c.friction.is_some()
            {
                return Err(check.fail(
                    "collision",
                    "the scene has no [model] to collide with: add one or remove [collision]",
                ));
            }
            (None, None)
        }
    };

    let mut output = resolve_output(raw.output.columns, check)?;
    output.gauge_rate = match raw.output.gauge_rate {
        Some(rate) => Some(check.positive("output.gauge_rate", rate, "Hz")?),
        None => None,
    };
    let gauges = resolve_gauges(raw.gauge, check, &domain)?;

    let scene = Scene {
        duration,
        fps,
        particle_spacing: spacing,
        domain,
        fluid,
        physics,
        time_stepping,
        solver,
        model,
        collision,
        neighbour_search: raw
            .neighbour_search
            .method
            .unwrap_or(NeighbourMethod::CellIndex),
        output,
        gauges,
        directory,
    };
    for (index, _) in scene.fluid.iter().enumerate() {
        if lattice::block_count(&scene, index) == 0 {
            return Err(check.fail(
                &format!("fluid[{index}]"),
                format!(
                    "the block holds no lattice site at particle_spacing {spacing} m: make it at \
                     least one spacing thick on every axis"
                ),
            ));
        }
    }
    let count = scene.particle_count();
    if count > u32::MAX as u64 {
        return Err(check.fail(
            "simulation.particle_spacing",
            format!(
                "the fluid blocks hold {count} particles; ids are 32-bit (at most {})",
                u32::MAX
            ),
        ));
    }
    Ok(scene)
}

fn resolve_physics(
    raw: &PhysicsFile,
    check: &Checker<'_>,
    spacing: f64,
    fluid: &[Aabb],
    (method, solver): (Option<CollisionMethod>, &SolverKind),
) -> Result<Physics> {
    let dfsph = !solver.is_wcsph();
    let rest_density = match raw.rest_density {
        Some(value) => check.positive("physics.rest_density", value, "kg/m³")?,
        None => WATER_DENSITY,
    };
    let support_radius = match raw.support_radius {
        Some(value) => check.positive("physics.support_radius", value, "m")?,
        None => 2.0 * spacing,
    };
    if support_radius <= spacing {
        return Err(check.fail(
            "physics.support_radius",
            format!(
                "expected more than simulation.particle_spacing ({spacing} m), got \
                 {support_radius} m: particles would have no neighbours"
            ),
        ));
    }
    if support_radius > MAX_SUPPORT_RATIO * spacing {
        return Err(check.fail(
            "physics.support_radius",
            format!(
                "expected at most {MAX_SUPPORT_RATIO} × simulation.particle_spacing                  ({} m), got {support_radius} m: each particle would have tens of thousands of                  neighbours",
                MAX_SUPPORT_RATIO * spacing
            ),
        ));
    }
    let viscosity = match raw.viscosity {
        Some(value) => check.non_negative("physics.viscosity", value, "Pa·s")?,
        None => WATER_VISCOSITY,
    };
    let artificial_viscosity = match raw.artificial_viscosity {
        Some(value) => {
            check.non_negative("physics.artificial_viscosity", value, "Monaghan alpha")?
        }
        // DFSPH holds the density without the acoustic noise that WCSPH's α damps (its
        // module doc): off unless asked.
        None if dfsph => 0.0,
        None => 0.05,
    };
    let gravity = match raw.gravity {
        Some(g) => {
            for value in g {
                check.finite("physics.gravity", value, "m/s²")?;
            }
            g
        }
        None => [0.0, 0.0, -STANDARD_GRAVITY],
    };
    let g = magnitude(gravity);
    if dfsph {
        let eos = &raw.equation_of_state;
        for (key, value) in [
            ("stiffness", eos.stiffness),
            ("speed_of_sound", eos.speed_of_sound),
            ("gamma", eos.gamma),
        ] {
            check.unused(
                &format!("physics.equation_of_state.{key}"),
                value,
                "by solver.kind = \"dfsph\" (its pressure comes from its solves)",
            )?;
        }
    }
    // With DFSPH the derived Tait equation stays only as the blow-up speed (10 × the free-fall
    // speed of the column). Without gravity there is no free-fall speed: DFSPH's blow-up speed is then the one at
    // which its CFL step would fall below min_time_step (`cfl s / min_time_step`).
    let equation_of_state = match solver {
        SolverKind::Dfsph(settings) if g * fluid_height(fluid) == 0.0 => EquationOfState::Tait {
            speed_of_sound: settings.cfl * spacing / settings.min_time_step,
            gamma: 7.0,
        },
        _ => resolve_equation_of_state(&raw.equation_of_state, check, g, fluid)?,
    };
    let surface_tension = match &raw.surface_tension {
        None => None,
        Some(st) => Some(SurfaceTension {
            coefficient: match st.coefficient {
                Some(value) => {
                    check.non_negative("physics.surface_tension.coefficient", value, "N/m")?
                }
                None => WATER_SURFACE_TENSION,
            },
            threshold: match st.threshold {
                Some(value) => check.positive("physics.surface_tension.threshold", value, "1/m")?,
                // The colour field falls from 1 to 0 over about one support radius at a free
                // surface (|∇c| ≈ 1/h there) and is flat inside (|∇c| ≈ 0): half of 1/h
                // separates the two.
                None => 0.5 / support_radius,
            },
        }),
    };
    // The volume-map walls need the continuity equation: with the summation density the walls'
    // continuous volume is added to the fluid's discrete sum, and at h = 2 s the two disagree by
    // 2.6 % of ρ0 for a lattice layer half a spacing from a wall (the Tait pressure of that is
    // about three times ρ g H of a 0.4 m column: measured, the column splashes up 0.2 m).
    let volume_map = method == Some(CollisionMethod::VolumeMap);
    let density = raw.density.unwrap_or(if volume_map && !dfsph {
        DensityModel::Continuity
    } else {
        DensityModel::Summation
    });
    if dfsph && density == DensityModel::Continuity {
        return Err(check.fail(
            "physics.density",
            "solver.kind = \"dfsph\" needs density = \"summation\": its solves hold the summed density (with the walls' share) at the rest density (remove the key or set it to \"summation\")",
        ));
    }
    if volume_map && !dfsph && density == DensityModel::Summation {
        return Err(check.fail(
            "physics.density",
            "collision.method = \"volume-map\" needs density = \"continuity\": the summation density adds the walls' continuous volume to the fluid's discrete sums, which disagree by 2.6 % of the rest density at a wall (remove the key or set it to \"continuity\")",
        ));
    }
    let density_diffusion = match (raw.density_diffusion, density) {
        (Some(value), DensityModel::Continuity) => {
            check.non_negative("physics.density_diffusion", value, "delta")?
        }
        (Some(_), DensityModel::Summation) => {
            return Err(check.fail(
                "physics.density_diffusion",
                "only used with density = \"continuity\" (the summation density has no equation to diffuse)",
            ))
        }
        (None, DensityModel::Continuity) => DEFAULT_DENSITY_DIFFUSION,
        (None, DensityModel::Summation) => 0.0,
    };
    // DFSPH: the lattice scale of its cubic-spline gradient makes the solves' pressure
    // ρ g (H − z) on the lattice (without it 1 / 1.020 of that,
    // `solver::lattice_cubic_gradient_scale`).
    let gradient_correction = raw.gradient_correction.unwrap_or(if volume_map || dfsph {
        GradientCorrection::Lattice
    } else {
        GradientCorrection::None
    });
    if dfsph && gradient_correction == GradientCorrection::Kernel {
        return Err(check.fail(
            "physics.gradient_correction",
            "\"kernel\" is not supported by solver.kind = \"dfsph\": use \"lattice\" (its default) or \"none\"",
        ));
    }
    Ok(Physics {
        rest_density,
        particle_mass: particle_mass_for_spacing(rest_density, spacing, support_radius),
        support_radius,
        viscosity,
        artificial_viscosity,
        gravity,
        equation_of_state,
        surface_tension,
        density,
        density_diffusion,
        gradient_correction,
    })
}

fn resolve_equation_of_state(
    raw: &EquationOfStateFile,
    check: &Checker<'_>,
    g: f64,
    fluid: &[Aabb],
) -> Result<EquationOfState> {
    const KEY: &str = "physics.equation_of_state";
    let height = fluid_height(fluid);
    let derived_speed = |key: &str| -> Result<f64> {
        let c = 10.0 * (2.0 * g * height).sqrt();
        if c > 0.0 && c.is_finite() {
            Ok(c)
        } else {
            Err(check.fail(
                key,
                "cannot be derived (it scales with sqrt(|gravity| × fluid height), which is 0): \
                 set it",
            ))
        }
    };
    match raw.kind {
        EquationOfStateKind::Linear => {
            check.unused(
                &format!("{KEY}.speed_of_sound"),
                raw.speed_of_sound,
                "by kind = \"linear\" (set stiffness)",
            )?;
            check.unused(&format!("{KEY}.gamma"), raw.gamma, "by kind = \"linear\"")?;
            let key = format!("{KEY}.stiffness");
            let stiffness = match raw.stiffness {
                Some(value) => check.positive(&key, value, "Pa·m³/kg")?,
                None => {
                    let c = derived_speed(&key)?;
                    c * c
                }
            };
            Ok(EquationOfState::Linear { stiffness })
        }
        EquationOfStateKind::Tait => {
            check.unused(
                &format!("{KEY}.stiffness"),
                raw.stiffness,
                "by kind = \"tait\" (set speed_of_sound)",
            )?;
            let key = format!("{KEY}.speed_of_sound");
            let speed_of_sound = match raw.speed_of_sound {
                Some(value) => check.positive(&key, value, "m/s")?,
                None => derived_speed(&key)?,
            };
            let gamma = match raw.gamma {
                Some(value) => check.within(&format!("{KEY}.gamma"), value, 1.0, 20.0, false)?,
                None => 7.0,
            };
            Ok(EquationOfState::Tait {
                speed_of_sound,
                gamma,
            })
        }
    }
}

/// Highest block top minus lowest block bottom, m (0 without fluid).
fn fluid_height(fluid: &[Aabb]) -> f64 {
    let top = fluid.iter().map(|b| b.max[2]).fold(f64::MIN, f64::max);
    let bottom = fluid.iter().map(|b| b.min[2]).fold(f64::MAX, f64::min);
    (top - bottom).max(0.0)
}

fn resolve_collision(
    raw: &super::schema::CollisionFile,
    check: &Checker<'_>,
    physics: &Physics,
) -> Result<Collision> {
    let c = raw;
    let distance = match c.distance {
        Some(value) => check.positive("collision.distance", value, "m")?,
        None => physics.support_radius,
    };
    let g = magnitude(physics.gravity);
    let method = c.method.unwrap_or(CollisionMethod::Distance);
    let friction =
        match c.friction {
            Some(value) if method == CollisionMethod::VolumeMap => {
                check.within("collision.friction", value, 0.0, 1.0, false)?
            }
            Some(_) => return Err(check.fail(
                "collision.friction",
                "only used by method = \"volume-map\" (the paper's methods have the restitution)",
            )),
            None => crate::walls::bender2019::DEFAULT_FRICTION,
        };
    Ok(Collision {
        method,
        friction,
        restitution: match c.restitution {
            Some(value) => check.within("collision.restitution", value, 0.0, 1.0, false)?,
            None => 0.45,
        },
        push_out: match c.push_out {
            Some(value) => check.non_negative("collision.push_out", value, "1/s²")?,
            None => 2.0 * g / distance,
        },
        distance,
    })
}

fn magnitude(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn resolve_model(raw: ModelFile, check: &Checker<'_>, directory: &Path) -> Result<Model> {
    let resolved = directory.join(&raw.mesh);
    if !resolved.is_file() {
        return Err(check.fail(
            "model.mesh",
            format!(
                "mesh file {} does not exist (paths are relative to the scene file's directory)",
                resolved.display()
            ),
        ));
    }
    let scale = match raw.scale {
        Some(value) => check.positive("model.scale", value, "metres per mesh unit")?,
        None => 1.0,
    };
    let grid = raw.grid.unwrap_or_else(|| raw.mesh.with_extension("grid"));
    Ok(Model {
        mesh: raw.mesh,
        up_axis: raw.up_axis.unwrap_or(UpAxis::Y),
        scale,
        fluid_side: raw.fluid_side,
        grid,
    })
}

fn resolve_gauges(
    raw: Vec<super::schema::GaugeFile>,
    check: &Checker<'_>,
    domain: &Aabb,
) -> Result<Vec<Gauge>> {
    let mut gauges: Vec<Gauge> = Vec::with_capacity(raw.len());
    for (index, g) in raw.into_iter().enumerate() {
        let key = |field: &str| format!("gauge[{index}].{field}");
        let valid_name = !g.name.is_empty()
            && g.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid_name || g.name == "time" {
            return Err(check.fail(
                &key("name"),
                format!(
                    "`{}`: expected a column name of letters, digits, `_` or `-`, not `time`",
                    g.name
                ),
            ));
        }
        if let Some(other) = gauges.iter().position(|o| o.name == g.name) {
            return Err(check.fail(
                &key("name"),
                format!("`{}` is also the name of gauge[{other}]", g.name),
            ));
        }
        let expected = match g.kind {
            GaugeKind::Level => 2,
            GaugeKind::Pressure | GaugeKind::Velocity => 3,
        };
        if g.position.len() != expected || !g.position.iter().all(|v| v.is_finite()) {
            return Err(check.fail(
                &key("position"),
                format!(
                    "expected {} finite numbers ({}), got {:?}",
                    expected,
                    if expected == 2 {
                        "[x, y] of the vertical"
                    } else {
                        "[x, y, z]"
                    },
                    g.position
                ),
            ));
        }
        if (0..expected).any(|a| g.position[a] < domain.min[a] || g.position[a] > domain.max[a]) {
            return Err(check.fail(
                &key("position"),
                format!(
                    "{:?} is outside the domain {:?}..{:?}",
                    g.position, domain.min, domain.max
                ),
            ));
        }
        gauges.push(Gauge {
            name: g.name,
            kind: g.kind,
            position: g.position,
        });
    }
    Ok(gauges)
}

fn resolve_output(columns: Option<Vec<Column>>, check: &Checker<'_>) -> Result<Output> {
    let Some(listed) = columns else {
        return Ok(Output::default());
    };
    const KEY: &str = "output.columns";
    let mut sorted = listed.clone();
    sorted.sort();
    if let Some(pair) = sorted.windows(2).find(|pair| pair[0] == pair[1]) {
        return Err(check.fail(KEY, format!("`{}` is listed twice", pair[0].name())));
    }
    for required in Column::REQUIRED {
        if !sorted.contains(&required) {
            return Err(check.fail(
                KEY,
                format!(
                    "`{}` is missing: frame, time, id, x, y, z are always written",
                    required.name()
                ),
            ));
        }
    }
    let velocity = [Column::Vx, Column::Vy, Column::Vz].map(|c| sorted.contains(&c));
    if velocity.iter().any(|&v| v) && !velocity.iter().all(|&v| v) {
        return Err(check.fail(
            KEY,
            "vx, vy, vz are written together: list all three or none",
        ));
    }
    Ok(Output {
        columns: sorted,
        gauge_rate: None,
    })
}
