"""The report page in a reader's order, and the headline numbers a paper can quote (issue 19, sections 1-2)."""
import json
import re

import numpy as np
import pytest

import ldvkit
from ldvkit import synth
from ldvkit.analysis import quote_energy


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    base = tmp_path_factory.mktemp("page")
    d = synth.make_folder("R1", base / "my_run", repetitions=3, particles=list(range(1, 13)), seed=8, format="keysight")
    # no striker velocities (estimated), one stray file, a [run] table, one shot whose trigger is lost
    rows = (d / "shots.csv").read_text().splitlines()
    (d / "shots.csv").write_text("\n".join(",".join(r.split(",")[:3]) for r in rows) + "\n")
    (d / "notes.txt").write_text("lab notes\n")
    (d / "experiment.toml").write_text((d / "experiment.toml").read_text()
                                       + '\n[run]\ntitle = "R1 <chain> test"\noperator = "A. N. Other"\n')
    lines = (d / "p05_r2.csv").read_text().splitlines()
    head = next(i for i, line in enumerate(lines) if line[:1].isdigit() or line[:1] == "-")
    (d / "p05_r2.csv").write_text("\n".join(lines[:head] + [",".join(line.split(",")[:2] + ["0.0"])
                                                            for line in lines[head:]]) + "\n")
    out = base / "out"
    summary = ldvkit.build_report(d, out, jobs=1)
    return summary, (out / "report.html").read_text(), d


def test_title_is_the_run_title_escaped_never_a_path(report):
    summary, page, d = report
    title = re.search(r"<h1>(.*?)</h1>", page).group(1)
    assert title == "LDV impact experiment report: R1 &lt;chain&gt; test"
    assert str(d.parent) not in re.search(r"<title>(.*?)</title>", page).group(1)
    assert "operator: A. N. Other" in page
    assert "unused_table" not in json.dumps(summary["checks"])          # [run] is read, not foreign


def test_what_changes_the_physics_comes_first(report):
    summary, page, _ = report
    box = page.index("What this report rests on")
    assert box < page.index("<table") and box < page.index('id="inventory"')
    assert "v0 estimated from the trigger peak" in page[box:box + 2000]
    assert "Hertz-rescaled to 0.94 m/s (v0 estimated from the trigger peaks where not stated), impact by " \
           "Hertz-onset fit, simulation compared" in page
    assert "options: " not in page and "compare_sim=" not in page


def test_grammar_and_grouped_rejections(report):
    summary, page, _ = report
    assert "2 files ignored" in page and "ok shots flagged" not in page      # notes.txt, truth.json; v0 estimates
    from ldvkit.report.page import _plural
    assert (_plural(1, "file"), _plural(2, "file"), _plural(1, "ok shot")) == ("1 file", "2 files", "1 ok shot")
    assert summary["n_rejected"] == 1
    groups = re.search(r"<th>reason</th><th>shots</th><th>particles</th></tr>(.*?)</table>", page, re.S).group(1)
    assert "no impact" in groups and ">5 (1)<" in groups
    assert "Never recorded" not in page                # the rejected shot was recorded: not missing as well


def test_headline_numbers_carry_their_uncertainty(report):
    summary, page, _ = report
    q = summary["energy_quoted"]
    n = np.array(summary["energy"]["n"])
    # (particle 5 of repetition 2 is rejected: windows holding it count 2 repetitions)
    assert q["n"] == q["min_n"] == n.max() >= 2                     # never a time resting on fewer repetitions
    i = summary["energy"]["t_s"].index(q["t_s"])
    assert summary["energy"]["mean"][i] == q["mean"] and not np.any((n[i + 1:] == n.max()))
    assert f"{q['mean']:.3f} +- {q['std']:.3f} (n = {q['n']} of 3 repetitions)" in page
    assert summary["pulse_speed_stderr_m_s"] > 0
    assert f"{summary['pulse_speed_m_s']:.1f} +- {summary['pulse_speed_stderr_m_s']:.1f} m/s" in page
    assert summary["wavelength_std_particles"] > 0 and summary["wavelength_frames"] > 10
    assert "3 noise sigma" in summary["width_rule"]["measured"] and "3 noise" not in summary["width_rule"]["simulation"]
    mc = summary["model_comparison"]
    res = np.array(mc["arrival"]["residual_s"], dtype=float)
    assert len(res) == len(summary["particles"]) and np.nanmax(np.abs(res)) < 1e-6       # synth = the model
    assert mc["energy_ratio"] and all(abs(r["ratio"] - 1) < 0.05 for r in mc["energy_ratio"])
    assert "E_measured / E_model" in page
    assert any(n.startswith("measured vs the lossless model: the leading-pulse energy is") for n in summary["notes"])


def test_quote_energy_rule():
    t = np.arange(6) * 1e-4
    mean = [1.0, 0.95, 0.9, 0.85, 0.8, 0.7]
    std = [0.01] * 5 + [float("nan")]
    n = [5, 5, 5, 2, 2, 1]
    p = quote_energy(t, mean, std, n)
    assert (p.t_s, p.n, p.min_n) == (2e-4, 5, 5)                     # not at the times resting on 2 of 5
    assert quote_energy(t, mean, std, n, min_n=2).t_s == 4e-4
    assert quote_energy(t, mean, std, [0] * 6) is None


def test_vector_figures_exist_and_parse(tmp_path):
    import xml.etree.ElementTree as ET

    from ldvkit.commands.report import _formats
    from ldvkit.report.figures import FigureTask, render_all
    t = np.linspace(0, 1e-3, 50)
    task = FigureTask("energy", "energy", {"t": t, "mean": np.exp(-t / 1e-3), "std": np.full(50, 0.01),
                                           "n": np.full(50, 3)}, "E/E0", "energy")
    vector = {}
    pngs = render_all([task], formats=("png", "svg", "pdf"), vector=vector)
    assert pngs["energy"][:8] == b"\x89PNG\r\n\x1a\n"
    assert ET.fromstring(vector["energy"]["svg"]).tag.endswith("svg")
    pdf = vector["energy"]["pdf"]
    assert pdf.startswith(b"%PDF-") and pdf.rstrip().endswith(b"%%EOF")
    assert _formats("PNG,svg, pdf") == ("png", "svg", "pdf")
    with pytest.raises(Exception, match="unknown figure format"):
        _formats("png,eps")


def test_spectrum_captions_state_their_resolution(report):
    summary, page, _ = report
    span = summary["time_window_s"]["stop"] - summary["time_window_s"]["start"]
    assert f"Resolution 1/T = {1 / span:.0f} Hz" in page and "99.9 % of the power" in page
    assert "resolution 2 pi / 12 = 0.524 rad/particle over particles 1-12" in page


def test_energy_legend_says_where_n_drops():
    from ldvkit import plot
    t = np.arange(5) * 1e-4
    ax = plot.energy(t, [1.0, 0.9, 0.8, 0.7, 0.6], [0.01] * 5, [3, 3, 3, 2, 2])
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert any("n = 2-3; n = 3 up to 0.2 ms" in lab for lab in labels), labels


def test_speed_profile_has_the_law_beside_it(report):
    summary, page, _ = report
    import html
    assert "dotted: Nesterenko's solitary-wave speed for a homogeneous chain of the heavy beads" in html.unescape(page)
