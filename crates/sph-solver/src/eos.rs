//! Equations of state: pressure from density, for the weakly compressible method.

/// How WCSPH turns a particle's density into a pressure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EquationOfState {
    /// `p = k (ρ − ρ0)`: the ideal-gas-like law of Desbrun & Gascuel 1996 used by Müller et al. 2003
    /// (their eq. 12) and by the seed paper. Sound speed `c = √k`.
    Linear {
        /// `k`, the "gas constant" (Pa per kg/m³ in SI units).
        stiffness: f32,
    },
    /// `p = B ((ρ/ρ0)^γ − 1)`: the Tait equation (Becker & Teschner 2007, eq. 6; Monaghan 1994).
    /// Sound speed `c = √(γ B / ρ0)`.
    Tait {
        /// `B` (Pa).
        stiffness: f32,
        /// `γ`, usually 7 for water.
        exponent: f32,
    },
}

impl EquationOfState {
    /// Pressure at density `rho` for rest density `rest`. With `clamp_negative`, tension is cut
    /// off (`p ≥ 0`), which keeps free surfaces from clumping (the usual remedy for the tensile
    /// instability) at the cost of not modelling cohesion.
    #[inline]
    pub fn pressure(&self, rho: f32, rest: f32, clamp_negative: bool) -> f32 {
        let p = match *self {
            EquationOfState::Linear { stiffness } => stiffness * (rho - rest),
            EquationOfState::Tait {
                stiffness,
                exponent,
            } => {
                let ratio = rho / rest;
                // γ = 7 is by far the most common: an exact power is cheaper than powf.
                let power = if exponent == 7.0 {
                    let r2 = ratio * ratio;
                    r2 * r2 * r2 * ratio
                } else {
                    ratio.powf(exponent)
                };
                stiffness * (power - 1.0)
            }
        };
        if clamp_negative { p.max(0.0) } else { p }
    }

    /// The density at which the (unclamped) law gives pressure `p`: its inverse, used to start a
    /// column at the hydrostatic profile. `p` below the law's tension limit gives 0.
    pub fn density_for_pressure(&self, p: f32, rest: f32) -> f32 {
        match *self {
            EquationOfState::Linear { stiffness } => (rest + p / stiffness).max(0.0),
            EquationOfState::Tait {
                stiffness,
                exponent,
            } => rest * (1.0 + p / stiffness).max(0.0).powf(1.0 / exponent),
        }
    }

    /// The speed of sound `c = √(dp/dρ)` at rest density.
    pub fn sound_speed(&self, rest: f32) -> f32 {
        match *self {
            EquationOfState::Linear { stiffness } => stiffness.sqrt(),
            EquationOfState::Tait {
                stiffness,
                exponent,
            } => (exponent * stiffness / rest).sqrt(),
        }
    }

    /// The stiffness parameter (`k` or `B`).
    pub fn stiffness(&self) -> f32 {
        match *self {
            EquationOfState::Linear { stiffness } | EquationOfState::Tait { stiffness, .. } => {
                stiffness
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn density_for_pressure_inverts_the_law() {
        for eos in [
            EquationOfState::Linear { stiffness: 2000.0 },
            EquationOfState::Tait {
                stiffness: 2e5,
                exponent: 7.0,
            },
        ] {
            for p in [0.0f32, 10.0, 5886.0, 1e5] {
                let rho = eos.density_for_pressure(p, 1000.0);
                let back = eos.pressure(rho, 1000.0, false);
                // f32 resolves ρ to ~1e-7 relative: B γ 1e-7 ≈ 0.15 Pa for Tait.
                assert!(
                    (back - p).abs() <= 1e-3 * p + 0.5,
                    "{eos:?}: {p} → {rho} → {back}"
                );
            }
        }
    }

    #[test]
    fn pressure_vanishes_at_rest_and_grows_with_compression() {
        for eos in [
            EquationOfState::Linear { stiffness: 2000.0 },
            EquationOfState::Tait {
                stiffness: 2e5,
                exponent: 7.0,
            },
            EquationOfState::Tait {
                stiffness: 1e3,
                exponent: 1.5,
            },
        ] {
            assert_eq!(eos.pressure(1000.0, 1000.0, false), 0.0);
            assert!(eos.pressure(1010.0, 1000.0, false) > 0.0);
            assert!(eos.pressure(990.0, 1000.0, false) < 0.0);
            assert_eq!(eos.pressure(990.0, 1000.0, true), 0.0);
            // c² = dp/dρ at rest, by a central difference.
            let d = 0.01;
            let slope = (eos.pressure(1000.0 + d, 1000.0, false)
                - eos.pressure(1000.0 - d, 1000.0, false))
                / (2.0 * d);
            let c = eos.sound_speed(1000.0);
            assert!(
                (slope - c * c).abs() < 1e-2 * c * c,
                "{eos:?}: {slope} vs {}",
                c * c
            );
        }
    }

    #[test]
    fn tait_exponent_seven_fast_path_matches_powf() {
        let eos = EquationOfState::Tait {
            stiffness: 1.0,
            exponent: 7.0,
        };
        for rho in [0.5f32, 0.99, 1.0, 1.01, 1.3] {
            let expected = rho.powf(7.0) - 1.0;
            assert!((eos.pressure(rho, 1.0, false) - expected).abs() < 1e-5);
        }
    }
}
