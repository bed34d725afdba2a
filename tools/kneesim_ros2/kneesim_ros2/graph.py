"""Graph verbs (topic, node) over a short-lived rclpy node, as ros2cli's --no-daemon path."""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from typing import Iterator

from .messages import (InterfaceError, get_interface, message_to_csv, message_to_yaml,
                       set_message_fields)


@contextmanager
def cli_node(name_prefix: str = "_ros2cli", *, use_sim_time: bool = False) -> Iterator:
    import os
    import rclpy
    from rclpy.parameter import Parameter

    rclpy.init(args=[])
    node = rclpy.create_node(f"{name_prefix}_{os.getpid()}", start_parameter_services=False,
                             parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)],
                             automatically_declare_parameters_from_overrides=True)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _is_hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/") if part)


def settle_graph(node, query, *, spin_time_s: float, min_wait_s: float = 1.5, stable_s: float = 1.0) -> object:
    """Query the graph until its answer has been unchanged for ``stable_s``.

    Without a daemon, discovery starts when this process does: participants
    appear first, their endpoints a little later (usually well under 0.1 s,
    about 2.4 s one time in ten here). So wait at least ``min_wait_s``, then
    until the answer is stable for ``stable_s``, but never beyond ``spin_time_s``.
    """
    import rclpy

    start = time.monotonic()
    deadline = start + max(spin_time_s, min_wait_s)
    last = query()
    stable_since = start
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = query()
        if now != last:
            last, stable_since = now, time.monotonic()
        elif time.monotonic() - start >= min_wait_s and time.monotonic() - stable_since >= stable_s:
            break
    return last


def topic_list(args) -> int:
    with cli_node() as node:
        topics = settle_graph(node, lambda: sorted(
            (n, t) for n, t in node.get_topic_names_and_types()
            if args.include_hidden_topics or not _is_hidden(n)), spin_time_s=args.spin_time)
    if args.count_topics:
        print(len(topics))
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _wait_topic_type(node, topic: str, spin_time_s: float) -> str | None:
    types = settle_graph(node, lambda: dict(node.get_topic_names_and_types()).get(topic, []),
                         spin_time_s=spin_time_s)
    if not types:
        return None
    if len(types) > 1:
        raise InterfaceError(f"Cannot echo topic '{topic}', as it contains more than one type: [{', '.join(types)}]")
    return types[0]


def _qos(args):
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
    profile = QoSProfile(depth=getattr(args, "qos_depth", 10) or 10, history=HistoryPolicy.KEEP_LAST)
    rel = getattr(args, "qos_reliability", None)
    dur = getattr(args, "qos_durability", None)
    if rel:
        profile.reliability = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}[rel]
    if dur:
        profile.durability = {"volatile": DurabilityPolicy.VOLATILE, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}[dur]
    return profile


def _adapt_qos_to_publishers(node, topic: str, profile):
    """Match the publishers' reliability/durability when the user did not choose (ros2cli does the same)."""
    from rclpy.qos import ReliabilityPolicy, DurabilityPolicy
    infos = node.get_publishers_info_by_topic(topic)
    if infos:
        if all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos):
            profile.reliability = ReliabilityPolicy.RELIABLE
        else:
            profile.reliability = ReliabilityPolicy.BEST_EFFORT
        if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos):
            profile.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return profile


def topic_echo(args) -> int:
    import rclpy

    with cli_node(use_sim_time=False) as node:
        type_name = args.message_type or _wait_topic_type(node, args.topic_name, args.spin_time)
        if type_name is None:
            # ros2cli waits for the topic to appear when no type is given
            while type_name is None:
                type_name = _wait_topic_type(node, args.topic_name, 1.0)
        msg_class = get_interface(type_name)
        profile = _qos(args)
        if not args.qos_reliability and not args.qos_durability:
            profile = _adapt_qos_to_publishers(node, args.topic_name, profile)
        received = {"n": 0}
        limit = 1 if args.once else (args.times or 0)

        def echo_callback(msg) -> None:
            value = msg
            if args.field:
                for part in args.field.split("."):
                    value = getattr(value, part)
            if args.csv:
                print(message_to_csv(value) if hasattr(value, "get_fields_and_field_types") else str(value))
            elif hasattr(value, "get_fields_and_field_types"):
                sys.stdout.write(message_to_yaml(value, flow_style=args.flow_style, no_arr=args.no_arr, no_str=args.no_str))
                print("---")
            else:
                import yaml
                sys.stdout.write(yaml.safe_dump(value if not hasattr(value, "tolist") else value.tolist()))
                print("---")
            sys.stdout.flush()
            received["n"] += 1

        node.create_subscription(msg_class, args.topic_name, echo_callback, profile)
        try:
            while rclpy.ok() and not (limit and received["n"] >= limit):
                rclpy.spin_once(node, timeout_sec=0.1)
        except KeyboardInterrupt:
            pass
    return 0


