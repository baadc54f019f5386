"""Scoring a fitted model against a truth with the acceptance ``score.py`` (shared by
``acceptance.py`` and ``hard_cases.py``)."""
from __future__ import annotations

import importlib.util
import tempfile
from pathlib import Path

import yaml

import modaltool as mt


def default_acceptance_dir() -> Path:
    """``../shared/acceptance`` beside the repository."""
    return Path(__file__).resolve().parent.parent.parent / "shared" / "acceptance"


def load_score(adir: Path):
    """The acceptance ``score.py`` module of ``adir``."""
    spec = importlib.util.spec_from_file_location("score", Path(adir) / "score.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def score_model(score, truth: dict, model) -> tuple:
    """Write ``model`` as a report, score it against ``truth``: ``(result, meets_the_bar)``."""
    with tempfile.TemporaryDirectory() as tmp:
        rp = Path(tmp) / "r.yaml"
        mt.write_report(model, rp)
        res = score.score(truth, yaml.safe_load(rp.read_text()))
    ok = (res["missed"] == 0 and res["spurious"] == 0 and res["max_df"] is not None
          and res["max_df"] < 0.002 and res["max_dz"] < 0.05 and (res["max_dm"] or 0) < 0.05
          and (res["min_mac"] or 0) > 0.99)
    return res, ok
