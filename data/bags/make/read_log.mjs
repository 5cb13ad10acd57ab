// A log folder (docs/log-format.md) as the messages a rover would have recorded, in time order:
// each frame's image file as a CompressedImage (PNG or JPEG, bytes as they are) with a
// CameraInfo, each reference row as a JointState of the joints it has. Messages are made when
// asked for (data()), so a long log streams.
import { readFileSync } from "node:fs";
import * as msg from "./messages.mjs";

function csvRows(path) {
  return readFileSync(path, "utf8").split("\n").filter((l) => l.length > 0);
}

export function readLog(dir, cameraInfoYaml) {
  const camera = parseCameraInfo(readFileSync(cameraInfoYaml, "utf8"));
  const frames = csvRows(`${dir}/cam0/data.csv`).slice(1).map((l) => {
    const [t, file] = l.split(",");
    return { t: BigInt(t), file };
  });
  let joints = [];
  try {
    const rows = csvRows(`${dir}/reference/data.csv`);
    const names = rows[0].split(",").slice(1);
    joints = rows.slice(1).map((l) => {
      const cells = l.split(",");
      const present = names.map((n, k) => [n, cells[k + 1]]).filter(([, v]) => v !== undefined && v !== "");
      return { t: BigInt(cells[0]), name: present.map(([n]) => n), position: present.map(([, v]) => Number(v)) };
    });
  } catch {
    joints = [];
  }
  return {
    *events() {
      const all = [...frames.map((f) => ({ t: f.t, f })), ...joints.map((j) => ({ t: j.t, j }))];
      all.sort((a, b) => (a.t < b.t ? -1 : a.t > b.t ? 1 : a.f ? -1 : 1));
      for (const e of all) {
        if (e.f) {
          const format = e.f.file.toLowerCase().endsWith(".png") ? "png" : "jpeg";
          yield { t: e.t, topic: "/camera/camera_info", type: msg.TYPES.info, data: () => msg.cameraInfo(e.t, camera) };
          yield { t: e.t, topic: "/camera/image_raw/compressed", type: msg.TYPES.compressed,
            data: () => msg.compressed(e.t, format, readFileSync(`${dir}/cam0/data/${e.f.file}`)) };
        } else {
          yield { t: e.t, topic: "/joint_states", type: msg.TYPES.joints, data: () => msg.jointState(e.t, e.j.name, e.j.position) };
        }
      }
    },
  };
}

// The few keys of a ROS camera_info YAML (as `optikin camera convert --to ros` writes it).
function parseCameraInfo(text) {
  const num = (key) => Number(text.match(new RegExp(`^${key}:\\s*(\\S+)`, "m"))[1]);
  const list = (key) => {
    const m = text.match(new RegExp(`^${key}:[\\s\\S]*?data:\\s*\\[([^\\]]*)\\]`, "m"));
    return m[1].split(",").map((x) => Number(x));
  };
  return {
    width: num("image_width"),
    height: num("image_height"),
    distortion_model: text.match(/^distortion_model:\s*(\S+)/m)[1],
    d: list("distortion_coefficients"),
    k: list("camera_matrix"),
  };
}
