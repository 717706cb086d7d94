"""Scenario files (TOML, schema 1): a scene, a waveform, simulation and pipeline options.

Every length key ends in ``_m``, frequencies in ``_hz``, times in ``_s``, angles in
``_deg``, RCS in ``_m2``. Unknown keys, missing keys, wrong types and impossible values are
rejected before any work, naming the key path (``sensor[2].position_m``) and what was
expected. Example (``docs/scenario.md`` lists every key)::

    schema = 1
    [waveform]
    kind = "fmcw"
    carrier_hz = 77e9
    bandwidth_hz = 3e9
    chirp_duration_s = 64e-6
    samples_per_chirp = 256
    sample_rate_hz = 4e6
    [[sensor]]
    position_m = [0.0, 0.0, 0.56]
    [[target]]
    kind = "point"
    position_m = [0.0, 3.0, 0.15]
    rcs_m2 = 1.0
    [ground]
    coefficient = -0.5
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from ..limits import COUNTS, check_count, check_range
from ..pipeline import PipelineConfig
from ..simulation import (
    AntennaPattern,
    GroundPlane,
    Scatterers,
    Scene,
    Sensor,
    beam,
    check_samples_size,
    curb,
    pedestrian,
)
from ..waveform import FMCW, SteppedFrequency
from ._read import read_small

__all__ = [
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "simulate_scenario",
    "SCENARIO_SCHEMA",
]

SCENARIO_SCHEMA = 1


class ScenarioError(ValidationError):
    """A scenario file is not valid; the message names the file and the key."""


_NUM = (int, float)


def _check_keys(where: str, table: dict, required: set, optional: set) -> None:
    _table(where, table)
    unknown = set(table) - required - optional
    if unknown:
        raise ScenarioError(
            f"{where}: unknown key(s) {sorted(unknown)}; expected some of "
            f"{sorted(required | optional)}"
        )
    missing = required - set(table)
    if missing:
        raise ScenarioError(f"{where}: missing key(s) {sorted(missing)}")


def _table(where: str, v: object) -> dict:
    if not isinstance(v, dict):
        raise ScenarioError(f"{where} must be a table, got {_show(v)}")
    return v


def _show(v: object) -> str:
    """A value for a message: its repr, cut short (a hostile file can hold megabytes)."""
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _num(
    where: str, v: object, *, positive: bool = False, integer: bool = False, kind: str | None = None
) -> float:
    """A finite number; ``kind`` names its accepted range in :data:`radarloc.limits.RANGES`."""
    if isinstance(v, bool) or not isinstance(v, _NUM):
        raise ScenarioError(f"{where} = {_show(v)} must be a finite number")
    if isinstance(v, int) and abs(v) > 2**53:  # beyond exact float64 (and np.isfinite)
        raise ScenarioError(f"{where} = {v} is too large (at most 2^53 in magnitude)")
    if not np.isfinite(v):
        raise ScenarioError(f"{where} = {v!r} must be a finite number")
    if integer and not isinstance(v, int):
        raise ScenarioError(f"{where} = {v!r} must be an integer")
    if positive and v <= 0:
        raise ScenarioError(f"{where} = {v!r} must be > 0")
    if kind is not None:
        _wrap(where, check_range, where, v, kind)
    return v


def _int(where: str, v: object, *, low: int = 1, count: str | None = None) -> int:
    """An integer ``>= low`` (``count``: also at most :data:`radarloc.limits.COUNTS`)."""
    n = int(_num(where, v, integer=True))
    if n < low:
        raise ScenarioError(f"{where} = {n} must be >= {low}")
    if count is not None:
        _wrap(where, check_count, where, n, count)
    return n


def _str(where: str, v: object, choices: tuple[str, ...] | None = None) -> str:
    if not isinstance(v, str):
        raise ScenarioError(f"{where} = {_show(v)} must be a string")
    if choices is not None and v not in choices:
        raise ScenarioError(f"{where} = {v!r} must be one of {list(choices)}")
    return v


def _bool(where: str, v: object) -> bool:
    if not isinstance(v, bool):
        raise ScenarioError(f"{where} = {_show(v)} must be true or false")
    return v


def _vec(where: str, v: object, n: int, kind: str = "coordinate") -> list[float]:
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(f"{where} = {_show(v)} must be a list of {n} numbers (metres)")
    return [float(_num(f"{where}[{i}]", x, kind=kind)) for i, x in enumerate(v)]


def _wrap(where: str, fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except ScenarioError:
        raise
    except ValidationError as exc:
        msg = str(exc)
        raise ScenarioError(msg if msg.startswith(where) else f"{where}: {msg}") from None


@dataclass(frozen=True, eq=False)
class Scenario:
    """A parsed scenario: what to simulate and how to process it."""

    scene: Scene
    waveform: FMCW | SteppedFrequency
    frames: int
    snr_db: float | None
    seed: int
    pairs: np.ndarray | None
    pipeline: PipelineConfig
    source: str
    chirp_interval: float | None = None
    chirp_offset: np.ndarray | None = None


def _waveform(t: object) -> FMCW | SteppedFrequency:
    _table("waveform", t)
    kind = _str("waveform.kind", t.get("kind"), ("fmcw", "stepped"))
    if kind == "fmcw":
        _check_keys(
            "waveform",
            t,
            {
                "kind",
                "carrier_hz",
                "bandwidth_hz",
                "chirp_duration_s",
                "samples_per_chirp",
                "sample_rate_hz",
            },
            {"chirps_per_frame", "complex_beat"},
        )
        return _wrap(
            "waveform",
            FMCW,
            carrier=_num("waveform.carrier_hz", t["carrier_hz"], kind="carrier"),
            bandwidth=_num("waveform.bandwidth_hz", t["bandwidth_hz"], kind="bandwidth"),
            chirp_duration=_num(
                "waveform.chirp_duration_s", t["chirp_duration_s"], kind="chirp_duration"
            ),
            samples_per_chirp=_int(
                "waveform.samples_per_chirp", t["samples_per_chirp"], low=2,
                count="samples_per_chirp",
            ),
            sample_rate=_num("waveform.sample_rate_hz", t["sample_rate_hz"], kind="sample_rate"),
            chirps_per_frame=_int(
                "waveform.chirps_per_frame", t.get("chirps_per_frame", 1),
                count="chirps_per_frame",
            ),
            complex_beat=_bool("waveform.complex_beat", t.get("complex_beat", True)),
        )
    if kind == "stepped":
        _check_keys("waveform", t, {"kind", "start_hz", "stop_hz", "points"}, set())
        return _wrap(
            "waveform",
            SteppedFrequency,
            start=_num("waveform.start_hz", t["start_hz"], kind="sweep_frequency"),
            stop=_num("waveform.stop_hz", t["stop_hz"], kind="sweep_frequency"),
            points=_int("waveform.points", t["points"], low=2, count="points"),
        )
    raise AssertionError(kind)  # pragma: no cover - _str checked the choices


def _sensor(i: int, t: dict) -> Sensor:
    w = f"sensor[{i}]"
    _check_keys(w, t, {"position_m"}, {"name", "role", "pattern", "beamwidth_deg", "boresight"})
    pat = AntennaPattern()
    if "pattern" in t:
        bw = _num(f"{w}.beamwidth_deg", t.get("beamwidth_deg", 180.0), kind="beamwidth_deg")
        bs = _vec(f"{w}.boresight", t.get("boresight", [0.0, 1.0, 0.0]), 3)
        kind = _str(f"{w}.pattern", t["pattern"], ("isotropic", "gaussian", "sinc"))
        pat = _wrap(w, AntennaPattern, kind, np.deg2rad(bw), tuple(bs))
    return _wrap(
        w,
        Sensor,
        tuple(_vec(f"{w}.position_m", t["position_m"], 3)),
        role=_str(f"{w}.role", t.get("role", "txrx"), ("txrx", "tx", "rx")),
        pattern=pat,
        name=_str(f"{w}.name", t.get("name", "")),
    )


def _radar(t: object, wf) -> tuple[list[Sensor], np.ndarray, float, np.ndarray]:
    """``[radar]``: a board's antennas, TDM order and chirp period -> sensors, pairs, timing."""
    from ..array import BOARDS

    _table("radar", t)
    _check_keys("radar", t, {"board", "position_m", "chirp_period_s"}, {"tx", "rx"})
    if not isinstance(wf, FMCW):
        raise ScenarioError("radar: a [radar] needs an FMCW [waveform]")
    name = _str("radar.board", t["board"], tuple(sorted(BOARDS)))
    board = BOARDS[name]
    picks = []
    for key, table in (("tx", board.tx), ("rx", board.rx)):
        v = t.get(key, list(range(1, len(table) + 1)))
        ok = isinstance(v, list) and v and len(v) <= 64
        if not ok or not all(isinstance(i, int) and not isinstance(i, bool) for i in v):
            raise ScenarioError(f"radar.{key} = {_show(v)} must be a list of 1-based {key} numbers")
        if not all(1 <= i <= len(table) for i in v):
            raise ScenarioError(f"radar.{key} = {_show(v)}: {name} has {key} 1..{len(table)}")
        picks.append(tuple(i - 1 for i in v))
    if len(set(picks[1])) != len(picks[1]):
        raise ScenarioError(f"radar.rx = {_show(t['rx'])} names a receiver twice")
    origin = _vec("radar.position_m", t["position_m"], 3)
    period = _num("radar.chirp_period_s", t["chirp_period_s"], kind="chirp_interval")
    if period < wf.samples_per_chirp / wf.sample_rate:
        raise ScenarioError(
            f"radar.chirp_period_s = {period:g} is shorter than a chirp's samples "
            f"({wf.samples_per_chirp / wf.sample_rate:g} s)"
        )
    tx, rx = board.positions(wf.wavelength, tx=picks[0], rx=picks[1], origin=origin)
    sensors = [
        Sensor(tuple(p), role=role, name=f"{name} {role.upper()}{i + 1}")
        for role, where, pick in (("tx", tx, picks[0]), ("rx", rx, picks[1]))
        for p, i in zip(where, pick, strict=True)
    ]
    n_tx, n_rx = len(tx), len(rx)
    pairs = np.array([(a, n_tx + b) for a in range(n_tx) for b in range(n_rx)], np.int64)
    return sensors, pairs, n_tx * period, pairs[:, 0] * period


