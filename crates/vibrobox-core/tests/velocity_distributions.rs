//! Velocity distributions and coarse-grained fields from the real engine (issue 10), against
//! equilibrium statistical mechanics.
//!
//! An elastic gas of hard disks in a periodic box without gravity is in equilibrium: its
//! velocities are those of the microcanonical ensemble, uniform on the sphere of fixed kinetic
//! energy in the D = d(N − 1) dimensions left by the zero total momentum. One component of a
//! point uniform on a D-sphere has ⟨x⁴⟩/⟨x²⟩² = 3D/(D + 2), so the kurtosis of each component
//! is 3D/(D + 2) (→ 3, the Maxwellian, as N → ∞; 2.99 at N = 400) and
//! a₂ = d/(d + 2) ⟨|c|⁴⟩/⟨|c|²⟩² − 1 = D/(D + 2) − 1 = −2/(D + 2) (→ 0). The tolerance is three
//! of the engine's own block errors (jackknife over 20 blocks of 0.2 s, each about 200 mean
//! free times and twice the decay time of the box's slowest shear mode, L²/(4π² ν) ≈ 0.1 s:
//! shorter blocks are correlated through it and underestimate the errors of the fields).

use std::sync::OnceLock;
use vibrobox_core::checkpoint::raw;
use vibrobox_core::{Engine, EngineConfig, Error, FieldTable, VelocityTable};

/// 400 elastic disks at area fraction 0.3 in a periodic box, g = 0, measured for 4 s.
fn gas() -> EngineConfig {
    EngineConfig {
        warmup_seconds: 0.05,
        measure_seconds: 4.0,
        sample_interval: 0.005,
        blocks: 20,
        velocity_histograms: true,
        fields: vec![6, 6],
        ..EngineConfig::elastic_periodic(400, 0.3)
    }
}

fn run(cfg: EngineConfig) -> Engine {
    let mut e = Engine::new(cfg).unwrap();
    e.run().unwrap();
    e
}

/// The gas, run once for every test that reads it.
fn gas_run() -> &'static Engine {
    static GAS: OnceLock<Engine> = OnceLock::new();
    GAS.get_or_init(|| run(gas()))
}

/// Rows of one (band, component) group.
fn group(t: &VelocityTable, band: i64, component: &str) -> Vec<usize> {
    (0..t.band.len()).filter(|&r| t.band[r] == band && t.component[r] == component).collect()
}

fn col<'a>(t: &'a FieldTable, name: &str) -> &'a [f64] {
    t.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

/// The summary's kurtosis of each named component is 3D/(D + 2) and its a₂ is −2/(D + 2),
/// D = d(N − 1), each within three of its own errors (module doc).
fn check_microcanonical(s: &std::collections::BTreeMap<String, f64>, d: f64, n: f64, components: &[&str]) {
    let dof = d * (n - 1.0);
    let kurtosis = 3.0 * dof / (dof + 2.0);
    for &k in components {
        let (v, err) = (s[k], s[&format!("{k}_err")]);
        eprintln!("{k} = {v} ± {err} (reference {kurtosis})");
        assert!(err > 0.0 && (v - kurtosis).abs() < 3.0 * err, "{k} = {v} ± {err}, reference {kurtosis}");
    }
    let a2 = -2.0 / (dof + 2.0);
    let (v, err) = (s["sonine_a2"], s["sonine_a2_err"]);
    eprintln!("a2 = {v} ± {err} (reference {a2})");
    assert!(err > 0.0 && (v - a2).abs() < 3.0 * err, "a2 = {v} ± {err}, reference {a2}");
}

