"""The archive sensor, the pooled-refit sensor and the nightly schedule, evaluated against real instances."""
from datetime import datetime, timezone

import dagster as dg
import pytest

from assets.definitions import defs as load_defs
from assets.resources import ArchiveResource
from conftest import START_S, synthesise
from pipeline.synth import FaultRequest


def tick(sensor_name: str, instance: dg.DagsterInstance, resources: dict | None = None, cursor: str | None = None):
    sensor = load_defs().resolve_sensor_def(sensor_name)
    context = dg.build_sensor_context(instance=instance, cursor=cursor, resources=resources,
                                      definitions=load_defs())
    # invoked directly: evaluate_tick would reject run requests for the partitions this very tick adds
    # (the daemon adds them first); a SkipReason comes back as a SensorResult without requests
    result = sensor(context)
    return result if isinstance(result, dg.SensorResult) else dg.SensorResult(skip_reason=result)


def apply(instance: dg.DagsterInstance, data) -> None:
    """What the daemon does with a tick's partition requests."""
    for request in data.dynamic_partitions_requests or []:
        instance.add_dynamic_partitions(request.partitions_def_name, list(request.partition_keys))


def test_a_new_log_adds_its_partition_and_one_run_then_nothing(tmp_path):
    archive = tmp_path / "archive"
    mission = synthesise(archive, "tethys", {}, FaultRequest("collision", start_s=600.0, duration_s=3.0, value=-20.0),
                         START_S + 1e6, seed=7, duration_s=1200.0)
    resources = {"archive": ArchiveResource(root=str(archive), layout="mbari")}
    with dg.instance_for_test() as instance:
        first = tick("archive_sensor", instance, resources)
        (add,) = first.dynamic_partitions_requests
        assert add.partitions_def_name == "missions" and list(add.partition_keys) == [mission]
        assert [(r.partition_key, r.run_key) for r in first.run_requests] == [(mission, mission)]
        apply(instance, first)
        second = tick("archive_sensor", instance, resources)
        assert not second.run_requests and not second.dynamic_partitions_requests
        assert "no new logs" in second.skip_reason.skip_message


def test_a_missing_archive_is_a_skip_naming_the_folder(tmp_path):
    with dg.instance_for_test() as instance:
        data = tick("archive_sensor", instance, {"archive": ArchiveResource(root=str(tmp_path / "nowhere"))})
    assert not data.run_requests and str(tmp_path / "nowhere") in data.skip_reason.skip_message


def test_nightly_schedule_targets_exactly_the_unmaterialised_missions(materialised, mission_ids, instance):
    registered_only = ["tethys_209901010000_209901010100", "daphne_209901010000_209901010100"]
    instance.add_dynamic_partitions("missions", registered_only)
    try:
        schedule = load_defs().resolve_schedule_def("nightly_schedule")
        context = dg.build_schedule_context(instance=instance, repository_def=load_defs().get_repository_def(), 
                                          scheduled_execution_time=datetime(2026, 12, 13, 2, tzinfo=timezone.utc))
        requests = schedule.evaluate_tick(context).run_requests
        assert sorted(r.partition_key for r in requests) == sorted(registered_only)
        assert all(r.run_key.startswith("nightly-") and r.partition_key in r.run_key for r in requests)
    finally:
        for key in registered_only:
            instance.delete_dynamic_partition("missions", key)


def test_pooled_refit_waits_for_residuals_and_fires_once(materialised, instance):
    first = tick("pooled_refit_sensor", instance)
    (request,) = first.run_requests
    assert request.run_key.startswith("pooled-")
    second = tick("pooled_refit_sensor", instance, cursor=first.cursor)
    assert not second.run_requests and "no new residuals" in second.skip_reason.skip_message


def test_pooled_refit_skips_before_any_residuals():
    with dg.instance_for_test() as instance:
        data = tick("pooled_refit_sensor", instance)
    assert not data.run_requests and "no residuals" in data.skip_reason.skip_message
