//! rone's problems one step at a time, for the Gymnasium environments of
//! `python/rone/gym.py`: `rone/DoublePole-v0`, the library's physics, observations and
//! failure test, with an episode's scoring (1 per balanced step, 0 for the failing one),
//! so that the rewards of an episode sum to the balanced steps that `rone eval` scores;
//! and `rone/SwarmForaging-v0`, the library's swarm world and senses, every robot's
//! observation in a row and every robot's action in a row, rewarded with the items
//! released in the nest, whose sum is the episode's score in rone.

use crate::values::{check_length, float_vector, to_python, toml_table};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rone::config::ProblemConfig;
use rone::problems::Problem;
use rone::problems::double_pole::{DoublePole, State};
use rone::problems::swarm::senses::{self, INPUTS, Scratch};
use rone::problems::swarm::world::World;
use rone::problems::swarm::{OUTPUTS, SwarmConfig, SwarmForaging};
use rone::variation::{Conditions, VariationSpace};

/// The `[problem]` section `name` with the keyword arguments `keys` of the environment
/// `origin`, checked as an experiment's is.
fn problem_config(
    origin: &str,
    name: &str,
    keys: Option<&Bound<'_, PyDict>>,
) -> PyResult<ProblemConfig> {
    let mut table = toml_table(origin, keys)?;
    table.insert("name".into(), toml::Value::String(name.into()));
    ProblemConfig::from_checked_table(table, origin)
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// What the episodes of every problem show Python: the variation space, an episode's
/// steps and the problem's description (the base of each problem's episode class).
#[pyclass(subclass, module = "rone._rone")]
pub struct ProblemEpisode {
    space: VariationSpace,
    max_steps: u32,
    /// The problem's description, as a controller file records it.
    description: serde_json::Value,
}

impl ProblemEpisode {
    /// The base of an episode of `problem` (configured by `config`) of `max_steps`.
    fn of(problem: &dyn Problem, config: &ProblemConfig, max_steps: u32) -> Self {
        ProblemEpisode {
            space: problem.variation_space().clone(),
            max_steps,
            description: config.description(),
        }
    }

    /// `conditions` as one value per parameter, checked for length.
    fn values(&self, conditions: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let values = float_vector(conditions, "conditions")?;
        check_length(&values, self.space.len(), "conditions")?;
        Ok(values)
    }
}

#[pymethods]
impl ProblemEpisode {
    /// The names of a condition's values, in order.
    #[getter]
    fn parameters(&self) -> Vec<String> {
        self.space
            .parameters
            .iter()
            .map(|p| p.name.clone())
            .collect()
    }

    /// The lowest value of each parameter.
    #[getter]
    fn low(&self) -> Vec<f64> {
        self.space.parameters.iter().map(|p| p.low).collect()
    }

    /// The highest value of each parameter.
    #[getter]
    fn high(&self) -> Vec<f64> {
        self.space.parameters.iter().map(|p| p.high).collect()
    }

    /// Steps of a full episode.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.max_steps
    }

    /// The problem as a controller file describes it (name, variant, changed keys).
    #[getter]
    fn description<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.description)
    }
}

/// One double-pole episode, stepped from Python.
#[pyclass(extends = ProblemEpisode, module = "rone._rone")]
pub struct DoublePoleEpisode {
    problem: DoublePole,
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
    fn new(keys: Option<&Bound<'_, PyDict>>) -> PyResult<PyClassInitializer<Self>> {
        let config = problem_config("rone/DoublePole-v0", "double-pole", keys)?;
        let ProblemConfig::DoublePole(double_pole) = &config else {
            unreachable!("the name is double-pole")
        };
        let problem = DoublePole::new(double_pole);
        let base = ProblemEpisode::of(&problem, &config, problem.max_steps());
        Ok(
            PyClassInitializer::from(base).add_subclass(DoublePoleEpisode {
                problem,
                state: None,
                steps: 0,
                done: true,
            }),
        )
    }

    /// Values the controller observes each step.
    #[getter]
    fn observation_size(&self) -> usize {
        self.problem.observation_size()
    }

