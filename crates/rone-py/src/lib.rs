//! rone from Python: the native module `rone._rone` under the `rone` package.
//!
//! A front door over the library, like the CLI: it converts Python values to the
//! library's and back, and holds no logic of its own. The Python side
//! (`python/rone/`) re-exports these classes and adds what is plain Python (type stubs,
//! the Gymnasium wrappers, reading a run folder).
//!
//! Fitness is maximised, as everywhere in rone (pycma minimises).

mod evolve;
mod net;
mod optimizers;
mod problems;
mod values;

use pyo3::prelude::*;

/// The native part of the `rone` package.
#[pymodule]
fn _rone(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    optimizers::register(m)?;
    net::register(m)?;
    problems::register(m)?;
    evolve::register(m)?;
    m.add_function(wrap_pyfunction!(values::toml_loads, m)?)
}
