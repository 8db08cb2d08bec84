//! Families of SYNTHETIC measured FRFs and the exhaustive reference the tuner is judged
//! against (docs/method.md §6, tests/reference/README.md). Shared by the test
//! `search_family`, the example `search_family` (the full family) and the bench `design`
//! (included with `#[path]`).
//!
//! A member is a plant, a number of points `N`, a noise level `σ` and a draw index: the
//! exact plant response at `N` log-spaced frequencies over the problem's analysis band,
//! each sample multiplied by `1 + σ·(n₁ + j n₂)/√2` with `n₁, n₂` independent standard
//! normal deviates (complex noise of RMS `σ` relative to `|P|`, as
//! `examples/synthetic_frf.rs` makes `data/p621_frf_noisy.csv`). The deviates come from a
//! SplitMix64 stream seeded by `(plant, N, σ, draw)`: every member is reproducible.
//!
//! Plants:
//! - P-621: the plant, controller and requirements of `configs/p621_frf_noisy.toml`
//!   (5 Hz–8 kHz, κ̄ 1.6165, PM 60–71°), exact response that of `configs/p621.toml`;
//! - a voice-coil stage, [`VOICE_COIL_TOML`]: a 0.2 kg mass on a soft flexure (8 Hz,
//!   ζ 0.1, 10 N/A), its first flexible mode at 2.5 kHz (ζ 0.02) and a 5 kHz current-
//!   amplifier lag; PI² (30 Hz, 10 Hz), a lead 40 Hz–2 kHz, a notch on the mode;
//!   κ̄ 1.5 (a force constant that varies by 50 %), PM 40–50°, the paper's CgLp
//!   constraints; 2 Hz–8 kHz.
//!
//! The reference: the box of the tuner, `(γ, ln ff, ln(fr/(ν ff)))`, on a dense
//! full-factorial grid ([`REFERENCE_GRID`]; the CI test's [`REFERENCE_GRID_CI`]), every
//! point judged by the tuner's own search objective ([`Search::objective`]): the points
//! ranked by its upper bound [`Search::objective_upper_bound`] and checked in full in
//! that order until the bound falls [`REFERENCE_WINDOW`] below the best feasible value,
//! so every feasible grid point within that window of the grid's best is known exactly
//! (the bound is the value wherever the point is feasible); each of them is polished by
//! a compass search from the grid step down to 1e-4 of it, polling the coordinates and the
//! fixed-fr diagonal (the feasible ridges of a noisy FRF run diagonally), the polishes
//! sharing their paths (a polish that reaches a state another has reached stops: the same
//! ends at a fraction of the cost), and every distinct end polished on by the rotating
//! bases of `pattern_search::rotating_against` (a ridge in none of the compass's
//! directions). Beside the grid, the edge `γ = γm`, `fr = ν ff` (where most optima lie,
//! docs/search_family.md) is scanned at [`REFERENCE_EDGE_PER_SPACING`] points per spacing
//! of the measured data, sixteen times the tuner's density, and every feasible local
//! maximum along it within the window is polished the same way; so is every feasible
//! point beside a phase event of the whole edge (where the loop's phase at a measured
//! frequency reaches a bound of the band, [`edge_phase_events`]: computed here from the
//! public responses, independently of the tuner's `Search::phase_events`). What it
//! guarantees: every
//! feasible grid point and edge point within the window is evaluated exactly and climbed
//! to a local optimum of the compass search (its step 1e-4 of the grid's) that the
//! rotating polish cannot improve; a better basin is missed only when none of its grid
//! points is feasible within the window (a feasible island narrower than the grid step:
//! at [`REFERENCE_GRID`] 0.07 in γ, 3.9 % in ff, 2.9 % in fr/(ν ff)), it does not reach
//! the edge at a point of the edge scan, and no polish from another basin walks into it.
//! Measured (docs/method.md §6): such islands exist, 1.2e-3 wide in `ln ff` and 0.003 in
//! γ on the voice coil at 1 500 points, 2 %, draw 0, where the optimum is one of them.
#![allow(dead_code)]

