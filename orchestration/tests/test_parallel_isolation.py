"""Parallel runs on their own ports do not disturb each other, checked with the simulator alone
(orchestration.probe: PD posture hold, no controller) through the sweep's Dask machinery, and the
lcm-logger + lcm.EventLog path. Ports 7870-7879. The same check with the FMU is in test_end_to_end."""

import time

import numpy as np

from orchestration import lcmlog, ports, sweep
from orchestration.components import check_lcm_logger, check_urdf
from orchestration.probe import run_probe
from orchestration.run import start_lcm_logger

from .conftest import simulator

TICKS = 300


def test_four_parallel_probes_equal_the_same_probes_alone():
    simulator()
    tasks = [{"index": i, "port": ports.TESTS.port(20 + i), "ticks": TICKS, "push_force_y": f}
             for i, f in enumerate((0.0, 40.0, -40.0, 80.0))]
    client, cluster = sweep.make_client(None, n_workers=2)
    try:
        # 4 tasks on 2 worker processes, twice over: runs overlap in time on different ports
        parallel = sweep.execute(sweep.probe_task, tasks + [dict(t, index=t["index"] + 4) for t in tasks], client,
                                 progress=False)
    finally:
        client.close()
        cluster.close()
    alone = [run_probe(t["port"], TICKS, t["push_force_y"]) for t in tasks]
    for i, t in enumerate(tasks):
        for res in (parallel[i], parallel[i + 4]):
            assert res["port"] == t["port"]
            np.testing.assert_array_equal(res["trajectory"], alone[i])
    # and the pushes did make the runs differ (the comparison above can fail)
    for i in range(1, len(alone)):
        assert np.abs(alone[i][:, 1:] - alone[0][:, 1:]).max() > 1e-4, f"probe {i} equals the unpushed one"


def test_lcm_logger_records_the_run_and_the_log_is_readable(tmp_path):
    simulator()
    port = ports.TESTS.port(25)
    url = ports.lcm_url(port)
    prefix = ports.run_prefix(f"probe{port}")
    logger = start_lcm_logger(check_lcm_logger(), url, prefix, tmp_path / "lcm.log", tmp_path / "logger.out")
    try:
        run_probe(port, 50, 40.0)
        time.sleep(0.3)
    finally:
        logger.stop()
    s = lcmlog.sim_status_summary(tmp_path / "lcm.log", prefix)
    # lcm-logger may drop a few messages on a loaded machine (UDP receive buffer)
    assert s["channels"][prefix + "ROBOT_STATE"] >= 45 and 45 <= s["channels"][prefix + "TORQUE_COMMAND"] <= 50
    assert s["sim_fallen"] is False and s["sim_last_tick"] >= 49
    assert s["sim_rejected_commands"] == 0 and s["sim_wrong_tick_commands"] == 0
    assert check_urdf().exists()