    /// Starts an episode from `conditions` (one value per parameter, the initial state)
    /// and returns the first observation.
    fn reset<'py>(
        mut this: PyRefMut<'py, Self>,
        conditions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let values = this.as_super().values(conditions)?;
        let state: State = std::array::from_fn(|i| values[i]);
        this.state = Some(state);
        this.steps = 0;
        this.done = false;
        Ok(this.observation(conditions.py(), &state))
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

/// One swarm-foraging episode, stepped from Python: every robot observes and acts each
/// step (one controller for all in rone; here whatever drives them).
#[pyclass(extends = ProblemEpisode, module = "rone._rone")]
pub struct SwarmEpisode {
    problem: SwarmForaging,
    config: SwarmConfig,
    /// The world, None before the first reset.
    world: Option<World>,
    scratch: Scratch,
    /// Steps taken in this episode.
    steps: u32,
}

impl SwarmEpisode {
    /// Every robot's inputs, a row each.
    fn observation<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let world = self.world.as_ref().expect("a started episode has a world");
        let rows: Vec<Vec<f64>> = (0..world.robots.len())
            .map(|i| senses::inputs(world, i, &mut self.scratch).to_vec())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }
}

#[pymethods]
impl SwarmEpisode {
    /// The swarm with the keys of an experiment file's `[problem]` section (with
    /// `name = "swarm-foraging"`, such as `robots = 10`).
    #[new]
    #[pyo3(signature = (**keys))]
    fn new(keys: Option<&Bound<'_, PyDict>>) -> PyResult<PyClassInitializer<Self>> {
        let config = problem_config("rone/SwarmForaging-v0", "swarm-foraging", keys)?;
        let ProblemConfig::SwarmForaging(swarm) = &config else {
            unreachable!("the name is swarm-foraging")
        };
        let problem = SwarmForaging::new(swarm);
        let base = ProblemEpisode::of(&problem, &config, swarm.steps);
        Ok(PyClassInitializer::from(base).add_subclass(SwarmEpisode {
            problem,
            config: swarm.clone(),
            world: None,
            scratch: Scratch::default(),
            steps: 0,
        }))
    }

    /// The robots.
    #[getter]
    fn robots(&self) -> u32 {
        self.config.robots
    }

    /// Values a robot observes each step.
    #[getter]
    fn observation_size(&self) -> usize {
        INPUTS
    }

    /// Values a robot sets each step: its left and right wheels (fractions of the top
    /// speed), its front and rear LEDs (on when above 0).
    #[getter]
    fn action_size(&self) -> usize {
        OUTPUTS
    }

    /// Starts the episode of `conditions` (one value per parameter) and `episode_seed`
    /// (which places robots whose start is taken) and returns every robot's inputs.
    fn reset<'py>(
        mut this: PyRefMut<'py, Self>,
        conditions: &Bound<'py, PyAny>,
        episode_seed: u64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let values = this.as_super().values(conditions)?;
        let world = this.problem.start(&Conditions {
            values,
            episode_seed,
        });
        this.world = Some(world);
        this.steps = 0;
        this.observation(conditions.py())
    }

    /// One step under `actions` (every robot's 4 values in a row, robot after robot):
    /// every robot's inputs, the items released in this step, and whether it was the
    /// episode's last.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, f64, bool)> {
        if self.world.is_none() || self.steps >= self.config.steps {
            return Err(PyRuntimeError::new_err(
                "the episode has ended: reset() before step()",
            ));
        }
        let world = self.world.as_mut().expect("checked above");
        let actions = float_vector(actions, "actions")?;
        check_length(&actions, world.robots.len() * OUTPUTS, "actions")?;
        let rows = actions.chunks_exact(OUTPUTS);
        let wheels: Vec<(f64, f64)> = rows.clone().map(|a| (a[0], a[1])).collect();
        let leds: Vec<(bool, bool)> = rows.map(|a| (a[2] > 0.0, a[3] > 0.0)).collect();
        let before = world.released;
        world.step(&wheels, &leds);
        let released = f64::from(world.released - before);
        self.steps += 1;
        Ok((
            self.observation(py)?,
            released,
            self.steps == self.config.steps,
        ))
    }
}

/// Adds the classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ProblemEpisode>()?;
    m.add_class::<DoublePoleEpisode>()?;
    m.add_class::<SwarmEpisode>()
}