use num_complex::Complex64;
use rayon::prelude::*;
use resetshape::closed_loop::block::{Block, Chain};
use resetshape::design::objective::{Search, SEARCH_POINTS};
use resetshape::design::proposition1::proposition1;
use resetshape::design::tuning::{tune, Tuned, TuningSettings};
use resetshape::lti::frequency::{hz, rad_s};
use resetshape::lti::frf::Frf;
use resetshape::numerics::pattern_search::{compass_along_while, rotating_against, RotatingPoll};
use resetshape::progress::NoProgress;
use resetshape_app::config::{CglpRequest, Config, Problem};
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The voice-coil stage (see the module comment). `P(s) = Kf ωf² ωa /
/// ((m s² + c s + k)(s² + 2ζf ωf s + ωf²)(s + ωa))`, coefficients highest power first.
pub const VOICE_COIL_TOML: &str = r#"
[plant]
kind = "tf"
name = "voice-coil stage"
num = [77515691700749.55]
den = [0.2, 6410.859632621476, 53360797.86715818, 1550865815193.96, 15720112892885.797, 3917051965251602.0]

[uncertainty]
kappa_max = 1.5

[requirements]
pm_min_deg = 40.0
pm_max_deg = 50.0

[analysis]
f_min_hz = 2.0
f_max_hz = 8000.0

[[linear]]
kind = "pi2"
fi_hz = 30.0
fi2_hz = 10.0

[[linear]]
kind = "lead"
f_zero_hz = 40.0
f_pole_hz = 2000.0

[[linear]]
kind = "notch"
f_hz = 2500.0
zeta_num = 0.02
zeta_den = 0.7

[cglp]
mode = "optimize"
method = "exact"
objective = "fc_nominal"
gamma_min = 0.3
nu = 0.076923076923
ff_max_hz = 7000.0
"#;

/// The family's sizes and noise levels (RMS relative complex noise).
pub const POINTS: [usize; 4] = [400, 800, 1500, 3000];
pub const NOISE: [f64; 3] = [0.005, 0.01, 0.02];

/// Points per dimension `(γ, ln ff, ln(fr/(ν ff)))` of the reference grid: steps of 0.07
/// in γ, 3.9 % in ff and 2.9 % in fr/(ν ff) on the family's boxes (ff over two decades,
/// fr/(ν ff) up to 1/ν = 13): the reference's resolution.
pub const REFERENCE_GRID: [usize; 3] = [11, 121, 91];
/// The coarser grid of the CI test (its time): steps of 0.1 in γ, 6 % in ff and 4.4 % in
/// fr/(ν ff).
pub const REFERENCE_GRID_CI: [usize; 3] = [8, 80, 60];
/// The polish window (relative to the best grid value): every feasible grid point within
/// it is climbed.
pub const REFERENCE_WINDOW: f64 = 0.03;
/// Points per spacing of the measured data of the reference's scan of the edge `γ = γm`,
/// `fr = ν ff` (in `ln ff`): sixteen times the tuner's `EDGE_SCAN_PER_SPACING` (2).
pub const REFERENCE_EDGE_PER_SPACING: f64 = 32.0;
/// At most this many feasible grid points are polished, the best first (a bound on the
/// time; [`ReferenceReport::unpolished`] says when it was reached).
pub const REFERENCE_MAX_POLISHED: usize = 400;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plant {
    P621,
    VoiceCoil,
}

impl Plant {
    pub const ALL: [Plant; 2] = [Plant::P621, Plant::VoiceCoil];

    pub fn name(self) -> &'static str {
        match self {
            Plant::P621 => "P-621",
            Plant::VoiceCoil => "voice coil",
        }
    }

    /// The problem with the exact plant.
    pub fn exact(self) -> Problem {
        // The repository's root: this package's folder, or its parent for the benches.
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
        let root_dir = if manifest.join("configs").is_dir() {
            manifest.to_path_buf()
        } else {
            manifest.join("..")
        };
        let root = root_dir.as_path();
        match self {
            Plant::P621 => Config::from_file(&root.join("configs/p621_frf_noisy.toml"))
                .unwrap()
                .problem(&root.join("configs"))
                .map(|mut p| {
                    p.plant = Config::p621().problem(root).unwrap().plant;
                    p
                })
                .unwrap(),
            Plant::VoiceCoil => Config::from_toml(VOICE_COIL_TOML, "voice coil")
                .unwrap()
                .problem(root)
                .unwrap(),
        }
    }
}

/// One member of a family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Member {
    pub plant: Plant,
    pub points: usize,
    pub noise: f64,
    pub draw: u64,
}

#[path = "splitmix.rs"]
pub(crate) mod splitmix;
use splitmix::Rng;

impl Member {
    /// The member `(plant, points, noise, draw)` (noise as a fraction, 0.01 for 1 %).
    pub fn of(plant: Plant, points: usize, noise: f64, draw: u64) -> Self {
        Self {
            plant,
            points,
            noise,
            draw,
        }
    }

