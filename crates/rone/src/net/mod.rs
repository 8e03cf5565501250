//! Neural controllers over a flat parameter vector: feed-forward, Elman, fully recurrent
//! and LSTM networks, as in the lab code of Pagliuca & Nolfi (the guide: docs/networks.md).
//!
//! By default every kind has one bias per hidden and output neuron (there is no bias
//! input unit), as in the lab's later toolkit (evorobotpy), and all activations start at
//! 0 in each episode ([`Network::reset`]). The flat layout, which saved controllers
//! depend on and which must therefore never change, is: all biases first (hidden 1…H,
//! then outputs 1…O), then, for each receiving neuron in the order hidden 1…H, outputs
//! 1…O, its incoming weights in the sender order below.
//!
//! **The paper's bias unit** ([`NetworkSpec::bias_input`], key `controller.bias_input`):
//! the network has no biases of its own and reads one more input after the problem's
//! I, of a constant value v (0.5 in the lab's FARSA double pole). It is an input like
//! the others: the table below holds with I + 1 inputs and without the H+O biases, so
//! the layout is the incoming weights alone, and a 3-10-1 fully recurrent network has
//! 11·(4 + 11) = 165 parameters, as the paper counts them ("4 inputs (3 sensors and 1
//! bias unit)"). It computes as the per-neuron network of I + 1 inputs with zero
//! biases.
//!
//! | kind | hidden neuron j receives | output neuron k receives | parameters |
//! |---|---|---|---|
//! | `feed-forward` | inputs(t) | hidden(t) | H+O + H·I + O·H |
//! | `elman` | inputs(t), hidden(t−1) | hidden(t), outputs(t−1) | H+O + H·(I+H) + O·(H+O) |
//! | `fully-recurrent` | inputs(t), hidden(t−1), outputs(t−1) | inputs(t), hidden(t−1), outputs(t−1) | (H+O)·(1+I+H+O) |
//!
//! | `lstm` | four gate rows over inputs(t), hidden(t−1) | hidden(t) | H+O + 4H·(I+H) + O·H |
//!
//! For 3-10-1 that is 51, 152, 165 and 541 parameters. With no hidden neurons (H = 0,
//! allowed for `feed-forward` and `fully-recurrent`), a feed-forward network's outputs
//! receive the inputs (a perceptron: O + O·I parameters), and a fully recurrent one is
//! a layer of output neurons that also read their own previous activations. The fully recurrent network
//! updates synchronously: `net_j = b_j + Σ w·input(t) + Σ w·act(t−1)`,
//! `act_j(t) = f(net_j)`, and the action is the output activations, or with
//! [`ActionMap::Centred`] (`controller.action = "centred"`) 2·(a − ½) of each, for the
//! paper's logistic motor neurons centred on ½.
//!
//! The LSTM is one layer of H units with a linear read-out through the output neurons,
//! as in the lab's later toolkit: unit j's incoming weights are four rows over the
//! senders (inputs(t), hidden(t−1)), in the order forget, input, output, candidate; with
//! σ the logistic function, `f = σ(net_f + 1)` (a fixed forget bias of 1), `i = σ(net_i)`,
//! `o = σ(net_o)`, `g = tanh(net_g + b_j)`, `c_j ← c_j·f + g·i`, `h_j = tanh(c_j)·o`, and
//! output k is `output_activation(b_k + Σ_j w_kj h_j(t))`. The lab's code reserves b_j
//! but never reads it; rone makes it the candidate's bias, so that no parameter is
//! dead. The `activation` key does not apply to an LSTM (its gates are fixed).

pub mod lockstep;

use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::fmt;

/// The topology of a network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NetworkKind {
    /// Inputs → hidden → outputs, no memory.
    FeedForward,
    /// Hidden and outputs each keep their own previous activations (Elman 1990).
    Elman,
    /// Hidden and outputs receive inputs and every hidden and output neuron's previous
    /// activation (the paper's controller).
    FullyRecurrent,
    /// One layer of LSTM units with a read-out layer (beyond the paper).
    Lstm,
}

