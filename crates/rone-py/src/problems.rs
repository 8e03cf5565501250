//! The double pole one step at a time, for the Gymnasium environment
//! `rone/DoublePole-v0` (`python/rone/gym.py`): the library's physics, observations and
//! failure test, with an episode's scoring (1 per balanced step, 0 for the failing one),
//! so that the rewards of an episode sum to the balanced steps that `rone eval` scores.

use crate::values::{check_length, float_vector, to_python, toml_table};
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rone::config::ProblemConfig;
use rone::problems::Problem;
use rone::problems::double_pole::{DoublePole, State};

/// One double-pole episode, stepped from Python.
#[pyclass(module = "rone._rone")]
pub struct DoublePoleEpisode {
    problem: DoublePole,
    /// The problem's description, as a controller file records it.
    description: serde_json::Value,
    /// The state, None before the first reset.
    state: Option<State>,
    /// Control steps taken in this episode.
    steps: u32,
    /// Whether the episode has ended (failed or at its last step).
    done: bool,
}

impl DoublePoleEpisode {
    fn observation<'py>(&self, py: Python<'py>, state: &State) -> Bound<'py, PyArray1<f64>> {
        let mut obs = vec![0.0; self.problem.observation_size()];
        self.problem.observe(state, &mut obs);
        PyArray1::from_vec(py, obs)
    }
}

#[pymethods]
impl DoublePoleEpisode {
    /// The double pole with the keys of an experiment file's `[problem]` section (with
    /// `name = "double-pole"`, such as `variant = "extended"`).
    #[new]
    #[pyo3(signature = (**keys))]
    fn new(keys: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let origin = "rone/DoublePole-v0";
        let mut table = toml_table(origin, keys)?;
        table.insert("name".into(), toml::Value::String("double-pole".into()));
        let config = ProblemConfig::from_checked_table(table, origin)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let ProblemConfig::DoublePole(double_pole) = &config else {
            unreachable!("the name is double-pole")
        };
        Ok(DoublePoleEpisode {
            problem: DoublePole::new(double_pole),
            description: config.description(),
            state: None,
            steps: 0,
            done: true,
        })
    }

    /// The names of the condition's values (the initial state's components).
    #[getter]
    fn parameters(&self) -> Vec<String> {
        let space = self.problem.variation_space();
        space.parameters.iter().map(|p| p.name.clone()).collect()
    }

    /// The lowest value of each parameter.
    #[getter]
    fn low(&self) -> Vec<f64> {
        let space = self.problem.variation_space();
        space.parameters.iter().map(|p| p.low).collect()
    }

    /// The highest value of each parameter.
    #[getter]
    fn high(&self) -> Vec<f64> {
        let space = self.problem.variation_space();
        space.parameters.iter().map(|p| p.high).collect()
    }

    /// Values the controller observes each step.
    #[getter]
    fn observation_size(&self) -> usize {
        self.problem.observation_size()
    }

    /// Control steps of a full episode.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.problem.max_steps()
    }

    /// The problem as a controller file describes it (name, variant, changed keys).
    #[getter]
    fn description<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.description)
    }

    /// Starts an episode from `conditions` (one value per parameter, the initial state)
    /// and returns the first observation.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        conditions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let values = float_vector(conditions, "conditions")?;
        check_length(&values, self.problem.variation_space().len(), "conditions")?;
        let state: State = std::array::from_fn(|i| values[i]);
        self.state = Some(state);
        self.steps = 0;
        self.done = false;
        Ok(self.observation(py, &state))
    }

    /// One control step under `action` (the force's fraction in [−1, 1]): the
    /// observation, the reward (1 for a balanced step, 0 for the failing one), whether
    /// the episode failed, and whether it reached its last step.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        if self.done {
            return Err(PyRuntimeError::new_err(
                "the episode has ended: reset() before step()",
            ));
        }
        let state = self.state.as_mut().expect("a started episode has a state");
        self.problem.step(state, action);
        self.steps += 1;
        let failed = self.problem.failed(state);
        let last = !failed && self.steps >= self.problem.max_steps();
        self.done = failed || last;
        let state = *state;
        Ok((
            self.observation(py, &state),
            if failed { 0.0 } else { 1.0 },
            failed,
            last,
        ))
    }
}

/// Adds the class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<DoublePoleEpisode>()
}
