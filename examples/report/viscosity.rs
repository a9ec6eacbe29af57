//! `viscosity`: start-up plane Poiseuille and Couette flow against the series solutions
//! (Morris, Fox & Zhu 1997), a test of the viscosity term alone (METHOD.md Eq 15, the Müller
//! 2003 Laplacian kernel `∇²W = 45/(π h⁶)(h − r)`, plus Monaghan's artificial viscosity).
//!
//! What it measures: the velocity profile `u(y, t)` between two plates (gap `L`, `ν`, body force
//! `F` or a moving upper plate `V0`: `tests/data/reference/poiseuille_startup_morris1997.csv`,
//! `couette_startup_morris1997.csv`) at the reference times and near steady state, at several
//! resolutions, as the L2 and max error of `u/u_max` against the series, which is computed here
//! (the Fourier series of the start-up flow) and checked against the reference CSV first.
//!
//! How it runs the real solver on a flow floodsph has no scene for:
//! - the flow is one-dimensional, so a small box of fluid (`PERIOD × PERIOD` lattice columns in
//!   x and z) is made periodic by *ghost particles*: copies of fluid particles, two support radii
//!   deep on every side, whose position, velocity and acceleration are reset from their image
//!   (by `Particles::id`: the neighbour sort reorders particles) before every force pass. The
//!   fluid particles then see exactly the neighbourhood of an infinite channel;
//! - the plates are layers of wall particles two support radii thick. `Walls::Mirror` (the
//!   default here): wall velocities antisymmetric about the plate, `v = 2 V_plate − v_image`
//!   (Morris et al.'s extrapolated wall velocity, which for `h = 2 s` on a lattice reduces to the
//!   mirror), so the no-slip plane is the plate; `Walls::Plate`: wall particles move with the
//!   plate (the simplest no-slip walls), for comparison;
//! - gravity is the body force `F` along x; `floodsph::solver` integrates everything, the
//!   prescribed values are imposed between steps through `Solver::restore_accelerations`.
//!
//! What it found: with `h = 2 s` Eq 15 on the lattice is exactly a three-point difference with
//! viscosity `M ν`, `M` = 0.9786 the lattice's second moment of the Laplacian kernel, so the
//! steady Poiseuille profile is 2.2 % too fast at every resolution; the case computes `M` and
//! the closed-form discrete steady profile and shows that the measured one matches it.
//!
//! What it does not do: test floodsph's own walls (the colliders are free-slip push-out walls,
//! METHOD.md section 3; no-slip needs the wall particles of this harness), free surfaces, or
//! flows where the pressure matters (here it stays at zero to rounding).

mod channel;
mod flow;

use crate::page::{sig, Context, Figure, Section, Series, Style};
use channel::{simulate, RunResult, RunSpec, PERIOD};
use floodsph::solver::DEFAULT_ARTIFICIAL_VISCOSITY;
use flow::*;

/// Least-squares slope of `ln e` against `ln s`.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (s, e)| (a + s.ln(), b + e.ln()));
    let (mx, my) = (sx / n, sy / n);
    let (mut num, mut den) = (0.0, 0.0);
    for (s, e) in points {
        num += (s.ln() - mx) * (e.ln() - my);
        den += (s.ln() - mx).powi(2);
    }
    num / den
}

/// The runs of the report: `(flow, walls, α, label)`; the index is the `case` column of the CSVs.
/// Case 3 is case 0 without the artificial viscosity: Eq 15 alone.
const CASES: [(Flow, Walls, f64, &str); 4] = [
    (
        Flow::Poiseuille,
        Walls::Mirror,
        DEFAULT_ARTIFICIAL_VISCOSITY,
        "Poiseuille, mirrored walls",
    ),
    (
        Flow::Couette,
        Walls::Mirror,
        DEFAULT_ARTIFICIAL_VISCOSITY,
        "Couette, mirrored walls",
    ),
    (
        Flow::Poiseuille,
        Walls::Plate,
        DEFAULT_ARTIFICIAL_VISCOSITY,
        "Poiseuille, walls at rest",
    ),
    (
        Flow::Poiseuille,
        Walls::Mirror,
        0.0,
        "Poiseuille, mirrored walls, α = 0",
    ),
];

