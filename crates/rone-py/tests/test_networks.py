"""rone.Network against the layout rone documents, computed here independently, and
saved controllers read back."""

import json
import math

import numpy as np
import pytest

import rone


def logistic(x):
    return 1.0 / (1.0 + math.exp(-x))


class Reference:
    """The networks of rone's layout (crates/rone/src/net/mod.rs), written from its
    documentation: biases (hidden, then outputs) first, then each receiver's weights."""

    def __init__(self, kind, inputs, hidden, outputs, parameters):
        self.kind, self.i, self.h, self.o = kind, inputs, hidden, outputs
        self.b = parameters[: hidden + outputs]
        self.w = parameters[hidden + outputs :]
        self.reset()

    def reset(self):
        self.hidden = np.zeros(self.h)
        self.out = np.zeros(self.o)
        self.cell = np.zeros(self.h)

    def step(self, x):
        i, h, o, b, w = self.i, self.h, self.o, self.b, self.w
        if self.kind == "feed-forward":
            wh = w[: h * i].reshape(h, i)
            self.hidden = np.tanh(b[:h] + wh @ x)
            senders = self.hidden if h else x
            wo = w[h * i :].reshape(o, len(senders))
            self.out = np.tanh(b[h:] + wo @ senders)
        elif self.kind == "elman":
            wh = w[: h * (i + h)].reshape(h, i + h)
            wo = w[h * (i + h) :].reshape(o, h + o)
            hidden = np.tanh(b[:h] + wh @ np.concatenate([x, self.hidden]))
            self.out = np.tanh(b[h:] + wo @ np.concatenate([hidden, self.out]))
            self.hidden = hidden
        elif self.kind == "fully-recurrent":
            ww = w.reshape(h + o, i + h + o)
            net = b + ww @ np.concatenate([x, self.hidden, self.out])
            self.hidden, self.out = np.tanh(net[:h]), np.tanh(net[h:])
        else:  # lstm
            senders = np.concatenate([x, self.hidden])
            rows = w[: 4 * h * (i + h)].reshape(h, 4, i + h)
            wo = w[4 * h * (i + h) :].reshape(o, h)
            hidden = np.zeros(h)
            for j in range(h):
                net = rows[j] @ senders
                f, g_in, g_out = logistic(net[0] + 1.0), logistic(net[1]), logistic(net[2])
                candidate = math.tanh(net[3] + b[j])
                self.cell[j] = self.cell[j] * f + candidate * g_in
                hidden[j] = math.tanh(self.cell[j]) * g_out
            self.hidden = hidden
            self.out = np.tanh(b[h:] + wo @ hidden)
        return self.out


@pytest.mark.parametrize(
    "kind,inputs,hidden,outputs,count",
    [
        ("feed-forward", 3, 10, 1, 51),
        ("feed-forward", 4, 0, 2, 10),
        ("elman", 3, 10, 1, 152),
        ("fully-recurrent", 3, 10, 1, 165),
        ("fully-recurrent", 5, 7, 3, 160),
        ("lstm", 3, 10, 1, 541),
    ],
)
def test_a_network_steps_as_its_documented_layout_says(kind, inputs, hidden, outputs, count):
    assert rone.Network.parameter_count(kind, inputs, hidden, outputs) == count
    rng = np.random.default_rng(5)
    parameters = rng.uniform(-1.5, 1.5, count)
    network = rone.Network(kind, inputs, hidden, outputs, parameters)
    reference = Reference(kind, inputs, hidden, outputs, parameters)
    np.testing.assert_array_equal(network.parameters, parameters)
    for episode in range(2):
        network.reset()
        reference.reset()
        for _ in range(40):
            x = rng.uniform(-2, 2, inputs)
            # Summed in another order, and numpy's tanh is not libm's: within rounding.
            np.testing.assert_allclose(network.step(x), reference.step(x), rtol=1e-12, atol=1e-14)