def _target(i: int, t: dict) -> Scatterers:
    w = f"target[{i}]"
    _table(w, t)
    kind = _str(f"{w}.kind", t.get("kind"), ("point", "pedestrian", "curb", "beam"))
    label = _str(f"{w}.label", t.get("label", f"{kind}{i}"))
    if kind == "point":
        _check_keys(w, t, {"kind", "position_m"},
                    {"rcs_m2", "amplitude", "label", "velocity_m_s"})
        if "rcs_m2" in t and "amplitude" in t:
            raise ScenarioError(f"{w}: give rcs_m2 or amplitude, not both")
        return _wrap(
            w,
            Scatterers.point,
            _vec(f"{w}.position_m", t["position_m"], 3),
            _num(f"{w}.amplitude", t.get("amplitude", 1.0), kind="amplitude"),
            rcs=_num(f"{w}.rcs_m2", t["rcs_m2"], kind="rcs") if "rcs_m2" in t else None,
            label=label,
            velocity=_vec(f"{w}.velocity_m_s", t.get("velocity_m_s", [0.0, 0.0, 0.0]), 3,
                          "velocity"),
        )
    if kind == "pedestrian":
        _check_keys(w, t, {"kind", "ground_position_m"}, {"heights_m", "label"})
        kw = {}
        if "heights_m" in t:
            hs = t["heights_m"]
            if not isinstance(hs, list) or not hs:
                raise ScenarioError(f"{w}.heights_m must be a non-empty list of metres")
            if len(hs) > 1000:
                raise ScenarioError(f"{w}.heights_m has {len(hs)} heights; at most 1000")
            kw["heights"] = [
                _num(f"{w}.heights_m[{j}]", h, kind="length") for j, h in enumerate(hs)
            ]
        return _wrap(
            w,
            pedestrian,
            _vec(f"{w}.ground_position_m", t["ground_position_m"], 2),
            label=label,
            **kw,
        )
    if kind == "curb":
        _check_keys(w, t, {"kind", "start_m", "end_m"}, {"height_m", "spacing_m", "label"})
        return _wrap(
            w,
            curb,
            _vec(f"{w}.start_m", t["start_m"], 2),
            _vec(f"{w}.end_m", t["end_m"], 2),
            height=_num(f"{w}.height_m", t.get("height_m", 0.15), kind="length"),
            spacing=_num(f"{w}.spacing_m", t.get("spacing_m", 0.25), positive=True),
            label=label,
        )
    if kind == "beam":
        _check_keys(
            w, t, {"kind", "distance_m", "height_m"}, {"half_width_m", "spacing_m", "label"}
        )
        return _wrap(
            w,
            beam,
            _num(f"{w}.distance_m", t["distance_m"], kind="coordinate"),
            _num(f"{w}.height_m", t["height_m"], positive=True, kind="length"),
            half_width=_num(f"{w}.half_width_m", t.get("half_width_m", 4.0), kind="length"),
            spacing=_num(f"{w}.spacing_m", t.get("spacing_m", 0.25), positive=True),
            label=label,
        )
    raise AssertionError(kind)  # pragma: no cover - _str checked the choices


