//! `design --save-config FILE`: the design as a fixed configuration. The user's TOML is
//! kept (its comments and layout too, edited with `toml_edit`); only `[cglp]` is replaced
//! by `mode = "fixed"` with every parameter the design chose (`fr_hz`, `ff_hz`, `gamma`,
//! `alpha`, `kp`, the trigger filter `shaping_f_zero_hz` / `shaping_f_pole_hz`), written to
//! the last bit, and a comment block with the tuning's settings and result. Every command
//! on the saved file builds the same loop without tuning: the fixed path with a given `kp`
//! evaluates the same chain on the same grid as the tuner's final analysis (Proposition 1
//! ends with the same κ sweep at its `KP`), so the numbers are bit-identical.
//!
//! Relative paths (an FRF, loops, a reference table) are rewritten relative to the saved
//! file's folder, so that they still name the same files.

use std::path::{Component, Path, PathBuf};

use resetshape::error::{Error, Result};
use toml_edit::{DocumentMut, Item, Table, Value};

use crate::config::{CglpRequest, Problem};
use crate::design::{CglpDesign, DesignReport, ResetDesign};

/// The configuration `text` (read from `origin`, relative paths against `base_dir`) with
/// the design `report` of its `problem` fixed, to be saved in the folder `dest_dir`.
///
/// # Errors
/// [`Error::Config`] when `text` is not TOML (it parsed once already, so only a changed
/// file does this).
pub fn fixed_config(
    text: &str,
    origin: &str,
    base_dir: &Path,
    dest_dir: &Path,
    problem: &Problem,
    report: &DesignReport,
) -> Result<String> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
    rebase_paths(&mut doc, base_dir, dest_dir);
    if let Some(proposal) = &problem.proposal {
        write_proposal(&mut doc, proposal)?;
    }
    match (report.cglp.as_ref(), report.reset.as_ref()) {
        (Some(d), _) => {
            let for_target = report
                .implementation
                .as_ref()
                .and_then(|i| i.cglp.as_ref())
                .and_then(|c| c.tuned_for_target.as_ref());
            fix_cglp(&mut doc, origin, problem, d, for_target)
        }
        (None, Some(r)) => fix_reset(&mut doc, origin, problem, r)?,
        (None, None) => {
            let note = format!(
                "# Saved by `resetshape design --save-config` from {origin}: no [cglp], nothing \
                 tuned\n# (the linear design's KP is Proposition 1's, recomputed by every command).\n"
            );
            prepend(&mut doc, &note);
        }
    }
    Ok(doc.to_string())
}

/// The proposed controller (a configuration without `[[linear]]` blocks) written as
/// `[[linear]]` blocks, so that the saved file no longer depends on the proposal's rules.
fn write_proposal(
    doc: &mut DocumentMut,
    proposal: &resetshape::design::proposal::Proposal,
) -> Result<()> {
    #[derive(serde::Serialize)]
    struct Linear {
        linear: Vec<crate::config::BlockSpec>,
    }
    let text = toml::to_string(&Linear {
        linear: crate::design::proposed_specs(proposal),
    })
    .map_err(|e| Error::Config {
        path: "--save-config".into(),
        message: format!("the proposed controller does not serialise: {e}"),
    })?;
    let blocks: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| Error::Config {
            path: "--save-config".into(),
            message: e.to_string(),
        })?;
    doc.remove("linear");
    // After every table of the file (the first one carries the comment), so that they do
    // not interleave with the tables the user wrote.
    let last = doc
        .iter()
        .filter_map(|(_, i)| last_position(i))
        .max()
        .unwrap_or(0);
    if let Some(mut item) = blocks.get("linear").cloned() {
        if let Some(tables) = item.as_array_of_tables_mut() {
            for (i, t) in tables.iter_mut().enumerate() {
                t.set_position(Some(last + 1 + i as isize));
            }
            if let Some(first) = tables.iter_mut().next() {
                first.decor_mut().set_prefix(
                    "\n# Proposed by resetshape from the plant (no [[linear]] blocks were \
                     given; rules: docs/method.md §3.1).\n",
                );
            }
        }
        doc.insert("linear", item);
    }
    Ok(())
}

/// Puts `comment` before the first line of `doc`.
fn prepend(doc: &mut DocumentMut, comment: &str) {
    let first = doc
        .iter()
        .next()
        .map(|(k, _)| k.to_string())
        .unwrap_or_default();
    let old = match doc.get(&first) {
        Some(Item::Table(t)) => t.decor().prefix().and_then(|p| p.as_str()).unwrap_or(""),
        _ => "",
    }
    .to_string();
    if let Some(Item::Table(t)) = doc.get_mut(&first) {
        t.decor_mut().set_prefix(format!("{comment}{old}"));
    }
}

