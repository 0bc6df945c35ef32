//! A keyed search on an anchored grid lists every particle's neighbours in an order that depends
//! on the particles' positions and keys alone: not on storage order, and not on which other
//! particles are searched with them, as long as every neighbour is among them. This is what lets a
//! rank that holds a slab of particles plus a halo compute the same sums, bit for bit, as one
//! process holding all (issue 16).

use glam::{DVec3, Vec3};
use proptest::prelude::*;
use sph_neighbors::{BruteForce, NeighborLists, NeighborSearch, UniformGrid, morton_order_keyed};

/// Each particle's list as (key, squared-distance bits), in list order.
fn keyed_lists(lists: &NeighborLists, keys: &[u32]) -> Vec<Vec<(u32, u32)>> {
    (0..lists.len())
        .map(|i| {
            lists
                .neighbors(i)
                .iter()
                .zip(lists.distances_squared(i))
                .map(|(&j, d2)| (keys[j as usize], d2.to_bits()))
                .collect()
        })
        .collect()
}

fn cloud(seed: u64, n: usize, extent: f32) -> Vec<Vec3> {
    // A small deterministic generator (no rand dependency): xorshift64*.
    let mut state = seed | 1;
    let mut next = move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|_| Vec3::new(next(), next(), next()) * extent - Vec3::splat(0.3 * extent))
        .collect()
}

/// A permutation of `0..n` from a seed (Fisher–Yates with the same generator idea).
fn shuffled(n: usize, seed: u64) -> Vec<u32> {
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut state = seed | 1;
    for k in (1..n).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        order.swap(k, (state % (k as u64 + 1)) as usize);
    }
    order
}

fn search(anchor: DVec3, positions: &[Vec3], keys: &[u32], radius: f32) -> Vec<Vec<(u32, u32)>> {
    let mut grid = UniformGrid::new().anchored(anchor);
    let mut lists = NeighborLists::new();
    grid.search_keyed(positions, keys, radius, &mut lists);
    keyed_lists(&lists, keys)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn a_slab_plus_its_halo_lists_its_particles_as_the_whole_cloud_does(
        seed in 1u64..u64::MAX,
        n in 50usize..700,
        cut in 0.1f32..0.9,
        width in 0.05f32..0.6,
        radius in 0.08f32..0.3,
    ) {
        let extent = 1.0;
        let positions = cloud(seed, n, extent);
        let ids: Vec<u32> = (0..n as u32).collect();
        let anchor = DVec3::new(-0.3, -0.3, -0.3);
        let whole = search(anchor, &positions, &ids, radius);

        // One rank's slab along x, [lo, hi), and its halo: every other particle within the
        // radius (with a margin) of the slab, stored after it in a scrambled order.
        let (lo, hi) = (cut - 0.3 - width / 2.0, cut - 0.3 + width / 2.0);
        let band = radius * (1.0 + 1e-4);
        let owned: Vec<usize> = (0..n).filter(|&i| (lo..hi).contains(&positions[i].x)).collect();
        let mut halo: Vec<usize> = (0..n)
            .filter(|&i| {
                let x = positions[i].x;
                !(lo..hi).contains(&x) && x > lo - band && x < hi + band
            })
            .collect();
        let scramble = shuffled(halo.len(), seed ^ 0x5eed);
        halo = scramble.iter().map(|&k| halo[k as usize]).collect();
        let local: Vec<usize> = owned.iter().chain(&halo).copied().collect();
        let local_positions: Vec<Vec3> = local.iter().map(|&i| positions[i]).collect();
        let local_ids: Vec<u32> = local.iter().map(|&i| i as u32).collect();
        let part = search(anchor, &local_positions, &local_ids, radius);
        for (k, &i) in owned.iter().enumerate() {
            prop_assert_eq!(&part[k], &whole[i], "particle {}", i);
        }
    }

    #[test]
    fn storage_order_and_reordering_do_not_change_keyed_lists(
        seed in 1u64..u64::MAX,
        n in 2usize..600,
        radius in 0.05f32..0.4,
    ) {
        let positions = cloud(seed, n, 1.0);
        let ids: Vec<u32> = (0..n as u32).collect();
        let anchor = DVec3::ZERO;
        let reference = search(anchor, &positions, &ids, radius);

        for order in [shuffled(n, seed.rotate_left(7)), {
            let mut order = Vec::new();
            morton_order_keyed(&positions, &ids, radius, Some(anchor), &mut order);
            order
        }] {
            let moved: Vec<Vec3> = order.iter().map(|&i| positions[i as usize]).collect();
            let moved_ids: Vec<u32> = order.iter().map(|&i| ids[i as usize]).collect();
            let lists = search(anchor, &moved, &moved_ids, radius);
            for (k, &i) in order.iter().enumerate() {
                prop_assert_eq!(&lists[k], &reference[i as usize]);
            }
        }
    }
}

#[test]
fn keyed_all_pairs_lists_neighbours_in_key_order() {
    let positions = cloud(7, 200, 1.0);
    let keys: Vec<u32> = (0..200u32).rev().collect();
    let mut lists = NeighborLists::new();
    BruteForce.search_keyed(&positions, &keys, 0.3, &mut lists);
    let mut grid_lists = NeighborLists::new();
    UniformGrid::new()
        .anchored(DVec3::ZERO)
        .search_keyed(&positions, &keys, 0.3, &mut grid_lists);
    for i in 0..200 {
        let listed: Vec<u32> = lists
            .neighbors(i)
            .iter()
            .map(|&j| keys[j as usize])
            .collect();
        assert!(
            listed.windows(2).all(|w| w[0] < w[1]),
            "particle {i}: {listed:?}"
        );
        let mut from_grid: Vec<u32> = grid_lists
            .neighbors(i)
            .iter()
            .map(|&j| keys[j as usize])
            .collect();
        from_grid.sort_unstable();
        assert_eq!(
            listed, from_grid,
            "particle {i}: the same set as the grid's"
        );
    }
}

#[test]
fn an_anchored_grid_finds_the_same_sets_far_below_its_anchor() {
    // Cells with negative lattice coordinates (particles below the anchor) must work too.
    let positions: Vec<Vec3> = cloud(11, 300, 2.0)
        .into_iter()
        .map(|p| p - Vec3::splat(50.0))
        .collect();
    let ids: Vec<u32> = (0..300).collect();
    let mut reference = NeighborLists::new();
    BruteForce.search(&positions, 0.4, &mut reference);
    let mut lists = NeighborLists::new();
    UniformGrid::new()
        .anchored(DVec3::new(3.0, 3.0, 3.0))
        .search_keyed(&positions, &ids, 0.4, &mut lists);
    for i in 0..300 {
        let mut found = lists.neighbors(i).to_vec();
        found.sort_unstable();
        assert_eq!(found, reference.neighbors(i), "particle {i}");
    }
}
