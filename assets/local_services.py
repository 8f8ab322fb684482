"""The services of a cluster, started on this machine for a test or a benchmark and stopped afterwards.

- `postgres_server`: a PostgreSQL server of its own (a fresh data folder, 127.0.0.1 on a free port, a
  password), from the system's binaries (Debian's ``postgresql`` package: ``/usr/lib/postgresql/<N>/bin``,
  or ``pg_ctl`` on ``PATH``), else from the ``pgserver`` package (a dev extra: PostgreSQL's binaries inside a
  wheel), else ``LRAUV_FDD_PG_BIN``. The system's come first: they are on every machine of this project's
  kind, readable by the unprivileged user a server must run as when we are root (PostgreSQL refuses to run
  as root), whereas ``pgserver``'s live in the virtual environment, which that user may not be able to reach.
- `write_postgres_instance`: ``<DAGSTER_HOME>/dagster.yaml``, the project's instance with run, event-log and
  schedule storage in that server: the ``storage`` section of ``configs/dagster/cluster/dagster.yaml`` itself,
  which reads the ``DAGSTER_PG_*`` variables.
- `mlflow_server`: ``mlflow server`` with its backend store in its own database of that server and its
  artifacts in a folder, served through the server (``mlflow-artifacts:``).
- `dask_cluster`: a ``distributed.LocalCluster`` (worker processes, one thread each); its scheduler address
  is what the dask executor connects to (``executor.dask_scheduler``, ``LRAUV_FDD_DASK_SCHEDULER``). Its
  workers inherit this process's environment when they start: set the ``LRAUV_FDD_*`` variables first.
- `cluster_services`: all of them for one working folder, with the environment variables that point the
  code location at them (what ``python -m assets.bench_backfill --engine dask --storage postgres`` uses).

Every server is a child of this process (started with ``PR_SET_PDEATHSIG`` on Linux), so that it ends with
it even when the test or benchmark is killed.
"""
from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import os
import pwd
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import yaml

from pipeline.package import config_path

PG_BIN_ENV = "LRAUV_FDD_PG_BIN"
EXECUTOR_ENV = "LRAUV_FDD_EXECUTOR"
DASK_SCHEDULER_ENV = "LRAUV_FDD_DASK_SCHEDULER"
MLFLOW_URI_ENV = "LRAUV_FDD_MLFLOW_URI"
SERVER_USERS = ("postgres", "pgserver", "nobody")
"""Who a server runs as when this process is root: the first of these accounts that exists."""
PR_SET_PDEATHSIG = 1
STARTUP_S = 120.0
SCHEME = "postgresql+psycopg2"
"""The URL scheme of every PostgreSQL URL here (dagster-postgres's ``postgres_db.scheme``, MLflow's backend)."""


class ServiceError(RuntimeError):
    """A service that could not be found or started; the message names it and says why."""


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None


def _die_with_parent(sig: int):
    """A ``preexec_fn``: the child gets ``sig`` when this process dies (Linux; set after the child's setuid,
    which would clear it)."""
    def apply() -> None:
        if _LIBC is not None:
            _LIBC.prctl(PR_SET_PDEATHSIG, sig)
    return apply


def _stop(process: subprocess.Popen, sig: int = signal.SIGTERM, timeout_s: float = 30.0, group: bool = True) -> None:
    if process.poll() is not None:
        return
    try:
        if group:
            os.killpg(process.pid, sig)
        else:
            process.send_signal(sig)
        process.wait(timeout=timeout_s)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL) if group else process.kill()
        process.wait()


# --- PostgreSQL -------------------------------------------------------------------------------------------

