//! Fixed-radius neighbour search for particle methods, with results as compact neighbour lists.
//!
//! **What it is.** Given particle positions and a radius `h`, find for every particle `i` all
//! particles `j ≠ i` with `|x_i − x_j| < h` (strictly; the squared distance is computed in `f32` as
//! `(x_i − x_j)·(x_i − x_j)` by every implementation, so all of them return the same sets). Two
//! implementations share the [`NeighborSearch`] trait:
//!
//! - [`BruteForce`]: the seed paper's O(n²) all-pairs loop, kept as the reference oracle and as the
//!   paper's performance baseline.
//! - [`UniformGrid`]: a grid of cells of edge `h`, built by a counting sort into flat cell-ordered
//!   arrays and queried in parallel with rayon: the particles of the 27 cells around a cell are
//!   gathered once into one contiguous run and tested against each particle of that cell, 16
//!   (AVX-512), 8 (AVX2) or 4 (portable SIMD) candidates at a time, the width chosen at run time
//!   from what the CPU offers (all widths give identical lists; [`UniformGrid::with_max_lanes`]
//!   caps it). No allocation per search once its buffers have grown, no `HashMap` anywhere.
//!
//! Both fill a [`NeighborLists`]: CSR-style offsets over each pair's neighbour index and squared
//! distance, which a solver reads in every pass of a time step without querying again (a density
//! sum needs only the stored r²). [`morton_order`] gives a Z-order permutation of particles over
//! the grid's own cells: after it, every cell's particles are consecutive, which the query
//! relies on for speed (never for correctness).
//!
//! **Sparse or unbounded clouds.** The grid covers the bounding box of the particles. When that
//! box would need more than `16n + 65536` cells (a few particles far apart), cells are not stored
//! densely: the cell coordinates are hashed into a table of `2n` (rounded up to a power of two)
//! buckets, and a query keeps only particles whose own cell is the one it is visiting, so hash
//! collisions cost time, never correctness. Memory is O(n) either way.
//!
//! **Non-finite positions** (NaN, ±∞) belong to no cell: such particles have no neighbours and are
//! nobody's neighbour. Detecting them is the solver's job.
//!
//! **What it is not.** It knows nothing of kernels, fluids, scenes or files.
//!
//! # Example
//! ```
//! use glam::{Vec3, Vec3A};
//! use sph_neighbors::{NeighborLists, NeighborSearch, UniformGrid};
//!
//! let positions = vec![Vec3::ZERO, Vec3::new(0.5, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0)];
//! let mut grid = UniformGrid::new();
//! let mut lists = NeighborLists::new();
//! grid.search(&positions, 1.0, &mut lists);
//! assert_eq!(lists.neighbors(0), &[1]);
//! assert_eq!(lists.neighbors(1), &[0]);
//! assert!(lists.neighbors(2).is_empty());
//! ```

#![warn(missing_docs)]

mod brute_force;
mod grid;
mod lists;
mod morton;
mod scan;

pub use brute_force::BruteForce;
pub use grid::UniformGrid;
pub use lists::NeighborLists;
pub use morton::{morton_code, morton_order, morton_order_keyed};

use glam::Vec3;

/// A fixed-radius neighbour search.
pub trait NeighborSearch: Send {
    /// A short name for reports (`"all-pairs"`, `"grid"`).
    fn name(&self) -> &'static str;

    /// Bytes the search keeps between searches (capacity). Default: none.
    fn heap_bytes(&self) -> usize {
        0
    }

    /// Fills `lists` with, for each particle `i`, every `j ≠ i` with `|x_i − x_j| < radius`,
    /// in an order fixed by the positions and their storage order: increasing `j` for the
    /// all-pairs search, grid order (cell z, y, x, then storage index) for the grid. Compare
    /// two searches' lists as sets.
    ///
    /// A radius that is not positive and finite yields empty lists.
    fn search(&mut self, positions: &[Vec3], radius: f32, lists: &mut NeighborLists);

    /// [`NeighborSearch::search`] with ties broken by `keys` (one per particle, e.g. the
    /// particles' ids) instead of storage indices: the all-pairs search lists neighbours in
    /// increasing key; the grid in grid order, each cell's particles in increasing key. With
    /// distinct keys the order no longer depends on where particles are stored, and for an
    /// [anchored](UniformGrid::anchored) grid not on which other particles are searched with
    /// them either: a rank that holds its particles plus every particle within the radius of
    /// them gets its particles' lists in the same order as one search over all. The default
    /// sorts each list by key after [`NeighborSearch::search`].
    ///
    /// # Panics
    /// When `keys` and `positions` differ in length.
    fn search_keyed(
        &mut self,
        positions: &[Vec3],
        keys: &[u32],
        radius: f32,
        lists: &mut NeighborLists,
    ) {
        assert_eq!(keys.len(), positions.len(), "one key per particle");
        self.search(positions, radius, lists);
        lists.sort_each_by_key(keys);
    }
}

/// True when `j` is a neighbour of `i` at squared radius `radius2`: the one definition that every
/// implementation uses, so that their results are identical.
///
/// The squared distance is `(dx² + dy²) + dz²` in exactly this order, which the grid's SIMD
/// scan evaluates lane by lane, so that both decide every pair alike.
#[inline(always)]
pub fn within(x_i: Vec3, x_j: Vec3, radius2: f32) -> bool {
    squared_distance(x_i, x_j) < radius2
}

/// `|x_i − x_j|²` as every search computes it: `(dx² + dy²) + dz²`, in this order, no fused
/// multiply-add; the value [`NeighborLists::distances_squared`] holds.
#[inline(always)]
pub fn squared_distance(x_i: Vec3, x_j: Vec3) -> f32 {
    let d = x_i - x_j;
    (d.x * d.x + d.y * d.y) + d.z * d.z
}

fn valid_radius(radius: f32) -> bool {
    radius.is_finite() && radius > 0.0
}
