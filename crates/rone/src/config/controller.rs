//! The `[controller]` section: the network the vector algorithms evolve (NEAT grows its
//! own and has no such section), its kind, hidden neurons and activations, with their
//! defaults and the checks of its size.

use super::ConfigError;
use crate::net::{ActionMap, Activation, NetworkKind, NetworkSpec};
use serde::{Deserialize, Serialize};

/// The `[controller]` section: the network evolved.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// `fully-recurrent` (default), `elman`, `feed-forward` or `lstm`.
    pub kind: NetworkKind,
    /// Hidden neurons (10); 0 is allowed for `feed-forward` (a perceptron) and
    /// `fully-recurrent`.
    pub hidden: i64,
    /// Hidden activation: `tanh` (default), `logistic` or `linear` (not used by `lstm`).
    pub activation: Activation,
    /// Output activation: `tanh` (default), `logistic` or `linear`.
    pub output_activation: Activation,
    /// Left out (default): a bias per hidden and output neuron. A number v: no such
    /// biases, and one more input of the constant value v (the paper's bias unit; 0.5
    /// in the lab's double pole).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_input: Option<f64>,
    /// `identity` (default): the actions are the outputs; `centred`: outputs in (0, 1)
    /// centred on ½, each action 2·(a − ½) (the paper's logistic motor neurons).
    #[serde(skip_serializing_if = "ActionMap::is_identity")]
    pub action: ActionMap,
}

impl ControllerConfig {
    /// The network of this section for a problem of `inputs` and `outputs`; `origin`
    /// names the section's source in an error.
    pub fn network(
        &self,
        inputs: usize,
        outputs: usize,
        origin: &str,
    ) -> Result<NetworkSpec, ConfigError> {
        let least = i64::from(!NetworkSpec::allows_no_hidden(self.kind));
        if self.hidden < least {
            return Err(ConfigError::Invalid {
                origin: origin.into(),
                key: "controller.hidden".into(),
                value: self.hidden.to_string(),
                expected: format!(
                    "at least {least} hidden neurons for a {} network",
                    self.kind
                ),
            });
        }
        let too_large = |message: &dyn std::fmt::Display| ConfigError::Invalid {
            origin: origin.into(),
            key: "controller.hidden".into(),
            value: self.hidden.to_string(),
            expected: format!("a smaller network ({message})"),
        };
        if self.hidden > NetworkSpec::MAX_UNITS as i64 {
            return Err(too_large(&format_args!(
                "at most {} hidden neurons",
                NetworkSpec::MAX_UNITS
            )));
        }
        if let Some(value) = self.bias_input.filter(|v| !v.is_finite()) {
            return Err(ConfigError::Invalid {
                origin: origin.into(),
                key: "controller.bias_input".into(),
                value: value.to_string(),
                expected: "a finite number, the bias input's constant value".into(),
            });
        }
        let spec = NetworkSpec {
            kind: self.kind,
            inputs,
            hidden: self.hidden as usize,
            outputs,
            activation: self.activation,
            output_activation: self.output_activation,
            bias_input: self.bias_input,
            action: self.action,
        };
        spec.check_size().map_err(|e| too_large(&e))?;
        Ok(spec)
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            kind: NetworkKind::FullyRecurrent,
            hidden: 10,
            activation: Activation::Tanh,
            output_activation: Activation::Tanh,
            bias_input: None,
            action: ActionMap::Identity,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::config::Experiment;

    #[test]
    fn lstm_controller_has_541_parameters() {
        let e = Experiment::load("[controller]\nkind = \"lstm\"\n", "t", &[]).unwrap();
        assert_eq!(e.encoding.network().unwrap().parameter_count(), 541);
    }
}