pub fn run(ctx: &Context) -> Result<Section, String> {
    let mut section = Section::new("Viscosity: start-up Poiseuille and Couette flow");
    let flows = [Flow::Poiseuille, Flow::Couette];
    let mut references = Vec::new();
    let mut series_rows = Vec::new();
    for flow in flows {
        let reference = read_reference(ctx, flow)?;
        let worst = series_against_reference(flow, &reference);
        // The CSV has 6 significant digits: half a unit of the 6th digit of values ≤ 1.25e-5 m/s
        // is ≤ 6.25e-11 m/s; 1e-10 m/s (8e-6 of u_max) allows that and nothing more.
        if worst > 1e-10 {
            return Err(format!(
                "{}: the series computed here differs from {} by {worst:e} m/s (> 1e-10)",
                flow.name(),
                flow.reference_file()
            ));
        }
        references.push((flow, reference, worst));
    }
    // Sample times: the reference times, and t = 1 s for the steady column.
    let times: Vec<f64> = references[0]
        .1
        .times
        .iter()
        .map(|&t| if t.is_finite() { t } else { STEADY_TIME })
        .collect();
    for (f, flow) in flows.iter().enumerate() {
        for (ti, &t) in times.iter().enumerate() {
            for q in 0..=100 {
                let y = GAP * q as f64 / 100.0;
                series_rows.push(vec![
                    (f * 10 + ti) as f64,
                    f as f64,
                    t,
                    y / GAP,
                    flow.series(y, t) / U_MAX,
                ]);
            }
        }
    }
    let series_csv = ctx.csv(
        "viscosity_series.csv",
        "Start-up series solutions (Morris, Fox & Zhu 1997; formulas in \
         tests/data/reference/poiseuille_startup_morris1997.csv and couette_startup_morris1997.csv), \
         computed by examples/report/viscosity.rs.\n\
         key = 10 flow + time index; flow 0 = Poiseuille (F = 1e-4 m/s²), 1 = Couette (V0 = 1.25e-5 m/s);\n\
         L = 1e-3 m, nu = 1e-6 m²/s; t_s in s (the last time, 1 s, is steady to 5e-5 of u_max);\n\
         y_over_L = y/L; u_over_umax = u / 1.25e-5 m/s.",
        &["key", "flow", "t_s", "y_over_L", "u_over_umax"],
        &series_rows,
    )?;

    let resolutions: Vec<usize> = ctx.pick(vec![8, 16], vec![10, 20, 40]);
    let mut results = Vec::new();
    for (case, &(flow, walls, artificial_viscosity, label)) in CASES.iter().enumerate() {
        for &layers in &resolutions {
            eprintln!("viscosity: {label}, {layers} layers ...");
            let spec = RunSpec {
                flow,
                walls,
                layers,
                artificial_viscosity,
            };
            results.push((case, simulate(spec, &times)?));
        }
    }
    write_section(
        ctx,
        &mut section,
        &times,
        &references,
        &results,
        &series_csv,
    )?;
    Ok(section)
}

fn percent(x: f64) -> String {
    format!("{} %", sig(100.0 * x, 3))
}

