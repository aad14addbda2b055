"""Tests for ldvkit.plot and the report's figure rendering: the drawn data are the data given."""
import subprocess
import sys

import numpy as np
import pytest

from ldvkit import plot
from ldvkit import _blocks
from ldvkit.plot import _axes, _maps
from ldvkit.report import figures as F
from ldvkit.surface import SurfaceMap

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _map(n_rep=3, n_p=6, n_t=200, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n_t) * 1e-6
    p = np.arange(1, n_p + 1)
    # a pulse travelling at one particle per 20 us
    v = np.exp(-(((t[None, :] - 20e-6 * p[:, None] - 30e-6) / 8e-6) ** 2))[None] * np.ones((n_rep, 1, 1))
    v = v + 0.01 * rng.standard_normal(v.shape)
    heavy = p % 2 == 1
    return SurfaceMap(t, p, v, 0.019 * p, np.where(heavy, 0.028, 0.017), heavy, np.full((n_rep, n_p), 0.94), 0.94,
                      0.028, np.full(n_p - 1, 1e9), "rescaled", np.arange(1, n_rep + 1))


def _mappable(ax):
    return (ax.images or ax.collections)[0]


def test_edges_known_answer():
    np.testing.assert_allclose(_axes._edges([1, 2, 3]), [0.5, 1.5, 2.5, 3.5])
    np.testing.assert_allclose(_axes._edges([0.0, 1.0, 3.0]), [-0.5, 0.5, 2.0, 4.0])
    np.testing.assert_allclose(_axes._edges([5.0]), [4.5, 5.5])


def test_surface_map_draws_the_mean_with_units_and_colorbar():
    m = _map()
    m.v[1, 2] = np.nan                      # a missing trace: mean of the other repetitions
    ax = plot.surface_map(m)
    drawn = np.asarray(_mappable(ax).get_array()).reshape(m.n_p, m.n_t)
    np.testing.assert_allclose(drawn, m.mean())
    assert ax.get_xlabel() == "time (ms)"
    assert ax.get_ylabel() == "particle number"
    cbar_axes = [a for a in ax.figure.axes if a is not ax]
    assert len(cbar_axes) == 1 and "m/s" in cbar_axes[0].get_ylabel()
    # x edges are in ms: the last edge is half a step past the last sample
    assert ax.get_xlim()[1] == pytest.approx((m.t[-1] + 0.5e-6) * 1e3)


def test_surface_map_rejects_unknown_statistic():
    with pytest.raises(ValueError, match="Unknown statistic"):
        plot.surface_map(_map(), statistic="median")


def test_spectrum_map_db_known_answer():
    x = np.arange(1, 5)
    y = np.array([0.0, 1.0, 2.0])
    z = np.ones((3, 4))
    z[1, 2] = 100.0
    z[0, 0] = 0.0                           # -inf dB is clipped to the bottom of the range
    ax = plot.spectrum_map(x, y, z, xlabel="particle number", ylabel="frequency (kHz)", dynamic_range_db=50)
    drawn = np.asarray(_mappable(ax).get_array()).reshape(3, 4)
    assert drawn[1, 2] == pytest.approx(0.0)
    assert drawn[0, 1] == pytest.approx(-20.0)
    assert drawn[0, 0] == pytest.approx(-50.0)
    assert _mappable(ax).get_clim() == (-50.0, 0.0)


def test_uneven_grid_falls_back_to_pcolormesh_with_true_cell_edges():
    ax = plot.spectrum_map(np.array([1.0, 2.0, 4.0]), np.arange(2.0), np.ones((2, 3)), xlabel="x", ylabel="y",
                           log=False)
    assert not ax.images and len(ax.collections) == 1
    assert ax.get_xlim() == pytest.approx((0.5, 5.0))
    ax = plot.spectrum_map(np.arange(3.0), np.arange(2.0), np.ones((2, 3)), xlabel="x", ylabel="y")
    assert len(ax.images) == 1 and ax.images[0].get_extent() == pytest.approx([-0.5, 2.5, -0.5, 1.5])


