//! The grid must return exactly the all-pairs reference's neighbour sets, including the edge cases
//! where a grid goes wrong: cell faces, distance exactly h, coincident points, far from the origin.

use glam::Vec3;
use proptest::prelude::*;
use sph_neighbors::{BruteForce, NeighborLists, NeighborSearch, UniformGrid, squared_distance};

fn sorted_sets(lists: &NeighborLists) -> Vec<Vec<u32>> {
    (0..lists.len())
        .map(|i| {
            let mut v = lists.neighbors(i).to_vec();
            v.sort_unstable();
            v
        })
        .collect()
}

fn assert_agree(positions: &[Vec3], radius: f32) -> UniformGrid {
    let mut reference = NeighborLists::new();
    BruteForce.search(positions, radius, &mut reference);
    let mut grid = UniformGrid::new();
    let mut lists = NeighborLists::new();
    grid.search(positions, radius, &mut lists);
    assert_eq!(lists.len(), positions.len());
    assert_eq!(
        sorted_sets(&lists),
        sorted_sets(&reference),
        "grid and all-pairs differ"
    );
    // Each pair's squared distance is stored as `squared_distance` computes it, bit for bit.
    for l in [&lists, &reference] {
        for i in 0..l.len() {
            assert_eq!(l.neighbors(i).len(), l.distances_squared(i).len());
            for (&j, &d2) in l.neighbors(i).iter().zip(l.distances_squared(i)) {
                let expected = squared_distance(positions[i], positions[j as usize]);
                assert_eq!(d2.to_bits(), expected.to_bits(), "pair {i}-{j}");
                assert!(d2 < radius * radius);
            }
        }
    }
    // Every SIMD width the CPU has (4, 8, 16 lanes) gives the very same lists, in the same order.
    for width in [4, 8, 16] {
        let mut narrow = UniformGrid::new().with_max_lanes(width);
        let mut narrow_lists = NeighborLists::new();
        narrow.search(positions, radius, &mut narrow_lists);
        assert_eq!(
            narrow_lists,
            lists,
            "{} lanes differ from {}",
            narrow.lanes(),
            grid.lanes()
        );
    }
    grid
}

/// Deterministic pseudo-random numbers (SplitMix64), so failures reproduce.
fn cloud(n: usize, extent: f32, origin: Vec3, seed: u64) -> Vec<Vec3> {
    let mut state = seed;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|_| origin + Vec3::new(next(), next(), next()) * extent)
        .collect()
}

#[test]
fn empty_and_single_particle() {
    assert_agree(&[], 1.0);
    let grid_lists = {
        let mut l = NeighborLists::new();
        UniformGrid::new().search(&[], 1.0, &mut l);
        l
    };
    assert!(grid_lists.is_empty());
    assert_agree(&[Vec3::new(1.0, 2.0, 3.0)], 1.0);
}

#[test]
fn random_clouds_of_several_densities() {
    for (n, extent, seed) in [
        (500, 5.0, 1),
        (2000, 4.0, 2),
        (3000, 20.0, 3),
        (100, 0.5, 4),
    ] {
        assert_agree(&cloud(n, extent, Vec3::ZERO, seed), 1.0);
    }
}

#[test]
fn lattice_points_on_cell_faces_and_at_exactly_h() {
    // A lattice of spacing exactly h: nearest lattice neighbours are at distance exactly h and
    // must NOT be neighbours (strict <); diagonal ones are farther. Points sit on cell faces.
    let h = 0.5f32;
    let mut lattice = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            for k in 0..8 {
                lattice.push(Vec3::new(i as f32, j as f32, k as f32) * h);
            }
        }
    }
    let mut reference = NeighborLists::new();
    BruteForce.search(&lattice, h, &mut reference);
    assert_eq!(
        reference.total(),
        0,
        "points at distance exactly h are not neighbours"
    );
    assert_agree(&lattice, h);
    // Slightly larger radius: the six face neighbours appear.
    let grid = assert_agree(&lattice, h * 1.001);
    assert!(!grid.last_search_was_hashed());
    let mut lists = NeighborLists::new();
    UniformGrid::new().search(&lattice, h * 1.001, &mut lists);
    assert_eq!(lists.neighbors(0).len(), 3); // a corner
    assert_eq!(lists.max_count(), 6);
    // Half-spacing lattice: points exactly on every cell face of a grid of edge h.
    let fine: Vec<Vec3> = lattice.iter().map(|p| *p * 0.5).collect();
    assert_agree(&fine, h);
}

#[test]
fn coincident_particles_are_neighbours_of_each_other() {
    let p = Vec3::new(0.3, 0.3, 0.3);
    let positions = vec![p, p, p, Vec3::new(5.0, 5.0, 5.0), Vec3::new(5.0, 5.0, 5.0)];
    assert_agree(&positions, 1.0);
    let mut lists = NeighborLists::new();
    UniformGrid::new().search(&positions, 1.0, &mut lists);
    assert_eq!(lists.neighbors(0).len(), 2);
    assert_eq!(lists.neighbors(3), &[4]);
}

