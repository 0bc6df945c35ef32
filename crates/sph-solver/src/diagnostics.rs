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
