"""The ``ultrafine`` command line: run, check, blocks, messages, graph, bench, calibrate,
reproduce, sweep, view, inspect.

Exit status: 0 success, 1 a run that failed (a block raised, a process died), 2 bad input
(graph validation errors, bad arguments).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from importlib import metadata
from pathlib import Path

from ultrafine.runtime.loading.loader import GraphError, load_graph
from ultrafine.runtime.loading.yamlsrc import parse_scalar

BENCHES = {
    "runtime": "ultrafine.tools.bench_runtime",
    "sim": "ultrafine.tools.bench_sim",
    "pipeline": "ultrafine.tools.bench_pipeline",
    "replay": "ultrafine.tools.bench_replay",
    "loop": "ultrafine.tools.bench_loop",
    "decode": "ultrafine.tools.bench_decode",
    "link": "ultrafine.tools.bench_link",
}

CALIBRATIONS = {"latency": "ultrafine.tools.latency_calibration"}


def _version() -> str:
    try:
        return metadata.version("ultrafine")
    except metadata.PackageNotFoundError:
        return "unknown"


def parse_sets(pairs: list[str]) -> dict:
    """``NAME=VALUE`` pairs (``--set``) as {name: value}, values read as YAML scalars."""
    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name:
            raise SystemExit(_usage_error(f"--set expects NAME=VALUE, got {pair!r}"))
        out[name.strip()] = parse_scalar(value)
    return out


def _usage_error(message: str) -> int:
    print(f"ultrafine: {message}", file=sys.stderr)
    return 2


def _load(args: argparse.Namespace):
    try:
        graph = load_graph(
            args.graph,
            parse_sets(getattr(args, "set", None) or []),
            seed=getattr(args, "seed", None),
            extra_expose=getattr(args, "expose", None) or [],
            extra_record=getattr(args, "record", None) or [],
            duration_s=getattr(args, "duration", None),
        )
    except GraphError as exc:
        print(exc, file=sys.stderr)
        n = len(exc.problems)
        print(f"ultrafine: {n} error{'s' if n != 1 else ''} in {args.graph}", file=sys.stderr)
        return None
    for warning in graph.warnings:
        print(f"ultrafine: warning: {warning}", file=sys.stderr)
    return graph


def cmd_run(args: argparse.Namespace) -> int:
    from ultrafine.runtime.execution.progress import summary_table
    from ultrafine.runtime.execution.results import default_out_dir
    from ultrafine.runtime.execution.runner import run_graph

    graph = _load(args)
    if graph is None:
        return 2
    out_dir = Path(args.out) if args.out else default_out_dir(graph)
    if args.host is not None:
        if args.host not in graph.hosts:
            known = ", ".join(graph.hosts) or "none: it has no hosts: section"
            return _usage_error(f"--host {args.host}: {args.graph} has hosts {known}")
        from ultrafine.runtime.hosts.run import run_host

        outcome = run_host(graph, args.host, out_dir, wait_s=args.wait_s, record=bool(args.record))
    else:
        outcome = run_graph(graph, out_dir, quiet=args.quiet)
    metrics = json.loads((out_dir / "metrics.json").read_text())
    if _never_ran(outcome.run):  # no table of zeros: the errors alone (blocks' are printed)
        for problem in outcome.run["problems"]:
            if not problem.startswith("block "):
                print(f"ultrafine: {problem}", file=sys.stderr)
    elif not args.quiet:
        from ultrafine.runtime.hosts.link_stats import format_links

        print(summary_table(outcome.run, metrics) + format_links(outcome.run))
    print(f"results in {out_dir}")  # after the table, on its stream (with --quiet, alone)
    return outcome.exit_code


def _never_ran(run: dict) -> bool:
    """A failed run that stopped before any block did anything (a block's start failed)."""
    calls = sum(b.get("calls", 0) for b in run.get("blocks", {}).values())
    return run.get("status") == "failed" and calls == 0 and not run.get("graph_time_s")


def cmd_check(args: argparse.Namespace) -> int:
    graph = _load(args)
    if graph is None:
        return 2
    print(
        f"{args.graph}: ok ({len(graph.blocks)} blocks, {len(graph.edges)} connections, "
        f"{len(graph.processes)} process{'es' if len(graph.processes) != 1 else ''}, "
        + (f"hosts {', '.join(graph.hosts)}, " if graph.hosts else "")
        + f"clock {graph.clock})"
    )
    if graph.derived:
        print("derived: " + " ".join(f"{k}={v}" for k, v in graph.derived.items()))
    return 0


def cmd_blocks(args: argparse.Namespace) -> int:
    from ultrafine.runtime.catalog import as_text, catalog

    entries = catalog()
    if args.json:
        print(json.dumps(entries, indent=2, sort_keys=True, default=str))
    else:
        print(as_text(entries), end="")
    return 0


def cmd_messages(args: argparse.Namespace) -> int:
    from ultrafine.tools.message_catalog import main as messages_main

    return messages_main(args.rest)


def cmd_graph(args: argparse.Namespace) -> int:
    from ultrafine.runtime.loading.diagram import to_dot, to_mermaid

    graph = _load(args)
    if graph is None:
        return 2
    draw = to_mermaid if args.format == "mermaid" else to_dot
    print(draw(graph, collapsed=args.parts == "collapsed"), end="")
    return 0


def cmd_tool(args: argparse.Namespace) -> int:
    """A verb whose tools are a table (bench, calibrate): the chosen tool's module's main,
    given the rest of the command line."""
    module = importlib.import_module(args.tools[args.what])
    return module.main(args.rest)


def cmd_sweep(args: argparse.Namespace) -> int:
    from ultrafine.tools.sweep import main as sweep_main

    return sweep_main(args.rest)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ultrafine.tools.reproduce import main as reproduce_main

    return reproduce_main(args.rest)


def _inspect_formats() -> list[str]:
    """The file suffixes ``ultrafine inspect`` knows: every event format's, and .mcap."""
    from ultrafine.drivers.eventfiles.reader import FORMATS

    return [s for f in FORMATS for s in f.suffixes] + [".mcap"]


def cmd_inspect(args: argparse.Namespace) -> int:
    if args.file.lower().endswith(".mcap"):  # a recording (docs/recording.md)
        from ultrafine.runtime.recording.inspect import main as inspect_recording
        from ultrafine.runtime.recording.read import RecordingError

        try:
            print(inspect_recording(args.file, as_json=args.json), end="")
        except RecordingError as exc:
            return _usage_error(str(exc))
        return 0
    from ultrafine.drivers.eventfiles import EventFileError
    from ultrafine.drivers.eventfiles.inspect import main as inspect_main

    try:
        print(inspect_main(args.file, as_json=args.json), end="")
    except EventFileError as exc:
        if exc.offset is None and exc.reason.startswith("unknown event file format"):
            suffix = Path(args.file).suffix.lower() or "(no suffix)"
            known = ", ".join(_inspect_formats())
            return _usage_error(f"{exc.path}: unknown file format '{suffix}' (known: {known})")
        return _usage_error(str(exc))
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from ultrafine.blocks.monitor.view import serve_recording

    return serve_recording(args.recording, address=args.address, port=args.port, rerun=args.rerun)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ultrafine")
    parser.add_argument("--version", action="version", version=f"ultrafine {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    def graph_args(p: argparse.ArgumentParser, runnable: bool) -> None:
        p.add_argument("graph", help="graph YAML file")
        p.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="NAME=VALUE",
            help="override a var, or block.param (repeatable)",
        )
        if runnable:
            p.add_argument("--seed", type=int, help="random seed (overrides the graph's)")
            p.add_argument("--duration", type=float, metavar="S", help="graph time to run, s")

    p = sub.add_parser("run", help="run a graph")
    graph_args(p, True)
    p.add_argument("--out", help="run folder (default runs/<graph>-<UTC time>/)")
    p.add_argument("--quiet", action="store_true", help="no progress line and no summary table")
    p.add_argument(
        "--expose",
        action="append",
        default=[],
        metavar="BLOCK.PORT",
        help="also publish this output on zenoh for outside subscribers ('all': every output)",
    )
    p.add_argument(
        "--record",
        action="append",
        default=[],
        metavar="BLOCK.PORT",
        help="record this output to recording.mcap in the run folder ('all': every output)",
    )
    p.add_argument(
        "--host",
        metavar="NAME",
        help="run only this host's blocks of a graph with hosts: (docs/deployment.md)",
    )
    p.add_argument(
        "--wait-s",
        type=float,
        default=30.0,
        metavar="S",
        help="with --host: how long to wait for the other hosts before giving up",
    )
    p.set_defaults(fn=cmd_run)

    p = sub.add_parser("check", help="validate a graph without running it")
    graph_args(p, True)
    p.set_defaults(fn=cmd_check)

    p = sub.add_parser("blocks", help="list block types, their ports and parameters")
    p.add_argument("--json", action="store_true")
    p.set_defaults(fn=cmd_blocks)

    p = sub.add_parser(
        "messages", help="list message types: version, fields, dtypes, units", add_help=False
    )
    p.add_argument("rest", nargs=argparse.REMAINDER, help="--json or --markdown")
    p.set_defaults(fn=cmd_messages)

    p = sub.add_parser("graph", help="print a graph's block diagram")
    graph_args(p, False)
    p.add_argument("--format", choices=("mermaid", "dot"), default="mermaid")
    p.add_argument(
        "--parts",
        choices=("expanded", "collapsed"),
        default="expanded",
        help="subgraphs as clusters of their blocks, or as one node each",
    )
    p.set_defaults(fn=cmd_graph)

    p = sub.add_parser("bench", help="benchmarks: " + ", ".join(BENCHES))
    p.add_argument("what", choices=sorted(BENCHES))
    p.add_argument("rest", nargs=argparse.REMAINDER, help="the benchmark's own options")
    p.set_defaults(fn=cmd_tool, tools=BENCHES)

    p = sub.add_parser("calibrate", help="calibrations from runs: " + ", ".join(CALIBRATIONS))
    p.add_argument("what", choices=sorted(CALIBRATIONS))
    p.add_argument("rest", nargs=argparse.REMAINDER, help="the calibration's own options")
    p.set_defaults(fn=cmd_tool, tools=CALIBRATIONS)

    p = sub.add_parser(
        "reproduce",
        help="run the paper's experiments and ours; report.md, figures, results.json",
        add_help=False,
    )
    p.add_argument("rest", nargs=argparse.REMAINDER, help="reproduce's own options (--help)")
    p.set_defaults(fn=cmd_reproduce)

    p = sub.add_parser(
        "sweep", help="a design study: a graph over a grid of vars and seeds", add_help=False
    )
    p.add_argument("rest", nargs=argparse.REMAINDER, help="sweep's own options (--help)")
    p.set_defaults(fn=cmd_sweep)

    p = sub.add_parser("view", help="the monitor's page for an MCAP recording (docs/monitor.md)")
    p.add_argument("recording", help=".mcap recording of the monitored ports")
    p.add_argument("--address", default="127.0.0.1", help="address to serve on (127.0.0.1)")
    p.add_argument("--port", type=int, default=8050, help="TCP port (8050; 0: a free one)")
    p.add_argument("--rerun", metavar="OUT.rrd", help="write a Rerun recording instead")
    p.set_defaults(fn=cmd_view)

    p = sub.add_parser("inspect", help="summarise an event file or an MCAP recording")
    p.add_argument(
        "file",
        help="event file or .mcap recording (known: " + ", ".join(_inspect_formats()) + ")",
    )
    p.add_argument("--json", action="store_true")
    p.set_defaults(fn=cmd_inspect)
    parser.description = "Commands: " + ", ".join(sub.choices) + "."  # every one, always
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if getattr(args, "fn", None) in (cmd_reproduce, cmd_messages, cmd_sweep):  # their own options
        args.rest = extra + args.rest
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return args.fn(args)
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
