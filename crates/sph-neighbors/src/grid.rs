//! Uniform-grid neighbour search: counting sort into cells, parallel row-by-row queries.

use crate::scan::{Found, Lanes, Scanner};
use crate::{NeighborLists, NeighborSearch, squared_distance, valid_radius};
use glam::Vec3;
use rayon::prelude::*;

/// Cells are enlarged by this relative margin over the search radius, so that rounding in the
/// cell coordinates can never put two particles closer than the radius two cells apart.
const CELL_MARGIN: f64 = 1e-5;
/// Cells per search radius along an axis (the query reaches this many cells each way); 1 was
/// measured fastest (see the comment at its use).
const CELLS_PER_RADIUS: u32 = 1;
/// Particles per parallel work item of the query, and per segment of the lists (a power of two).
const CHUNK: usize = 512;
/// Sentinel cell coordinate of a particle with a non-finite position.
const NO_CELL: [u32; 3] = [u32::MAX; 3];

/// How cells map to buckets of the counting sort.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layout {
    /// One bucket per cell of the bounding box: `x + dims.x · (y + dims.y · z)`.
    Dense,
    /// Cells hashed into `mask + 1` buckets (a power of two).
    Hashed { mask: u32 },
}

/// A uniform grid of cell edge ≈ the search radius, rebuilt on every search.
///
/// The build is a counting sort of particle indices by cell into one flat array
/// (`sorted`, sliced by `bucket_start`, with per-axis position arrays in the same order); the
/// query runs in parallel over chunks of 512 particles: for a dense grid it gathers the 27 cells
/// around a particle's cell into one contiguous run once per run of that cell's particles and
/// scans it in SIMD lanes (`scan.rs`); for hashed cells it visits the reachable cells one by
/// one. Each chunk's lists become one segment of the [`NeighborLists`], handed over by swapping
/// buffers. All buffers keep their capacity, so after the first few searches of a simulation
/// nothing is allocated.
///
/// Dense cells cover the bounding box of the particles when that takes at most `16n + 65536` cells;
/// otherwise cell coordinates are hashed (Teschner et al. 2003) into `2n` buckets (see the crate
/// documentation).
#[derive(Debug, Default)]
pub struct UniformGrid {
    cell_of: Vec<[u32; 3]>,
    bucket_of: Vec<u32>,
    bucket_start: Vec<u32>,
    sorted: Vec<u32>,
    /// Positions in `sorted` order, one array per axis, so that a query scans candidates
    /// contiguously, 4, 8 or 16 at a time (see `scan.rs`).
    sorted_x: Vec<f32>,
    sorted_y: Vec<f32>,
    sorted_z: Vec<f32>,
    /// Per work item: its particles' lists before they are concatenated, and its candidates.
    chunk_scratch: Vec<ChunkScratch>,
    last_layout_hashed: bool,
    /// The SIMD width cap set by [`UniformGrid::with_max_lanes`] (0: none).
    max_lanes: usize,
    /// The scan implementation, chosen at the first search.
    lanes: Option<Lanes>,
    /// The fixed point the cell lattice is laid from ([`UniformGrid::anchored`]); `None`: the
    /// lattice follows the particles' bounding box.
    anchor: Option<[f64; 3]>,
}

impl UniformGrid {
    /// An empty grid; buffers grow on the first search.
    pub fn new() -> Self {
        Self::default()
    }

    /// Caps the SIMD width of the candidate scan at `lanes` (4, 8 or 16; the CPU's widest is used
    /// by default, or what the `SPH_NEIGHBOR_LANES` environment variable allows). Every width
    /// returns identical lists; this exists to test each and to measure what they gain.
    pub fn with_max_lanes(mut self, lanes: usize) -> Self {
        self.max_lanes = lanes;
        self.lanes = None;
        self
    }

    /// Lays the cells on one fixed lattice through `anchor` (shifted by a fraction of a cell,
    /// as the bounding-box lattice is) instead of one that follows the particles' bounding box.
    ///
    /// A particle's cell then depends on its own position alone, not on which other particles
    /// are searched with it: a subset of a cloud (one rank's particles and its halo) is cut into
    /// the same cells as the whole cloud, and with [`NeighborSearch::search_keyed`] every list
    /// comes out in the same order. The lists' *sets* are the same either way.
    pub fn anchored(mut self, anchor: glam::DVec3) -> Self {
        self.anchor = Some(anchor.to_array());
        self
    }

