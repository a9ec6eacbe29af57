//! Hard cases of the simulator (issue 6): degenerate inputs and extreme scales, each asserting
//! a physical outcome, not just "it ran".
//!
//! 1. Coincident particles, and particles exactly on a face, an edge and a vertex of a solid
//!    box: the state stays finite (library level, since the scene lattice dedupes overlaps).
//! 2. A long rest: a coarse hydrostatic column held for 10 s of simulated time.
//! 3. Froude-scaled dam breaks at 1e-3 and 1e3 times the metre-scale lengths.

mod common;

use floodsph::collision::shapes::AabbField;
use floodsph::collision::{DistanceCollider, DistanceConfig, FluidSide, NoCollider};
use floodsph::geometry::Vec3;
use floodsph::particles::Particles;
use floodsph::solver::{lattice_block, FluidParameters, NeighbourMethod, Solver, TimeStepping};

fn all_finite(p: &Particles) -> bool {
    p.position.iter().all(|x| x.iter().all(|c| c.is_finite()))
        && p.velocity.iter().all(|v| v.iter().all(|c| c.is_finite()))
        && p.density.iter().all(|d| d.is_finite())
        && p.pressure.iter().all(|q| q.is_finite())
}

/// Three particles at exactly the same position inside a small free-falling block, gravity on:
/// a coincident pair has no direction between them, so it must contribute no pressure or
/// viscosity gradient (a kernel gradient `x_ij / r` at r = 0 would be 0/0 = NaN and spread to
/// every neighbour in one step). The solver skips such pairs (src/solver/muller2003.rs); their
/// density still counts each other (W(0) is finite). Identical particles then get identical
/// accelerations up to round-off, so they stay (nearly) coincident: the r = 0 and r ≈ 0 paths
/// are taken on every step, not just the first.
#[test]
fn coincident_particles_stay_finite() {
    let s = 0.05;
    let mut points = lattice_block(Vec3::zeros(), Vec3::new(0.2, 0.2, 0.2), s);
    let n_lattice = points.len();
    let twin = points[n_lattice / 2];
    points.push(twin); // exactly the same position as a lattice site
    points.push(twin); // and a third copy: three-way coincidence
    let twins = [n_lattice / 2, n_lattice, n_lattice + 1].map(|i| i as u32);
    let mut particles = Particles::at_rest(points, 1000.0);
    let params = FluidParameters::water(s, 20.0);
    let domain = (Vec3::repeat(-10.0), Vec3::repeat(10.0));
    let mut solver = Solver::new(params, NeighbourMethod::CellIndex, domain.0, domain.1).unwrap();
    let first = solver.initialise(&mut particles).unwrap();
    assert_eq!(first.non_finite, 0);
    assert!(all_finite(&particles), "NaN after initialise");
    let mut time = 0.0;
    let mut last = first;
    for step in 0..100 {
        let dt = solver.next_dt(&TimeStepping::adaptive(1e-3));
        last = solver.step(&mut particles, dt, &NoCollider);
        time += dt;
        assert_eq!(last.non_finite, 0, "step {step}: non-finite particles");
        assert_eq!(last.removed, 0, "step {step}: left the 20 m domain");
        assert!(all_finite(&particles), "step {step}: NaN in the state");
    }
    assert_eq!(particles.len(), n_lattice + 2);
    let at = |id: u32| {
        let i = particles.id.iter().position(|p| p.0 == id).unwrap();
        particles.position[i]
    };
    let spread = twins
        .iter()
        .map(|&id| (at(id) - at(twins[0])).norm())
        .fold(0.0, f64::max);
    eprintln!(
        "coincident: {time:.4} s, max speed {:.3} m/s (g t = {:.3}), max |a| {:.1} m/s², \
         twins {spread:e} m apart",
        last.max_speed,
        9.81 * time,
        last.max_acceleration
    );
    // Identical states give identical accelerations up to the order of the neighbour sums, so
    // the three stay together to round-off (measured 1.2e-16 m after 100 steps; 1e-12 m is a
    // ten-billionth of the spacing): the coincident pair neither exploded apart nor got stuck
    // as NaN.
    assert!(
        spread < 1e-12,
        "the coincident particles are {spread:e} m apart"
    );
    // No blow-up: a free-falling block feels g plus its own pressure (its surface layer lacks
    // neighbours, its interior is at rest density); an r = 0 singularity would give |a| of
    // order c² / s = 8 000 m/s². Bound 3 g; measured 10.1 m/s² (≈ g).
    assert!(
        last.max_acceleration < 3.0 * 9.81,
        "max |a| {} m/s²",
        last.max_acceleration
    );
}