impl NetworkKind {
    /// Every kind by name.
    pub const ALL: [(&'static str, NetworkKind); 4] = [
        ("feed-forward", NetworkKind::FeedForward),
        ("elman", NetworkKind::Elman),
        ("fully-recurrent", NetworkKind::FullyRecurrent),
        ("lstm", NetworkKind::Lstm),
    ];
}

impl std::str::FromStr for NetworkKind {
    type Err = crate::validate::UnknownName;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        crate::validate::from_name("network kind", &NetworkKind::ALL, name)
    }
}

impl fmt::Display for NetworkKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = NetworkKind::ALL.iter().find(|(_, k)| k == self);
        f.write_str(name.expect("every kind is listed").0)
    }
}

/// A neuron's activation function. tanh and exp come from the pure-Rust `libm`, so an
/// episode gives the same bits on every machine (the system's C library may not).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Activation {
    /// tanh, in (−1, 1): the paper's choice.
    Tanh,
    /// The logistic function 1/(1+e^−x), in (0, 1).
    Logistic,
    /// The identity.
    Linear,
}

impl Activation {
    #[inline]
    fn apply(self, x: f64) -> f64 {
        match self {
            Activation::Tanh => libm::tanh(x),
            Activation::Logistic => 1.0 / (1.0 + libm::exp(-x)),
            Activation::Linear => x,
        }
    }
}

/// How a network's outputs become the problem's actions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActionMap {
    /// The actions are the output activations (for tanh outputs, in (−1, 1)).
    #[default]
    Identity,
    /// Outputs in (0, 1) centred on ½: the action is 2·(a − ½), so that an output of ½
    /// is the problem's zero (the paper's logistic motor neurons: the double pole's
    /// force 2·F·(a − ½)).
    Centred,
}

impl ActionMap {
    /// Every mapping by name.
    pub const ALL: [(&'static str, ActionMap); 2] = [
        ("identity", ActionMap::Identity),
        ("centred", ActionMap::Centred),
    ];

    /// Whether the actions are the outputs as they are.
    pub fn is_identity(&self) -> bool {
        *self == ActionMap::Identity
    }

    /// The action of output activation `a`: of one value, or of every lane of
    /// [`Lanes`](crate::lanes::Lanes).
    #[inline(always)]
    pub fn apply<T>(self, a: T) -> T
    where
        T: std::ops::Sub<f64, Output = T>,
        f64: std::ops::Mul<T, Output = T>,
    {
        match self {
            ActionMap::Identity => a,
            ActionMap::Centred => 2.0 * (a - 0.5),
        }
    }
}

/// The shape of a network: enough, with a parameter vector, to rebuild it exactly.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// The topology.
    pub kind: NetworkKind,
    /// Number of input units (set by the problem).
    pub inputs: usize,
    /// Number of hidden neurons.
    pub hidden: usize,
    /// Number of output neurons (set by the problem).
    pub outputs: usize,
    /// Activation of the hidden neurons.
    pub activation: Activation,
    /// Activation of the output neurons.
    pub output_activation: Activation,
    /// `None`: every hidden and output neuron has a bias of its own. `Some(v)`: there
    /// are no such biases, and the network reads one more input, after the problem's,
    /// of the constant value v (the paper's bias unit; see the module docs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_input: Option<f64>,
    /// How the outputs become actions.
    #[serde(default, skip_serializing_if = "ActionMap::is_identity")]
    pub action: ActionMap,
}

impl NetworkSpec {
    /// The network `kind` of `inputs`, `hidden` and `outputs` units with tanh neurons,
    /// a bias per neuron and the outputs as actions (rone's default units).
    pub fn new(kind: NetworkKind, inputs: usize, hidden: usize, outputs: usize) -> Self {
        NetworkSpec {
            kind,
            inputs,
            hidden,
            outputs,
            activation: Activation::Tanh,
            output_activation: Activation::Tanh,
            bias_input: None,
            action: ActionMap::Identity,
        }
    }

    /// The same network with the bias input made an input like the others and a zero
    /// bias per neuron: the form [`Network`] and the lane networks compute, over
    /// [`NetworkSpec::with_neuron_biases`]' parameters.
    fn with_bias_as_input(&self) -> NetworkSpec {
        NetworkSpec {
            inputs: self.inputs + usize::from(self.bias_input.is_some()),
            bias_input: None,
            ..*self
        }
    }