def parse_scenario(doc: dict, *, source: str = "<scenario>") -> Scenario:
    """Validate a scenario document (a parsed TOML table) and build its objects."""
    try:
        return _parse(doc, source)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def _parse(doc: dict, source: str) -> Scenario:
    _check_keys(
        "scenario",
        doc,
        {"schema", "waveform", "target"},
        {"ground", "simulation", "pipeline", "scene", "sensor", "radar"},
    )
    schema = doc["schema"]
    if isinstance(schema, bool) or schema != SCENARIO_SCHEMA:
        raise ScenarioError(f"schema = {_show(schema)}; this radarloc reads schema 1")
    wf = _waveform(doc["waveform"])
    if ("sensor" in doc) == ("radar" in doc):
        raise ScenarioError("give [[sensor]] tables or one [radar] (a board's antennas), not "
                            f"{'both' if 'radar' in doc else 'neither'}")
    for key in ("sensor", "target"):
        if key not in doc:
            continue
        v = doc[key]
        if not isinstance(v, list) or not v or not all(isinstance(t, dict) for t in v):
            raise ScenarioError(f"{key}: need at least one [[{key}]] table, got {_show(v)}")
    radar_pairs = timing = None
    if "radar" in doc:
        sensors, radar_pairs, *timing = _radar(doc["radar"], wf)
    else:
        if len(doc["sensor"]) > COUNTS["sensors"]:
            raise ScenarioError(
                f"sensor: {len(doc['sensor'])} [[sensor]] tables, over the limit of "
                f"{COUNTS['sensors']}"
            )
        sensors = [_sensor(i, t) for i, t in enumerate(doc["sensor"])]
    targets = [_target(i, t) for i, t in enumerate(doc["target"])]
    pts = targets[0]
    for t in targets[1:]:
        pts = pts + t
    ground = _ground(doc["ground"]) if "ground" in doc else None
    scene_opts = doc.get("scene", {})
    _check_keys("scene", scene_opts, set(), {"spreading"})
    spreading = _str("scene.spreading", scene_opts.get("spreading", "radar"), ("radar", "none"))
    scene = _wrap("scene", Scene, sensors, pts, ground=ground, spreading=spreading)
    for i, s in enumerate(sensors):
        d = np.linalg.norm(pts.positions - np.asarray(s.position), axis=1)
        if (d < 1e-3).any():
            k = int(np.argmin(d))
            raise ScenarioError(
                f"sensor[{i}] at {list(s.position)} is inside target point {pts.labels[k]!r} "
                f"({d[k]:.4f} m away); targets must be > 1 mm from sensors"
            )
    sim = doc.get("simulation", {})
    _check_keys("simulation", sim, set(),
                {"frames", "snr_db", "seed", "pairs", "chirp_interval_s"})
    if "chirp_interval_s" in sim:
        if timing is not None:
            raise ScenarioError("simulation.chirp_interval_s: the [radar] sets its own timing")
        dt = _num("simulation.chirp_interval_s", sim["chirp_interval_s"], kind="chirp_interval")
        timing = [dt, None]
    if pts.moving and timing is None:
        raise ScenarioError(
            "a target moves (velocity_m_s): give [simulation] chirp_interval_s (seconds from "
            "a chirp to the next) or a [radar] with its chirp_period_s"
        )
    frames = _int("simulation.frames", sim.get("frames", 1), count="frames")
    snr = sim.get("snr_db")
    if snr is not None:
        snr = float(_num("simulation.snr_db", snr, kind="snr_db"))
    seed = _int("simulation.seed", sim.get("seed", 0), low=0)
    pairs = _pairs(sim, radar_pairs, len(sensors))
    channels = len(pairs) if pairs is not None else len(scene.default_pairs())
    if isinstance(wf, SteppedFrequency):
        per, real = wf.points, False
    else:
        per, real = wf.samples_per_chirp * wf.chirps_per_frame, not wf.complex_beat
    _wrap("simulation", check_samples_size, f"simulation.frames = {frames}", frames, channels, per,
          real)
    cfg = _pipeline(doc.get("pipeline", {}))
    return Scenario(
        scene=scene,
        waveform=wf,
        frames=frames,
        snr_db=snr,
        seed=seed,
        pairs=pairs,
        pipeline=cfg,
        source=source,
        chirp_interval=None if timing is None else timing[0],
        chirp_offset=None if timing is None else timing[1],
    )


