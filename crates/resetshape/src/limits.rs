//! The bounds on every size and magnitude a user controls (docs/limits.md). Each is a
//! named constant, and each checker returns an error naming the user's field, so that no
//! input can ask for unbounded memory or time, or overflow to infinity inside `2πf`.
//! Used by every layer (like [`crate::error`]).

use crate::error::{invalid, short, Result};

/// Largest frequency anywhere in a configuration or on the command line (Hz): 1 GHz,
/// far above any mechanical stage, and far below where `2πf` or `(2πf)²` overflows.
pub const MAX_FREQUENCY_HZ: f64 = 1e9;

/// Smallest frequency (Hz): 1 µHz, a period of 11 days; `1/(2πf)²` stays far from
/// overflow.
pub const MIN_FREQUENCY_HZ: f64 = 1e-6;

/// Largest gain magnitude (`ke`, `km`, a gain block, `KP`): the loop products stay finite.
pub const MAX_GAIN: f64 = 1e12;

/// Smallest gain magnitude (the reciprocal of [`MAX_GAIN`]).
pub const MIN_GAIN: f64 = 1e-12;

/// Largest number of points of a frequency grid (`[analysis] points`, `--points`).
pub const MAX_GRID_POINTS: usize = 100_000;

/// Largest number of κ samples of the Simpson rule (`[analysis] kappa_points`).
pub const MAX_KAPPA_POINTS: usize = 1_001;

/// Highest harmonic of a describing function (`--harmonics`).
pub const MAX_HARMONICS: usize = 1_001;

/// Largest number of time samples per period (`analyze --samples-per-period`).
pub const MAX_SAMPLES_PER_PERIOD: usize = 65_536;

/// Largest `points × harmonics` of one describing-function table (`hosidf`, `analyze`):
/// bounds its memory and time (each entry is a small matrix computation).
pub const MAX_TABLE_ENTRIES: usize = 5_000_000;

/// Largest `points × harmonics × samples_per_period` of `analyze` (the maximum of `𝒮∞`
/// over a period sums every harmonic at every sample, at every point).
pub const MAX_SAMPLED_TABLE_WORK: usize = 400_000_000;

/// Largest number of points of `analyze --exact` (a periodic steady state with located
/// resets, a few ms each, per loop and κ).
pub const MAX_EXACT_POINTS: usize = 1_000;

/// Largest sampling rate of the digital controller (`fs_hz`, `--fs-hz`, `simulate` and
/// `export` alike): 10 MHz. Above it the discrete state matrices approach the identity to
/// within a few digits of `double`, and `float` becomes meaningless.
pub const MAX_SAMPLING_RATE_HZ: f64 = 1e7;

/// Smallest ratio of the sampling rate to the highest cross-over frequency of the loops
/// a sampled controller runs (`simulate --fs-hz`, `export --fs-hz` alike): below about ten
/// samples per cross-over period the sampled controller's delay (half a sample of
/// Tustin/ZOH, ≥ 18° of phase at the cross-over) takes the phase margin the design
/// promised.
pub const MIN_SAMPLES_PER_CROSSOVER: f64 = 10.0;

/// The one sampling-rate rule: `fs_hz` finite, in `(0, MAX_SAMPLING_RATE_HZ]`, and at least
/// [`MIN_SAMPLES_PER_CROSSOVER`] samples per period of the highest cross-over `fc_max_hz`
/// of the loops it samples; errors name `field`.
///
/// # Errors
/// A rate outside those bounds, with the minimum it needs.
pub fn sampling_rate(field: &str, fs_hz: f64, fc_max_hz: f64) -> Result<f64> {
    if !(fs_hz.is_finite() && fs_hz > 0.0 && fs_hz <= MAX_SAMPLING_RATE_HZ) {
        return Err(invalid(
            field,
            format!(
                "must be a finite rate in (0, {MAX_SAMPLING_RATE_HZ:e}] Hz, got {}",
                short(fs_hz)
            ),
        ));
    }
    let fs_min = MIN_SAMPLES_PER_CROSSOVER * fc_max_hz;
    if fs_hz < fs_min {
        return Err(invalid(
            field,
            format!(
                "{} Hz is too low for the designed loops: their highest cross-over is \
                 {fc_max_hz:.1} Hz, and the sampled controller needs at least \
                 {MIN_SAMPLES_PER_CROSSOVER} samples per cross-over period, fs_hz >= {fs_min:.0} Hz",
                short(fs_hz)
            ),
        ));
    }
    Ok(fs_hz)
}

