//! The sine-piston predictor `toi_disk_sine` (SPEC §6, "Sine drive") against brute force, its
//! edge cases, and its work bound; and the two-parabola predictor `toi_disk_piston` against the
//! same brute force at 1e-12 s (tests/predictors.rs checks it at 1e-9 of a 1 s horizon).
//!
//! Reference: a brute-force scan of the gap h(t) (height of the disk's lowest point above the
//! piston surface, the waveform written out from the SPEC, independently of the crate) on a
//! uniform grid of step s, chosen from the curvature bound M ≥ |h''| so that a dip hidden
//! between two samples is shallower than M s²/8 = SUB = ε/2 (ε = `SKIN` = 1e-12 m). Each sign
//! change from h > 0 to h ≤ 0 starts a dip; its crossing is bisected to the last bit, and its
//! depth D is measured from the samples, true depth in [D, D + SUB]. A dip is *deep* when
//! D > ε + 1e-15 m (the predictor may not step over it), *shallow* when D + SUB < ε − 1e-15 m
//! (a graze: the predictor may report it or step over it), ambiguous in between (not checked).
//! The predictor's contact must be the crossing of a dip before or at the first deep dip,
//! within 1e-12 s + 1e-15 m / |h'| (the root's condition: the two computations of the gap agree
//! to ~1e-16 m); a contact at no dip the grid sees must be a real root of a sub-step graze
//! (|h| ≤ 1e-15 m there); "no contact" must leave no deep dip in the window.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};
use std::cell::RefCell;
use vibrobox_core::piston::Piston;
use vibrobox_core::sine::{toi_disk_sine_counted, Flight, SineContact, SinePiston, SineWork, MAX_STEPS, SKIN};
use vibrobox_core::toi::{toi_disk_piston, PistonContact, PistonQuery};

const TAU: f64 = std::f64::consts::TAU;
/// Largest hidden dip of the brute-force grid [m].
const SUB: f64 = 0.5 * SKIN;
/// Rounding allowance on a gap value [m].
const ROUND: f64 = 1e-15;
/// The refinement's proven bound (module doc of `sine`).
const REFINE_BOUND: u32 = 102;

/// SPEC §6: z_p(t) = −(A/2)(1 + cos 2πft), written out.
fn spec_sine_height(a: f64, f: f64, t: f64) -> f64 {
    -0.5 * a * (1.0 + (TAU * f * t).cos())
}

fn spec_sine_velocity(a: f64, f: f64, t: f64) -> f64 {
    0.5 * a * TAU * f * (TAU * f * t).sin()
}

