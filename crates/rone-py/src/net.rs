//! The networks: `rone.Network`, a fixed network built from its shape and parameters
//! (the layout of a controller file's `network` and `parameters`), and
//! `rone.load_controller`, a saved controller (`best.json`), fixed or NEAT, with its
//! record. Both step exactly as the library's controllers step in an episode.

use crate::values::{check_length, float_vector, to_python};
use numpy::PyArray1;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use rone::body::{ControllerBody, NetworkController};
use rone::config::ControllerConfig;
use rone::controller::{ControllerError, ControllerFile};
use rone::net::{Controller, NetworkKind, NetworkSpec};
use std::path::PathBuf;

/// A controller that steps: a fixed network or a NEAT one.
#[pyclass(module = "rone", name = "Network")]
pub struct PyNetwork {
    /// What a controller file holds of it.
    body: ControllerBody,
    /// The controller, with its state.
    controller: Box<dyn Controller + Send + Sync>,
    /// The record of a loaded controller file (its problem, performance, …), if loaded.
    record: Option<serde_json::Value>,
}

impl PyNetwork {
    /// The controller of `body` (checked), with `record`.
    fn from_body(body: ControllerBody, record: Option<serde_json::Value>) -> PyResult<Self> {
        body.check()
            .map_err(|why| PyValueError::new_err(format!("rone.Network: {why}")))?;
        let controller = body.encoding().owned_controller(body.genotype());
        Ok(PyNetwork {
            body,
            controller,
            record,
        })
    }
}

/// `name` as a value of `key` (an activation or an action mapping), or a ValueError
/// naming the key and what `allowed` holds.
fn named<T: serde::de::DeserializeOwned>(key: &str, name: &str, allowed: &str) -> PyResult<T> {
    serde_json::from_value(serde_json::Value::String(name.into())).map_err(|_| {
        PyValueError::new_err(format!(
            "rone.Network: {key} = {name:?} is not allowed: expected {allowed}"
        ))
    })
}

/// `name` as a network kind, or a ValueError naming what is allowed.
fn parse_kind(name: &str) -> PyResult<NetworkKind> {
    name.parse().map_err(|e: rone::config::UnknownName| {
        PyValueError::new_err(format!("rone.Network: kind: {e}"))
    })
}

/// The network of `controller` (the keys of the same names) for `inputs` and `outputs`,
/// checked by the library's own checks of a `[controller]` section; `hidden` as the
/// key holds it (a count beyond i64 saturates, and is refused as too large).
fn spec(
    inputs: usize,
    hidden: usize,
    outputs: usize,
    controller: ControllerConfig,
) -> PyResult<NetworkSpec> {
    if inputs == 0 || outputs == 0 {
        return Err(PyValueError::new_err(
            "rone.Network: a network needs at least one input and one output",
        ));
    }
    ControllerConfig {
        hidden: i64::try_from(hidden).unwrap_or(i64::MAX),
        ..controller
    }
    .network(inputs, outputs, "rone.Network")
    .map_err(|why| PyValueError::new_err(why.to_string()))
}

#[pymethods]
impl PyNetwork {
    /// A fixed network of `kind` (`feed-forward`, `elman`, `fully-recurrent` or `lstm`)
    /// with `inputs`, `hidden` and `outputs` units over the flat `parameters` (biases
    /// first, then each receiver's weights, as in a controller file), reset. The keyword
    /// arguments are the `[controller]` keys of the same names.
    #[new]
    #[pyo3(signature = (kind, inputs, hidden, outputs, parameters, activation = "tanh", output_activation = "tanh", bias_input = None, action = "identity"))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments
    fn new(
        kind: &str,
        inputs: usize,
        hidden: usize,
        outputs: usize,
        parameters: &Bound<'_, PyAny>,
        activation: &str,
        output_activation: &str,
        bias_input: Option<f64>,
        action: &str,
    ) -> PyResult<Self> {
        const ACTIVATIONS: &str = "tanh, logistic or linear";
        let controller = ControllerConfig {
            kind: parse_kind(kind)?,
            activation: named("activation", activation, ACTIVATIONS)?,
            output_activation: named("output_activation", output_activation, ACTIVATIONS)?,
            bias_input,
            action: named("action", action, "identity or centred")?,
            ..ControllerConfig::default()
        };
        let network = spec(inputs, hidden, outputs, controller)?;
        let parameters = float_vector(parameters, "rone.Network: parameters")?;
        check_length(
            &parameters,
            network.parameter_count(),
            &format!("rone.Network: parameters of a {kind} {inputs}-{hidden}-{outputs} network"),
        )?;
        Self::from_body(
            ControllerBody::Network(NetworkController {
                network,
                parameters,
            }),
            None,
        )
    }

