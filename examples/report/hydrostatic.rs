//! Hydrostatic column: pressure against depth at rest, its error against resolution, and a long
//! rest (METHOD.md section 1: Eq 4 density, Tait pressure, Eq 14 pressure force; section 4.2
//! walls).
//!
//! Setup: tests/data/scenes/validation/hydrostatic.toml, H = 0.4 m of water in a 0.2 × 0.2 m
//! tank, at three spacings (10, 15, 20 particles across; 2 000 to 16 000 particles), every other
//! value the scene's default, stepped in process by [`box_tank`](crate::box_tank). After the
//! release has settled, the pressure of the interior particles is averaged over time and
//! compared with `p = ρ g (H − z)` (tests/data/reference/hydrostatic_tank_pressure.csv, read as
//! `p / (ρ g H)` against `z / H`), H the free surface (top particle + s / 2). Errors: the
//! interior gradient `dp/dz` against `−ρ g`, and the RMS and largest layer error in Pa and in
//! `ρ g H`; their convergence rates (slope of log error against log spacing). One more run at
//! h = 3 s (instead of the default 2 s) separates the kernel gradient's share of the error. The
//! long rest ([`long_rest`]): tests/data/scenes/hard/long_rest.toml (512 particles, s = 5 cm)
//! for 10 s, the free surface and the kinetic energy against time.
//!
//! The convergence study runs again with the volume-map walls ([`volume_map`]: Bender et al.
//! 2019, `collision.method = "volume-map"`, with the continuity density, δ-SPH and the lattice
//! gradient correction it defaults to), beside the paper's distance method.
//!
//! Not here: boundary particles (the text says what they would change), the pressure on the
//! walls themselves.

use crate::box_tank::{self, RunInfo};
use crate::fit::least_squares;
use crate::page::{power_law_exponent, sig, Context, Figure, Section, Series, Style};
use crate::scene_runs;
use floodsph::particles::Particles;

mod dfsph;
mod long_rest;
mod volume_map;

const G: f64 = 9.81;
const RHO0: f64 = 1000.0;
/// The tank's inner width, m (column_tank.obj).
const WIDTH: f64 = 0.2;
/// The interior compared at every resolution, fixed so that the errors of the resolutions are of
/// the same region: the coarsest run's support radius h = 0.04 m from the side walls, 2 h above
/// the floor (the collider's band d = h and the truncated kernels of the floor layer) and 3 h
/// below the free surface (its density deficit reaches h, plus its ripple).
const WALL_MARGIN: f64 = 0.04;
const FLOOR_MARGIN: f64 = 0.08;
const SURFACE_MARGIN: f64 = 0.12;

/// Time-averaged samples of one run.
struct Profile {
    spacing: f64,
    /// Σ over samples of the free-surface height, m, and the sample count.
    surface_sum: f64,
    samples: usize,
    /// Per layer of depth below the surface (thickness s): (count, Σ depth, Σ p, interior count).
    layers: Vec<[f64; 4]>,
    /// Least squares of p against z over interior particles: n, Σz, Σp, Σz², Σzp.
    regression: [f64; 5],
    /// (t, surface) of every sample: the drift during the window.
    surfaces: Vec<(f64, f64)>,
}

impl Profile {
    fn new(spacing: f64) -> Profile {
        Profile {
            spacing,
            surface_sum: 0.0,
            samples: 0,
            layers: Vec::new(),
            regression: [0.0; 5],
            surfaces: Vec::new(),
        }
    }

