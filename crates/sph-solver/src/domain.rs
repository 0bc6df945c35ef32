//! The hook a distributed run plugs into: a [`Domain`] is this process's share of the fluid.
//!
//! The solver stays free of any message passing: a distributed layer (the `sph-distributed`
//! crate) implements [`Domain`] and hands it to [`crate::Simulation::new_part`]. Each process
//! then holds the particles it *owns* followed by *ghosts*, copies of other processes' particles
//! within one support radius of its own. Every pass runs on all of them; the ghosts' results are
//! never used, and wherever a pass reads a neighbour's field computed in this step the method
//! first calls [`Domain::refresh`] to copy the owners' values onto the ghosts.
//!
//! Results do not depend on how the particles are split because nothing in a step depends on
//! where a particle is stored: neighbour lists come in the order of an anchored grid's cells and
//! the particles' ids ([`sph_neighbors::NeighborSearch::search_keyed`]); sums over particles are
//! exact ([`crate::passes::FixedSum`]), and reductions over processes add or compare their exact
//! partial results. A run on any number of processes is bit-identical to one process.

use crate::passes::FixedSum;
use crate::{BlowUpCause, ConfigError, Particles};
use glam::Vec3;

/// A per-particle field that [`Domain::refresh`] copies from owners to ghosts.
#[derive(Debug)]
pub enum Field<'a> {
    /// One `f32` per particle.
    Scalars(&'a mut [f32]),
    /// One vector per particle.
    Vectors(&'a mut [Vec3]),
}

/// This process's share of a distributed fluid.
///
/// Every method is *collective*: every process calls it, in the same order, and it returns when
/// all have. Local particles are `[0, owned)` owned, then ghosts.
pub trait Domain: Send {
    /// This process's index, `0..ranks()`.
    fn rank(&self) -> usize;

    /// The number of processes.
    fn ranks(&self) -> usize;

    /// Every process's `bytes`, in rank order (this process's own included).
    fn all_gather(&mut self, bytes: Vec<u8>) -> Vec<Vec<u8>>;

    /// Start of a step: `particles` holds only owned particles (no ghosts) and `state` the
    /// method's per-particle arrays for them ([`crate::PressureSolver::save_state`], each
    /// `width × particles.len()` long). Sends those that belong to another process to it and
    /// appends those that arrive, with their state.
    fn migrate(&mut self, particles: &mut Particles, state: &mut [Vec<f32>]);

    /// Appends ghosts to `particles` and `state`: copies of the particles other processes own
    /// within `band` of this process's region (every particle a local one can have as a
    /// neighbour), and remembers which they are for [`Domain::refresh`].
    fn add_ghosts(&mut self, particles: &mut Particles, state: &mut [Vec<f32>], band: f32);

    /// Overwrites the ghosts' entries of `field` with their owners' current values.
    fn refresh(&mut self, field: Field<'_>);

    /// What the decomposition has cost so far. Default: nothing measured.
    fn communication(&self) -> Communication {
        Communication::default()
    }
}

/// What a [`Domain`] measured about its communication, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Communication {
    /// Ghosts this process holds after the last step's exchange.
    pub ghosts: usize,
    /// Bytes this process has sent to others.
    pub bytes_sent: u64,
    /// Wall time this process has spent exchanging (waiting included), s.
    pub seconds: f64,
    /// How often the decomposition was recomputed to balance the load.
    pub rebalances: u64,
}

/// `local`, once every process has learnt whether every other's is `Ok` (collective): a
/// process that returned an error alone would leave the others waiting for it in their next
/// collective. A process whose own part is fine but another's is not gets
/// [`ConfigError::OtherPart`] naming the first such rank.
pub(crate) fn agree<T>(
    domain: &mut Option<&mut dyn Domain>,
    local: Result<T, ConfigError>,
) -> Result<T, ConfigError> {
    if domain.is_none() {
        return local;
    }
    let failed = gather_u64(domain, local.is_err() as u64);
    let value = local?;
    match failed.iter().position(|&f| f != 0) {
        Some(rank) => Err(ConfigError::OtherPart { rank }),
        None => Ok(value),
    }
}

/// Refreshes ghosts' entries of `field` when there is a domain (a no-op in one process).
pub(crate) fn refresh(domain: &mut Option<&mut dyn Domain>, field: Field<'_>) {
    if let Some(domain) = domain {
        domain.refresh(field);
    }
}

/// Adds every process's `sums` in place (a no-op without a domain).
pub(crate) fn sum(domain: &mut Option<&mut dyn Domain>, sums: &mut [FixedSum]) {
    let Some(domain) = domain else { return };
    let bytes = sums.iter().flat_map(|s| s.to_bytes()).collect();
    let all = domain.all_gather(bytes);
    for (k, total) in sums.iter_mut().enumerate() {
        *total = all
            .iter()
            .map(|part| {
                let mut bytes = [0u8; 17];
                bytes.copy_from_slice(&part[17 * k..17 * (k + 1)]);
                FixedSum::from_bytes(bytes)
            })
            .sum();
    }
}

/// `Σ f(i)` over this process's owned particles `0..owned`, added over every process, and
/// the number of particles it ran over (every process's `owned`).
pub(crate) fn owned_sum(
    domain: &mut Option<&mut dyn Domain>,
    owned: usize,
    f: impl Fn(usize) -> f64 + Sync,
) -> (f64, f64) {
    let [sum] = crate::passes::fixed_sums(owned, |i| [f(i)]);
    let mut sums = [sum, FixedSum::of_count(owned as u64)];
    self::sum(domain, &mut sums);
    (sums[0].value(), sums[1].value())
}

/// Mean relative compression `Σ max(ρ_i − ρ0, 0) / (n ρ0)` of the owned particles'
/// `densities` over every process (the convergence measure of the iterative solvers).
pub(crate) fn mean_compression(
    domain: &mut Option<&mut dyn Domain>,
    densities: &[f32],
    owned: usize,
    rest: f32,
) -> f32 {
    let (sum, count) = owned_sum(domain, owned, |i| (densities[i] - rest).max(0.0) as f64);
    if count == 0.0 {
        0.0
    } else {
        (sum / (count * rest as f64)) as f32
    }
}

/// The largest of every process's `values`, element by element, in place.
pub(crate) fn max(domain: &mut Option<&mut dyn Domain>, values: &mut [f64]) {
    let Some(domain) = domain else { return };
    let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let all = domain.all_gather(bytes);
    for (k, value) in values.iter_mut().enumerate() {
        *value = all
            .iter()
            .map(|part| f64::from_le_bytes(std::array::from_fn(|b| part[8 * k + b])))
            .fold(f64::NEG_INFINITY, f64::max);
    }
}

/// Every process's `value`, in rank order.
pub(crate) fn gather_u64(domain: &mut Option<&mut dyn Domain>, value: u64) -> Vec<u64> {
    match domain {
        None => vec![value],
        Some(domain) => domain
            .all_gather(value.to_le_bytes().to_vec())
            .iter()
            .map(|b| u64::from_le_bytes(std::array::from_fn(|k| b[k])))
            .collect(),
    }
}

/// Of the blow-ups every process found (the particle with the lowest id on each), the one with
/// the lowest id, the same on every process.
pub(crate) fn first_blow_up(
    domain: &mut Option<&mut dyn Domain>,
    local: Option<BlowUpCause>,
) -> Option<BlowUpCause> {
    let Some(domain) = domain else { return local };
    let all = domain.all_gather(local.as_ref().map(encode).unwrap_or_default());
    all.iter()
        .filter_map(|bytes| decode(bytes))
        .min_by_key(|cause| cause.particle())
}

const QUANTITIES: [&str; 4] = ["position", "velocity", "density", "pressure"];

/// A particle's blow-up cause as bytes: a tag, the particle, then the cause's values as `f32`.
fn encode(cause: &BlowUpCause) -> Vec<u8> {
    let (tag, particle, values): (u8, u32, Vec<f32>) = match *cause {
        BlowUpCause::NonFinite { particle, quantity } => (
            0,
            particle,
            vec![QUANTITIES.iter().position(|&q| q == quantity).unwrap_or(0) as f32],
        ),
        BlowUpCause::SpeedLimit {
            particle,
            speed,
            limit,
        } => (1, particle, vec![speed, limit]),
        BlowUpCause::Escaped { particle, position } => (2, particle, position.to_array().to_vec()),
        // Computed from global statistics, identical on every process: never exchanged.
        BlowUpCause::EnergyGrowth { .. } => return Vec::new(),
    };
    let mut bytes = vec![tag];
    bytes.extend(particle.to_le_bytes());
    bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    bytes
}

fn decode(bytes: &[u8]) -> Option<BlowUpCause> {
    let (&tag, rest) = bytes.split_first()?;
    let word = |k: usize| -> [u8; 4] { std::array::from_fn(|b| rest[4 * k + b]) };
    let particle = u32::from_le_bytes(word(0));
    let value = |k: usize| f32::from_le_bytes(word(k + 1));
    Some(match tag {
        0 => BlowUpCause::NonFinite {
            particle,
            quantity: QUANTITIES[(value(0) as usize).min(QUANTITIES.len() - 1)],
        },
        1 => BlowUpCause::SpeedLimit {
            particle,
            speed: value(0),
            limit: value(1),
        },
        _ => BlowUpCause::Escaped {
            particle,
            position: Vec3::new(value(0), value(1), value(2)),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blow_up_causes_survive_encoding() {
        for cause in [
            BlowUpCause::NonFinite {
                particle: 7,
                quantity: "density",
            },
            BlowUpCause::SpeedLimit {
                particle: 70_000,
                speed: 12.5,
                limit: 10.0,
            },
            BlowUpCause::Escaped {
                particle: 3,
                position: Vec3::new(1.0, -2.0, 3.5),
            },
        ] {
            assert_eq!(decode(&encode(&cause)), Some(cause));
        }
        assert_eq!(decode(&[]), None);
    }
}
