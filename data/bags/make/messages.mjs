// sensor_msgs messages in ROS 2's CDR, written with @foxglove/cdr (not optikin's reader).
import { CdrWriter, EncapsulationKind } from "@foxglove/cdr";

export const TYPES = {
  image: "sensor_msgs/msg/Image",
  compressed: "sensor_msgs/msg/CompressedImage",
  info: "sensor_msgs/msg/CameraInfo",
  joints: "sensor_msgs/msg/JointState",
};

// The schemas as rosbag2 records them (ros2msg text; optikin reads types by name).
export const DEFINITIONS = {
  [TYPES.image]:
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
  [TYPES.compressed]: "std_msgs/Header header\nstring format\nuint8[] data\n",
  [TYPES.info]:
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
  [TYPES.joints]:
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
};

function header(w, stampNs, frameId) {
  const ns = BigInt(stampNs);
  w.int32(Number(ns / 1000000000n));
  w.uint32(Number(ns % 1000000000n));
  w.string(frameId);
}

export function image(stampNs, e, bigEndianCdr = false) {
  const w = new CdrWriter({ kind: bigEndianCdr ? EncapsulationKind.CDR_BE : EncapsulationKind.CDR_LE });
  header(w, stampNs, "camera");
  w.uint32(e.height);
  w.uint32(e.width);
  w.string(e.encoding);
  w.uint8(e.big_endian);
  w.uint32(e.step);
  w.uint8Array(Buffer.from(e.data, "base64"), true);
  return w.data;
}

export function compressed(stampNs, format, bytes) {
  const w = new CdrWriter();
  header(w, stampNs, "camera");
  w.string(format);
  w.uint8Array(bytes, true);
  return w.data;
}

export function cameraInfo(stampNs, c) {
  const w = new CdrWriter();
  header(w, stampNs, "camera");
  w.uint32(c.height);
  w.uint32(c.width);
  w.string(c.distortion_model);
  w.float64Array(c.d, true);
  w.float64Array(c.k, false);
  w.float64Array([1, 0, 0, 0, 1, 0, 0, 0, 1], false);
  w.float64Array([c.k[0], 0, c.k[2], 0, 0, c.k[4], c.k[5], 0, 0, 0, 1, 0], false);
  w.uint32(0);
  w.uint32(0);
  w.uint32(0).uint32(0).uint32(0).uint32(0).uint8(0);  // roi
  return w.data;
}

export function jointState(stampNs, names, positions) {
  const w = new CdrWriter();
  header(w, stampNs, "");
  w.sequenceLength(names.length);
  for (const n of names) w.string(n);
  w.float64Array(positions, true);
  w.float64Array([], true);
  w.float64Array([], true);
  return w.data;
}
