"""What the Dagster UI tells about every asset beside its lineage: owners and tags from the settings, the
column schema of every table with each column's meaning and unit, and a link to the code that computes it.

Applied when the definitions are built (`assets.definitions.defs`): the owners and tags are settings
(``catalogue`` in ``configs/dagster/settings.yaml``) and the training set's columns follow the classifier
settings, neither read at import time.
"""
from __future__ import annotations

import warnings
from typing import Sequence

import dagster as dg

from assets.metadata import column_schema
from assets.mission_assets import SIMULATED_COLUMNS
from assets.settings import DagsterSettings
from pipeline.archive import COLUMN_MEANINGS, CONTROL_UNITS, STATE_UNITS
from pipeline.classify.indicators import training_set_columns
from pipeline.classify.residuals import RESIDUAL_MEANINGS, RESIDUAL_UNITS
from pipeline.classify.settings import ClassifierSettings


def table_schemas(classifier: ClassifierSettings) -> dict[str, dg.TableSchema]:
    """The declared column schema of every table asset (a materialisation shows the one it wrote)."""
    return {
        "state_table": column_schema(STATE_UNITS, COLUMN_MEANINGS),
        "control_table": column_schema(CONTROL_UNITS, COLUMN_MEANINGS),
        "simulated_pitch": column_schema({c: RESIDUAL_UNITS[c] for c in SIMULATED_COLUMNS}, RESIDUAL_MEANINGS),
        "residuals": column_schema(RESIDUAL_UNITS, RESIDUAL_MEANINGS),
        # every indicator is a float, whatever its residual column (`pipeline.classify.indicators.indicator_values`)
        "training_set": column_schema(*training_set_columns(classifier), dict.fromkeys(classifier.indicators, "float64")),
    }


def described(assets: Sequence[dg.AssetsDefinition], settings: DagsterSettings,
              classifier: ClassifierSettings) -> list[dg.AssetsDefinition]:
    """``assets`` with the settings' owners and tags, their column schemas, and code references to the
    function that computes each."""
    schemas = table_schemas(classifier)

    def describe(spec: dg.AssetSpec) -> dg.AssetSpec:
        schema = schemas.get(spec.key.to_user_string())
        return spec.merge_attributes(owners=list(settings.owners), tags=dict(settings.asset_tags),
                                     metadata={"dagster/column_schema": schema} if schema else {})

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dg.BetaWarning)  # code references are "beta" in Dagster 1.13
        return list(dg.with_source_code_references(dg.map_asset_specs(describe, assets)))
