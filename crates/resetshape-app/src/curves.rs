//! The frequency-domain curves a designer plots (`resetshape analyze`, the report):
//! open loops, sensitivities, CgLp harmonics and pseudo-sensitivities, each as CSV text.
//! Columns name their units; complex values are given as re, im.

use crate::report::csv_out::CsvText;
use resetshape::closed_loop::block::Chain;
use resetshape::closed_loop::pseudo_sensitivity::{closed_loop_at_gains, HarmonicSettings};
use resetshape::error::Result;
use resetshape::lti::frequency::{hz, FrequencyGrid};
use resetshape::reset::hosidf::Workspace;
use resetshape::reset::ResetElement;

/// One loop to tabulate: its name, chain (possibly with a reset element) and gain KP.
pub struct NamedLoop<'a> {
    pub name: &'a str,
    pub chain: Chain,
    pub kp: f64,
}

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

fn e10(x: f64) -> String {
    format!("{x:.10e}")
}

/// `open_loop.csv`: `controller,kappa,f_hz,mag_db,phase_deg` (SIDF for reset loops).
pub fn open_loop_csv(loops: &[NamedLoop], kappas: &[f64], grid: &FrequencyGrid) -> Result<String> {
    let mut s = CsvText::new(&["controller", "kappa", "f_hz", "mag_db", "phase_deg"])?;
    for l in loops {
        let resp = resetshape::closed_loop::margins::SampledResponse::new(&l.chain, grid)?;
        for &k in kappas {
            for i in 0..grid.omega().len() {
                let m = l.chain.response(grid.omega()[i]).norm() * l.kp * k;
                s.row(&[
                    l.name.to_string(),
                    k.to_string(),
                    e10(hz(grid.omega()[i])),
                    e10(db(m)),
                    e10(resp.phase[i].to_degrees()),
                ])?;
            }
        }
    }
    s.finish()
}

/// `sensitivity.csv` (`controller,kappa,f_hz,s1_re,s1_im,t1_re,t1_im`: the SIDF closed loop
/// as complex numbers) and `pseudo_sensitivity.csv`
/// (`controller,kappa,f_hz,s1_abs,sinf_abs,t1_abs,tinf_abs,harmonics_used`), from one pass.
pub fn closed_loop_csv(
    loops: &[NamedLoop],
    kappas: &[f64],
    grid: &FrequencyGrid,
    settings: &HarmonicSettings,
) -> Result<(String, String)> {
    let mut sens = CsvText::new(&[
        "controller",
        "kappa",
        "f_hz",
        "s1_re",
        "s1_im",
        "t1_re",
        "t1_im",
    ])?;
    let mut s = CsvText::new(&[
        "controller",
        "kappa",
        "f_hz",
        "s1_abs",
        "sinf_abs",
        "t1_abs",
        "tinf_abs",
        "harmonics_used",
    ])?;
    let mut ws = Workspace::default();
    for l in loops {
        // Every κ at once per frequency (the chain's and the element's responses once),
        // written κ by κ.
        let gains: Vec<f64> = kappas.iter().map(|k| l.kp * k).collect();
        let points = grid
            .omega()
            .iter()
            .map(|&w| closed_loop_at_gains(&l.chain, &gains, w, settings, &mut ws))
            .collect::<Result<Vec<_>>>()?;
        for (i, &k) in kappas.iter().enumerate() {
            for (&w, at) in grid.omega().iter().zip(&points) {
                let p = &at[i];
                sens.row(&[
                    l.name.to_string(),
                    k.to_string(),
                    e10(hz(w)),
                    e10(p.s1.re),
                    e10(p.s1.im),
                    e10(p.t1.re),
                    e10(p.t1.im),
                ])?;
                s.row(&[
                    l.name.to_string(),
                    k.to_string(),
                    e10(hz(w)),
                    e10(p.s1.norm()),
                    e10(p.sinf_abs),
                    e10(p.t1.norm()),
                    e10(p.tinf_abs),
                    p.harmonics_used.to_string(),
                ])?;
            }
        }
    }
    Ok((sens.finish()?, s.finish()?))
}

/// `hosidf.csv`: `f_hz,n,re,im,mag_db,phase_deg` of a reset element's harmonics (odd n;
/// even harmonics are zero). A harmonic that is exactly zero (every n ≥ 3 of an element
/// that never resets, γ = 1) has no dB value or phase: those two fields are empty.
pub fn hosidf_csv(
    element: &ResetElement,
    grid: &FrequencyGrid,
    max_harmonic: usize,
) -> Result<String> {
    let mut s = CsvText::new(&["f_hz", "n", "re", "im", "mag_db", "phase_deg"])?;
    for &w in grid.omega() {
        let h = element.harmonics(w, max_harmonic)?;
        for (i, v) in h.iter().enumerate().step_by(2) {
            let zero = v.norm() == 0.0;
            let polar = |x: f64| if zero { String::new() } else { e10(x) };
            s.row(&[
                e10(hz(w)),
                (i + 1).to_string(),
                e10(v.re),
                e10(v.im),
                polar(db(v.norm())),
                polar(v.arg().to_degrees()),
            ])?;
        }
    }
    s.finish()
}

/// `exact_closed_loop.csv`: the exact periodic steady state of every loop with a reset
/// element ([`resetshape::closed_loop::steady_state::closed_loop_exact_chain`]), in parallel:
/// `controller,kappa,f_hz,s1_abs,peak_e_over_a,t1_abs,peak_y_over_a`; empty fields where the
/// steady state has more than two resets per period (the method refuses those).
pub fn exact_closed_loop_csv(
    loops: &[NamedLoop],
    kappas: &[f64],
    grid: &FrequencyGrid,
    settings: &HarmonicSettings,
) -> Result<String> {
    use rayon::prelude::*;
    // A delay has no finite state: say so once instead of writing empty rows.
    if let Some(l) = loops.iter().find(|l| l.chain.delay_s() > 0.0) {
        return Err(resetshape::error::Error::Model {
            block: "delay".into(),
            reason: format!(
                "the exact periodic steady state (`--exact`) needs a finite state, and the \
                 loop `{}` has a time delay of {} s (`delay_s`); the describing-function \
                 tables take the delay exactly",
                l.name,
                l.chain.delay_s()
            ),
        });
    }
    let mut s = CsvText::new(&[
        "controller",
        "kappa",
        "f_hz",
        "s1_abs",
        "peak_e_over_a",
        "t1_abs",
        "peak_y_over_a",
    ])?;
    for l in loops
        .iter()
        .filter(|l| matches!(l.chain.split_at_reset(), Ok(Some(_))))
    {
        for &k in kappas {
            let rows: Vec<[String; 7]> = grid
                .omega()
                .par_iter()
                .map(|&w| {
                    match resetshape::closed_loop::steady_state::closed_loop_exact_chain(
                        &l.chain,
                        l.kp * k,
                        w,
                        settings,
                    ) {
                        Ok(p) => [
                            l.name.to_string(),
                            k.to_string(),
                            e10(hz(w)),
                            e10(p.s1.norm()),
                            e10(p.sinf_abs),
                            e10(p.t1.norm()),
                            e10(p.tinf_abs),
                        ],
                        Err(_) => [
                            l.name.to_string(),
                            k.to_string(),
                            e10(hz(w)),
                            String::new(),
                            String::new(),
                            String::new(),
                            String::new(),
                        ],
                    }
                })
                .collect();
            for r in rows {
                s.row(&r)?;
            }
        }
    }
    s.finish()
}
