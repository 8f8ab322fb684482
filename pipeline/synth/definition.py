"""Archive definitions: deployments of missions to synthesise (``configs/demo_archive.yaml``).

Every mission draws from its own generator spawned from the archive seed, so missions do not depend on
each other's draws; `pipeline.synth.mission` writes each one.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from pipeline.archive.units import parse_utc
from pipeline.archive.ingest import check_out_dir
from pipeline.errors import ConfigError
from pipeline.package import config_path
from pipeline.synth.faults import FAULT_KINDS, EffectsRequest, FaultRequest
from pipeline.synth.mission import (
    MissionSpec,
    SynthesisedMission,
    deployment_folder,
    log_path,
    synthesise_mission,
    write_fault_catalogue,
)
from pipeline.synth.settings import load_synth_settings, read_numbers, require_mapping
from pipeline.vehicle.config import load_vehicle_config
from pipeline.yaml_file import read_yaml_mapping


def demo_definition_path() -> Path:
    """The shipped ``configs/demo_archive.yaml``."""
    return config_path("demo_archive.yaml")


@dataclass(frozen=True)
class ArchiveDefinition:
    """An archive to synthesise: its name, seed and missions (in order)."""

    name: str
    seed: int
    missions: tuple[MissionSpec, ...]
    source: Path


def _parse_time(text: Any, where: str, source: Path) -> float:
    """[s since 1970-01-01T00:00:00Z] of an ISO-8601 time (YAML gives a datetime, whose str is ISO-8601)."""
    try:
        return parse_utc(str(text))
    except ValueError:
        raise ConfigError(source, f"{where}: {text!r} is not an ISO-8601 time") from None


COMMISSIONING_SWEEPS = ("speed", "buoyancy")
"""What a mission entry's ``commissioning`` list may hold (`pipeline.synth.mission.MissionSpec`)."""


def _commissioning(entry: dict[str, Any], where: str, source: Path) -> frozenset[str]:
    """A mission's ``commissioning`` sweeps: a list of `COMMISSIONING_SWEEPS`; ``buoyancy`` only with a ``plant``
    (the vehicle model's own flight holds the engine at neutral)."""
    sweeps = entry.get("commissioning") or []
    if not isinstance(sweeps, list) or not all(s in COMMISSIONING_SWEEPS for s in sweeps):
        raise ConfigError(source, f"{where}.commissioning: expected a list of {list(COMMISSIONING_SWEEPS)}, "
                                  f"got {sweeps!r}")
    if "buoyancy" in sweeps and entry.get("plant") is None:
        raise ConfigError(source, f"{where}.commissioning: a buoyancy sweep needs a plant (the vehicle model's own "
                                  "flight holds its engine at neutral)")
    return frozenset(sweeps)


def _effects_request(data: Any, where: str, source: Path) -> EffectsRequest:
    """``draw`` (every effect by its prior), ``none``, or a mapping of effect → value or ``draw``."""
    if data in (None, "none"):
        return EffectsRequest()
    if data == "draw":
        return EffectsRequest(draw_others=True)
    data = require_mapping(data, where, source)
    fixed = {k: v for k, v in data.items() if v != "draw"}
    try:
        return EffectsRequest(MappingProxyType(read_numbers(fixed, tuple(fixed), where, source)),
                              frozenset(k for k, v in data.items() if v == "draw"))
    except ConfigError as error:
        raise ConfigError(source, f"{where}: {error.problem}") from None


def _fault_request(data: Any, where: str, source: Path) -> FaultRequest:
    """``kind`` with optional ``start_h`` [h after the mission start], ``duration_s`` and ``value`` (or
    ``value_deg``)."""
    data = dict(require_mapping(data, where, source))
    kind = data.pop("kind", None)
    if kind not in FAULT_KINDS:
        raise ConfigError(source, f"{where}.kind: {kind!r} is not one of {FAULT_KINDS}")
    given = read_numbers(data, ("start_h", "duration_s", "value"), where, source, optional=True)
    start_h = given.get("start_h")
    return FaultRequest(kind, None if start_h is None else start_h * 3600.0, given.get("duration_s"),
                        given.get("value"))


def _named_file(source: Path, name: Any) -> Path:
    """A file named in the definition ``source``: beside it, else the shipped one of that name."""
    beside = source.parent / str(name)
    shipped = config_path(str(name))
    return shipped if not beside.exists() and shipped.exists() else beside