    fn sample(&mut self, time: f64, particles: &Particles) {
        let s = self.spacing;
        let top = particles
            .position
            .iter()
            .map(|x| x.z)
            .fold(f64::MIN, f64::max);
        let surface = top + 0.5 * s;
        self.surface_sum += surface;
        self.surfaces.push((time, surface));
        self.samples += 1;
        for (x, &p) in particles.position.iter().zip(&particles.pressure) {
            let inner = |c: f64| c > WALL_MARGIN && c < WIDTH - WALL_MARGIN;
            if !(inner(x.x) && inner(x.y)) {
                continue;
            }
            let depth = surface - x.z;
            let layer = (depth / s).floor().max(0.0) as usize;
            if self.layers.len() <= layer {
                self.layers.resize(layer + 1, [0.0; 4]);
            }
            let interior = x.z > FLOOR_MARGIN && depth > SURFACE_MARGIN;
            let l = &mut self.layers[layer];
            l[0] += 1.0;
            l[1] += depth;
            l[2] += p;
            l[3] += interior as u8 as f64;
            if interior {
                for (sum, term) in self
                    .regression
                    .iter_mut()
                    .zip([1.0, x.z, p, x.z * x.z, x.z * p])
                {
                    *sum += term;
                }
            }
        }
    }

    fn surface(&self) -> f64 {
        self.surface_sum / self.samples as f64
    }

    /// dp/dz (Pa/m) and the height where the fitted line reaches p = 0, m.
    fn gradient(&self) -> (f64, f64) {
        let [n, sz, sp, szz, szp] = self.regression;
        let slope = (n * szp - sz * sp) / (n * szz - sz * sz);
        let intercept = (sp - slope * sz) / n;
        (slope, -intercept / slope)
    }
}

/// `(z / H, p / (ρ g H))` of the reference file.
fn reference(ctx: &Context) -> Result<Vec<(f64, f64)>, String> {
    let path = ctx.data("reference/hydrostatic_tank_pressure.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{}: `{line}`: {e}", path.display()))?;
        if f.len() != 3 {
            return Err(format!("{}: `{line}`: expected 3 columns", path.display()));
        }
        rows.push((f[0], f[2])); // z (H = 1 m) is z / H
    }
    if rows.len() < 2 {
        return Err(format!("{}: fewer than two rows", path.display()));
    }
    Ok(rows)
}

