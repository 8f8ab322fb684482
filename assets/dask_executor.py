"""Steps on a Dask cluster: dagster-dask's executor, with each step's Dask task named after its run.

dagster-dask 0.29.27 names the Dask task of a step ``<job>.<step>`` (dagster issue #21418, closed unfixed).
Dask takes a task submitted under a key it already holds for that task: when two runs of one job go to
the same scheduler at once (two missions of a backfill), the second run's steps are never executed, they
return the first run's events, and the second run is marked a success with nothing materialised for its
partition (reproduced here: ``tests/dagster/test_cluster.py`` runs two missions at once). Here the key is
``<job>.<step>.<run id>``; everything else is upstream's (`dagster_dask.executor.DaskExecutor.execute`, the
same configuration, the same function run on the worker), but for one more fix: the arguments of a step
reach Dask inside one opaque object. ``Client.submit`` takes every tuple among its arguments apart
(``dask._task_spec.parse_input``, dask 2024.12 and later), and a ``DagsterRun`` is a tuple whose
``run_op_concurrency`` is a Dagster ``@record`` that refuses iteration: upstream's executor fails every run
of a job with an op in a pool (``mission_job``: ``calibration``) with ``Iteration is not allowed on
`@record` RunOpConcurrency`` before any step starts.

What a Dask worker needs: the project importable (``pip install`` of this package in the worker's image or
environment), the ``LRAUV_FDD_*`` variables of the code location (the resources read them when the run's
job is rebuilt on the worker), ``DAGSTER_HOME`` or the instance's storage reachable (each step opens the
run's instance from its reference: Postgres for many machines), and the IO manager's store shared
(``LRAUV_FDD_STORE``: a shared folder on one machine, an object store on many). Op pools (the
``calibration`` pool) are not enforced by this executor, as by upstream's: the workers' count and threads
bound how many steps run at once.
"""
from __future__ import annotations

from typing import Any

import dagster as dg
import dask.distributed
from dagster import DagsterEvent
from dagster_dask.executor import DaskExecutor, get_dask_resource_requirements, query_on_dask_worker
from dask.sizeof import sizeof


@sizeof.register(DagsterEvent)
def _sizeof_event(event: DagsterEvent) -> int:
    """Dask sizes a step's result (its events) by iterating it, which a Dagster record refuses (a warning
    per step): an event is small."""
    return 1024


class StepCall:
    """One step's call on a worker: ``query_on_dask_worker(dependencies, *arguments)``, its arguments kept
    out of Dask's reach (see the module's docstring); ``dependencies`` (the upstream steps' futures) is the
    only argument Dask sees, so that it orders the steps."""

    def __init__(self, *arguments: Any) -> None:
        self.arguments = arguments

    def __call__(self, dependencies: list) -> Any:
        return query_on_dask_worker(dependencies, *self.arguments)


class RunKeyedDaskExecutor(DaskExecutor):
    """`DaskExecutor` whose task keys carry the run id."""

    def execute(self, plan_context, execution_plan) -> Any:
        # private to Dagster, as in upstream's executor: wait with Dagster's interrupt handling
        from dagster._core.errors import raise_execution_interrupts
        from dagster._utils import iterate_with_context

        if not plan_context.instance.is_persistent:
            raise dg.DagsterInvariantViolationError("Dask execution requires a persistent DagsterInstance")
        job_name, run_id = plan_context.job_name, plan_context.dagster_run.run_id
        if self.cluster_type == "existing":
            cluster = self.cluster_configuration["address"]
        elif self.cluster_type == "local":
            from dask.distributed import LocalCluster

            cluster = LocalCluster(**self.build_dict(job_name))
        else:
            raise dg.DagsterInvariantViolationError(
                f"dask executor: cluster {self.cluster_type!r}: only 'existing' and 'local' are supported here")
        with dask.distributed.Client(cluster) as client:
            futures, by_step = [], {}
            for level in execution_plan.get_steps_to_execute_by_level():
                for step in level:
                    dependencies = [by_step[key] for step_input in step.step_inputs
                                    for key in step_input.dependency_keys]
                    call = StepCall(plan_context.reconstructable_job, plan_context.dagster_run,
                                    plan_context.run_config, [step.key], plan_context.instance.get_ref(),
                                    execution_plan.known_state)
                    future = client.submit(call, dependencies, key=f"{job_name}.{step.key}.{run_id}",
                                           resources=get_dask_resource_requirements(step.tags))
                    futures.append(future)
                    by_step[step.key] = future
            completed = dask.distributed.as_completed(futures, with_results=True)
            for _future, events in iterate_with_context(raise_execution_interrupts, completed):
                for event in events:
                    yield event


@dg.executor(
    name="dask",
    requirements=dg.multiple_process_executor_requirements(),
    config_schema={"cluster": dg.Field(dg.Selector({
        "existing": dg.Field({"address": dg.StringSource}, description="The address of a running scheduler."),
        "local": dg.Field(dg.Permissive(), is_required=False,
                          description="distributed.LocalCluster arguments: a cluster of this run's own."),
    }))},
)
def dask_executor(init_context) -> RunKeyedDaskExecutor:
    """``cluster: {existing: {address: tcp://host:8786}}`` or ``cluster: {local: {n_workers: 2}}``, as
    dagster-dask's ``dask_executor``."""
    ((cluster_type, configuration),) = init_context.executor_config["cluster"].items()
    return RunKeyedDaskExecutor(cluster_type, configuration)


def executor_config(scheduler_address: str, local_workers: int) -> dict:
    """The executor's configuration: the scheduler at ``scheduler_address``, else a LocalCluster per run."""
    if scheduler_address:
        return {"cluster": {"existing": {"address": scheduler_address}}}
    return {"cluster": {"local": {"n_workers": local_workers, "threads_per_worker": 1, "dashboard_address": None}}}
