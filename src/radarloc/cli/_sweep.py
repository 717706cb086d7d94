"""``radarloc sweep``: a Monte Carlo sweep into a resumable store, quiet when interrupted."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import _WRITTEN, _extra_missing, _progress_bar, _require, _status

__all__ = ["cmd_sweep"]


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a sweep TOML; on an interruption, say how much of it the store holds."""
    _require("xarray", "sweep", "Sweeps")
    from ..errors import ValidationError
    from ..io.sweep import SweepStore, load_sweep_spec
    from ..sweep import STUDIES

    if args.list:
        for name, st in STUDIES.items():
            print(f"{name}: {st.doc}")
            for k, v in st.params.items():
                print(f"    {k} = {v!r}")
            print(f"    metrics: {', '.join(st.metrics)}\n")
        return 0
    if args.spec is None:
        raise ValidationError("give a sweep TOML file (or --list to see the studies)")
    spec = load_sweep_spec(args.spec)
    scheduler = args.scheduler
    no_dask = _extra_missing("distributed", "sweep", "Dask clusters")
    if no_dask:
        if scheduler != "auto" and scheduler != "inprocess":
            raise ValidationError(f"--scheduler {scheduler}: {no_dask}")
        _status(args, f"radarloc: note: {no_dask}; running the tasks in this process")
        scheduler = "inprocess"
    out = Path(args.out)
    with SweepStore(out, spec) as store:
        return _run(args, spec, scheduler, out, store)


def _run(args, spec, scheduler, out, store) -> int:
    from ..io.sweep import save_sweep
    from ..sweep import run_sweep

    n_tasks = spec.n_tasks
    have = len(store.keys())
    _status(
        args,
        f"sweep {args.spec}: study {spec.study}, {'x'.join(map(str, spec.shape))} points x "
        f"{spec.trials} trials = {n_tasks} tasks ({have} already done in {out})",
    )
    try:
        ds = run_sweep(
            spec,
            store=store,
            scheduler=scheduler,
            workers=args.workers,
            retries=args.retries,
            progress=_progress_bar(args, "sweep"),
        )
    except BaseException as exc:
        if isinstance(exc, Exception):
            raise
        # an interruption (Ctrl-C, SIGTERM): say what the store holds
        if sys.stderr.isatty() and not getattr(args, "quiet", False):
            sys.stderr.write("\n")  # after the bar, redrawn in place
        done = len(store.keys())
        _WRITTEN.append(
            f"{done} of {n_tasks} tasks in {store.tasks} (the same command resumes the sweep)"
        )
        raise
    nc = None
    if _extra_missing("h5netcdf", "sweep", "NetCDF files"):
        _status(args, "radarloc: note: h5netcdf is not installed: sweep.nc not written")
    else:
        nc = save_sweep(ds, out / "sweep.nc")
        _WRITTEN.append(str(nc))
    csv = save_sweep(ds, out / "sweep.csv")
    _WRITTEN.append(str(csv))
    df = ds.to_dataframe()
    with __import__("pandas").option_context("display.width", 160, "display.max_rows", 60):
        print(df.to_string(float_format=lambda v: f"{v:.4g}"))
    fails = json.loads(ds.attrs["failures"])
    discarded = json.loads(ds.attrs["tasks_discarded"])
    for why in discarded[:5]:
        _status(args, f"radarloc: note: {why}")
    print(
        f"\n{ds.attrs['tasks_computed']} tasks computed, {ds.attrs['tasks_reused']} reused"
        + (f" ({len(discarded)} stored ones set aside)" if discarded else "")
        + f", {len(fails)} failed; wrote {', '.join(_WRITTEN)}"
    )
    for f in fails:
        print(
            f"failed: point {f['point']} chunk {f['chunk']} {f['params']}: {f['error']}",
            file=sys.stderr,
        )
    return 1 if fails else 0
