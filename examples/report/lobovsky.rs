//! `lobovsky`: impact pressures of a 3-D dam break on the downstream wall, against the
//! experiments of Lobovsky, Botia-Vera, Castellana, Mas-Soler & Souto-Iglesias 2014 (J. Fluids
//! Struct. 48, 407-434), case H = 300 mm (tests/data/reference/lobovsky_2014_H300_*.csv and
//! their README), as `p / (ρ g H)` against `τ = t √(g / H)`.
//!
//! Setup (the reference README; the scene and its run: [`gauged_tank`](crate::gauged_tank)): a
//! closed tank 1610 mm long, 150 mm wide, 600 mm high (a box model, fluid inside), a water
//! column 600 mm long and 300 mm high over the full width against the upstream wall, dry bed;
//! pressure gauges (`[[gauge]] kind = "pressure"`, docs/scene.md) at the points of the sensors
//! S1-S4 on the downstream wall's face (x = 1610 mm), on the centre-line, at z = 3, 15, 30,
//! 80 mm. The scene is written as TOML and run by
//! `floodsph::simulation::run`, as `simulate` runs it, at several resolutions H/s, with each of
//! the three wall models: the volume-map walls (`collision.method = "volume-map"`, Bender et al.
//! 2019; with it the scene defaults to the continuity density with δ-SPH and the lattice
//! gradient correction) and the paper's distance and intersection methods (summation density).
//! One grid per resolution is built in process as `preprocess --support-radius h --fluid-side
//! inside` builds it; the two other methods read the same grid and ignore its volume map.
//! Everything else is the scene default (h = 2 s, Tait c = 10 √(2 g H), adaptive step).
//!
//! Measured from `OUT/_gauges.parquet` (every step), averaged over bins of Δτ = 0.02 as the
//! `wall_pressure` case does (a transducer's finite response): the first impact's time at S1
//! (the first bin above 0.1 ρgH), the first-impact peak at S1, S3, S4 (the largest bin in
//! τ ∈ [2, 4.5)) against the digitised curves, and at S2 the fraction of the record (from
//! τ = 0 to the end of the percentile file) in which the simulated pressure lies inside the
//! experiments' 2.5-97.5 % band.
//!
//! Not here: air (which cushions the real impact), the gate, a sensor's finite face (a gauge
//! is the SPH interpolation at a point, over a ball of radius h).

use crate::flume::{self, G};
use crate::gauged_tank::{bin_means, Tank};
use crate::page::{sig, Context, Figure, Section, Series, Style};
use crate::wall_pressure::{arrival, peak, ARRIVAL_LEVEL, BIN, FIRST_IMPACT};
use floodsph::geometry::Vec3;
use floodsph::scene::Scene;
use std::path::Path;

/// The column height H, m, and ρ (the scenes' default rest density), kg/m³.
const H: f64 = 0.3;
const RHO: f64 = 1000.0;
/// The tank, m: length, width, height.
const TANK: (f64, f64, f64) = (1.61, 0.15, 0.6);
/// The column's length along x, m (its height is H, its width the tank's).
const COLUMN_LENGTH: f64 = 0.6;
/// The sensors: gauge name and height on the downstream wall, m.
const SENSORS: [(&str, f64); 4] = [("S1", 0.003), ("S2", 0.015), ("S3", 0.03), ("S4", 0.08)];
/// The reference file of each sensor (S2's: the percentiles of the repeated experiments).
const REFERENCE_FILES: [&str; 4] = [
    "lobovsky_2014_H300_sensor1_z3mm_pressure_pysph.csv",
    "lobovsky_2014_H300_sensor2_z15mm_pressure_percentiles.csv",
    "lobovsky_2014_H300_sensor3_z30mm_pressure_pysph.csv",
    "lobovsky_2014_H300_sensor4_z80mm_pressure_pysph.csv",
];
/// The wall models compared, as `collision.method` spells them.
const METHODS: [&str; 3] = ["volume-map", "distance", "intersection"];
/// The sensors whose peak is compared with a digitised curve (indices into [`SENSORS`]).
const PEAK_SENSORS: [usize; 3] = [0, 2, 3];
/// The brief's targets: impact time within 0.1 in τ, peaks within 30 %, S2 inside the band over
/// most (more than half) of the record.
const TARGET_TIME: f64 = 0.1;
const TARGET_PEAK: f64 = 0.3;
const TARGET_BAND: f64 = 0.5;
/// After the first impact and before the plunging wave returns (the S2 median rises again at
/// τ ≈ 5.7): the quasi-static pressure, a mean that the band fraction cannot separate from the
/// impact's noise.
const QUASI_STATIC: (f64, f64) = (3.5, 5.5);