/// Largest number of output samples of one simulated case (`duration_s / dt_s`).
pub const MAX_SAMPLES_PER_CASE: f64 = 2e6;

/// Largest number of output samples of one `simulate` run, summed over all cases
/// (controllers × κ × references): what the traces may hold in memory (≈ 40 bytes each).
pub const MAX_SAMPLES_PER_RUN: f64 = 1e7;

/// Largest number of amplitudes, travels or travel ranges of one hysteresis command
/// (`--amplitudes-v`, `--travels-v`, `[uncertainty] ranges_v`).
pub const MAX_AMPLITUDE_LIST: usize = 64;
/// Play operators of a Prandtl–Ishlinskii model: of a fit (`hysteresis fit --plays`) and
/// of a model file `verify`, `hysteresis gain` and `steps` read. Every simulated step
/// updates every play: `verify` with 1 000 plays took 17–21 s, with 400 about 4 s (2-core
/// machine, unloaded).
pub const MAX_PLAYS: usize = 400;

/// Largest number of plays the PI fit chooses by itself (when `--plays` is not given):
/// enough for a 20:1 ratio of the largest to the smallest loop amplitude at
/// `FIT_CELLS` = 16 gaps per smallest amplitude, about 2 s on the synthetic data (160
/// plays there, 0.6 s).
pub const MAX_AUTO_PLAYS: usize = 320;

/// Largest `samples × plays` of a PI fit (the regressor matrix, 8 bytes an entry, held
/// about twice during its QR factorisation): 20 million, ≈ 320 MB.
pub const MAX_PI_FIT_ENTRIES: f64 = 2e7;

/// Largest `samples × plays²` of a PI fit (the flops of its QR factorisation): 5·10⁹,
/// e.g. 158 plays on 200 000 samples (`--plays 1000` on the 4 005 samples of
/// `data/p621_synthetic_loops.csv` took 12 s). (`--plays 1000` on 200 000 samples took 85 s and 3 GB.)
pub const MAX_PI_FIT_WORK: f64 = 5e9;

/// The largest number of plays a PI fit of `samples` samples may use within
/// [`MAX_PLAYS`], [`MAX_PI_FIT_ENTRIES`] and [`MAX_PI_FIT_WORK`] (at least 1).
pub fn max_pi_fit_plays(samples: usize) -> usize {
    let s = samples.max(1) as f64;
    let by_entries = MAX_PI_FIT_ENTRIES / s;
    let by_work = (MAX_PI_FIT_WORK / s).sqrt();
    (by_entries.min(by_work).floor() as usize).clamp(1, MAX_PLAYS)
}

/// `plays` when a PI fit of `samples` samples with that many plays stays within
/// [`max_pi_fit_plays`], else an error naming `field` with the bound and the work.
pub fn pi_fit_work(field: &str, samples: usize, plays: usize) -> Result<usize> {
    let most = max_pi_fit_plays(samples);
    if plays <= most {
        Ok(plays)
    } else {
        Err(invalid(
            field,
            format!(
                "{plays} plays on {samples} samples is too much work: a fit may use at most \
                 {MAX_PI_FIT_ENTRIES:e} samples × plays and {MAX_PI_FIT_WORK:e} samples × plays² \
                 (memory and time), i.e. at most {most} plays on these loops"
            ),
        ))
    }
}

/// Largest number of travels of `verify --travels-v`: each travel is simulated for every
/// controller with two references, and again for every design of the κ̄ search.
pub const MAX_VERIFY_TRAVELS: usize = 16;

/// Largest number of hysteretic runs of one `verify` (members × travels × 2 references ×
/// controllers; the fixed-κ bands add `kappa_points` × 2 per member and controller): ten
/// members at the most travels of a single plant. `--member` runs one.
pub const MAX_VERIFY_RUNS: usize = 10 * MAX_VERIFY_TRAVELS * 2 * 3;

/// Largest number of κ values or references of `[simulation]`.
pub const MAX_SIMULATION_LIST: usize = 64;

