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

/// One particle's state as processes exchange it (migration to a new owner, gathering frames and
/// checkpoints): [`ParticleRecord::BYTES`] little-endian bytes, its id, position, velocity,
/// density, pressure and acceleration in that order. A method's per-particle state travels
/// after it ([`encode_state`], [`decode_f32s`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleRecord {
    /// Original index.
    pub id: u32,
    /// Position.
    pub position: Vec3,
    /// Velocity.
    pub velocity: Vec3,
    /// Density.
    pub density: f32,
    /// Pressure.
    pub pressure: f32,
    /// Acceleration.
    pub acceleration: Vec3,
}

impl ParticleRecord {
    /// Bytes of an encoded record.
    pub const BYTES: usize = 48;

    /// Particle `i` of `particles`.
    pub fn of(particles: &Particles, i: usize) -> Self {
        Self {
            id: particles.ids[i],
            position: particles.positions[i],
            velocity: particles.velocities[i],
            density: particles.densities[i],
            pressure: particles.pressures[i],
            acceleration: particles.accelerations[i],
        }
    }

    /// Appends the record's [`ParticleRecord::BYTES`] bytes to `out`.
    pub fn encode(&self, out: &mut Vec<u8>) {
        out.extend(self.id.to_le_bytes());
        let values = self
            .position
            .to_array()
            .into_iter()
            .chain(self.velocity.to_array())
            .chain([self.density, self.pressure])
            .chain(self.acceleration.to_array());
        for v in values {
            out.extend(v.to_le_bytes());
        }
    }

    /// The record at the front of `bytes` (at least [`ParticleRecord::BYTES`] long: bytes this
    /// crate encoded, never user input).
    pub fn decode(bytes: &[u8]) -> Self {
        let word = |k: usize| -> [u8; 4] { std::array::from_fn(|b| bytes[4 * k + b]) };
        let f = |k: usize| f32::from_le_bytes(word(k));
        Self {
            id: u32::from_le_bytes(word(0)),
            position: Vec3::new(f(1), f(2), f(3)),
            velocity: Vec3::new(f(4), f(5), f(6)),
            density: f(7),
            pressure: f(8),
            acceleration: Vec3::new(f(9), f(10), f(11)),
        }
    }
}

impl Particles {
    /// Appends `record` as the last particle.
    pub fn push_record(&mut self, record: &ParticleRecord) {
        self.ids.push(record.id);
        self.positions.push(record.position);
        self.velocities.push(record.velocity);
        self.densities.push(record.density);
        self.pressures.push(record.pressure);
        self.accelerations.push(record.acceleration);
    }

    /// Makes particle `i` the one `record` describes.
    pub fn set_record(&mut self, i: usize, record: &ParticleRecord) {
        self.ids[i] = record.id;
        self.positions[i] = record.position;
        self.velocities[i] = record.velocity;
        self.densities[i] = record.density;
        self.pressures[i] = record.pressure;
        self.accelerations[i] = record.acceleration;
    }
}

/// Appends particle `i`'s values of every per-particle `state` array (`widths[a]` values of
/// array `a`) to `out`, as little-endian f32s.
pub fn encode_state(state: &[Vec<f32>], widths: &[usize], i: usize, out: &mut Vec<u8>) {
    for (array, &w) in state.iter().zip(widths) {
        for v in &array[i * w..(i + 1) * w] {
            out.extend(v.to_le_bytes());
        }
    }
}

/// The little-endian f32s of `bytes` (whole 4-byte words).
pub fn decode_f32s(bytes: &[u8]) -> impl Iterator<Item = f32> + '_ {
    bytes
        .chunks_exact(4)
        .map(|w| f32::from_le_bytes([w[0], w[1], w[2], w[3]]))
}

/// `values[k] ← values[order[k]]` for every `k`.
pub fn permute_vec<T: Copy>(values: &mut Vec<T>, order: &[u32]) {
    debug_assert_eq!(values.len(), order.len());
    let permuted: Vec<T> = order.iter().map(|&i| values[i as usize]).collect();
    *values = permuted;
}