    fn seed(&self) -> u64 {
        let plant = match self.plant {
            Plant::P621 => 1u64,
            Plant::VoiceCoil => 2,
        };
        let noise_ppm = (self.noise * 1e6).round() as u64;
        0x5eed_fa31_0000_0000
            ^ (plant << 56)
            ^ ((self.points as u64) << 36)
            ^ (noise_ppm << 16)
            ^ self.draw
    }

    /// The member's problem: the exact problem with its plant replaced by the noisy FRF
    /// over the analysis band.
    pub fn problem(&self) -> Problem {
        let mut p = self.plant.exact();
        let w = p.analysis.grid().omega();
        let (lo, hi) = (hz(w[0]), hz(w[w.len() - 1]));
        let mut rng = Rng(self.seed());
        let n = self.points;
        let f: Vec<f64> = (0..n)
            .map(|i| match i {
                0 => lo,
                _ if i == n - 1 => hi,
                _ => lo * (hi / lo).powf(i as f64 / (n - 1) as f64),
            })
            .collect();
        let s = self.noise / 2f64.sqrt();
        let values: Vec<Complex64> = f
            .iter()
            .map(|&f| {
                let (n1, n2) = rng.normal_pair();
                p.plant.response(rad_s(f)) * Complex64::new(1.0 + s * n1, s * n2)
            })
            .collect();
        let frf = Frf::new("synthetic family member", &f, &values).unwrap();
        p.plant = Chain::new(vec![Block::Measured(frf)]);
        p
    }
}

/// The family: `draws` draws of every size and noise level for `plants`.
pub fn family(plants: &[Plant], points: &[usize], noise: &[f64], draws: u64) -> Vec<Member> {
    let mut v = Vec::new();
    for &plant in plants {
        for &points in points {
            for &noise in noise {
                for draw in 0..draws {
                    v.push(Member {
                        plant,
                        points,
                        noise,
                        draw,
                    });
                }
            }
        }
    }
    v
}

/// What the tuner needs of a problem: its settings and the linear design's cross-overs.
pub fn setup(p: &Problem) -> (Chain, TuningSettings, (f64, f64)) {
    let Some(CglpRequest::Optimize(settings)) = p.cglp else {
        panic!("the family's problems tune the CgLp")
    };
    let shape = p.linear_shape();
    let lin = proposition1(&shape, &p.requirements, &p.analysis).unwrap();
    (
        shape,
        settings,
        (lin.sweep.fc_hz.nominal, lin.sweep.fc_hz.worst),
    )
}

/// `f` given the tuner's own search context on `p` (its objective judges the reference)
/// and the tuning settings.
pub fn with_search<R>(p: &Problem, f: impl FnOnce(&Search<'_>, &TuningSettings) -> R) -> R {
    let (shape, settings, fc) = setup(p);
    let search = Search::new(
        &shape,
        &p.requirements,
        &p.analysis,
        &settings,
        fc,
        SEARCH_POINTS,
    )
    .unwrap();
    f(&search, &settings)
}

/// The tuner on `p` with the linear shape, settings and cross-overs of [`setup`].
pub fn tune_with(p: &Problem, shape: &Chain, settings: &TuningSettings, fc: (f64, f64)) -> Tuned {
    tune(
        shape,
        &p.requirements,
        &p.analysis,
        settings,
        fc,
        &NoProgress,
    )
    .unwrap()
}

/// The tuner on `p` and its wall time.
pub fn tuned(p: &Problem) -> (Tuned, Duration) {
    let (shape, settings, fc) = setup(p);
    let t0 = Instant::now();
    let t = tune_with(p, &shape, &settings, fc);
    (t, t0.elapsed())
}

/// The exhaustive reference on `p`: the best search objective (Hz) and its `(γ, fr, ff)`.
pub fn reference(p: &Problem) -> (f64, (f64, f64, f64)) {
    reference_report(p, REFERENCE_GRID).best
}

/// What the reference did: its best point and how exhaustive it was.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceReport {
    /// The best search objective (Hz) and its `(γ, fr, ff)`.
    pub best: (f64, (f64, f64, f64)),
    /// The best value on the grid itself (Hz), before the polish.
    pub grid_best_hz: f64,
    /// Grid points checked in full (their bound reached the polish window).
    pub checked: usize,
    /// Feasible grid points polished (at most [`REFERENCE_MAX_POLISHED`]).
    pub polished: usize,
    /// Feasible grid points in the window left unpolished because of the cap (0: none).
    pub unpolished: usize,
    /// Points of the edge scan (`γ = γm`, `fr = ν ff`, [`REFERENCE_EDGE_PER_SPACING`]
    /// per spacing of the data) and its feasible local maxima in the window polished (at
    /// most [`REFERENCE_MAX_POLISHED`]).
    pub edge_points: usize,
    pub edge_polished: usize,
    /// Phase events on the whole edge ([`edge_phase_events`]) and the feasible points in
    /// the window beside them (polished with the edge's local maxima).
    pub events: usize,
    pub event_starts: usize,
}