def load_archive_definition(path: str | Path) -> ArchiveDefinition:
    """Read an archive definition (layout: ``configs/demo_archive.yaml``). A file it names (settings,
    vehicles) is looked up beside it, else among the shipped settings files (`pipeline.package.config_path`),
    so a definition written anywhere can name ``synth.yaml`` or ``vehicles/tethys.yaml``.

    Raises
    ------
    ConfigError
        For a missing or malformed entry, an unknown vehicle, or two missions with the same log name.
    """
    source = Path(path)
    data = read_yaml_mapping(source)
    unknown = sorted(set(data) - {"name", "seed", "settings", "vehicles", "mission_gap_s", "deployments"})
    if unknown:
        raise ConfigError(source, f"unknown top-level key(s) {unknown}")
    if not isinstance(data.get("seed"), int) or isinstance(data.get("seed"), bool):
        raise ConfigError(source, "seed: expected an integer")
    settings = load_synth_settings(_named_file(source, data.get("settings", "synth.yaml")))
    vehicles = {name: load_vehicle_config(_named_file(source, file))
                for name, file in require_mapping(data.get("vehicles"), "vehicles", source).items()}
    gap = read_numbers({"mission_gap_s": data.get("mission_gap_s")}, ("mission_gap_s",), "", source)["mission_gap_s"]
    missions: list[MissionSpec] = []
    deployments = data.get("deployments")
    if not isinstance(deployments, list) or not deployments:
        raise ConfigError(source, "deployments: expected a non-empty list")
    for d, deployment in enumerate(deployments):
        where = f"deployments[{d}]"
        deployment = require_mapping(deployment, where, source)
        vehicle = vehicles.get(deployment.get("vehicle"))
        if vehicle is None:
            raise ConfigError(source, f"{where}.vehicle: {deployment.get('vehicle')!r} is not in vehicles")
        entries = deployment.get("missions")
        if not isinstance(entries, list) or not entries:
            raise ConfigError(source, f"{where}.missions: expected a non-empty list")
        clock = _parse_time(deployment.get("start"), f"{where}.start", source)
        planned: list[tuple[float, float, dict[str, Any], str]] = []
        for m, entry in enumerate(entries):
            mwhere = f"{where}.missions[{m}]"
            entry = require_mapping(entry, mwhere, source)
            duration = read_numbers({"duration_h": entry.get("duration_h")}, ("duration_h",), mwhere, source)["duration_h"]
            if duration <= 0:
                raise ConfigError(source, f"{mwhere}.duration_h: must be positive, got {duration}")
            planned.append((clock, duration * 3600.0, entry, mwhere))
            clock += duration * 3600.0 + gap
        folder = deployment_folder(planned[0][0], planned[-1][0] + planned[-1][1])
        for start, duration, entry, mwhere in planned:
            unknown = sorted(set(entry) - {"duration_h", "name", "hidden_effects", "faults", "plant", "commissioning"})
            if unknown:
                raise ConfigError(source, f"{mwhere}: unknown key(s) {unknown}")
            faults = entry.get("faults") or []
            if not isinstance(faults, list):
                raise ConfigError(source, f"{mwhere}.faults: expected a list")
            missions.append(MissionSpec(
                vehicle=vehicle, start_s=start, duration_s=duration, settings=settings,
                hidden_effects=_effects_request(entry.get("hidden_effects"), f"{mwhere}.hidden_effects", source),
                faults=tuple(_fault_request(f, f"{mwhere}.faults[{i}]", source) for i, f in enumerate(faults)),
                name=str(entry.get("name", "yoyo")), deployment=folder,
                plant=None if entry.get("plant") is None else _named_file(source, entry["plant"]),
                commissioning=_commissioning(entry, mwhere, source),
                provenance=MappingProxyType({"definition": str(source), "archive": str(data.get("name", "")),
                                             "archive_seed": data["seed"], "mission_index": len(missions)})))
    names = [log_path("", m.vehicle.name, m.start_s, m.end_s, m.deployment) for m in missions]
    if len(set(names)) != len(names):
        raise ConfigError(source, "two missions would write the same log file")
    return ArchiveDefinition(str(data.get("name", source.stem)), int(data["seed"]), tuple(missions), source)


def synthesise_archive(definition_path: str | Path, out_root: str | Path, *,
                       seed: int | None = None) -> list[SynthesisedMission]:
    """Synthesise every mission of an archive definition into ``out_root``.

    Parameters
    ----------
    definition_path : str or Path
        Archive definition (e.g. `demo_definition_path`).
    out_root : str or Path
        Archive root; its ``faults.csv`` is rewritten to hold exactly this archive's faults. Logs of
        other missions already there are left alone (write into an empty folder for a clean archive).
    seed : int, optional
        Replaces the definition's seed.

    Returns
    -------
    list of SynthesisedMission
        In definition order.

    Raises
    ------
    ArchiveError
        If ``out_root`` exists and is not a folder.
    """
    definition = load_archive_definition(definition_path)
    root = Path(out_root)
    check_out_dir(root)
    write_fault_catalogue(root, [])
    archive_seed = definition.seed if seed is None else int(seed)
    streams = np.random.SeedSequence(archive_seed).spawn(len(definition.missions))
    missions = []
    for spec, stream in zip(definition.missions, streams):
        spec = replace(spec, provenance=MappingProxyType({**spec.provenance, "archive_seed": archive_seed}))
        missions.append(synthesise_mission(spec, root, np.random.default_rng(stream)))
    return missions
