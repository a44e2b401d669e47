"""The CUDA backend (every kernel, under Numba's CUDA simulator) against the CPU backend on tiny
systems.  The simulator runs IEEE doubles like the CPU (no FMA contraction), and both backends
sum each particle's loads in one order (the same gather_loads, whatever the blocks), so the
runs agree bit for bit.  The cases run in two child processes (the simulator must be switched
on before numba.cuda is imported), side by side."""
import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("numba.cuda")

from dembpm.engine import Particles, Simulation  # noqa: E402
from dembpm.errors import ParameterError  # noqa: E402

from factories import materials  # noqa: E402

SCRIPT = os.path.join(os.path.dirname(__file__), "cuda_backend_check.py")
GROUPS = (("granule", "unstable", "one_bond", "removal", "through_wall"), ("blocks", "two_spheres", "walls_hooke", "checkpoint"),
          ("batch",))
SLOW_GROUPS = (("executor",),)          # the calibration round (slow: marked, run with -m slow)
STATE = ("position", "velocity", "angular_velocity", "force", "torque")


SPT = ["spt", "--preset", "LF", "--velocity", "1.0", "--max-strain", "0.05", "--outputs", "10", "--snapshots", "2",
       "--json"]


@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory):
    """``dembpm agglomerate`` a 1 mm LF granule, then ``dembpm spt`` on it with each backend."""
    d = tmp_path_factory.mktemp("cuda_cli")
    subprocess.run([sys.executable, "-m", "dembpm.cli", "agglomerate", "--preset", "LF", "--diameter", "1.0e-3",
                    "--save", str(d / "g.npz")], check=True, capture_output=True, timeout=600)
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
    procs = {be: subprocess.Popen([sys.executable, "-m", "dembpm.cli", *SPT, "--granule", str(d / "g.npz"),
                                   "--backend", be, "--out", str(d / be)], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for be in ("cpu", "cuda")}
    return d, procs


def _run_cases(groups):
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
    procs = [subprocess.Popen([sys.executable, SCRIPT, *g], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for g in groups]
    out = {}
    for p in procs:
        stdout, stderr = p.communicate(timeout=1200)
        assert p.returncode == 0, stderr[-3000:]
        for line in stdout.strip().splitlines():
            d = json.loads(line)
            out[d.pop("case")] = d
    return out


@pytest.fixture(scope="module")
def cases():
    return _run_cases(GROUPS)


@pytest.fixture(scope="module")
def slow_cases():
    return _run_cases(SLOW_GROUPS)


def assert_bitwise(r):
    for k in STATE:
        assert r[k][0], (k, r[k])
    assert r["bond_state"] and r["log"] and r["wall_force"][0], r
    assert r["outputs"][0] == r["outputs"][1] and r["outputs"][2], r["outputs"]
    assert r["rebuilds"][0] == r["rebuilds"][1] and r["entries"][0] == r["entries"][1]


def test_two_sphere_impact_bitwise(cases):
    r = cases["two_spheres"]
    assert_bitwise(r)
    assert r["contacts"] == [1, 1]


def test_one_bond_bitwise(cases):
    assert_bitwise(cases["one_bond"])


def test_bonded_granule_between_plates_bitwise(cases):
    """41 spheres, 190 micro-cracking bonds, a moving punch: contacts, walls, breaks (the log),
    neighbour rebuilds on the device with the buffers grown from nothing."""
    r = cases["granule"]
    assert_bitwise(r)
    assert r["broken"][0] == r["broken"][1] >= 10
    assert r["rebuilds"][0] >= 5
    assert r["device_bytes"]["total"] > 0


def test_hooke_wall_rolling_bitwise(cases):
    r = cases["walls_hooke"]
    assert_bitwise(r)
    assert r["contacts"][0] >= 1


def test_several_blocks_bitwise_and_repeat_bitwise(cases):
    r = cases["blocks"]
    assert r["blocks"] >= 3, r["blocks"]
    assert_bitwise(r)
    assert r["log"] and r["broken"][0] == r["broken"][1]
    assert r["rebuilds"][0] == r["rebuilds"][1] and r["entries"][0] == r["entries"][1]
    assert r["repeat_bitwise"]                       # the same run twice: the same bits


def test_batch_of_three_equals_each_run_alone(cases):
    """Three granules (other seeds, punch speeds, breakage strains) in one set of launches, to
    different end steps: each member ends as its run alone on the CPU (here bit for bit: one
    block each); outputs at the shared interval and at each member's own end."""
    r = cases["batch"]
    assert r["steps"] == [70, 40, 50]
    for m in r["members"]:
        for k in STATE:
            assert m[k][0], (k, m[k])
        assert m["bond_state"] and m["log"] and m["wall_force"][0] and m["outputs"][2], m
        assert m["outputs"][0] == m["outputs"][1]
    assert sum(m["broken"][0] for m in r["members"]) > 0
    rec = [tuple(x) for x in r["records"]]
    assert rec.count((2, 50)) == 1 and (1, 40) in rec and (0, 70) in rec
    assert [s for k, s in rec if k == 1] == [20, 40]
    assert [s for k, s in rec if k == 0] == [20, 40, 60, 70]          # the interval's, then its own end


@pytest.mark.slow
def test_calibration_round_as_one_batch(slow_cases):
    """The evaluator hands a round of three SPT evaluations to the batching executor, which runs
    them as one batch on the device: the records equal those of the serial CPU executor."""
    r = slow_cases["executor"]
    assert r["batches"] == [[3, "cuda"]]
    assert r["status"] == ["ok"] * 3 and all(r["curves_equal"]) and all(r["summary_equal"])
    assert r["points"] >= 10 and r["steps"] >= 50


def test_instability_reported_as_on_the_cpu(cases):
    errors = cases["unstable"]["errors"]
    assert len(errors) == 4 and all(e is not None for e in errors)
    cpu = [e[1:] for e in errors if e[0] == "cpu"]
    gpu = [e[1:] for e in errors if e[0] == "cuda"]
    assert cpu == gpu
    assert "left the domain" in cpu[0][0] and "overlap" in cpu[1][0]


def test_spheres_pushed_through_a_wall_as_on_the_cpu(cases):
    r = cases["through_wall"]
    assert_bitwise(r)
    assert r["through"] == [2, 2] and r["removed"] == [2, 2]
    assert r["through_series"][0] == r["through_series"][1] and r["through_series"][0][0] == 0


def test_removal_as_on_the_cpu(cases):
    r = cases["removal"]
    assert_bitwise(r)
    assert r["removed"] == [1, 1]
    assert r["removed_ke"][0] == r["removed_ke"][1] > 0


def test_checkpoint_resume_bitwise(cases):
    r = cases["checkpoint"]
    assert_bitwise(r)
    assert r["backend"] == "cuda"


@pytest.mark.slow
def test_spt_results_pipeline_unchanged_with_cuda(cli_runs):
    """``dembpm spt --backend cuda`` (simulator) writes the CPU run's results: the same series,
    break log and summary bit for bit (a 41-sphere granule: one block), the backend recorded."""
    d, procs = cli_runs
    summaries = {}
    for be, p in procs.items():
        stdout, stderr = p.communicate(timeout=1200)
        assert p.returncode == 0, stderr[-3000:]
        summaries[be] = json.loads(stdout)
    for name in ("series.csv", "broken_bonds.csv"):
        assert (d / "cpu" / name).read_bytes() == (d / "cuda" / name).read_bytes(), name
    a, b = summaries["cpu"], summaries["cuda"]
    assert b["broken_bonds"] > 0 and a["steps"] > 80
    for k in a:
        if k != "wall_time_s":
            assert a[k] == b[k], k
    cfg = json.loads((d / "cuda" / "config.json").read_text())
    assert cfg["backend"] == "cuda" and json.loads((d / "cpu" / "config.json").read_text())["backend"] == "cpu"
    for name in ("checkpoint.npz", "results.h5", "force_displacement.png"):
        assert (d / "cuda" / name).is_file()


def test_cuda_backend_refused_in_one_line_without_a_gpu():
    """Here (no driver, no simulator) the CUDA backend is refused before any set-up."""
    code = ("from dembpm.engine import Particles, Simulation\n"
            "from factories import materials\n"
            "try:\n"
            "    Simulation(Particles([[0, 0, 0]], [1e-3], [0]), materials(), backend='cuda')\n"
            "except Exception as e:\n"
            "    print(type(e).__name__, '|', e)\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    env["PYTHONPATH"] = os.pathsep.join([os.path.dirname(os.path.dirname(__file__))] + sys.path)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    line = out.stdout.strip()
    assert line.startswith("ParameterError | backend 'cuda'"), (line, out.stderr[-2000:])
    assert "\n" not in line


def test_unknown_backend_refused():
    with pytest.raises(ParameterError, match="backend must be one of cpu, cuda"):
        Simulation(Particles([[0, 0, 0]], [1e-3], [0]), materials(), backend="gpu")


@pytest.mark.slow
def test_every_kernel_compiles_for_a_real_gpu():
    """benchmarks/cuda_compile_check.py: each kernel compiled to PTX for sm_90 with the argument
    types it gets (needs numba-cuda's compiler wheels, not a GPU; skipped without them)."""
    from numba import cuda, float64
    try:
        cuda.compile_ptx(lambda x: x + 1.0, (float64,), device=True, cc=(9, 0))
    except Exception as e:                              # no NVVM/NVRTC here
        pytest.skip(f"numba-cuda cannot compile here: {type(e).__name__}")
    script = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(__file__))), "benchmarks",
                          "cuda_compile_check.py")
    out = subprocess.run([sys.executable, script, "--cc", "9.0"], capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "0 failed to compile for sm_90" in out.stdout