/// The exhaustive reference on `p` (see the module comment): every point of the
/// [`REFERENCE_GRID`] ranked by the objective's upper bound
/// ([`Search::objective_upper_bound`]) and checked in full in that order until the bound
/// falls below [`REFERENCE_WINDOW`] of the best feasible value found, so that every
/// feasible grid point within the window is known; every one of them is climbed by a
/// compass search from the grid step down to 1e-4 of it (paths shared,
/// [`compass_shared`]), and every distinct end by the rotating-basis polish.
pub fn reference_report(p: &Problem, grid: [usize; 3]) -> ReferenceReport {
    reference_report_with(p, grid, PolishPaths::Shared)
}

/// Whether the reference's polishes share their visited states ([`compass_shared`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolishPaths {
    /// A polish stops at a state another one has reached (the reference's own way).
    Shared,
    /// Every polish runs to its end (the earlier reference: the check that sharing
    /// changes no value, `examples/search_family.rs`).
    Separate,
}

/// [`reference_report`] with the polishes' paths shared or not.
pub fn reference_report_with(p: &Problem, grid: [usize; 3], paths: PolishPaths) -> ReferenceReport {
    reference_stages(p, grid, paths, None)
}

/// The reference of an earlier run without the phase-event stage, `known` (its value and
/// point), brought up to date: only that stage is run (above the window below `known`,
/// which is at least the window below the grid's best) and its polished points replace
/// `known` where they beat it. The polishes of the full reference share their paths, so
/// its value is the maximum of the two stages' but for the starts between the two
/// windows (the window below `known` is above the one below the grid's best) and the caps
/// on polished points.
/// `offsets` are the stage's distances from each event ([`REFERENCE_EVENT_OFFSETS`], or
/// those an earlier stage did not evaluate).
pub fn reference_with_events(
    p: &Problem,
    grid: [usize; 3],
    known: (f64, (f64, f64, f64)),
    offsets: &[f64],
) -> ReferenceReport {
    reference_stages(p, grid, PolishPaths::Shared, Some((known, offsets)))
}

/// The earlier reference's known value and point, and the event offsets still to run.
type EventsAbove<'a> = ((f64, (f64, f64, f64)), &'a [f64]);