#[test]
fn an_elastic_gas_has_the_microcanonical_maxwellian() {
    let e = gas_run();
    let s = e.summary();
    check_microcanonical(&s, 2.0, 400.0, &["kurtosis_vx", "kurtosis_vz"]);
    assert!(!s.contains_key("kurtosis_vy"));
    // Every histogram, of the box and of each of the 4 bands, integrates to one (to 1e-12):
    // nothing fell outside the bins (8 spreads wide).
    let t = e.velocity_table().unwrap();
    for band in -1..4 {
        for c in ["vx", "vz", "speed"] {
            let rows = group(&t, band, c);
            assert_eq!(rows.len(), 160);
            assert_eq!(t.outside[rows[0]], 0, "{band} {c}");
            let integral: f64 = rows.iter().map(|&r| t.density[r] * (t.v_hi[r] - t.v_lo[r])).sum();
            assert!((integral - 1.0).abs() < 1e-12, "band {band} {c}: {integral}");
        }
    }
    // The box's samples: N disks in each of the measurement's samples.
    let samples = (4.0f64 / 0.005).round() as u64;
    assert_eq!(t.samples[group(&t, -1, "vx")[0]], 400 * samples);
}

#[test]
fn the_fields_of_an_elastic_gas_sum_to_n_and_do_not_flow() {
    let e = gas_run();
    let cfg = e.config();
    let f = e.field_table().unwrap();
    let area = cfg.width / 6.0 * cfg.height / 6.0;
    // Σ density × cell area = N (every sample holds all 400 disks; rounding only).
    let total: f64 = col(&f, "density").iter().map(|d| d * area).sum();
    assert!((total - 400.0).abs() < 1e-12 * 400.0, "{total}");
    // The total momentum is zero from the start and conserved: Σ density × area × u = 0 (to
    // rounding, against N × the thermal speed ≈ 400 m/s).
    for k in ["vx", "vz"] {
        let p: f64 = col(&f, "density").iter().zip(col(&f, k)).map(|(d, u)| d * area * u).sum();
        assert!(p.abs() < 1e-10, "{k}: {p}");
    }
    // Each cell's mean velocity is zero within its error: (u / err)² averages about 1 over the
    // 72 cell components (tolerance [0.5, 2]).
    let mut chi2 = vec![];
    for k in ["vx", "vz"] {
        chi2.extend(col(&f, k).iter().zip(col(&f, &format!("{k}_err"))).map(|(u, e)| (u / e).powi(2)));
    }
    let mean = chi2.iter().sum::<f64>() / chi2.len() as f64;
    eprintln!("mean (u/err)^2 = {mean}");
    assert!((0.5..2.0).contains(&mean), "{mean}");
    // Equipartition: every cell's temperature_xx and temperature_zz is the gas's k_B T = the
    // summary's temperature (2D: E_kin per disk = k_B T), within 5 errors.
    let t = e.summary()["temperature"];
    for k in ["temperature_xx", "temperature_zz"] {
        for (v, err) in col(&f, k).iter().zip(col(&f, &format!("{k}_err"))) {
            assert!((v - t).abs() < 5.0 * err, "{k} = {v} ± {err}, temperature {t}");
        }
    }
}

/// The paper's bed (n = 2, f = 20 Hz, r(v)) with both observers.
fn bed() -> EngineConfig {
    EngineConfig { velocity_histograms: true, fields: vec![10, 8], ..EngineConfig::paper_bed(2.0) }
}