def test_spectrum_map_shape_mismatch_names_shapes():
    with pytest.raises(ValueError, match=r"expected \(3, 4\)"):
        plot.spectrum_map(np.arange(4), np.arange(3), np.ones((4, 3)), xlabel="x", ylabel="y")


def test_spectrum_map_pi_ticks():
    ax = plot.spectrum_map(np.arange(3), np.linspace(0, np.pi, 5), np.ones((5, 3)), xlabel="t", ylabel="k",
                           yticks_pi=True, ylim=(0, np.pi))
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == ["0", r"$\pi/4$", r"$\pi/2$", r"$3\pi/4$", r"$\pi$"]


def test_energy_error_bars_sit_on_the_mean():
    t = np.linspace(0, 1e-3, 500)
    mean = 1.0 - 0.3 * t / 1e-3
    mean[:50] = np.nan                      # undefined before the pulse is formed
    std = np.full_like(t, 0.05)
    ax = plot.energy(t, mean, std, np.full(t.size, 5), n_bars=20, sim_t=t, sim_energy=mean + 0.1)
    container = ax.containers[0]
    xs, ys = container.lines[0].get_data()
    assert len(xs) == 20
    np.testing.assert_allclose(ys, np.interp(xs, t * 1e3, np.nan_to_num(mean)))
    assert xs.min() >= t[50] * 1e3 - 1e-12      # no bar where the energy is undefined
    segs = container.lines[2][0].get_segments()
    np.testing.assert_allclose([s[1, 1] - s[0, 1] for s in segs], 0.1)   # +- 1 s.d.
    assert "n = 5" in [t.get_text() for t in ax.get_legend().get_texts()][0]


def test_inventory_colours_follow_status():
    status = np.array([[1, 2, 0], [1, 1, 1]])
    ax = plot.inventory([1, 2, 3], [1, 2], status)
    np.testing.assert_array_equal(np.asarray(ax.collections[0].get_array()).reshape(2, 3), status)
    ax.figure.canvas.draw()
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks)     # particle numbers only


def test_figure_png_size_follows_dpi():
    fig = plot.new_figure(4.0, 2.0, dpi=100)
    fig.add_subplot().plot([0, 1], [0, 1])
    png = plot.figure_png(fig)
    assert png.startswith(PNG_MAGIC)
    w, h = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    assert (w, h) == (400, 200)


def test_render_all_pool_equals_serial():
    m = _map()
    tasks = [F.FigureTask("surface", "surface", {"smap": m}),
             F.FigureTask("overlay", "overlay", {"smap": m, "particles": [1, 6], "t_windows": [None, (0, 1e-4)]}),
             F.FigureTask("triplet", "triplet", {"smap": m, "first": 1, "sim_map": m.select(repetitions=[1])})]
    serial = F.render_all(tasks, jobs=1, dpi=60)
    pooled = F.render_all(tasks, jobs=2, dpi=60)
    assert list(serial) == ["surface", "overlay", "triplet"] == list(pooled)
    for name in serial:
        assert serial[name].startswith(PNG_MAGIC)
        assert serial[name] == pooled[name]


