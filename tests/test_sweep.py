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

from radarloc.analysis.sweep import STUDIES, SweepSpec, run_sweep  # noqa: E402
from radarloc.cli import main  # noqa: E402
from radarloc.errors import ValidationError  # noqa: E402
from radarloc.io.sweep import SweepStore, load_sweep_spec, save_sweep  # noqa: E402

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
    # Oracle: 000's first-order propagation (analysis.method_covariance). For the two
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
    # (the 000 Fig 6 ordering is kept, and Monte Carlo says by how much).
    small = ds.sel({"method": "two_hyperbolas", "spacing_m": 0.05})
    assert float(small.rmse / small.crlb) > 10
    assert float(ds.rmse.sel({"method": "two_circles", "spacing_m": 0.05})) < float(small.rmse)


def test_failing_tasks_are_reported_and_the_rest_completes(tmp_path, capsys):
    spec = SweepSpec("association", grid={"method": ["global2", "bogus"]}, trials=2, seed=1,
                     fixed={"scatterers": 3})
    ds = run_sweep(spec, scheduler="inprocess", retries=1)
    fails = json.loads(ds.attrs["failures"])
    assert len(fails) == 1 and fails[0]["params"]["method"] == "bogus"
    assert "ValidationError" in fails[0]["error"] and "'bogus'" in fails[0]["error"]
    good, bad = ds.sel({"method": "global2"}), ds.sel({"method": "bogus"})
    assert float(good.trials) == 2 and float(bad.trials) == 0
    assert np.isnan(float(bad.f1)) and np.isfinite(float(good.f1))
    toml = tmp_path / "s.toml"
    toml.write_text('schema = 1\nstudy = "association"\ntrials = 2\n[fixed]\nscatterers = 3\n'
                    '[grid]\nmethod = ["global2", "bogus"]\n')
    assert main(["sweep", str(toml), "--out", str(tmp_path / "o"), "-q", "--retries", "0"]) == 1
    assert "failed: point 1" in capsys.readouterr().err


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
    SweepStore(tmp_path / "st", spec)
    other = SweepSpec("trilateration", grid={"spacing_m": [0.3]}, trials=5)
    with pytest.raises(ValidationError, match="another sweep"):
        SweepStore(tmp_path / "st", other)


def test_reopening_a_store_removes_a_killed_runs_temporary_files(tmp_path):
    """SIGKILL during a task file's write leaves its temporary file: reopening cleans it."""
    spec = SweepSpec("trilateration", grid={"spacing_m": [0.1]}, trials=5, seed=2)
    store = SweepStore(tmp_path / "st", spec)
    store.save("p000000-c00000", np.arange(3.0))
    stale = store.tasks / ".p000000-c00001.npy.0123456789abcdef0123456789abcdef.tmp"
    stale.write_bytes(b"half a task")
    other = store.tasks / ".keep"
    other.write_bytes(b"")
    again = SweepStore(tmp_path / "st", spec)
    assert not stale.exists() and other.exists()
    assert again.keys() == ["p000000-c00000"]
    np.testing.assert_array_equal(again.load("p000000-c00000"), np.arange(3.0))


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
    while time.time() < deadline and len(list(tasks.glob("*.npy"))) < 12:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    before = {p.name: p.stat().st_mtime_ns for p in tasks.glob("*.npy")}
    assert 12 <= len(before) < 24, len(before)  # killed halfway
    spec = load_sweep_spec(toml)
    resumed = run_sweep(spec, store=SweepStore(out, spec), scheduler="inprocess")
    assert resumed.attrs["tasks_reused"] == len(before)
    assert resumed.attrs["tasks_computed"] == 24 - len(before)
    for name, mtime in before.items():  # the finished half was not recomputed
        assert (tasks / name).stat().st_mtime_ns == mtime
    _same(run_sweep(spec, scheduler="inprocess"), resumed)
    assert len(list(tasks.glob("*.npy"))) == 24 and not list(tasks.glob(".*.tmp"))


def test_studies_are_documented():
    for name, st in STUDIES.items():
        assert st.doc and st.metrics and st.params, name
        assert set(st.samples) == {s for _, s in st.metrics.values()}


def test_height_study_smoke():
    spec = SweepSpec("height", grid={"height_m": [1.0, 2.4]}, trials=2, seed=4)
    ds = run_sweep(spec, scheduler="inprocess")
    assert (ds.failed == 0).all()
    assert (abs(ds.height_bias) < 0.05).all()  # 001's scene at 8 m, 20 dB: ~2-4 mm RMSE
