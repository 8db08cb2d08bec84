//! The blocks of a configuration: the `[plant]` kinds and the `[[linear]]` (and `[reset]`
//! list) block kinds, their schema, validation, and assembly into the method crate's
//! [`Block`]s. Shared by [`crate::config`] and [`crate::reset_config`], and importing
//! neither.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use resetshape::closed_loop::block::Block;
use resetshape::error::{finite, invalid, short, Error, Result};

use crate::defaults;
use resetshape::lti::elements;
use resetshape::lti::frequency::{hz, rad_s};
use resetshape::lti::transfer_function::TransferFunction;

/// One block of the plant or of the linear controller.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BlockSpec {
    /// Pe·Pm of eq. (1).
    Piezo(PiezoSpec),
    /// A rational function, coefficients highest power first.
    Tf(TfSpec),
    /// A measured FRF from a data file ([`FrfSpec`]).
    Frf(FrfSpec),
    /// A set of measured FRFs, each a plant instance ([`FrfSetSpec`]); a `[plant]` only.
    FrfSet(FrfSetSpec),
    /// A mass–spring–damper `1/(m s² + c s + k)`; `c`, `k` default to 0 (a pure mass).
    Mass(MassSpec),
    /// Zero–pole–gain form, roots in Hz ([`ZpkSpec`]).
    Zpk(ZpkSpec),
    /// A SISO state-space model `ẋ = A x + B u, y = C x + D u` ([`SsSpec`]).
    Ss(SsSpec),
    Pi2(Pi2Spec),
    Pi(PiSpec),
    Notch(NotchSpec),
    Lead(LeadSpec),
    Lowpass(LowpassSpec),
    Gain(GainSpec),
}

/// The kinds a `[plant]` may have: a subset of [`BlockSpec`], read through its own tag so
/// that a wrong `kind` lists the plant kinds only.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlantSpec {
    Piezo(PiezoSpec),
    Tf(TfSpec),
    Frf(FrfSpec),
    FrfSet(FrfSetSpec),
    Mass(MassSpec),
    Zpk(ZpkSpec),
    Ss(SsSpec),
}

impl From<PlantSpec> for BlockSpec {
    fn from(p: PlantSpec) -> Self {
        match p {
            PlantSpec::Piezo(s) => BlockSpec::Piezo(s),
            PlantSpec::Tf(s) => BlockSpec::Tf(s),
            PlantSpec::Frf(s) => BlockSpec::Frf(s),
            PlantSpec::FrfSet(s) => BlockSpec::FrfSet(s),
            PlantSpec::Mass(s) => BlockSpec::Mass(s),
            PlantSpec::Zpk(s) => BlockSpec::Zpk(s),
            PlantSpec::Ss(s) => BlockSpec::Ss(s),
        }
    }
}

