//! The designer's jobs: the same jobs as the command line (design, tune, the report's
//! figures, export, save-config), run on the configuration text the page edits.
//!
//! The page never holds a second model of the configuration: it shows the fields
//! [`fields`] derives from the TOML document and the configuration reference
//! ([`crate::config_reference::keys`], which gives each key its unit and bound), and sends
//! back edits as `(key path, TOML literal)` pairs ([`apply_edits`]), so a key another
//! section gains appears in the page without a change here.
//!
//! Files: a configuration edited in the page may read only the files the configuration
//! named on the command line reads, and the files uploaded through the page
//! ([`Session::load`]); anything else is refused before a byte is read.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use serde::Serialize;
use toml_edit::{DocumentMut, Item, Table, Value};

use crate::block_spec::FrfSpec;
use crate::commands::{ConfigSource, ExportRequest, ExportedLoop};
use crate::config::{Config, Problem, P621_TOML};
use crate::config_reference::{keys, KeyDoc};
use crate::design::{assess, design, design_with, DesignReport, Scope, VERDICTS_CHECKS};
use crate::output::Text;
use crate::report::design_report::{
    build, frequency_figures, page_figures, time_response_figures, ConfigEcho,
};
use crate::report::figure::{render_svg, Figure};
use crate::serve::text::{key_numbers, two_resets_numbers, KeyNumber};
use crate::time_response::{compare_controllers_at, Cases, Comparison, Controller};
use resetshape::error::{invalid, Error, Result, Segment};
use resetshape::progress::{NoProgress, Progress};

/// Frequencies of the figures of the fast stage (the report draws 600).
pub const FAST_FIGURE_POINTS: usize = 300;

/// The configuration the server was started with and what it may read.
#[derive(Debug)]
pub struct Session {
    /// The configuration's path or `built-in p621`: names it in messages.
    pub origin: String,
    /// Relative paths of every edited configuration resolve here (the CONFIG's folder).
    pub base_dir: PathBuf,
    /// The CONFIG's text as given.
    pub text: String,
    /// `[cglp]` of the CONFIG when it tunes (`mode = "optimize"`): what Tune runs.
    tuner: Option<Table>,
    /// The files a configuration may read: those the CONFIG reads, and the uploads.
    allowed: Mutex<Vec<PathBuf>>,
    /// Where uploaded files are kept (created on the first upload, removed on drop).
    upload_dir: PathBuf,
    uploads: Mutex<usize>,
}

/// One input of the page: a key of the configuration with its unit and bound.
#[derive(Debug, Clone, Serialize)]
pub struct Field {
    /// The key's path, as errors name it (`linear[0].fi_hz`).
    pub path: String,
    /// The table heading it is shown under (`linear[0] (pi2)`).
    pub group: String,
    pub key: String,
    /// The value as a TOML literal; empty when the key is not set (its default applies).
    pub value: String,
    pub unit: String,
    pub bound: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub default: Option<String>,
    pub meaning: String,
}

/// A job's failure as the page shows it: the message and the key it concerns.
#[derive(Debug, Clone, Serialize)]
pub struct JobError {
    /// The typed field path (`cglp.gamma`) when the error names one.
    pub field: Option<String>,
    pub message: String,
}

impl From<Error> for JobError {
    fn from(e: Error) -> Self {
        let field = match &e {
            Error::InvalidParameter { field, .. } => Some(field.key()),
            // The parser's messages start with the key they concern: "`cglp.gamma`: …".
            Error::Config { message, .. } => message
                .strip_prefix('`')
                .and_then(|m| m.split_once('`'))
                .map(|(k, _)| k.to_string()),
            _ => None,
        };
        Self {
            field,
            message: e.to_string(),
        }
    }
}

/// A figure as the page draws it.
#[derive(Debug, Clone, Serialize)]
pub struct DrawnFigure {
    pub id: String,
    pub title: String,
    pub svg: String,
}

