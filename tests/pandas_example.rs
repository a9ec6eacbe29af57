//! `examples/pandas/flood_analysis.py`, the documented way to read a run in pandas, on a small
//! dam break with gauges and the volume-map walls: it reads the frames, the gauges and the
//! loads, prints them, and draws its three figures (so the example cannot rot).

mod common;

use common::{python, repo, Sandbox};

const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");

#[test]
fn pandas_example_reads_frames_gauges_and_loads() {
    let sb = Sandbox::new();
    let scene = std::fs::read_to_string(common::data("scenes/validation/small_dam.toml"))
        .unwrap()
        .replace("method = \"distance\"", "method = \"volume-map\"")
        .replace("duration = 1.0", "duration = 0.5")
        + "\n[[gauge]]\nname = \"wall\"\nkind = \"pressure\"\nposition = [0.4, 0.05, 0.02]\n\
           \n[[gauge]]\nname = \"middle\"\nkind = \"level\"\nposition = [0.2, 0.05]\n";
    sb.write("dam.toml", scene);
    std::fs::copy(
        common::data("scenes/validation/small_tank.obj"),
        sb.path("small_tank.obj"),
    )
    .unwrap();
    common::tank_grid_with_volume_map(&sb, "small_tank.obj", 0.04, "tank.grid");
    sb.run(
        SIMULATE,
        &["dam.toml", "-q", "-o", "out", "--grid", "tank.grid"],
        None,
    )
    .ok();
    let script = repo().join("examples/pandas/flood_analysis.py");
    let mut command = std::process::Command::new(python());
    command
        .current_dir(sb.path(""))
        .arg(&script)
        .args(["out", "plots"]);
    let run = common::run_command(command, None);
    let stdout = run.ok();
    eprintln!("{stdout}");
    for needle in [
        "frames: 26, 250 particles at t = 0.500 s",
        "depth map:",
        "gauge wall: max",
        "gauge middle: max",
        "load small_tank: peak",
        "plots: plots",
    ] {
        assert!(stdout.contains(needle), "`{needle}` not in:\n{stdout}");
    }
    // The wall gauge saw the surge: its maximum is a real pressure, not the dry 0.
    let wall_max: f64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("gauge wall: max "))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    assert!(wall_max > 100.0, "wall gauge maximum {wall_max} Pa");
    for png in ["depth_map.png", "gauges.png", "loads.png"] {
        let bytes = std::fs::read(sb.path("plots").join(png)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{png} is not a PNG");
    }
}
