"""What the vehicle logs of a flight: LRAUV variables with their rates, timestamps, defects, and the syslog.

The sensor readings themselves (noise, quantisation) come from the flight, because the controller flew on
them; this module decides *when* each variable is written and what goes wrong with the writing:

* every variable has its rate (an integer fraction of its stream's rate); variables of one group written
  at one rate share their timestamps (a *time base*), as one component writes them in one cycle;
* timestamp jitter: each stamp is its sample instant plus uniform(−jitter, +jitter), the timing of the
  vehicle's components; the value is what was read at the instant;
* dropouts: a few intervals in which the logger writes nothing at all, kept clear of the labelled faults
  so that every catalogued fault is observable;
* bad timestamps per time base: NaN, 0, far future, a back-step (a stamp before its predecessor) and a
  duplicated sample (same stamp, same values), at random positions.

Variables and units follow MBARI's ``unserialize`` output (one group per component, every variable with its
own ``<name>_time`` coordinate and a ``units`` attribute).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from pipeline.atomic import atomic_path
from pipeline.errors import ConfigError
from pipeline.synth.faults import LabelledFault
from pipeline.synth.flight import FlightPlan, FlightRecord, FlightSettings

BAD_TIMESTAMP_KINDS: tuple[str, ...] = ("nan", "zero", "far_future", "back_step", "duplicate")
_GAP_ATTEMPTS = 200


@dataclass(frozen=True)
class LogSettings:
    """How the vehicle writes its log.

    Attributes
    ----------
    rates_hz : Mapping[str, float]
        Rate of every logged variable (keys as `LOGGED_VARIABLES` paths) [Hz].
    jitter_s : float
        Half-width of the timestamp jitter [s].
    bad_timestamps : Mapping[str, int]
        Number of bad stamps of each kind of `BAD_TIMESTAMP_KINDS` per time base.
    far_future_offset_s : float
        How far ahead a far-future stamp is [s].
    back_step_range_s : tuple of float
        How far before its predecessor a back-step stamp is [s].
    gaps_per_hour : float
        Logger dropouts per hour of mission (rounded up).
    gap_range_s : tuple of float
        Dropout durations [s].
    gap_fault_clearance_s : float
        Distance kept between dropouts and labelled faults [s].
    origin_deg : tuple of float
        Latitude and longitude of the mission start [deg].
    earth_radius : float
        Radius of the spherical Earth used for the position [m].
    buoyancy_neutral_cc : float
        Logged buoyancy engine position at neutral [cc].
    """

    rates_hz: Mapping[str, float]
    jitter_s: float
    bad_timestamps: Mapping[str, int]
    far_future_offset_s: float
    back_step_range_s: tuple[float, float]
    gaps_per_hour: float
    gap_range_s: tuple[float, float]
    gap_fault_clearance_s: float
    origin_deg: tuple[float, float]
    earth_radius: float
    buoyancy_neutral_cc: float

    def __post_init__(self) -> None:
        missing = [v.path for v in LOGGED_VARIABLES if v.path not in self.rates_hz]
        unknown = sorted(set(self.rates_hz) - {v.path for v in LOGGED_VARIABLES})
        if missing or unknown:
            raise ConfigError("synth settings", f"logging.rates_hz: missing {missing}, unknown {unknown}")
        kinds = set(self.bad_timestamps)
        if kinds != set(BAD_TIMESTAMP_KINDS):
            raise ConfigError("synth settings", f"logging.bad_timestamps needs exactly {BAD_TIMESTAMP_KINDS}")
        # a stamp must stay nearer its own sample instant than the next one's
        if not 0.0 <= self.jitter_s < 0.5 / max(self.rates_hz.values()):
            raise ConfigError("synth settings",
                              f"logging.jitter_s {self.jitter_s} must be below half the shortest period")


@dataclass(frozen=True)
class CriticalMessage:
    """A syslog CRITICAL line the vehicle writes ``delay_s`` [s] after a fault is detectable."""

    component: str
    text: str
    delay_s: float


@dataclass(frozen=True)
class SyslogSettings:
    """Syslog content: CRITICAL lines per fault kind (kinds absent leave no trace), INFO component."""

    critical: Mapping[str, CriticalMessage]
    info_component: str


@dataclass(frozen=True)
class LoggedVariable:
    """One variable of the log: its path, unit, the stream it is taken from and how its values are made.

    ``values(record, rows, settings)`` returns the logged values at stream rows ``rows``.
    """

    path: str
    units: str
    stream: str
    values: Callable[[FlightRecord, np.ndarray, LogSettings], np.ndarray]


def _column(stream: str, name: str) -> Callable[[FlightRecord, np.ndarray, LogSettings], np.ndarray]:
    """Values of one flight-record column, unchanged."""
    def take(record: FlightRecord, rows: np.ndarray, settings: LogSettings) -> np.ndarray:
        data = record.fast_column(name) if stream == "fast" else record.slow_column(name)
        return data[rows]
    return take


def _latitude(record: FlightRecord, rows: np.ndarray, settings: LogSettings) -> np.ndarray:
    """Latitude [rad] from the northward distance [m] on a spherical Earth."""
    return math.radians(settings.origin_deg[0]) + record.slow_column("north")[rows] / settings.earth_radius


def _longitude(record: FlightRecord, rows: np.ndarray, settings: LogSettings) -> np.ndarray:
    """Longitude [rad] from the eastward distance [m] at the local latitude."""
    latitude = _latitude(record, rows, settings)
    return (math.radians(settings.origin_deg[1])
            + record.slow_column("east")[rows] / (settings.earth_radius * np.cos(latitude)))


def _buoyancy(record: FlightRecord, rows: np.ndarray, settings: LogSettings) -> np.ndarray:
    """The buoyancy engine's position [cc]: its neutral position plus the volume it displaces beyond it."""
    return settings.buoyancy_neutral_cc + 1e6 * record.slow_column("buoyancy_volume")[rows]


