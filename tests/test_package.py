"""The code version results are recorded and cached under (`pipeline.package.code_version`)."""
import shutil
from pathlib import Path

import numpy as np

from pipeline.archive import build_tables, read_log
from pipeline.calibration import Calibration
from pipeline.calibration_settings import default_settings_path, load_calibration_settings
from pipeline.package import code_version, source_digest
from pipeline.runner import cached_calibration
from pipeline.synth import EffectsRequest, MissionSpec, load_synth_settings, synthesise_mission

PIPELINE = Path(__file__).resolve().parents[1] / "pipeline"


def test_the_source_digest_changes_with_any_source_and_with_nothing_else(tmp_path):
    copy = tmp_path / "pipeline"
    shutil.copytree(PIPELINE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert source_digest(copy) == source_digest() and code_version().endswith("+" + source_digest())
    (copy / "diagnose" / "__pycache__").mkdir(exist_ok=True)
    (copy / "diagnose" / "__pycache__" / "structure.cpython-311.pyc").write_bytes(b"\x00compiled")
    (copy / "notes.txt").write_text("not code")
    assert source_digest(copy) == source_digest()
    module = copy / "diagnose" / "adequacy.py"
    module.write_text(module.read_text() + "\n")
    assert source_digest(copy) != source_digest()
    module.rename(copy / "diagnose" / "adequacy_moved.py")
    assert source_digest(copy) != source_digest()


def test_compiled_kernels_are_cached_under_the_digest_of_every_source():
    # Numba alone keys a kernel on its own file: simulate's integrator outlived an edit to the force terms it inlines
    import numba

    from pipeline.jit import kernel_cache_dir

    folder = kernel_cache_dir()
    assert folder is not None and folder.name == f"numba-{source_digest()}"
    assert numba.config.CACHE_DIR == str(folder)


def test_a_cached_calibration_is_not_reused_by_another_code_version(tmp_path, tethys):
    spec = MissionSpec(tethys, 1.7e9, 1800.0, load_synth_settings(), EffectsRequest())
    mission = synthesise_mission(spec, tmp_path / "archive", np.random.default_rng(4))
    tables = build_tables(read_log(mission.log_path))
    settings, cache = load_calibration_settings(), tmp_path / "cache"

    def calibration_files() -> list[Path]:
        return sorted(cache.rglob("*.calibration.yaml"))

    first = cached_calibration(tables, tethys, settings, cache, settings_path=default_settings_path(),
                               code_version="1.0+aaaaaaaaaaaa")
    (written,) = calibration_files()
    stamp = written.stat().st_mtime_ns
    again = cached_calibration(tables, tethys, settings, cache, settings_path=default_settings_path(),
                               code_version="1.0+aaaaaaaaaaaa")
    assert calibration_files() == [written] and written.stat().st_mtime_ns == stamp
    assert again.code_version == first.code_version == "1.0+aaaaaaaaaaaa"
    other = cached_calibration(tables, tethys, settings, cache, settings_path=default_settings_path(),
                               code_version="1.0+bbbbbbbbbbbb")
    assert len(calibration_files()) == 2 and other.code_version == "1.0+bbbbbbbbbbbb"
    assert {Calibration.read(p).code_version for p in calibration_files()} == {"1.0+aaaaaaaaaaaa", "1.0+bbbbbbbbbbbb"}
