//! The application layer of resetshape: what the `resetshape` commands do, for a
//! configuration. The method itself is the crate [`resetshape`]; this crate turns
//! configuration files, flags and model files into its inputs, runs one job per command
//! and writes every output through one writer ([`output::OutputSet`]).
//!
//! - [`config`]: the TOML configuration and its validation into a [`Problem`](config::Problem);
//! - [`config_reference`]: every key of the configuration with unit, default and bound
//!   (`docs/config.md` is generated from it);
//! - [`design`]: the `design` job (every design for one problem, with stability verdicts);
//! - [`df_text`]: the line `design` prints on the describing functions' prediction error;
//! - [`time_response`]: the `simulate` job (time-domain comparison);
//! - [`curves`]: the `analyze` job's CSV tables;
//! - [`hysteresis_steps`]: the `hysteresis steps` job (the CgLp loop with a hysteretic stage);
//! - [`verify`]: the `verify` job (every designed loop against the hysteretic stage, and
//!   the κ̄ whose design keeps its promise);
//! - [`report`]: the HTML report with its figures;
//! - [`choice`]: the named choices of the commands (element, format, model family, …), listed once;
//! - [`commands`]: one function per command (load, run, write the files);
//! - [`fixed_config`]: `design --save-config`, the design as a fixed configuration;
//! - [`files`]: every input file read in one place (regular files only, bounded in size);
//! - [`reset_config`]: the `[reset]` section, the general reset controller;
//! - [`hysteresis_fit`]: the `hysteresis fit` / `hysteresis gain` jobs and the saved model file;
//! - [`output`]: the single writer of a run's outputs (files, folders, standard output);
//! - [`target`]: the design for the target (`[implementation]`): sampled options, KP and margins of the loop it runs;
//! - [`serve`]: `resetshape serve`, the designer in the browser (a local web server over
//!   the jobs above);
//! - [`text`]: what the commands print;
//! - [`hint_text`]: what `design` prints about a proposed controller and its hints.

pub mod block_spec;
pub mod choice;
pub mod commands;
pub mod config;
pub mod config_reference;
pub mod curves;
pub mod defaults;
pub mod design;
pub mod df_text;
pub mod files;
pub mod fixed_config;
pub mod hint_text;
pub mod hysteresis_fit;
pub mod hysteresis_steps;
pub mod output;
pub mod report;
pub mod reset_config;
pub mod serve;
pub mod target;
pub mod text;
pub mod time_response;
pub mod verify;
