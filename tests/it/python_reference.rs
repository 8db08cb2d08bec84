//! Margins and cross-overs against python-control's `control.margin` (independent
//! implementation: polynomial root finding), on loops other than the paper's.

use crate::common;

use resetshape::closed_loop::block::{Block, Chain};
use resetshape::closed_loop::margins::SampledResponse;
use resetshape::lti::frequency::FrequencyGrid;
use resetshape::lti::transfer_function::TransferFunction;
use serde_json::json;

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn crossovers_and_phase_margins_match_python_control() {
    let loops: Vec<(Vec<f64>, Vec<f64>)> = vec![
        // K(s+2)/(s²(s+10)): double integrator with a lead zero.
        (vec![30.0, 60.0], vec![1.0, 10.0, 0.0, 0.0]),
        // Third-order lag with an integrator.
        (vec![8.0], vec![1.0, 3.0, 3.0, 1.0, 0.0]),
        // Lightly damped resonance behind a PI.
        (vec![50.0, 500.0], vec![1.0, 0.4, 100.0, 0.0]),
        // Paper-like scaling: integrator, pole at 1 kHz.
        (vec![2.0e6], vec![1.0, 6283.0, 0.0]),
    ];
    let input = json!({"loops": loops.iter().map(|(n, d)| json!({"num": n, "den": d})).collect::<Vec<_>>()});
    let reference = common::run_reference("margins.py", &input);
    let grid = FrequencyGrid::log_hz(1e-3, 1e6, 4000).unwrap();
    for (i, (num, den)) in loops.iter().enumerate() {
        let chain = Chain::new(vec![Block::rational(
            "L",
            TransferFunction::new("L", num, den).unwrap(),
        )]);
        let resp = SampledResponse::new(&chain, &grid).unwrap();
        let x = resp.gain_crossovers(&chain, 1.0).unwrap();
        let r = &reference["results"][i];
        let (wcp, pm) = (r["wcp"].as_f64().unwrap(), r["pm_deg"].as_f64().unwrap());
        assert_eq!(x.len(), 1, "loop {i}: one cross-over expected, got {x:?}");
        // Tolerances: 1e-7 relative in ω (python-control's root polishing), 1e-6 deg.
        assert!(
            (x[0].omega / wcp - 1.0).abs() < 1e-7,
            "loop {i}: ω {} vs {wcp}",
            x[0].omega
        );
        assert!(
            (x[0].pm_deg - pm).abs() < 1e-6,
            "loop {i}: PM {} vs {pm}",
            x[0].pm_deg
        );
    }
}
