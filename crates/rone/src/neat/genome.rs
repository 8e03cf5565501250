//! NEAT genomes: node and connection genes, the structural mutations with innovation
//! numbers shared within a generation, weight mutation, crossover aligned by innovation
//! number, and the compatibility distance (Stanley & Miikkulainen 2002, sections 3.1–3.3);
//! and, off by default, the NEAT reference code's weight mutation ([`WeightScheme`]).

use crate::key_group;
use crate::keys::{Choice, Keys, NON_NEGATIVE, POSITIVE, PROBABILITY};
use crate::seed::Rng;
use crate::validate::ConfigError;
use rand::RngExt as _;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// What a node is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NodeKind {
    /// An input unit: its value is the observation.
    Input,
    /// The bias unit: its value is the constant `bias_input`.
    Bias,
    /// An output neuron.
    Output,
    /// A hidden neuron, added by an add-node mutation.
    Hidden,
}

/// A node gene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NodeGene {
    /// The node's number, shared by every genome that has the node.
    pub id: u32,
    /// What it is.
    pub kind: NodeKind,
}

/// A connection gene.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConnectionGene {
    /// The historical marking of the structural mutation that made it.
    pub innovation: u64,
    /// The sending node.
    pub from: u32,
    /// The receiving node (never an input or the bias).
    pub to: u32,
    /// The weight.
    pub weight: f64,
    /// Whether it is expressed.
    pub enabled: bool,
}

/// A genome: nodes sorted by id, connections sorted by innovation number.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Genome {
    /// The node genes, by id: inputs, then the bias, then outputs, then hidden nodes.
    pub nodes: Vec<NodeGene>,
    /// The connection genes, by innovation number.
    pub connections: Vec<ConnectionGene>,
}

/// Why a genome (read from a file) is not a valid one.
#[derive(Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GenomeError {
    /// Two nodes share an id, or the nodes are not in id order.
    #[error("node {node} appears twice or out of order (nodes must be listed by increasing id)")]
    NodeOrder {
        /// The node's id.
        node: u32,
    },
    /// The inputs, bias and outputs are not the expected ones.
    #[error(
        "expected nodes 0…{last_input} to be inputs, {bias} the bias and {first_output}…{last_output} outputs, as the problem has {inputs} inputs and {outputs} outputs"
    )]
    Layout {
        /// The problem's inputs.
        inputs: usize,
        /// The problem's outputs.
        outputs: usize,
        /// The id of the last input.
        last_input: i64,
        /// The id of the bias.
        bias: usize,
        /// The id of the first output.
        first_output: usize,
        /// The id of the last output.
        last_output: usize,
    },
    /// Two connections share an innovation number, or they are not in its order.
    #[error(
        "innovation number {innovation} appears twice or out of order (connections must be listed by increasing innovation number)"
    )]
    InnovationOrder {
        /// The innovation number.
        innovation: u64,
    },
    /// A connection names a node the genome does not have.
    #[error("connection {innovation} refers to node {node}, which the genome does not have")]
    Dangling {
        /// The connection's innovation number.
        innovation: u64,
        /// The missing node.
        node: u32,
    },
    /// A connection leads into an input or the bias.
    #[error("connection {innovation} leads into an input or the bias")]
    IntoSource {
        /// The connection's innovation number.
        innovation: u64,
    },
    /// A weight is NaN or infinite.
    #[error("connection {innovation} has a weight that is not a finite number")]
    Weight {
        /// The connection's innovation number.
        innovation: u64,
    },
}

/// The innovation numbers and node ids given out so far. The structural mutations of
/// one generation that are the same (the same new connection, the same connection
/// split) get the same numbers; [`Innovations::next_generation`] forgets them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Innovations {
    next_innovation: u64,
    next_node: u32,
    /// This generation's new connections: (from, to) → innovation.
    connections: BTreeMap<(u32, u32), u64>,
    /// This generation's splits: split connection's innovation → (new node, its two
    /// connections' innovations).
    splits: BTreeMap<u64, (u32, u64, u64)>,
}

impl Innovations {
    /// The numbering after the initial genomes of `inputs` inputs and `outputs` outputs.
    pub fn new(inputs: usize, outputs: usize) -> Self {
        Innovations {
            next_innovation: ((inputs + 1) * outputs) as u64,
            next_node: (inputs + 1 + outputs) as u32,
            connections: BTreeMap::new(),
            splits: BTreeMap::new(),
        }
    }

