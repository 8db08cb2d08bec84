//! `resetshape-fuzz --target NAME --seconds S --seed N`: runs one target (or `all`, or
//! `known`: the listed findings) against the built binary and prints every finding with
//! its reproducer. Exit 1 when something was found.

use resetshape_fuzz::{describe, fuzz, known, repo_root, run_case, runner, Corpus, Hit, TARGETS};
use std::path::PathBuf;
use std::time::Duration;

fn usage() -> ! {
    eprintln!(
        "usage: resetshape-fuzz [--target config|flags|model|data|output|all|known] [--seconds S] \
         [--inputs N] [--seed N] [--case I] [--bin PATH] [--save DIR] [--timeout S] [--quiet]"
    );
    std::process::exit(2)
}

fn main() {
    let mut target = "all".to_string();
    let mut seconds = 60.0;
    let mut inputs = u64::MAX;
    let mut seed = 1u64;
    let mut case: Option<u64> = None;
    let mut bin = repo_root().join("target/release/resetshape");
    let mut save: Option<PathBuf> = None;
    let mut timeout = 20.0;
    let mut quiet = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| usage());
        match a.as_str() {
            "--target" => target = val(),
            "--seconds" => seconds = val().parse().unwrap_or_else(|_| usage()),
            "--inputs" => inputs = val().parse().unwrap_or_else(|_| usage()),
            "--seed" => seed = val().parse().unwrap_or_else(|_| usage()),
            "--case" => case = Some(val().parse().unwrap_or_else(|_| usage())),
            "--bin" => bin = PathBuf::from(val()),
            "--save" => save = Some(PathBuf::from(val())),
            "--timeout" => timeout = val().parse().unwrap_or_else(|_| usage()),
            "--quiet" => quiet = true,
            _ => usage(),
        }
    }
    if !bin.exists() {
        eprintln!(
            "{} not found: build it (cargo build --release) or pass --bin",
            bin.display()
        );
        std::process::exit(2);
    }
    let mut r = runner(&bin);
    r.timeout = Duration::from_secs_f64(timeout);
    r.slow = Duration::from_secs_f64(timeout / 2.0);
    let corpus = Corpus::load(&repo_root(), &bin);
    let mut found = 0usize;
    let save_hit = |t: &str, h: &Hit| {
        if let Some(dir) = &save {
            let d = dir.join(format!("{t}-{seed}-{}", h.index));
            let _ = std::fs::create_dir_all(&d);
            resetshape_fuzz::run::lay_out(&d, &h.case.entries);
            let _ = std::fs::write(
                d.join("REPRODUCE.txt"),
                format!(
                    "{}\n# {}\n{}",
                    h.case.command(),
                    h.case.label,
                    describe(t, seed, h)
                ),
            );
        }
    };
    if target == "known" {
        for (i, k) in known::cases(&corpus).into_iter().enumerate() {
            let out = run_case(&r, &k);
            let status = if out.findings.is_empty() {
                "fixed"
            } else {
                "FOUND"
            };
            println!("{status:5} {}", k.label);
            if !out.findings.is_empty() {
                found += 1;
                let h = Hit {
                    index: i as u64,
                    case: k,
                    outcome: out,
                };
                print!("{}", describe("known", 0, &h));
                save_hit("known", &h);
            }
        }
        std::process::exit(i32::from(found > 0));
    }
    let targets: Vec<&str> = if target == "all" {
        TARGETS.to_vec()
    } else if TARGETS.contains(&target.as_str()) {
        vec![target.as_str()]
    } else {
        usage()
    };
    let (first, inputs) = match case {
        Some(i) => (i, 1),
        None => (0, inputs),
    };
    let budget = Duration::from_secs_f64(seconds / targets.len() as f64);
    let mut summary = Vec::new();
    for t in targets {
        let rep = fuzz(&r, &corpus, t, seed, first, inputs, budget, |i, c, o| {
            if !quiet {
                eprintln!(
                    "{t} {i}: exit {:?} {:.2} s {}{}",
                    o.code,
                    o.elapsed.as_secs_f64(),
                    c.label,
                    if o.findings.is_empty() {
                        ""
                    } else {
                        "  <-- FINDING"
                    }
                );
            }
        });
        for h in &rep.hits {
            print!("{}", describe(t, seed, h));
            save_hit(t, h);
        }
        found += rep.hits.len();
        summary.push(format!(
            "{t}: {} inputs in {:.0} s ({} accepted, {} refused cleanly), {} with findings",
            rep.tried,
            rep.elapsed.as_secs_f64(),
            rep.succeeded,
            rep.failed_cleanly,
            rep.hits.len()
        ));
    }
    for s in summary {
        println!("{s}");
    }
    std::process::exit(i32::from(found > 0));
}
