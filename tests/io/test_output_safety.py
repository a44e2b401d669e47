"""Output never replaces what is not a result file, and one run writes into a folder at a time:
a pipe or device at an output path is refused (not replaced), a symbolic link is followed (its
file is replaced, the link stays), new files get the umask's permissions, a second run into a
locked folder is refused with one line, and a results folder keeps no ParaView frames of an
earlier run."""
import json
import os
import stat
import subprocess
import sys

import pytest

from dembpm import cli
from dembpm.errors import ParameterError
from dembpm.io import vtk
from dembpm.io.atomic import atomic_write, write_text
from dembpm.io.lock import NAME, FolderLock


def test_a_pipe_at_the_output_path_is_refused_not_replaced(tmp_path):
    fifo = tmp_path / "pipe.txt"
    os.mkfifo(fifo)
    with pytest.raises(ParameterError, match="is a named pipe, not a regular file"):
        write_text(str(fifo), "x")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and os.listdir(tmp_path) == ["pipe.txt"]   # no temporary left


@pytest.mark.parametrize("args", [["agglomerate", "--preset", "LF", "--save", "{fifo}"],
                                  ["plot", "{results}", "--out", "{fifo}"]])
def test_the_cli_refuses_a_pipe_before_any_work(tmp_path, capsys, args):
    fifo = tmp_path / "p.png"
    os.mkfifo(fifo)
    results = tmp_path / "r"
    _tiny_result().write(str(results))
    rc = cli.main([a.format(fifo=fifo, results=results) for a in args])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "is a named pipe, not a regular file" in err[0] and str(fifo) in err[0], err
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def _tiny_result():
    import numpy as np

    from dembpm.scenarios import Result
    log = {"step": np.zeros(0, int), "time": np.zeros(0), "bond": np.zeros(0, int), "i": np.zeros(0, int),
           "j": np.zeros(0, int), "position": np.zeros((0, 3)), "cause": np.zeros(0, str), "strain": np.zeros(0)}
    series = {"displacement_m": np.array([0.0, 1e-4]), "punch_force_N": np.array([0.0, 1.0])}
    return Result("SPT", series, log, {"crushing_displacement_m": None, "crushing_force_N": None}, {"preset": "LF"})


def test_a_symbolic_link_is_followed_and_stays(tmp_path):
    real = tmp_path / "data" / "real.txt"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    write_text(str(link), "new")
    assert link.is_symlink() and os.readlink(link) == str(real) and real.read_text() == "new"


def test_new_files_take_the_umask_and_old_ones_keep_their_mode(tmp_path):
    old = os.umask(0o022)
    try:
        write_text(str(tmp_path / "a.txt"), "a")
        assert stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode) == 0o644
        (tmp_path / "b.txt").write_text("b")
        os.chmod(tmp_path / "b.txt", 0o600)
        atomic_write(str(tmp_path / "b.txt"), lambda tmp: (tmp_path / os.path.basename(tmp)).write_text("c"))
        assert stat.S_IMODE(os.stat(tmp_path / "b.txt").st_mode) == 0o600
    finally:
        os.umask(old)


def _lock_of(folder, pid):
    folder.mkdir(exist_ok=True)
    import socket
    (folder / NAME).write_text(json.dumps({"pid": pid, "host": socket.gethostname(), "started": "earlier"}))


def test_a_folder_locked_by_a_live_run_is_refused_and_a_stale_lock_taken_over(tmp_path):
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        _lock_of(tmp_path / "busy", other.pid)
        with pytest.raises(ParameterError, match=rf"--out .* is in use by another dembpm run \(pid {other.pid}"):
            FolderLock(str(tmp_path / "busy")).acquire()
    finally:
        other.kill()
        other.wait()
    with FolderLock(str(tmp_path / "busy")) as lock:          # its owner is gone: taken over
        assert json.loads((tmp_path / "busy" / NAME).read_text())["pid"] == os.getpid() and lock.held
    assert not (tmp_path / "busy" / NAME).exists()
    with FolderLock(str(tmp_path / "new")):
        pass
    assert not (tmp_path / "new").exists()                    # created by the lock, left empty: removed