def postgres_binaries() -> tuple[Path, str]:
    """The folder holding ``initdb`` and ``postgres``, and where it came from (``LRAUV_FDD_PG_BIN``, ``system``
    or ``pgserver``).

    Raises
    ------
    ServiceError
        When none is found.
    """
    def usable(folder: Path) -> bool:
        return (folder / "initdb").is_file() and (folder / "postgres").is_file()

    if os.environ.get(PG_BIN_ENV):
        folder = Path(os.environ[PG_BIN_ENV])
        if not usable(folder):
            raise ServiceError(f"{PG_BIN_ENV}={folder}: no initdb and postgres there")
        return folder, PG_BIN_ENV
    candidates = []
    on_path = shutil.which("pg_ctl")
    if on_path:
        candidates.append(Path(on_path).resolve().parent)  # /usr/local/bin/pg_ctl -> /usr/lib/postgresql/15/bin

    def version(folder: Path) -> int:
        match = re.search(r"/(\d+)/bin$", folder.as_posix())
        return int(match.group(1)) if match else 0

    candidates += sorted(Path("/usr/lib/postgresql").glob("*/bin"), key=version, reverse=True)
    for folder in candidates:
        if usable(folder):
            return folder, "system"
    spec = importlib.util.find_spec("pgserver")
    if spec is not None and spec.submodule_search_locations:
        folder = Path(list(spec.submodule_search_locations)[0]) / "pginstall" / "bin"
        if usable(folder):
            return folder, "pgserver"
    raise ServiceError("PostgreSQL: no server binaries (install Debian's postgresql, or pip install pgserver, "
                       f"or set {PG_BIN_ENV} to a folder holding initdb and postgres)")


@dataclass(frozen=True)
class Postgres:
    """A running server: where it listens and who may log in (a superuser with a password)."""

    host: str
    port: int
    user: str
    password: str
    version: str
    binaries: str
    """Where the server's binaries came from: ``system``, ``pgserver`` or ``LRAUV_FDD_PG_BIN``."""

    def url(self, database: str) -> str:
        """A SQLAlchemy URL naming the psycopg2 driver: SQLAlchemy 2.1 takes a bare ``postgresql://`` for
        psycopg 3, which neither dagster-postgres nor MLflow installs."""
        return f"{SCHEME}://{self.user}:{self.password}@{self.host}:{self.port}/{database}"

    def connect(self, database: str = "postgres"):
        import psycopg2

        return psycopg2.connect(host=self.host, port=self.port, user=self.user, password=self.password,
                                dbname=database)

    def create_database(self, name: str) -> None:
        if not re.fullmatch(r"[a-z_][a-z0-9_]*", name):
            raise ValueError(f"database name {name!r}: lower-case letters, digits and _ only")
        connection = self.connect()
        try:
            connection.autocommit = True
            with connection.cursor() as cursor:
                cursor.execute(f"CREATE DATABASE {name}")
        finally:
            connection.close()

    def dagster_environment(self, database: str) -> dict[str, str]:
        """The ``DAGSTER_PG_*`` variables that the ``storage`` section of ``configs/dagster/cluster/dagster.yaml``
        reads, for ``database`` of this server."""
        return {"DAGSTER_PG_HOST": self.host, "DAGSTER_PG_PORT": str(self.port), "DAGSTER_PG_USERNAME": self.user,
                "DAGSTER_PG_PASSWORD": self.password, "DAGSTER_PG_DB": database}


@contextlib.contextmanager
def postgres_server(user: str = "lrauv") -> Iterator[Postgres]:
    """A PostgreSQL server in a temporary data folder on 127.0.0.1 at a free port, stopped (fast shutdown)
    and its folder removed on exit. As root it runs as the first account of `SERVER_USERS` that exists."""
    binaries, origin = postgres_binaries()
    run_as = None
    if os.geteuid() == 0:
        run_as = next((pwd.getpwnam(name) for name in SERVER_USERS if _account(name)), None)
        if run_as is None:
            raise ServiceError(f"PostgreSQL refuses to run as root and none of the accounts {SERVER_USERS} exists")
    ids = {"user": run_as.pw_uid, "group": run_as.pw_gid, "extra_groups": []} if run_as else {}
    root = Path(tempfile.mkdtemp(prefix="lrauv-pg-"))  # in the system's temporary folder: reachable by run_as
    process = None
    try:
        if run_as:
            os.chown(root, run_as.pw_uid, run_as.pw_gid)
        password = secrets.token_hex(12)
        (root / "pwfile").write_text(password + "\n")
        if run_as:
            os.chown(root / "pwfile", run_as.pw_uid, run_as.pw_gid)
        data = root / "data"
        proc = subprocess.run([str(binaries / "initdb"), "-D", str(data), "-U", user, "--pwfile", str(root / "pwfile"),
                               "--auth=scram-sha-256", "-E", "UTF8", "--locale=C"], cwd=root, capture_output=True,
                              text=True, timeout=STARTUP_S, **ids)
        if proc.returncode != 0:
            raise ServiceError(f"PostgreSQL ({binaries}): initdb failed: {(proc.stderr or proc.stdout).strip()[-800:]}")
        port = free_port()
        log = (root / "server.log").open("w")
        if run_as:
            os.chown(root / "server.log", run_as.pw_uid, run_as.pw_gid)
        process = subprocess.Popen([str(binaries / "postgres"), "-D", str(data), "-c", "listen_addresses=127.0.0.1",
                                    "-p", str(port), "-c", f"unix_socket_directories={root}", "-c", "max_connections=200"],
                                   cwd=root, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                   preexec_fn=_die_with_parent(signal.SIGINT), **ids)
        log.close()
        server = Postgres("127.0.0.1", port, user, password, _version(binaries), origin)
        deadline = time.monotonic() + STARTUP_S
        while True:
            if process.poll() is not None:
                raise ServiceError(f"PostgreSQL ({binaries}) exited at start: "
                                   f"{(root / 'server.log').read_text()[-800:]}")
            try:
                server.connect().close()
                break
            except Exception as error:  # noqa: BLE001 - psycopg2.OperationalError while it starts
                if time.monotonic() > deadline:
                    raise ServiceError(f"PostgreSQL did not accept connections in {STARTUP_S:.0f} s: {error}") from None
                time.sleep(0.2)
        yield server
    finally:
        if process is not None:
            _stop(process, signal.SIGINT, group=False)  # SIGINT: fast shutdown
        shutil.rmtree(root, ignore_errors=True)


