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

#[test]
fn hydrostatic_column_settles_to_rho_g_depth() {
    // Water 1 m deep in a 0.6 × 0.6 m tank at s = 5 cm (h = 2 s, 2 880 particles), Tait
    // c = 20 m/s (compression at the floor ρgH/(ρ0c²) = 2.5 %), released from rest on a
    // lattice; α = 0.3 damps the sloshing so it settles within the 3 s simulated. Pressures are
    // sampled every 20 steps over the last 0.5 s (a time average of the resting state).
    let s = 0.05;
    let (width, depth) = (0.6, 1.0);
    let tank = BoxWalls::tank(Vec3::zeros(), Vec3::new(width, width, 2.0), s, depth);
    let points = lattice_block(Vec3::zeros(), Vec3::new(width, width, depth), s);
    let mut particles = Particles::at_rest(points, 1000.0);
    let mut params = FluidParameters::water(s, 20.0);
    params.artificial_viscosity = 0.3;
    let h = params.support_radius;
    let domain = (Vec3::repeat(-0.1), Vec3::new(0.7, 0.7, 2.1));
    let mut solver = Solver::new(params, NeighbourMethod::CellIndex, domain.0, domain.1).unwrap();
    solver.initialise(&mut particles).unwrap();

    // Depth is measured from the free surface: the top particle + s/2 (a particle stands for a
    // cell of side s centred on it). The surface settles near 0.89 m, not 1 m: without boundary
    // particles the kernels of particles within h of a wall are truncated, so those particles
    // crowd closer to make up their density (55 % of this tank's particles are within h of a
    // side wall). That volume loss belongs to the boundary treatment (collision), not to the
    // solver; the interior must still be hydrostatic.
    // Interior particles are binned by depth in layers of 2 s; each bin's mean pressure is
    // compared with the reference at the bin's mean depth. Single particles are too noisy to
    // compare one by one: dp/dρ = c² makes a 0.1 % density fluctuation 400 Pa, 4 % of ρgH.
    let bins = 8;
    let mut sums = vec![(0.0, 0.0, 0.0); bins]; // (count, Σ depth, Σ p)
    let mut regression = [0.0; 5]; // count, Σ z, Σ p, Σ z², Σ z p
    let mut surface = 0.0;
    let mut sample = |particles: &Particles| {
        surface = particles.position.iter().map(|x| x.z).fold(0.0, f64::max) + 0.5 * s;
        for (x, &p) in particles.position.iter().zip(&particles.pressure) {
            let interior = x.x > h && x.x < width - h && x.y > h && x.y < width - h;
            if interior && x.z > 2.0 * h && x.z < surface - 2.0 * h {
                let below = surface - x.z;
                let bin = ((below - 2.0 * h) / (2.0 * s)) as usize;
                if bin < bins {
                    sums[bin] = (sums[bin].0 + 1.0, sums[bin].1 + below, sums[bin].2 + p);
                }
                for (sum, term) in regression.iter_mut().zip([1.0, x.z, p, x.z * x.z, x.z * p]) {
                    *sum += term;
                }
            }
        }
        surface
    };

    let (mut time, mut steps, mut late, mut peak) = (0.0, 0, 0.0f64, 0.0f64);
    let end = 3.0;
    while time < end {
        let dt = solver.next_dt(&TimeStepping::adaptive(1e-3));
        let stats = solver.step(&mut particles, dt, &tank);
        assert_eq!(stats.removed, 0);
        time += dt;
        steps += 1;
        peak = peak.max(stats.kinetic_energy);
        if time > end - 0.5 {
            late = late.max(stats.kinetic_energy);
            if steps % 20 == 0 {
                let surface = sample(&particles);
                assert!(
                    surface > 0.8 && surface < 1.02,
                    "free surface at {surface} m"
                );
            }
        }
    }
    // Kinetic energy decays: what is left in the last 0.5 s is residual jitter (≈ 0.1 m/s at the
    // walls, where the repulsive walls and the truncated kernels meet), under 2 % of the
    // release's peak.
    assert!(
        late < 0.02 * peak,
        "kinetic energy {late} J late vs peak {peak} J"
    );

    let table = reference_pressure();
    let [count, sz, sp, szz, szp] = regression;
    let slope = (count * szp - sz * sp) / (count * szz - sz * sz);
    let rho_g_h = 1000.0 * 9.81 * depth;
    let mut worst = 0.0f64;
    let mut report = String::new();
    for &(n, sum_depth, sum_p) in sums.iter().filter(|b| b.0 >= 100.0) {
        let (mean_depth, mean_p) = (sum_depth / n, sum_p / n);
        // The reference at the same depth below its own surface (H = 1 m in the file).
        let expected = interpolate(&table, depth - mean_depth);
        worst = worst.max((mean_p - expected).abs() / rho_g_h);
        report += &format!(" {mean_depth:.2} m: {mean_p:.0}/{expected:.0} Pa;");
    }
    eprintln!(
        "hydrostatic: surface {surface:.3} m, {count} samples, dp/dz {slope:.0} Pa/m \
         (exact −9810), worst bin {:.2} % of ρgH;{report}",
        100.0 * worst
    );
    assert!(count > 3000.0, "only {count} interior samples");
    // Tolerances. The discrete equilibrium is dp/dz = −ρ g / M, M the moment of the spiky
    // gradient over the particle arrangement (the factor by which the SPH pressure force
    // under-estimates ∇p): M = 0.956 on a lattice at h = 2 s (src/solver/muller2003.rs) and
    // lower on the disordered arrangement a settled column has, which steepens the profile.
    // Measured with the calibrated particle mass (the fluid at exactly ρ0 at rest): dp/dz
    // −10 940 Pa/m, +11.5 %, i.e. M ≈ 0.90 (with m = ρ0 s³, 1 % denser: +8.6 %). This is the
    // known first-order inconsistency of the uncorrected spiky gradient, not a bug; a kernel
    // gradient correction would remove it. Allowed: 13 % on the slope, 8 % of ρgH per bin; the
    // printed Eq 14 would double both (−19 600 Pa/m).
    assert!((slope / -9810.0 - 1.0).abs() < 0.13, "dp/dz {slope} Pa/m");
    assert!(worst < 0.08, "worst bin error {worst} of ρgH");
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
fn particles_leaving_the_domain_are_removed_and_counted() {
    // Two particles far apart (no neighbours, no gravity): one drifts out through +x within
    // the step, the other stays; a third starts outside and is dropped by initialise.
    let mut particles = Particles::at_rest(
        vec![
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::new(0.95, 0.1, 0.1),
            Vec3::new(2.0, 0.5, 0.5),
        ],
        1000.0,
    );
    particles.velocity[1] = Vec3::new(1.0, 0.0, 0.0);
    let mut params = FluidParameters::water(0.05, 20.0);
    params.gravity = Vec3::zeros();
    let mut solver = Solver::new(
        params,
        NeighbourMethod::CellIndex,
        Vec3::zeros(),
        Vec3::repeat(1.0),
    )
    .unwrap();
    assert_eq!(solver.initialise(&mut particles).unwrap().removed, 1);
    let stats = solver.step(&mut particles, 0.1, &NoCollider);
    assert_eq!((stats.removed, stats.particles), (1, 1));
    assert_eq!(particles.id[0].0, 0);
}

#[test]
fn bad_parameters_name_the_field() {
    let mut params = FluidParameters::water(0.05, 20.0);
    params.rest_density = -1.0;
    let error = Solver::new(
        params,
        NeighbourMethod::CellIndex,
        Vec3::zeros(),
        Vec3::repeat(1.0),
    )
    .err()
    .unwrap();
    assert!(error.to_string().contains("rest_density"), "{error}");
    let mut params = FluidParameters::water(0.05, 20.0);
    params.equation_of_state = EquationOfState::Tait {
        speed_of_sound: 0.0,
        gamma: 7.0,
    };
    let error = Solver::new(
        params,
        NeighbourMethod::CellIndex,
        Vec3::zeros(),
        Vec3::repeat(1.0),
    )
    .err()
    .unwrap();
    assert_eq!(
        error.to_string(),
        "fluid parameter equation_of_state.speed_of_sound: expected a positive number of m/s, got 0"
    );
    // The key budget surfaces through the solver with its context.
    let params = FluidParameters::water(1e-6, 20.0);
    let error = Solver::new(
        params,
        NeighbourMethod::CellIndex,
        Vec3::zeros(),
        Vec3::repeat(1e3),
    )
    .err()
    .unwrap();
    let message = floodsph::cli::chain(&error);
    assert!(
        message.starts_with("neighbour search: cell-index keys do not fit"),
        "{message}"
    );
}