def _ground(g) -> GroundPlane:
    """The ``[ground]`` table: a plane at a height, by its permittivity or a coefficient."""
    _check_keys(
        "ground",
        g,
        set(),
        {"height_m", "coefficient", "permittivity_real", "permittivity_imag", "polarisation"},
    )
    kw = {"height": _num("ground.height_m", g.get("height_m", 0.0), kind="coordinate")}
    if "permittivity_real" in g:
        kw["permittivity"] = complex(
            _num("ground.permittivity_real", g["permittivity_real"], kind="permittivity_real"),
            _num(
                "ground.permittivity_imag", g.get("permittivity_imag", 0.0),
                kind="permittivity_imag",
            ),
        )
        kw["polarisation"] = _str("ground.polarisation", g.get("polarisation", "h"), ("h", "v"))
    elif "coefficient" in g:
        kw["coefficient"] = _num("ground.coefficient", g["coefficient"], kind="reflection")
    return _wrap("ground", GroundPlane, **kw)


def _pairs(sim: dict, radar_pairs, n_sensors: int):
    """``simulation.pairs`` (``[tx, rx]`` sensor indices), or the ``[radar]``'s (None: all)."""
    pairs = radar_pairs
    if "pairs" in sim and radar_pairs is not None:
        raise ScenarioError("simulation.pairs: the [radar] makes its own (every TX x RX)")
    if "pairs" in sim:
        p = sim["pairs"]
        ok = isinstance(p, list) and p and len(p) <= COUNTS["sensors"] ** 2
        ok = ok and all(isinstance(q, list) and len(q) == 2 for q in p)
        if not ok or not all(isinstance(i, int) and not isinstance(i, bool) for q in p for i in q):
            raise ScenarioError(
                f"simulation.pairs = {_show(p)} must be a list of [tx, rx] sensor indices"
            )
        pairs = np.array(p, dtype=np.int64)
        if (pairs < 0).any() or (pairs >= n_sensors).any():
            raise ScenarioError(
                f"simulation.pairs {_show(p)} index sensors outside 0..{n_sensors - 1}"
            )
    return pairs


