#include "terrain.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace optikin::sim {

Terrain::Terrain(std::vector<Rock> rocks) : rocks_(std::move(rocks)) {}

Terrain Terrain::AlongPath(const std::vector<GroundPose>& path, const std::vector<double>& tracks_x,
                           double scale, std::uint64_t seed) {
  std::vector<Rock> rocks;
  if (path.size() < 2 || !(scale > 0)) return Terrain(rocks);
  std::mt19937_64 rng(seed ^ 0x70C45ull);
  std::uniform_real_distribution<double> gap(0.4, 1.2), height(0.02, 0.07), radius(0.06, 0.15);
  std::normal_distribution<double> lateral(0, 0.02);
  for (double track : tracks_x) {
    double s = 0, next = gap(rng);
    for (std::size_t k = 1; k < path.size(); ++k) {
      s += std::hypot(path[k].x - path[k - 1].x, path[k].y - path[k - 1].y);
      if (s < next) continue;
      next = s + gap(rng);
      const double c = std::cos(path[k].heading), sn = std::sin(path[k].heading);
      const double xm = track + lateral(rng);  // mount frame, on the track
      Rock r;
      r.x = path[k].x + c * xm;  // world = Rz(heading) (xm, 0) + position
      r.y = path[k].y + sn * xm;
      r.height = scale * height(rng);
      r.radius = radius(rng);
      rocks.push_back(r);
    }
  }
  return Terrain(rocks);
}

double Terrain::HeightAt(double x, double y) const {
  double h = 0;
  for (const Rock& r : rocks_) {
    const double d = std::hypot(x - r.x, y - r.y);
    if (d < r.radius) h += r.height * 0.5 * (1 + std::cos(kPi * d / r.radius));
  }
  return h;
}

double Terrain::WheelCentreHeight(double x, double y, double dx, double dy, double radius) const {
  // Each point along the wheel's plane holds the centre at its height plus the wheel's circle
  // above it; the centre rests on the highest. A soft maximum (over 17 points, on a scale of
  // kSoft) keeps the result smooth as the contact passes from one point to the next, less its
  // value on flat ground, so that flat ground holds the centre exactly one radius up.
  constexpr int kSamples = 17;
  constexpr double kSoft = 0.002;  // [m]
  double sum = 0, flat = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double s = radius * 0.95 * (2.0 * i / (kSamples - 1) - 1);
    const double arc = std::sqrt(radius * radius - s * s) - radius;  // <= 0
    sum += std::exp((HeightAt(x + s * dx, y + s * dy) + arc) / kSoft);
    flat += std::exp(arc / kSoft);
  }
  return radius + kSoft * (std::log(sum) - std::log(flat));
}

}  // namespace optikin::sim
