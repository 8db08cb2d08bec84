//! The frequency-domain curves a designer plots (`resetshape analyze`, the report):
//! open loops, sensitivities, CgLp harmonics and pseudo-sensitivities, each as CSV text.
//! Columns name their units; complex values are given as re, im.

use std::fmt::Write;

use crate::closed_loop::block::Chain;
use crate::closed_loop::pseudo_sensitivity::{closed_loop, HarmonicSettings};
use crate::error::Result;
use crate::lti::frequency::{hz, FrequencyGrid};
use crate::reset::hosidf::Workspace;
use crate::reset::ResetElement;

/// One loop to tabulate: its name, chain (possibly with a reset element) and gain KP.
pub struct NamedLoop<'a> {
    pub name: &'a str,
    pub chain: Chain,
    pub kp: f64,
}

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

/// `open_loop.csv`: `controller,kappa,f_hz,mag_db,phase_deg` (SIDF for reset loops).
pub fn open_loop_csv(loops: &[NamedLoop], kappas: &[f64], grid: &FrequencyGrid) -> Result<String> {
    let mut s = String::from("controller,kappa,f_hz,mag_db,phase_deg\n");
    for l in loops {
        let resp = crate::closed_loop::margins::SampledResponse::new(&l.chain, grid)?;
        for &k in kappas {
            for i in 0..grid.omega.len() {
                let m = resp.value[i].norm() * l.kp * k;
                writeln!(
                    s,
                    "{},{k},{:.10e},{:.10e},{:.10e}",
                    l.name,
                    hz(grid.omega[i]),
                    db(m),
                    resp.phase[i].to_degrees()
                )
                .unwrap();
            }
        }
    }
    Ok(s)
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
    let mut sens = String::from("controller,kappa,f_hz,s1_re,s1_im,t1_re,t1_im\n");
    let mut s =
        String::from("controller,kappa,f_hz,s1_abs,sinf_abs,t1_abs,tinf_abs,harmonics_used\n");
    let mut ws = Workspace::default();
    for l in loops {
        for &k in kappas {
            for &w in &grid.omega {
                let p = closed_loop(&l.chain, l.kp * k, w, settings, &mut ws)?;
                writeln!(
                    sens,
                    "{},{k},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}",
                    l.name,
                    hz(w),
                    p.s1.re,
                    p.s1.im,
                    p.t1.re,
                    p.t1.im
                )
                .unwrap();
                writeln!(
                    s,
                    "{},{k},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{}",
                    l.name,
                    hz(w),
                    p.s1.norm(),
                    p.sinf_abs,
                    p.t1.norm(),
                    p.tinf_abs,
                    p.harmonics_used
                )
                .unwrap();
            }
        }
    }
    Ok((sens, s))
}

/// `hosidf.csv`: `f_hz,n,re,im,mag_db,phase_deg` of a reset element's harmonics (odd n;
/// even harmonics are zero).
pub fn hosidf_csv(
    element: &ResetElement,
    grid: &FrequencyGrid,
    max_harmonic: usize,
) -> Result<String> {
    let mut s = String::from("f_hz,n,re,im,mag_db,phase_deg\n");
    for &w in &grid.omega {
        let h = element.harmonics(w, max_harmonic)?;
        for (i, v) in h.iter().enumerate().step_by(2) {
            writeln!(
                s,
                "{:.10e},{},{:.10e},{:.10e},{:.10e},{:.10e}",
                hz(w),
                i + 1,
                v.re,
                v.im,
                db(v.norm()),
                v.arg().to_degrees()
            )
            .unwrap();
        }
    }
    Ok(s)
}

/// `exact_closed_loop.csv`: the exact periodic steady state of every loop with a reset
/// element ([`crate::closed_loop::steady_state::closed_loop_exact_chain`]), in parallel:
/// `controller,kappa,f_hz,s1_abs,peak_e_over_a,t1_abs,peak_y_over_a`; empty fields where the
/// steady state has more than two resets per period (the method refuses those).
pub fn exact_closed_loop_csv(
    loops: &[NamedLoop],
    kappas: &[f64],
    grid: &FrequencyGrid,
    settings: &HarmonicSettings,
) -> Result<String> {
    use rayon::prelude::*;
    let mut s = String::from("controller,kappa,f_hz,s1_abs,peak_e_over_a,t1_abs,peak_y_over_a\n");
    for l in loops
        .iter()
        .filter(|l| matches!(l.chain.split_at_reset(), Ok(Some(_))))
    {
        for &k in kappas {
            let rows: Vec<String> = grid
                .omega
                .par_iter()
                .map(|&w| {
                    match crate::closed_loop::steady_state::closed_loop_exact_chain(
                        &l.chain,
                        l.kp * k,
                        w,
                        settings,
                    ) {
                        Ok(p) => format!(
                            "{},{k},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}",
                            l.name,
                            hz(w),
                            p.s1.norm(),
                            p.sinf_abs,
                            p.t1.norm(),
                            p.tinf_abs
                        ),
                        Err(_) => format!("{},{k},{:.10e},,,,", l.name, hz(w)),
                    }
                })
                .collect();
            for r in rows {
                s.push_str(&r);
                s.push('\n');
            }
        }
    }
    Ok(s)
}
