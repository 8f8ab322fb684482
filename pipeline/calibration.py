"""A mission's calibrated model: the one typed result that the diagnosis produces and the residual
simulation, the command line, the Dagster assets and the calibration files all hold.

Values are SI inside (`ModelExtensions`); the document form (`to_dict`, YAML or JSON) writes every
extension in the catalogue's unit (degrees for elevator angles) with that unit beside it, and `from_dict`
reads it back. The ``version`` is the first 12 hex digits of the SHA-256 of the document's content
(everything but ``version`` and ``created``), so two calibrations with the same result share a version.

When the diagnosis identified the vehicle's structure (`pipeline.diagnose.structure`), the identified
coefficients are part of the model: ``structure`` holds them [SI, the vehicle file's units], the document
gains a ``structure`` key (absent otherwise, so a calibration on the file's own model keeps its form and
version), and `vehicle_model` applies them to the vehicle file's configuration.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

import yaml

from pipeline.atomic import atomic_path
from pipeline.errors import CalibrationError
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import EXTENSION_NAMES, SPECS, ModelExtensions


@dataclass(frozen=True)
class CalibratedCause:
    """A cause the diagnosis named, with its 95 % interval [SI]."""

    name: str
    ci95: tuple[float, float]


@dataclass(frozen=True)
class IdentifiedCoefficient:
    """A vehicle coefficient replaced by structural identification: its value [SI] and the file's unit."""

    name: str
    value: float
    unit: str


@dataclass(frozen=True)
class Calibration:
    """The calibrated model of one mission.

    Attributes
    ----------
    mission : str
        The mission id (``<vehicle>_<log stem>``).
    vehicle : str
        Name of the vehicle configuration it extends.
    vehicle_files : tuple of str
        The configuration's files, base first (the document's ``base``).
    extensions : ModelExtensions
        Every extension's calibrated value [SI].
    causes : tuple of CalibratedCause
        The named causes with their intervals.
    code_version : str
        Version of the code that calibrated it.
    version : str
        Content hash (see the module docstring).
    created : str
        UTC time of the calibration, ISO 8601.
    structure : tuple of IdentifiedCoefficient
        The identified coefficients that replace the vehicle file's values (empty: the file's model).
    """

    mission: str
    vehicle: str
    vehicle_files: tuple[str, ...]
    extensions: ModelExtensions
    causes: tuple[CalibratedCause, ...]
    code_version: str
    version: str
    created: str
    structure: tuple[IdentifiedCoefficient, ...] = ()

    @classmethod
    def create(cls, mission: str, vehicle: VehicleConfig, extensions: ModelExtensions,
               causes: tuple[CalibratedCause, ...], *, code_version: str,
               structure: Mapping[str, float] | None = None) -> "Calibration":
        """A new calibration of ``vehicle`` (the vehicle file's model), versioned by its content and stamped
        with the current time; ``structure`` maps identified coefficients to their values [SI]."""
        identified = tuple(IdentifiedCoefficient(name, float(value), vehicle.units.get(name, ""))
                           for name, value in (structure or {}).items())
        draft = cls(mission, vehicle.name, tuple(str(p) for p in vehicle.files), extensions, tuple(causes),
                    code_version, "", datetime.now(timezone.utc).isoformat(timespec="seconds"), identified)
        version = hashlib.sha256(json.dumps(draft._content(), sort_keys=True).encode()).hexdigest()[:12]
        return cls(**{**draft.__dict__, "version": version})

    def on_file(self, vehicle: VehicleConfig, derived: VehicleConfig) -> "Calibration":
        """This calibration, made on ``derived`` (``vehicle`` with some coefficients replaced: a structure
        identified from the vehicle's logs together), as a calibration of ``vehicle`` itself: the replaced
        coefficients join the identified structure (this calibration's own identifications take precedence),
        so `vehicle_model` of ``vehicle`` is the model it was made on, and scoring needs only the vehicle file."""
        base, changed = vehicle.coefficients._asdict(), derived.coefficients._asdict()
        structure = {name: value for name, value in changed.items() if value != base[name]}
        structure.update({c.name: c.value for c in self.structure})
        return Calibration.create(self.mission, vehicle, self.extensions, self.causes, code_version=self.code_version,
                                  structure=structure)

    def vehicle_model(self, vehicle: VehicleConfig) -> VehicleConfig:
        """``vehicle`` (the configuration this calibration extends) with the identified structure applied."""
        return vehicle.replace(**{c.name: c.value for c in self.structure}) if self.structure else vehicle

    def _content(self) -> dict[str, Any]:
        values = self.extensions.in_units()
        structure = ({"structure": {c.name: {"value": c.value, "unit": c.unit} for c in self.structure}}
                     if self.structure else {})
        return {
            "mission": self.mission,
            "base": list(self.vehicle_files),
            "vehicle": self.vehicle,
            "extensions": {name: {"value": float(values[name]), "unit": SPECS[name].unit} for name in EXTENSION_NAMES},
            "causes": [{"name": c.name, "ci95": [float(SPECS[c.name].from_si(v)) for v in c.ci95]} for c in self.causes],
            "code_version": self.code_version,
            **structure,
        }

    def to_dict(self) -> dict[str, Any]:
        """The document form: ``version``, ``created``, then the content, in the catalogue's units."""
        return {"version": self.version, "created": self.created, **self._content()}

    @classmethod
    def from_dict(cls, document: Mapping[str, Any], source: str | Path = "calibration") -> "Calibration":
        """Read the document form back; a missing key or a unit that is not the catalogue's is a one-line
        `CalibrationError` naming ``source``."""
        try:
            entries = document["extensions"]
            values = {}
            for name, entry in entries.items():
                if name not in SPECS:
                    raise CalibrationError(source, f"extensions.{name}: not a model extension")
                if entry.get("unit") != SPECS[name].unit:
                    raise CalibrationError(source, f"extensions.{name}: unit {entry.get('unit')!r}, expected "
                                                   f"{SPECS[name].unit!r}")
                values[name] = float(entry["value"])
            causes = tuple(CalibratedCause(str(c["name"]), tuple(SPECS[c["name"]].to_si(v) for v in c["ci95"]))
                           for c in document.get("causes") or ())
            structure = tuple(IdentifiedCoefficient(str(name), float(entry["value"]), str(entry["unit"]))
                              for name, entry in (document.get("structure") or {}).items())
            return cls(str(document["mission"]), str(document["vehicle"]), tuple(map(str, document["base"])),
                       ModelExtensions.from_units(values), causes, str(document["code_version"]),
                       str(document["version"]), str(document["created"]), structure)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise CalibrationError(source, f"not a calibration document ({type(exc).__name__}: {exc})") from None

    def write(self, out_dir: str | Path) -> Path:
        """Save as ``<out_dir>/<mission>.calibration.yaml`` (atomically)."""
        path = Path(out_dir) / f"{self.mission}.calibration.yaml"
        with atomic_path(path) as tmp:
            tmp.write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))
        return path

    @classmethod
    def read(cls, path: str | Path) -> "Calibration":
        """A saved calibration file; an unreadable or malformed one is a one-line `CalibrationError`."""
        try:
            document = yaml.safe_load(Path(path).read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise CalibrationError(path, f"cannot read calibration file ({exc})") from None
        if not isinstance(document, dict):
            raise CalibrationError(path, "not a calibration document")
        return cls.from_dict(document, path)
