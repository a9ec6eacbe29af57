//! `wall_pressure`: the impact pressure of a dam break on the downstream wall, against Buchner
//! 2002 (tests/data/reference/buchner_2002_2d_dambreak_wall_pressure_{pysph,jaxsph}.csv, two
//! digitisations of one measured curve), as `p / (ρ g H)` against `τ = t √(g / H)`.
//!
//! Setup (the README of the reference data): a column 2H long and H high (H = 0.6 m) at the back
//! wall of a tank 5.366H long, here 3H high and one slab of 8 particles thick (quasi-2-D, the
//! `flume.rs` driver: project defaults, Tait, the paper's distance collision on the exact box).
//! The sensor is at height 0.2H on the downstream wall, read two ways, both after every step
//! and averaged over bins of Δτ = 0.02 (a step is Δτ ≈ 0.001-0.004; the bin is a transducer's
//! finite response), the unfiltered peak reported too:
//! - the wall force per area (primary): the impulse the distance collider (METHOD.md 4.2, Eq 20:
//!   reflection and push-out spring) gives, in a step, to the particles within its band d = h of
//!   the wall on a patch 0.1H tall across the slab, over the step and the patch area (`flume.rs`
//!   measures it around the collider). Without boundary particles this is the only force
//!   between wall and fluid, so it is what a transducer's face would feel;
//! - the SPH pressure at the point: the Shepard-normalised interpolation of the particles'
//!   pressure, `p_s = Σ_j p_j W(|x_s − x_j|) m/ρ_j / Σ_j W(|x_s − x_j|) m/ρ_j` with the poly6
//!   kernel of Eq 4 (support h), 0 when no particle is within h (a dry sensor), mid-slab. It
//!   shows the wall density deficit: next to a push-out wall the clamped Tait pressure is 0.
//!
//! Then the same flume with the walls that carry pressure ([`gauge`]): the volume-map walls
//! (Bender et al. 2019, with the continuity density and δ-SPH they default to), the sensor a
//! pressure gauge at the wall point, its first peak against the measured one.
//!
//! Not here: boundary particles (what the reference codes use), the gate, air.

use crate::flume::{self, Flume, G};
use crate::page::{sig, Context, Figure, Section, Series, Style};
use floodsph::geometry::Vec3;
use floodsph::kernels::Kernels;
use floodsph::particles::Particles;

mod gauge;

/// Column height H, m (Buchner 2002).
const H: f64 = 0.6;
/// Sensor height over H.
const SENSOR_HEIGHT: f64 = 0.2;
/// Height of the transducer's face over H (the wall patch whose force is measured).
const PATCH: f64 = 0.1;
/// Bin width of the sensor signal in τ = t √(g / H) (also the `lobovsky` case's).
pub const BIN: f64 = 0.02;
/// Simulated up to this τ (the references end at 7.36).
const TAU_END: f64 = 7.4;
/// The first impact is looked for in τ ∈ [2, 4.5), the second (the plunging wave's) after it.
pub const FIRST_IMPACT: (f64, f64) = (2.0, 4.5);
/// The impact time: the first τ the signal exceeds this p/(ρgH).
pub const ARRIVAL_LEVEL: f64 = 0.1;

const REFERENCES: [(&str, &str); 2] = [
    (
        "Buchner 2002 (PySPH digitisation)",
        "buchner_2002_2d_dambreak_wall_pressure_pysph.csv",
    ),
    (
        "Buchner 2002 (JAX-SPH digitisation)",
        "buchner_2002_2d_dambreak_wall_pressure_jaxsph.csv",
    ),
];

struct Run {
    h_over_s: f64,
    /// (τ at the bin centre, binned p/(ρgH)): the wall's force per area on the patch.
    signal: Vec<(f64, f64)>,
    /// The same for the SPH pressure interpolated at the sensor point.
    sph_signal: Vec<(f64, f64)>,
    /// The largest per-step value in the first-impact window, p/(ρgH), and its τ, of the wall
    /// force and of the SPH pressure.
    raw_peak: [(f64, f64); 2],
    stats: flume::RunStats,
}

/// Shepard-normalised poly6 interpolation of the pressure at `x`, Pa.
fn sensor_pressure(kernels: &Kernels, particles: &Particles, x: &Vec3) -> f64 {
    let (mut weighted, mut weights) = (0.0, 0.0);
    for ((p, &pressure), &density) in particles
        .position
        .iter()
        .zip(&particles.pressure)
        .zip(&particles.density)
    {
        let r_sq = (p - x).norm_squared();
        if r_sq < kernels.support_radius_sq {
            let w = kernels.poly6(r_sq) / density;
            weighted += w * pressure;
            weights += w;
        }
    }
    if weights > 0.0 {
        weighted / weights
    } else {
        0.0
    }
}