def topic_pub(args) -> int:
    import yaml
    import rclpy

    msg_class = get_interface(args.message_type)
    try:
        values = yaml.safe_load(args.values) if args.values else {}
    except yaml.YAMLError as exc:
        return f"The passed value needs to be a dictionary in YAML format: {exc}"  # type: ignore[return-value]
    if values is None:
        values = {}
    with cli_node() as node:
        def now():
            return node.get_clock().now().to_msg()

        msg = msg_class()
        try:
            set_message_fields(msg, values, stamp_now=now)
        except InterfaceError as exc:
            return f"Failed to populate field: {exc}"  # type: ignore[return-value]
        publisher = node.create_publisher(msg_class, args.topic_name, _qos(args))
        times = 1 if args.once else args.times
        wait_matching = args.wait_matching_subscriptions
        if wait_matching is None:
            wait_matching = 1 if times else 0
        deadline = time.monotonic() + (args.max_wait_time_s or float("inf"))
        if wait_matching:
            print(f"Waiting for at least {wait_matching} matching subscription(s)...")
            while publisher.get_subscription_count() < wait_matching and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
        print("publisher: beginning loop")
        count = 0
        period_s = 1.0 / args.rate if args.rate > 0 else 0.0
        try:
            while rclpy.ok():
                if values and "header" in values and values["header"] == "auto":
                    msg.header.stamp = now()
                count += 1
                print(f"publishing #{count}: {msg}\n")
                sys.stdout.flush()
                publisher.publish(msg)
                if times and count >= times:
                    # give reliable transport a moment to deliver before the process exits
                    end = time.monotonic() + 0.3
                    while time.monotonic() < end:
                        rclpy.spin_once(node, timeout_sec=0.05)
                    break
                if period_s:
                    end = time.monotonic() + period_s
                    while time.monotonic() < end:
                        rclpy.spin_once(node, timeout_sec=max(0.0, min(0.05, end - time.monotonic())))
        except KeyboardInterrupt:
            pass
    return 0


def topic_hz(args) -> int:
    import math
    import rclpy

    with cli_node(use_sim_time=args.use_sim_time) as node:
        type_name = None
        while type_name is None:
            type_name = _wait_topic_type(node, args.topic_name, 1.0)
        msg_class = get_interface(type_name)
        stamps: list[float] = []
        clock = node.get_clock()

        def hz_callback(_msg) -> None:
            stamps.append(clock.now().nanoseconds * 1e-9)
            if args.window and len(stamps) > args.window + 1:
                del stamps[0]

        profile = _adapt_qos_to_publishers(node, args.topic_name, _qos(args))
        node.create_subscription(msg_class, args.topic_name, hz_callback, profile)
        reported = 0
        next_report = time.monotonic() + 1.0
        try:
            while rclpy.ok():
                rclpy.spin_once(node, timeout_sec=0.05)
                if time.monotonic() < next_report:
                    continue
                next_report += 1.0
                if len(stamps) < 2:
                    continue
                deltas = [b - a for a, b in zip(stamps[:-1], stamps[1:])]
                mean = sum(deltas) / len(deltas)
                std = math.sqrt(sum((d - mean) ** 2 for d in deltas) / len(deltas))
                rate = 1.0 / mean if mean > 0 else 0.0
                print(f"average rate: {rate:.3f}\n\tmin: {min(deltas):.3f}s max: {max(deltas):.3f}s "
                      f"std dev: {std:.5f}s window: {len(deltas) + 1}")
                sys.stdout.flush()
                reported += 1
                if args.reports and reported >= args.reports:
                    break
        except KeyboardInterrupt:
            pass
    return 0


def topic_info(args) -> int:
    with cli_node() as node:
        own = node.get_name()

        def snapshot():
            types = dict(node.get_topic_names_and_types()).get(args.topic_name, [])
            pubs = node.get_publishers_info_by_topic(args.topic_name)
            subs = [s for s in node.get_subscriptions_info_by_topic(args.topic_name) if s.node_name != own]
            return types, pubs, subs

        def key():
            types, pubs, subs = snapshot()
            return (tuple(types), len(pubs), len(subs))

        settle_graph(node, key, spin_time_s=args.spin_time)
        types, pubs, subs = snapshot()
        if not types:
            return f"Unknown topic '{args.topic_name}'"  # type: ignore[return-value]
        print(f"Type: {'; '.join(types)}\n")
        print(f"Publisher count: {len(pubs)}\n")
        if args.verbose:
            for info in pubs:
                print(_endpoint_text(info))
        print(f"Subscription count: {len(subs)}")
        if args.verbose:
            print()
            for info in subs:
                print(_endpoint_text(info))
    return 0


def _endpoint_text(info) -> str:
    q = info.qos_profile
    gid = ".".join(f"{b:02x}" for b in info.endpoint_gid)
    return (f"Node name: {info.node_name}\nNode namespace: {info.node_namespace}\n"
            f"Topic type: {info.topic_type}\nTopic type hash: {info.topic_type_hash}\n"
            f"Endpoint type: {info.endpoint_type.name}\nGID: {gid}\nQoS profile:\n"
            f"  Reliability: {q.reliability.name}\n  History (Depth): {q.history.name} ({q.depth})\n"
            f"  Durability: {q.durability.name}\n  Lifespan: {q.lifespan}\n  Deadline: {q.deadline}\n"
            f"  Liveliness: {q.liveliness.name}\n  Liveliness lease duration: {q.liveliness_lease_duration}\n")


def node_list(args) -> int:
    with cli_node() as node:
        own = node.get_name()
        names = settle_graph(node, lambda: sorted(
            (ns.rstrip("/") + "/" + n) for n, ns in node.get_node_names_and_namespaces()
            if n != own and (args.all or not _is_hidden(n))), spin_time_s=args.spin_time)
    if args.count_nodes:
        print(len(names))
        return 0
    for name in names:
        print(name)
    return 0
