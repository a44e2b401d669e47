"""One source of scenario defaults: the constructors, the command line and the TOML schema all take
theirs from dembpm.scenarios.defaults."""
import inspect

import pytest

from dembpm import cli
from dembpm.scenarios import MPT, SPT
from dembpm.scenarios import defaults as D
from dembpm.scenarios.config import KEYWORDS, SCHEMA, resolve, scenario_from

EXPECTED = {
    SPT: dict(preset=D.PRESET, seed=D.SEED, velocity=D.SPT_VELOCITY, max_strain=D.SPT_MAX_STRAIN, outputs=D.OUTPUTS,
              threads=D.THREADS, overlap_guard=D.OVERLAP_GUARD, drop=D.SPT_DROP, snapshots=D.SNAPSHOTS,
              crush_margin=D.SPT_CRUSH_MARGIN, stop_at_crush=D.SPT_STOP_AT_CRUSH),
    MPT: dict(preset=D.PRESET, seed=D.SEED, cylinder_diameter=D.MPT_CYLINDER_DIAMETER, height=D.MPT_HEIGHT,
              velocity=D.MPT_VELOCITY, displacement=D.MPT_DISPLACEMENT, threshold=None, threshold_stress=None,
              outputs=D.OUTPUTS, threads=D.THREADS, overlap_guard=D.OVERLAP_GUARD, snapshots=D.SNAPSHOTS),
}


@pytest.mark.parametrize("cls", [SPT, MPT])
def test_constructor_defaults(cls):
    sig = inspect.signature(cls.__init__)
    assert {k: sig.parameters[k].default for k in EXPECTED[cls]} == EXPECTED[cls]


def _parser_defaults(cmd):
    """The parsed arguments of ``dembpm CMD`` with no flags (parsing stops before any work)."""
    import argparse
    captured = {}
    real = argparse.ArgumentParser.parse_args

    def grab(self, args=None, namespace=None):
        ns = real(self, args, namespace)
        captured.update(vars(ns))
        raise SystemExit(0)
    argparse.ArgumentParser.parse_args = grab
    try:
        with pytest.raises(SystemExit):
            cli.main([cmd])
    finally:
        argparse.ArgumentParser.parse_args = real
    return captured


@pytest.mark.parametrize("cmd,cls,names", [
    ("spt", SPT, dict(preset="preset", seed="seed", velocity="velocity", max_strain="max_strain",
                      outputs="outputs", threads="threads", snapshots="snapshots", overlap_guard="overlap_guard")),
    ("mpt", MPT, dict(preset="preset", seed="seed", cylinder_diameter="cylinder_diameter", height="height",
                      velocity="velocity", displacement="displacement", threshold="threshold",
                      threshold_stress="threshold_stress", outputs="outputs", threads="threads", snapshots="snapshots",
                      overlap_guard="overlap_guard"))])
def test_cli_defaults_are_the_constructors(cmd, cls, names):
    got = _parser_defaults(cmd)
    sig = inspect.signature(cls.__init__)
    assert {k: got[a] for k, a in names.items()} == {k: sig.parameters[k].default for k in names}


@pytest.mark.parametrize("kind,cls", [("spt", SPT), ("mpt", MPT)])
def test_config_without_keys_gives_the_constructor_defaults(kind, cls, monkeypatch):
    """An empty [spt]/[mpt] section builds the scenario exactly as the bare constructor would."""
    seen = {}
    monkeypatch.setattr(cls, "__init__", lambda self, preset, **kw: seen.update(kw) or None)
    scenario_from(resolve({"scenario": {"kind": kind}}))
    assert seen == {}                         # nothing passed: the constructor's defaults apply
    assert set(KEYWORDS[kind]) == set(SCHEMA[kind])
    # the preset's fields set in [simulation] go to the preset, not to the constructor
    assert set(KEYWORDS["simulation"]) == set(SCHEMA["simulation"]) - {"mass_scaling", "contacts_between_bonded"}
