//! The `[reset]` section: the general reset controller of the literature's loop
//! (docs/method.md §7; [`resetshape::closed_loop::reset_controller`]),
//! `u = C_linear(KP·(R(v) + C_parallel(v)))`, `v = C_pre(e)`, R resetting when `C_s·v`
//! crosses zero. `[cglp]` is its shorthand for the paper's CgLp (a FORE with the lead
//! first among the linear blocks); the two sections exclude each other.

use std::path::Path;

use nalgebra::{DMatrix, DVector, RowDVector};
use serde::{Deserialize, Deserializer, Serialize};

use resetshape::closed_loop::block::{Block, Chain};
use resetshape::closed_loop::reset_controller::ResetController;
use resetshape::error::{finite, invalid, Result};
use resetshape::lti::transfer_function::TransferFunction;
use resetshape::reset::ResetElement;

use crate::block_spec::BlockSpec;

/// A PCI-PID on a delayed mass (`resetshape example mass-pci`).
pub const MASS_PCI_TOML: &str = include_str!("../../../configs/mass_pci.toml");
/// A PI + Clegg integrator on a delayed mass (`resetshape example mass-clegg`).
pub const MASS_CLEGG_TOML: &str = include_str!("../../../configs/mass_clegg.toml");
/// The P-621 problem with a SORE-based CgLp (`resetshape example p621-sore`).
pub const P621_SORE_TOML: &str = include_str!("../../../configs/p621_sore.toml");
/// A shaped Clegg integrator on the delayed mass (`resetshape example mass-shaped-ci`).
pub const MASS_SHAPED_CI_TOML: &str = include_str!("../../../configs/mass_shaped_ci.toml");

/// The reset element of `[reset] element`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ResetElementKind {
    /// First-order reset element `1/(s/ωr + 1)` (`fr_hz`, `gamma`).
    Fore,
    /// Generalised FORE of `order` (default 1) identical lags (`fr_hz`, `gamma`, `order`).
    Gfore,
    /// Clegg integrator `1/s` with reset factor `gamma` (0: the classic Clegg).
    Clegg,
    /// Second-order reset element `ωr²/(s² + 2ζωr s + ωr²)` (`fr_hz`, `zeta`, `gamma`).
    Sore,
    /// Any element from its matrices (`a_r`, `b_r`, `c_r`, `d_r`, and `a_rho` or `gamma`).
    StateSpace,
}

impl ResetElementKind {
    /// The name as the configuration writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            ResetElementKind::Fore => "fore",
            ResetElementKind::Gfore => "gfore",
            ResetElementKind::Clegg => "clegg",
            ResetElementKind::Sore => "sore",
            ResetElementKind::StateSpace => "state_space",
        }
    }
}

/// The `[reset]` section (see the module documentation). Keys that the element does not
/// use are errors naming them.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ResetSpec {
    pub element: ResetElementKind,
    /// Reset factor: `A_ρ = γ I` (all but `state_space` need it; there `a_rho` or `gamma`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    /// Corner frequency (Hz) of `fore`, `gfore`, `sore`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fr_hz: Option<f64>,
    /// Damping of `sore`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeta: Option<f64>,
    /// Number of lags of `gfore` (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<usize>,
    /// `state_space`: `A_R` (n×n, rows as nested arrays).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_r: Option<Vec<Vec<f64>>>,
    /// `state_space`: `B_R` (n×1, `[[b1], [b2]]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_r: Option<Vec<Vec<f64>>>,
    /// `state_space`: `C_R` (1×n, `[[c1, c2]]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_r: Option<Vec<Vec<f64>>>,
    /// `state_space`: `D_R` (a number, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d_r: Option<f64>,
    /// `state_space`: the reset map `A_ρ` (n×n; an identity row leaves that state alone —
    /// a partial reset).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_rho: Option<Vec<Vec<f64>>>,
    /// The gain KP; omitted: Proposition 1 on the SIDF loop (as `[cglp] mode = "fixed"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<f64>,
    /// `C_pre`: blocks between the error `e` and the element's input `v`.
    #[serde(
        default,
        deserialize_with = "block_list",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub pre: Vec<BlockSpec>,
    /// `C_s`: R resets when `C_s·v` crosses zero (none: on `v`).
    #[serde(
        default,
        deserialize_with = "block_list",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub trigger: Vec<BlockSpec>,
    /// `C_par`: a linear path from `v` added to R's output.
    #[serde(
        default,
        deserialize_with = "block_list",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub parallel: Vec<BlockSpec>,
}

