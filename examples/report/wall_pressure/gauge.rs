//! The Buchner case with the walls that carry pressure (issue 10): the same flume (column 2H ×
//! H, tank 5.366H × 3H, one slab 8 particles thick), its walls the volume-map model of Bender et
//! al. 2019 (`collision.method = "volume-map"`; with it the scene defaults to the continuity
//! density with δ-SPH and the lattice gradient correction), run by `simulation::run`
//! ([`gauged_tank`](crate::gauged_tank)), the sensor read by a pressure gauge at the wall point
//! itself (x = 5.366H, mid-slab, z = 0.2H), as the transducer sits, instead of the distance
//! method's force per area. The signal is binned and scored as the parent case's.
//!
//! Not here: the distance method through gauges (the parent case reads it two other ways).

use super::{metrics, Metrics, BIN, FIRST_IMPACT, H, METRIC_HEADER, SENSOR_HEIGHT, TAU_END};
use crate::flume::{self, G, SLAB_PARTICLES};
use crate::gauged_tank::{bin_means, Tank};
use crate::page::{keyed_rows, sig, Context, Figure, Section, Series, Style};
use floodsph::geometry::Vec3;

/// The brief's target for the first peak: within 20 % of the measured one.
const TARGET: f64 = 0.2;
/// A peak more than this far in τ from the measured one is not the same event (the measured
/// impact rises from the arrival at τ ≈ 2.5 to its peak in about 0.25).
const SAME_IMPACT: f64 = 0.5;

struct GaugeRun {
    h_over_s: f64,
    particles: usize,
    wall: f64,
    /// τ of a blow-up (the signal up to it is kept).
    blow_up: Option<(f64, String)>,
    /// `(τ at the bin centre, binned p/(ρgH))`.
    signal: Vec<(f64, f64)>,
    /// The largest per-step value in the first-impact window `(value, τ)`.
    raw_peak: (f64, f64),
    metrics: Metrics,
}

fn run_resolution(
    ctx: &Context,
    h_over_s: f64,
    references: &[(&str, Vec<(f64, f64)>)],
) -> Result<GaugeRun, String> {
    let s = H / h_over_s;
    let scale = (G / H).sqrt();
    let width = SLAB_PARTICLES * s;
    let length = 5.366 * H;
    let tank = Tank {
        size: Vec3::new(length, width, 3.0 * H),
        column: Vec3::new(2.0 * H, width, H),
        spacing: s,
        duration: TAU_END / scale,
        gauges: vec![(
            "sensor".into(),
            Vec3::new(length, 0.5 * width, SENSOR_HEIGHT * H),
        )],
        levels: Vec::new(),
    };
    let scratch = ctx.scratch()?;
    tank.prepare(scratch.path(), "closed box tank of the Buchner 2002 flume")?;
    let run = tank.run(scratch.path(), "volume-map")?;
    let tau: Vec<f64> = run.time.iter().map(|t| t * scale).collect();
    let p: Vec<f64> = run.pressure[0]
        .iter()
        .map(|p| p / (1000.0 * G * H))
        .collect();
    let samples: Vec<(f64, f64)> = tau.iter().copied().zip(p.iter().copied()).collect();
    let signal = bin_means(&tau, &p, BIN);
    eprintln!(
        "wall_pressure: volume-map H/s = {h_over_s}: {} particles, {} steps, {:.1} s",
        run.particles, run.steps, run.wall
    );
    Ok(GaugeRun {
        h_over_s,
        particles: run.particles,
        wall: run.wall,
        blow_up: run.blow_up.map(|(t, reason)| (t * scale, reason)),
        raw_peak: super::peak(&samples, FIRST_IMPACT.0, FIRST_IMPACT.1),
        metrics: metrics(&signal, references),
        signal,
    })
}

/// How far the peak's time is from the measured one's, and, beyond [`SAME_IMPACT`], that the
/// value is not the impact's.
fn timing(run: &GaugeRun, measured_first: &[(f64, f64)]) -> String {
    let Some(measured) = measured_first.first() else {
        return String::new();
    };
    let shift = run.metrics.first.1 - measured.1;
    let mut text = format!("Its time is {shift:+.2} from the measured peak's.");
    if shift.abs() > SAME_IMPACT {
        text.push_str(&format!(
            " That is more than {SAME_IMPACT} in τ: the largest bin of the window [{}, {}) is \
             not the impact's own peak (the water piling up later, or noise), so the value's \
             agreement does not say that the impact is right; the impact's bins are in the \
             figure and wall_pressure_gauge.csv.",
            FIRST_IMPACT.0, FIRST_IMPACT.1
        ));
    }
    text
}

