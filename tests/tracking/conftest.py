"""Shared simulated passes with exact truth (see fixtures.py)."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from pipeline.results.tracking import ChassisMotion, Excitation, OrderAmplitudes
from pipeline.tracking import (
    chassis_motion,
    order_amplitudes,
    track_excitation,
)

from .fixtures import SimPass, liftoff_pass, linear_pass


@dataclass(frozen=True)
class Tracked:
    sim: SimPass
    excitation: Excitation
    orders: OrderAmplitudes
    chassis: ChassisMotion


def run_chain(sim: SimPass) -> Tracked:
    (ex,) = track_excitation(sim.recording, [sim.window])
    orders = order_amplitudes(sim.recording, sim.window, ex)
    return Tracked(sim, ex, orders, chassis_motion(orders, ex, sim.machine))


@pytest.fixture(scope="session")
def linear_tracked() -> Tracked:
    """k1 = 2e7 N/m, zeta 0.1: run-up 0 -> 264 rad/s in 3 s, 8 s steady, 3 s down."""
    return run_chain(linear_pass())


@pytest.fixture(scope="session")
def stiff_linear_tracked() -> Tracked:
    """k1 = 6e7 N/m, bilateral: the linear contact force goes far below zero."""
    return run_chain(linear_pass(k1=6e7, seed=4))


@pytest.fixture(scope="session")
def liftoff_tracked() -> Tracked:
    """k1 = 6e7 N/m, unilateral contact: the drum leaves the soil every cycle."""
    return run_chain(liftoff_pass())