/// A table of the report (the stability verdicts, the time-domain table, Table 2).
#[derive(Debug, Clone, Serialize)]
pub struct DrawnTable {
    pub caption: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// What one stage of the update job returns.
#[derive(Debug, Clone, Serialize)]
pub struct Update {
    /// The configuration after the edits: the page's new text.
    pub toml: String,
    pub fields: Vec<Field>,
    pub numbers: Vec<KeyNumber>,
    pub figures: Vec<DrawnFigure>,
    pub tables: Vec<DrawnTable>,
    /// What `resetshape design` prints for this configuration (full stage only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub text: Option<String>,
    /// Time of the stage's parts one after the other, ms (their sum is the stage's).
    pub timing_ms: Vec<(String, f64)>,
    /// [`Stage::Page`]: the parts of its `verdicts ‖ time responses ‖ figures` step, ms,
    /// which run side by side (their sum exceeds that step's time).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub parallel_ms: Vec<(String, f64)>,
}

/// Which part of the update job to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The loops (as `simulate` and `export` design them), the key numbers and the
    /// frequency-domain figures.
    Fast,
    /// What the page shows after every change (issue 31's list): [`Stage::Fast`], the
    /// stability verdicts ([`Scope::Verdicts`]), the two-resets margin of the
    /// resets-per-period figure, and the exact step and sine responses of the reset loop
    /// at κ = 1 and κ̄ ([`page_kappas`]) with their overshoot and resets — the ≤ 50 ms
    /// update.
    Page,
    /// On request: everything `design --report` computes (the DF prediction — the exact
    /// steady state's peak error —, Theorem 1, every controller simulated, every figure
    /// and table of the report) and what `resetshape design` prints.
    Full,
}

impl Stage {
    /// The stage's name in the page's requests (`fast`, `page`, `full`).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Fast => "fast",
            Stage::Page => "page",
            Stage::Full => "full",
        }
    }
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

fn drawn(figures: &[Figure]) -> Result<Vec<DrawnFigure>> {
    use rayon::prelude::*;
    figures
        .par_iter()
        .map(|f| {
            Ok(DrawnFigure {
                id: f.id.clone(),
                title: f.title.clone(),
                svg: render_svg(f)?,
            })
        })
        .collect()
}

/// The κ of the page's time responses: 1 and κ̄ (the "at κ = 1 and κ̄").
pub fn page_kappas(problem: &Problem) -> Vec<f64> {
    vec![1.0, problem.requirements.kappa_max()]
}

