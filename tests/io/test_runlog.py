"""run.log: header, library records from INFO up, warnings (still shown), atomic rewrites; the
library installs no handler of its own."""
import logging
import warnings

import dembpm
from dembpm.io.runlog import RunLog


def test_library_installs_no_handler():
    import dembpm.cli  # noqa: F401  (imports the whole command line)
    import dembpm.scenarios  # noqa: F401
    assert logging.getLogger("dembpm").handlers == []


def test_run_log_collects_records_and_warnings(tmp_path, recwarn):
    with RunLog(str(tmp_path), command=["dembpm", "spt", "--seed", "1"]) as rl:
        logging.getLogger("dembpm.engine.simulation").info("hello %d", 42)
        logging.getLogger("dembpm.engine.simulation").debug("not recorded")
        logging.getLogger("other").warning("not ours")
        warnings.warn("the step is large", UserWarning)
        rl.write()
        first = (tmp_path / "run.log").read_text()
    text = (tmp_path / "run.log").read_text()
    assert first.splitlines()[0] == f"dembpm {dembpm.__version__}" and "command: dembpm spt --seed 1" in first
    assert "hello 42" in text and "not recorded" not in text and "not ours" not in text
    assert "UserWarning: the step is large" in text and "wall time so far" in text
    assert any("the step is large" in str(w.message) for w in recwarn)       # still shown as a warning
    assert logging.getLogger("dembpm").handlers == []                       # removed again
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]


def test_run_log_notes_the_exception_that_stopped_the_run(tmp_path):
    try:
        with RunLog(str(tmp_path), command=["x"]):
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    assert "stopped by RuntimeError: boom" in (tmp_path / "run.log").read_text()
