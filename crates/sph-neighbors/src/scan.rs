//! The grid's inner loop: test a contiguous run of candidates against one particle and append the
//! indices of those within the radius, in order.
//!
//! Three implementations give bit-identical results (the same squared distance,
//! `(dx² + dy²) + dz²`, multiplications and additions kept separate, no fused multiply-add, the
//! same strict `<` as [`within`](crate::within)); which one runs is decided once per search from
//! what the CPU offers at run time, so one binary runs everywhere and uses the widest lanes it has:
//!
//! - AVX-512 (16 lanes): a masked compare and `vpcompressd` into a register, one unaligned store;
//! - AVX2 (8 lanes): a compare, `movmsk`, and a 256-entry table of lane permutations (the usual
//!   left-packing trick), one unaligned store;
//! - portable (4 lanes, glam's `Vec4`: SSE2 on x86-64, NEON on aarch64, scalar elsewhere): a bit
//!   mask walked bit by bit.

use glam::{Vec3, Vec4};

/// Extra spare slots a scan may write past the neighbours it reports (its vector stores are
/// full-width); callers reserve `candidates + SCAN_SLACK`.
pub(crate) const SCAN_SLACK: usize = 16;

/// Which implementation of [`Scanner::scan`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Lanes {
    /// 16 lanes, AVX-512F.
    #[cfg(target_arch = "x86_64")]
    Avx512,
    /// 8 lanes, AVX2.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// 4 lanes, portable.
    Portable,
}

impl Lanes {
    /// The widest implementation this CPU runs with at most `max_lanes` lanes (0: no cap); the
    /// environment variable `SPH_NEIGHBOR_LANES` (4, 8 or 16) caps it further, for A/B
    /// measurements of whole programs.
    pub(crate) fn detect(max_lanes: usize) -> Self {
        let from_env = std::env::var("SPH_NEIGHBOR_LANES")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .unwrap_or(0);
        let cap = match (max_lanes, from_env) {
            (0, 0) => usize::MAX,
            (0, e) => e,
            (m, 0) => m,
            (m, e) => m.min(e),
        };
        #[cfg(target_arch = "x86_64")]
        {
            if cap >= 16 && std::arch::is_x86_feature_detected!("avx512f") {
                return Lanes::Avx512;
            }
            if cap >= 8 && std::arch::is_x86_feature_detected!("avx2") {
                return Lanes::Avx2;
            }
        }
        let _ = cap;
        Lanes::Portable
    }

    /// Lanes per vector.
    pub(crate) fn width(self) -> usize {
        match self {
            #[cfg(target_arch = "x86_64")]
            Lanes::Avx512 => 16,
            #[cfg(target_arch = "x86_64")]
            Lanes::Avx2 => 8,
            Lanes::Portable => 4,
        }
    }
}

/// Neighbours found so far: indices and squared distances, side by side.
#[derive(Clone, Debug, Default)]
pub(crate) struct Found {
    pub ids: Vec<u32>,
    pub distances_squared: Vec<f32>,
}

impl Found {
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    pub fn clear(&mut self) {
        self.ids.clear();
        self.distances_squared.clear();
    }

    pub fn push(&mut self, id: u32, distance_squared: f32) {
        self.ids.push(id);
        self.distances_squared.push(distance_squared);
    }

    pub fn heap_bytes(&self) -> usize {
        (self.ids.capacity() + self.distances_squared.capacity()) * 4
    }
}

/// Positions in grid order, one array per axis, with their particle indices.
pub(crate) struct Scanner<'a> {
    pub lanes: Lanes,
    pub xs: &'a [f32],
    pub ys: &'a [f32],
    pub zs: &'a [f32],
    pub ids: &'a [u32],
}