    /// Starts a new generation: structural mutations are numbered afresh from here on.
    pub fn next_generation(&mut self) {
        self.connections.clear();
        self.splits.clear();
    }

    fn connection(&mut self, from: u32, to: u32) -> u64 {
        let next = &mut self.next_innovation;
        *self.connections.entry((from, to)).or_insert_with(|| {
            *next += 1;
            *next - 1
        })
    }

    fn split(&mut self, innovation: u64) -> (u32, u64, u64) {
        if let Some(&split) = self.splits.get(&innovation) {
            return split;
        }
        let split = (
            self.next_node,
            self.next_innovation,
            self.next_innovation + 1,
        );
        self.next_node += 1;
        self.next_innovation += 2;
        self.splits.insert(innovation, split);
        split
    }
}

key_group! {
    /// The settings the genome operations read.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct GenomeParams for d {
        /// Weights are kept to ±this (8, the paper).
        weight_range: f64 = 8.0; POSITIVE;
        /// Every new weight (of an initial genome, a new connection, a replaced weight) is
        /// uniform in ±this (8, the paper's "initialised in that range"; the NEAT reference
        /// code starts its genomes in ±1); left out, at most `weight_range`.
        init_range: f64 = weight_range.min(8.0); POSITIVE;
        /// Per weight, the probability of a uniform perturbation rather than a new value (0.9).
        perturb_probability: f64 = 0.9; PROBABILITY;
        /// The perturbation's half-width (2.5, as in the NEAT reference code).
        perturbation: f64 = 2.5; NON_NEGATIVE;
        /// Whether add-connection may make recurrent connections (true: the non-Markovian
        /// double pole needs them).
        recurrent: bool = true; Choice;
        /// How a weight mutation treats each weight: `independent` (section 4.1) or
        /// `reference` (the NEAT reference code's) (independent).
        weight_scheme: WeightScheme = WeightScheme::Independent; Choice,
            serde(default, skip_serializing_if = "WeightScheme::is_independent");
    }
}

impl GenomeParams {
    /// Fails unless `init_range` is at most `weight_range`.
    pub(crate) fn check_ranges(&self, keys: &Keys) -> Result<(), ConfigError> {
        if self.init_range > self.weight_range {
            return Err(keys.invalid(
                "init_range",
                self.init_range,
                &format!("at most weight_range = {}", self.weight_range),
            ));
        }
        Ok(())
    }
}

/// How [`Genome::mutate_weights`] treats the weights of a genome.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WeightScheme {
    /// Section 4.1: each weight, independently, is perturbed by U(±`perturbation`) with
    /// probability `perturb_probability`, else given a new value in ±`init_range`.
    #[default]
    Independent,
    /// The NEAT reference code's `Genome::mutate_link_weights` (NEAT 1.2.1, called with
    /// rate 1): half the time the mutation is severe, and each weight is perturbed by
    /// U(±`perturbation`) with probability 0.7, replaced by a value in ±`perturbation`
    /// with probability 0.2, else kept; otherwise, in a genome of 10 connection genes or
    /// more, those past 80% of its length (the newest) are perturbed with probability
    /// 0.5, replaced with 0.2, else kept, and every other weight is perturbed.
    /// `perturb_probability` is not read.
    Reference,
}

impl WeightScheme {
    /// Whether this is section 4.1's scheme (the default, left out of config.toml).
    fn is_independent(&self) -> bool {
        *self == WeightScheme::Independent
    }
}

/// What one weight mutation does to one weight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum WeightChange {
    /// Adds a uniform perturbation.
    Perturb,
    /// Gives a new value.
    Replace,
    /// Leaves it.
    Keep,
}

/// The reference scheme's change to connection gene `index` of `len`, in a severe
/// mutation or not, given a uniform draw `u` in [0, 1): above the first threshold the
/// weight is perturbed, above the second replaced, else kept (the code's `gausspoint`
/// and `coldgausspoint`).
fn reference_change(severe: bool, index: usize, len: usize, u: f64) -> WeightChange {
    let newest = len >= 10 && index as f64 > 0.8 * len as f64;
    let (perturb_above, replace_above) = match (severe, newest) {
        (true, _) => (0.3, 0.1),
        (false, true) => (0.5, 0.3),
        (false, false) => return WeightChange::Perturb,
    };
    if u >= perturb_above {
        WeightChange::Perturb
    } else if u >= replace_above {
        WeightChange::Replace
    } else {
        WeightChange::Keep
    }
}

