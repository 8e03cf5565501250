//! The controller file, format `rone-controller/1`: a JSON object that other tools can
//! read, holding everything needed to rebuild and re-run an evolved controller.
//!
//! ```json
//! {
//!   "format": "rone-controller/1",
//!   "problem": {"name": "double-pole", "variant": "extended"},
//!   "network": {"kind": "fully-recurrent", "inputs": 3, "hidden": 10, "outputs": 1,
//!               "activation": "tanh", "output_activation": "tanh"},
//!   "parameters": [0.12, -0.5, ...],
//!   "performance": 0.61, "fitness": 0.65, "generation": 812, "evaluations": 471000,
//!   "seed": 1
//! }
//! ```
//!
//! - `problem`: the problem's name and variant and every parameter that differs from
//!   that variant's default (keys as in the experiment file's `[problem]` section).
//! - `network`: the shape; `parameters` the flat vector in the layout of [`crate::net`].
//! - `performance`: mean score on the run's post-evaluation conditions; `fitness`: mean
//!   score on the evaluation conditions of its generation; `generation` (from 0) and
//!   `evaluations` (episodes used by the run when it was found); `seed`: the run's seed.

use crate::config::{ProblemConfig, describe_schema_error};
use crate::net::NetworkSpec;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The format tag of this version.
pub const FORMAT: &str = "rone-controller/1";

/// A saved controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// The problem it was evolved on (see the module docs).
    pub problem: serde_json::Value,
    /// The network's shape.
    pub network: NetworkSpec,
    /// The flat parameter vector.
    pub parameters: Vec<f64>,
    /// Mean score on the post-evaluation conditions.
    pub performance: f64,
    /// Mean score on its generation's evaluation conditions.
    pub fitness: f64,
    /// The generation it was born in, from 0.
    pub generation: u64,
    /// Episodes the run had used when it was found.
    pub evaluations: u64,
    /// The run's master seed.
    pub seed: u64,
}

/// Why a controller file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a controller of this format.
    #[error("{path}: not a {FORMAT} controller file: {message}")]
    Format {
        /// The file.
        path: String,
        /// What was wrong.
        message: String,
    },
}

impl ControllerFile {
    /// Reads and checks the controller at `path`: its format tag, problem, and that the
    /// parameter vector fits the network.
    pub fn read(path: &Path) -> Result<(Self, ProblemConfig), ControllerError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ControllerError::Read {
            path: name.clone(),
            source,
        })?;
        let format = |message: String| ControllerError::Format {
            path: name.clone(),
            message,
        };
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format(format!("invalid JSON: {e}")))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => return Err(format(format!("its format is {other:?}"))),
            None => return Err(format("it has no \"format\" field".into())),
        }
        let file: ControllerFile = serde_path_to_error::deserialize(value)
            .map_err(|e| format(describe_schema_error(e, "")))?;
        let problem: ProblemConfig = serde_path_to_error::deserialize(file.problem.clone())
            .map_err(|e| format(describe_schema_error(e, "problem.")))?;
        let expected = file.network.parameter_count();
        if file.parameters.len() != expected {
            return Err(format(format!(
                "it has {} parameters but a {} {}-{}-{} network needs {expected}",
                file.parameters.len(),
                file.network.kind,
                file.network.inputs,
                file.network.hidden,
                file.network.outputs
            )));
        }
        let built = problem.build();
        if (built.observation_size(), built.action_size())
            != (file.network.inputs, file.network.outputs)
        {
            return Err(format(format!(
                "its network has {} inputs and {} outputs, but the problem has {} and {}",
                file.network.inputs,
                file.network.outputs,
                built.observation_size(),
                built.action_size()
            )));
        }
        if file.parameters.iter().any(|p| !p.is_finite()) {
            return Err(format("its parameters are not all finite numbers".into()));
        }
        Ok((file, problem))
    }

    /// The file's JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a controller always serialises")
    }
}
