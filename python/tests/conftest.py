"""Shared fixtures: the real recordings (../shared/data), the shipped demo
data (testdata/), the program, and a demo session digitized by it."""
import os
import pathlib
import subprocess

import pytest

SOURCE = pathlib.Path(os.environ.get("PIVOTAL_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
SHARED = pathlib.Path(os.environ.get("PIVOTAL_SHARED_DATA", SOURCE.parent / "shared" / "data"))
BINARY = os.environ.get("PIVOTAL_BINARY", str(SOURCE / "build" / "apps" / "pivotal"))
TESTDATA = SOURCE / "testdata"


def shared(relative):
    path = SHARED / relative
    if not path.exists():
        pytest.skip(f"real data not found: {path}")
    return path


def run_pivotal(*args, ok=(0,)):
    """Runs the program; returns the completed process (stderr as text)."""
    p = subprocess.run([BINARY, *map(str, args)], capture_output=True, text=True)
    assert p.returncode in ok, f"pivotal {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}"
    return p


@pytest.fixture(scope="session")
def demo(tmp_path_factory):
    """The demo's pointer calibrated and its landmarks and sweep digitized by
    the program, as the README's walk-through does."""
    out = tmp_path_factory.mktemp("demo")
    tool = out / "tool.json"
    run_pivotal("calibrate", TESTDATA / "pivot_demo.igs.mha", "--tool", "Stylus", "--tip-radius-mm", "1.5",
                "-o", tool, "-q")
    landmarks = out / "landmarks.json"
    run_pivotal("digitize", TESTDATA / "landmarks_demo.igs.mha", "--tool-file", tool, "--tool", "Stylus",
                "--reference", "Reference", "--mode", "landmarks", "--labels", "P1,P2,P3,P4,P5,P6",
                "-o", landmarks, "-q")
    sweep = out / "sweep.pcd"
    run_pivotal("digitize", TESTDATA / "sweep_demo.igs.mha", "--tool-file", tool, "--tool", "Stylus",
                "--reference", "Reference", "--mode", "sweep", "-o", sweep, "-q")
    return {"dir": out, "tool": tool, "landmarks": landmarks, "sweep": sweep,
            "model": TESTDATA / "phantom_landmarks.mrk.json", "mesh": TESTDATA / "phantom.stl"}
