//! Smoothing kernels for Smoothed Particle Hydrodynamics, in `f32` with [`glam`] vectors.
//!
//! **What it is.** Each kernel is a small `Copy` type built for one support radius `h`, with every
//! constant coefficient precomputed (as the seed paper did, and as a hot loop wants). All kernels
//! share the [`Kernel`] trait: the value `W(r)`, the radial derivative `dW/dr`, and the gradient
//! `∇W(x_ij)`. Kernels whose Laplacian is defined everywhere also implement [`KernelLaplacian`].
//!
//! | type | from | typical use |
//! |---|---|---|
//! | [`Poly6`] | Müller et al. 2003, eq. 20 | density summation |
//! | [`Spiky`] | Müller et al. 2003, eq. 21 (Desbrun & Gascuel 1996) | pressure gradient |
//! | [`ViscosityKernel`] | Müller et al. 2003, eq. 22 | its Laplacian, for viscosity |
//! | [`CubicSpline`] | Monaghan 1992 (support-radius form of SPlisHSPlasH) | everything, in the better solvers |
//! | [`WendlandC2`] | Wendland 1995, 3D C2 | everything, no pairing instability |
//!
//! **Where we differ from the seed.** The seed paper's equations 7–9 print only the normalisation
//! constants (`315/(64πh⁹)`, `15/(πh⁶)`, `15/(2πh³)`) and lose the polynomials; the kernels here are
//! the complete ones of Müller et al. 2003 (eqs. 20–22), and the tests in `tests/` check that each
//! integrates to one.
//!
//! **What it is not.** Kernels know nothing of particles, neighbours, scenes or files. The radius
//! convention is the *support radius* `h`: every kernel is zero for `r ≥ h` (for the cubic spline and
//! Wendland kernel this is SPlisHSPlasH's convention, not Monaghan's smoothing length, which is `h/2`).
//!
//! # Example
//! ```
//! use sph_kernels::{Kernel, KernelLaplacian, Poly6, Spiky, ViscosityKernel};
//! use glam::Vec3;
//!
//! let h = 1.0;
//! let poly6 = Poly6::new(h);
//! let spiky = Spiky::new(h);
//! let visc = ViscosityKernel::new(h);
//!
//! assert!(poly6.value(0.0) > poly6.value(0.5));
//! assert_eq!(poly6.value(h), 0.0);
//! // The spiky gradient points from j towards i's side negatively: pressure pushes i away from j.
//! let g = spiky.gradient(Vec3::new(0.5, 0.0, 0.0));
//! assert!(g.x < 0.0);
//! assert!(visc.laplacian(0.3) > 0.0);
//! ```

#![warn(missing_docs)]

use glam::Vec3;
use std::f32::consts::PI;

/// A radially symmetric smoothing kernel with compact support `h`.
///
/// `value` is even and `gradient` odd in the separation vector; both are zero for `r ≥ h`.
pub trait Kernel: Copy + Send + Sync + std::fmt::Debug {
    /// A short name for reports and benchmarks.
    const NAME: &'static str;

    /// Builds the kernel for support radius `h` (must be positive and finite).
    fn new(support: f32) -> Self;

    /// The support radius `h`.
    fn support(&self) -> f32;

    /// `W(r)` for a distance `r ≥ 0`.
    fn value(&self, r: f32) -> f32;

    /// `W` as a function of the squared distance; kernels polynomial in `r²` (poly6) avoid the
    /// square root.
    #[inline]
    fn value_r2(&self, r2: f32) -> f32 {
        self.value(r2.sqrt())
    }

    /// The radial derivative `dW/dr` at distance `r ≥ 0`.
    fn derivative(&self, r: f32) -> f32;

    /// `∇_i W(x_i − x_j)` for the separation `r_ij = x_i − x_j`.
    ///
    /// At `r = 0` the direction is undefined and the gradient of a symmetric kernel is zero by
    /// symmetry, so zero is returned (also for kernels whose derivative is singular there).
    #[inline]
    fn gradient(&self, r_ij: Vec3) -> Vec3 {
        let r = r_ij.length();
        if r > 0.0 && r < self.support() {
            r_ij * (self.derivative(r) / r)
        } else {
            Vec3::ZERO
        }
    }
}

/// Kernels with a Laplacian `∇²W(r)` defined on the whole support (including `r = 0`).
pub trait KernelLaplacian: Kernel {
    /// `∇²W(r) = W''(r) + 2 W'(r) / r` in 3D.
    fn laplacian(&self, r: f32) -> f32;
}

/// Müller et al. 2003, eq. 20: `W = 315/(64π h⁹) (h² − r²)³`.
///
/// Smooth at the origin and cheap (no square root), so it is the density kernel; its gradient
/// vanishes at `r = 0`, which makes it a poor pressure kernel (particles clump), hence [`Spiky`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poly6 {
    h: f32,
    h2: f32,
    /// `315 / (64 π h⁹)`
    coeff: f32,
    /// `−945 / (32 π h⁹)`: `dW/dr = grad_coeff · r (h² − r²)²`
    grad_coeff: f32,
}

