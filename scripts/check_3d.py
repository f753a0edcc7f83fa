#!/usr/bin/env python3
"""Decode a recording's 3D and log channels with the official readers: mcap, mcap-protobuf-
support (protobuf decoded from the schema the file carries) and mcap-ros2-support.

Usage: check_3d.py FILE
Prints JSON: per topic the message count; the terrain (its frame, boxes and cones); from the last
tick's /scene its entity ids, feet, legs and support-polygon vertices; the body translations of /tf; the URDF's length; the joint
names of /joint_states; the /log lines per service and level (foxglove.Log numbers: 2 info,
3 warning, 4 error), and their texts.
"""
import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoder
from mcap_ros2.decoder import DecoderFactory as Ros2Decoder


def main():
    out = {"counts": {}, "bodies": 0, "log": {}, "log_text": []}
    topics = ["/scene", "/tf", "/joint_states", "/robot_description", "/log"]
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f, decoder_factories=[ProtobufDecoder(), Ros2Decoder()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            t = channel.topic
            out["counts"][t] = out["counts"].get(t, 0) + 1
            if t == "/scene":
                ents = {e.id: e for e in decoded.entities}
                if "terrain" in ents:
                    e = ents["terrain"]
                    out["terrain"] = {"frame": e.frame_id, "cubes": len(e.cubes), "cylinders": len(e.cylinders)}
                    continue
                tick = next(kv.value for kv in ents["feet"].metadata if kv.key == "tick")
                poly = ents["support_polygon"].lines
                out["last_scene"] = {
                    "schema": schema.name,
                    "ids": sorted(ents),
                    "tick": int(tick),
                    "feet": len(ents["feet"].spheres),
                    "legs": len(ents["legs"].lines),
                    "vertices": len(poly[0].points) if poly else 0,
                }
            elif t == "/tf":
                if any(tr.parent_frame_id == "world" and tr.child_frame_id == "base_link" for tr in decoded.transforms):
                    out["bodies"] += 1
            elif t == "/robot_description":
                out["urdf_chars"] = len(decoded.data)
            elif t == "/joint_states":
                out["joints"] = len(decoded.name)
            elif t == "/log":
                key = f"{decoded.name} {decoded.level}"
                out["log"][key] = out["log"].get(key, 0) + 1
                out["log_text"].append(f"{decoded.name} {decoded.level} {decoded.message}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
