#!/usr/bin/env python3
"""Decode a recording's 3D and log channels with the official readers: mcap and
mcap-ros2-support (every channel is a ROS 2 type, decoded from the schema the file carries).

Usage: check_3d.py FILE
Prints JSON: per topic the message count; the terrain (its frame, boxes and upright shapes:
cylinders and the rocks' triangle-list cones); from the last tick's /scene its marker namespaces,
tick (its label), feet, legs and support-polygon vertices; the body transforms of /tf; the URDF's
length; the joint names of /joint_states; the /log lines per service and level
(rcl_interfaces/msg/Log numbers: 20 info, 30 warn, 40 error), and their texts.
"""
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory as Ros2Decoder

CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST, CUBE_LIST, SPHERE_LIST, TEXT, TRIANGLE_LIST = (
    1, 2, 3, 4, 5, 6, 7, 9, 11)


def count(markers, one, many):
    """Primitives drawn: a marker of kind `one` each, a list marker `many` a point each."""
    return sum(1 if m.type == one else len(m.points) if m.type == many else 0 for m in markers)
DELETEALL = 3


def main():
    out = {"counts": {}, "bodies": 0, "log": {}, "log_text": [], "schemas": {}}
    topics = ["/scene", "/terrain", "/tf", "/joint_states", "/robot_description", "/log"]
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f, decoder_factories=[Ros2Decoder()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            t = channel.topic
            out["counts"][t] = out["counts"].get(t, 0) + 1
            out["schemas"][t] = schema.name
            if t == "/terrain":
                ms = decoded.markers
                out["terrain"] = {
                    "frame": ms[0].header.frame_id if ms else None,
                    "cubes": count(ms, CUBE, CUBE_LIST),
                    "cylinders": sum(m.type in (CYLINDER, TRIANGLE_LIST) for m in ms),
                }
            elif t == "/scene":
                ms = decoded.markers
                by_ns = {}
                for m in ms:
                    if m.action != DELETEALL:
                        by_ns.setdefault(m.ns, []).append(m)
                label = [m.text for m in by_ns.get("tick", []) if m.type == TEXT]
                poly = [m for m in by_ns.get("support_polygon", []) if m.type == LINE_STRIP]
                out["last_scene"] = {
                    "schema": schema.name,
                    "deletes_first": bool(ms) and ms[0].action == DELETEALL,
                    "ids": sorted(by_ns),
                    "tick": int(label[0].split()[1]) if label else None,
                    "markers": len(ms),
                    "bytes": len(message.data),
                    "feet": count(by_ns.get("feet", []), SPHERE, SPHERE_LIST),
                    # The legs' segments (one LINE_LIST), each leg a colour run of its own.
                    "leg_segments": sum(len(m.points) // 2 for m in by_ns.get("legs", []) if m.type == LINE_LIST),
                    # A closed line: its first point again at the end.
                    "vertices": len(poly[0].points) - 1 if poly else 0,
                }
            elif t == "/tf":
                if any(tr.header.frame_id == "world" and tr.child_frame_id == "base_link" for tr in decoded.transforms):
                    out["bodies"] += 1
            elif t == "/robot_description":
                out["urdf_chars"] = len(decoded.data)
            elif t == "/joint_states":
                out["joints"] = len(decoded.name)
            elif t == "/log":
                key = f"{decoded.name} {decoded.level}"
                out["log"][key] = out["log"].get(key, 0) + 1
                out["log_text"].append(f"{decoded.name} {decoded.level} {decoded.msg}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
