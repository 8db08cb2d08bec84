//! Profile of the designer's page stage, part by part (the CPU time of each with
//! RAYON_NUM_THREADS=1).
use std::time::Instant;

use resetshape::progress::NoProgress;
use resetshape_app::design::{assess, design_with, Scope};
use resetshape_app::report::design_report::{frequency_figures, page_figures};
use resetshape_app::serve::designer::{page_time_responses, Session};

fn time<T>(name: &str, n: usize, mut f: impl FnMut() -> T) {
    let mut v = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        std::hint::black_box(f());
        v.push(t.elapsed().as_secs_f64() * 1e3);
    }
    v.sort_by(f64::total_cmp);
    eprintln!("{name:40} median {:8.2} ms  min {:8.2}", v[n / 2], v[0]);
}

fn main() {
    let session = Session::new(None).unwrap();
    let text = session.start_text(&NoProgress).unwrap();
    let (cfg, problem) = session.load(&text).unwrap();
    let n = 11;
    time("load", n, || session.load(&text).unwrap());
    time("design Loops", n, || {
        design_with(&problem, Scope::Loops, &NoProgress).unwrap()
    });
    let r = design_with(&problem, Scope::Loops, &NoProgress).unwrap();
    time("assess (verdicts)", n, || {
        let mut a = r.clone();
        assess(&problem, &mut a).unwrap();
        a
    });
    time("time responses", n, || {
        page_time_responses(&problem, &r).unwrap()
    });
    time("frequency figures", n, || {
        frequency_figures(&cfg, &problem, &r, 300).unwrap()
    });
    time("page figures (freq + two resets)", n, || {
        page_figures(&cfg, &problem, &r, 300).unwrap()
    });
}
