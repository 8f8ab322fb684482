"""The Dagster code location: one `Definitions` object, ``defs``, loaded by ``workspace.yaml``.

The mission assets, resources, sensors and schedules arrive with the Dagster issue; until then the code
location loads and holds nothing, so ``dagster dev -w workspace.yaml`` already starts.
"""
import dagster as dg

defs = dg.Definitions()
