"""Replaying one trial: bit for bit how it flew inside the big run, for every method."""

import numpy as np
import pytest

import ctrlkit as ck

# 2500 trials: blocks of 1024, 1024 and 452; chunk_blocks=2 puts block 1 at the end of the first chunk and
# the partial block 2 alone, while the replay integrates each block on its own
SC = ck.Scenario(trials=2500, seed=9)
TRIALS = [0, 1023, 1024, 1700, 2047, 2048, 2499]


@pytest.fixture(scope="module", params=ck.ALL_METHODS)
def big_run(request):
    return ck.simulate(request.param, SC, trajectories=True, chunk_blocks=2)


def test_replay_is_bitwise_the_trial_of_the_big_run(big_run):
    for trial in TRIALS:
        one = ck.replay(big_run.method, SC, trial)
        assert one.trials == 1 and one.trial_numbers.tolist() == [trial]
        assert (one.samples[0] == big_run.samples[trial]).all()
        assert one.diverged[0] == big_run.diverged[trial]
        assert one.inertia[0] == big_run.inertia[trial]
        for name in ("theta", "omega", "torque"):
            assert (getattr(one, name)[0] == getattr(big_run, name)[trial]).all(), (trial, name)
        assert (one.time == big_run.time).all()


def test_replay_matches_compare_samples_and_other_settings():
    sc = ck.Scenario(trials=1300, seed=2, step=0.002, replan_interval=0.01, update="zoh")
    res = ck.compare(["rtoc", "cli_patch"], sc, progress=False, chunk_blocks=1)
    for method in res.methods:
        for trial in (5, 1299):
            assert (ck.replay(method, sc, trial).samples[0] == res.samples[method][trial]).all()


def test_replay_arguments():
    with pytest.raises(ValueError, match=r"trial must be an integer in \[0, 2500\).*got 2500"):
        ck.replay("pv", SC, 2500)
    with pytest.raises(ValueError, match="trial must be an integer"):
        ck.replay("pv", SC, 1.5)
    with pytest.raises(ValueError, match="unknown method 'pid'"):
        ck.replay("pid", SC, 3)


def test_time_response_is_a_named_python_control_response():
    ct = pytest.importorskip("control")
    one = ck.replay("di_patch", SC, 1700)
    resp = one.to_time_response()
    assert isinstance(resp, ct.TimeResponseData)
    assert resp.state_labels == ["theta", "omega"] and resp.input_labels == ["torque"]
    assert resp.output_labels == ["theta", "omega"]
    assert (resp.states[0] == one.theta[0]).all() and (resp.outputs[1] == one.omega[0]).all()
    # the torque is applied from each step's start: none at the final time
    assert (resp.inputs[0, :-1] == one.torque[0]).all() and np.isnan(resp.inputs[0, -1])
    assert (resp.time == one.time).all() and resp.params["inertia"] == one.inertia[0]
    assert "trial 1700" in resp.title
    # and it works with python-control's own tools: the named signals convert to a frame
    pytest.importorskip("pandas")
    frame = resp.to_pandas()
    assert {"theta", "omega", "torque"} <= set(frame.columns)
    with pytest.raises(ValueError, match="needs the trajectories"):
        ck.simulate("pv", ck.Scenario(trials=5)).to_time_response()
    with pytest.raises(ValueError, match=r"trial must be an integer in \[0, 1\)"):
        one.to_time_response(trial=1)


def test_statistics_of_a_replay_are_over_its_one_trial():
    one = ck.replay("pv", SC, 1030)
    assert one.statistics.trials == 1 and one.statistics.cost.mean == one.cost[0]
    assert np.isnan(one.statistics.cost.std)  # ddof = 1 of a single trial
