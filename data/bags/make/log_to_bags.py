"""A log folder written as a ROS 1 bag (Debian's rosbag) and as rosbag2's sqlite3 storage
(Python's sqlite3 and a CDR writer of its own, written from the CDR specification, not from
optikin's reader), its frames' image files as they are (CompressedImage: a PNG stays lossless),
its reference as JointState, its camera as a CameraInfo with every frame. Streams: one frame in
memory at a time. For tools/bench/bag_bench.py; the MCAP counterpart is log_to_mcap.mjs.

    /usr/bin/python3 log_to_bags.py ros1|db3 LOG CAMERA_INFO_YAML OUT
"""
import csv, os, sqlite3, struct, sys

import yaml


def events(log):
    frames = []
    with open(log + "/cam0/data.csv") as f:
        for row in csv.reader(f):
            if row and not row[0].startswith("#"):
                frames.append((int(row[0]), 0, row[1]))
    joints = []
    ref = log + "/reference/data.csv"
    if os.path.exists(ref):
        with open(ref) as f:
            rd = csv.reader(f)
            names = next(rd)[1:]
            for row in rd:
                present = [(n, float(x)) for n, x in zip(names, row[1:]) if x != ""]
                joints.append((int(row[0]), 1, present))
    return sorted(frames + joints, key=lambda e: (e[0], e[1]))


class Cdr:
    """XCDR1 little-endian: the encapsulation header, then each primitive aligned to its size."""

    def __init__(self):
        self.b = bytearray(b"\x00\x01\x00\x00")

    def align(self, n):
        self.b += b"\x00" * ((n - (len(self.b) - 4) % n) % n)

    def put(self, fmt, v):
        self.align(struct.calcsize(fmt))
        self.b += struct.pack("<" + fmt, v)

    def string(self, s):
        data = s.encode() + b"\x00"
        self.put("I", len(data))
        self.b += data

    def doubles(self, xs, length=True):
        if length:
            self.put("I", len(xs))
        for x in xs:
            self.put("d", x)

    def header(self, t, frame):
        self.put("i", t // 1000000000)
        self.put("I", t % 1000000000)
        self.string(frame)


def cdr_compressed(t, fmt, data):
    c = Cdr()
    c.header(t, "camera")
    c.string(fmt)
    c.put("I", len(data))
    c.b += data
    return bytes(c.b)


def cdr_info(t, cam):
    c = Cdr()
    c.header(t, "camera")
    c.put("I", cam["height"])
    c.put("I", cam["width"])
    c.string(cam["model"])
    c.doubles(cam["d"])
    c.doubles(cam["k"], False)
    c.doubles([1, 0, 0, 0, 1, 0, 0, 0, 1], False)
    k = cam["k"]
    c.doubles([k[0], 0, k[2], 0, 0, k[4], k[5], 0, 0, 0, 1, 0], False)
    for _ in range(6):
        c.put("I", 0)
    c.put("B", 0)
    return bytes(c.b)


def cdr_joints(t, present):
    c = Cdr()
    c.header(t, "")
    c.put("I", len(present))
    for n, _ in present:
        c.string(n)
    c.doubles([x for _, x in present])
    c.doubles([])
    c.doubles([])
    return bytes(c.b)


def image_format(name):
    return "png" if name.lower().endswith(".png") else "jpeg"


def write_db3(log, cam, out):
    os.makedirs(out, exist_ok=True)
    name = os.path.basename(out.rstrip("/")) + "_0.db3"
    path = os.path.join(out, name)
    if os.path.exists(path):
        os.remove(path)
    db = sqlite3.connect(path)
    db.executescript("""
      CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
      CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
      CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                          serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
      CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
                            data BLOB NOT NULL);
      CREATE INDEX timestamp_idx ON messages (timestamp ASC);
      INSERT INTO schema VALUES (3, 'humble');""")
    topics = [("/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage"),
              ("/camera/camera_info", "sensor_msgs/msg/CameraInfo"),
              ("/joint_states", "sensor_msgs/msg/JointState")]
    for i, (n, ty) in enumerate(topics):
        db.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", (i + 1, n, ty))
    counts, first, last = [0, 0, 0], None, None
    for t, kind, e in events(log):
        if kind == 0:
            db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (2, ?, ?)", (t, cdr_info(t, cam)))
            with open(log + "/cam0/data/" + e, "rb") as f:
                data = f.read()
            db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?, ?)",
                       (t, cdr_compressed(t, image_format(e), data)))
            counts[0] += 1
            counts[1] += 1
        else:
            db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (3, ?, ?)", (t, cdr_joints(t, e)))
            counts[2] += 1
        first = t if first is None else first
        last = t
    db.commit()
    db.close()
    with open(os.path.join(out, "metadata.yaml"), "w") as f:
        f.write("rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n")
        f.write("  duration:\n    nanoseconds: %d\n" % (last - first))
        f.write("  starting_time:\n    nanoseconds_since_epoch: %d\n" % first)
        f.write("  message_count: %d\n  topics_with_message_count:\n" % sum(counts))
        for (n, ty), c in zip(topics, counts):
            f.write("    - topic_metadata:\n        name: %s\n        type: %s\n" % (n, ty))
            f.write("        serialization_format: cdr\n        offered_qos_profiles: \"\"\n")
            f.write("      message_count: %d\n" % c)
        f.write("  compression_format: \"\"\n  compression_mode: \"\"\n")
        f.write("  relative_file_paths:\n    - %s\n" % name)


def write_ros1(log, cam, out):
    import rosbag
    import rospy
    from sensor_msgs.msg import CameraInfo, CompressedImage, JointState

    def stamp(ns):
        return rospy.Time(ns // 1000000000, ns % 1000000000)

    with rosbag.Bag(out, "w", compression="lz4") as b:
        for t, kind, e in events(log):
            if kind == 0:
                info = CameraInfo()
                info.header.stamp = stamp(t)
                info.width, info.height = cam["width"], cam["height"]
                info.distortion_model, info.D, info.K = cam["model"], cam["d"], cam["k"]
                b.write("/camera/camera_info", info, t=stamp(t))
                im = CompressedImage()
                im.header.stamp = stamp(t)
                im.format = image_format(e)
                with open(log + "/cam0/data/" + e, "rb") as f:
                    im.data = f.read()
                b.write("/camera/image_raw/compressed", im, t=stamp(t))
            else:
                js = JointState()
                js.header.stamp = stamp(t)
                js.name = [n for n, _ in e]
                js.position = [x for _, x in e]
                b.write("/joint_states", js, t=stamp(t))


def main(kind, log, camera_info, out):
    c = yaml.safe_load(open(camera_info))
    cam = {"width": c["image_width"], "height": c["image_height"], "model": c["distortion_model"],
           "d": c["distortion_coefficients"]["data"], "k": c["camera_matrix"]["data"]}
    (write_ros1 if kind == "ros1" else write_db3)(log, cam, out)


if __name__ == "__main__":
    main(*sys.argv[1:5])
