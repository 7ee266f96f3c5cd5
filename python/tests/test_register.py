"""Registration from Python: the same answers as `pivotal register`."""
import json

import numpy as np
import pytest

import pivotal
from conftest import run_pivotal


def cli_registration(demo, name, *args):
    out = demo["dir"] / f"{name}.json"
    run_pivotal("register", *args, "-o", out, "-q", ok=(0, 1))
    return json.loads(out.read_text())


def test_register_on_files_equals_the_program(demo):
    files = dict(landmarks=demo["landmarks"], model_landmarks=demo["model"], mesh=demo["mesh"],
                 tool_file=demo["tool"])
    cli = cli_registration(demo, "reg-landmarks", "--landmarks", demo["landmarks"], "--model-landmarks", demo["model"],
                           "--mesh", demo["mesh"], "--tool-file", demo["tool"])
    r = pivotal.register(**files)
    assert r.solved
    for key in ("model_from_reference", "method", "transform_sd"):
        assert r.registration[key] == cli[key], key
    assert r.registration["landmarks"]["fre_rms_mm"] == cli["landmarks"]["fre_rms_mm"]
    assert r.landmarks.fre_rms_mm == pytest.approx(cli["landmarks"]["fre_rms_mm"], abs=1e-9)
    np.testing.assert_array_equal(r.model_from_reference, np.asarray(cli["model_from_reference"]))


def test_register_landmarks_on_arrays_equals_the_program(demo):
    digitized = {lm["label"]: lm["position_mm"] for lm in json.loads(demo["landmarks"].read_text())["landmarks"]}
    cli = cli_registration(demo, "landmarks-only", "--landmarks", demo["landmarks"], "--model-landmarks",
                           demo["model"])
    r = pivotal.register_landmarks(digitized, str(demo["model"]))
    assert r.count == 6
    np.testing.assert_allclose(r.model_from_reference, np.asarray(cli["model_from_reference"]), atol=1e-9)
    assert r.fre_rms_mm == pytest.approx(cli["landmarks"]["fre_rms_mm"], abs=1e-9)
    assert r.fle_mm == pytest.approx(cli["landmarks"]["fle_mm"], abs=1e-9)
    # A list of pairs gives the same, and three collinear points are refused.
    pairs = pivotal.register_landmarks(list(digitized.items()), str(demo["model"]))
    np.testing.assert_array_equal(pairs.model_from_reference, r.model_from_reference)
    line = {k: [float(i), 0.0, 0.0] for i, k in enumerate("ABC")}
    with pytest.raises(pivotal.RegistrationRefused):
        pivotal.register_landmarks(line, line)


def test_register_surface_on_arrays_equals_the_program(demo):
    init = demo["dir"] / "init.txt"
    landmarks = cli_registration(demo, "for-init", "--landmarks", demo["landmarks"], "--model-landmarks",
                                 demo["model"])
    np.savetxt(init, np.asarray(landmarks["model_from_reference"]))
    cli = cli_registration(demo, "sweep", "--sweep", demo["sweep"], "--mesh", demo["mesh"], "--init", init,
                           "--tool-file", demo["tool"])
    files = pivotal.register(sweep=demo["sweep"], mesh=demo["mesh"], init=init, tool_file=demo["tool"])
    assert files.registration["model_from_reference"] == cli["model_from_reference"]
    # The sweep's points and the mesh as arrays, with the tool's tip radius.
    import struct
    data = demo["mesh"].read_bytes()
    (n,) = struct.unpack_from("<I", data, 80)
    tri = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=n,
                        offset=84)
    # Welded: triangles share their corners, as the mesh reader welds them.
    vertices, faces = np.unique(tri["v"].reshape(-1, 3).astype(np.float64), axis=0, return_inverse=True)
    faces = faces.reshape(n, 3)
    sweep = files.registered_sweep_mm  # model space: map back with the inverse
    t = np.asarray(cli["model_from_reference"])
    points = (np.linalg.inv(t) @ np.c_[sweep, np.ones(len(sweep))].T).T[:, :3]
    radius = json.loads(demo["tool"].read_text())["tip_radius_mm"]
    arrays = pivotal.register_surface(points, (vertices, faces), init=np.asarray(landmarks["model_from_reference"]),
                                      tip_radius_mm=radius)
    assert arrays.converged and not arrays.failure
    np.testing.assert_allclose(arrays.model_from_reference, t, atol=1e-4)
    with pytest.raises(ValueError, match="trim_fraction"):
        pivotal.register_surface(points, (vertices, faces), init=np.eye(4), trim_fraction=2.0)
    with pytest.raises(ValueError, match="out of range"):
        pivotal.register_surface(points, (vertices, np.array([[0, 1, 10**9]])), init=np.eye(4))
