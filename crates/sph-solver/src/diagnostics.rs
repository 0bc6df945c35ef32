//! Measurements on a particle state that validation tests and tools share, so that every
//! comparison with an experiment reads the simulation the same way.

use glam::Vec3;

/// Fraction of particles behind the surge front: the 99.8th percentile of x, so that a few
/// particles of spray ahead of the bulk do not count as the front.
pub const SURGE_FRONT_PERCENTILE: f64 = 0.998;

/// The surge front of a dam break running along +x (Martin & Moyce 1952): the
/// [`SURGE_FRONT_PERCENTILE`] of the particles' x plus half a `spacing` (a particle centre lies
/// half a spacing inside the fluid's edge). `None` for an empty slice.
///
/// ```
/// use glam::Vec3;
/// let positions: Vec<Vec3> = (0..1000).map(|i| Vec3::new(i as f32 * 0.001, 0.0, 0.0)).collect();
/// let front = sph_solver::diagnostics::surge_front(&positions, 0.002).unwrap();
/// assert!((front - (0.998 + 0.001)).abs() < 1e-6);
/// ```
pub fn surge_front(positions: &[Vec3], spacing: f32) -> Option<f64> {
    if positions.is_empty() {
        return None;
    }
    let mut xs: Vec<f32> = positions.iter().map(|p| p.x).collect();
    xs.sort_by(f32::total_cmp);
    let index = ((xs.len() as f64 * SURGE_FRONT_PERCENTILE) as usize).min(xs.len() - 1);
    Some(xs[index] as f64 + spacing as f64 / 2.0)
}

/// The height of a resting column of `particles` of `mass` at `rest_density` over a floor of
/// `floor_area`: where its free surface is when the fluid is incompressible.
pub fn column_height(particles: usize, mass: f32, rest_density: f32, floor_area: f64) -> f64 {
    particles as f64 * mass as f64 / (rest_density as f64 * floor_area)
}

/// A least-squares fit of the pressure against height in the interior of a resting column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydrostaticFit {
    /// `−dp/dy / (ρ0 |g|)`: 1 is exact hydrostatics.
    pub slope_ratio: f64,
    /// The height where the fitted pressure is zero (m): the free surface the pressure implies.
    pub zero_pressure_height: f64,
    /// Particles in the fit.
    pub particles: usize,
}

/// Fits `p = a + b y` over the particles of a column resting on the floor of `container` (gravity
/// along −y) that are farther than `margin` from every wall and more than `margin` below the
/// free `surface`: the interior, where no boundary term acts on a particle's neighbourhood.
/// `None` with fewer than 8 such particles.
pub fn hydrostatic_fit(
    positions: &[Vec3],
    pressures: &[f32],
    container: &crate::BoxContainer,
    surface: f64,
    margin: f32,
    rest_density: f32,
    gravity: f32,
) -> Option<HydrostaticFit> {
    let (lo, hi) = (container.min + margin, container.max - margin);
    let (mut n, mut sy, mut sp, mut syy, mut syp) = (0usize, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (x, &p) in positions.iter().zip(pressures) {
        let inside = x.x > lo.x && x.x < hi.x && x.z > lo.z && x.z < hi.z && x.y > lo.y;
        if inside && (x.y as f64) < surface - margin as f64 {
            let (y, p) = (x.y as f64, p as f64);
            n += 1;
            sy += y;
            sp += p;
            syy += y * y;
            syp += y * p;
        }
    }
    if n < 8 {
        return None;
    }
    let count = n as f64;
    let slope = (count * syp - sy * sp) / (count * syy - sy * sy);
    let intercept = (sp - slope * sy) / count;
    Some(HydrostaticFit {
        slope_ratio: -slope / (rest_density as f64 * gravity as f64),
        zero_pressure_height: -intercept / slope,
        particles: n,
    })
}

/// The densities that `method`'s pressure force divides by, for [`wall_pressure_force`]: the
/// particles' own `densities`, or `rest_density` for every particle where the method's force
/// has ρ0 in its denominators ([`crate::Method::pressure_force_divides_by_rest_density`]).
/// Read with the particles' own densities, PCISPH's and PBF's wall force came out short by
/// about twice the compression of the layers next to the walls: on the resting tank 1.2–1.6 %
/// of the weight with PBF's default 4 iterations (docs/validation.md, "The floor force of
/// PCISPH and PBF").
pub fn pressure_force_densities(
    method: crate::Method,
    rest_density: f32,
    densities: &[f32],
) -> std::borrow::Cow<'_, [f32]> {
    if method.pressure_force_divides_by_rest_density() {
        std::borrow::Cow::Owned(vec![rest_density; densities.len()])
    } else {
        std::borrow::Cow::Borrowed(densities)
    }
}

/// The force the fluid's pressure exerts on the solids: the reaction `−Σ_i m a_i` of the wall
/// pressure acceleration every method applies ([`crate::WallBoundary::pressure_acceleration`],
/// `−(p_i/ρ_i²) ∇ρ_b` per unit mass, plus [`crate::WallBoundary::load_acceleration`] when the
/// walls extrapolate their pressure) (N), read from the pressures and densities a method
/// reports, with `densities` those the method's pressure force divides by
/// ([`pressure_force_densities`]). On a fluid at rest it must balance the weight: a missing or
/// doubled boundary term shows here. The wall load reads `filtered` (the method's [`crate::Simulation::filtered_wall_pressures`],
/// in the same order), or the reported pressure in its place when `None`. Summed in order in `f64`.
pub fn wall_pressure_force(
    positions: &[Vec3],
    pressures: &[f32],
    filtered: Option<&[f32]>,
    densities: &[f32],
    mass: f32,
    walls: &crate::WallBoundary,
) -> glam::DVec3 {
    positions
        .iter()
        .zip(pressures)
        .zip(densities)
        .enumerate()
        .fold(glam::DVec3::ZERO, |sum, (i, ((x, &p), &rho))| {
            let sample = walls.sample(*x);
            let load = filtered.map_or(p, |f| f[i]);
            let acceleration = walls.pressure_acceleration(&sample, p, rho)
                + walls.load_acceleration(&sample, load, rho);
            sum - acceleration.as_dvec3() * mass as f64
        })
}
