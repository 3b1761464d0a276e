//! The one table of everything the engine reports: every summary value and every counter, with
//! its kind, its SI unit and a one-line description.
//!
//! [`Engine::summary`](crate::Engine::summary) and
//! [`Engine::counter_values`](crate::Engine::counter_values) are built from [`OBSERVABLES`],
//! and the Python side reads it (`vibrobox._core.observables()`) instead of keeping its own
//! lists of names. A test checks that the engine emits exactly the names listed here.

/// What kind of number an observable is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A time average over the measurement window; the summary also holds its standard error
    /// under the name with `_err` appended (same unit).
    Mean,
    /// An integer count.
    Count,
    /// A plain float (a duration, for instance).
    Value,
}

impl Kind {
    /// "mean", "count" or "value".
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Mean => "mean",
            Kind::Count => "count",
            Kind::Value => "value",
        }
    }
}

/// Which output an observable belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Table {
    /// `Engine::summary()`: time averages with errors, the run's counts and durations.
    Summary,
    /// `Engine::counter_values()`: event counts since t = 0.
    Counters,
}

impl Table {
    /// "summary" or "counters".
    pub fn as_str(self) -> &'static str {
        match self {
            Table::Summary => "summary",
            Table::Counters => "counters",
        }
    }
}

/// One reported quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Observable {
    /// Name, as in every output file.
    pub name: &'static str,
    /// Kind of number.
    pub kind: Kind,
    /// SI unit ("" when dimensionless or a count).
    pub unit: &'static str,
    /// One line saying what it is.
    pub description: &'static str,
    /// The output it belongs to.
    pub table: Table,
}

const fn obs(table: Table, kind: Kind, name: &'static str, unit: &'static str, description: &'static str) -> Observable {
    Observable { name, kind, unit, description, table }
}

use Kind::{Count, Mean, Value};
use Table::{Counters, Summary};

/// Every summary value and counter the engine reports.
pub const OBSERVABLES: &[Observable] = &[
    obs(Summary, Mean, "lid_collision_rate", "1/s", "disk-lid (top wall) collisions per second in the window; NaN in a periodic box"),
    obs(Summary, Mean, "lid_impulse", "kg m/s", "momentum given to the lid per lid collision; NaN in a periodic box"),
    obs(Summary, Mean, "lid_pressure", "N/m", "momentum given to the lid per second per unit width; NaN in a periodic box"),
    obs(Summary, Mean, "piston_collision_rate", "1/s", "disk-piston (bottom wall) collisions per second; NaN in a periodic box"),
    obs(Summary, Mean, "piston_impulse", "kg m/s", "momentum given to the piston per piston collision; NaN in a periodic box"),
    obs(Summary, Mean, "piston_pressure", "N/m", "momentum given to the piston per second per unit width; NaN in a periodic box"),
    obs(Summary, Mean, "temperature", "J", "translational kinetic energy per disk, time-averaged over samples"),
    obs(Summary, Mean, "rotational_temperature", "J", "rotational kinetic energy per disk, time-averaged over samples"),
    obs(Summary, Mean, "power_injected", "W", "work done by the piston on the disks per second"),
    obs(Summary, Mean, "power_dissipated", "W", "energy lost in collisions per second"),
    obs(Summary, Mean, "pair_collision_rate", "1/s", "disk-disk collisions per second in the window"),
    obs(Summary, Mean, "virial_pressure", "N/m", "periodic box only: (N T + sum r_ij . dp_i / (2 tau)) / area, the collisional virial"),
    obs(
        Summary,
        Mean,
        "kurtosis_vx",
        "",
        "with output.velocity_histograms: <c_x^4>/<c_x^2>^2 of c = v - u about the mean velocity u (3 for a Maxwellian)",
    ),
    obs(Summary, Mean, "kurtosis_vy", "", "with output.velocity_histograms, 3D only: <c_y^4>/<c_y^2>^2 (3 for a Maxwellian)"),
    obs(Summary, Mean, "kurtosis_vz", "", "with output.velocity_histograms: <c_z^4>/<c_z^2>^2 (3 for a Maxwellian)"),
    obs(
        Summary,
        Mean,
        "sonine_a2",
        "",
        "with output.velocity_histograms: Sonine coefficient d/(d+2) <|c|^4>/<|c|^2>^2 - 1 (0 for a Maxwellian)",
    ),
    obs(Summary, Value, "measured_seconds", "s", "simulated time of the measurement window covered so far"),
    obs(Summary, Count, "particles", "", "number of disks N"),
    obs(Summary, Count, "events", "", "events processed since t = 0, of every kind"),
    obs(Summary, Count, "collisions", "", "collisions since t = 0 (pair, piston, lid and side walls)"),
    obs(Summary, Count, "pair_collisions", "", "disk-disk collisions since t = 0"),
    obs(Summary, Count, "piston_collisions", "", "disk-piston (bottom wall) collisions since t = 0"),
    obs(Summary, Count, "lid_collisions", "", "disk-lid (top wall) collisions since t = 0"),
    obs(Summary, Count, "side_wall_collisions", "", "disk-side wall collisions since t = 0 (boxes with side walls, else 0)"),
    obs(Summary, Count, "tc_elastic_collisions", "", "collisions made elastic by the TC model since t = 0"),
    obs(Summary, Count, "cell_crossings", "", "cell crossings since t = 0"),
    obs(Summary, Count, "stale_events", "", "pair events found stale since t = 0"),
    obs(Summary, Value, "simulated_seconds", "s", "the engine's clock"),
    obs(
        Summary,
        Value,
        "profile_height",
        "m",
        "top z of the profiles' range: output.profile_height, else the lid (box top), or with boundary.z = piston the highest centre of the warm-up",
    ),
    obs(Counters, Count, "events", "", "events processed since t = 0, of every kind"),
    obs(Counters, Count, "collisions", "", "collisions since t = 0 (pair, piston, lid and side walls)"),
    obs(Counters, Count, "pair_collisions", "", "disk-disk collisions since t = 0"),
    obs(Counters, Count, "piston_collisions", "", "disk-piston (bottom wall) collisions since t = 0"),
    obs(Counters, Count, "lid_collisions", "", "disk-lid (top wall) collisions since t = 0"),
    obs(Counters, Count, "side_wall_collisions", "", "disk-side wall collisions since t = 0 (boxes with side walls, else 0)"),
    obs(Counters, Count, "wall_collisions", "", "collisions with the two fixed walls (walls boundary only, else 0)"),
    obs(Counters, Count, "tc_elastic_collisions", "", "collisions made elastic by the TC model since t = 0"),
    obs(Counters, Count, "cell_crossings", "", "cell crossings since t = 0"),
    obs(Counters, Count, "stale_events", "", "pair events found stale since t = 0"),
    obs(Counters, Count, "piston_searches", "", "piston searches resumed since t = 0"),
    obs(Counters, Count, "samples", "", "samples taken since t = 0"),
];