fn interpolate(table: &[(f64, f64)], x: f64) -> f64 {
    let k = table
        .partition_point(|p| p.0 <= x)
        .clamp(1, table.len() - 1);
    let ((x0, y0), (x1, y1)) = (table[k - 1], table[k]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

/// One resolution's results.
struct Resolution {
    /// Index of the run (the profile CSV's key).
    index: usize,
    across: usize,
    /// h / s.
    h_over_s: f64,
    /// Which comparison: 0 the convergence study, 1 a wider kernel, 2 a later window, 3 the
    /// volume-map walls, 4 the volume-map walls with DFSPH.
    set: f64,
    /// Start of the averaging window, s.
    settle: f64,
    spacing: f64,
    info: RunInfo,
    /// Mean free surface over the window, m.
    surface: f64,
    /// Its drift during the window, m/s.
    drift: f64,
    /// dp/dz, Pa/m, and the height where the fitted line reaches zero, m.
    slope: f64,
    zero: f64,
    /// Layer errors against ρ g (H − z), Pa.
    rms: f64,
    max: f64,
    /// (z / H, p / (ρ g H), samples) per layer, the whole column, bottom first.
    profile: Vec<[f64; 3]>,
}

impl Resolution {
    fn rho_g_h(&self) -> f64 {
        RHO0 * G * self.surface
    }

    /// dp/dz / (−ρ g) − 1.
    fn gradient_error(&self) -> f64 {
        self.slope / (-RHO0 * G) - 1.0
    }
}

fn hydrostatic_run(
    ctx: &Context,
    (index, across, h_over_s, settle, set): (usize, usize, f64, f64, f64),
    window: f64,
    reference: &[(f64, f64)],
) -> Result<Resolution, String> {
    let spacing = WIDTH / across as f64;
    let to = format!("particle_spacing = {spacing}");
    let physics = format!(
        "[physics]\nsupport_radius = {}\n\n{}[model]",
        h_over_s * spacing,
        dfsph::solver_table(set)
    );
    let mut edits = vec![("particle_spacing = 0.02", to), ("[model]", physics)];
    if set == volume_map::SET || set == dfsph::SET {
        edits.push(("method = \"distance\"", "method = \"volume-map\"".into()));
    }
    let scene = scene_runs::scene(
        &ctx.repo,
        "tests/data/scenes/validation/hydrostatic.toml",
        &edits,
    )?;
    let mut profile = Profile::new(spacing);
    let every = 0.005; // s between samples of the window
    let mut next = settle;
    let observe = |t: f64, particles: &Particles, _: &_| {
        if t >= next {
            profile.sample(t, particles);
            next += every;
        }
    };
    let info = if set == volume_map::SET || set == dfsph::SET {
        volume_map::run(ctx, &scene, settle + window, observe)?
    } else {
        box_tank::run(&scene, settle + window, observe)?
    };
    let surface = profile.surface();
    let (slope, zero) = profile.gradient();
    let rho_g_h = RHO0 * G * surface;
    let mut sq = 0.0;
    let (mut count, mut max) = (0usize, 0.0f64);
    let mut layers = Vec::new();
    for l in profile.layers.iter().filter(|l| l[0] > 0.0) {
        let (depth, p) = (l[1] / l[0], l[2] / l[0]);
        let zeta = 1.0 - depth / surface;
        layers.push([zeta, p / rho_g_h, l[0]]);
        // A layer counts when most of its samples are interior (the layers at the region's
        // edges straddle it).
        if l[3] > 0.5 * l[0] {
            let error = p - rho_g_h * interpolate(reference, zeta);
            sq += error * error;
            max = max.max(error.abs());
            count += 1;
        }
    }
    if count == 0 || profile.regression[0] < 10.0 {
        return Err(format!("{across} across: no interior particles"));
    }
    layers.reverse();
    Ok(Resolution {
        index,
        across,
        h_over_s,
        set,
        settle,
        spacing,
        info,
        surface,
        drift: least_squares(&profile.surfaces).0,
        slope,
        zero,
        rms: (sq / count as f64).sqrt(),
        max,
        profile: layers,
    })
}

pub fn run(ctx: &Context) -> Result<Section, String> {
    let table = reference(ctx)?;
    // Settling: the release sloshes for ~0.5 s; then the column creeps into the density
    // deficit along its walls for seconds (the long rest below), slowly enough that the
    // pressure follows the current surface. Every resolution is compared at the same time.
    let (settle, window) = ctx.pick((0.8, 0.2), (1.2, 0.3));
    let late = ctx.pick(1.8, 3.7);
    // (particles across, h / s, window start, set): the scene's h = 2 s at each spacing; one run
    // at h = 3 s (the same h as the coarsest run in full mode) for the kernel's share of the
    // error; the coarsest again, compared later, for the settling's share; the convergence
    // study again with the volume-map walls, and with them DFSPH.
    let runs: Vec<(usize, f64, f64, f64)> = ctx.pick(
        vec![
            (8, 2.0, settle, 0.0),
            (10, 2.0, settle, 0.0),
            (8, 3.0, settle, 1.0),
            (8, 2.0, late, 2.0),
            (8, 2.0, settle, volume_map::SET),
            (10, 2.0, settle, volume_map::SET),
            (8, 2.0, settle, dfsph::SET),
            (10, 2.0, settle, dfsph::SET),
        ],
        vec![
            (10, 2.0, settle, 0.0),
            (15, 2.0, settle, 0.0),
            (20, 2.0, settle, 0.0),
            (15, 3.0, settle, 1.0),
            (10, 2.0, late, 2.0),
            (10, 2.0, settle, volume_map::SET),
            (15, 2.0, settle, volume_map::SET),
            (20, 2.0, settle, volume_map::SET),
            (10, 2.0, settle, dfsph::SET),
            (15, 2.0, settle, dfsph::SET),
            (20, 2.0, settle, dfsph::SET),
        ],
    );
    let mut results = Vec::new();
    // A DFSPH run that breaks down is a result of the solvers' comparison, not the case's failure.
    let mut dfsph_failures = Vec::new();
    for (index, &(across, h_over_s, start, set)) in runs.iter().enumerate() {
        let r = match hydrostatic_run(ctx, (index, across, h_over_s, start, set), window, &table) {
            Err(e) if set == dfsph::SET => {
                eprintln!("hydrostatic {across} DFSPH: {e}");
                dfsph_failures.push(format!("At {across} across DFSPH broke down: {e}"));
                continue;
            }
            r => r?,
        };
        eprintln!(
            "hydrostatic {across} h/s {h_over_s}: {} particles, {} steps, {:.1} s wall, surface {:.4} m, \
             dp/dz {:.0} Pa/m, zero at {:.4} m, rms {:.0} Pa, max {:.0} Pa",
            r.info.particles, r.info.steps, r.info.wall, r.surface, r.slope, r.zero, r.rms, r.max
        );
        results.push(r);
    }
    report(ctx, &table, (&results, &dfsph_failures), (settle, window))
}

fn report(
    ctx: &Context,
    table: &[(f64, f64)],
    (results, dfsph_failures): (&[Resolution], &[String]),
    (settle, window): (f64, f64),
) -> Result<Section, String> {
    let source =
        "Reference: tests/data/reference/hydrostatic_tank_pressure.csv, p = rho g (H - z).";
    let reference_csv = ctx.csv(
        "hydrostatic_reference.csv",
        &format!("{source}\nz_over_H: height over the free surface height; p_over_rho_g_H: pressure over rho g H."),
        &["z_over_H", "p_over_rho_g_H"],
        &table.iter().map(|p| vec![p.0, p.1]).collect::<Vec<_>>(),
    )?;
    let mut rows = Vec::new();
    for r in results {
        for l in &r.profile {
            rows.push(vec![
                r.index as f64,
                r.across as f64,
                r.h_over_s,
                r.settle,
                l[0],
                l[1],
                l[2],
            ]);
        }
    }
    let profile_csv = ctx.csv(
        "hydrostatic_profile.csv",
        &format!(
            "floodsph hydrostatic column (tests/data/scenes/validation/hydrostatic.toml, H0 = 0.4 m, \
             0.2 m tank), time average over t = {settle}-{} s.\nrun: run index; h_over_s: support \
             radius over spacing; window_start_s: the averaging window starts here and lasts \
             {window} s; across: particles across the \
             tank; z_over_H: layer (thickness s, by depth below the free surface = top particle + \
             s/2) mean height over H; p_over_rho_g_H: layer mean pressure over rho g H; samples: \
             particle samples in the layer (particles {WALL_MARGIN} m or more from the side walls).\n{source}",
            settle + window
        ),
        &[
            "run",
            "across",
            "h_over_s",
            "window_start_s",
            "z_over_H",
            "p_over_rho_g_H",
            "samples",
        ],
        &rows,
    )?;
    let conv_rows: Vec<Vec<f64>> = results
        .iter()
        .map(|r| {
            vec![
                r.set,
                r.across as f64,
                r.h_over_s,
                r.settle,
                r.spacing,
                r.info.particles as f64,
                r.info.wall,
                r.info.cost(),
                r.surface,
                r.slope,
                r.gradient_error().abs(),
                r.rms,
                r.max,
                r.rms / r.rho_g_h(),
                r.max / r.rho_g_h(),
                (r.zero - r.surface) / r.spacing,
                r.drift,
            ]
        })
        .collect();
    let conv_csv = ctx.csv(
        "hydrostatic_convergence.csv",
        &format!(
            "floodsph hydrostatic column against resolution, interior: {WALL_MARGIN} m from the \
             side walls, {FLOOR_MARGIN} m above the floor, {SURFACE_MARGIN} m below the free \
             surface; time average over t = {settle}-{} s.\nset: 0 the convergence study (h = 2 s), 1 a wider kernel, 2 a later window, 3 the convergence study with the volume-map walls, 4 the same with DFSPH; \
             h_over_s: support radius over spacing; window_start_s: start of the averaging \
             window; spacing_m: particle spacing s; \
             wall_s: solver wall time of the run; wall_per_sim_s: wall s per simulated s; \
             surface_m: mean free surface H; dpdz_Pa_per_m: least-squares interior gradient; \
             gradient_error: |dpdz / (-rho g) - 1|; rms_Pa, max_Pa: layer errors against rho g (H - \
             z); rms_over_rho_g_H, max_over_rho_g_H: the same over rho g H; zero_offset_spacings: \
             (height where the fitted line reaches 0 - H) / s; surface_drift_m_per_s: the \
             surface's drift during the window.\n{source}",
            settle + window
        ),
        &[
            "set",
            "across",
            "h_over_s",
            "window_start_s",
            "spacing_m",
            "particles",
            "wall_s",
            "wall_per_sim_s",
            "surface_m",
            "dpdz_Pa_per_m",
            "gradient_error",
            "rms_Pa",
            "max_Pa",
            "rms_over_rho_g_H",
            "max_over_rho_g_H",
            "zero_offset_spacings",
            "surface_drift_m_per_s",
        ],
        &conv_rows,
    )?;
    // The convergence study is the scene's h = 2 s; the wider kernel is a separate point.
    let all = results;
    let results: Vec<&Resolution> = all.iter().filter(|r| r.set == 0.0).collect();
    let wide: Vec<&Resolution> = all.iter().filter(|r| r.set == 1.0).collect();
    let later: Vec<&Resolution> = all.iter().filter(|r| r.set == 2.0).collect();
    let volume: Vec<&Resolution> = all.iter().filter(|r| r.set == volume_map::SET).collect();
    let dfsph_runs: Vec<&Resolution> = all.iter().filter(|r| r.set == dfsph::SET).collect();
    let finest = *results.last().ok_or("no resolution ran")?;
    let spacing_points = |f: &dyn Fn(&Resolution) -> f64| -> Vec<(f64, f64)> {
        results.iter().map(|r| (r.spacing, f(r))).collect()
    };
    let rate_rms = power_law_exponent(&spacing_points(&|r| r.rms)).unwrap_or(f64::NAN);
    let rate_max = power_law_exponent(&spacing_points(&|r| r.max)).unwrap_or(f64::NAN);
    let rate_gradient =
        power_law_exponent(&spacing_points(&|r| r.gradient_error().abs())).unwrap_or(f64::NAN);

    let mut section = Section::new("Hydrostatic column at rest");
    section.text(format!(
        "**Setup.** `tests/data/scenes/validation/hydrostatic.toml`: a column of water H0 = 0.4 m \
         high in a 0.2 m × 0.2 m tank, released from rest on a lattice, at {} resolutions \
         ({} particles across the tank, {} to {} particles), every other value the scene's \
         default (Tait, c = 10 √(2 g H0) = 28 m/s; h = 2 s; α = 0.05; distance collider with \
         d = h, push-out 2 g / d, restitution 0.45; adaptive time step). The tank walls are the \
         distance method over the exact field of the tank's box (`collision::shapes::AabbField`, \
         the same answers as the nearest-face grid of `column_tank.obj` up to the grid's \
         tolerance). The pressure of every particle at least {WALL_MARGIN} m from the side \
         walls is averaged over t = {settle}–{} s (one sample every 5 ms) in layers of one \
         spacing by depth below the free surface H (top particle + s / 2: each particle stands \
         for a cube of side s) and compared with `p = ρ g (H − z)` \
         (`tests/data/reference/hydrostatic_tank_pressure.csv`). Errors are over the interior, \
         the same region at every resolution: {FLOOR_MARGIN} m above the floor and \
         {SURFACE_MARGIN} m below the surface (2 h and 3 h of the coarsest run).",
        results.len(),
        results
            .iter()
            .map(|r| r.across.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        results[0].info.particles,
        finest.info.particles,
        settle + window,
    ));
    section.table(
        &[
            "across",
            "walls",
            "h / s",
            "s (m)",
            "particles",
            "wall (s per sim. s)",
            "H (m)",
            "dp/dz (Pa/m)",
            "dp/dz error",
            "layer RMS (Pa)",
            "layer max (Pa)",
            "RMS / ρgH",
            "max / ρgH",
            "zero of the fit − H (s)",
            "surface drift (mm/s)",
        ],
        all.iter()
            .map(|r| {
                vec![
                    r.across.to_string(),
                    volume_map::walls(r).into(),
                    format!("{}", r.h_over_s),
                    sig(r.spacing, 3),
                    r.info.particles.to_string(),
                    sig(r.info.cost(), 3),
                    format!("{:.4}", r.surface),
                    format!("{:.0}", r.slope),
                    format!("{:+.1} %", 100.0 * r.gradient_error()),
                    format!("{:.0}", r.rms),
                    format!("{:.0}", r.max),
                    format!("{:.2} %", 100.0 * r.rms / r.rho_g_h()),
                    format!("{:.2} %", 100.0 * r.max / r.rho_g_h()),
                    format!("{:+.2}", (r.zero - r.surface) / r.spacing),
                    format!("{:+.1}", 1e3 * r.drift),
                ]
            })
            .collect(),
    );
    section.text(format!(
        "**Convergence.** Slopes of log error against log s: layer RMS {}, layer max {}, \
         gradient {} (a rate p means error ∝ s^p; a consistent first-order method gives 1, \
         0 means the error does not shrink with the spacing).",
        rate_text(rate_rms),
        rate_text(rate_max),
        rate_text(rate_gradient)
    ));
    section.text(format!(
        "**Where this is worse than literature SPH, and why.** WCSPH codes with wall boundary \
         particles (dynamic boundaries, or the ghost/generalised-wall treatment of Adami, Hu & \
         Adams 2012) typically reproduce a resting column to about 1 % of ρ g H and converge with \
         resolution; floodsph does not, for two reasons it owns. (1) The gradient: the interior \
         dp/dz is off ρ g by {} (finest to coarsest; rate {}). The \
         uncorrected spiky-kernel pressure force under-estimates ∇p by the moment M of the \
         kernel gradient over the particle arrangement (M = 0.956 on the perfect lattice at \
         h = 2 s, lower on the disordered arrangement a settled column takes), so the discrete \
         equilibrium is dp/dz = −ρ g / M. At a fixed h / s this is a zeroth-order error: \
         refining s at h = 2 s keeps the same arrangement statistics and the same M (Quinlan, \
         Basa & Lastiwka 2006: SPH converges only when h / s grows as s shrinks). \
         `tests/sph_physics.rs` measures +11.5 % in a 1 m column with Monaghan's repulsive walls \
         (α = 0.3, 3 s): the same mechanism, with a more disordered arrangement; a kernel \
         gradient correction (Bonet & Lok 1999) would remove it; the distance method's \
         scenes have none (the volume-map walls default to the lattice correction: below). \
         (2) The walls: without boundary particles the kernels of the particles within h of a \
         wall or the floor are truncated, so those particles crowd together to reach ρ0 and the \
         column sinks into that deficit (H is {} m here, not 0.4 m; below), and the floor \
         layer is held by the collider's push-out spring instead of by pressure. Near the \
         surface and the walls the pressure is therefore lower than ρ g (H − z) (the profile \
         figure), and in the interior the surface that the pressure sees is offset from the \
         particles' top by a fraction of a spacing (the 'zero of the fit' column; \
         `tests/simulate_physics.rs` reports this as a 70–310 Pa layer offset in one frame). \
         Both errors are measured here, not hidden: the layer errors in the table are the \
         honest sum of the two.",
        results
            .iter()
            .rev()
            .map(|r| format!("{:+.1} %", 100.0 * r.gradient_error()))
            .collect::<Vec<_>>()
            .join(", "),
        rate_text(rate_gradient),
        results
            .iter()
            .map(|r| format!("{:.3}", r.surface))
            .collect::<Vec<_>>()
            .join(", "),
    ));
    for w in &wide {
        let same_h = results
            .iter()
            .find(|r| (r.spacing * r.h_over_s - w.spacing * w.h_over_s).abs() < 1e-12);
        let same_s = results.iter().find(|r| r.across == w.across);
        let describe = |r: &Resolution| {
            format!(
                "dp/dz {:+.1} %, layer RMS {:.0} Pa ({} across, h / s = {})",
                100.0 * r.gradient_error(),
                r.rms,
                r.across,
                r.h_over_s
            )
        };
        let gradient_falls =
            same_s.is_some_and(|r| w.gradient_error().abs() < r.gradient_error().abs());
        let layers_fall = same_s.is_some_and(|r| w.rms < r.rms);
        section.text(format!(
            "**The kernel's share.** {} across with h = {} s (h = {} m): {}, H = {:.3} m; \
             against {}, H = {:.3} m at the same spacing{}. {} {} It costs {:.1} × the wall \
             time of h = 2 s at the same spacing.",
            w.across,
            w.h_over_s,
            sig(w.spacing * w.h_over_s, 3),
            describe(w),
            w.surface,
            same_s.map_or("no run".into(), |r| describe(r)),
            same_s.map_or(f64::NAN, |r| r.surface),
            same_h.map_or(String::new(), |r| format!(
                " and {} at the same h",
                describe(r)
            )),
            if gradient_falls {
                "The gradient error falls: with more neighbours per particle (about 110 at \
                 h / s = 3, 33 at 2) the moment M of the kernel gradient is closer to 1."
            } else {
                "The gradient error does not fall at this spacing."
            },
            if layers_fall {
                "The layer errors fall too."
            } else if !gradient_falls {
                "Nor do the layer errors."
            } else {
                "The layer errors do not: in the same time the wider kernel's column does not \
                 settle into the same arrangement (its surface, and its layers in the profile \
                 figure), so this run speaks for the gradient only, not for a better setting."
            },
            same_s.map_or(f64::NAN, |r| w.info.wall / r.info.wall),
        ));
    }
    for l in &later {
        let early = results.iter().find(|r| r.across == l.across);
        let (e_grad, e_h, e_rms) = early.map_or((f64::NAN, f64::NAN, f64::NAN), |r| {
            (r.gradient_error(), r.surface, r.rms)
        });
        // Towards the finest run's gradient error by more than a percentage point?
        let target = finest.gradient_error();
        let verdict = if (l.gradient_error() - target).abs() < (e_grad - target).abs() - 0.01 {
            "The column is still creeping into its wall deficit (the long rest below), and as its \
             arrangement disorders the gradient error moves towards the finer runs' value: the \
             coarse run's different gradient error in the common window is its earlier state, \
             not accuracy."
        } else {
            "The gradient error does not move towards the finer runs' value with the settling \
             at this resolution."
        };
        section.text(format!(
            "**The settling's share.** {} across compared later, over t = {}–{} s: dp/dz \
             {:+.1} % (against {:+.1} % over {settle}–{} s), H = {:.3} m (against {:.3} m), \
             layer RMS {:.0} Pa (against {:.0} Pa). {verdict}",
            l.across,
            l.settle,
            l.settle + window,
            100.0 * l.gradient_error(),
            100.0 * e_grad,
            settle + window,
            l.surface,
            e_h,
            l.rms,
            e_rms,
        ));
    }
    if !volume.is_empty() {
        section.text(volume_map::paragraph(&results, &volume));
    }
    if !dfsph_runs.is_empty() || !dfsph_failures.is_empty() {
        section.text(dfsph::paragraph(&volume, &dfsph_runs, dfsph_failures));
    }
    let profile_figure = all.iter().fold(
        Figure::new(
            "hydrostatic_profile.png",
            "Hydrostatic pressure against height",
            "z / H",
            "p / (ρ g H)",
        )
        .series(Series::new(
            &reference_csv,
            "z_over_H",
            "p_over_rho_g_H",
            "ρ g (H − z) (analytic)",
            Style::Line,
        )),
        |f, r| {
            f.series(
                Series::new(
                    &profile_csv,
                    "z_over_H",
                    "p_over_rho_g_H",
                    &format!(
                        "{} across (s = {} m, h = {} s, t ≥ {} s, {})",
                        r.across,
                        sig(r.spacing, 3),
                        r.h_over_s,
                        r.settle,
                        volume_map::walls(r)
                    ),
                    Style::Points,
                )
                .filter("run", r.index as f64),
            )
        },
    );
    section.figure(profile_figure.caption(&format!(
        "Layer-mean pressure (time average over t = {settle}–{} s) against height, each \
         resolution on its own free surface H; the line is the analytic profile. The layers \
         within about h of the floor and of the surface fall below the line with the distance \
         walls (truncated kernels, no boundary particles); the volume-map walls fill the \
         kernels at the floor and the walls.",
        settle + window
    )));
    let error_series = |x: &str, mut f: Figure| {
        let curves = [
            ("rms_over_rho_g_H", "layer RMS / ρgH"),
            ("max_over_rho_g_H", "layer max / ρgH"),
            ("gradient_error", "|dp/dz / (−ρg) − 1|"),
        ];
        // The distance walls, the volume-map walls, and those with DFSPH.
        let sets = [
            (0.0, "", Style::LinePoints),
            (volume_map::SET, ", volume-map walls", Style::Dashed),
            (dfsph::SET, ", volume-map walls, DFSPH", Style::LinePoints),
        ];
        for (set, suffix, style) in sets {
            for (column, label) in curves {
                let label = format!("{label}{suffix}");
                f = f.series(Series::new(&conv_csv, x, column, &label, style).filter("set", set));
            }
        }
        for w in &wide {
            for (column, label) in curves {
                f = f.series(
                    Series::new(
                        &conv_csv,
                        x,
                        column,
                        &format!("{label}, h = {} s", w.h_over_s),
                        Style::Points,
                    )
                    .filter("set", 1.0),
                );
            }
        }
        f
    };
    section.figure(
        error_series(
            "spacing_m",
            Figure::new(
                "hydrostatic_convergence.png",
                "Hydrostatic error against spacing",
                "particle spacing s (m)",
                "error",
            )
            .log_log(),
        )
        .caption(&format!(
            "Interior errors against the particle spacing (log-log). Slopes: RMS {}, max {}, \
             gradient {}.",
            rate_text(rate_rms),
            rate_text(rate_max),
            rate_text(rate_gradient)
        )),
    );
    section.figure(
        error_series(
            "wall_per_sim_s",
            Figure::new(
                "hydrostatic_cost.png",
                "Hydrostatic error against wall time",
                "wall time per simulated second (s)",
                "error",
            )
            .log_log(),
        )
        .caption("The same errors against the solver's wall time per simulated second."),
    );

    section.headline(
        format!(
            "Hydrostatic pressure error, finest ({} across, {} particles)",
            finest.across, finest.info.particles
        ),
        format!(
            "layer RMS {:.0} Pa = {:.1} % of ρgH, dp/dz {:+.1} % (convergence rate {})",
            finest.rms,
            100.0 * finest.rms / finest.rho_g_h(),
            100.0 * finest.gradient_error(),
            rate_text(rate_rms)
        ),
    );
    long_rest::run(ctx, &mut section)?;
    Ok(section)
}

fn rate_text(rate: f64) -> String {
    if rate.is_finite() {
        format!("{rate:.2}")
    } else {
        "n/a".into()
    }
}