def test_the_papers_units_step_as_the_lab_code_computes_them():
    # 3-10-1 fully recurrent, logistic, a bias input of 0.5, the action centred: every
    # neuron's weights over (x1, x2, x3, 0.5, the 11 activations of the step before).
    assert rone.Network.parameter_count("fully-recurrent", 3, 10, 1, bias_input=0.5) == 165
    rng = np.random.default_rng(7)
    w = rng.uniform(-3, 3, (11, 15))
    network = rone.Network(
        "fully-recurrent", 3, 10, 1, w.ravel(), activation="logistic",
        output_activation="logistic", bias_input=0.5, action="centred",
    )
    act = np.zeros(11)
    for _ in range(30):
        x = rng.uniform(-1, 1, 3)
        act = 1.0 / (1.0 + np.exp(-(w @ np.concatenate([x, [0.5], act]))))
        np.testing.assert_allclose(network.step(x), 2.0 * (act[10:] - 0.5), rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match="action = \"centered\" is not allowed: expected identity or centred"):
        rone.Network("feed-forward", 1, 1, 1, np.zeros(4), action="centered")
    with pytest.raises(ValueError, match="bias_input = inf is not allowed"):
        rone.Network("feed-forward", 1, 1, 1, np.zeros(3), bias_input=np.inf)


def test_a_network_is_refused_with_a_clear_error():
    with pytest.raises(ValueError, match="parameters of a fully-recurrent 3-10-1 network has 3 entries, expected 165"):
        rone.Network("fully-recurrent", 3, 10, 1, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="kind"):
        rone.Network("convolutional", 3, 10, 1, np.zeros(165))
    with pytest.raises(ValueError, match="controller.hidden = 0 is not allowed: expected at least 1 hidden neurons for a elman network"):
        rone.Network("elman", 3, 0, 1, np.zeros(5))
    with pytest.raises(ValueError, match="activation = \"relu\" is not allowed"):
        rone.Network("feed-forward", 1, 1, 1, np.zeros(4), activation="relu")
    with pytest.raises(ValueError, match="at most"):
        rone.Network.parameter_count("fully-recurrent", 10**6, 10, 1)
    with pytest.raises(ValueError, match="finite"):
        rone.Network("feed-forward", 1, 1, 1, [0.0, np.inf, 0.0, 0.0])
    network = rone.Network("feed-forward", 2, 1, 1, np.zeros(5))
    with pytest.raises(ValueError, match="observation has 3 entries, expected 2"):
        network.step([1.0, 2.0, 3.0])


def test_a_saved_controller_reads_back_with_its_record(tmp_path):
    rng = np.random.default_rng(1)
    network = rone.Network("fully-recurrent", 3, 10, 1, rng.normal(size=165))
    saved = {
        "format": "rone-controller/1",
        "problem": {"name": "double-pole"},
        **network.to_dict(),
        "performance": 0.5,
        "fitness": 0.25,
        "generation": 3,
        "evaluations": 1000,
        "seed": 9,
    }
    path = tmp_path / "best.json"
    path.write_text(json.dumps(saved))
    loaded = rone.load_controller(path)
    assert loaded.kind == "fully-recurrent" and loaded.inputs == 3 and loaded.outputs == 1
    np.testing.assert_array_equal(loaded.parameters, network.parameters)
    assert loaded.record["performance"] == 0.5 and loaded.record["seed"] == 9
    assert loaded.record["problem"]["name"] == "double-pole"
    x = rng.uniform(-1, 1, 3)
    np.testing.assert_array_equal(loaded.step(x), network.step(x))
    with pytest.raises(OSError, match="missing.json"):
        rone.load_controller(tmp_path / "missing.json")
    path.write_text(json.dumps({**saved, "format": "other/2"}))
    with pytest.raises(ValueError, match="not a rone-controller/1 controller file"):
        rone.load_controller(path)