/// Largest number of sampled-controller steps of one case (`duration_s · fs_hz`).
pub const MAX_CONTROLLER_STEPS: f64 = 2e6;

/// Largest time delay of a block (`delay_s`, plant or controller; the loop's delays add
/// up to at most this too): 0.1 s, far beyond a motion loop's (a delay τ caps the
/// cross-over near `1/(4τ)` Hz, 2.5 Hz here), and it bounds the sampled simulator's delay
/// line to `τ·fs ≤ 10⁶` samples at the highest sampling rate.
pub const MAX_DELAY_S: f64 = 0.1;

/// A time delay (s): finite, in `[0, MAX_DELAY_S]`; errors name `field`.
///
/// # Errors
/// A negative, non-finite or too long delay.
pub fn delay_s(field: &str, tau_s: f64) -> Result<f64> {
    if tau_s.is_finite() && (0.0..=MAX_DELAY_S).contains(&tau_s) {
        Ok(tau_s)
    } else {
        Err(invalid(
            field,
            format!(
                "must be a delay in [0, {MAX_DELAY_S}] s, got {}",
                short(tau_s)
            ),
        ))
    }
}

/// Largest order of the loop (sum of the orders of the plant and controller blocks):
/// the state-space realisation, its poles and the stability LMI grow with its square
/// and cube.
pub const MAX_LOOP_ORDER: usize = 40;

/// Largest number of `[[linear]]` blocks: gain blocks add no order, so the loop-order
/// bound alone does not bound their evaluation cost.
pub const MAX_LINEAR_BLOCKS: usize = 16;

/// The largest `order` of a `gfore` reset element and the largest number of states of a
/// `state_space` reset element (`[reset]`).
pub const MAX_RESET_ORDER: usize = 8;

/// Largest damping ratio (`zeta_m`, `zeta_num`, `zeta_den`, `zeta`): an over-damped
/// pair with ζ splits into poles ω/(2ζ) and 2ζω, a stiffness ratio of 4ζ².
pub const MAX_DAMPING: f64 = 1e3;

/// Largest number of integration substeps of one exact simulation (output steps ×
/// substeps per output step, set by the loop's fastest mode).
pub const MAX_FLOW_SUBSTEPS: f64 = 5e7;

/// Largest κ (`[simulation] kappas`, `kappa_max`).
pub const MAX_KAPPA: f64 = 1e3;

/// Largest amplitude magnitude of a reference or a hysteresis input (µm or V).
pub const MAX_AMPLITUDE: f64 = 1e12;

/// Smallest non-zero amplitude magnitude (a zero amplitude has no relative metrics).
pub const MIN_AMPLITUDE: f64 = 1e-12;

/// `a` when finite and `|a| ≤ MAX_AMPLITUDE` (either sign, zero allowed), else an error
/// naming `field`.
pub fn amplitude(field: &str, a: f64) -> Result<f64> {
    if a.is_finite() && a.abs() <= MAX_AMPLITUDE {
        Ok(a)
    } else {
        Err(invalid(
            field,
            format!(
                "must be an amplitude with |a| <= {MAX_AMPLITUDE:e}, got {}",
                short(a)
            ),
        ))
    }
}

/// `a` when finite and `MIN_AMPLITUDE ≤ |a| ≤ MAX_AMPLITUDE` (either sign): an amplitude
/// that results are measured relative to. Else an error naming `field`.
pub fn nonzero_amplitude(field: &str, a: f64) -> Result<f64> {
    if a.is_finite() && (MIN_AMPLITUDE..=MAX_AMPLITUDE).contains(&a.abs()) {
        Ok(a)
    } else {
        Err(invalid(
            field,
            format!(
                "must be an amplitude with {MIN_AMPLITUDE:e} <= |a| <= {MAX_AMPLITUDE:e} \
                 (results are relative to it), got {}",
                short(a)
            ),
        ))
    }
}

/// Smallest travel of a hysteresis step or verification (`--travels-v`, V): the
/// small-signal normalisation amplitude, 10⁻³ of the smallest half travel, stays at or
/// above [`MIN_AMPLITUDE`].
pub const MIN_TRAVEL_V: f64 = 2e3 * MIN_AMPLITUDE;

