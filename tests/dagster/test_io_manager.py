"""The IO manager on a non-local fsspec filesystem (memory://), as an object store would be used."""
import dagster as dg
import pandas as pd
from upath import UPath

from conftest import all_assets, make_resources


def test_tables_go_to_and_come_back_from_a_memory_filesystem(archive_root, mission_ids, mlflow_uri):
    root = "memory://lrauv-fdd-tests/store"
    resources = make_resources(archive_root, root, mlflow_uri)
    mission = mission_ids[0]
    with dg.instance_for_test() as instance:
        instance.add_dynamic_partitions("missions", [mission])
        result = dg.materialize(all_assets(), instance=instance, resources=resources, partition_key=mission,
                                selection=dg.AssetSelection.assets("raw_log", "state_table", "control_table"))
        assert result.success
        state_path = UPath(root) / "state_table" / f"{mission}.parquet"
        assert state_path.exists() and (UPath(root) / "raw_log" / f"{mission}.json").exists()
        with state_path.open("rb") as handle:
            state = pd.read_parquet(handle)
        assert state.attrs["lrauv_fdd"]["mission_id"] == mission
        loaded = dg.Definitions(assets=all_assets(), resources=resources).load_asset_value(
            "state_table", partition_key=mission, instance=instance)
        pd.testing.assert_frame_equal(loaded, state)
    local = [p for p in UPath(root).rglob("*") if p.is_file()]
    assert {p.parent.name for p in local} == {"raw_log", "state_table", "control_table"}
