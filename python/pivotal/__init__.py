"""pivotal from Python: pivot and spin calibration, tracked-pointer recordings,
tip points in a reference frame, and landmark and surface registration.

The maths is pivotal's C++ libraries (the same ones the ``pivotal`` program
links); this package converts NumPy arrays in and out. Lengths are
millimetres, angles degrees, times seconds. Settings are keyword arguments
named as the keys of ``pivotal run``'s config (docs/run.md), which are the
command line's options with underscores: ``method="lsq"``,
``threshold_mm=2.0``, ``max_rms_mm=1.0``. An unknown keyword, a value of the
wrong type or out of range raises ValueError naming it; a file that cannot be
read raises InputError (a ValueError) with the message the program prints,
naming the file and the line.

Results are dicts whose keys are also attributes: ``result.tip_offset_mm``.
"""

import json as _json
import os as _os

from . import _pivotal
from ._pivotal import POSE_STATUS, InputError, RegistrationRefused, __version__

__all__ = [
    "POSE_STATUS", "InputError", "RegistrationRefused", "__version__",
    "CalibrationResult", "SpinResult", "Recording", "TipPoints", "LandmarkRegistration",
    "SurfaceRegistration", "Registration",
    "calibrate", "calibrate_spin", "calibrate_recording", "read_recording", "tip_points",
    "tip_points_from_recording", "register", "register_landmarks", "register_surface",
]


