"""Choice rules at extreme settings, naive arms, payoff bias, initial traits and ideal learners.

Expected values come from the rules' definitions and from the textbook models of cultural
transmission (Boyd & Richerson 1985; Cavalli-Sforza & Feldman 1981), not from the code's output.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from culture_sim.model.transmission import TransmissionSettings, choice_weights


# --- every rule keeps its choice at extreme settings --------------------------------------
def test_weight_extreme_weights_keep_their_proportions():
    # the sum overflows: 1e308 + 1e308 is inf in floating point
    p = choice_weights(TransmissionSettings(), np.array([1e308, 1e308, 1e-300]))
    assert np.allclose(p, [0.5, 0.5, 0.0])


def test_uniform_ignores_extreme_weights():
    p = choice_weights(TransmissionSettings(choice="uniform"), np.array([1e308, 1e308, 1e-300]))
    assert np.allclose(p, [1 / 3, 1 / 3, 1 / 3])


def test_conformist_700_attends_the_majority():
    # 3^700 overflows; the minority's share is (2/3)^700 = 1e-123 of the majority's
    t = TransmissionSettings(choice="conformist", conformity=700.0)
    p = choice_weights(t, np.ones(5), labels=np.array([1, 1, 1, 2, 2]))
    assert np.allclose(p, [1 / 3, 1 / 3, 1 / 3, 0, 0])
    t = TransmissionSettings(choice="conformist", conformity=1e-300)  # every class alike
    p = choice_weights(t, np.ones(3), labels=np.array([1, 1, 2]))
    assert np.allclose(p, [0.25, 0.25, 0.5])


def test_prestige_exponent_1000_attends_the_most_prestigious():
    t = TransmissionSettings(choice="prestige", prestige_exponent=1000.0)
    p = choice_weights(t, np.ones(3), prestige=np.array([5.0, 4.0, 0.5]))
    assert np.allclose(p, [1, 0, 0])
    t = TransmissionSettings(choice="prestige", prestige_exponent=-1000.0)
    p = choice_weights(t, np.ones(3), prestige=np.array([5.0, 4.0, 0.5]))
    assert np.allclose(p, [0, 0, 1])


def test_success_selectivity_50_attends_the_lowest_error():
    # exp(-50 * 15) and exp(-50 * 25) both underflow to 0
    t = TransmissionSettings(choice="success", selectivity=50.0)
    p = choice_weights(t, np.array([1.0, 1.0, 2.0]), errors=np.array([25.0, 15.0, 20.0]))
    assert np.allclose(p, [0, 1, 0])
    # two models at the lowest error share it by weight
    p = choice_weights(t, np.array([1.0, 3.0, 2.0]), errors=np.array([15.0, 15.0, 20.0]))
    assert np.allclose(p, [0.25, 0.75, 0])


def test_payoff_extreme_payoffs_keep_their_proportions():
    t = TransmissionSettings(choice="payoff")
    p = choice_weights(t, np.array([10.0, 10.0]), payoffs=np.array([1e308, 1e307]))
    assert np.allclose(p, [10 / 11, 1 / 11])
    p = choice_weights(t, np.array([1.0, 1.0]), payoffs=np.array([1e-320, 1e-322]))
    assert np.allclose(p, [1, 0], atol=0.02)  # subnormal: 100 : 1 within their precision


def test_payoff_bias_is_weight_times_payoff():
    t = TransmissionSettings(choice="payoff")
    p = choice_weights(t, np.array([1.0, 2.0, 1.0]), payoffs=np.array([2.0, 1.0, 4.0]))
    assert np.allclose(p, np.array([2, 2, 4]) / 8)


# --- naive arms ---------------------------------------------------------------------------
def test_naive_ignore_leaves_arms_that_have_not_performed_out_of_the_classes():
    labels = np.array([-1, -1, -1, -1, -1, 3])  # five naive neighbours and a demonstrator
    count = TransmissionSettings(choice="conformist", conformity=3.0)
    p = choice_weights(count, np.ones(6), labels=labels)
    assert math.isclose(p[5], 1 / (1 + 5**3))
    ignore = TransmissionSettings(choice="conformist", conformity=3.0, naive="ignore")
    assert np.allclose(choice_weights(ignore, np.ones(6), labels=labels), [0, 0, 0, 0, 0, 1])
    # nobody has performed: by weight
    p = choice_weights(ignore, np.array([1.0, 3.0]), labels=np.array([-1, -1]))
    assert np.allclose(p, [0.25, 0.75])
    # payoff: naive arms are left out too
    t = TransmissionSettings(choice="payoff", naive="ignore")
    p = choice_weights(t, np.ones(3), labels=np.array([-1, 2, 4]), payoffs=np.array([9.0, 1, 3]))
    assert np.allclose(p, [0, 0.25, 0.75])


def test_bad_transmission_settings_are_refused():
    for kw in (
        {"naive": "skip"},
        {"default_payoff": 0.0},
        {"payoffs": {"m": -1.0}},
        {"payoffs": {"m": math.inf}},
    ):
        with pytest.raises(ValueError):
            TransmissionSettings(**kw)