pub(crate) fn plant_spec<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<BlockSpec, D::Error> {
    PlantSpec::deserialize(d).map(BlockSpec::from)
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PiezoSpec {
    pub ke: f64,
    pub fe_hz: f64,
    pub km: f64,
    pub fm_hz: f64,
    pub zeta_m: f64,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TfSpec {
    pub num: Vec<f64>,
    pub den: Vec<f64>,
    #[serde(default)]
    pub name: Option<String>,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

/// A measured FRF read by [`resetshape::lti::frf_import::import`] (docs/guide.md,
/// "Measured FRFs").
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FrfSpec {
    /// Path of the data file, relative to the config file's folder (`csv` is an alias).
    #[serde(alias = "csv")]
    pub path: PathBuf,
    /// The columns in file order (`f_hz`, `mag_db`, …), overriding the header.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<Vec<String>>,
    /// The decimal mark, `"."` (default) or `","`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decimal: Option<String>,
    /// Rows with a lower coherence are dropped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_coherence: Option<f64>,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none; `"estimate"`:
    /// the delay estimated from the data's phase is split off the data as its own block.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<FrfDelay>,
    /// Poles of the rational model fitted to the data for the methods that need a state
    /// space ([`resetshape::lti::vector_fit`]): `"auto"` (absent) or a number.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_order: Option<FitOrderSpec>,
    /// Input delay contained in the data (s), a separate term of the fit; absent: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_delay_s: Option<f64>,
}

/// `[plant] fit_order`: `"auto"` or a number of poles.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(untagged, expecting = "\"auto\" or a number of poles (an integer ≥ 1)")]
pub enum FitOrderSpec {
    Fixed(u32),
    Named(FitOrderName),
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FitOrderName {
    Auto,
}

impl FrfSpec {
    /// The fit options of the data ([`resetshape::lti::vector_fit::FitOptions`]), weighted
    /// by the data's `coherence` γ² when the file has a coherence column
    /// ([`resetshape::lti::vector_fit::coherence_weights`]).
    pub fn fit_options(
        &self,
        coherence: Option<&[f64]>,
    ) -> resetshape::lti::vector_fit::FitOptions {
        use resetshape::lti::vector_fit::{coherence_weights, FitOptions, FitOrder};
        let defaults = FitOptions::default();
        FitOptions {
            order: match self.fit_order {
                None | Some(FitOrderSpec::Named(FitOrderName::Auto)) => defaults.order,
                Some(FitOrderSpec::Fixed(n)) => FitOrder::Fixed(n as usize),
            },
            delay_s: self.fit_delay_s.unwrap_or(defaults.delay_s),
            weights: coherence.map(coherence_weights).or(defaults.weights),
        }
    }
}

/// `delay_s` of an FRF block: seconds, or the word `"estimate"`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(
    untagged,
    expecting = "a delay in seconds, or \"estimate\" (read off the data's phase)"
)]
pub enum FrfDelay {
    Seconds(f64),
    Estimate(EstimateWord),
}

/// The word `"estimate"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimateWord {
    Estimate,
}

/// `[plant] kind = "frf_set"`: several measured FRFs, each one plant instance (one per
/// drive amplitude, say); each file is read as a `kind = "frf"` file with the same
/// options (every key of [`FrfSpec`] but `path`, applied to every member), and a file with
/// a `set` column gives one member per label.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FrfSetSpec {
    /// The files, relative to the config file's folder.
    pub paths: Vec<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decimal: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_coherence: Option<f64>,
    /// As `delay_s` of [`FrfSpec`], for every member (`"estimate"`: each member's own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<FrfDelay>,
    /// As `fit_order` of [`FrfSpec`], for every member's fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_order: Option<FitOrderSpec>,
    /// As `fit_delay_s` of [`FrfSpec`], for every member's fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_delay_s: Option<f64>,
}

impl FrfSetSpec {
    /// The `kind = "frf"` keys every member is read with (`path` left empty).
    fn member_spec(&self) -> FrfSpec {
        FrfSpec {
            path: PathBuf::new(),
            columns: self.columns.clone(),
            decimal: self.decimal.clone(),
            min_coherence: self.min_coherence,
            delay_s: self.delay_s,
            fit_order: self.fit_order,
            fit_delay_s: self.fit_delay_s,
        }
    }

    /// The members `(name, FRF)` in file order and what was read from each file.
    pub fn import(&self, base_dir: &Path) -> Result<(Vec<SetMember>, Vec<MeasuredInput>)> {
        if self.paths.is_empty() {
            return Err(invalid("paths", "must list at least one file"));
        }
        let one = self.member_spec();
        let options = one.import_options()?;
        let (mut members, mut measured) = (Vec::new(), Vec::new());
        for (i, p) in self.paths.iter().enumerate() {
            let path = base_dir.join(p);
            let name = path.display().to_string();
            let at = format!("paths[{i}]");
            let text = crate::files::read_keyed(&path, &at)?;
            for got in resetshape::lti::frf_import::import(&text, &name, &options)
                .map_err(|e| e.within(&at))?
            {
                let s = &got.summary;
                let label = match &s.member {
                    Some(m) => format!("{} [set {m}]", short_name(p)),
                    None => short_name(p),
                };
                let estimate = resetshape::lti::frf_delay::estimate_delay(&got.frf);
                let (frf, split_s) = one
                    .split_delay(got.frf, estimate.as_ref(), &name)
                    .map_err(|e| e.within(&at))?;
                measured.push(MeasuredInput {
                    block: format!("plant member {}", members.len() + 1),
                    path: name.clone(),
                    summary: s.line(),
                    points: s.points,
                    f_min_hz: s.f_min_hz,
                    f_max_hz: s.f_max_hz,
                    columns: s.columns.iter().map(|c| c.name()).collect(),
                    dropped_low_coherence: s.dropped_low_coherence,
                    delay_estimate: estimate,
                    delay_split_s: split_s,
                });
                members.push(SetMember {
                    name: label,
                    frf,
                    coherence: got.coherence,
                    delay_split_s: split_s,
                });
            }
        }
        if members.len() > resetshape::limits::MAX_LINEAR_BLOCKS {
            return Err(invalid(
                "paths",
                format!(
                    "{} members, more than {}",
                    members.len(),
                    resetshape::limits::MAX_LINEAR_BLOCKS
                ),
            ));
        }
        Ok((members, measured))
    }

