//! Compact neighbour lists: one flat index array, sliced per particle by an offset array.

/// Neighbour lists in compressed sparse row form: the neighbours of particle `i` are
/// `indices[offsets[i] .. offsets[i + 1]]`.
///
/// The buffers are reused from search to search, so a warmed-up simulation does not allocate.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NeighborLists {
    pub(crate) offsets: Vec<u32>,
    pub(crate) indices: Vec<u32>,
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

    /// The neighbours of particle `i`, in increasing index order.
    #[inline]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        let start = self.offsets[i] as usize;
        let end = self.offsets[i + 1] as usize;
        &self.indices[start..end]
    }

    /// The offset array (`len() + 1` entries, starting at zero).
    #[inline]
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// The flat index array of all lists, concatenated.
    #[inline]
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Total number of (ordered) neighbour pairs.
    #[inline]
    pub fn total(&self) -> usize {
        self.indices.len()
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
        (self.offsets.capacity() + self.indices.capacity()) * std::mem::size_of::<u32>()
    }

    /// Resets to `n` particles with no neighbours.
    pub(crate) fn reset_empty(&mut self, n: usize) {
        self.offsets.clear();
        self.offsets.resize(n + 1, 0);
        self.indices.clear();
    }
}
