"""Reliability: interrupted and unusual writes, with real signals, symlinks, pipes and modes."""

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

EXE = Path(sys.executable).with_name("flexhub")


def run(*args, check=True, cwd=None):
    proc = subprocess.run([str(EXE), *args], capture_output=True, text=True, timeout=300, cwd=cwd)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def _inodes(folder: Path) -> dict[str, int]:
    return {f.name: f.stat().st_ino for f in folder.iterdir()}


@pytest.fixture(scope="module")
def old_report(tmp_path_factory):
    base = tmp_path_factory.mktemp("old")
    run("paper", "--out", str(base / "rep"), "--quiet")
    return base / "rep"


@pytest.mark.parametrize(
    ("sig", "after"),
    [
        (signal.SIGTERM, "writing report.md and report.html"),
        (signal.SIGINT, "writing figures and data"),
    ],
)
def test_signal_during_paper_leaves_old_or_new_and_no_staging(tmp_path, old_report, sig, after):
    target = tmp_path / "rep"
    subprocess.run(["cp", "-a", str(old_report), str(target)], check=True)
    before = _inodes(target)
    proc = subprocess.Popen(
        [str(EXE), "paper", "--out", str(target)], stderr=subprocess.PIPE, text=True
    )
    assert proc.stderr is not None
    for line in proc.stderr:
        if after in line:
            time.sleep(0.01)
            proc.send_signal(sig)
            break
    rest = proc.stderr.read()
    rc = proc.wait(timeout=120)
    now = _inodes(target)
    if rc == 0:  # finished before the signal landed: all new
        assert set(now) == set(before) and not set(now.values()) & set(before.values())
    else:
        assert rc == 130 and rest.strip().splitlines()[-1] == "flexhub: interrupted", rest
        assert now == before  # the old report, untouched
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]  # no staging folder left


def test_paper_refuses_root_and_foreign_folders(tmp_path):
    proc = run("paper", "--out", "/", "--quiet", check=False)
    assert proc.returncode == 2 and "root" in proc.stderr and proc.stderr.count("\n") == 1
    foreign = tmp_path / "photos"
    foreign.mkdir()
    (foreign / "cat.jpg").write_text("meow")
    proc = run("paper", "--out", str(foreign), "--quiet", check=False)
    assert proc.returncode == 2 and "--force" in proc.stderr
    assert [p.name for p in foreign.iterdir()] == ["cat.jpg"]


def test_paper_through_a_symlink_and_into_a_read_only_parent(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    run("paper", "--out", str(link), "--quiet")
    assert link.is_symlink() and (real / "report.html").is_file()
    parent = tmp_path / "ro"
    (parent / "rep").mkdir(parents=True)
    parent.chmod(0o555)
    try:
        if os.access(parent, os.W_OK):
            pytest.skip("running as a user who can write anywhere (root): no read-only parent")
        run("paper", "--out", str(parent / "rep"), "--quiet")
        assert (parent / "rep" / "report.html").is_file()
    finally:
        parent.chmod(0o755)


def test_csv_keeps_mode_and_symlink_and_writes_to_a_pipe(tmp_path):
    target = tmp_path / "data.csv"
    target.write_text("old")
    target.chmod(0o640)
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    run("frf", "--omega", "1,2", "--output", "hub", "--csv", str(link))
    assert link.is_symlink() and target.read_text().startswith("omega")
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    fresh = tmp_path / "fresh.csv"
    old = os.umask(0o027)
    try:
        run("frf", "--omega", "1,2", "--output", "hub", "--csv", str(fresh))
    finally:
        os.umask(old)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o640
    proc = run("frf", "--omega", "1,2", "--output", "hub", "--csv", "/dev/stdout")
    assert proc.stdout.startswith("omega")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.csv", "fresh.csv", "link.csv"]