/// The largest document position of any table of `item` (the last table written).
fn last_position(item: &Item) -> Option<isize> {
    match item {
        Item::Table(t) => t
            .iter()
            .filter_map(|(_, i)| last_position(i))
            .chain(t.position())
            .max(),
        Item::ArrayOfTables(a) => a
            .iter()
            .flat_map(|t| {
                t.iter()
                    .filter_map(|(_, i)| last_position(i))
                    .chain(t.position())
            })
            .max(),
        _ => None,
    }
}

fn fix_cglp(
    doc: &mut DocumentMut,
    origin: &str,
    problem: &Problem,
    d: &CglpDesign,
    tuned_for_target: Option<&resetshape::design::cglp::Cglp>,
) {
    let c = &d.params;
    let kappa_max = problem.requirements.kappa_max();
    let mut lines = vec![
        format!("# Saved by `resetshape design --save-config` from {origin}:"),
        "# the CgLp the design chose, fixed, so that every command on this file uses it".into(),
        "# without tuning (the values to the last bit).".into(),
    ];
    match &problem.cglp {
        Some(CglpRequest::Optimize(s)) => {
            lines.push(format!(
                "# The tuning (mode = \"optimize\"): method {}, objective {},\n#   γ ≥ {}, fr > {}·ff, \
                 ff in [{}, {}] Hz",
                name_of(&s.method()),
                name_of(&s.objective()),
                s.gamma_min(),
                s.nu(),
                s.ff_min_hz(),
                s.ff_max_hz()
            ));
            if let Some(n) = s.nonlinearity() {
                lines.push(format!(
                    "#   |𝓛3|/|𝓛1| ≤ {} dB below {}",
                    n.max_h3_to_h1_db,
                    n.below_hz
                        .map(|f| format!("{f} Hz"))
                        .unwrap_or_else(|| "fc(κ̄)".into())
                ));
            }
            if let Some(a) = s.accuracy() {
                for (name, v) in [
                    ("prediction error", a.df_error_max_pct),
                    ("step overshoot", a.overshoot_max_pct),
                ] {
                    if let Some(v) = v {
                        lines.push(format!("#   {name} ≤ {v} %"));
                    }
                }
            }
            if let Some(sh) = s.shaping() {
                let resets = match sh.resets_f_min_hz {
                    Some(f) => format!("two resets per period from {f} Hz up to fc(1)"),
                    None => "no reset count required".into(),
                };
                lines.push(format!(
                    "#   trigger filter: a lead, zero in [{}, {}] Hz, pole/zero ≤ {},\n#   {resets}",
                    sh.f_min_hz, sh.f_max_hz, sh.ratio_max
                ));
            }
        }
        _ => lines.push(format!(
            "# The configured CgLp (mode = \"fixed\"), α and KP filled in (KP from {}).",
            d.kp_from
        )),
    }
    let w = &d.sweep;
    lines.push(format!(
        "# Its result: fc(1) {:.2} Hz, fc(κ̄) {:.2} Hz, PM over κ ∈ [1, {}] {:.2} .. {:.2} \
         deg,\n#   KP {:.5}{}",
        w.fc_hz.nominal,
        w.fc_hz.worst,
        kappa_max,
        w.pm_deg_min_over_kappa,
        w.pm_deg_max_over_kappa,
        w.kp,
        d.evaluations
            .map(|n| format!(", {n} evaluations"))
            .unwrap_or_default()
    ));
    if let Some(a) = d.active_constraints.as_ref().filter(|a| !a.is_empty()) {
        lines.push("#   active constraints:".into());
        lines.extend(a.iter().map(|c| format!("#     {c}")));
    }
    if problem.for_target {
        lines.push(KP_FOR_TARGET_NOTE.into());
    }
    if let Some(t) = tuned_for_target {
        lines.push(format!(
            "# Not kept: the tuning again on the target's sampled loop (fr {:.1} Hz, ff {:.1} Hz, \
             γ {:.3}):\n#   this file's target runs the CgLp below; keep mode = \"optimize\" to \
             tune for the target.",
            t.fr_hz(),
            t.ff_hz(),
            t.gamma()
        ));
    }
    let comment = format!("\n{}\n", lines.join("\n"));

    let mut t = Table::new();
    let mut put = |key: &str, v: Value, note: &str| {
        let mut v = v;
        if !note.is_empty() {
            v.decor_mut().set_suffix(format!("  # {note}"));
        }
        t.insert(key, Item::Value(v));
    };
    put("mode", "fixed".into(), "fixed by --save-config");
    put("fr_hz", c.fr_hz().into(), "FORE corner (Hz)");
    put("ff_hz", c.ff_hz().into(), "lead pole (Hz)");
    put("gamma", c.gamma().into(), "reset factor");
    put("alpha", c.alpha().into(), "the lead's zero at alpha·fr_hz");
    if !problem.for_target {
        put("kp", w.kp.into(), "loop gain");
    }
    if let Some(s) = c.shaping() {
        put(
            "shaping_f_zero_hz",
            s.f_zero_hz.into(),
            "trigger filter C_s: zero (Hz)",
        );
        put(
            "shaping_f_pole_hz",
            s.f_pole_hz.into(),
            "trigger filter C_s: pole (Hz)",
        );
    }
    t.decor_mut().set_prefix(comment);
    t.decor_mut().set_suffix("");
    // Comments after the last key of a last [cglp] belong to it: they go with its keys.
    let last = doc.iter().filter_map(|(_, i)| last_position(i)).max();
    let old_position = match doc.get("cglp") {
        Some(Item::Table(old)) => Some(old.position()),
        _ => None,
    };
    match old_position {
        Some(position) => {
            if position.is_some() && position == last {
                doc.set_trailing("");
            }
            t.set_position(position);
            *doc.get_mut("cglp").expect("present") = Item::Table(t);
        }
        None => {
            doc.remove("cglp");
            doc.insert("cglp", Item::Table(t));
        }
    }
}

