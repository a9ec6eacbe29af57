//! Gauges and loads: what a user reads out of a run without loading its frames.
//!
//! Why it exists: a flood engineer plots the pressure history at a sensor, the water depth at a
//! street corner, the load on each building. Reading those from the frames means loading every
//! particle of every frame, at the frame rate only. Gauges are sampled inside the run, at the
//! scene's rate (every step by default), from the particles of that step:
//! - `pressure` at a point: the SPH interpolation with Shepard normalisation,
//!   `p(x) = Σ_j V_j p_j W(x − x_j) / Σ_j V_j W(x − x_j)`, `V_j = m / ρ_j`, poly6 kernel
//!   (METHOD.md Eq 4's), over the particles within `h`; 0 Pa where `Σ_j V_j W < 0.1` (the
//!   point is dry: a full ball of fluid gives 1, a point on a wall under water about 0.5);
//! - `velocity` at a point: the same interpolation of the velocity (0 where dry);
//! - `level` at `(x, y)`: the water depth along the vertical, the free surface's height minus
//!   the bed's. The free surface is the highest point of the vertical where the fluid fraction
//!   `Σ_j V_j W` reaches 1/2 (scanned down from above the highest particle near the vertical in
//!   steps of `h/8`, then interpolated between the two samples around 1/2); the bed is the first
//!   face of the model straight below that point (a ray), or the domain's floor without a
//!   model; 0 m where the vertical is dry.
//!
//! The loads are the force of the fluid on each object of the model (the wall model's
//! `Solver::wall_loads`, summed per object of the mesh's `o`/`g` names), at each frame.
//!
//! Both histories are kept in memory, saved in the checkpoint after every frame (so that
//! `--resume` continues them exactly), and written at the end of the run, or at a blow-up, as
//! `OUT/_gauges.parquet` and `OUT/_loads.parquet` ([`files`]; the underscore keeps
//! `pandas.read_parquet(OUT)` reading only the frames).
//!
//! What it does not do: gauges on moving objects, a sensor's finite area.

pub mod files;

use crate::bvh::Bvh;
use crate::geometry::Vec3;
use crate::kernels::Kernels;
use crate::particles::Particles;
use serde::{Deserialize, Serialize};

/// What a gauge measures (scene names: `"pressure"`, `"velocity"`, `"level"`).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GaugeKind {
    /// Pa, at a point.
    Pressure,
    /// m/s (three components), at a point.
    Velocity,
    /// m, the water depth along the vertical at `(x, y)`.
    Level,
}

/// One gauge of the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gauge {
    /// Its column name in `_gauges.parquet` (velocity: `NAME_vx`, `NAME_vy`, `NAME_vz`).
    pub name: String,
    pub kind: GaugeKind,
    /// `[x, y, z]` for a point, `[x, y]` for a level, m.
    pub position: Vec<f64>,
}

impl Gauge {
    /// The columns it writes, with their units.
    pub fn columns(&self) -> Vec<(String, &'static str)> {
        match self.kind {
            GaugeKind::Pressure => vec![(self.name.clone(), "Pa")],
            GaugeKind::Level => vec![(self.name.clone(), "m")],
            GaugeKind::Velocity => ["vx", "vy", "vz"]
                .iter()
                .map(|c| (format!("{}_{c}", self.name), "m/s"))
                .collect(),
        }
    }
}

/// The fluid fraction below which a point counts as dry.
const DRY: f64 = 0.1;

/// The gauges of a run and their history: rows of `time` then every gauge's columns.
pub struct GaugeRecorder<'a> {
    gauges: &'a [Gauge],
    /// Sampling period, s; `None`: every step.
    period: Option<f64>,
    /// The model, for the bed under a level gauge.
    bed: Option<&'a Bvh>,
    /// The domain's floor (z, m), the bed without a model.
    floor: f64,
    kernels: Kernels,
    mass: f64,
    /// The flat history: `width` values per row.
    rows: Vec<f64>,
    width: usize,
    /// Scratch: the particles near a gauge.
    near: Vec<usize>,
}

