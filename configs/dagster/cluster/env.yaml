# The environment of the code location, of every run pod and of the Dask workers
# (kubectl apply -f configs/dagster/cluster/env.yaml).
apiVersion: v1
kind: ConfigMap
metadata: {name: lrauv-fdd-env, namespace: lrauv-fdd}
data:
  LRAUV_FDD_DAGSTER_SETTINGS: /app/configs/dagster/cluster/settings.yaml
  LRAUV_FDD_STORE: s3://lrauv-fdd/assets             # the IO manager's UPath root
  LRAUV_FDD_ARCHIVE: /archive
  LRAUV_FDD_MLFLOW_URI: http://mlflow.lrauv-fdd.svc:5000
  LRAUV_FDD_EXECUTOR: in_process                     # or dask: steps on a Dask cluster (README.md here)
  LRAUV_FDD_DASK_SCHEDULER: tcp://dask-scheduler.lrauv-fdd.svc:8786
---
apiVersion: v1
kind: Secret
metadata: {name: lrauv-fdd-object-store, namespace: lrauv-fdd}
type: Opaque
stringData:                                          # or workload identity / IRSA instead of keys
  AWS_ACCESS_KEY_ID: change-me
  AWS_SECRET_ACCESS_KEY: change-me
