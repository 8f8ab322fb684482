import math

import numpy as np
import pytest

from pipeline.vehicle.extensions import actual_elevator
from pipeline.vehicle.model import (
    center_of_gravity_x,
    fin_forces,
    generalized_forces,
    hydrostatic_forces,
    mass_matrix,
    weight_and_buoyancy,
)


@pytest.mark.parametrize("x_g", [-0.004, -0.0009, 0.0, 0.003])
def test_mass_matrix_is_symmetric_positive_definite(tethys, x_g):
    m = mass_matrix(tethys.coefficients, x_g)
    np.testing.assert_allclose(m, m.T, atol=0)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    assert m[4, 4] == pytest.approx(41.980233 + 33.463086)


def test_center_of_gravity_from_battery_as_the_reference(tethys):
    vc = tethys.coefficients
    assert center_of_gravity_x(vc, 0.0, 0.0) == pytest.approx(1.0 * -0.133 / 147.8671)
    assert center_of_gravity_x(vc, 0.01, 0.0) - center_of_gravity_x(vc, 0.0, 0.0) == pytest.approx(26 * 0.01 / 147.8671)
    assert center_of_gravity_x(vc, 0.0, 0.002) - center_of_gravity_x(vc, 0.0, 0.0) == pytest.approx(0.002)


def test_weight_and_buoyancy_are_separate(tethys):
    vc = tethys.coefficients
    w, b = weight_and_buoyancy(vc, 0.0, 0.0, 50.0)
    assert b == pytest.approx(w)  # App. A's rigid hull: no depth term
    w2, b2 = weight_and_buoyancy(vc, -0.5, 0.0, 50.0)
    assert w2 == w and b2 - w == pytest.approx(-0.5 * vc.g)
    _, b3 = weight_and_buoyancy(vc, 0.0, 1e-4, 50.0)
    assert b3 - b == pytest.approx(vc.rho * vc.g * 1e-4)


def test_buoyancy_grows_with_depth_by_the_volume_per_depth(tethys):
    vc = tethys.coefficients._replace(volume_per_depth=-2e-6)  # a hull that shrinks 2 cc per metre
    _, surface = weight_and_buoyancy(vc, 0.0, 0.0, 0.0)
    _, deep = weight_and_buoyancy(vc, 0.0, 0.0, 100.0)
    assert deep - surface == pytest.approx(vc.rho * vc.g * -2e-4)


def test_hydrostatics_heavy_vehicle_pushes_down_and_roll_uses_phi():
    # heavy by 10 N, rolled 30 deg, pitched 0: the net weight splits into +Y and +Z body forces
    x, y, z, k, m, n = hydrostatic_forces(1010.0, 1000.0, 0.0, 0, 0, 0.01, 0, 0, 0, 0.0, math.sin(math.radians(30)),
                                          math.cos(math.radians(30)), 0.0, 1.0)
    assert x == pytest.approx(0) and y == pytest.approx(5.0) and z == pytest.approx(10 * math.cos(math.radians(30)))
    # z_G below the centre of buoyancy rights the vehicle: roll moment opposes positive roll
    assert k < 0


@pytest.mark.parametrize("x_engine", [-0.4, -0.137, 0.3])
def test_the_buoyancy_engines_share_of_the_buoyancy_acts_at_the_engine(x_engine):
    # level, W = B, 2 N of it from the engine: the same forces as with all of it at x_b, and a pitch moment
    # of the engine's lift about x_b, ρgΔV (x_engine − x_b) nose up for an engine forward of x_b
    level = (0.0, 1.0, 0.0, 1.0)
    at_b = hydrostatic_forces(1450.0, 1450.0, 0.0, 0.0, 0.0, 0.007, 0.05, 0.0, 0.0, x_engine, *level)
    engine = hydrostatic_forces(1450.0, 1450.0, 2.0, 0.0, 0.0, 0.007, 0.05, 0.0, 0.0, x_engine, *level)
    assert engine[:4] == pytest.approx(at_b[:4]) and engine[5] == pytest.approx(at_b[5])
    assert engine[4] - at_b[4] == pytest.approx(2.0 * (x_engine - 0.05))
    # at x_b the engine is one more share of the buoyancy
    assert hydrostatic_forces(1450.0, 1450.0, 2.0, 0.0, 0.0, 0.007, 0.05, 0.0, 0.0, 0.05, *level) == pytest.approx(at_b)


def test_positive_elevator_pushes_tail_up_and_nose_down(tethys):
    vc = tethys.coefficients
    x, y, z, k, m, n = fin_forces(vc, math.radians(5), 0.0, 1.0, 1.0, 0, 0, 0, 0, 0)
    assert z < 0 and m < 0 and x < 0  # lift up at the tail, nose-down moment, drag aft
    assert y == pytest.approx(0, abs=1e-12) and k == pytest.approx(0, abs=1e-12)
    # lift slope at small angle: two fins, 0.5 rho S u^2 dCL alpha
    small = math.radians(0.1)
    z_small = fin_forces(vc, small, 0.0, 1.0, 1.0, 0, 0, 0, 0, 0)[2]
    assert -z_small == pytest.approx(2 * 0.5 * vc.rho * vc.fin_area * vc.fin_lift_slope * small, rel=2e-3)


