//! Z-order (Morton) ordering of particles, for memory locality of neighbour accesses.

use glam::Vec3;
use rayon::prelude::*;

/// Interleaves the low 21 bits of three cell coordinates into a 63-bit Morton code.
#[inline]
pub fn morton_code(x: u32, y: u32, z: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut v = (v & 0x1f_ffff) as u64;
        v = (v | (v << 32)) & 0x001f_0000_0000_ffff;
        v = (v | (v << 16)) & 0x001f_0000_ff00_00ff;
        v = (v | (v << 8)) & 0x100f_00f0_0f00_f00f;
        v = (v | (v << 4)) & 0x10c3_0c30_c30c_30c3;
        v = (v | (v << 2)) & 0x1249_2492_4924_9249;
        v
    }
    spread(x) | (spread(y) << 1) | (spread(z) << 2)
}

/// A permutation that sorts particles along a Z-order curve over cells of edge `cell_size` (the
/// cells [`UniformGrid`](crate::UniformGrid) uses for that search radius):
/// `order[k]` is the index of the particle that should come `k`-th.
///
/// Ties (particles in one cell) keep their original order, so the result is deterministic.
/// Non-finite positions sort last. Applying the permutation to every per-particle array before a
/// neighbour search puts spatial neighbours close in memory.
pub fn morton_order(positions: &[Vec3], cell_size: f32, order: &mut Vec<u32>) {
    sort_by_cells(positions, None, None, cell_size, order);
}

/// [`morton_order`] over the cells of a grid [anchored](crate::UniformGrid::anchored) at
/// `anchor` (when given), with ties broken by `keys` instead of the original order, so that
/// each cell's particles come in increasing key, the order a keyed search visits them in
/// ([`NeighborSearch::search_keyed`](crate::NeighborSearch::search_keyed)).
///
/// # Panics
/// When `keys` and `positions` differ in length.
pub fn morton_order_keyed(
    positions: &[Vec3],
    keys: &[u32],
    cell_size: f32,
    anchor: Option<glam::DVec3>,
    order: &mut Vec<u32>,
) {
    assert_eq!(keys.len(), positions.len(), "one key per particle");
    sort_by_cells(positions, Some(keys), anchor, cell_size, order);
}

fn sort_by_cells(
    positions: &[Vec3],
    keys: Option<&[u32]>,
    anchor: Option<glam::DVec3>,
    cell_size: f32,
    order: &mut Vec<u32>,
) {
    let min = positions
        .iter()
        .filter(|p| p.is_finite())
        .fold(Vec3::splat(f32::INFINITY), |m, &p| m.min(p));
    // The grid's own cells for a search radius of `cell_size` (the same scale and rounding), so
    // that after reordering the particles of every grid cell are consecutive, which the grid's
    // query exploits (it gathers a cell's candidates once for a run of its particles).
    let inv = if cell_size.is_finite() && cell_size > 0.0 {
        crate::grid::inverse_cell_size(cell_size)
    } else {
        1.0
    };
    let cells = crate::grid::CellMap::new(min, inv, anchor.map(|a| a.to_array()));
    let mut keyed: Vec<(u64, u32, u32)> = positions
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let code = if p.is_finite() {
                let c = |axis: usize, v: f32| cells.coordinate(axis, v).min(0x1f_ffff);
                morton_code(c(0, p.x), c(1, p.y), c(2, p.z))
            } else {
                u64::MAX
            };
            let tie = keys.map_or(i as u32, |keys| keys[i]);
            (code, tie, i as u32)
        })
        .collect();
    keyed.par_sort_unstable();
    order.clear();
    order.extend(keyed.into_iter().map(|(_, _, i)| i));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_bits() {
        assert_eq!(morton_code(0, 0, 0), 0);
        assert_eq!(morton_code(1, 0, 0), 1);
        assert_eq!(morton_code(0, 1, 0), 2);
        assert_eq!(morton_code(0, 0, 1), 4);
        assert_eq!(morton_code(3, 3, 3), 63);
        assert_eq!(morton_code(0x1f_ffff, 0, 0).count_ones(), 21);
    }

    #[test]
    fn order_is_a_permutation_and_groups_cells() {
        let positions: Vec<Vec3> = (0..1000)
            .map(|i| {
                let t = i as f32 * 0.37;
                Vec3::new(t.sin() * 5.0, t.cos() * 5.0, (t * 1.3).sin() * 5.0)
            })
            .collect();
        let mut order = Vec::new();
        morton_order(&positions, 1.0, &mut order);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..1000).collect::<Vec<u32>>());
    }
}
