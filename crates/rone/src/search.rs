//! What the run loop drives: a [`Search`] proposes [`Genotype`]s, which an [`Encoding`]
//! turns into controllers, and learns from their fitness.
//!
//! Two kinds of search exist: the vector optimizers of [`crate::optim`] (xNES, sNES,
//! CMA-ES, SSS, OpenAI-ES, PGPE: the list of [`crate::registry`]), whose genotypes are parameter vectors of a fixed network,
//! and NEAT, whose genotypes are genomes that grow their own network. The run loop, the
//! evaluator and the controller file treat both alike.

use crate::lanes::Simd;
use crate::neat::genome::Genome;
use crate::neat::network::NeatNetwork;
use crate::neat::population::Neat;
use crate::net::lockstep::{AnyLaneController, LaneNetwork, PerLane};
use crate::net::{Controller, Network, NetworkSpec};
use crate::optim::{Optimizer, Restart, RestartStateError};
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

/// A candidate controller as a search proposes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Genotype {
    /// The parameter vector of a fixed network ([`Encoding::Network`]).
    Vector(Vec<f64>),
    /// A NEAT genome ([`Encoding::Neat`]).
    Neat(Genome),
}

impl Genotype {
    /// Whether every number of the genotype (a parameter, a connection's weight) is
    /// finite.
    pub fn is_finite(&self) -> bool {
        match self {
            Genotype::Vector(v) => v.iter().all(|x| x.is_finite()),
            Genotype::Neat(genome) => genome.connections.iter().all(|c| c.weight.is_finite()),
        }
    }
}

/// How the NEAT networks of a run are built: their interface and bias unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeatSpec {
    /// Number of input units (set by the problem).
    pub inputs: usize,
    /// Number of output neurons (set by the problem).
    pub outputs: usize,
    /// The bias unit's constant value.
    pub bias_input: f64,
}

/// How genotypes become controllers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Encoding {
    /// A network of this shape over a parameter vector.
    Network(NetworkSpec),
    /// A NEAT network with these inputs, outputs and bias.
    Neat(NeatSpec),
}

impl Encoding {
    /// The controller `genotype` encodes, reset.
    ///
    /// # Panics
    /// If the genotype is not of this encoding's kind (a programming error: a run's
    /// search and encoding come from the same algorithm).
    pub fn controller<'g>(&self, genotype: &'g Genotype) -> Box<dyn Controller + 'g> {
        match (self, genotype) {
            (Encoding::Network(spec), Genotype::Vector(params)) => {
                Box::new(Network::new(*spec, params))
            }
            (Encoding::Neat(spec), Genotype::Neat(genome)) => {
                Box::new(NeatNetwork::new(genome, spec.bias_input))
            }
            _ => panic!("a genotype of another kind than the encoding's"),
        }
    }

    /// [`Encoding::controller`] holding its own parameters, so that it outlives the
    /// genotype (a network that stands alone, as the Python package's).
    ///
    /// # Panics
    /// If the genotype is not of the encoding's kind.
    pub fn owned_controller(&self, genotype: Genotype) -> Box<dyn Controller + Send + Sync> {
        match (self, genotype) {
            (Encoding::Network(spec), Genotype::Vector(params)) => {
                Box::new(Network::owning(*spec, params))
            }
            (Encoding::Neat(spec), Genotype::Neat(genome)) => {
                Box::new(NeatNetwork::new(&genome, spec.bias_input))
            }
            _ => panic!("a genotype of another kind than the encoding's"),
        }
    }

    /// The controller `genotype` encodes, for one episode per lane of `simd` at once:
    /// lane-wise where its network has a lane-wise form, else one scalar controller per
    /// lane.
    pub fn lane_controller<'g, S: Simd>(
        &self,
        simd: S,
        genotype: &'g Genotype,
    ) -> AnyLaneController<'g, S> {
        if let (Encoding::Network(spec), Genotype::Vector(params)) = (self, genotype)
            && let Some(network) = LaneNetwork::new(simd, *spec, params)
        {
            return AnyLaneController::Network(network);
        }
        AnyLaneController::PerLane(PerLane::new(
            simd,
            || self.controller(genotype),
            self.outputs(),
        ))
    }

    /// The fixed network's shape, if the encoding is one.
    pub fn network(&self) -> Option<&NetworkSpec> {
        match self {
            Encoding::Network(spec) => Some(spec),
            Encoding::Neat(_) => None,
        }
    }

    /// Number of values the controllers observe each step.
    pub fn inputs(&self) -> usize {
        match self {
            Encoding::Network(spec) => spec.inputs,
            Encoding::Neat(spec) => spec.inputs,
        }
    }

    /// Number of values the controllers set each step.
    pub fn outputs(&self) -> usize {
        match self {
            Encoding::Network(spec) => spec.outputs,
            Encoding::Neat(spec) => spec.outputs,
        }
    }
}

