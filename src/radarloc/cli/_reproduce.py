"""``radarloc reproduce``: the papers' figures and tables, named here without importing them."""

from __future__ import annotations

import argparse
import textwrap
import time

from . import _options as opt
from ._common import QUIET, SEED

__all__ = ["REPRODUCTIONS", "reproductions", "run_reproduction", "add_parser", "run"]

#: Reproduction name -> what it shows (the parser's choices and help; nothing imported).
REPRODUCTIONS = {
    "shishanov-fig2": "Shishanov 2019 Fig 2: height resolution vs range (4, 8, 16 GHz)",
    "shishanov-fig6": "Shishanov 2019 Fig 6: RMSE vs sensor spacing, four methods",
    "shishanov-fig9": "Shishanov 2019 Fig 9: RMSE vs spacing, theory and simulated sweeps",
    "shishanov-fig10": "Shishanov 2019 Fig 10: RMSE vs bandwidth, theory and simulated sweeps",
    "shishanov-fig11": "Shishanov 2019 Fig 11: RMSE vs cross-range",
    "shishanov-fig12": "Shishanov 2019 Fig 12: estimated vs true height at 5 m (simulated)",
    "shishanov-table1": "Shishanov 2019 Table I: a mannequin's 2 reflection points (simulated)",
    "shishanov-table2": "Shishanov 2019 Table II: a dressed mannequin's 5 points (simulated)",
    "laribi-table1": "Laribi 2017 Table 1: multipath height errors, the paper's method and ours",
    "rabe-fig3": "Rabe 2009 Fig 3: ambiguity area vs position",
    "rabe-fig7": "Rabe 2009 Fig 7: the 8-scatterer scene through every association algorithm",
    "rabe-fig8": "Rabe 2009 Fig 8: ghosts kept and F1 vs number of scatterers",
}


def run_reproduction(name: str, a: argparse.Namespace, progress):
    """Compute reproduction ``name`` with the options of ``a`` (imports it now)."""
    from ..reproduce import laribi_table1, rabe2009
    from ..reproduce import shishanov2019 as s

    snr = (lambda d: d) if a.snr_db is None else (lambda d: a.snr_db)
    est = (lambda d: d) if a.estimates is None else (lambda d: a.estimates)
    runs = {
        "shishanov-fig2": lambda: s.fig2(),
        "shishanov-fig6": lambda: s.fig6(),
        "shishanov-fig9": lambda: s.fig9(samples=est(100), rng=a.seed, progress=progress("fig9")),
        "shishanov-fig10": lambda: s.fig10(
            samples=est(100), rng=a.seed, progress=progress("fig10")
        ),
        "shishanov-fig11": lambda: s.fig11(),
        "shishanov-fig12": lambda: s.fig12(
            snr_db=snr(30.0), samples=est(20), rng=a.seed, progress=progress("fig12")
        ),
        "shishanov-table1": lambda: s.mannequin_table("I", snr_db=snr(30.0), rng=a.seed),
        "shishanov-table2": lambda: s.mannequin_table("II", snr_db=snr(30.0), rng=a.seed),
        "laribi-table1": lambda: laribi_table1(
            estimates=est(10), snr_db=a.snr_db, rng=a.seed, progress=progress("cells")
        ),
        "rabe-fig3": lambda: s.rabe_fig3(),
        "rabe-fig7": lambda: rabe2009.fig7(snr_db=snr(35.0), rng=a.seed),
        "rabe-fig8": lambda: rabe2009.fig8(
            trials=est(20), snr_db=snr(35.0), rng=a.seed, progress=progress("sizes")
        ),
    }
    return runs[name]()


def reproductions() -> dict:
    """Map name -> (description, runner(args) -> result with format(), csv(), plot(ax))."""
    return {
        k: (v, lambda a, k=k: run_reproduction(k, a, lambda what: None))
        for k, v in REPRODUCTIONS.items()
    }