/// [`reference_report_with`], or with `events_above` only its phase-event stage
/// ([`reference_with_events`]).
fn reference_stages(
    p: &Problem,
    grid: [usize; 3],
    paths: PolishPaths,
    events_above: Option<EventsAbove<'_>>,
) -> ReferenceReport {
    with_search(p, |search, settings| {
        let nu = settings.nu();
        let lo = [settings.gamma_min(), settings.ff_min_hz().ln(), 1e-9];
        let hi = [1.0, settings.ff_max_hz().ln() - 1e-9, (1.0 / nu).ln()];
        let n = grid;
        let step: [f64; 3] = std::array::from_fn(|d| (hi[d] - lo[d]) / (n[d] - 1) as f64);
        let at = |ijk: [usize; 3]| -> [f64; 3] {
            std::array::from_fn(|d| lo[d] + step[d] * ijk[d] as f64)
        };
        let cells: Vec<[usize; 3]> = (0..n[0])
            .flat_map(|i| (0..n[1]).flat_map(move |j| (0..n[2]).map(move |k| [i, j, k])))
            .collect();
        let params = |x: &[f64; 3]| {
            let ff = x[1].exp();
            (x[0], nu * ff * x[2].exp(), ff)
        };
        // The polish also moves ff at a fixed fr (the diagonal of the last two
        // coordinates): the feasible set of a noisy FRF is made of thin ridges that run
        // diagonally there (docs/search_family.md).
        let fixed_fr = [[0.0, step[1], -step[1]]];
        let f = |x: &[f64; 3], beat: f64| {
            // The bound first: the check over κ only where the value could beat `beat`.
            let (g, fr, ff) = params(x);
            if search.objective_upper_bound(g, fr, ff)? <= beat {
                return None;
            }
            search.objective(g, fr, ff).filter(|&v| v > beat)
        };
        let w = p.analysis.grid().omega();
        let knots = p.linear_shape().measured_omega(w[0], w[w.len() - 1]);
        let spacing = knots
            .windows(2)
            .map(|k| (k[1] / k[0]).ln())
            .fold(f64::INFINITY, f64::min);
        if let Some((known, offsets)) = events_above {
            // Only the phase-event stage, within the window below a reference known from
            // an earlier run without it ([`reference_with_events`]).
            let floor = known.0 * (1.0 - REFERENCE_WINDOW);
            let (events, starts) = event_starts(p, settings, &f, (lo, hi), spacing, floor, offsets);
            let best = match starts.is_empty() {
                true => known,
                false => {
                    let (x, v) = polish(&f, &starts, (lo, hi), step, &fixed_fr, paths);
                    if v > known.0 {
                        (v, params(&x))
                    } else {
                        known
                    }
                }
            };
            return ReferenceReport {
                best,
                grid_best_hz: f64::NAN,
                checked: 0,
                polished: 0,
                unpolished: 0,
                edge_points: 0,
                edge_polished: 0,
                events,
                event_starts: starts.len(),
            };
        }
        let mut ranked: Vec<([usize; 3], f64)> = cells
            .par_iter()
            .filter_map(|&c| {
                let (g, fr, ff) = params(&at(c));
                search.objective_upper_bound(g, fr, ff).map(|b| (c, b))
            })
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        // Rank order, in parallel batches, until no later bound reaches the window.
        let mut feasible: HashMap<[usize; 3], f64> = HashMap::new();
        let mut best = f64::NEG_INFINITY;
        let mut checked = 0;
        for chunk in ranked.chunks(256) {
            if chunk[0].1 < best * (1.0 - REFERENCE_WINDOW) {
                break;
            }
            checked += chunk.len();
            let scored: Vec<Option<f64>> = chunk
                .par_iter()
                .map(|c| f(&at(c.0), f64::NEG_INFINITY))
                .collect();
            for (c, s) in chunk.iter().zip(scored) {
                if let Some(s) = s {
                    best = best.max(s);
                    feasible.insert(c.0, s);
                }
            }
        }
        assert!(best.is_finite(), "no feasible point on the reference grid");
        let floor = best * (1.0 - REFERENCE_WINDOW);
        // Every feasible grid point in the window, best first: on a noisy FRF a grid point
        // beaten by its neighbour may still lie on another ridge.
        let mut maxima: Vec<([usize; 3], f64)> = feasible
            .iter()
            .filter(|(_, &v)| v >= floor)
            .map(|(c, &v)| (*c, v))
            .collect();
        maxima.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let unpolished = maxima.len().saturating_sub(REFERENCE_MAX_POLISHED);
        maxima.truncate(REFERENCE_MAX_POLISHED);
        // The edge γ = γm, fr = ν ff at REFERENCE_EDGE_PER_SPACING points per spacing of
        // the data: every point whose bound reaches the window checked, every feasible
        // local maximum along the edge in the window polished like a grid point.
        let edge_n = ((hi[1] - lo[1]) / (spacing / REFERENCE_EDGE_PER_SPACING)).ceil() as usize + 1;
        let edge: Vec<[f64; 3]> = (0..edge_n)
            .map(|i| {
                [
                    lo[0],
                    lo[1] + (hi[1] - lo[1]) * i as f64 / (edge_n - 1) as f64,
                    lo[2],
                ]
            })
            .collect();
        let on_edge: Vec<Option<f64>> = edge
            .par_iter()
            .map(|x| f(x, floor).filter(|&v| v >= floor))
            .collect();
        let above = |i: Option<usize>, v: f64| i.and_then(|i| on_edge[i]).is_some_and(|u| u > v);
        let mut edge_maxima: Vec<([f64; 3], f64)> = (0..edge_n)
            .filter_map(|i| {
                let v = on_edge[i]?;
                (!above(i.checked_sub(1), v) && !above(Some(i + 1).filter(|&j| j < edge_n), v))
                    .then_some((edge[i], v))
            })
            .collect();
        edge_maxima.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.partial_cmp(&b.0).unwrap()));
        edge_maxima.truncate(REFERENCE_MAX_POLISHED);
        // Both sides of every phase event of the whole edge, the feasible ones in the
        // window (their own cap).
        let (events, event_maxima) = event_starts(
            p,
            settings,
            &f,
            (lo, hi),
            spacing,
            floor,
            &REFERENCE_EVENT_OFFSETS,
        );
        let starts: Vec<([f64; 3], f64)> = maxima
            .iter()
            .map(|&(c, v)| (at(c), v))
            .chain(edge_maxima.iter().copied())
            .chain(event_maxima.iter().copied())
            .collect();
        let (x, v) = polish(&f, &starts, (lo, hi), step, &fixed_fr, paths);
        ReferenceReport {
            best: (v, params(&x)),
            grid_best_hz: best,
            checked,
            polished: maxima.len(),
            unpolished,
            edge_points: edge_n,
            edge_polished: edge_maxima.len(),
            events,
            event_starts: event_maxima.len(),
        }
    })
}