/// An observation, not a theorem about beds: a vibrated inelastic bed is far from one
/// Maxwellian. Its temperature varies with height and with the piston's phase, and pooled over
/// the window its horizontal velocities are a mixture of zero-mean Gaussians of different
/// widths σ, whose kurtosis 3⟨σ⁴⟩/⟨σ²⟩² is at least 3 (vz also carries the bed's bulk motion);
/// the bed measured here gives about 5 (vx) and 7 (vz) with errors below 0.1, so "above 3 by
/// more than 5 errors" is robust.
#[test]
fn a_vibrated_inelastic_bed_has_fat_tails() {
    let e = run(bed());
    let s = e.summary();
    for k in ["kurtosis_vx", "kurtosis_vz"] {
        let (v, err) = (s[k], s[&format!("{k}_err")]);
        assert!(v > 3.0 + 5.0 * err && err > 0.0, "{k} = {v} ± {err}");
    }
    assert!(s["sonine_a2"] > 5.0 * s["sonine_a2_err"], "a2 = {} ± {}", s["sonine_a2"], s["sonine_a2_err"]);
    // The bed's fields cover every disk, the piston's stroke included.
    let f = e.field_table().unwrap();
    let cfg = e.config();
    let volume = cfg.width / 10.0 * (cfg.height + cfg.amplitude) / 8.0;
    let total: f64 = col(&f, "density").iter().map(|d| d * volume).sum();
    assert!((total - cfg.particles as f64).abs() < 1e-12 * total, "{total}");
    // And by phase, each of the 32 phase bins.
    let p = e.field_phase_table().unwrap();
    assert_eq!(col(&p, "phase").len(), 32 * 80);
    for k in 0..32 {
        let total: f64 = (0..80).map(|c| col(&p, "density")[k * 80 + c] * volume).sum();
        assert!((total - cfg.particles as f64).abs() < 1e-12 * total, "phase bin {k}: {total}");
    }
}

#[test]
fn a_run_continued_from_a_checkpoint_observes_the_same() {
    // The observers are part of the persistent state: stopping and continuing changes nothing,
    // bit for bit (the histogram ranges were fixed before the checkpoint, at the start of the
    // measurement, t = 0.5 s).
    let mut a = Engine::new(bed()).unwrap();
    a.advance(0.8, u64::MAX).unwrap();
    let mut b: Engine = Engine::load_checkpoint(&a.save_checkpoint().unwrap()).unwrap();
    a.run().unwrap();
    b.run().unwrap();
    assert_eq!(format!("{:?}", a.summary()), format!("{:?}", b.summary()));
    assert_eq!(format!("{:?}", a.velocity_table()), format!("{:?}", b.velocity_table()));
    assert_eq!(format!("{:?}", a.field_table()), format!("{:?}", b.field_table()));
    assert_eq!(format!("{:?}", a.field_phase_table()), format!("{:?}", b.field_phase_table()));
    // A forged state (valid checksum) whose observers do not match its config is refused.
    let refusal = |edit: &dyn Fn(&mut raw::State)| -> String {
        let mut state = raw::decode::<vibrobox_core::vec2::Vec2>(&a.save_checkpoint().unwrap()).unwrap();
        edit(&mut state);
        match Engine::<vibrobox_core::TournamentTree>::load_checkpoint(&raw::encode(&state).unwrap()) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("a forged checkpoint was accepted"),
        }
    };
    assert!(refusal(&|s| s.velocities = None).contains("velocity histograms: present or absent"));
    assert!(refusal(&|s| s.coarse_fields = None).contains("fields: present or absent"));
    let other = Engine::new(EngineConfig { velocity_bins: 20, fields: vec![3, 3], ..bed() }).unwrap();
    let foreign = raw::decode::<vibrobox_core::vec2::Vec2>(&other.save_checkpoint().unwrap()).unwrap();
    let m = refusal(&|s| s.velocities = foreign.velocities.clone());
    assert!(m.contains("velocity histograms: dimensions, bins or bands differ"), "{m}");
    let m = refusal(&|s| s.coarse_fields = foreign.coarse_fields.clone());
    assert!(m.contains("fields: the grid or phase bins differ"), "{m}");
}

#[test]
fn the_observers_cost_nothing_when_off_and_change_no_event() {
    // Observing is reading: the same events, clock and counters with or without them.
    let mut cfg = EngineConfig::paper_bed(2.0);
    cfg.measure_seconds = 0.5;
    let mut plain = Engine::new(cfg.clone()).unwrap();
    let mut observed = Engine::new(EngineConfig { velocity_histograms: true, fields: vec![5, 5], ..cfg }).unwrap();
    plain.run().unwrap();
    observed.run().unwrap();
    assert_eq!(plain.counters(), observed.counters());
    assert_eq!(plain.disks(), observed.disks());
    assert!(plain.velocity_table().is_none() && plain.field_table().is_none());
}