/// A search over genotypes, one generation at a time: [`Search::ask`], evaluate every
/// candidate (and the extra one) on the generation's conditions, [`Search::tell`].
pub trait Search {
    /// The generation's candidates to evaluate and tell.
    fn ask(&mut self, rng: &mut Rng) -> Vec<Genotype>;

    /// A candidate to evaluate with the generation but not to tell (an optimizer's
    /// current centre), if any.
    fn extra_candidate(&self) -> Option<Genotype>;

    /// The fitness (maximised; NaN the worst) of every candidate of the last
    /// [`Search::ask`], in order; `rng` draws what the update needs (NEAT's breeding).
    fn tell(&mut self, fitness: &[f64], rng: &mut Rng);

    /// The search's step size, for the record (none for NEAT).
    fn step_size(&self) -> Option<f64>;

    /// The restarts so far (CMA-ES with restarts; none for the others).
    fn restarts(&self) -> &[Restart];
}

/// Declares [`AnySearch`] and its dispatch to the vector optimizers from the list of
/// [`crate::with_algorithms`].
macro_rules! any_search {
    ($($variant:ident : $ty:ty, $python:literal $(+ $extra:ident($extra_ty:ty))?;)*) => {
        /// The search of a run, whichever its algorithm: a value that serialises, so that a
        /// checkpoint holds it whole and a run resumed from it continues identically.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(rename_all = "kebab-case")]
        pub enum AnySearch {
            $(
                #[doc = concat!("`rone.", $python, "`'s search.")]
                $variant($ty),
                $(
                    #[doc = concat!("`rone.", $python, "`'s search, as ", stringify!($extra), ".")]
                    $extra($extra_ty),
                )?
            )*
            /// NEAT.
            Neat(Neat),
        }

        /// `Some(body)` with `$o` bound to the vector optimizer of the search `$search`
        /// (by reference or by mutable reference, as `$search` is), or `None` for NEAT.
        macro_rules! with_optimizer {
            ($search:expr, $o:ident => $body:expr) => {
                match $search {
                    $(
                        AnySearch::$variant($o) => Some($body),
                        $(AnySearch::$extra($o) => Some($body),)?
                    )*
                    AnySearch::Neat(_) => None,
                }
            };
        }

        $(
            impl From<$ty> for AnySearch {
                fn from(search: $ty) -> Self {
                    AnySearch::$variant(search)
                }
            }
            $(
                impl From<$extra_ty> for AnySearch {
                    fn from(search: $extra_ty) -> Self {
                        AnySearch::$extra(search)
                    }
                }

                impl From<$crate::optim::MaybeRestarting<$ty>> for AnySearch {
                    fn from(search: $crate::optim::MaybeRestarting<$ty>) -> Self {
                        match search {
                            $crate::optim::MaybeRestarting::Once(once) => AnySearch::$variant(once),
                            $crate::optim::MaybeRestarting::Restarting(r) => AnySearch::$extra(r),
                        }
                    }
                }
            )?
        )*

        impl AnySearch {
            /// The vector optimizer, boxed; none for NEAT.
            pub fn into_optimizer(self) -> Option<Box<dyn Optimizer>> {
                match self {
                    $(
                        AnySearch::$variant(o) => Some(Box::new(o)),
                        $(AnySearch::$extra(o) => Some(Box::new(o)),)?
                    )*
                    AnySearch::Neat(_) => None,
                }
            }
        }
    };
}

crate::with_algorithms!(any_search);

impl AnySearch {
    /// The centre of the search distribution (the mean of xNES, sNES and CMA-ES, the
    /// centre of OpenAI-ES and PGPE); none for SSS and NEAT, which keep a population
    /// instead.
    pub fn centre(&self) -> Option<&[f64]> {
        with_optimizer!(self, o => o.centre()).flatten()
    }

