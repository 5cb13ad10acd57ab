#include "optikin/sim/random_world.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <stdexcept>

#include "optikin/camera/kannala_brandt.h"
#include "optikin/kinematics/tag_family.h"

namespace optikin::sim {

using kinematics::Box;
using kinematics::Joint;
using kinematics::JointType;
using kinematics::Link;
using kinematics::Rigid3d;

namespace {

class Draw {
 public:
  explicit Draw(std::uint64_t seed) : rng_(seed * 0x9E3779B97F4A7C15ull + 0x243F6A8885A308D3ull) {}
  double U(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  int I(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  bool P(double p) { return U(0, 1) < p; }
  // One of the weights' indices, with probability proportional to its weight.
  int Pick(std::initializer_list<double> weights) {
    std::discrete_distribution<int> d(weights);
    return d(rng_);
  }

 private:
  std::mt19937_64 rng_;
};

Rigid3d At(double x, double y, double z, double yaw = 0) {
  Rigid3d p;
  p.t = Vec3d(x, y, z);
  p.R = kinematics::RotationAboutAxis(Vec3d::UnitZ(), yaw);
  return p;
}

Joint MakeJoint(const std::string& name, JointType type, const std::string& parent,
                const std::string& child, const Rigid3d& origin, const Vec3d& axis, double lo,
                double hi) {
  Joint j;
  j.name = name;
  j.type = type;
  j.parent = parent;
  j.child = child;
  j.parent_from_joint = origin;
  j.axis = axis;
  j.lower = lo;
  j.upper = hi;
  return j;
}

// What the layout draws, per axle; one word each for the layout line.
struct AxleLayout {
  int axle_tags = 0;         // tags on the axle beam: 0, 1 or 2
  bool axle_colour = false;  // a colour marker pair at the beam's ends
  int steer = 0;             // 0: colour pair on the linkage, 1: tags on the linkage, 2: knuckles
  bool plates = true;        // tags on white plates (else printed straight on the part)
};

class RoverBuilder {
 public:
  // `f` draws the tag family and what depends on it alone, so the rest of a seed's world is the
  // same whichever family it draws.
  RoverBuilder(Draw& d, Draw& f, std::uint64_t seed) : d_(d), f_(f) {
    r_.name = "random_" + std::to_string(seed);
    r_.links.push_back({});
    r_.links[0].name = "mount";
    r_.links[0].boxes.push_back({At(0, 0, -0.22), Vec3d(0.24, 0.26, 0.08), {0.55, 0.55, 0.52}});
    axle_y_ = d_.U(0.26, 0.34);
    axle_z_ = d_.U(-0.28, -0.22);
    wheel_x_ = d_.U(0.26, 0.34);
    radius_ = d_.U(0.085, 0.135);
    width_ = d_.U(0.06, 0.10);
    grousers_ = d_.P(0.2) ? 0 : d_.I(8, 24);
    tread_scale_ = d_.U(0.004, 0.014);
    marker_length_ = d_.U(0.02, 0.05);
    // A patch, or a stripe across the whole tread.
    marker_width_ = d_.P(0.3) ? width_ : d_.U(0.5, 0.9) * width_;
    tag_size_ = d_.U(0.04, 0.075);
    // One family for the rover, as a team prints its tags: libapriltag's recommended
    // tagStandard41h12 and the classic tag36h11 most often. Every family is printed as wide as
    // a tag36h11 of size tag_size_ (the plates and the arms fit that), so its border square,
    // the tag's `size`, is a share of that.
    static const char* kFamilies[] = {"tag36h11",       "tagStandard41h12", "tag25h9",
                                      "tag16h5",        "tagStandard52h13", "tagCircle21h7",
                                      "tagCircle49h12", "tagCustom48h12",   "tag36h10"};
    family_ = kinematics::FindTagFamily(
        kFamilies[f_.Pick({0.35, 0.25, 0.08, 0.05, 0.06, 0.05, 0.05, 0.06, 0.05})]);
  }

  double ground_z() const { return axle_z_ - radius_; }  // the wheels on the ground at rest
  std::string layout;

  void Axle(const std::string& side) {  // "front" or "rear"
    const double sy = side == "front" ? 1 : -1;
    AxleLayout a;
    // Every axle shows its roll and height somewhere: on itself, or through its knuckles.
    a.steer = d_.Pick({0.3, 0.3, 0.4});
    const int kind = a.steer == 2 ? d_.Pick({0.35, 0.2, 0.15, 0.3}) : d_.Pick({0.5, 0.25, 0.25});
    a.axle_tags = kind == 0 ? 2 : kind == 1 ? 1 : 0;
    a.axle_colour = kind == 1 || kind == 2;
    a.plates = d_.P(0.6);
    const std::string slide = side + "_axle_slide", axle = side + "_axle";
    const std::string steer_link = side + "_steer_link";
    AddLink(slide);
    AddLink(axle);
    Link& beam = LinkNamed(axle);
    beam.boxes.push_back({At(0, 0, 0), Vec3d(2 * wheel_x_ - 0.04, 0.04, 0.03), Grey()});
    const double top = 0.015;
    // Tags along the beam, clear of the knuckles' sweep and of each other.
    std::vector<double> xs;
    if (a.axle_tags == 2) {
      const double x = d_.U(0.6 * tag_size_ + 0.01, wheel_x_ - 0.16);
      xs = {-x, x + d_.U(-0.01, 0.01)};
    } else if (a.axle_tags == 1) {
      xs = {d_.U(-0.05, 0.05)};
    }
    for (const double x : xs) AddTag(axle, Vec3d(x, 0, top), a.plates, d_.U(-kPi, kPi));
    if (a.axle_colour) {
      const double x = wheel_x_ - d_.U(0.05, 0.08), rad = d_.U(0.009, 0.014);
      const auto rgb = Colour();
      for (const double sx : {-1.0, 1.0})
        beam.colour_markers.push_back(
            {std::string(1, side[0]) + "_axle_" + (sx < 0 ? "left" : "right"),
             Vec3d(sx * x, 0, top + 0.001), Vec3d::UnitZ(), rad, rgb});
    }
    AddLink(steer_link);
    // The linkage's arm clear of the beam's plates.
    const double arm_y = sy * std::max(d_.U(0.06, 0.08), 1.5 * tag_size_ + 0.015);
    if (a.steer != 2) {
      const double arm_w = a.steer == 1 ? tag_size_ * (a.plates ? 1.5 : 1.25) : 0.02;
      LinkNamed(steer_link)
          .boxes.push_back({At(0, arm_y, 0.005), Vec3d(0.30, arm_w, 0.015), Grey()});
      if (a.steer == 0) {
        const double x = d_.U(0.08, 0.12), rad = d_.U(0.008, 0.012);
        const auto rgb = Colour();
        for (const double sx : {-1.0, 1.0})
          LinkNamed(steer_link)
              .colour_markers.push_back(
                  {std::string(1, side[0]) + "_steer_" + (sx < 0 ? "left" : "right"),
                   Vec3d(sx * x, arm_y, 0.0135), Vec3d::UnitZ(), rad, rgb});
      } else {
        const int n = d_.I(1, 2);
        for (int i = 0; i < n; ++i) {
          const double x = n == 1 ? d_.U(-0.04, 0.04) : (i == 0 ? -1 : 1) * d_.U(0.07, 0.1);
          AddTag(steer_link, Vec3d(x, arm_y, 0.0125), a.plates, d_.U(-kPi, kPi));
        }
      }
    }
    // Joints: height along the mount's z, roll about the axle's y, the linkage about its z, the
    // knuckles by Ackermann geometry about the rover's middle.
    const double roll_lim = 0.35, steer_lim = 0.6;
    r_.joints.push_back(MakeJoint(side + "_axle_height", JointType::kPrismatic, "mount", slide,
                                  At(0, sy * axle_y_, axle_z_), Vec3d::UnitZ(), -0.06, 0.06));
    r_.joints.push_back(MakeJoint(side + "_axle_roll", JointType::kRevolute, slide, axle, Rigid3d(),
                                  Vec3d::UnitY(), -roll_lim, roll_lim));
    r_.joints.push_back(MakeJoint(side + "_steer", JointType::kRevolute, axle, steer_link,
                                  Rigid3d(), Vec3d::UnitZ(), -steer_lim, steer_lim));
    for (const char* lr : {"l", "r"}) {
      const double sx = lr[0] == 'l' ? -1 : 1;
      const std::string wheel = std::string("wheel_") + side[0] + lr;
      const std::string knuckle = wheel + "_knuckle";
      AddLink(knuckle);
      if (a.steer == 2) {
        // A steering arm inboard of the wheel, raised above the beam, towards the rover's middle.
        const Vec3d c(-sx * (0.5 * width_ + 0.012 + 0.5 * tag_size_),
                      -sy * (0.5 * tag_size_ + 0.03), 0.035);
        LinkNamed(knuckle).boxes.push_back(
            {At(c[0], c[1], c[2] - 0.01), Vec3d(tag_size_ + 0.02, tag_size_ + 0.02, 0.02), Grey()});
        AddTag(knuckle, c, a.plates, d_.U(-kPi, kPi));
      }
      AddLink(wheel);
      Link& w = LinkNamed(wheel);
      w.wheel = kinematics::WheelCylinder{radius_, width_, grousers_, tread_scale_};
      w.correction_markers.push_back({d_.U(-kPi, kPi), marker_length_, marker_width_});
      Joint k = MakeJoint(wheel + "_steer", JointType::kRevolute, axle, knuckle,
                          At(sx * wheel_x_, 0, 0), Vec3d::UnitZ(), -0.9, 0.9);
      k.ackermann = kinematics::AckermannMimic{side + "_steer", -sy * axle_y_, sx * wheel_x_};
      r_.joints.push_back(k);
    }
    for (const char* lr : {"l", "r"}) {
      const std::string wheel = std::string("wheel_") + side[0] + lr;
      Joint j = MakeJoint(wheel, JointType::kRevolute, wheel + "_knuckle", wheel, Rigid3d(),
                          -Vec3d::UnitX(), -HUGE_VAL, HUGE_VAL);
      r_.joints.push_back(j);
    }
    static const char* kSteer[] = {"linkage colour pair", "linkage tags", "knuckle tags"};
    layout += side + ": " + std::to_string(a.axle_tags) + " axle tag(s)" +
              (a.axle_colour ? " + colour pair" : "") + ", steering by " + kSteer[a.steer] +
              (a.plates ? ", plates" : ", no plates") + "; ";
  }

  kinematics::RoverModel Finish() {
    r_.state_names = {"front_axle_roll", "front_axle_height", "rear_axle_roll", "rear_axle_height",
                      "front_steer",     "rear_steer",        "wheel_fl",       "wheel_fr",
                      "wheel_rl",        "wheel_rr"};
    const std::string bad = r_.Finalize();
    if (!bad.empty()) throw std::logic_error("random world: " + bad);
    layout += "wheels r " + std::to_string(int(std::lround(radius_ * 1000))) + " mm, w " +
              std::to_string(int(std::lround(width_ * 1000))) + " mm, " +
              std::to_string(grousers_) + " grousers, marker " +
              std::to_string(int(std::lround(marker_length_ * 1000))) + " x " +
              std::to_string(int(std::lround(marker_width_ * 1000))) + " mm; tags " +
              family_->name + " " + std::to_string(int(std::lround(TagSize() * 1000))) +
              " mm (printed " + std::to_string(int(std::lround(1.25 * tag_size_ * 1000))) + " mm)";
    return r_;
  }

 private:
  Link& LinkNamed(const std::string& name) {
    for (Link& l : r_.links)
      if (l.name == name) return l;
    throw std::logic_error("random world: no link " + name);
  }
  void AddLink(const std::string& name) {
    r_.links.push_back({});
    r_.links.back().name = name;
  }
  std::array<double, 3> Grey() {
    const double g = d_.U(0.25, 0.45);
    return {g, g, g * d_.U(0.95, 1.08)};
  }
  std::array<double, 3> Colour() {
    // A saturated hue, away from the greys of the beams and the ground.
    const double h = d_.U(0, 6);
    const int i = int(h) % 6;
    const double f = h - std::floor(h), hi = 0.9, lo = 0.1;
    const double up = lo + f * (hi - lo), down = hi - f * (hi - lo);
    switch (i) {
      case 0:
        return {hi, up, lo};
      case 1:
        return {down, hi, lo};
      case 2:
        return {lo, hi, up};
      case 3:
        return {lo, down, hi};
      case 4:
        return {up, lo, hi};
      default:
        return {hi, lo, down};
    }
  }
  void AddTag(const std::string& link, const Vec3d& p, bool plate, double yaw) {
    kinematics::AprilTagMarker t;
    t.family = family_->name;
    int raw = 0;
    do {
      raw = d_.I(0, 586);  // (tag36h11's ids: the draws the same for every family)
    } while (!raw_ids_.insert(raw).second);
    t.id = raw % family_->num_codes;
    while (!ids_.insert(t.id).second) t.id = f_.I(0, family_->num_codes - 1);
    t.size = TagSize();
    t.link_from_tag = At(p[0], p[1], p[2] + (plate ? 0.0065 : 0.0005), yaw);
    Link& l = LinkNamed(link);
    if (plate) {
      const double s = tag_size_ * 1.5;
      l.boxes.push_back({At(p[0], p[1], p[2] + 0.003, yaw), Vec3d(s, s, 0.006), {1, 1, 1}});
    }
    l.tags.push_back(t);
  }

  // The border square's side [m] of a tag printed as wide as a tag36h11 of size tag_size_.
  double TagSize() const { return kinematics::TagSizeForPrinted(*family_, 1.25 * tag_size_); }

  Draw& d_;
  Draw& f_;
  const kinematics::TagFamilyLayout* family_ = nullptr;
  kinematics::RoverModel r_;
  std::set<int> raw_ids_, ids_;
  double axle_y_, axle_z_, wheel_x_, radius_, width_, tread_scale_, marker_length_, marker_width_,
      tag_size_;
  int grousers_;
};

}  // namespace

RandomWorld MakeRandomWorld(std::uint64_t seed, const RenderOptions& base) {
  Draw d(seed), family_draw(seed ^ 0x5DEECE66Dull);
  RandomWorld w;
  RoverBuilder b(d, family_draw, seed);
  b.Axle("front");
  b.Axle("rear");
  w.rover = b.Finish();
  // The camera on its mast, looking down, mounted a little off true.
  const Vec3d tilt(d.U(-0.03, 0.03), d.U(-0.03, 0.03), d.U(-kPi, kPi) * 0.02);
  w.rover.cam_from_mount.R = kinematics::RotationAboutAxis(Vec3d::UnitZ(), tilt[2]) *
                             kinematics::RotationAboutAxis(Vec3d::UnitY(), tilt[1]) *
                             kinematics::RotationAboutAxis(Vec3d::UnitX(), kPi + tilt[0]);
  w.rover.cam_from_mount.t = Vec3d(d.U(-0.01, 0.01), d.U(-0.01, 0.01), d.U(-0.01, 0.01));

  // A Kannala-Brandt fisheye of its own: size, focal length (the image circle's share of the
  // sensor), principal point off centre, lens coefficients.
  static const int kSizes[][2] = {{1280, 1024}, {1024, 768}, {800, 600}, {1440, 1080}, {960, 720}};
  const auto& size = kSizes[d.I(0, 4)];
  const double scale = size[1] / 1024.0;
  camera::KannalaBrandt::Params p;
  const double f = d.U(270, 320) * scale;
  p << f * d.U(0.995, 1.005), f, 0.5 * size[0] - 0.5 + d.U(-0.03, 0.03) * size[0],
      0.5 * size[1] - 0.5 + d.U(-0.03, 0.03) * size[1], d.U(-0.01, 0.05), d.U(-0.012, 0.004),
      d.U(-0.002, 0.002), d.U(-4e-4, 4e-4);
  w.camera = camera::Camera(camera::KannalaBrandt(p), size[0], size[1], "random_fisheye");
  camera::Response resp;
  resp.specified = true;
  switch (d.Pick({0.3, 0.3, 0.4})) {
    case 0:
      resp.curve = camera::Response::Curve::kLinear;
      break;
    case 1:
      resp.curve = camera::Response::Curve::kSrgb;
      break;
    default:
      resp.curve = camera::Response::Curve::kGamma;
      resp.gamma = std::round(d.U(1.8, 2.4) * 100) / 100;
  }
  w.camera.set_response(resp);

  w.render = base;
  const double elevation = d.U(DegToRad(25), DegToRad(80)), azimuth = d.U(-kPi, kPi);
  w.render.sun_in_mount = Vec3d(std::cos(elevation) * std::cos(azimuth),
                                std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  w.render.sun_intensity = d.U(0.6, 1.0);
  w.render.ambient = d.U(0.15, 0.35);
  w.render.lens_fov_deg = d.U(175, 200);
  w.render.noise_sigma = d.U(1.0, 2.5);
  w.render.ground_z = b.ground_z();
  w.render.seed = seed * 2654435761ull + 11;

  w.fps = d.I(5, 20);
  w.mean_speed = d.U(0.1, 0.35);
  for (const std::string& s : w.rover.state_names)
    if (s.rfind("wheel_", 0) == 0) w.wheel_start[s] = d.U(0, 2 * kPi);
  w.layout = b.layout;
  return w;
}

}  // namespace optikin::sim
