//! Compact neighbour lists: index and squared-distance arrays, sliced per particle by one offset
//! array, stored in segments of consecutive particles.

use crate::scan::Found;

/// Neighbour lists in compressed sparse row form.
///
/// `offsets` is the usual CSR prefix sum: particle `i`'s entries are the logical positions
/// `offsets[i] .. offsets[i + 1]` of one concatenation of all lists (a pass that keeps one value
/// per pair, like DFSPH's kernel gradients, indexes its own flat array with them). The entries
/// themselves are stored in *segments* of `2^segment_shift` consecutive particles each, one
/// index array and one squared-distance array per segment: a parallel search fills one segment
/// per work item and hands it over whole, so no list is ever copied into a single array (at 10⁵
/// particles that copy was a fifth of the search, and bound by memory bandwidth, so it did not
/// get faster with more threads).
///
/// Beside each neighbour index is the pair's squared distance `|x_i − x_j|²` as the search
/// computed it ([`squared_distance`](crate::squared_distance)), so that a pass that needs only
/// `r²` (a density sum) streams it instead of gathering neighbour positions.
///
/// The buffers are reused from search to search, so a warmed-up simulation does not allocate.
#[derive(Clone, Debug, Default)]
pub struct NeighborLists {
    pub(crate) offsets: Vec<u32>,
    /// log2 of the particles per segment.
    pub(crate) segment_shift: u32,
    /// The first `segment_count` are in use; the rest keep their buffers for later searches.
    pub(crate) segments: Vec<Found>,
    pub(crate) segment_count: usize,
}

impl PartialEq for NeighborLists {
    /// Equal when they describe the same particles with the same lists and distances, in the same
    /// order, however they are segmented.
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len()
            && (0..self.len()).all(|i| {
                self.neighbors(i) == other.neighbors(i)
                    && self.distances_squared(i) == other.distances_squared(i)
            })
    }
}

impl NeighborLists {
    /// Empty lists (no particles).
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles the lists describe.
    #[inline]
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when the lists describe no particles.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The segment holding particle `i`, and `i`'s range inside it.
    #[inline]
    fn locate(&self, i: usize) -> (&Found, std::ops::Range<usize>) {
        let segment = i >> self.segment_shift;
        let base = self.offsets[segment << self.segment_shift];
        let start = (self.offsets[i] - base) as usize;
        let end = (self.offsets[i + 1] - base) as usize;
        (&self.segments[segment], start..end)
    }

    /// The neighbours of particle `i` (in an order fixed by the positions alone: increasing index
    /// for [`BruteForce`](crate::BruteForce), grid order for [`UniformGrid`](crate::UniformGrid)).
    #[inline]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        let (segment, range) = self.locate(i);
        &segment.ids[range]
    }

    /// The squared distances from particle `i` to its [`neighbors`](Self::neighbors), in the
    /// same order.
    #[inline]
    pub fn distances_squared(&self, i: usize) -> &[f32] {
        let (segment, range) = self.locate(i);
        &segment.distances_squared[range]
    }

    /// The offset array (`len() + 1` entries, starting at zero): particle `i`'s pairs are the
    /// logical positions `offsets[i] .. offsets[i + 1]` of all lists concatenated.
    #[inline]
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// Total number of (ordered) neighbour pairs.
    #[inline]
    pub fn total(&self) -> usize {
        self.offsets.last().copied().unwrap_or(0) as usize
    }

    /// Mean number of neighbours per particle (zero for no particles).
    pub fn mean_count(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.total() as f64 / self.len() as f64
        }
    }

    /// The largest neighbour count of any particle.
    pub fn max_count(&self) -> usize {
        self.offsets
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .max()
            .unwrap_or(0)
    }

    /// Bytes held by the buffers (capacity, not length).
    pub fn heap_bytes(&self) -> usize {
        self.offsets.capacity() * 4 + self.segments.iter().map(Found::heap_bytes).sum::<usize>()
    }

    /// Sorts every particle's list (neighbours and distances together) by `keys[j]`.
    pub fn sort_each_by_key(&mut self, keys: &[u32]) {
        use rayon::prelude::*;
        let shift = self.segment_shift;
        let offsets = &self.offsets;
        let n = self.len();
        self.segments[..self.segment_count]
            .par_iter_mut()
            .enumerate()
            .for_each(|(segment, found)| {
                let first = segment << shift;
                let last = ((segment + 1) << shift).min(n);
                let base = offsets[first];
                let mut pairs: Vec<(u32, u32, f32)> = Vec::new();
                for i in first..last {
                    let range = (offsets[i] - base) as usize..(offsets[i + 1] - base) as usize;
                    pairs.clear();
                    pairs.extend(
                        found.ids[range.clone()]
                            .iter()
                            .zip(&found.distances_squared[range.clone()])
                            .map(|(&j, &d2)| (keys[j as usize], j, d2)),
                    );
                    pairs.sort_by_key(|&(key, j, _)| (key, j));
                    for (k, &(_, j, d2)) in range.zip(&pairs) {
                        found.ids[k] = j;
                        found.distances_squared[k] = d2;
                    }
                }
            });
    }

    /// Resets to `n` particles with no neighbours, in segments of `2^segment_shift` particles
    /// (at most 31, so that one segment can hold every particle).
    pub(crate) fn reset_empty(&mut self, n: usize, segment_shift: u32) {
        debug_assert!(segment_shift <= 31);
        self.offsets.clear();
        self.offsets.resize(n + 1, 0);
        self.segment_shift = segment_shift;
        let segments = if n == 0 {
            0
        } else {
            ((n - 1) >> segment_shift) + 1
        };
        if self.segments.len() < segments {
            self.segments.resize_with(segments, Found::default);
        }
        for segment in &mut self.segments[..segments] {
            segment.clear();
        }
        self.segment_count = segments;
    }
}
