"""The junction mass balance of a network run, on a synthetic result (flows written for this
test): zero where the daughters' inflows sum to the parent's outflow, the imbalance where they
do not, only the judged cycle counted."""

from types import SimpleNamespace as NS

import numpy as np
import pytest

from pipeline.extract import EXTRACTORS


def _result(kick: float = 0.0, at: float = 1.5):
    t = np.linspace(0.0, 2.0, 201)
    q = 1e-5 * (1.2 + np.sin(2 * np.pi * t))

    def vessel(parent, q_in, q_out):
        return NS(segment=NS(parent=parent), probes={"flow_inlet_m3_s": q_in, "flow_outlet_m3_s": q_out})

    q1 = 0.3 * q + kick * 1e-5 * (np.abs(t - at) < 1e-9)  # a daughter's inflow off at one time
    vessels = {
        "root": vessel(None, q, q),
        "a": vessel("root", q1, 0.3 * q),
        "b": vessel("root", 0.7 * q, 0.7 * q),
        "a1": vessel("a", 0.1 * q, 0.1 * q),
        "a2": vessel("a", 0.2 * q, 0.2 * q),
    }
    return NS(time_s=t, vessels=vessels, periodicity={"period_s": 1.0}, numerics=NS(duration_s=2.0))


def test_conserved_flows_balance_exactly():
    value, unit = EXTRACTORS["junction_mass_balance"](NS(results={"s": _result()}), "s")
    assert unit == "-" and value < 1e-15


def test_an_imbalance_in_the_judged_cycle_is_found():
    value, _ = EXTRACTORS["junction_mass_balance"](NS(results={"s": _result(kick=1e-6)}), "s")
    assert value == pytest.approx(1e-6 / 2.2, rel=1e-9)  # relative to the largest inflow 2.2e-5


def test_an_imbalance_before_the_judged_cycle_is_not_counted():
    value, _ = EXTRACTORS["junction_mass_balance"](NS(results={"s": _result(kick=1e-3, at=0.5)}), "s")
    assert value < 1e-15
