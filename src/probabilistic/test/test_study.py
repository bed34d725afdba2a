"""Tests of probabilistic.core.study: resumable store, retries, dispatch."""

import json
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

from probabilistic.core.amv import amv
from probabilistic.core.study import ResultStore, parse_study, run_study, run_trials, trial_key

from prob_cases import CountingModel, failing_model, linear_model, normal_inputs

INPUTS = [
    {"name": "a_strain", "distribution": "normal", "mean": 0.02, "sd": 0.02},
    {"name": "b_m", "distribution": "normal", "mean": 0.001, "sd": 0.001},
    {"name": "k_n_per_strain", "distribution": "normal", "mean": 3000.0, "sd": 900.0},
]
LHS = {"method": "lhs", "n_trials": 24, "seed": 5, "inputs": INPUTS}


class _Interrupt(Exception):
    pass


def test_interrupted_and_resumed_study_equals_uninterrupted_single_worker_run(tmp_path):
    reference = run_study(LHS, linear_model, revision="rev1")
    store = tmp_path / "trials.jsonl"

    def stop_after_9(done, total):
        if done >= 9:
            raise _Interrupt

    with ProcessPoolExecutor(max_workers=2) as pool:
        with pytest.raises(_Interrupt):
            run_study(LHS, linear_model, revision="rev1", store_path=store, dispatcher=pool,
                      max_in_flight=2, progress=stop_after_9)
        n_stored = len(store.read_text().splitlines())
        assert 9 <= n_stored < 24
        resumed = run_study(LHS, linear_model, revision="rev1", store_path=store, dispatcher=pool)
    assert resumed.n_dispatched == 24 - n_stored
    assert np.array_equal(resumed.x, reference.x)
    assert np.array_equal(resumed.y, reference.y)  # bit-identical through the JSON store
    assert resumed.ok.all() and not resumed.failures
    # Nothing left to do on a third run.
    again = run_study(LHS, linear_model, revision="rev1", store_path=store)
    assert again.n_dispatched == 0 and np.array_equal(again.y, reference.y)


def test_a_new_model_revision_reruns_every_trial(tmp_path):
    store = tmp_path / "trials.jsonl"
    run_study(LHS, linear_model, revision="rev1", store_path=store)
    res = run_study(LHS, linear_model, revision="rev2", store_path=store)
    assert res.n_dispatched == 24
    x = np.array([0.02, 0.001, 3000.0])
    names = ("a_strain", "b_m", "k_n_per_strain")
    assert trial_key(x, names, "rev1") != trial_key(x, names, "rev2")
    assert trial_key(x, names, "rev1") != trial_key(x + [1e-17, 0, 0], names, "rev1")


def test_failing_trial_is_retried_once_then_reported(tmp_path):
    model = CountingModel(tmp_path, model=failing_model)
    spec = parse_study({"method": "mc", "n_trials": 30, "seed": 3, "inputs": INPUTS})  # 4 of 30 fail
    with ThreadPoolExecutor(max_workers=2) as pool:
        res = run_study(spec, model, revision="r", store_path=tmp_path / "s.jsonl", dispatcher=pool)
    bad = res.x[:, 0] > 0.04
    assert bad.any() and (~bad).any()
    assert np.array_equal(res.ok, ~bad)
    assert np.all(np.isnan(res.y[bad])) and not np.isnan(res.y[~bad]).any()
    assert [f["index"] for f in res.failures] == list(np.nonzero(bad)[0])
    for f in res.failures:
        assert f["attempts"] == 2 and "RuntimeError: solver diverged" in f["error"]
        assert model.calls(res.x[f["index"]][None, :]) == 2
    for i in np.nonzero(~bad)[0]:
        assert model.calls(res.x[i][None, :]) == 1
    # Recorded failures are final on resume unless asked to rerun.
    again = run_study(spec, model, revision="r", store_path=tmp_path / "s.jsonl")
    assert again.n_dispatched == 0 and len(again.failures) == len(res.failures)


def test_transient_failure_succeeds_on_the_retry(tmp_path):
    model = CountingModel(tmp_path, fail_first=True)
    x = np.array([[0.02, 0.001, 3000.0], [0.03, 0.0, 2000.0]])
    res = run_trials(model, x, names=("a", "b", "c"), revision="r")
    assert res.ok.all()
    np.testing.assert_array_equal(res.y, linear_model(x))


def test_torn_last_line_is_dropped_and_the_trial_rerun(tmp_path):
    store_path = tmp_path / "s.jsonl"
    ref = run_study(LHS, linear_model, revision="r", store_path=store_path)
    text = store_path.read_text()
    store_path.write_text(text[: len(text) - 40])  # crash in the middle of the last record
    store = ResultStore(store_path)
    assert len(store.records) == 23
    res = run_study(LHS, linear_model, revision="r", store_path=store_path)
    assert res.n_dispatched == 1 and np.array_equal(res.y, ref.y)
    for line in store_path.read_text().splitlines():
        json.loads(line)


def test_corrupt_middle_line_is_an_error_naming_the_line(tmp_path):
    store_path = tmp_path / "s.jsonl"
    run_study(LHS, linear_model, revision="r", store_path=store_path)
    lines = store_path.read_text().splitlines()
    lines[3] = "{not json"
    store_path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"s.jsonl:4: corrupt result record"):
        ResultStore(store_path)


def test_amv_study_runs_through_the_store(tmp_path):
    spec = {"method": "amv", "levels": [0.05, 0.95], "perturbation_sd": 0.1, "inputs": INPUTS}
    store = tmp_path / "amv.jsonl"
    res = run_study(spec, linear_model, revision="r", store_path=store)
    direct = amv(linear_model, normal_inputs(), levels=(0.05, 0.95), perturbation_sd=0.1)
    np.testing.assert_array_equal(res.amv.quantiles, direct.quantiles)
    assert res.n_dispatched == direct.n_trials == 3 + 1 + 2 * 3
    again = run_study(spec, linear_model, revision="r", store_path=store)
    assert again.n_dispatched == 0
    np.testing.assert_array_equal(again.amv.quantiles, direct.quantiles)


@pytest.mark.parametrize("spec, match", [
    ({"method": "sobol", "inputs": INPUTS}, r"'method' must be one of"),
    ({"method": "mc", "n_trials": 10, "inputs": INPUTS}, r"missing field 'seed'"),
    ({"method": "mc", "n_trials": 1, "seed": 0, "inputs": INPUTS}, r"'n_trials' must be an integer >= 2"),
    ({"method": "amv", "levels": [0.05, 1.0], "inputs": INPUTS}, r"'levels' must be a list of probabilities"),
    ({"method": "amv", "n_trials": 5, "inputs": INPUTS}, r"unknown key\(s\) \['n_trials'\]"),
    ({"method": "lhs", "n_trials": 10, "seed": 0, "inputs": [dict(INPUTS[0], sd=0.0)]},
     r"inputs\[0\] \('a_strain'\): normal: sd must be > 0"),
])
def test_bad_study_spec_names_the_field(spec, match):
    with pytest.raises(ValueError, match=match):
        parse_study(spec)


def test_a_failed_trial_survives_the_trip_back_from_a_pool_worker():
    import pickle

    from probabilistic.core.studyfile import TrialFailed

    e = pickle.loads(pickle.dumps(TrialFailed("diverged", "settle did not converge")))
    assert isinstance(e, TrialFailed) and e.status == "diverged" and str(e) == "diverged: settle did not converge"