    /// `member`'s blocks: its data with the model fitted to it by the set's fit options
    /// (`fit_order`, `fit_delay_s`), weighted by its coherence, then the delay split off
    /// its data (`delay_s = "estimate"`), if any. A `delay_s` in seconds is not among
    /// them: [`BlockSpec::blocks`] and [`Self::member_chain`] add it.
    ///
    /// # Errors
    /// Those of [`resetshape::lti::vector_fit::fit`].
    pub fn fitted(&self, member: SetMember) -> Result<Vec<Block>> {
        let frf = self
            .member_spec()
            .fitted(member.frf, member.coherence.as_deref())?;
        let mut blocks = vec![Block::Measured(frf)];
        if let Some(tau) = member.delay_split_s.filter(|&t| t > 0.0) {
            blocks.push(Block::Delay(
                resetshape::lti::delay::TimeDelay::new("delay_s", tau)
                    .map_err(|e| e.within("delay_s"))?,
            ));
        }
        Ok(blocks)
    }

    /// `member` as one plant instance: [`Self::fitted`] followed by a `delay_s` in seconds.
    ///
    /// # Errors
    /// As [`Self::fitted`], and a `delay_s` out of range.
    pub fn member_chain(&self, member: SetMember) -> Result<resetshape::closed_loop::block::Chain> {
        let mut blocks = self.fitted(member)?;
        if let Some(FrfDelay::Seconds(tau)) = self.delay_s {
            let delay = resetshape::lti::delay::TimeDelay::new("delay_s", tau)?;
            if tau > 0.0 {
                blocks.push(Block::Delay(delay));
            }
        }
        Ok(resetshape::closed_loop::block::Chain::new(blocks))
    }
}

/// A member of a set as read: its name (the file's, with the `set` label), its FRF and
/// the coherence of each sample (`None` without a coherence column).
#[derive(Debug, Clone)]
pub struct SetMember {
    pub name: String,
    pub frf: resetshape::lti::frf::Frf,
    pub coherence: Option<Vec<f64>>,
    /// The delay split off the data (`delay_s = "estimate"`), s.
    pub delay_split_s: Option<f64>,
}

/// A member's name: its file name without the folder.
/// Longest block label (`name` of a `tf` block), in characters.
pub const MAX_LABEL_CHARS: usize = 64;

/// A block's label, printed in every output: 1 to [`MAX_LABEL_CHARS`] characters without
/// control characters, and not a spelling of a missing number (`NaN`, `inf`, `null`, …),
/// which in a report or a CSV would read as a number that failed.
fn check_label(field: &str, label: &str) -> Result<()> {
    let n = label.chars().count();
    if n == 0 || n > MAX_LABEL_CHARS || label.chars().any(char::is_control) {
        return Err(invalid(
            field,
            format!(
                "must be 1 to {MAX_LABEL_CHARS} characters without control characters, got \
                 {n} characters"
            ),
        ));
    }
    let bare = label
        .trim()
        .trim_start_matches(['+', '-'])
        .to_ascii_lowercase();
    if ["nan", "inf", "infinity", "null", "none"].contains(&bare.as_str()) {
        return Err(invalid(
            field,
            format!("`{label}` reads as a missing number in the outputs: give the block a word"),
        ));
    }
    Ok(())
}

fn short_name(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// What was read from a measured FRF: the import summary and the delay estimate, for the
/// design and analyze output (JSON `frf_import`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredInput {
    /// `plant` or `linear[i]`.
    pub block: String,
    pub path: String,
    /// The summary line ("read 801 points, 1 Hz–10 kHz, columns …").
    pub summary: String,
    pub points: usize,
    pub f_min_hz: f64,
    pub f_max_hz: f64,
    pub columns: Vec<&'static str>,
    pub dropped_low_coherence: usize,
    /// From the high-frequency phase ([`resetshape::lti::frf_delay::estimate_delay`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay_estimate: Option<resetshape::lti::frf_delay::DelayEstimate>,
    /// The delay split off the data as its own block (`delay_s = "estimate"`), s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay_split_s: Option<f64>,
}

