"""Monte Carlo sweeps (issue 8): reproducibility across schedulers, resume, failures, theory."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

xr = pytest.importorskip("xarray")
pytest.importorskip("distributed")

from radarloc.cli import main  # noqa: E402
from radarloc.errors import ValidationError  # noqa: E402
from radarloc.io.sweep import SweepStore, load_sweep_spec, save_sweep  # noqa: E402
from radarloc.sweep import STUDIES, SweepSpec, run_sweep  # noqa: E402

EXAMPLES = Path(__file__).parents[1] / "examples"


def _same(a, b):
    assert set(a.data_vars) == set(b.data_vars)
    for v in a.data_vars:
        np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)  # bit-identical


def _small_spec(**kw):
    return SweepSpec(
        "association",
        grid={"scatterers": [3, 6], "method": ["global2", "triangles"]},
        trials=6,
        seed=11,
        chunk_trials=2,
        **kw,
    )


@pytest.fixture(scope="module")
def reference():
    return run_sweep(_small_spec(), scheduler="inprocess")


def test_one_worker_two_workers_identical(reference):
    _same(reference, run_sweep(_small_spec(), scheduler="local", workers=1))
    two = run_sweep(_small_spec(), scheduler="local", workers=2)
    _same(reference, two)
    assert two.attrs["tasks_computed"] == 12 and json.loads(two.attrs["failures"]) == []
    assert dict(two.sizes) == {"scatterers": 2, "method": 2}
    assert (reference.trials == 6).all()


def test_real_dask_scheduler_and_two_workers_identical(reference, tmp_path):
    dask = Path(sys.executable).with_name("dask")
    if not dask.exists():
        pytest.skip("dask command-line tool not installed")
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    procs = [
        subprocess.Popen(
            [str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(sched_file)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
    ]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [str(dask), "worker", address, "--nthreads", "1", "--nworkers", "1",
                     "--no-dashboard", "--host", "127.0.0.1"],
                    env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                )
            )
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
            assert len(c.scheduler_info()["workers"]) == 2
        _same(reference, run_sweep(_small_spec(), scheduler=address))
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


def test_fig6_sweep_matches_the_analytic_propagation():
    # Oracle: Shishanov 2019's first-order propagation (analysis.method_covariance). For the two
    # well-conditioned methods, and for 'two hyperbolas' at spacings where its linearisation
    # holds, the Monte Carlo RMSE must equal it within Monte Carlo error: the RMSE of n
    # Gaussian draws has relative standard error 1/sqrt(2n) (0.5 % at n = 20000); 4 sigma.
    spec = load_sweep_spec(EXAMPLES / "sweeps" / "fig6.toml")
    ds = run_sweep(spec, scheduler="inprocess")
    tol = 4 / np.sqrt(2 * spec.trials)
    for m in ("two_circles", "circle_hyperbola"):
        for c in ("", "_x", "_y"):
            r = ds[f"rmse{c}"].sel({"method": m}) / ds[f"crlb{c}"].sel({"method": m})
            if c == "_y":
                # At 5 cm the second-order term x^2 / 2y (sigma_x = 2.6 cm) adds ~7 % to
                # sigma_y = 0.26 mm: first order holds from 10 cm on.
                assert float(r.sel(spacing_m=0.05)) > 1.03
                r = r.sel(spacing_m=slice(0.1, None))
            assert np.all(abs(r - 1) < tol + 0.005), (m, c, r.values)
    th = ds.sel({"method": "two_hyperbolas", "spacing_m": slice(0.35, None)})
    assert np.all(abs(th.rmse / th.crlb - 1) < tol + 0.01)
    # At small spacings the nonlinearity makes 'two hyperbolas' far worse than first order
    # (the Shishanov 2019 Fig 6 ordering is kept, and Monte Carlo says by how much).
    small = ds.sel({"method": "two_hyperbolas", "spacing_m": 0.05})
    assert float(small.rmse / small.crlb) > 10
    assert float(ds.rmse.sel({"method": "two_circles", "spacing_m": 0.05})) < float(small.rmse)


def _boom_study():
    """A study whose trial fails at x = 1: the failure path, independent of the real ones."""
    from radarloc.sweep.studies import Study, register_study

    def trial(p, rng, n):
        if p["x"] == 1:
            raise ValidationError("x=1 is where this study fails")
        return {"v": rng.standard_normal(n)}

    return register_study(Study("boom-test", {"x": 0}, trial, {"mean_v": ("mean", "v")},
                                doc="test study"))


def test_failing_tasks_are_reported_and_the_rest_completes(tmp_path, capsys):
    _boom_study()
    try:
        spec = SweepSpec("boom-test", grid={"x": [0, 1]}, trials=2, seed=1)
        ds = run_sweep(spec, scheduler="inprocess", retries=1)
        fails = json.loads(ds.attrs["failures"])
        assert len(fails) == 1 and fails[0]["params"]["x"] == 1
        assert "ValidationError" in fails[0]["error"] and "x=1" in fails[0]["error"]
        good, bad = ds.sel({"x": 0}), ds.sel({"x": 1})
        assert float(good.trials) == 2 and float(bad.trials) == 0
        assert np.isnan(float(bad.mean_v)) and np.isfinite(float(good.mean_v))
        toml = tmp_path / "s.toml"
        toml.write_text('schema = 1\nstudy = "boom-test"\ntrials = 2\n[grid]\nx = [0, 1]\n')
        assert main(["sweep", str(toml), "--out", str(tmp_path / "o"), "-q", "--retries",
                     "0"]) == 1
        assert "failed: point 1" in capsys.readouterr().err
    finally:
        STUDIES.pop("boom-test")


def test_bad_values_are_refused_before_any_task_runs(tmp_path, capsys):
    base = 'schema = 1\nstudy = "trilateration"\ntrials = 2\n'
    cases = {
        base + '[grid]\nspacing_m = ["far"]\n': "grid.spacing_m[0] = 'far' must be a finite",
        base + "[grid]\nspacing_m = [true]\n": "grid.spacing_m[0] = True must be a finite",
        base + '[fixed]\nmethod = "nope"\n[grid]\nspacing_m = [0.1]\n': "fixed.method = 'nope'",
        base + "[fixed]\ntarget_range_m = {a = 1}\n[grid]\nspacing_m = [0.1]\n":
            "fixed.target_range_m",
        base + "[grid]\nspacing_m = { start = 0.1, stop = 1, num = 1000000000 }\n":
            "over the limit of 1000000 points",
        'schema = 1\nstudy = "trilateration"\ntrials = 9007199254740992\n[grid]\n'
        "spacing_m = [0.1]\n": "tasks is over the limit",
        'schema = 1\nstudy = "trilateration"\ntrials = 1000000000000\nchunk_trials = 1\n'
        "[grid]\nspacing_m = [0.1]\n": "tasks is over the limit",
    }
    for i, (text, msg) in enumerate(cases.items()):
        f = tmp_path / f"v{i}.toml"
        f.write_text(text)
        assert main(["sweep", str(f), "--out", str(tmp_path / f"o{i}"), "-q"]) == 2, text
        err = capsys.readouterr().err
        assert msg in err, (text, err)
        assert not (tmp_path / f"o{i}" / "tasks").exists() or not list(
            (tmp_path / f"o{i}" / "tasks").iterdir()
        )


def _two_key_spec(swap=False):
    grid = {"method": ["two_circles", "circle_hyperbola"], "spacing_m": [0.1, 0.2, 0.4]}
    if swap:
        grid = dict(reversed(list(grid.items())))
    return SweepSpec("trilateration", grid=grid, trials=400, seed=3, chunk_trials=100)


def test_reordered_grid_keys_reuse_tasks_at_the_right_points(tmp_path):
    """Swapping the grid's keys keeps the fingerprint; every task must land at its own
    parameters, and the numbers equal a clean run of either order, bit for bit."""
    a, b = _two_key_spec(), _two_key_spec(swap=True)
    assert a.fingerprint == b.fingerprint
    with SweepStore(tmp_path / "st", a) as st:
        first = run_sweep(a, store=st, scheduler="inprocess")
    with SweepStore(tmp_path / "st", b) as st:
        again = run_sweep(b, store=st, scheduler="inprocess")
    assert again.attrs["tasks_reused"] == 24 and again.attrs["tasks_computed"] == 0
    clean = run_sweep(b, scheduler="inprocess")
    _same(clean, again)
    _same(first.transpose(*again.dims), again)


def test_task_files_that_are_not_what_they_claim_are_computed_again(tmp_path):
    spec = SweepSpec("trilateration", grid={"spacing_m": [0.1, 0.2]}, trials=200, seed=2,
                     chunk_trials=100)
    ref = run_sweep(spec, scheduler="inprocess")
    with SweepStore(tmp_path / "st", spec) as st:
        run_sweep(spec, store=st, scheduler="inprocess")
        files = sorted(st.tasks.glob("*.npz"))
    assert len(files) == 4
    files[0].write_bytes(files[1].read_bytes())  # another task's file under this name
    other = np.full((len(STUDIES["trilateration"].samples), 4), np.nan)
    np.savez(files[1], stats=other, meta=np.array("{}"))  # the right shape, all NaN
    files[2].write_bytes(b"")  # empty
    files[3].unlink()
    files[3].mkdir()  # a folder where a task file belongs: refused, named
    with pytest.raises(ValidationError, match="is a folder where a task file belongs"):
        SweepStore(tmp_path / "st", spec)
    files[3].rmdir()
    with SweepStore(tmp_path / "st", spec) as st:
        ds = run_sweep(spec, store=st, scheduler="inprocess")
    assert ds.attrs["tasks_reused"] == 0 and ds.attrs["tasks_computed"] == 4
    assert len(json.loads(ds.attrs["tasks_discarded"])) == 3
    _same(ref, ds)


def test_two_sweeps_into_one_store_refuse_the_second(tmp_path):
    spec = SweepSpec("trilateration", grid={"spacing_m": [0.1]}, trials=5, seed=2)
    with SweepStore(tmp_path / "st", spec):
        code = (
            "from radarloc.io.sweep import SweepStore\n"
            "from radarloc.sweep import SweepSpec\n"
            "s = SweepSpec('trilateration', grid={'spacing_m': [0.1]}, trials=5, seed=2)\n"
            f"SweepStore({str(tmp_path / 'st')!r}, s)\n"
        )
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 1 and "in use by another radarloc sweep (pid" in out.stderr
    SweepStore(tmp_path / "st", spec).close()  # free again


def test_concurrent_sweep_commands_one_runs_one_refuses(tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text('schema = 1\nstudy = "association"\ntrials = 40\nchunk_trials = 1\n'
                    "[grid]\nscatterers = [4]\n")
    cmd = [sys.executable, "-m", "radarloc", "sweep", str(toml), "--out", str(tmp_path / "o"),
           "-q", "--scheduler", "inprocess"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    procs = [subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(3)]
    outs = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    codes = sorted(c for c, _ in outs)
    assert codes.count(0) >= 1 and set(codes) <= {0, 2}, outs
    for c, err in outs:
        if c == 2:
            assert "in use by another radarloc sweep" in err
    assert (tmp_path / "o" / "sweep.nc").exists() and not list((tmp_path / "o").glob(".*.tmp"))


def test_bad_specs_are_rejected_with_exit_2(tmp_path, capsys):
    cases = {
        'schema = 1\nstudy = "nope"\ntrials = 2\n[grid]\nx = [1]\n': "is not one of",
        'schema = 1\nstudy = "trilateration"\ntrials = 2\n[grid]\nspacing = [1]\n': "no parameter",
        'schema = 1\nstudy = "trilateration"\ntrials = 0\n[grid]\nspacing_m = [1]\n': "trials",
        'schema = 1\nstudy = "trilateration"\ntrials = 2\n[grid]\nspacing_m = []\n': "no values",
        'schema = 1\nstudy = "trilateration"\ntrials = 2\ncolour = 1\n[grid]\nspacing_m = [1]\n':
            "unknown key",
        'schema = 1\nstudy = "trilateration"\ntrials = 2\n[grid]\nspacing_m = {start = 0}\n':
            "missing key",
        'schema = 2\nstudy = "trilateration"\ntrials = 2\n[grid]\nspacing_m = [1]\n': "schema",
        "schema = 1\nstudy = [": "TOML syntax error",
    }
    for i, (text, msg) in enumerate(cases.items()):
        f = tmp_path / f"bad{i}.toml"
        f.write_text(text)
        assert main(["sweep", str(f), "--out", str(tmp_path / f"o{i}"), "-q"]) == 2, text
        assert msg in capsys.readouterr().err, text
    with pytest.raises(ValidationError, match="both swept and fixed"):
        SweepSpec("trilateration", grid={"spacing_m": [1]}, fixed={"spacing_m": 2}, trials=1)
    with pytest.raises(ValidationError, match="equal-length"):
        SweepSpec("trilateration", grid={"spacing_m": [1, 2], "bandwidth_hz": [1e9]}, trials=1,
                  mode="list")


def test_list_mode_netcdf_csv_and_store_guard(tmp_path):
    spec = SweepSpec("trilateration", grid={"spacing_m": [0.1, 0.2], "bandwidth_hz": [4e9, 8e9]},
                     trials=500, seed=2, mode="list")
    ds = run_sweep(spec, scheduler="inprocess")
    assert ds.rmse.dims == ("point",) and list(ds.bandwidth_hz.values) == [4e9, 8e9]
    back = xr.open_dataset(save_sweep(ds, tmp_path / "r.nc"), engine="h5netcdf")
    _same(ds, back.load())
    assert back.attrs["fingerprint"] == spec.fingerprint
    back.close()
    rows = save_sweep(ds, tmp_path / "r.csv").read_text().splitlines()
    assert rows[0].startswith("point,") and len(rows) == 3
    SweepStore(tmp_path / "st", spec).close()
    other = SweepSpec("trilateration", grid={"spacing_m": [0.3]}, trials=5)
    with pytest.raises(ValidationError, match="another sweep"):
        SweepStore(tmp_path / "st", other)


def test_reopening_a_store_removes_a_killed_runs_temporary_files(tmp_path):
    """SIGKILL during a task file's write leaves its temporary file: reopening cleans it."""
    spec = SweepSpec("trilateration", grid={"spacing_m": [0.1]}, trials=5, seed=2)
    task = spec.tasks()[0]
    stats = run_task_stats(spec, task)
    with SweepStore(tmp_path / "st", spec) as store:
        store.save(task, stats)
        stale = store.tasks / f".{task.key}.npz.0123456789abcdef0123456789abcdef.tmp"
        stale.write_bytes(b"half a task")
        other = store.tasks / ".keep"
        other.write_bytes(b"")
    with SweepStore(tmp_path / "st", spec) as again:
        assert not stale.exists() and other.exists()
        assert again.keys() == [task.key]
        got, why = again.get(task, stats.shape)
        np.testing.assert_array_equal(got, stats)
        assert why == ""


