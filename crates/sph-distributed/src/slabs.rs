//! Slab decomposition: ranks own consecutive intervals of one axis.

use crate::Transport;
use glam::Vec3;
use sph_solver::{Communication, Domain, Field, ParticleRecord, Particles};
use std::ops::Range;
use std::time::Instant;

/// Cuts are recomputed when the busiest rank holds more than this factor times the mean.
const IMBALANCE_LIMIT: f64 = 1.10;

/// A fluid cut into slabs along one axis, one slab per rank, at particle-count quantiles.
///
/// Rank `r` owns the particles whose (coordinate along the axis, id) lies in
/// `[cut(r−1), cut(r))`, in lexicographic order (unbounded at both ends): the id breaks ties, so
/// that a layer of particles on one lattice plane can be split and the counts come out even. The axis is the longest extent of the fluid at the first
/// migration, unless [`SlabDomain::with_axis`] fixes it. The cuts are the exact quantiles of
/// every particle's (coordinate, id), found by a bisection over global counts (no rank gathers
/// the particles), so every rank computes the same ones; they are recomputed
/// whenever the busiest rank holds more than 10 % above the mean. Where the cuts lie changes
/// which rank computes a particle, never its result.
#[derive(Debug)]
pub struct SlabDomain<T> {
    transport: T,
    axis: Option<usize>,
    /// `ranks − 1` ascending cuts (coordinate, id); empty before the first migration.
    cuts: Vec<(f64, u32)>,
    /// Per rank: the local indices of owned particles sent to it as ghosts.
    ghosts_sent: Vec<Vec<u32>>,
    /// Per rank: the local indices of the ghosts it sent.
    ghosts_received: Vec<Range<usize>>,
    communication: Communication,
}

impl<T: Transport> SlabDomain<T> {
    /// The decomposition over `transport`'s ranks.
    pub fn new(transport: T) -> Self {
        let ranks = transport.ranks();
        Self {
            transport,
            axis: None,
            cuts: Vec::new(),
            ghosts_sent: vec![Vec::new(); ranks],
            ghosts_received: vec![0..0; ranks],
            communication: Communication::default(),
        }
    }

    /// Cuts along `axis` (0, 1, 2 for x, y, z) instead of the fluid's longest extent.
    pub fn with_axis(mut self, axis: usize) -> Self {
        assert!(axis < 3, "an axis is 0, 1 or 2");
        self.axis = Some(axis);
        self
    }

    /// The cuts between the ranks' slabs, as (coordinate, id) (`ranks − 1` of them, ascending;
    /// empty before the first step).
    pub fn cuts(&self) -> &[(f64, u32)] {
        &self.cuts
    }

    /// The rank that owns particle `id` at `x` (this rank for a non-finite position, which the
    /// solver's blow-up check reports).
    fn owner(&self, x: Vec3, id: u32, axis: usize) -> usize {
        let c = x[axis] as f64;
        if !c.is_finite() {
            return self.transport.rank();
        }
        self.cuts
            .partition_point(|&(cut, cut_id)| cut < c || (cut == c && cut_id <= id))
    }

    fn exchange(&mut self, outgoing: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let start = Instant::now();
        let me = self.transport.rank();
        self.communication.bytes_sent += outgoing
            .iter()
            .enumerate()
            .filter(|&(q, _)| q != me)
            .map(|(_, m)| m.len() as u64)
            .sum::<u64>();
        let incoming = self.transport.exchange(outgoing);
        self.communication.seconds += start.elapsed().as_secs_f64();
        incoming
    }

    fn gather(&mut self, bytes: Vec<u8>) -> Vec<Vec<u8>> {
        let start = Instant::now();
        self.communication.bytes_sent += (bytes.len() * (self.transport.ranks() - 1)) as u64;
        let all = self.transport.all_gather(bytes);
        self.communication.seconds += start.elapsed().as_secs_f64();
        all
    }

    /// The axis, chosen at the first call from the whole fluid's bounding box.
    fn axis(&mut self, particles: &Particles) -> usize {
        if let Some(axis) = self.axis {
            return axis;
        }
        let (lo, hi) = particles
            .positions
            .iter()
            .filter(|x| x.is_finite())
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        let mut bytes = Vec::new();
        for v in (-lo).to_array().into_iter().chain(hi.to_array()) {
            bytes.extend(v.to_le_bytes());
        }
        let mut extremes = [f32::NEG_INFINITY; 6];
        for part in self.gather(bytes) {
            for (k, e) in extremes.iter_mut().enumerate() {
                *e = e.max(f32::from_le_bytes(std::array::from_fn(|b| part[4 * k + b])));
            }
        }
        let extent = |a: usize| extremes[3 + a] + extremes[a];
        let axis = (0..3)
            .reduce(|best, a| if extent(a) > extent(best) { a } else { best })
            .unwrap_or(0);
        self.axis = Some(axis);
        axis
    }

