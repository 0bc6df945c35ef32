//! Particle state as a structure of arrays.

use glam::Vec3;

/// All per-particle state shared by every method, one array per quantity.
///
/// Index `i` of every array is the same particle. `ids[i]` is that particle's original index
/// (its position in the initial state), which survives reordering.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Original index of each particle.
    pub ids: Vec<u32>,
    /// Positions (m).
    pub positions: Vec<Vec3>,
    /// Velocities (m/s), at the same time as the positions.
    pub velocities: Vec<Vec3>,
    /// SPH densities (kg/m³) from the last density pass.
    pub densities: Vec<f32>,
    /// Pressures (Pa) from the last pressure evaluation.
    pub pressures: Vec<f32>,
    /// Accelerations (m/s²) from the last force pass.
    pub accelerations: Vec<Vec3>,
}

impl Particles {
    /// Particles at rest state zero (densities, pressures and accelerations zeroed).
    pub fn new(positions: Vec<Vec3>, velocities: Vec<Vec3>) -> Self {
        let n = positions.len();
        Self {
            ids: (0..n as u32).collect(),
            positions,
            velocities,
            densities: vec![0.0; n],
            pressures: vec![0.0; n],
            accelerations: vec![Vec3::ZERO; n],
        }
    }

    /// Number of particles.
    #[inline]
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no particles.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Reorders every array so that new index `k` holds old particle `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        permute_vec(&mut self.ids, order);
        permute_vec(&mut self.positions, order);
        permute_vec(&mut self.velocities, order);
        permute_vec(&mut self.densities, order);
        permute_vec(&mut self.pressures, order);
        permute_vec(&mut self.accelerations, order);
    }

    /// Keeps only the particles at `indices`, in that order.
    pub fn select(&mut self, indices: &[u32]) {
        fn pick<T: Copy>(values: &mut Vec<T>, indices: &[u32]) {
            *values = indices.iter().map(|&i| values[i as usize]).collect();
        }
        pick(&mut self.ids, indices);
        pick(&mut self.positions, indices);
        pick(&mut self.velocities, indices);
        pick(&mut self.densities, indices);
        pick(&mut self.pressures, indices);
        pick(&mut self.accelerations, indices);
    }

    /// Keeps the first `n` particles.
    pub fn truncate(&mut self, n: usize) {
        self.ids.truncate(n);
        self.positions.truncate(n);
        self.velocities.truncate(n);
        self.densities.truncate(n);
        self.pressures.truncate(n);
        self.accelerations.truncate(n);
    }

    /// Heap bytes held by the arrays (capacity).
    pub fn heap_bytes(&self) -> usize {
        self.ids.capacity() * 4
            + (self.positions.capacity()
                + self.velocities.capacity()
                + self.accelerations.capacity())
                * 12
            + (self.densities.capacity() + self.pressures.capacity()) * 4
    }
}

/// `values[k] ← values[order[k]]` for every `k`.
pub fn permute_vec<T: Copy>(values: &mut Vec<T>, order: &[u32]) {
    debug_assert_eq!(values.len(), order.len());
    let permuted: Vec<T> = order.iter().map(|&i| values[i as usize]).collect();
    *values = permuted;
}