/// Particles exactly on the top face, on an edge and on a vertex of a solid floor box, with a
/// coincident pair among them, falling under gravity onto that floor through the distance
/// collider: the closest-point normal is defined on faces, edges and vertices
/// (`shapes::box_query`), so nothing becomes NaN and no particle ends inside the floor (those
/// at its rim slide off its sides and fall past it: the floor is a finite box).
#[test]
fn particles_on_face_edge_and_vertex_stay_finite() {
    let s = 0.05;
    let floor = (Vec3::new(0.0, 0.0, -0.1), Vec3::new(0.3, 0.3, 0.0));
    let mut points = lattice_block(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.3, 0.3, 0.15), s);
    points.push(Vec3::new(0.15, 0.15, 0.0)); // on the top face
    points.push(Vec3::new(0.0, 0.15, 0.0)); // on the top edge at x = 0
    points.push(Vec3::new(0.0, 0.0, 0.0)); // on the vertex
    points.push(Vec3::new(0.0, 0.0, 0.0)); // and a second one on the same vertex
    let n = points.len();
    let mut particles = Particles::at_rest(points, 1000.0);
    let params = FluidParameters::water(s, 20.0);
    let h = params.support_radius;
    let field = AabbField::new(vec![floor], 10.0);
    let collider = DistanceCollider::new(
        &field,
        FluidSide::Outside,
        DistanceConfig::for_support_radius(h),
    )
    .unwrap();
    let domain = (Vec3::repeat(-10.0), Vec3::repeat(10.0));
    let mut solver = Solver::new(params, NeighbourMethod::CellIndex, domain.0, domain.1).unwrap();
    solver.initialise(&mut particles).unwrap();
    assert!(all_finite(&particles), "NaN after initialise");
    for step in 0..200 {
        let dt = solver.next_dt(&TimeStepping::adaptive(1e-3));
        let stats = solver.step(&mut particles, dt, &collider);
        assert_eq!(stats.non_finite, 0, "step {step}: non-finite particles");
        assert!(all_finite(&particles), "step {step}: NaN in the state");
    }
    assert_eq!(particles.len(), n, "particles removed");
    let lowest = particles
        .position
        .iter()
        .map(|x| x.z)
        .fold(f64::MAX, f64::min);
    eprintln!("on faces: lowest particle z = {lowest:.4} m (band d = h = {h} m)");
    for x in &particles.position {
        // Particles may slide off the floor's sides (the floor is a finite box), but none may
        // end inside the solid: the collider projects a particle that crossed a face back to
        // ε = 1e-3 h on the fluid side, so "inside" is deeper than 1e-9 m (round-off) behind
        // every face.
        let e = 1e-9;
        let inside =
            x.x > e && x.x < 0.3 - e && x.y > e && x.y < 0.3 - e && x.z > -0.1 + e && x.z < -e;
        assert!(!inside, "particle at {x:?} went into the floor");
    }
}

// ------------------------------------------------------------------ CLI helpers

use common::{data, Sandbox};
use floodsph::frames::{frame_path, list_frames, read_frame, FrameData};
use std::path::Path;

const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");
const PREPROCESS: &str = env!("CARGO_BIN_EXE_preprocess");
const G: f64 = 9.81;

fn preprocess(sb: &Sandbox, mesh: &Path, scale: f64, cell: f64, band: f64, name: &str) -> String {
    let out = sb.path(name).to_str().unwrap().to_string();
    let (scale, cell, band) = (scale.to_string(), cell.to_string(), band.to_string());
    let args = [
        mesh.to_str().unwrap(),
        "-q",
        "--up-axis",
        "z",
        "--scale",
        &scale,
        "--cell-size",
        &cell,
        "--band",
        &band,
        "-o",
        &out,
    ];
    sb.run(PREPROCESS, &args, None).ok();
    out
}

