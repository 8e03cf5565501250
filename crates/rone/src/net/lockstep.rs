//! Controllers stepped for several episodes at once, one lane per episode: the
//! networks of this module's parent computed lane-wise, and any [`Controller`] run once
//! per lane.
//!
//! A [`LaneNetwork`] holds one genome's parameters, shared by every lane, and each
//! lane's activations; every net input is summed lane by lane in exactly the order the
//! scalar [`Network::step`](super::Network::step) sums it (the fully recurrent network
//! from its bias through the senders; the others as a bias plus `Iterator::sum`'s dot
//! products, which start from −0), and tanh is the lane-wise port of `libm`'s, so every
//! lane gives the scalar network's bits, as does the logistic function through the
//! lane-wise port of `libm`'s `exp`. LSTM networks and NEAT's networks run as [`PerLane`] controllers.

use super::{Activation, Controller, NetworkKind, NetworkSpec};
use crate::lanes::{Lanes, Mask, Simd, libm};
use std::borrow::Cow;

/// A controller for [`Simd::LANES`] episodes at once, on backend `S`.
pub trait LaneController<S: Simd> {
    /// Sets lane `lane`'s state to its start, as at the beginning of an episode.
    fn reset_lane(&mut self, lane: usize);

    /// One step of every lane: reads the observations (one [`Lanes`] per input) and
    /// returns the actions (one per output). Lanes outside `active` run no episode: their
    /// actions are unspecified.
    fn step(&mut self, inputs: &[Lanes<S>], active: Mask<S>) -> &[Lanes<S>];
}

/// A network of [`NetworkKind::FeedForward`], [`NetworkKind::Elman`] or
/// [`NetworkKind::FullyRecurrent`] over one parameter vector, with lanes of activations.
#[derive(Clone)]
pub struct LaneNetwork<'p, S: Simd> {
    simd: S,
    /// The network computed: with a bias input, its bias-as-input form, as for
    /// [`Network`](super::Network).
    spec: NetworkSpec,
    /// The problem's inputs, without the bias input.
    problem_inputs: usize,
    /// The parameters in the layout of `spec`.
    params: Cow<'p, [f64]>,
    /// The senders' values of a step: the inputs (the bias input last, if any), then the
    /// activations of hidden 1…H and outputs 1…O after the last step.
    values: Vec<Lanes<S>>,
    /// Scratch for the synchronous update (hidden, then outputs).
    next: Vec<Lanes<S>>,
    /// The actions of the last step, where they are not the output activations.
    actions: Vec<Lanes<S>>,
}

/// The dot product of `weights` with `values`, as `Iterator::sum` of the products.
#[inline(always)]
fn dot<S: Simd>(simd: S, weights: &[f64], values: &[Lanes<S>]) -> Lanes<S> {
    let mut sum = Lanes::splat(simd, -0.0);
    for (&w, &v) in weights.iter().zip(values) {
        sum = sum + w * v;
    }
    sum
}

/// `activation` of every lane, as [`Activation::apply`] of each.
#[inline(always)]
fn activate<S: Simd>(activation: Activation, x: Lanes<S>) -> Lanes<S> {
    match activation {
        Activation::Tanh => libm::tanh(x),
        Activation::Logistic => 1.0 / (1.0 + libm::exp(-x)),
        Activation::Linear => x,
    }
}

/// `activation` of every unit. tanh runs on four units at a time as one computation
/// (two [`Pair`](crate::lanes::Pair)s paired; the last four padded with copies of the
/// last unit), so that
/// four of its long chains of dependent instructions interleave; a single unit runs
/// alone.
#[inline(always)]
fn activate_all<S: Simd>(activation: Activation, units: &mut [Lanes<S>]) {
    if activation != Activation::Tanh {
        for unit in units {
            *unit = activate(activation, *unit);
        }
        return;
    }
    if let [unit] = units {
        *unit = libm::tanh(*unit);
        return;
    }
    let last = units.len() - 1;
    for start in (0..units.len()).step_by(4) {
        let unit = |i: usize| units[(start + i).min(last)];
        let four = (unit(0).join(unit(1))).join(unit(2).join(unit(3)));
        let (ab, cd) = libm::tanh(four).split();
        let (a, b) = ab.split();
        let (c, d) = cd.split();
        for (i, value) in [a, b, c, d].into_iter().enumerate() {
            if let Some(unit) = units.get_mut(start + i) {
                *unit = value;
            }
        }
    }
}

