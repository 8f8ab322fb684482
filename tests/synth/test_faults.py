"""Faults: each shows in the logged signals inside its interval and nowhere before; drawing and labelling."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.synth.faults import (
    FAULT_KINDS,
    EffectsRequest,
    Fault,
    FaultRequest,
    draw_hidden_effects,
    label_faults,
    schedule_faults,
)
from pipeline.vehicle.extensions import CATALOGUE, NEUTRAL

DURATION_S = 2.5 * 3600.0


def counterfactual(flight, drawn_plan, settings, kind: str, seed: int):
    """(fault, labelled fault, faulty record, the same flight without the fault), fault drawn as in a mission."""
    plan = drawn_plan(seed, DURATION_S)
    (fault,) = schedule_faults([FaultRequest(kind)], DURATION_S, plan.depth_max, settings.faults,
                               np.random.default_rng(seed))
    faulty, clean = flight(plan, faults=(fault,), seed=seed), flight(plan, seed=seed)
    labelled = label_faults([fault], faulty, settings.faults)
    return fault, labelled, faulty, clean


def window(record, start_s: float, end_s: float) -> np.ndarray:
    t = record.slow_time
    return (t >= start_s) & (t < end_s)


def assert_identical_before(faulty, clean, start_s: float) -> None:
    before = faulty.slow_time < start_s
    np.testing.assert_array_equal(faulty.slow[:, before], clean.slow[:, before])
    assert not np.array_equal(faulty.slow, clean.slow)


@pytest.mark.parametrize("seed", [1, 2])
def test_stuck_elevator_is_logged_constant_while_the_command_moves(flight, drawn_plan, settings, tethys, seed):
    fault, (label,), faulty, clean = counterfactual(flight, drawn_plan, settings, "elevator_stuck", seed)
    assert_identical_before(faulty, clean, fault.start_s)
    # the servo runs to the nearest angle within the jam limit and stops; the label starts there
    servo = tethys.coefficients
    travel_s = 2 * servo.elevator_limit / servo.elevator_rate
    assert fault.start_s <= label.label_start_s <= fault.start_s + travel_s + settings.flight.step_s
    assert label.label_end_s == fault.end_s
    jam = window(faulty, label.label_start_s + settings.flight.step_s, fault.end_s)
    stuck = faulty.slow_column("elevator")[jam]
    assert np.ptp(stuck) == 0.0 and abs(stuck[0]) <= fault.value + 1e-12
    assert np.ptp(faulty.slow_column("elevator_cmd")[jam]) > math.radians(2.0)
    assert np.ptp(faulty.slow_column("elevator_actual")[jam]) == 0.0
    waiting = window(faulty, fault.start_s, label.label_start_s - settings.flight.step_s)
    assert np.all(np.abs(faulty.slow_column("elevator")[waiting]) > fault.value)
    after = window(faulty, fault.end_s, fault.end_s + 600.0)
    assert np.ptp(faulty.slow_column("elevator")[after]) > math.radians(1.0)
    assert label.note == f"elevator stuck at {math.degrees(stuck[0]):+.2f} deg"


@pytest.mark.parametrize("seed", [1, 2])
def test_stuck_battery_is_logged_constant_while_the_command_moves(flight, drawn_plan, settings, seed):
    fault, labels, faulty, clean = counterfactual(flight, drawn_plan, settings, "battery_stuck", seed)
    assert_identical_before(faulty, clean, fault.start_s)
    inside = window(faulty, fault.start_s + settings.flight.step_s, fault.end_s)
    assert np.ptp(faulty.slow_column("mass_position")[inside]) == 0.0
    assert np.ptp(faulty.slow_column("mass_position_cmd")[inside]) > 0.005
    assert np.ptp(clean.slow_column("mass_position")[inside]) > 0.005
    # labelled where the command is away from the stuck battery, stretches closer than the merge gap as one
    away = np.abs(faulty.slow_column("mass_position_cmd") - faulty.slow_column("mass_position"))
    away = inside & (away > settings.faults.battery_acting_m)
    labelled = np.zeros_like(away)
    for label in labels:
        assert fault.start_s <= label.label_start_s < label.label_end_s <= fault.end_s
        span = window(faulty, label.label_start_s, label.label_end_s)
        assert away[span][0] and away[span][-1]
        labelled |= span
    assert labels and not (away & ~labelled).any()
    for first, second in zip(labels, labels[1:]):
        assert second.label_start_s - first.label_end_s >= settings.faults.battery_merge_s


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_elevator_loss_needs_more_elevator_and_tracks_pitch_worse(flight, drawn_plan, settings, seed):
    fault, (label,), faulty, clean = counterfactual(flight, drawn_plan, settings, "elevator_loss", seed)
    assert_identical_before(faulty, clean, fault.start_s)
    inside = window(faulty, fault.start_s, fault.end_s)

    def typical_elevator(record):
        return np.median(np.abs(record.slow_column("elevator")[inside]))

    def pitch_error(record):
        return np.mean(np.abs(record.slow_column("theta") - record.slow_column("pitch_cmd"))[inside])

    # a weaker fin needs a larger angle for the same moment (the battery carries part of the load)
    assert typical_elevator(faulty) > 1.15 * typical_elevator(clean)
    assert pitch_error(faulty) > 1.2 * pitch_error(clean)
    assert f"{fault.value:.2f}" in label.note


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_collision_kicks_the_logged_pitch(flight, drawn_plan, settings, seed):
    fault, (label,), faulty, clean = counterfactual(flight, drawn_plan, settings, "collision", seed)
    assert_identical_before(faulty, clean, fault.start_s)
    pitch_change = faulty.fast_column("pitch") - clean.fast_column("pitch")
    t = faulty.fast_time
    near = (t >= fault.start_s) & (t < fault.end_s + 30.0)
    assert np.degrees(np.abs(pitch_change[near]).max()) > 2.0
    # the kick is in the direction of the moment (positive: nose up)
    kick = pitch_change[near][np.argmax(np.abs(pitch_change[near]))]
    assert np.sign(kick) == np.sign(fault.value)
    assert label.label_start_s == pytest.approx(fault.start_s, abs=settings.flight.step_s)
    assert label.label_end_s == fault.end_s


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_bottoming_stops_the_depth_at_the_seafloor_while_the_controller_pushes(flight, drawn_plan, settings, seed):
    fault, (label,), faulty, clean = counterfactual(flight, drawn_plan, settings, "bottoming", seed)
    floor = fault.value
    assert fault.start_s <= label.label_start_s < label.label_end_s <= fault.end_s
    assert_identical_before(faulty, clean, label.label_start_s)
    contact = window(faulty, label.label_start_s, label.label_end_s)
    depth = faulty.slow_column("depth")[contact]
    assert depth.max() < floor and depth.min() > floor - 1.5
    assert clean.slow_column("z").max() > floor + 2.0  # without the seafloor the dive would go on
    # on the bottom the controller still asks for the full dive
    pitch_cmd = faulty.slow_column("pitch_cmd")[contact]
    assert np.mean(pitch_cmd == -settings.flight.gains.pitch_limit) > 0.9
    assert np.mean(faulty.slow_column("contact_force")[contact] > 0) > 0.9
    assert faulty.slow_column("contact_force")[~window(faulty, fault.start_s, fault.end_s)].max() == 0.0


def test_a_seafloor_the_vehicle_never_reaches_is_not_labelled(flight, drawn_plan, settings):
    plan = drawn_plan(1, 3600.0)
    fault = Fault("bottoming", 600.0, 1800.0, plan.depth_max + 20.0)
    record = flight(plan, faults=(fault,))
    assert record.acting_s == (None,)
    assert label_faults([fault], record, settings.faults) == ()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_drawn_faults_fit_the_mission_without_overlap(settings, seed):
    requests = [FaultRequest(kind) for kind in FAULT_KINDS] + [FaultRequest("collision", start_s=1000.0,
                                                                            duration_s=3.0, value=-15.0)]
    duration = 6 * 3600.0
    faults = schedule_faults(requests, duration, 60.0, settings.faults, np.random.default_rng(seed))
    assert sorted(f.kind for f in faults) == sorted(r.kind for r in requests)
    drawn = [f for f in faults if f.start_s != 1000.0]
    for f in drawn:
        limits = settings.faults.ranges[f.kind]
        assert settings.faults.edge_margin_s <= f.start_s and f.end_s <= duration - settings.faults.edge_margin_s
        assert limits.duration_s[0] <= f.end_s - f.start_s <= limits.duration_s[1]
        if f.kind == "bottoming":
            assert 60.0 - limits.value[1] <= f.value <= 60.0 - limits.value[0]
        elif f.kind == "collision":
            assert limits.value[0] <= abs(f.value) <= limits.value[1]
    for a, b in zip(drawn, drawn[1:]):
        assert b.start_s >= a.end_s + settings.faults.spacing_s
    assert any(f.start_s == 1000.0 and f.value == -15.0 for f in faults)


def test_faults_that_cannot_fit_are_a_config_error(settings):
    with pytest.raises(ConfigError, match="cannot fit"):
        schedule_faults([FaultRequest("battery_stuck")] * 3, 3600.0, 60.0, settings.faults,
                        np.random.default_rng(0))
    with pytest.raises(ConfigError, match="unknown fault kind"):
        FaultRequest("rudder_stuck")


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_hidden_effects_follow_the_request_and_the_prior(settings, seed):
    priors = settings.effect_priors
    rng = np.random.default_rng(seed)
    assert draw_hidden_effects(EffectsRequest(), priors, rng) == NEUTRAL
    fixed = draw_hidden_effects(EffectsRequest(fixed={"elevator_lag": 0.7}, drawn=frozenset({"cg_x_offset"})),
                                priors, rng)
    assert fixed.elevator_lag == 0.7
    prior = priors["cg_x_offset"]
    assert prior.low <= abs(fixed.cg_x_offset) <= prior.high
    assert {k for k, v in fixed.as_dict().items() if v != getattr(NEUTRAL, k)} == {"elevator_lag", "cg_x_offset"}
    # over many missions every effect appears about as often as its prior says, within its range
    draws = [draw_hidden_effects(EffectsRequest(draw_others=True), priors, rng) for _ in range(400)]
    for spec in CATALOGUE:
        values = np.array([d.in_units()[spec.name] for d in draws])  # the priors are in the catalogue's units
        present = values != spec.neutral
        assert abs(present.mean() - priors[spec.name].probability) < 0.1, spec.name
        magnitude = np.abs(values[present]) if priors[spec.name].signed else values[present]
        assert np.all((priors[spec.name].low <= magnitude) & (magnitude <= priors[spec.name].high))
        if priors[spec.name].signed:
            assert 0.3 < np.mean(values[present] > 0) < 0.7


def test_unknown_hidden_effect_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown effect"):
        EffectsRequest(fixed={"rudder_offset": 1.0})
