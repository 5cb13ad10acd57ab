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
  double best = radius;
  constexpr int kSamples = 9;
  for (int i = 0; i < kSamples; ++i) {
    const double s = radius * 0.95 * (2.0 * i / (kSamples - 1) - 1);
    const double h = HeightAt(x + s * dx, y + s * dy);
    if (h > 0) best = std::max(best, h + std::sqrt(radius * radius - s * s));
  }
  return best;
}

}  // namespace optikin::sim