/// The experiments: a curve per sensor (S2: the median), S2's band `(τ, 2.5 %, 97.5 %)`.
struct Reference {
    curves: Vec<Vec<(f64, f64)>>,
    band: Vec<(f64, f64, f64)>,
}

impl Reference {
    fn load(ctx: &Context) -> Result<Reference, String> {
        let mut curves = Vec::new();
        let mut band = Vec::new();
        for (k, file) in REFERENCE_FILES.iter().enumerate() {
            let path = ctx.data(&format!("reference/{file}"));
            if k == 1 {
                let rows = flume::reference_rows(&path, 4)?;
                band = rows.iter().map(|r| (r[0], r[1], r[3])).collect();
                curves.push(rows.iter().map(|r| (r[0], r[2])).collect());
            } else {
                let mut curve = flume::reference_curve(&path)?;
                // Digitised points: the impact's vertical stretch is not in time order.
                curve.sort_by(|a, b| a.0.total_cmp(&b.0));
                curves.push(curve);
            }
        }
        Ok(Reference { curves, band })
    }

    /// The last τ of the S2 record (the longest file): the end of the comparison.
    fn end(&self) -> f64 {
        self.band.last().map_or(0.0, |b| b.0)
    }
}

/// One run: a wall model at a resolution.
struct Run {
    method: usize,
    h_over_s: f64,
    particles: usize,
    steps: u64,
    /// Wall seconds of the run (the steps, gauges and frames).
    wall: f64,
    /// τ and reason of a blow-up (the gauges up to it are kept and compared).
    blow_up: Option<(f64, String)>,
    /// Per sensor, `(τ at the bin centre, binned p/(ρgH))`.
    binned: Vec<Vec<(f64, f64)>>,
    /// Per sensor, the largest per-step value in the first-impact window `(value, τ)`.
    raw_peak: Vec<(f64, f64)>,
    scene: Scene,
}

/// What is compared, of a run or of the experiments.
struct Score {
    /// S1: the first τ above [`ARRIVAL_LEVEL`].
    impact: f64,
    /// `(value, τ)` of the first-impact peak at each of [`PEAK_SENSORS`].
    peaks: Vec<(f64, f64)>,
    /// S2: the fraction of the reference's record inside its band, and of the part after the
    /// median's impact.
    band: f64,
    band_wet: f64,
    /// S2's mean over [`QUASI_STATIC`] (the experiments': the median's).
    quasi_static: f64,
}

/// The mean of a curve's values with τ in `[from, to)` (NaN for none): of a binned curve, the
/// time mean.
fn mean(curve: &[(f64, f64)], (from, to): (f64, f64)) -> f64 {
    let values: Vec<f64> = curve
        .iter()
        .filter(|c| c.0 >= from && c.0 < to)
        .map(|c| c.1)
        .collect();
    values.iter().sum::<f64>() / values.len() as f64
}

/// The binned value over the bin holding `tau`, `None` outside the record.
fn bin_at(binned: &[(f64, f64)], tau: f64) -> Option<f64> {
    let k = binned.partition_point(|b| b.0 + 0.5 * BIN <= tau);
    binned
        .get(k)
        .filter(|b| b.0 - 0.5 * BIN <= tau)
        .map(|b| b.1)
}