def test_render_all_draws_big_tasks_here_and_the_same(monkeypatch):
    m = _map()
    tasks = [F.FigureTask("surface", "surface", {"smap": m}),
             F.FigureTask("overlay", "overlay", {"smap": m.select(particles=[1, 6]), "particles": [1, 6],
                                                 "t_windows": [None, (0, 1e-4)]})]
    assert F.task_bytes(tasks[0]) == m.v.nbytes and F.task_bytes(tasks[1]) == m.v.nbytes // 3
    panels = [{"x": np.zeros(4), "z": np.zeros((10, 4))}, {"z": np.zeros((2, 4))}]
    assert F.task_bytes(F.FigureTask("s", "spectra", {"panels": panels, "ncols": 2})) == 8 * (4 + 40 + 8)
    serial = F.render_all(tasks, jobs=1, dpi=60)
    drawn_here = []
    real = F.render_formats
    monkeypatch.setattr(F, "render_formats", lambda t, dpi=F.DPI, formats=("png",): drawn_here.append(t.name)
                        or real(t, dpi, formats))
    monkeypatch.setattr(F, "LOCAL_TASK_BYTES", m.v.nbytes // 2)       # the surface task is big, the overlay not
    mixed = F.render_all(tasks, jobs=2, dpi=60)
    assert drawn_here == ["surface"] and mixed == serial


def test_render_unknown_kind():
    with pytest.raises(ValueError, match="Unknown figure kind"):
        F.render_one(F.FigureTask("x", "nope"))


def test_long_surface_map_is_binned_in_time_before_drawing():
    """A 40,000-sample map is drawn from <= 4000 time columns, each the NaN-aware mean of its bin."""
    import numpy as np
    from ldvkit import plot
    t = np.arange(40_001) * 2e-7
    z = np.vstack([np.sin(2 * np.pi * 1e3 * t), np.where(t < 1e-3, np.nan, 1.0)])
    tb, zb = _maps._bin_columns(t, z, plot.MAX_IMAGE_COLUMNS)
    assert zb.shape[1] <= plot.MAX_IMAGE_COLUMNS and tb.size == zb.shape[1]
    k = int(np.ceil(t.size / plot.MAX_IMAGE_COLUMNS))
    assert tb[0] == pytest.approx(t[:k].mean()) and zb[0, 1] == pytest.approx(z[0, k:2 * k].mean())
    assert np.isnan(zb[1, 0]) and zb[1, -1] == 1.0                       # all-NaN bin stays NaN
    assert np.all(np.diff(tb) > 0)
    short = np.arange(100) * 1e-6
    assert _maps._bin_columns(short, z[:, :100], 4000)[1] is not None
    assert _maps._bin_columns(short, z[:, :100], 4000)[0] is short


def _ragged_map(n_rep=3, n_p=5, n_t=4103, seed=3):
    """A map with missing traces, NaN stretches and one all-NaN particle, on a length that is no multiple of
    the bins or blocks."""
    rng = np.random.default_rng(seed)
    m = _map(n_rep, n_p, n_t, seed)
    m.v[1, 2] = np.nan                       # a missing trace
    m.v[0, 0, 100:900] = np.nan              # a gap in one repetition
    m.v[:, 4, :2000] = np.nan                # no repetition before t = 2 ms
    m.v[2, 3, rng.integers(0, n_t, 50)] = np.nan
    return m


@pytest.mark.parametrize("statistic", ["mean", "std", 1, -1, np.int64(2)])
@pytest.mark.parametrize("t_max", [None, 3.0e-3])
def test_surface_image_in_blocks_equals_binning_the_whole_statistic(monkeypatch, statistic, t_max):
    """The block-by-block image equals binning the whole map's statistic exactly, for blocks smaller than a
    bin's span and many blocks per map."""
    m = _ragged_map()
    whole = {"mean": m.mean(), "std": m.std(ddof=1)}.get(statistic)
    if whole is None:
        whole = m.v[statistic]
    keep = m.t <= t_max if t_max is not None else slice(None)
    for max_columns in (300, 4000, 10_000):
        ref_t, ref_z = _maps._bin_columns(m.t[keep], whole[:, keep], max_columns)
        for block in (1, 700, 1 << 19):
            monkeypatch.setattr(_blocks, "BLOCK_VALUES", block)
            tb, zb = plot.surface_image(m, statistic, t_max=t_max, max_columns=max_columns)
            np.testing.assert_array_equal(tb, ref_t)
            np.testing.assert_array_equal(zb, ref_z)


@pytest.mark.parametrize("statistic", ["mean", "std", 0])
def test_surface_percentile_equals_numpy_on_the_whole_statistic(monkeypatch, statistic):
    m = _ragged_map()
    whole = {"mean": m.mean(), "std": m.std(ddof=1), 0: m.v[0]}[statistic]
    monkeypatch.setattr(_blocks, "BLOCK_VALUES", 999)
    for q in (0.0, 50.0, 99.9, 100.0):
        assert plot.surface_percentile(m, q, statistic) == np.percentile(whole[np.isfinite(whole)], q)
    m.v[:] = np.nan
    assert np.isnan(plot.surface_percentile(m, 99.9))


def test_surface_map_draws_the_binned_mean_and_its_colour_scale():
    """A long map: the image is the binned whole-map mean; the colour scale its unbinned 99.9th percentile."""
    m = _ragged_map(n_t=9000)
    ax = plot.surface_map(m)
    mean = m.mean()
    _, ref = _maps._bin_columns(m.t, mean, plot.MAX_IMAGE_COLUMNS)
    drawn = _mappable(ax).get_array()
    np.testing.assert_array_equal(np.ma.filled(drawn, np.nan), ref)
    assert _mappable(ax).get_clim() == (0.0, float(np.percentile(mean[np.isfinite(mean)], 99.9)))


def test_fig_surface_shares_the_measured_scale():
    m = _ragged_map()
    sim = m.select(repetitions=[1])
    fig = F.fig_surface(m, sim)
    mean = m.mean()
    vmax = float(np.percentile(mean[np.isfinite(mean)], 99.9))
    clims = [_mappable(a).get_clim() for a in fig.axes if a.get_label() != "<colorbar>"]
    assert clims == [(0.0, vmax), (0.0, vmax)]


def _reference_db(z, dynamic_range_db):
    """spectrum_map's dB image as it was computed on the whole array (before rows were cropped to ylim)."""
    zmax = np.nanmax(z) if np.any(np.isfinite(z)) else 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        zz = 10.0 * np.log10(np.maximum(z, 0) / (zmax if zmax > 0 else 1.0))
    return np.where(np.isneginf(zz), -float(dynamic_range_db), zz)


@pytest.mark.parametrize("log", [True, False])
def test_spectrum_map_draws_only_the_rows_within_ylim_with_the_whole_colour_scale(log):
    rng = np.random.default_rng(5)
    x = np.arange(40) * 0.1
    y = np.linspace(0, 2 * np.pi, 200)
    z = rng.random((200, 40)) ** 4
    z[150, 3] = 50.0                          # the maximum lies outside ylim: dB still re it
    z[20, 5] = 0.0
    z[30, 7] = np.nan
    ax = plot.spectrum_map(x, y, z, xlabel="t", ylabel="k", ylim=(0, np.pi), log=log, dynamic_range_db=40)
    im = _mappable(ax)
    ye = _axes._edges(y)
    shown = np.flatnonzero((ye[1:] >= 0) & (ye[:-1] <= np.pi))
    rows = slice(shown[0], shown[-1] + 2)     # the rows that show, one more above (none below 0)
    ref = _reference_db(z, 40) if log else z
    np.testing.assert_array_equal(np.ma.filled(im.get_array(), np.nan), ref[rows])
    assert im.get_extent() == pytest.approx([_axes._edges(x)[0], _axes._edges(x)[-1], ye[rows.start], ye[rows.stop]])
    assert im.get_clim() == ((-40.0, 0.0) if log else _axes._finite_range(z, 0.0, 99.8))
    assert ax.get_ylim() == (0, np.pi)


def test_spectrum_map_png_with_rows_cropped_to_ylim_is_unchanged():
    """Dropping the rows outside ylim changes no pixel: the PNG equals drawing the whole array."""
    rng = np.random.default_rng(6)
    x = np.arange(300) * 0.01
    y = np.linspace(0, 2 * np.pi, 257)
    z = rng.random((257, 300)) ** 3
    with plot.paper_style():
        fig = plot.new_figure(3.4, 2.5)
        plot.spectrum_map(x, y, z, ax=fig.add_subplot(), xlabel="t", ylabel="k", ylim=(0, np.pi), dynamic_range_db=40)
        new = plot.figure_png(fig)
        fig = plot.new_figure(3.4, 2.5)
        ax = fig.add_subplot()
        zz = np.ma.masked_invalid(_reference_db(z, 40))
        xe, ye = _axes._edges(x), _axes._edges(y)
        im = ax.imshow(zz, extent=(xe[0], xe[-1], ye[0], ye[-1]), origin="lower", aspect="auto",
                       interpolation="nearest", cmap=_axes._cmap("magma"), vmin=-40, vmax=0)
        ax.set_xlabel("t")
        ax.set_ylabel("k")
        ax.set_ylim(0, np.pi)
        fig.colorbar(im, ax=ax, label="power (dB re max)", pad=0.02)
        old = plot.figure_png(fig)
    assert new == old


def test_render_one_clears_the_figure(monkeypatch):
    """Nothing of a rendered figure's data outlives render_one (a Figure is freed only by the cyclic collector)."""
    made = []

    def fig_probe():
        fig = F.fig_energy(np.linspace(0, 1e-3, 50), np.ones(50), None, None)
        made.append(fig)
        return fig

    monkeypatch.setitem(F.FIGURE_FUNCTIONS, "probe", fig_probe)
    assert F.render_one(F.FigureTask("p", "probe")).startswith(PNG_MAGIC)
    assert made and not made[0].axes


def test_pulse_window_equals_the_one_from_the_whole_mean():
    """The overlay/triplet time windows come from the chosen particles' means only; the same as from the
    whole map's mean."""
    from ldvkit.report import tasks as T
    m = _ragged_map()
    mean = m.mean()

    def reference(particles, before=0.15e-3, after=0.35e-3):
        peaks = [T._peak_time(m.t, mean[int(np.flatnonzero(m.particles == p)[0])]) for p in particles
                 if p in m.particles]
        peaks = [p for p in peaks if np.isfinite(p)]
        if not peaks:
            return None
        lo, hi = max(float(m.t[0]), min(peaks) - before), min(float(m.t[-1]), max(peaks) + after)
        return (lo, hi) if hi > lo else None

    for ps in ([2], [1, 2, 3], [3, 4, 5], [5], [4, 99]):
        assert T._pulse_window(m, ps) == reference(ps)
    assert T._pulse_window(m, [2], before=0.1e-3, after=0.25e-3) == reference([2], 0.1e-3, 0.25e-3)


def test_task_counts_equal_the_maps():
    from ldvkit.report import quantities as T      # the particle choices live with the quantities
    m = _ragged_map()
    m.v[:, 0] = np.nan
    np.testing.assert_array_equal(T._count(m), m.count())
    assert T.pick_overlay_particles(m) == [2, 4, 5] and T.pick_triplet(m) == 3     # heavy-light-heavy


def test_plot_block_elements_is_the_deprecated_name_of_the_one_block_size(monkeypatch):
    """plot.py's own copy of the block size went; its old name warns and reads _blocks'."""
    monkeypatch.setattr(_blocks, "BLOCK_VALUES", 1234)
    with pytest.deprecated_call(match="BLOCK_VALUES"):
        assert plot.BLOCK_ELEMENTS == 1234
    with pytest.raises(AttributeError):
        plot.NO_SUCH_NAME


def test_import_ldvkit_plot_loads_no_pyplot():
    code = "import sys, ldvkit.plot; print('matplotlib.pyplot' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_striker_velocities_draw_each_shot_and_the_nominal_line():
    p, v, ok = np.array([1, 2, 3]), np.array([0.93, 0.95, 0.91]), np.array([True, True, False])
    ax = plot.striker_velocities(p, v, ok, v0_nominal=0.94)
    assert any(np.allclose(ln.get_ydata(), 0.94) for ln in ax.get_lines())
    with pytest.deprecated_call(match=r"striker_velocities\(nominal=\.\.\.\) is deprecated"):
        old = plot.striker_velocities(p, v, ok, nominal=0.94)
    assert [ln.get_label() for ln in old.get_lines()] == [ln.get_label() for ln in ax.get_lines()]