/// Largest travel (V): a thousand times the 1 kV of the largest piezo stages.
pub const MAX_TRAVEL_V: f64 = 1e6;

/// The travels `travels_v` (V): at least one, at most `max_count`, each finite and in
/// `[MIN_TRAVEL_V, MAX_TRAVEL_V]`; errors name `field` (`field[i]` for one travel).
///
/// # Errors
/// A travel list outside those bounds.
pub fn travels_v(field: &str, travels_v: &[f64], max_count: usize) -> Result<()> {
    count(field, travels_v.len(), 1, max_count)?;
    for (i, &t) in travels_v.iter().enumerate() {
        if !(t.is_finite() && (MIN_TRAVEL_V..=MAX_TRAVEL_V).contains(&t)) {
            return Err(invalid(
                format!("{field}[{i}]"),
                format!(
                    "must be a travel in [{MIN_TRAVEL_V:e}, {MAX_TRAVEL_V:e}] V, got {}",
                    short(t)
                ),
            ));
        }
    }
    Ok(())
}

/// The reference amplitude `a` (µm) a travel (`field`, `travel_v` V) reaches, when it is
/// within [`MIN_AMPLITUDE`] ≤ |a| ≤ [`MAX_AMPLITUDE`]; else an error naming the travel.
///
/// # Errors
/// A reference outside those bounds (the stage's gain at that travel is too large or too
/// small for it).
pub fn reference_of_travel(field: &str, travel_v: f64, a: f64) -> Result<f64> {
    nonzero_amplitude(field, a).map_err(|_| {
        invalid(
            field,
            format!(
                "the travel {} V reaches a position of {} µm through the stage and the plant, \
                 outside the amplitude bounds [{MIN_AMPLITUDE:e}, {MAX_AMPLITUDE:e}] µm",
                short(travel_v),
                short(a)
            ),
        )
    })
}

/// `band`, the reset band of a sampled controller (`--reset-band`, in the unit of the
/// reset trigger signal), when finite and in `[0, MAX_AMPLITUDE]`: it is compared with
/// that signal, an amplitude, and stays a finite `float` in an `f32` export.
///
/// # Errors
/// A band outside those bounds, naming `field`.
pub fn reset_band(field: &str, band: f64) -> Result<f64> {
    if band.is_finite() && (0.0..=MAX_AMPLITUDE).contains(&band) {
        Ok(band)
    } else {
        Err(invalid(
            field,
            format!(
                "must be a band in [0, {MAX_AMPLITUDE:e}] (an amplitude of the reset \
                 trigger signal), got {}",
                short(band)
            ),
        ))
    }
}

/// Largest tolerance on the phase-margin band of the sampled-loop check
/// (`--pm-tolerance-deg`): 90°, beyond which every margin passes.
pub const MAX_PM_TOLERANCE_DEG: f64 = 90.0;

/// Largest number of components of a `multi_sine` reference: each is evaluated at every
/// sample (and at every located reset) of the simulation.
pub const MAX_MULTISINE_COMPONENTS: usize = 32;

/// `f` (Hz) when finite and in `[MIN_FREQUENCY_HZ, MAX_FREQUENCY_HZ]`, else an error
/// naming `field`.
pub fn frequency_hz(field: &str, f: f64) -> Result<f64> {
    if f.is_finite() && (MIN_FREQUENCY_HZ..=MAX_FREQUENCY_HZ).contains(&f) {
        Ok(f)
    } else {
        Err(invalid(
            field,
            format!(
                "must be a frequency in [{MIN_FREQUENCY_HZ:e}, {MAX_FREQUENCY_HZ:e}] Hz, got {}",
                short(f)
            ),
        ))
    }
}

/// `k` when finite, positive and in `[MIN_GAIN, MAX_GAIN]`, else an error naming `field`.
pub fn gain(field: &str, k: f64) -> Result<f64> {
    if k.is_finite() && (MIN_GAIN..=MAX_GAIN).contains(&k) {
        Ok(k)
    } else {
        Err(invalid(
            field,
            format!(
                "must be a gain in [{MIN_GAIN:e}, {MAX_GAIN:e}], got {}",
                short(k)
            ),
        ))
    }
}