    /// The SIMD width the candidate scan uses on this CPU (4, 8 or 16).
    pub fn lanes(&mut self) -> usize {
        self.scan_lanes().width()
    }

    fn scan_lanes(&mut self) -> Lanes {
        *self
            .lanes
            .get_or_insert_with(|| Lanes::detect(self.max_lanes))
    }

    /// True when the last search hashed its cells (a sparse cloud) instead of storing them densely.
    pub fn last_search_was_hashed(&self) -> bool {
        self.last_layout_hashed
    }

    /// Bytes held by the grid's buffers (capacity).
    pub fn heap_bytes(&self) -> usize {
        self.cell_of.capacity() * 12
            + (self.bucket_of.capacity()
                + self.bucket_start.capacity()
                + self.sorted.capacity()
                + self.sorted_x.capacity()
                + self.sorted_y.capacity()
                + self.sorted_z.capacity())
                * 4
            + self
                .chunk_scratch
                .iter()
                .map(ChunkScratch::heap_bytes)
                .sum::<usize>()
    }
}

/// What one parallel work item of the query reuses from search to search.
#[derive(Debug, Default)]
struct ChunkScratch {
    /// The lists of the item's particles, concatenated.
    lists: Found,
    candidates: Candidates,
}

impl ChunkScratch {
    fn heap_bytes(&self) -> usize {
        self.lists.heap_bytes() + self.candidates.heap_bytes()
    }
}

/// The particles of the 27 cells around one cell, in grid order, one array per axis.
#[derive(Debug, Default)]
struct Candidates {
    /// The cell they surround (`None`: nothing gathered yet).
    cell: Option<[u32; 3]>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    ids: Vec<u32>,
}

impl Candidates {
    fn heap_bytes(&self) -> usize {
        (self.xs.capacity() + self.ys.capacity() + self.zs.capacity() + self.ids.capacity()) * 4
    }

    /// Gathers the rows `y ± 1, z ± 1` of cells `x ± 1` around `c` (clipped to the grid) of a
    /// dense grid; each row is one contiguous run of `all`.
    fn gather(&mut self, c: [u32; 3], dims: [u64; 3], bucket_start: &[u32], all: &Scanner<'_>) {
        self.cell = Some(c);
        let clip = |v: u32, d: u64| (v.saturating_sub(1), (v + 1).min(d as u32 - 1));
        let (x_lo, x_hi) = clip(c[0], dims[0]);
        let (y_lo, y_hi) = clip(c[1], dims[1]);
        let (z_lo, z_hi) = clip(c[2], dims[2]);
        let bucket = |x: u32, y: u32, z: u32| dense_bucket([x, y, z], dims) as usize;
        let mut rows = [(0usize, 0usize); 9];
        let mut row_count = 0;
        for z in z_lo..=z_hi {
            for y in y_lo..=y_hi {
                rows[row_count] = (
                    bucket_start[bucket(x_lo, y, z)] as usize,
                    bucket_start[bucket(x_hi, y, z) + 1] as usize,
                );
                row_count += 1;
            }
        }
        let rows = &rows[..row_count];
        let total: usize = rows.iter().map(|&(start, end)| end - start).sum();
        // Sized once, then filled row by row with plain slice copies (rows hold a few dozen
        // particles; `push` per element measured 1.8× slower for the whole search).
        for v in [&mut self.xs, &mut self.ys, &mut self.zs] {
            v.resize(total, 0.0);
        }
        self.ids.resize(total, 0);
        let mut at = 0;
        for &(start, end) in rows {
            let len = end - start;
            self.xs[at..at + len].copy_from_slice(&all.xs[start..end]);
            self.ys[at..at + len].copy_from_slice(&all.ys[start..end]);
            self.zs[at..at + len].copy_from_slice(&all.zs[start..end]);
            self.ids[at..at + len].copy_from_slice(&all.ids[start..end]);
            at += len;
        }
    }

