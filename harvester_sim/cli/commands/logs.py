"""compare, info, replay, resimulate: the run logs of the sim node (a bag folder or an
MCAP file)."""
from __future__ import annotations

import math
import sys

from ..common import Progress, add_json, emit


def register(sub) -> None:
    p = sub.add_parser("compare", help="NROM against NFOM per segment of a run log "
                       "(tab:romfom layout)")
    p.add_argument("log", metavar="RUN.mcap", help="a `model: both` log, or the NFOM or "
                   "NROM log of a pair")
    p.add_argument("other", metavar="OTHER.mcap", nargs="?", help="the other log of the pair")
    p.add_argument("--plot", metavar="OUT.png", help="time histories and errors (Figure D)")
    p.add_argument("--allow-truncated", action="store_true",
                   help="compare the readable part of a log cut short (kill -9)")
    add_json(p)
    p.set_defaults(func=run_compare)

    p = sub.add_parser("info", help="summary of a run log: topics, counts, duration, "
                       "configuration, parameter timeline")
    p.add_argument("log", metavar="RUN.mcap")
    add_json(p)
    p.set_defaults(func=run_info)

    p = sub.add_parser("resimulate", help="march a run log's configuration again with its "
                       "logged inputs; the largest difference from its logged states")
    p.add_argument("log", metavar="RUN.mcap", help="a bag folder or an MCAP file of the node")
    p.add_argument("--tolerance", type=float, default=1e-9, metavar="T",
                   help="largest difference that counts as reproduced, in (0, 1] (exit "
                   "status 1 beyond it; default 1e-9)")
    add_json(p)
    p.set_defaults(func=run_resimulate)

    p = sub.add_parser("replay", help="republish a run log onto its ROS 2 topics")
    p.add_argument("log", metavar="RUN.mcap")
    p.add_argument("--rate", type=float, default=1.0,
                   help="speed factor on the logged timing (0 = as fast as subscribers take)")
    p.add_argument("--start", type=float, default=0.0, metavar="S",
                   help="skip the first S seconds of simulated time")
    p.add_argument("--duration", type=float, default=None, metavar="D",
                   help="play D seconds of simulated time")
    p.add_argument("--topics", nargs="+", metavar="TOPIC",
                   help="only these topics (names or shell patterns)")
    p.add_argument("--loop", action="store_true", help="play again and again until Ctrl-C")
    p.add_argument("--clock", type=float, nargs="?", const=100.0, default=None, metavar="HZ",
                   help="publish /clock from the log's simulated time (default 100 Hz)")
    p.add_argument("--remap", action="append", default=[], metavar="OLD:=NEW",
                   help="publish topic OLD as NEW (repeatable)")
    p.add_argument("--wait", type=float, default=2.0, metavar="S",
                   help="wait up to S seconds for subscribers before playing")
    p.set_defaults(func=run_replay)


def _read(path, allow_truncated=True, topics=None):
    from ...logs import read_log
    log = read_log(path, topics)
    if log.truncated and not allow_truncated:
        raise ValueError(f"{path} is truncated ({log.truncated}); use --allow-truncated "
                         "to compare its readable part")
    return log


def run_compare(args) -> int:
    from ...logs.compare import TOPICS, compare, figure_data, public
    logs = [_read(path, args.allow_truncated, TOPICS) for path in [args.log, args.other]
            if path]
    result = compare(logs)
    if args.plot:
        from ...plots.compare import fig_compare
        from ...plots.style import save
        save(fig_compare(figure_data(result)), args.plot)
    return emit(args, public(result), lambda: compare_text(result))


def _fmt(x, spec):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def compare_text(result: dict) -> str:
    """The tab:romfom layout: NFOM pitch amplitude and NROM errors [%] per segment."""
    from ...march.measure import ERROR_KEYS
    head = (f"{'U*':>6} {'chi':>5} {'r':>6} {'mounting':8} {'alpha_NFOM':>10} "
            f"{'alpha %':>8} {'xi %':>8} {'delta %':>8} {'v %':>8} {'power %':>8} "
            f"{'period %':>8}  status")
    lines = ["NROM relative to NFOM per segment of constant parameters (errors in %)", head]
    for s in result["segments"]:
        e = s["errors"]
        lines.append(
            f"{_fmt(s['u_star'], '6.2f')} {_fmt(s['chi'], '5.2f')} {_fmt(s['r'], '6.3g')} "
            f"{str(s['mounting']):8} {_fmt(s['nfom']['alpha_deg'], '10.4f')} "
            + " ".join(_fmt(e[k], '+8.2f') for k in ERROR_KEYS)
            + f"  {s['status']}"
            + ("" if s["status"] in ("settled", "period-two")
               else f" (NFOM {s['nfom_status']}, NROM {s['nrom_status']})"))
    return "\n".join(lines)


def _seconds(ns):
    return None if ns is None else ns * 1e-9


def info_payload(log) -> dict:
    from ...logs.runs import parameter_timeline
    span = log.time_range()
    timeline = parameter_timeline(log)
    return {
        "path": str(log.path), "profile": log.profile, "library": log.library,
        "complete": log.complete, "truncated": log.truncated, "size": log.size,
        "start_s": _seconds(span[0]) if span else None,
        "end_s": _seconds(span[1]) if span else None,
        "duration_s": _seconds(span[1] - span[0]) if span else 0.0,
        "messages": sum(n for n, _, _ in log.counts.values()),
        "topics": {topic: {"type": s["type"], "count": s["count"],
                           "first_s": _seconds(s["first_ns"]), "last_s": _seconds(s["last_ns"]),
                           "qos": log.topic_channels()[topic].metadata.get(
                               "offered_qos_profiles", "")}
                   for topic, s in sorted(log.topics().items())},
        "config": log.config,
        "parameter_timeline": [{"time_s": t * 1e-9, "changes": c} for t, c in timeline[1:]],
    }