/// The exact step and sine responses of the page: the reset loop of `report` (the CgLp,
/// else the `[reset]` loop) at [`page_kappas`], each reference of `[simulation]`, at its
/// `duration_s` and `dt_s`, so that overshoot and resets are those `resetshape simulate`
/// prints for that loop and κ. No DF check (the exact periodic orbit is the report's).
/// `None` without a reset loop or with a plant that cannot be simulated (measured data).
///
/// # Errors
/// As [`crate::time_response::compare_controllers`].
pub fn page_time_responses(problem: &Problem, report: &DesignReport) -> Result<Option<Comparison>> {
    let ctrls: Vec<Controller> = crate::time_response::controllers(problem, report)?
        .into_iter()
        .filter(|c| matches!(c.name, "cglp" | "reset"))
        .collect();
    if ctrls.is_empty() {
        return Ok(None);
    }
    let cases = Cases {
        kappas: page_kappas(problem),
        df_check: false,
    };
    match compare_controllers_at(problem, &ctrls, &problem.simulation, &cases, &NoProgress) {
        Ok(c) => Ok(Some(c)),
        // A plant without a state-space model (measured data) has no time responses.
        Err(Error::Model { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// What [`Stage::Page`] adds after the loops.
struct PageParts {
    numbers: Vec<KeyNumber>,
    figures: Vec<DrawnFigure>,
    timing: Vec<(String, f64)>,
    parallel: Vec<(String, f64)>,
}

/// [`Stage::Page`] after the loops (`report`, of [`Scope::Loops`]), three jobs side by
/// side: the verdicts ([`assess`], which completes `report` to [`Scope::Verdicts`]), the
/// exact time responses, and the frequency-domain figures; then the key numbers and SVG.
fn page(
    cfg: &Config,
    problem: &Problem,
    report: DesignReport,
    stale: &dyn Fn() -> bool,
) -> Result<Option<PageParts>> {
    let t = Instant::now();
    let ((verdicts, figures), times) = rayon::join(
        || {
            rayon::join(
                || {
                    timed(|| {
                        let mut assessed = report.clone();
                        assess(problem, &mut assessed)?;
                        Ok(assessed)
                    })
                },
                || timed(|| page_figures(cfg, problem, &report, FAST_FIGURE_POINTS)),
            )
        },
        || timed(|| page_time_responses(problem, &report)),
    );
    let mut timing = vec![("verdicts ‖ time responses ‖ figures".to_string(), ms(t))];
    let (assessed, verdicts_ms) = verdicts?;
    let (figs, figures_ms) = figures?;
    let (times, times_ms) = times?;
    let parallel = vec![
        ("verdicts".to_string(), verdicts_ms),
        ("figures".to_string(), figures_ms),
        ("time responses".to_string(), times_ms),
    ];
    if stale() {
        return Ok(None);
    }
    let t = Instant::now();
    let mut numbers = key_numbers(&assessed, times.as_ref(), VERDICTS_CHECKS.lmi);
    numbers.extend(two_resets_numbers(&assessed, figs.two_resets_margin_min));
    let mut figures = figs.figures;
    figures.extend(
        times
            .as_ref()
            .map(time_response_figures)
            .into_iter()
            .flatten(),
    );
    let figures = drawn(&figures)?;
    timing.push(("svg".into(), ms(t)));
    Ok(Some(PageParts {
        numbers,
        figures,
        timing,
        parallel,
    }))
}

/// `f`'s result and its time (ms).
fn timed<T>(f: impl FnOnce() -> Result<T>) -> Result<(T, f64)> {
    let t = Instant::now();
    f().map(|v| (v, ms(t)))
}

impl Session {
    /// The session of `config` (the built-in P-621 configuration when `None`).
    ///
    /// # Errors
    /// The configuration cannot be read or does not validate (as every command).
    pub fn new(config: Option<&Path>) -> Result<Self> {
        match config {
            Some(p) => Self::from_text(
                crate::files::read_text(p)?,
                p.display().to_string(),
                match p.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                    _ => PathBuf::from("."),
                },
            ),
            None => Self::from_text(P621_TOML.to_string(), "built-in p621".into(), ".".into()),
        }
    }

    /// The session of a configuration given as text (Python's `resetshape.serve`):
    /// `origin` names it in messages, its relative paths resolve against `base_dir`.
    ///
    /// # Errors
    /// The configuration does not validate (as every command).
    pub fn from_text(text: String, origin: String, base_dir: PathBuf) -> Result<Self> {
        let cfg = Config::from_toml(&text, &origin)?;
        cfg.problem_located(&base_dir, &text, &origin)?;
        let allowed = cfg
            .input_files(&base_dir)
            .iter()
            .map(|p| canonical(p))
            .collect();
        let doc = parse(&text, &origin)?;
        let tuner = doc
            .get("cglp")
            .and_then(Item::as_table)
            .filter(|t| t.get("mode").and_then(Item::as_str) == Some("optimize"))
            .cloned();
        let mut nonce = [0u8; 8];
        getrandom::fill(&mut nonce).map_err(|e| Error::Numerics(format!("no randomness: {e}")))?;
        let upload_dir = std::env::temp_dir().join(format!("resetshape-serve-{}", hex(&nonce)));
        Ok(Self {
            origin,
            base_dir,
            text,
            tuner,
            allowed: Mutex::new(allowed),
            upload_dir,
            uploads: Mutex::new(0),
        })
    }

    /// The configuration and problem of `text`, refusing any file it would read that was
    /// neither read by the CONFIG nor uploaded.
    ///
    /// # Errors
    /// As every command's loading, and such a file.
    pub fn load(&self, text: &str) -> Result<(Config, Problem)> {
        let cfg = Config::from_toml(text, &self.origin)?;
        let allowed = self.allowed.lock().map_err(|_| poisoned())?.clone();
        for p in cfg.input_files(&self.base_dir) {
            if !allowed.contains(&canonical(&p)) {
                return Err(Error::Config {
                    path: self.origin.clone(),
                    message: format!(
                        "reads `{}`, which is neither a file of the configuration named on the \
                         command line nor uploaded through the page (upload it with Load)",
                        p.display()
                    ),
                });
            }
        }
        let problem = cfg.problem_located(&self.base_dir, text, &self.origin)?;
        Ok((cfg, problem))
    }

    /// The text the page starts from: the CONFIG, with a tuned `[cglp]` fixed to the
    /// tuner's result (as `design --save-config` writes it), so that every CgLp parameter
    /// is an input.
    ///
    /// # Errors
    /// As [`Session::load`] and the design.
    pub fn start_text(&self, progress: &dyn Progress) -> Result<String> {
        if self.tuner.is_some() {
            self.fixed(&self.text, progress)
        } else {
            Ok(self.text.clone())
        }
    }

    /// The configuration `text` with its design fixed ([`crate::fixed_config`]): what
    /// Save downloads, loadable by every command.
    ///
    /// # Errors
    /// As [`Session::load`] and the design.
    pub fn fixed(&self, text: &str, progress: &dyn Progress) -> Result<String> {
        let (_, problem) = self.load(text)?;
        let report = design_with(&problem, Scope::Loops, progress)?;
        crate::fixed_config::fixed_config(
            text,
            &self.origin,
            &self.base_dir,
            &self.base_dir,
            &problem,
            &report,
        )
    }

    /// Tune: `[cglp]` replaced by the CONFIG's tuner (its `mode = "optimize"` table, else
    /// the exact tuner with its defaults), tuned, and fixed to the result.
    ///
    /// # Errors
    /// As [`Session::fixed`]; the tuner finds no design.
    pub fn tune(&self, text: &str, progress: &dyn Progress) -> Result<String> {
        let mut doc = parse(text, &self.origin)?;
        let tuner = self.tuner.clone().unwrap_or_else(|| {
            let mut t = Table::new();
            t.insert("mode", toml_edit::value("optimize"));
            t
        });
        doc.insert("cglp", Item::Table(tuner));
        self.fixed(&doc.to_string(), progress)
    }

    /// One stage of the update job for `text`. `stale` is asked between the parts of the
    /// job: when it answers true (a newer change arrived), the job stops with `None`.
    ///
    /// # Errors
    /// As [`Session::load`], the design and the report.
    pub fn update(
        &self,
        text: &str,
        stage: Stage,
        stale: &dyn Fn() -> bool,
        progress: &dyn Progress,
    ) -> Result<Option<Update>> {
        let mut timing = Vec::new();
        let t = Instant::now();
        let (cfg, problem) = self.load(text)?;
        let fields = fields(text, &self.origin)?;
        timing.push(("load".into(), ms(t)));
        if stale() {
            return Ok(None);
        }
        let t = Instant::now();
        let report = match stage {
            Stage::Fast | Stage::Page => design_with(&problem, Scope::Loops, progress)?,
            Stage::Full => design(&problem, progress)?,
        };
        timing.push(("design".into(), ms(t)));
        if stale() {
            return Ok(None);
        }
        if stage == Stage::Page {
            let Some(page) = page(&cfg, &problem, report, stale)? else {
                return Ok(None);
            };
            timing.extend(page.timing);
            return Ok(Some(Update {
                toml: text.to_string(),
                fields,
                numbers: page.numbers,
                figures: page.figures,
                tables: Vec::new(),
                text: None,
                timing_ms: timing,
                parallel_ms: page.parallel,
            }));
        }
        let t = Instant::now();
        let numbers = key_numbers(&report, None, true);
        let (figures, tables, printed) = match stage {
            Stage::Fast | Stage::Page => (
                frequency_figures(&cfg, &problem, &report, FAST_FIGURE_POINTS)?,
                Vec::new(),
                None,
            ),
            Stage::Full => {
                let rep = build(
                    &cfg,
                    &problem,
                    &report,
                    None,
                    &ConfigEcho {
                        origin: &self.origin,
                        text,
                    },
                )?;
                let mut figures = Vec::new();
                let mut tables = Vec::new();
                for s in rep.sections {
                    figures.extend(s.figures);
                    tables.extend(s.tables.into_iter().map(|t| DrawnTable {
                        caption: t.caption,
                        header: t.header,
                        rows: t.rows,
                    }));
                }
                (figures, tables, Some(crate::text::design_text(&report)))
            }
        };
        timing.push(("figures".into(), ms(t)));
        if stale() {
            return Ok(None);
        }
        let t = Instant::now();
        let figures = drawn(&figures)?;
        timing.push(("svg".into(), ms(t)));
        Ok(Some(Update {
            toml: text.to_string(),
            fields,
            numbers,
            figures,
            tables,
            text: printed,
            timing_ms: timing,
            parallel_ms: Vec::new(),
        }))
    }

    /// Export: the shown design's controller discretised at `fs_hz`, as the files
    /// `resetshape export` writes (C, Rust, JSON), by name and content. They are written
    /// to a private folder the session removes at once.
    ///
    /// # Errors
    /// As `resetshape export` (its flags named as the page's inputs).
    pub fn export(
        &self,
        text: &str,
        fs_hz: f64,
        controller: ExportedLoop,
        progress: &dyn Progress,
    ) -> Result<Vec<(String, String)>> {
        // Refuses unnamed files before the export job reads them.
        self.load(text)?;
        let n = self.next_upload()?;
        let dir = self.upload_dir.join(format!("export-{n}"));
        let request = ExportRequest {
            config: None,
            out_dir: &dir,
            fs_hz: Some(fs_hz),
            discretisation: None,
            prewarp_hz: None,
            controller,
            formats: None,
            precision: ExportRequest::DEFAULT_PRECISION,
            prefix: ExportRequest::DEFAULT_PREFIX,
            safe_output: None,
            reset_band: ExportRequest::DEFAULT_RESET_BAND,
            pm_tolerance_deg: ExportRequest::DEFAULT_PM_TOLERANCE_DEG,
            // The page shows a refusal as the export's error, like the command line.
            allow_outside_band: false,
            text: Text::Returned,
        };
        let source = ConfigSource::Text {
            text,
            origin: &self.origin,
            base_dir: &self.base_dir,
        };
        let outcome = crate::commands::run_export_from(&request, &source, progress);
        let files = outcome.map(|o| {
            let mut v = Vec::new();
            for p in &o.files {
                if let (Some(name), Ok(content)) = (p.file_name(), std::fs::read_to_string(p)) {
                    v.push((name.to_string_lossy().into_owned(), content));
                }
            }
            v
        });
        let _ = std::fs::remove_dir_all(&dir);
        files
    }

    /// Load: an uploaded file. A TOML file replaces the configuration (its relative paths
    /// resolve against the CONFIG's folder); any other file is a measured FRF, read by the
    /// importer ([`resetshape::lti::frf_import::import`]: every format `[plant] kind =
    /// "frf"` reads — any column order, Hz or rad/s, re/im or magnitude and phase, a
    /// coherence column, `.frd` files, a decimal comma with the plant's `decimal`), and
    /// becomes the plant of `text`: `kind = "frf"`, or `kind = "frf_set"` for a file whose
    /// `set` column holds several members. The current plant's `columns`, `decimal` and
    /// `min_coherence` apply when it is an FRF (so a headerless file is read once its
    /// `columns` are set). Returns the new text and the importer's summary lines.
    ///
    /// # Errors
    /// An upload that is not a configuration, or a file the importer refuses (its message
    /// names the line).
    pub fn upload(&self, name: &str, content: &str, text: &str) -> Result<(String, Vec<String>)> {
        if name.ends_with(".toml") {
            self.load(content)?;
            return Ok((content.to_string(), Vec::new()));
        }
        let mut doc = parse(text, &self.origin)?;
        let previous = doc.get("plant").and_then(Item::as_table).filter(|t| {
            matches!(
                t.get("kind").and_then(Item::as_str),
                Some("frf" | "frf_set")
            )
        });
        // The importer's keys the plant keeps, checked as an FRF block's.
        let mut kept = Table::new();
        for key in ["columns", "decimal", "min_coherence"] {
            if let Some(item) = previous.and_then(|t| t.get(key)) {
                kept.insert(key, item.clone());
            }
        }
        let mut spec = kept.clone();
        spec.insert("path", toml_edit::value(name));
        let spec: FrfSpec = toml::from_str(&spec.to_string()).map_err(|e| Error::Config {
            path: self.origin.clone(),
            message: format!("`plant`: {}", e.message()),
        })?;
        let options = spec.import_options().map_err(|e| e.within("plant"))?;
        // The importer's verdict before the configuration is touched; a file of several
        // members (a `set` column) is a set, each member one plant instance.
        let members = resetshape::lti::frf_import::import(content, name, &options)?.len();
        let n = self.next_upload()?;
        std::fs::create_dir_all(&self.upload_dir).map_err(|source| Error::Io {
            path: self.upload_dir.display().to_string(),
            source,
        })?;
        // The extension is kept: the importer reads a `.frd` file by its convention.
        let path = self
            .upload_dir
            .join(format!("upload-{n}.{}", upload_extension(name)));
        std::fs::write(&path, content).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        self.allowed
            .lock()
            .map_err(|_| poisoned())?
            .push(canonical(&path));
        let mut plant = Table::new();
        plant.insert("kind", toml_edit::value("frf"));
        let path_text = path.display().to_string();
        if members > 1 {
            plant.insert("kind", toml_edit::value("frf_set"));
            let mut paths = toml_edit::Array::new();
            paths.push(path_text);
            plant.insert("paths", toml_edit::value(paths));
        } else {
            plant.insert("path", toml_edit::value(path_text));
        }
        for (key, item) in kept.iter() {
            plant.insert(key, item.clone());
        }
        doc.insert("plant", Item::Table(plant));
        let edited = doc.to_string();
        let (_, problem) = self.load(&edited)?;
        let summaries = problem
            .measured
            .iter()
            .map(|m| format!("{}: {}", name, m.summary))
            .collect();
        Ok((edited, summaries))
    }

    fn next_upload(&self) -> Result<usize> {
        let mut n = self.uploads.lock().map_err(|_| poisoned())?;
        *n += 1;
        Ok(*n)
    }

    /// Whether the CONFIG tunes its CgLp (Tune then runs its `[cglp]`).
    pub fn has_tuner(&self) -> bool {
        self.tuner.is_some()
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.upload_dir);
    }
}

fn poisoned() -> Error {
    Error::Numerics("a job failed while holding the session".into())
}

fn canonical(p: &Path) -> PathBuf {
    p.canonicalize().unwrap_or_else(|_| p.to_path_buf())
}

/// The extension of an uploaded file's name (`stage.frd` → `frd`), `csv` when it has none
/// the file system would take as it is (1–8 ASCII letters and digits).
fn upload_extension(name: &str) -> String {
    match name.rsplit_once('.') {
        Some((_, ext))
            if (1..=8).contains(&ext.len()) && ext.bytes().all(|b| b.is_ascii_alphanumeric()) =>
        {
            ext.to_ascii_lowercase()
        }
        _ => "csv".to_string(),
    }
}

/// Lower-case hexadecimal of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn parse(text: &str, origin: &str) -> Result<DocumentMut> {
    text.parse()
        .map_err(|e: toml_edit::TomlError| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })
}

