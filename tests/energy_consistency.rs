//! The pressure force and the density summation are one energy-consistent pair (Monaghan 2005,
//! §3.2; Price 2012, §3.3): on random particles, the pressure's power `Σ m v_i·a_i` plus the rate of
//! the internal energy `Σ m (p_i/ρ_i²) dρ_i/dt` vanishes to round-off when the gradient kernel is
//! the density kernel's gradient, and does not for Müller's poly6/spiky pair (the energy leak
//! that made WCSPH gain 57–126 % on the Martin & Moyce dam break).

mod common;

use glam::Vec3;
use sph::kernels::{CubicSpline, Kernel, Poly6, Spiky, ViscosityKernel, WendlandC2};
use sph::neighbors::{NeighborLists, NeighborSearch, UniformGrid};
use sph::solver::EquationOfState;
use sph::solver::passes::{ForceInputs, ForceScratch, compute_densities, wcsph_accelerations};

/// A jittered lattice block (±15 % of a spacing) with pseudo-random velocities.
fn random_block(spacing: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    common::jittered_block(987654321, 10, spacing, 0.3 * spacing)
}

/// `|Σ m v·a + Σ m (p/ρ²) dρ/dt| / Σ m |v·a|` for density kernel `K` and gradient kernel `G`.
fn energy_residual<K: Kernel, G: Kernel>(density: K, gradient: G) -> f64 {
    let spacing = 0.05f32;
    let h = density.support();
    let (positions, velocities) = random_block(spacing);
    let n = positions.len();
    let mass = 1000.0 * spacing.powi(3);
    let mut lists = NeighborLists::new();
    UniformGrid::new().search(&positions, h, &mut lists);
    let mut densities = vec![0.0; n];
    compute_densities(&positions, &lists, &density, mass, None, &mut densities);
    // Unclamped Tait pressure: positive in the compressed interior, negative at the edges.
    let eos = EquationOfState::Tait {
        stiffness: 2e5,
        exponent: 7.0,
    };
    let terms: Vec<f32> = densities
        .iter()
        .map(|&rho| eos.pressure(rho, 1000.0, false) / (rho * rho))
        .collect();
    let mut accelerations = vec![Vec3::ZERO; n];
    wcsph_accelerations(
        &ForceInputs {
            positions: &positions,
            velocities: &velocities,
            densities: &densities,
            pressure_terms: &terms,
            neighbors: &lists,
            gradient_kernel: gradient,
            viscosity_kernel: ViscosityKernel::new(h),
            mass,
            viscosity: 0.0,
            gravity: Vec3::ZERO,
        },
        &mut ForceScratch::default(),
        &mut accelerations,
    );
    let (mut power, mut scale, mut internal) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        let va = (velocities[i].dot(accelerations[i]) * mass) as f64;
        power += va;
        scale += va.abs();
        // dρ_i/dt of the summation density: Σ_j m (v_i − v_j)·∇W_ij with the density kernel.
        let mut rate = 0.0f64;
        for &j in lists.neighbors(i) {
            let j = j as usize;
            let g = density.gradient(positions[i] - positions[j]);
            rate += ((velocities[i] - velocities[j]).dot(g) * mass) as f64;
        }
        internal += mass as f64 * terms[i] as f64 * rate;
    }
    (power + internal).abs() / scale
}

#[test]
fn consistent_kernel_families_conserve_energy_and_muellers_pair_does_not() {
    let h = 0.1;
    let cubic = energy_residual(CubicSpline::new(h), CubicSpline::new(h));
    let wendland = energy_residual(WendlandC2::new(h), WendlandC2::new(h));
    let mueller = energy_residual(Poly6::new(h), Spiky::new(h));
    eprintln!(
        "relative energy residual: cubic {cubic:.2e}, Wendland C2 {wendland:.2e}, Müller {mueller:.2e}"
    );
    // f32 sums over ~30 neighbours: round-off is ~1e-6 of the power's scale.
    assert!(cubic < 1e-4, "cubic spline pair leaks {cubic}");
    assert!(wendland < 1e-4, "Wendland C2 pair leaks {wendland}");
    // The seed's pair is not a consistent one: its leak is 10⁵–10⁶ × the consistent pairs'
    // round-off (measured 6e-3 of the power's scale here, against 8e-9 and 2e-9).
    assert!(
        mueller > 1e3 * cubic.max(wendland) && mueller > 1e-4,
        "Müller pair residual {mueller} (expected a leak)"
    );
}
