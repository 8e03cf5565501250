//! The ask/tell optimizers, one class for each algorithm of rone's list
//! ([`rone::with_algorithms`]: `rone.XNES`, `rone.SNES`, `rone.CMAES`, `rone.SSS`,
//! `rone.OpenAIES`, `rone.PGPE`), each a subclass of `rone.Optimizer`, which drives the library's
//! search exactly as `rone functions` does: generation g asks with the stream
//! `("ask", g)` of the seed, and a start drawn by the algorithm comes from `("init", 0)`.
//!
//! The keys are those of the experiment file's `[algorithm]` section, checked by the same
//! code (an unknown key or a value out of range is a `ValueError` naming it). Fitness is
//! maximised. NEAT is not among them: its candidates are networks that grow, not rows of
//! an array (`rone.evolve` runs it).

use crate::values::{check_length, float_vector, to_python, toml_table};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use rone::config::AlgorithmConfig;
use rone::optim::AlgorithmEntry;
use rone::search::{AnySearch, Genotype, Search};
use rone::seed::stream;

/// The format of a state dict (`Optimizer.state_dict()`).
const STATE_FORMAT: &str = "rone-optimizer/1";

/// An ask/tell optimizer over real vectors (maximising).
#[pyclass(subclass, module = "rone")]
pub struct Optimizer {
    /// The Python class's name, for messages.
    class: &'static str,
    /// The algorithm's name in the experiment file.
    name: &'static str,
    /// The dimension d.
    dim: usize,
    /// The seed of the random streams.
    seed: u64,
    /// Generations told so far.
    generation: u64,
    /// The candidates asked and not yet told, if any.
    pending: Option<usize>,
    /// The `[algorithm]` section with every key resolved.
    config: AlgorithmConfig,
    /// The search.
    search: AnySearch,
}

impl Optimizer {
    /// The optimizer `name` (the Python class `class`) of dimension `dim`, seeded by
    /// `seed`, starting at `x0` or at the algorithm's own initialisation, with `keys`.
    fn build(
        class: &'static str,
        name: &'static str,
        dim: usize,
        seed: u64,
        x0: Option<&Bound<'_, PyAny>>,
        keys: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let origin = format!("rone.{class}");
        if dim == 0 {
            return Err(PyValueError::new_err(format!(
                "{origin}: dim = 0 is not allowed: expected at least 1"
            )));
        }
        let mut table = toml_table(&origin, keys)?;
        if table.contains_key("name") {
            return Err(PyValueError::new_err(format!(
                "{origin}: name is not a key here: the class is the algorithm"
            )));
        }
        table.insert("name".into(), toml::Value::String(name.into()));
        let invalid = |e: rone::config::ConfigError| PyValueError::new_err(e.to_string());
        let section = AlgorithmConfig::from_table(table, &origin).map_err(invalid)?;
        let algorithm = section.resolve(dim, &origin).map_err(invalid)?;
        let start = x0
            .map(|x0| -> PyResult<Vec<f64>> {
                let x0 = float_vector(x0, &format!("{origin}: x0"))?;
                check_length(&x0, dim, &format!("{origin}: x0"))?;
                if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
                    return Err(PyValueError::new_err(format!(
                        "{origin}: x0[{i}] = {} is not allowed: expected a finite number",
                        x0[i]
                    )));
                }
                Ok(x0)
            })
            .transpose()?;
        let search = algorithm
            .vector_search(dim, start.as_deref(), &mut stream(seed, "init", 0))
            .expect("every class here is a vector optimizer");
        Ok(Optimizer {
            class,
            name,
            dim,
            seed,
            generation: 0,
            pending: None,
            config: algorithm.to_config(),
            search,
        })
    }

    /// The value of `key` in the state dict `state`, named in errors.
    fn state_item<'py>(state: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        state.get_item(key)?.ok_or_else(|| {
            PyValueError::new_err(format!("not a rone optimizer state: it has no {key:?}"))
        })
    }

    /// Replaces this optimizer's state with `state` (from [`Optimizer::state_dict`]),
    /// after checking that it is a state of this algorithm and dimension; with
    /// `same_settings`, also of the same settings (population, restarts).
    fn load(&mut self, state: &Bound<'_, PyDict>, same_settings: bool) -> PyResult<()> {
        let format: String = Self::state_item(state, "format")?.extract()?;
        if format != STATE_FORMAT {
            return Err(PyValueError::new_err(format!(
                "not a rone optimizer state: its format is {format:?}, expected {STATE_FORMAT:?}"
            )));
        }
        let name: String = Self::state_item(state, "algorithm")?.extract()?;
        let dim: usize = Self::state_item(state, "dim")?.extract()?;
        if name != self.name || dim != self.dim {
            return Err(PyValueError::new_err(format!(
                "a state of {name} in {dim} dimensions does not fit rone.{} in {}",
                self.class, self.dim
            )));
        }
        let bytes: Vec<u8> = Self::state_item(state, "search")?.extract()?;
        let search: AnySearch = ciborium::from_reader(bytes.as_slice()).map_err(|e| {
            PyValueError::new_err(format!("the state's search does not decode: {e}"))
        })?;
        if same_settings {
            search
                .check_fits(&self.search)
                .map_err(|why| PyValueError::new_err(format!("the state does not fit: {why}")))?;
        }
        let config: String = Self::state_item(state, "config")?.extract()?;
        let config: AlgorithmConfig = serde_json::from_str(&config).map_err(|e| {
            PyValueError::new_err(format!("the state's config does not decode: {e}"))
        })?;
        self.generation = Self::state_item(state, "generation")?.extract()?;
        self.pending = Self::state_item(state, "pending")?.extract()?;
        self.seed = Self::state_item(state, "seed")?.extract()?;
        self.config = config;
        self.search = search;
        Ok(())
    }
}