impl<'p, S: Simd> LaneNetwork<'p, S> {
    /// The network `spec` over `params` on `simd`'s lanes, every lane reset; `None` for an
    /// LSTM, which has no lane-wise form.
    ///
    /// # Panics
    /// If `params` has the wrong length (a programming error, as for [`Network::new`](crate::net::Network::new)).
    pub fn new(simd: S, spec: NetworkSpec, params: &'p [f64]) -> Option<Self> {
        if spec.kind == NetworkKind::Lstm {
            return None;
        }
        assert_eq!(
            params.len(),
            spec.parameter_count(),
            "parameter vector of the wrong length"
        );
        let (params, problem_inputs) = (spec.with_neuron_biases(params), spec.inputs);
        let bias_input = spec.bias_input;
        let spec = spec.with_bias_as_input();
        let units = spec.hidden + spec.outputs;
        let zero = Lanes::splat(simd, 0.0);
        let mut values = vec![zero; spec.inputs + units];
        if let Some(value) = bias_input {
            values[problem_inputs] = Lanes::splat(simd, value);
        }
        Some(LaneNetwork {
            simd,
            spec,
            problem_inputs,
            params,
            values,
            next: vec![zero; units],
            actions: vec![zero; spec.outputs],
        })
    }
}

impl<S: Simd> LaneController<S> for LaneNetwork<'_, S> {
    #[inline(always)]
    fn reset_lane(&mut self, lane: usize) {
        for unit in &mut self.values[self.spec.inputs..] {
            unit.set(lane, 0.0);
        }
    }

    #[inline(always)]
    fn step(&mut self, inputs: &[Lanes<S>], _: Mask<S>) -> &[Lanes<S>] {
        let simd = self.simd;
        let NetworkSpec {
            kind,
            inputs: n_in,
            hidden: h,
            outputs: o,
            activation: act,
            output_activation: out_act,
            action,
            ..
        } = self.spec;
        debug_assert_eq!(inputs.len(), self.problem_inputs);
        let (biases, weights) = self.params.split_at(h + o);
        self.values[..self.problem_inputs].copy_from_slice(inputs);
        if kind == NetworkKind::FullyRecurrent {
            let senders = &self.values;
            for ((next, &bias), incoming) in self
                .next
                .iter_mut()
                .zip(biases)
                .zip(weights.chunks_exact(senders.len()))
            {
                let mut sum = Lanes::splat(simd, bias);
                for (&w, &v) in incoming.iter().zip(senders) {
                    sum = sum + w * v;
                }
                *next = sum;
            }
            if act == out_act {
                activate_all(act, &mut self.next);
            } else {
                let (next_hidden, next_out) = self.next.split_at_mut(h);
                activate_all(act, next_hidden);
                activate_all(out_act, next_out);
            }
        } else {
            let (inputs, previous) = self.values.split_at(n_in);
            let (prev_hidden, prev_out) = previous.split_at(h);
            let (next_hidden, next_out) = self.next.split_at_mut(h);
            let (hidden_biases, out_biases) = biases.split_at(h);
            if kind == NetworkKind::Elman {
                let (w_hidden, w_out) = weights.split_at(h * (n_in + h));
                for ((next, &bias), w) in next_hidden
                    .iter_mut()
                    .zip(hidden_biases)
                    .zip(w_hidden.chunks_exact(n_in + h))
                {
                    *next =
                        bias + dot(simd, &w[..n_in], inputs) + dot(simd, &w[n_in..], prev_hidden);
                }
                activate_all(act, next_hidden);
                for ((next, &bias), w) in next_out
                    .iter_mut()
                    .zip(out_biases)
                    .zip(w_out.chunks_exact(h + o))
                {
                    *next = bias + dot(simd, &w[..h], next_hidden) + dot(simd, &w[h..], prev_out);
                }
                activate_all(out_act, next_out);
            } else {
                let (w_hidden, w_out) = weights.split_at(h * n_in);
                for ((next, &bias), w) in next_hidden
                    .iter_mut()
                    .zip(hidden_biases)
                    .zip(w_hidden.chunks_exact(n_in))
                {
                    *next = bias + dot(simd, w, inputs);
                }
                activate_all(act, next_hidden);
                // Without hidden neurons, the outputs read the inputs.
                let senders: &[Lanes<S>] = if h == 0 { inputs } else { next_hidden };
                for ((next, &bias), w) in next_out
                    .iter_mut()
                    .zip(out_biases)
                    .zip(w_out.chunks_exact(senders.len()))
                {
                    *next = bias + dot(simd, w, senders);
                }
                activate_all(out_act, next_out);
            }
        }
        self.values[n_in..].copy_from_slice(&self.next);
        let outputs = &self.values[n_in + h..];
        if action.is_identity() {
            return outputs;
        }
        for (a, &out) in self.actions.iter_mut().zip(outputs) {
            *a = action.apply(out);
        }
        &self.actions
    }
}