fn frames(dir: &Path) -> Vec<FrameData> {
    list_frames(dir)
        .unwrap()
        .into_iter()
        .map(|f| read_frame(frame_path(dir, f), Some(f)).unwrap())
        .collect()
}

// ------------------------------------------------------------------ long rest

/// 10 s of a water column at rest (tests/data/scenes/hard/long_rest.toml, 512 particles,
/// s = 5 cm, H = 0.4 m, Tait c = 10 √(2 g H) = 28 m/s, default push-out `2 g / d`): nothing
/// lost, nothing explodes, the column settles and then stays put.
///
/// Measured (see the report printed by this test): the column does not settle in 1 s at this
/// resolution. Without boundary particles the particles along the floor and walls lack
/// neighbours (the lattice's mean SPH density is 862 kg/m³, not 1000), and the column creeps
/// into that deficit for about 7 s: the outer layers move from s/2 onto the walls and floor,
/// the free surface sinks by 14.6 % of H, then stays within 0.1 mm for the last 3 s.
#[test]
fn long_rest_stays_at_rest_for_ten_seconds() {
    let sb = Sandbox::new();
    let scene = data("scenes/hard/long_rest.toml");
    let mesh = data("scenes/validation/column_tank.obj");
    let grid = preprocess(&sb, &mesh, 2.0, 0.025, 0.1, "tank.grid");
    let out = sb.path("out");
    let run = sb.run(
        SIMULATE,
        &[
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--grid",
            &grid,
        ],
        None,
    );
    run.ok();
    eprintln!("{}", run.stderr().lines().last().unwrap_or_default());
    let all = frames(&out);
    assert_eq!(all.len(), 21, "frames 0..=20 at 2 fps");
    let (rho0, s, height) = (1000.0, 0.05, 0.4);
    let c = 10.0 * (2.0 * G * height).sqrt();
    let n = 512;
    let mass = rho0 * s * s * s; // the lattice's mass per particle, near the calibrated one
    let total_mass = mass * n as f64;
    // (t, surface, kinetic energy, mean z, top particle, mean SPH density)
    let mut rows = Vec::new();
    for f in &all {
        assert_eq!(f.len(), n, "frame {}: particles lost", f.frame);
        assert!(
            f.position.iter().flatten().all(|c| c.is_finite()),
            "frame {}: non-finite position",
            f.frame
        );
        // The free surface by volume: a column of uniform density has its centre of mass at
        // H / 2 (the lattice sites sit at cell centres, so at t = 0 this is exactly H).
        let mean_z = f.position.iter().map(|p| p[2] as f64).sum::<f64>() / n as f64;
        let v = f.velocity.as_ref().unwrap();
        let kinetic: f64 = v
            .iter()
            .map(|v| 0.5 * mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64)
            .sum();
        let top = f.position.iter().map(|p| p[2]).fold(f32::MIN, f32::max) as f64;
        let density = f.density.as_ref().unwrap();
        let mean_rho = density.iter().map(|&r| r as f64).sum::<f64>() / n as f64;
        rows.push((f.time, 2.0 * mean_z, kinetic, mean_z, top, mean_rho));
    }
    for (t, surface, kinetic, _, top, rho) in &rows {
        eprintln!(
            "t {t:5.1} s: surface {surface:.4} m, top particle {top:.4} m, KE {kinetic:.3e} J, \
             mean SPH density {rho:.1} kg/m³"
        );
    }
    let potential = total_mass * G * height; // m g H of the whole column, 251 J
    let first = rows[0];
    let end = *rows.last().unwrap();
    let settled = *rows.iter().find(|r| r.0 >= 7.0).unwrap();
    let drift = (end.1 - settled.1).abs();
    let sink = first.1 - end.1;
    eprintln!(
        "long rest: surface {:.4} m at 0 s, {:.4} m at 1 s, {:.4} m at 7 s, {:.4} m at 10 s \
         (drift 7-10 s {:.2} mm); KE at 10 s {:.3e} J = {:.1e} m g H (m g H = {potential:.0} J)",
        first.1,
        rows.iter().find(|r| r.0 >= 1.0).unwrap().1,
        settled.1,
        end.1,
        1e3 * drift,
        end.2,
        end.2 / potential
    );
    // Settling: the column may compact only into its SPH density deficit, H (1 − ρ̄(0)/ρ0)
    // (measured ρ̄(0) = 862 kg/m³: 55 mm), plus the Tait compression g H / c² of H (2 mm),
    // plus s / 10 for the particle surface's roughness. A particle leaking through the floor
    // or a collapsing column sinks farther. Measured 58.5 mm against 62 mm.
    let allowed_sink = height * (1.0 - first.5 / rho0) + height * G * height / (c * c) + 0.1 * s;
    assert!(
        sink > -0.1 * s && sink < allowed_sink,
        "surface sank by {sink:.4} m (allowed {allowed_sink:.4} m)"
    );
    // Settled: over the last 3 s nothing should move. Bound s / 10 = 5 mm: a tenth of a particle
    // layer, while one layer of 64 particles dropping by s moves the surface by 2 s / 8 = 12 mm.
    // Measured 0.1 mm.
    assert!(
        drift < 0.1 * s,
        "surface drifted by {drift:.4} m from 7 s to 10 s"
    );
    // Energy: the fluid is dissipative (artificial viscosity, restitution 0.45), so its kinetic
    // energy can never exceed the potential energy the settling released, M g (z̄(0) − z̄(t)),
    // plus the Tait elastic energy at most ½ M g H · g H / c² (0.6 J). An explosion breaks this
    // at once. Measured: the worst frame (3.5 s, a layer rearranging) has 2.5 J of 15 J.
    let elastic = 0.5 * potential * G * height / (c * c);
    for r in &rows {
        let released = total_mass * G * (first.3 - r.3);
        assert!(
            r.2 <= released.max(0.0) + elastic,
            "t {:.1} s: kinetic energy {:.3e} J above the released {released:.3e} J + {elastic:.2} J",
            r.0,
            r.2
        );
    }
    // At rest: KE at the end below 1e-3 m g H = 0.25 J, a mean speed of √(2 · 0.25 / 64) =
    // 0.09 m/s, 3 % of the free-fall scale √(2 g H) = 2.8 m/s. Measured 1.3e-4 m g H.
    assert!(
        end.2 < 1e-3 * potential,
        "kinetic energy {:.3e} J at 10 s (m g H = {potential:.0} J)",
        end.2
    );
    // No particle thrown up: the top particle stays within two layers above the column.
    assert!(end.4 < height + 2.0 * s, "a particle at {} m", end.4);
}