impl FrfSpec {
    /// The importer's options from the keys (`columns`, `decimal`, `min_coherence`).
    pub(crate) fn import_options(&self) -> Result<resetshape::lti::frf_import::ImportOptions> {
        use resetshape::lti::frf_import::{Column, DecimalMark, ImportOptions};
        let columns = match &self.columns {
            None => None,
            Some(names) => Some(
                names
                    .iter()
                    .enumerate()
                    .map(|(i, n)| {
                        Column::from_name(n).ok_or_else(|| {
                            invalid(
                                format!("columns[{i}]"),
                                format!(
                                    "`{n}` is not a column name; names: {}",
                                    Column::ALL
                                        .iter()
                                        .map(|c| c.name())
                                        .collect::<Vec<_>>()
                                        .join(", ")
                                ),
                            )
                        })
                    })
                    .collect::<Result<Vec<_>>>()?,
            ),
        };
        let decimal = match self.decimal.as_deref() {
            None | Some(".") => DecimalMark::Point,
            Some(",") => DecimalMark::Comma,
            Some(other) => {
                return Err(invalid(
                    "decimal",
                    format!("must be \".\" or \",\", got \"{other}\""),
                ))
            }
        };
        if let Some(m) = self.min_coherence {
            if !(m.is_finite() && (0.0..=1.0).contains(&m)) {
                return Err(invalid(
                    "min_coherence",
                    format!("must lie in [0, 1], got {}", short(m)),
                ));
            }
        }
        Ok(ImportOptions {
            columns,
            decimal,
            min_coherence: self.min_coherence,
        })
    }

    /// The FRF of the file (`base_dir` resolves a relative path) with what was read: the
    /// blocks (the data, and with `delay_s = "estimate"` the data with the estimated delay
    /// removed followed by that delay), the summary for `block` (`plant`, `linear[i]`) and
    /// the coherence of each sample when the file has a coherence column.
    pub fn import(&self, base_dir: &Path, block: &str) -> Result<ImportedBlocks> {
        use resetshape::lti::frf_delay::estimate_delay;
        let options = self.import_options()?;
        let path = base_dir.join(&self.path);
        let name = path.display().to_string();
        let text = crate::files::read_keyed(&path, "path")?;
        let got = resetshape::lti::frf_import::import_one(&text, &name, &options)?;
        let estimate = estimate_delay(&got.frf);
        let (frf, delay_split_s) = self.split_delay(got.frf.clone(), estimate.as_ref(), &name)?;
        let mut blocks = vec![Block::Measured(frf)];
        if let Some(tau) = delay_split_s.filter(|&t| t > 0.0) {
            blocks.push(Block::Delay(
                resetshape::lti::delay::TimeDelay::new("delay_s", tau)
                    .map_err(|e| e.within("delay_s"))?,
            ));
        }
        let s = &got.summary;
        Ok(ImportedBlocks {
            blocks,
            measured: MeasuredInput {
                block: block.to_string(),
                path: name,
                summary: s.line(),
                points: s.points,
                f_min_hz: s.f_min_hz,
                f_max_hz: s.f_max_hz,
                columns: s.columns.iter().map(|c| c.name()).collect(),
                dropped_low_coherence: s.dropped_low_coherence,
                delay_estimate: estimate,
                delay_split_s,
            },
            coherence: got.coherence.clone(),
        })
    }

