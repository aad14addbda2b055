"""sim Result HDF5 layout (DESIGN.md contract), round trip, atomic write; the simulate CLI."""

import argparse
import os

import h5py
import numpy as np
import pytest

import sim


@pytest.fixture(scope="module")
def res():
    return sim.simulate(sim.paper_chain("R1", 12), 5e-4)


def test_layout(res, tmp_path):
    path = tmp_path / "r.h5"
    res.save(path)
    assert os.listdir(tmp_path) == ["r.h5"]  # no temp file left behind
    with h5py.File(path, "r") as f:
        assert f["t"].shape == (res.n_t,)
        assert f["u"].shape == f["v"].shape == (12, res.n_t)
        assert f["striker/u"].shape == f["striker/v"].shape == (res.n_t,)
        np.testing.assert_array_equal(f["chain/radii"][()], res.chain.radii)
        np.testing.assert_array_equal(f["chain/masses"][()], res.chain.masses)
        np.testing.assert_array_equal(f["chain/beta"][()], res.chain.contact_beta(res.striker))
        s = f["striker"].attrs
        assert s["mass"] == res.striker.mass and s["radius"] == res.striker.radius
        assert s["velocity"] == 0.94 and s["beta"] == f["chain/beta"][0]
        a = f.attrs
        for key in ("dt", "method", "sample_rate", "material", "wall_left", "wall_right", "damping",
                    "energy_error", "format_version", "ldvkit_version"):
            assert key in a, key
        np.testing.assert_array_equal(a["material"], [210e9, 0.29, 7810.0])
        assert a["method"] == "rk4" and a["dt"] == res.dt and a["sample_rate"] == 1e6
        assert a["energy_error"] == res.energy_error() and a["damping"] == 0.0
        assert a["format_version"] == sim.FORMAT_VERSION and bool(a["wall_right"])


def test_round_trip(res, tmp_path):
    path = tmp_path / "r.h5"
    res.save(str(path))
    back = sim.load_result(path)
    for name in ("t", "u", "v", "striker_u", "striker_v"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert back.chain == res.chain and back.chain.name == "R1"
    assert back.v0 == 0.94 and back.striker.mass == res.striker.mass and back.damping is None
    np.testing.assert_array_equal(back.total_energy(), res.total_energy())
    np.testing.assert_array_equal(back.forces(), res.forces())
    np.testing.assert_allclose(back.rescale(0.5).v, res.rescale(0.5).v, rtol=0, atol=0)


def test_round_trip_no_striker_damped(tmp_path):
    chain = sim.Chain([9.525e-3] * 4, wall_left=True, wall_right=True)
    r = sim.simulate(chain, 2e-4, striker=None, initial_velocity=[0.1, 0, 0, 0], damping=3.0,
                     initial_gap=[0, 1e-7, 0, 0, 0])
    path = tmp_path / "n.h5"
    r.save(path)
    with h5py.File(path, "r") as f:
        assert "striker" not in f and not f.attrs["has_striker"]
    back = sim.load_result(path)
    assert back.striker is None and back.damping == 3.0
    np.testing.assert_array_equal(back.initial_gap, r.initial_gap)
    np.testing.assert_allclose(back.total_energy(), r.total_energy(), rtol=1e-15)
    with pytest.raises(ValueError, match="damped"):
        back.rescale(1.0)


def test_failed_write_leaves_nothing(res, tmp_path, monkeypatch):
    path = tmp_path / "r.h5"
    res.save(path)
    before = path.read_bytes()
    monkeypatch.setattr(sim.Result, "energy_error", lambda self: (_ for _ in ()).throw(RuntimeError("x")))
    with pytest.raises(RuntimeError):
        res.save(path)
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["r.h5"]


def _cli(argv):
    from ldvkit.commands import simulate as cmd

    parser = argparse.ArgumentParser()
    cmd.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["simulate", *argv])
    return cmd.run(args)


def test_cli(tmp_path, capsys):
    out = tmp_path / "ar2.h5"
    assert _cli(["--case", "AR2", "--beads", "20", "--t-end", "0.001", "--method", "rkn4",
                 "--v0", "0.5", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "energy error" in text
    back = sim.load_result(out)
    assert back.chain.name == "AR2" and back.chain.n_beads == 20 and back.v0 == 0.5
    assert back.method == "rkn4" and back.t[-1] == pytest.approx(1e-3)
    assert _cli(["--case", "R1", "--t-end", "1e-4", "-q", "--out", str(out)]) == 0
    assert capsys.readouterr().out == ""
    with pytest.raises(ValueError, match="Unknown case"):
        _cli(["--case", "nope", "-o", str(out)])


def test_sim_does_not_import_ldvkit():
    import subprocess
    import sys

    code = "import sys, sim; sim.simulate(sim.paper_chain('R1', 3), 1e-5); print('ldvkit' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
