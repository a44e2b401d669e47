"""The step is described once: ARCHITECTURE.md shows ``Simulation.run``'s pseudocode verbatim,
and the stage helpers it names exist in the compiled loop."""
import inspect
import re
import textwrap
from pathlib import Path

from dembpm.engine import kernels
from dembpm.engine.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]


def _docstring_block() -> str:
    doc = inspect.getdoc(Simulation.run)
    m = re.search(r"::\n\n(.*?)\n\n(?=\S)", doc, re.S)
    assert m, "Simulation.run's docstring has no literal block"
    return textwrap.dedent(m.group(1)).strip("\n")


def test_architecture_shows_the_step_of_simulation_run_verbatim():
    text = (ROOT / "ARCHITECTURE.md").read_text()
    section = text.split("## One time step", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```\n(.*?)\n```", section, re.S)
    assert blocks == [_docstring_block()]


def test_the_pseudocode_numbers_the_stages_of_run_steps_in_order():
    block = _docstring_block()
    numbers = [int(n) for n in re.findall(r"^(\d)\. ", block, re.M)]
    assert numbers == list(range(1, 9))
    source = inspect.getsource(kernels.run_steps.py_func)
    comments = [int(n) for n in re.findall(r"^\s+# (\d)\. ", source, re.M)]
    assert comments == numbers                  # the loop's stage comments, in the same order
    for helper in ("start_sweep", "integrate_block", "log_breaks", "sum_walls", "move_walls", "remove_leaving",
                   "check_blocks"):
        assert re.search(rf"\b{helper}\(", source), helper