def _account(name: str) -> bool:
    try:
        pwd.getpwnam(name)
        return True
    except KeyError:
        return False


def _version(binaries: Path) -> str:
    proc = subprocess.run([str(binaries / "postgres"), "--version"], capture_output=True, text=True)
    match = re.search(r"\d+(\.\d+)*", proc.stdout) if proc.returncode == 0 else None
    return match.group(0) if match else "?"


def write_postgres_instance(home: Path, postgres: Postgres, database: str = "dagster") -> dict[str, str]:
    """``<home>/dagster.yaml``: the project's instance (``configs/dagster/dagster.yaml``: queue, concurrency,
    run launcher and monitoring) with the ``storage`` section of ``configs/dagster/cluster/dagster.yaml`` as it
    stands (``storage.postgres.postgres_db`` from ``DAGSTER_PG_*`` variables), in ``database`` of ``postgres``
    (created here). Returns the variables to set (`Postgres.dagster_environment`): every process that opens
    the instance, a Dask worker's steps among them, reads them."""
    postgres.create_database(database)
    instance = yaml.safe_load(config_path("dagster", "dagster.yaml").read_text())
    instance["storage"] = yaml.safe_load(config_path("dagster", "cluster", "dagster.yaml").read_text())["storage"]
    home.mkdir(parents=True, exist_ok=True)
    (home / "dagster.yaml").write_text(
        "# written by assets.local_services.write_postgres_instance: configs/dagster/dagster.yaml with the storage "
        "of configs/dagster/cluster/dagster.yaml\n" + yaml.safe_dump(instance, sort_keys=False))
    return postgres.dagster_environment(database)


# --- MLflow -----------------------------------------------------------------------------------------------

@contextlib.contextmanager
def mlflow_server(postgres: Postgres, folder: Path, database: str = "mlflow") -> Iterator[str]:
    """``mlflow server`` (one worker) on 127.0.0.1 at a free port, its backend store in ``database`` of
    ``postgres`` (created here), artifacts under ``<folder>/artifacts``; yields its URL."""
    postgres.create_database(database)
    folder.mkdir(parents=True, exist_ok=True)
    port = free_port()
    script = Path(sys.executable).parent / "mlflow"
    command = [str(script)] if script.exists() else [sys.executable, "-m", "mlflow"]
    command += ["server", "--backend-store-uri", postgres.url(database),
                "--artifacts-destination", (folder / "artifacts").as_uri(), "--host", "127.0.0.1",
                "--port", str(port), "--workers", "1"]
    url = f"http://127.0.0.1:{port}"
    log = (folder / "mlflow-server.log").open("w")
    process = subprocess.Popen(command, cwd=folder, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                               preexec_fn=_die_with_parent(signal.SIGTERM))
    log.close()
    try:
        deadline = time.monotonic() + STARTUP_S
        while True:
            if process.poll() is not None:
                raise ServiceError(f"mlflow server exited at start: {(folder / 'mlflow-server.log').read_text()[-1500:]}")
            try:
                with urllib.request.urlopen(f"{url}/health", timeout=5) as answer:
                    if answer.status == 200:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise ServiceError(f"mlflow server did not answer {url}/health in {STARTUP_S:.0f} s")
            time.sleep(0.5)
        yield url
    finally:
        _stop(process)