def _pipeline(pl: dict) -> PipelineConfig:
    """The ``[pipeline]`` table: :class:`~radarloc.pipeline.PipelineConfig` by its TOML names."""
    names = {
        "estimator": "estimator",
        "order": "order",
        "association": "association",
        "sigma_m": "sigma",
        "gate": "gate",
        "height": "height",
        "sensor_height_m": "sensor_height",
        "ground_clearance_m": "ground_clearance",
        "vehicle_height_m": "vehicle_height",
        "colocated_m": "colocated",
    }
    _check_keys("pipeline", pl, set(), set(names))
    return _wrap("pipeline", PipelineConfig, **{names[k]: v for k, v in pl.items()})


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises
    ------
    ScenarioError
        Unreadable file, TOML syntax (with its line and column), or an invalid key.
    """
    p = Path(path)
    return parse_scenario(read_toml(p, "scenario"), source=str(p))


def read_toml(path: str | Path, what: str) -> dict:
    """Read a TOML file; any failure is a `ScenarioError` naming the file (and line)."""
    p = Path(path)
    raw = read_small(p, what, error=ScenarioError)
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: TOML syntax error: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{p}: TOML nested too deep to be a {what} file") from None


def simulate_scenario(scenario: Scenario):
    """Simulate the scenario's data: `FMCWData` or `SweepData` for its waveform."""
    from ..simulation import fmcw_beat, sweep_sparameters

    if isinstance(scenario.waveform, FMCW):
        return fmcw_beat(
            scenario.scene,
            scenario.waveform,
            frames=scenario.frames,
            snr_db=scenario.snr_db,
            pairs=scenario.pairs,
            rng=scenario.seed,
            chirp_interval=scenario.chirp_interval,
            chirp_offset=scenario.chirp_offset,
        )
    return sweep_sparameters(
        scenario.scene,
        scenario.waveform,
        frames=scenario.frames,
        snr_db=scenario.snr_db,
        pairs=scenario.pairs,
        rng=scenario.seed,
    )
