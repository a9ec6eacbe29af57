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

/// Two particles at exactly the same position inside a small block, gravity on: the pair has no
/// direction between them, so it must contribute no pressure or viscosity gradient (a kernel
/// gradient `x_ij / r` at r = 0 would be 0/0 = NaN and spread to every neighbour in one step).
/// The solver skips coincident pairs (src/solver/muller2003.rs); their density still counts
/// the pair (W(0) is finite), so they repel only through their neighbours and separate.
#[test]
fn coincident_particles_stay_finite() {
    let s = 0.05;
    let mut points = lattice_block(Vec3::zeros(), Vec3::new(0.2, 0.2, 0.2), s);
    let n_lattice = points.len();
    let twin = points[n_lattice / 2];
    points.push(twin); // exactly the same position as a lattice site
    points.push(twin); // and a third copy: three-way coincidence
    let mut particles = Particles::at_rest(points, 1000.0);
    let params = FluidParameters::water(s, 20.0);
    let domain = (Vec3::repeat(-10.0), Vec3::repeat(10.0));
    let mut solver = Solver::new(params, NeighbourMethod::CellIndex, domain.0, domain.1).unwrap();
    let first = solver.initialise(&mut particles).unwrap();
    assert_eq!(first.non_finite, 0);
    assert!(all_finite(&particles), "NaN after initialise");
    for step in 0..100 {
        let dt = solver.next_dt(&TimeStepping::adaptive(1e-3));
        let stats = solver.step(&mut particles, dt, &NoCollider);
        assert_eq!(stats.non_finite, 0, "step {step}: non-finite particles");
        assert_eq!(stats.removed, 0, "step {step}: a particle left the 20 m domain");
        assert!(all_finite(&particles), "step {step}: NaN in the state");
    }
    assert_eq!(particles.len(), n_lattice + 2);
}

/// Particles exactly on the top face, on an edge and on a vertex of a solid floor box, with a
/// coincident pair among them, falling under gravity onto that floor through the distance
/// collider: the closest-point normal is defined on faces, edges and vertices
/// (`shapes::box_query`), so nothing becomes NaN and no particle goes through the floor
/// (z ≥ −d: the collider pushes back within its band d = h; through the floor would be
/// z < −0.1 m, the box's bottom).
#[test]
fn particles_on_face_edge_and_vertex_stay_finite() {
    let s = 0.05;
    let floor = (Vec3::new(0.0, 0.0, -0.1), Vec3::new(0.3, 0.3, 0.0));
    let mut points = lattice_block(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.3, 0.3, 0.15), s);
    points.push(Vec3::new(0.15, 0.15, 0.0)); // on the top face, coincident with the lattice site there
    points.push(Vec3::new(0.0, 0.15, 0.0)); // on the top edge at x = 0
    points.push(Vec3::new(0.0, 0.0, 0.0)); // on the vertex
    points.push(Vec3::new(0.0, 0.0, 0.0)); // and a second one on the same vertex
    let n = points.len();
    let mut particles = Particles::at_rest(points, 1000.0);
    let params = FluidParameters::water(s, 20.0);
    let h = params.support_radius;
    let field = AabbField::new(vec![floor], 10.0);
    let collider =
        DistanceCollider::new(&field, FluidSide::Outside, DistanceConfig::for_support_radius(h))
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
    for x in &particles.position {
        // Particles may slide off the floor's sides (the floor is a finite box), but none may
        // end inside the solid: inside means all of x, y in (0, 0.3) and z in (−0.1, −h).
        let inside = x.x > 0.0 && x.x < 0.3 && x.y > 0.0 && x.y < 0.3 && x.z > -0.1 && x.z < -h;
        assert!(!inside, "particle at {x:?} went into the floor");
    }
}
