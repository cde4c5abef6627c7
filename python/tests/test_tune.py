"""afckf.tune against `afckf tune` with the same trials, budget and seed."""

import afckf
from conftest import run_cli

SPEC = ("healthy", 1, 6)  # scenario, seed, duration: a short flight keeps 30 evaluations quick


def without_timing(ini):
    # The header's "N evaluations in S s" line holds the wall-clock time.
    return "\n".join(line for line in ini.splitlines() if " evaluations in " not in line)


def test_tune_finds_the_parameters_and_objective_of_afckf_tune(tmp_path):
    scenario, seed, duration = SPEC
    run_cli("tune", "--filter", "madgwick", "--train", f"sim:{scenario}:{seed}:{duration}", "--max-evals", 30,
            "--seed", 7, "--threads", 2, "--out", tmp_path)
    cli_ini = (tmp_path / "madgwick.ini").read_text()

    trial = afckf.simulate(scenario, seed, duration=duration)
    result = afckf.tune("madgwick", [trial], max_evals=30, seed=7, threads=2)
    assert without_timing(result["best_ini"]) == without_timing(cli_ini)
    assert result["evaluations"] == 30 and len(result["trace"]) == 30
    assert result["best_train"] <= result["initial_train"]
    assert result["initial"] == afckf.Filter("madgwick").params
    assert result["free_parameters"] == ["beta", "zeta"]
    assert result["initial_test"] is None and result["cross_validation"] is None

    # The best parameters as Filter takes them reproduce the tuned objective (paper metric:
    # the sum of the three Euler RMS errors).
    f = afckf.Filter("madgwick", params=result["best"], sensor=trial["sensor"])
    q = f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"], trial["t"])
    m = afckf.metrics(q, trial["truth"], trial["eval"])
    assert m["roll_rms_deg"] + m["pitch_rms_deg"] + m["yaw_rms_deg"] == result["best_train"]


def test_tune_reads_trial_paths_fixes_bounds_test_trials_and_folds(tmp_path):
    paths = []
    for seed in (1, 2):
        csv = tmp_path / f"flight{seed}.csv"
        run_cli("simulate", "--scenario", "healthy", "--seed", seed, "--duration", 5, "--out", csv)
        paths.append(csv)
    result = afckf.tune("mahony", paths, test=[paths[1]], metric="broad-total", max_evals=12, fix={"k_i": 0.01},
                        bounds={"k_p": (0.1, 5.0)}, folds=2, threads=1)
    assert result["best"]["k_i"] == 0.01 and 0.1 <= result["best"]["k_p"] <= 5.0
    assert "k_p" in result["free_parameters"] and "k_i" not in result["free_parameters"]
    assert result["train_trials"] == ["flight1", "flight2"] and result["test_trials"] == ["flight2"]
    assert result["best_test"] is not None
    assert result["cross_validation"]["folds"] == 2 and len(result["cross_validation"]["runs"]) == 2
