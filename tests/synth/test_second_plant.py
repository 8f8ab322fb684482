"""The second plant: physics invariants, hidden effects, disturbances, real files, and its independence.

``LRAUV_TEST_SEED`` changes every draw (plans, effect sizes, disturbances, noise), so no test is tuned to
one seed.
"""
from __future__ import annotations

import ast
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from pipeline.archive import build_tables, read_log
from pipeline.cli import main
from pipeline.errors import ConfigError, SimulationError
from pipeline.synth.faults import Fault
from pipeline.synth.settings import load_synth_settings
from pipeline.synth.flight import draw_flight_plan
from pipeline.synth.second_plant import (
    PlantCoefficients,
    center_of_gravity,
    draw_water_column,
    fin_forces,
    fly_second_plant,
    inertia_about_origin,
    lift_drag_force,
    load_plant_config,
    mass_matrix,
    plant_derivative,
    sea_water_density,
    still_water,
    vertical_water_velocity,
)
from pipeline.synth.second_plant_mission import synthesise_second_plant_mission
from pipeline.vehicle.extensions import ModelExtensions

SEED = int(os.environ.get("LRAUV_TEST_SEED", "20261213"))
PLANT = load_plant_config()
SETTINGS = load_synth_settings()
PLANT_MODULES = ("pipeline/synth/second_plant.py", "pipeline/synth/second_plant_mission.py")
ROOT = Path(__file__).resolve().parents[2]


def neutral_battery(pc: PlantCoefficients) -> float:
    """Battery position [m] that trims the pitch moment at θ = 0 in water of 1025-ish density: W x_G = B_e x_e."""
    density = sea_water_density(pc, pc.pycnocline_depth)
    x_g = density * pc.engine_neutral_volume * pc.engine_x / (pc.hull_mass + pc.battery_mass)
    slope = center_of_gravity(pc, 1.0, 0.0) - center_of_gravity(pc, 0.0, 0.0)
    return (x_g - center_of_gravity(pc, 0.0, 0.0)) / slope


def open_loop(pc: PlantCoefficients, x0: np.ndarray, *, elevator: float, propeller_rate: float, battery: float,
              duration_s: float, water=None, dt: float = 0.1, cg_x_offset: float = 0.0, buoyancy_offset: float = 0.0,
              pitch_damping_scale: float = 1.0, lift_slope_scale: float = 1.0,
              engine_volume: float | None = None) -> np.ndarray:
    """RK4 of `plant_derivative` with constant inputs (the engine at neutral unless ``engine_volume`` [m³] is
    given); the states at every step (n+1, 12)."""
    engine_volume = pc.engine_neutral_volume if engine_volume is None else engine_volume
    water = water if water is not None else still_water(PLANT.disturbances)
    x_g = center_of_gravity(pc, battery, cg_x_offset)
    inertia = inertia_about_origin(pc, battery)
    inverse = np.linalg.inv(mass_matrix(pc, x_g, inertia))
    n = int(round(duration_s / dt))
    out = np.empty((n + 1, 12))
    out[0] = x0
    k = [np.empty(12) for _ in range(4)]
    x = x0.copy()
    for i in range(n):
        t = i * dt
        for s, (c, base) in enumerate(((0.0, None), (0.5, 0), (0.5, 1), (1.0, 2))):
            stage = x if base is None else x + c * dt * k[base]
            plant_derivative(pc, water, stage, t + c * dt, elevator, 0.0, propeller_rate, engine_volume, x_g, inertia,
                             inverse,
                             buoyancy_offset, pitch_damping_scale, lift_slope_scale, 1.0, 0.0, k[s])
        x = x + dt / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        out[i + 1] = x
    return out


def cruise_state(pc: PlantCoefficients, speed: float = 1.0) -> np.ndarray:
    x0 = np.zeros(12)
    x0[0], x0[8] = speed, pc.pycnocline_depth
    return x0


