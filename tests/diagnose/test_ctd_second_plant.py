"""The density the vehicle's CTD logs, on the second plant (`pipeline.synth.second_plant`, which calibration never
reads): a mission through a pycnocline drawn at random, the plant's other disturbances off, diagnosed from the
default tethys.yaml with the CTD's density in the buoyancy and without it (the same log, its CTD columns
emptied). The pycnocline is the truth; the diagnosis sees only the log."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.archive import MissionTables, build_tables, read_log
from pipeline.calibration_settings import load_calibration_settings
from pipeline.diagnose import diagnose_missions
from pipeline.synth.second_plant import write_plant_with
from pipeline.synth.second_plant_mission import synthesise_second_plant_mission
from pipeline.vehicle.config import default_vehicle_path, load_vehicle_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hidden import BASE_SEED  # noqa: E402


def stratified_plant(folder: Path, rng: np.random.Generator) -> tuple[Path, str]:
    """The shipped plant in still water (no current, internal waves or pitch bias) with a pycnocline drawn."""
    step, depth, thickness = rng.uniform(0.8, 2.0), rng.uniform(30.0, 50.0), rng.uniform(5.0, 15.0)
    path = write_plant_with({"pycnocline"}, folder / "stratified.yaml", density_top=1025.0 - 0.5 * step,
                            density_bottom=1025.0 + 0.5 * step, pycnocline_depth=depth, pycnocline_thickness=thickness)
    return path, f"pycnocline {step:.2f} kg/m3 at {depth:.0f} m, half-width {thickness:.0f} m"


@pytest.fixture(scope="module")
def with_and_without_ctd(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stratified")
    seed = BASE_SEED + 700
    plant, drawn = stratified_plant(folder, np.random.default_rng(seed))
    mission = synthesise_second_plant_mission(folder / "archive", duration_s=7200.0, seed=seed, plant_file=plant)
    tables = build_tables(read_log(mission.log_path))
    without = MissionTables(tables.state.assign(temperature=math.nan, salinity=math.nan), tables.control,
                            tables.metadata)
    vehicle, settings = load_vehicle_config(default_vehicle_path()), load_calibration_settings()
    (ctd,) = diagnose_missions([tables], vehicle, settings)
    (blind,) = diagnose_missions([without], vehicle, settings)
    return ctd.as_json(), blind.as_json(), f"seed {seed}, {drawn}"


def test_with_the_ctds_density_the_held_out_pitch_is_near_its_floor(with_and_without_ctd):
    ctd, blind, context = with_and_without_ctd
    evidence, other = ctd["adequacy"]["evidence"], blind["adequacy"]["evidence"]
    context += f"; with the CTD {evidence['heldout_pitch_rmse_deg']:.3f} deg ({evidence['rmse_to_floor_with_speed']:.2f}x" \
               f" the floor), without {other['heldout_pitch_rmse_deg']:.3f} deg ({other['rmse_to_floor_with_speed']:.2f}x)"
    assert evidence["rmse_to_floor_with_speed"] <= 1.5, context
    assert evidence["heldout_pitch_rmse_deg"] < 0.8 * other["heldout_pitch_rmse_deg"], context


def test_with_the_ctds_density_the_rigid_hull_gets_no_depth_term(with_and_without_ctd):
    ctd, blind, context = with_and_without_ctd
    term = {e["name"]: e for e in ctd["structure"]}["volume_per_depth"]
    blind_term = {e["name"]: e for e in blind["structure"]}["volume_per_depth"]
    context += f"; volume_per_depth {term['estimate']:.3g} {term['ci95']}, without the CTD {blind_term['estimate']:.3g}"
    # the plant's hull is rigid: the depth term left is what the pycnocline lent it without the CTD
    assert abs(term["estimate"]) < 1e-6 and abs(term["estimate"]) < 0.5 * abs(blind_term["estimate"]), context