/// `kp`, a gain a design produced (`KP` of a robust design or a tuned CgLp), when it lies
/// in the same bounds as a gain the user gives ([`MIN_GAIN`] … [`MAX_GAIN`]); else a design
/// error with the reason: the loop needs that gain to cross over, so the plant's
/// magnitude there (`plant_magnitude`, `|Ĉ P|` at the upper band edge) is far from any
/// stage's, most often a unit slip.
///
/// # Errors
/// A gain outside those bounds.
pub fn designed_gain(kp: f64, plant_magnitude: f64) -> Result<f64> {
    if kp.is_finite() && (MIN_GAIN..=MAX_GAIN).contains(&kp) {
        Ok(kp)
    } else {
        Err(crate::error::Error::Design(format!(
            "the loop needs KP = {} to cross over, outside the gain bounds [{MIN_GAIN:e}, \
             {MAX_GAIN:e}]: the loop shape's magnitude at the cross-over is {}; check the \
             plant's units",
            short(kp),
            short(plant_magnitude)
        )))
    }
}

/// `z` when finite and in `[0, MAX_DAMPING]` (`> 0` when `positive`), else an error
/// naming `field`.
pub fn damping(field: &str, z: f64, positive: bool) -> Result<f64> {
    let low_ok = if positive { z > 0.0 } else { z >= 0.0 };
    if z.is_finite() && low_ok && z <= MAX_DAMPING {
        Ok(z)
    } else {
        Err(invalid(
            field,
            format!(
                "must be a damping ratio in {}0, {MAX_DAMPING:e}], got {}",
                if positive { "(" } else { "[" },
                short(z)
            ),
        ))
    }
}

/// `n` when `lo ≤ n ≤ hi`, else an error naming `field` and the bound.
pub fn count(field: &str, n: usize, lo: usize, hi: usize) -> Result<usize> {
    if n < lo {
        Err(invalid(field, format!("must be at least {lo}, got {n}")))
    } else if n > hi {
        Err(invalid(
            field,
            format!("must be at most {hi} (the limit of resetshape), got {n}"),
        ))
    } else {
        Ok(n)
    }
}

/// Largest number of samples of a measured FRF: every analysis of a loop with a measured
/// block evaluates on its samples (the design's time grows linearly with them, about
/// 0.2 ms per sample on a 2-core machine). An analyser writes a few thousand.
pub const MAX_FRF_SAMPLES: usize = 20_000;

/// Largest number of samples of a loop file (all loops together): a Bouc–Wen fit
/// simulates every sample for each residual of up to 200 Levenberg–Marquardt iterations
/// from 3 starts (200 000 samples: 7–41 s); 50 000 is twelve times the 4 005 of `data/`.
pub const MAX_LOOP_SAMPLES: usize = 50_000;

/// Largest input file resetshape reads (a configuration, an FRF, a reference table, loops,
/// a model): 64 MiB, about 1.5 million FRF rows. Larger files, and anything that is not a
/// regular file (a FIFO would block, `/dev/zero` never ends), are refused before reading.
pub const MAX_INPUT_FILE_BYTES: u64 = 64 << 20;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_inclusive_and_errors_name_the_field() {
        assert!(frequency_hz("f", MAX_FREQUENCY_HZ).is_ok());
        assert!(frequency_hz("f", MIN_FREQUENCY_HZ).is_ok());
        let e = frequency_hz("plant.fm_hz", 1e308).unwrap_err().to_string();
        assert!(e.contains("plant.fm_hz") && e.contains("1e9"), "{e}");
        assert!(frequency_hz("f", f64::NAN).is_err());
        assert!(gain("k", 1e308).unwrap_err().to_string().contains("`k`"));
        assert!(gain("k", -1.0).is_err());
        assert!(count("points", 3, 2, 3).is_ok());
        let e = count("points", 4, 2, 3).unwrap_err().to_string();
        assert!(e.contains("at most 3"), "{e}");
        // 2πf and (2πf)² stay finite at the bound, and so does 1/(2πf)² at the low one.
        let w = 2.0 * std::f64::consts::PI * MAX_FREQUENCY_HZ;
        assert!((w * w).is_finite());
        let w = 2.0 * std::f64::consts::PI * MIN_FREQUENCY_HZ;
        assert!((1.0 / (w * w)).is_finite());
    }
}
