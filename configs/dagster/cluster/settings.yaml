# configs/dagster/settings.yaml for a cluster: point LRAUV_FDD_DAGSTER_SETTINGS at this file in the user-code
# image (the Helm values beside it do), or keep the default file and set the LRAUV_FDD_* variables instead.
data:
  folder: /data                      # scratch in the pod; nothing persistent is written here on a cluster
  env: LRAUV_FDD_DATA
archive:
  root: /archive                     # the archive volume (read-only PersistentVolumeClaim `lrauv-archive`)
  env: LRAUV_FDD_ARCHIVE
  layout: mbari
  layout_env: LRAUV_FDD_ARCHIVE_LAYOUT
store:
  root: s3://lrauv-fdd/assets        # the object store behind the IO manager (UPath: s3://, gs://, az://)
  env: LRAUV_FDD_STORE
vehicles:
  folder: "{configs}/vehicles"         # shipped in the image
  default: tethys
  env: LRAUV_FDD_VEHICLES
mlflow:
  tracking_uri: http://mlflow.lrauv-fdd.svc:5000   # the MLflow tracking server (LRAUV_FDD_MLFLOW_URI overrides)
  experiment: lrauv-fault-detection
  ui_port: 5000
  ui_port_env: LRAUV_FDD_MLFLOW_UI_PORT
dagster_home:
  folder: /opt/dagster/dagster_home  # the Helm chart mounts the instance's dagster.yaml here
  instance_config: "{configs}/dagster/cluster/dagster.yaml"
automation:
  sensor_interval_s: 300
  sensor_hash_budget_s: 30
  nightly_cron: "0 2 * * *"
  timezone: UTC
  pooled_interval_s: 600
  default_status: running            # a cluster runs its sensors and schedule from the first deployment
catalogue:
  owners: ["team:lrauv-fdd"]
  tags: {project: lrauv-fdd, platform: tethys-lrauv}
  float_digits: 4
  dagster_ui_port: 3000
executor:
  kind: in_process                   # one run pod per mission, its steps one after the other in it; or dask
  kind_env: LRAUV_FDD_EXECUTOR       # (the run pod sends its steps to a Dask cluster: README.md here)
  dask_scheduler: tcp://dask-scheduler.lrauv-fdd.svc:8786
  dask_scheduler_env: LRAUV_FDD_DASK_SCHEDULER
code_version: "1"
reference_table_3_4:
  simulated: {tpr: 0.9005, fpr: 0.0000, threshold: 0.6971, auc: 0.9908}
  empirical: {tpr: 0.7473, fpr: 0.0016, threshold: 0.0013, auc: 0.8371}
checks:
  heldout_gain_tolerance_deg: 0.0