impl Kernel for Poly6 {
    const NAME: &'static str = "poly6";

    fn new(h: f32) -> Self {
        let h9 = h.powi(9);
        Self {
            h,
            h2: h * h,
            coeff: 315.0 / (64.0 * PI * h9),
            grad_coeff: -945.0 / (32.0 * PI * h9),
        }
    }

    #[inline]
    fn support(&self) -> f32 {
        self.h
    }

    #[inline]
    fn value(&self, r: f32) -> f32 {
        self.value_r2(r * r)
    }

    #[inline]
    fn value_r2(&self, r2: f32) -> f32 {
        if r2 < self.h2 {
            let d = self.h2 - r2;
            self.coeff * d * d * d
        } else {
            0.0
        }
    }

    #[inline]
    fn derivative(&self, r: f32) -> f32 {
        if r < self.h {
            let d = self.h2 - r * r;
            self.grad_coeff * r * d * d
        } else {
            0.0
        }
    }

    #[inline]
    fn gradient(&self, r_ij: Vec3) -> Vec3 {
        // dW/dr / r is polynomial in r², so no square root is needed.
        let r2 = r_ij.length_squared();
        if r2 < self.h2 {
            let d = self.h2 - r2;
            r_ij * (self.grad_coeff * d * d)
        } else {
            Vec3::ZERO
        }
    }
}

impl KernelLaplacian for Poly6 {
    /// `∇²W = −945/(32π h⁹) (h² − r²)(3h² − 7r²)`.
    #[inline]
    fn laplacian(&self, r: f32) -> f32 {
        if r < self.h {
            let r2 = r * r;
            self.grad_coeff * (self.h2 - r2) * (3.0 * self.h2 - 7.0 * r2)
        } else {
            0.0
        }
    }
}

/// Müller et al. 2003, eq. 21 (after Desbrun & Gascuel 1996): `W = 15/(π h⁶) (h − r)³`.
///
/// Its gradient does not vanish at the origin, so close particles repel: the pressure kernel.
/// The Laplacian is singular at `r = 0`, so [`KernelLaplacian`] is not implemented.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spiky {
    h: f32,
    /// `15 / (π h⁶)`
    coeff: f32,
    /// `−45 / (π h⁶)`: `dW/dr = grad_coeff (h − r)²`
    grad_coeff: f32,
}

impl Kernel for Spiky {
    const NAME: &'static str = "spiky";

    fn new(h: f32) -> Self {
        let h6 = h.powi(6);
        Self {
            h,
            coeff: 15.0 / (PI * h6),
            grad_coeff: -45.0 / (PI * h6),
        }
    }

    #[inline]
    fn support(&self) -> f32 {
        self.h
    }

    #[inline]
    fn value(&self, r: f32) -> f32 {
        if r < self.h {
            let d = self.h - r;
            self.coeff * d * d * d
        } else {
            0.0
        }
    }

    #[inline]
    fn derivative(&self, r: f32) -> f32 {
        if r < self.h {
            let d = self.h - r;
            self.grad_coeff * d * d
        } else {
            0.0
        }
    }
}

/// Müller et al. 2003, eq. 22: `W = 15/(2π h³) (−r³/(2h³) + r²/h² + h/(2r) − 1)`.
///
/// Designed for its Laplacian `∇²W = 45/(π h⁶) (h − r)`, which is positive everywhere on the
/// support, so the viscosity force built on it always dissipates kinetic energy. `W` itself is
/// singular at `r = 0` and is never used for density.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscosityKernel {
    h: f32,
    inv_h: f32,
    /// `15 / (2π h³)`
    coeff: f32,
    /// `45 / (π h⁶)`
    laplacian_coeff: f32,
}

impl Kernel for ViscosityKernel {
    const NAME: &'static str = "viscosity";

    fn new(h: f32) -> Self {
        Self {
            h,
            inv_h: 1.0 / h,
            coeff: 15.0 / (2.0 * PI * h.powi(3)),
            laplacian_coeff: 45.0 / (PI * h.powi(6)),
        }
    }

    #[inline]
    fn support(&self) -> f32 {
        self.h
    }

    #[inline]
    fn value(&self, r: f32) -> f32 {
        if r < self.h {
            let q = r * self.inv_h;
            // −q³/2 + q² + 1/(2q) − 1
            self.coeff * (-0.5 * q * q * q + q * q + 0.5 / q - 1.0)
        } else {
            0.0
        }
    }

    #[inline]
    fn derivative(&self, r: f32) -> f32 {
        if r < self.h {
            let q = r * self.inv_h;
            // d/dr of the bracket: (−3q²/2 + 2q − 1/(2q²)) / h
            self.coeff * self.inv_h * (-1.5 * q * q + 2.0 * q - 0.5 / (q * q))
        } else {
            0.0
        }
    }
}

impl KernelLaplacian for ViscosityKernel {
    #[inline]
    fn laplacian(&self, r: f32) -> f32 {
        if r < self.h {
            self.laplacian_coeff * (self.h - r)
        } else {
            0.0
        }
    }
}

