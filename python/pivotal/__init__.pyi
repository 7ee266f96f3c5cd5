# Type stubs of the pivotal package (python/pivotal/__init__.py).
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
POSE_STATUS: List[str]

class InputError(ValueError): ...
class RegistrationRefused(RuntimeError): ...

ArrayLike = npt.ArrayLike
Path = Union[str, os.PathLike]
Points = Union[Path, Mapping[str, ArrayLike], Sequence[Tuple[str, ArrayLike]]]

class Result(Dict[str, Any]):
    def __getattr__(self, name: str) -> Any: ...

class CalibrationResult(Result):
    solved: bool
    refusal: str
    passed: bool
    method: str
    tip_offset_mm: np.ndarray
    pivot_point_mm: np.ndarray
    covariance: np.ndarray
    tip_offset_sd_mm: np.ndarray
    pivot_point_sd_mm: np.ndarray
    residual_mm: np.ndarray
    inlier: np.ndarray
    status: np.ndarray
    samples_total: int
    samples_usable: int
    samples_used: int
    samples_rejected: int
    samples_invalid: int
    samples_repeated: int
    rms_error_mm: float
    mean_error_mm: float
    max_error_mm: float
    threshold_mm: float
    condition_number: float
    coverage_deg: np.ndarray
    coverage_eigenvalues: np.ndarray
    coverage_directions: np.ndarray
    rotation_span_deg: float
    slip: Dict[str, Any]
    warnings: List[str]
    gate_failures: List[str]

class SpinResult(Result):
    solved: bool
    refusal: str
    passed: bool
    axis_sensor: np.ndarray
    axis_tracker: np.ndarray
    axis_covariance_rad2: np.ndarray
    axis_sd_deg: float
    spin_range_deg: float
    tilt_rms_deg: float
    tip_rms_mm: Optional[float]
    warnings: List[str]
    gate_failures: List[str]

class Recording(Result):
    tools: List[str]
    timestamps: np.ndarray
    indices: np.ndarray
    lines: np.ndarray
    trigger: np.ndarray
    poses: Dict[str, np.ndarray]
    status: Dict[str, np.ndarray]
    warnings: List[str]
    description: str
    format_note: str

class TipPoints(Result):
    frame: str
    timestamps: np.ndarray
    indices: np.ndarray
    points_mm: np.ndarray
    status: np.ndarray
    skew_s: np.ndarray
    tip_offset_mm: np.ndarray

class LandmarkRegistration(Result):
    model_from_reference: np.ndarray
    scale: float
    count: int
    fre_rms_mm: float
    fre_max_mm: float
    fle_mm: float
    fle_ci_mm: Tuple[float, float]
    covariance: np.ndarray
    per_landmark: List[Dict[str, Any]]
    predicted_tre: List[Dict[str, Any]]
    warnings: List[str]

class SurfaceRegistration(Result):
    model_from_reference: np.ndarray
    converged: bool
    iterations: int
    rms_mm: float
    signed_distance_mm: np.ndarray
    inlier: np.ndarray
    covariance: np.ndarray
    weak_directions: List[str]
    failure: str
    warnings: List[str]

class Registration(Result):
    solved: bool
    refusal: str
    method: str
    model_from_reference: np.ndarray
    covariance: np.ndarray
    landmarks: Optional[LandmarkRegistration]
    surface: Optional[SurfaceRegistration]
    registered_sweep_mm: np.ndarray
    registered_sweep_distance_mm: np.ndarray
    registration: Dict[str, Any]
    warnings: List[str]

def calibrate(poses: Optional[ArrayLike] = ..., *, positions: Optional[ArrayLike] = ...,
              quaternions: Optional[ArrayLike] = ..., timestamps: Optional[ArrayLike] = ...,
              valid: Optional[ArrayLike] = ..., **settings: Any) -> CalibrationResult: ...
def calibrate_spin(poses: Optional[ArrayLike] = ..., *, positions: Optional[ArrayLike] = ...,
                   quaternions: Optional[ArrayLike] = ..., timestamps: Optional[ArrayLike] = ...,
                   valid: Optional[ArrayLike] = ..., tip_offset_mm: Optional[ArrayLike] = ...,
                   **settings: Any) -> SpinResult: ...
def calibrate_recording(path: Path, **settings: Any) -> CalibrationResult: ...
def read_recording(path: Path, **settings: Any) -> Recording: ...
def tip_points(poses: ArrayLike, tip_offset_mm: ArrayLike, reference_poses: Optional[ArrayLike] = ...) -> np.ndarray: ...
def tip_points_from_recording(path: Path, *, tool: str = ..., tip_offset_mm: Optional[ArrayLike] = ...,
                              tool_file: Path = ..., reference: str = ..., **settings: Any) -> TipPoints: ...
def register(**settings: Any) -> Registration: ...
def register_landmarks(digitized: Points, model: Points, *, targets: Optional[Points] = ...,
                       tip_offset_covariance_mm2: Optional[ArrayLike] = ..., **settings: Any) -> LandmarkRegistration: ...
def register_surface(sweep: ArrayLike, mesh: Union[Path, Tuple[ArrayLike, ArrayLike]], *,
                     init: Optional[ArrayLike] = ..., **settings: Any) -> SurfaceRegistration: ...