/// A value as a TOML literal, without its comments and spacing.
fn literal(v: &Value) -> String {
    let mut v = v.clone();
    v.decor_mut().clear();
    v.to_string()
}

/// The page's inputs for the configuration `text`: every key written in it, and every
/// numeric key the reference lists for its tables (and kinds, and the CgLp's mode) that it
/// leaves at its default — each with unit, bound and meaning from the reference.
///
/// # Errors
/// `text` is not TOML.
pub fn fields(text: &str, origin: &str) -> Result<Vec<Field>> {
    let doc = parse(text, origin)?;
    let reference = keys();
    let mut out = Vec::new();
    for (name, item) in doc.iter() {
        walk(&reference, name, name, item, &mut out);
    }
    Ok(out)
}

fn walk(reference: &[KeyDoc], table: &str, path: &str, item: &Item, out: &mut Vec<Field>) {
    match item {
        Item::Table(t) => table_fields(reference, table, path, t, out),
        Item::ArrayOfTables(a) => {
            for (i, t) in a.iter().enumerate() {
                table_fields(reference, table, &format!("{path}[{i}]"), t, out);
            }
        }
        _ => {}
    }
}

fn table_fields(reference: &[KeyDoc], table: &str, path: &str, t: &Table, out: &mut Vec<Field>) {
    let kind = t.get("kind").and_then(Item::as_str);
    // `[cglp]` documents its keys per mode ("fixed: …", "optimize: …").
    let mode = (table == "cglp").then(|| t.get("mode").and_then(Item::as_str).unwrap_or("fixed"));
    let applies = |d: &&KeyDoc| {
        d.table == table
            && (d.kind.is_none() || d.kind == kind)
            && match mode {
                Some(m) => {
                    !(d.meaning.starts_with("fixed:") || d.meaning.starts_with("optimize:"))
                        || d.meaning.starts_with(&format!("{m}:"))
                }
                None => true,
            }
    };
    let docs: Vec<&KeyDoc> = reference.iter().filter(applies).collect();
    let group = match kind {
        Some(k) => format!("{path} ({k})"),
        None => path.to_string(),
    };
    let field = |key: &str, value: String| {
        let d = docs.iter().find(|d| d.key == key);
        Field {
            path: format!("{path}.{key}"),
            group: group.clone(),
            key: key.to_string(),
            value,
            unit: d.map(|d| d.unit.to_string()).unwrap_or_default(),
            bound: d.map(|d| d.bound.clone()).unwrap_or_default(),
            default: d.and_then(|d| d.default.clone()),
            meaning: d.map(|d| d.meaning.to_string()).unwrap_or_default(),
        }
    };
    let mut nested = Vec::new();
    for (key, item) in t.iter() {
        match item {
            Item::Value(v) => out.push(field(key, literal(v))),
            Item::Table(_) | Item::ArrayOfTables(_) => nested.push((key, item)),
            Item::None => {}
        }
    }
    for d in &docs {
        if !t.contains_key(d.key) && d.example.parse::<f64>().is_ok() {
            out.push(field(d.key, String::new()));
        }
    }
    for (key, item) in nested {
        walk(
            reference,
            &format!("{table}.{key}"),
            &format!("{path}.{key}"),
            item,
            out,
        );
    }
}

