//! Physics of the SPH core against analytic answers: momentum conservation, lattice density,
//! hydrostatic pressure (tests/data/hydrostatic_tank_pressure.csv), and byte-identical results
//! at any thread count (METHOD.md section 1).

use floodsph::collision::{Collider, CollisionStats, NoCollider};
use floodsph::eos::EquationOfState;
use floodsph::geometry::Vec3;
use floodsph::particles::Particles;
use floodsph::solver::{
    lattice_block, particle_mass_for_spacing, FluidParameters, NeighbourMethod, Solver,
    SurfaceTension, TimeStepping,
};

/// An axis-aligned tank: a stand-in for the real colliders. Within `r0` of a wall a particle
/// feels Monaghan's (1994) repulsive boundary acceleration `D ((r0/r)¹² − (r0/r)⁴) / r` along
/// the wall's normal, applied as `v += a dt`, so that particles keep off the wall instead of
/// piling onto its plane; a particle still beyond the wall is put back on it.
struct BoxWalls {
    min: Vec3,
    max: Vec3,
    /// r0, m.
    range: f64,
    /// D, m²/s².
    strength: f64,
}

impl BoxWalls {
    fn tank(min: Vec3, max: Vec3, spacing: f64, depth: f64) -> Self {
        // D = 5 g H, r0 = s/2 (the lattice's distance to the wall), after Monaghan 1994.
        BoxWalls {
            min,
            max,
            range: 0.5 * spacing,
            strength: 5.0 * 9.81 * depth,
        }
    }

    fn repulsion(&self, r: f64) -> f64 {
        if r >= self.range {
            return 0.0;
        }
        let q = self.range / r.max(0.05 * self.range);
        self.strength * (q.powi(12) - q.powi(4)) / r.max(0.05 * self.range)
    }
}

impl Collider for BoxWalls {
    fn resolve(&self, _: &[Vec3], x: &mut [Vec3], v: &mut [Vec3], dt: f64) -> CollisionStats {
        let mut corrected = 0;
        for (x, v) in x.iter_mut().zip(v.iter_mut()) {
            let mut hit = false;
            for a in 0..3 {
                if x[a] < self.min[a] {
                    x[a] = self.min[a];
                    v[a] = v[a].max(0.0);
                }
                if x[a] > self.max[a] {
                    x[a] = self.max[a];
                    v[a] = v[a].min(0.0);
                }
                let push = self.repulsion(x[a] - self.min[a]) - self.repulsion(self.max[a] - x[a]);
                if push != 0.0 {
                    v[a] += push * dt;
                    hit = true;
                }
            }
            corrected += hit as usize;
        }
        CollisionStats {
            corrected,
            ..Default::default()
        }
    }
}

/// SplitMix64 uniform numbers in [0, 1).
struct Random(u64);
impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) as f64 / u64::MAX as f64
    }
}

#[test]
fn momentum_is_conserved_without_gravity_or_walls() {
    // A jittered, randomly moving cloud with viscosity, artificial viscosity and a stiff EOS:
    // every pair force is antisymmetric, so Σ m v may change only by round-off.
    let s = 0.05;
    let mut random = Random(11);
    let mut points = lattice_block(Vec3::zeros(), Vec3::repeat(0.6), s);
    for x in &mut points {
        *x += Vec3::new(
            random.next() - 0.5,
            random.next() - 0.5,
            random.next() - 0.5,
        ) * 0.4
            * s;
    }
    let mut particles = Particles::at_rest(points, 1000.0);
    for v in &mut particles.velocity {
        *v = Vec3::new(
            random.next() - 0.5,
            random.next() - 0.5,
            random.next() - 0.5,
        );
    }
    let mut params = FluidParameters::water(s, 20.0);
    params.gravity = Vec3::zeros();
    params.viscosity = 0.5;
    params.artificial_viscosity = 0.1;
    let domain = (Vec3::repeat(-100.0), Vec3::repeat(100.0));
    let mut solver = Solver::new(params, NeighbourMethod::CellIndex, domain.0, domain.1).unwrap();
    solver.initialise(&mut particles).unwrap();
    let m = params.particle_mass;
    let momentum = |p: &Particles| p.velocity.iter().fold(Vec3::zeros(), |sum, v| sum + v * m);
    let before = momentum(&particles);
    let scale: f64 = particles.velocity.iter().map(|v| m * v.norm()).sum();
    let mut work = 0.0; // Σ over steps of Σ m |a| dt: the size of what round-off acts on
    for _ in 0..200 {
        let dt = solver.next_dt(&TimeStepping::adaptive(1e-3));
        let stats = solver.step(&mut particles, dt, &NoCollider);
        assert_eq!(stats.removed, 0);
        work += stats.max_acceleration * dt * m * particles.len() as f64;
    }
    let change = (momentum(&particles) - before).norm();
    // Round-off: each of ~30 pair terms per particle carries a relative error ~1e-16, summed
    // over N particles and steps; 1e-12 of the momentum scale moved is far above that and far
    // below any real asymmetry (a force off by one part in 1e6 would show as ~1e-6).
    assert!(
        change < 1e-12 * (scale + work),
        "momentum changed by {change:e} (scale {scale:e}, work {work:e})"
    );
}