#[pymethods]
impl Optimizer {
    /// The candidates of the next generation, one per row: an array of shape (λ, dim).
    fn ask<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if self.pending.is_some() {
            return Err(PyRuntimeError::new_err(format!(
                "rone.{}: ask() again before tell(): tell the fitness of the last ask() first",
                self.class
            )));
        }
        let (search, seed, generation) = (&mut self.search, self.seed, self.generation);
        let rows: Vec<Vec<f64>> = py.detach(|| {
            search
                .ask(&mut stream(seed, "ask", generation))
                .into_iter()
                .map(|g| match g {
                    Genotype::Vector(v) => v,
                    Genotype::Neat(_) => unreachable!("a vector optimizer asks vectors"),
                })
                .collect()
        });
        self.pending = Some(rows.len());
        Ok(PyArray2::from_vec2(py, &rows).expect("every candidate has the dimension"))
    }

    /// Updates the search from the fitness of the candidates of the last `ask()`, in
    /// order: one number each, MAXIMISED (higher is better; pycma minimises, so give
    /// rone `-f`). A NaN is refused; give `-inf` to a candidate that failed.
    fn tell(&mut self, py: Python<'_>, fitness: &Bound<'_, PyAny>) -> PyResult<()> {
        let Some(asked) = self.pending else {
            return Err(PyRuntimeError::new_err(format!(
                "rone.{}: tell() without ask(): ask() for candidates first",
                self.class
            )));
        };
        let fitness = float_vector(fitness, "fitness")?;
        check_length(&fitness, asked, "fitness")?;
        if let Some(i) = fitness.iter().position(|v| v.is_nan()) {
            return Err(PyValueError::new_err(format!(
                "fitness[{i}] is NaN: give every candidate a number (-inf for one that failed)"
            )));
        }
        let search = &mut self.search;
        let (seed, generation) = (self.seed, self.generation);
        py.detach(|| search.tell(&fitness, &mut stream(seed, "tell", generation)));
        self.pending = None;
        self.generation += 1;
        Ok(())
    }

    /// The dimension.
    #[getter]
    fn dim(&self) -> usize {
        self.dim
    }

    /// The seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The generations told so far.
    #[getter]
    fn generation(&self) -> u64 {
        self.generation
    }

    /// The centre of the search distribution (a copy); None for SSS, which keeps
    /// parents instead.
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.search.centre().map(|c| PyArray1::from_slice(py, c))
    }

    /// The step size: σ (the array of σ_i for a separable search, sNES and PGPE); for
    /// SSS the mean mutation size.
    #[getter]
    fn sigma<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(match self.search.optimizer().and_then(|o| o.step_sizes()) {
            Some(sigma) => PyArray1::from_slice(py, sigma).into_any(),
            None => self
                .search
                .step_size()
                .unwrap_or(f64::NAN)
                .into_pyobject(py)?
                .into_any(),
        })
    }

    /// A candidate to evaluate beside the population and not to tell (the mean, with
    /// `evaluate_centre = True`), or None.
    #[getter]
    fn extra_candidate<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match self.search.extra_candidate()? {
            Genotype::Vector(v) => Some(PyArray1::from_slice(py, &v)),
            Genotype::Neat(_) => None,
        }
    }

    /// The restarts so far (CMA-ES with `restarts`): when, why, the new λ and σ0.
    #[getter]
    fn restarts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = serde_json::to_value(self.search.restarts()).expect("restarts serialise");
        to_python(py, &value)
    }

    /// Every key of the algorithm, resolved (the defaults filled in for this dimension),
    /// as `rone functions` prints it: None for a key that is off or does not apply.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = serde_json::to_value(&self.config).expect("a config serialises");
        to_python(py, &value)
    }

    /// The whole state, as plain Python values (the search as CBOR bytes):
    /// `load_state_dict` of it, or a pickle, continues identically.
    fn state_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut search = Vec::new();
        ciborium::into_writer(&self.search, &mut search).expect("a search serialises");
        let state = PyDict::new(py);
        state.set_item("format", STATE_FORMAT)?;
        state.set_item("algorithm", self.name)?;
        state.set_item("dim", self.dim)?;
        state.set_item("seed", self.seed)?;
        state.set_item("generation", self.generation)?;
        state.set_item("pending", self.pending)?;
        state.set_item(
            "config",
            serde_json::to_string(&self.config).expect("a config serialises"),
        )?;
        state.set_item("search", PyBytes::new(py, &search))?;
        Ok(state)
    }

    /// Replaces the state with `state` from `state_dict()` of an optimizer of the same
    /// class, dimension and settings; a ValueError says why one does not fit.
    fn load_state_dict(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        self.load(state, true)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.borrow();
        let args = PyTuple::new(py, [this.dim.into_pyobject(py)?.into_any()])?;
        let state = this.state_dict(py)?;
        PyTuple::new(
            py,
            [slf.get_type().into_any(), args.into_any(), state.into_any()],
        )
    }

    fn __setstate__(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        self.load(state, false)
    }

    fn __repr__(&self) -> String {
        let sigma = match self.search.optimizer().and_then(|o| o.step_sizes()) {
            Some(_) => String::new(),
            None => format!(", sigma={:.6}", self.search.step_size().unwrap_or(f64::NAN)),
        };
        format!(
            "rone.{}(dim={}, seed={}, generation={}{sigma})",
            self.class, self.dim, self.seed, self.generation
        )
    }
}