    fn scanner(&self, lanes: Lanes) -> Scanner<'_> {
        Scanner {
            lanes,
            xs: &self.xs,
            ys: &self.ys,
            zs: &self.zs,
            ids: &self.ids,
        }
    }
}

/// `1 / cell edge` for a search radius (see [`CELL_MARGIN`]).
pub(crate) fn inverse_cell_size(radius: f32) -> f64 {
    CELLS_PER_RADIUS as f64 / (radius as f64 * (1.0 + CELL_MARGIN))
}

/// How positions map to cell coordinates in one search: cell `k` along an axis spans
/// `[base + (k + offset)/inv, base + (k + offset + 1)/inv)`, every coordinate of the searched
/// particles is ≥ 0, and the same position always gets the same cell for the same `base`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CellMap {
    pub inv: f64,
    base: [f64; 3],
    offset: [i64; 3],
}

impl CellMap {
    /// The cells for particles whose finite positions have the minimum `min`: on the lattice
    /// through `anchor` when there is one (see [`UniformGrid::anchored`]), otherwise on one laid
    /// from `min`. Either lattice is shifted a fraction of a cell below its reference point:
    /// scenes start particles on a lattice of spacing h/2 from the box's corner, which would put
    /// every other lattice plane exactly on a cell face; after one step half of those particles
    /// would have crossed it, leaving each cell's particles scattered in memory (and the query
    /// gathering candidates for nearly every particle instead of once per cell: measured 0.98
    /// gathers per particle instead of 0.12).
    pub fn new(min: Vec3, inv: f64, anchor: Option<[f64; 3]>) -> Self {
        const SHIFT: f64 = 0.2887; // of a cell; an irrational-looking fraction, off h/2 and h/3 lattices
        let shift = SHIFT / inv;
        let min = min.to_array();
        match anchor {
            None => Self {
                inv,
                base: min.map(|m| m as f64 - shift),
                offset: [0; 3],
            },
            Some(anchor) => {
                let base = anchor.map(|a| a - shift);
                let offset = [0, 1, 2].map(|a| floor_to_i64((min[a] as f64 - base[a]) * inv));
                Self { inv, base, offset }
            }
        }
    }

    /// The cell coordinate of `v` along `axis` (≥ 0 for `v` at or above the minimum).
    #[inline]
    pub fn coordinate(&self, axis: usize, v: f32) -> u32 {
        // f64 keeps the coordinate exact enough far from the origin; saturating casts keep
        // enormous extents in range (distance checks still decide). The floor of the lattice
        // coordinate is taken before the offset is subtracted, in integers, so that a subset's
        // search (another offset) cuts the same cells.
        let global = floor_to_i64((v as f64 - self.base[axis]) * self.inv);
        global
            .saturating_sub(self.offset[axis])
            .clamp(0, u32::MAX as i64 - 2) as u32
    }

    /// The lowest position of cell 0 along `axis` (for where a particle sits inside its cell,
    /// which only prunes the hashed query and need not be exact).
    pub fn low(&self, axis: usize) -> f64 {
        self.base[axis] + self.offset[axis] as f64 / self.inv
    }
}

/// `⌊x⌋` as an integer without a libm call (saturating for huge or NaN `x`, which no finite
/// particle produces).
#[inline]
fn floor_to_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x { t - 1 } else { t }
}

/// The bucket of cell `c` in a dense grid of `dims` cells: `x + dims.x · (y + dims.y · z)`, so
/// that the cells of a row along x are consecutive buckets.
#[inline]
fn dense_bucket(c: [u32; 3], dims: [u64; 3]) -> u32 {
    (c[0] as u64 + dims[0] * (c[1] as u64 + dims[1] * c[2] as u64)) as u32
}

#[inline]
fn hash_cell(c: [u32; 3]) -> u32 {
    // Teschner et al. 2003, "Optimized Spatial Hashing for Collision Detection of Deformable Objects".
    c[0].wrapping_mul(73_856_093) ^ c[1].wrapping_mul(19_349_663) ^ c[2].wrapping_mul(83_492_791)
}