/// A list of blocks where an empty table (`[[reset.trigger]]` with no keys) stands for
/// the unit block and is dropped.
fn block_list<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<BlockSpec>, D::Error> {
    use serde::de::Error as _;
    let tables = Vec::<toml::Table>::deserialize(d)?;
    tables
        .into_iter()
        .enumerate()
        .filter(|(_, t)| !t.is_empty())
        .map(|(i, t)| {
            BlockSpec::deserialize(toml::Value::Table(t))
                .map_err(|e| D::Error::custom(format!("block [{i}]: {}", e.message())))
        })
        .collect()
}

/// What the `[reset]` section asks for, validated.
#[derive(Debug, Clone)]
pub struct ResetRequest {
    pub controller: ResetController,
    /// `[reset] kp`; `None`: Proposition 1 on the SIDF loop.
    pub kp: Option<f64>,
    /// The section as written (echoed in the design's JSON).
    pub spec: ResetSpec,
}

impl ResetSpec {
    /// The validated request. Errors name the key (`reset.fr_hz`, `reset.pre[0].k`).
    pub fn request(&self, base_dir: &Path) -> Result<ResetRequest> {
        let element = self.element().map_err(|e| e.key_within("reset"))?;
        let pre = Chain::new(self.blocks("pre", &self.pre, base_dir, true)?);
        let trigger = self.rational("trigger", &self.trigger, base_dir)?;
        let parallel = self.rational("parallel", &self.parallel, base_dir)?;
        let controller = ResetController::new(element, pre, trigger, parallel)
            .map_err(|e| e.key_within("reset"))?;
        if let Some(k) = self.kp {
            resetshape::limits::gain("reset.kp", k)?;
        }
        Ok(ResetRequest {
            controller,
            kp: self.kp,
            spec: self.clone(),
        })
    }

