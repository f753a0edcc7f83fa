#!/usr/bin/env python3
"""Forward kinematics of a URDF by yourdfpy (a URDF library we did not write).

Usage: check_urdf.py URDF POSES.json
POSES.json: [{"joints": {name: value, ...}, "links": [link, ...]}, ...]
Prints, per pose, the position of each link in the URDF's root frame, as JSON.
"""
import json
import sys

import yourdfpy


def main():
    robot = yourdfpy.URDF.load(sys.argv[1], load_meshes=False, build_collision_scene_graph=False)
    poses = json.load(open(sys.argv[2]))
    root = robot.base_link
    out = []
    for pose in poses:
        robot.update_cfg(pose["joints"])
        out.append(
            {link: [float(v) for v in robot.get_transform(link, root)[:3, 3]] for link in pose["links"]}
        )
    print(json.dumps({"root": root, "actuated": list(robot.actuated_joint_names), "poses": out}))


if __name__ == "__main__":
    main()
