"""Outputs go where the path leads: through symbolic links, and into devices and pipes as they
are, never replacing them with a regular file."""

from __future__ import annotations

import os
import stat
import threading

import pytest

from optnano.atomic import atomic_write, check_writable
from optnano.errors import InputError
from optnano.frf.synth import frequency_grid, synthesize
from optnano.frf.writer import write_frf
from optnano.plants import MBK


def test_a_symlink_is_written_through_to_its_target(tmp_path):
    target = tmp_path / "real" / "model.json"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    atomic_write(link, "new")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == "new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["model.json"]  # no temp left


def test_a_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "out.json"
    link.symlink_to(tmp_path / "made.json")
    atomic_write(link, "x")
    assert link.is_symlink() and (tmp_path / "made.json").read_text() == "x"


def test_a_chain_of_symlinks_and_a_relative_link(tmp_path):
    (tmp_path / "final.txt").write_text("old")
    (tmp_path / "b").symlink_to("final.txt")  # relative
    (tmp_path / "a").symlink_to(tmp_path / "b")
    atomic_write(tmp_path / "a", "new")
    assert (tmp_path / "final.txt").read_text() == "new"
    assert (tmp_path / "a").is_symlink() and (tmp_path / "b").is_symlink()


def test_dev_null_stays_a_device():
    before = os.stat("/dev/null")
    assert str(check_writable("/dev/null")) == "/dev/null"
    atomic_write("/dev/null", "discarded")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


def test_a_fifo_is_written_directly(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    reader.start()
    atomic_write(fifo, b"through the pipe")
    reader.join(timeout=10)
    assert got == [b"through the pipe"] and stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_a_socket_is_refused(tmp_path):
    import socket

    path = tmp_path / "s"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(path))
        with pytest.raises(InputError, match="socket"):
            atomic_write(path, "x")


def test_commands_write_through_a_symlink_and_into_dev_null(cli, tmp_path):
    data = tmp_path / "d.csv"
    write_frf(synthesize(MBK(m=0.02, b=5.0, k=1e5), frequency_grid(10, 2000, 300), noise=0.01,
                         seed=1), data)
    target = tmp_path / "store" / "model.json"
    target.parent.mkdir()
    link = tmp_path / "model.json"
    link.symlink_to(target)
    r = cli("identify", data, "--model", "mbk", "-o", link)
    assert r.code == 0, r
    assert link.is_symlink() and '"schema": "optnano.model/1"' in target.read_text()
    r = cli("identify", data, "--model", "mbk", "-o", "/dev/null")
    assert r.code == 0 and stat.S_ISCHR(os.stat("/dev/null").st_mode), r
    r = cli("trajectory", "circle", "--radius", "1e-6", "--frequency", "5", "--revolutions", "1",
            "--ts", "1e-3", "-o", "/dev/null")
    assert r.code == 0 and stat.S_ISCHR(os.stat("/dev/null").st_mode), r


def test_a_dash_is_refused_with_the_way_to_stdout(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match="/dev/stdout"):
        check_writable("-")
    assert not (tmp_path / "-").exists()
    assert check_writable("./-").name == "-"  # a file really named '-' stays possible