    /// New cuts at the quantiles of every owned particle's (coordinate along `axis`, id).
    ///
    /// Exact, without gathering the particles: each rank sorts its own (coordinate, id) keys,
    /// and the `ranks − 1` cut keys are found together by bisection over the 64-bit key space,
    /// one all-gather of `ranks − 1` counts per halving (64 rounds of `8 (ranks − 1)` bytes
    /// instead of 8 bytes per particle to every rank: at 100 M particles on 64 ranks, 32 KB
    /// against 800 MB per rank).
    fn balance(&mut self, particles: &Particles, axis: usize) {
        let mut keys: Vec<u64> = particles
            .positions
            .iter()
            .zip(&particles.ids)
            .filter(|(x, _)| x[axis].is_finite())
            .map(|(x, &id)| (u64::from(order_key(x[axis])) << 32) | u64::from(id))
            .collect();
        keys.sort_unstable();
        let ranks = self.transport.ranks();
        let total: u64 = self.gather_counts(&[keys.len() as u64]).iter().sum();
        // Rank r starts at the particle of rank r·n/ranks in (coordinate, id) order: the
        // smallest key with more than r·n/ranks keys at or below it.
        let targets: Vec<u64> = (1..ranks as u64)
            .map(|r| r * total / ranks as u64)
            .collect();
        let mut bounds: Vec<(u64, u64)> = vec![(0, u64::MAX); targets.len()];
        while bounds.iter().any(|(lo, hi)| lo < hi) {
            let mids: Vec<u64> = bounds.iter().map(|&(lo, hi)| lo + (hi - lo) / 2).collect();
            let local: Vec<u64> = mids
                .iter()
                .map(|&mid| keys.partition_point(|&k| k <= mid) as u64)
                .collect();
            let at_or_below = self.gather_counts(&local);
            for ((bound, &mid), (&count, &target)) in bounds
                .iter_mut()
                .zip(&mids)
                .zip(at_or_below.iter().zip(&targets))
            {
                if bound.0 < bound.1 {
                    if count > target {
                        bound.1 = mid;
                    } else {
                        bound.0 = mid + 1;
                    }
                }
            }
        }
        self.cuts = bounds
            .iter()
            .zip(&targets)
            .map(|(&(key, _), &target)| {
                if target < total {
                    (f64::from(from_order_key((key >> 32) as u32)), key as u32)
                } else {
                    (f64::INFINITY, 0)
                }
            })
            .collect();
        self.communication.rebalances += 1;
    }

    /// `counts` summed element by element over every rank (collective).
    fn gather_counts(&mut self, counts: &[u64]) -> Vec<u64> {
        let bytes = counts.iter().flat_map(|c| c.to_le_bytes()).collect();
        let mut sums = vec![0u64; counts.len()];
        for part in self.gather(bytes) {
            for (sum, word) in sums.iter_mut().zip(part.chunks_exact(8)) {
                *sum += u64::from_le_bytes(std::array::from_fn(|b| word[b]));
            }
        }
        sums
    }

    /// Sends every owned particle that another rank owns to it; keeps the rest in order and
    /// appends the arrivals in rank order.
    fn route(&mut self, particles: &mut Particles, state: &mut [Vec<f32>], axis: usize) {
        let ranks = self.transport.ranks();
        let me = self.transport.rank();
        let widths = widths(state, particles.len());
        let mut outgoing: Vec<Pack> = (0..ranks).map(|_| Pack::new(&widths)).collect();
        let mut kept = Vec::with_capacity(particles.len());
        for i in 0..particles.len() {
            let owner = self.owner(particles.positions[i], particles.ids[i], axis);
            if owner == me {
                kept.push(i as u32);
            } else {
                outgoing[owner].push(particles, state, &widths, i);
            }
        }
        if kept.len() != particles.len() {
            particles.select(&kept);
            for (array, &width) in state.iter_mut().zip(&widths) {
                let values: Vec<f32> = kept
                    .iter()
                    .flat_map(|&i| {
                        array[i as usize * width..(i as usize + 1) * width]
                            .iter()
                            .copied()
                    })
                    .collect();
                *array = values;
            }
        }
        let incoming = self.exchange(outgoing.into_iter().map(|p| p.bytes).collect());
        for (q, bytes) in incoming.iter().enumerate() {
            if q != me {
                unpack(bytes, particles, state);
            }
        }
    }
}

/// `x` as an unsigned key in the order of `f32::total_cmp` (−0 before +0).
fn order_key(x: f32) -> u32 {
    let bits = x.to_bits();
    if bits >> 31 == 1 {
        !bits
    } else {
        bits | 0x8000_0000
    }
}

