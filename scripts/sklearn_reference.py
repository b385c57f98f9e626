#!/usr/bin/env python3
"""Regenerates intent/tests/fixtures/sklearn_reference.json: random labels and scores (rounded
so that ties occur) with scikit-learn's roc_auc_score, f1_score(average="macro") and
balanced_accuracy_score, which `intent/tests/metrics.rs` compares against.

Usage: python scripts/sklearn_reference.py   (needs numpy and scikit-learn; e.g. the venv of
`scripts/setup --peer` plus `pip install scikit-learn`)"""
import json
import os

import numpy as np
import sklearn
from sklearn.metrics import balanced_accuracy_score, f1_score, roc_auc_score

rng = np.random.default_rng(20261213)
cases = []
for n, positive_rate, decimals in [(20, 0.3, 1), (200, 0.1, 2), (500, 0.5, 2), (1000, 0.3, 3), (57, 0.8, 1)]:
    labels = (rng.random(n) < positive_rate).astype(int)
    labels[0], labels[1] = 0, 1  # both classes present
    # Scores that carry some signal, rounded so that many ties occur.
    scores = np.round(np.clip(rng.normal(0.35 + 0.3 * labels, 0.25), 0, 1), decimals)
    tau = 0.5
    predictions = (scores >= tau).astype(int)
    cases.append({
        "labels": labels.tolist(),
        "scores": scores.tolist(),
        "tau": tau,
        "auroc": roc_auc_score(labels, scores),
        "macro_f1": f1_score(labels, predictions, average="macro", zero_division=0),
        "balanced_accuracy": balanced_accuracy_score(labels, predictions),
    })
out = os.path.join(os.path.dirname(__file__), "..", "intent", "tests", "fixtures", "sklearn_reference.json")
with open(out, "w") as f:
    json.dump({"generator": "scripts/sklearn_reference.py", "scikit_learn": sklearn.__version__, "cases": cases}, f)
print(f"wrote {len(cases)} cases with scikit-learn {sklearn.__version__} to {out}")
