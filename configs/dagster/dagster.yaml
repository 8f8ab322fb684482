# The local, persistent Dagster instance: copied to $DAGSTER_HOME/dagster.yaml (data/dagster_home by default)
# by `python3 tasks.py demo` (assets/main_job.py) when absent. Storage is SQLite under $DAGSTER_HOME, so run
# history, mission partitions, sensor cursors and schedule state survive restarts.
# For a cluster see configs/dagster/cluster/ (Postgres, object store, Kubernetes).
# storage: none given, so SQLite files under $DAGSTER_HOME (a relative base_dir would be relative to the cwd)

run_coordinator:                     # runs from the UI, sensors, the schedule and backfills wait in a queue
  module: dagster.core.run_coordinator
  class: QueuedRunCoordinator

concurrency:
  runs:
    max_concurrent_runs: 3           # two cores: a backfill takes two, one is left for a run started by hand
    tag_concurrency_limits:
      - key: dagster/backfill        # every run of a backfill carries this tag
        limit: 2
  pools:
    default_limit: 2                 # the calibration step runs in pool "calibration": at most two at once,
                                     # whatever the number of runs (calibration is the CPU-heavy step)

run_monitoring:
  enabled: true

telemetry:
  enabled: false

nux:
  enabled: false                     # no "join the community" dialog over the UI