impl<'a> GaugeRecorder<'a> {
    /// Gauges sampled `rate` times per second (`None`: every step), for particles of `mass`
    /// (kg) and support radius `h` (m).
    pub fn new(
        gauges: &'a [Gauge],
        rate: Option<f64>,
        bed: Option<&'a Bvh>,
        floor: f64,
        h: f64,
        mass: f64,
    ) -> Self {
        let width = 1 + gauges.iter().map(|g| g.columns().len()).sum::<usize>();
        GaugeRecorder {
            gauges,
            period: rate.map(|r| 1.0 / r),
            bed,
            floor,
            kernels: Kernels::new(h),
            mass,
            rows: Vec::new(),
            width,
            near: Vec::new(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.gauges.is_empty()
    }

    /// The history so far (flat, [`Self::width`] values per row).
    pub fn rows(&self) -> &[f64] {
        &self.rows
    }

    /// Values per row: time and every gauge's columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Puts back a history saved in a checkpoint (`false`, changing nothing, if its length is
    /// not a whole number of rows).
    pub fn restore(&mut self, rows: Vec<f64>) -> bool {
        if rows.len() % self.width != 0 {
            return false;
        }
        self.rows = rows;
        true
    }

    /// Whether [`record`](Self::record) at `time` (s) takes a sample: every call without a
    /// rate, else when `time` has reached the next multiple of the period after the last one.
    pub fn due(&self, time: f64) -> bool {
        if self.gauges.is_empty() {
            return false;
        }
        match (self.period, self.last_time()) {
            (Some(period), Some(last)) => {
                let next = ((last / period).floor() + 1.0) * period;
                time >= next - 1e-12 * period
            }
            _ => true,
        }
    }

    /// Whether a particle at `x` can count in a sample: within one support radius of a
    /// gauge's vertical (a point gauge's ball lies inside it). A sample reads nothing else,
    /// so the particles passing this, in their order, give the same sample as all of them.
    pub fn near(&self, x: &Vec3) -> bool {
        let h2 = self.kernels.support_radius_sq;
        self.gauges.iter().any(|g| {
            let (dx, dy) = (x.x - g.position[0], x.y - g.position[1]);
            dx * dx + dy * dy < h2
        })
    }

    /// Samples every gauge at `time` (s) if a sample is [`due`](Self::due).
    pub fn record(&mut self, time: f64, particles: &Particles) {
        if !self.due(time) {
            return;
        }
        self.rows.push(time);
        for g in 0..self.gauges.len() {
            let gauge = &self.gauges[g];
            let p = &gauge.position;
            match gauge.kind {
                GaugeKind::Pressure => {
                    let x = Vec3::new(p[0], p[1], p[2]);
                    let value = self
                        .interpolate(&x, particles, |i| particles.pressure[i])
                        .unwrap_or(0.0);
                    self.rows.push(value);
                }
                GaugeKind::Velocity => {
                    let x = Vec3::new(p[0], p[1], p[2]);
                    for k in 0..3 {
                        let value = self
                            .interpolate(&x, particles, |i| particles.velocity[i][k])
                            .unwrap_or(0.0);
                        self.rows.push(value);
                    }
                }
                GaugeKind::Level => {
                    let depth = self.depth(p[0], p[1], particles);
                    self.rows.push(depth);
                }
            }
        }
    }

    fn last_time(&self) -> Option<f64> {
        (self.rows.len() >= self.width).then(|| self.rows[self.rows.len() - self.width])
    }

    /// `(Σ V_j W, Σ V_j f_j W)` at `x` over `candidates` (all particles when `None`).
    fn sums(
        &self,
        x: &Vec3,
        particles: &Particles,
        candidates: Option<&[usize]>,
        f: impl Fn(usize) -> f64,
    ) -> (f64, f64) {
        let h2 = self.kernels.support_radius_sq;
        let mut weight = 0.0;
        let mut value = 0.0;
        let mut one = |i: usize| {
            let r2 = (particles.position[i] - x).norm_squared();
            if r2 < h2 {
                let w = self.kernels.poly6(r2) * self.mass / particles.density[i];
                weight += w;
                value += w * f(i);
            }
        };
        match candidates {
            Some(list) => list.iter().for_each(|&i| one(i)),
            None => (0..particles.len()).for_each(one),
        }
        (weight, value)
    }

    /// The Shepard interpolation of `f` at `x`, `None` where dry.
    fn interpolate(
        &self,
        x: &Vec3,
        particles: &Particles,
        f: impl Fn(usize) -> f64,
    ) -> Option<f64> {
        let (weight, value) = self.sums(x, particles, None, f);
        (weight >= DRY).then(|| value / weight)
    }

    /// The water depth along the vertical at `(x, y)` (see the module doc).
    fn depth(&mut self, x: f64, y: f64, particles: &Particles) -> f64 {
        let h = self.kernels.support_radius;
        let mut near = std::mem::take(&mut self.near);
        near.clear();
        near.extend((0..particles.len()).filter(|&i| {
            let p = particles.position[i];
            (p.x - x).powi(2) + (p.y - y).powi(2) < h * h
        }));
        let top = near
            .iter()
            .map(|&i| particles.position[i].z)
            .fold(f64::NEG_INFINITY, f64::max);
        let bottom = near
            .iter()
            .map(|&i| particles.position[i].z)
            .fold(f64::INFINITY, f64::min);
        let mut depth = 0.0;
        if top.is_finite() {
            let step = h / 8.0;
            let fraction = |z: f64| {
                self.sums(&Vec3::new(x, y, z), particles, Some(&near), |_| 0.0)
                    .0
            };
            let mut z = top + h;
            let mut above = fraction(z);
            while z > bottom - h {
                let below_z = z - step;
                let below = fraction(below_z);
                if below >= 0.5 {
                    // Linear between the two samples around 1/2.
                    let t = (0.5 - above) / (below - above);
                    let surface = z - t * step;
                    let origin = Vec3::new(x, y, surface);
                    let bed = self
                        .bed
                        .and_then(|bvh| {
                            bvh.first_hit(&origin, &-Vec3::z(), 0.0, f64::INFINITY, |_| true)
                        })
                        .map_or(self.floor, |hit| surface - hit.t);
                    depth = (surface - bed).max(0.0);
                    break;
                }
                z = below_z;
                above = below;
            }
        }
        self.near = near;
        depth
    }
}

/// The loads on the model's objects at every frame: rows of `(frame, time, force per object)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadRecorder {
    /// The objects' names (the mesh's `o`/`g` names, or the file's stem).
    pub objects: Vec<String>,
    /// Flat rows: frame, time, then Fx, Fy, Fz per object (N).
    rows: Vec<f64>,
}

impl LoadRecorder {
    pub fn new(objects: Vec<String>) -> Self {
        LoadRecorder {
            objects,
            rows: Vec::new(),
        }
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        2 + 3 * self.objects.len()
    }

    pub fn rows(&self) -> &[f64] {
        &self.rows
    }

    /// Records the loads (N per object, in object order) at `frame`, `time` (s).
    pub fn record(&mut self, frame: u32, time: f64, loads: &[Vec3]) {
        self.rows.push(frame as f64);
        self.rows.push(time);
        for k in 0..self.objects.len() {
            let f = loads.get(k).copied().unwrap_or_else(Vec3::zeros);
            self.rows.extend_from_slice(&[f.x, f.y, f.z]);
        }
    }

    /// Puts back a history saved in a checkpoint (`false` if it is not whole rows).
    pub fn restore(&mut self, rows: Vec<f64>) -> bool {
        if rows.len() % self.width() != 0 {
            return false;
        }
        self.rows = rows;
        true
    }
}