impl Genome {
    /// A genome with every input and the bias connected to every output, weights uniform
    /// in ±`init_range`. Node ids: inputs 0…I−1, the bias I, outputs I+1…I+O; the
    /// connection from sender s (inputs then bias) to output k has innovation s·O + k.
    pub fn initial(inputs: usize, outputs: usize, params: &GenomeParams, rng: &mut Rng) -> Self {
        let kinds = (0..inputs)
            .map(|_| NodeKind::Input)
            .chain([NodeKind::Bias])
            .chain((0..outputs).map(|_| NodeKind::Output));
        let nodes = kinds
            .enumerate()
            .map(|(id, kind)| NodeGene {
                id: id as u32,
                kind,
            })
            .collect();
        let range = params.init_range;
        let connections = (0..=inputs)
            .flat_map(|s| (0..outputs).map(move |k| (s, k)))
            .map(|(s, k)| ConnectionGene {
                innovation: (s * outputs + k) as u64,
                from: s as u32,
                to: (inputs + 1 + k) as u32,
                weight: rng.random_range(-range..=range),
                enabled: true,
            })
            .collect();
        Genome { nodes, connections }
    }

    /// Checks that the genome is well formed for a problem of `inputs` inputs and
    /// `outputs` outputs: nodes by increasing id, laid out as [`Genome::initial`] lays
    /// them out; connections by increasing innovation number, between nodes it has, never
    /// into an input or the bias, with finite weights.
    pub fn check(&self, inputs: usize, outputs: usize) -> Result<(), GenomeError> {
        for pair in self.nodes.windows(2) {
            if pair[0].id >= pair[1].id {
                return Err(GenomeError::NodeOrder { node: pair[1].id });
            }
        }
        let expected = (0..inputs)
            .map(|_| NodeKind::Input)
            .chain([NodeKind::Bias])
            .chain((0..outputs).map(|_| NodeKind::Output));
        let layout_ok = self.nodes.len() > inputs + outputs
            && expected
                .zip(&self.nodes)
                .enumerate()
                .all(|(i, (kind, node))| node.id == i as u32 && node.kind == kind)
            && self.nodes[inputs + 1 + outputs..]
                .iter()
                .all(|n| n.kind == NodeKind::Hidden);
        if !layout_ok {
            return Err(GenomeError::Layout {
                inputs,
                outputs,
                last_input: inputs as i64 - 1,
                bias: inputs,
                first_output: inputs + 1,
                last_output: inputs + outputs,
            });
        }
        for pair in self.connections.windows(2) {
            if pair[0].innovation >= pair[1].innovation {
                return Err(GenomeError::InnovationOrder {
                    innovation: pair[1].innovation,
                });
            }
        }
        for c in &self.connections {
            for node in [c.from, c.to] {
                if self.kind(node).is_none() {
                    return Err(GenomeError::Dangling {
                        innovation: c.innovation,
                        node,
                    });
                }
            }
            if matches!(self.kind(c.to), Some(NodeKind::Input | NodeKind::Bias)) {
                return Err(GenomeError::IntoSource {
                    innovation: c.innovation,
                });
            }
            if !c.weight.is_finite() {
                return Err(GenomeError::Weight {
                    innovation: c.innovation,
                });
            }
        }
        Ok(())
    }

    /// The kind of node `id`, if the genome has it.
    pub fn kind(&self, id: u32) -> Option<NodeKind> {
        self.nodes
            .binary_search_by_key(&id, |n| n.id)
            .ok()
            .map(|i| self.nodes[i].kind)
    }

    /// Mutates the weights by `weight_scheme`: each is perturbed, given a new value or
    /// (reference scheme) kept; every weight stays within ±`weight_range`.
    pub fn mutate_weights(&mut self, params: &GenomeParams, rng: &mut Rng) {
        let (bound, power) = (params.weight_range, params.perturbation);
        let (severe, replacement) = match params.weight_scheme {
            WeightScheme::Independent => (false, params.init_range),
            WeightScheme::Reference => (rng.random::<bool>(), power),
        };
        let len = self.connections.len();
        for (index, c) in self.connections.iter_mut().enumerate() {
            let u = rng.random::<f64>();
            let change = match params.weight_scheme {
                WeightScheme::Independent if u < params.perturb_probability => {
                    WeightChange::Perturb
                }
                WeightScheme::Independent => WeightChange::Replace,
                WeightScheme::Reference => reference_change(severe, index, len, u),
            };
            c.weight = match change {
                WeightChange::Perturb => c.weight + rng.random_range(-power..=power),
                WeightChange::Replace => rng.random_range(-replacement..=replacement),
                WeightChange::Keep => c.weight,
            }
            .clamp(-bound, bound);
        }
    }