def run_task_stats(spec, task):
    from radarloc.sweep import run_task

    return run_task(spec.study, spec.points()[task.point], task.n, spec.seed, task.spawn_key)


def test_killed_sweep_resumes_without_recomputing(tmp_path):
    toml = tmp_path / "kill.toml"
    toml.write_text(
        'schema = 1\nstudy = "association"\ntrials = 8\nseed = 5\nchunk_trials = 1\n'
        '[fixed]\nmethod = "global3"\n[grid]\nscatterers = [6, 8, 10]\n'
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "radarloc", "sweep", str(toml), "--out", str(out), "-q",
           "--scheduler", "inprocess"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    tasks = out / "tasks"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(tasks.glob("*.npz"))) < 12:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    before = {p.name: p.stat().st_mtime_ns for p in tasks.glob("*.npz")}
    assert 12 <= len(before) < 24, len(before)  # killed halfway
    spec = load_sweep_spec(toml)
    with SweepStore(out, spec) as store:
        resumed = run_sweep(spec, store=store, scheduler="inprocess")
    assert resumed.attrs["tasks_reused"] == len(before)
    assert resumed.attrs["tasks_computed"] == 24 - len(before)
    for name, mtime in before.items():  # the finished half was not recomputed
        assert (tasks / name).stat().st_mtime_ns == mtime
    _same(run_sweep(spec, scheduler="inprocess"), resumed)
    assert len(list(tasks.glob("*.npz"))) == 24 and not list(tasks.glob(".*.tmp"))