/// The `f32` whose [`order_key`] is `key`.
fn from_order_key(key: u32) -> f32 {
    f32::from_bits(if key >> 31 == 1 {
        key & 0x7fff_ffff
    } else {
        !key
    })
}

/// `width` of each state array for `n` particles (0 for an empty array).
fn widths(state: &[Vec<f32>], n: usize) -> Vec<usize> {
    state
        .iter()
        .map(|a| a.len().checked_div(n).unwrap_or(0))
        .collect()
}

/// Particles packed for one rank: a header (count, then each state array's width), then per
/// particle its id, position, velocity, density, pressure, acceleration and state values.
struct Pack {
    bytes: Vec<u8>,
    count: u32,
}

impl Pack {
    fn new(widths: &[usize]) -> Self {
        let mut bytes = vec![0u8; 4];
        bytes.extend((widths.len() as u32).to_le_bytes());
        for &w in widths {
            bytes.extend((w as u32).to_le_bytes());
        }
        Self { bytes, count: 0 }
    }

    fn push(&mut self, p: &Particles, state: &[Vec<f32>], widths: &[usize], i: usize) {
        self.count += 1;
        self.bytes[..4].copy_from_slice(&self.count.to_le_bytes());
        ParticleRecord::of(p, i).encode(&mut self.bytes);
        sph_solver::encode_state(state, widths, i, &mut self.bytes);
    }
}

/// Appends the particles of a [`Pack`] to `particles` and `state`.
fn unpack(bytes: &[u8], particles: &mut Particles, state: &mut [Vec<f32>]) {
    let word = |at: usize| -> [u8; 4] { std::array::from_fn(|b| bytes[at + b]) };
    let count = u32::from_le_bytes(word(0)) as usize;
    let arrays = u32::from_le_bytes(word(4)) as usize;
    assert_eq!(arrays, state.len(), "every rank runs the same method");
    let widths: Vec<usize> = (0..arrays)
        .map(|k| u32::from_le_bytes(word(8 + 4 * k)) as usize)
        .collect();
    let n = particles.len();
    for (array, &incoming) in state.iter().zip(&widths) {
        // A rank that holds nothing has empty arrays of any width; otherwise widths agree.
        assert!(
            count == 0 || array.is_empty() || array.len() == incoming * n,
            "state arrays of different widths"
        );
    }
    let mut at = 8 + 4 * arrays;
    for _ in 0..count {
        particles.push_record(&ParticleRecord::decode(&bytes[at..]));
        at += ParticleRecord::BYTES;
        for (array, &w) in state.iter_mut().zip(&widths) {
            array.extend(sph_solver::decode_f32s(&bytes[at..at + 4 * w]));
            at += 4 * w;
        }
    }
}

impl<T: Transport> Domain for SlabDomain<T> {
    fn rank(&self) -> usize {
        self.transport.rank()
    }

    fn ranks(&self) -> usize {
        self.transport.ranks()
    }

    fn all_gather(&mut self, bytes: Vec<u8>) -> Vec<Vec<u8>> {
        self.gather(bytes)
    }

    fn migrate(&mut self, particles: &mut Particles, state: &mut [Vec<f32>]) {
        let axis = self.axis(particles);
        if self.cuts.is_empty() && self.transport.ranks() > 1 {
            self.balance(particles, axis);
        }
        self.route(particles, state, axis);
        let counts: Vec<u64> = self
            .gather((particles.len() as u64).to_le_bytes().to_vec())
            .iter()
            .map(|b| u64::from_le_bytes(std::array::from_fn(|k| b[k])))
            .collect();
        let total: u64 = counts.iter().sum();
        let busiest = counts.iter().copied().max().unwrap_or(0);
        let mean = total as f64 / counts.len() as f64;
        // (One particle over the mean is not an imbalance worth a rebalance.)
        if busiest as f64 > IMBALANCE_LIMIT * mean && busiest as f64 > mean + 1.0 {
            self.balance(particles, axis);
            self.route(particles, state, axis);
        }
    }

