"""One refit of the ``simulated`` classifier on a synthetic pooled training set, registered in a given store:
run as a process of its own by tests/classify/test_promotion_race.py, two at once.

    python tests/classify/promotion_racer.py SQLITE_URI INDICATOR FIGURES_DIR

The training set is the same in every process (fixed seed): four missions of 600 samples, one fault episode
each; ``abs_pitch_residual_deg`` separates faults well, ``abs_depth_rate_residual_m_s`` weakly, the others not.
"""
from __future__ import annotations

import dataclasses
import json
import sys
from types import MappingProxyType

import numpy as np
import pandas as pd

from pipeline.classify import evaluate_classifier, fit_classifier, load_classifier_settings, log_classifier

SEPARATION = {"abs_pitch_residual_deg": 2.5, "abs_depth_rate_residual_m_s": 0.8}


def synthetic_training(settings) -> pd.DataFrame:
    """Pooled samples of four missions: every configured indicator, the label columns."""
    rng = np.random.default_rng(20140305)
    parts = []
    for mission in range(4):
        n = 600
        fault = np.zeros(n, dtype=np.int64)
        fault[200 + 50 * mission: 320 + 50 * mission] = 1
        part = {name: rng.normal(size=n) + SEPARATION.get(name, 0.0) * fault for name in settings.indicators}
        part.update(mission=f"tethys_m{mission}", time=1.4e9 + 0.4 * np.arange(n), fault=fault,
                    fault_kind=np.where(fault == 1, "collision", ""), episode=np.where(fault == 1, mission, -1))
        parts.append(pd.DataFrame(part))
    return pd.concat(parts, ignore_index=True)


def refit(uri: str, indicator: str, figures_dir: str):
    """Fit, evaluate and register ``simulated`` on ``indicator`` alone; the `ClassifierRun`."""
    settings = load_classifier_settings()
    settings = dataclasses.replace(settings, indicator_sets=MappingProxyType(
        {**settings.indicator_sets, "simulated": (indicator,)}))
    training = synthetic_training(settings)
    fit, evaluation = fit_classifier(training, "simulated", settings), evaluate_classifier(training, "simulated", settings)
    print("fitted", flush=True)  # for a test that holds the registry until every racer is this far
    return log_classifier(fit, evaluation, tracking_uri=uri,
                          experiment="promotion-race", code_version="test", params={"indicator": indicator},
                          figures_dir=figures_dir, settings=settings)


if __name__ == "__main__":
    run = refit(*sys.argv[1:4])
    print(f"simulated on {sys.argv[2]}: LOMO AUC {run.auc:.4f}; version {run.version} {run.role_text()}")
    print(json.dumps(run.as_json()))
