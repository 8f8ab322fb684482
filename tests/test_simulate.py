import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize

from pipeline.errors import SimulationError
from pipeline.manoeuvres import constant_manoeuvre, yoyo_manoeuvre
from pipeline.simulate import (
    DEFAULT_FORCED_STATES,
    ControlSeries,
    simulate,
    simulate_windows,
)
from pipeline.vehicle.extensions import ModelExtensions
from pipeline.vehicle.model import (
    STATE_INDEX,
    center_of_gravity_x,
    generalized_forces,
    mass_matrix,
    weight_and_buoyancy,
)

U, W, Q, Z, THETA = (STATE_INDEX[k] for k in ("u", "w", "q", "z", "theta"))
FORCED = DEFAULT_FORCED_STATES


def settle(vehicle, *, elevator_deg=0.0, mass_position=0.0, speed=1.0, extensions=None, duration=900.0):
    m = constant_manoeuvre(vehicle.coefficients, duration, 0.4, elevator_deg=elevator_deg, speed=speed,
                           mass_position=mass_position)
    m.controls.torque[:] = 0.0
    return simulate(vehicle, m.controls, m.measured[0], measured=m.measured, forced_states=FORCED,
                    extensions=extensions)


def neutral_battery_position(vehicle):
    """Battery position that puts x_G over x_B (the drop weight sits aft)."""
    vc = vehicle.coefficients
    return -(vc.drop_weight_mass * vc.drop_weight_x) / vc.movable_mass


def test_at_rest_neutral_with_zero_inputs_stays_put(tethys):
    controls = ControlSeries.constant(2501, 0.4, mass_position=neutral_battery_position(tethys))
    states = simulate(tethys, controls, np.zeros(12))
    assert np.max(np.abs(states)) < 1e-6
    # the same vehicle with the battery at 0 is tail-heavy and pitches up: the test can fail
    tail_heavy = simulate(tethys, ControlSeries.constant(2501, 0.4), np.zeros(12))
    assert tail_heavy[-1, THETA] > math.radians(5)


def trim_root(vehicle, elevator, mass_position, speed):
    """Steady pitch-plane flight solved directly: w and theta where w-dot = q-dot = 0 with u forced."""
    vc = vehicle.coefficients
    x_g = center_of_gravity_x(vc, mass_position, 0.0)
    weight, buoyancy = weight_and_buoyancy(vc, 0.0, 0.0, 0.0)
    minv = np.linalg.inv(mass_matrix(vc, x_g))
    thrust = -vc.Xuu * speed * abs(speed)

    def residual(unknowns):
        x = np.zeros(12)
        x[U], x[W], x[THETA] = speed, unknowns[0], unknowns[1]
        acc = minv @ np.array(generalized_forces(vc, x, elevator, 0.0, thrust, 0.0, x_g, weight, buoyancy, 0.0, 1.0,
                                                      1.0))
        return [acc[W], acc[Q]]

    solution = optimize.root(residual, [0.0, 0.0], tol=1e-12)
    assert solution.success
    return solution.x[1]


@pytest.mark.parametrize("elevator_deg, mass_position, speed", [
    (-1.0, 0.0, 1.0), (2.0, 0.008, 1.3), (0.5, -0.012, 0.7), (-3.0, 0.004, 1.5),
])
def test_static_trim_matches_force_and_moment_balance(tethys, elevator_deg, mass_position, speed):
    states = settle(tethys, elevator_deg=elevator_deg, mass_position=mass_position, speed=speed)
    expected = trim_root(tethys, math.radians(elevator_deg), mass_position, speed)
    assert abs(math.degrees(states[-1, THETA] - expected)) < 0.05
    assert np.ptp(states[-100:, THETA]) < 1e-6  # settled


def test_trim_against_the_reference_simulator(tethys):
    """The reference's MATLAB (braanan/lrauv.sim at 482550e), run in GNU Octave 7.3: elevator -1 deg, u = 1 m/s,
    battery 0, thrust = drag: 16.31 deg at 600 s; with x_G = 0: 8.85 deg. Ours differs by 0.05 deg, the
    size of its unforced-surge transient inside each RK4 step (it resets u only between steps)."""
    states = settle(tethys, elevator_deg=-1.0, duration=600.0)
    assert math.degrees(states[-1, THETA]) == pytest.approx(16.31, abs=0.1)
    no_drop_weight = settle(tethys.replace(drop_weight_mass=0.0), elevator_deg=-1.0, duration=600.0)
    assert math.degrees(no_drop_weight[-1, THETA]) == pytest.approx(8.85, abs=0.1)