/// SPEC §1's two-parabola waveform, written out as in tests/predictors.rs.
fn spec_parabola_height(amplitude: f64, frequency: f64, t: f64) -> f64 {
    let t0 = 0.25 / frequency;
    let period = 4.0 * t0;
    let s = t + t0 - period * ((t + t0) / period).floor() - t0;
    if s <= t0 {
        0.5 * amplitude * (s / t0).powi(2) - amplitude
    } else {
        -0.5 * amplitude * ((s - 2.0 * t0) / t0).powi(2)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Depth {
    Deep,
    Shallow,
    Ambiguous,
}

/// What the brute force found: the dips of the gap in time order, up to and including the
/// first deep one, and for a start at contact that is not approaching (gap ≤ ε, opening) the
/// first time the gap sinks to `sink_level` = max(min(gap, 0), −ε/2) − ε/2 (the predictor's
/// resting-mode contact, module doc of `sine`).
struct Brute {
    dips: Vec<(f64, Depth)>,
    sink: Option<f64>,
}

fn bisect(gap: &impl Fn(f64) -> f64, level: f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if gap(mid) > level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// Scans `gap` on [t0, t0 + window] (module doc); a dip still open at the window's end is
/// followed up to one more window. A start within ε of contact is scanned 4096 times finer
/// over the first step, so that a bounce shorter than the step is seen.
fn brute_dips(gap: impl Fn(f64) -> f64, t0: f64, window: f64, m: f64, sink_level: Option<f64>) -> Brute {
    let step = (8.0 * SUB / m).sqrt();
    let n = (window / step).ceil() as u64;
    let h = window / n as f64;
    let classify = |d: f64| {
        if d > SKIN + ROUND {
            Depth::Deep
        } else if d + SUB < SKIN - ROUND {
            Depth::Shallow
        } else {
            Depth::Ambiguous
        }
    };
    let fine: u64 = if gap(t0) <= SKIN { 4096 } else { 1 };
    let mut out = Brute { dips: Vec::new(), sink: None };
    let mut prev_t = t0;
    let g0 = gap(t0);
    // A start at contact (g0 ≤ 0) is inside a dip that starts at t0.
    let mut dip: Option<(f64, f64)> = if g0 <= 0.0 { Some((t0, -g0)) } else { None };
    let mut k = 1u64;
    loop {
        let t = if k <= fine { t0 + h * (k as f64 / fine as f64) } else { t0 + (k - fine + 1) as f64 * h };
        let regular = k.saturating_sub(fine) + 1;
        if regular > n && dip.is_none() && (out.sink.is_some() || sink_level.is_none()) || regular > 2 * n {
            break;
        }
        let g = gap(t);
        if let (Some(level), None) = (sink_level, out.sink) {
            if g <= level {
                out.sink = Some(bisect(&gap, level, prev_t, t));
            }
        }
        match dip {
            Some((c, d)) => {
                let d = d.max(-g);
                if classify(d) == Depth::Deep {
                    out.dips.push((c, Depth::Deep));
                    dip = None;
                    if out.sink.is_some() || sink_level.is_none() {
                        return out;
                    }
                } else if g > 0.0 {
                    out.dips.push((c, classify(d)));
                    dip = None;
                } else {
                    dip = Some((c, d));
                }
            }
            None => {
                if g <= 0.0 && !matches!(out.dips.last(), Some((_, Depth::Deep))) {
                    let c = bisect(&gap, 0.0, prev_t, t);
                    dip = Some((c, -g));
                    if classify(-g) == Depth::Deep {
                        out.dips.push((c, Depth::Deep));
                        dip = None;
                        if out.sink.is_some() || sink_level.is_none() {
                            return out;
                        }
                    }
                }
            }
        }
        prev_t = t;
        k += 1;
    }
    if let Some((c, d)) = dip {
        out.dips.push((c, if classify(d) == Depth::Shallow { Depth::Ambiguous } else { classify(d) }));
    }
    out
}

/// What a predictor run over a window found.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Found {
    Hit(f64),
    /// No contact before this time (≥ the window's end), or never.
    NoneBefore(f64),
}

/// Checks a predictor's result against the brute force (module doc). Returns Ok(false) for a
/// case the grid cannot decide. A dip starting at the scan's start (a start at contact) is not
/// a contact to report; a start at contact that is not approaching may report its sink time.
fn check(
    found: Found,
    brute: &Brute,
    t0: f64,
    scan_end: f64,
    gap: impl Fn(f64) -> f64,
    slope: impl Fn(f64) -> f64,
) -> Result<bool, String> {
    let tol_at = |c: f64| 1e-12 + ROUND / slope(c).abs().max(1e-300);
    match found {
        Found::Hit(p) => {
            if let Some(sink) = brute.sink {
                if (p - sink).abs() <= tol_at(sink) {
                    return Ok(true);
                }
            }
            for &(c, depth) in &brute.dips {
                if c == t0 {
                    continue;
                }
                let tol = tol_at(c);
                if (p - c).abs() <= tol {
                    return Ok(true);
                }
                if p < c {
                    // Before every dip the grid sees: a sub-step graze, which must be a real root.
                    return if gap(p).abs() <= ROUND { Ok(true) } else { Err(format!("contact at {p:e} where the gap is {:e}", gap(p))) };
                }
                match depth {
                    Depth::Deep => return Err(format!("contact at {p:e}, after the brute force's deep dip at {c:e} (tolerance {tol:e})")),
                    Depth::Ambiguous => return Ok(false),
                    Depth::Shallow => {}
                }
            }
            // Past every (shallow) dip the grid sees: fine beyond the window, else a graze root.
            if p <= scan_end && gap(p).abs() > ROUND {
                return Err(format!("contact at {p:e} where the brute force sees no dip (gap {:e}, sink {:?})", gap(p), brute.sink));
            }
            Ok(true)
        }
        Found::NoneBefore(_) => {
            if let Some(sink) = brute.sink {
                return Err(format!("no contact predicted, the gap sinks at {sink:e}"));
            }
            for &(c, depth) in &brute.dips {
                match depth {
                    Depth::Deep if c != t0 => return Err(format!("no contact predicted, brute force has a deep dip at {c:e}")),
                    Depth::Ambiguous => return Ok(false),
                    _ => {}
                }
            }
            Ok(true)
        }
    }
}

/// A sine case: piston, gravity, radius, flight, search start.
#[derive(Clone, Copy, Debug)]
struct SineCase {
    piston: SinePiston,
    g: f64,
    radius: f64,
    flight: Flight,
    t_from: f64,
}

impl SineCase {
    fn gap(&self) -> impl Fn(f64) -> f64 + Copy {
        let c = *self;
        move |t: f64| {
            let s = t - c.flight.t;
            c.flight.z + c.flight.vz * s - 0.5 * c.g * s * s - c.radius - spec_sine_height(c.piston.amplitude, c.piston.frequency, t)
        }
    }

    fn slope(&self) -> impl Fn(f64) -> f64 + Copy {
        let c = *self;
        move |t: f64| c.flight.vz - c.g * (t - c.flight.t) - spec_sine_velocity(c.piston.amplitude, c.piston.frequency, t)
    }

    fn curvature_bound(&self) -> f64 {
        let w = TAU * self.piston.frequency;
        self.g.abs() + 0.5 * self.piston.amplitude * w * w
    }

    /// Runs the predictor the way an engine would, resuming at each `SearchFrom`, until a
    /// contact or a search past `until`; every call's work is pushed to `works`.
    fn predict(&self, until: f64, works: &mut Vec<SineWork>) -> Found {
        let mut from = self.t_from;
        loop {
            let (r, w) = toi_disk_sine_counted(
                &self.piston,
                &PistonQuery { flight: self.flight, gravity: self.g, radius: self.radius, not_before: from, until: f64::INFINITY },
            );
            works.push(w);
            match r {
                SineContact::Hit(t) => return Found::Hit(t),
                SineContact::Never => return Found::NoneBefore(f64::INFINITY),
                SineContact::PastUntil(_) => panic!("no pair event here (until = +∞)"),
                SineContact::SearchFrom(t) => {
                    assert!(t > from, "the search does not advance: {t} after {from}");
                    if t >= until {
                        return Found::NoneBefore(t);
                    }
                    from = t;
                }
            }
        }
    }

    /// Predictor against brute force over `window` after the search start: (decided, found).
    fn agree(&self, window: f64, works: &mut Vec<SineWork>) -> Result<(bool, Found), String> {
        let found = self.predict(self.t_from + window, works);
        let brute = brute_dips(self.gap(), self.t_from, window, self.curvature_bound(), self.sink_level());
        if let Found::Hit(p) = found {
            if p < self.t_from {
                return Err(format!("contact at {p:e} before the search start {:e}", self.t_from));
            }
        }
        Ok((check(found, &brute, self.t_from, self.t_from + window, self.gap(), self.slope())?, found))
    }

    /// The resting-mode level for a start at contact (within ε) that is not approaching.
    fn sink_level(&self) -> Option<f64> {
        let (g0, s0) = (self.gap()(self.t_from), self.slope()(self.t_from));
        (g0 <= SKIN && s0 >= 0.0).then(|| g0.clamp(-0.5 * SKIN, 0.0) - 0.5 * SKIN)
    }
}

fn assert_work(w: &SineWork) {
    assert!(w.steps <= MAX_STEPS, "{} steps", w.steps);
    assert!(w.refinements <= REFINE_BOUND, "{} refinement evaluations", w.refinements);
}

/// A disk on the piston at `t` moving with it (the state after a perfectly inelastic impact).
fn on_piston(p: &SinePiston, t: f64, radius: f64, rel: f64) -> Flight {
    Flight { t, z: p.height(t) + radius, vz: p.velocity(t) + rel }
}

// ----- random states against brute force ------------------------------------------------------

/// 3000 random states: A in [1 mm, 50 mm] (log-uniform), f in [5, 60] Hz, g = 9.8, 0 or
/// uniform in [0, 30] m/s² (Γ from ~0.05 to ~10⁴), radius in [0.1, 5] mm, search start anywhere
/// in the first three periods (both halves of the stroke), the flight's reference time up to
/// 20 ms before it, the gap at the start log-uniform in [1e-10 m, 2A], the velocity relative
/// to the piston ±10^u m/s with u in [−7, 0.5]. Window: 1.25 periods (the predictor's own window
/// is `SEARCH_PERIODS`, so resumption is exercised). Reference and tolerance: module doc.
/// Reports the mean and maximum work per call.
#[test]
fn sine_matches_brute_force() {
    let strategy = (
        (-3.0..-1.3f64, 5.0..60.0f64, 0u8..4, 0.0..30.0f64),
        (1e-4..5e-3f64, 0.0..3.0f64, 0.0..0.02f64),
        (-10.0..0.0f64, -7.0..0.5f64, any::<bool>()),
    );
    let config = Config { cases: 3000, failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new_with_rng(config.clone(), TestRng::deterministic_rng(config.rng_algorithm));
    let works = RefCell::new(Vec::new());
    let undecided = RefCell::new(0usize);
    let hits = RefCell::new(0usize);
    runner
        .run(&strategy, |((la, f, gk, gr), (radius, phase, back), (lgap, lrel, up))| {
            let a = 10f64.powf(la);
            let g = match gk {
                0 | 1 => 9.8,
                2 => 0.0,
                _ => gr,
            };
            let piston = SinePiston::new(a, f);
            let t_from = phase / f;
            let above = 2.0 * a * 10f64.powf(lgap);
            let rel = if up { 1.0 } else { -1.0 } * 10f64.powf(lrel);
            let (zf, vf) = (spec_sine_height(a, f, t_from) + radius + above, spec_sine_velocity(a, f, t_from) + rel);
            let t_ref = t_from - back;
            let vz = vf + g * back;
            let z = zf - vz * back + 0.5 * g * back * back;
            let case = SineCase { piston, g, radius, flight: Flight { t: t_ref, z, vz }, t_from };
            prop_assume!(case.gap()(t_from) > 1e-15);
            let mut w = Vec::new();
            let window = 1.25 / f;
            let (ok, found) = case.agree(window, &mut w).map_err(|e| TestCaseError::fail(format!("{e}; {case:?}")))?;
            if !ok {
                *undecided.borrow_mut() += 1;
            }
            if matches!(found, Found::Hit(p) if p <= t_from + window) {
                *hits.borrow_mut() += 1;
            }
            for x in &w {
                assert_work(x);
            }
            works.borrow_mut().extend(w);
            Ok(())
        })
        .unwrap();
    let works = works.into_inner();
    let n = works.len() as f64;
    let mean_steps = works.iter().map(|w| w.steps as f64).sum::<f64>() / n;
    let mean_ref = works.iter().map(|w| w.refinements as f64).sum::<f64>() / n;
    let max_steps = works.iter().map(|w| w.steps).max().unwrap();
    let max_ref = works.iter().map(|w| w.refinements).max().unwrap();
    let max_total = works.iter().map(|w| w.steps + w.refinements).max().unwrap();
    println!(
        "sine predictor over {} calls ({} contacts in the window, {} undecided cases): steps mean {mean_steps:.2} max {max_steps}, \
         refinement evaluations mean {mean_ref:.2} max {max_ref}, total max {max_total}",
        works.len(),
        hits.into_inner(),
        undecided.into_inner()
    );
}

/// The engine's chain of searches for one flight from `t_from` (the flight's start): each call
/// told a pair event (`untils`, increasing, then none) and, when it stops past one
/// (`PastUntil`), started again from the flight's start with the next; after the budget
/// (`SearchFrom`) it goes on from there. Returns the contact, or `None` past `horizon`.
fn chain(case: &SineCase, untils: &[f64], horizon: f64) -> (Option<f64>, usize) {
    let (mut from, mut k, mut restarts) = (case.flight.t, 0, 0);
    loop {
        let until = untils.get(k).copied().unwrap_or(f64::INFINITY);
        let q = PistonQuery { flight: case.flight, gravity: case.g, radius: case.radius, not_before: from, until };
        match toi_disk_sine_counted(&case.piston, &q).0 {
            SineContact::Hit(t) => return (Some(t), restarts),
            SineContact::Never => return (None, restarts),
            SineContact::PastUntil(t) => {
                assert!(t > until && from == case.flight.t, "stopped at {t}, pair event at {until}, search from {from}");
                // The pair event was stale; the next one bounds the search started again.
                while untils.get(k).is_some_and(|&u| u < t) {
                    k += 1;
                }
                restarts += 1;
                from = case.flight.t;
            }
            SineContact::SearchFrom(t) => {
                if t > horizon {
                    return (None, restarts);
                }
                from = t;
            }
        }
    }
}

/// 2000 random flights from the piston's surface up to 2A above it, f in [5, 60] Hz, g = 9.8:
/// the chain of searches that stop past each of up to five stale pair events and start again
/// from the flight's start gives the bits of the search told no pair event, so the sine's
/// deferred search changes no collision.
#[test]
fn a_sine_search_deferred_past_stale_pair_events_gives_the_same_bits() {
    let strategy = ((-3.0..-1.3f64, 5.0..60.0f64), (0.0..3.0f64, 0.0..2.0f64, -2.0..2.0f64), proptest::collection::vec(0.0..1.0f64, 0..6));
    let config = Config { cases: 2000, failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new_with_rng(config.clone(), TestRng::deterministic_rng(config.rng_algorithm));
    let restarts = RefCell::new(0usize);
    runner
        .run(&strategy, |((la, f), (phase, up, vz), gaps)| {
            let (a, radius) = (10f64.powf(la), 0.001);
            let piston = SinePiston::new(a, f);
            let t = phase / f;
            let flight = Flight { t, z: piston.height(t) + radius + up * a, vz };
            let case = SineCase { piston, g: 9.8, radius, flight, t_from: t };
            // Pair events spread over about two periods after the flight's start.
            let untils: Vec<f64> = gaps
                .iter()
                .scan(t, |u, dt| {
                    *u += dt * 0.4 / f;
                    Some(*u)
                })
                .collect();
            let horizon = t + 5.0 / f;
            let (unbounded, _) = chain(&case, &[], horizon);
            let (deferred, n) = chain(&case, &untils, horizon);
            *restarts.borrow_mut() += n;
            prop_assert_eq!(deferred.map(f64::to_bits), unbounded.map(f64::to_bits), "{:?}, pair events {:?}", case, untils);
            Ok(())
        })
        .unwrap();
    // The deferral is exercised, not only allowed.
    let restarts = restarts.into_inner();
    println!("{restarts} searches stopped at a pair event and started again");
    assert!(restarts > 500, "too few searches stopped at a pair event");
}

// ----- edge cases -----------------------------------------------------------------------------

/// A piston of drive acceleration Γ g at f = 20 Hz (A = 2Γg/(2πf)²), g = 9.8.
fn piston_at_gamma(gamma: f64) -> SinePiston {
    let w = TAU * 20.0;
    SinePiston::new(2.0 * gamma * 9.8 / (w * w), 20.0)
}

/// Carries a disk along on the piston: at each predicted contact it is put back on the piston
/// with the piston's velocity. Returns the sequence of (time, work) until `t_end` or the first
/// step longer than `flight` (a lift-off), asserting that each call advances.
fn carry(p: &SinePiston, g: f64, t_start: f64, t_end: f64, flight: f64) -> (Vec<f64>, Vec<SineWork>) {
    let radius = 1e-3;
    let (mut t, mut times, mut works) = (t_start, vec![t_start], Vec::new());
    while t < t_end {
        let (r, w) = toi_disk_sine_counted(
            p,
            &PistonQuery { flight: on_piston(p, t, radius, 0.0), gravity: g, radius, not_before: t, until: f64::INFINITY },
        );
        assert_work(&w);
        works.push(w);
        let next = match r {
            SineContact::Hit(x) | SineContact::SearchFrom(x) => x,
            SineContact::Never => panic!("a disk on the piston under gravity never touches it again"),
            SineContact::PastUntil(_) => panic!("no pair event here (until = +∞)"),
        };
        assert!(next > t, "stall: {next} after {t}");
        times.push(next);
        if next - t > flight {
            break;
        }
        t = next;
    }
    (times, works)
}

/// Γ = 0.99: the piston never decelerates faster than g, so a disk resting on it stays on for
/// a whole period: every prediction advances (by at least √(ε/M), the time to sink by ε/2 at the
/// largest curvature; at most a few times √(ε/(g − K)) ≈ 3 µs, where it is smallest), and none
/// is a flight (no step above 1e-4 s).
#[test]
fn resting_below_gamma_one_stays_on_without_stall() {
    let p = piston_at_gamma(0.99);
    let (times, works) = carry(&p, 9.8, 0.0, p.period(), 1e-4);
    let steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let longest = steps.iter().cloned().fold(0.0, f64::max);
    assert!(*times.last().unwrap() >= p.period(), "lifted off at {}", times.last().unwrap());
    let m = 9.8 + p.max_accel();
    let shortest = steps.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(shortest >= (SKIN / m).sqrt() * 0.99, "shortest advance {shortest:e}");
    assert!(longest < 1e-4, "longest advance {longest:e}");
    let mean = works.iter().map(|w| (w.steps + w.refinements) as f64).sum::<f64>() / works.len() as f64;
    println!("Γ = 0.99: {} predictions per period, advance {shortest:e}..{longest:e} s, mean work {mean:.1}", works.len());
}

/// Γ = 1.01: a disk resting on the piston from phase ¼ lifts off where the piston's downward
/// acceleration first exceeds g: −(A/2)(2πf)² cos 2πft = g, i.e. cos 2πft = −1/Γ (the minus
/// sign: z_p'' = (A/2)(2πf)² cos 2πft is +K at the bottom). Tolerance 10 (2ε/J)^(1/3) with
/// J = K 2πf sin(2πf t_L) the gap's third derivative there: the resting predictions advance by
/// √(2ε/|h''|) and |h''| ≈ J |t − t_L| vanishes at lift-off. The next contact (the landing)
/// agrees with the brute force (module doc).
#[test]
fn resting_above_gamma_one_lifts_off_at_the_right_phase() {
    let gamma = 1.01;
    let p = piston_at_gamma(gamma);
    let f = p.frequency;
    let (times, _) = carry(&p, 9.8, 0.25 / f, 1.0 / f, 1e-4);
    let n = times.len();
    let (lift, land) = (times[n - 2], times[n - 1]);
    assert!(land - lift > 1e-4, "never lifted off before {land}");
    let theta = (-1.0 / gamma).acos();
    let t_l = theta / (TAU * f);
    let j = p.max_accel() * TAU * f * theta.sin();
    let tol = 10.0 * (2.0 * SKIN / j).cbrt();
    assert!((lift - t_l).abs() < tol, "lift-off at phase {}, expected {} (tolerance {} in phase)", lift * f, t_l * f, tol * f);
    let radius = 1e-3;
    let case = SineCase { piston: p, g: 9.8, radius, flight: on_piston(&p, lift, radius, 0.0), t_from: lift };
    let brute = brute_dips(case.gap(), lift, land - lift + 0.1 / f, case.curvature_bound(), case.sink_level());
    let ok = check(Found::Hit(land), &brute, lift, land + 0.1 / f, case.gap(), case.slope()).unwrap();
    assert!(ok, "landing undecided by the brute force");
    println!("Γ = 1.01: lift-off at phase {:.5} (theory {:.5}), landing at phase {:.5}", lift * f, t_l * f, land * f);
}

/// At contact and separating at u relative to the piston (just bounced), at 40 phases and Γ
/// from 0.5 to 20: not a contact now; the next contact is strictly later and agrees with the
/// brute force (whose scan starts inside the dip at t_from, module doc).
#[test]
fn at_contact_and_separating_is_not_a_contact() {
    let radius = 1e-3;
    for gamma in [0.5, 2.0, 20.0] {
        let p = piston_at_gamma(gamma);
        for k in 0..40 {
            let t = (k as f64 + 0.37) / 40.0 * p.period();
            for u in [1e-6, 1e-3, 0.3, 2.0] {
                let case = SineCase { piston: p, g: 9.8, radius, flight: on_piston(&p, t, radius, u), t_from: t };
                let mut works = Vec::new();
                let found = case.predict(t + 2.0 * p.period(), &mut works);
                if let Found::Hit(x) = found {
                    assert!(x > t, "Γ = {gamma}, t = {t}, u = {u}: contact at once");
                }
                let (ok, _) = case.agree(2.0 * p.period(), &mut works).unwrap_or_else(|e| panic!("Γ = {gamma}, t = {t}, u = {u}: {e}"));
                assert!(ok || u < 1e-5, "Γ = {gamma}, t = {t}, u = {u}: undecided");
                works.iter().for_each(assert_work);
            }
        }
    }
}

/// Overlapping by rounding (1e-15 m, 1e-18 m) and approaching at u: a contact at once, the
/// search start itself, exactly. Exactly at contact (the gap's rounding decides its sign) and
/// approaching: at once if the gap is ≤ 0, else within 1e-15 m / u, or (a slow approach that
/// the piston turns back within the skin) as the brute force finds.
#[test]
fn tiny_approaching_overlap_collides_at_once() {
    let radius = 1e-3;
    let p = piston_at_gamma(3.0);
    for k in 0..40 {
        let t = (k as f64 + 0.11) / 40.0 * p.period();
        for u in [1e-6, 1e-3, 1.0] {
            for overlap in [1e-15, 1e-18, 0.0] {
                let mut fl = on_piston(&p, t, radius, -u);
                fl.z -= overlap;
                let h0 = fl.z - radius - p.height(t);
                let (r, w) =
                    toi_disk_sine_counted(&p, &PistonQuery { flight: fl, gravity: 9.8, radius, not_before: t, until: f64::INFINITY });
                assert_work(&w);
                match r {
                    SineContact::Hit(x) if h0 <= 0.0 => assert_eq!(x, t, "overlap {overlap}, u = {u}"),
                    SineContact::Hit(x) if x - t <= 1e-15 / u + 1e-15 => {}
                    other => {
                        assert!(overlap == 0.0 && h0 > 0.0, "overlap {overlap}, u = {u}: {other:?}");
                        let case = SineCase { piston: p, g: 9.8, radius, flight: fl, t_from: t };
                        let (ok, _) = case.agree(p.period(), &mut Vec::new()).unwrap_or_else(|e| panic!("u = {u}, t = {t}: {e}"));
                        assert!(ok, "u = {u}, t = {t}: undecided");
                    }
                }
            }
        }
    }
}

/// Gravity 0. Exact references: rising faster than V = πAf from inside or above the stroke, or
/// rising at any speed from above it, is `Never`; a disk hanging at rest at depth d below the
/// top of the stroke is reached when −(A/2)(1 + cos 2πft) = −d on the rising half
/// (tolerance 1e-12 s: one arccos); a disk inside the stroke rising slower than V is caught
/// or leaves the stroke first, as the brute force finds.
#[test]
fn zero_gravity() {
    let p = SinePiston::new(0.025, 20.0);
    let (radius, v) = (1e-3, p.max_speed());
    let never = [(radius - 0.01, 1.01 * v), (radius + 0.01, 1.01 * v), (radius + 0.001, 1e-6), (radius + 0.001, 0.0)];
    for (z, vz) in never {
        for t in [0.0, 0.013, 0.031] {
            let (r, w) = toi_disk_sine_counted(
                &p,
                &PistonQuery { flight: Flight { t, z, vz }, gravity: 0.0, radius, not_before: t, until: f64::INFINITY },
            );
            assert_eq!(r, SineContact::Never, "z = {z}, vz = {vz}, t = {t}");
            assert_work(&w);
        }
    }
    for d in [1e-4, 0.005, 0.0124, 0.02] {
        let fl = Flight { t: 0.0, z: radius - d, vz: 0.0 };
        let mut from = 0.0;
        let hit = loop {
            match toi_disk_sine_counted(&p, &PistonQuery { flight: fl, gravity: 0.0, radius, not_before: from, until: f64::INFINITY }).0 {
                SineContact::Hit(x) => break x,
                SineContact::SearchFrom(x) => from = x,
                SineContact::Never => panic!("never"),
                SineContact::PastUntil(_) => panic!("no pair event here (until = +∞)"),
            }
        };
        // The piston rises from −A at t = 0 to 0 at T/2: first at −d on that half.
        let want = (2.0 * d / p.amplitude - 1.0).acos() / (TAU * p.frequency);
        assert!((hit - want).abs() < 1e-12, "d = {d}: {hit} vs {want}");
    }
    // Caught (rel = 0.2, 0.4: still inside the stroke when the piston reaches the top), or out
    // of the stroke first and never caught (rel = 0.9: out after 0.014 s, the top is at 0.025 s).
    for (rel, t, caught) in [(0.2, 0.0, true), (0.4, 0.002, true), (0.9, 0.004, false)] {
        let case = SineCase { piston: p, g: 0.0, radius, flight: Flight { t, z: radius - 0.02, vz: rel * v }, t_from: t };
        let (ok, found) = case.agree(3.0 * p.period(), &mut Vec::new()).unwrap();
        assert!(ok && matches!(found, Found::Hit(_)) == caught, "rel = {rel}: {found:?}");
    }
}

/// Very slow relative motion: 1 nm above the piston, moving with it ± 1e-9 or 1e-6 m/s, at 50
/// phases and Γ from 0.5 to 20: the brute force agrees (module doc).
#[test]
fn very_slow_relative_motion() {
    let radius = 1e-3;
    let mut undecided = 0;
    for gamma in [0.5, 1.01, 4.0, 20.0] {
        let p = piston_at_gamma(gamma);
        for k in 0..50 {
            let t = (k as f64 + 0.5) / 50.0 * p.period();
            for rel in [-1e-6, -1e-9, 1e-9, 1e-6] {
                let mut fl = on_piston(&p, t, radius, rel);
                fl.z += 1e-9;
                let case = SineCase { piston: p, g: 9.8, radius, flight: fl, t_from: t };
                let mut works = Vec::new();
                let (ok, _) = case.agree(1.5 * p.period(), &mut works).unwrap_or_else(|e| panic!("Γ = {gamma}, t = {t}, rel = {rel}: {e}"));
                undecided += !ok as usize;
                works.iter().for_each(assert_work);
            }
        }
    }
    assert!(undecided <= 8, "{undecided} undecided cases");
}

// ----- the two-parabola predictor at 1e-12 s ---------------------------------------------------

/// The two-parabola predictor (exact quadratic roots, segment by segment) against the same
/// brute force on the SPEC §1 waveform, |h''| ≤ g + 16 A f², at 1e-12 s: 1000 random states
/// (f in [10, 50] Hz, A = 25 mm, any phase of the first three periods, gap at the start
/// log-uniform in [1e-10 m, 2A], velocity relative to the piston ±10^u m/s, u in [−7, 0.5],
/// g = 9.8 or 0), window 1.25 periods, searched with a budget of 1 to 8 segments and resumed.
#[test]
fn two_parabola_matches_brute_force_at_1e12() {
    let strategy = (10.0..50.0f64, 0.0..3.0f64, -10.0..0.0f64, -7.0..0.5f64, any::<bool>(), any::<bool>(), 1u32..9);
    let config = Config { cases: 1000, failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new_with_rng(config.clone(), TestRng::deterministic_rng(config.rng_algorithm));
    runner
        .run(&strategy, |(f, phase, lgap, lrel, up, zero_g, budget)| {
            let (a, radius) = (0.025, 1e-3);
            let g = if zero_g { 0.0 } else { 9.8 };
            let p = Piston::new(a, f);
            let t = phase * p.period();
            let above = 2.0 * a * 10f64.powf(lgap);
            let z = spec_parabola_height(a, f, t) + radius + above;
            let vz = p.velocity(t) + if up { 1.0 } else { -1.0 } * 10f64.powf(lrel);
            let gap = move |s: f64| {
                let tau = s - t;
                z + vz * tau - 0.5 * g * tau * tau - radius - spec_parabola_height(a, f, s)
            };
            let slope = move |s: f64| {
                let h = 1e-9;
                (gap(s + h) - gap(s - h)) / (2.0 * h)
            };
            prop_assume!(gap(t) > 1e-15);
            let window = 1.25 * p.period();
            let mut not_before = t;
            let found = loop {
                match toi_disk_piston(
                    &p,
                    &PistonQuery { flight: Flight { t, z, vz }, gravity: g, radius, not_before, until: f64::INFINITY },
                    budget,
                ) {
                    PistonContact::At(x) => break Found::Hit(x),
                    PistonContact::Never => break Found::NoneBefore(f64::INFINITY),
                    PistonContact::PastPairEvent(_) => panic!("the parabolas' search resumes at a half-period"),
                    PistonContact::SearchAgainAt(x) => {
                        prop_assert!(x > not_before);
                        if x >= t + window {
                            break Found::NoneBefore(x);
                        }
                        not_before = x;
                    }
                }
            };
            let brute = brute_dips(gap, t, window, g + p.max_accel(), None);
            check(found, &brute, t, t + window, gap, slope).map_err(TestCaseError::fail)?;
            Ok(())
        })
        .unwrap();
}