fn score(curves: &[Vec<(f64, f64)>], reference: &Reference) -> Score {
    let peaks = PEAK_SENSORS
        .iter()
        .map(|&k| peak(&curves[k], FIRST_IMPACT.0, FIRST_IMPACT.1))
        .collect();
    let wet_from = arrival(&reference.curves[1]);
    let (mut inside, mut inside_wet, mut wet) = (0usize, 0usize, 0usize);
    for &(tau, low, high) in &reference.band {
        // Outside the simulated record (a blow-up) counts as outside the band.
        let hit = bin_at(&curves[1], tau).is_some_and(|p| p >= low && p <= high);
        inside += hit as usize;
        if tau >= wet_from {
            wet += 1;
            inside_wet += hit as usize;
        }
    }
    Score {
        impact: arrival(&curves[0]),
        peaks,
        band: inside as f64 / reference.band.len().max(1) as f64,
        band_wet: inside_wet as f64 / wet.max(1) as f64,
        quasi_static: mean(&curves[1], QUASI_STATIC),
    }
}

/// The tank, the column and the gauges at spacing `s`, run for `duration` s.
fn tank(s: f64, duration: f64) -> Tank {
    let (l, w, h) = TANK;
    Tank {
        size: Vec3::new(l, w, h),
        column: Vec3::new(COLUMN_LENGTH, w, H),
        spacing: s,
        duration,
        // On the downstream wall's face itself, as the transducers are.
        gauges: SENSORS
            .iter()
            .map(|&(name, z)| (name.to_string(), Vec3::new(l, 0.5 * w, z)))
            .collect(),
        levels: Vec::new(),
    }
}

/// Runs `METHODS[method]` in `dir` (prepared by [`Tank::prepare`]) and bins its gauges.
fn run_method(dir: &Path, tank: &Tank, method: usize, h_over_s: f64) -> Result<Run, String> {
    let scale = (G / H).sqrt();
    let run = tank.run(dir, METHODS[method])?;
    let tau: Vec<f64> = run.time.iter().map(|t| t * scale).collect();
    let (mut binned, mut raw_peak) = (Vec::new(), Vec::new());
    for pressure in &run.pressure {
        let p: Vec<f64> = pressure.iter().map(|p| p / (RHO * G * H)).collect();
        let samples: Vec<(f64, f64)> = tau.iter().copied().zip(p.iter().copied()).collect();
        raw_peak.push(peak(&samples, FIRST_IMPACT.0, FIRST_IMPACT.1));
        binned.push(bin_means(&tau, &p, BIN));
    }
    let blow_up = run.blow_up.map(|(t, reason)| (t * scale, reason));
    eprintln!(
        "lobovsky: {} H/s = {h_over_s}: {} particles, {} steps, {:.1} s{}",
        METHODS[method],
        run.particles,
        run.steps,
        run.wall,
        blow_up
            .as_ref()
            .map_or(String::new(), |b| format!(", blew up at τ = {:.2}", b.0))
    );
    Ok(Run {
        method,
        h_over_s,
        particles: run.particles,
        steps: run.steps,
        wall: run.wall,
        blow_up,
        binned,
        raw_peak,
        scene: run.scene,
    })
}

pub fn run(ctx: &Context) -> Result<Section, String> {
    let reference = Reference::load(ctx)?;
    // H/s = 12 is s = 25 mm, 6 particles across the tank: the CI size.
    let resolutions: Vec<f64> = ctx.pick(vec![12.0], vec![16.0, 24.0, 32.0]);
    // One bin past the record's end.
    let duration = (reference.end() + BIN) / (G / H).sqrt();
    let mut runs = Vec::new();
    let mut grid_seconds = Vec::new();
    for &h_over_s in &resolutions {
        let scratch = ctx.scratch()?;
        let tank = tank(H / h_over_s, duration);
        grid_seconds.push(tank.prepare(
            scratch.path(),
            "Lobovsky et al. 2014 tank, 1610 x 150 x 600 mm",
        )?);
        for method in 0..METHODS.len() {
            runs.push(run_method(scratch.path(), &tank, method, h_over_s)?);
        }
    }
    report(ctx, &reference, &runs, &resolutions, &grid_seconds)
}

