//! What the engine reports: frames, time series, profiles, the summary and its counts.

use super::state::wrap;
use super::Engine;
use crate::calendar::Calendar;
use crate::config::BoundaryZ;
use crate::fields::FieldTable;
use crate::observe::{Frame, Profiles, TimeSeries, Window};
use crate::schema::{self, Kind, Table};
use crate::vector::Vector;
use crate::velocities::{self, VelocityTable};
use std::collections::BTreeMap;

impl<C: Calendar, V: Vector> Engine<C, V> {
    /// Every disk at the current time.
    pub fn frame(&self) -> Frame {
        let t = self.now;
        let mut f = Frame { time: t, piston_z: self.piston_height(t), ..Frame::default() };
        for d in &self.disks {
            let (p, v) = d.at(t, self.gravity);
            f.x.push(wrap(p.axis(0), self.width));
            f.z.push(match self.period_z {
                Some(h) => wrap(p.z(), h),
                None => p.z(),
            });
            f.vx.push(v.axis(0));
            f.vz.push(v.z());
            if V::DIM == 3 {
                f.y.push(wrap(p.axis(1), self.depth));
                f.vy.push(v.axis(1));
            }
            f.omega.extend(V::spin_components(d.omega));
        }
        f
    }

    /// Snapshots recorded at the requested times.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Time series of every sample so far.
    pub fn timeseries(&self) -> &TimeSeries {
        &self.measure.series
    }

    /// Height profiles so far.
    pub fn profiles(&self) -> Profiles {
        self.measure.profiles()
    }

    /// Time-averaged observables with standard errors, over the blocks completed so far, plus
    /// the run's counters (SPEC §3). The names, kinds and units are those of
    /// [`schema::OBSERVABLES`](crate::schema::OBSERVABLES), table `Summary`.
    pub fn summary(&self) -> BTreeMap<String, f64> {
        let means: Vec<&'static str> = schema::in_table(Table::Summary).filter(|o| o.kind == Kind::Mean).map(|o| o.name).collect();
        let mut out = self.measure.estimate(self.now, |w| means.iter().filter_map(|&name| self.mean(name, w).map(|v| (name, v))).collect());
        if let Some(h) = &self.velocities {
            for (name, v, e) in h.summary(self.measure.covered(self.now).0) {
                out.insert(name.to_string(), v);
                out.insert(format!("{name}_err"), e);
            }
        }
        // Mixtures: each species' mean height, named after it.
        for (sp, (z, e)) in self.cfg.species.iter().zip(self.measure.species_heights(self.now)) {
            out.insert(format!("mean_height.{}", sp.name), z);
            out.insert(format!("mean_height.{}_err", sp.name), e);
        }
        for o in schema::in_table(Table::Summary) {
            match o.kind {
                Kind::Mean => {}
                Kind::Count => {
                    out.insert(o.name.to_string(), self.count(o.name).unwrap_or_else(|| panic!("no count named {}", o.name)) as f64);
                }
                // measured_seconds comes with the estimate.
                Kind::Value if o.name == "simulated_seconds" => {
                    out.insert(o.name.to_string(), self.now);
                }
                // NaN while the open top's default is still being measured (the warm-up).
                Kind::Value if o.name == "profile_height" => {
                    out.insert(o.name.to_string(), self.profile_top.unwrap_or(f64::NAN));
                }
                Kind::Value => debug_assert!(out.contains_key(o.name), "{}", o.name),
            }
        }
        out
    }

    /// The velocity histograms (long form), when the config asks for them.
    pub fn velocity_table(&self) -> Option<VelocityTable> {
        self.velocities.as_ref().map(|h| h.table())
    }

    /// The time-averaged coarse-grained fields with their errors over the completed blocks,
    /// when the config asks for them.
    pub fn field_table(&self) -> Option<FieldTable> {
        self.coarse_fields.as_ref().map(|f| f.table(self.measure.covered(self.now).0))
    }

    /// The coarse-grained fields by piston phase (no rows without phase bins), when the config
    /// asks for them.
    pub fn field_phase_table(&self) -> Option<FieldTable> {
        self.coarse_fields.as_ref().map(|f| f.phase_table())
    }

    /// The event counts of [`schema::OBSERVABLES`](crate::schema::OBSERVABLES), table
    /// `Counters`, in table order.
    pub fn counter_values(&self) -> Vec<(&'static str, u64)> {
        schema::in_table(Table::Counters)
            .map(|o| (o.name, self.count(o.name).unwrap_or_else(|| panic!("no count named {}", o.name))))
            .collect()
    }

    /// The count called `name`, if there is one.
    pub(super) fn count(&self, name: &str) -> Option<u64> {
        let c = &self.counters;
        Some(match name {
            "particles" => self.n as u64,
            "events" => c.events,
            "collisions" => c.collisions(),
            "pair_collisions" => c.pair_collisions,
            "piston_collisions" => c.piston_collisions,
            "lid_collisions" => c.lid_collisions,
            "side_wall_collisions" => c.side_collisions,
            "wall_collisions" if self.cfg.boundary == BoundaryZ::Walls => c.piston_collisions + c.lid_collisions,
            "wall_collisions" => 0,
            "tc_elastic_collisions" => c.tc_elastic_collisions,
            "cell_crossings" => c.cell_crossings,
            "stale_events" => c.stale_events,
            "piston_searches" => c.piston_searches,
            "samples" => c.samples,
            _ => return None,
        })
    }

    /// The mean called `name` over a window of block sums, if this box has it.
    pub(super) fn mean(&self, name: &str, w: Window) -> Option<f64> {
        let (n, area) = (self.n as f64, self.cross_section);
        let (s, tau) = (w.sums, w.seconds);
        let temperature = s.kinetic / s.samples / n;
        // A box periodic in z has neither a bottom wall (the piston, or the floor) nor a top
        // one (the lid): their values are undefined, NaN (null in summary.json), not 0.
        let walls = self.cfg.boundary != BoundaryZ::Periodic;
        Some(match name {
            // The velocity observer's own, from its own block sums (see `summary`).
            _ if velocities::SUMMARY_NAMES.contains(&name) => return None,
            "lid_collision_rate" | "lid_impulse" | "lid_pressure" | "piston_collision_rate" | "piston_impulse" | "piston_pressure"
                if !walls =>
            {
                f64::NAN
            }
            "lid_collision_rate" => s.lid_collisions / tau,
            "lid_impulse" => s.lid_momentum / s.lid_collisions,
            "lid_pressure" => s.lid_momentum / (tau * area),
            "piston_collision_rate" => s.piston_collisions / tau,
            "piston_impulse" => s.piston_momentum / s.piston_collisions,
            "piston_pressure" => s.piston_momentum / (tau * area),
            "temperature" => temperature,
            "rotational_temperature" => s.rotational / s.samples / n,
            "power_injected" => s.piston_work / tau,
            "power_dissipated" => s.dissipated / tau,
            "pair_collision_rate" => s.pair_collisions / tau,
            // P V = N k T + (1/d) Σ σ ΔI / τ, with k T = (2/d) × the kinetic energy per particle.
            "virial_pressure" if V::DIM == 2 => (n * temperature + 0.5 * s.virial / tau) / (self.period_z? * area),
            "virial_pressure" => (2.0 / 3.0 * n * temperature + s.virial / (3.0 * tau)) / (self.period_z? * area),
            _ => panic!("no mean named {name}"),
        })
    }
}
