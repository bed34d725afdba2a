"""Studies as a distributed system: study_node and trial workers in separate processes.

Every process is started with ``ros2 run``; the study is sent with the
``study_client`` executable (the action client) and its results are compared
with an uninterrupted single-process run of the same study file
(``probabilistic.core.studyfile.run_study_file`` inline): identical floats.
The analytic protocol stands in for the solver (closed form, fixed cost).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros]

STUDY = """
name: analytic_distributed
trial:
  protocol: {{type: analytic, function: smooth, n_points: 3, cost_s: {cost_s}{extra}}}
inputs:
  - {{name: a, distribution: normal, mean: 1.0, sd: 0.2}}
  - {{name: b, distribution: normal, mean: -0.5, sd: 0.3}}
  - {{name: c, distribution: lognormal, mean: 2.0, sd: 0.4}}
analyses:
  - {{name: mc, method: mc, n_trials: {n_mc}, seed: 11}}
  - {{name: amv, method: amv, levels: [0.05, 0.95]}}
"""
N_AMV = 3 + 1 + 3 * 2  # n_inputs + 1 gradient trials, then one per output point and level


def write_study(tmp_path: Path, *, cost_s: float, n_mc: int, extra: str = "") -> Path:
    path = tmp_path / f"study_{uuid.uuid4().hex[:6]}.yaml"
    path.write_text(STUDY.format(cost_s=cost_s, n_mc=n_mc, extra=extra))
    return path


def reference(study_path: Path, out: Path):
    from probabilistic.core.studyfile import load_study_file, run_study_file
    return {(r.case, r.analysis): r for r in run_study_file(load_study_file(study_path), out)}


def report_y(result_json: str) -> dict:
    doc = json.loads(Path(result_json).read_text())
    return {(e["case"], e["analysis"]): np.array([[np.nan if v is None else v for v in row] for row in e["y"]])
            for e in doc["results"]}


def assert_identical(ref, got):
    assert set(ref) == set(got)
    for key, r in ref.items():
        np.testing.assert_array_equal(got[key], r.y, err_msg=f"{key} differs from the single-process run")


def client_result(proc, timeout_s: float = 120.0) -> dict:
    try:
        proc.popen.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise AssertionError(f"study_client did not finish in {timeout_s} s:\n{proc.output()}")
    lines = [ln for ln in proc.output().splitlines() if ln.startswith("{")]
    assert lines, f"no result from study_client:\n{proc.output()}"
    return json.loads(lines[-1])


def start_client(launch, study, out, *extra, env=None, prefix=()):
    return launch.command([*prefix, "ros2", "run", "probabilistic", "study_client", str(study), "--out", str(out),
                           *extra], env=env, name="study_client")


def n_served(proc) -> int:
    return len(re.findall(r"trial [0-9a-f]{12} ok in", proc.output()))


def test_workers_join_and_one_is_killed_mid_study_results_identical_to_single_process_run(launch, tmp_path):
    study = write_study(tmp_path, cost_s=0.1, n_mc=40)
    ref = reference(study, tmp_path / "ref")
    node = launch("probabilistic", "study_node", "--ros-args", "-p", "heartbeat_timeout_s:=2.0",
                  "-p", "figures:=false")
    node.wait_for_output("study node ready")
    w1 = launch("knee_solver", "trial_worker", "--ros-args", "-p", "worker_name:=w_first")
    w1.wait_for_output("ready on")
    client = start_client(launch, study, tmp_path / "out")
    client.wait_for_output("done=3/", timeout_s=60)
    # A worker joining mid-study is used at once.
    w2 = launch("knee_solver", "trial_worker", "--ros-args", "-p", "worker_name:=w_second")
    w2.wait_for_output("ok in", timeout_s=30)
    # The first worker dies mid-trial (it always holds one while the queue is long).
    n_before_kill = n_served(w1)
    os.killpg(w1.popen.pid, signal.SIGKILL)
    w1.popen.wait(timeout=10)
    res = client_result(client)
    assert res["success"], res
    assert res["trials_total"] == 40 + N_AMV and res["trials_failed"] == 0
    assert "worker w_first" in node.output() and "re-dispatching its trial" in node.output(), node.output()
    assert n_before_kill >= 1 and n_served(w2) >= 1
    assert n_before_kill + n_served(w2) >= 40 + N_AMV  # every trial served, the lost one twice
    assert_identical(ref, report_y(res["report_path"]))


def test_canceled_study_resumes_running_only_missing_trials(launch, tmp_path):
    study = write_study(tmp_path, cost_s=0.02, n_mc=30)
    ref = reference(study, tmp_path / "ref")
    node = launch("probabilistic", "study_node", "--ros-args", "-p", "figures:=false")
    node.wait_for_output("study node ready")
    worker = launch("knee_solver", "trial_worker", "--ros-args", "-p", "worker_name:=w_only")
    worker.wait_for_output("ready on")
    out = tmp_path / "out"
    first = client_result(start_client(launch, study, out, "--cancel-after-done", "12"))
    assert not first["success"] and "canceled" in first["message"], first
    stored = len((out / "trials.jsonl").read_text().splitlines())
    assert 12 <= stored < 30 + N_AMV
    served_first = n_served(worker)
    second = client_result(start_client(launch, study, out))
    assert second["success"], second
    dispatched = int(re.search(r"(\d+) dispatched now", second["message"]).group(1))
    assert dispatched == 30 + N_AMV - stored
    assert n_served(worker) - served_first == dispatched
    assert_identical(ref, report_y(second["report_path"]))


def test_a_diverging_trial_is_retried_once_then_reported_failed(launch, tmp_path):
    extra = ", diverge_if: {input: a, above: 1.2}"
    study = write_study(tmp_path, cost_s=0.0, n_mc=20, extra=extra)
    ref = reference(study, tmp_path / "ref")
    n_fail = sum(len(r.failures) for r in ref.values())
    assert n_fail >= 1  # the seed puts some trials above the threshold
    node = launch("probabilistic", "study_node", "--ros-args", "-p", "figures:=false")
    node.wait_for_output("study node ready")
    worker = launch("knee_solver", "trial_worker", "--ros-args", "-p", "worker_name:=w_fail")
    worker.wait_for_output("ready on")
    res = client_result(start_client(launch, study, tmp_path / "out"))
    assert not res["success"] and res["trials_failed"] == n_fail, res
    assert "diverged" in res["message"]
    failed_ids = re.findall(r"trial ([0-9a-f]{12}) diverged", worker.output())
    assert len(failed_ids) == 2 * n_fail and all(failed_ids.count(i) == 2 for i in failed_ids)
    doc = json.loads(Path(res["report_path"]).read_text())
    reported = [f for e in doc["results"] for f in e["failures"]]
    assert len(reported) == n_fail and all(f["attempts"] == 2 for f in reported)
    assert_identical(ref, report_y(res["report_path"]))


# ---------------------------------------------------------------- separate hosts

PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_veth</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>{allow}</interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="kneesim_netns" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>udp_veth</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin><initialPeersList>{peers}</initialPeersList></builtin>
    </rtps>
  </participant>
</profiles>
"""