// ------------------------------------------------------------------ scale

/// The quasi-2D dam break (tests/data/scenes/validation/dam_break_2d.toml: a = 0.1 m, 1 600
/// particles) with every length multiplied by `k` and every time by √k (Froude scaling: the
/// speed of sound defaults to 10 √(2 g H), the push-out spring to 2 g / d, the time step to
/// CFL·h / c and 1 / fps, so all of them follow by themselves). Viscosity is set to 0
/// (inviscid): μ would have to scale as k^1.5 for the same Reynolds number, and the
/// metre-scale run's artificial viscosity α, dimensionless, already carries the damping.
fn scaled_dam_break(k: f64) -> String {
    let l = |x: f64| format!("{:e}", x * k);
    let t = |x: f64| format!("{:e}", x * k.sqrt());
    format!(
        "# dam_break_2d.toml scaled by k = {k:e} in length, √k in time (tests/hard_cases.rs)\n\
         [simulation]\nduration = {}\nfps = {:e}\nparticle_spacing = {}\n\n\
         [domain]\nmin = [{}, {}, {}]\nmax = [{}, {}, {}]\n\n\
         [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [{}, {}, {}]\n\n\
         [physics]\nviscosity = 0.0\n\n\
         [model]\nmesh = \"flume.obj\"\nup_axis = \"z\"\nscale = {k:e}\nfluid_side = \"inside\"\n\n\
         [collision]\nmethod = \"distance\"\n",
        t(0.25),
        100.0 / k.sqrt(),
        l(0.01),
        l(-0.05),
        l(-0.05),
        l(-0.05),
        l(0.65),
        l(0.13),
        l(0.35),
        l(0.1),
        l(0.08),
        l(0.2),
    )
}