#[test]
fn bad_observer_settings_name_their_field() {
    let key = |cfg: EngineConfig| match Engine::new(cfg) {
        Err(Error::Config { key, value, allowed }) => format!("{key} = {value}: {allowed}"),
        Err(other) => panic!("expected a config error, got {other}"),
        Ok(_) => panic!("accepted"),
    };
    let base = EngineConfig::paper_bed(1.0);
    let m = key(EngineConfig { fields: vec![4, 4, 4], ..base.clone() });
    assert!(m.starts_with("fields = [4, 4, 4]: must be two numbers of cells, [nx, nz]"), "{m}");
    let m = key(EngineConfig { fields: vec![0, 4], ..base.clone() });
    assert!(m.starts_with("fields = [0, 4]: each number of cells must be in 1..=100000"), "{m}");
    let m = key(EngineConfig { fields: vec![1000, 1000], ..base.clone() });
    assert!(m.contains("must be at most 2000000"), "{m}");
    let m = key(EngineConfig { velocity_bins: 1, ..base.clone() });
    assert!(m.starts_with("velocity_bins = 1: must be in 2..=100000"), "{m}");
    let m = key(EngineConfig { velocity_bands: 0, ..base });
    assert!(m.starts_with("velocity_bands = 0: must be in 1..=1000"), "{m}");
}

/// The same equilibrium in 3D, through the 3D engine: 400 elastic spheres at volume fraction
/// 0.2 in a periodic cube, g = 0, 4 s in 20 blocks. D = 3(N − 1) degrees of freedom, so each
/// of the three components has kurtosis 3D/(D + 2) and a₂ = −2/(D + 2) (module doc), within
/// three block errors; the histograms integrate to one; the fields (averaged over y, per
/// volume) sum to N, carry no mean flow and show k_B T = (2/3) × the kinetic energy per sphere
/// in every diagonal component.
#[test]
fn an_elastic_gas_of_spheres_has_the_microcanonical_maxwellian() {
    let cfg = EngineConfig {
        warmup_seconds: 0.05,
        measure_seconds: 4.0,
        sample_interval: 0.005,
        blocks: 20,
        velocity_histograms: true,
        fields: vec![4, 4],
        ..EngineConfig::elastic_periodic_3d(400, 0.2)
    };
    let mut e = vibrobox_core::Engine3d::new_3d(cfg.clone()).unwrap();
    e.run().unwrap();
    let s = e.summary();
    check_microcanonical(&s, 3.0, 400.0, &["kurtosis_vx", "kurtosis_vy", "kurtosis_vz"]);
    let t = e.velocity_table().unwrap();
    for band in -1..4 {
        for c in ["vx", "vy", "vz", "speed"] {
            let rows = group(&t, band, c);
            assert_eq!(rows.len(), 160);
            let integral: f64 = rows.iter().map(|&r| t.density[r] * (t.v_hi[r] - t.v_lo[r])).sum();
            assert!((integral - 1.0).abs() < 1e-12, "band {band} {c}: {integral}");
        }
    }
    let f = e.field_table().unwrap();
    let volume = cfg.width / 4.0 * cfg.depth * cfg.height / 4.0;
    let total: f64 = col(&f, "density").iter().map(|d| d * volume).sum();
    assert!((total - 400.0).abs() < 1e-12 * 400.0, "{total}");
    for k in ["vx", "vy", "vz"] {
        let p: f64 = col(&f, "density").iter().zip(col(&f, k)).map(|(d, u)| d * volume * u).sum();
        assert!(p.abs() < 1e-10, "{k}: {p}");
    }
    let kt = 2.0 / 3.0 * s["temperature"];
    for k in ["temperature_xx", "temperature_yy", "temperature_zz"] {
        for (v, err) in col(&f, k).iter().zip(col(&f, &format!("{k}_err"))) {
            assert!((v - kt).abs() < 5.0 * err, "{k} = {v} ± {err}, k_B T {kt}");
        }
    }
}