def run_info(args) -> int:
    log = _read(args.log, topics=("/parameter_events",))
    payload = info_payload(log)

    def text():
        lines = [f"{payload['path']}: {payload['messages']} messages, "
                 f"{payload['duration_s']:.3f} s of simulated time "
                 f"({'complete' if log.complete else 'TRUNCATED, ' + str(log.truncated)})"]
        if payload["start_s"] is not None:
            lines.append(f"  from {payload['start_s']:.3f} s to {payload['end_s']:.3f} s")
        lines.append(f"{'topic':28} {'type':36} {'count':>8}")
        for topic, t in payload["topics"].items():
            lines.append(f"{topic:28} {t['type']:36} {t['count']:8d}")
        if payload["config"]:
            lines.append("configuration: " + ", ".join(f"{k}={v}" for k, v in
                                                        payload["config"].items()))
        lines.append("parameter timeline:")
        for event in payload["parameter_timeline"]:
            lines.append(f"  {event['time_s']:12.6f} s  " + ", ".join(
                f"{k}={v}" for k, v in event["changes"].items()))
        if not payload["parameter_timeline"]:
            lines.append("  (no changes)")
        return "\n".join(lines)
    return emit(args, payload, text)


def run_resimulate(args) -> int:
    from ...logs.resimulate import INPUTS_TOPIC, resimulate
    from ...logs.runs import TOPICS
    log = _read(args.log, topics=(*TOPICS, INPUTS_TOPIC))
    result = resimulate(log, progress=Progress("resimulate"))
    unmatched = sum(m["unmatched"] for m in result["models"].values())
    diff = result["max_abs_diff"]
    result["reproduced"] = diff is not None and diff <= args.tolerance and not unmatched
    result["tolerance"] = args.tolerance
    result["log"] = str(log.path)
    result["truncated"] = log.truncated

    def text():
        lines = [f"{log.path}: {result['steps']} steps re-simulated, {result['records']} input "
                 f"records, {result['parameter_changes']} parameter changes, "
                 f"{result['resets']} resets" + (f" (TRUNCATED: {log.truncated})"
                                                  if log.truncated else "")]
        for name, m in result["models"].items():
            lines.append(f"  {name}: {m['compared']} of {m['samples']} logged states compared, "
                         f"largest difference {_fmt(m['max_abs_diff'], '.3e')}"
                         + (f" (at tau {m['worst_tau']:.2f})" if m["worst_tau"] is not None
                            else "")
                         + (f", {m['unmatched']} not reached" if m["unmatched"] else ""))
        lines.append(("reproduced" if result["reproduced"] else "NOT reproduced")
                     + f" (tolerance {args.tolerance:g})")
        return "\n".join(lines)
    emit(args, result, text)
    return 0 if result["reproduced"] else 1


def run_replay(args) -> int:
    from ...logs.replay import CLOCK_TOPIC, check_options, parse_remaps, plan, play
    check_options(args.rate, args.clock, args.wait)
    remap = parse_remaps(args.remap)
    log = _read(args.log)
    p = plan(log, start=args.start, duration=args.duration, topics=args.topics,
             remap=remap, exclude=(CLOCK_TOPIC,) if args.clock else ())
    clock_type = p.topics.get(CLOCK_TOPIC, {}).get("type", "rosgraph_msgs/msg/Clock")
    if args.clock and clock_type != "rosgraph_msgs/msg/Clock":
        raise ValueError(f"--remap would publish {clock_type} on {CLOCK_TOPIC}, where --clock "
                         "publishes rosgraph_msgs/msg/Clock")
    for topic, reason in p.skipped.items():
        print(f"harvester-sim replay: not playing {topic}: {reason}", file=sys.stderr)
    for topic, count in p.invalid.items():
        print(f"harvester-sim replay: not playing {count} messages on {topic} that do not "
              f"deserialise as {log.type_of(topic)}", file=sys.stderr)
    span = (p.end_ns - p.start_ns) * 1e-9
    print(f"harvester-sim replay: {len(p.messages)} messages on {len(p.topics)} topics, "
          f"{span:.3f} s of simulated time at rate {args.rate:g}"
          + (f", /clock at {args.clock:g} Hz" if args.clock else ""), file=sys.stderr)
    stats = play(p, rate=args.rate, loop=args.loop, clock=args.clock, wait=args.wait,
                 progress=Progress("replay"), args=args.extra or None)
    if stats["unmatched"]:
        print(f"harvester-sim replay: no subscriber on {', '.join(stats['unmatched'])} "
              f"within --wait {args.wait:g} s; played anyway", file=sys.stderr)
    if log.truncated:
        last = p.end_ns * 1e-9
        print(f"harvester-sim replay: {args.log} is truncated: {log.truncated}; played up to "
              f"{last:.3f} s of simulated time", file=sys.stderr)
    if stats["interrupted"]:
        print(f"harvester-sim replay: interrupted after {stats['published']} messages",
              file=sys.stderr)
        return 130
    print(f"harvester-sim replay: published {stats['published']} messages in "
          f"{stats['wall_s']:.2f} s", file=sys.stderr)
    if stats["unacknowledged"]:
        print("harvester-sim replay: error: subscribers of "
              f"{', '.join(stats['unacknowledged'])} did not acknowledge every message "
              "(some may have been lost)", file=sys.stderr)
        return 1
    return 0
