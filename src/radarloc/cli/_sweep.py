"""``radarloc sweep``: a Monte Carlo sweep into a resumable store, quiet when interrupted."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import _options as opt
from ._common import _WRITTEN, QUIET, _extra_missing, _progress_bar, _require, _status

__all__ = ["add_parser", "run"]


def add_parser(command) -> argparse.ArgumentParser:
    """The ``sweep`` command's options (``command(name, help, ...)`` makes its parser)."""
    p = command(
        "sweep",
        "Monte Carlo parameter sweep (embedded Dask cluster or an existing scheduler)",
        "Run a sweep TOML (docs/sweeps.md): a grid of study parameters x trials. Finished "
        "tasks are kept in --out/tasks, so an interrupted sweep re-run with the same --out "
        "computes only what is missing; results go to --out/sweep.nc and sweep.csv.",
    )
    p.add_argument("spec", nargs="?", default=None, help="sweep TOML file")
    p.add_argument("--out", "--output", default="radarloc-sweep", help="output folder")
    p.add_argument(
        "--scheduler",
        default="auto",
        help="auto (in-process for one task, else a LocalCluster), inprocess, local, or a "
        "Dask scheduler address tcp://HOST:PORT",
    )
    p.add_argument(
        "--workers", type=opt.bounded_int(1, 1024), default=None,
        help="LocalCluster workers (default: the machine's cores)",
    )
    p.add_argument(
        "--retries", type=opt.bounded_int(0, 100), default=2, help="retries of a failing task"
    )
    p.add_argument("--list", action="store_true", help="list the studies and their parameters")
    p.add_argument(
        "--format", choices=("table", "json"), default="table",
        help="what to print: the table (units in the headers) or JSON",
    )
    p.add_argument(
        "--plot", action="store_true",
        help="also write sweep.png: --metric against the grid's numeric parameter",
    )
    p.add_argument("--metric", default=None,
                    help="the metric --plot draws (default: the study's first)")
    p.add_argument("--quiet", "-q", **QUIET)
    return p


def run(args: argparse.Namespace) -> int:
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
    fails = json.loads(ds.attrs["failures"])
    discarded = json.loads(ds.attrs["tasks_discarded"])
    if args.plot:
        _plot(args, ds, out)
    df = ds.to_dataframe()
    if args.format == "json":
        rows = df.reset_index().to_dict(orient="records")
        print(json.dumps({
            "study": ds.attrs["study"], "trials_per_point": int(ds.attrs["trials_per_point"]),
            "units": {k: ds[k].attrs.get("units", "") for k in (*ds.data_vars, *spec.grid)},
            "points": [{k: (None if isinstance(v, float) and v != v else v)
                        for k, v in r.items()} for r in rows],
            "tasks_computed": int(ds.attrs["tasks_computed"]),
            "tasks_reused": int(ds.attrs["tasks_reused"]), "failures": len(fails),
        }, indent=1, default=float))
    else:
        # every column headed with its units, as the dataset's attributes give them
        df = df.rename(columns={k: f"{k} ({ds[k].attrs['units']})" for k in df.columns
                                if ds[k].attrs.get("units")})
        with __import__("pandas").option_context("display.width", 200, "display.max_rows", 60):
            print(df.to_string(float_format=lambda v: f"{v:.4g}"))
        print(
            f"\n{ds.attrs['tasks_computed']} tasks computed, {ds.attrs['tasks_reused']} reused"
            + (f" ({len(discarded)} stored ones set aside)" if discarded else "")
            + f", {len(fails)} failed"
        )
    for why in discarded[:5]:
        _status(args, f"radarloc: note: {why}")
    _status(args, f"wrote {', '.join(_WRITTEN)}")
    for f in fails:
        print(
            f"failed: point {f['point']} chunk {f['chunk']} {f['params']}: {f['error']}",
            file=sys.stderr,
        )
    return 1 if fails else 0


def _plot(args, ds, out) -> None:
    import numpy as np

    """sweep.png: a metric against the grid's numeric parameter, a line per other value."""
    missing = _extra_missing("matplotlib", "plot", "sweep --plot")
    if missing:
        _status(args, f"radarloc: note: {missing}; sweep.png not written")
        return
    from ..errors import ValidationError
    from ..io._atomic import atomic_write_bytes
    from ._common import png_bytes

    metric = args.metric or next(iter(ds.data_vars))
    if metric not in ds.data_vars:
        raise ValidationError(f"--metric {metric}: the sweep has {list(ds.data_vars)}")
    v = ds[metric]
    numeric = [d for d in v.dims if np.issubdtype(ds[d].dtype, np.number)]
    if not numeric:
        raise ValidationError(f"--plot needs a numeric parameter on the grid; {v.dims} are not")
    x = numeric[-1]

    def draw(ax):
        other = [d for d in v.dims if d != x]
        series = v.stack(line=other) if other else v.expand_dims(line=[""])
        for i in range(series.sizes["line"]):
            s = series.isel(line=i)
            name = ", ".join(f"{d} {s[d].item()}" for d in other) if other else metric
            ax.plot(ds[x].values, s.transpose(x).values, "o-", color=f"C{i % 10}", label=name)
            theory = {"rmse": "crlb", "rmse_x": "crlb_x", "rmse_y": "crlb_y"}.get(metric)
            if theory in ds.data_vars:
                t = ds[theory].stack(line=other).isel(line=i) if other else ds[theory]
                ax.plot(ds[x].values, t.transpose(x).values, "--", color=f"C{i % 10}", lw=0.8)
        unit = v.attrs.get("units")
        ax.set_xlabel(f"{ds[x].attrs.get('long_name', x)}"
                      + (f" ({ds[x].attrs['units']})" if ds[x].attrs.get("units") else ""))
        ax.set_ylabel(f"{v.attrs.get('long_name', metric)}" + (f" ({unit})" if unit else ""))
        if np.nanmin(v.values) > 0:
            ax.set_yscale("log")
        ax.set_title(f"sweep of {ds.attrs['study']}" + (" (dashed: first-order theory)"
                     if metric in ("rmse", "rmse_x", "rmse_y") else ""), fontsize="small")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small")

    path = atomic_write_bytes(out / "sweep.png", png_bytes(draw))
    _WRITTEN.append(str(path))