    /// `params` in the layout of [`NetworkSpec::with_bias_as_input`]: as they are for a
    /// network with biases per neuron, after H+O zero biases for one with a bias input.
    fn with_neuron_biases<'p>(&self, params: &'p [f64]) -> Cow<'p, [f64]> {
        match self.bias_input {
            None => Cow::Borrowed(params),
            Some(_) => {
                let biases = self.hidden + self.outputs;
                let mut all = Vec::with_capacity(biases + params.len());
                all.resize(biases, 0.0);
                all.extend_from_slice(params);
                Cow::Owned(all)
            }
        }
    }

    /// Whether the kind allows no hidden neurons (see the module docs).
    pub fn allows_no_hidden(kind: NetworkKind) -> bool {
        matches!(kind, NetworkKind::FeedForward | NetworkKind::FullyRecurrent)
    }

    /// The most units a layer (inputs, hidden or outputs) may have.
    pub const MAX_UNITS: usize = 100_000;

    /// The most parameters a network may have (800 MB of them).
    pub const MAX_PARAMETERS: usize = 100_000_000;

    /// Checks that the network is of a size rone can hold: every layer at most
    /// [`NetworkSpec::MAX_UNITS`], at most [`NetworkSpec::MAX_PARAMETERS`] parameters.
    /// [`NetworkSpec::parameter_count`] is meaningful only then.
    pub fn check_size(&self) -> Result<(), NetworkSizeError> {
        let layers = [self.inputs, self.hidden, self.outputs];
        if layers.iter().any(|&n| n > Self::MAX_UNITS) {
            return Err(NetworkSizeError::Layer {
                inputs: self.inputs,
                hidden: self.hidden,
                outputs: self.outputs,
            });
        }
        let count = self.parameter_count();
        if count > Self::MAX_PARAMETERS {
            return Err(NetworkSizeError::Parameters { count });
        }
        Ok(())
    }

    /// Length of the flat parameter vector (see the module docs for the layout).
    pub fn parameter_count(&self) -> usize {
        let (h, o) = (self.hidden, self.outputs);
        let (i, biases) = match self.bias_input {
            None => (self.inputs, h + o),
            Some(_) => (self.inputs + 1, 0),
        };
        biases
            + match self.kind {
                NetworkKind::FeedForward if h == 0 => o * i,
                NetworkKind::FeedForward => h * i + o * h,
                NetworkKind::Elman => h * (i + h) + o * (h + o),
                NetworkKind::FullyRecurrent => (h + o) * (i + h + o),
                NetworkKind::Lstm => 4 * h * (i + h) + o * h,
            }
    }
}

/// Anything that maps observations to actions step by step, with state that starts
/// afresh in each episode: the fixed-topology [`Network`] and NEAT's
/// [`NeatNetwork`](crate::neat::network::NeatNetwork).
pub trait Controller {
    /// Sets the state to its start, as at the beginning of an episode.
    fn reset(&mut self);

    /// One step: reads the observation and returns the actions.
    fn step(&mut self, inputs: &[f64]) -> &[f64];
}

impl Controller for Network<'_> {
    fn reset(&mut self) {
        Network::reset(self);
    }

    fn step(&mut self, inputs: &[f64]) -> &[f64] {
        Network::step(self, inputs)
    }
}

/// A network with its parameters and activation state, ready to step.
#[derive(Clone, Debug)]
pub struct Network<'p> {
    /// The network computed: with a bias input, the network that reads it as one more
    /// input and has zero biases ([`NetworkSpec::with_bias_as_input`]).
    spec: NetworkSpec,
    /// The bias input's value, if the network has one.
    bias_input: Option<f64>,
    /// Its parameters, in the layout of `spec`: borrowed from a genotype during a run
    /// (unless a bias input adds the zero biases), owned by a network that stands alone
    /// (the Python package's).
    params: Cow<'p, [f64]>,
    /// The problem's inputs followed by the bias input's value, if there is one.
    inputs: Vec<f64>,
    /// The actions of the last step, where they are not the output activations.
    actions: Vec<f64>,
    /// Activations of hidden 1…H then outputs 1…O after the last step.
    state: Vec<f64>,
    /// Scratch for the synchronous update.
    next: Vec<f64>,
    /// LSTM only: the cell states c_1…c_H.
    cell: Vec<f64>,
    /// Fully recurrent only: the weights regrouped for the step, receivers in groups of
    /// [`LANES`] (the last padded with zeros): for each group, for each sender in order,
    /// its weights to the group's receivers.
    by_group: Vec<f64>,
    /// Fully recurrent only: the senders' values of this step, inputs then activations.
    senders: Vec<f64>,
}