    /// The vector optimizer, if the search is one.
    pub fn optimizer(&self) -> Option<&dyn Optimizer> {
        with_optimizer!(self, o => o as &dyn Optimizer)
    }

    /// Why this state (read back from a checkpoint or a saved optimizer) cannot stand
    /// for `fresh`, the same search built anew, if it cannot: another algorithm, other
    /// NEAT parameters or restart settings, or another dimension or population.
    pub fn check_fits(&self, fresh: &AnySearch) -> Result<(), StateMismatch> {
        match (self, fresh) {
            (AnySearch::Neat(neat), AnySearch::Neat(new)) => {
                if neat.params != new.params {
                    return Err(StateMismatch::NeatParameters);
                }
                Ok(())
            }
            // A restart changes λ, so the state's shape is checked against its own.
            (AnySearch::RestartingCmaes(state), AnySearch::RestartingCmaes(new)) => {
                Ok(state.check(new)?)
            }
            (state, new) => {
                let shape = |s: &AnySearch| ciborium::Value::serialized(s).ok();
                if shape(state)
                    .zip(shape(new))
                    .is_none_or(|(a, b)| !same_shape(&a, &b))
                {
                    return Err(StateMismatch::Shape);
                }
                Ok(())
            }
        }
    }
}

/// Why a search state read back (a checkpoint's, a saved optimizer's) cannot stand for
/// the experiment's search ([`AnySearch::check_fits`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum StateMismatch {
    /// A NEAT state with other NEAT parameters.
    #[error("its NEAT parameters are not the experiment's")]
    NeatParameters,
    /// A restarting CMA-ES whose state does not continue the experiment's.
    #[error(transparent)]
    Restarts(#[from] RestartStateError),
    /// A state of another algorithm or dimension.
    #[error("its search state is not of the experiment's algorithm and dimension")]
    Shape,
}

/// Whether two serialised states have the same shape: the same maps with the same keys,
/// arrays of the same lengths, the same words; numbers may differ, and an empty value (an
/// option not yet set, a buffer not yet filled) matches anything.
fn same_shape(a: &ciborium::Value, b: &ciborium::Value) -> bool {
    use ciborium::Value as V;
    let empty = |v: &V| matches!(v, V::Null) || matches!(v, V::Array(x) if x.is_empty());
    match (a, b) {
        _ if empty(a) || empty(b) => true,
        (V::Array(x), V::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(x, y)| same_shape(x, y))
        }
        (V::Map(x), V::Map(y)) => {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .all(|((ka, va), (kb, vb))| ka == kb && same_shape(va, vb))
        }
        (V::Text(x), V::Text(y)) => x == y,
        (V::Tag(t, x), V::Tag(u, y)) => t == u && same_shape(x, y),
        (V::Integer(_), V::Integer(_)) | (V::Float(_), V::Float(_)) | (V::Bool(_), V::Bool(_)) => {
            true
        }
        _ => false,
    }
}

/// A vector optimizer proposes parameter vectors; NEAT proposes every genome of its
/// population, elites included.
impl Search for AnySearch {
    fn ask(&mut self, rng: &mut Rng) -> Vec<Genotype> {
        match self {
            AnySearch::Neat(neat) => neat
                .population
                .iter()
                .cloned()
                .map(Genotype::Neat)
                .collect(),
            vector => with_optimizer!(vector, o => o.ask(rng))
                .expect("a vector optimizer")
                .into_iter()
                .map(Genotype::Vector)
                .collect(),
        }
    }

    fn extra_candidate(&self) -> Option<Genotype> {
        with_optimizer!(self, o => o.extra_candidate())?.map(Genotype::Vector)
    }

    fn tell(&mut self, fitness: &[f64], rng: &mut Rng) {
        match self {
            AnySearch::Neat(neat) => neat.tell(fitness, rng),
            vector => with_optimizer!(vector, o => o.tell(fitness)).expect("a vector optimizer"),
        }
    }

    fn step_size(&self) -> Option<f64> {
        with_optimizer!(self, o => o.step_size())
    }

    fn restarts(&self) -> &[Restart] {
        with_optimizer!(self, o => o.restarts()).unwrap_or(&[])
    }
}