    /// The network of a controller file's body in JSON (what `to_json()` gives): a
    /// fixed network's `network` and `parameters`, or NEAT's `genome` and
    /// `activation_order`; checked, reset.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let body: ControllerBody = serde_json::from_str(text).map_err(|e| {
            PyValueError::new_err(format!(
                "rone.Network.from_json: not a controller body: {e}"
            ))
        })?;
        Self::from_body(body, None)
    }

    /// The body of a controller file, as JSON text (`from_json` reads it back).
    fn to_json(&self) -> String {
        serde_json::to_string(&self.body).expect("a body serialises")
    }

    /// The number of parameters of a fixed network of this shape.
    #[staticmethod]
    #[pyo3(signature = (kind, inputs, hidden, outputs, bias_input = None))]
    fn parameter_count(
        kind: &str,
        inputs: usize,
        hidden: usize,
        outputs: usize,
        bias_input: Option<f64>,
    ) -> PyResult<usize> {
        let controller = ControllerConfig {
            kind: parse_kind(kind)?,
            bias_input,
            ..ControllerConfig::default()
        };
        let network = spec(inputs, hidden, outputs, controller)?;
        Ok(network.parameter_count())
    }

    /// Sets the state to its start, as at the beginning of an episode.
    fn reset(&mut self) {
        self.controller.reset();
    }

    /// One step: reads the observation (`inputs` numbers) and returns the outputs.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        observation: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let observation = float_vector(observation, "observation")?;
        check_length(&observation, self.inputs(), "observation")?;
        Ok(PyArray1::from_slice(py, self.controller.step(&observation)))
    }

    /// The kind: `feed-forward`, `elman`, `fully-recurrent`, `lstm` or `neat`.
    #[getter]
    fn kind(&self) -> String {
        match &self.body {
            ControllerBody::Network(c) => c.network.kind.to_string(),
            ControllerBody::Neat(_) => "neat".into(),
        }
    }

    /// Number of inputs.
    #[getter]
    fn inputs(&self) -> usize {
        self.body.encoding().inputs()
    }

    /// Number of outputs.
    #[getter]
    fn outputs(&self) -> usize {
        self.body.encoding().outputs()
    }

    /// The flat parameter vector (a copy); None for NEAT, whose genome is in `to_dict()`.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match &self.body {
            ControllerBody::Network(c) => Some(PyArray1::from_slice(py, &c.parameters)),
            ControllerBody::Neat(_) => None,
        }
    }

    /// The record of a controller file (`format`, `problem`, `performance`, `fitness`,
    /// `generation`, `evaluations`, `seed`), or None for a network built here.
    #[getter]
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.record.as_ref().map(|r| to_python(py, r)).transpose()
    }

    /// The network as a controller file holds it: `network` and `parameters` (or
    /// NEAT's `genome` and `activation_order`).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = serde_json::to_value(&self.body).expect("a body serialises");
        to_python(py, &value)
    }

    fn __repr__(&self) -> String {
        match &self.body {
            ControllerBody::Network(c) => format!(
                "rone.Network({:?}, {}, {}, {}, <{} parameters>)",
                c.network.kind.to_string(),
                c.network.inputs,
                c.network.hidden,
                c.network.outputs,
                c.parameters.len()
            ),
            ControllerBody::Neat(c) => format!(
                "rone.Network(neat, {} inputs, {} outputs, {} neurons computed)",
                c.network.inputs,
                c.network.outputs,
                c.activation_order.len()
            ),
        }
    }
}

/// The controller saved at `path` (a `rone-controller/1` file such as a run's
/// `best.json`), checked, reset, with its record.
#[pyfunction]
pub fn load_controller(path: PathBuf) -> PyResult<PyNetwork> {
    let (file, _) = ControllerFile::read(&path).map_err(|e| match e {
        ControllerError::Read(_) => PyOSError::new_err(e.to_string()),
        // What the file holds (its format, its values): a ValueError.
        _ => PyValueError::new_err(e.to_string()),
    })?;
    let mut record = serde_json::to_value(&file).expect("a controller file serialises");
    if let serde_json::Value::Object(keys) = &mut record {
        for body_key in ["network", "parameters", "genome", "activation_order"] {
            keys.remove(body_key);
        }
    }
    PyNetwork::from_body(file.body, Some(record))
}

/// Adds the class and the function to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyNetwork>()?;
    m.add_function(wrap_pyfunction!(load_controller, m)?)?;
    Ok(())
}
