"""Mission synthesiser: closed-loop flights with hidden effects and faults, logged as LRAUV archives.

``synthesise_archive`` writes a whole archive from a definition (``configs/demo_archive.yaml``,
`pipeline.synth.definition`), ``synthesise_mission`` one mission (`pipeline.synth.mission`);
`pipeline.synth.flight.fly` is the compiled closed-loop flight and `pipeline.synth.settings` reads
``configs/synth.yaml``.
"""
from pipeline.synth.definition import (
    ArchiveDefinition,
    demo_definition_path,
    load_archive_definition,
    synthesise_archive,
)
from pipeline.synth.faults import FAULT_KINDS, EffectsRequest, Fault, FaultRequest, LabelledFault
from pipeline.synth.flight import FlightPlan, FlightRecord, fly
from pipeline.synth.mission import MissionSpec, SynthesisedMission, replay_flight, synthesise_mission
from pipeline.synth.settings import SynthSettings, default_settings_path, load_synth_settings

__all__ = [
    "FAULT_KINDS", "ArchiveDefinition", "EffectsRequest", "Fault", "FaultRequest", "FlightPlan", "FlightRecord",
    "LabelledFault", "MissionSpec", "SynthSettings", "SynthesisedMission", "default_settings_path",
    "demo_definition_path", "fly", "load_archive_definition", "load_synth_settings", "replay_flight",
    "synthesise_archive", "synthesise_mission",
]
