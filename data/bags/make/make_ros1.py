"""Writes the ROS 1 fixtures with Debian's rosbag library (python3-rosbag, python3-sensor-msgs):
    rover.bag       the drive, lz4-compressed chunks, JointState names as a URDF would give them
                    (rover_reference_map.yaml maps them back, one counted the other way)
    encodings.bag   one small image in every raw encoding, and a PNG
Run with Debian's python (/usr/bin/python3 make_ros1.py PLAN.json OUT_DIR).
"""
import base64, json, sys

import rosbag
import rospy
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, JointState

# The rover's states under the names a URDF gives its joints; rear_steer is counted the other way.
RENAMED = {"front_axle_roll": "front_axle_roll_joint", "front_axle_height": "front_axle_slide",
           "rear_axle_roll": "rear_axle_roll_joint", "rear_axle_height": "rear_axle_slide",
           "front_steer": "front_steering_joint", "rear_steer": "rear_steering_joint",
           "wheel_fl": "wheel_fl_joint", "wheel_fr": "wheel_fr_joint",
           "wheel_rl": "wheel_rl_joint", "wheel_rr": "wheel_rr_joint"}
FLIPPED = {"rear_steer"}


def stamp(ns):
    return rospy.Time(ns // 1000000000, ns % 1000000000)


def main(plan_path, out_dir):
    plan = json.load(open(plan_path))
    delay = plan["receive_delay_ns"]
    with rosbag.Bag(out_dir + "/rover.bag", "w", compression="lz4", chunk_threshold=128 * 1024) as b:
        end = int(plan["frames"][-1]["stamp_ns"])
        events = [(int(f["stamp_ns"]), 0, f) for f in plan["frames"]]
        events += [(int(j["stamp_ns"]), 1, j) for j in plan["joints"] if int(j["stamp_ns"]) <= end]
        for t, kind, e in sorted(events, key=lambda x: (x[0], x[1])):
            if kind == 0:
                c = plan["camera"]
                info = CameraInfo()
                info.header.stamp = stamp(t)
                info.header.frame_id = "camera"
                info.width, info.height = c["width"], c["height"]
                info.distortion_model = c["distortion_model"]
                info.D, info.K = c["d"], c["k"]
                b.write("/camera/camera_info", info, t=stamp(t + delay))
                im = CompressedImage()
                im.header.stamp = stamp(t)
                im.header.frame_id = "camera"
                im.format = "jpeg"
                im.data = base64.b64decode(e["jpeg"])
                b.write("/camera/image_raw/compressed", im, t=stamp(t + delay))
            else:
                js = JointState()
                js.header.stamp = stamp(t)
                js.name = [RENAMED[n] for n in e["name"]]
                js.position = [-x if n in FLIPPED else x for n, x in zip(e["name"], e["position"])]
                b.write("/joint_states", js, t=stamp(t + delay))
    with open(out_dir + "/rover_reference_map.yaml", "w") as f:
        f.write("# JointState names of rover.bag -> calib/rover.yaml's states (docs/log-format.md)\n")
        f.write("joints:\n")
        for state, name in RENAMED.items():
            if state in FLIPPED:
                f.write("  %s: {state: %s, scale: -1}\n" % (name, state))
            else:
                f.write("  %s: %s\n" % (name, state))
    with rosbag.Bag(out_dir + "/encodings.bag", "w") as b:
        t = int(plan["frames"][0]["stamp_ns"])
        for i, e in enumerate(plan["encodings"]):
            im = Image()
            im.header.stamp = stamp(t)
            im.height, im.width, im.step = e["height"], e["width"], e["step"]
            im.encoding, im.is_bigendian = e["encoding"], e["big_endian"]
            im.data = base64.b64decode(e["data"])
            b.write("/enc/%d_%s%s" % (i, e["encoding"], "_be" if e["big_endian"] else ""), im,
                    t=stamp(t + delay))
            t += 1000
        c = plan["compressed"]
        im = CompressedImage()
        im.header.stamp = stamp(t)
        im.format = c["format"]
        im.data = base64.b64decode(c["data"])
        b.write("/enc/png", im, t=stamp(t + delay))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
