"""Atomic outputs (ldvkit._files): all-or-nothing replacement and ordinary permissions."""
import os
import stat

import pytest

from ldvkit._files import atomic_path, atomic_write, default_permissions, staged_output, umask


def test_atomic_write_replaces_and_uses_umask_permissions(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write(p, "one")
    atomic_write(p, b"two")
    assert p.read_bytes() == b"two"
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask()
    assert [q.name for q in tmp_path.iterdir()] == ["a.txt"]      # no temporary left behind


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "keep.h5"
    p.write_bytes(b"good")
    with pytest.raises(RuntimeError, match="crash"):
        with atomic_path(p) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("crash mid-write")
    assert p.read_bytes() == b"good"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["keep.h5"]


def test_default_permissions_on_a_tree(tmp_path):
    d = tmp_path / "out"
    (d / "sub").mkdir(parents=True)
    f = d / "sub" / "x"
    f.write_text("x")
    os.chmod(f, 0o600)
    os.chmod(d / "sub", 0o700)
    default_permissions(d)
    assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~umask()
    assert stat.S_IMODE((d / "sub").stat().st_mode) == 0o777 & ~umask()


def test_staged_output_publishes_on_success_and_leaves_out_alone_on_error(tmp_path):
    out = tmp_path / "out"
    with staged_output(out) as staged:
        (staged / "a.txt").write_text("new")
    assert (out / "a.txt").read_text() == "new"
    with pytest.raises(RuntimeError):
        with staged_output(out) as staged:
            (staged / "a.txt").write_text("half-written")
            raise RuntimeError("failed while writing")
    assert (out / "a.txt").read_text() == "new"                      # the earlier output, untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]     # no staging directory left behind