    /// Splits a random enabled connection a→b: it is disabled, and a new node n gets
    /// a→n with weight 1 and n→b with the old weight. Returns false if no connection is
    /// enabled.
    pub fn add_node(&mut self, innovations: &mut Innovations, rng: &mut Rng) -> bool {
        let enabled: Vec<usize> = (0..self.connections.len())
            .filter(|&i| self.connections[i].enabled)
            .collect();
        if enabled.is_empty() {
            return false;
        }
        let index = enabled[rng.random_range(0..enabled.len())];
        let old = self.connections[index];
        let (node, into, out_of) = innovations.split(old.innovation);
        if self.kind(node).is_some() {
            // This genome already split this connection in this generation.
            return false;
        }
        self.connections[index].enabled = false;
        self.insert_node(NodeGene {
            id: node,
            kind: NodeKind::Hidden,
        });
        self.insert_connection(ConnectionGene {
            innovation: into,
            from: old.from,
            to: node,
            weight: 1.0,
            enabled: true,
        });
        self.insert_connection(ConnectionGene {
            innovation: out_of,
            from: node,
            to: old.to,
            weight: old.weight,
            enabled: true,
        });
        true
    }

    /// Adds a connection between two unconnected nodes, chosen uniformly among the
    /// possible ones (to an output or hidden node; back and self connections only if
    /// `recurrent`), its weight uniform in ±`init_range`. Returns false if there is none.
    pub fn add_connection(
        &mut self,
        innovations: &mut Innovations,
        params: &GenomeParams,
        rng: &mut Rng,
    ) -> bool {
        let present: BTreeSet<(u32, u32)> =
            self.connections.iter().map(|c| (c.from, c.to)).collect();
        let graph = self.graph();
        let candidates: Vec<(u32, u32)> = self
            .nodes
            .iter()
            .flat_map(|a| self.nodes.iter().map(move |b| (a, b)))
            .filter(|(_, b)| matches!(b.kind, NodeKind::Output | NodeKind::Hidden))
            .map(|(a, b)| (a.id, b.id))
            .filter(|pair| !present.contains(pair))
            .filter(|&(a, b)| params.recurrent || (a != b && !graph.reaches(b, a)))
            .collect();
        if candidates.is_empty() {
            return false;
        }
        let (from, to) = candidates[rng.random_range(0..candidates.len())];
        let range = params.init_range;
        self.insert_connection(ConnectionGene {
            innovation: innovations.connection(from, to),
            from,
            to,
            weight: rng.random_range(-range..=range),
            enabled: true,
        });
        true
    }

    fn insert_node(&mut self, node: NodeGene) {
        let at = self.nodes.partition_point(|n| n.id < node.id);
        self.nodes.insert(at, node);
    }

    fn insert_connection(&mut self, c: ConnectionGene) {
        let at = self
            .connections
            .partition_point(|g| g.innovation < c.innovation);
        self.connections.insert(at, c);
    }

    /// The graph of every connection gene (enabled or not), for reachability.
    fn graph(&self) -> Reach {
        let mut edges: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for c in &self.connections {
            edges.entry(c.from).or_default().push(c.to);
        }
        Reach { edges }
    }
}

/// Which nodes a node's connections reach.
struct Reach {
    edges: BTreeMap<u32, Vec<u32>>,
}

impl Reach {
    /// Whether a path leads from `from` to `to`.
    fn reaches(&self, from: u32, to: u32) -> bool {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from];
        while let Some(n) = stack.pop() {
            if n == to {
                return true;
            }
            if seen.insert(n) {
                stack.extend(self.edges.get(&n).into_iter().flatten());
            }
        }
        false
    }
}

/// How a crossover combines the two parents.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mating {
    /// The parents' fitness is equal.
    pub equal: bool,
    /// Matching genes get the mean of the parents' weights (the NEAT reference code's
    /// `mate_multipoint_avg`) rather than one parent's at random.
    pub average: bool,
}

