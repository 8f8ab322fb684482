"""A vehicle file identified from other logs states how well it knows its coefficients (``covariance:``); a later
log's departure from it must exceed that before it is named. Sizes are drawn; the selection sees the log only."""
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeline.calibration_settings import load_calibration_settings
from pipeline.errors import ConfigError
from pipeline.vehicle.config import CoefficientUncertainty, load_vehicle_config
from pipeline.vehicle.extensions import ModelExtensions

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from hidden import BASE_SEED, draw_size  # noqa: E402
from open_loop import open_loop_tables, selection_on  # noqa: E402


def _selected(vehicle, cg_x_offset: float, settings, seed: int) -> tuple[dict[str, float], dict[str, float]]:
    selection = selection_on(open_loop_tables(vehicle, ModelExtensions(cg_x_offset=cg_x_offset), 1.0, seed=seed),
                             vehicle, settings)
    return ({c.name: c.estimate for c in selection.causes},
            {c.name: c.estimate for c in selection.within_uncertainty})


@pytest.mark.parametrize("departure", ["within", "beyond"])
def test_an_x_g_departure_is_named_only_beyond_what_the_file_knows(tethys, departure):
    """The file knows x_G to a drawn s.d.; an x_G offset drawn inside that is within the uncertainty (and named
    from a file that states no uncertainty), one of a realistic fault's size is named within 25 %."""
    settings = load_calibration_settings()
    rng = np.random.default_rng(BASE_SEED + (820 if departure == "within" else 821))
    sd = rng.uniform(3e-4, 5e-4) if departure == "within" else rng.uniform(1e-4, 2e-4)
    offset = (rng.uniform(0.6, 0.9) * sd * rng.choice([-1.0, 1.0]) if departure == "within"
              else draw_size("cg_x_offset", rng))
    known = replace(tethys, uncertainty=CoefficientUncertainty(("x_g_fixed",), np.array([[sd ** 2]])))
    causes, within = _selected(known, offset, settings, seed=15)
    context = (f"x_G known to {sd * 1e3:.3f} mm, offset {offset * 1e3:.3f} mm: named {causes}, within the "
               f"uncertainty {within}")
    if departure == "within":
        assert "cg_x_offset" not in causes and "cg_x_offset" in within, context
        unknown, _ = _selected(tethys, offset, settings, seed=15)
        assert "cg_x_offset" in unknown, f"{context}; from a file that states no uncertainty: {unknown}"
    else:
        assert causes.get("cg_x_offset", math.nan) == pytest.approx(offset, rel=0.25), context


def test_the_covariance_is_read_with_the_file_and_dropped_by_a_changed_model(tmp_path, tethys):
    names = ["Mqq", "x_g_fixed"]
    matrix = [[400.0, 0.01], [0.01, 1e-6]]
    path = tmp_path / "identified.yaml"
    base = tethys.files[-1]
    path.write_text(yaml.safe_dump({"name": "tethys", "base": str(base), "coefficients": {"Mqq": -500.0},
                                    "covariance": {"names": names, "matrix": matrix}}))
    vehicle = load_vehicle_config(path)
    assert vehicle.uncertainty.names == tuple(names)
    assert np.array_equal(vehicle.uncertainty.covariance, np.array(matrix))
    assert vehicle.replace().uncertainty is vehicle.uncertainty
    assert vehicle.replace(Mqq=-400.0).uncertainty is None
    assert load_vehicle_config(base).uncertainty is None


@pytest.mark.parametrize("covariance, message", [
    ({"names": ["Mqq"]}, "covariance: expected a mapping with 'names' and 'matrix'"),
    ({"names": ["Mqq", "colour"], "matrix": [[1, 0], [0, 1]]}, "covariance.names: expected distinct coefficient names"),
    ({"names": ["Mqq"], "matrix": [[1, 2]]}, "covariance.matrix: expected 1x1 finite numbers"),
    ({"names": ["Mqq", "Muw"], "matrix": [[1, 2], [2, 1]]}, "covariance.matrix: not symmetric positive semi-definite"),
])
def test_a_bad_covariance_is_one_line_naming_the_file(tmp_path, tethys, covariance, message):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"name": "tethys", "base": str(tethys.files[-1]), "covariance": covariance}))
    with pytest.raises(ConfigError) as error:
        load_vehicle_config(path)
    assert "bad.yaml" in str(error.value) and message in str(error.value) and "\n" not in str(error.value)