def _mode(record: FlightRecord, rows: np.ndarray, settings: LogSettings) -> np.ndarray:
    """The vertical mode code as the integer the vehicle logs."""
    return np.rint(record.slow_column("vertical_mode")[rows]).astype(np.int64)


LOGGED_VARIABLES: tuple[LoggedVariable, ...] = (
    LoggedVariable("platform_pitch_angle", "radian", "fast", _column("fast", "pitch")),
    LoggedVariable("platform_roll_angle", "radian", "fast", _column("fast", "roll")),
    LoggedVariable("platform_orientation", "radian", "fast", _column("fast", "heading")),
    LoggedVariable("depth", "m", "slow", _column("slow", "depth")),
    LoggedVariable("platform_speed_wrt_sea_water", "m/s", "slow", _column("slow", "speed")),
    LoggedVariable("latitude", "radian", "slow", _latitude),
    LoggedVariable("longitude", "radian", "slow", _longitude),
    LoggedVariable("ElevatorServo/platform_elevator_angle", "radian", "slow", _column("slow", "elevator")),
    LoggedVariable("RudderServo/platform_rudder_angle", "radian", "slow", _column("slow", "rudder")),
    LoggedVariable("ThrusterServo/platform_propeller_rotation_rate", "radian/s", "slow",
                   _column("slow", "propeller_rate")),
    LoggedVariable("MassServo/platform_mass_position", "m", "slow", _column("slow", "mass_position")),
    LoggedVariable("BuoyancyServo/platform_buoyancy_position", "cc", "slow", _buoyancy),
    LoggedVariable("VerticalControl/pitchCmd", "radian", "slow", _column("slow", "pitch_cmd")),
    LoggedVariable("VerticalControl/depthCmd", "m", "slow", _column("slow", "depth_cmd")),
    LoggedVariable("VerticalControl/elevatorAngleCmd", "radian", "slow", _column("slow", "elevator_cmd")),
    LoggedVariable("VerticalControl/massPositionCmd", "m", "slow", _column("slow", "mass_position_cmd")),
    LoggedVariable("VerticalControl/verticalMode", "n/a", "slow", _mode),
    LoggedVariable("SpeedControl/speedCmd", "m/s", "slow", _column("slow", "speed_cmd")),
)
"""Every variable the synthetic log holds, in ``write_lrauv_nc4`` path notation."""


@dataclass(frozen=True)
class MissionLog:
    """The logged variables of a flight, ready for `pipeline.archive.write_lrauv_nc4`.

    Attributes
    ----------
    variables : dict
        Path to ``(time_s, values, units)``, times [s since 1970-01-01T00:00:00Z].
    gaps_s : tuple of (float, float)
        Logger dropouts [s after the mission start].
    bad_timestamps : dict
        Per time base (``"<group>@<rate> Hz"``), the positions in the written series of each kind of
        bad stamp (for a duplicate, the position of the copy).
    """

    variables: dict[str, tuple[np.ndarray, np.ndarray, str]]
    gaps_s: tuple[tuple[float, float], ...]
    bad_timestamps: dict[str, dict[str, list[int]]]