fn run_resolution(ctx: &Context, h_over_s: f64) -> Result<Run, String> {
    let s = H / h_over_s;
    let time_scale = (G / H).sqrt();
    let setup = Flume {
        tank_length: 5.366 * H,
        tank_height: 3.0 * H,
        column_length: 2.0 * H,
        column_height: H,
        spacing: s,
        duration: TAU_END / time_scale,
    };
    let (length, width) = (setup.tank_length, setup.width());
    let h = 2.0 * s;
    let sensor = Vec3::new(length, 0.5 * width, SENSOR_HEIGHT * H);
    // The transducer's face: the wall across the slab, PATCH tall around the sensor; the
    // particles in the collider's band d = h in front of it.
    let half = 0.5 * PATCH * H;
    let patch = (
        Vec3::new(length - h, 0.0, sensor.z - half),
        Vec3::new(length, width, sensor.z + half),
    );
    let area = width * PATCH * H;
    let kernels = Kernels::new(h);
    let scratch = ctx.scratch()?;
    let norm = 1000.0 * G * H;
    let (mut signal, mut sph_signal) = (Vec::new(), Vec::new());
    let (mut force_sum, mut sph_sum, mut span) = (0.0, 0.0, 0.0);
    let mut raw_peak = [(0.0, 0.0); 2];
    let stats = setup.run(
        scratch.path(),
        BIN / time_scale,
        Some(patch),
        |step: &flume::Step, particles: &Particles| {
            if step.dt == 0.0 {
                return; // the initial state: no bin to fill
            }
            // The wall pushes the fluid towards −x: the fluid's pressure on the wall is
            // −impulse_x / (dt · area).
            let p = -step.wall_impulse.x / (step.dt * area) / norm;
            let p_sph = sensor_pressure(&kernels, particles, &sensor) / norm;
            let tau = step.time * time_scale;
            if tau >= FIRST_IMPACT.0 && tau < FIRST_IMPACT.1 {
                for (peak, value) in raw_peak.iter_mut().zip([p, p_sph]) {
                    if value > peak.0 {
                        *peak = (value, tau);
                    }
                }
            }
            // A box filter over the bin, each step weighted by its length.
            force_sum += p * step.dt;
            sph_sum += p_sph * step.dt;
            span += step.dt;
            if step.sample {
                signal.push((tau - 0.5 * BIN, force_sum / span));
                sph_signal.push((tau - 0.5 * BIN, sph_sum / span));
                (force_sum, sph_sum, span) = (0.0, 0.0, 0.0);
            }
        },
    )?;
    if h != stats.scene.physics.support_radius {
        return Err(format!(
            "the scene's support radius {} m is not 2s = {h} m",
            stats.scene.physics.support_radius
        ));
    }
    eprintln!(
        "wall_pressure: H/s = {h_over_s}: {} particles, {} steps, {:.1} s",
        stats.particles, stats.steps, stats.wall_seconds
    );
    Ok(Run {
        h_over_s,
        signal,
        sph_signal,
        raw_peak,
        stats,
    })
}

/// The largest value in `τ ∈ [from, to)`: (value, τ).
pub fn peak(curve: &[(f64, f64)], from: f64, to: f64) -> (f64, f64) {
    curve.iter().filter(|(t, _)| *t >= from && *t < to).fold(
        (f64::MIN, f64::NAN),
        |best, &(t, p)| {
            if p > best.0 {
                (p, t)
            } else {
                best
            }
        },
    )
}

/// The first τ at which `curve` (sorted) exceeds [`ARRIVAL_LEVEL`].
pub fn arrival(curve: &[(f64, f64)]) -> f64 {
    curve
        .iter()
        .find(|(_, p)| *p > ARRIVAL_LEVEL)
        .map_or(f64::NAN, |c| c.0)
}

