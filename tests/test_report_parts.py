"""Tests for the report's parts: HTML escaping and embedding, summary JSON, output-folder safety."""
import base64
import hashlib
import json
import os
from html.parser import HTMLParser

import numpy as np
import pytest

from ldvkit import _html as H
from ldvkit import align, analysis, stitch
from ldvkit.report import outdir, quantities, summary

EVIL = '<script>alert(1)</script>"\' onload="x'


class Collect(HTMLParser):
    """Every start tag with its attributes, and the text of each <script>."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags, self.scripts, self.text = [], [], []
        self._in_script = False

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        self._in_script = tag == "script"
        if self._in_script:
            self.scripts.append("")

    def handle_endtag(self, tag):
        if tag == "script":
            self._in_script = False

    def handle_data(self, data):
        if self._in_script:
            self.scripts[-1] += data
        else:
            self.text.append(data)


def _parse(doc):
    c = Collect()
    c.feed(doc)
    c.close()
    return c


def test_page_escapes_every_text_and_runs_only_its_own_script():
    png = b"\x89PNG\r\n\x1a\nfake"
    page = H.Page(EVIL)
    page.h1(EVIL).section("s" + EVIL, EVIL).p(EVIL).note(EVIL).pre(EVIL).items([EVIL])
    page.table((EVIL, "b"), [(EVIL, 1.5)], row_classes=[EVIL], numeric=(1,))
    page.figure(png, EVIL, name=EVIL)
    doc = page.render()
    c = _parse(doc)
    assert "<script>alert(1)" not in doc
    assert [t for t, _ in c.tags].count("script") == 1
    assert c.scripts == [H.READY_SCRIPT]
    # no injected attribute: only the attributes this module writes
    for tag, attrs in c.tags:
        assert "onload" not in attrs, tag
    # the text reads back exactly (escaped in the markup, intact for the reader)
    assert sum(EVIL in t for t in c.text) >= 6
    # the CSP allows exactly the page's script, by hash, and nothing from the network
    csp = next(a["content"] for t, a in c.tags if t == "meta" and a.get("http-equiv") == "Content-Security-Policy")
    digest = base64.b64encode(hashlib.sha256(c.scripts[0].encode()).digest()).decode()
    assert f"script-src 'sha256-{digest}'" in csp
    assert "default-src 'none'" in csp and "img-src data:" in csp
    img = next(a for t, a in c.tags if t == "img")
    assert base64.b64decode(img["src"].split(",", 1)[1]) == png
    assert img["alt"] == EVIL


def test_esc_none_and_numbers():
    assert H.esc(None) == "\u2014"
    assert H.esc(1.5) == "1.5"
    assert H.esc("a&b") == "a&amp;b"


def test_json_safe_nan_and_numpy():
    obj = {"a": np.array([1.0, np.nan, np.inf]), "b": np.int64(3), "c": np.float32(0.5), "d": (np.bool_(True),),
           "e": float("-inf")}
    out = summary.json_safe(obj)
    assert out == {"a": [1.0, None, None], "b": 3, "c": 0.5, "d": [True], "e": None}
    json.dumps(out, allow_nan=False)


def test_write_json_is_strict_and_atomic(tmp_path):
    p = tmp_path / "s.json"
    summary.write_json({"x": np.nan, "y": [1, np.float64(2.5)]}, p)
    assert json.loads(p.read_text()) == {"x": None, "y": [1, 2.5]}
    assert os.listdir(tmp_path) == ["s.json"]


def test_shot_entries_records_and_unreadable_files():
    recs = [{"file": "a.csv", "particle": 1, "repetition": 2, "status": "ok", "reason": None,
             "impact_time_s": np.float64(-4e-6), "striker_velocity_m_s": np.nan, "flags": ["nominal v0"]},
            {"file": "b.csv", "particle": "3", "repetition": 1, "status": "rejected", "reason": "saturated",
             "impact_time_s": None, "striker_velocity_m_s": 0.93}]
    out = summary.shot_entries(recs, [("c.csv", "line 4, column 2: 'x' is not a number")])
    assert [tuple(e[k] for k in summary.SHOT_KEYS) for e in out] == [
        ("a.csv", 1, 2, "ok", None, -4e-6, None),
        ("b.csv", 3, 1, "rejected", "saturated", None, 0.93),
        ("c.csv", None, None, "rejected", "unreadable: line 4, column 2: 'x' is not a number", None, None)]
    assert out[0]["flags"] == ["nominal v0"]
    with pytest.raises(ValueError, match="status 'maybe'"):
        summary.shot_entries([{"file": "x", "status": "maybe"}])


# ---- output folder -------------------------------------------------------------------------------
def test_check_out_refuses_unsafe_places(tmp_path):
    folder = tmp_path / "data"
    (folder / "sub").mkdir(parents=True)
    for bad in (folder, folder / "out", folder / "sub" / "out"):
        with pytest.raises(ValueError, match="inside the shot folder"):
            outdir.check_out(folder, bad)
    with pytest.raises(ValueError, match="contains the shot folder"):
        outdir.check_out(folder, tmp_path)
    other = tmp_path / "documents"
    other.mkdir()
    (other / "thesis.tex").write_text("precious")
    with pytest.raises(ValueError, match="holds no ldvkit report"):
        outdir.check_out(folder, other)
    (tmp_path / "afile").write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        outdir.check_out(folder, tmp_path / "afile")
    # relative spelling of a path inside FOLDER is refused too
    cwd = os.getcwd()
    try:
        os.chdir(folder / "sub")
        with pytest.raises(ValueError, match="inside the shot folder"):
            outdir.check_out(folder, "../out")
    finally:
        os.chdir(cwd)
    # new, empty, or an earlier report: fine
    assert outdir.check_out(folder, tmp_path / "new") == (tmp_path / "new").resolve()
    (tmp_path / "empty").mkdir()
    outdir.check_out(folder, tmp_path / "empty")
    (other / "summary.json").write_text(json.dumps({"ldvkit_version": "0"}))
    outdir.check_out(folder, other)


@pytest.mark.parametrize("exchange", [True, False])
def test_swap_in_replaces_an_existing_report(tmp_path, exchange):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("old")
    (out / "stale.png").write_text("old")
    staged = outdir.staging_dir(out)
    assert staged.parent == tmp_path and staged.name.startswith(".out.tmp-")
    (staged / "summary.json").write_text("new")
    outdir.swap_in(staged, out, exchange=exchange)
    assert sorted(os.listdir(out)) == ["summary.json"]
    assert (out / "summary.json").read_text() == "new"
    assert sorted(os.listdir(tmp_path)) == ["out"]          # no temporary or old folder left
    staged = outdir.staging_dir(tmp_path / "fresh")
    outdir.swap_in(staged, tmp_path / "fresh", exchange=exchange)
    assert (tmp_path / "fresh").is_dir()


# ---- choices the report makes -------------------------------------------------------------------
from ldvkit.report import build  # noqa: E402
from ldvkit.surface import SurfaceMap  # noqa: E402


def _map(particles, heavy=None, n_rep=2, n_t=50, missing=()):
    p = np.asarray(particles)
    heavy = p % 2 == 1 if heavy is None else np.asarray(heavy)
    v = np.ones((n_rep, p.size, n_t))
    for q in missing:
        v[:, list(p).index(q)] = np.nan
    masses = np.where(heavy, 0.0283, 0.0167)
    return SurfaceMap(np.arange(n_t) * 1e-6, p, v, 0.019 * p, masses, heavy, 0.94, 0.94)


def test_longest_run_of_consecutive_particles_with_data():
    assert build.longest_run(_map(range(1, 11))) == (1, 10)
    assert build.longest_run(_map(range(1, 11), missing=[4])) == (5, 10)
    assert build.longest_run(_map([1, 2, 3, 5, 6, 7, 8, 9])) == (5, 9)
    assert build.longest_run(_map([1, 2, 3, 5, 6]), min_len=4) is None


def test_pick_triplet_is_heavy_light_heavy_near_the_middle():
    first = build.pick_triplet(_map(range(1, 21)))
    assert first in (9, 11) and first % 2 == 1          # heavy (odd) particle, light next
    assert build.pick_triplet(_map(range(1, 21), missing=[9, 10, 11, 12])) in (7, 13)
    assert build.pick_triplet(_map([2, 3, 4])) is None   # light-heavy-light only
    assert build.pick_triplet(_map([2, 3, 4], heavy=[True] * 3)) == 2    # homogeneous: any three


def test_energy_window_nine_for_the_first_resonance_only():
    import sim
    for case, window in (("AR1", 7), ("R1", 9), ("AR2", 7), ("R2", 7)):
        ch = sim.paper_chain(case)
        m = SurfaceMap(np.arange(3) * 1e-6, np.arange(1, ch.n_beads + 1), np.zeros((1, ch.n_beads, 3)),
                       ch.positions, ch.masses, ch.heavy, 0.94, 0.94)
        assert analysis.pulse_energy_particles(m) == window, case
        with pytest.deprecated_call(match="pulse_energy_particles"):
            assert build.energy_window(m) == window, case


def test_simulation_resampled_onto_the_measured_grid():
    t_sim = np.arange(0, 101) * 1e-6
    m = SurfaceMap(t_sim, [1, 2], np.stack([np.sin(2e4 * t_sim), t_sim])[None], [0, 1], [1, 1], [True, False],
                   0.94, 0.94)
    t = np.arange(-10, 120) * 1e-6 + 0.25e-6
    g = quantities.sim_on_grid(m, t)
    assert g.v.shape == (1, 2, t.size)
    before, inside, after = t < 0, (t >= 0) & (t <= t_sim[-1]), t > t_sim[-1]
    assert np.all(g.v[0, :, before] == 0.0)              # at rest before the impact
    np.testing.assert_allclose(g.v[0, 1, inside], t[inside], rtol=0, atol=1e-15)   # linear: exact
    assert np.all(np.isnan(g.v[0, :, after]))
    assert quantities.sim_on_grid(m, t_sim) is m
    with pytest.deprecated_call(match="sim_on_grid"):
        assert build._sim_on_grid is quantities.sim_on_grid


def test_trimmed_spectra_draw_the_same_figures():
    """trim_spectra keeps only the rows the figures show (and the maximum): the PNGs are byte for byte the same."""
    import copy

    from ldvkit import synth
    from ldvkit.report import figures as F
    from ldvkit.report import tasks as T
    from ldvkit.report.quantities import compute_quantities, sim_on_grid, simulate_chain

    r = synth.generate("R2", repetitions=2, particles=list(range(1, 25)), seed=3,
                       config=synth.SynthConfig(sample_rate_hz=2e6))
    smap = stitch.stitch(align.process(r.shots, progress=False), r.experiment)
    exp = r.experiment
    sim_full = simulate_chain(exp.chain.to_sim(), exp.striker.radius_m, exp.striker.velocity_m_s, 2e-3, 2e6)
    sim_map = sim_on_grid(sim_full, smap.t).select(particles=(1, 24))
    meas = compute_quantities(smap)
    sim_q = compute_quantities(sim_map, what="simulation", runs=meas.runs)
    whole = [copy.deepcopy(meas), copy.deepcopy(sim_q)]
    T.trim_spectra(meas, sim_q)
    n_f = whole[0].frequency["power"].shape[0]
    assert meas.frequency["power"].shape[0] < 0.5 * n_f                   # most rows are above the figure
    assert meas.wavenumber["mixed"]["power"].shape[0] < whole[0].wavenumber["mixed"]["power"].shape[0]
    for q, w in zip((meas, sim_q), whole):
        # what is kept is the whole spectrum's leading rows, the maximum among them
        k = q.frequency["power"].shape[0]
        np.testing.assert_array_equal(q.frequency["power"], w.frequency["power"][:k])
        assert np.nanmax(q.frequency["power"]) == np.nanmax(w.frequency["power"])
        assert q.frequency["f_top_hz"] == T._f_top(whole[0].frequency)
    names = ("frequency_map", "wavenumber_map")
    before = {t.name: t for t in T.late_tasks(smap, whole[0], sim_map, whole[1]) if t.name in names}
    after = {t.name: t for t in T.late_tasks(smap, meas, sim_map, sim_q) if t.name in names}
    assert sorted(before) == sorted(after) == sorted(names)
    png0 = F.render_all(list(before.values()), jobs=1, dpi=60)
    png1 = F.render_all(list(after.values()), jobs=1, dpi=60)
    for name in names:
        assert png0[name] == png1[name], name