def test_signs_elevator_battery_buoyancy(tethys):
    level = settle(tethys)[-1, THETA]
    assert settle(tethys, elevator_deg=2.0)[-1, THETA] < level - math.radians(1)  # + elevator: nose down
    assert settle(tethys, mass_position=0.01)[-1, THETA] < level - math.radians(1)  # battery forward: nose down
    neutral = neutral_battery_position(tethys)
    heavy = settle(tethys, speed=0.0, mass_position=neutral, extensions=ModelExtensions(buoyancy_offset=-0.5),
                   duration=300)
    light = settle(tethys, speed=0.0, mass_position=neutral, extensions=ModelExtensions(buoyancy_offset=0.5),
                   duration=300)
    assert heavy[-1, Z] > 1.0 and heavy[-1, W] > 0  # sinks (z down)
    assert light[-1, Z] < -1.0
    assert np.max(np.abs(settle(tethys, speed=0.0, mass_position=neutral, duration=300)[:, Z])) < 1e-6



@pytest.mark.parametrize("engine_x", [-0.4, 0.3])
def test_the_buoyancy_engine_pitches_the_vehicle_from_where_it_sits(tethys, engine_x):
    """At cruise, 100 cc pumped out of an engine at x_engine: the same pitch as that volume of denser water (at
    the centre of buoyancy) where x_engine = x_b, and a steady pitch moved by about ρgΔV (x_engine − x_b)
    over the hydrostatic stiffness W z_G (nose up for an engine forward of x_b) where it is not."""
    vehicle = tethys.replace(buoyancy_engine_x=engine_x)
    vc = vehicle.coefficients
    m = constant_manoeuvre(vc, 900.0, 0.4, speed=1.0)
    m.controls.torque[:] = 0.0
    volume = np.full(m.controls.n, 1e-4)
    pitches = []
    for share in (np.zeros_like(volume), volume):
        controls = dataclasses.replace(m.controls, buoyancy_volume=volume, engine_volume=share)
        pitches.append(simulate(vehicle, controls, m.measured[0], measured=m.measured, forced_states=FORCED)[-1, THETA])
    expected = vc.rho * vc.g * 1e-4 * (engine_x - vc.x_b) / (vc.mass * vc.g * vc.z_g)
    assert np.sign(pitches[1] - pitches[0]) == np.sign(engine_x - vc.x_b)
    assert abs(pitches[1] - pitches[0]) == pytest.approx(abs(expected), rel=0.5)
    at_b = tethys.replace(buoyancy_engine_x=tethys.coefficients.x_b)
    same = [simulate(at_b, dataclasses.replace(m.controls, buoyancy_volume=volume, engine_volume=share), m.measured[0],
                     measured=m.measured, forced_states=FORCED)[-1, THETA] for share in (np.zeros_like(volume), volume)]
    assert same[0] == same[1]


def end_state(vehicle, dt, duration=60.0):
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    vc = vehicle.coefficients
    controls = ControlSeries(dt, np.radians(-2.0 + 0.05 * t), np.full(n, math.radians(1.0)),
                             np.full(n, -vc.Xuu * 1.0), np.zeros(n), np.full(n, 0.005), np.zeros(n))
    x0 = np.zeros(12)
    x0[U], x0[W], x0[Q], x0[THETA] = 1.0, 0.05, 0.02, math.radians(15)
    return simulate(vehicle, controls, x0)[-1]


def test_rk4_is_fourth_order(tethys):
    fine = end_state(tethys, 0.4 / 32)
    errors = [np.max(np.abs(end_state(tethys, dt) - fine)[[U, W, Q, THETA]]) for dt in (0.4, 0.2, 0.1)]
    assert 12 < errors[1] / errors[2] < 20
    assert 10 < errors[0] / errors[1] < 22