/// The dot product of `weights` with `values`.
#[inline]
fn dot(weights: &[f64], values: &[f64]) -> f64 {
    weights.iter().zip(values).map(|(w, v)| w * v).sum()
}

/// Receivers updated together by the fully recurrent step.
const LANES: usize = 4;

impl<'p> Network<'p> {
    /// Builds the network `spec` over `params`, which must have
    /// [`NetworkSpec::parameter_count`] values (checked by the caller that reads them).
    ///
    /// # Panics
    /// If `params` has the wrong length: that is a programming error, not bad input.
    pub fn new(spec: NetworkSpec, params: &'p [f64]) -> Self {
        Self::check_length(&spec, params);
        Self::over(spec, spec.with_neuron_biases(params))
    }

    /// [`Network::new`] over parameters it owns.
    ///
    /// # Panics
    /// As [`Network::new`].
    pub fn owning(spec: NetworkSpec, params: Vec<f64>) -> Network<'static> {
        Self::check_length(&spec, &params);
        let params = Cow::Owned(spec.with_neuron_biases(&params).into_owned());
        Network::over(spec, params)
    }

    fn check_length(spec: &NetworkSpec, params: &[f64]) {
        assert_eq!(
            params.len(),
            spec.parameter_count(),
            "parameter vector of the wrong length"
        );
    }

    /// The network `spec` over `params` in the layout of its bias-as-input form.
    fn over(spec: NetworkSpec, params: Cow<'p, [f64]>) -> Self {
        let (bias_input, spec) = (spec.bias_input, spec.with_bias_as_input());
        let units = spec.hidden + spec.outputs;
        let (by_group, senders) = match spec.kind {
            NetworkKind::FullyRecurrent => {
                let (senders, weights) = (spec.inputs + units, &params[units..]);
                let mut by_group = vec![0.0; units.div_ceil(LANES) * senders * LANES];
                for (receiver, incoming) in weights.chunks_exact(senders).enumerate() {
                    let (group, lane) = (receiver / LANES, receiver % LANES);
                    for (sender, &w) in incoming.iter().enumerate() {
                        by_group[(group * senders + sender) * LANES + lane] = w;
                    }
                }
                (by_group, vec![0.0; senders])
            }
            _ => (Vec::new(), Vec::new()),
        };
        Network {
            spec,
            bias_input,
            params,
            inputs: Vec::with_capacity(spec.inputs),
            actions: vec![0.0; spec.outputs],
            state: vec![0.0; units],
            next: vec![0.0; units],
            cell: vec![
                0.0;
                if spec.kind == NetworkKind::Lstm {
                    spec.hidden
                } else {
                    0
                }
            ],
            by_group,
            senders,
        }
    }

    /// Sets every activation to 0, as at the start of an episode.
    pub fn reset(&mut self) {
        self.state.fill(0.0);
        self.cell.fill(0.0);
    }

    /// One step: reads `inputs` (length I) and returns the actions (length O): the
    /// output activations through [`NetworkSpec::action`].
    pub fn step(&mut self, inputs: &[f64]) -> &[f64] {
        let h = self.spec.hidden;
        match self.bias_input {
            None => self.update(inputs),
            Some(value) => {
                let mut with_bias = std::mem::take(&mut self.inputs);
                with_bias.clear();
                with_bias.extend_from_slice(inputs);
                with_bias.push(value);
                self.update(&with_bias);
                self.inputs = with_bias;
            }
        }
        match self.spec.action {
            ActionMap::Identity => &self.state[h..],
            action => {
                for (a, &out) in self.actions.iter_mut().zip(&self.state[h..]) {
                    *a = action.apply(out);
                }
                &self.actions
            }
        }
    }

    /// Updates the activations from `inputs`, which include the bias input if any.
    fn update(&mut self, inputs: &[f64]) {
        let NetworkSpec {
            kind,
            inputs: n_in,
            hidden: h,
            outputs: o,
            ..
        } = self.spec;
        debug_assert_eq!(inputs.len(), n_in, "inputs with the bias input");
        let (biases, weights) = self.params.as_ref().split_at(h + o);
        let (act, out_act) = (self.spec.activation, self.spec.output_activation);
        match kind {
            NetworkKind::FullyRecurrent => {
                // Receivers in groups of LANES, each group's sums kept in registers over
                // all senders; every net input is still summed in sender order.
                let senders = &mut self.senders;
                senders[..n_in].copy_from_slice(inputs);
                senders[n_in..].copy_from_slice(&self.state);
                let group_size = senders.len() * LANES;
                for ((group, next), bias) in self
                    .by_group
                    .chunks_exact(group_size)
                    .zip(self.next.chunks_mut(LANES))
                    .zip(biases.chunks(LANES))
                {
                    let mut sums = [0.0; LANES];
                    sums[..bias.len()].copy_from_slice(bias);
                    for (weights, &value) in group.chunks_exact(LANES).zip(senders.iter()) {
                        for (sum, w) in sums.iter_mut().zip(weights) {
                            *sum += w * value;
                        }
                    }
                    next.copy_from_slice(&sums[..next.len()]);
                }
                let (hidden, out) = self.next.split_at_mut(h);
                hidden.iter_mut().for_each(|u| *u = act.apply(*u));
                out.iter_mut().for_each(|u| *u = out_act.apply(*u));
                std::mem::swap(&mut self.state, &mut self.next);
            }
            NetworkKind::Elman => {
                let (w_hidden, w_out) = weights.split_at(h * (n_in + h));
                let (prev_hidden, prev_out) = self.state.split_at(h);
                let (next_hidden, next_out) = self.next.split_at_mut(h);
                for (j, (next, w)) in next_hidden
                    .iter_mut()
                    .zip(w_hidden.chunks_exact(n_in + h))
                    .enumerate()
                {
                    *next = act
                        .apply(biases[j] + dot(&w[..n_in], inputs) + dot(&w[n_in..], prev_hidden));
                }
                for (k, (next, w)) in next_out
                    .iter_mut()
                    .zip(w_out.chunks_exact(h + o))
                    .enumerate()
                {
                    let net = biases[h + k] + dot(&w[..h], next_hidden) + dot(&w[h..], prev_out);
                    *next = out_act.apply(net);
                }
                std::mem::swap(&mut self.state, &mut self.next);
            }
            NetworkKind::Lstm => {
                let senders = n_in + h;
                let (w_units, w_out) = weights.split_at(4 * h * senders);
                let prev_hidden = &self.state[..h];
                let (next_hidden, next_out) = self.next.split_at_mut(h);
                for (j, rows) in w_units.chunks_exact(4 * senders).enumerate() {
                    let net = |gate: usize| {
                        let w = &rows[gate * senders..(gate + 1) * senders];
                        dot(&w[..n_in], inputs) + dot(&w[n_in..], prev_hidden)
                    };
                    let forget = Activation::Logistic.apply(net(0) + 1.0);
                    let input = Activation::Logistic.apply(net(1));
                    let output = Activation::Logistic.apply(net(2));
                    let candidate = Activation::Tanh.apply(net(3) + biases[j]);
                    self.cell[j] = self.cell[j] * forget + candidate * input;
                    next_hidden[j] = Activation::Tanh.apply(self.cell[j]) * output;
                }
                for (k, (next, w)) in next_out.iter_mut().zip(w_out.chunks_exact(h)).enumerate() {
                    *next = out_act.apply(biases[h + k] + dot(w, next_hidden));
                }
                std::mem::swap(&mut self.state, &mut self.next);
            }
            NetworkKind::FeedForward => {
                let (w_hidden, w_out) = weights.split_at(h * n_in);
                let (hidden, out) = self.state.split_at_mut(h);
                for (j, (unit, w)) in hidden
                    .iter_mut()
                    .zip(w_hidden.chunks_exact(n_in))
                    .enumerate()
                {
                    *unit = act.apply(biases[j] + dot(w, inputs));
                }
                // Without hidden neurons, the outputs read the inputs.
                let senders: &[f64] = if h == 0 { inputs } else { hidden };
                for (k, (unit, w)) in out
                    .iter_mut()
                    .zip(w_out.chunks_exact(senders.len()))
                    .enumerate()
                {
                    *unit = out_act.apply(biases[h + k] + dot(w, senders));
                }
            }
        }
    }
}