impl NeighborSearch for UniformGrid {
    fn name(&self) -> &'static str {
        "grid"
    }

    fn heap_bytes(&self) -> usize {
        UniformGrid::heap_bytes(self)
    }

    fn search(&mut self, positions: &[Vec3], radius: f32, lists: &mut NeighborLists) {
        self.search_with(positions, None, radius, lists);
    }

    fn search_keyed(
        &mut self,
        positions: &[Vec3],
        keys: &[u32],
        radius: f32,
        lists: &mut NeighborLists,
    ) {
        assert_eq!(keys.len(), positions.len(), "one key per particle");
        self.search_with(positions, Some(keys), radius, lists);
    }
}

impl UniformGrid {
    /// The search; with `keys`, the particles of every cell are taken in increasing key order
    /// instead of storage order.
    fn search_with(
        &mut self,
        positions: &[Vec3],
        keys: Option<&[u32]>,
        radius: f32,
        lists: &mut NeighborLists,
    ) {
        let n = positions.len();
        lists.reset_empty(n, CHUNK.trailing_zeros());
        if !valid_radius(radius) || n == 0 {
            return;
        }
        let radius2 = radius * radius;
        let lanes = self.scan_lanes();

        // 1. Bounding box of the finite positions, and each particle's cell.
        let (min, max) = positions
            .par_iter()
            .filter(|p| p.is_finite())
            .fold(
                || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), &p| (lo.min(p), hi.max(p)),
            )
            .reduce(
                || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(a, b), (c, d)| (a.min(c), b.max(d)),
            );
        if !min.is_finite() {
            return; // no finite particle at all
        }
        // Cells of edge `radius / CELLS_PER_RADIUS`. A query visits the rows of cells around a
        // particle and, per row, only the cells the search sphere can reach. (Half-radius cells
        // visit ~40 % fewer candidates but were measured 35 % slower at ~33 neighbours: more,
        // shorter rows.)
        let inv_cell = inverse_cell_size(radius);
        let cells = CellMap::new(min, inv_cell, self.anchor);
        let dims = [
            cells.coordinate(0, max.x) as u64 + 1,
            cells.coordinate(1, max.y) as u64 + 1,
            cells.coordinate(2, max.z) as u64 + 1,
        ];
        self.cell_of.resize(n, NO_CELL);
        self.cell_of
            .par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(cell, p)| {
                *cell = if p.is_finite() {
                    [
                        cells.coordinate(0, p.x),
                        cells.coordinate(1, p.y),
                        cells.coordinate(2, p.z),
                    ]
                } else {
                    NO_CELL
                };
            });

        // 2. Choose the layout and give each particle its bucket.
        let total_cells = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
        let layout = if total_cells <= 16 * n as u64 + 65_536 {
            Layout::Dense
        } else {
            let buckets = (2 * n).next_power_of_two().max(1024) as u32;
            Layout::Hashed { mask: buckets - 1 }
        };
        self.last_layout_hashed = matches!(layout, Layout::Hashed { .. });
        let bucket_count = match layout {
            Layout::Dense => total_cells as usize,
            Layout::Hashed { mask } => mask as usize + 1,
        };
        let bucket_of_cell = move |c: [u32; 3]| -> u32 {
            match layout {
                Layout::Dense => dense_bucket(c, dims),
                Layout::Hashed { mask } => hash_cell(c) & mask,
            }
        };
        // Non-finite particles go to an extra bucket past the end, which no query visits.
        self.bucket_of.resize(n, 0);
        self.bucket_of
            .par_iter_mut()
            .zip(self.cell_of.par_iter())
            .for_each(|(b, &c)| {
                *b = if c == NO_CELL {
                    bucket_count as u32
                } else {
                    bucket_of_cell(c)
                };
            });

        // 3. Counting sort (sequential, stable: O(n + cells), deterministic).
        self.bucket_start.clear();
        self.bucket_start.resize(bucket_count + 2, 0);
        for &b in &self.bucket_of {
            self.bucket_start[b as usize + 1] += 1;
        }
        for k in 1..self.bucket_start.len() {
            self.bucket_start[k] += self.bucket_start[k - 1];
        }
        self.sorted.resize(n, 0);
        {
            // `bucket_start[b]` is used as the write cursor of bucket b, then restored.
            let cursor = &mut self.bucket_start;
            for (i, &b) in self.bucket_of.iter().enumerate() {
                let slot = &mut cursor[b as usize];
                self.sorted[*slot as usize] = i as u32;
                *slot += 1;
            }
            for k in (1..cursor.len()).rev() {
                cursor[k] = cursor[k - 1];
            }
            cursor[0] = 0;
        }
        if let Some(keys) = keys {
            // Each bucket in key order (an insertion sort: after a keyed Z-order reorder the
            // buckets are already sorted but for the few particles that changed cells since).
            // A hashed bucket mixes cells, but keeps each cell's particles in key order.
            for b in 0..bucket_count {
                let bucket = &mut self.sorted
                    [self.bucket_start[b] as usize..self.bucket_start[b + 1] as usize];
                for k in 1..bucket.len() {
                    let moving = bucket[k];
                    let key = keys[moving as usize];
                    let mut at = k;
                    while at > 0 && keys[bucket[at - 1] as usize] > key {
                        bucket[at] = bucket[at - 1];
                        at -= 1;
                    }
                    bucket[at] = moving;
                }
            }
        }

        for axis in [&mut self.sorted_x, &mut self.sorted_y, &mut self.sorted_z] {
            axis.resize(n, 0.0);
        }
        self.sorted_x
            .par_iter_mut()
            .zip(self.sorted_y.par_iter_mut())
            .zip(self.sorted_z.par_iter_mut())
            .zip(self.sorted.par_iter())
            .for_each(|(((x, y), z), &i)| {
                let p = positions[i as usize];
                (*x, *y, *z) = (p.x, p.y, p.z);
            });

        // 4. Query the cells around every particle, chunk by chunk in parallel.
        let chunks = n.div_ceil(CHUNK);
        if self.chunk_scratch.len() < chunks {
            self.chunk_scratch
                .resize_with(chunks, ChunkScratch::default);
        }
        let cell_of = &self.cell_of;
        let bucket_start = &self.bucket_start;
        let sorted = &self.sorted;
        let (sorted_x, sorted_y, sorted_z) = (&self.sorted_x, &self.sorted_y, &self.sorted_z);
        let scanner = Scanner {
            lanes,
            xs: sorted_x,
            ys: sorted_y,
            zs: sorted_z,
            ids: sorted,
        };
        let scanner = &scanner;
        self.chunk_scratch[..chunks]
            .par_iter_mut()
            .zip(lists.offsets[1..].par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(chunk, (scratch, counts))| {
                let ChunkScratch {
                    lists: buffer,
                    candidates,
                } = scratch;
                buffer.clear();
                candidates.cell = None;
                for (k, count) in counts.iter_mut().enumerate() {
                    let i = chunk * CHUNK + k;
                    let before = buffer.len();
                    let c = cell_of[i];
                    if c != NO_CELL {
                        let x_i = positions[i];
                        if layout == Layout::Dense {
                            // Particles of one cell share their candidates: the 3 × 3 rows of
                            // cells around it, gathered once into one contiguous run (the
                            // simulation's Z-order keeps a cell's particles consecutive, so
                            // this happens about once per cell) and scanned whole, without
                            // per-particle pruning, which wide SIMD lanes do not need (cells out
                            // of reach hold no neighbours, so the lists are the same).
                            if candidates.cell != Some(c) {
                                candidates.gather(c, dims, bucket_start, scanner);
                            }
                            candidates.scanner(lanes).scan(
                                0..candidates.ids.len(),
                                x_i,
                                radius2,
                                i as u32,
                                buffer,
                            );
                            *count = (buffer.len() - before) as u32;
                            continue;
                        }
                        // Hashed cells: each cell of each row on its own, pruned to the rows and
                        // cells the radius reaches (candidates of other cells sharing a bucket
                        // are skipped by their cell).
                        let at = |k: usize| Vec3::new(sorted_x[k], sorted_y[k], sorted_z[k]);
                        let mut scan_cell = |range: std::ops::Range<usize>, cell: [u32; 3]| {
                            for k in range {
                                let j = sorted[k];
                                // Skip hash collisions and buckets visited twice; `crate::within` is
                                // this squared distance below the radius².
                                let d2 = squared_distance(x_i, at(k));
                                if cell_of[j as usize] == cell && j as usize != i && d2 < radius2 {
                                    buffer.push(j, d2);
                                }
                            }
                        };
                        // Where the particle sits inside its cell (in cell units, as the cell
                        // index was computed), to skip rows and cells beyond the radius.
                        let p = positions[i];
                        let local = |a: usize, v: f32, lo: f64| {
                            (((v as f64 - lo) * inv_cell) - c[a] as f64).clamp(0.0, 1.0)
                        };
                        let frac = [
                            local(0, p.x, cells.low(0)),
                            local(1, p.y, cells.low(1)),
                            local(2, p.z, cells.low(2)),
                        ];
                        // The radius in cell units, rounded up so that nothing reachable is skipped.
                        let reach = CELLS_PER_RADIUS as f64 + 1e-6;
                        let gap = |a: usize, offset: i64| -> f64 {
                            match offset.cmp(&0) {
                                std::cmp::Ordering::Less => (-offset - 1) as f64 + frac[a],
                                std::cmp::Ordering::Equal => 0.0,
                                std::cmp::Ordering::Greater => {
                                    (offset - 1) as f64 + (1.0 - frac[a])
                                }
                            }
                        };
                        let span = CELLS_PER_RADIUS as i64;
                        for dz in -span..=span {
                            let z = c[2] as i64 + dz;
                            if z < 0 || z as u64 >= dims[2] {
                                continue;
                            }
                            let gap_z = gap(2, dz);
                            for dy in -span..=span {
                                let y = c[1] as i64 + dy;
                                if y < 0 || y as u64 >= dims[1] {
                                    continue;
                                }
                                let gap_yz2 = gap_z * gap_z + gap(1, dy).powi(2);
                                if gap_yz2 > reach * reach {
                                    continue;
                                }
                                // Cells along x within the remaining radius of this row: those
                                // whose gap `g` satisfies g ≤ rest = √(reach² − gap_yz²).
                                let rest2 = reach * reach - gap_yz2;
                                let cells = |gap: f64| -> i64 {
                                    if span == 1 {
                                        // One cell each way: reachable iff g² ≤ rest² (g ≥ 0),
                                        // with no sqrt or floor in the hot loop.
                                        i64::from(gap * gap <= rest2)
                                    } else {
                                        // Clamped in f64 before the cast: a saturated cell
                                        // coordinate (an enormous position) can leave `frac`
                                        // far outside [0, 1).
                                        ((rest2.sqrt() - gap).floor() + 1.0).clamp(0.0, span as f64)
                                            as i64
                                    }
                                };
                                let below = cells(frac[0]);
                                let above = cells(1.0 - frac[0]);
                                let x_lo = (c[0] as i64 - below).max(0) as u32;
                                let x_hi = (c[0] as i64 + above).min(dims[0] as i64 - 1) as u32;
                                let (y, z) = (y as u32, z as u32);
                                for x in x_lo..=x_hi {
                                    let b = bucket_of_cell([x, y, z]) as usize;
                                    scan_cell(
                                        bucket_start[b] as usize..bucket_start[b + 1] as usize,
                                        [x, y, z],
                                    );
                                }
                            }
                        }
                    }
                    *count = (buffer.len() - before) as u32;
                }
            });

        // 5. Prefix-sum the counts into offsets, and hand every work item's lists over as one
        // segment (a swap: the grid keeps the lists' old buffers for its next search).
        for i in 0..n {
            lists.offsets[i + 1] += lists.offsets[i];
        }
        debug_assert_eq!(lists.segment_count, chunks);
        for (scratch, segment) in self.chunk_scratch[..chunks]
            .iter_mut()
            .zip(&mut lists.segments)
        {
            std::mem::swap(&mut scratch.lists, segment);
        }
    }
}