/// The table a key path's head names (`linear[1]` → the second `[[linear]]`).
fn table_at<'a>(doc: &'a mut DocumentMut, segments: &[Segment]) -> Option<&'a mut Table> {
    let mut t = doc.as_table_mut();
    let mut i = 0;
    while i < segments.len() {
        let Segment::Key(k) = &segments[i] else {
            return None;
        };
        let item = t.get_mut(k)?;
        t = match segments.get(i + 1) {
            Some(Segment::Index(n)) => {
                i += 2;
                item.as_array_of_tables_mut()?.get_mut(*n)?
            }
            _ => {
                i += 1;
                item.as_table_mut()?
            }
        };
    }
    Some(t)
}

/// `text` with each `(key path, literal)` of `edits` applied: the literal is a TOML value
/// (`324.0`, `[1.0, 1.5]`, `"optimize"`); text that is not one is taken as a string; an
/// empty literal removes the key (its default applies). Comments and layout are kept.
///
/// # Errors
/// A path that names no table of `text` (named by the path, so the page shows it beside
/// the field).
pub fn apply_edits(text: &str, origin: &str, edits: &[(String, String)]) -> Result<String> {
    let mut doc = parse(text, origin)?;
    for (path, lit) in edits {
        let fp = resetshape::error::FieldPath::parse(path);
        let segments = fp.segments();
        let Some((Segment::Key(key), head)) = segments.split_last() else {
            return Err(invalid(path.as_str(), "is not a key of the configuration"));
        };
        let Some(t) = table_at(&mut doc, head) else {
            return Err(invalid(
                path.as_str(),
                "names no table of the configuration",
            ));
        };
        let lit = lit.trim();
        if lit.is_empty() {
            t.remove(key);
            continue;
        }
        let value = lit
            .parse::<Value>()
            .unwrap_or_else(|_| Value::from(lit.to_string()));
        match t.get_mut(key) {
            Some(Item::Value(v)) => {
                let decor = v.decor().clone();
                *v = value;
                *v.decor_mut() = decor;
            }
            _ => {
                t.insert(key, Item::Value(value));
            }
        }
    }
    Ok(doc.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_of_p621_carry_units_and_bounds_from_the_reference() {
        let f = fields(P621_TOML, "p621").unwrap();
        let gamma = f.iter().find(|f| f.path == "cglp.gamma").unwrap();
        assert_eq!(gamma.value, "0.3");
        assert_eq!(gamma.bound, "[−1, 1]");
        let kp = f.iter().find(|f| f.path == "cglp.kp").unwrap();
        assert_eq!(kp.value, "", "kp is not written in p621: an empty input");
        let fi = f.iter().find(|f| f.path == "linear[0].fi_hz").unwrap();
        assert_eq!((fi.value.as_str(), fi.unit.as_str()), ("300.0", "Hz"));
        assert!(f.iter().any(|f| f.path == "uncertainty.kappa_max"));
        assert!(f.iter().any(|f| f.path == "simulation.references[1].f_hz"));
        // Optimize-mode keys are not offered for a fixed CgLp.
        assert!(!f.iter().any(|f| f.path == "cglp.gamma_min"));
    }

    #[test]
    fn edits_keep_comments_and_name_a_missing_table() {
        let edits = [
            ("cglp.gamma".to_string(), "0.4".to_string()),
            ("cglp.kp".to_string(), "0.2".to_string()),
            ("linear[1].f_hz".to_string(), "750".to_string()),
        ];
        let t = apply_edits(P621_TOML, "p621", &edits).unwrap();
        // The comment stays where it was: only the value's text changes.
        let line = |text: &str, start: &str| {
            text.lines()
                .find(|l| l.starts_with(start))
                .unwrap()
                .to_string()
        };
        assert_eq!(
            line(&t, "gamma ="),
            line(P621_TOML, "gamma =").replace("0.3", "0.4")
        );
        assert!(t.contains("kp = 0.2"));
        let doc: DocumentMut = t.parse().unwrap();
        assert_eq!(doc["linear"][1]["f_hz"].as_integer(), Some(750));
        let e =
            apply_edits(P621_TOML, "p621", &[("linear[7].f_hz".into(), "1".into())]).unwrap_err();
        assert_eq!(JobError::from(e).field.as_deref(), Some("linear[7].f_hz"));
        let t = apply_edits(P621_TOML, "p621", &[("cglp.gamma".into(), "".into())]).unwrap();
        assert!(!t.contains("gamma = "));
    }
}