/// The reference's polish of `starts` (see the module comment): a compass search from
/// each (coordinates and `extra`, from the grid `step` down to [`POLISH_MIN_STEP`] of it;
/// paths shared or not), every distinct end polished on by the rotating bases of
/// [`REFERENCE_RIDGE_POLL`]; the best point reached and its value.
fn polish(
    f: &(dyn Fn(&[f64; 3], f64) -> Option<f64> + Sync),
    starts: &[([f64; 3], f64)],
    (lo, hi): ([f64; 3], [f64; 3]),
    step: [f64; 3],
    extra: &[[f64; 3]],
    paths: PolishPaths,
) -> ([f64; 3], f64) {
    // The polishes share their visited states: a compass search's path from a state
    // (point and step, at the start of a sweep) does not depend on how it got there,
    // so a polish that reaches a state another polish has reached stops there — the
    // other's end is that path's end. The maximum over the polishes is unchanged.
    let visited = Mutex::new(HashSet::new());
    let visited = (paths == PolishPaths::Shared).then_some(&visited);
    let polished: Vec<(([f64; 3], f64), bool)> = starts
        .par_iter()
        .map(|&(x, v)| compass_shared(f, x, v, lo, hi, step, extra, visited))
        .collect();
    // Every distinct end a compass polish reached (not stopped on another's path) is
    // polished on by the rotating bases of the tuner's densification: a compass step
    // leaves a thin ridge that runs in none of its directions (docs/search_family.md),
    // and a reference whose polish cannot follow a ridge the tuner follows would count
    // the tuner's better optimum as its own fault.
    let mut ends: Vec<([f64; 3], f64)> = polished
        .iter()
        .filter(|(_, ended)| *ended)
        .map(|(e, _)| *e)
        .collect();
    ends.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.partial_cmp(&b.0).unwrap()));
    ends.dedup_by(|a, b| a.0 == b.0);
    let ridge: Vec<([f64; 3], f64)> = ends
        .par_iter()
        .map(|&(x, v)| {
            let mut evals = 0;
            rotating_against(f, x, v, lo, hi, step, &REFERENCE_RIDGE_POLL, &mut evals)
        })
        .collect();
    let polished: Vec<([f64; 3], f64)> =
        polished.into_iter().map(|(e, _)| e).chain(ridge).collect();
    polished
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("at least one start")
}

/// The reference's phase-event stage: both sides of every phase event of the whole edge
/// ([`edge_phase_events`]), at each of `offsets` times the data's `spacing` away, each
/// judged by `f` against `floor`; the number of events and the feasible points at or
/// above `floor`, best first, at most [`REFERENCE_MAX_POLISHED`].
fn event_starts(
    p: &Problem,
    settings: &TuningSettings,
    f: &(dyn Fn(&[f64; 3], f64) -> Option<f64> + Sync),
    (lo, hi): ([f64; 3], [f64; 3]),
    spacing: f64,
    floor: f64,
    offsets: &[f64],
) -> (usize, Vec<([f64; 3], f64)>) {
    let events = edge_phase_events(p, settings, (lo[1], hi[1]));
    let points: Vec<[f64; 3]> = events
        .iter()
        .flat_map(|&s| {
            offsets
                .iter()
                .flat_map(move |o| [s - o * spacing, s + o * spacing])
        })
        .filter(|s| (lo[1]..=hi[1]).contains(s))
        .map(|s| [lo[0], s, lo[2]])
        .collect();
    let mut feasible: Vec<([f64; 3], f64)> = points
        .par_iter()
        .filter_map(|x| f(x, floor).filter(|&v| v >= floor).map(|v| (*x, v)))
        .collect();
    feasible.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.partial_cmp(&b.0).unwrap()));
    feasible.truncate(REFERENCE_MAX_POLISHED);
    (events.len(), feasible)
}

