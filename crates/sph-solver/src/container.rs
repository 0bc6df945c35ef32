//! The box container: walls that project particles back inside and reflect their velocity.

use glam::Vec3;

/// An axis-aligned box whose walls keep particles in (the only boundary the seed paper uses).
///
/// A particle found outside after a position update is projected onto the wall; the velocity
/// component into the wall is reversed and scaled by `restitution` (0 = inelastic, 1 = elastic),
/// and the tangential components are scaled by `1 − friction`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxContainer {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
    /// Fraction of the normal speed kept on impact, in `[0, 1]`.
    pub restitution: f32,
    /// Fraction of the tangential speed removed on impact, in `[0, 1]`.
    pub friction: f32,
}

/// Which walls a particle touched in one projection: bit `2·axis` for the lower wall, `2·axis + 1`
/// for the upper one.
pub type Contacts = u8;

impl BoxContainer {
    /// True when `p` is inside the closed box.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Projects `position` into the box and applies the wall response to `velocity`; returns the
    /// walls touched, so that a second velocity (leap-frog's) can be given the same response.
    #[inline]
    pub fn resolve(&self, position: &mut Vec3, velocity: &mut Vec3) -> Contacts {
        let mut contacts = 0;
        for axis in 0..3 {
            if position[axis] < self.min[axis] {
                position[axis] = self.min[axis];
                contacts |= 1 << (2 * axis);
            } else if position[axis] > self.max[axis] {
                position[axis] = self.max[axis];
                contacts |= 1 << (2 * axis + 1);
            }
        }
        if contacts != 0 {
            self.respond(velocity, contacts);
        }
        contacts
    }

    /// The velocity response for a given set of wall contacts.
    #[inline]
    pub fn respond(&self, velocity: &mut Vec3, contacts: Contacts) {
        let mut normal_axes = [false; 3];
        for (axis, is_normal) in normal_axes.iter_mut().enumerate() {
            let lower = contacts & (1 << (2 * axis)) != 0;
            let upper = contacts & (1 << (2 * axis + 1)) != 0;
            if (lower && velocity[axis] < 0.0) || (upper && velocity[axis] > 0.0) {
                velocity[axis] *= -self.restitution;
            }
            *is_normal = lower || upper;
        }
        let keep = 1.0 - self.friction;
        for (axis, is_normal) in normal_axes.iter().enumerate() {
            if !is_normal {
                velocity[axis] *= keep;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(restitution: f32, friction: f32) -> BoxContainer {
        BoxContainer {
            min: Vec3::ZERO,
            max: Vec3::ONE,
            restitution,
            friction,
        }
    }

    #[test]
    fn projects_and_reflects_into_the_box() {
        let b = unit_box(0.5, 0.0);
        let mut p = Vec3::new(-0.1, 0.5, 1.2);
        let mut v = Vec3::new(-2.0, 1.0, 4.0);
        let contacts = b.resolve(&mut p, &mut v);
        assert_eq!(p, Vec3::new(0.0, 0.5, 1.0));
        assert_eq!(v, Vec3::new(1.0, 1.0, -2.0));
        assert_eq!(contacts, 0b10_0001);
        assert!(b.contains(p));
    }

    #[test]
    fn friction_slows_only_tangential_motion_and_leaves_inside_particles_alone() {
        let b = unit_box(0.0, 0.25);
        let mut p = Vec3::new(0.5, -0.01, 0.5);
        let mut v = Vec3::new(4.0, -1.0, -8.0);
        b.resolve(&mut p, &mut v);
        assert_eq!(v, Vec3::new(3.0, 0.0, -6.0));
        let mut inside = Vec3::splat(0.5);
        let mut w = Vec3::new(1.0, 2.0, 3.0);
        assert_eq!(b.resolve(&mut inside, &mut w), 0);
        assert_eq!(w, Vec3::new(1.0, 2.0, 3.0));
    }

    #[test]
    fn a_particle_leaving_the_wall_keeps_its_velocity() {
        // Outside but already moving back in: no reflection (that would push it out again).
        let b = unit_box(1.0, 0.0);
        let mut p = Vec3::new(0.5, -0.01, 0.5);
        let mut v = Vec3::new(0.0, 3.0, 0.0);
        b.resolve(&mut p, &mut v);
        assert_eq!(v, Vec3::new(0.0, 3.0, 0.0));
    }
}
