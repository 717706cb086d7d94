"""Run every fuzz target and print how many inputs each tried and what happened.

Usage: ``python fuzz/run.py [--examples N] [--seed S] [--target NAME]`` (``make fuzz``:
1000 a target, over 10,000 in all). Exit 1 if any input gave an unexpected outcome: an
exception other than a radarloc error (a numpy RuntimeWarning counts), a failed sanity
assertion, more than ``--timeout``
seconds, or a memory blow-up (the address space is capped at ``--memory-gib``; radarloc's
own limit, ``RADARLOC_MAX_MEMORY``, is 256 MiB here, so every large request an input implies
must be refused before it is allocated).
"""

from __future__ import annotations

import argparse
import os
import resource
import signal
import sys
import time
import traceback
import warnings
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))

import targets  # noqa: E402

from radarloc import RadarlocError  # noqa: E402


class Hang(BaseException):
    """An input ran past the time limit."""


def _alarm(signum, frame):
    raise Hang()


def run_target(name: str, fn, *, examples: int, seed: int, timeout: float) -> dict:
    """Feed ``examples`` inputs to one target; returns its counts and unexpected outcomes."""
    counts = {"inputs": 0, "ok": 0, "radarloc_error": 0, "unexpected": 0, "slowest_s": 0.0}
    bad: list[str] = []

    @settings(
        max_examples=examples,
        deadline=None,
        database=None,
        derandomize=False,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(data=st.data())
    def body(data):
        counts["inputs"] += 1
        t = time.perf_counter()
        signal.setitimer(signal.ITIMER_REAL, timeout)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)  # numpy's, from deep inside
                fn(data)
            counts["ok"] += 1
        except RadarlocError:
            counts["radarloc_error"] += 1
        except Hang:
            counts["unexpected"] += 1
            bad.append(f"hang > {timeout} s")
        except MemoryError:
            counts["unexpected"] += 1
            bad.append("memory blow-up")
        except Exception:
            counts["unexpected"] += 1
            bad.append(traceback.format_exc(limit=4))
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            counts["slowest_s"] = max(counts["slowest_s"], time.perf_counter() - t)

    body._hypothesis_internal_use_seed = seed  # reproducible runs
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        body()
    finally:
        signal.signal(signal.SIGALRM, old)
    counts["examples_of_failures"] = bad[:5]
    return counts


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--examples", type=int, default=1000, help="inputs a target (default 1000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--target", default=None, help="run only this target")
    p.add_argument("--timeout", type=float, default=20.0, help="seconds an input may take")
    p.add_argument("--memory-gib", type=float, default=8.0, help="address-space cap")
    args = p.parse_args(argv)
    cap = int(args.memory_gib * 2**30)
    # radarloc's own budget, far below the address-space cap: a request it implies beyond
    # it must be refused with a radarloc error before anything is allocated
    os.environ.setdefault("RADARLOC_MAX_MEMORY", "256MiB")
    resource.setrlimit(resource.RLIMIT_AS, (cap, resource.getrlimit(resource.RLIMIT_AS)[1]))
    chosen = {k: v for k, v in targets.TARGETS.items() if args.target in (None, k)}
    if not chosen:
        p.error(f"no target {args.target!r}; targets: {sorted(targets.TARGETS)}")
    total = {"inputs": 0, "radarloc_error": 0, "unexpected": 0}
    print(
        f"{'target':<26} {'inputs':>7} {'ok':>6} {'rejected':>9} {'UNEXPECTED':>10} "
        f"{'slowest s':>9}"
    )
    failures = []
    t0 = time.perf_counter()
    for name, fn in chosen.items():
        c = run_target(name, fn, examples=args.examples, seed=args.seed, timeout=args.timeout)
        for k in total:
            total[k] += c[k]
        print(
            f"{name:<26} {c['inputs']:>7} {c['ok']:>6} {c['radarloc_error']:>9} "
            f"{c['unexpected']:>10} {c['slowest_s']:>9.3f}",
            flush=True,
        )
        failures += [(name, f) for f in c["examples_of_failures"]]
    print(
        f"\n{total['inputs']} inputs in {time.perf_counter() - t0:.0f} s: "
        f"{total['radarloc_error']} rejected with a radarloc error, "
        f"{total['unexpected']} unexpected"
    )
    for name, f in failures:
        print(f"\n--- {name} ---\n{f}")
    return 1 if total["unexpected"] else 0


if __name__ == "__main__":
    sys.exit(main())