def test_no_fin_lift_beyond_stall(tethys):
    vc = tethys.coefficients
    beyond = fin_forces(vc, math.radians(31), 0.0, 1.0, 1.0, 0, 0, 0, 0, 0)
    drag_only = 4 * 0.5 * vc.rho * vc.fin_area * vc.fin_min_drag
    assert beyond[2] == pytest.approx(0.0, abs=1e-9)  # no lift; drag acts along the flow, here along x
    assert beyond[0] == pytest.approx(-drag_only)


@pytest.mark.parametrize("kept, slope", [(1.0, 0.0), (0.6, -1.1), (0.3, -4.0)])
def test_fin_lift_past_stall_keeps_a_fraction_of_the_stall_lift_and_follows_its_own_slope(tethys, kept, slope):
    vc = tethys.replace(fin_lift_kept_past_stall=kept, fin_lift_slope_past_stall=slope).coefficients
    stall = vc.fin_stall_angle
    just_below = -fin_forces(vc, stall - 1e-7, 0.0, 1.0, 1.0, 0, 0, 0, 0, 0)[2]
    for beyond in (stall + 1e-7, stall + 0.1):
        lift = -fin_forces(vc, beyond, 0.0, 1.0, 1.0, 0, 0, 0, 0, 0)[2]
        mirrored = fin_forces(vc, -beyond, 0.0, 1.0, 1.0, 0, 0, 0, 0, 0)[2]
        # z of a deflected fin in still water is -L cos 0 - D sin 0 = -L: a lift coefficient straight from z
        expected = kept * just_below + 2 * 0.5 * vc.rho * vc.fin_area * slope * (beyond - stall)
        assert lift == pytest.approx(expected, rel=1e-5)
        assert mirrored == pytest.approx(lift, rel=1e-12)


def test_fin_lift_past_stall_never_changes_sign(tethys):
    vc = tethys.replace(fin_lift_kept_past_stall=0.3, fin_lift_slope_past_stall=-4.0).coefficients
    far = vc.fin_stall_angle + 0.5  # where 0.3 of the stall's lift, falling at 4 /rad, would have crossed zero
    drag_only = 4 * 0.5 * vc.rho * vc.fin_area * vc.fin_min_drag
    for delta in (far, -far):
        force = fin_forces(vc, delta, 0.0, 1.0, 1.0, 0, 0, 0, 0, 0)
        assert force[2] == pytest.approx(0.0, abs=1e-9) and force[0] == pytest.approx(-drag_only)


def test_fin_forces_damp_pitch_rate(tethys):
    vc = tethys.coefficients
    # pitching nose up (q > 0) moves the tail down: the fins push it back up, a nose-down moment
    assert fin_forces(vc, 0.0, 0.0, 1.0, 1.0, 0, 0, 0, 0.1, 0)[4] < 0


def test_lift_slope_scale_scales_lift(tethys):
    vc = tethys.coefficients
    base = fin_forces(vc, math.radians(0.5), 0.0, 1.0, 1.0, 0, 0, 0, 0, 0)[2]
    doubled = fin_forces(vc, math.radians(0.5), 0.0, 2.0, 1.0, 0, 0, 0, 0, 0)[2]
    assert doubled / base == pytest.approx(2.0, rel=0.01)


def test_forces_vanish_at_rest(tethys):
    vc = tethys.coefficients
    w, b = weight_and_buoyancy(vc, 0.0, 0.0, 0.0)
    tau = generalized_forces(vc, np.zeros(12), 0.0, 0.0, 0.0, 0.0, 0.0, w, b, 0.0, 1.0, 1.0)
    assert np.allclose(tau, 0.0, atol=1e-9)  # W - B is zero to round-off only


def test_actual_elevator_offset_lag_and_backlash():
    dt = 0.1
    t = np.arange(0, 40, dt)
    logged = np.radians(5) * np.sin(2 * np.pi * t / 10)
    offset = actual_elevator(logged, dt, 0.02, 0.0, 0.0)
    np.testing.assert_allclose(offset - logged, 0.02)
    lagged = actual_elevator(logged, dt, 0.0, 0.0, 0.75)
    np.testing.assert_allclose(lagged[20:], np.interp(t[20:] - 0.75, t, logged), atol=1e-12)
    width = np.radians(2)
    played = actual_elevator(logged, dt, 0.0, width, 0.0)
    assert np.all(np.abs(played - logged) <= width / 2 + 1e-12)
    # once the play is taken up the output trails the input by half the width in the direction of
    # motion: check where the input crosses zero, long after each reversal
    slope = np.gradient(logged)
    crossings = np.flatnonzero(np.diff(np.sign(logged)) != 0)[1:]
    for i in crossings:
        assert (logged - played)[i] == pytest.approx(np.sign(slope[i]) * width / 2, abs=1e-9)
    assert len(crossings) >= 6
