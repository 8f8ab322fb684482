"""A run that takes a ``calibration`` pool slot, run as a process of its own on the instance of ``DAGSTER_HOME``
by tests/dagster/test_run_health.py (which kills some of them with SIGKILL).

    python tests/dagster/slot_holder.py hold|finish READY_FILE

``hold`` writes READY_FILE once its step holds the slot, then waits for ever; ``finish`` returns at once. The
job is named ``mission_job``, as the per-mission job whose runs the pooled refit sensor waits for.
"""

import sys
import time
from pathlib import Path

import dagster as dg


class HoldConfig(dg.Config):
    mode: str
    ready_file: str


@dg.op(pool="calibration")
def hold_slot(config: HoldConfig) -> None:
    Path(config.ready_file).write_text("holding")
    while config.mode == "hold":
        time.sleep(1)


@dg.job(name="mission_job", executor_def=dg.in_process_executor)
def slot_job():
    hold_slot()


if __name__ == "__main__":
    mode, ready = sys.argv[1:3]
    with dg.DagsterInstance.get() as instance:
        result = slot_job.execute_in_process(
            instance=instance, run_config={"ops": {"hold_slot": {"config": {"mode": mode, "ready_file": ready}}}})
    sys.exit(0 if result.success else 1)
