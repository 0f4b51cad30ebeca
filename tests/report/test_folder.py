"""Output folders under faults (polyfem/report/folder.py): files appear complete or not at all,
results.json last with the run's status, one run per folder, and a full disk, a read-only
file system, an interrupt or a failing level each end in a one-line message with nothing
half-written left under a final name."""

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import meshio
import pytest

import polyfem
from polyfem.cli import main
from polyfem.report.folder import LOCK, STAGING, OutputError, RunFolder, finite_json

CASE = "problem: poisson\nname: t\nmesh: {generate: triangles, n: 2, levels: 2}\nexact: x*y\n"


def _leftovers(d: Path) -> list[str]:
    return [p.name for p in d.iterdir() if p.name == LOCK or p.name.startswith(STAGING) or ".tmp" in p.name]


def _complete(d: Path) -> dict:
    """results.json of ``d``, with every file it lists present and readable."""
    data = json.loads((d / "results.json").read_text())
    for f in data["files"]:
        p = Path(f)
        assert p.is_file(), f
        if p.suffix == ".vtu":
            meshio.read(p)
    return data


def test_a_run_writes_every_file_then_the_manifest_with_its_status(tmp_path):
    case = tmp_path / "c.yaml"
    case.write_text(CASE)
    assert main(["-q", "run", str(case), "-o", str(tmp_path / "o")]) == 0
    data = _complete(tmp_path / "o")
    assert data["status"] == "complete" and str(tmp_path / "o" / "results.json") in data["files"]
    assert not _leftovers(tmp_path / "o")


