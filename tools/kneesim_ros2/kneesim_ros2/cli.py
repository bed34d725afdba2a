"""Entry point of the `ros2` command: verbs parsed like ros2cli, delegating to it when installed."""

from __future__ import annotations

import argparse
import importlib.util
import sys


def _real_ros2cli_main():
    """The real ros2cli's main, when this environment has ros2cli installed."""
    if importlib.util.find_spec("ros2cli") is None:
        return None
    from ros2cli.cli import main as real_main  # type: ignore[import-not-found]
    return real_main


def _add_spin_time(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spin-time", type=float, default=4.0,
                        help="Upper limit, in seconds, on waiting for discovery (default: 4.0)")
    parser.add_argument("--no-daemon", action="store_true", help="Accepted for compatibility; there is no daemon")
    parser.add_argument("--use-sim-time", action="store_true", help="Enable ROS simulation time")


def _add_qos(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--qos-depth", type=int, default=10, help="Queue size setting to subscribe/publish with")
    parser.add_argument("--qos-reliability", choices=["reliable", "best_effort"])
    parser.add_argument("--qos-durability", choices=["volatile", "transient_local"])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2", description="ros2 is an extensible command-line tool for ROS 2 "
                                     "(kneesim's subset: run, topic, node, interface, bag).")
    verbs = parser.add_subparsers(dest="command", metavar="Commands")

    verbs.add_parser("run", help="Run a package specific executable", add_help=False)

    topic = verbs.add_parser("topic", help="Various topic related sub-commands")
    tverbs = topic.add_subparsers(dest="verb", metavar="Commands")
    p = tverbs.add_parser("list", help="Output a list of available topics")
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    p.add_argument("-c", "--count-topics", action="store_true", help="Only display the number of topics discovered")
    p.add_argument("--include-hidden-topics", action="store_true", help="Consider hidden topics as well")
    _add_spin_time(p)
    p = tverbs.add_parser("echo", help="Output messages from a topic")
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("message_type", nargs="?", help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    p.add_argument("--csv", action="store_true", help="Output all recursive fields separated by commas")
    p.add_argument("--field", help="Echo a selected field of a message (e.g. 'header.stamp')")
    p.add_argument("--once", action="store_true", help="Print the first message received and then exit")
    p.add_argument("--times", type=int, default=0, help="Exit after receiving this many messages")
    p.add_argument("--flow-style", action="store_true", help="Print collections in the block style")
    p.add_argument("--no-arr", action="store_true", help="Don't print array fields of messages")
    p.add_argument("--no-str", action="store_true", help="Don't print string fields of messages")
    _add_qos(p)
    _add_spin_time(p)
    p = tverbs.add_parser("pub", help="Publish a message to a topic")
    p.add_argument("topic_name", help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument("message_type", help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    p.add_argument("values", nargs="?", default="{}", help="Values to fill the message with in YAML format")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="Publishing rate in Hz (default: 1)")
    p.add_argument("-1", "--once", action="store_true", help="Publish one message and exit")
    p.add_argument("-t", "--times", type=int, default=0, help="Publish this number of times and then exit")
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None,
                   help="Wait until finding the specified number of matching subscriptions")
    p.add_argument("--max-wait-time-s", type=float, default=0.0,
                   help="Maximum time in seconds to wait for matching subscriptions (default: forever)")
    _add_qos(p)
    p = tverbs.add_parser("hz", help="Print the average publishing rate to screen")
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("--window", "-w", type=int, default=10000, help="Window size, in # of messages")
    p.add_argument("--reports", type=int, default=0, help="Exit after this many reports (kneesim extension)")
    p.add_argument("--use-sim-time", action="store_true", help="Measure in simulation time (/clock)")
    _add_qos(p)
    p = tverbs.add_parser("info", help="Print information about a topic")
    p.add_argument("topic_name", help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument("-v", "--verbose", action="store_true", help="Prints detailed information like the node name")
    _add_spin_time(p)

    node = verbs.add_parser("node", help="Various node related sub-commands")
    nverbs = node.add_subparsers(dest="verb", metavar="Commands")
    p = nverbs.add_parser("list", help="Output a list of available nodes")
    p.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    p.add_argument("-c", "--count-nodes", action="store_true", help="Only display the number of nodes discovered")
    _add_spin_time(p)

    interface = verbs.add_parser("interface", help="Show information about ROS interfaces")
    iverbs = interface.add_subparsers(dest="verb", metavar="Commands")
    p = iverbs.add_parser("show", help="Output the interface definition")
    p.add_argument("type", help="Show an interface definition (e.g. 'example_interfaces/msg/String')")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--all-comments", action="store_true", help="Show all comments, including for nested interface definitions")
    group.add_argument("--no-comments", action="store_true", help="Show no comments or whitespace")

    verbs.add_parser("bag", help="Various rosbag related sub-commands", add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    real = _real_ros2cli_main()
    if real is not None:
        sys.argv = ["ros2", *argv]
        return real()

    if argv and argv[0] == "run":
        from .run import main as run_main
        return run_main(argv[1:])
    if argv and argv[0] == "bag":
        try:
            from knee_bags.core.cli import main as bag_main
        except ImportError:
            return "ros2 bag: the knee_bags package is not built; run scripts/setup.sh"  # type: ignore[return-value]
        return bag_main(argv[1:])

    parser = build_parser()
    args = parser.parse_args(argv)
    from . import graph
    from .messages import InterfaceError, expand_interface
    handlers = {
        ("topic", "list"): graph.topic_list, ("topic", "echo"): graph.topic_echo,
        ("topic", "pub"): graph.topic_pub, ("topic", "hz"): graph.topic_hz,
        ("topic", "info"): graph.topic_info, ("node", "list"): graph.node_list,
    }
    try:
        if args.command == "interface" and args.verb == "show":
            comments = "all" if args.all_comments else "none" if args.no_comments else "top"
            print(expand_interface(args.type, comments=comments))
            return 0
        handler = handlers.get((args.command, getattr(args, "verb", None)))
        if handler is None:
            parser.parse_args([*argv[:1], "--help"] if argv else ["--help"])
            return 0
        return handler(args)
    except InterfaceError as exc:
        return str(exc)  # type: ignore[return-value]
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
