"""A rollout's records: each sample is the task's state after that step, cut into one trace per robot."""

import numpy as np

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.eval.recorder import RolloutRecord
from biped.eval.rollout import evaluation_config
from biped.eval.scenarios import get_scenario
from biped.task.walking import OmniWalkTask


def test_each_sample_holds_the_tasks_state_and_each_trace_one_robots_rows():
    task = OmniWalkTask(evaluation_config({"robot": BUILTIN_ROBOT}, 2, 1, 0, 600))
    try:
        task.reset()
        record = RolloutRecord(task, 3)
        rounds = np.array([0, 4])
        record.record(0, task.command.copy(), rounds)
        qpos_after = []
        for k in (1, 2):
            task.step(np.zeros((2, task.action_dim)))
            qpos_after.append(task.sim.qpos.copy())
            record.record(k, np.full((2, 3), 0.1 * k), rounds)
        np.testing.assert_array_equal(record.rec["qpos"][1:], np.stack(qpos_after))
        np.testing.assert_array_equal(record.rec["command"][2], np.full((2, 3), 0.2))
        # on flat ground the ground under every sole is at z = 0; after the start (placed just above it) a sole
        # carries the robot
        np.testing.assert_array_equal(record.rec["ground"], 0.0)
        assert (record.rec["force"] >= 0).all() and (record.rec["force"][1:].sum(axis=2) > 0).all()
        traces = record.traces(get_scenario("omni", robot=get_robot(BUILTIN_ROBOT)), np.array([0, 1]), [[], [0.04]])
    finally:
        task.close()
    assert [t.falls for t in traces] == [0, 1] and traces[1].fall_times == [0.04]
    assert traces[1].segment.tolist() == [4, 4, 4] and len(traces[0].qpos) == 3
    np.testing.assert_array_equal(traces[1].qpos, record.rec["qpos"][:, 1, : traces[1].qpos.shape[1]])
    np.testing.assert_array_equal(traces[0].contact, record.rec["force"][:, 0] > task.cfg.contact_force_threshold)