/// `value (ratio to the experiment)` of a peak, and whether it is within the target.
fn peak_cell(value: (f64, f64), measured: (f64, f64)) -> (String, bool) {
    let ratio = value.0 / measured.0;
    (
        format!("{:.2} at {:.2} (×{:.2})", value.0, value.1, ratio),
        (ratio - 1.0).abs() <= TARGET_PEAK,
    )
}

/// The targets a score meets, by name, and how many there are.
fn targets(score: &Score, experiment: &Score) -> (Vec<&'static str>, usize) {
    let mut met = Vec::new();
    if (score.impact - experiment.impact).abs() <= TARGET_TIME {
        met.push("S1 time");
    }
    for (k, name) in ["S1 peak", "S3 peak", "S4 peak"].iter().enumerate() {
        if peak_cell(score.peaks[k], experiment.peaks[k]).1 {
            met.push(*name);
        }
    }
    if score.band > TARGET_BAND {
        met.push("S2 band");
    }
    (met, 5)
}

fn report(
    ctx: &Context,
    reference: &Reference,
    runs: &[Run],
    resolutions: &[f64],
    grid_seconds: &[f64],
) -> Result<Section, String> {
    let experiment = score(&reference.curves, reference);
    let scores: Vec<Score> = runs.iter().map(|r| score(&r.binned, reference)).collect();

    let mut rows = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        for (b, &(tau, p1)) in run.binned[0].iter().enumerate() {
            let mut row = vec![i as f64, run.method as f64, run.h_over_s, tau, p1];
            // The four gauges are sampled together, so their bins are the same.
            row.extend((1..SENSORS.len()).map(|k| run.binned[k].get(b).map_or(f64::NAN, |x| x.1)));
            rows.push(row);
        }
    }
    let history_csv = ctx.csv(
        "lobovsky_pressure.csv",
        "floodsph 3-D dam break (Lobovsky et al. 2014, H = 0.3 m: tank 1.61 x 0.15 x 0.6 m, column 0.6 x 0.15 x 0.3 m).\n\
         Pressure gauges on the downstream wall (x = 1.61 m, y = 0.075 m) at z = 3, 15, 30, 80 mm (S1-S4), read from OUT/_gauges.parquet\n\
         (every step), averaged over bins of 0.02 in tau. run: index of the run; method: 0 volume-map, 1 distance, 2 intersection;\n\
         H_over_s: resolution; tau = t sqrt(g / H) at the bin centre [-]; S1..S4: p / (rho g H) [-].",
        &["run", "method", "H_over_s", "tau", "S1", "S2", "S3", "S4"],
        &rows,
    )?;
    let mut rows = Vec::new();
    for &k in &PEAK_SENSORS {
        for &(tau, p) in &reference.curves[k] {
            rows.push(vec![(k + 1) as f64, tau, p]);
        }
    }
    let reference_csv = ctx.csv(
        "lobovsky_reference.csv",
        "Lobovsky et al. 2014, H = 300 mm: the digitised curves of S1, S3, S4 (sensor 1, 3, 4), sorted by time, copied from\n\
         tests/data/reference/lobovsky_2014_H300_sensor{1,3,4}_*.csv (sources in their headers). tau = t sqrt(g / H) [-], p / (rho g H) [-].",
        &["sensor", "tau", "p_over_rho_g_H"],
        &rows,
    )?;
    // Every 10th row: the plot needs no 25 000 points (the comparison uses them all).
    let rows: Vec<Vec<f64>> = reference
        .band
        .iter()
        .zip(&reference.curves[1])
        .step_by(10)
        .map(|(&(t, low, high), &(_, median))| vec![t, low, median, high])
        .collect();
    let band_csv = ctx.csv(
        "lobovsky_reference_s2.csv",
        "Lobovsky et al. 2014, H = 300 mm, S2 (z = 15 mm): 2.5 % percentile, median and 97.5 % percentile over about 100 repeated\n\
         experiments (every 10th row of tests/data/reference/lobovsky_2014_H300_sensor2_z15mm_pressure_percentiles.csv).\n\
         tau = t sqrt(g / H) [-], p / (rho g H) [-].",
        &["tau", "p2_5", "median", "p97_5"],
        &rows,
    )?;

    let mut table = Vec::new();
    let mut score_rows = Vec::new();
    let peak_of = |s: &Score, k: usize| s.peaks[k];
    let mut reference_row = vec![
        "experiment".to_string(),
        String::new(),
        String::new(),
        String::new(),
        format!("{:.2}", experiment.impact),
    ];
    reference_row.extend((0..PEAK_SENSORS.len()).map(|k| {
        let p = peak_of(&experiment, k);
        format!("{:.2} at {:.2}", p.0, p.1)
    }));
    reference_row.extend([
        "(band 2.5–97.5 %)".to_string(),
        format!("{:.2}", experiment.quasi_static),
        String::new(),
    ]);
    table.push(reference_row);
    for (run, sc) in runs.iter().zip(&scores) {
        let (met, of) = targets(sc, &experiment);
        let mut cells = vec![
            METHODS[run.method].to_string(),
            format!("{}", run.h_over_s),
            format!("{}", run.particles),
            format!("{:.0}", run.wall),
            if sc.impact.is_nan() {
                "never above".into()
            } else {
                format!("{:.2} ({:+.2})", sc.impact, sc.impact - experiment.impact)
            },
        ];
        for k in 0..PEAK_SENSORS.len() {
            cells.push(peak_cell(sc.peaks[k], experiment.peaks[k]).0);
        }
        cells.push(format!(
            "{:.0} % ({:.0} % after impact)",
            100.0 * sc.band,
            100.0 * sc.band_wet
        ));
        cells.push(format!("{:.2}", sc.quasi_static));
        let mut verdict = format!("{} of {of}", met.len());
        if !met.is_empty() {
            verdict.push_str(&format!(": {}", met.join(", ")));
        }
        if let Some((tau, reason)) = &run.blow_up {
            verdict.push_str(&format!("; blew up at τ = {tau:.2} ({reason})"));
        }
        cells.push(verdict);
        table.push(cells);
        let mut row = vec![
            run.method as f64,
            run.h_over_s,
            run.particles as f64,
            run.steps as f64,
            run.wall,
            run.blow_up.as_ref().map_or(f64::NAN, |b| b.0),
            sc.impact,
        ];
        for (k, &sensor) in PEAK_SENSORS.iter().enumerate() {
            row.extend([sc.peaks[k].0, sc.peaks[k].1, run.raw_peak[sensor].0]);
        }
        row.extend([sc.band, sc.band_wet, sc.quasi_static]);
        score_rows.push(row);
    }
    ctx.csv(
        "lobovsky_scores.csv",
        &format!(
            "floodsph against Lobovsky et al. 2014 (H = 300 mm), per wall model (method: 0 volume-map, 1 distance, 2 intersection) and resolution.\n\
             impact_tau: S1's first 0.02-bin above 0.1 rho g H (experiment: {:.3}); S*_peak, S*_peak_tau: the largest bin in tau in [2, 4.5);\n\
             S*_raw_peak: the largest per-step gauge value there; S2_in_band: fraction of the S2 record (tau 0 to {:.3}) inside the experiments'\n\
             2.5-97.5 % band, S2_in_band_wet: the same from the median's impact on; S2_mean_quasi_static: S2's mean over tau in [3.5, 5.5)\n\
             (experiment, the median's: {:.3}); wall_s: wall time of the run [s]; blow_up_tau: NaN if none.",
            experiment.impact,
            reference.end(),
            experiment.quasi_static,
        ),
        &[
            "method",
            "H_over_s",
            "particles",
            "steps",
            "wall_s",
            "blow_up_tau",
            "impact_tau",
            "S1_peak",
            "S1_peak_tau",
            "S1_raw_peak",
            "S3_peak",
            "S3_peak_tau",
            "S3_raw_peak",
            "S4_peak",
            "S4_peak_tau",
            "S4_raw_peak",
            "S2_in_band",
            "S2_in_band_wet",
            "S2_mean_quasi_static",
        ],
        &score_rows,
    )?;

    let mut section = Section::new(
        "3-D dam break: impact pressure on the downstream wall (Lobovsky et al. 2014)",
    );
    section.text(setup_text(runs, resolutions, grid_seconds)?);
    section.table(
        &[
            "walls",
            "H/s",
            "particles",
            "wall s",
            "S1 impact τ (Δ)",
            "S1 peak (× exp.)",
            "S3 peak (× exp.)",
            "S4 peak (× exp.)",
            "S2 inside the band",
            "S2 mean, τ 3.5–5.5",
            "targets met",
        ],
        table,
    );
    section.text(verdict_text(runs, &scores, &experiment));

    let finest = resolutions.last().copied().unwrap_or(f64::NAN);
    for (k, (name, z)) in SENSORS.iter().enumerate() {
        let mut fig = Figure::new(
            &format!("lobovsky_{}.png", name.to_lowercase()),
            &format!("Lobovsky 2014 H = 300 mm: pressure at {name} (z = {} mm)", 1e3 * z),
            "τ = t √(g/H)",
            "p / (ρ g H)",
        )
        .caption(&format!(
            "The gauge at {name} on the downstream wall, binned over Δτ = {BIN}: each wall model at \
             H/s = {finest} (lines), the volume-map walls at the coarser resolutions (dashed), \
             against the experiment ({}).",
            if k == 1 {
                "median and 2.5–97.5 % band of about 100 repeats"
            } else {
                "digitised curve, points"
            }
        ));
        for (i, run) in runs.iter().enumerate() {
            let at_finest = run.h_over_s == finest;
            if !(at_finest || run.method == 0) {
                continue;
            }
            let style = if at_finest {
                Style::Line
            } else {
                Style::Dashed
            };
            let label = format!("{} H/s = {}", METHODS[run.method], run.h_over_s);
            fig = fig.series(
                Series::new(&history_csv, "tau", name, &label, style)
                    .filter("run", i as f64)
                    .color(run.method),
            );
        }
        if k == 1 {
            for (column, label, style) in [
                ("median", "experiments' median", Style::Line),
                ("p2_5", "2.5 %", Style::Dashed),
                ("p97_5", "97.5 %", Style::Dashed),
            ] {
                fig = fig.series(Series::new(&band_csv, "tau", column, label, style).color(7));
            }
        } else {
            fig = fig.series(
                Series::new(
                    &reference_csv,
                    "tau",
                    "p_over_rho_g_H",
                    "Lobovsky et al. 2014",
                    Style::Points,
                )
                .filter("sensor", (k + 1) as f64)
                .color(3),
            );
        }
        section.figure(fig);
    }
    if let Some((run, sc)) = runs.iter().zip(&scores).rfind(|(r, _)| r.method == 0) {
        section.headline(
            format!(
                "Lobovsky 2014 wall pressure, volume-map walls, H/s = {}",
                run.h_over_s
            ),
            format!(
                "S1 impact τ = {:.2} (measured {:.2}), S1 peak {:.2} ρgH (measured {:.2}), S2 inside \
                 the experiments' band {:.0} % of the record; {:.0} s wall",
                sc.impact,
                experiment.impact,
                sc.peaks[0].0,
                experiment.peaks[0].0,
                100.0 * sc.band,
                run.wall
            ),
        );
    }
    Ok(section)
}

