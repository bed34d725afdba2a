"""Send a study to ``/study_node/run_study`` and wait for it (feedback on stderr, result as JSON on stdout).

    ros2 run probabilistic study_client <study.yaml | bundled name> --out DIR [--seed N]
        [--server-timeout-s 30] [--cancel-after-done N]

``--cancel-after-done N`` cancels the study once N trials are done (to
interrupt a study on purpose; rerun without it to resume). Exit status: 0
success, 1 failed trials or canceled, 2 no server / rejected.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from knee_msgs.action import RunStudy


def main(args=None) -> None:
    argv = rclpy.utilities.remove_ros_args(args if args is not None else sys.argv)[1:]
    ap = argparse.ArgumentParser(prog="study_client")
    ap.add_argument("study")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--server-timeout-s", type=float, default=30.0)
    ap.add_argument("--cancel-after-done", type=int, default=0)
    ap.add_argument("--action", default="/study_node/run_study")
    opts = ap.parse_args(argv)
    # Ctrl-C raises KeyboardInterrupt here (exit 130): rclpy's own SIGINT handler would
    # shut the context down under the running spin, which then fails with an RCLError
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("study_client")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    code = 2
    try:
        client = ActionClient(node, RunStudy, opts.action)
        deadline = time.monotonic() + opts.server_timeout_s
        while not client.server_is_ready() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        if not client.server_is_ready():
            print(json.dumps({"error": f"no server on {opts.action} within {opts.server_timeout_s} s"}))
            return_code(2)
        last = {"done": 0, "max_workers": 0}
        handle_box = {}

        def feedback(msg) -> None:
            f = msg.feedback
            last["done"] = f.trials_done
            last["max_workers"] = max(last["max_workers"], f.workers)
            print(f"feedback done={f.trials_done}/{f.trials_total} failed={f.trials_failed} "
                  f"workers={f.workers} eta_s={f.eta_s:.1f}", file=sys.stderr, flush=True)
            if opts.cancel_after_done and f.trials_done >= opts.cancel_after_done and "cancel" not in handle_box:
                handle_box["cancel"] = handle_box["handle"].cancel_goal_async()

        goal = RunStudy.Goal(study_path=opts.study, output_dir=opts.out, seed=opts.seed)
        sent = client.send_goal_async(goal, feedback_callback=feedback)
        ex.spin_until_future_complete(sent)
        handle = sent.result()
        if not handle.accepted:
            print(json.dumps({"error": "goal rejected (a study is running)"}))
            return_code(2)
        handle_box["handle"] = handle
        res_fut = handle.get_result_async()
        ex.spin_until_future_complete(res_fut)
        wrapped = res_fut.result()
        r = wrapped.result
        print(json.dumps({"status": int(wrapped.status), "success": r.success, "message": r.message,
                          "trials_total": r.trials_total, "trials_done": r.trials_done,
                          "trials_failed": r.trials_failed, "report_path": r.report_path,
                          "max_workers_seen": last["max_workers"]}), flush=True)
        code = 0 if r.success else 1
    except _Exit as e:
        code = e.code
    except KeyboardInterrupt:
        code = 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    raise SystemExit(code)


class _Exit(Exception):
    def __init__(self, code: int):
        self.code = code


def return_code(code: int) -> None:
    raise _Exit(code)