/// Runs the volume-map walls at `resolutions` and adds their table, figure and verdict to
/// `section`; `measured_first`: the first peak `(value, τ)` of each digitisation.
pub fn run(
    ctx: &Context,
    resolutions: &[f64],
    references: &[(&str, Vec<(f64, f64)>)],
    reference_csv: &str,
    measured_first: &[(f64, f64)],
    section: &mut Section,
) -> Result<(), String> {
    let runs: Vec<GaugeRun> = resolutions
        .iter()
        .map(|&r| run_resolution(ctx, r, references))
        .collect::<Result<_, _>>()?;
    let rows = keyed_rows(runs.iter().map(|r| (r.h_over_s, &r.signal[..])));
    let csv = ctx.csv(
        "wall_pressure_gauge.csv",
        "floodsph dam break against the downstream wall (Buchner 2002 flume, as wall_pressure_sensor.csv) with the volume-map walls:\n\
         the pressure gauge at the wall point (x = 5.366H, mid-slab, z = 0.2H), OUT/_gauges.parquet sampled every step, averaged over\n\
         bins of 0.02 in tau. H_over_s: resolution; tau = t sqrt(g / H) at the bin centre [-]; p_over_rho_g_H [-].",
        &["H_over_s", "tau", "p_over_rho_g_H"],
        &rows,
    )?;
    let mut table = Vec::new();
    for r in &runs {
        let m = &r.metrics;
        let mut cells = vec![format!("{}", r.h_over_s), format!("{}", r.particles)];
        cells.extend(m.cells(r.raw_peak));
        cells.extend(measured_first.iter().map(|f| {
            let ratio = m.first.0 / f.0;
            let met = if (ratio - 1.0).abs() <= TARGET {
                "met"
            } else {
                "not met"
            };
            format!("×{ratio:.2} ({met})")
        }));
        cells.extend(m.rms_cells());
        cells.push(format!("{:.1}", r.wall));
        if let Some((tau, reason)) = &r.blow_up {
            cells[0].push_str(&format!(" (blew up at τ = {tau:.2}: {reason})"));
        }
        table.push(cells);
    }
    let mut header = vec!["H/s", "particles"];
    header.extend(METRIC_HEADER);
    let labels: Vec<String> = references
        .iter()
        .map(|(l, _)| format!("first peak / {l}"))
        .chain(references.iter().map(|(l, _)| format!("RMS vs {l}")))
        .collect();
    header.extend(labels.iter().map(String::as_str));
    header.push("wall s");
    let finest = runs.last().ok_or("no resolution ran")?;
    section.text(format!(
        "**With the walls that carry pressure.** The same flume at H/s = {}, its walls the \
         volume-map model (`collision.method = \"volume-map\"`, Bender et al. 2019; the scene \
         defaults that come with it: continuity density with δ-SPH, the lattice gradient \
         correction, no-slip walls), run by `simulation::run`, and the sensor read by a \
         pressure gauge (`[[gauge]] kind = \"pressure\"`) at the wall point itself, x = 5.366H, \
         mid-slab, z = 0.2H: the Shepard interpolation of the water's pressure within h of the \
         point (about half a ball of water on a wall), sampled every step and binned over \
         Δτ = {BIN} as above. Target: the first peak within {:.0} % of the measured one.",
        flume::list(resolutions),
        100.0 * TARGET,
    ));
    section.table(&header, table);
    let ratios: Vec<String> = references
        .iter()
        .zip(measured_first)
        .map(|((label, _), f)| {
            format!(
                "{:.0} % of {label}'s {:.2} at τ = {:.2}",
                100.0 * finest.metrics.first.0 / f.0,
                f.0,
                f.1
            )
        })
        .collect();
    let met = measured_first
        .iter()
        .filter(|f| (finest.metrics.first.0 / f.0 - 1.0).abs() <= TARGET)
        .count();
    section.text(format!(
        "At H/s = {}, the gauge's first peak is {:.2} ρgH at τ = {:.2}: {}; the target \
         ({:.0} %) is met against {met} of the {} digitisations. {} Its RMS difference to the \
         measurement is {} ρgH (against the PySPH digitisation).",
        finest.h_over_s,
        finest.metrics.first.0,
        finest.metrics.first.1,
        ratios.join(", "),
        100.0 * TARGET,
        measured_first.len(),
        timing(finest, measured_first),
        sig(finest.metrics.rms[0].0, 2),
    ));
    let mut fig = Figure::new(
        "wall_pressure_gauge.png",
        "Wall pressure at 0.2H with the volume-map walls (gauge at the wall)",
        "τ = t √(g/H)",
        "p / (ρ g H)",
    )
    .caption(&format!(
        "The pressure gauge at the sensor point on the wall, volume-map walls (lines, binned over \
         Δτ = {BIN}, one per resolution H/s), and Buchner's measurement (points, two \
         digitisations)."
    ));
    for (k, r) in runs.iter().enumerate() {
        fig = fig.series(
            Series::new(
                &csv,
                "tau",
                "p_over_rho_g_H",
                &format!("floodsph gauge, volume-map walls, H/s = {}", r.h_over_s),
                Style::Line,
            )
            .filter("H_over_s", r.h_over_s)
            .color(k),
        );
    }
    for (k, (label, _)) in references.iter().enumerate() {
        fig = fig.series(
            Series::new(reference_csv, "tau", "p_over_rho_g_H", label, Style::Points)
                .filter("source", k as f64)
                .color(runs.len() + k),
        );
    }
    section.figure(fig);
    section.headline(
        format!(
            "Wall pressure at 0.2H vs Buchner 2002, volume-map walls (gauge at the wall), H/s = {}",
            finest.h_over_s
        ),
        format!(
            "first peak {:.2} ρgH at τ = {:.2} ({}); {:.1} s wall",
            finest.metrics.first.0,
            finest.metrics.first.1,
            ratios.join(", "),
            finest.wall
        ),
    );
    Ok(())
}
