"""Shared fixtures of the synthesiser tests: the project's settings and small flights."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from pipeline.synth.settings import SynthSettings, load_synth_settings
from pipeline.synth.faults import Fault
from pipeline.synth.flight import FlightPlan, FlightRecord, draw_flight_plan, fly
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import ModelExtensions

Flight = Callable[..., FlightRecord]


@pytest.fixture(scope="session")
def settings() -> SynthSettings:
    return load_synth_settings()


@pytest.fixture
def drawn_plan(settings: SynthSettings) -> Callable[[int, float], FlightPlan]:
    """``drawn_plan(seed, duration_s)``: a mission plan as `synthesise_mission` draws it."""

    def draw(seed: int, duration_s: float) -> FlightPlan:
        return draw_flight_plan(duration_s, settings.plan, np.random.default_rng(seed))

    return draw


@pytest.fixture
def flight(tethys: VehicleConfig, settings: SynthSettings) -> Flight:
    """``flight(plan, extensions=..., faults=..., seed=..., flight_settings=...)`` flies Tethys."""

    def run(plan: FlightPlan, *, extensions: ModelExtensions = ModelExtensions(), faults: tuple[Fault, ...] = (),
            seed: int = 1, flight_settings=None) -> FlightRecord:
        return fly(tethys, plan, extensions, faults, flight_settings or settings.flight, seed)

    return run
