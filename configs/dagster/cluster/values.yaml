# Helm values for the official chart (helm repo add dagster https://dagster-io.github.io/helm;
# helm upgrade --install lrauv-fdd dagster/dagster -n lrauv-fdd -f configs/dagster/cluster/values.yaml).
# The chart renders its own dagster.yaml from these values; configs/dagster/cluster/dagster.yaml is the same
# instance written out by hand (for plain machines and for review).
dagster-user-deployments:
  enabled: true
  deployments:
    - name: lrauv-fdd
      image: {repository: registry.example.org/lrauv-fdd, tag: "0.1.0", pullPolicy: IfNotPresent}
      # the same code location as `dagster dev -w workspace.yaml`, served over gRPC
      dagsterApiGrpcArgs: ["--module-name", "assets.definitions", "--working-directory", "/app"]
      port: 3030
      envConfigMaps: [{name: lrauv-fdd-env}]
      envSecrets: [{name: lrauv-fdd-object-store}]
      volumes: [{name: archive, persistentVolumeClaim: {claimName: lrauv-archive}}]
      volumeMounts: [{name: archive, mountPath: /archive, readOnly: true}]

runLauncher:
  type: K8sRunLauncher                # one Kubernetes Job (pod) per run; inside it the in-process executor
                                      # (or, with LRAUV_FDD_EXECUTOR=dask in env.yaml, a Dask cluster: README.md)
  config:
    k8sRunLauncher:
      envConfigMaps: [{name: lrauv-fdd-env}]
      envSecrets: [{name: lrauv-fdd-object-store}]
      volumes: [{name: archive, persistentVolumeClaim: {claimName: lrauv-archive}}]
      volumeMounts: [{name: archive, mountPath: /archive, readOnly: true}]
      runK8sConfig:
        containerConfig:
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {cpu: "2", memory: 8Gi}

postgresql:
  enabled: false                      # an existing (managed) Postgres holds runs, event logs and schedules
  postgresqlHost: postgres.lrauv-fdd.svc
  postgresqlUsername: dagster
  postgresqlDatabase: dagster
  postgresqlPassword: ""              # from the secret below
  postgresqlScheme: postgresql+psycopg2   # as storage.postgres.postgres_db.scheme in dagster.yaml beside this
                                          # file (SQLAlchemy 2.1 reads a bare postgresql:// as psycopg 3)
  service: {port: 5432}
generatePostgresqlPasswordSecret: false
global:
  postgresqlSecretName: dagster-postgresql-secret

dagsterDaemon:
  runCoordinator:
    enabled: true
    type: QueuedRunCoordinator
    config:
      queuedRunCoordinator:
        maxConcurrentRuns: 40
        tagConcurrencyLimits:
          - {key: dagster/backfill, limit: 32}
          - {key: lrauv/nightly, limit: 16}
  runMonitoring:
    enabled: true
    maxResumeRunAttempts: 0

# op pools (pool "calibration" on the calibration step), set once after install:
#   dagster instance concurrency set calibration 32