/// Crossover (section 3.2): genes are aligned by innovation number; a matching gene
/// comes from either parent at random (or, `average`, from the fitter with the mean of
/// the two weights), and is disabled with probability 0.75 if it is disabled in either
/// parent (else enabled); disjoint and excess genes come from the fitter parent
/// `fitter`, or, when `equal` fitness, from either parent with probability ½ each.
pub fn crossover(fitter: &Genome, other: &Genome, mating: Mating, rng: &mut Rng) -> Genome {
    let equal = mating.equal;
    let mut connections = Vec::new();
    let (mut i, mut j) = (0, 0);
    let (a, b) = (&fitter.connections, &other.connections);
    while i < a.len() || j < b.len() {
        let order = match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) => x.innovation.cmp(&y.innovation),
            (Some(_), None) => std::cmp::Ordering::Less,
            _ => std::cmp::Ordering::Greater,
        };
        match order {
            std::cmp::Ordering::Equal => {
                let (x, y) = (a[i], b[j]);
                let mut gene = if mating.average {
                    ConnectionGene {
                        weight: 0.5 * (x.weight + y.weight),
                        ..x
                    }
                } else if rng.random::<bool>() {
                    x
                } else {
                    y
                };
                if !x.enabled || !y.enabled {
                    gene.enabled = rng.random::<f64>() >= 0.75;
                }
                connections.push(gene);
                i += 1;
                j += 1;
            }
            std::cmp::Ordering::Less => {
                if !equal || rng.random::<bool>() {
                    connections.push(a[i]);
                }
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                if equal && rng.random::<bool>() {
                    connections.push(b[j]);
                }
                j += 1;
            }
        }
    }
    let used: BTreeSet<u32> = connections.iter().flat_map(|c| [c.from, c.to]).collect();
    let mut nodes: BTreeMap<u32, NodeGene> = BTreeMap::new();
    for n in fitter.nodes.iter().chain(&other.nodes) {
        if n.kind != NodeKind::Hidden || used.contains(&n.id) {
            nodes.entry(n.id).or_insert(*n);
        }
    }
    Genome {
        nodes: nodes.into_values().collect(),
        connections,
    }
}