fn setup_text(runs: &[Run], resolutions: &[f64], grid_seconds: &[f64]) -> Result<String, String> {
    let first = runs.first().ok_or("no run")?;
    let physics = &first.scene.physics;
    let others = runs
        .iter()
        .find(|r| r.method != 0)
        .map_or(&first.scene.physics, |r| &r.scene.physics);
    let c = physics.equation_of_state.speed_of_sound();
    let particles: Vec<String> = runs
        .iter()
        .filter(|r| r.method == 0)
        .map(|r| format!("{}", r.particles))
        .collect();
    Ok(format!(
        "**Setup.** Lobovsky et al. 2014, H = 300 mm: a closed tank 1610 × 150 × 600 mm (the \
         scene's model, a box, `fluid_side = \"inside\"`), a water column 600 mm long and 300 mm \
         high over the full width against the upstream wall, dry bed, released at t = 0 (no \
         gate). Pressure gauges (`[[gauge]] kind = \"pressure\"`) at the sensors' points on the \
         downstream wall's face, x = 1610 mm, y = 75 mm, z = 3, 15, 30, 80 mm (S1–S4), sampled \
         every step into `OUT/_gauges.parquet` by `floodsph::simulation::run`. Resolutions \
         H/s = {} ({} particles); the scene sets only the geometry, the spacing, the wall model, \
         the gauges and the duration; every other value is the default a user gets: h = 2 s, \
         Tait with c = 10 √(2 g H) = {c:.1} m/s, α = {}, adaptive time step; with the \
         volume-map walls the density is `{}` with δ = {} and the gradient correction \
         `{}`, with the distance and intersection methods `{}` (δ = {}) and `{}` \
         (docs/scene.md). One grid per resolution (cell h/2, band h, the volume map for h and \
         the fluid inside; {} s to build), read by the three methods. \
         **How a gauge on a wall reads** (`src/gauges/mod.rs`): it is the Shepard-normalised \
         poly6 interpolation of the fluid particles' pressure within h of the point; at a point \
         on a wall only the fluid side of the ball holds particles (a fluid fraction of about \
         0.5 when submerged), so it reads the mean pressure of the water next to the wall, \
         weighted towards the nearest particles, and 0 Pa where the fraction is below 0.1 \
         (dry). The ball has the radius h = {} mm at H/s = {}, so S1–S3 (3–30 mm) read much the \
         same water near the floor. The signal is averaged over bins of Δτ = {BIN} (as in the \
         Buchner case). Compared: the first impact's time at S1 (the first bin above \
         {ARRIVAL_LEVEL} ρgH, the same rule for the digitised curve), the first-impact peak \
         (largest bin in τ ∈ [{}, {})) at S1, S3, S4 against the digitised curves, and at S2 \
         the fraction of the whole record (τ = 0 to the file's end, 25 000 points) inside the \
         experiments' 2.5–97.5 % band (before the impact the band straddles 0, so a dry sensor \
         counts as inside; the fraction after the median's impact is given beside it). Targets: \
         impact time within {TARGET_TIME}, peaks within {:.0} %, S2 inside the band over most of \
         the record. Beside them, S2's mean over τ ∈ [{}, {}) (after the impact, before the \
         plunging wave returns) against the median's: the quasi-static pressure. Nothing is \
         tuned to the reference.",
        flume::list(resolutions),
        particles.join(", "),
        physics.artificial_viscosity,
        scene_key(&physics.density),
        physics.density_diffusion,
        scene_key(&physics.gradient_correction),
        scene_key(&others.density),
        others.density_diffusion,
        scene_key(&others.gradient_correction),
        grid_seconds
            .iter()
            .map(|s| format!("{s:.1}"))
            .collect::<Vec<_>>()
            .join(", "),
        sig(1e3 * physics.support_radius, 3),
        first.h_over_s,
        FIRST_IMPACT.0,
        FIRST_IMPACT.1,
        100.0 * TARGET_PEAK,
        QUASI_STATIC.0,
        QUASI_STATIC.1,
    ))
}

