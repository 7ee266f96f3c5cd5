"""Calibration from Python: the published answers of the real recordings,
arrays against the program, known truth, refusals and settings errors."""
import json

import numpy as np
import pytest

import pivotal
from conftest import TESTDATA, run_pivotal, shared

LSQR = {"format": "table", "columns": "x,y,z,qx,qy,qz,qw"}


def test_clean_recording_gives_every_published_digit():
    # LSQRRecipes' pivot_clean.txt, least squares (../shared/data/README.md).
    r = pivotal.calibrate_recording(shared("lsqrrecipes/pivot_clean.txt"), method="lsq", **LSQR)
    assert r.solved and r.passed
    assert r.samples_total == 481 and r.samples_used == 481
    p, q = r.tip_offset_mm, r.pivot_point_mm
    assert (round(p[0], 4), round(p[1], 4), round(p[2], 3)) == (-17.7799, 1.1113, -156.865)
    assert (round(q[0], 3), round(q[1], 4), round(q[2], 2)) == (146.901, -62.9689, -1042.14)
    assert round(r.rms_error_mm, 3) == 0.511
    assert round(r.max_error_mm, 3) == 1.226
    assert r.tool["tip_offset_mm"] == pytest.approx(list(p), abs=1e-9)


def test_outlier_recording_robust_lands_on_the_clean_answer():
    r = pivotal.calibrate_recording(shared("lsqrrecipes/pivot_outliers.txt"), **LSQR)
    assert r.solved and r.passed and r.samples_total == 480
    assert np.linalg.norm(r.tip_offset_mm - [-17.7799, 1.1113, -156.865]) < 0.5
    assert np.linalg.norm(r.pivot_point_mm - [146.901, -62.9689, -1042.14]) < 0.5
    assert 130 <= r.samples_rejected <= 160
    lsq = pivotal.calibrate_recording(shared("lsqrrecipes/pivot_outliers.txt"), method="lsq", **LSQR)
    assert lsq.solved and not lsq.passed
    assert lsq.rms_error_mm == pytest.approx(33.6, abs=0.05)


def test_arrays_and_quaternions_give_what_the_recording_gives():
    rec = pivotal.read_recording(shared("lsqrrecipes/pivot_clean.txt"), **LSQR)
    (name,) = rec.tools
    poses = rec.poses[name]
    assert poses.shape == (481, 4, 4) and (rec.status[name] == 0).all()
    from_file = pivotal.calibrate_recording(shared("lsqrrecipes/pivot_clean.txt"), method="lsq", **LSQR)
    from_arrays = pivotal.calibrate(poses, method="lsq", timestamps=rec.timestamps)
    np.testing.assert_array_equal(from_arrays.tip_offset_mm, from_file.tip_offset_mm)
    np.testing.assert_array_equal(from_arrays.covariance, from_file.covariance)
    # The same poses as positions and (w, x, y, z) quaternions.
    rot = poses[:, :3, :3]
    w = np.sqrt(np.maximum(0.0, 1.0 + rot[:, 0, 0] + rot[:, 1, 1] + rot[:, 2, 2])) / 2.0
    x = (rot[:, 2, 1] - rot[:, 1, 2]) / (4.0 * w)
    y = (rot[:, 0, 2] - rot[:, 2, 0]) / (4.0 * w)
    z = (rot[:, 1, 0] - rot[:, 0, 1]) / (4.0 * w)
    quat = pivotal.calibrate(positions=poses[:, :3, 3], quaternions=np.stack([w, x, y, z], axis=1), method="lsq")
    np.testing.assert_allclose(quat.tip_offset_mm, from_file.tip_offset_mm, atol=1e-6)


def test_the_program_and_python_write_the_same_tool(tmp_path):
    tool = tmp_path / "tool.json"
    run_pivotal("calibrate", TESTDATA / "pivot_demo.igs.mha", "--tool", "Stylus", "--tip-radius-mm", "1.5",
                "-o", tool, "-q")
    r = pivotal.calibrate_recording(TESTDATA / "pivot_demo.igs.mha", tool="Stylus", tip_radius_mm=1.5)
    written = json.loads(tool.read_text())
    for key in ("tip_offset_mm", "pivot_point_mm", "rms_error_mm", "tip_offset_covariance_mm2", "samples_used"):
        assert r.tool[key] == written[key], key


def simulated_pivot(rng, n=200, p=(3.0, -8.0, 160.0), q=(40.0, 25.0, -900.0), noise_mm=0.2):
    """Poses pivoting about q with the tip at p, tilted up to about 40° each way."""
    poses = np.zeros((n, 4, 4))
    for i in range(n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = np.radians(rng.uniform(0.0, 40.0))
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        rot = np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k
        poses[i, :3, :3] = rot
        poses[i, :3, 3] = np.asarray(q) - rot @ np.asarray(p) + rng.normal(scale=noise_mm, size=3)
        poses[i, 3, 3] = 1.0
    return poses


def test_known_truth_within_the_reported_uncertainty():
    rng = np.random.default_rng(7)
    p_true = np.array([3.0, -8.0, 160.0])
    z = []
    for _ in range(40):
        r = pivotal.calibrate(simulated_pivot(rng, p=p_true), method="lsq")
        assert r.solved
        err = r.tip_offset_mm - p_true
        cov = r.covariance[3:, 3:]
        z.append(err @ np.linalg.solve(cov, err))
    # Mean NEES of p is 3 (χ²₃) when the covariance is honest: 40 runs give
    # a mean within about ±1.0 of it (4σ of the mean is 4·√(6/40) ≈ 1.5).
    assert 2.0 < np.mean(z) < 4.5


def test_refusals_and_gates_are_results_not_exceptions():
    rng = np.random.default_rng(3)
    poses = simulated_pivot(rng, n=2)
    r = pivotal.calibrate(poses)
    assert not r.solved and r.refusal
    strict = pivotal.calibrate(simulated_pivot(rng), max_rms_mm=0.01)
    assert strict.solved and not strict.passed and strict.gate_failures
    flagged = pivotal.calibrate(simulated_pivot(rng, n=50), valid=[i % 2 == 0 for i in range(50)])
    assert flagged.samples_invalid == 25


def test_settings_errors_name_the_keyword():
    poses = simulated_pivot(np.random.default_rng(1))
    with pytest.raises(ValueError, match="threshhold_mm.*threshold_mm"):
        pivotal.calibrate(poses, threshhold_mm=2.0)
    with pytest.raises(ValueError, match="method"):
        pivotal.calibrate(poses, method="magic")
    with pytest.raises(ValueError, match="max_rms_mm"):
        pivotal.calibrate(poses, max_rms_mm=-1.0)
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        pivotal.calibrate(np.zeros((5, 3)))


def test_bad_files_raise_the_programs_message(tmp_path):
    bad = tmp_path / "broken.igs.mha"
    bad.write_bytes(b"ObjectType = Image\nNDims = 3\nDimSize = 1 1 1000000000\nElementDataFile = LOCAL\n")
    with pytest.raises(pivotal.InputError) as python_error:
        pivotal.calibrate_recording(bad, tool="Stylus")
    cli = run_pivotal("calibrate", bad, "--tool", "Stylus", "-o", tmp_path / "t.json", ok=(2,))
    assert str(python_error.value) in cli.stderr
    assert str(bad) in str(python_error.value)
    with pytest.raises(pivotal.InputError, match="missing.mha"):
        pivotal.read_recording(tmp_path / "missing.mha")