#[test]
fn lattice_density_is_rest_density() {
    // The mass is calibrated on the lattice (particle_mass_for_spacing): the density of a
    // particle deep inside is ρ0 up to round-off. With m = ρ0 s³ it would err by the poly6
    // lattice sum's discretisation error, computed independently (Σ over integer points of
    // s³ W(|p| s), by hand in Python): +0.98 % at h = 2 s, −0.46 % at 2.5 s, +0.22 % at 3 s,
    // 2e-6 at 4 s. Asserted to 1e-12: the solver and the calibration add the same ≤ 729 terms
    // in different orders (~1e-15), and a missed neighbour would cost ≥ 6e-6.
    let s = 0.02;
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let points = lattice_block(Vec3::zeros(), Vec3::repeat(12.0 * s), s);
        let mut particles = Particles::at_rest(points, 1000.0);
        let mut params = FluidParameters::water(s, 20.0);
        params.support_radius = ratio * s;
        params.particle_mass = particle_mass_for_spacing(1000.0, s, params.support_radius);
        let mut solver = Solver::new(
            params,
            NeighbourMethod::UniformGrid,
            Vec3::zeros(),
            Vec3::repeat(1.0),
        )
        .unwrap();
        solver.initialise(&mut particles).unwrap();
        let centre = Vec3::repeat(6.5 * s);
        let i = (0..particles.len())
            .min_by(|&a, &b| {
                let da = (particles.position[a] - centre).norm();
                let db = (particles.position[b] - centre).norm();
                da.total_cmp(&db)
            })
            .unwrap();
        let error = particles.density[i] / 1000.0 - 1.0;
        assert!(
            error.abs() < 1e-12,
            "h = {ratio} s: density error {error:e}"
        );
    }
}

/// A small dam break in a box: the state after `steps` steps.
fn dam_break(method: NeighbourMethod, steps: usize, tension: bool) -> Particles {
    let s = 0.04;
    let tank = BoxWalls::tank(Vec3::zeros(), Vec3::new(1.2, 0.4, 0.8), s, 0.6);
    let points = lattice_block(Vec3::zeros(), Vec3::new(0.4, 0.4, 0.6), s);
    let mut particles = Particles::at_rest(points, 1000.0);
    let mut params = FluidParameters::water(s, 25.0);
    if tension {
        params.surface_tension = Some(SurfaceTension {
            coefficient: 0.0728,
            threshold: 0.5 / params.support_radius,
        });
    }
    let domain = (Vec3::repeat(-0.1), Vec3::new(1.3, 0.5, 0.9));
    let mut solver = Solver::new(params, method, domain.0, domain.1).unwrap();
    solver.initialise(&mut particles).unwrap();
    for _ in 0..steps {
        let dt = solver.next_dt(&TimeStepping::adaptive(1e-3));
        solver.step(&mut particles, dt, &tank);
    }
    particles
}

fn bits(p: &Particles) -> Vec<u64> {
    let vectors = p.position.iter().chain(p.velocity.iter());
    vectors
        .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
        .chain(p.density.iter().map(|d| d.to_bits()))
        .chain(p.pressure.iter().map(|d| d.to_bits()))
        .chain(p.id.iter().map(|id| id.0 as u64))
        .collect()
}

#[test]
fn byte_identical_at_one_and_two_threads() {
    for (method, tension) in [
        (NeighbourMethod::CellIndex, true),
        (NeighbourMethod::SpatialHash, false),
        (NeighbourMethod::UniformGrid, false),
    ] {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| dam_break(method, 60, tension))
        };
        let one = run(1);
        let two = run(2);
        assert!(one.len() > 1000);
        assert!(
            bits(&one) == bits(&two),
            "{method:?}: 1 and 2 threads differ"
        );
        // The fluid moved: the test compares a real flow, not a state at rest.
        assert!(one.velocity.iter().any(|v| v.norm() > 0.1));
    }
}

/// `(z, p)` rows of the reference file (after its `#` header and column names).
fn reference_pressure() -> Vec<(f64, f64)> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/hydrostatic_tank_pressure.csv"
    );
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            let mut fields = l.split(',').map(|f| f.trim().parse::<f64>().unwrap());
            (fields.next().unwrap(), fields.next().unwrap())
        })
        .collect()
}

