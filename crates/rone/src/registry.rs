//! The one list of rone's vector algorithms, and what each must say of itself.
//!
//! An algorithm lives in one file (its module of [`crate::optim`]): its optimizer, its
//! keys declared once by [`key_group!`](crate::key_group), and its
//! [`AlgorithmEntry`](crate::optim::AlgorithmEntry): its name, its settings and how they
//! start a search. [`with_algorithms!`](crate::with_algorithms)
//! holds the list, one line each; from it come the `[algorithm]` section's names and
//! checks ([`crate::config::Algorithm`]), the search states a checkpoint holds
//! ([`crate::search::AnySearch`]), the CLI's help, the Python package's classes, and the
//! tests that go through every algorithm. NEAT, which evolves networks rather than
//! vectors, is the one algorithm beside the list.
//!
//! Adding an algorithm: write its module (the optimizer, its `key_group!`, its
//! `AlgorithmEntry`), add its line below, and its row to the guide's table
//! (docs/algorithms.md, which a test keeps complete); docs/extending.md shows it step by
//! step.

/// The list: for each vector algorithm, its variant name in rone's enums, its type (which
/// implements [`AlgorithmEntry`](crate::optim::AlgorithmEntry) and
/// [`Optimizer`](crate::optim::Optimizer)), its Python class, and the search state it
/// runs as when it restarts (`+ Variant(Type)`: its `AlgorithmEntry::Search` is then a
/// [`MaybeRestarting`](crate::optim::MaybeRestarting)). The macro passes the list
/// to `$callback`, which builds from it what it needs.
#[macro_export]
macro_rules! with_algorithms {
    ($callback:ident) => {
        $callback! {
            Xnes: $crate::optim::xnes::Xnes, "XNES";
            Snes: $crate::optim::snes::Snes, "SNES";
            Cmaes: $crate::optim::cmaes::Cmaes, "CMAES"
                + RestartingCmaes(Box<$crate::optim::Restarting<$crate::optim::cmaes::Cmaes>>);
            Sss: $crate::optim::sss::Sss, "SSS";
            OpenAiEs: $crate::optim::openai_es::OpenAiEs, "OpenAIES";
            Pgpe: $crate::optim::pgpe::Pgpe, "PGPE";
        }
    };
}