/// Which targets each wall model meets at the finest resolution, with the numbers.
fn verdict_text(runs: &[Run], scores: &[Score], experiment: &Score) -> String {
    let finest = runs.iter().map(|r| r.h_over_s).fold(f64::MIN, f64::max);
    let mut text = format!("**Targets at H/s = {finest}.**");
    let mut dry_walls = false;
    for (run, sc) in runs
        .iter()
        .zip(scores)
        .filter(|(r, _)| r.h_over_s == finest)
    {
        let (met, of) = targets(sc, experiment);
        let missed: Vec<&str> = ["S1 time", "S1 peak", "S3 peak", "S4 peak", "S2 band"]
            .into_iter()
            .filter(|t| !met.contains(t))
            .collect();
        let ratios: Vec<String> = PEAK_SENSORS
            .iter()
            .enumerate()
            .map(|(k, &s)| {
                format!(
                    "{} {:.2} ρgH = {:.0} % of the measured {:.2}",
                    SENSORS[s].0,
                    sc.peaks[k].0,
                    100.0 * sc.peaks[k].0 / experiment.peaks[k].0,
                    experiment.peaks[k].0
                )
            })
            .collect();
        text.push_str(&format!(
            " {}: {} of {of} met{}{}. S1 impact {}; peaks {}; \
             S2 inside the band {:.0} % of the record ({:.0} % after the impact), its mean over \
             τ ∈ [{}, {}) {:.2} ρgH against the median's {:.2}.",
            METHODS[run.method],
            met.len(),
            if met.is_empty() {
                String::new()
            } else {
                format!(" ({})", met.join(", "))
            },
            if missed.is_empty() {
                String::new()
            } else {
                format!(", not met: {}", missed.join(", "))
            },
            if sc.impact.is_nan() {
                format!("never ({ARRIVAL_LEVEL} ρgH not reached)")
            } else {
                format!(
                    "at τ = {:.2} against {:.2} (Δ = {:+.2})",
                    sc.impact,
                    experiment.impact,
                    sc.impact - experiment.impact
                )
            },
            ratios.join(", "),
            100.0 * sc.band,
            100.0 * sc.band_wet,
            QUASI_STATIC.0,
            QUASI_STATIC.1,
            sc.quasi_static,
            experiment.quasi_static,
        ));
        let wet = first_wet(&run.binned[0]);
        if wet.is_nan() || wet > experiment.impact + TARGET_TIME {
            text.push_str(&format!(
                " Its S1 gauge reads 0 until τ = {wet:.2}{}.",
                if wet.is_nan() { " (never wet)" } else { "" }
            ));
            dry_walls = true;
        }
    }
    if dry_walls {
        text.push_str(
            " A gauge that reads 0 while the surge runs along the floor into the wall sees either \
             too little water (a fluid fraction below 0.1: dry) or water without pressure. The \
             second is what the paper's methods give next to a wall: the walls are not part of \
             the SPH sums, so a particle within h of a wall misses the kernel's part behind it, \
             its summation density is below ρ0 and the Tait pressure, clamped at 0, stays 0 \
             until the water is compressed by more than that deficit (the SPH pressure at the \
             wall point in the Buchner case above shows the same; the distance method's \
             push-out band also holds the particles off the wall). The gauges do not record \
             their fluid fraction, so the two are not told apart here.",
        );
    }
    text
}

/// The first τ at which a binned curve is above 0, NaN if never.
fn first_wet(curve: &[(f64, f64)]) -> f64 {
    curve.iter().find(|c| c.1 > 0.0).map_or(f64::NAN, |c| c.0)
}

/// A scene enum as the scene file spells it (its serde name, e.g. `continuity`).
fn scene_key(value: &impl serde::Serialize) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}
