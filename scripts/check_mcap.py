#!/usr/bin/env python3
"""Decode a recording with the official mcap reader and mcap-ros2-support, and compare every
message with the values the Rust side wrote (a JSON-lines file: topic, log_time, publish_time,
sequence, msg). Exit 0 and print "OK <n> messages" when all match."""
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def to_py(m):
    if hasattr(m, "__slots__"):
        return {k: to_py(getattr(m, k)) for k in m.__slots__}
    if isinstance(m, (bytes, bytearray)):
        return list(m)
    if isinstance(m, (list, tuple)):
        return [to_py(x) for x in m]
    return m


def main(recording, expected_path):
    expected = [json.loads(line) for line in open(expected_path)]
    got = []
    with open(recording, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert schema.encoding == "ros2msg", schema.encoding
            assert channel.message_encoding == "cdr", channel.message_encoding
            got.append({
                "topic": channel.topic,
                "log_time": message.log_time,
                "publish_time": message.publish_time,
                "sequence": message.sequence,
                "msg": to_py(decoded),
            })
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
    if len(got) != len(expected):
        print(f"count mismatch: decoded {len(got)}, expected {len(expected)}")
        return 1
    for i, (g, e) in enumerate(zip(got, expected)):
        if g != e:
            print(f"message {i} differs:\n decoded  {g}\n expected {e}")
            return 1
    print(f"OK {len(got)} messages, {len(summary.channels)} channels, metadata {sorted(metadata)}, attachments {attachments}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