/// CSVs, tables, figures and text of the section.
fn write_section(
    ctx: &Context,
    section: &mut Section,
    times: &[f64],
    references: &[(Flow, Reference, f64)],
    results: &[(usize, RunResult)],
    series_csv: &str,
) -> Result<(), String> {
    let last_reference = times.len() - 2;
    let steady = times.len() - 1;
    let finest = results
        .iter()
        .map(|(_, r)| r.spec.layers)
        .max()
        .unwrap_or(0);
    let mut profile_rows = Vec::new();
    let mut error_rows = Vec::new();
    let mut convergence_rows = Vec::new();
    // errors[case] = (s/L, [(l2, max) per time], result)
    let mut error_table = Vec::new();
    let mut prediction_table = Vec::new();
    // (case, max |u − discrete steady prediction| / u_max) per run.
    let mut mismatches: Vec<(usize, f64)> = Vec::new();
    for (case, r) in results {
        let (flow, walls, _, label) = CASES[*case];
        let mut per_time = Vec::new();
        for (ti, profile) in r.profiles.iter().enumerate() {
            let key = (*case * 10000 + r.spec.layers * 10 + ti) as f64;
            for (&y, &u) in profile.y.iter().zip(&profile.u) {
                let exact = flow.series(y, profile.t);
                profile_rows.push(vec![
                    key,
                    *case as f64,
                    r.spec.layers as f64,
                    profile.t,
                    y / GAP,
                    u / U_MAX,
                    exact / U_MAX,
                    (u - exact) / U_MAX,
                ]);
            }
            let (l2, max) = profile_error(flow, profile);
            error_rows.push(vec![
                *case as f64,
                r.spec.layers as f64,
                r.spacing / GAP,
                profile.t,
                l2,
                max,
            ]);
            per_time.push((l2, max));
        }
        let moment = lattice_moment(r.spacing, 2.0 * r.spacing);
        let predicted = r.profiles[steady]
            .y
            .iter()
            .map(|&y| {
                (discrete_steady(flow, walls, y, r.spacing, moment) - flow.series(y, f64::INFINITY))
                    .abs()
                    / U_MAX
            })
            .fold(0.0, f64::max);
        let measured_against_prediction = r.profiles[steady]
            .y
            .iter()
            .zip(&r.profiles[steady].u)
            .map(|(&y, &u)| (u - discrete_steady(flow, walls, y, r.spacing, moment)).abs() / U_MAX)
            .fold(0.0, f64::max);
        convergence_rows.push(vec![
            *case as f64,
            r.spec.layers as f64,
            r.spacing / GAP,
            per_time[last_reference].1,
            per_time[last_reference].0,
            per_time[steady].1,
            per_time[steady].0,
            predicted,
            r.wall_seconds,
        ]);
        // Guards, so that a regression fails the report instead of changing a table: Eq 15
        // alone must reach the closed-form steady profile of the lattice (measured within
        // 0.04 % of u_max at 8–40 layers; 0.2 % leaves room for the shear distortion of the
        // lattice and still catches a viscosity off by a tenth of the 2 % lattice error), and
        // the ghosts must keep every layer uniform (measured spread 6e-9 of u_max: the force
        // pass's f32 pair terms; broken ghosts would show percents).
        if walls == Walls::Mirror && CASES[*case].2 == 0.0 && measured_against_prediction > 2e-3 {
            return Err(format!(
                "{label}, {} layers: the steady profile is {} of u_max off the lattice \
                 prediction (expected within 0.2 %)",
                r.spec.layers,
                percent(measured_against_prediction)
            ));
        }
        if r.layer_spread > 1e-6 {
            return Err(format!(
                "{label}, {} layers: velocities within a layer differ by {:.1e} of u_max: the \
                 periodic ghosts are broken",
                r.spec.layers, r.layer_spread
            ));
        }
        mismatches.push((*case, measured_against_prediction));
        prediction_table.push(vec![
            label.to_string(),
            r.spec.layers.to_string(),
            sig(moment, 4),
            percent(predicted),
            percent(per_time[steady].1),
            percent(measured_against_prediction),
        ]);
        let mut row = vec![
            label.to_string(),
            r.spec.layers.to_string(),
            r.particles.to_string(),
            r.steps.to_string(),
            format!("{:.1}", r.wall_seconds),
        ];
        row.extend(
            per_time
                .iter()
                .map(|(l2, max)| format!("{} / {}", sig(100.0 * max, 3), sig(100.0 * l2, 3))),
        );
        error_table.push(row);
    }
    let profiles_csv = ctx.csv(
        "viscosity_profiles.csv",
        "SPH velocity profiles of start-up Poiseuille and Couette flow (floodsph solver, \
         examples/report/viscosity.rs) against the series of Morris, Fox & Zhu 1997.\n\
         key = 10000 case + 10 layers + time index; case 0 = Poiseuille with mirrored wall \
         velocities, 1 = Couette mirrored, 2 = Poiseuille with walls at rest;\n\
         layers = fluid particle layers across the gap L = 1e-3 m; t_s in s; y_over_L = layer \
         height / L; u_over_umax = layer mean velocity / 1.25e-5 m/s; series_over_umax = the \
         series at (y, t); error_over_umax = the difference.",
        &[
            "key",
            "case",
            "layers",
            "t_s",
            "y_over_L",
            "u_over_umax",
            "series_over_umax",
            "error_over_umax",
        ],
        &profile_rows,
    )?;
    ctx.csv(
        "viscosity_errors.csv",
        "Profile errors of start-up Poiseuille/Couette flow against the series (Morris, Fox & Zhu \
         1997), examples/report/viscosity.rs.\n\
         case as in viscosity_profiles.csv; s_over_L = particle spacing / gap; t_s in s;\n\
         l2 = rms over the layers of (u - u_series)/u_max; max = largest |u - u_series|/u_max; \
         u_max = 1.25e-5 m/s.",
        &["case", "layers", "s_over_L", "t_s", "l2", "max"],
        &error_rows,
    )?;
    let convergence_csv = ctx.csv(
        "viscosity_convergence.csv",
        "Profile error against resolution, start-up Poiseuille/Couette flow (Morris, Fox & Zhu \
         1997), examples/report/viscosity.rs.\n\
         case as in viscosity_profiles.csv; s_over_L = particle spacing / gap;\n\
         max_last/l2_last: max and rms |u - u_series|/u_max at t = 0.45 s; max_steady/l2_steady: \
         at t = 1 s (steady to 5e-5);\n\
         predicted_steady = max error of the three-point-stencil steady profile with the lattice \
         moment M (see the report text); wall_time_s = the run's wall time, s.",
        &[
            "case",
            "layers",
            "s_over_L",
            "max_last",
            "l2_last",
            "max_steady",
            "l2_steady",
            "predicted_steady",
            "wall_time_s",
        ],
        &convergence_rows,
    )?;

    // Text.
    let r0 = &results[0].1;
    let spread = results
        .iter()
        .map(|(_, r)| r.layer_spread)
        .fold(0.0, f64::max);
    let cross = |artificial: bool| {
        results
            .iter()
            .filter(|(_, r)| (r.spec.artificial_viscosity > 0.0) == artificial)
            .map(|(_, r)| r.cross_flow)
            .fold(0.0, f64::max)
    };
    section.text(format!(
        "**What is compared.** Water-like fluid (ν = 1e-6 m²/s, ρ0 = 1000 kg/m³) between plates \
         L = 1 mm apart, at rest at t = 0: Poiseuille flow driven by a body force F = 1e-4 m/s² \
         along x (floodsph's gravity vector), and Couette flow driven by the upper plate moving at \
         V0 = 1.25e-5 m/s. Morris, Fox & Zhu (1997) parameters; Re = 0.0125. The SPH profile (the \
         mean velocity of each particle layer) is compared with the start-up series solution at \
         the times of the reference CSV and at t = 1 s (steady: the slowest mode has decayed to \
         5e-5). The series is computed here (200 and 400 terms) and checked against \
         `tests/data/reference/*_startup_morris1997.csv` before any run: largest difference \
         {:.1e} m/s (Poiseuille) and {:.1e} m/s (Couette), below the CSV's 6-digit rounding \
         (the case fails above 1e-10 m/s).",
        references[0].2, references[1].2
    ));
    section.text(format!(
        "**Setup.** The real solver (`floodsph::solver::Solver`, Müller 2003 forces, Eq 15 \
         viscosity, Tait pressure, leap-frog) runs a 3-D lattice (spacing s = L/layers, support \
         radius h = 2 s, the floodsph default). floodsph has no periodic boundaries and its walls \
         are free-slip push-out colliders, so the harness adds what the flow needs around \
         {PERIOD} × {PERIOD} fluid columns: ghost particles 2h deep in x and z, reset from their \
         periodic images (position, velocity, acceleration, by particle id) after every step, so \
         the fluid sees an infinite channel; and plates of wall particles 2h thick. With \
         *mirrored walls* a wall particle carries `2 V_plate − v` of the fluid particle mirrored \
         in the plate (Morris et al.'s extrapolated wall velocity, which on a lattice with h = 2 s \
         is exactly the mirror), which puts the no-slip plane on the plate; with *walls at rest* \
         (the simplest no-slip walls) the wall particles just move with the plate. The wall \
         particles' positions move with the plate; during the step's drift a mirrored wall \
         particle moves by its mirrored velocity times dt (≤ {} of s per step) before it is reset. \
         Speed of sound c = {SPEED_OF_SOUND} m/s (Morris et al.'s rule c² ≥ F L / 0.01; Mach \
         1.25e-3). The flow stays one-dimensional: over all runs and sample times the largest \
         spread of u within a layer is {:.1e} of u_max (rounding), the largest cross-flow |v_y| \
         {:.1e} of u_max with α = 0.05 and {:.1e} with α = 0.",
        sig(2.0 * U_MAX * r0.viscous_dt / r0.spacing, 1),
        spread,
        cross(true),
        cross(false)
    ));
    let mut step_rows = Vec::new();
    for (_, r) in results.iter().filter(|(c, _)| *c == 0) {
        let h = 2.0 * r.spacing;
        let rate = checkerboard_rate(r.spacing, h) * NU;
        step_rows.push(vec![
            r.spec.layers.to_string(),
            sig(r.viscous_dt, 3),
            sig(0.2 * h / SPEED_OF_SOUND, 3),
            sig(r.min_dt, 3),
            sig(rate * r.min_dt, 3),
        ]);
    }
    section.text(
        "**Time step.** Adaptive (`TimeStepping::adaptive`, default λs): the smallest of the sound \
         limit 0.2 h/c and the viscous limit 0.125 h²/ν (Morris et al.), which binds from 20 \
         layers on. Kick-drift-kick leap-frog on a velocity-dependent force `a = −λ v` is stable \
         for λ dt ≤ 2 (the amplification factor is 1 − λ dt); the fastest-decaying mode of the \
         discrete viscosity on the lattice is the checkerboard across the layers, whose rate λ \
         is summed here over the lattice. λ dt stays below 2 with a small margin (the solver's \
         0.125 h²/ν sits just inside the limit, 0.128 h²/ν for h = 2 s), and the 1-D check \
         above shows no growth. The last step before each sample time is shortened to land on \
         it.",
    );
    section.table(
        &[
            "layers",
            "viscous limit 0.125 h²/ν, s",
            "sound limit 0.2 h/c, s",
            "step taken, s",
            "λ_max dt (stable below 2)",
        ],
        step_rows,
    );
    let mut av_rows = Vec::new();
    for (_, with) in results.iter().filter(|(c, _)| *c == 0) {
        let Some((_, without)) = results
            .iter()
            .find(|(c, r)| *c == 3 && r.spec.layers == with.spec.layers)
        else {
            continue;
        };
        let difference = with
            .profiles
            .iter()
            .zip(&without.profiles)
            .flat_map(|(a, b)| a.u.iter().zip(&b.u).map(|(x, y)| (x - y).abs() / U_MAX))
            .fold(0.0, f64::max);
        let peak = |r: &RunResult| r.profiles[steady].u.iter().fold(0.0, |m: f64, u| m.max(*u));
        let h = 2.0 * with.spacing;
        av_rows.push(vec![
            with.spec.layers.to_string(),
            percent(DEFAULT_ARTIFICIAL_VISCOSITY * SPEED_OF_SOUND * h / NU),
            percent(difference),
            percent(peak(without) / peak(with) - 1.0),
        ]);
    }
    section.text(
        "**Artificial viscosity.** The runs use floodsph's default α = 0.05 (Monaghan), which \
         acts on every approaching pair, so also in a shear flow; case 3 reruns the Poiseuille \
         flow with α = 0 (Eq 15 alone). The artificial term scales as α c h: it adds a viscosity \
         of a few tenths of a percent of ν here (table: from the steady peak velocities, u ∝ \
         1/ν), halving with h, because c is tiny. It matters in floodsph scenes: at a flood's \
         c = 30 m/s and h = 5 cm, α c h ≈ 0.08 m²/s is 10⁵ times water's ν, so there the \
         artificial term, not Eq 15, sets the effective viscosity.",
    );
    section.table(
        &[
            "layers",
            "α c h / ν",
            "max |u(α = 0.05) − u(α = 0)| / u_max, all times",
            "viscosity added by α (steady peak ratio − 1)",
        ],
        av_rows,
    );
    let mut header = vec!["case", "layers", "particles", "steps", "wall s"];
    let time_labels: Vec<String> = times
        .iter()
        .enumerate()
        .map(|(i, t)| {
            if i == steady {
                format!("t = {t} s (steady), max / L2 %")
            } else {
                format!("t = {t} s")
            }
        })
        .collect();
    header.extend(time_labels.iter().map(String::as_str));
    section.text(
        "Profile error `(u − u_series)/u_max` (u_max = 1.25e-5 m/s for both flows), max over \
         the layers / root mean square, in percent:",
    );
    section.table(&header, error_table);

    // Convergence rates: slope of ln(max error) against ln(s) at each time.
    let mut rate_rows = Vec::new();
    for (case, &(_, _, _, label)) in CASES.iter().enumerate() {
        let mut row = vec![label.to_string()];
        for &t in times {
            let points: Vec<(f64, f64)> = error_rows
                .iter()
                .filter(|r| r[0] == case as f64 && r[3] == t)
                .map(|r| (r[2], r[5]))
                .collect();
            row.push(if points.len() >= 2 && points.iter().all(|p| p.1 > 0.0) {
                sig(slope(&points), 2)
            } else {
                "–".into()
            });
        }
        rate_rows.push(row);
    }
    let mut rate_header = vec!["convergence rate of the max error (slope in s)"];
    let rate_labels: Vec<String> = times.iter().map(|t| format!("t = {t} s")).collect();
    rate_header.extend(rate_labels.iter().map(String::as_str));
    section.table(&rate_header, rate_rows);

    let moment = lattice_moment(1.0, 2.0);
    let couette_early = results
        .iter()
        .find(|(c, r)| *c == 1 && r.spec.layers == finest)
        .map_or(f64::NAN, |(_, r)| {
            profile_error(Flow::Couette, &r.profiles[0]).1
        });
    let worst_mismatch = |pick: &dyn Fn(usize) -> bool| {
        mismatches
            .iter()
            .filter(|(c, _)| pick(*c))
            .map(|(_, m)| *m)
            .fold(0.0, f64::max)
    };
    section.text(format!(
        "**Why the error stops converging.** With h = 2 s only the neighbouring layers are \
         within reach, so Eq 15 applied to a shear flow u(y) on the lattice is exactly the \
         three-point difference `M ν (u_(j+1) − 2 u_j + u_(j−1)) / s²` with the lattice moment \
         `M = (m/ρ0) Σ_j ∇²W(r_j) y_j² / 2` = {} (computed here; the continuous integral is 1, \
         so Eq 15 is consistent, but on the h = 2 s lattice the sum falls short by {}; for \
         comparison M = {} at h = 2.5 s and {} at h = 3 s). The three-point difference is exact \
         on parabolas, so the steady SPH profile is known in closed form: Poiseuille with \
         mirrored walls `F/(2 M ν) (y (L − y) + s²/4)`, i.e. {} too fast everywhere (a fixed \
         ratio that does not shrink with s) plus a second-order slip; with walls at rest the \
         no-slip value sits on the first wall layer, an effective gap L + s, a first-order \
         error; Couette with mirrored walls is exactly linear (without a body force M cancels). \
         The measured steady profiles of Eq 15 alone (α = 0) match these predictions to within \
         {} of u_max at every resolution; the runs with α = 0.05 are slower by the artificial \
         term's share (up to {}). The small rest of the α = 0 runs does not shrink with s; it is \
         consistent with the shear distortion of the lattice (neighbouring layers slide by a \
         few percent of s by t = 1 s, which changes the lattice sum at second order). So the \
         whole steady error is the kernel's lattice moment, \
         the wall placement and the artificial viscosity. In the transient the same M slows the \
         diffusion by 2 %. The Couette error is mostly this: for the impulsively started plate \
         at early times `u = V0 erfc((L − y)/(2√(νt)))`, and a viscosity M ν changes it by at \
         most `(1 − M) e^(−1/2)/√(2π) V0` = {} of u_max (measured at {finest} layers and \
         t = {} s: {}), less later; so the Couette error does not fall with s and its \
         convergence rate is not meaningful. The Poiseuille error at early times (t ≤ \
         0.045 s, steep gradients near the walls) falls with s (rates above) until the \
         plateau takes over. Morris et al. (2-D, their own viscous term built from the kernel's \
         first derivative, a quintic spline with more neighbours, and extrapolated wall \
         velocities) report close agreement with the series; floodsph's steady Poiseuille error \
         is larger by the {} plateau of the Müller Laplacian kernel at h = 2 s: a lattice error \
         of the kernel sum that refining s at a fixed h/s does not remove (M depends on h/s, \
         not monotonically, see above).",
        sig(moment, 4),
        percent(1.0 - moment),
        sig(lattice_moment(1.0, 2.5), 4),
        sig(lattice_moment(1.0, 3.0), 4),
        percent(1.0 / moment - 1.0),
        percent(worst_mismatch(&|c| c == 3)),
        percent(worst_mismatch(&|c| c == 0 || c == 2)),
        percent((1.0 - moment) * (-0.5f64).exp() / (2.0 * std::f64::consts::PI).sqrt()),
        times[0],
        percent(couette_early),
        percent(1.0 / moment - 1.0)
    ));
    section.table(
        &[
            "case",
            "layers",
            "lattice moment M",
            "predicted steady max error",
            "measured steady max error",
            "measured − predicted profile, max",
        ],
        prediction_table,
    );

    // Figures: profiles at the finest resolution.
    for (case, png, title) in [
        (
            0usize,
            "viscosity_poiseuille.png",
            "Start-up Poiseuille flow",
        ),
        (1, "viscosity_couette.png", "Start-up Couette flow"),
    ] {
        let flow = CASES[case].0 as usize;
        let mut figure = Figure::new(png, title, "y / L", "u / u_max").caption(&format!(
            "SPH layer velocities at {finest} layers across the gap (points, mirrored walls, \
             α = 0.05) and the series solution (lines) at the reference times and at t = 1 s \
             (steady)."
        ));
        for (ti, &t) in times.iter().enumerate() {
            figure = figure.series(
                Series::new(
                    series_csv,
                    "y_over_L",
                    "u_over_umax",
                    &format!("series, t = {t} s"),
                    Style::Line,
                )
                .filter("key", (flow * 10 + ti) as f64)
                .color(ti),
            );
        }
        for (ti, &t) in times.iter().enumerate() {
            let key = (case * 10000 + finest * 10 + ti) as f64;
            figure = figure.series(
                Series::new(
                    &profiles_csv,
                    "y_over_L",
                    "u_over_umax",
                    &format!("SPH, t = {t} s"),
                    Style::Points,
                )
                .filter("key", key)
                .color(ti),
            );
        }
        section.figure(figure);
    }
    let mut convergence = Figure::new(
        "viscosity_convergence.png",
        "Viscosity: profile error against resolution",
        "particle spacing s / L",
        "max |u − u_series| / u_max",
    )
    .log_log()
    .caption(
        "Max profile error at t = 1 s (steady) and at t = 0.45 s (the last reference time), \
         with the closed-form steady prediction of the three-point stencil (dashed).",
    );
    for (case, column, style, label) in [
        (
            0,
            "max_steady",
            Style::LinePoints,
            "Poiseuille mirrored, steady",
        ),
        (
            0,
            "predicted_steady",
            Style::Dashed,
            "Poiseuille mirrored, predicted steady",
        ),
        (
            3,
            "max_steady",
            Style::LinePoints,
            "Poiseuille mirrored, α = 0, steady",
        ),
        (
            0,
            "max_last",
            Style::LinePoints,
            "Poiseuille mirrored, t = 0.45 s",
        ),
        (
            1,
            "max_last",
            Style::LinePoints,
            "Couette mirrored, t = 0.45 s",
        ),
        (
            2,
            "max_steady",
            Style::LinePoints,
            "Poiseuille walls at rest, steady",
        ),
        (
            2,
            "predicted_steady",
            Style::Dashed,
            "Poiseuille walls at rest, predicted steady",
        ),
    ] {
        convergence = convergence.series(
            Series::new(&convergence_csv, "s_over_L", column, label, style)
                .filter("case", case as f64),
        );
    }
    section.figure(convergence);
    let mut cost = Figure::new(
        "viscosity_wall_time.png",
        "Viscosity: profile error against wall time",
        "wall time of the run, s",
        "max |u − u_series| / u_max at t = 0.45 s",
    )
    .log_log()
    .caption("One point per resolution (10, 20, 40 layers in the full report) of each case.");
    for (case, &(_, _, _, label)) in CASES.iter().enumerate() {
        cost = cost.series(
            Series::new(
                &convergence_csv,
                "wall_time_s",
                "max_last",
                label,
                Style::LinePoints,
            )
            .filter("case", case as f64),
        );
    }
    section.figure(cost);

    // Headlines: the finest resolution.
    for case in [0usize, 1] {
        if let Some((_, r)) = results
            .iter()
            .find(|(c, r)| *c == case && r.spec.layers == finest)
        {
            let flow = CASES[case].0;
            let (_, last) = profile_error(flow, &r.profiles[last_reference]);
            let (_, end) = profile_error(flow, &r.profiles[steady]);
            section.headline(
                format!(
                    "{} start-up, max profile error at {finest} layers, h = 2 s, α = 0.05 \
                     (t = {} s / steady)",
                    flow.name(),
                    times[last_reference]
                ),
                format!("{} / {} of u_max", percent(last), percent(end)),
            );
        }
    }
    Ok(())
}