def _free_interval(length: float, span: float, taken: Sequence[tuple[float, float]], clearance: float,
                   rng: np.random.Generator, attempts: int) -> tuple[float, float] | None:
    """A random interval of ``length`` [s] in [0, span] at least ``clearance`` [s] from every taken one."""
    for _ in range(attempts):
        start = float(rng.uniform(0.0, span - length))
        if all(start + length + clearance <= a or b + clearance <= start for a, b in taken):
            return start, start + length
    return None


def draw_gaps(duration_s: float, settings: LogSettings, faults: Sequence[LabelledFault],
              rng: np.random.Generator) -> tuple[tuple[float, float], ...]:
    """Logger dropouts [s after the start], clear of the labelled faults.

    A dropout that finds no room (a short mission crowded with faults) is left out.
    """
    count = math.ceil(settings.gaps_per_hour * duration_s / 3600.0)
    protected = [(f.label_start_s, f.label_end_s) for f in faults]
    gaps: list[tuple[float, float]] = []
    for _ in range(count):
        length = float(rng.uniform(*settings.gap_range_s))
        found = _free_interval(length, duration_s, protected + gaps, settings.gap_fault_clearance_s, rng,
                               _GAP_ATTEMPTS)
        if found is not None:
            gaps.append(found)
    return tuple(sorted(gaps))


def _spoil_timestamps(time_s: np.ndarray, rows: np.ndarray, settings: LogSettings,
                      rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict[str, list[int]]]:
    """Put the bad stamps into one time base (``time_s`` is changed in place).

    Returns the spoiled times, the stream row of every output sample (a duplicate repeats its row) and
    the positions of each kind of bad stamp in the returned series.
    """
    counts = [settings.bad_timestamps[k] for k in BAD_TIMESTAMP_KINDS]
    n = time_s.shape[0]
    total = sum(counts)
    if total == 0 or n < total + 2:
        return time_s, rows, {k: [] for k in BAD_TIMESTAMP_KINDS}
    # interior samples only, so that the first and last stamps still bracket the log
    chosen_all = 1 + rng.choice(n - 2, size=total, replace=False)
    previous = time_s[chosen_all - 1]  # a copy: the stamps before any is spoiled
    positions: dict[str, list[int]] = {}
    cursor = 0
    for kind, count in zip(BAD_TIMESTAMP_KINDS, counts):
        order = cursor + np.argsort(chosen_all[cursor:cursor + count])
        chosen = chosen_all[order]
        cursor += count
        positions[kind] = [int(i) for i in chosen]
        if kind == "nan":
            time_s[chosen] = np.nan
        elif kind == "zero":
            time_s[chosen] = 0.0
        elif kind == "far_future":
            time_s[chosen] += settings.far_future_offset_s
        elif kind == "back_step":
            time_s[chosen] = previous[order] - rng.uniform(*settings.back_step_range_s, size=count)
    duplicates = np.asarray(positions["duplicate"], dtype=np.int64)
    if duplicates.shape[0]:
        time_s = np.insert(time_s, duplicates + 1, time_s[duplicates])
        rows = np.insert(rows, duplicates + 1, rows[duplicates])
    # positions in the written series: every inserted copy shifts the samples after it by one, and a
    # duplicate is reported at its copy
    shifted = {kind: [int(i + np.searchsorted(duplicates, i)) for i in chosen] for kind, chosen in positions.items()}
    shifted["duplicate"] = [int(d + np.searchsorted(duplicates, d) + 1) for d in duplicates]
    return time_s, rows, shifted


def _outside(time_s: np.ndarray, intervals: Sequence[tuple[float, float]]) -> np.ndarray:
    """Mask of the (increasing) ``time_s`` [s] outside every [start, end) interval."""
    keep = np.ones(time_s.shape, dtype=bool)
    for a, b in intervals:
        keep[np.searchsorted(time_s, a):np.searchsorted(time_s, b)] = False
    return keep


