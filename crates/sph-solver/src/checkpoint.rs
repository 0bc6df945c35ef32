//! Checkpoints: everything needed to continue a [`Simulation`] bit for bit, in a small versioned
//! binary format.
//!
//! A [`Checkpoint`] holds the step count, the time, the speed limit, the last step's statistics
//! (the adaptive step reads them), the full particle state in storage order (with the ids that
//! map it to the original order) and the method's persistent per-particle state
//! ([`crate::PressureSolver::save_state`]), plus free `metadata` key/value pairs for the caller
//! (the CLI stores the scene text and its options there). The configuration itself is not
//! stored: the caller rebuilds it the way it built it the first time and passes it to
//! [`Simulation::resume`].
//!
//! # Format (version 2, all integers and floats little-endian)
//!
//! ```text
//! magic    8 bytes  "SPHCKPT\n"
//! version  u32      CHECKPOINT_VERSION
//! length   u64      bytes of payload that follow
//! checksum u64      FNV-1a 64 of the payload
//! payload:
//!   metadata   u32 count, then per pair: key (u32 length + UTF-8), value (u64 length + UTF-8)
//!   method     u32 length + UTF-8 (the solver's name)
//!   steps u64, time f64, speed_limit f32, initial_energy f64, energy_datum_offset f64
//!              (the last two since version 2)
//!   last stats step u64, time f64, dt f32, max_speed f32, cfl f32, density_error_mean f32,
//!              density_error_max f32, kinetic_energy f64, potential_energy f64,
//!              momentum 3 × f64, mean_neighbors f32, solver_iterations u32
//!   particles  n u64, then ids n × u32, positions 3n × f32, velocities 3n × f32,
//!              densities n × f32, pressures n × f32, accelerations 3n × f32
//!   method state u32 count, then per array: u64 length + that many f32
//! ```

use crate::methods::new_solver;
use crate::simulation::{StageTimings, validate_config};
use crate::{ConfigError, Particles, Simulation, SolverConfig, StepStats};
use glam::{DVec3, Vec3};
use sph_kernels::MuellerKernels;
use sph_neighbors::{BruteForce, NeighborLists, NeighborSearch, UniformGrid};

/// The version of the checkpoint format this build writes and reads.
pub const CHECKPOINT_VERSION: u32 = 2;

const MAGIC: &[u8; 8] = b"SPHCKPT\n";
const HEADER: usize = 8 + 4 + 8 + 8;

/// A checkpoint file that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    /// The file does not start with the checkpoint magic.
    #[error("not an sph checkpoint (no `SPHCKPT` header)")]
    BadMagic,
    /// Written by another version of the format.
    #[error("checkpoint format version {found}, this build reads version {CHECKPOINT_VERSION}")]
    UnsupportedVersion {
        /// The file's version.
        found: u32,
    },
    /// The payload is shorter or longer than the header says (a truncated file).
    #[error("checkpoint is {found} bytes long, its header says {expected} (truncated?)")]
    Length {
        /// Bytes the header announces (header included).
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// The payload does not match its checksum.
    #[error("checkpoint checksum mismatch (the file is corrupt)")]
    Checksum,
    /// The payload ends in the middle of a field or holds an impossible value.
    #[error("checkpoint is malformed: {0}")]
    Malformed(String),
}

/// Everything needed to continue a simulation exactly where it was (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Free key/value pairs for the caller (not read by the solver).
    pub metadata: Vec<(String, String)>,
    /// The pressure solver's name ([`crate::Method::name`]); resuming checks it.
    pub method: String,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time (s).
    pub time: f64,
    /// The blow-up speed limit in force (derived from the initial state, so it is kept).
    pub speed_limit: f32,
    /// The initial kinetic + potential energy the energy-growth check compares with (J).
    pub initial_energy: f64,
    /// `M g·x_datum` (J) of that check: potential energy from its datum (fixed at the start).
    pub energy_datum_offset: f64,
    /// Statistics of the last step (the adaptive step size is computed from them).
    pub last_stats: StepStats,
    /// The particles in storage order, with their ids.
    pub particles: Particles,
    /// The method's persistent per-particle state ([`crate::PressureSolver::save_state`]).
    pub method_state: Vec<Vec<f32>>,
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        hash ^= b as u64;
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

