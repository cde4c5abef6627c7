"""Type stubs of the afckf module (the pybind11 extension built from python/src).

Installed as afckf/__init__.pyi beside the extension afckf/__init__.<abi>.so and py.typed.
python/tests/test_stubs.py holds these names and signatures equal to the module's (parameter
names, order, kinds and defaults), so they cannot drift; the types here are the precise ones
the docstrings describe (pybind11's own signatures say only object, dict, list).
"""

import os
from typing import Any, Literal, Mapping, Sequence, TypedDict, overload

import numpy as np
import numpy.typing as npt

__version__: str
__commit__: str

_FloatArray = npt.NDArray[np.float64]
_BoolArray = npt.NDArray[np.bool_]
# The names with a leading underscore are the stubs' own (typing only), not the module's.
# What the array arguments accept: anything np.asarray converts to float64 (lists, float32,
# integer or non-contiguous arrays).
_ArrayIn = npt.ArrayLike
_ParamValue = float | int | bool | str
_PathLike = str | bytes | os.PathLike[str]

class Error(ValueError):
    """What was given cannot be used (afckf::Error); the message names what and where."""

class InputError(Error):
    """An input file is malformed (afckf::InputError); the message names file, line and column."""

class _ParamSchema(TypedDict):
    name: str
    kind: Literal["real", "integer", "boolean", "choice"]
    default: _ParamValue
    lower: float
    upper: float
    lower_open: bool
    upper_open: bool
    scale: Literal["linear", "log"]
    unit: str
    meaning: str
    tunable: bool
    choices: list[str]
    input: str | None

class _FilterInfo(TypedDict):
    name: str
    description: str
    reference: str
    uses_magnetometer: bool
    params: list[_ParamSchema]

class _Sensor(TypedDict):
    imu_rate_hz: float
    mag_rate_hz: float
    has_mag: bool
    gyro_noise_rad_s: float
    acc_noise_m_s2: float
    mag_noise: float
    gyro_range_rad_s: float
    gravity_m_s2: float
    earth_field_enu: tuple[float, float, float]
    field_norm: float
    mag_unit: str

class _DiagnosticSignal(TypedDict):
    name: str
    unit: str
    meaning: str

class _Trial(TypedDict):
    name: str
    source: str
    t: _FloatArray  # (N,) s
    gyr: _FloatArray  # (N, 3) rad/s
    acc: _FloatArray  # (N, 3) m/s^2
    mag: _FloatArray  # (N, 3) uT
    mag_fresh: _BoolArray  # (N,)
    truth: _FloatArray | None  # (N, 4) w, x, y, z
    eval: _BoolArray  # (N,)
    sensor: _Sensor
    metadata: dict[str, str]

class _SimulatedTrial(_Trial):
    truth_constants: dict[str, float]
    position_m: _FloatArray  # (N, 3)
    angular_rate_rad_s: _FloatArray  # (N, 3)

# metrics(): the keys of metric_fields(), the CSV columns and JSON keys of `afckf eval`. A
# metric that is not finite (a failed run) is None, as JSON null.
class _Metrics(TypedDict):
    status: Literal["ok", "filter_failed"]
    samples: int
    failed_samples: int
    roll_rms_deg: float | None
    pitch_rms_deg: float | None
    yaw_rms_deg: float | None
    roll_var_deg2: float | None
    pitch_var_deg2: float | None
    yaw_var_deg2: float | None
    total_rmse_deg: float | None
    heading_rmse_deg: float | None
    inclination_rmse_deg: float | None

class _MetricField(TypedDict):
    name: str
    unit: Literal["deg", "deg2"]
    meaning: str

class _Errors(TypedDict):
    """Per-sample errors, deg, each (N,); NaN where a quaternion is not finite."""

    total: _FloatArray
    heading: _FloatArray
    inclination: _FloatArray
    roll: _FloatArray
    pitch: _FloatArray
    yaw: _FloatArray

class _ScenarioKey(TypedDict):
    name: str
    default: str
    unit: str
    meaning: str
    kind: Literal["real", "integer", "boolean", "choice"]
    lower: float
    upper: float
    lower_open: bool
    upper_open: bool

class _Scenario(TypedDict):
    name: str
    description: str
    keys: list[_ScenarioKey]