/// How far beside a phase event the reference evaluates the edge, as fractions of the
/// data's spacing. A feasible island can begin at an event and be narrower than an
/// offset: with 3e-4 alone (the earlier reference), it missed islands a tuner at 1e-4
/// found (P-621 at 1 500 points, 2 %, draw 16, 6.6 % higher; at 3 000 points, 1 %, draw
/// 5, 4.2 %), and 3e-5 and 3e-6 raised 14 references of the 400–1 500-point members, up
/// to 13.4 % (docs/search_family.md). The tuner's `PHASE_EVENT_OFFSET` is now 1e-6, a
/// third of the smallest: where the tuner exceeds a reference by more than the slack, the
/// reference missed a narrower island (the family's summary says where).
pub const REFERENCE_EVENT_OFFSETS: [f64; 3] = [3e-4, 3e-5, 3e-6];
/// The reference's bracketing step of the phase events in `ln ff` (half the tuner's).
const REFERENCE_EVENT_BRACKET_LN: f64 = 0.005;

/// The phase events of the edge `γ = γm`, `fr = ν ff` over `ln ff ∈ range`, computed
/// here from the public responses and independently of the tuner's
/// `Search::phase_events`: every `ln ff` at which the loop's phase at a measured
/// frequency equals `−180° + φm` or `−180° + φM` (modulo 360°, so no unwrapping is
/// shared with the tuner). The data's phase is linear between its measured frequencies,
/// so a wiggle's extremum sits at one of them, and where it reaches a bound the band
/// splits or the margin's maximum leaves the band: the feasible set jumps there. Each
/// measured frequency's phase difference to each bound is sampled every
/// [`REFERENCE_EVENT_BRACKET_LN`], every sign change (not a wrap by 360°) bisected to
/// 1e-13.
pub fn edge_phase_events(p: &Problem, settings: &TuningSettings, range: (f64, f64)) -> Vec<f64> {
    use resetshape::design::cglp::Cglp;
    let w = p.analysis.grid().omega();
    let shape = p.linear_shape();
    let knots = shape.measured_omega(w[0], w[w.len() - 1]);
    let linear: Vec<Complex64> = knots.iter().map(|&k| shape.response(k)).collect();
    let (gamma, nu) = (settings.gamma_min(), settings.nu());
    let cglp = |s: f64| {
        let ff = s.exp();
        Cglp::new(nu * ff * 1e-9f64.exp(), ff, gamma, None)
            .and_then(|c| c.chain())
            .ok()
    };
    let levels = [p.requirements.pm_min_deg(), p.requirements.pm_max_deg()]
        .map(|pm| (pm - 180.0).to_radians());
    // The phase of `l` less `level`, wrapped into (−π, π].
    let wrapped = |l: Complex64, level: f64| (l * Complex64::from_polar(1.0, -level)).arg();
    let n = (((range.1 - range.0) / REFERENCE_EVENT_BRACKET_LN).ceil() as usize).max(1) + 1;
    let samples: Vec<f64> = (0..n)
        .map(|j| range.0 + (range.1 - range.0) * j as f64 / (n - 1) as f64)
        .collect();
    let chains: Vec<Option<Chain>> = samples.iter().map(|&s| cglp(s)).collect();
    let mut events: Vec<f64> = knots
        .par_iter()
        .zip(&linear)
        .flat_map_iter(|(&k, &lin)| {
            let mut found = Vec::new();
            for level in levels {
                let d: Vec<Option<f64>> = chains
                    .iter()
                    .map(|c| c.as_ref().map(|c| wrapped(c.response(k) * lin, level)))
                    .collect();
                for j in 0..n - 1 {
                    let (Some(d0), Some(d1)) = (d[j], d[j + 1]) else {
                        continue;
                    };
                    // A sign change through 0, not a wrap through ±π.
                    if d0.signum() == d1.signum() || (d0 - d1).abs() > std::f64::consts::PI {
                        continue;
                    }
                    let (mut a, mut b) = (samples[j], samples[j + 1]);
                    // At most 64 halvings of a bracket of one sample step.
                    for _ in 0..64 {
                        if b - a <= 1e-13 {
                            break;
                        }
                        let m = 0.5 * (a + b);
                        let Some(c) = cglp(m) else { break };
                        if wrapped(c.response(k) * lin, level).signum() == d0.signum() {
                            a = m;
                        } else {
                            b = m;
                        }
                    }
                    found.push(0.5 * (a + b));
                }
            }
            found
        })
        .collect();
    events.sort_by(f64::total_cmp);
    events
}