def test_batch_equals_one_at_a_time(tethys):
    m = yoyo_manoeuvre(tethys.coefficients, 1200.0, 0.4)
    rng = np.random.default_rng(11)
    sets = [ModelExtensions.from_units({
                "elevator_offset": rng.uniform(-3, 3), "elevator_backlash": rng.uniform(0, 2),
                "elevator_lag": rng.uniform(0, 1.5), "buoyancy_offset": rng.uniform(-1, 1),
                "cg_x_offset": rng.uniform(-0.004, 0.004), "pitch_damping_scale": rng.uniform(0.5, 2.5),
                "lift_slope_scale": rng.uniform(0.5, 2.5)}) for _ in range(5)]
    batch = simulate(tethys, m.controls, m.measured[0], extensions=sets, measured=m.measured, forced_states=FORCED)
    assert batch.shape == (5, m.controls.n, 12)
    for k, ext in enumerate(sets):
        single = simulate(tethys, m.controls, m.measured[0], extensions=ext, measured=m.measured, forced_states=FORCED)
        np.testing.assert_array_equal(batch[k], single)
    windows = simulate_windows(tethys, m.controls, m.measured, extensions=sets)
    for k, ext in enumerate(sets):
        np.testing.assert_array_equal(windows.states[k],
                                      simulate_windows(tethys, m.controls, m.measured, extensions=ext).states)
    assert not np.allclose(batch[0, :, THETA], batch[1, :, THETA])


def test_compiled_and_plain_python_agree(tmp_path):
    sys.path.insert(0, str(Path(__file__).parent))
    from plain_python_run import run

    compiled = run(3)
    out = tmp_path / "plain.npy"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    subprocess.run([sys.executable, str(Path(__file__).parent / "plain_python_run.py"), "3", str(out)],
                   env=env, check=True, timeout=300)
    plain = np.load(out)
    assert np.all(np.isfinite(compiled)) and np.ptp(compiled[:, THETA]) > 0.05
    np.testing.assert_allclose(compiled, plain, rtol=0, atol=1e-9)


def test_partial_simulation_forces_chosen_states(tethys):
    m = yoyo_manoeuvre(tethys.coefficients, 600.0, 0.4)
    states = simulate(tethys, m.controls, m.measured[0], measured=m.measured, forced_states=FORCED)
    np.testing.assert_array_equal(states[:, U], m.speed)
    free = simulate(tethys, m.controls, m.measured[0])
    assert np.max(np.abs(free[:, U] - m.speed)) > 0.01


def test_windows_restart_from_measured_state(tethys):
    m = yoyo_manoeuvre(tethys.coefficients, 1000.0, 0.4)
    truth = simulate(tethys, m.controls, m.measured[0], measured=m.measured, forced_states=FORCED)
    measured = truth.copy()
    measured[:, THETA] += math.radians(3.0)  # a biased "measurement" shows where the restarts happen
    result = simulate_windows(tethys, m.controls, measured, window_s=240.0)
    assert list(result.window_start) == [0, 600, 1200, 1800, 2400]
    assert list(np.bincount(result.window_index)) == [600, 600, 600, 600, 101]
    for start, end in zip(result.window_start, [600, 1200, 1800, 2400, 2501]):
        np.testing.assert_array_equal(result.states[start], measured[start])
        # each window is the simulation started from the measured state at its first sample
        from_start = simulate(tethys, ControlSeries(0.4, *(getattr(m.controls, k)[start:end] for k in (
            "elevator", "rudder", "thrust", "torque", "mass_position", "buoyancy_volume"))),
            measured[start], measured=measured[start:end], forced_states=FORCED)
        np.testing.assert_allclose(result.states[start:end], from_start, atol=1e-12)
    # the biased start decays: it is not the measured series, and not the unbiased truth either
    assert not np.allclose(result.states[:, THETA], measured[:, THETA], atol=math.radians(0.5))
    given = simulate_windows(tethys, m.controls, measured, initial_states=truth[result.window_start])
    np.testing.assert_allclose(given.states, truth, atol=1e-9)


def test_bad_inputs_are_reported(tethys):
    with pytest.raises(SimulationError, match="rudder has 3 samples, elevator 4"):
        ControlSeries(0.4, np.zeros(4), np.zeros(3), np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4))
    with pytest.raises(SimulationError, match="thrust has non-finite values"):
        ControlSeries(0.4, np.zeros(4), np.zeros(4), np.array([0, np.nan, 0, 0]), np.zeros(4), np.zeros(4), np.zeros(4))
    with pytest.raises(SimulationError, match="forced states need a measured state series"):
        simulate(tethys, ControlSeries.constant(5, 0.4), np.zeros(12), forced_states=FORCED)
    with pytest.raises(SimulationError, match="unknown state 'speed'"):
        simulate(tethys, ControlSeries.constant(5, 0.4), np.zeros(12), measured=np.zeros((5, 12)),
                 forced_states=("speed",))