def uniform_density(pc: PlantCoefficients) -> PlantCoefficients:
    """One density everywhere, the hull volume neutral in it to the last digit (the file's is to 1e-8 m3)."""
    mean = sea_water_density(pc, pc.pycnocline_depth)
    return pc._replace(density_top=mean, density_bottom=mean,
                       hull_volume=(pc.hull_mass + pc.battery_mass) / mean - pc.engine_neutral_volume)


def cruise_propeller_rate() -> float:
    return 1.0 / PLANT.coefficients.speed_per_prop_rate


# --- physics invariants ------------------------------------------------------------------------------------

def test_at_rest_with_neutral_trim_nothing_moves():
    pc = uniform_density(PLANT.coefficients)
    x0 = np.zeros(12)
    x0[8] = pc.pycnocline_depth
    run = open_loop(pc, x0, elevator=0.0, propeller_rate=0.0, battery=neutral_battery(pc), duration_s=600.0)
    assert np.max(np.abs(run[:, :6])) < 1e-9
    assert np.max(np.abs(run[:, 6:9] - x0[6:9])) < 1e-6
    assert np.max(np.abs(run[:, 9:])) < 1e-9


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_steady_elevator_gives_a_steady_pitch_of_the_right_sign(sign):
    rng = np.random.default_rng(SEED)
    elevator = sign * math.radians(rng.uniform(1.0, 4.0))
    pc = uniform_density(PLANT.coefficients)
    run = open_loop(pc, cruise_state(pc), elevator=elevator, propeller_rate=cruise_propeller_rate(),
                    battery=neutral_battery(pc), duration_s=600.0)
    pitch = np.degrees(run[-1200:, 10])
    assert np.ptp(pitch) < 0.05, "pitch still moving after 480 s"
    assert abs(np.degrees(run[-1, 4])) < 1e-3
    # positive elevator = nose-down moment: the vehicle settles nose down
    assert np.sign(pitch[-1]) == -sign and abs(pitch[-1]) > 1.0


def test_no_munk_moment_and_no_hull_lift():
    """Pure heave with forward speed, no rotation, fins off: no pitch moment and only Z_w|w| heave force."""
    pc = uniform_density(PLANT.coefficients)._replace(fin_area=0.0)
    battery = neutral_battery(pc)
    x_g, inertia = center_of_gravity(pc, battery, 0.0), inertia_about_origin(pc, battery)
    matrix = mass_matrix(pc, x_g, inertia)
    rng = np.random.default_rng(SEED)
    for u, w in zip(rng.uniform(0.5, 1.5, 5), rng.uniform(-0.3, 0.3, 5)):
        x = cruise_state(pc, u)
        x[2] = w
        out = np.empty(12)
        plant_derivative(pc, still_water(PLANT.disturbances), x, 0.0, 0.0, 0.0, 0.0, pc.engine_neutral_volume, x_g,
                         inertia, np.linalg.inv(matrix), 0.0, 1.0, 1.0, 1.0, 0.0, out)
        tau = matrix @ out[:6]
        assert abs(tau[4]) < 1e-9 * abs(pc.damping_z), f"pitch moment {tau[4]} N m at u {u}, w {w}"
        assert tau[2] == pytest.approx(pc.damping_z * w * abs(w), rel=1e-9, abs=1e-9)



def test_the_buoyancy_engine_lifts_at_its_own_x():
    """At rest and level, a volume ΔV beyond the engine's neutral one adds ρ g ΔV upward at x_e: heave force
    −ρ g ΔV and pitch moment ρ g ΔV x_e (an engine aft of the origin, x_e < 0, lifts the tail: nose down)."""
    pc = uniform_density(PLANT.coefficients)
    battery = neutral_battery(pc)
    x_g, inertia = center_of_gravity(pc, battery, 0.0), inertia_about_origin(pc, battery)
    matrix = mass_matrix(pc, x_g, inertia)
    density = sea_water_density(pc, pc.pycnocline_depth)
    extra = float(np.random.default_rng(SEED + 11).uniform(-2e-4, 2e-4))
    taus = []
    for volume in (pc.engine_neutral_volume, pc.engine_neutral_volume + extra):
        out = np.empty(12)
        plant_derivative(pc, still_water(PLANT.disturbances), cruise_state(pc, 0.0), 0.0, 0.0, 0.0, 0.0, volume, x_g,
                         inertia, np.linalg.inv(matrix), 0.0, 1.0, 1.0, 1.0, 0.0, out)
        taus.append(matrix @ out[:6])
    change = taus[1] - taus[0]
    assert change[2] == pytest.approx(-density * pc.g * extra, rel=1e-9)
    assert change[4] == pytest.approx(density * pc.g * extra * pc.engine_x, rel=1e-9)
    assert np.allclose(change[[0, 1, 3, 5]], 0.0, atol=1e-9)