struct Writer(Vec<u8>);

impl Writer {
    fn u32(&mut self, x: u32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f32(&mut self, x: f32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn short_str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.0.extend_from_slice(s.as_bytes());
    }
    fn long_str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.0.extend_from_slice(s.as_bytes());
    }
    fn vec3s(&mut self, v: &[Vec3]) {
        for x in v {
            for c in x.to_array() {
                self.f32(c);
            }
        }
    }
    fn f32s(&mut self, v: &[f32]) {
        for &x in v {
            self.f32(x);
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// The next `len` bytes; fails (before anything is allocated) if fewer remain.
    fn take(&mut self, len: u64, what: &str) -> Result<&'a [u8], CheckpointError> {
        let left = (self.bytes.len() - self.at) as u64;
        if len > left {
            return Err(CheckpointError::Malformed(format!(
                "{what} needs {len} bytes at offset {}, only {left} remain",
                HEADER + self.at
            )));
        }
        let out = &self.bytes[self.at..self.at + len as usize];
        self.at += len as usize;
        Ok(out)
    }
    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], CheckpointError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N as u64, what)?);
        Ok(out)
    }
    fn u32(&mut self, what: &str) -> Result<u32, CheckpointError> {
        self.array(what).map(u32::from_le_bytes)
    }
    fn u64(&mut self, what: &str) -> Result<u64, CheckpointError> {
        self.array(what).map(u64::from_le_bytes)
    }
    fn f32(&mut self, what: &str) -> Result<f32, CheckpointError> {
        self.array(what).map(f32::from_le_bytes)
    }
    fn f64(&mut self, what: &str) -> Result<f64, CheckpointError> {
        self.array(what).map(f64::from_le_bytes)
    }
    fn string(&mut self, len: u64, what: &str) -> Result<String, CheckpointError> {
        let bytes = self.take(len, what)?;
        String::from_utf8(bytes.to_vec())
            .map_err(|_| CheckpointError::Malformed(format!("{what} is not UTF-8")))
    }
    fn short_str(&mut self, what: &str) -> Result<String, CheckpointError> {
        let len = self.u32(what)? as u64;
        self.string(len, what)
    }
    fn long_str(&mut self, what: &str) -> Result<String, CheckpointError> {
        let len = self.u64(what)?;
        self.string(len, what)
    }
    fn f32s(&mut self, count: u64, what: &str) -> Result<Vec<f32>, CheckpointError> {
        let bytes = self.take(count.saturating_mul(4), what)?;
        Ok(bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
    fn vec3s(&mut self, count: u64, what: &str) -> Result<Vec<Vec3>, CheckpointError> {
        let flat = self.f32s(count.saturating_mul(3), what)?;
        Ok(flat
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect())
    }
}

impl Checkpoint {
    /// The value of a metadata key, if present.
    pub fn metadata(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Encodes the checkpoint in the format of the module docs.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.u32(self.metadata.len() as u32);
        for (key, value) in &self.metadata {
            w.short_str(key);
            w.long_str(value);
        }
        w.short_str(&self.method);
        w.u64(self.steps);
        w.f64(self.time);
        w.f32(self.speed_limit);
        w.f64(self.initial_energy);
        w.f64(self.energy_datum_offset);
        let s = &self.last_stats;
        w.u64(s.step);
        w.f64(s.time);
        for x in [
            s.dt,
            s.max_speed,
            s.cfl,
            s.density_error_mean,
            s.density_error_max,
        ] {
            w.f32(x);
        }
        for x in [
            s.kinetic_energy,
            s.potential_energy,
            s.momentum.x,
            s.momentum.y,
            s.momentum.z,
        ] {
            w.f64(x);
        }
        w.f32(s.mean_neighbors);
        w.u32(s.solver_iterations);
        let p = &self.particles;
        w.u64(p.len() as u64);
        for &id in &p.ids {
            w.u32(id);
        }
        w.vec3s(&p.positions);
        w.vec3s(&p.velocities);
        w.f32s(&p.densities);
        w.f32s(&p.pressures);
        w.vec3s(&p.accelerations);
        w.u32(self.method_state.len() as u32);
        for array in &self.method_state {
            w.u64(array.len() as u64);
            w.f32s(array);
        }
        let payload = w.0;
        let mut out = Vec::with_capacity(HEADER + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Decodes a checkpoint, checking the magic, version, length and checksum.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CheckpointError> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(CheckpointError::BadMagic);
        }
        if bytes.len() < HEADER {
            return Err(CheckpointError::Length {
                expected: HEADER as u64,
                found: bytes.len() as u64,
            });
        }
        let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap_or([0; 8]));
        let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or([0; 4]));
        if version != CHECKPOINT_VERSION {
            return Err(CheckpointError::UnsupportedVersion { found: version });
        }
        let length = word(12);
        let expected = length.saturating_add(HEADER as u64);
        if expected != bytes.len() as u64 {
            return Err(CheckpointError::Length {
                expected,
                found: bytes.len() as u64,
            });
        }
        let payload = &bytes[HEADER..];
        if fnv1a(payload) != word(20) {
            return Err(CheckpointError::Checksum);
        }
        let mut r = Reader {
            bytes: payload,
            at: 0,
        };
        let pairs = r.u32("metadata count")?;
        let mut metadata = Vec::new();
        for _ in 0..pairs {
            let key = r.short_str("metadata key")?;
            let value = r.long_str("metadata value")?;
            metadata.push((key, value));
        }
        let method = r.short_str("method name")?;
        let steps = r.u64("steps")?;
        let time = r.f64("time")?;
        let speed_limit = r.f32("speed limit")?;
        let initial_energy = r.f64("initial energy")?;
        let energy_datum_offset = r.f64("energy datum")?;
        let last_stats = StepStats {
            step: r.u64("stats")?,
            time: r.f64("stats")?,
            dt: r.f32("stats")?,
            max_speed: r.f32("stats")?,
            cfl: r.f32("stats")?,
            density_error_mean: r.f32("stats")?,
            density_error_max: r.f32("stats")?,
            kinetic_energy: r.f64("stats")?,
            potential_energy: r.f64("stats")?,
            momentum: DVec3::new(r.f64("stats")?, r.f64("stats")?, r.f64("stats")?),
            mean_neighbors: r.f32("stats")?,
            solver_iterations: r.u32("stats")?,
        };
        let n = r.u64("particle count")?;
        let ids = r
            .take(n.saturating_mul(4), "ids")?
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let particles = Particles {
            ids,
            positions: r.vec3s(n, "positions")?,
            velocities: r.vec3s(n, "velocities")?,
            densities: r.f32s(n, "densities")?,
            pressures: r.f32s(n, "pressures")?,
            accelerations: r.vec3s(n, "accelerations")?,
        };
        let arrays = r.u32("method state count")?;
        let mut method_state = Vec::new();
        for _ in 0..arrays {
            let len = r.u64("method state length")?;
            method_state.push(r.f32s(len, "method state")?);
        }
        if r.at != payload.len() {
            return Err(CheckpointError::Malformed(format!(
                "{} bytes left over after the method state",
                payload.len() - r.at
            )));
        }
        Ok(Self {
            metadata,
            method,
            steps,
            time,
            speed_limit,
            initial_energy,
            energy_datum_offset,
            last_stats,
            particles,
            method_state,
        })
    }
}

