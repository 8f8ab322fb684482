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

run_launcher:                        # the default launcher, plus a health check of its run workers (their pids),
  module: assets.run_health          # so that run monitoring fails a run whose worker was killed (kill -9, OOM)
  class: LocalRunLauncher

run_monitoring:                      # done by the daemon (`dagster dev` starts it); the main job, which runs
  enabled: true                      # without one, fails dead runs itself (assets/run_health.py)
  start_timeout_seconds: 180         # a run still STARTING after 3 min (its worker never came up) is failed
  cancel_timeout_seconds: 180        # a run still CANCELING after 3 min is marked canceled
  max_resume_run_attempts: 0         # the default launcher cannot resume a run: a dead worker fails its run
  poll_interval_seconds: 30
  free_slots_after_run_end_seconds: 30  # pool slots still held by a failed or killed run are freed 30 s after
                                        # it ended, so later calibration steps are not blocked for ever

telemetry:
  enabled: false

nux:
  enabled: false                     # no "join the community" dialog over the UI
