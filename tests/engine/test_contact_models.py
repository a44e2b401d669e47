"""The contact-model registry: a model of one's own, in a module outside dembpm, reaches the
laws, the pair table, the parameter checks and the time-step advisor, and runs through the CPU
kernels and the CUDA kernels (simulator) with no other edit (its own process:
``toy_model_check.py``); a registration that could not work is refused."""
import json
import os
import subprocess
import sys

import pytest

from dembpm.physics.contact import (CONTACT_MODELS, ContactModel, contact_force, hertz_row, hooke_energy,
                                    hooke_normal, register_contact_model)

SCRIPT = os.path.join(os.path.dirname(__file__), "toy_model_check.py")
KN = 2e3


def _check(tmp_path, mode):
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
    out = subprocess.run([sys.executable, SCRIPT, str(tmp_path), mode], env=env, capture_output=True, text=True,
                         timeout=1200)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_model_of_ones_own_reaches_laws_table_checks_and_advisor(tmp_path):
    r = _check(tmp_path, "quick")
    assert r["cache_dir_keyed"]                                  # its source keys the kernel cache
    assert r["row_model"] == 7 and r["row_k"] == KN              # its id and its own coefficient slot
    assert r["force"] == [0.0, 0.0, r["force_law"]] and r["fel"] == -r["force_law"]   # its law, no dashpot
    assert r["energy"] == r["energy_law"]
    assert "normal_stiffness (N/m) is required by the toy-elastic model" in r["missing"]
    assert "tangential_stiffness (N/m) applies to the hooke model only, not to 'toy-elastic'" in r["foreign"]
    assert r["advice"] == {"toy-elastic": 10 * r["dt_rule"]} and r["dt"] == r["dt_rule"]    # its time-step rule
    assert "before the first compiled call" in r["late"]


@pytest.mark.slow
def test_a_model_of_ones_own_runs_on_cpu_and_cuda_alike(tmp_path):
    """Compiles every kernel anew (the cache is keyed by the model's source): ~100 s."""
    r = _check(tmp_path, "run")
    for be in ("cpu", "cuda"):
        assert r[be]["overlap"] > 0
        assert r[be]["contact_energy"] == pytest.approx(r[be]["energy_law"], rel=1e-12)
        assert r[be]["rebound"] == pytest.approx(1.0, abs=3e-3)   # elastic, whatever the restitution (0.3)
    assert r["bitwise"]


def _toy(**kw):
    args = dict(name="toy", id=9, normal=hooke_normal, energy=hooke_energy, coefficients=lambda p, e, g: (1.0,),
                critical_time=lambda ks, m, t: 1.0)
    args.update(kw)
    return ContactModel(**args)


@pytest.mark.parametrize("change, message", [
    (dict(name="hooke"), "the name must be a new"),
    (dict(id=1), "the id must be a new integer"),
    (dict(id=-1), "the id must be a new integer"),
    (dict(normal=lambda *a: (0.0, 0.0, 0.0, 0.0)), "normal must be a dembpm._jit.helper"),
    (dict(coefficient_names=("a", "b", "c", "d", "e")), "at most 4 coefficients"),
])
def test_registration_refuses_what_could_not_work(change, message):
    before = dict(CONTACT_MODELS)
    with pytest.raises(ValueError, match=message):
        register_contact_model(_toy(**change))
    assert CONTACT_MODELS == before


def test_registration_after_a_compiled_call_is_refused():
    contact_force(0.0, 0.0, 1.0, 1e-6, 1e-3, 1e-3, 5e-4, 1e-6, *(0.0,) * 15, hertz_row(1e8, 4e7, 0.0, 0.5, 0.0), 1e-7)
    with pytest.raises(ValueError, match="before the first compiled call of the process"):
        register_contact_model(_toy())
    assert "toy" not in CONTACT_MODELS