#[test]
fn clouds_far_from_the_origin() {
    for origin in [
        Vec3::splat(1.0e4),
        Vec3::new(-3.0e4, 2.0e3, 7.5e3),
        Vec3::splat(-1.0e5),
    ] {
        assert_agree(&cloud(1500, 6.0, origin, 7), 1.0);
    }
}

#[test]
fn sparse_clouds_use_hashing_without_a_dense_blow_up() {
    // Two clusters a million radii apart: a dense grid would need ~10¹⁸ cells.
    let mut positions = cloud(500, 2.0, Vec3::ZERO, 11);
    positions.extend(cloud(500, 2.0, Vec3::splat(1.0e6), 12));
    positions.push(Vec3::new(-2.0e6, 3.0e6, 0.0));
    let grid = assert_agree(&positions, 0.5);
    assert!(grid.last_search_was_hashed());
    assert!(
        grid.heap_bytes() < 1 << 20,
        "grid memory stays O(n): {} bytes",
        grid.heap_bytes()
    );
}

#[test]
fn non_finite_positions_have_no_neighbours_and_no_panic() {
    let mut positions = cloud(200, 2.0, Vec3::ZERO, 5);
    positions[3] = Vec3::new(f32::NAN, 0.0, 0.0);
    positions[7] = Vec3::splat(f32::INFINITY);
    let mut lists = NeighborLists::new();
    UniformGrid::new().search(&positions, 1.0, &mut lists);
    assert!(lists.neighbors(3).is_empty());
    assert!(lists.neighbors(7).is_empty());
    for i in 0..positions.len() {
        assert!(!lists.neighbors(i).contains(&3) && !lists.neighbors(i).contains(&7));
    }
}

#[test]
fn invalid_radius_gives_empty_lists() {
    let positions = cloud(50, 1.0, Vec3::ZERO, 9);
    for radius in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let mut lists = NeighborLists::new();
        UniformGrid::new().search(&positions, radius, &mut lists);
        assert_eq!(lists.len(), 50);
        assert_eq!(lists.total(), 0);
        BruteForce.search(&positions, radius, &mut lists);
        assert_eq!(lists.total(), 0);
    }
}

#[test]
fn reused_buffers_give_the_same_answer_and_stop_growing() {
    let mut grid = UniformGrid::new();
    let mut lists = NeighborLists::new();
    let a = cloud(5000, 8.0, Vec3::ZERO, 21);
    // The grid and the lists swap their segment buffers at every search, so the first two
    // searches grow both sets; after that nothing grows.
    grid.search(&a, 1.0, &mut lists);
    let first = lists.clone();
    grid.search(&a, 1.0, &mut lists);
    let bytes = grid.heap_bytes() + lists.heap_bytes();
    for _ in 0..3 {
        grid.search(&a, 1.0, &mut lists);
        assert_eq!(lists, first);
    }
    assert_eq!(
        grid.heap_bytes() + lists.heap_bytes(),
        bytes,
        "no growth once warmed up"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn grid_matches_all_pairs_on_arbitrary_clouds(
        points in proptest::collection::vec((-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0), 0..300),
        radius in 0.05f32..2.0,
        snap in proptest::bool::ANY,
    ) {
        // With `snap`, coordinates are rounded to multiples of the radius/4 grid, to hit
        // cell faces and exact distances often.
        let positions: Vec<Vec3> = points
            .into_iter()
            .map(|(x, y, z)| {
                let p = Vec3::new(x, y, z);
                if snap { (p / (radius * 0.25)).round() * radius * 0.25 } else { p }
            })
            .collect();
        let mut reference = NeighborLists::new();
        BruteForce.search(&positions, radius, &mut reference);
        let mut lists = NeighborLists::new();
        UniformGrid::new().search(&positions, radius, &mut lists);
        prop_assert_eq!(sorted_sets(&lists), sorted_sets(&reference));
    }
}

#[test]
fn enormous_but_finite_coordinates_do_not_overflow() {
    // Found by the scene fuzzer: a block at x = 1e30 next to one at the origin.
    let mut positions = cloud(200, 2.0, Vec3::ZERO, 31);
    positions.extend(cloud(200, 2.0, Vec3::new(1.0e30, 0.0, 0.0), 32));
    positions.push(Vec3::new(-3.0e38, 3.0e38, 1.0));
    let mut lists = NeighborLists::new();
    UniformGrid::new().search(&positions, 0.5, &mut lists);
    let mut reference = NeighborLists::new();
    BruteForce.search(&positions, 0.5, &mut reference);
    // Far from the origin f32 cannot resolve the cluster (spacing ≪ ulp(1e30)): its points
    // coincide, which both searches must agree on.
    assert_eq!(sorted_sets(&lists), sorted_sets(&reference));
}