/// Why a network is larger than rone can hold ([`NetworkSpec::check_size`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum NetworkSizeError {
    /// A layer has more than [`NetworkSpec::MAX_UNITS`] units.
    #[error(
        "a network of {inputs}-{hidden}-{outputs} units: at most {} in a layer",
        NetworkSpec::MAX_UNITS
    )]
    Layer {
        /// Its inputs.
        inputs: usize,
        /// Its hidden units.
        hidden: usize,
        /// Its outputs.
        outputs: usize,
    },
    /// The network has more than [`NetworkSpec::MAX_PARAMETERS`] parameters.
    #[error(
        "a network of {count} parameters: at most {}",
        NetworkSpec::MAX_PARAMETERS
    )]
    Parameters {
        /// Its parameters.
        count: usize,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(kind: NetworkKind, inputs: usize, hidden: usize, outputs: usize) -> NetworkSpec {
        NetworkSpec::new(kind, inputs, hidden, outputs)
    }

    #[test]
    fn parameter_counts_match_the_paper() {
        assert_eq!(
            spec(NetworkKind::FeedForward, 3, 10, 1).parameter_count(),
            51
        );
        assert_eq!(spec(NetworkKind::Elman, 3, 10, 1).parameter_count(), 152);
        assert_eq!(
            spec(NetworkKind::FullyRecurrent, 3, 10, 1).parameter_count(),
            165
        );
        assert_eq!(spec(NetworkKind::Lstm, 3, 10, 1).parameter_count(), 541);
    }

    #[test]
    fn lstm_by_hand_and_reset() {
        // One input, one unit, one output. Biases b_unit, b_out; the unit's rows
        // forget, input, output, candidate over (x, h'); then o ← h.
        let p = [0.2, -0.1, 0.5, -0.4, 0.3, 0.6, -0.7, 0.8, 0.9, -0.2, 1.5];
        let mut net = Network::new(spec(NetworkKind::Lstm, 1, 1, 1), &p);
        let sigma = |x: f64| 1.0 / (1.0 + libm::exp(-x));
        let run = |net: &mut Network| {
            let (mut h, mut c) = (0.0f64, 0.0f64);
            for x in X {
                let f = sigma(0.5 * x - 0.4 * h + 1.0);
                let i = sigma(0.3 * x + 0.6 * h);
                let o = sigma(-0.7 * x + 0.8 * h);
                let g = libm::tanh(0.9 * x - 0.2 * h + 0.2);
                c = c * f + g * i;
                h = libm::tanh(c) * o;
                let out = libm::tanh(-0.1 + 1.5 * h);
                assert!((net.step(&[x])[0] - out).abs() < 1e-15);
            }
        };
        run(&mut net);
        net.reset();
        run(&mut net);
    }

    // The hand computations below use a 1-input, 2-hidden, 1-output network.
    const X: [f64; 2] = [0.5, -1.0];

    #[test]
    fn feed_forward_by_hand() {
        // biases h1 h2 o; h1←x; h2←x; o←h1,h2
        let p = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7];
        let mut net = Network::new(spec(NetworkKind::FeedForward, 1, 2, 1), &p);
        for x in X {
            let h1 = libm::tanh(0.1 + 0.4 * x);
            let h2 = libm::tanh(-0.2 - 0.5 * x);
            let o = libm::tanh(0.3 + 0.6 * h1 + 0.7 * h2);
            assert!((net.step(&[x])[0] - o).abs() < 1e-15);
        }
    }

    #[test]
    fn networks_without_hidden_neurons_by_hand() {
        // A perceptron, 2 inputs: bias o; o←x1,x2.
        let perceptron = spec(NetworkKind::FeedForward, 2, 0, 1);
        assert_eq!(perceptron.parameter_count(), 3);
        let mut net = Network::new(perceptron, &[0.1, 0.5, -0.3]);
        assert!((net.step(&[0.4, 2.0])[0] - libm::tanh(0.1 + 0.2 - 0.6f64)).abs() < 1e-15);
        // A recurrent output neuron, 1 input: bias o; o←x, o(t−1).
        let recurrent = spec(NetworkKind::FullyRecurrent, 1, 0, 1);
        assert_eq!(recurrent.parameter_count(), 3);
        let mut net = Network::new(recurrent, &[0.1, 0.5, -0.3]);
        let mut o = 0.0f64;
        for x in X {
            o = libm::tanh(0.1 + 0.5 * x - 0.3 * o);
            assert!((net.step(&[x])[0] - o).abs() < 1e-15);
        }
    }

    #[test]
    fn elman_by_hand() {
        // biases h1 h2 o; h1←x,h1',h2'; h2←x,h1',h2'; o←h1,h2,o'
        let p = [
            0.1, -0.2, 0.3, 0.4, 0.5, -0.6, -0.7, 0.8, 0.9, 1.0, -1.1, 1.2,
        ];
        let mut net = Network::new(spec(NetworkKind::Elman, 1, 2, 1), &p);
        let (mut h1, mut h2, mut o) = (0.0f64, 0.0f64, 0.0f64);
        for x in X {
            let n1 = libm::tanh(0.1 + 0.4 * x + 0.5 * h1 - 0.6 * h2);
            let n2 = libm::tanh(-0.2 - 0.7 * x + 0.8 * h1 + 0.9 * h2);
            o = libm::tanh(0.3 + 1.0 * n1 - 1.1 * n2 + 1.2 * o);
            (h1, h2) = (n1, n2);
            assert!((net.step(&[x])[0] - o).abs() < 1e-15);
        }
    }

    #[test]
    fn fully_recurrent_by_hand_and_reset() {
        // biases h1 h2 o; each of h1, h2, o ← x, h1', h2', o'
        let p = [
            0.1, -0.2, 0.3, 0.4, 0.5, -0.6, 0.7, -0.7, 0.8, 0.9, -1.0, 1.1, -1.2, 1.3, 0.2,
        ];
        let mut net = Network::new(spec(NetworkKind::FullyRecurrent, 1, 2, 1), &p);
        let run = |net: &mut Network| {
            let (mut h1, mut h2, mut o) = (0.0f64, 0.0f64, 0.0f64);
            for x in X {
                let n1 = libm::tanh(0.1 + 0.4 * x + 0.5 * h1 - 0.6 * h2 + 0.7 * o);
                let n2 = libm::tanh(-0.2 - 0.7 * x + 0.8 * h1 + 0.9 * h2 - 1.0 * o);
                let no = libm::tanh(0.3 + 1.1 * x - 1.2 * h1 + 1.3 * h2 + 0.2 * o);
                (h1, h2, o) = (n1, n2, no);
                assert!((net.step(&[x])[0] - o).abs() < 1e-15);
            }
        };
        run(&mut net);
        net.reset();
        run(&mut net);
    }

    #[test]
    fn fully_recurrent_matches_the_formula_over_several_groups() {
        // 3-10-1: eleven receivers, three groups of four, the last one padded.
        use rand::RngExt as _;
        let s = spec(NetworkKind::FullyRecurrent, 3, 10, 1);
        let mut rng = crate::seed::stream(5, "test", 0);
        let p: Vec<f64> = (0..s.parameter_count())
            .map(|_| rng.random_range(-2.0..2.0))
            .collect();
        let mut net = Network::new(s, &p);
        let (units, senders) = (11, 14);
        let mut act = vec![0.0; units];
        for t in 0..20 {
            let x = [0.1 * t as f64, -0.3, libm::sin(t as f64)];
            let values: Vec<f64> = x.iter().chain(&act).copied().collect();
            act = (0..units)
                .map(|j| {
                    let w = &p[units + j * senders..units + (j + 1) * senders];
                    let net = w.iter().zip(&values).fold(p[j], |sum, (w, v)| sum + w * v);
                    libm::tanh(net)
                })
                .collect();
            assert_eq!(net.step(&x), &act[10..], "step {t}");
        }
    }

    #[test]
    fn the_papers_units_by_hand() {
        // 1-2-1 fully recurrent, logistic, a bias input of 0.5, the action centred: no
        // biases; each of h1, h2, o ← x, bias, h1', h2', o'.
        let p = [
            0.4, 0.1, 0.5, -0.6, 0.7, -0.7, -0.2, 0.8, 0.9, -1.0, 1.1, 0.3, -1.2, 1.3, 0.2,
        ];
        let paper = NetworkSpec {
            activation: Activation::Logistic,
            output_activation: Activation::Logistic,
            bias_input: Some(0.5),
            action: ActionMap::Centred,
            ..spec(NetworkKind::FullyRecurrent, 1, 2, 1)
        };
        assert_eq!(paper.parameter_count(), 15);
        let sigma = |x: f64| 1.0 / (1.0 + libm::exp(-x));
        let mut net = Network::new(paper, &p);
        let (mut h1, mut h2, mut o) = (0.0f64, 0.0f64, 0.0f64);
        for x in X {
            let n1 = sigma(0.4 * x + 0.1 * 0.5 + 0.5 * h1 - 0.6 * h2 + 0.7 * o);
            let n2 = sigma(-0.7 * x - 0.2 * 0.5 + 0.8 * h1 + 0.9 * h2 - 1.0 * o);
            let no = sigma(1.1 * x + 0.3 * 0.5 - 1.2 * h1 + 1.3 * h2 + 0.2 * o);
            (h1, h2, o) = (n1, n2, no);
            assert!((net.step(&[x])[0] - 2.0 * (o - 0.5)).abs() < 1e-15);
        }
        // The lab's double pole: 3 sensors and the bias unit, 10 hidden, 1 motor.
        let lab = NetworkSpec {
            bias_input: Some(0.5),
            ..spec(NetworkKind::FullyRecurrent, 3, 10, 1)
        };
        assert_eq!(lab.parameter_count(), 11 * (4 + 11));
        // A bias input of value v is a per-neuron bias of v·w on a feed-forward network.
        let with_input = NetworkSpec {
            bias_input: Some(0.5),
            ..spec(NetworkKind::FeedForward, 1, 1, 1)
        };
        let mut a = Network::new(with_input, &[0.8, -0.4, 1.5]);
        let mut b = Network::new(
            spec(NetworkKind::FeedForward, 1, 1, 1),
            &[-0.2, 0.0, 0.8, 1.5],
        );
        for x in X {
            assert_eq!(a.step(&[x]), b.step(&[x]));
        }
    }

    /// A centred action is the problem's zero exactly at ½, so the swarm's LEDs (on for an
    /// action above 0) light exactly above ½, as the paper's binary LED neurons do.
    #[test]
    fn a_centred_action_changes_sign_at_one_half() {
        for a in [
            0.0,
            0.25,
            0.5f64.next_down(),
            0.5,
            0.5f64.next_up(),
            0.75,
            1.0,
        ] {
            let action = ActionMap::Centred.apply(a);
            assert_eq!(action > 0.0, a > 0.5, "{a}");
            assert_eq!(action < 0.0, a < 0.5, "{a}");
        }
        assert_eq!(ActionMap::Centred.apply(1.0), 1.0);
        assert_eq!(ActionMap::Centred.apply(0.0), -1.0);
        assert_eq!(ActionMap::Identity.apply(0.3), 0.3);
    }

    #[test]
    fn logistic_and_linear() {
        let p = [0.0, 0.0, 1.0, 1.0];
        let mut s = spec(NetworkKind::FeedForward, 1, 1, 1);
        s.activation = Activation::Linear;
        s.output_activation = Activation::Logistic;
        let mut net = Network::new(s, &p);
        assert!((net.step(&[2.0])[0] - 1.0 / (1.0 + libm::exp(-2.0f64))).abs() < 1e-15);
    }
}