impl Scanner<'_> {
    /// Appends to `out` the `ids[k]` for `k` in `range` with `|x_i − x_k|² < radius2` and
    /// `ids[k] != self_id`, in increasing `k`, with their squared distances.
    #[inline]
    pub fn scan(
        &self,
        range: std::ops::Range<usize>,
        x_i: Vec3,
        radius2: f32,
        self_id: u32,
        out: &mut Found,
    ) {
        assert!(range.end <= self.ids.len() && range.start <= range.end);
        assert!(self.xs.len() == self.ids.len() && self.ys.len() == self.ids.len());
        assert!(self.zs.len() == self.ids.len());
        out.ids.reserve(range.len() + SCAN_SLACK);
        out.distances_squared.reserve(range.len() + SCAN_SLACK);
        let before = out.len();
        debug_assert_eq!(before, out.distances_squared.len());
        // SAFETY: `range` lies inside every array (asserted above), and both output vectors have
        // room for `range.len() + SCAN_SLACK` more elements, more than any implementation
        // writes; each returns how many of the slots it wrote are neighbours, all initialised.
        unsafe {
            let dst = Dst {
                ids: out.ids.as_mut_ptr().add(before),
                d2: out.distances_squared.as_mut_ptr().add(before),
            };
            let found = match self.lanes {
                #[cfg(target_arch = "x86_64")]
                Lanes::Avx512 => x86::scan_avx512(self, range, x_i, radius2, self_id, dst),
                #[cfg(target_arch = "x86_64")]
                Lanes::Avx2 => x86::scan_avx2(self, range, x_i, radius2, self_id, dst),
                Lanes::Portable => scan_portable(self, range, x_i, radius2, self_id, dst),
            };
            out.ids.set_len(before + found);
            out.distances_squared.set_len(before + found);
        }
    }
}

/// Where a scan writes: the next free index and squared-distance slots.
#[derive(Clone, Copy)]
struct Dst {
    ids: *mut u32,
    d2: *mut f32,
}

impl Dst {
    /// # Safety
    /// Slot `at` is inside both reserved regions.
    #[inline(always)]
    unsafe fn write(self, at: usize, id: u32, d2: f32) {
        // SAFETY: the caller's.
        unsafe {
            self.ids.add(at).write(id);
            self.d2.add(at).write(d2);
        }
    }
}

/// # Safety
/// `range` inside the scanner's arrays; `dst` valid for `range.len()` writes.
unsafe fn scan_portable(
    s: &Scanner<'_>,
    range: std::ops::Range<usize>,
    x_i: Vec3,
    radius2: f32,
    self_id: u32,
    dst: Dst,
) -> usize {
    let (xi4, yi4, zi4) = (Vec4::splat(x_i.x), Vec4::splat(x_i.y), Vec4::splat(x_i.z));
    let r2_4 = Vec4::splat(radius2);
    let mut found = 0;
    let mut k = range.start;
    while k + 4 <= range.end {
        let dx = xi4 - Vec4::from_slice(&s.xs[k..k + 4]);
        let dy = yi4 - Vec4::from_slice(&s.ys[k..k + 4]);
        let dz = zi4 - Vec4::from_slice(&s.zs[k..k + 4]);
        let d2 = (dx * dx + dy * dy) + dz * dz;
        let mut mask = d2.cmplt(r2_4).bitmask();
        let d2 = d2.to_array();
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            let j = s.ids[k + lane];
            // SAFETY: found ≤ k − range.start < range.len().
            unsafe { dst.write(found, j, d2[lane]) };
            found += usize::from(j != self_id);
            mask &= mask - 1;
        }
        k += 4;
    }
    // SAFETY: found ≤ k − range.start, so found + (range.end − k) ≤ range.len().
    found + unsafe { scan_tail(s, k..range.end, x_i, radius2, self_id, dst, found) }
}