def test_mass_matrix_is_symmetric_positive_definite_and_follows_the_battery():
    pc = PLANT.coefficients
    forward = mass_matrix(pc, center_of_gravity(pc, pc.battery_max, 0.0), inertia_about_origin(pc, pc.battery_max))
    aft = mass_matrix(pc, center_of_gravity(pc, pc.battery_min, 0.0), inertia_about_origin(pc, pc.battery_min))
    for matrix in (forward, aft):
        np.testing.assert_array_equal(matrix, matrix.T)
        assert np.all(np.linalg.eigvalsh(matrix) > 0)
    # moving the battery forward moves x_G forward (Z–M coupling −m x_G) and adds pitch inertia
    assert forward[2, 4] < aft[2, 4]
    assert forward[4, 4] > aft[4, 4]


def test_lift_drag_stall_law_and_elevator_sign():
    pc = PLANT.coefficients
    density = sea_water_density(pc, 0.0)
    small = 0.5 * pc.fin_stall_angle
    along, across = lift_drag_force(pc, 1.0, density, small, 1.0, 0.0, 0.0)
    assert across == pytest.approx(-0.5 * density * pc.fin_area * pc.fin_lift_slope * small, rel=1e-12)
    lifts = [-lift_drag_force(pc, 1.0, density, a, 1.0, 0.0, 0.0)[1] for a in np.linspace(0.0, 1.2, 25)]
    peak = int(np.argmax(lifts))
    assert np.linspace(0.0, 1.2, 25)[peak] == pytest.approx(pc.fin_stall_angle, abs=0.06)
    assert lifts[-1] < 0.5 * lifts[peak] and min(lifts) >= 0.0, "beyond stall the lift falls but keeps its sign"
    forces = fin_forces(pc, 1.0, density, math.radians(5.0), 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert forces[4] < 0.0, "positive elevator gives a nose-down moment"
    # the fin sees the pitch rate: a nose-up rotation moves the tail down, which the fins resist
    damped = fin_forces(pc, 1.0, density, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.1, 0.0, 1.0)
    assert damped[4] < 0.0


# --- hidden effects ----------------------------------------------------------------------------------------

def _plan(duration_s: float, seed: int):
    return draw_flight_plan(duration_s, SETTINGS.plan, np.random.default_rng(seed))


def test_elevator_lag_and_backlash_act_between_servo_and_fin():
    rng = np.random.default_rng(SEED)
    plan = _plan(1200.0, SEED)
    water = draw_water_column(PLANT.disturbances, rng)
    slow_step = 1.0 / SETTINGS.flight.slow_rate_hz
    samples = int(rng.integers(1, 4))
    lagged = fly_second_plant(PLANT, plan, water, ModelExtensions(elevator_lag=samples * slow_step),
                              SETTINGS.flight, SEED % 2**32)
    servo, fin = lagged.slow_column("elevator"), lagged.slow_column("elevator_actual")
    quantum = PLANT.coefficients.elevator_encoder_quantum
    assert np.max(np.abs(fin[samples:] - servo[:-samples])) <= 0.5 * quantum + 1e-12
    assert np.max(np.abs(fin - servo)) > 10 * quantum
    width = math.radians(rng.uniform(1.0, 3.0))
    played = fly_second_plant(PLANT, plan, water, ModelExtensions(elevator_backlash=width),
                              SETTINGS.flight, SEED % 2**32)
    gap = played.slow_column("elevator_actual") - played.slow_column("elevator")
    assert np.max(np.abs(gap)) <= 0.5 * width + quantum
    assert np.max(np.abs(gap)) > 0.4 * width


def test_elevator_offset_sets_the_fin_off_its_report_and_changes_the_trim_pitch():
    rng = np.random.default_rng(SEED + 1)
    offset = float(rng.uniform(1.0, 3.0) * rng.choice([-1.0, 1.0]))
    record = fly_second_plant(PLANT, _plan(600.0, SEED + 1), draw_water_column(PLANT.disturbances, rng),
                              ModelExtensions.from_units({"elevator_offset": offset}), SETTINGS.flight, SEED % 2**32)
    gap = np.degrees(record.slow_column("elevator_actual") - record.slow_column("elevator"))
    assert np.max(np.abs(gap - offset)) <= math.degrees(PLANT.coefficients.elevator_encoder_quantum)
    # the same reported elevator with the fin set off: a nose-down offset (positive) trims the pitch lower
    pc = uniform_density(PLANT.coefficients)
    reported = math.radians(rng.uniform(-2.0, 2.0))
    trims = [open_loop(pc, cruise_state(pc), elevator=reported + math.radians(extra),
                       propeller_rate=cruise_propeller_rate(), battery=neutral_battery(pc), duration_s=400.0)[-1, 10]
             for extra in (0.0, offset)]
    assert np.sign(trims[1] - trims[0]) == -np.sign(offset)
    assert abs(math.degrees(trims[1] - trims[0])) > 0.5 * abs(offset)


def test_physical_effects_act_in_the_plants_terms():
    pc = uniform_density(PLANT.coefficients)
    x0, battery, rate = cruise_state(pc), neutral_battery(pc), cruise_propeller_rate()
    rng = np.random.default_rng(SEED + 2)
    base = open_loop(pc, x0, elevator=0.0, propeller_rate=rate, battery=battery, duration_s=300.0)
    forward = open_loop(pc, x0, elevator=0.0, propeller_rate=rate, battery=battery, duration_s=300.0,
                        cg_x_offset=rng.uniform(0.001, 0.003))
    assert forward[-1, 10] < base[-1, 10] - math.radians(0.3), "a forward centre of gravity pitches nose down"
    light = open_loop(pc, x0, elevator=0.0, propeller_rate=rate, battery=battery, duration_s=300.0,
                      buoyancy_offset=rng.uniform(0.2, 0.5))
    assert light[-1, 8] < base[-1, 8] - 1.0, "a light vehicle rises"
    # lift slope and pitch damping scale the plant's own fin cla and M_q|q|
    scale = rng.uniform(0.5, 2.0)
    x = x0.copy()
    x_g, inertia = center_of_gravity(pc, battery, 0.0), inertia_about_origin(pc, battery)
    matrix = mass_matrix(pc, x_g, inertia)

    def pitch_moment(plant, state, elevator, damping, lift):
        out = np.empty(12)
        plant_derivative(plant, still_water(PLANT.disturbances), state, 0.0, elevator, 0.0, 0.0,
                         plant.engine_neutral_volume, x_g, inertia,
                         np.linalg.inv(matrix), 0.0, damping, lift, 1.0, 0.0, out)
        return (matrix @ out[:6])[4]

    elevator = math.radians(3.0)
    assert pitch_moment(pc, x, elevator, 1.0, scale) == pytest.approx(scale * pitch_moment(pc, x, elevator, 1.0, 1.0),
                                                                      rel=1e-9)
    spinning = np.zeros(12)
    spinning[4], spinning[8] = 0.1, pc.pycnocline_depth  # no forward speed: the fins see only −q x_fin
    finless = pc._replace(fin_area=0.0)
    assert pitch_moment(finless, spinning, 0.0, scale, 1.0) == pytest.approx(
        scale * pitch_moment(finless, spinning, 0.0, 1.0, 1.0), rel=1e-9)


def test_only_one_hidden_effect():
    with pytest.raises(SimulationError, match="one hidden effect"):
        fly_second_plant(PLANT, _plan(60.0, SEED), still_water(PLANT.disturbances),
                         ModelExtensions(elevator_offset=1.0, cg_x_offset=0.001), SETTINGS.flight, 1)


# --- disturbances ------------------------------------------------------------------------------------------

def test_water_column_profiles():
    pc = PLANT.coefficients
    depths = np.linspace(0.0, 200.0, 401)
    density = np.array([sea_water_density(pc, z) for z in depths])
    assert np.all(np.diff(density) >= 0) and density[0] >= pc.density_top and density[-1] <= pc.density_bottom
    assert density[-1] - density[0] > 0.9 * (pc.density_bottom - pc.density_top)
    water = draw_water_column(PLANT.disturbances, np.random.default_rng(SEED))
    times = np.arange(0.0, 7200.0, 5.0)
    mid = np.array([vertical_water_velocity(water, 0.5 * water.mode_depth, t) for t in times])
    assert 0.005 < np.std(mid) < 0.05, "internal waves of cm/s at mid-depth"
    assert vertical_water_velocity(water, 0.0, 123.0) == 0.0
    shallow = np.array([vertical_water_velocity(water, 2.0, t) for t in times])
    assert np.std(shallow) < 0.1 * np.std(mid)


@pytest.mark.parametrize("elevator_deg", [8.0, -5.0])
def test_a_uniform_current_leaves_the_motion_through_the_water_unchanged(elevator_deg):
    """Galilean invariance: in a current fixed in the Earth the hull moves through the water as in still water,
    only carried along. Open loop (the closed loop's quantised sensors would amplify round-off), started with
    the same velocity through the water: pitch and depth agree to round-off. With the added mass acting on the
    ground acceleration instead of the relative one they differed by 0.16-0.21 deg within two minutes."""
    pc = PLANT.coefficients
    rng = np.random.default_rng(SEED + 4)
    speed, direction = rng.uniform(*PLANT.disturbances.current_speed_range), rng.uniform(0.0, 2.0 * math.pi)
    current = still_water(PLANT.disturbances)._replace(current_north=speed * math.cos(direction),
                                                       current_east=speed * math.sin(direction))
    through_water = cruise_state(pc)
    carried = through_water.copy()
    carried[0] += current.current_north  # heading 0, level: body x is north, body y east
    carried[1] += current.current_east
    inputs = dict(elevator=math.radians(elevator_deg), propeller_rate=cruise_propeller_rate(),
                  battery=neutral_battery(pc), duration_s=120.0)
    still = open_loop(pc, through_water, **inputs)
    drifting = open_loop(pc, carried, water=current, **inputs)
    assert np.ptp(np.degrees(still[:, 10])) > 5.0  # the elevator pitches the hull: the test has motion to compare
    assert np.degrees(np.max(np.abs(drifting[:, 10] - still[:, 10]))) < 1e-6
    assert np.max(np.abs(drifting[:, 8] - still[:, 8])) < 1e-6


def test_current_drift_and_pitch_bias_are_in_the_flight():
    rng = np.random.default_rng(SEED + 3)
    plan = _plan(1800.0, SEED + 3)
    water = draw_water_column(PLANT.disturbances, rng)
    drifting = fly_second_plant(PLANT, plan, water, ModelExtensions(), SETTINGS.flight, SEED % 2**32)
    still = fly_second_plant(PLANT, plan, still_water(PLANT.disturbances), ModelExtensions(), SETTINGS.flight,
                             SEED % 2**32)
    duration = drifting.slow_time[-1]
    drift = np.array([(drifting.slow_column(c)[-1] - still.slow_column(c)[-1]) / duration for c in ("north", "east")])
    current = np.array([water.current_north, water.current_east])
    assert np.linalg.norm(drift - current) < 0.1 * np.linalg.norm(current) + 0.005
    every = int(round(drifting.slow_step_s / drifting.fast_step_s))
    measured = drifting.fast_column("pitch")[::every][: drifting.slow.shape[1]]
    bias = np.degrees(np.mean(measured - drifting.slow_column("theta")[: measured.shape[0]]))
    assert bias == pytest.approx(math.degrees(water.pitch_bias), abs=0.02)
    # the waves move the vehicle: same plan and noise, different depth history
    assert np.max(np.abs(drifting.slow_column("z") - still.slow_column("z"))) > 0.1


# --- the flight and its files ------------------------------------------------------------------------------

def test_flies_a_sensible_yoyo():
    rng = np.random.default_rng(SEED + 4)
    plan = _plan(7200.0, SEED + 4)
    record = fly_second_plant(PLANT, plan, draw_water_column(PLANT.disturbances, rng), ModelExtensions(),
                              SETTINGS.flight, SEED % 2**32)
    z, pitch, u = record.slow_column("z"), np.degrees(record.slow_column("theta")), record.slow_column("u")
    assert z.min() > plan.depth_min - 3.0 and z.min() < plan.depth_min + SETTINGS.flight.gains.flip_margin + 1.0
    assert z.max() < plan.depth_max + 3.0 and z.max() > plan.depth_max - SETTINGS.flight.gains.flip_margin - 1.0
    limit = math.degrees(SETTINGS.flight.gains.pitch_limit)
    assert 0.75 * limit < np.percentile(np.abs(pitch), 95) < 1.2 * limit
    assert np.sum(np.diff(record.slow_column("vertical_mode")) != 0) >= 6
    assert 0.4 < np.percentile(u, 5) and np.percentile(u, 95) < 1.8


def test_mission_files_are_read_by_the_ingestion(tmp_path):
    rng = np.random.default_rng(SEED + 5)
    name = ("elevator_offset", "cg_x_offset", "buoyancy_offset")[int(rng.integers(3))]
    value = {"elevator_offset": 1.5, "cg_x_offset": 0.002, "buoyancy_offset": 0.3}[name]
    mission = synthesise_second_plant_mission(tmp_path / "archive", duration_s=1800.0, seed=SEED, effect=(name, value))
    assert mission.log_path.suffix == ".nc4" and mission.log_path.parts[-6] == PLANT.vehicle
    truth = json.loads(mission.truth_path.read_text())
    assert truth["hidden_effects"][name] == value and truth["plant_file"] == str(PLANT.file)
    assert set(truth["disturbances"]) >= {"current_north_m_s", "pitch_bias_deg", "internal_wave_periods_s"}
    catalogue = (tmp_path / "archive" / "faults.csv").read_text().splitlines()
    assert catalogue == ["mission,start,end,kind,note"]
    tables = build_tables(read_log(mission.log_path))
    assert len(tables.state) == pytest.approx(1800.0 / 0.4, rel=0.01)
    valid = tables.state["valid"].to_numpy()
    assert valid.mean() > 0.9
    depth = tables.state["z"].to_numpy()[valid]
    assert depth.min() > 0.0 and depth.max() < 120.0
    assert np.percentile(np.abs(np.degrees(tables.state["theta"].to_numpy()[valid])), 95) > 10.0
    out = tmp_path / "tables"
    assert main(["ingest", str(mission.log_path), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.glob("*.parquet")) == [f"{mission.mission_id}.control.parquet",
                                                              f"{mission.mission_id}.state.parquet"]


def test_the_synth_command_flies_a_plant_mission(tmp_path):
    configs = ROOT / "configs"
    definition = tmp_path / "archive.yaml"
    definition.write_text(
        f"name: second\nseed: {SEED}\nsettings: {configs / 'synth.yaml'}\nmission_gap_s: 600.0\n"
        f"vehicles: {{tethys: {configs / 'vehicles' / 'tethys.yaml'}}}\n"
        "deployments:\n  - vehicle: tethys\n    start: 2021-08-11T00:00:00Z\n    missions:\n"
        f"      - {{duration_h: 0.25, plant: {PLANT.file}, hidden_effects: {{elevator_lag: 0.8}},\n"
        "          commissioning: [speed, buoyancy]}\n"
        "      - {duration_h: 0.25, commissioning: [speed]}\n")
    assert main(["synth", str(tmp_path / "archive"), "--definition", str(definition)]) == 0
    truths = sorted((tmp_path / "archive" / "truth").glob("*.json"))
    first, second = (json.loads(p.read_text()) for p in truths)
    assert first["plant"] == PLANT.name and first["hidden_effects"]["elevator_lag"] == 0.8
    assert "plant" not in second
    # the commissioning sweeps: every buoyancy setting on the plant, every speed level on both
    settings_cc = sorted(v for _, v in first["plan"]["buoyancy_commands_cc_from_neutral"])
    assert settings_cc == sorted(SETTINGS.plan.buoyancy_sweep_cc)
    low, high = SETTINGS.plan.speed_range
    levels = np.round(np.arange(low, high + 1e-9, SETTINGS.plan.speed_quantum), 12).tolist()
    for truth in (first, second):
        assert sorted(v for _, v in truth["plan"]["speed_commands"]) == levels
    for truth in (first, second):
        assert len(build_tables(read_log(tmp_path / "archive" / truth["log"])).state) > 2000



def test_a_buoyancy_sweep_is_flown_and_logged(tmp_path):
    """A commissioning buoyancy sweep: the engine pumps to each setting at the plant's rate, the log records it
    as the vehicle does (cc), and the ingestion reads it back as the control table's volume."""
    from pipeline.synth.second_plant_mission import synthesise_plant_mission

    mission = synthesise_plant_mission(PLANT, tmp_path, np.random.default_rng(SEED + 12), start_s=1.7e9,
                                       duration_s=3600.0, settings=SETTINGS, buoyancy_sweep=True)
    truth = json.loads(mission.truth_path.read_text())
    commands = np.array(truth["plan"]["buoyancy_commands_cc_from_neutral"])
    assert sorted(commands[:, 1].tolist()) == sorted(SETTINGS.plan.buoyancy_sweep_cc)
    control = build_tables(read_log(mission.log_path)).control
    time, volume = control["time"].to_numpy(), control["buoyancy_volume"].to_numpy()
    settle = 2e-6 * max(abs(v) for v in SETTINGS.plan.buoyancy_sweep_cc) / PLANT.coefficients.engine_rate
    for (start, setting), end in zip(commands, np.append(commands[1:, 0], truth["end_s"])):
        plateau = (time >= start + settle) & (time < end - 5.0) & np.isfinite(volume)  # the log is at 0.5 Hz
        assert plateau.sum() > 100
        assert np.allclose(volume[plateau], (truth["buoyancy_neutral_cc"] + setting) * 1e-6, atol=1e-7)


def test_the_flight_carries_the_engines_net_weight():
    """In still water, flown with the engine at its heaviest setting the vehicle holds its yo-yo at a larger
    mean heave velocity (a nose-up angle of attack, w > 0 down) than at its lightest: the hull's cross-flow
    drag and the fins carry the 2ρgΔV between them."""
    sweep = SETTINGS.plan.buoyancy_sweep_cc
    plan = draw_flight_plan(3600.0, SETTINGS.plan, np.random.default_rng(SEED + 13), buoyancy_sweep=True)
    record = fly_second_plant(PLANT, plan, still_water(PLANT.disturbances), ModelExtensions(), SETTINGS.flight,
                              (SEED + 13) % 2**32)
    time, w = record.slow_time, record.slow_column("w")
    settle = 2e-6 * max(abs(v) for v in sweep) / PLANT.coefficients.engine_rate
    mean_w = {}
    for start, end, setting in zip(plan.buoyancy_change_s, np.append(plan.buoyancy_change_s[1:], 3600.0),
                                   plan.buoyancy_values):
        mean_w[setting] = float(np.mean(w[(time >= start + settle) & (time < end)]))
    assert mean_w[min(mean_w)] > mean_w[max(mean_w)] + 0.005, mean_w


# --- faults, in the plant's own terms ------------------------------------------------------------------------

def test_faults_act_in_the_plant_and_are_marked_where_they_act():
    rng = np.random.default_rng(SEED + 7)
    plan = _plan(1200.0, SEED + 7)
    water = draw_water_column(PLANT.disturbances, rng)
    moment = float(rng.uniform(20.0, 30.0))
    faults = (Fault("collision", 200.0, 202.5, moment), Fault("elevator_stuck", 400.0, 600.0, math.radians(3.0)),
              Fault("battery_stuck", 700.0, 900.0), Fault("elevator_loss", 950.0, 1150.0, 0.15))
    normal = fly_second_plant(PLANT, plan, water, ModelExtensions(), SETTINGS.flight, SEED % 2**32)
    faulty = fly_second_plant(PLANT, plan, water, ModelExtensions(), SETTINGS.flight, SEED % 2**32, faults)
    t = faulty.slow_time
    before = t < 200.0
    assert np.array_equal(normal.slow_column("theta")[before], faulty.slow_column("theta")[before])
    hit = (t >= 200.0) & (t < 215.0)
    assert np.max(np.abs(faulty.slow_column("theta")[hit] - normal.slow_column("theta")[hit])) > math.radians(2.0)
    assert all(a is not None for a in faulty.acting_s)
    (c0, c1), (s0, s1), (b0, b1), (l0, l1) = faulty.acting_s
    assert c0 == pytest.approx(200.0) and c1 == pytest.approx(202.5)
    jammed = (t >= s0) & (t < s1)
    assert np.ptp(faulty.slow_column("elevator")[jammed]) <= PLANT.coefficients.elevator_encoder_quantum
    assert np.max(np.abs(faulty.slow_column("elevator")[jammed])) <= math.radians(3.0) + 1e-9
    stuck = (t >= b0) & (t < b1)
    assert np.ptp(faulty.slow_column("mass_position")[stuck]) == 0.0
    assert (l0, l1) == (pytest.approx(950.0), pytest.approx(1150.0))
    with pytest.raises(ConfigError, match="seafloor"):
        fly_second_plant(PLANT, plan, water, ModelExtensions(), SETTINGS.flight, 1, (Fault("bottoming", 10.0, 20.0, 50.0),))


# --- independence from the fitted model --------------------------------------------------------------------

FORBIDDEN_MODULES = ("pipeline.vehicle.model", "pipeline.calibrate", "pipeline.diagnose", "pipeline.simulate",
                     "pipeline.vehicle.config", "pipeline.vehicle.coefficients", "pipeline.vehicle.actuators",
                     "pipeline.mission_data", "pipeline.classify")
FORBIDDEN_NAMES = {
    "pipeline.vehicle.extensions": {"actual_elevator", "delayed_sample", "play_step"},
    "pipeline.synth.flight": {"fly", "_fly_kernel", "_closed_loop_derivative", "_contact_forces"},
}


@pytest.mark.parametrize("module", PLANT_MODULES)
def test_the_plant_imports_nothing_of_the_fitted_model(module):
    tree = ast.parse((ROOT / module).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [(alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [(node.module or "", alias.name) for alias in node.names]
        else:
            continue
        for source, name in names:
            assert not any(source == f or source.startswith(f + ".") for f in FORBIDDEN_MODULES), (module, source)
            assert name not in FORBIDDEN_NAMES.get(source, set()), (module, source, name)
            if source == "pipeline.synth.mission":
                assert name not in {"synthesise_mission", "replay_flight"}, (module, name)


def test_calibration_never_reads_the_plant_files():
    assert PLANT.file.parent.name == "plants" and "vehicles" not in PLANT.file.parts
    for folder in ("pipeline/calibrate.py", "pipeline/diagnose", "pipeline/vehicle", "pipeline/classify"):
        paths = [ROOT / folder] if folder.endswith(".py") else sorted((ROOT / folder).glob("*.py"))
        for path in paths:
            text = path.read_text()
            assert "configs/plants" not in text and "second_plant" not in text, path


def test_a_plant_file_with_a_wrong_unit_is_one_line_naming_the_entry(tmp_path):
    text = PLANT.file.read_text().replace("unit: kg*m2, source: \"model.sdf mQQ", "unit: kg*m, source: \"model.sdf mQQ")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=r"coefficients\.damping_pitch: unit 'kg\*m', expected 'kg\*m2'"):
        load_plant_config(bad)
