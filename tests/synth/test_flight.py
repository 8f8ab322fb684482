"""Closed-loop flight: tracking of the yo-yo, the actuator chain between log and water, hidden effects."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pipeline.errors import SimulationError
from pipeline.synth.faults import Fault
from pipeline.synth.flight import SLOW_COLUMNS, FlightPlan, FlightRecord, draw_flight_plan
from pipeline.vehicle.extensions import ModelExtensions, actual_elevator

SETTLE_S = 900.0  # the battery trim needs a few minutes to find its position


def legs(record: FlightRecord) -> list[tuple[int, int, float]]:
    """(first, last slow sample, mode) of every complete dive or climb."""
    mode = record.slow_column("vertical_mode")
    edges = np.flatnonzero(np.diff(mode)) + 1
    return [(a, b, mode[a]) for a, b in zip(edges[:-1], edges[1:])]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_closed_loop_flies_the_yoyo_envelope_at_commanded_pitch(flight, settings, drawn_plan, seed):
    plan = drawn_plan(seed, 3 * 3600.0)
    record = flight(plan, seed=seed)
    gains = settings.flight.gains
    t, z = record.slow_time, record.slow_column("z")
    assert np.all(np.isfinite(record.slow)) and np.all(np.isfinite(record.fast))
    assert plan.depth_min - 1.0 < z[t > SETTLE_S].min() and z.max() < plan.depth_max + 1.0

    descend, ascend = gains.descend_mode, gains.ascend_mode
    complete = [leg for leg in legs(record) if t[leg[0]] > SETTLE_S]
    assert len(complete) >= 8
    theta = np.degrees(record.slow_column("theta"))
    limit = math.degrees(gains.pitch_limit)
    for first, last, mode in complete:
        target = plan.depth_max if mode == descend else plan.depth_min
        extreme = z[first:last + 1].max() if mode == descend else z[first:last + 1].min()
        assert abs(extreme - target) < gains.flip_margin + 1.0, (t[first], mode)
        # the middle of a leg, where the depth loop asks for the full pitch
        middle = slice(first, last + 1)
        mid = (z[middle] > plan.depth_min + 10.0) & (z[middle] < plan.depth_max - 10.0)
        wanted = -limit if mode == descend else limit
        if mid.sum() > 50:
            assert np.percentile(np.abs(theta[middle][mid] - wanted), 90) < 3.0, (t[first], mode)
    assert {descend, ascend} == {leg[2] for leg in complete}


@pytest.mark.parametrize("seed", [1, 2])
def test_actuators_stay_within_their_limits_and_speed_and_heading_follow(flight, settings, drawn_plan, tethys,
                                                                         seed):
    plan = drawn_plan(seed, 3 * 3600.0)
    record = flight(plan, seed=seed)
    g, vc = settings.flight.gains, tethys.coefficients
    elevator, rudder = record.slow_column("elevator"), record.slow_column("rudder")
    assert np.abs(elevator).max() <= vc.elevator_limit + 1e-12
    assert np.abs(elevator).max() > 0.5 * vc.elevator_limit  # the flips do use the elevator
    assert np.abs(np.diff(elevator)).max() <= vc.elevator_rate * record.slow_step_s + g.elevator_quantum + 1e-12
    assert np.abs(rudder).max() <= vc.rudder_limit + 1e-12
    mass = record.slow_column("mass_position")
    assert vc.mass_position_min - 1e-12 <= mass.min() and mass.max() <= vc.mass_position_max + 1e-12

    t, u = record.slow_time, record.slow_column("u")
    heading = record.fast_column("heading")[::int(round(record.slow_step_s / record.fast_step_s))]
    for changes, values, check in ((plan.speed_change_s, plan.speed_values, "speed"),
                                   (plan.heading_change_s, plan.heading_values, "heading")):
        ends = np.append(changes[1:], plan.duration_s)
        for start, end, value in zip(changes, ends, values):
            steady = (t > start + 300.0) & (t < end)
            if steady.sum() < 100:
                continue
            if check == "speed":
                # u is integrated freely: pitch and fin drag make it a little slower than commanded
                assert abs(u[steady].mean() - value) < 0.1 * value, (start, value)
            else:
                error = np.angle(np.exp(1j * (heading[steady] - value)))
                assert np.degrees(np.abs(np.mean(error))) < 3.0, (start, math.degrees(value))


@pytest.mark.parametrize("offset_deg, backlash_deg, lag_s", [(1.3, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 0.35),
                                                            (-0.8, 1.0, 0.9)])
def test_online_actuator_chain_is_actual_elevator_of_the_logged_elevator(flight, settings, drawn_plan, offset_deg,
                                                                         backlash_deg, lag_s):
    """The loop applies lag → play → offset online; offline `actual_elevator` of the log gives the same."""
    every_step = dataclasses.replace(settings.flight, slow_rate_hz=1.0 / settings.flight.step_s)
    plan = drawn_plan(4, 1800.0)
    ext = ModelExtensions.from_units({"elevator_offset": offset_deg, "elevator_backlash": backlash_deg, "elevator_lag": lag_s})
    record = flight(plan, extensions=ext, flight_settings=every_step)
    logged, acting = record.slow_column("elevator"), record.slow_column("elevator_actual")
    offset, backlash, lag = ext.elevator_terms()
    expected = actual_elevator(logged, every_step.step_s, offset, backlash, lag)
    np.testing.assert_allclose(acting, expected, rtol=0, atol=1e-12)
    assert np.abs(acting - logged).max() > 1e-3  # the effect is there, and not in the log


@pytest.mark.parametrize("seed", [1, 2])
def test_elevator_offset_acts_but_is_not_logged(flight, settings, drawn_plan, seed):
    plan = drawn_plan(seed, 3600.0)
    record = flight(plan, extensions=ModelExtensions.from_units({"elevator_offset": -1.2}), seed=seed)
    difference = record.slow_column("elevator_actual") - record.slow_column("elevator")
    np.testing.assert_allclose(difference, math.radians(-1.2), atol=1e-12)


@pytest.mark.parametrize("seed, lag_s", [(1, 1.2), (2, 0.8), (3, 2.0)])
def test_elevator_lag_shows_as_the_cross_correlation_peak(flight, settings, drawn_plan, seed, lag_s):
    plan = drawn_plan(seed, 3600.0)
    record = flight(plan, extensions=ModelExtensions(elevator_lag=lag_s), seed=seed)
    logged = np.diff(record.slow_column("elevator"))
    acting = np.diff(record.slow_column("elevator_actual"))
    shifts = np.arange(0, 12)
    correlation = [np.dot(logged[:len(logged) - k], acting[k:]) for k in shifts]
    assert shifts[int(np.argmax(correlation))] * record.slow_step_s == pytest.approx(lag_s, abs=0.21)


def taken_up(signal: np.ndarray, width: float, direction: int) -> np.ndarray:
    """Samples after which ``signal`` has moved monotonically in ``direction`` by more than ``width``."""
    step = direction * np.diff(signal)
    mask = np.zeros(signal.shape, dtype=bool)
    travel = np.zeros(signal.shape)
    for i in range(1, signal.shape[0]):
        travel[i] = travel[i - 1] + step[i - 1] if step[i - 1] > 0 else 0.0
        mask[i] = travel[i] > width
    return mask


@pytest.mark.parametrize("seed", [1, 2])
def test_elevator_backlash_depends_on_the_direction_of_motion(flight, settings, drawn_plan, seed):
    width = 1.6
    every_step = dataclasses.replace(settings.flight, slow_rate_hz=1.0 / settings.flight.step_s)
    plan = drawn_plan(seed, 3600.0)
    record = flight(plan, extensions=ModelExtensions.from_units({"elevator_backlash": width}), seed=seed, flight_settings=every_step)
    logged = record.slow_column("elevator")
    difference = np.degrees(record.slow_column("elevator_actual") - logged)
    assert np.all(np.abs(difference) <= width / 2 + 1e-9)
    # once the servo has moved one way by more than the play, the blade trails it by half the play
    rising, falling = taken_up(logged, math.radians(width), 1), taken_up(logged, math.radians(width), -1)
    assert rising.sum() > 10 and falling.sum() > 10
    np.testing.assert_allclose(difference[rising], -width / 2, atol=1e-9)
    np.testing.assert_allclose(difference[falling], width / 2, atol=1e-9)


def late_mean(record: FlightRecord, name: str, after_s: float) -> float:
    return float(record.slow_column(name)[record.slow_time > after_s].mean())


@pytest.mark.parametrize("seed", [1, 2])
def test_cg_offset_is_trimmed_out_by_the_battery(flight, settings, drawn_plan, tethys, seed):
    plan = drawn_plan(seed, 3 * 3600.0)
    shift = 0.0015
    base = flight(plan, seed=seed)
    moved = flight(plan, extensions=ModelExtensions(cg_x_offset=shift), seed=seed)
    vc = tethys.coefficients
    expected = -shift * vc.mass / vc.movable_mass  # the battery moves aft to bring x_G back
    measured = late_mean(moved, "mass_position", 7200.0) - late_mean(base, "mass_position", 7200.0)
    assert measured == pytest.approx(expected, rel=0.1)


@pytest.mark.parametrize("seed", [1, 2])
def test_buoyancy_offset_makes_dives_and_climbs_asymmetric(flight, settings, drawn_plan, seed):
    plan = drawn_plan(seed, 3 * 3600.0)
    rates = {}
    for offset in (-0.3, 0.0, 0.3):
        record = flight(plan, extensions=ModelExtensions(buoyancy_offset=offset), seed=seed)
        depth_rate = np.gradient(record.slow_column("depth"), record.slow_step_s)
        mode = record.slow_column("vertical_mode")
        late = record.slow_time > SETTLE_S
        down = depth_rate[late & (mode == settings.flight.gains.descend_mode)].mean()
        up = -depth_rate[late & (mode == settings.flight.gains.ascend_mode)].mean()
        rates[offset] = down - up
    assert abs(rates[0.0]) < 0.01
    assert rates[0.3] < -0.03 and rates[-0.3] > 0.03  # light: slow dives, fast climbs


@pytest.mark.parametrize("seed", [1, 2])
def test_pitch_damping_scale_slows_the_pitch_rate_of_the_flips(flight, settings, drawn_plan, seed):
    plan = drawn_plan(seed, 3 * 3600.0)
    peak = {scale: np.percentile(np.abs(flight(plan, extensions=ModelExtensions(pitch_damping_scale=scale),
                                               seed=seed).slow_column("q")), 99) for scale in (0.5, 2.5)}
    assert peak[2.5] < 0.95 * peak[0.5]


@pytest.mark.parametrize("seed", [1, 2])
def test_lift_slope_scale_changes_the_elevator_the_controller_needs(flight, settings, drawn_plan, seed):
    plan = drawn_plan(seed, 3 * 3600.0)
    spread = {}
    for scale in (0.6, 1.0, 1.3):
        record = flight(plan, extensions=ModelExtensions(lift_slope_scale=scale), seed=seed)
        spread[scale] = np.std(record.slow_column("elevator")[record.slow_time > SETTLE_S])
    assert spread[0.6] > 1.08 * spread[1.0] and spread[1.0] > 1.02 * spread[1.3]


def test_same_seed_same_flight_other_seed_other_noise(flight, settings, drawn_plan):
    plan = drawn_plan(5, 1200.0)
    a, b, c = flight(plan, seed=9), flight(plan, seed=9), flight(plan, seed=10)
    np.testing.assert_array_equal(a.fast, b.fast)
    np.testing.assert_array_equal(a.slow, b.slow)
    assert not np.array_equal(a.fast_column("pitch"), c.fast_column("pitch"))


def test_a_flight_leaving_the_model_domain_is_an_error(flight, settings, drawn_plan):
    plan = drawn_plan(5, 1200.0)
    with pytest.raises(SimulationError, match="pitch passed the guard"):
        flight(plan, faults=(Fault("collision", 300.0, 330.0, 200.0),))


def test_flight_record_has_one_row_per_signal(flight, settings):
    plan = FlightPlan(60.0, 8.0, 40.0, np.array([0.0]), np.array([1.0]), np.array([0.0]), np.array([0.5]))
    record = flight(plan)
    assert record.slow.shape == (len(SLOW_COLUMNS), 60.0 / record.slow_step_s)
    assert record.fast.shape[1] == 60.0 / record.fast_step_s
    assert record.slow_column("depth")[0] == pytest.approx(8.0, abs=0.1)


@pytest.mark.parametrize("change", [{"step_s": 0.2}, {"slow_rate_hz": 3.0}, {"fast_rate_hz": 0.0}])
def test_flight_settings_are_validated(settings, change):
    with pytest.raises(SimulationError):
        dataclasses.replace(settings.flight, **change)


def test_a_commissioning_plan_flies_every_speed_level_for_an_equal_share(settings):
    """``speed_sweep``: each level of ``plan.speed_range`` once, for an equal share of the mission, in an order
    drawn; the heading and the envelope are drawn as for any mission."""
    low, high = settings.plan.speed_range
    levels = np.round(np.arange(low, high + 1e-9, settings.plan.speed_quantum), 12)
    orders = set()
    for seed in range(5):
        plan = draw_flight_plan(7200.0, settings.plan, np.random.default_rng(seed), speed_sweep=True)
        assert sorted(plan.speed_values.tolist()) == levels.tolist()
        assert np.allclose(np.diff(np.append(plan.speed_change_s, 7200.0)), 7200.0 / levels.size)
        orders.add(tuple(plan.speed_values.tolist()))
    assert len(orders) > 1


@pytest.mark.parametrize("seed", [4, 5, 6])
def test_a_buoyancy_sweep_flies_every_setting_and_leaves_the_rest_of_the_plan_as_drawn(settings, seed):
    """``buoyancy_sweep``: each setting of ``plan.buoyancy_sweep_cc`` once [m³ from neutral], for an equal share,
    in an order drawn after everything else: the speed, heading and envelope are those drawn without it."""
    plain = draw_flight_plan(7200.0, settings.plan, np.random.default_rng(seed))
    swept = draw_flight_plan(7200.0, settings.plan, np.random.default_rng(seed), buoyancy_sweep=True)
    for name in ("depth_min", "depth_max", "speed_change_s", "speed_values", "heading_change_s", "heading_values"):
        assert np.array_equal(getattr(plain, name), getattr(swept, name)), name
    assert plain.engine_at_neutral and not swept.engine_at_neutral
    assert np.allclose(sorted(swept.buoyancy_values), np.array(sorted(settings.plan.buoyancy_sweep_cc)) * 1e-6)
    shares = np.diff(np.append(swept.buoyancy_change_s, 7200.0))
    assert np.allclose(shares, 7200.0 / len(settings.plan.buoyancy_sweep_cc))


def test_the_first_plant_refuses_a_plan_that_moves_the_buoyancy_engine(flight, settings):
    plan = draw_flight_plan(600.0, settings.plan, np.random.default_rng(3), buoyancy_sweep=True)
    with pytest.raises(SimulationError, match="holds its buoyancy engine at neutral"):
        flight(plan)
