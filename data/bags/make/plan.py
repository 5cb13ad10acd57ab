"""The content every bag fixture holds, as plan.json, so that each writer (make_mcap.mjs,
make_db3.mjs, make_ros1.py) writes the same messages: the frames of a rendered log (JPEG), its
camera as a CameraInfo, its reference sensors as JointState messages, and small images in every
encoding optikin reads (the pattern tests/bag/bag_test.cc expects). Time stamps are strings:
a JavaScript number cannot hold a nanosecond stamp since 1970 exactly.

    plan.py LOG CAMERA_INFO_YAML OUT.json
"""
import base64, csv, json, struct, sys, zlib

import yaml

BASE_NS = 1_700_000_000 * 1_000_000_000  # the recording's clock
RECEIVE_DELAY_NS = 5_000_000  # the recorder receives each message 5 ms after its stamp


def pattern(u, v):
    return (10 + 60 * u, 20 + 70 * v, 250 - 30 * u - 40 * v)


def png(width, height, rgb):
    rows = b"".join(b"\x00" + bytes(rgb[(v * width + u) * 3 + c] for u in range(width) for c in range(3))
                    for v in range(height))
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def encodings():
    w, h = 4, 3
    px = [pattern(u, v) for v in range(h) for u in range(w)]
    out = []
    def add(enc, step, data, big_endian=0, width=w, height=h):
        out.append({"encoding": enc, "width": width, "height": height, "step": step,
                    "big_endian": big_endian, "data": base64.b64encode(bytes(data)).decode()})
    def rows(per_pixel, pad=0):
        data = []
        for v in range(h):
            for u in range(w):
                data += per_pixel(px[v * w + u])
            data += [0] * pad
        return data
    add("rgb8", w * 3 + 2, rows(lambda p: [p[0], p[1], p[2]], pad=2))  # rows padded: step counts
    add("bgr8", w * 3, rows(lambda p: [p[2], p[1], p[0]]))
    add("rgba8", w * 4, rows(lambda p: [p[0], p[1], p[2], 255]))
    add("bgra8", w * 4, rows(lambda p: [p[2], p[1], p[0], 255]))
    add("mono8", w, rows(lambda p: [p[0]]))
    add("mono16", w * 2, rows(lambda p: list(struct.pack("<H", p[0] * 257))))
    add("mono16", w * 2, rows(lambda p: list(struct.pack(">H", p[0] * 257))), big_endian=1)
    # A uniform colour through each Bayer pattern: demosaiced, the inside is that colour again.
    colour = {"R": 200, "G": 100, "B": 50}
    for pat in ["rggb", "bggr", "gbrg", "grbg"]:
        n = 8
        data = [colour[pat[(v % 2) * 2 + (u % 2)].upper()] for v in range(n) for u in range(n)]
        add("bayer_%s8" % pat, n, data, width=n, height=n)
    compressed = {"format": "png", "width": w, "height": h,
                  "data": base64.b64encode(png(w, h, [c for p in px for c in p])).decode()}
    return out, compressed


def main(log, camera_info, out):
    frames = []
    with open(log + "/cam0/data.csv") as f:
        for row in csv.reader(f):
            if row[0].startswith("#"):
                continue
            with open(log + "/cam0/data/" + row[1], "rb") as im:
                frames.append({"stamp_ns": str(BASE_NS + int(row[0])),
                               "jpeg": base64.b64encode(im.read()).decode()})
    joints = []
    with open(log + "/reference/data.csv") as f:
        rd = csv.reader(f)
        names = next(rd)[1:]
        for row in rd:
            present = [(n, float(x)) for n, x in zip(names, row[1:]) if x != ""]
            joints.append({"stamp_ns": str(BASE_NS + int(row[0])), "name": [n for n, _ in present],
                           "position": [x for _, x in present]})
    cam = yaml.safe_load(open(camera_info))
    camera = {"width": cam["image_width"], "height": cam["image_height"],
              "distortion_model": cam["distortion_model"],
              "d": cam["distortion_coefficients"]["data"], "k": cam["camera_matrix"]["data"]}
    raw, compressed = encodings()
    json.dump({"receive_delay_ns": RECEIVE_DELAY_NS, "frames": frames, "camera": camera,
               "joints": joints, "encodings": raw, "compressed": compressed}, open(out, "w"))


if __name__ == "__main__":
    main(*sys.argv[1:4])
