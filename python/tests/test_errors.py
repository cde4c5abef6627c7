"""Bad input raises, with the message the command line prints for the same mistake."""

import numpy as np
import pytest

import afckf
from conftest import cli_error

N = 5
GYR = np.zeros((N, 3))
ACC = np.tile([0.0, 0.0, 9.81], (N, 1))


def test_wrong_array_shapes_raise_value_error_naming_the_array_and_shape():
    f = afckf.Filter("madgwick")
    with pytest.raises(ValueError, match=r"^gyr: expected shape \(N, 3\), got \(5, 4\)$"):
        f.run(np.zeros((N, 4)), ACC)
    with pytest.raises(ValueError, match=r"^acc: expected shape \(5, 3\), got \(4, 3\)$"):
        f.run(GYR, ACC[:4])
    with pytest.raises(ValueError, match=r"^mag: expected shape \(5, 3\), got \(15,\)$"):
        f.run(GYR, ACC, mag=np.zeros(3 * N))
    with pytest.raises(ValueError, match=r"^mag_fresh: expected shape \(5,\), got \(5, 1\)$"):
        f.run(GYR, ACC, mag=GYR, mag_fresh=np.ones((N, 1), dtype=bool))
    with pytest.raises(ValueError, match=r"^t: expected shape \(5,\), got \(6,\)$"):
        f.run(GYR, ACC, t=np.arange(N + 1.0))
    with pytest.raises(ValueError, match=r"^q0 \(w, x, y, z\): expected shape \(4,\), got \(3,\)$"):
        f.run(GYR, ACC, q0=[1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"^q_ref: expected shape \(5, 4\), got \(5, 3\)$"):
        afckf.metrics(np.zeros((N, 4)), np.zeros((N, 3)))
    with pytest.raises(ValueError, match=r"^gyr: expected shape \(3,\), got \(2,\)$"):
        f.update([0.0, 0.0], [0.0, 0.0, 9.81])


def test_arrays_of_no_real_dtype_raise_type_error_naming_the_dtype():
    f = afckf.Filter("madgwick")
    with pytest.raises(TypeError, match=r"^gyr: dtype complex128 is not real numbers"):
        f.run(GYR.astype(complex), ACC)
    with pytest.raises(TypeError, match=r"^acc: dtype <U3 is not real numbers"):
        f.run(GYR, np.full((N, 3), "abc"))
    with pytest.raises(TypeError, match=r"^gyr: dtype bool is not real numbers"):
        f.run(GYR.astype(bool), ACC)
    with pytest.raises(TypeError, match=r"^mag_fresh: dtype object is not flags"):
        f.run(GYR, ACC, mag=GYR, mag_fresh=np.array([None] * N))


def test_unknown_filter_raises_the_command_lines_message():
    with pytest.raises(afckf.Error) as e:
        afckf.Filter("nope")
    assert str(e.value) == cli_error("eval", "--filter", "nope")
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("name,value,text", [
    ("nope", 1, "1"),                             # unknown parameter
    ("beta", 500, "500"),                         # outside its bounds
    ("beta", float("nan"), "nan"),                # not finite
    ("beta", "fast", "fast"),                     # no number
    ("use_magnetometer", "maybe", "maybe"),       # no boolean
    ("use_magnetometer", 0.5, "0.5"),             # no boolean either
])
def test_bad_parameter_raises_the_message_of_set(name, value, text):
    with pytest.raises(afckf.Error) as e:
        afckf.Filter("madgwick", params={name: value})
    # The command line names the option where Python names the argument ("params").
    assignment = f"madgwick.{name}={text}"
    assert str(e.value) == cli_error("eval", "--filter", "madgwick", "--set", assignment).replace(
        f"--set {assignment}", "params")


def test_parameters_take_numbers_bools_and_set_text():
    f = afckf.Filter("madgwick", params={"beta": 0.25, "use_magnetometer": False})
    assert f.params == {"beta": 0.25, "zeta": 0.0, "use_magnetometer": False}
    assert afckf.Filter("madgwick", params={"beta": "0.25", "use_magnetometer": "false"}).params == f.params
    assert afckf.Filter("madgwick", params={"use_magnetometer": np.bool_(False), "beta": np.float32(0.25)}).params[
        "use_magnetometer"] is False


def test_missing_file_raises_the_command_lines_message():
    with pytest.raises(afckf.Error) as e:
        afckf.read_trial("/nonexistent/trial.csv")
    assert str(e.value) == cli_error("eval", "--data", "/nonexistent/trial.csv")


def test_bad_csv_raises_input_error_naming_file_line_and_column(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,9.8\n0.01,0,0,x,0,0,9.8\n")
    with pytest.raises(afckf.InputError) as e:
        afckf.read_trial(path)
    assert str(e.value) == f"{path}:3:4: column 'gyr_z': 'x' is not a number"
    assert str(e.value) == cli_error("eval", "--data", path)


def test_unknown_or_invalid_sensor_keys_raise():
    with pytest.raises(afckf.Error, match=r"^unknown sensor key 'gyro_noise'; valid: imu_rate_hz, "):
        afckf.Filter("madgwick", sensor={"gyro_noise": 0.01})
    with pytest.raises(afckf.Error, match=r"^sensor key 'imu_rate_hz' = -100 must be > 0 "):
        afckf.Filter("madgwick", imu_rate_hz=-100)
    with pytest.raises(afckf.Error, match=r"^sensor key 'has_mag' must be True or False, got int$"):
        afckf.Filter("madgwick", sensor={"has_mag": 1})
    with pytest.raises(afckf.Error, match="disagree; give it once"):
        afckf.Filter("madgwick", imu_rate_hz=100, sensor={"imu_rate_hz": 200})
    with pytest.raises(TypeError, match=r"^sensor key 'mag_noise': expected a number, got str$"):
        afckf.Filter("madgwick", sensor={"mag_noise": "0.1"})


def test_unknown_simulation_key_raises_the_command_lines_message(tmp_path):
    with pytest.raises(ValueError) as e:
        afckf.simulate("healthy", 1, no_such_key=1)
    assert str(e.value) == cli_error("simulate", "--scenario", "healthy", "--set", "no_such_key=1", "--out",
                                     tmp_path / "x.csv")


def test_seed_outside_zero_to_two_to_the_53_raises():
    with pytest.raises(afckf.Error, match="seed -1 is not a whole number from 0 to 9007199254740992"):
        afckf.simulate("healthy", -1)
    with pytest.raises(TypeError, match="seed must be an int"):
        afckf.simulate("healthy", 1.5)
    with pytest.raises(TypeError, match="seed must be an int"):
        afckf.simulate("healthy", True)
    # NumPy integers are integers.
    assert afckf.simulate("healthy", np.int64(2), duration=3)["name"] == afckf.simulate("healthy", 2, duration=3)["name"]


def test_unknown_tuning_metric_raises_the_command_lines_message(tmp_path):
    trial = afckf.simulate("healthy", 1, duration=5)
    with pytest.raises(afckf.Error) as e:
        afckf.tune("madgwick", [trial], metric="nope")
    assert str(e.value) == cli_error("tune", "--filter", "madgwick", "--train", "sim:healthy:1:5", "--metric",
                                     "nope", "--out", tmp_path)
