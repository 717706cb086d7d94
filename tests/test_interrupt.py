"""Interrupted runs leave every output file either as it was or complete (issue 9)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from radarloc.cli import main
from radarloc.io.outdir import verify

SCENARIO = Path(__file__).parents[1] / "examples" / "parking.toml"


def _run(out, *extra):
    return main(["run", str(SCENARIO), "--out", str(out), "-q", *extra])


def test_interrupt_inside_the_write_keeps_the_old_file(tmp_path, monkeypatch, capsys):
    assert _run(tmp_path) == 0
    old = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    capsys.readouterr()
    import radarloc.io.results as results

    calls = []

    def fsync_then_interrupt(fd):
        calls.append(fd)
        if len(calls) == 2:  # the second file (objects.csv): data written, not yet renamed
            raise KeyboardInterrupt

    monkeypatch.setattr(results.os, "fsync", fsync_then_interrupt)
    assert _run(tmp_path, "--format", "json") == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "results.json" in err and "objects.csv" not in err
    now = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert set(now) == set(old)  # no temporary file left behind
    assert now["objects.csv"] == old["objects.csv"] and now["objects.png"] == old["objects.png"]
    json.loads(now["results.json"])  # the one completed file is whole


def _untimed(raw: bytes) -> dict:
    doc = json.loads(raw)
    doc.pop("finished")
    return doc


def _radarloc():
    exe = Path(sys.executable).with_name("radarloc")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "radarloc"]


def test_killed_runs_leave_old_or_new_files(tmp_path):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    old_dir, new_dir = tmp_path / "old", tmp_path / "new"
    cmd = [*_radarloc(), "run", "--out"]
    subprocess.run([*cmd, str(old_dir), "--seed", "0", "-q"], check=True, env=env,
                   capture_output=True)
    # timed on the second run, the command the signals interrupt below: the first one in a
    # fresh checkout may also compile and cache numba kernels (seconds), and the signals
    # would then all arrive after the (faster) interrupted runs had finished
    t0 = time.perf_counter()
    subprocess.run([*cmd, str(new_dir), "--seed", "1", "-q"], check=True, env=env,
                   capture_output=True)
    t_run = time.perf_counter() - t0
    old = {p.name: p.read_bytes() for p in old_dir.iterdir()}
    new = {p.name: p.read_bytes() for p in new_dir.iterdir()}
    assert old["results.json"] != new["results.json"]
    # Signals at several moments of a run, from start-up to the writing of the files.
    outcomes = []
    for sig, frac in ((signal.SIGINT, 0.6), (signal.SIGTERM, 0.8), (signal.SIGKILL, 0.95)):
        d = tmp_path / f"run{int(sig)}"
        d.mkdir()
        for k, v in old.items():
            (d / k).write_bytes(v)
        proc = subprocess.Popen([*cmd, str(d), "--seed", "1", "-q"], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(frac * t_run)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        rc, err = proc.returncode, err.decode()
        outcomes.append(rc)
        for name in old:
            got, pair = (d / name).read_bytes(), (old[name], new[name])
            if name == "manifest.json":  # written last; its time stamp differs run to run
                got, pair = _untimed(got), tuple(map(_untimed, pair))
            assert got in pair, (sig, name)
        if rc == 0:
            assert verify(d) == []  # finished: every file is the one its manifest names
        if rc in (0, -sig):  # finished first, or killed by the signal itself (SIGKILL)
            continue
        assert rc == {signal.SIGTERM: 143, signal.SIGINT: 130}[sig], err
        assert "interrupted; completed and written" in err
        assert not list(d.glob(".*.tmp"))  # cleaned up
    # At least the catchable signals must have arrived while radarloc was running.
    assert 130 in outcomes or 143 in outcomes, outcomes


def test_interrupt_turned_into_an_import_error_still_exits_130(monkeypatch, capsys):
    """A signal inside a C extension's initialisation surfaces as ImportError (its cause the
    KeyboardInterrupt): still an interruption, exit 130, and the console entry exits hard."""
    from radarloc import cli

    def boom(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise ImportError("initialization failed") from exc

    parser = cli._parser()
    monkeypatch.setattr(cli, "_parser", lambda: parser)
    for action in parser._subparsers._group_actions[0].choices.values():
        if action.get_default("func") is not None and action.prog.endswith("validate"):
            action.set_defaults(func=boom)
    cli._HARD_EXIT.clear()
    assert cli.main(["validate", "x.toml"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert cli._HARD_EXIT == [True]
    cli._HARD_EXIT.clear()