/// The candidates left over after the full vectors, one by one, branch-free: every candidate is
/// written, the count advances only for a neighbour. Returns how many it found.
///
/// # Safety
/// `dst` valid for `found + range.len()` writes.
#[inline(always)]
unsafe fn scan_tail(
    s: &Scanner<'_>,
    range: std::ops::Range<usize>,
    x_i: Vec3,
    radius2: f32,
    self_id: u32,
    dst: Dst,
    mut found: usize,
) -> usize {
    let start = found;
    for k in range {
        let j = s.ids[k];
        let d2 = crate::squared_distance(x_i, Vec3::new(s.xs[k], s.ys[k], s.zs[k]));
        // SAFETY: found < start + range.len(), the caller's bound.
        unsafe { dst.write(found, j, d2) };
        found += usize::from((j != self_id) & (d2 < radius2));
    }
    found - start
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Dst, Scanner, scan_tail};
    use glam::Vec3;
    use std::arch::x86_64::*;

    /// # Safety
    /// The CPU has AVX-512F; `range` inside the scanner's arrays; `dst` valid for
    /// `range.len() + 16` writes.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn scan_avx512(
        s: &Scanner<'_>,
        range: std::ops::Range<usize>,
        x_i: Vec3,
        radius2: f32,
        self_id: u32,
        dst: Dst,
    ) -> usize {
        let (xi, yi, zi) = (
            _mm512_set1_ps(x_i.x),
            _mm512_set1_ps(x_i.y),
            _mm512_set1_ps(x_i.z),
        );
        let r2 = _mm512_set1_ps(radius2);
        let me = _mm512_set1_epi32(self_id as i32);
        let mut found = 0usize;
        let mut k = range.start;
        while k < range.end {
            let left = range.end - k;
            let lanes: __mmask16 = if left >= 16 {
                0xffff
            } else {
                ((1u32 << left) - 1) as __mmask16
            };
            // SAFETY: masked-off lanes are not read, the others are inside `range`; `dst + found`
            // has 16 slots left since found ≤ k − range.start.
            unsafe {
                let dx = _mm512_sub_ps(xi, _mm512_maskz_loadu_ps(lanes, s.xs.as_ptr().add(k)));
                let dy = _mm512_sub_ps(yi, _mm512_maskz_loadu_ps(lanes, s.ys.as_ptr().add(k)));
                let dz = _mm512_sub_ps(zi, _mm512_maskz_loadu_ps(lanes, s.zs.as_ptr().add(k)));
                let d2 = _mm512_add_ps(
                    _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
                    _mm512_mul_ps(dz, dz),
                );
                let near = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(lanes, d2, r2);
                let ids = _mm512_maskz_loadu_epi32(near, s.ids.as_ptr().add(k) as *const i32);
                let keep = _mm512_mask_cmpneq_epi32_mask(near, ids, me);
                let packed = _mm512_maskz_compress_epi32(keep, ids);
                _mm512_storeu_si512(dst.ids.add(found) as *mut __m512i, packed);
                let packed_d2 = _mm512_maskz_compress_ps(keep, d2);
                _mm512_storeu_ps(dst.d2.add(found), packed_d2);
                found += keep.count_ones() as usize;
            }
            k += 16;
        }
        found
    }

    /// Lane permutations that move the set lanes of an 8-bit mask to the front, in order.
    static LEFT_PACK: [[u32; 8]; 256] = {
        let mut table = [[0u32; 8]; 256];
        let mut mask = 0;
        while mask < 256 {
            let mut out = 0;
            let mut lane = 0;
            while lane < 8 {
                if mask & (1 << lane) != 0 {
                    table[mask][out] = lane as u32;
                    out += 1;
                }
                lane += 1;
            }
            mask += 1;
        }
        table
    };

    /// # Safety
    /// The CPU has AVX2; `range` inside the scanner's arrays; `dst` valid for `range.len() + 8`
    /// writes.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn scan_avx2(
        s: &Scanner<'_>,
        range: std::ops::Range<usize>,
        x_i: Vec3,
        radius2: f32,
        self_id: u32,
        dst: Dst,
    ) -> usize {
        let (xi, yi, zi) = (
            _mm256_set1_ps(x_i.x),
            _mm256_set1_ps(x_i.y),
            _mm256_set1_ps(x_i.z),
        );
        let r2 = _mm256_set1_ps(radius2);
        let me = _mm256_set1_epi32(self_id as i32);
        let mut found = 0usize;
        let mut k = range.start;
        while k + 8 <= range.end {
            // SAFETY: lanes k..k+8 are inside `range`; `dst + found` has 8 slots left.
            unsafe {
                let dx = _mm256_sub_ps(xi, _mm256_loadu_ps(s.xs.as_ptr().add(k)));
                let dy = _mm256_sub_ps(yi, _mm256_loadu_ps(s.ys.as_ptr().add(k)));
                let dz = _mm256_sub_ps(zi, _mm256_loadu_ps(s.zs.as_ptr().add(k)));
                let d2 = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                    _mm256_mul_ps(dz, dz),
                );
                let ids = _mm256_loadu_si256(s.ids.as_ptr().add(k) as *const __m256i);
                let near = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(d2, r2));
                let not_me = _mm256_xor_si256(_mm256_cmpeq_epi32(ids, me), _mm256_set1_epi32(-1));
                let keep = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_and_si256(near, not_me)))
                    as usize;
                let perm = _mm256_loadu_si256(LEFT_PACK[keep].as_ptr() as *const __m256i);
                let packed = _mm256_permutevar8x32_epi32(ids, perm);
                _mm256_storeu_si256(dst.ids.add(found) as *mut __m256i, packed);
                let packed_d2 = _mm256_permutevar8x32_ps(d2, perm);
                _mm256_storeu_ps(dst.d2.add(found), packed_d2);
                found += keep.count_ones() as usize;
            }
            k += 8;
        }
        // SAFETY: found ≤ k − range.start, so found + (range.end − k) ≤ range.len().
        found + unsafe { scan_tail(s, k..range.end, x_i, radius2, self_id, dst, found) }
    }
}