/// Runs the scaled dam break; `Ok(front)` with the dimensionless front (T, Z), T = t √(2 g / a),
/// Z = (x_99 + s / 2) / a, or `Err(stderr)` when `simulate` refused it.
fn run_scaled(sb: &Sandbox, k: f64) -> Result<Vec<(f64, f64)>, String> {
    let name = format!("k{k:e}");
    std::fs::create_dir_all(sb.path(&name)).unwrap();
    std::fs::copy(
        data("scenes/validation/flume.obj"),
        sb.path(&format!("{name}/flume.obj")),
    )
    .unwrap();
    let scene = sb.write(&format!("{name}/scene.toml"), scaled_dam_break(k));
    let grid = preprocess(
        sb,
        &sb.path(&format!("{name}/flume.obj")),
        k,
        0.01 * k,
        0.02 * k,
        &format!("{name}/flume.grid"),
    );
    let out = sb.path(&format!("{name}/out"));
    let run = sb.run(
        SIMULATE,
        &[
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--grid",
            &grid,
        ],
        None,
    );
    if run.code() != 0 {
        return Err(run.stderr());
    }
    eprintln!(
        "k = {k:e}: {}",
        run.stderr().lines().last().unwrap_or_default()
    );
    let (a, s) = (0.1 * k, 0.01 * k);
    let scale = (2.0 * G / a).sqrt();
    Ok(frames(&out)
        .iter()
        .map(|f| {
            let mut x: Vec<f32> = f.position.iter().map(|p| p[0]).collect();
            x.sort_by(f32::total_cmp);
            let p99 = x[((x.len() - 1) as f64 * 0.99).round() as usize] as f64;
            (f.time * scale, (p99 + 0.5 * s) / a)
        })
        .collect())
}

/// Millimetres (k = 1e-3: a 0.1 mm column, s = 10 µm) and kilometres (k = 1e3: a 100 m column,
/// s = 10 m) against metres: the same dimensionless front Z(T). Measured worst |ΔZ| over the
/// 26 frames (T = 0 to 3.5): 4.3e-3 at k = 1e-3, 6.4e-3 at k = 1e3.
#[test]
fn froude_scaled_dam_breaks_match_the_metre_scale() {
    let sb = Sandbox::new();
    let metre = run_scaled(&sb, 1.0).expect("the metre-scale dam break runs");
    eprintln!(
        "k = 1 front (T, Z): {}",
        metre
            .iter()
            .map(|(t, z)| format!("({t:.2}, {z:.3})"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    for k in [1e-3, 1e3] {
        match run_scaled(&sb, k) {
            Ok(front) => {
                assert_eq!(front.len(), metre.len(), "k = {k:e}: frame count");
                let mut worst: f64 = 0.0;
                for (m, f) in metre.iter().zip(&front) {
                    // Frame i is at t = i / fps, so T agrees up to the rounding of √k.
                    assert!(
                        (m.0 - f.0).abs() < 1e-9 * m.0.max(1.0),
                        "T {} vs {}",
                        m.0,
                        f.0
                    );
                    worst = worst.max((f.1 - m.1).abs());
                }
                eprintln!(
                    "k = {k:e} front (T, Z): {}; worst |ΔZ| {worst:.2e}",
                    front
                        .iter()
                        .map(|(t, z)| format!("({t:.2}, {z:.3})"))
                        .collect::<Vec<_>>()
                        .join(" ")
                );
                // Tolerance: in exact arithmetic the scaled runs are the same run; they differ
                // only by the rounding of k and √k (not powers of two) in every input, ~1e-16
                // relative, which WCSPH amplifies over a few hundred steps of a splashing front.
                // 0.05 in Z is half a spacing (s / a = 0.1), a tenth of the 0.5 Z the front
                // moves per frame interval at its dZ/dT ≈ 1.3 (ΔT = 0.14), and a quarter of the
                // experiments' own 20 % envelope (tests/simulate_physics.rs).
                assert!(worst < 0.05, "k = {k:e}: front differs by {worst:.3} in Z");
            }
            // Both fit: the cell-index key budget depends on domain / h only, which the
            // scaling keeps, so a refusal here would be a unit bug, not a limit.
            Err(stderr) => panic!("k = {k:e}: simulate refused the scaled scene: {stderr}"),
        }
    }
}