/// The compatibility distance (section 3.3) `δ = c1·E/N + c2·D/N + c3·W̄`: E excess and
/// D disjoint genes, W̄ the mean weight difference of matching genes, N the larger
/// genome's number of genes, or 1 when both have fewer than 20 (as the paper allows).
pub fn distance(a: &Genome, b: &Genome, c1: f64, c2: f64, c3: f64) -> f64 {
    let (x, y) = (&a.connections, &b.connections);
    let (mut i, mut j) = (0, 0);
    let (mut disjoint, mut matching, mut weight_difference) = (0usize, 0usize, 0.0);
    while i < x.len() && j < y.len() {
        match x[i].innovation.cmp(&y[j].innovation) {
            std::cmp::Ordering::Equal => {
                matching += 1;
                weight_difference += (x[i].weight - y[j].weight).abs();
                i += 1;
                j += 1;
            }
            std::cmp::Ordering::Less => {
                disjoint += 1;
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                disjoint += 1;
                j += 1;
            }
        }
    }
    let excess = (x.len() - i) + (y.len() - j);
    let longest = x.len().max(y.len());
    let n = if longest < 20 { 1.0 } else { longest as f64 };
    let mean_difference = if matching > 0 {
        weight_difference / matching as f64
    } else {
        0.0
    };
    c1 * excess as f64 / n + c2 * disjoint as f64 / n + c3 * mean_difference
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::seed::stream;

    pub(crate) fn params() -> GenomeParams {
        GenomeParams {
            weight_range: 8.0,
            init_range: 8.0,
            perturb_probability: 0.9,
            perturbation: 2.5,
            recurrent: true,
            weight_scheme: WeightScheme::Independent,
        }
    }

    /// A genome grown from the initial one by `steps` random structural mutations.
    pub(crate) fn grown(seed: u64, steps: usize, innovations: &mut Innovations) -> Genome {
        let mut rng = stream(seed, "grow", 0);
        let mut g = Genome::initial(3, 2, &params(), &mut rng);
        for _ in 0..steps {
            if rng.random::<bool>() {
                g.add_node(innovations, &mut rng);
            } else {
                g.add_connection(innovations, &params(), &mut rng);
            }
            g.mutate_weights(&params(), &mut rng);
        }
        g
    }

    #[test]
    fn malformed_genomes_are_refused_with_the_reason() {
        let good = Genome::initial(3, 2, &params(), &mut stream(1, "init", 0));
        assert_eq!(good.check(3, 2), Ok(()));
        let broken = |f: &dyn Fn(&mut Genome)| {
            let mut g = good.clone();
            f(&mut g);
            g.check(3, 2).unwrap_err()
        };
        assert_eq!(
            broken(&|g| g.connections[2].to = 42),
            GenomeError::Dangling {
                innovation: 2,
                node: 42
            }
        );
        assert_eq!(
            broken(&|g| g.connections[3].innovation = 2),
            GenomeError::InnovationOrder { innovation: 2 }
        );
        assert_eq!(
            broken(&|g| g.nodes[4].id = 3),
            GenomeError::NodeOrder { node: 3 }
        );
        assert_eq!(
            broken(&|g| g.connections[0].to = 1),
            GenomeError::IntoSource { innovation: 0 }
        );
        assert_eq!(
            broken(&|g| g.connections[1].weight = f64::NAN),
            GenomeError::Weight { innovation: 1 }
        );
        assert!(matches!(
            broken(&|g| g.nodes[3].kind = NodeKind::Input),
            GenomeError::Layout { .. }
        ));
        assert!(matches!(good.check(2, 2), Err(GenomeError::Layout { .. })));
        let message = broken(&|g| g.connections[2].to = 42).to_string();
        assert!(
            message.contains("node 42") && message.contains("connection 2"),
            "{message}"
        );
    }

    fn is_well_formed(g: &Genome) {
        assert_eq!(g.check(3, 2), Ok(()));
        assert!(
            g.nodes.windows(2).all(|w| w[0].id < w[1].id),
            "nodes sorted"
        );
        assert!(
            g.connections
                .windows(2)
                .all(|w| w[0].innovation < w[1].innovation),
            "connections sorted, innovations unique"
        );
        for c in &g.connections {
            assert!(
                g.kind(c.from).is_some() && g.kind(c.to).is_some(),
                "dangling {c:?}"
            );
            assert!(matches!(
                g.kind(c.to),
                Some(NodeKind::Output | NodeKind::Hidden)
            ));
            assert!(c.weight.abs() <= 8.0);
        }
    }

    #[test]
    fn the_initial_genome_wires_inputs_and_bias_to_outputs() {
        let g = Genome::initial(3, 2, &params(), &mut stream(1, "init", 0));
        assert_eq!(g.nodes.len(), 6);
        assert_eq!(g.connections.len(), 8);
        assert_eq!(g.connections[5].from, 2);
        assert_eq!(g.connections[5].to, 5);
        assert_eq!(g.kind(3), Some(NodeKind::Bias));
        is_well_formed(&g);
        // New weights are drawn in ±init_range, mutated ones kept in ±weight_range.
        let narrow = GenomeParams {
            init_range: 1.0,
            ..params()
        };
        let mut g = Genome::initial(3, 2, &narrow, &mut stream(2, "init", 0));
        assert!(g.connections.iter().all(|c| c.weight.abs() <= 1.0));
        let mut rng = stream(2, "mutate", 0);
        for _ in 0..200 {
            g.mutate_weights(&narrow, &mut rng);
        }
        assert!(g.connections.iter().any(|c| c.weight.abs() > 1.0));
        assert!(g.connections.iter().all(|c| c.weight.abs() <= 8.0));
    }

    #[test]
    fn the_reference_weight_scheme_follows_its_thresholds() {
        use WeightChange::{Keep, Perturb, Replace};
        // Severe: perturbed above 0.3, replaced above 0.1, else kept, wherever the gene is.
        for (index, len) in [(0, 20), (19, 20), (3, 5)] {
            for (u, change) in [
                (0.05, Keep),
                (0.2, Replace),
                (0.5, Perturb),
                (0.99, Perturb),
            ] {
                assert_eq!(reference_change(true, index, len, u), change, "{index} {u}");
            }
        }
        // Not severe: in a genome of 10 genes the newest is only gene 9 (9 > 8.0, 8 is
        // not); perturbed above 0.5, replaced above 0.3, else kept.
        for (u, change) in [(0.2, Keep), (0.4, Replace), (0.6, Perturb)] {
            assert_eq!(reference_change(false, 9, 10, u), change, "{u}");
        }
        for (index, len) in [(8, 10), (0, 10), (8, 9), (16, 20)] {
            for u in [0.0, 0.2, 0.4, 0.99] {
                assert_eq!(
                    reference_change(false, index, len, u),
                    Perturb,
                    "{index} {len}"
                );
            }
        }
        assert_eq!(reference_change(false, 17, 20, 0.35), Replace);
    }

    #[test]
    fn the_reference_weight_scheme_keeps_and_replaces_at_its_rates() {
        let reference = GenomeParams {
            weight_range: 100.0,
            perturbation: 1.8,
            weight_scheme: WeightScheme::Reference,
            ..params()
        };
        // 20 genes, every weight 0.5 before each mutation: genes 17–19 are the newest
        // fifth. A gene is kept with probability ½·0.1 + ½·0 = 0.05 in the older part and
        // ½·0.1 + ½·0.3 = 0.2 in the newest; replaced with ½·0.2 = 0.1 and ½·0.2 + ½·0.2
        // = 0.2. A perturbed weight lands in [−1.3, 2.3], a replaced one in [−1.8, 1.8], so
        // below −1.3 with probability 0.5/3.6 of the replaced ones.
        let mut g = Genome::initial(4, 4, &reference, &mut stream(3, "init", 0));
        assert_eq!(g.connections.len(), 20);
        let mut rng = stream(3, "mutate", 0);
        let rounds = 4000;
        let (mut kept, mut low) = ([0usize; 20], [0usize; 20]);
        for _ in 0..rounds {
            g.connections.iter_mut().for_each(|c| c.weight = 0.5);
            g.mutate_weights(&reference, &mut rng);
            for (i, c) in g.connections.iter().enumerate() {
                assert!((-1.8..=2.3).contains(&c.weight), "{}", c.weight);
                kept[i] += usize::from(c.weight == 0.5);
                low[i] += usize::from(c.weight < -1.3);
            }
        }
        let rate =
            |genes: &[usize]| genes.iter().sum::<usize>() as f64 / (genes.len() * rounds) as f64;
        let tail = 0.5 / 3.6;
        assert!(
            (rate(&kept[..17]) - 0.05).abs() < 0.005,
            "{}",
            rate(&kept[..17])
        );
        assert!(
            (rate(&kept[17..]) - 0.2).abs() < 0.02,
            "{}",
            rate(&kept[17..])
        );
        assert!(
            (rate(&low[..17]) - 0.1 * tail).abs() < 0.003,
            "{}",
            rate(&low[..17])
        );
        assert!(
            (rate(&low[17..]) - 0.2 * tail).abs() < 0.008,
            "{}",
            rate(&low[17..])
        );
    }

    #[test]
    fn the_same_structural_mutation_gets_the_same_numbers_within_a_generation() {
        let mut innovations = Innovations::new(3, 2);
        let base = Genome::initial(3, 2, &params(), &mut stream(1, "init", 0));
        let (mut a, mut b) = (base.clone(), base.clone());
        // The same rng: both split the same connection, then add the same link.
        assert!(a.add_node(&mut innovations, &mut stream(2, "m", 0)));
        assert!(b.add_node(&mut innovations, &mut stream(2, "m", 0)));
        assert_eq!(a, b);
        let new_node = a.nodes.last().unwrap().id;
        assert_eq!(new_node, 6);
        assert!(a.add_connection(&mut innovations, &params(), &mut stream(3, "m", 0)));
        assert!(b.add_connection(&mut innovations, &params(), &mut stream(3, "m", 0)));
        assert_eq!(a.connections, b.connections);
        // In the next generation the same split is a new innovation.
        innovations.next_generation();
        let mut c = base.clone();
        c.add_node(&mut innovations, &mut stream(2, "m", 0));
        assert_ne!(c.nodes.last().unwrap().id, new_node);
        assert!(
            c.connections.last().unwrap().innovation > a.connections.last().unwrap().innovation
        );
    }

    #[test]
    fn grown_genomes_stay_well_formed() {
        let mut innovations = Innovations::new(3, 2);
        for seed in 0..20 {
            is_well_formed(&grown(seed, 40, &mut innovations));
        }
    }

    #[test]
    fn without_recurrence_no_cycle_is_added() {
        let mut p = params();
        p.recurrent = false;
        let mut innovations = Innovations::new(3, 2);
        let mut rng = stream(4, "grow", 0);
        let mut g = Genome::initial(3, 2, &p, &mut rng);
        for _ in 0..60 {
            g.add_node(&mut innovations, &mut rng);
            g.add_connection(&mut innovations, &p, &mut rng);
        }
        let graph = g.graph();
        for c in &g.connections {
            assert!(
                c.from != c.to && !graph.reaches(c.to, c.from),
                "cycle through {c:?}"
            );
        }
    }

    #[test]
    fn distance_is_symmetric_and_zero_to_itself() {
        let mut innovations = Innovations::new(3, 2);
        let genomes: Vec<Genome> = (0..8).map(|s| grown(s, 25, &mut innovations)).collect();
        for a in &genomes {
            assert_eq!(distance(a, a, 1.0, 1.0, 0.4), 0.0);
            for b in &genomes {
                assert_eq!(distance(a, b, 1.0, 1.0, 0.4), distance(b, a, 1.0, 1.0, 0.4));
            }
        }
        // E and D by hand: a has innovations 0..8, b the same plus two more.
        let a = Genome::initial(3, 2, &params(), &mut stream(1, "init", 0));
        let mut b = a.clone();
        b.add_node(&mut Innovations::new(3, 2), &mut stream(5, "m", 0));
        // one gene disabled (weight unchanged): matching 8, excess 2, W̄ = 0
        assert_eq!(distance(&a, &b, 1.0, 1.0, 0.4), 2.0);
    }

    #[test]
    fn crossover_keeps_matching_genes_aligned() {
        let mut innovations = Innovations::new(3, 2);
        for seed in 0..20 {
            let a = grown(seed, 30, &mut innovations);
            let b = grown(seed + 100, 30, &mut innovations);
            for equal in [false, true] {
                let mating = Mating {
                    equal,
                    average: false,
                };
                let child = crossover(&a, &b, mating, &mut stream(seed, "x", 0));
                is_well_formed(&child);
                for c in &child.connections {
                    let from_a = a.connections.iter().find(|g| g.innovation == c.innovation);
                    let from_b = b.connections.iter().find(|g| g.innovation == c.innovation);
                    let parent = from_a.or(from_b).expect("every gene comes from a parent");
                    assert_eq!((c.from, c.to), (parent.from, parent.to));
                    assert!(
                        from_a.is_some_and(|g| g.weight == c.weight)
                            || from_b.is_some_and(|g| g.weight == c.weight)
                    );
                    if !equal {
                        assert!(from_a.is_some(), "a gene only the less fit parent has");
                    }
                }
                if !equal {
                    // Every gene of the fitter parent is inherited.
                    assert_eq!(child.connections.len(), a.connections.len());
                }
            }
        }
    }

    #[test]
    fn disabled_genes_stay_disabled_three_times_in_four() {
        let a = Genome::initial(3, 2, &params(), &mut stream(1, "init", 0));
        let mut b = a.clone();
        b.connections[0].enabled = false;
        let trials = 4000;
        let disabled = (0..trials)
            .filter(|&t| {
                let mating = Mating {
                    equal: false,
                    average: false,
                };
                !crossover(&a, &b, mating, &mut stream(t, "x", 0)).connections[0].enabled
            })
            .count() as f64;
        let p = 0.75;
        let se = (p * (1.0 - p) / trials as f64).sqrt();
        assert!(
            (disabled / trials as f64 - p).abs() < 4.0 * se,
            "{disabled}"
        );
    }

    #[test]
    fn averaging_crossover_takes_the_mean_of_matching_weights() {
        let params = params();
        let mut a = Genome::initial(3, 1, &params, &mut stream(1, "a", 0));
        let mut b = Genome::initial(3, 1, &params, &mut stream(1, "b", 0));
        for (c, w) in a.connections.iter_mut().zip([1.0, -2.0, 0.5, 3.0]) {
            c.weight = w;
        }
        for (c, w) in b.connections.iter_mut().zip([3.0, 2.0, -0.5, 1.0]) {
            c.weight = w;
        }
        let mating = Mating {
            equal: false,
            average: true,
        };
        let child = crossover(&a, &b, mating, &mut stream(1, "x", 0));
        let weights: Vec<f64> = child.connections.iter().map(|c| c.weight).collect();
        assert_eq!(weights, [2.0, 0.0, 0.0, 2.0]);
        // Without averaging, each weight is one parent's.
        let mating = Mating {
            equal: false,
            average: false,
        };
        let child = crossover(&a, &b, mating, &mut stream(1, "x", 0));
        for (i, c) in child.connections.iter().enumerate() {
            assert!(c.weight == a.connections[i].weight || c.weight == b.connections[i].weight);
        }
    }
}