def _profile(path: Path, allow: list[str], peers: list[str]) -> Path:
    path.write_text(PROFILE.format(
        allow="".join(f"<address>{a}</address>" for a in allow),
        peers="".join(f"<locator><udpv4><address>{p}</address></udpv4></locator>" for p in peers)))
    return path


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)


@pytest.fixture
def netns_host(tmp_path):
    """A second 'host': a network namespace joined to this one by a veth pair on a private /30."""
    if shutil.which("ip") is None:
        pytest.skip("the ip command (iproute2) is not installed")
    tag = uuid.uuid4().hex[:6]
    ns, veth_host, veth_ns = f"kstest_{tag}", f"ksh{tag}", f"ksn{tag}"
    octet = int(tag[:2], 16) % 250 + 1
    host_ip, ns_ip = f"10.231.{octet}.1", f"10.231.{octet}.2"
    probe = _ip("netns", "add", ns)
    if probe.returncode != 0:
        pytest.skip(f"ip netns is not permitted here: {probe.stderr.strip()}")
    try:
        steps = [("link", "add", veth_host, "type", "veth", "peer", "name", veth_ns),
                 ("link", "set", veth_ns, "netns", ns),
                 ("addr", "add", f"{host_ip}/30", "dev", veth_host),
                 ("link", "set", veth_host, "up"),
                 ("-n", ns, "addr", "add", f"{ns_ip}/30", "dev", veth_ns),
                 ("-n", ns, "link", "set", veth_ns, "up"),
                 ("-n", ns, "link", "set", "lo", "up"),
                 ("-n", ns, "route", "add", "224.0.0.0/4", "dev", veth_ns)]
        for step in steps:
            r = _ip(*step)
            if r.returncode != 0:
                pytest.skip(f"could not set up the namespace ({' '.join(step)}): {r.stderr.strip()}")
        ping = subprocess.run(["ip", "netns", "exec", ns, "ping", "-c", "1", "-W", "2", host_ip],
                              capture_output=True, text=True, timeout=10)
        if ping.returncode != 0 and shutil.which("ping"):
            pytest.skip(f"no connectivity over the veth pair: {ping.stdout}{ping.stderr}")
        host_env = {"FASTRTPS_DEFAULT_PROFILES_FILE": str(_profile(tmp_path / "host.xml", [host_ip, "127.0.0.1"],
                                                                   [ns_ip, "127.0.0.1"])),
                    "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
        ns_env = {"FASTRTPS_DEFAULT_PROFILES_FILE": str(_profile(tmp_path / "ns.xml", [ns_ip], [host_ip])),
                  "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
        yield {"ns": ns, "host_env": host_env, "ns_env": ns_env, "host_ip": host_ip, "ns_ip": ns_ip}
    finally:
        subprocess.run(["ip", "netns", "pids", ns], capture_output=True)
        _ip("link", "del", veth_host)
        _ip("netns", "del", ns)


def test_a_worker_in_another_network_namespace_serves_a_study(launch, tmp_path, netns_host):
    study = write_study(tmp_path, cost_s=0.0, n_mc=12)
    ref = reference(study, tmp_path / "ref")
    ns = netns_host["ns"]
    worker = launch.command(["ip", "netns", "exec", ns, "ros2", "run", "knee_solver", "trial_worker", "--ros-args",
                             "-p", "worker_name:=w_remote"], env=netns_host["ns_env"], name="remote_worker")
    worker.wait_for_output("ready on", timeout_s=30)
    node = launch("probabilistic", "study_node", "--ros-args", "-p", "figures:=false", env=netns_host["host_env"])
    node.wait_for_output("worker w_remote joined", timeout_s=30)
    res = client_result(start_client(launch, study, tmp_path / "out", env=netns_host["host_env"]))
    assert res["success"], res
    assert n_served(worker) == 12 + N_AMV
    assert_identical(ref, report_y(res["report_path"]))
    # The worker really ran on the other "host": a different network namespace from the study node's.
    assert os.readlink(f"/proc/{worker.pid}/ns/net") != os.readlink(f"/proc/{node.pid}/ns/net")



def test_ctrl_c_stops_the_study_client_mid_study_with_exit_130(launch, tmp_path):
    """SIGINT while the client waits for a running study's result: exit 130, no RCLError traceback."""
    import signal

    study = write_study(tmp_path, cost_s=0.2, n_mc=40)
    node = launch("probabilistic", "study_node", "--ros-args", "-p", "figures:=false")
    node.wait_for_output("study node ready")
    worker = launch("knee_solver", "trial_worker", "--ros-args", "-p", "worker_name:=w_ctrl_c")
    worker.wait_for_output("ready on")
    client = start_client(launch, study, tmp_path / "out")
    client.wait_for_output("feedback done=", timeout_s=60)
    client.popen.send_signal(signal.SIGINT)
    assert client.popen.wait(timeout=30) == 130, client.output()
    assert "Traceback" not in client.output() and "RCLError" not in client.output(), client.output()
