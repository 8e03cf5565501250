//! Swarm foraging (the paper's section 2.3): ten marXbot robots with one controller
//! collect food and bring it to a nest while their energy runs out outside it, in a 2D
//! kinematic simulation like the paper's lab simulator (spec: swarm-foraging.md).
//!
//! [`world`]: the arena, nest, food, robots and the rules of a step; [`senses`]: the
//! controller's inputs (infrared, camera, ground, energy).

pub mod senses;
pub mod world;
