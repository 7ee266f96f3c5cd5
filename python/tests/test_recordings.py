"""Recordings and tip points from Python against the program's own output."""
import json

import numpy as np
import pytest

import pivotal
from conftest import TESTDATA, shared


def test_plus_recording_arrays():
    rec = pivotal.read_recording(shared("plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha"))
    assert len(rec.timestamps) == 801
    assert set(rec.tools) >= {"ProbeToTracker", "ReferenceToTracker", "StylusToTracker"}
    for name in rec.tools:
        poses = rec.poses[name]
        assert poses.shape == (801, 4, 4)
        ok = rec.status[name] == 0
        assert pivotal.POSE_STATUS[0] == "OK"
        rot = poses[ok, :3, :3]
        np.testing.assert_allclose(rot @ rot.transpose(0, 2, 1), np.broadcast_to(np.eye(3), rot.shape), atol=3e-3)
    assert np.all(np.diff(rec.timestamps) >= 0)


def test_tip_points_equal_the_digitized_landmarks(demo):
    # The digitizer's landmarks are means of tip points over each dwell:
    # every landmark must lie among the recording's tip points, in the
    # reference's frame, as tip_points on the arrays gives them too.
    tool = json.loads(demo["tool"].read_text())
    tips = pivotal.tip_points_from_recording(TESTDATA / "landmarks_demo.igs.mha", tool="Stylus",
                                             tool_file=demo["tool"], reference="Reference")
    assert tips.frame == "Reference"
    np.testing.assert_array_equal(tips.tip_offset_mm, tool["tip_offset_mm"])
    rec = pivotal.read_recording(TESTDATA / "landmarks_demo.igs.mha")
    by_hand = pivotal.tip_points(rec.poses["StylusToTracker"], tool["tip_offset_mm"],
                                 reference_poses=rec.poses["ReferenceToTracker"])
    ok = tips.status == 0
    np.testing.assert_allclose(tips.points_mm[ok], by_hand[ok], atol=1e-9)
    landmarks = json.loads(demo["landmarks"].read_text())["landmarks"]
    assert len(landmarks) == 6
    for lm in landmarks:
        d = np.linalg.norm(tips.points_mm[ok] - np.asarray(lm["position_mm"]), axis=1)
        assert d.min() < 1.0, lm["label"]


def test_pairing_settings_are_checked():
    with pytest.raises(ValueError, match="max_pairing_gap_s"):
        pivotal.tip_points_from_recording(TESTDATA / "landmarks_demo.igs.mha", tool="Stylus",
                                          tip_offset_mm=[0, 0, 100], reference="Reference", max_pairing_gap_s=-1)
    with pytest.raises(ValueError, match="tip_offset_mm or tool_file"):
        pivotal.tip_points_from_recording(TESTDATA / "landmarks_demo.igs.mha", tool="Stylus")