def test_a_second_run_into_a_busy_folder_gets_one_line_and_writes_nothing(tmp_path):
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        _lock_of(tmp_path / "out", other.pid)
        r = subprocess.run([sys.executable, "-m", "dembpm.cli", "spt", "--preset", "LF", "--max-strain", "0.01",
                            "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    finally:
        other.kill()
        other.wait()
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "is in use by another dembpm run" in lines[0], r.stderr
    assert sorted(os.listdir(tmp_path / "out")) == [NAME]


def test_no_paraview_frames_of_an_earlier_run_stay(tmp_path):
    pv = tmp_path / "paraview"
    pv.mkdir()
    for k in range(3):
        for c in vtk.COLLECTIONS:
            (pv / f"{c}_{k:05d}.vtp").write_text("old")
    (pv / "particles.pvd").write_text("old")
    (pv / "notes.txt").write_text("mine")                     # not dembpm's: kept
    vtk.remove_stale(str(pv), 1)
    assert sorted(os.listdir(pv)) == ["bonds_00000.vtp", "notes.txt", "particles.pvd", "particles_00000.vtp",
                                      "walls_00000.vtp"]
    vtk.remove_stale(str(pv), 0)
    assert os.listdir(pv) == ["notes.txt"]
    os.unlink(pv / "notes.txt")
    (pv / "walls_00007.vtp").write_text("old")
    vtk.remove_stale(str(pv), 0)
    assert not pv.exists()


@pytest.mark.parametrize("path, needle", [("a" * 5000, "the path is 5"), ("a/" * 3000, "the path is 6"),
                                          ("b" * 300 + ".npz", "a name in it is 304 bytes long")])
def test_an_absurd_output_path_gets_one_short_line(tmp_path, capsys, monkeypatch, path, needle):
    """A path longer than the system takes (or with a name too long) is refused before any work,
    in one line that shows the path cut short, not in full (and not as a crash)."""
    monkeypatch.chdir(tmp_path)
    flag = "--save" if path.endswith(".npz") else "--out"
    args = ["agglomerate", "--preset", "LF", "--save", path] if flag == "--save" else ["spt", "--out", path]
    rc = cli.main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0] and "characters)" in err[0], err
    assert len(err[0]) < 500 and os.listdir(tmp_path) == []


def test_a_full_disk_names_the_file_keeps_the_last_checkpoint_and_resume_finishes(tmp_path, capsys, monkeypatch):
    """The second checkpoint cannot be written (ENOSPC, as on a full disk): one line naming the
    file and the way on, exit 1; the first checkpoint is left whole and no temporary file; once
    there is room, --resume finishes the run."""
    import errno
    from dembpm.io import atomic
    out = tmp_path / "run"
    args = ["spt", "--preset", "LF", "--max-strain", "0.03", "--velocity", "0.2", "--outputs", "20",
            "--checkpoint-every", "5", "--snapshots", "0", "--out", str(out)]
    real, calls = atomic.os.replace, []

    def full_disk(src, dst):
        if str(dst).endswith("checkpoint.npz"):
            calls.append(dst)
            if len(calls) == 2:
                raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)
    monkeypatch.setattr(atomic.os, "replace", full_disk)
    assert cli.main(args) == 1
    err = [line for line in capsys.readouterr().err.strip().splitlines() if not line.startswith("SPT ")]  # progress
    assert len(err) == 1 and f"cannot write '{out / 'checkpoint.npz'}': No space left on device" in err[0], err
    assert "the last checkpoint is kept" in err[0] and "--resume" in err[0], err
    assert sorted(os.listdir(out)) == ["checkpoint.npz", "run.log"]           # nothing half-written
    monkeypatch.setattr(atomic.os, "replace", real)                          # room again
    assert cli.main(args + ["--resume"]) == 0
    assert json.loads((out / "summary.json").read_text())["summary"]["steps"] > 0


def test_a_full_disk_while_the_results_are_written_keeps_the_final_checkpoint(tmp_path, capsys, monkeypatch):
    """The run finished, then summary.json cannot be written (ENOSPC): one line naming it and the
    way on; --resume from the final checkpoint writes the results without running a step more."""
    import errno
    from dembpm.io import atomic
    out = tmp_path / "run"
    args = ["spt", "--preset", "LF", "--max-strain", "0.03", "--velocity", "0.2", "--outputs", "20",
            "--snapshots", "0", "--out", str(out)]
    real = atomic.os.replace

    def full_disk(src, dst):
        if str(dst).endswith("summary.json"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)
    monkeypatch.setattr(atomic.os, "replace", full_disk)
    assert cli.main(args) == 1
    err = [line for line in capsys.readouterr().err.strip().splitlines() if not line.startswith("SPT ")]
    assert len(err) == 1 and f"cannot write '{out / 'summary.json'}': No space left on device (the run finished" \
        in err[0] and "the last checkpoint is kept" in err[0], err
    assert not [f for f in os.listdir(out) if f.startswith(".tmp-")]
    from dembpm.scenarios.runner import load_checkpoint
    final = load_checkpoint(str(out / "checkpoint.npz"))
    assert final["sim"].step == final["steps"] > 0                          # the run's end is kept
    monkeypatch.setattr(atomic.os, "replace", real)
    assert cli.main(args + ["--resume"]) == 0
    summary = json.loads((out / "summary.json").read_text())["summary"]
    assert summary["steps"] == final["steps"] and summary["status"] == "finished"