/// Any controller, one copy per lane, each stepped on its own lane's observation.
pub struct PerLane<'a, S: Simd> {
    controllers: Vec<Box<dyn Controller + 'a>>,
    /// Scratch of a step, kept so that a step allocates nothing: one lane's
    /// observation, the inputs as arrays, the actions as arrays.
    observation: Vec<f64>,
    input_arrays: Vec<S::Array>,
    action_arrays: Vec<S::Array>,
    actions: Vec<Lanes<S>>,
}

impl<'a, S: Simd> PerLane<'a, S> {
    /// A controller from `make` (each reset) per lane of `simd`, with `outputs` actions.
    pub fn new(simd: S, make: impl Fn() -> Box<dyn Controller + 'a>, outputs: usize) -> Self {
        PerLane {
            controllers: (0..S::LANES).map(|_| make()).collect(),
            observation: Vec::new(),
            input_arrays: Vec::new(),
            action_arrays: vec![simd.array(0.0); outputs],
            actions: vec![Lanes::splat(simd, 0.0); outputs],
        }
    }
}

impl<S: Simd> LaneController<S> for PerLane<'_, S> {
    fn reset_lane(&mut self, lane: usize) {
        self.controllers[lane].reset();
    }

    fn step(&mut self, inputs: &[Lanes<S>], active: Mask<S>) -> &[Lanes<S>] {
        self.input_arrays.clear();
        self.input_arrays
            .extend(inputs.iter().map(|input| input.to_array()));
        for (lane, controller) in self.controllers.iter_mut().enumerate() {
            if !active.test(lane) {
                continue;
            }
            self.observation.clear();
            self.observation
                .extend(self.input_arrays.iter().map(|input| input.as_ref()[lane]));
            let step = controller.step(&self.observation);
            for (action, &value) in self.action_arrays.iter_mut().zip(step) {
                action.as_mut()[lane] = value;
            }
        }
        for (lanes, &values) in self.actions.iter_mut().zip(&self.action_arrays) {
            *lanes = Lanes::from_array(lanes.simd(), values);
        }
        &self.actions
    }
}

/// The lane controller of a candidate: a [`LaneNetwork`] where one exists, else
/// [`PerLane`] copies of its scalar controller.
pub enum AnyLaneController<'a, S: Simd> {
    /// A network computed lane-wise.
    Network(LaneNetwork<'a, S>),
    /// Scalar controllers, one per lane.
    PerLane(PerLane<'a, S>),
}

impl<S: Simd> LaneController<S> for AnyLaneController<'_, S> {
    #[inline(always)]
    fn reset_lane(&mut self, lane: usize) {
        match self {
            AnyLaneController::Network(net) => net.reset_lane(lane),
            AnyLaneController::PerLane(per_lane) => per_lane.reset_lane(lane),
        }
    }

    #[inline(always)]
    fn step(&mut self, inputs: &[Lanes<S>], active: Mask<S>) -> &[Lanes<S>] {
        match self {
            AnyLaneController::Network(net) => net.step(inputs, active),
            AnyLaneController::PerLane(per_lane) => per_lane.step(inputs, active),
        }
    }
}
