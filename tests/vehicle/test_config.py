import math
from pathlib import Path

import pytest

from pipeline.errors import ConfigError
from pipeline.vehicle.config import COEFFICIENT_NAMES, default_vehicle_path, load_vehicle_config


def test_baseline_carries_the_reference_run_settings(tethys):
    c = tethys.coefficients
    assert c.Mqq == pytest.approx(0.35 * -632.698957)
    assert c.fin_lift_slope == pytest.approx(1.5 * 4.13)
    assert (c.fin_crossflow_drag, c.fin_aspect_ratio, c.fin_area) == (0.03, 6.5, 1.15e-2)
    assert (c.fin_x, c.fin_offset, c.z_g) == (-0.633, 0.152, 0.006794)
    assert (c.movable_mass, c.drop_weight_mass, c.drop_weight_x) == (26.0, 1.0, -0.133)
    assert c.fin_stall_angle == pytest.approx(math.radians(30))
    # the reference's vehicle is neutral: W = B
    assert c.mass * c.g == pytest.approx(c.rho * c.volume * c.g, rel=1e-12)


def test_every_coefficient_has_unit_and_source(tethys):
    assert set(tethys.units) == set(COEFFICIENT_NAMES)
    assert all(tethys.sources[n] for n in COEFFICIENT_NAMES)


def test_configuration_is_frozen(tethys):
    with pytest.raises(AttributeError):
        tethys.name = "other"
    with pytest.raises(AttributeError):
        tethys.coefficients.Mqq = 0.0


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_override_file_changes_only_its_keys(tmp_path, tethys):
    base = default_vehicle_path()
    other = _write(tmp_path / "heavy.yaml", f"name: heavy\nbase: {base}\ncoefficients:\n  z_g: 0.008\n"
                                             f"  movable_mass: {{value: 30.0, unit: kg, source: refit}}\n")
    cfg = load_vehicle_config(other)
    assert cfg.name == "heavy"
    assert cfg.coefficients.z_g == 0.008 and cfg.coefficients.movable_mass == 30.0
    assert cfg.units["z_g"] == "m" and "heavy.yaml" in cfg.sources["z_g"]
    for name in COEFFICIENT_NAMES:
        if name not in ("z_g", "movable_mass"):
            assert getattr(cfg.coefficients, name) == getattr(tethys.coefficients, name)
    assert cfg.files == (base.resolve(), other.resolve())


@pytest.mark.parametrize("entry, problem", [
    ("  Mqq: {unit: kg*m2}\n", "coefficients.Mqq: no 'value'"),
    ("  Mqq: fast\n", "coefficients.Mqq: value 'fast' is not a number"),
    ("  Mqq: .nan\n", "coefficients.Mqq: value nan is not finite"),
    ("  Mqq: .inf\n", "coefficients.Mqq: value inf is not finite"),
    ("  Mqq: true\n", "coefficients.Mqq: value True is not a number"),
    ("  Mqqq: 1.0\n", "coefficients.Mqqq: unknown coefficient"),
    ("  Mqq: {value: 1.0, colour: red}\n", "coefficients.Mqq: unknown field(s) ['colour']"),
])
def test_bad_entries_give_one_line_naming_file_and_key(tmp_path, entry, problem):
    path = _write(tmp_path / "bad.yaml", f"base: {default_vehicle_path()}\ncoefficients:\n{entry}")
    with pytest.raises(ConfigError) as info:
        load_vehicle_config(path)
    message = str(info.value)
    assert message == f"{path.resolve()}: {problem}" and "\n" not in message


def test_missing_coefficient_is_named(tmp_path):
    text = default_vehicle_path().read_text().replace("  Iyy:", "  # Iyy:")
    path = _write(tmp_path / "incomplete.yaml", text)
    with pytest.raises(ConfigError, match=r"incomplete\.yaml: coefficients\.Iyy: missing$"):
        load_vehicle_config(path)


@pytest.mark.parametrize("text, problem", [
    ("coefficients: [1, 2\n", "not valid YAML"),
    ("- 1\n- 2\n", "expected a mapping at the top level"),
    ("colour: red\n", "unknown top-level key(s) ['colour']"),
])
def test_malformed_files(tmp_path, text, problem):
    path = _write(tmp_path / "v.yaml", text)
    with pytest.raises(ConfigError) as info:
        load_vehicle_config(path)
    assert str(path) in str(info.value) and problem in str(info.value)


def test_missing_file_and_base_cycle(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml: cannot read file"):
        load_vehicle_config(tmp_path / "nope.yaml")
    _write(tmp_path / "a.yaml", "base: b.yaml\n")
    _write(tmp_path / "b.yaml", "base: a.yaml\n")
    with pytest.raises(ConfigError, match="cycle"):
        load_vehicle_config(tmp_path / "a.yaml")