fn invalid(reason: impl Into<String>) -> ConfigError {
    ConfigError::InvalidCheckpoint {
        reason: reason.into(),
    }
}

impl Simulation {
    /// Everything needed to continue this simulation exactly (with empty `metadata`).
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            metadata: Vec::new(),
            method: self.solver.name().to_owned(),
            steps: self.steps,
            time: self.time,
            speed_limit: self.speed_limit,
            initial_energy: self.initial_energy,
            energy_datum_offset: self.energy_datum_offset,
            last_stats: self.last,
            particles: self.particles.clone(),
            method_state: self.solver.save_state(),
        }
    }

    /// [`Simulation::checkpoint`] of the whole fluid, on every process: each process's owned
    /// particles and their method state, gathered in id order (collective in a distributed
    /// run). Since nothing computed depends on storage order, it resumes bit for bit, in one
    /// process ([`Simulation::resume`]) or on any number ([`Simulation::resume_part`]).
    pub fn gathered_checkpoint(&mut self) -> Checkpoint {
        let mut checkpoint = self.checkpoint();
        let Some(domain) = self.domain.as_mut() else {
            return checkpoint;
        };
        let local = self.particles.len();
        let owned = self.owned;
        let state = &checkpoint.method_state;
        let widths: Vec<usize> = state
            .iter()
            .map(|a| a.len().checked_div(local).unwrap_or(0))
            .collect();
        let mut bytes = Vec::new();
        for k in 0..owned {
            crate::ParticleRecord::of(&self.particles, k).encode(&mut bytes);
            crate::encode_state(state, &widths, k, &mut bytes);
        }
        let mut widths_bytes = Vec::new();
        for &w in &widths {
            widths_bytes.extend((w as u32).to_le_bytes());
        }
        // A process that owns nothing knows no widths: take the largest (they agree otherwise).
        let all_widths = domain.all_gather(widths_bytes);
        let widths: Vec<usize> = (0..widths.len())
            .map(|a| {
                all_widths
                    .iter()
                    .map(|b| u32::from_le_bytes(std::array::from_fn(|i| b[4 * a + i])) as usize)
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let n = self.global_count as usize;
        let mut particles = Particles::new(vec![glam::Vec3::ZERO; n], vec![glam::Vec3::ZERO; n]);
        let mut method_state: Vec<Vec<f32>> = widths.iter().map(|&w| vec![0.0; w * n]).collect();
        let record = crate::ParticleRecord::BYTES + 4 * widths.iter().sum::<usize>();
        for part in domain.all_gather(bytes) {
            for r in part.chunks_exact(record) {
                let particle = crate::ParticleRecord::decode(r);
                let id = particle.id as usize;
                particles.set_record(id, &particle);
                let mut values = crate::decode_f32s(&r[crate::ParticleRecord::BYTES..]);
                for (array, &w) in method_state.iter_mut().zip(&widths) {
                    for (slot, v) in array[id * w..(id + 1) * w].iter_mut().zip(&mut values) {
                        *slot = v;
                    }
                }
            }
        }
        checkpoint.particles = particles;
        checkpoint.method_state = method_state;
        checkpoint
    }

    /// This process's part of the fluid a checkpoint holds (of one process, or gathered with
    /// [`Simulation::gathered_checkpoint`]), on `domain`'s processes, which may be more or
    /// fewer than the run had: every process reads the same checkpoint and keeps every
    /// `ranks`-th particle with its method state (the first step moves each to its owner).
    /// Stepping the parts gives bit for bit what the original run would have. Collective.
    pub fn resume_part(
        config: SolverConfig,
        checkpoint: Checkpoint,
        mut domain: Box<dyn crate::Domain>,
    ) -> Result<Self, ConfigError> {
        let mut solver =
            crate::domain::agree(&mut Some(&mut *domain), Self::checked(&config, &checkpoint))?;
        let (rank, ranks) = (domain.rank(), domain.ranks());
        let n = checkpoint.particles.len();
        let mine: Vec<u32> = (0..n as u32)
            .filter(|k| *k as usize % ranks == rank)
            .collect();
        let mut particles = checkpoint.particles;
        particles.select(&mine);
        let state: Vec<Vec<f32>> = checkpoint
            .method_state
            .iter()
            .map(|array| {
                let w = array.len().checked_div(n).unwrap_or(0);
                mine.iter()
                    .flat_map(|&k| array[k as usize * w..(k as usize + 1) * w].iter().copied())
                    .collect()
            })
            .collect();
        solver.restore_state(state, mine.len()).map_err(invalid)?;
        let mut simulation = Self::restored(config, solver, particles, &checkpoint.last_stats);
        simulation.steps = checkpoint.steps;
        simulation.time = checkpoint.time;
        simulation.speed_limit = checkpoint.speed_limit;
        simulation.initial_energy = checkpoint.initial_energy;
        simulation.energy_datum_offset = checkpoint.energy_datum_offset;
        simulation.global_count = n as u64;
        simulation.domain = Some(domain);
        let dt = simulation.config.time_step;
        simulation.distribute(false, dt);
        simulation.search_neighbors();
        Ok(simulation)
    }

    /// The simulation a [`Simulation::checkpoint`] was taken of, ready to take its next step,
    /// given the same `config`: stepping it gives bit for bit what stepping the original would
    /// have. Refuses a checkpoint of another method, with inconsistent arrays, or whose ids are
    /// not a permutation of `0..n`.
    pub fn resume(config: SolverConfig, checkpoint: Checkpoint) -> Result<Self, ConfigError> {
        let mut solver = Self::checked(&config, &checkpoint)?;
        let n = checkpoint.particles.len();
        solver
            .restore_state(checkpoint.method_state, n)
            .map_err(invalid)?;
        let mut simulation =
            Self::restored(config, solver, checkpoint.particles, &checkpoint.last_stats);
        simulation.steps = checkpoint.steps;
        simulation.time = checkpoint.time;
        simulation.speed_limit = checkpoint.speed_limit;
        simulation.initial_energy = checkpoint.initial_energy;
        simulation.energy_datum_offset = checkpoint.energy_datum_offset;
        // Lists for the current positions, so that `neighbors()` describes the state (the next
        // step searches again before using them).
        simulation.search_neighbors();
        Ok(simulation)
    }

    /// The method for `config`, once `checkpoint` is found consistent with it.
    fn checked(
        config: &SolverConfig,
        checkpoint: &Checkpoint,
    ) -> Result<Box<dyn crate::PressureSolver>, ConfigError> {
        validate_config(config)?;
        let solver = new_solver(config);
        if solver.name() != checkpoint.method {
            return Err(invalid(format!(
                "it was taken with the {} method, the configuration asks for {}",
                checkpoint.method,
                solver.name()
            )));
        }
        let p = &checkpoint.particles;
        let n = p.len();
        if n == 0 {
            return Err(ConfigError::NoParticles);
        }
        for (name, len) in [
            ("ids", p.ids.len()),
            ("velocities", p.velocities.len()),
            ("densities", p.densities.len()),
            ("pressures", p.pressures.len()),
            ("accelerations", p.accelerations.len()),
        ] {
            if len != n {
                return Err(invalid(format!("{n} positions but {len} {name}")));
            }
        }
        let mut seen = vec![false; n];
        for &id in &p.ids {
            match seen.get_mut(id as usize) {
                Some(s) if !*s => *s = true,
                _ => return Err(invalid(format!("particle id {id} is repeated or ≥ {n}"))),
            }
        }
        for (index, x) in p.positions.iter().enumerate() {
            if !x.is_finite() {
                return Err(ConfigError::NonFiniteParticle {
                    index,
                    quantity: "position",
                    value: *x,
                });
            }
        }
        // The state's shape, against a scratch method (the real one is restored by the caller).
        new_solver(config)
            .restore_state(checkpoint.method_state.clone(), n)
            .map_err(invalid)?;
        Ok(solver)
    }

    /// A simulation of `particles` with `solver`'s restored state, at rest otherwise (the
    /// caller sets the clock and energies).
    fn restored(
        config: SolverConfig,
        solver: Box<dyn crate::PressureSolver>,
        p: Particles,
        last: &crate::StepStats,
    ) -> Self {
        let n = p.len();
        let search: Box<dyn NeighborSearch> = match config.neighbor_search {
            crate::NeighborAlgorithm::Grid => {
                Box::new(UniformGrid::new().anchored(crate::simulation::grid_anchor(&config)))
            }
            crate::NeighborAlgorithm::AllPairs => Box::new(BruteForce),
        };
        Self {
            kernels: MuellerKernels::new(config.support_radius),
            solver,
            particles: p,
            search,
            neighbors: NeighborLists::new(),
            steps: 0,
            time: 0.0,
            speed_limit: 0.0,
            initial_energy: 0.0,
            energy_datum_offset: 0.0,
            last: *last,
            timings: StageTimings::default(),
            order: Vec::new(),
            domain: None,
            owned: n,
            global_count: n as u64,
            // A checkpoint is taken between steps, so after any settling before the start.
            settle_pending: false,
            config,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BoxContainer, Integrator, Method};

    fn simulation(method: Method, integrator: Integrator) -> Simulation {
        simulation_with(method, integrator, crate::WallPressure::Akinci)
    }

    fn simulation_with(
        method: Method,
        integrator: Integrator,
        wall_pressure: crate::WallPressure,
    ) -> Simulation {
        let mut config = SolverConfig::paper();
        if wall_pressure != crate::WallPressure::Akinci {
            config.wall_model = crate::WallModel::DensityMap;
            config.wall_pressure = wall_pressure;
        }
        config.clamp_negative_pressure = true;
        config.method = method;
        config.integrator = integrator;
        config.container = Some(BoxContainer {
            restitution: 0.3,
            ..BoxContainer::new(Vec3::ZERO, Vec3::splat(3.0))
        });
        config.reorder_every = 7;
        let s = (config.particle_mass / config.rest_density).cbrt();
        let mut positions = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                for k in 0..6 {
                    positions.push(Vec3::splat(0.5) + Vec3::new(i as f32, j as f32, k as f32) * s);
                }
            }
        }
        let velocities = vec![Vec3::new(0.3, 0.0, 0.0); positions.len()];
        Simulation::new(config, positions, velocities).unwrap()
    }

    #[test]
    fn resumed_simulations_continue_bit_for_bit() {
        for (method, integrator, wall_pressure) in [
            (Method::Wcsph, Integrator::LeapFrog),
            (Method::Wcsph, Integrator::ForwardEuler),
            (Method::Dfsph, Integrator::SymplecticEuler),
            (Method::Pcisph, Integrator::SymplecticEuler),
            (Method::Pbf, Integrator::SymplecticEuler),
        ]
        .into_iter()
        .map(|(m, i)| (m, i, crate::WallPressure::Akinci))
        .chain(
            // The extrapolated wall pressure's filtered pressure is method state too.
            [Method::Wcsph, Method::Pcisph, Method::Dfsph].map(|m| {
                (
                    m,
                    Integrator::SymplecticEuler,
                    crate::WallPressure::Extrapolated { filter_time: 0.05 },
                )
            }),
        ) {
            let mut a = simulation_with(method, integrator, wall_pressure);
            for _ in 0..10 {
                let _ = a.step();
            }
            let mut checkpoint = a.checkpoint();
            checkpoint.metadata.push(("scene".into(), "a\nb".into()));
            let bytes = checkpoint.to_bytes();
            let read = Checkpoint::from_bytes(&bytes).unwrap();
            assert_eq!(read.metadata("scene"), Some("a\nb"));
            assert_eq!(read.particles, checkpoint.particles);
            let extrapolated = wall_pressure != crate::WallPressure::Akinci;
            assert_eq!(a.filtered_wall_pressures().is_some(), extrapolated);
            let mut b = Simulation::resume(a.config().clone(), read).unwrap();
            for _ in 0..12 {
                let (sa, sb) = (a.step(), b.step());
                assert_eq!(sa, sb, "{method:?} {integrator:?} {wall_pressure:?}");
            }
            assert_eq!(
                a.particles(),
                b.particles(),
                "{method:?} {integrator:?} {wall_pressure:?}"
            );
            assert_eq!(a.filtered_wall_pressures(), b.filtered_wall_pressures());
            assert_eq!(a.time().to_bits(), b.time().to_bits());
        }
    }

    #[test]
    fn damaged_checkpoints_are_refused() {
        let sim = simulation(Method::Wcsph, Integrator::LeapFrog);
        let bytes = sim.checkpoint().to_bytes();
        assert_eq!(
            Checkpoint::from_bytes(b"not a checkpoint"),
            Err(CheckpointError::BadMagic)
        );
        assert!(matches!(
            Checkpoint::from_bytes(&bytes[..bytes.len() - 5]),
            Err(CheckpointError::Length { .. })
        ));
        let mut flipped = bytes.clone();
        let last = flipped.len() - 1;
        flipped[last] ^= 1;
        assert_eq!(
            Checkpoint::from_bytes(&flipped),
            Err(CheckpointError::Checksum)
        );
        let mut version = bytes.clone();
        version[8] = 99;
        assert!(matches!(
            Checkpoint::from_bytes(&version),
            Err(CheckpointError::UnsupportedVersion { found: 99 })
        ));
        // Another method's configuration does not take this checkpoint.
        let mut config = sim.config().clone();
        config.method = Method::Dfsph;
        let error = Simulation::resume(config, sim.checkpoint()).unwrap_err();
        assert!(error.to_string().contains("wcsph"), "{error}");
        // Ids that are not a permutation are refused rather than panicking later.
        let mut broken = sim.checkpoint();
        broken.particles.ids[0] = broken.particles.ids[1];
        assert!(Simulation::resume(sim.config().clone(), broken).is_err());
    }
}
