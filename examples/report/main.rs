//! `make report`: the validation report, speed against error on one page (issue 6).
//!
//! Runs each case (one module per case, named after what it measures), writes `report.md`, the
//! CSV behind every figure and `figures.json` (the plots, drawn by `tools/report_plots.py`):
//!
//! ```text
//! cargo run --release --example report -- [--quick] [--out DIR] [--only CASE,CASE]
//! ```
//!
//! `--out docs` (what `make report` does) writes `docs/report.md` and `docs/report/`;
//! `--quick` (`make report-quick`, run by `make test`) runs every case at CI size into
//! `out/report-quick/`, so the report cannot rot. Exit codes: 0 written, 1 a case failed,
//! 2 bad arguments.

mod box_tank;
mod collision_methods;
mod dam_break;
mod default_scene;
mod distance_grid;
mod distributed;
mod equation_of_state;
/// Least-squares lines, shared with tests/simulate_physics.rs.
#[path = "../../benches/common/fit.rs"]
mod fit;
mod flume;
mod gauged_tank;
mod hydrostatic;
mod lobovsky;
mod neighbour_search;
mod page;
/// The benchmarks' particle sets and CPU clock, declared once for the cases that share bench
/// code (`benches/common/grid_measure.rs`, `benches/common/surface_comparison.rs` use it as
/// `crate::particle_sets`).
#[path = "../../benches/common/particle_sets.rs"]
#[allow(dead_code)] // the block shapes are the benchmarks'
mod particle_sets;
mod scaling;
mod scene_runs;
mod surface;
mod viscosity;
mod wall_pressure;

// Shared with the benches (Fig 2 with benches/neighbours.rs; Table 1 and the dam-break set with
// benches/simulate.rs); each uses a part.
#[allow(dead_code)]
#[path = "../../benches/common/fig2.rs"]
mod fig2;
#[allow(dead_code)]
#[path = "../../benches/common/table1.rs"]
mod table1;

use page::{Context, Section};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// A case: its name on the command line and the function that runs it.
type Case = (&'static str, fn(&Context) -> Result<Section, String>);

/// In the order they appear on the page.
// Each entry: `("name", module::run)`; a module per case, `pub fn run(ctx: &Context) -> Result<Section, String>`.
const CASES: &[Case] = &[
    ("default_scene", default_scene::run),
    ("dam_break", dam_break::run),
    ("wall_pressure", wall_pressure::run),
    ("lobovsky", lobovsky::run),
    ("hydrostatic", hydrostatic::run),
    ("viscosity", viscosity::run),
    ("equation_of_state", equation_of_state::run),
    ("collision_methods", collision_methods::run),
    ("neighbour_search", neighbour_search::run),
    ("scaling", scaling::run),
    ("distributed", distributed::run),
    ("distance_grid", distance_grid::run),
    ("surface", surface::run),
];

struct Args {
    quick: bool,
    out: PathBuf,
    only: Option<Vec<String>>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        quick: false,
        out: PathBuf::from("docs"),
        only: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--quick" => args.quick = true,
            "--out" => args.out = it.next().ok_or("--out needs a directory")?.into(),
            "--only" => {
                let list = it.next().ok_or("--only needs case names")?;
                let names: Vec<String> = list.split(',').map(str::to_string).collect();
                for n in &names {
                    if !CASES.iter().any(|(name, _)| name == n) {
                        let known: Vec<&str> = CASES.iter().map(|c| c.0).collect();
                        return Err(format!(
                            "--only: unknown case `{n}` (expected one of {})",
                            known.join(", ")
                        ));
                    }
                }
                args.only = Some(names);
            }
            // `cargo bench`-style harness flags are not ours; anything else is an error.
            other => {
                return Err(format!(
                    "unknown argument `{other}` (expected --quick, --out DIR, --only CASE,...)"
                ))
            }
        }
    }
    Ok(args)
}

/// Cores, CPU model and load: the machine line of every figure.
fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = rayon::current_num_threads();
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{cores} cores ({model}), {threads} rayon threads")
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|t| t.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

fn run(args: &Args) -> Result<(), String> {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let asset_name = if args.quick { "report-quick" } else { "report" };
    let ctx = Context {
        quick: args.quick,
        asset_dir: args.out.join(asset_name),
        repo,
    };
    std::fs::create_dir_all(&ctx.asset_dir)
        .map_err(|e| format!("{}: {e}", ctx.asset_dir.display()))?;
    let machine = machine();
    let started = Instant::now();
    let mut sections = Vec::new();
    for (name, case) in CASES {
        if let Some(only) = &args.only {
            if !only.iter().any(|o| o == name) {
                continue;
            }
        }
        eprintln!("report: {name} ...");
        let load = load_average();
        let t0 = Instant::now();
        let mut section = case(&ctx).map_err(|e| format!("case {name}: {e}"))?;
        let wall = t0.elapsed().as_secs_f64();
        let quick = if args.quick { " --quick" } else { "" };
        section.set_provenance(&format!(
            "Machine: {machine}, load {load} at start. Command: \
             `cargo run --release --example report --{quick} --only {name}`. \
             Wall time of the case: {wall:.1} s."
        ));
        eprintln!("report: {name} done in {wall:.1} s");
        sections.push(section);
    }
    let total = started.elapsed().as_secs_f64();

    let mut md = String::from(
        "# floodsph validation report: speed against error\n\n\
         Generated by `make report` (`cargo run --release --example report -- --out docs`, then \
         `tools/report_plots.py` for the plots); do not edit by hand. Every figure states the \
         machine, the command that regenerates it alone, and its wall time; the CSV behind each \
         plot is linked under it. Reference data: `tests/data/reference/` (sources in its \
         README).\n\n",
    );
    md.push_str(&format!(
        "Machine: {machine}. Whole report: {total:.0} s of wall time{}.\n\n",
        if args.quick {
            " (quick form: CI sizes, not the published figures)"
        } else {
            ""
        }
    ));
    let headlines: Vec<&(String, String)> = sections.iter().flat_map(|s| &s.headlines).collect();
    if !headlines.is_empty() {
        md.push_str("## Headline figures\n\n| what | value |\n|---|---|\n");
        for (what, value) in headlines {
            md.push_str(&format!("| {what} | {value} |\n"));
        }
        md.push('\n');
    }
    for s in &sections {
        md.push_str(&s.markdown(asset_name));
    }
    let figures: Vec<&page::Figure> = sections.iter().flat_map(|s| &s.figures).collect();
    let json = serde_json::to_string_pretty(&figures).map_err(|e| e.to_string())?;
    page::write_file(&ctx.asset_dir.join("figures.json"), json.as_bytes())?;
    let report = args.out.join(if args.quick {
        "report-quick.md"
    } else {
        "report.md"
    });
    page::write_file(&report, md.as_bytes())?;
    eprintln!(
        "report: {} cases, {} figures, {total:.1} s: {} (plots: python3 tools/report_plots.py {})",
        sections.len(),
        figures.len(),
        report.display(),
        ctx.asset_dir.join("figures.json").display()
    );
    Ok(())
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