def test_an_earlier_run_is_refused_then_replaced_with_overwrite(tmp_path, capsys):
    case = tmp_path / "c.yaml"
    case.write_text(CASE)
    out = tmp_path / "o"
    assert main(["-q", "run", str(case), "-o", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    stale = out / "t_level9_old.vtu"  # listed in no manifest, not ours to delete
    stale.write_text("x")
    capsys.readouterr()
    assert main(["-q", "run", str(case), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds the files of an earlier run" in err and "--overwrite" in err and err.count("\n") == 1
    old = json.loads((out / "results.json").read_text())
    # the earlier run lists a file that the new run does not write: --overwrite removes it
    extra = out / "t_level5_gone.vtu"
    extra.write_text("x")
    old["files"].append(str(extra))
    (out / "results.json").write_text(json.dumps(old))
    assert main(["-q", "run", str(case), "-o", str(out), "--overwrite"]) == 0
    _complete(out)
    assert not extra.exists() and (out / "notes.txt").read_text() == "mine" and stale.exists()


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path):
    out = tmp_path / "o"
    first = RunFolder(out, name="t").open()
    with pytest.raises(OutputError, match=r"process \d+ on .* is writing into this folder"):
        RunFolder(out, name="t").open()
    first.abandon()
    assert not _leftovers(out)
    RunFolder(out, name="t").open().abandon()


def test_a_stale_lock_is_removed_with_a_warning(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    import socket
    (out / LOCK).write_text(f"{dead} {socket.gethostname()}\n")
    (out / f"{STAGING}{dead}").mkdir()
    (out / f"{STAGING}{dead}" / "t_level0.vtu").write_text("trunc")
    with pytest.warns(UserWarning, match="ended without finishing"):
        f = RunFolder(out, name="t").open()
    f.abandon()
    assert not _leftovers(out)


def test_non_finite_values_are_null_in_valid_json():
    text, bad = finite_json({"a": [1.0, float("nan")], "b": {"c": float("inf")}, "d": 2})
    assert json.loads(text) == {"a": [1.0, None], "b": {"c": None}, "d": 2} and bad == ["a[1]", "b.c"]


def test_a_full_disk_while_writing_leaves_nothing_and_says_so(tmp_path, monkeypatch, capsys):
    from matplotlib.figure import Figure

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", full)
    case = tmp_path / "c.yaml"
    case.write_text(CASE)
    out = tmp_path / "o"
    assert main(["-q", "run", str(case), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "No space left on device; free some space or choose another folder with -o" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert list(out.iterdir()) == []


@contextlib.contextmanager
def _tmpfs(path: Path, options: str):
    path.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def test_a_real_full_disk(tmp_path):
    with _tmpfs(tmp_path / "tiny", "size=64k") as tiny:
        case = tmp_path / "c.yaml"
        case.write_text(CASE.replace("n: 2, levels: 2", "n: 16, levels: 3"))
        p = subprocess.run([sys.executable, "-m", "polyfem", "-q", "run", str(case), "-o", str(tiny / "o")],
                           capture_output=True, text=True)
        assert p.returncode == 2 and "No space left on device" in p.stderr and "Traceback" not in p.stderr
        assert p.stderr.strip().count("\n") == 0, p.stderr
        assert list((tiny / "o").iterdir()) == []


def test_a_read_only_file_system_is_refused_by_validate_and_run(tmp_path):
    with _tmpfs(tmp_path / "ro", "size=64k,ro") as ro:
        case = tmp_path / "c.yaml"
        case.write_text(CASE + f"output: {{dir: {ro / 'sub'}}}\n")
        for cmd in ("validate", "run"):
            p = subprocess.run([sys.executable, "-m", "polyfem", "-q", cmd, str(case)], capture_output=True, text=True)
            assert p.returncode == 2 and "read-only file system" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize("where", ["/proc/polyfem", "/sys/x", "/dev/null"])
def test_system_folders_are_refused(tmp_path, capsys, where):
    case = tmp_path / "c.yaml"
    case.write_text(CASE + f"output: {{dir: {where}}}\n")
    for cmd in ("validate", "run"):
        assert main(["-q", cmd, str(case)]) == 2
        assert "holds no user files" in capsys.readouterr().err


def test_the_case_file_and_a_file_are_refused_as_folders(tmp_path, capsys):
    case = tmp_path / "c.yaml"
    case.write_text(CASE + "output: {dir: c.yaml}\n")
    assert main(["-q", "validate", str(case)]) == 2 and "is the case file itself" in capsys.readouterr().err
    (tmp_path / "f").write_text("")
    case.write_text(CASE + "output: {dir: f/sub}\n")
    assert main(["-q", "run", str(case)]) == 2 and "cannot be created" in capsys.readouterr().err


def test_an_interrupt_while_writing_leaves_no_file(tmp_path, monkeypatch):
    from polyfem import report

    def interrupted(path, lv):
        Path(path).write_text("<VTKFile trunc")  # half a file, then the interrupt
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "write_level_vtu", interrupted)
    out = tmp_path / "o"
    with pytest.raises(KeyboardInterrupt):
        polyfem.run(CASE, outdir=out)
    assert list(out.iterdir()) == []


def test_an_interrupted_run_keeps_its_levels_without_pictures(tmp_path, monkeypatch):
    """An interrupt in the second level: the first is written (VTU, results.json with status
    interrupted) and no picture is drawn (VTK may be half imported)."""
    from polyfem.problems.poisson import Poisson

    solve = Poisson.solve
    calls = []

    def second_interrupted(self, mesh, *a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return solve(self, mesh, *a, **k)

    monkeypatch.setattr(Poisson, "solve", second_interrupted)
    out = tmp_path / "o"
    with pytest.raises(KeyboardInterrupt), pytest.warns(UserWarning, match="interrupted; its pictures are left out"):
        polyfem.run(CASE, outdir=out)
    data = _complete(out)
    assert data["status"] == "interrupted" and len(data["levels"]) == 1
    assert not [f for f in data["files"] if f.endswith(".png")] and not list(out.glob("*.png"))
    assert [f for f in data["files"] if f.endswith(".vtu")] and not _leftovers(out)


def test_a_failing_level_keeps_the_finished_ones(tmp_path, monkeypatch, capsys):
    from polyfem.problems.poisson import Poisson

    solve = Poisson.solve
    calls = []

    def second_fails(self, mesh, *a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise polyfem.SolverError("injected failure")
        return solve(self, mesh, *a, **k)

    monkeypatch.setattr(Poisson, "solve", second_fails)
    case = tmp_path / "c.yaml"
    case.write_text(CASE)
    out = tmp_path / "o"
    assert main(["-q", "run", str(case), "-o", str(out)]) == 2
    cap = capsys.readouterr()
    assert "triangles_1: injected failure" in cap.err and "status: failed" in cap.err
    data = _complete(out)
    assert data["status"] == "failed" and data["failure"]["level"] == 1
    assert "injected failure" in data["failure"]["message"] and len(data["levels"]) == 1
    assert not _leftovers(out)


def test_sigint_at_any_moment_leaves_a_complete_run_or_none(tmp_path):
    """A real SIGINT at several moments of a run: afterwards the folder holds either no
    results.json and no file under a final name, or a results.json whose files are all
    complete (status complete or interrupted)."""
    case = tmp_path / "c.yaml"
    case.write_text(CASE.replace("n: 2, levels: 2", "n: 8, levels: 4").replace("exact: x*y", "exact: sin(3*x)*y"))
    seen = set()
    for delay in (0.0, 0.3, 1.0, 2.0, 3.5):
        out = tmp_path / f"o{delay}"
        p = subprocess.Popen([sys.executable, "-m", "polyfem", "-q", "run", str(case), "-o", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # from the moment the run holds its folder (an interrupt while Python itself starts
        # up is the interpreter's: it prints its own traceback)
        deadline = time.time() + 60
        while not (out / LOCK).exists() and p.poll() is None and time.time() < deadline:
            time.sleep(0.01)
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        assert "Traceback" not in err, err
        assert not _leftovers(out) if out.exists() else True, (delay, _leftovers(out), err)
        if out.exists() and (out / "results.json").exists():
            data = _complete(out)
            seen.add(data["status"])
            # -SIGINT: the interrupt came after polyfem's command had returned (interpreter exit)
            assert p.returncode in (0, 130, -signal.SIGINT) and data["status"] in ("complete", "interrupted")
        else:
            seen.add("none")
            assert p.returncode in (130, -signal.SIGINT) and (not out.exists() or list(out.iterdir()) == [])
    assert seen  # the statuses met depend on the machine's speed


def _workers(pid: int) -> list[int]:
    """The process pool's workers among the children of ``pid`` (spawned: ``spawn_main``)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid and b"spawn_main" in cmd:
            out.append(int(d.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to find the workers")
def test_a_killed_sweep_worker_is_reported_with_its_combination(tmp_path):
    case = tmp_path / "s.yaml"
    # combinations of a few seconds each, so that the kill lands while one runs
    case.write_text(CASE.replace("triangles, n: 2, levels: 2", "voronoi, cells: 3000, levels: 2")
                    + "sweep: {element: [vr, diamond, p1]}\n")
    p = subprocess.Popen([sys.executable, "-m", "polyfem", "-q", "run", str(case), "-o", str(tmp_path / "o"), "-j", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = None
    deadline = time.time() + 60
    while killed is None and time.time() < deadline and p.poll() is None:
        workers = _workers(p.pid)
        if workers:
            time.sleep(2.5)  # the worker has started and taken a combination
            os.kill(workers[0], signal.SIGKILL)
            killed = workers[0]
        time.sleep(0.05)
    _, err = p.communicate(timeout=300)
    assert killed is not None, "no worker process seen"
    assert p.returncode == 1, err
    assert "a worker process died while it ran" in err and "sweep combination element=" in err
    data = json.loads((tmp_path / "o" / "sweep.json").read_text())
    assert data["status"] == "failed" and data["worker_died"]