/// Why a configuration with `[implementation]` is saved without `kp`: a given `kp` would
/// also be the target's, and the target's loop (sampled, with its delay) needs its own.
const KP_FOR_TARGET_NOTE: &str = "# kp is not written: with [implementation], Proposition 1 takes \
     KP on the target's sampled loop\n# (and on the SIDF loop for the continuous design); every \
     command recomputes both, to the same values.";

/// The `[reset]` loop's KP written into `[reset] kp` (the rest of the section as the user
/// wrote it), with a comment block saying where it came from. With a given `kp` the design
/// sweeps κ at it, as Proposition 1 ends, so the saved file gives the same numbers.
fn fix_reset(
    doc: &mut DocumentMut,
    origin: &str,
    problem: &Problem,
    r: &ResetDesign,
) -> Result<()> {
    let w = &r.sweep;
    let result = format!(
        "# Its result: fc(1) {:.2} Hz, fc(κ̄) {:.2} Hz, PM over κ ∈ [1, {}] {:.2} .. {:.2} deg, \
         KP {:.5} (from {})\n",
        w.fc_hz.nominal,
        w.fc_hz.worst,
        problem.requirements.kappa_max(),
        w.pm_deg_min_over_kappa,
        w.pm_deg_max_over_kappa,
        w.kp,
        r.kp_from,
    );
    if problem.for_target {
        // Nothing to fix: KP is Proposition 1's on both loops.
        let note = format!(
            "# Saved by `resetshape design --save-config` from {origin}: the [reset] loop as \
             configured.\n{result}{KP_FOR_TARGET_NOTE}\n"
        );
        prepend(doc, &note);
        return Ok(());
    }
    let note = format!(
        "# Saved by `resetshape design --save-config` from {origin}: the [reset] loop's KP\n\
         # fixed in `[reset] kp`, so that every command on this file uses it (the value \
         to the last bit).\n{result}"
    );
    let section = doc
        .get_mut("reset")
        .and_then(Item::as_table_like_mut)
        .ok_or_else(|| Error::Config {
            path: origin.to_string(),
            message: "the [reset] section is missing from the file it was designed from".into(),
        })?;
    let mut kp = Value::from(w.kp);
    kp.decor_mut()
        .set_suffix("  # loop gain, fixed by --save-config");
    section.insert("kp", Item::Value(kp));
    // A comment of the source saying why `kp` is absent (`# kp omitted: …`) sits in the
    // leading decor of the next table under [reset]; the key now exists, so it goes.
    for (_, item) in section.iter_mut() {
        let tables: Vec<&mut Table> = match item {
            Item::Table(t) => vec![t],
            Item::ArrayOfTables(a) => a.iter_mut().collect(),
            _ => Vec::new(),
        };
        for t in tables {
            drop_comment_lines_about(t, "kp");
        }
    }
    prepend(doc, &note);
    Ok(())
}

