//! The seed paper's all-pairs neighbour search: O(n²), one thread, kept as the oracle.

use crate::{NeighborLists, NeighborSearch, squared_distance, valid_radius, within};
use glam::Vec3;

/// All-pairs search: every particle tested against every other, on the calling thread.
///
/// This is the algorithm of the seed paper (its "O(n²) complexity of the solver") and the
/// reference that [`UniformGrid`](crate::UniformGrid) is tested against. Use it only for small
/// inputs or to measure how far the grid goes beyond it.
#[derive(Clone, Copy, Debug, Default)]
pub struct BruteForce;

impl NeighborSearch for BruteForce {
    fn name(&self) -> &'static str {
        "all-pairs"
    }

    fn search(&mut self, positions: &[Vec3], radius: f32, lists: &mut NeighborLists) {
        let n = positions.len();
        lists.reset_empty(n, 31); // one segment
        if !valid_radius(radius) {
            return;
        }
        let radius2 = radius * radius;
        for (i, &x_i) in positions.iter().enumerate() {
            for (j, &x_j) in positions.iter().enumerate() {
                if j != i && within(x_i, x_j, radius2) {
                    lists.segments[0].push(j as u32, squared_distance(x_i, x_j));
                }
            }
            lists.offsets[i + 1] = lists.segments[0].len() as u32;
        }
    }
}
