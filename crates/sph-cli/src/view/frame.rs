//! The binary frame the page draws: a fixed little-endian header, then the particles'
//! positions quantised to `u16` within the frame's bounding box and one scalar field
//! quantised to `u16` within its range (8 bytes per particle instead of 28 as `f32`s).
//!
//! Header, 80 bytes: magic `b"SPHF"`, `u32` particle count, `f64` simulated time, `f64` step,
//! `f32` steps per second, `f32` field minimum, `f32` field maximum, `u32` field
//! ([`Field::index`]), `u32` frame index and `u32` frame count (playback), `3 × f32` box
//! minimum, `3 × f32` box maximum, `u32` state flags ([`PAUSED`], [`FINISHED`], [`BLEW_UP`]),
//! `u32` reserved. The page (`viewer.js`) reads the same layout.

use glam::Vec3;

/// The first four bytes of every frame.
pub const MAGIC: [u8; 4] = *b"SPHF";
/// Bytes before the particle data.
pub const HEADER_BYTES: usize = 80;
/// Flag: the live simulation is paused.
pub const PAUSED: u32 = 1;
/// Flag: the live simulation reached its end (its duration or `--steps`).
pub const FINISHED: u32 = 2;
/// Flag: the live simulation blew up (the status message says why).
pub const BLEW_UP: u32 = 4;

/// The scalar the particles are coloured by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// |v| in m/s.
    Speed,
    /// Pressure in Pa.
    Pressure,
    /// Density in kg/m³.
    Density,
}

impl Field {
    /// Every field, in the order of [`Field::index`].
    pub const ALL: [Field; 3] = [Field::Speed, Field::Pressure, Field::Density];

    /// The name the page sends (`{"cmd":"field","name":"pressure"}`).
    pub fn name(self) -> &'static str {
        match self {
            Field::Speed => "speed",
            Field::Pressure => "pressure",
            Field::Density => "density",
        }
    }

    /// The field called `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Its number in the frame header.
    pub fn index(self) -> u32 {
        self as u32
    }
}

/// One state of the particles, in any order, with what the page shows beside it.
#[derive(Clone, Debug, Default)]
pub struct RawFrame {
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken (live), or the frame's number (playback).
    pub step: u64,
    /// Steps per wall second lately (live; 0 in playback).
    pub steps_per_s: f32,
    /// Frame index and count (playback; 0 and 0 live).
    pub frame: u32,
    /// Number of frames of the series (playback).
    pub frames: u32,
    /// [`PAUSED`] | [`FINISHED`] | [`BLEW_UP`].
    pub flags: u32,
    /// Positions (m).
    pub positions: Vec<Vec3>,
    /// Speeds (m/s).
    pub speeds: Vec<f32>,
    /// Pressures (Pa).
    pub pressures: Vec<f32>,
    /// Densities (kg/m³).
    pub densities: Vec<f32>,
}

impl RawFrame {
    /// A frame of the given particle state (velocities become speeds).
    pub fn new(
        time: f64,
        step: u64,
        positions: &[Vec3],
        velocities: &[Vec3],
        densities: &[f32],
        pressures: &[f32],
    ) -> Self {
        Self {
            time,
            step,
            positions: positions.to_vec(),
            speeds: velocities.iter().map(|v| v.length()).collect(),
            pressures: pressures.to_vec(),
            densities: densities.to_vec(),
            ..Self::default()
        }
    }

    fn values(&self, field: Field) -> &[f32] {
        match field {
            Field::Speed => &self.speeds,
            Field::Pressure => &self.pressures,
            Field::Density => &self.densities,
        }
    }