/// The observables of one table, in table order.
pub fn in_table(table: Table) -> impl Iterator<Item = &'static Observable> {
    OBSERVABLES.iter().filter(move |o| o.table == table)
}

/// The kind of a key of `Engine::summary()`: a listed name, or the `_err` twin of a mean
/// (which is a plain value).
pub fn summary_kind(key: &str) -> Option<Kind> {
    if let Some(o) = in_table(Table::Summary).find(|o| o.name == key) {
        return Some(o.kind);
    }
    let base = key.strip_suffix("_err")?;
    in_table(Table::Summary).any(|o| o.name == base && o.kind == Kind::Mean).then_some(Kind::Value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Engine, EngineConfig};
    use std::collections::BTreeSet;

    /// The summary's keys: virial_pressure only in a periodic box, the velocity moments only
    /// with velocity histograms (kurtosis_vy only in 3D).
    fn expected_summary_keys(with_virial: bool, with_velocities: bool) -> BTreeSet<String> {
        let mut k = BTreeSet::new();
        for o in in_table(Table::Summary) {
            if o.name == "virial_pressure" && !with_virial {
                continue;
            }
            if crate::velocities::SUMMARY_NAMES.contains(&o.name) && (!with_velocities || o.name == "kurtosis_vy") {
                continue;
            }
            k.insert(o.name.to_string());
            if o.kind == Kind::Mean {
                k.insert(format!("{}_err", o.name));
            }
        }
        k
    }

    #[test]
    fn names_are_unique_per_table() {
        for t in [Table::Summary, Table::Counters] {
            let names: Vec<_> = in_table(t).map(|o| o.name).collect();
            let set: BTreeSet<_> = names.iter().collect();
            assert_eq!(names.len(), set.len(), "{t:?}");
        }
    }

    #[test]
    fn the_engine_emits_exactly_the_listed_names() {
        let mut bed = EngineConfig::paper_bed(1.0);
        bed.measure_seconds = 0.2;
        let gas = EngineConfig::elastic_periodic(100, 0.3);
        let observed = EngineConfig { velocity_histograms: true, fields: vec![4, 3], ..bed.clone() };
        for (cfg, virial, velocities) in [(bed, false, false), (gas, true, false), (observed, false, true)] {
            let mut e = Engine::new(cfg).unwrap();
            e.advance(0.05, 100_000).unwrap();
            let keys: BTreeSet<String> = e.summary().into_keys().collect();
            assert_eq!(keys, expected_summary_keys(virial, velocities));
            for k in &keys {
                assert!(summary_kind(k).is_some(), "{k}");
            }
            let counters: Vec<&str> = e.counter_values().into_iter().map(|(k, _)| k).collect();
            let listed: Vec<&str> = in_table(Table::Counters).map(|o| o.name).collect();
            assert_eq!(counters, listed);
        }
    }

    #[test]
    fn a_box_without_walls_reports_its_wall_values_as_nan() {
        const WALL_VALUES: [&str; 6] =
            ["lid_collision_rate", "lid_impulse", "lid_pressure", "piston_collision_rate", "piston_impulse", "piston_pressure"];
        let mut bed = EngineConfig::paper_bed(1.0);
        bed.measure_seconds = 0.2;
        let mut walls = EngineConfig::paper_bed(1.0);
        walls.boundary = crate::BoundaryZ::Walls;
        walls.amplitude = 0.0;
        walls.gravity = 0.0; // so the disks reach the top wall too
        walls.measure_seconds = 0.2;
        let gas = EngineConfig::elastic_periodic(100, 0.3);
        for (cfg, has_walls) in [(bed, true), (walls, true), (gas, false)] {
            let boundary = cfg.boundary;
            let mut e = Engine::new(cfg).unwrap();
            e.advance(e.end_time(), u64::MAX).unwrap();
            let s = e.summary();
            for name in WALL_VALUES {
                for key in [name.to_string(), format!("{name}_err")] {
                    assert_eq!(s[&key].is_nan(), !has_walls, "{boundary:?} {key} = {}", s[&key]);
                }
            }
        }
    }
}
