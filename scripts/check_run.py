#!/usr/bin/env python3
"""Check a recording of `hexapod run` with the official mcap readers: every topic of the control
loop has every tick 0..end-1 once, ticks and seqs are consecutive, Plan(n) names Command(n) and
Feedback(n), Joints(n) names Plan(n). Prints a JSON report with a digest of every topic's
payloads without the timing fields (for comparing two lockstep runs)."""
import hashlib
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from check_mcap import to_py


def main(path, end_tick):
    topics = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        # The graph's own topics, by their graph names (`/plan` is `plan`; the 3D view beside
        # them, /scene and the like, is another's).
        summary = reader.get_summary()
        graph = [
            c.topic
            for c in summary.channels.values()
            if summary.schemas[c.schema_id].name.startswith("hexapod_msgs/")
        ]
        for _schema, channel, _message, decoded in reader.iter_decoded_messages(
            topics=graph, log_time_order=False
        ):
            topics.setdefault(channel.topic.lstrip("/"), []).append(to_py(decoded))
    problems = []
    by_tick = {}
    for topic in ["feedback", "command", "plan", "joints", "truth"]:
        msgs = topics.get(topic, [])
        ticks = [m["stamp"]["tick"] for m in msgs]
        seqs = [m["stamp"]["seq"] for m in msgs]
        want = list(range(end_tick))
        if ticks[: len(want)] != want:
            problems.append(f"{topic}: ticks are not 0..{len(want) - 1} in order")
        if seqs != list(range(seqs[0], seqs[0] + len(seqs))) if seqs else True:
            problems.append(f"{topic}: seqs not consecutive")
        by_tick[topic] = {m["stamp"]["tick"]: m for m in msgs}
    for n, plan in by_tick["plan"].items():
        if n in by_tick["command"] and plan["command_seq"] != by_tick["command"][n]["stamp"]["seq"]:
            problems.append(f"plan {n}: command_seq {plan['command_seq']} is not Command({n})'s seq")
        if n in by_tick["feedback"] and plan["feedback_seq"] != by_tick["feedback"][n]["stamp"]["seq"]:
            problems.append(f"plan {n}: feedback_seq mismatch")
    for n, j in by_tick["joints"].items():
        if n in by_tick["plan"] and j["plan_seq"] != by_tick["plan"][n]["stamp"]["seq"]:
            problems.append(f"joints {n}: plan_seq mismatch")
    digests = {}
    for topic, msgs in sorted(topics.items()):
        h = hashlib.sha256()
        for m in msgs:
            # Times are timing, not behaviour: the send time, and when the planner or the
            # servo took its input (Plan and Joints `t_in_ns`).
            m = {k: v for k, v in m.items() if k != "t_in_ns"}
            m["stamp"] = {k: v for k, v in m["stamp"].items() if k != "t_pub_ns"}
            h.update(json.dumps(m, sort_keys=True).encode())
        digests[topic] = h.hexdigest()
    truth = topics["truth"]
    start, end = truth[0]["position_world_m"], truth[-1]["position_world_m"]
    report = {
        "counts": {t: len(m) for t, m in sorted(topics.items())},
        "problems": problems[:20],
        "digests": digests,
        "walked_x_m": end["x"] - start["x"],
        "tipped_over": any(t["tipped_over"] for t in truth),
        "link_dropped_frames": topics["feedback"][-1]["link_dropped_frames"],
        "link_skipped_bytes": topics["feedback"][-1]["link_skipped_bytes"],
    }
    print(json.dumps(report))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], int(sys.argv[2])))
