#!/usr/bin/env python3
"""Open recordings with `rosbags` (PyPI), the ROS 2 bag library ROS users read bags with when
ROS is not installed, as they would: AnyReader on the file, every connection listed, every
message deserialized with the types the file declares. The standard types (MarkerArray,
TFMessage, JointState, String, Log) are also deserialized with rosbags' own ROS 2 Humble type
store, so the definitions the file gives are ROS 2's.

Usage: check_rosbags.py FILE [FILE...]   (the files of one series are read as one)
Prints JSON: per topic its type and count of deserialized messages, and the errors.
"""
import json
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


def main(paths):
    out = {"topics": {}, "messages": 0, "errors": [], "humble_checked": 0}
    humble = get_typestore(Stores.ROS2_HUMBLE)
    try:
        with AnyReader([Path(p) for p in paths], default_typestore=get_typestore(Stores.EMPTY)) as r:
            for c in r.connections:
                out["topics"].setdefault(c.topic, {"type": c.msgtype, "count": 0})
            for conn, _t, raw in r.messages():
                try:
                    r.deserialize(raw, conn.msgtype)
                    if not conn.msgtype.startswith("hexapod_msgs/"):
                        humble.deserialize_cdr(raw, conn.msgtype)
                        out["humble_checked"] += 1
                except Exception as e:  # noqa: BLE001 - reported, and the test fails on it
                    out["errors"].append(f"{conn.topic}: {type(e).__name__}: {e}"[:300])
                    continue
                out["topics"][conn.topic]["count"] += 1
                out["messages"] += 1
    except Exception as e:  # noqa: BLE001
        out["errors"].append(f"open: {type(e).__name__}: {e}"[:300])
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1:])
