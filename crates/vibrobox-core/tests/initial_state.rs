//! Starting from a given state (`Engine::from_frame`, `initial.from` in the config): the last
//! frame of one run becomes the first state of the next under a new drive, after every value
//! has been verified.

use vibrobox_core::{Engine, Engine3d, EngineConfig, Error, Frame};

fn key_of<T>(r: vibrobox_core::Result<T>) -> (String, String) {
    match r {
        Err(Error::Config { key, allowed, .. }) => (key, allowed),
        Err(e) => panic!("expected a config error, got {e}"),
        Ok(_) => panic!("a bad state was accepted"),
    }
}

/// A frequency ramp: the paper's bed run at 20 Hz, then continued from its last frame at 25 Hz.
/// The new engine starts at t = 0 with exactly the old positions (x wrapped into the box),
/// velocities and spins, and runs.
#[test]
fn the_last_frame_of_a_run_starts_the_next() {
    let mut cfg = EngineConfig::paper_bed(2.0);
    cfg.pair_tangential_restitution = 0.5;
    let mut a = Engine::new(cfg.clone()).unwrap();
    a.run().unwrap();
    let last = a.frame();
    let ramp = EngineConfig { frequency: 25.0, ..cfg };
    let mut b: Engine = Engine::from_frame(ramp.clone(), &last).unwrap();
    assert_eq!(b.time(), 0.0);
    let first = b.frame();
    for (name, got, want) in
        [("x", &first.x, &last.x), ("z", &first.z, &last.z), ("vx", &first.vx, &last.vx), ("omega", &first.omega, &last.omega)]
    {
        assert_eq!(got, want, "{name}");
    }
    b.check().unwrap();
    b.run().unwrap();
    assert!(b.counters().pair_collisions > 1000);
}

/// The same in 3D: spheres, with y, vy and the ω vector.
#[test]
fn a_3d_state_starts_a_3d_run() {
    let cfg = EngineConfig::paper_bed_3d(2.0, 0.02);
    let mut a = Engine3d::new_3d(cfg.clone()).unwrap();
    a.advance(0.3, u64::MAX).unwrap();
    let last = a.frame();
    let mut b: Engine3d = Engine3d::from_frame(EngineConfig { frequency: 15.0, ..cfg }, &last).unwrap();
    assert_eq!(b.frame().y, last.y);
    b.advance(0.3, u64::MAX).unwrap();
    b.check().unwrap();
    // A 2D frame does not start a 3D run: no y.
    let two_d = Engine::new(EngineConfig::paper_bed(1.0)).unwrap().frame();
    let (key, why) = key_of(Engine3d::<vibrobox_core::TournamentTree>::from_frame(EngineConfig::paper_bed_3d(1.0, 0.2), &two_d));
    assert_eq!(key, "initial_state");
    assert!(why.contains("x has") || why.contains("y has"), "{why}");
}

/// Nothing of the state is trusted: wrong lengths, a NaN, a particle below the new piston's
/// lowest point (a smaller amplitude) or above the lid, two particles on top of each other are
/// all refused, by key, saying what is wrong.
#[test]
fn a_bad_state_is_refused_saying_why() {
    let cfg = EngineConfig::paper_bed(2.0);
    let mut a = Engine::new(cfg.clone()).unwrap();
    a.advance(0.2, u64::MAX).unwrap();
    let good = a.frame();
    let bad = |f: Frame, c: &EngineConfig| key_of(Engine::<vibrobox_core::TournamentTree>::from_frame(c.clone(), &f));

    let mut f = good.clone();
    f.vx.pop();
    let (key, why) = bad(f, &cfg);
    assert_eq!(key, "initial_state");
    assert!(why.contains("vx has 199 values"), "{why}");

    let mut f = good.clone();
    f.vz[7] = f64::NAN;
    assert!(bad(f, &cfg).1.contains("vz holds a value that is not a finite number"));

    let mut f = good.clone();
    let low = (0..f.z.len()).min_by(|&i, &j| f.z[i].total_cmp(&f.z[j])).unwrap();
    f.z[low] = -cfg.amplitude; // half a diameter into the piston at its lowest point
    assert!(bad(f, &cfg).1.contains(&format!("particle {low} at z")));

    let mut f = good.clone();
    f.z[3] = cfg.height;
    assert!(bad(f, &cfg).1.contains("particle 3 at z"));

    let mut f = good.clone();
    (f.x[1], f.z[1]) = (f.x[0], f.z[0]);
    let (key, why) = bad(f, &cfg);
    assert_eq!(key, "initial_state");
    assert!(why.contains("overlap"), "{why}");

    // The good state is accepted by the same config.
    let _: Engine = Engine::from_frame(cfg, &good).unwrap();
}