def log_flight(record: FlightRecord, start_s: float, flight: FlightSettings, settings: LogSettings,
               gaps_s: Sequence[tuple[float, float]], rng: np.random.Generator) -> MissionLog:
    """The log of one flight: every `LOGGED_VARIABLES` entry sampled, stamped, gapped and spoiled.

    Parameters
    ----------
    record : FlightRecord
    start_s : float
        Mission start [s since 1970-01-01T00:00:00Z].
    flight : FlightSettings
        For the stream rates.
    settings : LogSettings
    gaps_s : sequence of (float, float)
        Logger dropouts [s after the start] (see `draw_gaps`).
    rng : numpy.random.Generator
    """
    stream_rate = {"fast": flight.fast_rate_hz, "slow": flight.slow_rate_hz}
    stream_rows = {"fast": record.fast.shape[1], "slow": record.slow.shape[1]}
    bases: dict[str, list[LoggedVariable]] = {}
    for variable in LOGGED_VARIABLES:
        group = variable.path.rpartition("/")[0] or "/"
        bases.setdefault(f"{group}@{settings.rates_hz[variable.path]:g} Hz", []).append(variable)
    defects: dict[str, dict[str, list[int]]] = {}
    variables: dict[str, tuple[np.ndarray, np.ndarray, str]] = {}
    for key, members in bases.items():
        stream, rate = members[0].stream, settings.rates_hz[members[0].path]
        every = stream_rate[stream] / rate
        if abs(every - round(every)) > 1e-9 or round(every) < 1 or any(m.stream != stream for m in members):
            raise ConfigError("synth settings", f"logging rate {rate} Hz of {key} does not divide the "
                              f"{stream} stream's {stream_rate[stream]} Hz")
        rows = np.arange(0, stream_rows[stream], int(round(every)))
        nominal = rows / stream_rate[stream]
        keep = _outside(nominal, gaps_s)
        rows, nominal = rows[keep], nominal[keep]
        stamps = rng.uniform(-settings.jitter_s, settings.jitter_s, size=nominal.shape)
        stamps += nominal
        stamps += start_s
        del nominal
        stamps, rows, defects[key] = _spoil_timestamps(stamps, rows, settings, rng)
        for variable in members:
            variables[variable.path] = (stamps, variable.values(record, rows, settings), variable.units)
    return MissionLog(variables, tuple(gaps_s), defects)


def iso_utc(time_s: float) -> str:
    """``2013-09-12T20:15:03.123Z`` for ``time_s`` [s since 1970-01-01T00:00:00Z], millisecond resolution."""
    stamp = datetime.fromtimestamp(round(time_s, 3), tz=timezone.utc)
    return stamp.strftime("%Y-%m-%dT%H:%M:%S.") + f"{stamp.microsecond // 1000:03d}Z"


@dataclass(frozen=True)
class SyslogLine:
    """One syslog line at ``time_s`` [s since 1970-01-01T00:00:00Z]."""

    time_s: float
    component: str
    level: str
    text: str

    def format(self) -> str:
        return f"{iso_utc(self.time_s)},{self.component} [{self.level}]: {self.text}"


def syslog_lines(mission_name: str, start_s: float, plan: FlightPlan, faults: Sequence[LabelledFault],
                 settings: SyslogSettings) -> list[SyslogLine]:
    """INFO lines for the mission's start, end and command changes, CRITICAL lines for detectable faults.

    A CRITICAL line is written ``delay_s`` after the labelled start of a fault whose kind has a message.
    """
    info = settings.info_component
    lines = [SyslogLine(start_s, info, "INFO", f"Started mission {mission_name}"),
             SyslogLine(start_s + plan.duration_s, info, "INFO", f"Mission {mission_name} completed")]
    lines += [SyslogLine(start_s + t, "SpeedControl", "INFO", f"speedCmd set to {v:.2f} m/s")
              for t, v in zip(plan.speed_change_s, plan.speed_values)]
    lines += [SyslogLine(start_s + t, "HorizontalControl", "INFO", f"headingCmd set to {math.degrees(v):.1f} deg")
              for t, v in zip(plan.heading_change_s, plan.heading_values)]
    for fault in faults:
        message = settings.critical.get(fault.fault.kind)
        if message is not None:
            when = min(fault.label_start_s + message.delay_s, fault.label_end_s)
            lines.append(SyslogLine(start_s + when, message.component, "CRITICAL", message.text))
    return sorted(lines, key=lambda line: line.time_s)


def write_syslog(path: str | Path, lines: Sequence[SyslogLine]) -> None:
    """Write syslog lines, atomically."""
    with atomic_path(path) as temporary:
        temporary.write_text("".join(line.format() + "\n" for line in lines), encoding="utf-8")
