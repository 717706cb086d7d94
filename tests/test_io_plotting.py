"""Touchstone round trip and `radarloc tof`; plotting functions return what they drew."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from radarloc import ValidationError  # noqa: E402
from radarloc.association import associate, two_antenna_model  # noqa: E402
from radarloc.cli import main  # noqa: E402
from radarloc.constants import C  # noqa: E402
from radarloc.io import read_touchstone, write_touchstone  # noqa: E402
from radarloc.plotting import plot_association, plot_objects, plot_range_profile  # noqa: E402
from radarloc.simulation import Scatterers, Scene, Sensor, fmcw_beat, sweep_sparameters  # noqa: E402
from radarloc.spectral import beat_ranges, sweep_delays  # noqa: E402
from radarloc.waveform import FMCW, SteppedFrequency  # noqa: E402


@pytest.fixture
def two_port(tmp_path):
    ants = [Sensor((-0.5, 0, 0)), Sensor((0.5, 0, 0))]
    pts = Scatterers(np.array([[-2.0, 4.0, 0], [3.0, 6.0, 0]]), [1, 1], ("a", "b"))
    data = sweep_sparameters(Scene(ants, pts), SteppedFrequency(1e9, 3e9, 401), snr_db=40,
                             pairs=[(0, 0), (1, 0), (0, 1), (1, 1)], rng=0)
    return data, write_touchstone(tmp_path / "two.s2p", data)


def test_touchstone_round_trip_and_tof(two_port, capsys):
    data, path = two_port
    back = read_touchstone(path)
    np.testing.assert_allclose(back.s, data.s, atol=1e-12)
    np.testing.assert_array_equal(back.pairs, data.pairs)
    for p in range(4):
        r = sweep_delays(back.s[0, p], back.sweep, method="prony", order=2)
        np.testing.assert_allclose(np.sort(r.delays * C), np.sort(data.truth.lengths[p, :, 0]),
                                   atol=2e-3)
    assert main(["tof", str(path), "--order", "2"]) == 0
    out = capsys.readouterr().out
    assert "S21" in out and "S11" in out


def test_touchstone_errors(tmp_path):
    with pytest.raises(ValidationError, match="no such Touchstone"):
        read_touchstone(tmp_path / "none.s2p")
    bad = tmp_path / "bad.s2p"
    bad.write_text("# GHz S RI R 50\n1 2 3\nnot numbers\n")
    with pytest.raises(ValidationError, match="not a readable Touchstone"):
        read_touchstone(bad)
    assert main(["tof", str(bad)]) == 2


def test_plots_return_their_artists(two_port):
    data, _ = two_port
    model = two_antenna_model(np.array([[-0.5, 0.0], [0.5, 0.0]]))
    det = [np.sort(sweep_delays(data.s[0, p], data.sweep, order=2).delays * C)
           for p in (0, 3, 1)]
    res = associate(det, model, sigma=0.01)
    fig, ax = plt.subplots()
    drawn = plot_association(res, [[-0.5, 0], [0.5, 0]], truth=[[-2, 4], [3, 6]], ax=ax)
    assert drawn["real"] is not None and drawn["truth"] is not None
    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
             sample_rate=4e6)
    x = fmcw_beat(Scene([Sensor((0, 0, 0.5))], Scatterers.point((0, 4.0, 0.5))), w,
                  snr_db=20, rng=1).samples[0, 0, 0]
    lines = plot_range_profile(x, w, estimate=beat_ranges(x, w), ax=ax)
    assert len(lines["estimates"]) == 1
    plt.close(fig)
    from radarloc.pipeline import Pipeline
    from radarloc.scenario import builtin_scene

    objs = Pipeline().run(builtin_scene().fmcw_data)
    out = plot_objects(objs)
    assert out["objects"].get_offsets().shape == (2, 2)
    plt.close("all")


def test_npz_round_trip_both_kinds(two_port, tmp_path):
    from radarloc.io import load_npz, save_npz

    data, _ = two_port
    back = load_npz(save_npz(tmp_path / "sweep.npz", data))
    np.testing.assert_array_equal(back.s, data.s)
    assert back.sweep == data.sweep
    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=64,
             sample_rate=1e6, chirps_per_frame=2, complex_beat=False)
    f = fmcw_beat(Scene([Sensor((0, 0, 0.5))], Scatterers.point((0, 4.0, 0.5))), w, frames=3,
                  snr_db=20, rng=1)
    back = load_npz(save_npz(tmp_path / "beat.npz", f))
    np.testing.assert_array_equal(back.samples, f.samples)
    assert back.waveform == w
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValidationError, match="not an .npz archive"):
        load_npz(bad)
    with pytest.raises(ValidationError, match="no such file"):
        load_npz(tmp_path / "none.npz")


def test_geometry_covariance_and_height_finder_plots(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from radarloc.association import associate
    from radarloc.geometry import Circle, Ellipse, Hyperbola, MeasurementModel
    from radarloc.multipath import height_finder
    from radarloc.plotting import (
        plot_association,
        plot_conics,
        plot_covariance,
        plot_height_finder,
    )
    from radarloc.simulation import GroundPlane, Scatterers, Scene, Sensor, fmcw_beat
    from radarloc.waveform import FMCW

    fig, axes = plt.subplots(1, 3, figsize=(12, 4))
    cs = plot_conics(
        [Circle([0, 0], 5.0), Ellipse([-1, 0], [1, 0], 10.1), Hyperbola([-1, 0], [1, 0], 0.5)],
        extent=(-6, 6, -6, 6),
        ax=axes[0],
    )
    assert len(cs) == 3 and all(len(c.allsegs[0]) >= 1 for c in cs)  # each curve drawn
    lines = plot_covariance([[0, 5.0], [1, 4.0], [np.nan, 1]],
                            [np.diag([0.01, 0.04])] * 3, n_sigma=2, ax=axes[0])
    assert len(lines) == 2  # the NaN point is skipped
    x, y = lines[0].get_data()
    np.testing.assert_allclose([x.max() - x.min(), y.max() - y.min()], [0.4, 0.8], rtol=1e-3)
    s = np.array([[-0.5, 0.0], [0.0, 0.0], [0.5, 0.0]])
    model = MeasurementModel.monostatic(s)
    truth = np.array([[-1.0, 4.0], [1.5, 6.0]])
    res = associate([model.predict(truth)[:, m] for m in range(3)], model, sigma=0.002)
    drawn = plot_association(res, s, truth=truth, covariance=True, ax=axes[1])
    assert len(drawn["covariance"]) == int((res.label == "real").sum()) == 2
    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
             sample_rate=4e6, chirps_per_frame=1)
    scene = Scene([Sensor((0, 0, 0.56))], Scatterers.point((0, 6.0, 2.4), rcs=10.0),
                  ground=GroundPlane(coefficient=-0.5))
    data = fmcw_beat(scene, w, frames=1, snr_db=30.0, rng=0)
    hr = height_finder(data.samples[0, 0], w, sensor_height=0.56)
    out = plot_height_finder(data.samples[0, 0], w, hr, ax=axes[2])
    assert len(out["direct"]) == len(hr) == 1 and len(out["indirect"]) == 2
    assert "2.40" in out["labels"][0].get_text()
    fig.savefig(tmp_path / "p.png")
    plt.close(fig)


def _inside(inner, outer):
    return (inner.x0 >= outer.x0 - 1 and inner.y0 >= outer.y0 - 1 and inner.x1 <= outer.x1 + 1
            and inner.y1 <= outer.y1 + 1)


def _legend_clear_of_data(fig, ax, points):
    """The legend lies inside the figure and over none of the points (data coordinates)."""
    fig.canvas.draw()
    leg = ax.get_legend().get_window_extent()
    assert _inside(leg, fig.bbox), (leg, fig.bbox)
    disp = ax.transData.transform(np.asarray(points, float))
    over = (disp[:, 0] >= leg.x0) & (disp[:, 0] <= leg.x1) & (disp[:, 1] >= leg.y0) & (
        disp[:, 1] <= leg.y1)
    assert not over.any()


def test_objects_figure_has_what_a_reader_needs():
    from radarloc.pipeline import ObjectList

    pos = np.array([[0.0, 3.0, 0.15], [0.2, 6.0, 2.4], [1.0, 5.0, 1.0], [0.2, 6.0, -2.4]])
    cov = np.zeros((4, 3, 3))
    cov[:, 1, 1], cov[:, 2, 2], cov[:, 0, 0] = 0.01**2, 0.05**2, 0.02**2
    objs = ObjectList(pos, cov, np.array(["real", "real", "ambiguous", "ghost"]), np.zeros(4),
                      np.array(["drive_over", "drive_under", "unknown", "unknown"]),
                      np.full(4, "height:exact"), velocity=[0.0, 0.0, -1.5, 0.0])
    fig = plt.figure(figsize=(7.5, 4.5))
    ax = fig.add_subplot()
    out = objs.plot(ax=ax, sensors=[[0, 0, 0.56]], ground_clearance=0.18, vehicle_height=2.1)
    assert ax.get_xlabel() == "range y (m)" and ax.get_ylabel() == "height z (m)"
    assert len(out["ellipses"]) == 3 and out["ghosts"] is not None
    assert [ln.get_label() for ln in out["lines"]] == ["ground", "ground clearance",
                                                      "vehicle height"]
    assert len(out["texts"]) == 4 and out["texts"][3].get_text() == "3 ghost"
    fig.tight_layout()
    _legend_clear_of_data(fig, ax, pos[:, [1, 2]])
    # the plan view: equal aspect, velocities as arrows
    fig2 = plt.figure(figsize=(7.5, 4.5))
    ax2 = fig2.add_subplot()
    out2 = objs.plot(ax=ax2, view="plan")
    assert ax2.get_aspect() == 1.0 and out2["velocity"] is not None
    assert ax2.get_xlabel() == "cross-range x (m)"
    fig2.tight_layout()
    _legend_clear_of_data(fig2, ax2, pos[:, [0, 1]])
    plt.close("all")
    with pytest.raises(ValidationError, match="view='top'"):
        objs.plot(view="top")


def test_range_doppler_figure():
    import tdm_oracle as O
    from radarloc.array import detect_mimo
    from radarloc.data import FMCWData

    w = FMCW(carrier=O.F0, bandwidth=O.SLOPE * O.N / O.FS, chirp_duration=O.N / O.FS,
             samples_per_chirp=O.N, sample_rate=O.FS, chirps_per_frame=O.LOOPS)
    tx, rx = O.single_row()
    x, _ = O.beats([((1.0, 6.0, 0.0), (0.0, 2.0, 0.0), 1.0)], tx, rx, snr_db=10.0, rng=1)
    d = FMCWData(x, w, [(i, 3 + j) for i in range(3) for j in range(4)], np.vstack([tx, rx]),
                 chirp_interval=3 * O.TC, chirp_offset=np.repeat(np.arange(3), 4) * O.TC)
    det = detect_mimo(d)
    fig = plt.figure(figsize=(7.5, 4.5))
    ax = fig.add_subplot()
    out = det.plot(ax=ax)
    assert ax.get_xlabel() == "range (m)" and ax.get_ylabel() == "radial velocity (m/s)"
    assert out["colorbar"].ax.get_ylabel().startswith("power (dB")
    assert out["estimates"].get_offsets().shape == (len(det), 2)
    fig.canvas.draw()
    leg = ax.get_legend().get_window_extent()
    assert _inside(leg, fig.bbox) and leg.y0 >= ax.get_window_extent().y1 - 1  # above the map
    plt.close("all")


def test_reproduction_figures_read_as_the_issue_asks():
    from radarloc.reproduce import shishanov2019 as s
    from radarloc.reproduce.laribi2017 import laribi_table1

    # 000 Fig 6: mm on a log axis, every method a line of its own, the legend outside
    fig = plt.figure(figsize=(8, 4.5))
    ax = fig.add_subplot()
    curves = s.fig6()
    lines = curves.plot(ax=ax)
    assert ax.get_yscale() == "log" and ax.get_ylabel().endswith("(mm)")
    assert ax.get_xlabel().endswith("(m)")
    assert len({(ln.get_marker(), ln.get_linewidth()) for ln in lines}) == len(lines)
    first = next(iter(curves.curves.values()))
    np.testing.assert_allclose(lines[0].get_ydata(), first * 1e3)
    fig.tight_layout()
    fig.canvas.draw()
    leg = ax.get_legend().get_window_extent()
    assert leg.x0 >= ax.get_window_extent().x1 - 1  # right of the data
    plt.close(fig)
    # 001 Table 1: a panel per height, one legend
    t = laribi_table1(estimates=1, heights=[0.29, 1.2], ranges=[2.0, 3.0], rng=0)
    out = t.plot()
    assert len(out["axes"]) == 2 and out["axes"][0].get_ylabel().endswith("(mm)")
    assert [a.get_title() for a in out["axes"]] == ["target at 0.29 m", "target at 1.2 m"]
    assert sum(a.get_legend() is not None for a in out["axes"]) == 1
    plt.close("all")


def test_core_results_plot_by_delegating():
    from radarloc.geometry import MeasurementModel, circle_hyperbola, multilaterate
    from radarloc.multipath import height_finder
    from radarloc.simulation import GroundPlane
    from radarloc.spectral import relax

    n = np.arange(128)
    x = np.exp(2j * np.pi * 0.1 * n) + 0.5 * np.exp(2j * np.pi * 0.23 * n)
    res = relax(x, 2)
    out = res.plot(x)
    ax = out["stems"].markerline.axes
    assert len(out["stems"].markerline.get_xdata()) == 2 and out["periodogram"] is not None
    assert ax.get_ylabel() == "amplitude (dB)" and "cycles per sample" in ax.get_xlabel()
    # heights on their range profile
    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
             sample_rate=4e6, chirps_per_frame=4)
    scene = Scene([Sensor((0, 0, 0.56))], Scatterers.point((0, 6.0, 2.4), rcs=10.0),
                  ground=GroundPlane(coefficient=-0.5))
    data = fmcw_beat(scene, w, snr_db=25.0, rng=1)
    found = height_finder(data.samples[:, 0], w, sensor_height=0.56)
    drawn = found.plot(data.samples[0, 0].mean(axis=0), w)
    assert drawn
    # trilateration candidates and a least-squares fix with its ellipse
    r = np.hypot(0.1 - np.array([0.0, -0.2, 0.2]), 5.0)
    tri = circle_hyperbola(r[0], r[1] - r[2], sensors=(0.0, -0.2, 0.2))
    out = tri.plot(sensors=[[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]])
    assert out["points"].get_offsets().shape[0] >= 1 and out["sensors"] is not None
    s = np.array([[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]])
    model = MeasurementModel.monostatic(s)
    fix = multilaterate(model.predict([0.1, 5.0]) + 1e-3, model, sigma=1e-3)
    out = fix.plot(sensors=s)
    assert len(out["ellipses"]) == 1 and out["points"].axes.get_aspect() == 1.0
    plt.close("all")