class _TuneEvaluation(TypedDict):
    evaluation: int
    objective: float
    best: float
    elapsed_s: float
    phase: str

class _TuneSummary(TypedDict):
    filter: str
    algorithm: str
    metric: str
    weights: list[float]
    init: str
    seed: int
    max_evals: int
    max_time_s: float
    train_trials: list[str]
    test_trials: list[str]
    free_parameters: list[str]
    initial: dict[str, _ParamValue]
    best: dict[str, _ParamValue]
    initial_train: float
    best_train: float
    initial_test: float | None
    best_test: float | None
    initial_train_per_trial: list[float]
    best_train_per_trial: list[float]
    initial_test_per_trial: list[float]
    best_test_per_trial: list[float]
    evaluations: int
    global_evaluations: int
    local_evaluations: int
    invalid_evaluations: int
    elapsed_s: float
    global_termination: str
    local_termination: str
    trace: list[_TuneEvaluation]
    best_ini: str
    report: str
    brief: str

class _CrossValidation(TypedDict):
    folds: int
    mean_initial_heldout: float
    mean_best_heldout: float
    runs: list[_TuneSummary]
    report: str

class _TuneResult(_TuneSummary):
    cross_validation: _CrossValidation | None

def filters() -> list[_FilterInfo]: ...

class Filter:
    def __init__(
        self,
        name: str,
        imu_rate_hz: float | None = None,
        params: Mapping[str, _ParamValue] = {},
        sensor: Mapping[str, Any] = {},
        params_file: _PathLike | None = None,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def params(self) -> dict[str, _ParamValue]: ...
    @property
    def sensor(self) -> _Sensor: ...
    @property
    def attitude(self) -> _FloatArray: ...  # (4,) w, x, y, z
    @property
    def diagnostic_signals(self) -> list[_DiagnosticSignal]: ...
    def reset(self, q0: _ArrayIn | None = None) -> None: ...
    def update(
        self,
        gyr: _ArrayIn,
        acc: _ArrayIn,
        mag: _ArrayIn | None = None,
        mag_fresh: bool | int | None = None,
        t: float | None = None,
    ) -> _FloatArray: ...  # (4,)
    @overload
    def run(
        self,
        gyr: _ArrayIn,
        acc: _ArrayIn,
        mag: _ArrayIn | None = None,
        mag_fresh: _ArrayIn | None = None,
        t: _ArrayIn | None = None,
        q0: _ArrayIn | None = None,
        *,
        diagnostics: Literal[False] = False,
    ) -> _FloatArray: ...  # (N, 4) w, x, y, z
    @overload
    def run(
        self,
        gyr: _ArrayIn,
        acc: _ArrayIn,
        mag: _ArrayIn | None = None,
        mag_fresh: _ArrayIn | None = None,
        t: _ArrayIn | None = None,
        q0: _ArrayIn | None = None,
        *,
        diagnostics: Literal[True],
    ) -> tuple[_FloatArray, dict[str, _FloatArray]]: ...

def read_trial(path: _PathLike) -> _Trial: ...
def metrics(q_est: _ArrayIn, q_ref: _ArrayIn, eval_mask: _ArrayIn | None = None) -> _Metrics: ...
def metric_fields() -> list[_MetricField]: ...
def errors(q_est: _ArrayIn, q_ref: _ArrayIn) -> _Errors: ...
def simulate(
    scenario: str = "damaged-rotor", seed: int = 1, duration: float | None = None, **keys: _ParamValue
) -> _SimulatedTrial: ...
def scenarios() -> list[_Scenario]: ...
def tune(
    filter: str,
    train: Sequence[_PathLike | _Trial],
    test: Sequence[_PathLike | _Trial] | None = None,
    metric: str = "paper",
    weights: str | Sequence[float] | None = None,
    algorithm: str = "direct+bobyqa",
    max_evals: int = 800,
    max_time: float = 480.0,
    global_fraction: float = 0.6,
    seed: int = 1,
    threads: int = 0,
    init: Literal["first", "truth"] = "first",
    fix: Mapping[str, _ParamValue] | Sequence[str] | None = None,
    free: Sequence[str] | str | None = None,
    bounds: Mapping[str, tuple[float, float]] | Sequence[str] | None = None,
    folds: int = 0,
) -> _TuneResult: ...