def add_parser(command) -> argparse.ArgumentParser:
    """The ``reproduce`` command's options (``command(name, help, ...)`` makes its parser)."""
    p = command(
        "reproduce",
        "reproduce a paper's table or figure by simulation (or all of them)",
        textwrap.fill(
            "Print a paper's result beside ours; --out writes NAME.csv and NAME.png (and a "
            "manifest). 'all' runs every one and writes to --out (radarloc-reproduce if not "
            "given).",
            88,
        )
        + "\n\n"
        + "\n".join(f"  {k}: {v}" for k, v in REPRODUCTIONS.items()),
        raw=True,
    )
    p.add_argument("name", choices=[*REPRODUCTIONS, "all"], metavar="NAME",
                   help="a reproduction (listed above) or all")
    p.add_argument(
        "--estimates",
        type=opt.bounded_int(1, 1_000_000),
        default=None,
        help="Monte Carlo size: estimates per cell (laribi-table1, default 10), scenes per "
        "size (rabe-fig8, default 20), sweeps per point (shishanov-fig9/10: 100, fig12: 20)",
    )
    p.add_argument("--seed", default=0, **SEED)
    p.add_argument("--out", "--output", default=None, help="folder for NAME.csv + NAME.png")
    p.add_argument("--force", action="store_true", help="overwrite another run's output folder")
    p.add_argument(
        "--snr-db",
        type=opt.bounded_float(-50.0, 150.0, unit="dB"),
        default=None,
        help="per-sample SNR in dB (laribi-table1: direct echo at 5 m, default from the radar "
        "equation, 22.7 dB; simulated stack figures: per frequency point, default 30)",
    )
    p.add_argument("--format", choices=("table", "json"), default="table",
                   help="what to print: the paper's table beside ours, or its rows as JSON")
    p.add_argument("--quiet", "-q", **QUIET)
    return p


def run(args: argparse.Namespace) -> int:
    """Print each reproduction; with ``--out`` write NAME.csv and NAME.png (a manifest last)."""
    from ._common import _WRITTEN, _extra_missing, _progress_bar, _status, png_bytes

    names = list(REPRODUCTIONS) if args.name == "all" else [args.name]
    if args.name == "all" and args.out is None:
        args.out = "radarloc-reproduce"
    folder = None
    if args.out is not None:
        from ..io.outdir import OutputFolder

        files = [f"{n}.{ext}" for n in names for ext in ("csv", "png")]
        run = {"command": "reproduce"}  # every reproduction may share one folder
        folder = OutputFolder(args.out, run=run, files=files, force=args.force)
    no_plot = _extra_missing("matplotlib", "plot", "the PNG figures")

    def progress(what):
        bar, t0 = _progress_bar(args, "  " + what, unit="steps"), time.perf_counter()
        return lambda done, total: bar(done, total, time.perf_counter() - t0)

    t_all = time.perf_counter()
    try:
        if folder is not None and no_plot:
            _status(args, f"radarloc: note: {no_plot}; writing CSV files only")
        for k, name in enumerate(names):
            t0 = time.perf_counter()
            if len(names) > 1:
                _status(args, f"[{k + 1}/{len(names)}] {name} ...")
            res = run_reproduction(name, args, progress)
            if getattr(args, "format", "table") == "json":
                print(_json(name, res))
            else:
                every = max(1, res.x.size // 12) if hasattr(res, "x") else None
                print(res.format(every=every) if every else res.format())
            if folder is not None:
                csv = folder.write(f"{name}.csv", res.csv())
                _WRITTEN.append(str(csv))
                if not no_plot:
                    png = folder.write(f"{name}.png", png_bytes(lambda ax, r=res: r.plot(ax=ax)))
                    _WRITTEN.append(str(png))
                wrote = f"wrote {csv}" + ("" if no_plot else f" and {png}")
                # stdout holds the JSON alone with --format json
                if getattr(args, "format", "table") == "json":
                    _status(args, wrote)
                else:
                    print(wrote)
            if len(names) > 1:
                print()
                took = time.perf_counter() - t0
                _status(args, f"[{k + 1}/{len(names)}] {name} done in {took:.1f} s")
        if folder is not None:
            folder.commit()
    finally:
        if folder is not None:
            folder.close()
    if len(names) > 1:
        _status(args, f"all {len(names)} reproductions in {time.perf_counter() - t_all:.0f} s")
    return 0


def _json(name: str, res) -> str:
    """A reproduction as JSON: its CSV table as records (numbers as numbers)."""
    import csv
    import io
    import json

    def cell(v: str):
        try:
            f = float(v)
        except ValueError:
            return v
        return f if f == f else None  # NaN: null

    rows = list(csv.DictReader(io.StringIO(res.csv())))
    return json.dumps({"reproduction": name, "rows": [{k: cell(v) for k, v in r.items()}
                                                      for r in rows]}, indent=1)