/// Removes from `t`'s leading decor the comment lines that begin with `# key` followed by
/// a space or a colon.
fn drop_comment_lines_about(t: &mut Table, key: &str) {
    let Some(prefix) = t
        .decor()
        .prefix()
        .and_then(|p| p.as_str())
        .map(str::to_string)
    else {
        return;
    };
    let about = |line: &str| {
        line.trim_start()
            .strip_prefix('#')
            .map(str::trim_start)
            .and_then(|rest| rest.strip_prefix(key))
            .is_some_and(|rest| rest.starts_with([' ', ':']))
    };
    let kept: String = prefix
        .split_inclusive('\n')
        .filter(|line| !about(line))
        .collect();
    if kept != prefix {
        t.decor_mut().set_prefix(kept);
    }
}

/// The TOML name of a choice (`exact`, `fc_nominal`).
fn name_of<T: serde::Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => "?".into(),
    }
}

/// Rewrites the relative paths of `doc` (read from `base_dir`) for a file in `dest_dir`.
fn rebase_paths(doc: &mut DocumentMut, base_dir: &Path, dest_dir: &Path) {
    let (Ok(base), Ok(dest)) = (base_dir.canonicalize(), dest_dir.canonicalize()) else {
        return;
    };
    if base == dest {
        return;
    }
    // `TableLike::get_mut` only looks (`Item::get_mut` would create what is missing).
    // One path value, relative to `base`, made relative to `dest`.
    let moved = |old: &mut Value| {
        let Some(p) = old.as_str().map(PathBuf::from) else {
            return;
        };
        if p.is_absolute() {
            return;
        }
        let target = base.join(&p);
        let target = target.canonicalize().unwrap_or(target);
        let rel = relative(&target, &dest).unwrap_or(target);
        let decor = old.decor().clone();
        let mut new = Value::from(rel.to_string_lossy().as_ref());
        *new.decor_mut() = decor;
        *old = new;
    };
    let fix = |item: &mut Item, key: &str| {
        let Some(v) = item.as_table_like_mut().and_then(|t| t.get_mut(key)) else {
            return;
        };
        match v {
            Item::Value(Value::Array(a)) => a.iter_mut().for_each(moved),
            Item::Value(old) => moved(old),
            _ => {}
        }
    };
    let root = doc.as_table_mut();
    // An FRF block's file: `path` (`csv` its alias), a set's `paths`.
    let frf_keys = ["csv", "path", "paths"];
    if let Some(plant) = root.get_mut("plant") {
        frf_keys.iter().for_each(|k| fix(plant, k));
    }
    if let Some(u) = root.get_mut("uncertainty") {
        fix(u, "loops_csv");
    }
    if let Some(l) = root.get_mut("linear") {
        for_each_table(l, &mut |t| frf_keys.iter().for_each(|k| fix(t, k)));
    }
    if let Some(r) = root
        .get_mut("simulation")
        .and_then(Item::as_table_like_mut)
        .and_then(|s| s.get_mut("references"))
    {
        for_each_table(r, &mut |t| fix(t, "path"));
    }
}

/// Calls `f` on every table of a list of tables (`[[linear]]` or `linear = [{…}, …]`).
fn for_each_table(item: &mut Item, f: &mut dyn FnMut(&mut Item)) {
    match item {
        Item::ArrayOfTables(a) => {
            for t in a.iter_mut() {
                let mut it = Item::Table(std::mem::take(t));
                f(&mut it);
                if let Item::Table(back) = it {
                    *t = back;
                }
            }
        }
        Item::Value(Value::Array(a)) => {
            for v in a.iter_mut() {
                let mut it = Item::Value(std::mem::replace(v, Value::from(false)));
                f(&mut it);
                if let Item::Value(back) = it {
                    *v = back;
                }
            }
        }
        _ => {}
    }
}

/// `target` relative to the folder `from` (both absolute and canonical); `None` on another
/// root (a Windows drive).
fn relative(target: &Path, from: &Path) -> Option<PathBuf> {
    let t: Vec<Component> = target.components().collect();
    let f: Vec<Component> = from.components().collect();
    if t.first() != f.first() {
        return None;
    }
    let common = t.iter().zip(&f).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..f.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c.as_os_str());
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_climb_to_the_common_folder() {
        // Reference: the paths written out by hand.
        let r = |t: &str, f: &str| relative(Path::new(t), Path::new(f)).unwrap();
        assert_eq!(r("/a/data/x.csv", "/a/configs"), Path::new("../data/x.csv"));
        assert_eq!(r("/a/x.csv", "/a"), Path::new("x.csv"));
        assert_eq!(r("/x.csv", "/a/b"), Path::new("../../x.csv"));
    }
}