/// The reference's rotating-basis polish of every distinct compass end: from 8 grid steps
/// (a step that can reach the next island of a ridge broken by noise) down to 1/256 of
/// one, 16 bases per step, at most 4 000 evaluations (the tuner's own, `tuning::FACE_POLL`,
/// runs once, in the plane of its best point's γ: docs/method.md §6 says why).
pub const REFERENCE_RIDGE_POLL: RotatingPoll = RotatingPoll {
    first_step: 8.0,
    min_step_fraction: 1.0 / 256.0,
    bases_per_step: 16,
    max_evaluations: 4000,
    max_extensions: 6,
    parallel_polls: false,
};

/// Smallest step of the reference's polish, as a fraction of the grid step.
const POLISH_MIN_STEP: f64 = 1e-4;

/// A polish's state at the start of a sweep: its point in units of 1e-9 of the grid step
/// from the box's corner, and the step's halvings.
type PolishState = ([i64; 3], u32);

/// The compass search of [`compass_along_while`] (the coordinates, then `extra`, each ±, from
/// `step` down to [`POLISH_MIN_STEP`] of it; the same polls in the same order), except
/// that it stops at the start of a sweep whose state — the point, rounded to 1e-9 of the
/// step, and the step — is already in `visited` (another polish has been there and goes
/// on from it), and records every other such state; with `visited` `None`, exactly
/// [`compass_along_while`] to its end. Returns the point where it
/// stopped and whether that is its own end (`false`: stopped on another's path).
#[allow(clippy::too_many_arguments)]
fn compass_shared(
    f: &(dyn Fn(&[f64; 3], f64) -> Option<f64> + Sync),
    x0: [f64; 3],
    f0: f64,
    lo: [f64; 3],
    hi: [f64; 3],
    step: [f64; 3],
    extra: &[[f64; 3]],
    visited: Option<&Mutex<HashSet<PolishState>>>,
) -> (([f64; 3], f64), bool) {
    let go_on = &mut |x: &[f64; 3], halvings: u32| {
        let key: PolishState = (
            std::array::from_fn(|d| ((x[d] - lo[d]) / step[d] * 1e9).round() as i64),
            halvings,
        );
        visited.is_none_or(|v| v.lock().unwrap().insert(key))
    };
    let mut evals = 0;
    compass_along_while(
        f,
        x0,
        f0,
        lo,
        hi,
        step,
        extra,
        POLISH_MIN_STEP,
        &mut evals,
        go_on,
    )
}

/// The tuner's optimum judged by the reference's judge (the search objective), Hz.
pub fn tuned_objective(p: &Problem, t: &Tuned) -> f64 {
    with_search(p, |search, _| {
        search
            .objective(t.cglp.gamma(), t.cglp.fr_hz(), t.cglp.ff_hz())
            .unwrap_or(f64::NAN)
    })
}

/// One member measured: the tuner's objective, the reference, the gap `100·(ref −
/// tuner)/ref` (%, negative when the tuner is better) and the tuner's time.
#[derive(Debug, Clone, Copy)]
pub struct Measured {
    pub member: Member,
    pub tuner_hz: f64,
    pub reference_hz: f64,
    pub gap_pct: f64,
    /// `(γ, fr, ff)` of the tuner and of the reference.
    pub tuner_at: (f64, f64, f64),
    pub reference_at: (f64, f64, f64),
    pub robust: bool,
    pub time: Duration,
}

pub fn measure(m: &Member) -> Measured {
    measure_with(m, reference)
}

/// [`measure`] with the reference given by `reference` (e.g. read from an earlier run).
pub fn measure_with(
    m: &Member,
    reference: impl FnOnce(&Problem) -> (f64, (f64, f64, f64)),
) -> Measured {
    let p = m.problem();
    let (t, time) = tuned(&p);
    let tuner_hz = tuned_objective(&p, &t);
    let (reference_hz, reference_at) = reference(&p);
    Measured {
        member: *m,
        tuner_hz,
        reference_hz,
        gap_pct: 100.0 * (reference_hz - tuner_hz) / reference_hz,
        tuner_at: (t.cglp.gamma(), t.cglp.fr_hz(), t.cglp.ff_hz()),
        reference_at,
        robust: t.sweep.robust,
        time,
    }
}