    /// The numbers of the section a design hint may step, by their key as the user writes
    /// it: the element's `reset.gamma`, `reset.fr_hz`, `reset.zeta`, and every number of the
    /// `pre`, `trigger` and `parallel` blocks (`reset.pre[0].k`), delays left out. The
    /// matrices of a `state_space` element are not stepped.
    pub fn numbers(&self) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = [
            ("gamma", self.gamma),
            ("fr_hz", self.fr_hz),
            ("zeta", self.zeta),
        ]
        .into_iter()
        .filter_map(|(key, v)| v.map(|v| (format!("reset.{key}"), v)))
        .collect();
        for (list, specs) in self.lists() {
            for (i, spec) in specs.iter().enumerate() {
                let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(spec) else {
                    continue;
                };
                for (field, x) in fields {
                    if let Some(v) = x.as_f64().filter(|_| x.is_f64() && field != "delay_s") {
                        out.push((format!("reset.{list}[{i}].{field}"), v));
                    }
                }
            }
        }
        out
    }

    /// The section with the number at `key` (one of [`Self::numbers`]) set to `value`.
    ///
    /// # Errors
    /// [`resetshape::error::Error::Config`]-like errors naming `key` when it is not one of
    /// the section's numbers.
    pub fn with_number(&self, key: &str, value: f64) -> Result<ResetSpec> {
        let unknown = || invalid(key, "is not a number of [reset] a hint can step");
        let mut s = self.clone();
        let rest = key.strip_prefix("reset.").ok_or_else(unknown)?;
        match rest {
            "gamma" => s.gamma = Some(value),
            "fr_hz" => s.fr_hz = Some(value),
            "zeta" => s.zeta = Some(value),
            _ => {
                let (list, rest) = rest.split_once('[').ok_or_else(unknown)?;
                let (index, field) = rest.split_once("].").ok_or_else(unknown)?;
                let i: usize = index.parse().map_err(|_| unknown())?;
                let specs = match list {
                    "pre" => &mut s.pre,
                    "trigger" => &mut s.trigger,
                    "parallel" => &mut s.parallel,
                    _ => return Err(unknown()),
                };
                let spec = specs.get_mut(i).ok_or_else(unknown)?;
                let mut fields = serde_json::to_value(&*spec).map_err(|_| unknown())?;
                match fields.get_mut(field) {
                    Some(x) if x.is_f64() => *x = serde_json::Value::from(value),
                    _ => return Err(unknown()),
                }
                *spec = serde_json::from_value(fields).map_err(|e| invalid(key, e.to_string()))?;
            }
        }
        Ok(s)
    }

    /// The block lists by their key.
    fn lists(&self) -> [(&'static str, &[BlockSpec]); 3] {
        [
            ("pre", &self.pre),
            ("trigger", &self.trigger),
            ("parallel", &self.parallel),
        ]
    }

    /// The number of states the reset part adds to the loop (for the loop-order limit).
    pub fn order(request: &ResetRequest) -> usize {
        let c = &request.controller;
        let pre: usize = c
            .pre()
            .blocks
            .iter()
            .map(|b| match b {
                Block::Rational { tf, .. } => tf.order(),
                _ => 0,
            })
            .sum();
        pre + c.combined().order() + c.trigger().map_or(0, TransferFunction::order)
    }

    fn element(&self) -> Result<ResetElement> {
        use ResetElementKind as K;
        let kind = self.element.as_str();
        let used: &[&str] = match self.element {
            K::Fore => &["gamma", "fr_hz"],
            K::Gfore => &["gamma", "fr_hz", "order"],
            K::Clegg => &["gamma"],
            K::Sore => &["gamma", "fr_hz", "zeta"],
            K::StateSpace => &["gamma", "a_r", "b_r", "c_r", "d_r", "a_rho"],
        };
        for (key, given) in [
            ("gamma", self.gamma.is_some()),
            ("fr_hz", self.fr_hz.is_some()),
            ("zeta", self.zeta.is_some()),
            ("order", self.order.is_some()),
            ("a_r", self.a_r.is_some()),
            ("b_r", self.b_r.is_some()),
            ("c_r", self.c_r.is_some()),
            ("d_r", self.d_r.is_some()),
            ("a_rho", self.a_rho.is_some()),
        ] {
            if given && !used.contains(&key) {
                return Err(invalid(
                    key,
                    format!("is not used by element = \"{kind}\" (it takes {used:?})"),
                ));
            }
        }
        let need = |key: &str, v: Option<f64>| {
            v.ok_or_else(|| invalid(key, format!("is required with element = \"{kind}\"")))
        };
        match self.element {
            K::Fore => ResetElement::fore(need("fr_hz", self.fr_hz)?, need("gamma", self.gamma)?),
            K::Gfore => ResetElement::gfore_of_order(
                need("fr_hz", self.fr_hz)?,
                need("gamma", self.gamma)?,
                self.order.unwrap_or(1),
            ),
            K::Clegg => {
                let g = resetshape::error::reset_factor("gamma", need("gamma", self.gamma)?)?;
                ResetElement::new(
                    "Clegg",
                    DMatrix::zeros(1, 1),
                    DVector::from_element(1, 1.0),
                    RowDVector::from_element(1, 1.0),
                    0.0,
                    DMatrix::from_element(1, 1, g),
                )
            }
            K::Sore => ResetElement::sore(
                need("fr_hz", self.fr_hz)?,
                need("zeta", self.zeta)?,
                need("gamma", self.gamma)?,
            ),
            K::StateSpace => self.state_space_element(),
        }
    }

    fn state_space_element(&self) -> Result<ResetElement> {
        let need = |key: &str, v: &Option<Vec<Vec<f64>>>| -> Result<Vec<Vec<f64>>> {
            v.clone()
                .ok_or_else(|| invalid(key, "is required with element = \"state_space\""))
        };
        let a = need("a_r", &self.a_r)?;
        let n = a.len();
        if n == 0 || n > resetshape::limits::MAX_RESET_ORDER {
            return Err(invalid(
                "a_r",
                format!(
                    "must have 1 to {} rows, got {n}",
                    resetshape::limits::MAX_RESET_ORDER
                ),
            ));
        }
        let a_rho = match (&self.a_rho, self.gamma) {
            (Some(m), None) => m.clone(),
            (None, Some(g)) => {
                let g = resetshape::error::reset_factor("gamma", g)?;
                (0..n)
                    .map(|i| (0..n).map(|j| if i == j { g } else { 0.0 }).collect())
                    .collect()
            }
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "gamma",
                    "give a_rho or gamma (A_ρ = γ I), not both",
                ))
            }
            (None, None) => {
                return Err(invalid(
                    "a_rho",
                    "is required with element = \"state_space\" (or gamma for A_ρ = γ I)",
                ))
            }
        };
        let b = need("b_r", &self.b_r)?;
        let c = need("c_r", &self.c_r)?;
        for (key, rows, (r, cols)) in [
            ("a_r", &a, (n, n)),
            ("b_r", &b, (n, 1)),
            ("c_r", &c, (1, n)),
            ("a_rho", &a_rho, (n, n)),
        ] {
            if rows.len() != r || rows.iter().any(|row| row.len() != cols) {
                return Err(invalid(
                    key,
                    format!(
                        "must be {r}×{cols} (rows as nested arrays, an element with {n} \
                         states), got {} rows of lengths {:?}",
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
        let d = finite("d_r", self.d_r.unwrap_or(0.0))?;
        ResetElement::new(
            "state-space reset",
            DMatrix::from_fn(n, n, |i, j| a[i][j]),
            DVector::from_fn(n, |i, _| b[i][0]),
            RowDVector::from_fn(n, |_, j| c[0][j]),
            d,
            DMatrix::from_fn(n, n, |i, j| a_rho[i][j]),
        )
    }

    /// The blocks of `reset.<list>`; `delays` says whether a `delay_s` is allowed there.
    fn blocks(
        &self,
        list: &str,
        specs: &[BlockSpec],
        base_dir: &Path,
        delays: bool,
    ) -> Result<Vec<Block>> {
        let mut out = Vec::new();
        for (i, spec) in specs.iter().enumerate() {
            let at = format!("reset.{list}[{i}]");
            if !delays && spec.delay_s().is_some_and(|t| t > 0.0) {
                return Err(invalid(
                    format!("{at}.delay_s"),
                    format!(
                        "a delay in the reset {list} path is not supported (its realisation \
                         joins the reset element, which needs a finite state); put the \
                         delay in [reset.pre], [[linear]] or the plant"
                    ),
                ));
            }
            let blocks = spec.blocks(base_dir).map_err(|e| e.within(&at))?;
            for b in &blocks {
                match b {
                    Block::Rational { tf, .. } => crate::block_spec::reject_unstable(tf, &at)?,
                    Block::Delay(_) => {}
                    _ => {
                        return Err(invalid(
                            at,
                            "must be a rational block (gain, pi, lead, lowpass, notch, tf, \
                             zpk, ss, …): a measured FRF has no realisation for the reset \
                             part",
                        ))
                    }
                }
            }
            out.extend(blocks);
        }
        Ok(out)
    }

    /// The product of the rational blocks of `reset.<list>`; `None` for an empty list.
    fn rational(
        &self,
        list: &str,
        specs: &[BlockSpec],
        base_dir: &Path,
    ) -> Result<Option<TransferFunction>> {
        let blocks = self.blocks(list, specs, base_dir, false)?;
        let mut tf: Option<TransferFunction> = None;
        for b in &blocks {
            if let Block::Rational { tf: t, .. } = b {
                tf = Some(match tf {
                    None => t.clone(),
                    Some(acc) => acc.series(t, list).map_err(|e| e.within("reset"))?,
                });
            }
        }
        Ok(tf)
    }
}
