"""The command line hands the calibration package typed, frozen settings, not its argparse
namespace: each field from the flag of its name, checked before any work."""
import argparse
import dataclasses

import pytest

from dembpm import cli
from dembpm.calibration import cli as ccli
from dembpm.errors import ParameterError


def test_spt_ensemble_gets_typed_settings_from_the_flags(monkeypatch):
    seen = []
    monkeypatch.setattr(ccli, "cmd_spt_ensemble", lambda s: seen.append(s) or 0)
    assert cli.main(["spt", "--ensemble", "3", "--preset", "HF-A", "--seed", "5", "--velocity", "0.02",
                     "--max-strain", "0.1", "--workers", "2", "--diameter-range", "2.0e-3", "2.5e-3",
                     "--out", "somewhere"]) == 0
    (s,) = seen
    assert isinstance(s, ccli.EnsembleSettings) and not isinstance(s, argparse.Namespace)
    assert (s.ensemble, s.preset, s.seed, s.velocity, s.max_strain, s.workers, s.out) == \
        (3, "HF-A", 5, 0.02, 0.1, 2, "somewhere")
    assert tuple(s.diameter_range) == (2.0e-3, 2.5e-3) and s.scheduler is None and s.store is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.seed = 6


def test_settings_take_only_their_fields_and_check_them():
    ns = argparse.Namespace(config="c.toml", out=None, workers=1, scheduler=None, stop_after=None, json=True,
                            func=print, debug=False, _argv=[])
    s = ccli.settings_from(ccli.StudySettings, ns)
    assert s == ccli.StudySettings("c.toml", workers=1, json=True)
    with pytest.raises(ParameterError, match="not both"):
        ccli.settings_from(ccli.StudySettings, argparse.Namespace(**{**vars(ns), "scheduler": "tcp://x:1"}))
    with pytest.raises(ParameterError, match=r"--workers -1 must be ≥ 0"):
        ccli.StudySettings("c.toml", workers=-1)
