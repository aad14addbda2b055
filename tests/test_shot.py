"""ldvkit.shot: Shot (derived quantities, validation, copies, logs), ShotSet (selection, inventory), inventory_gaps."""
import numpy as np
import pytest

from ldvkit.shot import Shot, ShotMeta, ShotSet, UnreadableFile, inventory_gaps


def _shot(p=1, r=1, n=100, dt=1e-6, t0=-2e-5, source=None):
    t = t0 + np.arange(n) * dt
    return Shot(t, {"ldv": np.sin(t * 1e4), "trigger": np.arange(n)}, {"ldv": "V"},
                {"particle": p, "repetition": r, "ldv_channel": "ldv", "trigger_channel": "trigger",
                 "source": source or f"p{p}_r{r}.csv"})


def test_derived_quantities_come_from_the_data():
    s = _shot(n=101, dt=2e-6, t0=-1e-5)
    assert s.n_samples == 101 and s.sample_interval == pytest.approx(2e-6) and s.sample_rate == pytest.approx(5e5)
    assert s.t0 == pytest.approx(-1e-5) and s.duration == pytest.approx(2e-4)
    assert s.channels["trigger"].dtype == np.float64 and s.units == {"ldv": "V", "trigger": "V"}
    assert isinstance(s.meta, ShotMeta) and s.label == "p1_r1.csv, particle 1, repetition 1"
    assert not s.saturated
    s.channels["ldv"][3] = -np.inf
    assert s.saturated and s.saturated_channels() == ["ldv"]
    assert np.isnan(Shot([0.0], {"a": [1.0]}).sample_interval)


def test_validation_names_the_problem():
    with pytest.raises(ValueError, match="strictly increasing; sample 2"):
        Shot([0.0, 1.0, 1.0], {"a": [1, 2, 3]})
    with pytest.raises(ValueError, match="channel 'a' has shape"):
        Shot([0.0, 1.0], {"a": [1, 2, 3]})
    with pytest.raises(ValueError, match="unknown channels"):
        Shot([0.0, 1.0], {"a": [1, 2]}, {"b": "V"})
    with pytest.raises(ValueError, match="1-D"):
        Shot(np.zeros((2, 2)), {})
    s = Shot([0.0, 1.0], {"a": [1, 2]})
    with pytest.raises(KeyError, match="no LDV channel set"):
        s.ldv
    with pytest.raises(KeyError, match="channels are \\['a'\\]"):
        s.channel("b")


def test_copy_is_deep_and_log_appends():
    s = _shot()
    c = s.copy()
    c.channels["ldv"][0] = 99.0
    c.meta.processing.append("x")
    assert s.channels["ldv"][0] != 99.0 and s.meta.processing == []
    assert s.log("step one") is s and s.meta.processing == ["step one"]
    s.replace_data(s.time[:10], {k: v[:10] for k, v in s.channels.items()}, dict(s.units))
    assert s.n_samples == 10 and s.meta.processing == ["step one"]


def test_shotset_selection_and_inventory():
    shots = [_shot(p, r) for p in (1, 2, 4) for r in (1, 2, 3) if (p, r) != (2, 3)]
    shots.append(_shot(1, 1, source="again.csv"))
    ss = ShotSet(shots, folder="f", errors=[("bad.csv", "why")])
    assert ss.particles == [1, 2, 4] and ss.repetitions == [1, 2, 3] and len(ss) == 9
    assert ss.missing() == {2: [3], 3: [1, 2, 3]}
    assert ss.duplicates() == {(1, 1): ["p1_r1.csv", "again.csv"]}
    sel = ss.select(particle=[1, 4], repetition=2)
    assert [(s.meta.particle, s.meta.repetition) for s in sel] == [(1, 2), (4, 2)] and sel.folder == "f"
    assert sel.errors == ss.errors and isinstance(ss[1:3], ShotSet) and ss[0] is shots[0]
    cp = ss.copy()
    assert cp.shots[0] is not shots[0] and cp.errors == [("bad.csv", "why")]
    assert ShotSet().missing() == {}


def test_inventory_gaps_is_the_rule():
    assert inventory_gaps([1, 2], [1, 2], {(1, 1), (1, 2), (2, 1), (2, 2)}) == {}
    assert inventory_gaps(range(3, 5), [2, 5], set()) == {3: [2, 5], 4: [2, 5]}


def test_unreadable_file_requires_numbers():
    with pytest.raises(ValueError):
        UnreadableFile("a.csv", "why", particle="x")
    assert UnreadableFile.of(("a", "b")).file == "a" and UnreadableFile.of(("a", "b")).reason == "b"