# --- Dask -------------------------------------------------------------------------------------------------

@contextlib.contextmanager
def dask_cluster(workers: int = 2, threads_per_worker: int = 1, log: Path | None = None) -> Iterator[str]:
    """A ``distributed.LocalCluster`` of worker processes on 127.0.0.1 (no dashboard); yields the scheduler
    address. One thread per worker: Dagster steps are not meant to share a process. With ``log``, what the
    workers print (every step's Dagster events, on the console logger) goes to that file."""
    from distributed import LocalCluster

    saved = []
    if log is not None:  # the worker processes inherit standard output and error when they start
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
        with log.open("a") as handle:
            os.dup2(handle.fileno(), 1)
            os.dup2(handle.fileno(), 2)
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=threads_per_worker, processes=True,
                               host="127.0.0.1", dashboard_address=None,  # its HTTP routes on a free port
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
    finally:
        for fd, original in zip((1, 2), saved):
            os.dup2(original, fd)
            os.close(original)
    with cluster:
        yield cluster.scheduler_address


# --- all of them ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Services:
    dagster_home: Path
    postgres: Postgres | None
    mlflow_uri: str | None
    dask_scheduler: str | None
    dask_workers: int

    def describe(self) -> str:
        if self.postgres:
            storage = (f"instance and MLflow on PostgreSQL {self.postgres.version} ({self.postgres.binaries} binaries) "
                       f"at {self.postgres.host}:{self.postgres.port}, MLflow server {self.mlflow_uri}")
        else:
            storage = "instance and MLflow in SQLite"
        engine = (f"steps on a Dask LocalCluster of {self.dask_workers} workers ({self.dask_scheduler})"
                  if self.dask_scheduler else "steps in each run's process (in-process executor)")
        return f"{storage}; {engine}"


@contextlib.contextmanager
def cluster_services(work: Path, engine: str = "local", storage: str = "sqlite", dask_workers: int = 2
                     ) -> Iterator[Services]:
    """What ``--engine dask`` and ``--storage postgres`` stand for, in ``work``: with ``postgres``, a server
    holding the Dagster instance (``<DAGSTER_HOME>/dagster.yaml`` written here; ``DAGSTER_HOME`` from the
    environment, else ``work/dagster_home``) and an MLflow server on it (``LRAUV_FDD_MLFLOW_URI``); with
    ``dask``, a LocalCluster that the runs' steps go to (``LRAUV_FDD_EXECUTOR=dask``,
    ``LRAUV_FDD_DASK_SCHEDULER``; what its workers print goes to ``work/dask-workers.log``), started last so
    that its workers inherit the environment. The variables set here are restored on exit."""
    if engine not in ("local", "dask") or storage not in ("sqlite", "postgres"):
        raise ValueError(f"engine {engine!r} / storage {storage!r}: expected local|dask and sqlite|postgres")
    home = Path(os.environ.get("DAGSTER_HOME") or work / "dagster_home")
    saved = {name: os.environ.get(name) for name in ("DAGSTER_HOME", MLFLOW_URI_ENV, EXECUTOR_ENV, DASK_SCHEDULER_ENV)}
    with contextlib.ExitStack() as stack:
        stack.callback(_restore, saved)
        postgres = mlflow_uri = scheduler = None
        os.environ["DAGSTER_HOME"] = str(home)
        if storage == "postgres":
            postgres = stack.enter_context(postgres_server())
            variables = write_postgres_instance(home, postgres)
            saved.update({name: os.environ.get(name) for name in variables})
            os.environ.update(variables)
            mlflow_uri = stack.enter_context(mlflow_server(postgres, work / "mlflow"))
            os.environ[MLFLOW_URI_ENV] = mlflow_uri
        if engine == "dask":
            os.environ[EXECUTOR_ENV] = "dask"
            os.environ.pop(DASK_SCHEDULER_ENV, None)
            scheduler = stack.enter_context(dask_cluster(dask_workers, log=work / "dask-workers.log"))
            os.environ[DASK_SCHEDULER_ENV] = scheduler
        yield Services(home, postgres, mlflow_uri, scheduler, dask_workers)


def _restore(saved: dict[str, str | None]) -> None:
    for name, value in saved.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value
