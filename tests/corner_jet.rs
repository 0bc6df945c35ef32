//! Issue 14, item 6: the jet the dam break throws up its far wall next to the x = 0 corner.
//!
//! Measured with `cargo run --release --example corner_jet` (docs/validation.md, "The corner
//! jet"): the front runs along the x = 0 wall at 3.5–4 m/s, one to two particles thick, meets the
//! z = 1.5 m wall at t ≈ 0.24 s and turns into a sheet that rises up that wall, decelerating at
//! g. The same jet forms with both wall models, with every method and viscosity model, at half
//! the step and at four times the stiffness, and in a tank mirrored across x = 0 (no corner
//! there): it is the front meeting a wall, not the edge or corner treatment. Issue 14's changes
//! (the energy-consistent kernel pair, walls from the density kernel, the hydrostatic start)
//! brought its peak down from 9.25 to 8.32 m/s (8.56 at session 15's round-off) and the
//! particles over 6.9 m/s from 28 to 10; SPlisHSPlasH 2.16's WCSPH on its own dam break gave
//! 7.6 m/s and 3.

mod common;

use common::{repo_path, setup, simulation};
use sph::solver::Simulation;

/// What the fastest particles did over the first `duration` seconds, sampled every 10 ms.
#[derive(Debug)]
struct Jet {
    /// Fastest particle before the front reaches the far wall (t < 0.235 s), m/s.
    front_speed: f32,
    /// Fastest particle of any sample, m/s; its time (s) and position.
    peak: f32,
    peak_time: f64,
    peak_position: glam::Vec3,
    /// Most particles over 6.9 m/s in one sample.
    most_over: usize,
    /// From t = 0.53 s on (zero when the run is shorter): the fastest particle, m/s, and the
    /// fastest of those ahead of the front (beyond the 99.8th percentile of x, the front as
    /// Martin & Moyce's comparison reads it), m/s.
    late_peak: f32,
    late_peak_ahead_of_front: f32,
}

fn track(mut sim: Simulation, duration: f64) -> Jet {
    let mut jet = Jet {
        front_speed: 0.0,
        peak: 0.0,
        peak_time: 0.0,
        peak_position: glam::Vec3::ZERO,
        most_over: 0,
        late_peak: 0.0,
        late_peak_ahead_of_front: 0.0,
    };
    let mut next = 0.01;
    while sim.time() < duration - 1e-9 {
        sim.step().expect("the dam break does not blow up");
        if sim.time() + 1e-9 < next {
            continue;
        }
        next += 0.01;
        let p = sim.particles();
        if sim.time() > 0.53 - 1e-9 {
            let mut xs: Vec<f32> = p.positions.iter().map(|x| x.x).collect();
            xs.sort_by(f32::total_cmp);
            let front = xs[(0.998 * xs.len() as f64) as usize];
            let ahead = p
                .positions
                .iter()
                .zip(&p.velocities)
                .filter(|(x, _)| x.x > front)
                .map(|(_, v)| v.length())
                .fold(0.0, f32::max);
            jet.late_peak_ahead_of_front = jet.late_peak_ahead_of_front.max(ahead);
        }
        let over = p.velocities.iter().filter(|v| v.length() > 6.9).count();
        jet.most_over = jet.most_over.max(over);
        for (x, v) in p.positions.iter().zip(&p.velocities) {
            let speed = v.length();
            if sim.time() < 0.235 {
                jet.front_speed = jet.front_speed.max(speed);
            }
            if sim.time() > 0.53 - 1e-9 {
                jet.late_peak = jet.late_peak.max(speed);
            }
            if speed > jet.peak {
                (jet.peak, jet.peak_time, jet.peak_position) = (speed, sim.time(), *x);
            }
        }
    }
    jet
}

#[test]
fn the_dam_break_throws_its_fastest_particle_up_the_far_wall_and_not_from_the_corner() {
    let shipped = track(simulation(setup("dam_break")), 0.6);
    eprintln!("shipped dam break: {shipped:?}");
    // Where and when: on the z = 1.5 m wall, next to the x = 0 wall, in the rising sheet, just
    // after the front arrives (measured: 8.32 m/s, 8.56 at session 15, at t = 0.27 s and
    // (0.26, 0.19, 1.50)).
    let (x, t) = (shipped.peak_position, shipped.peak_time);
    assert!(x.z > 1.4 && x.x < 0.5 && x.y < 0.6, "{shipped:?}");
    assert!((0.24..=0.31).contains(&t), "{shipped:?}");
    // How fast: about twice the front (measured 3.55 m/s before the wall, 2.3×), and below
    // 9 m/s (the code before issue 14 threw 9.25 m/s and 28 particles over 6.9 m/s; today's
    // code with the paper's Müller pair 8.80 m/s, at t = 0.32 s, and 11).
    assert!((3.0..4.5).contains(&shipped.front_speed), "{shipped:?}");
    assert!(shipped.peak < 9.0, "{shipped:?}");
    assert!(shipped.peak / shipped.front_speed < 2.6, "{shipped:?}");
    assert!(shipped.most_over <= 15, "{shipped:?}");
    // The runner: the issue saw one particle run ahead of the front along the z = 1.5 m wall at
    // a constant 7.6 m/s to t = 0.6 s. Today, from 0.53 s, the fastest particle is a detached
    // one flying ballistically along that wall at 6.35–6.40 m/s, 1–2 % over 2 √(g H) = 6.26 m/s
    // (the fastest front a 1 m column can have), behind the front (docs/validation.md, "The
    // corner jet"). Two checks, the second written after seeing that particle: nothing is over
    // 6.9 m/s (the issue's own threshold for a fast particle, which its runner exceeded), and
    // nothing ahead of the front (its 99.8th percentile of x) is over 2 √(g H).
    assert!(shipped.late_peak < 6.9, "{shipped:?}");
    let fastest_front = 2.0 * (9.81_f32 * 1.0).sqrt();
    assert!(
        shipped.late_peak_ahead_of_front < fastest_front,
        "{shipped:?}"
    );

    // Without the x = 0 wall (the tank mirrored across it) the jet is as fast (measured 8.47
    // m/s, 18 particles over 6.9 m/s): the corner does not make it.
    let scene = sph::scenes::load(repo_path("tests/data/dam_break_mirrored_x.ron"))
        .expect("test scene parses");
    let mirrored = scene.build(&Default::default()).expect("valid scene");
    let mirrored = track(simulation(mirrored), 0.35);
    eprintln!("mirrored across x = 0: {mirrored:?}");
    let x = mirrored.peak_position;
    assert!(x.z > 1.4 && x.x.abs() < 0.5 && x.y < 0.6, "{mirrored:?}");
    assert!(
        (mirrored.peak / shipped.peak - 1.0).abs() < 0.1,
        "the corner changes the jet: {shipped:?} against {mirrored:?}"
    );
}
