//! NEAT, NeuroEvolution of Augmenting Topologies (K. O. Stanley and R. Miikkulainen,
//! "Evolving Neural Networks through Augmenting Topologies", Evolutionary Computation
//! 10(2):99–127, 2002): genomes of node and connection genes with historical markings
//! ([`genome`]) and the networks they encode ([`network`]).

pub mod genome;
pub mod network;
pub mod population;
