//! The box container: walls that project particles back inside and reflect their velocity, and
//! the solid obstacles inside it, which push particles out.

use glam::Vec3;

/// A solid axis-aligned box inside the container (a static obstacle the fluid flows around).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Obstacle {
    /// True when `p` is strictly inside the solid.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpgt(self.min).all() && p.cmplt(self.max).all()
    }

    /// Distance from `p` to the solid (0 inside or on it).
    #[inline]
    pub fn distance(&self, p: Vec3) -> f32 {
        (self.min - p).max(p - self.max).max(Vec3::ZERO).length()
    }
}

/// An axis-aligned box whose walls keep particles in (the only boundary the seed paper uses),
/// with optional solid [`Obstacle`]s inside it.
///
/// A particle found outside after a position update is projected onto the wall; the velocity
/// component into the wall is reversed and scaled by `restitution` (0 = inelastic, 1 = elastic),
/// and the tangential components are scaled by `1 − friction`. A particle found inside an
/// obstacle is put on the obstacle's nearest face and given the same response.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxContainer {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
    /// Fraction of the normal speed kept on impact, in `[0, 1]`.
    pub restitution: f32,
    /// Fraction of the tangential speed removed on impact, in `[0, 1]`.
    pub friction: f32,
    /// Solid boxes inside the container (empty for most scenes: they cost nothing then).
    pub obstacles: Vec<Obstacle>,
}

/// Which walls a particle touched in one projection: bit `2·axis` for a wall whose normal points
/// along `+axis` (the container's lower wall, an obstacle's upper face), `2·axis + 1` for one
/// whose normal points along `−axis`.
pub type Contacts = u8;

impl BoxContainer {
    /// A box with inelastic, frictionless walls and no obstacles.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self {
            min,
            max,
            restitution: 0.0,
            friction: 0.0,
            obstacles: Vec::new(),
        }
    }

    /// True when `p` is inside the closed box and outside every obstacle.
    #[inline]
    pub fn admits(&self, p: Vec3) -> bool {
        self.contains(p) && !self.obstacles.iter().any(|o| o.contains(p))
    }

    /// True when `p` is inside the closed box.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// `p` moved into the box and out of every obstacle (the position part of
    /// [`BoxContainer::resolve`], for predicted positions that carry no velocity).
    #[inline]
    pub fn confine(&self, p: Vec3) -> Vec3 {
        let mut p = p.clamp(self.min, self.max);
        if !self.obstacles.is_empty() {
            let mut no_velocity = Vec3::ZERO;
            self.resolve(&mut p, &mut no_velocity);
        }
        p
    }

    /// The walls and obstacle faces that `p` lies on (or beyond), as [`Contacts`]: for positions
    /// already confined, to give their velocity the wall response.
    #[inline]
    pub fn touching(&self, p: Vec3) -> Contacts {
        let mut contacts = 0;
        for axis in 0..3 {
            if p[axis] <= self.min[axis] {
                contacts |= 1 << (2 * axis);
            } else if p[axis] >= self.max[axis] {
                contacts |= 1 << (2 * axis + 1);
            }
        }
        for o in &self.obstacles {
            if p.cmpge(o.min).all() && p.cmple(o.max).all() {
                for axis in 0..3 {
                    if p[axis] == o.max[axis] {
                        contacts |= 1 << (2 * axis);
                    } else if p[axis] == o.min[axis] {
                        contacts |= 1 << (2 * axis + 1);
                    }
                }
            }
        }
        contacts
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
        for obstacle in &self.obstacles {
            if obstacle.contains(*position) {
                // Out through the nearest face.
                let below = *position - obstacle.min;
                let above = obstacle.max - *position;
                let (mut axis, mut depth, mut upper) = (0, f32::INFINITY, false);
                for a in 0..3 {
                    if below[a] < depth {
                        (axis, depth, upper) = (a, below[a], false);
                    }
                    if above[a] < depth {
                        (axis, depth, upper) = (a, above[a], true);
                    }
                }
                if upper {
                    position[axis] = obstacle.max[axis];
                    contacts |= 1 << (2 * axis);
                } else {
                    position[axis] = obstacle.min[axis];
                    contacts |= 1 << (2 * axis + 1);
                }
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
            restitution,
            friction,
            ..BoxContainer::new(Vec3::ZERO, Vec3::ONE)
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
    fn obstacles_push_particles_out_through_the_nearest_face() {
        let mut b = unit_box(0.0, 0.0);
        b.obstacles.push(Obstacle {
            min: Vec3::new(0.4, 0.0, 0.4),
            max: Vec3::new(0.6, 0.3, 0.6),
        });
        // Just below the top face, falling: lands on the top, normal speed removed.
        let mut p = Vec3::new(0.5, 0.29, 0.5);
        let mut v = Vec3::new(0.5, -2.0, 0.0);
        assert!(!b.admits(p));
        let contacts = b.resolve(&mut p, &mut v);
        assert_eq!(p, Vec3::new(0.5, 0.3, 0.5));
        assert_eq!(v, Vec3::new(0.5, 0.0, 0.0));
        assert_eq!(contacts, 1 << 2, "a face whose normal points along +y");
        assert!(b.admits(p));
        // Just inside the −x face, moving in: out through that face.
        let mut q = Vec3::new(0.41, 0.1, 0.5);
        let mut w = Vec3::new(1.0, 0.0, 0.0);
        assert_eq!(b.resolve(&mut q, &mut w), 1 << 1);
        assert_eq!(q.x, 0.4);
        assert_eq!(w.x, 0.0);
        assert!((b.obstacles[0].distance(Vec3::new(0.5, 0.5, 0.5)) - 0.2).abs() < 1e-6);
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