    /// With `delay_s = "estimate"`: the data with the estimated delay `τ` (from
    /// `estimate`, of the data `frf` named `name`) removed, and `τ`; otherwise `frf` as it
    /// is and `None`.
    ///
    /// # Errors
    /// `"estimate"` on data too short to read a delay off.
    fn split_delay(
        &self,
        frf: resetshape::lti::frf::Frf,
        estimate: Option<&resetshape::lti::frf_delay::DelayEstimate>,
        name: &str,
    ) -> Result<(resetshape::lti::frf::Frf, Option<f64>)> {
        let Some(FrfDelay::Estimate(_)) = self.delay_s else {
            return Ok((frf, None));
        };
        let e = estimate.ok_or_else(|| {
            invalid(
                "delay_s",
                format!(
                    "is \"estimate\" but the data have fewer than {} samples to read a \
                     delay off: give delay_s in seconds",
                    resetshape::lti::frf_delay::MIN_WINDOW_SAMPLES
                ),
            )
        })?;
        // A slightly negative fit on delay-free data is no delay.
        let tau = e.delay_s.max(0.0);
        let omega: Vec<f64> = frf.omega().collect();
        let f_hz: Vec<f64> = omega.iter().map(|&w| hz(w)).collect();
        let values: Vec<num_complex::Complex64> = omega
            .iter()
            .map(|&w| frf.response(w) * num_complex::Complex64::from_polar(1.0, w * tau))
            .collect();
        let split = resetshape::lti::frf::Frf::new(name, &f_hz, &values)?;
        Ok((split, Some(tau)))
    }

    /// The data of `frf` with the model fitted to it by these keys' options, weighted by
    /// `coherence` (the fit's `order`/`delay_s` errors renamed to `fit_order`/`fit_delay_s`).
    ///
    /// # Errors
    /// Those of [`resetshape::lti::vector_fit::fit`].
    pub fn fitted(
        &self,
        frf: resetshape::lti::frf::Frf,
        coherence: Option<&[f64]>,
    ) -> Result<resetshape::lti::frf::Frf> {
        let model =
            resetshape::lti::vector_fit::fit(&frf, &self.fit_options(coherence)).map_err(|e| {
                e.renamed("order", "fit_order")
                    .renamed("delay_s", "fit_delay_s")
            })?;
        Ok(frf.with_model(model))
    }
}