/// The cubic B-spline of Monaghan 1992 written on the support radius `h` (q = r/h):
/// `W = 8/(π h³) (6q³ − 6q² + 1)` for `q ≤ ½`, `8/(π h³) · 2(1 − q)³` for `½ < q < 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicSpline {
    h: f32,
    inv_h: f32,
    /// `8 / (π h³)`
    coeff: f32,
}

impl Kernel for CubicSpline {
    const NAME: &'static str = "cubic_spline";

    fn new(h: f32) -> Self {
        Self {
            h,
            inv_h: 1.0 / h,
            coeff: 8.0 / (PI * h.powi(3)),
        }
    }

    #[inline]
    fn support(&self) -> f32 {
        self.h
    }

    // `value` and `derivative` compute both pieces and select one, instead of branching on
    // q = ½: which side a neighbour falls on is data the CPU cannot predict (a mispredicted
    // branch per pair), and without a branch the density sum over a neighbour list
    // vectorises. The results are bit for bit the branching form's (the same operations in
    // the same order on each side; `max(1 − q, 0)` is `1 − q` below q = 1 and makes the
    // outer piece exactly 0 beyond it, for any h whose coefficient 8/(π h³) is finite).
    #[inline]
    fn value(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        let inner = self.coeff * (6.0 * q * q * (q - 1.0) + 1.0);
        let d = (1.0 - q).max(0.0);
        let outer = self.coeff * 2.0 * d * d * d;
        select(q <= 0.5, inner, outer)
    }

    #[inline]
    fn derivative(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        let inner = self.coeff * self.inv_h * q * (18.0 * q - 12.0);
        let d = 1.0 - q;
        let outer = -6.0 * self.coeff * self.inv_h * d * d;
        let outer = select(q < 1.0, outer, 0.0);
        select(q <= 0.5, inner, outer)
    }
}

/// `if condition { a } else { b }` as a bit mask, not a branch: the baseline x86-64 target has
/// no scalar blend, and LLVM lowers a floating-point `if` there to a jump.
#[inline]
fn select(condition: bool, a: f32, b: f32) -> f32 {
    let mask = (condition as u32).wrapping_neg();
    f32::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}

impl KernelLaplacian for CubicSpline {
    #[inline]
    fn laplacian(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        let c = self.coeff * self.inv_h * self.inv_h;
        if q <= 0.5 {
            c * (72.0 * q - 36.0)
        } else if q < 1.0 {
            c * 12.0 * (1.0 - q) * (2.0 * q - 1.0) / q
        } else {
            0.0
        }
    }
}

/// Wendland's C2 kernel in 3D on the support radius `h` (q = r/h):
/// `W = 21/(2π h³) (1 − q)⁴ (1 + 4q)` (Wendland 1995; Dehnen & Aly 2012 for its use in SPH).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WendlandC2 {
    h: f32,
    inv_h: f32,
    /// `21 / (2π h³)`
    coeff: f32,
}

impl Kernel for WendlandC2 {
    const NAME: &'static str = "wendland_c2";

    fn new(h: f32) -> Self {
        Self {
            h,
            inv_h: 1.0 / h,
            coeff: 21.0 / (2.0 * PI * h.powi(3)),
        }
    }

    #[inline]
    fn support(&self) -> f32 {
        self.h
    }

    #[inline]
    fn value(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if q < 1.0 {
            let d = 1.0 - q;
            let d2 = d * d;
            self.coeff * d2 * d2 * (1.0 + 4.0 * q)
        } else {
            0.0
        }
    }

    #[inline]
    fn derivative(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if q < 1.0 {
            let d = 1.0 - q;
            -20.0 * self.coeff * self.inv_h * q * d * d * d
        } else {
            0.0
        }
    }

    #[inline]
    fn gradient(&self, r_ij: Vec3) -> Vec3 {
        // dW/dr / r = −20 c (1 − q)³ / h², finite at the origin.
        let q = r_ij.length() * self.inv_h;
        if q < 1.0 {
            let d = 1.0 - q;
            r_ij * (-20.0 * self.coeff * self.inv_h * self.inv_h * d * d * d)
        } else {
            Vec3::ZERO
        }
    }
}

impl KernelLaplacian for WendlandC2 {
    #[inline]
    fn laplacian(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if q < 1.0 {
            let d = 1.0 - q;
            60.0 * self.coeff * self.inv_h * self.inv_h * d * d * (2.0 * q - 1.0)
        } else {
            0.0
        }
    }
}

/// The kernels Müller et al. 2003 pair together: poly6 for density, spiky for the pressure
/// gradient, and the viscosity kernel's Laplacian for viscosity, all on one support radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MuellerKernels {
    /// Density kernel.
    pub density: Poly6,
    /// Pressure-gradient kernel.
    pub pressure: Spiky,
    /// Viscosity kernel (only its Laplacian is used).
    pub viscosity: ViscosityKernel,
}

impl MuellerKernels {
    /// The three kernels for support radius `h`.
    pub fn new(h: f32) -> Self {
        Self {
            density: Poly6::new(h),
            pressure: Spiky::new(h),
            viscosity: ViscosityKernel::new(h),
        }
    }
}
