# Settings of the Dagster code location (assets/). Paths are relative to the working directory (the project
# folder for `dagster dev -w workspace.yaml` and the main job) unless absolute; `{data}` is the data folder,
# `{configs}` the settings folder shipped with the package. Each `env:` names the environment variable that overrides the value.
data:
  folder: data                       # the project's data folder (git-ignored)
  env: LRAUV_FDD_DATA
archive:
  root: "{data}/demo_archive"        # the mission archive the sensor watches and raw_log reads
  env: LRAUV_FDD_ARCHIVE
  layout: mbari                      # mbari (<vehicle>/missionlogs/<YYYY>/...) or flat (a folder of logs)
  layout_env: LRAUV_FDD_ARCHIVE_LAYOUT
store:
  root: "{data}/assets"              # IO manager root, any UPath URL (s3://bucket/lrauv, memory://x, a folder);
  env: LRAUV_FDD_STORE               # files are laid out as <asset>/<mission>.parquet
vehicles:
  folder: "{configs}/vehicles"       # <vehicle>.yaml per vehicle; a mission whose vehicle has none uses `default`
  default: tethys
  env: LRAUV_FDD_VEHICLES
mlflow:
  # Empty: the tracking URI and experiment of configs/classifiers.yaml (whose env override is LRAUV_FDD_MLFLOW_URI).
  tracking_uri: ""
  experiment: ""
  ui_port: 5000                      # for the printed `mlflow ui` command and the run links in the Dagster UI
  ui_port_env: LRAUV_FDD_MLFLOW_UI_PORT
dagster_home:
  folder: "{data}/dagster_home"      # persistent instance: run history, partitions, sensor cursors
  instance_config: "{configs}/dagster/dagster.yaml"   # copied to <DAGSTER_HOME>/dagster.yaml when absent
automation:
  sensor_interval_s: 60              # how often the archive sensor looks for new logs
  sensor_hash_budget_s: 30           # a tick stops checksumming changed logs after this long and goes on at the
                                     # next (Dagster times a sensor tick out after 60 s)
  nightly_cron: "0 2 * * *"          # the nightly schedule
  timezone: UTC
  pooled_interval_s: 120             # how often the pooled-refit sensor looks for new residuals
  default_status: stopped            # sensors and schedule after a fresh start: stopped or running (the UI's
                                     # toggles are kept in DAGSTER_HOME across restarts)
catalogue:                           # what the UIs show about the assets and runs
  owners: ["team:lrauv-fdd"]         # owners of every asset: team:<name> or an e-mail address
  tags: {project: lrauv-fdd, platform: tethys-lrauv}   # tags of every asset (each asset adds its `stage`)
  float_digits: 4                    # significant digits of the floats in the Dagster UI's metadata
  dagster_ui_port: 3000              # for the printed `dg dev` command and the Dagster run links on MLflow runs
executor:                            # how a run's steps are executed
  kind: in_process                   # in_process (a run's steps one after the other in its process), multiprocess
  kind_env: LRAUV_FDD_EXECUTOR       # (a process per step, forkserver) or dask (steps on a Dask cluster:
                                     # assets/dask_executor.py)
  dask_scheduler: ""                 # dask: the scheduler's address, tcp://host:8786; empty: a LocalCluster
  dask_scheduler_env: LRAUV_FDD_DASK_SCHEDULER  # of its own for each run (as many workers as cores)
code_version: "1"                    # recorded in every calibration file; bump when pipeline/ changes results
reference_table_3_4:                 # Raanan et al. 2014, Table 3.4: ROC optimal operating points
  simulated: {tpr: 0.9005, fpr: 0.0000, threshold: 0.6971, auc: 0.9908}
  empirical: {tpr: 0.7473, fpr: 0.0016, threshold: 0.0013, auc: 0.8371}
checks:
  heldout_gain_tolerance_deg: 0.0    # calibration check: held-out pitch RMSE may not rise by more than this [deg]
                                     # (the AUC check uses configs/classifiers.yaml mlflow.auc_tolerance)