def test_studies_are_documented():
    for name, st in STUDIES.items():
        assert st.doc and st.metrics and st.params, name
        assert set(st.samples) == {s for _, s in st.metrics.values()}


def test_height_study_smoke():
    spec = SweepSpec("height", grid={"height_m": [1.0, 2.4]}, trials=2, seed=4)
    ds = run_sweep(spec, scheduler="inprocess")
    assert (ds.failed == 0).all()
    assert (abs(ds.height_bias) < 0.05).all()  # Laribi 2017's scene at 8 m, 20 dB: ~2-4 mm RMSE


@pytest.mark.filterwarnings("default")
def test_datasets_carry_cf_units_and_the_cli_shows_them(tmp_path, capsys):
    spec = SweepSpec("trilateration", grid={"method": ["two_circles"], "spacing_m": [0.1, 0.3]},
                     trials=300, seed=1)
    ds = run_sweep(spec, scheduler="inprocess")
    for k in (*ds.data_vars, "spacing_m"):
        assert ds[k].attrs["units"] and ds[k].attrs["long_name"], k
    assert ds.rmse.attrs == {"long_name": "RMS position error", "units": "m"}
    assert ds.spacing_m.attrs == {"long_name": "spacing", "units": "m"}
    assert ds.method.attrs["long_name"] == "method" and "units" not in ds.method.attrs
    toml = tmp_path / "s.toml"
    toml.write_text('schema = 1\nstudy = "trilateration"\ntrials = 300\nseed = 1\n[grid]\n'
                    'method = ["two_circles", "two_hyperbolas"]\nspacing_m = [0.1, 0.3]\n')
    assert main(["sweep", str(toml), "--out", str(tmp_path / "o"), "--scheduler", "inprocess",
                 "-q", "--plot"]) == 0
    table = capsys.readouterr().out
    assert "rmse (m)" in table and "failed (1)" in table and "0 failed" in table
    assert (tmp_path / "o" / "sweep.png").stat().st_size > 1000
    assert main(["sweep", str(toml), "--out", str(tmp_path / "o"), "--scheduler", "inprocess",
                 "-q", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["units"]["rmse"] == "m" and len(doc["points"]) == 4 and doc["failures"] == 0
    assert main(["sweep", str(toml), "--out", str(tmp_path / "o"), "--scheduler", "inprocess",
                 "-q", "--plot", "--metric", "nope"]) == 2
    assert "--metric nope" in capsys.readouterr().err