class Result(dict):
    """A dict whose keys are also read as attributes."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def __dir__(self):
        return list(super().__dir__()) + list(self.keys())


class CalibrationResult(Result):
    """A pivot calibration: ``tip_offset_mm`` (p, sensor frame), ``pivot_point_mm``
    (q), ``covariance`` (6x6 of [q; p], mm²), residuals, coverage, warnings and
    gates. ``solved`` is False with ``refusal`` saying why when the poses
    cannot give an answer; ``passed`` says whether every quality gate passed."""


class SpinResult(Result):
    """A spin calibration: the shaft's direction ``axis_sensor`` with its
    covariance and 1σ, the spin range, tilt, warnings and gates."""


class Recording(Result):
    """A recording's frames: ``timestamps``, ``indices``, and per tool (its pose
    name, e.g. "StylusToTracker") ``poses[name]`` as (N, 4, 4)
    tracker_from_tool and ``status[name]`` as codes into POSE_STATUS."""


class TipPoints(Result):
    """Tip points g = x + R p of a recording in ``frame`` (the reference's, or
    the tracker's): ``points_mm`` (N, 3), NaN where ``status`` is not ok."""


class LandmarkRegistration(Result):
    """A landmark registration: ``model_from_reference``, FRE, FLE with its
    interval, predicted TRE at the targets, leave-one-out per landmark."""


class SurfaceRegistration(Result):
    """A surface registration: ``model_from_reference``, distances, inliers,
    the covariance and the weak directions."""


class Registration(Result):
    """``pivotal register`` from Python: ``registration`` is registration.json
    as the program writes it; ``landmarks`` and ``surface`` the two parts."""


def _path(p):
    return _os.fspath(p) if isinstance(p, _os.PathLike) else p


def _paths(settings):
    return {k: _path(v) for k, v in settings.items()}


def calibrate(poses=None, *, positions=None, quaternions=None, timestamps=None, valid=None, **settings):
    """Pivot calibration from poses of the pointer's sensor in the tracker.

    Give ``poses`` as an (N, 4, 4) array of tracker_from_sensor, or
    ``positions`` (N, 3) [mm] with ``quaternions`` (N, 4) in (w, x, y, z)
    order. ``timestamps`` [s] order the slip check; ``valid`` (N,) marks
    poses the tracker flagged. Settings: ``method`` ("robust", "lsq",
    "two-step", "sphere"), ``threshold_mm``, ``threshold_sigmas``,
    ``hypotheses``, ``seed``, ``max_rms_mm``, ``min_coverage_deg``,
    ``slip_chunks``, ``slip_tolerance_mm``, ``slip_gate`` and the other keys of
    the config's ``calibration`` section.
    """
    return CalibrationResult(_pivotal._calibrate(poses, positions=positions, quaternions=quaternions,
                                                 timestamps=timestamps, valid=valid, **settings))


def calibrate_spin(poses=None, *, positions=None, quaternions=None, timestamps=None, valid=None,
                   tip_offset_mm=None, **settings):
    """The shaft's direction from poses of the pointer spinning about it in the
    divot. ``tip_offset_mm`` (p from a pivot calibration) orients the axis
    toward the tip and adds the tip check. Settings: the keys of the config's
    ``calibration.spin_gates`` (``min_spin_deg``, ``max_tilt_rms_deg``, ...).
    """
    return SpinResult(_pivotal._calibrate_spin(poses, positions=positions, quaternions=quaternions,
                                               timestamps=timestamps, valid=valid, tip_offset_mm=tip_offset_mm,
                                               **settings))


def calibrate_recording(path, **settings):
    """``pivotal calibrate PATH``: reads the recording (any format the program
    reads) and calibrates the pointer. Settings: the source's (``format``,
    ``columns``, ``units``, ``tool_name``, ``tools``, ``skip_lines``,
    ``rate_hz``, ``missing``), ``tool``, ``reference``, ``tip_radius_mm``,
    ``spin``, ``spin_gates`` (a dict), ``estimate_time_offset``,
    ``time_offset_range_s`` and the pivot settings of :func:`calibrate`.
    ``tool`` in the result is tool.json as the program writes it (None when
    refused).
    """
    r = CalibrationResult(_pivotal._calibrate_recording(_path(path), **settings))
    text = r.pop("tool_json")
    r["tool"] = _json.loads(text) if text is not None else None
    if r["spin"] is not None:
        r["spin"] = SpinResult(r["spin"])
    if r["time_offset"] is not None:
        r["time_offset"] = Result(r["time_offset"])
    return r


def read_recording(path, **settings):
    """Every frame of a recording, as arrays. Settings: the source's keys
    (``format``, ``columns``, ``units``, ``tool_name``, ``tools``,
    ``skip_lines``, ``rate_hz``, ``missing``), as the config's ``source``."""
    return Recording(_pivotal._read_recording(_path(path), **settings))


def tip_points(poses, tip_offset_mm, reference_poses=None):
    """Eq. 1, g = x + R p, for (N, 4, 4) tracker_from_tool poses; with
    ``reference_poses`` (N, 4, 4 tracker_from_reference) in the reference's
    frame. Returns an (N, 3) array [mm]."""
    return _pivotal._tip_points(poses, tip_offset_mm, reference_poses)


def tip_points_from_recording(path, *, tool="", tip_offset_mm=None, tool_file="", reference="", **settings):
    """The tip's path in a recording, paired with the reference as
    ``pivotal digitize`` pairs it. Give the tip offset as ``tip_offset_mm`` or
    ``tool_file`` (tool.json or PLUS XML). Settings: the source's keys and the
    config's ``pairing`` keys (``tool_time_offset_s``,
    ``reference_time_offset_s``, ``max_pairing_gap_s``)."""
    return TipPoints(_pivotal._tip_points_from_recording(_path(path), tool=tool, tip_offset_mm=tip_offset_mm,
                                                         tool_file=_path(tool_file), reference=reference,
                                                         **settings))


def register(**settings):
    """``pivotal register`` on files: ``landmarks``, ``model_landmarks``,
    ``sweep``, ``mesh``, ``init``, ``tool_file``, ``tool``, ``targets``,
    ``mesh_units``, and the config's ``registration`` keys (``scale``,
    ``fle_mm``, ``exclude_outliers``, ``surface`` as a dict, ...). The same
    function the program runs, so the same answers."""
    r = Registration(_pivotal._register(**_paths(settings)))
    r["registration"] = _json.loads(r.pop("registration_json"))
    if r["landmarks"] is not None:
        r["landmarks"] = LandmarkRegistration(r["landmarks"])
    if r["surface"] is not None:
        r["surface"] = SurfaceRegistration(r["surface"])
    return r


def register_landmarks(digitized, model, *, targets=None, tip_offset_covariance_mm2=None, **settings):
    """Paired-point registration by label. ``digitized`` (reference frame) and
    ``model`` (model space) are each a landmark file's path, a dict
    {label: (x, y, z)} or a list of (label, (x, y, z)); ``targets`` likewise.
    Settings: ``scale``, ``fle_mm``, ``collinearity_threshold``,
    ``confidence_level``, ``exclude_outliers``. Raises RegistrationRefused
    when it cannot be given (fewer than 3 matches, collinear landmarks)."""
    r = LandmarkRegistration(_pivotal._register_landmarks(
        _path(digitized), _path(model), targets=_path(targets), tip_offset_covariance_mm2=tip_offset_covariance_mm2,
        **settings))
    if "all" in r:
        r["all"] = LandmarkRegistration(r["all"])
    return r


def register_surface(sweep, mesh, *, init=None, **settings):
    """Surface registration of a sweep ((N, 3) ball-tip centres, reference
    frame) onto ``mesh`` (a mesh file's path, or a (vertices, faces) pair),
    from ``init`` (4x4 model_from_reference; None: a global start). Settings:
    ``tip_radius_mm``, ``mesh_units``, ``mesh_index`` and the config's
    ``registration.surface`` keys (``max_iterations``, ``kernel``,
    ``trim_fraction``, ...)."""
    return SurfaceRegistration(_pivotal._register_surface(sweep, _path(mesh), init=init, **settings))