    fn add_ghosts(&mut self, particles: &mut Particles, state: &mut [Vec<f32>], band: f32) {
        let ranks = self.transport.ranks();
        let me = self.transport.rank();
        let axis = self.axis.unwrap_or(0);
        let owned = particles.len();
        let widths = widths(state, owned);
        let band = band as f64;
        let mut outgoing: Vec<Pack> = (0..ranks).map(|_| Pack::new(&widths)).collect();
        // Rank q's slab, widened by the band: every owned particle in it is a ghost there.
        let slab = |q: usize| {
            let lo = q
                .checked_sub(1)
                .map_or(f64::NEG_INFINITY, |k| self.cuts[k].0);
            let hi = self.cuts.get(q).map_or(f64::INFINITY, |cut| cut.0);
            (lo - band, hi + band)
        };
        let slabs: Vec<(f64, f64)> = (0..ranks).map(slab).collect();
        for (q, (sent, pack)) in self.ghosts_sent.iter_mut().zip(&mut outgoing).enumerate() {
            sent.clear();
            if q == me {
                continue;
            }
            let (lo, hi) = slabs[q];
            for i in 0..owned {
                let c = particles.positions[i][axis] as f64;
                if c > lo && c < hi {
                    sent.push(i as u32);
                    pack.push(particles, state, &widths, i);
                }
            }
        }
        let incoming = self.exchange(outgoing.into_iter().map(|p| p.bytes).collect());
        for (q, bytes) in incoming.iter().enumerate() {
            let start = particles.len();
            if q != me {
                unpack(bytes, particles, state);
            }
            self.ghosts_received[q] = start..particles.len();
        }
        self.communication.ghosts = particles.len() - owned;
    }

    fn refresh(&mut self, field: Field<'_>) {
        let me = self.transport.rank();
        let width = match field {
            Field::Scalars(_) => 1,
            Field::Vectors(_) => 3,
        };
        let value = |field: &Field<'_>, i: usize, k: usize| -> f32 {
            match field {
                Field::Scalars(values) => values[i],
                Field::Vectors(values) => values[i][k],
            }
        };
        let outgoing = self
            .ghosts_sent
            .iter()
            .map(|sent| {
                let mut bytes = Vec::with_capacity(sent.len() * width * 4);
                for &i in sent {
                    for k in 0..width {
                        bytes.extend(value(&field, i as usize, k).to_le_bytes());
                    }
                }
                bytes
            })
            .collect();
        let incoming = self.exchange(outgoing);
        let mut field = field;
        for (q, bytes) in incoming.iter().enumerate() {
            if q == me {
                continue;
            }
            let range = self.ghosts_received[q].clone();
            assert_eq!(bytes.len(), range.len() * width * 4, "a refresh per ghost");
            let mut values = bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
            for i in range {
                match &mut field {
                    Field::Scalars(field) => field[i] = values.next().unwrap_or(0.0),
                    Field::Vectors(field) => {
                        for k in 0..3 {
                            field[i][k] = values.next().unwrap_or(0.0);
                        }
                    }
                }
            }
        }
    }

    fn communication(&self) -> Communication {
        self.communication
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run_on_threads;

    #[test]
    fn order_keys_sort_as_total_cmp_and_round_trip() {
        let mut values = vec![
            -3.5f32,
            -0.0,
            0.0,
            1e-30,
            -1e-30,
            2.25,
            f32::MAX,
            f32::MIN,
            7.0,
        ];
        let mut by_key = values.clone();
        values.sort_by(f32::total_cmp);
        by_key.sort_by_key(|&x| order_key(x));
        assert_eq!(
            values.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            by_key.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        for x in values {
            assert_eq!(from_order_key(order_key(x)).to_bits(), x.to_bits());
        }
    }

    #[test]
    fn the_bisected_cuts_are_the_exact_quantiles_of_every_particle() {
        // Lattice planes (many particles at one coordinate, split by id), a negative range, a
        // rank that starts with nothing, and a NaN position that no cut may count.
        let n = 1000u32;
        let position = |id: u32| {
            let x = if id == 17 {
                f32::NAN
            } else {
                -0.3 + 0.05 * (id % 23) as f32
            };
            Vec3::new(x, 0.01 * (id % 7) as f32, 0.0)
        };
        for ranks in [2, 3, 5] {
            let mut expected: Vec<(f32, u32)> = (0..n)
                .map(|id| (position(id).x, id))
                .filter(|(x, _)| x.is_finite())
                .collect();
            expected.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let expected: Vec<(f64, u32)> = (1..ranks)
                .map(|r| {
                    let (x, id) = expected[r * expected.len() / ranks];
                    (f64::from(x), id)
                })
                .collect();
            let cuts = run_on_threads(ranks, |mut domain| {
                let rank = domain.transport.rank() as u32;
                // Rank 1 holds nothing; the others every (ranks − 1)-th particle.
                let ids: Vec<u32> = (0..n)
                    .filter(|id| rank != 1 && id % ranks as u32 == rank)
                    .chain((0..n).filter(|id| rank == 0 && id % ranks as u32 == 1))
                    .collect();
                let mut particles = Particles::new(
                    ids.iter().map(|&id| position(id)).collect(),
                    vec![Vec3::ZERO; ids.len()],
                );
                particles.ids = ids;
                domain.balance(&particles, 0);
                domain.cuts().to_vec()
            });
            for rank_cuts in cuts {
                assert_eq!(rank_cuts, expected, "{ranks} ranks");
            }
        }
    }
}