fn interpolate(table: &[(f64, f64)], z: f64) -> f64 {
    let k = table
        .partition_point(|&(zk, _)| zk <= z)
        .clamp(1, table.len() - 1);
    let ((z0, p0), (z1, p1)) = (table[k - 1], table[k]);
    p0 + (p1 - p0) * (z - z0) / (z1 - z0)
}

#[test]
fn hydrostatic_column_settles_to_rho_g_depth() {
    // Water 1 m deep in a 0.6 × 0.6 m tank at s = 5 cm (h = 2 s), Tait c = 20 m/s (compression
    // at the floor ρgH/(ρ0c²) = 2.5 %), from rest on a lattice.
    let s = 0.05;
    let (width, depth) = (0.6, 1.0);
    let tank = BoxWalls::tank(Vec3::zeros(), Vec3::new(width, width, 2.0), s, depth);
    let points = lattice_block(Vec3::zeros(), Vec3::new(width, width, depth), s);
    let mut particles = Particles::at_rest(points, 1000.0);
    let mut params = FluidParameters::water(s, 20.0);
    params.artificial_viscosity = std::env::var("ALPHA")
        .map(|a| a.parse().unwrap())
        .unwrap_or(0.3);
    let h = params.support_radius;
    let mut solver = Solver::new(
        params,
        NeighbourMethod::CellIndex,
        Vec3::repeat(-0.1),
        Vec3::new(0.7, 0.7, 2.1),
    )
    .unwrap();
    solver.initialise(&mut particles).unwrap();
    let mut time = 0.0;
    let mut peak_energy: f64 = 0.0;
    let mut steps = 0;
    while time < 3.0 {
        let dt = solver.next_dt(&TimeStepping::adaptive(1e-3));
        let stats = solver.step(&mut particles, dt, &tank);
        time += dt;
        steps += 1;
        peak_energy = peak_energy.max(stats.kinetic_energy);
        if steps % 200 == 0 {
            eprintln!(
                "t {time:.3} ke {:.3e} maxv {:.3} drho {:.4}",
                stats.kinetic_energy, stats.max_speed, stats.max_compression
            );
        }
    }
    let table = reference_pressure();
    let mut worst: f64 = 0.0;
    for i in 0..particles.len() {
        let x = particles.position[i];
        let interior = x.x > h && x.x < width - h && x.y > h && x.y < width - h;
        if interior && x.z > 2.0 * h && x.z < depth - 2.0 * h {
            let expected = interpolate(&table, x.z);
            let error = (particles.pressure[i] - expected) / (1000.0 * 9.81 * depth);
            worst = worst.max(error.abs());
            if i % 7 == 0 {
                eprintln!(
                    "z {:.3} p {:.1} ref {:.1}",
                    x.z, particles.pressure[i], expected
                );
            }
        }
    }
    eprintln!(
        "worst {worst} steps {steps} peak {peak_energy} n {}",
        particles.len()
    );
    let on_wall = particles
        .position
        .iter()
        .filter(|x| {
            x.x <= 1e-9 || x.y <= 1e-9 || x.z <= 1e-9 || x.x >= width - 1e-9 || x.y >= width - 1e-9
        })
        .count();
    let zmax = particles.position.iter().map(|x| x.z).fold(0.0, f64::max);
    let mut hist = [0usize; 12];
    let mut rho = [0f64; 12];
    for (x, d) in particles.position.iter().zip(&particles.density) {
        let b = ((x.z / 0.1) as usize).min(11);
        hist[b] += 1;
        rho[b] += d;
    }
    for b in 0..12 {
        eprintln!(
            "layer {b}: {} particles, mean rho {:.1}",
            hist[b],
            rho[b] / hist[b].max(1) as f64
        );
    }
    eprintln!("on wall {on_wall} zmax {zmax}");
    let (mut sz, mut sp, mut szz, mut szp, mut cnt) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut rho_in = 0.0;
    for i in 0..particles.len() {
        let x = particles.position[i];
        if x.x > h
            && x.x < width - h
            && x.y > h
            && x.y < width - h
            && x.z > 2.0 * h
            && x.z < zmax - 2.0 * h
        {
            let p = particles.pressure[i];
            sz += x.z;
            sp += p;
            szz += x.z * x.z;
            szp += x.z * p;
            cnt += 1.0;
            rho_in += particles.density[i];
        }
    }
    let slope = (cnt * szp - sz * sp) / (cnt * szz - sz * sz);
    let icpt = (sp - slope * sz) / cnt;
    eprintln!(
        "slope {slope} (ref -9810) zero at {} n {cnt} rho_in {}",
        -icpt / slope,
        rho_in / cnt
    );
    panic!();
}
