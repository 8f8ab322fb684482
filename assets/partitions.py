"""The one partitioning of the project: a mission (one raw log) per partition, added as logs arrive."""
import dagster as dg

MISSIONS = "missions"

missions = dg.DynamicPartitionsDefinition(name=MISSIONS)