/// What [`FrfSpec::import`] read: the blocks, the summary, the coherence of each sample.
#[derive(Debug, Clone)]
pub struct ImportedBlocks {
    pub blocks: Vec<Block>,
    pub measured: MeasuredInput,
    /// γ² of each sample (`None` without a coherence column).
    pub coherence: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MassSpec {
    /// Mass (kg, or the plant's own units), > 0.
    pub m: f64,
    /// Damping (N·s/m), ≥ 0; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<f64>,
    /// Stiffness (N/m), ≥ 0; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

/// A root of a `zpk` block (Hz): a number `x` is the real root `s = 2π·x` (a stable pole
/// at 100 Hz is `-100`); a pair `[re, im]` with `im ≠ 0` is the complex pair
/// `s = 2π(re ± j·|im|)`, written once.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(untagged, expecting = "a root in Hz: a number, or a pair [re, im]")]
pub enum RootHz {
    Real(f64),
    Complex([f64; 2]),
}

impl RootHz {
    fn value(self) -> num_complex::Complex64 {
        match self {
            RootHz::Real(x) => num_complex::Complex64::new(x, 0.0),
            RootHz::Complex([re, im]) => num_complex::Complex64::new(re, im),
        }
    }
}

/// `k·Π(s − 2π zᵢ)/Π(s − 2π pᵢ)` ([`TransferFunction::from_zpk_hz`]): the roots in Hz
/// ([`RootHz`]), `k` the factor of the monic products in `s` (rad/s) — the `k` of
/// python-control's `zpk` with the roots in rad/s.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ZpkSpec {
    #[serde(default)]
    pub zeros: Vec<RootHz>,
    pub poles: Vec<RootHz>,
    pub k: f64,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

/// A SISO state-space model: `a` n×n, `b` n×1 (`[[b1], [b2]]`), `c` 1×n (`[[c1, c2]]`),
/// `d` 1×1 (`[[d]]`, default 0), rows as nested arrays.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SsSpec {
    pub a: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
    pub c: Vec<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d: Option<Vec<Vec<f64>>>,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Pi2Spec {
    pub fi_hz: f64,
    pub fi2_hz: f64,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PiSpec {
    pub fi_hz: f64,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NotchSpec {
    pub f_hz: f64,
    pub zeta_num: f64,
    pub zeta_den: f64,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LeadSpec {
    pub f_zero_hz: f64,
    pub f_pole_hz: f64,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LowpassSpec {
    pub f_hz: f64,
    #[serde(default)]
    pub zeta: Option<f64>,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GainSpec {
    pub k: f64,
    /// Time delay `e^{−s·delay_s}` (s) after the block; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_s: Option<f64>,
}

pub fn reject_unstable(tf: &TransferFunction, at: &str) -> Result<()> {
    let bad = tf.unstable_poles();
    if bad.is_empty() {
        Ok(())
    } else {
        Err(Error::Model {
            block: at.to_string(),
            reason: format!(
                "unstable: pole(s) in the right half-plane at {:?} rad/s; the design method \
                 needs a stable model",
                bad.iter()
                    .map(|p| format!("{:.4}{:+.4}j", p.re, p.im))
                    .collect::<Vec<_>>()
            ),
        })
    }
}

/// A `zpk` root (Hz) within the frequency bounds: `|root| ≤ MAX_FREQUENCY_HZ`.
fn limits_root_hz(field: &str, r: num_complex::Complex64) -> Result<()> {
    if r.norm() <= resetshape::limits::MAX_FREQUENCY_HZ {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!(
                "|root| = {} Hz is above the frequency limit {:e} Hz",
                short(r.norm()),
                resetshape::limits::MAX_FREQUENCY_HZ
            ),
        ))
    }
}

/// The `ss` block's matrices, checked: shapes (SISO), finiteness, order.
fn state_space(m: &SsSpec) -> Result<resetshape::lti::statespace::StateSpace> {
    use nalgebra::{DMatrix, DVector, RowDVector};
    let n = m.a.len();
    if n == 0 {
        return Err(invalid(
            "a",
            "must have at least one row (a static gain is `kind = \"gain\"`)",
        ));
    }
    if n > resetshape::limits::MAX_LOOP_ORDER {
        return Err(invalid(
            "a",
            format!(
                "{n} states, more than the loop-order limit {}",
                resetshape::limits::MAX_LOOP_ORDER
            ),
        ));
    }
    let d = m.d.clone().unwrap_or_else(|| vec![vec![0.0]]);
    for (key, rows, (r, c)) in [
        ("a", &m.a, (n, n)),
        ("b", &m.b, (n, 1)),
        ("c", &m.c, (1, n)),
        ("d", &d, (1, 1)),
    ] {
        if rows.len() != r || rows.iter().any(|row| row.len() != c) {
            return Err(invalid(
                key,
                format!(
                    "must be {r}×{c} (rows as nested arrays; a single-input single-output \
                     model with {n} states), got {} rows of lengths {:?}",
                    rows.len(),
                    rows.iter().map(Vec::len).collect::<Vec<_>>()
                ),
            ));
        }
        for (i, row) in rows.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                finite(&format!("{key}[{i}][{j}]"), x)?;
            }
        }
    }
    resetshape::lti::statespace::StateSpace::new(
        DMatrix::from_fn(n, n, |i, j| m.a[i][j]),
        DVector::from_fn(n, |i, _| m.b[i][0]),
        RowDVector::from_fn(n, |_, j| m.c[0][j]),
        d[0][0],
    )
}

fn rational(name: &str, tf: Result<TransferFunction>) -> Result<Block> {
    Ok(Block::rational(name, tf?))
}

impl BlockSpec {
    /// The `kind` as the configuration writes it.
    pub fn kind_name(&self) -> &'static str {
        match self {
            BlockSpec::Piezo(_) => "piezo",
            BlockSpec::Tf(_) => "tf",
            BlockSpec::Frf(_) => "frf",
            BlockSpec::FrfSet(_) => "frf_set",
            BlockSpec::Mass(_) => "mass",
            BlockSpec::Zpk(_) => "zpk",
            BlockSpec::Ss(_) => "ss",
            BlockSpec::Pi2(_) => "pi2",
            BlockSpec::Pi(_) => "pi",
            BlockSpec::Notch(_) => "notch",
            BlockSpec::Lead(_) => "lead",
            BlockSpec::Lowpass(_) => "lowpass",
            BlockSpec::Gain(_) => "gain",
        }
    }

    /// The block's `delay_s`, when written.
    pub fn delay_s(&self) -> Option<f64> {
        match self {
            BlockSpec::Piezo(s) => s.delay_s,
            BlockSpec::Tf(s) => s.delay_s,
            BlockSpec::Frf(s) => match s.delay_s {
                Some(FrfDelay::Seconds(x)) => Some(x),
                // Split off the data by `FrfSpec::import`.
                _ => None,
            },
            BlockSpec::FrfSet(s) => match s.delay_s {
                Some(FrfDelay::Seconds(x)) => Some(x),
                _ => None,
            },
            BlockSpec::Mass(s) => s.delay_s,
            BlockSpec::Zpk(s) => s.delay_s,
            BlockSpec::Ss(s) => s.delay_s,
            BlockSpec::Pi2(s) => s.delay_s,
            BlockSpec::Pi(s) => s.delay_s,
            BlockSpec::Notch(s) => s.delay_s,
            BlockSpec::Lead(s) => s.delay_s,
            BlockSpec::Lowpass(s) => s.delay_s,
            BlockSpec::Gain(s) => s.delay_s,
        }
    }

    /// The blocks this spec stands for (the piezo plant is two: Pe and Pm), followed by
    /// its delay when `delay_s > 0`.
    pub fn blocks(&self, base_dir: &Path) -> Result<Vec<Block>> {
        let mut blocks = self.model_blocks(base_dir)?;
        if let Some(tau) = self.delay_s() {
            let delay = resetshape::lti::delay::TimeDelay::new("delay_s", tau)?;
            if tau > 0.0 {
                blocks.push(Block::Delay(delay));
            }
        }
        Ok(blocks)
    }

    fn model_blocks(&self, base_dir: &Path) -> Result<Vec<Block>> {
        Ok(match self {
            BlockSpec::Piezo(p) => vec![
                rational("Pe", elements::piezo_electrical(p.ke, p.fe_hz))?,
                rational("Pm", elements::piezo_mechanical(p.km, p.fm_hz, p.zeta_m))?,
            ],
            BlockSpec::Tf(t) => {
                for (f, c) in [("num", &t.num), ("den", &t.den)] {
                    if c.is_empty() {
                        return Err(invalid(f, "must list at least one coefficient"));
                    }
                    // Before the roots: their companion matrix is n×n.
                    let most = resetshape::limits::MAX_LOOP_ORDER + 1;
                    if c.len() > most {
                        return Err(invalid(
                            f,
                            format!(
                                "{} coefficients, more than the {most} of the loop-order \
                                 limit {}",
                                c.len(),
                                resetshape::limits::MAX_LOOP_ORDER
                            ),
                        ));
                    }
                    for (i, &x) in c.iter().enumerate() {
                        finite(&format!("{f}[{i}]"), x)?;
                    }
                }
                if let Some(n) = &t.name {
                    check_label("name", n)?;
                }
                let name = t.name.clone().unwrap_or_else(|| defaults::TF_NAME.into());
                let tf = TransferFunction::new(&name, &t.num, &t.den)?;
                // Poles are frequencies like any other (below 2π·1 GHz): a pole at 1e300
                // rad/s is a leading coefficient of 1e-300, not a stage. A far zero is
                // harmless (a state-space model converted to `num` leaves one where its
                // leading coefficient is round-off); only a zero that cannot be computed
                // is refused.
                let w_max = rad_s(resetshape::limits::MAX_FREQUENCY_HZ);
                for (f, roots, what, bound) in [
                    ("den", tf.poles(), "pole", w_max),
                    ("num", tf.zeros(), "zero", f64::MAX),
                ] {
                    if let Some(r) = roots.iter().find(|r| r.norm().is_nan() || r.norm() > bound) {
                        return Err(invalid(
                            f,
                            format!(
                                "gives a {what} {}: the leading coefficient is too small \
                                 for the others (poles must lie below 2π·{:e} Hz; or write \
                                 the frequencies in krad/s)",
                                if r.norm().is_finite() {
                                    format!("at |s| = {} rad/s", short(r.norm()))
                                } else {
                                    "that is not finite".to_string()
                                },
                                resetshape::limits::MAX_FREQUENCY_HZ
                            ),
                        ));
                    }
                }
                vec![Block::rational(&name, tf)]
            }
            BlockSpec::Frf(f) => {
                let got = f.import(base_dir, "")?;
                let coherence = got.coherence.as_deref();
                got.blocks
                    .into_iter()
                    .map(|b| match b {
                        Block::Measured(frf) => Ok(Block::Measured(f.fitted(frf, coherence)?)),
                        other => Ok(other),
                    })
                    .collect::<Result<Vec<_>>>()?
            }
            // The first member, with its fitted model, stands for the set where one plant
            // is needed (the set's methods run over every member: `Problem::plant_set`).
            BlockSpec::FrfSet(f) => {
                let (mut members, _) = f.import(base_dir)?;
                f.fitted(members.swap_remove(0))?
            }
            BlockSpec::Mass(m) => vec![rational(
                "mass",
                elements::mass(m.m, m.c.unwrap_or(0.0), m.k.unwrap_or(0.0)),
            )?],
            BlockSpec::Zpk(z) => {
                let roots = |f: &str, r: &[RootHz]| -> Result<Vec<num_complex::Complex64>> {
                    r.iter()
                        .enumerate()
                        .map(|(i, x)| {
                            let v = x.value();
                            finite(&format!("{f}[{i}]"), v.re)?;
                            finite(&format!("{f}[{i}]"), v.im)?;
                            limits_root_hz(&format!("{f}[{i}]"), v)?;
                            Ok(v)
                        })
                        .collect()
                };
                let (zeros, poles) = (roots("zeros", &z.zeros)?, roots("poles", &z.poles)?);
                let order = |r: &[num_complex::Complex64]| -> usize {
                    r.iter().map(|x| if x.im == 0.0 { 1 } else { 2 }).sum()
                };
                if order(&zeros) > order(&poles) {
                    return Err(invalid(
                        "zeros",
                        format!(
                            "{} zeros (a pair [re, im] counts two) for {} poles: the model \
                             must be proper",
                            order(&zeros),
                            order(&poles)
                        ),
                    ));
                }
                if order(&poles) > resetshape::limits::MAX_LOOP_ORDER {
                    return Err(invalid(
                        "poles",
                        format!(
                            "{} poles, more than the loop-order limit {}",
                            order(&poles),
                            resetshape::limits::MAX_LOOP_ORDER
                        ),
                    ));
                }
                if !(z.k.is_finite() && z.k != 0.0) {
                    return Err(invalid(
                        "k",
                        format!("must be a finite, non-zero gain, got {}", short(z.k)),
                    ));
                }
                if let Some(p) = poles.iter().find(|p| p.re > 0.0) {
                    return Err(invalid(
                        "poles",
                        format!(
                            "a pole at {} Hz is in the right half-plane (roots are s/2π: a \
                             stable pole at {} Hz is written {})",
                            short(p.re),
                            short(p.re),
                            short(-p.re)
                        ),
                    ));
                }
                vec![rational(
                    "zpk",
                    TransferFunction::from_zpk_hz("zpk", &zeros, &poles, z.k),
                )?]
            }
            BlockSpec::Ss(m) => {
                let (num, den) = state_space(m)?.polynomials()?;
                vec![Block::rational(
                    "ss",
                    TransferFunction::new("ss", &num, &den)?,
                )]
            }
            BlockSpec::Pi2(p) => vec![rational("C_PI", elements::pi2(p.fi_hz, p.fi2_hz))?],
            BlockSpec::Pi(p) => vec![rational("PI", elements::pi(p.fi_hz))?],
            BlockSpec::Notch(n) => vec![rational(
                "C_N",
                elements::notch(n.f_hz, n.zeta_num, n.zeta_den),
            )?],
            BlockSpec::Lead(l) => vec![rational("lead", elements::lead(l.f_zero_hz, l.f_pole_hz))?],
            BlockSpec::Lowpass(l) => vec![rational("lowpass", elements::lowpass(l.f_hz, l.zeta))?],
            BlockSpec::Gain(g) => {
                // Either sign (a sign inversion is a gain block too); the magnitude is
                // bounded like every gain.
                if !(g.k.is_finite()
                    && (resetshape::limits::MIN_GAIN..=resetshape::limits::MAX_GAIN)
                        .contains(&g.k.abs()))
                {
                    return Err(invalid(
                        "k",
                        format!(
                            "must be a gain with {:e} <= |k| <= {:e}, got {}",
                            resetshape::limits::MIN_GAIN,
                            resetshape::limits::MAX_GAIN,
                            short(g.k)
                        ),
                    ));
                }
                vec![rational("gain", TransferFunction::gain("gain", g.k))?]
            }
        })
    }
}
