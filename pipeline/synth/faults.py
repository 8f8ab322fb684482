"""Hidden effects and faults of a synthetic mission: what they are, how they are drawn and labelled.

Hidden effects are the `pipeline.vehicle.extensions.ModelExtensions` of the true vehicle, constant over a
mission and never logged. Faults act for an interval:

| kind            | value                 | what acts during the interval                                       |
|-----------------|-----------------------|---------------------------------------------------------------------|
| elevator_loss   | lift factor [-]       | the elevators' lift slope is multiplied by the factor (rudders not) |
| elevator_stuck  | jam limit [rad]       | the elevator jams within ±limit of neutral: the servo runs at its   |
|                 |                       | rate to the nearest such angle and stays there; its encoder, and so |
|                 |                       | the log, report that angle while ``elevatorAngleCmd`` keeps moving  |
| collision       | pitch moment [N·m]    | an external pitch moment (positive nose up)                         |
| bottoming       | seafloor depth [m]    | a seafloor at that depth: normal force and friction on the hull     |
| battery_stuck   | –                     | the battery stays where it is while ``massPositionCmd`` moves       |

The labelled interval of a fault is the interval it acted, on the flight's step grid and within the
fault's own interval: for bottoming from the first to the last seafloor contact, for a stuck elevator
from the moment the servo stopped. A fault that never acted (a seafloor the vehicle never reached) is not
labelled. A jam at full deflection would send the model past its pitch domain at speed, which is why the
jam limit exists.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from pipeline.errors import ConfigError
from pipeline.vehicle.extensions import CATALOGUE, ModelExtensions

if TYPE_CHECKING:
    from pipeline.synth.flight import FlightRecord

FAULT_KINDS: tuple[str, ...] = ("elevator_loss", "elevator_stuck", "collision", "bottoming", "battery_stuck")
"""Fault kinds; the position in this tuple is the code the compiled flight uses."""
ELEVATOR_LOSS, ELEVATOR_STUCK, COLLISION, BOTTOMING, BATTERY_STUCK = range(len(FAULT_KINDS))
_VALUED = frozenset({"elevator_loss", "elevator_stuck", "collision", "bottoming"})
_PLACEMENT_ATTEMPTS = 1000


@dataclass(frozen=True)
class Fault:
    """One fault of a mission.

    Attributes
    ----------
    kind : str
        One of `FAULT_KINDS`.
    start_s, end_s : float
        When it acts [s after the mission start].
    value : float
        Lift factor [-], jam limit [rad], pitch moment [N·m] or seafloor depth [m] (see the module
        table); 0 for a stuck battery.
    """

    kind: str
    start_s: float
    end_s: float
    value: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ConfigError("faults", f"unknown fault kind {self.kind!r}; kinds are {FAULT_KINDS}")
        if not (math.isfinite(self.start_s) and math.isfinite(self.end_s) and self.end_s > self.start_s >= 0):
            raise ConfigError("faults", f"{self.kind}: interval [{self.start_s}, {self.end_s}] s is not valid")

    @property
    def code(self) -> int:
        """Code of the kind in the compiled flight."""
        return FAULT_KINDS.index(self.kind)


@dataclass(frozen=True)
class LabelledFault:
    """A fault with the interval the catalogue labels and a human note.

    Attributes
    ----------
    fault : Fault
    label_start_s, label_end_s : float
        Labelled interval [s after the mission start].
    note : str
    """

    fault: Fault
    label_start_s: float
    label_end_s: float
    note: str


@dataclass(frozen=True)
class FaultRange:
    """Where the unspecified parts of a fault are drawn from.

    Attributes
    ----------
    duration_s : tuple of float
        Duration range [s].
    value : tuple of float or None
        Range of the value: lift factor [-], jam limit [rad], pitch moment magnitude [N·m] (the sign is
        drawn), or for bottoming the seafloor's rise above the bottom of the yo-yo envelope [m]. None for
        a stuck battery.
    """

    duration_s: tuple[float, float]
    value: tuple[float, float] | None = None


@dataclass(frozen=True)
class FaultSettings:
    """Fault ranges per kind and how faults are placed in a mission.

    Attributes
    ----------
    ranges : Mapping[str, FaultRange]
        One entry per kind of `FAULT_KINDS`.
    edge_margin_s : float
        No drawn fault starts closer than this to the mission start or ends closer to its end [s].
    spacing_s : float
        Minimum time between drawn faults [s].
    battery_acting_m : float
        A stuck battery acts on the flight while its command is further than this from where it stuck [m].
    battery_merge_s : float
        Stretches of a stuck battery's action closer than this are labelled as one [s].
    """

    ranges: Mapping[str, FaultRange]
    edge_margin_s: float
    spacing_s: float
    battery_acting_m: float
    battery_merge_s: float

    def __post_init__(self) -> None:
        missing = [k for k in FAULT_KINDS if k not in self.ranges]
        if missing:
            raise ConfigError("synth settings", f"faults: no range for {missing}")
        for kind in _VALUED:
            if self.ranges[kind].value is None:
                raise ConfigError("synth settings", f"faults.{kind}: needs a value range")


@dataclass(frozen=True)
class FaultRequest:
    """A fault asked for by an archive definition; what is None is drawn.

    Attributes
    ----------
    kind : str
    start_s : float or None
        Start [s after the mission start].
    duration_s : float or None
        Duration [s].
    value : float or None
        As `Fault.value` (for bottoming the seafloor depth [m]).
    """

    kind: str
    start_s: float | None = None
    duration_s: float | None = None
    value: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ConfigError("faults", f"unknown fault kind {self.kind!r}; kinds are {FAULT_KINDS}")


def _draw_value(request: FaultRequest, limits: FaultRange, depth_max: float, rng: np.random.Generator) -> float:
    """The fault value: the requested one, else drawn from ``limits`` (see `FaultRange.value`)."""
    if request.value is not None:
        return float(request.value)
    if request.kind not in _VALUED:
        return 0.0
    drawn = float(rng.uniform(*limits.value))
    if request.kind == "collision":
        return drawn if rng.random() < 0.5 else -drawn
    if request.kind == "bottoming":
        return depth_max - drawn
    return drawn


def _overlaps(start: float, end: float, taken: Sequence[Fault], spacing: float) -> bool:
    return any(start < f.end_s + spacing and f.start_s < end + spacing for f in taken)


def schedule_faults(requests: Sequence[FaultRequest], duration_s: float, depth_max: float,
                    settings: FaultSettings, rng: np.random.Generator) -> tuple[Fault, ...]:
    """Turn requests into faults: draw durations, values and (non-overlapping) start times.

    Parameters
    ----------
    requests : sequence of FaultRequest
    duration_s : float
        Mission length [s].
    depth_max : float
        Bottom of the yo-yo envelope [m], below which a drawn seafloor lies.
    settings : FaultSettings
    rng : numpy.random.Generator

    Raises
    ------
    ConfigError
        If a fault does not fit into the mission.
    """
    placed: list[Fault] = [
        Fault(r.kind, float(r.start_s), float(r.start_s) + _duration(r, settings, rng),
              _draw_value(r, settings.ranges[r.kind], depth_max, rng))
        for r in requests if r.start_s is not None
    ]
    for request in (r for r in requests if r.start_s is None):
        length = _duration(request, settings, rng)
        value = _draw_value(request, settings.ranges[request.kind], depth_max, rng)
        low, high = settings.edge_margin_s, duration_s - settings.edge_margin_s - length
        for _ in range(_PLACEMENT_ATTEMPTS):
            start = float(rng.uniform(low, high)) if high > low else math.nan
            if math.isfinite(start) and not _overlaps(start, start + length, placed, settings.spacing_s):
                placed.append(Fault(request.kind, start, start + length, value))
                break
        else:
            raise ConfigError("faults", f"cannot fit a {length:.0f} s {request.kind} into a {duration_s:.0f} s "
                              "mission beside the other faults")
    if any(f.end_s > duration_s for f in placed):
        raise ConfigError("faults", "a fault ends after the mission")
    return tuple(sorted(placed, key=lambda f: f.start_s))


def _duration(request: FaultRequest, settings: FaultSettings, rng: np.random.Generator) -> float:
    if request.duration_s is not None:
        return float(request.duration_s)
    return float(rng.uniform(*settings.ranges[request.kind].duration_s))


def label_faults(faults: Sequence[Fault], record: "FlightRecord", settings: FaultSettings) -> tuple[LabelledFault, ...]:
    """The catalogue's view of the flown faults: the interval each acted on the flight, and a note.

    A stuck battery acts while its command is more than ``settings.battery_acting_m`` from where it stuck
    (a battery stuck where it was told to stay changes nothing, and no operator would mark it): it gets
    one label per such stretch, stretches less than ``settings.battery_merge_s`` apart counting as one.
    Faults that never acted (a seafloor never reached, a battery whose command never left it) are left out.
    """
    labelled = []
    for fault, acting in zip(faults, record.acting_s):
        if acting is None:
            continue
        # the flight acts on whole steps; the label stays within the fault's own interval
        start, end = max(acting[0], fault.start_s), min(acting[1], fault.end_s)
        intervals = [(start, end)]
        if fault.kind == "battery_stuck":
            intervals = _battery_acting(record, start, end, settings)
        if not intervals:
            continue
        if fault.kind == "elevator_loss":
            note = f"elevator lift at {fault.value:.2f} of normal"
        elif fault.kind == "collision":
            note = f"external pitch moment {fault.value:+.1f} N*m"
        elif fault.kind == "bottoming":
            note = f"seafloor at {fault.value:.1f} m"
        else:
            column = "elevator" if fault.kind == "elevator_stuck" else "mass_position"
            index = min(int(math.ceil(start / record.slow_step_s)), record.slow.shape[1] - 1)
            stuck = record.slow_column(column)[index]
            note = (f"elevator stuck at {math.degrees(stuck):+.2f} deg" if column == "elevator"
                    else f"battery stuck at {stuck * 1e3:+.1f} mm")
        labelled.extend(LabelledFault(fault, a, b, note) for a, b in intervals)
    return tuple(labelled)


def _battery_acting(record: "FlightRecord", start: float, end: float,
                    settings: FaultSettings) -> list[tuple[float, float]]:
    """Stretches of [start, end) in which the battery command is away from the stuck battery [s]."""
    t = record.slow_time
    away = (t >= start) & (t < end) & (np.abs(record.slow_column("mass_position_cmd")
                                              - record.slow_column("mass_position")) > settings.battery_acting_m)
    edges = np.diff(np.concatenate(([0], away.astype(np.int8), [0])))
    stretches: list[tuple[float, float]] = []
    for i, j in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
        a, b = float(t[i]), min(float(t[j - 1]) + record.slow_step_s, end)
        if stretches and a - stretches[-1][1] < settings.battery_merge_s:
            stretches[-1] = (stretches[-1][0], b)
        else:
            stretches.append((a, b))
    return stretches


@dataclass(frozen=True)
class EffectPrior:
    """Prior of one hidden effect: present with ``probability``; magnitude uniform in [low, high].

    Units are those of `ModelExtensions`. With ``signed`` the sign is drawn too (offsets); otherwise
    [low, high] is the value itself (scales, widths, lags).
    """

    probability: float
    low: float
    high: float
    signed: bool


@dataclass(frozen=True)
class EffectsRequest:
    """Hidden effects asked for by an archive definition.

    Attributes
    ----------
    fixed : Mapping[str, float]
        Effects with a given value (ModelExtensions units).
    drawn : frozenset of str
        Effects that are present, their value drawn from the prior.
    draw_others : bool
        Every other effect is present with its prior probability (else neutral).
    """

    fixed: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    drawn: frozenset[str] = frozenset()
    draw_others: bool = False

    def __post_init__(self) -> None:
        known = {spec.name for spec in CATALOGUE}
        unknown = (set(self.fixed) | set(self.drawn)) - known
        if unknown:
            raise ConfigError("hidden effects", f"unknown effect(s) {sorted(unknown)}; effects are {sorted(known)}")


def draw_hidden_effects(request: EffectsRequest, priors: Mapping[str, EffectPrior],
                        rng: np.random.Generator) -> ModelExtensions:
    """The true vehicle's hidden effects for one mission.

    Every effect consumes the same draws whatever the request, so that changing one effect of a
    definition leaves the others' draws alone.
    """
    values: dict[str, float] = {}
    for spec in CATALOGUE:
        prior = priors[spec.name]
        present = rng.random() < prior.probability
        magnitude = rng.uniform(prior.low, prior.high)
        positive = rng.random() < 0.5
        drawn = magnitude if (positive or not prior.signed) else -magnitude
        if spec.name in request.fixed:
            values[spec.name] = float(request.fixed[spec.name])
        elif spec.name in request.drawn or (request.draw_others and present):
            values[spec.name] = float(drawn)
    return ModelExtensions.from_units(values)
