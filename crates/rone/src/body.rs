//! A controller's body: a fixed network with its parameters, or a NEAT network with its
//! genome, in the serialisable form that a controller file (`rone-controller/1`, see
//! [`crate::controller`]) holds besides its record. It knows nothing of the experiment
//! file, so that a problem may use it: the car problem hands a body to the driver module
//! inside TORCS.

use crate::neat::genome::{Genome, GenomeError};
use crate::neat::network::NeatNetwork;
use crate::net::{NetworkSizeError, NetworkSpec};
use crate::search::{Encoding, Genotype, NeatSpec};
use serde::{Deserialize, Serialize};

/// A fixed network: its shape and parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkController {
    /// The network's shape.
    pub network: NetworkSpec,
    /// The flat parameter vector.
    pub parameters: Vec<f64>,
}

/// The tag of a NEAT controller's `network`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NeatKind {
    /// `"neat"`.
    Neat,
}

/// A NEAT controller's `network`: its interface.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeatNetworkSpec {
    /// Always `neat`.
    pub kind: NeatKind,
    /// Number of input units.
    pub inputs: usize,
    /// Number of output neurons.
    pub outputs: usize,
    /// The bias unit's constant value.
    pub bias_input: f64,
}

/// A NEAT network: its interface, genome and activation order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NeatController {
    /// Inputs, outputs and the bias unit's value.
    pub network: NeatNetworkSpec,
    /// The genome.
    pub genome: Genome,
    /// The ids of the neurons computed each step, in order (derived from the genome).
    pub activation_order: Vec<u32>,
}

/// What a controller file holds besides its record: a fixed network or a NEAT one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ControllerBody {
    /// A fixed network.
    Network(NetworkController),
    /// A NEAT network.
    Neat(NeatController),
}

impl ControllerBody {
    /// The body of `genotype` encoded by `encoding`.
    ///
    /// # Panics
    /// If the genotype is not of the encoding's kind.
    pub fn new(encoding: &Encoding, genotype: &Genotype) -> Self {
        match (encoding, genotype) {
            (Encoding::Network(spec), Genotype::Vector(parameters)) => {
                ControllerBody::Network(NetworkController {
                    network: *spec,
                    parameters: parameters.clone(),
                })
            }
            (Encoding::Neat(spec), Genotype::Neat(genome)) => {
                ControllerBody::Neat(NeatController {
                    network: NeatNetworkSpec {
                        kind: NeatKind::Neat,
                        inputs: spec.inputs,
                        outputs: spec.outputs,
                        bias_input: spec.bias_input,
                    },
                    genome: genome.clone(),
                    activation_order: NeatNetwork::new(genome, spec.bias_input).evaluation_order(),
                })
            }
            _ => panic!("a genotype of another kind than the encoding's"),
        }
    }

    /// How the genotype becomes a controller.
    pub fn encoding(&self) -> Encoding {
        match self {
            ControllerBody::Network(c) => Encoding::Network(c.network),
            ControllerBody::Neat(c) => Encoding::Neat(NeatSpec {
                inputs: c.network.inputs,
                outputs: c.network.outputs,
                bias_input: c.network.bias_input,
            }),
        }
    }

    /// The genotype.
    pub fn genotype(&self) -> Genotype {
        match self {
            ControllerBody::Network(c) => Genotype::Vector(c.parameters.clone()),
            ControllerBody::Neat(c) => Genotype::Neat(c.genome.clone()),
        }
    }

    /// Checks that the genotype fits the network (parameter count, finite values, a
    /// well-formed genome with its own activation order).
    pub fn check(&self) -> Result<(), GenotypeError> {
        match self {
            ControllerBody::Network(NetworkController {
                network,
                parameters,
            }) => {
                network.check_size()?;
                let expected = network.parameter_count();
                if parameters.len() != expected {
                    return Err(GenotypeError::ParameterCount {
                        found: parameters.len(),
                        network: *network,
                        expected,
                    });
                }
                if parameters.iter().any(|p| !p.is_finite()) {
                    return Err(GenotypeError::NotFinite);
                }
            }
            ControllerBody::Neat(NeatController {
                network,
                genome,
                activation_order,
            }) => {
                genome.check(network.inputs, network.outputs)?;
                if !network.bias_input.is_finite() {
                    return Err(GenotypeError::BiasInput);
                }
                let order = NeatNetwork::new(genome, network.bias_input).evaluation_order();
                if *activation_order != order {
                    return Err(GenotypeError::ActivationOrder {
                        found: activation_order.clone(),
                        expected: order,
                    });
                }
            }
        }
        Ok(())
    }
}

/// Why a controller's genotype does not fit its network ([`ControllerBody::check`]).
#[derive(Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GenotypeError {
    /// The network is larger than rone can hold.
    #[error("its network is too large: {0}")]
    NetworkSize(#[from] NetworkSizeError),
    /// The parameters are not as many as the network has.
    #[error(
        "it has {found} parameters but a {} {}-{}-{} network needs {expected}",
        network.kind, network.inputs, network.hidden, network.outputs
    )]
    ParameterCount {
        /// How many it has.
        found: usize,
        /// The network.
        network: NetworkSpec,
        /// How many the network has.
        expected: usize,
    },
    /// A parameter is not a finite number.
    #[error("its parameters are not all finite numbers")]
    NotFinite,
    /// The NEAT genome is malformed.
    #[error("in `genome`: {0}")]
    Genome(#[from] GenomeError),
    /// The NEAT network's bias input is not a finite number.
    #[error("`network.bias_input` is not a finite number")]
    BiasInput,
    /// The recorded activation order is not the genome's.
    #[error("`activation_order` is {found:?}, but the genome's is {expected:?}")]
    ActivationOrder {
        /// The order recorded.
        found: Vec<u32>,
        /// The genome's.
        expected: Vec<u32>,
    },
}