/// RMS of the simulated signal minus the reference over the reference's points inside the run.
fn rms_difference(signal: &[(f64, f64)], reference: &[(f64, f64)]) -> (f64, usize) {
    let diffs: Vec<f64> = reference
        .iter()
        .filter_map(|&(t, p)| flume::interpolate(signal, t).map(|s| s - p))
        .collect();
    if diffs.is_empty() {
        return (f64::NAN, 0);
    }
    (
        (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt(),
        diffs.len(),
    )
}

/// The measures of a run, in table and CSV order.
const MEASURES: [&str; 2] = ["wall force / area", "SPH pressure at the point"];

/// Arrival, first and second peak (value, τ) and RMS against each reference of one signal.
struct Metrics {
    arrival: f64,
    first: (f64, f64),
    second: (f64, f64),
    rms: Vec<(f64, usize)>,
}

/// The table's columns of [`Metrics::cells`].
const METRIC_HEADER: [&str; 4] = [
    "arrival τ",
    "first peak p/ρgH at τ",
    "per-step peak",
    "second peak",
];

impl Metrics {
    /// Arrival, first peak, `raw` (the per-step peak) and second peak, formatted.
    fn cells(&self, raw: (f64, f64)) -> Vec<String> {
        vec![
            format!("{:.2}", self.arrival),
            format!("{:.2} at {:.2}", self.first.0, self.first.1),
            format!("{:.2} at {:.2}", raw.0, raw.1),
            format!("{:.2} at {:.2}", self.second.0, self.second.1),
        ]
    }

    /// `RMS (points)` against each reference.
    fn rms_cells(&self) -> Vec<String> {
        self.rms
            .iter()
            .map(|(rms, points)| format!("{} ({points})", sig(*rms, 2)))
            .collect()
    }
}

fn metrics(signal: &[(f64, f64)], references: &[(&str, Vec<(f64, f64)>)]) -> Metrics {
    Metrics {
        arrival: arrival(signal),
        first: peak(signal, FIRST_IMPACT.0, FIRST_IMPACT.1),
        second: peak(signal, FIRST_IMPACT.1, TAU_END),
        rms: references
            .iter()
            .map(|(_, c)| rms_difference(signal, c))
            .collect(),
    }
}

pub fn run(ctx: &Context) -> Result<Section, String> {
    let resolutions: Vec<f64> = ctx.pick(vec![8.0, 10.0], vec![10.0, 20.0, 30.0]);
    let mut references = Vec::new();
    for (label, file) in REFERENCES {
        let mut curve = flume::reference_curve(&ctx.data(&format!("reference/{file}")))?;
        // Digitised scatter, not in time order.
        curve.sort_by(|a, b| a.0.total_cmp(&b.0));
        references.push((label, curve));
    }
    let runs: Vec<Run> = resolutions
        .iter()
        .map(|&r| run_resolution(ctx, r))
        .collect::<Result<_, _>>()?;

    let mut rows = Vec::new();
    for run in &runs {
        for (&(t, p), &(_, q)) in run.signal.iter().zip(&run.sph_signal) {
            rows.push(vec![run.h_over_s, t, p, q]);
        }
    }
    let signal_csv = ctx.csv(
        "wall_pressure_sensor.csv",
        "floodsph dam break against the downstream wall (Buchner 2002 geometry: column 2H x H, H = 0.6 m, tank 5.366H, quasi-2-D slab 8 particles thick).\n\
         Sensor at height 0.2H on the wall. p_over_rho_g_H: the wall's force on the fluid per area over a patch 0.1H tall across the slab\n\
         (the collider's impulse on the particles within d = h of the wall there, over the step); p_sph_over_rho_g_H: the Shepard-normalised\n\
         poly6 interpolation of the particles' SPH pressure at the sensor point, mid-slab. Both averaged over bins of 0.02 in tau.\n\
         H_over_s: resolution; tau = t sqrt(g / H) at the bin centre [-]; pressures in units of rho g H [-].",
        &["H_over_s", "tau", "p_over_rho_g_H", "p_sph_over_rho_g_H"],
        &rows,
    )?;
    let mut rows = Vec::new();
    for (k, (_, curve)) in references.iter().enumerate() {
        for &(t, p) in curve {
            rows.push(vec![k as f64, t, p]);
        }
    }
    let reference_csv = ctx.csv(
        "wall_pressure_reference.csv",
        "Buchner (2002) measured wall pressure at 0.2H, sorted by time, copied from tests/data/reference/\n\
         (source 0: PySPH's digitisation, 1: JAX-SPH's; sources in the files' headers). tau = t sqrt(g / H) [-], p / (rho g H) [-].",
        &["source", "tau", "p_over_rho_g_H"],
        &rows,
    )?;

    let mut error_rows = Vec::new();
    let mut table = Vec::new();
    // Per measure and reference: (s/H, rms) for the convergence rate.
    let mut by_reference = vec![vec![Vec::new(); references.len()]; MEASURES.len()];
    for run in &runs {
        for (m, signal) in [&run.signal, &run.sph_signal].into_iter().enumerate() {
            let mt = metrics(signal, &references);
            let raw = run.raw_peak[m];
            let mut row = vec![
                run.h_over_s,
                1.0 / run.h_over_s,
                m as f64,
                mt.arrival,
                mt.first.1,
                mt.first.0,
                raw.1,
                raw.0,
                mt.second.1,
                mt.second.0,
            ];
            row.extend(mt.rms.iter().map(|r| r.0));
            row.extend([
                run.stats.wall_seconds,
                run.stats.particle_steps as f64,
                run.stats.particles as f64,
                run.stats.steps as f64,
            ]);
            error_rows.push(row);
            for (k, r) in mt.rms.iter().enumerate() {
                by_reference[m][k].push((1.0 / run.h_over_s, r.0));
            }
            let mut cells = vec![
                format!("{}", run.h_over_s),
                format!("{}", run.stats.particles),
                MEASURES[m].to_string(),
            ];
            cells.extend(mt.cells(raw));
            cells.extend(mt.rms_cells());
            cells.push(format!("{:.1}", run.stats.wall_seconds));
            cells.push(format!("{:.1}", run.stats.particle_steps as f64 / 1e6));
            table.push(cells);
        }
    }
    let mut reference_first = Vec::new();
    for (label, curve) in &references {
        // The measurement's own figures, from τ = 1.5 on (before it the digitised scatter is
        // the transducer's noise around 0, ±0.16).
        let later: Vec<(f64, f64)> = curve.iter().copied().filter(|p| p.0 >= 1.5).collect();
        let mt = metrics(&later, &[]);
        reference_first.push(mt.first);
        let mut cells = vec![
            (*label).to_string(),
            String::new(),
            "measured".into(),
            format!("{:.2}", mt.arrival),
            format!("{:.2} at {:.2}", mt.first.0, mt.first.1),
            String::new(),
            format!("{:.2} at {:.2}", mt.second.0, mt.second.1),
        ];
        cells.extend(std::iter::repeat_n(String::new(), references.len() + 2));
        table.push(cells);
    }
    let error_csv = ctx.csv(
        "wall_pressure_errors.csv",
        "floodsph wall pressure at 0.2H against Buchner 2002, per resolution and measure (0: wall force per area on the patch, 1: SPH pressure at the point).\n\
         tau = t sqrt(g/H), p in units of rho g H. arrival_tau: first bin above 0.1; peak*: the largest binned value in tau in [2, 4.5) (first impact);\n\
         raw_peak*: the same per step (unbinned); second_peak*: the largest binned value in [4.5, 7.4);\n\
         rms_pysph, rms_jaxsph: RMS of the binned signal minus the reference at the reference's points [-];\n\
         wall_s: wall time of the run [s]; particle_steps: sum of particles over the steps.",
        &[
            "H_over_s",
            "s_over_H",
            "measure",
            "arrival_tau",
            "peak_tau",
            "peak_p",
            "raw_peak_tau",
            "raw_peak_p",
            "second_peak_tau",
            "second_peak_p",
            "rms_pysph",
            "rms_jaxsph",
            "wall_s",
            "particle_steps",
            "particles",
            "steps",
        ],
        &error_rows,
    )?;

    let mut section = Section::new("Dam break: pressure on the downstream wall (Buchner 2002)");
    let finest = runs.last().ok_or("no resolution ran")?;
    let scene = &finest.stats.scene;
    section.text(format!(
        "A water column 2H long and H = 0.6 m high collapses in a tank 5.366H long (Buchner 2002, \
         as in the README of `tests/data/reference/`), quasi-2-D: one slab 8 particles thick, \
         resolutions H/s = {}, every other value the scene default (h = 2s, Tait c = 10 √(2gH) = \
         {:.1} m/s, the paper's distance collision with the default push-out on the exact box). The \
         sensor sits at height 0.2H on the downstream wall, read two ways. **Wall force / area** \
         (the primary measure, what a transducer's face feels): the impulse the collider gives, in \
         a step, to the particles within its band d = h of the wall on a patch {PATCH}H tall across \
         the slab, divided by the step and the patch's area; with no boundary particles this \
         reflection-and-spring impulse is the only force between wall and fluid. **SPH pressure at \
         the point**: the Shepard-normalised poly6 interpolation p_s = Σ p_j W_j/ρ_j / Σ W_j/ρ_j of \
         the particles within h of the sensor point (mid-slab; 0 when none, a dry sensor). Both are \
         evaluated after every step and averaged over bins of Δτ = {BIN} (τ = t √(g/H)). Compared: \
         the time the signal first exceeds {ARRIVAL_LEVEL} ρgH (the surge's arrival), the first \
         impact peak (τ in [2, 4.5): binned, and per step), the second peak (the plunging wave's \
         re-impact) and the RMS difference to each digitisation of the measurement at its points \
         (their number in brackets), in units of ρgH.",
        flume::list(&resolutions),
        scene.physics.equation_of_state.speed_of_sound(),
    ));
    let mut header = vec!["H/s", "particles", "measure"];
    header.extend(METRIC_HEADER);
    let rms_labels: Vec<String> = references
        .iter()
        .map(|(l, _)| format!("RMS vs {l}"))
        .collect();
    header.extend(rms_labels.iter().map(String::as_str));
    header.extend(["wall s", "M particle-steps"]);
    section.table(&header, table);
    let mut rates = Vec::new();
    for (m, measure) in MEASURES.iter().enumerate() {
        for (k, (label, _)) in references.iter().enumerate() {
            rates.push(format!(
                "{measure} against {label}: {}",
                flume::convergence_rate(&by_reference[m][k])
                    .map_or("n/a".into(), |r| format!("{r:.2}"))
            ));
        }
    }
    section.text(format!(
        "Convergence rate of the RMS difference, the slope of its logarithm against ln(s/H): {}.",
        rates.join("; ")
    ));

    let mut fig = Figure::new(
        "wall_pressure.png",
        "Wall pressure at 0.2H, dam break (Buchner 2002)",
        "τ = t √(g/H)",
        "p / (ρ g H)",
    )
    .caption(&format!(
        "The wall force per area on the sensor patch (lines, binned over Δτ = {BIN}, one per \
         resolution H/s), the SPH pressure interpolated at the sensor point at the finest \
         resolution (dashed), and Buchner's measurement (points, two digitisations). The y \
         axis is clipped at 3 ρgH: the impact peaks of the coarse runs, above it, are in the \
         table and the CSV."
    ))
    .y_range(-0.3, 3.0);
    for run in &runs {
        fig = fig.series(
            Series::new(
                &signal_csv,
                "tau",
                "p_over_rho_g_H",
                &format!("floodsph wall force, H/s = {}", run.h_over_s),
                Style::Line,
            )
            .filter("H_over_s", run.h_over_s),
        );
    }
    fig = fig.series(
        Series::new(
            &signal_csv,
            "tau",
            "p_sph_over_rho_g_H",
            &format!(
                "floodsph SPH pressure at the point, H/s = {}",
                finest.h_over_s
            ),
            Style::Dashed,
        )
        .filter("H_over_s", finest.h_over_s),
    );
    for (k, (label, _)) in references.iter().enumerate() {
        fig = fig.series(
            Series::new(
                &reference_csv,
                "tau",
                "p_over_rho_g_H",
                label,
                Style::Points,
            )
            .filter("source", k as f64),
        );
    }
    section.figure(fig);
    let mut speed = Figure::new(
        "wall_pressure_speed_error.png",
        "Wall pressure: RMS difference against wall time",
        "wall time of the run, s",
        "RMS of p/(ρgH) − Buchner",
    )
    .log_log()
    .caption(
        "One point per resolution (H/s increasing to the right), per measure and digitisation.",
    );
    for (m, measure) in MEASURES.iter().enumerate() {
        for (column, (label, _)) in ["rms_pysph", "rms_jaxsph"].iter().zip(&references) {
            speed = speed.series(
                Series::new(
                    &error_csv,
                    "wall_s",
                    column,
                    &format!("{measure} vs {label}"),
                    if m == 0 {
                        Style::LinePoints
                    } else {
                        Style::Dashed
                    },
                )
                .filter("measure", m as f64),
            );
        }
    }
    section.figure(speed);

    let mt = metrics(&finest.signal, &references);
    section.headline(
        format!(
            "Wall pressure at 0.2H vs Buchner 2002 (wall force / area), H/s = {}",
            finest.h_over_s
        ),
        format!(
            "first peak {:.2} ρgH at τ = {:.2} (measured {:.2} at {:.2}); RMS {} ρgH; {:.1} s wall",
            mt.first.0,
            mt.first.1,
            reference_first[0].0,
            reference_first[0].1,
            sig(mt.rms[0].0, 2),
            finest.stats.wall_seconds
        ),
    );
    section.text(explanation(&runs, &references));
    gauge::run(
        ctx,
        &resolutions,
        &references,
        &reference_csv,
        &reference_first,
        &mut section,
    )?;
    Ok(section)
}

/// The RMS a signal that is exactly 0 before τ = 2.4 (dry sensor) and exact after would have
/// against `reference` (its pre-impact scatter), over all the reference's points.
fn scatter_floor(reference: &[(f64, f64)]) -> f64 {
    let before: f64 = reference
        .iter()
        .filter(|p| p.0 < 2.4)
        .map(|p| p.1 * p.1)
        .sum();
    (before / reference.len().max(1) as f64).sqrt()
}

fn explanation(runs: &[Run], references: &[(&str, Vec<(f64, f64)>)]) -> String {
    let (coarsest, finest) = (&runs[0], &runs[runs.len() - 1]);
    let force = metrics(&finest.signal, references);
    let force_coarse = metrics(&coarsest.signal, references);
    let sph = metrics(&finest.sph_signal, references);
    let c = finest
        .stats
        .scene
        .physics
        .equation_of_state
        .speed_of_sound();
    format!(
        "What the numbers say, and where floodsph differs from the reference codes. The wall force \
         converges towards the measurement (RMS {} ρgH at H/s = {}, {} at H/s = {}); its binned first \
         peak at H/s = {} is {:.2} ρgH at τ = {:.2}, against the measured 0.69 at τ ≈ 2.75, and the \
         per-step peak ({:.2}) shows how impulsive the impact is in this wall model: a particle \
         reaching the wall has its normal velocity reversed in one step (restitution 0.45) and is \
         then held by the push-out spring c = 2g/d, so the impact arrives as a train of \
         single-step impulses rather than as a pressure wave reflected off a rigid wall. At the \
         coarsest resolution (H/s = {}) the surge reaches the wall as one or two particle layers, \
         and the patch sees the reflected jet itself (first peak {:.2} ρgH). The SPH pressure at the \
         sensor point, by contrast, reads almost nothing until the water piles up against the wall \
         (first peak {:.2}, RMS {} ρgH at H/s = {}): a particle next to a push-out wall misses the \
         half of its kernel behind the wall, its density is deficient, and the Tait pressure, \
         clamped at zero (`src/eos.rs`), stays zero until it is compressed by more than that deficit. \
         The reference codes avoid both effects: PySPH and JAX-SPH represent the wall by layers of \
         boundary (ghost) particles whose pressure is extrapolated from the fluid, so the fluid next \
         to the wall has a full kernel and the wall pressure is a smooth field, and they damp the \
         weakly compressible noise with δ-SPH density diffusion or a transport-velocity \
         formulation. That noise is intrinsic to WCSPH: pressure is carried by density, p ≈ ρ0 c² δ, \
         so a compression of δ = 0.1 % is {:.0} % of ρgH at c = {:.1} m/s, and acoustic ringing and \
         the particles' lattice noise show in any per-step pressure (hence the bins of Δτ = {BIN}, a \
         transducer's finite response). The quasi-2-D slab (8 particles, push-out bands on both side \
         walls), the absent air (which cushions the real impact and the plunging wave's cavity) and \
         the digitised scatter of the measurement add to the difference: before the surge arrives \
         (τ < 2.4) the measured points scatter by ±0.16 ρgH around 0, which alone contributes {} ρgH \
         to the RMS against the PySPH digitisation (whose points start at τ = 0) even for a perfect \
         simulation. The finest run took {:.1} s for {:.1} M particle-steps.",
        sig(force_coarse.rms[0].0, 2),
        coarsest.h_over_s,
        sig(force.rms[0].0, 2),
        finest.h_over_s,
        finest.h_over_s,
        force.first.0,
        force.first.1,
        finest.raw_peak[0].0,
        coarsest.h_over_s,
        force_coarse.first.0,
        sph.first.0,
        sig(sph.rms[0].0, 2),
        finest.h_over_s,
        // p ≈ ρ0 c² δ for a small compression δ (Tait linearised): δ = 1e-3 over ρ0 g H.
        100.0 * 1e-3 * c * c / (G * H),
        c,
        sig(scatter_floor(&references[0].1), 2),
        finest.stats.wall_seconds,
        finest.stats.particle_steps as f64 / 1e6,
    )
}