    /// The frame as the page reads it, coloured by `field`.
    pub fn encode(&self, field: Field) -> Vec<u8> {
        let n = self.positions.len();
        let values = self.values(field);
        let (lo, hi) = bounds(&self.positions);
        let (vmin, vmax) = range(values);
        let mut bytes = Vec::with_capacity(HEADER_BYTES + 8 * n);
        bytes.extend_from_slice(&MAGIC);
        bytes.extend_from_slice(&(n as u32).to_le_bytes());
        bytes.extend_from_slice(&self.time.to_le_bytes());
        bytes.extend_from_slice(&(self.step as f64).to_le_bytes());
        for x in [self.steps_per_s, vmin, vmax] {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        for x in [field.index(), self.frame, self.frames] {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        for x in lo.to_array().into_iter().chain(hi.to_array()) {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        bytes.extend_from_slice(&self.flags.to_le_bytes());
        bytes.extend_from_slice(&0u32.to_le_bytes());
        debug_assert_eq!(bytes.len(), HEADER_BYTES);
        // Sequential on purpose: this runs on a connection's thread, and rayon's global pool
        // would spin up workers that compete with the solver's for the cores.
        let extent = (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
        for p in &self.positions {
            let q = (*p - lo) / extent;
            for c in [q.x, q.y, q.z] {
                bytes.extend_from_slice(&quantise(c).to_le_bytes());
            }
        }
        let span = (vmax - vmin).max(f32::MIN_POSITIVE);
        for v in values {
            bytes.extend_from_slice(&quantise((v - vmin) / span).to_le_bytes());
        }
        bytes
    }
}

/// `t` in [0, 1] as a `u16` (NaN and values outside clamp to the ends).
fn quantise(t: f32) -> u16 {
    if t.is_nan() {
        return 0;
    }
    (t.clamp(0.0, 1.0) * 65535.0).round() as u16
}

/// The box of the finite positions (the unit box at the origin when there is none).
pub(crate) fn bounds(positions: &[Vec3]) -> (Vec3, Vec3) {
    let (lo, hi) = positions
        .iter()
        .filter(|p| p.is_finite())
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    if lo.x > hi.x {
        (Vec3::ZERO, Vec3::ONE)
    } else {
        (lo, hi)
    }
}

/// The range of the finite values ((0, 0) when there is none).
fn range(values: &[f32]) -> (f32, f32) {
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
    if lo > hi { (0.0, 0.0) } else { (lo, hi) }
}

/// The header of an encoded frame, read back (for tests and tools that consume the stream).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameHeader {
    /// Number of particles.
    pub particles: usize,
    /// Simulated time (s).
    pub time: f64,
    /// Step (live) or frame number (playback).
    pub step: f64,
    /// Steps per wall second.
    pub steps_per_s: f32,
    /// The field's range.
    pub field_range: (f32, f32),
    /// The field's number ([`Field::index`]).
    pub field: u32,
    /// Frame index (playback).
    pub frame: u32,
    /// Frame count (playback).
    pub frames: u32,
    /// The particles' bounding box.
    pub bounds: (Vec3, Vec3),
    /// State flags.
    pub flags: u32,
}

impl FrameHeader {
    /// Reads the header of `bytes`; `None` unless it is a whole frame.
    pub fn parse(bytes: &[u8]) -> Option<Self> {
        if bytes.len() < HEADER_BYTES || bytes[..4] != MAGIC {
            return None;
        }
        let u32_at = |k: usize| u32::from_le_bytes(bytes[k..k + 4].try_into().unwrap_or_default());
        let f32_at = |k: usize| f32::from_bits(u32_at(k));
        let f64_at = |k: usize| f64::from_le_bytes(bytes[k..k + 8].try_into().unwrap_or_default());
        let particles = u32_at(4) as usize;
        if bytes.len() != HEADER_BYTES + 8 * particles {
            return None;
        }
        let vec_at = |k: usize| Vec3::new(f32_at(k), f32_at(k + 4), f32_at(k + 8));
        Some(Self {
            particles,
            time: f64_at(8),
            step: f64_at(16),
            steps_per_s: f32_at(24),
            field_range: (f32_at(28), f32_at(32)),
            field: u32_at(36),
            frame: u32_at(40),
            frames: u32_at(44),
            bounds: (vec_at(48), vec_at(60)),
            flags: u32_at(72),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_round_trips_through_its_header_and_quantisation() {
        let positions = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 4.0)];
        let velocities = [Vec3::new(3.0, 4.0, 0.0), Vec3::ZERO];
        let mut frame = RawFrame::new(
            0.25,
            7,
            &positions,
            &velocities,
            &[1000.0, 1010.0],
            &[0.0, 50.0],
        );
        frame.flags = PAUSED;
        let bytes = frame.encode(Field::Speed);
        let header = FrameHeader::parse(&bytes).expect("a whole frame");
        assert_eq!(header.particles, 2);
        assert_eq!(header.time, 0.25);
        assert_eq!(header.step, 7.0);
        assert_eq!(header.field_range, (0.0, 5.0));
        assert_eq!(header.bounds, (Vec3::ZERO, Vec3::new(1.0, 2.0, 4.0)));
        assert_eq!(header.flags, PAUSED);
        let u16_at = |k: usize| u16::from_le_bytes([bytes[k], bytes[k + 1]]);
        // The second particle is the box's far corner; the first particle is the fastest.
        assert_eq!([u16_at(86), u16_at(88), u16_at(90)], [65535, 65535, 65535]);
        assert_eq!(u16_at(HEADER_BYTES + 12), 65535);
        assert_eq!(u16_at(HEADER_BYTES + 14), 0);
        // A truncated frame is not a frame.
        assert!(FrameHeader::parse(&bytes[..bytes.len() - 1]).is_none());
    }

    #[test]
    fn non_finite_values_do_not_poison_the_ranges() {
        let positions = [Vec3::ZERO, Vec3::splat(f32::NAN), Vec3::ONE];
        let frame = RawFrame::new(
            0.0,
            0,
            &positions,
            &[Vec3::ZERO; 3],
            &[1.0; 3],
            &[1.0, f32::INFINITY, 3.0],
        );
        let header = FrameHeader::parse(&frame.encode(Field::Pressure)).expect("a frame");
        assert_eq!(header.bounds, (Vec3::ZERO, Vec3::ONE));
        assert_eq!(header.field_range, (1.0, 3.0));
    }
}
