"""A stand-in for the main job's parent process, run by tests/dagster/test_run_health.py: one pool worker
(`assets.main_job._pool`) whose task spawns a child as the multiprocess executor spawns a step, then waits.

    python tests/dagster/orphan_parent.py PIDS_FILE
"""
import multiprocessing
import os
import sys
import time
from pathlib import Path

from assets.main_job import _pool


def step() -> None:
    time.sleep(600)


def run(pids_file: str) -> None:
    child = multiprocessing.get_context("spawn").Process(target=step)
    child.start()
    Path(pids_file).write_text(f"{os.getpid()} {child.pid}")
    child.join()


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    from orphan_parent import run as importable_run

    with _pool(1) as pool:
        pool.submit(importable_run, sys.argv[1]).result()
