"""Mission synthesiser: closed-loop flights with hidden effects and faults, logged as LRAUV archives.

``synthesise_archive`` writes a whole archive from a definition (``configs/demo_archive.yaml``),
``synthesise_mission`` one mission; `pipeline.synth.flight.fly` is the compiled closed-loop flight.
"""
from pipeline.synth.archive import (
    ArchiveDefinition,
    MissionSpec,
    SynthesisedMission,
    SynthSettings,
    benchmark_mission,
    demo_definition_path,
    default_settings_path,
    load_archive_definition,
    load_synth_settings,
    replay_flight,
    synthesise_archive,
    synthesise_mission,
)
from pipeline.synth.faults import FAULT_KINDS, EffectsRequest, Fault, FaultRequest, LabelledFault
from pipeline.synth.flight import FlightPlan, FlightRecord, fly

__all__ = [
    "FAULT_KINDS", "ArchiveDefinition", "EffectsRequest", "Fault", "FaultRequest", "FlightPlan", "FlightRecord",
    "LabelledFault", "MissionSpec", "SynthSettings", "SynthesisedMission", "benchmark_mission",
    "default_settings_path", "demo_definition_path", "fly", "load_archive_definition", "load_synth_settings",
    "replay_flight", "synthesise_archive", "synthesise_mission",
]