/// Declares a Python class for each algorithm of rone's list
/// ([`rone::with_algorithms`]), and [`register`], which adds them to the module.
macro_rules! optimizer_classes {
    ($($variant:ident : $ty:ty, $python:literal $(+ $extra:ident($extra_ty:ty))?;)*) => {
        $(
            #[doc = concat!(
                "`rone.", $python, "(dim, seed=0, x0=None, **keys)`: the keys are those of ",
                "`[algorithm]` with this algorithm's name (`", $python, ".algorithm`); ",
                "`", $python, ".summary` says what it is and cites it."
            )]
            #[pyclass(extends = Optimizer, module = "rone", name = $python)]
            pub struct $variant;

            #[pymethods]
            impl $variant {
                #[new]
                #[pyo3(signature = (dim, seed = 0, x0 = None, **keys))]
                fn new(
                    dim: usize,
                    seed: u64,
                    x0: Option<&Bound<'_, PyAny>>,
                    keys: Option<&Bound<'_, PyDict>>,
                ) -> PyResult<PyClassInitializer<Self>> {
                    let name = <$ty as AlgorithmEntry>::NAME;
                    let base = Optimizer::build($python, name, dim, seed, x0, keys)?;
                    Ok(PyClassInitializer::from(base).add_subclass($variant))
                }

                /// The algorithm's name in the experiment file (`algorithm.name`).
                #[classattr]
                fn algorithm() -> &'static str {
                    <$ty as AlgorithmEntry>::NAME
                }

                /// What the algorithm is, and its reference.
                #[classattr]
                fn summary() -> &'static str {
                    <$ty as AlgorithmEntry>::SUMMARY
                }
            }
        )*

        /// Adds the classes to the module, and `OPTIMIZERS`, their names in order.
        pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
            m.add_class::<Optimizer>()?;
            $(m.add_class::<$variant>()?;)*
            m.add("OPTIMIZERS", ($($python,)*))?;
            Ok(())
        }
    };
}

rone::with_algorithms!(optimizer_classes);
