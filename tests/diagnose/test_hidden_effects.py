import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.vehicle.extensions import CATALOGUE

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hidden import BASE_SEED, describe, draw_size, synthesise_and_diagnose  # noqa: E402

NAMES = [spec.name for spec in CATALOGUE]


def found(name: str, result: dict) -> bool:
    """The top cause is ``name``, or an equivalence class holding the top cause also holds ``name``."""
    if not result["causes"]:
        return False
    top = result["causes"][0]["name"]
    return top == name or any(top in members and name in members for members in result["equivalence_classes"])


@pytest.mark.parametrize("name", NAMES)
def test_a_hidden_effect_is_named_and_measured(tethys, tmp_path, name):
    seed = BASE_SEED + NAMES.index(name)
    truth = draw_size(name, np.random.default_rng(seed))
    result = synthesise_and_diagnose(tethys, {name: truth}, 4.0, seed, tmp_path)
    context = describe(seed, {name: truth}, result)
    assert found(name, result), context
    cause = next((c for c in result["causes"] if c["name"] == name), None)
    estimate = cause["estimate"] if cause else result["parameters"][name]
    if cause:
        low, high = cause["ci95"]
        assert low <= truth <= high, context
    assert abs(estimate - truth) <= 0.25 * abs(truth), context
    assert result["heldout"]["pitch_rmse_deg_after"] < result["heldout"]["pitch_rmse_deg_before"], context


def test_no_effect_names_nothing_on_nine_of_ten_seeds(tethys, tmp_path):
    named = []
    for k in range(10):
        seed = BASE_SEED + 100 + k
        result = synthesise_and_diagnose(tethys, {}, 3.0, seed, tmp_path / str(k))
        if result["causes"]:
            named.append(describe(seed, {}, result))
    assert len(named) <= 1, "\n".join(named)


def test_two_effects_at_once_are_both_found(tethys, tmp_path):
    seed = BASE_SEED + 200
    rng = np.random.default_rng(seed)
    first, second = rng.choice(["elevator_offset", "cg_x_offset", "elevator_lag", "lift_slope_scale"], 2, replace=False)
    effects = {str(first): draw_size(str(first), rng), str(second): draw_size(str(second), rng)}
    result = synthesise_and_diagnose(tethys, effects, 5.0, seed, tmp_path)
    context = describe(seed, effects, result)
    causes = {c["name"]: c for c in result["causes"]}
    in_a_class = {m for members in result["equivalence_classes"] for m in members}
    for name, truth in effects.items():
        assert name in causes or name in in_a_class, context
        if name in causes:
            assert abs(causes[name]["estimate"] - truth) <= 0.25 * abs(truth), context
