# The Dagster instance on a Kubernetes cluster: the same code location (assets.definitions), but
#   - run, event-log and schedule storage in Postgres (dagster-postgres),
#   - every run in its own Kubernetes Job (dagster-k8s K8sRunLauncher); inside a run the in-process
#     executor runs the steps one after the other (a mission is a short chain of steps: one pod per run, not per step),
#     or, with LRAUV_FDD_EXECUTOR=dask, the run's steps go to a Dask cluster (README.md beside this file),
#   - the queue and pools keep a backfill of thousands of missions from starving everything else.
# The Helm chart (values.yaml beside this file) writes this file into the instance's ConfigMap; it is also
# valid as $DAGSTER_HOME/dagster.yaml for `dagster-webserver`/`dagster-daemon` on plain machines.
storage:                              # run, event-log and schedule storage; this section is what
  postgres:                           # tests/dagster/test_cluster.py runs against a real PostgreSQL server
    postgres_db:
      hostname: {env: DAGSTER_PG_HOST}
      port: {env: DAGSTER_PG_PORT}    # 5432 on a managed server
      username: {env: DAGSTER_PG_USERNAME}
      password: {env: DAGSTER_PG_PASSWORD}
      db_name: {env: DAGSTER_PG_DB}
      scheme: postgresql+psycopg2     # SQLAlchemy 2.1 reads a bare postgresql:// as psycopg 3, which is not
                                      # installed (dagster-postgres brings psycopg2): "No module named 'psycopg'"

run_launcher:
  module: dagster_k8s
  class: K8sRunLauncher
  config:
    job_namespace: {env: DAGSTER_K8S_NAMESPACE}
    service_account_name: dagster
    image_pull_policy: IfNotPresent
    load_incluster_config: true
    env_config_maps: [lrauv-fdd-env]       # LRAUV_FDD_STORE (s3://...), LRAUV_FDD_ARCHIVE, LRAUV_FDD_MLFLOW_URI
    env_secrets: [lrauv-fdd-object-store]  # AWS_ACCESS_KEY_ID / AWS_SECRET_ACCESS_KEY (or workload identity)
    run_k8s_config:
      container_config:
        resources:
          requests: {cpu: "2", memory: 4Gi}   # a 3-week mission's tables and calibration fit in 4 GiB
          limits: {cpu: "2", memory: 8Gi}
    volume_mounts:
      - {name: archive, mountPath: /archive, readOnly: true}
    volumes:
      - {name: archive, persistentVolumeClaim: {claimName: lrauv-archive}}

run_coordinator:
  module: dagster.core.run_coordinator
  class: QueuedRunCoordinator

concurrency:
  runs:
    max_concurrent_runs: 40           # cluster-wide
    tag_concurrency_limits:
      - key: dagster/backfill         # all backfills together take at most 32 run pods ...
        limit: 32
      - key: lrauv/nightly            # ... and the nightly schedule's runs at most 16
        limit: 16
  pools:
    default_limit: 32                 # pool "calibration": CPU-heavy steps across all runs

run_monitoring:
  enabled: true
  max_resume_run_attempts: 0          # a lost pod fails the run; the sensor/schedule/backfill retries it
  poll_interval_seconds: 60
  start_timeout_seconds: 600          # a pod that never starts (no node, image pull) fails its run
  cancel_timeout_seconds: 300
  free_slots_after_run_end_seconds: 60  # pool slots held by a failed or killed run are freed

run_retries:
  enabled: true
  max_retries: 1

compute_logs:
  module: dagster_aws.s3.compute_log_manager
  class: S3ComputeLogManager
  config:
    bucket: {env: LRAUV_FDD_LOG_BUCKET}
    prefix: dagster/compute-logs

telemetry:
  enabled: false
