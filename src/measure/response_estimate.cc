// The response from the tags' edges (response_estimate.h).
//
// Each tag edge seen in a frame is fitted pixel by pixel, through each curve tried: a straight
// step (offset, angle and a bend, for the fisheye) between a black and a white level in linear
// light, blurred by a Gaussian and integrated over the square pixel, taken through the curve to
// code values. The right curve explains the edge pixels' code values: the step's light is
// point-symmetric, and only the right curve maps the code values back onto that shape. The
// summed robust cost over the edges against the exponent has its least at the fitted gamma.
#include "optikin/measure/response_estimate.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <opencv2/core.hpp>
#include <set>
#include <vector>

#include "common.h"
#include "tags.h"

namespace optikin::measure {

namespace {

constexpr double kMinCellPx = 1.75;  // a cell must hold the blur and a pixel beyond it
constexpr double kMaxHalfPx = 3.5;   // pixels at most this far either side of an edge
constexpr double kPlateauPx = 1.0;   // pixels this far from the corners' line give the levels
constexpr int kMinContrastDn = 30;   // black to white, code values
constexpr int kSaturatedDn = 250;    // a clipped white is not the light's shape
constexpr int kMinPixels = 40;       // an edge's pixels
constexpr double kDefaultGamma = 2.2;
constexpr int kMinEdges = 12, kMaxEdges = 48;
constexpr double kGammaGridLo = 0.4, kGammaGridHi = 3.7, kGammaGridStep = 0.3;  // tried
// What linear or gamma 2.2 may differ from the fitted exponent and still be taken, beyond
// 3 sigma: the scatter of the fitted exponent over the randomised worlds (docs/camera-formats.md).
constexpr double kToleranceGamma = 0.15;
// An exponent of its own only this much below the default's tolerance (a gamma 1.4-1.7 camera):
// a gamma 2.2 read of a gamma 1.8-3 camera biases corners little.
constexpr double kCustomGammaMargin = 0.3;
constexpr int kParams = 6;
constexpr double kCauchyDn = 6;      // residual scale of the robust loss [code values]
constexpr double kMinBlurPx = 0.05;  // the blur's sd fitted in [kMinBlurPx, 3] px

// One pixel about an edge: along it (t, scaled to [-1, 1] over the part used) and across it
// (s0: signed distance from the corners' line, px, positive towards the white border).
struct EdgePixel {
  float t, s0;
  std::uint8_t dn;
};

struct Edge {
  std::vector<EdgePixel> px;
  Vec2d normal = Vec2d::UnitX();  // in the image, towards the white border
  double black = 0, white = 255;  // median code values beyond kPlateauPx on either side
  int group = 0;                  // one tag in one frame
};

// The light fraction a square pixel sees of a step at signed distance s from its centre (along
// the step's normal (nx, ny)) blurred by a Gaussian of sd sigma: the pixel projected on the
// normal is a box of |nx| convolved with one of |ny|, and that with the blur. With `ds`, the
// derivative by s.
inline double PixelFraction(double s, double nx, double ny, double sigma, double* ds = nullptr) {
  const double a = std::max(std::abs(nx), std::abs(ny)), b = std::min(std::abs(nx), std::abs(ny));
  const double k = 1 / (sigma * std::sqrt(2.0));
  auto Phi = [&](double x) { return 0.5 * std::erfc(-x * k); };
  auto phi = [&](double x) {
    const double z = x / sigma;
    return std::exp(-0.5 * z * z) / std::sqrt(2 * M_PI);
  };
  // G' = Phi and H' = G: the blurred step integrated once and twice.
  auto G = [&](double x) { return x * Phi(x) + sigma * phi(x); };
  auto H = [&](double x) {
    return 0.5 * (x * x + sigma * sigma) * Phi(x) + 0.5 * x * sigma * phi(x);
  };
  if (b < 1e-3) {
    if (ds) *ds = (Phi(s + 0.5 * a) - Phi(s - 0.5 * a)) / a;
    return (G(s + 0.5 * a) - G(s - 0.5 * a)) / a;
  }
  const double p = 0.5 * (a + b), m = 0.5 * (a - b);
  if (ds) *ds = (G(s + p) - G(s + m) - G(s - m) + G(s - p)) / (a * b);
  return (H(s + p) - H(s + m) - H(s - m) + H(s - p)) / (a * b);
}

// An edge's model for a response: the line's offset, angle and bend, the blur (log sd), and the
// linear black and white levels; code values predicted as 255 * FromLinear(light).
struct EdgeModel {
  std::array<double, kParams> p{};  // c, theta, bend, log sigma, black, white
  double nx = 1, ny = 0;            // the edge's normal in the image

  // The prediction and, with `grad`, its derivatives by the six parameters.
  double Predict(const EdgePixel& e, const camera::Response& r,
                 std::array<double, kParams>* grad = nullptr) const {
    const double sigma = std::exp(p[3]);
    const double s = e.s0 - p[0] - p[1] * e.t - p[2] * e.t * e.t;
    double dfrac_ds = 0;
    const double frac = PixelFraction(s, nx, ny, sigma, grad ? &dfrac_ds : nullptr);
    const double light = p[4] + (p[5] - p[4]) * frac;
    if (!grad) return 255.0 * r.FromLinear(std::clamp(light, 0.0, 1.0));
    grad->fill(0);
    if (!(light > 0 && light < 1)) return 255.0 * r.FromLinear(std::clamp(light, 0.0, 1.0));
    const double h = 1e-6, lo = std::max(light - h, 0.0);
    const double dpred_dlight =
        255.0 * (r.FromLinear(light + h) - r.FromLinear(lo)) / (light + h - lo);
    const double dlog = 1e-4;
    const double dfrac_dlog = (PixelFraction(s, nx, ny, sigma * std::exp(dlog)) - frac) / dlog;
    (*grad)[0] = -dpred_dlight * (p[5] - p[4]) * dfrac_ds;
    (*grad)[1] = (*grad)[0] * e.t;
    (*grad)[2] = (*grad)[0] * e.t * e.t;
    (*grad)[3] = dpred_dlight * (p[5] - p[4]) * dfrac_dlog;
    (*grad)[4] = dpred_dlight * (1 - frac);
    (*grad)[5] = dpred_dlight * frac;
    return 255.0 * r.FromLinear(light);
  }

  // Cauchy's robust cost: a pixel of a neighbouring cell or a speck is not misfit of the curve.
  static double Rho(double res) {
    return kCauchyDn * kCauchyDn * std::log1p(std::pow(res / kCauchyDn, 2));
  }
  double Cost(const Edge& edge, const camera::Response& r) const {
    double c = 0;
    for (const EdgePixel& e : edge.px) c += Rho(e.dn - Predict(e, r));
    return c;
  }
};

// Levenberg-Marquardt from `m`, iteratively reweighted for the robust cost; returns the cost at
// the end.
double FitEdgeModel(const Edge& edge, const camera::Response& r, EdgeModel* m) {
  const std::size_t n = edge.px.size();
  Eigen::MatrixXd J(n, kParams);
  Eigen::VectorXd res(n);
  double lambda = 1e-3;
  double cost = m->Cost(edge, r);
  std::array<double, kParams> grad;
  for (int it = 0; it < 40; ++it) {
    for (std::size_t i = 0; i < n; ++i) {
      const double e = edge.px[i].dn - m->Predict(edge.px[i], r, &grad);
      const double w = 1 / std::sqrt(1 + std::pow(e / kCauchyDn, 2));
      res[long(i)] = w * e;
      for (int k = 0; k < kParams; ++k) J(long(i), k) = w * grad[std::size_t(k)];
    }
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * res;
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::MatrixXd Al = A;
      for (int k = 0; k < kParams; ++k) Al(k, k) += lambda * (A(k, k) + 1e-9);
      const Eigen::VectorXd step = Al.ldlt().solve(g);
      EdgeModel trial = *m;
      for (int k = 0; k < kParams; ++k) trial.p[std::size_t(k)] += step[k];
      trial.p[3] = std::clamp(trial.p[3], std::log(kMinBlurPx), std::log(3.0));
      trial.p[4] = std::clamp(trial.p[4], 1e-4, 1.0);
      trial.p[5] = std::clamp(trial.p[5], trial.p[4] + 1e-3, 1.0);
      const double c = trial.Cost(edge, r);
      if (c < cost) {
        const bool small = cost - c < 1e-7 * cost;
        *m = trial;
        cost = c;
        lambda = std::max(1e-7, lambda * 0.3);
        improved = true;
        if (small) return cost;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return cost;
}

camera::Response Gamma(double g) {
  camera::Response r;
  r.curve = camera::Response::Curve::kGamma;
  r.gamma = g;
  return r;
}

}  // namespace

struct ResponseEstimator::Impl {
  const camera::Camera cam;
  const Linearizer lin;  // the detector's: finding tags does not need the right curve
  TagMeasurer tags;
  std::vector<Edge> edges;
  int frames = 0, sightings = 0;
  cv::Mat green;

  static TagOptions DetectorOptions() {
    TagOptions o;
    o.full_frame_decimate = 1;
    return o;
  }

  Impl(const kinematics::RoverModel& rover, const camera::Camera& c)
      : cam(c), lin(camera::Response{}), tags(rover, cam, DetectorOptions(), lin) {}

  // The pixels about the four edges of a tag with corners q (image pixels, libapriltag's
  // order: the black square's outline): the middle 60% of each edge, as far across it as its
  // black border cell and white border cell reach.
  void AddTag(const std::array<Vec2d, 4>& q, int group) {
    const Vec2d centre = 0.25 * (q[0] + q[1] + q[2] + q[3]);
    for (int k = 0; k < 4; ++k) {
      const Vec2d a = q[std::size_t(k)], b = q[std::size_t((k + 1) % 4)];
      const Vec2d d = b - a;
      const double len = d.norm();
      // The cells across this edge, from the two edges beside it (the black square is 8 cells
      // a side; a foreshortened tag's cells are narrower one way).
      const double cell = std::min((a - q[std::size_t((k + 3) % 4)]).norm(),
                                   (b - q[std::size_t((k + 2) % 4)]).norm()) /
                          8;
      if (cell < kMinCellPx) continue;
      const double half = std::min(kMaxHalfPx, cell - 1.0);
      const Vec2d u = d / len;
      Vec2d n(u.y(), -u.x());
      if (n.dot(0.5 * (a + b) - centre) < 0) n = -n;  // towards the white border
      const Vec2d mid = 0.5 * (a + b);
      const double along = 0.3 * len;
      Edge edge;
      edge.group = group;
      edge.normal = n;
      int lo = 255, hi = 0, zeros = 0;
      const double reach = along + half + 1;
      const int x0 = std::max(0, int(std::floor(mid.x() - reach)));
      const int x1 = std::min(green.cols - 1, int(std::ceil(mid.x() + reach)));
      const int y0 = std::max(0, int(std::floor(mid.y() - reach)));
      const int y1 = std::min(green.rows - 1, int(std::ceil(mid.y() + reach)));
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const Vec2d r = Vec2d(x, y) - mid;
          const double t = r.dot(u), s0 = r.dot(n);
          if (std::abs(t) > along || std::abs(s0) > half) continue;
          const std::uint8_t v = green.at<std::uint8_t>(y, x);
          if (v == 0) {  // outside the lens, or the black clipped: not the light's shape
            ++zeros;
            continue;
          }
          edge.px.push_back({float(t / along), float(s0), v});
          lo = std::min(lo, int(v));
          hi = std::max(hi, int(v));
        }
      }
      if (int(edge.px.size()) < kMinPixels || hi >= kSaturatedDn || hi - lo < kMinContrastDn ||
          zeros > int(edge.px.size()) / 50)
        continue;
      std::vector<int> dark, bright;
      for (const EdgePixel& e : edge.px) {
        if (e.s0 < -kPlateauPx) dark.push_back(e.dn);
        if (e.s0 > kPlateauPx) bright.push_back(e.dn);
      }
      if (dark.size() < 8 || bright.size() < 8) continue;
      std::nth_element(dark.begin(), dark.begin() + long(dark.size() / 2), dark.end());
      std::nth_element(bright.begin(), bright.begin() + long(bright.size() / 2), bright.end());
      edge.black = dark[dark.size() / 2];
      edge.white = bright[bright.size() / 2];
      if (edge.white - edge.black < kMinContrastDn) continue;
      edges.push_back(std::move(edge));
    }
  }

  int Add(const Image& rgb_in) {
    if (rgb_in.width != cam.width() || rgb_in.height != cam.height() ||
        rgb_in.rgb.size() != std::size_t(rgb_in.width) * rgb_in.height * 3)
      return 0;
    const cv::Mat rgb(rgb_in.height, rgb_in.width, CV_8UC3,
                      const_cast<std::uint8_t*>(rgb_in.rgb.data()));
    FrameMeasurements fm;
    tags.DetectFullFrame(rgb, &fm);
    std::map<std::string, std::array<Vec2d, 4>> corners;
    std::map<std::string, int> seen;
    for (const Measurement& m : fm.measurements) {
      if (m.type != MeasurementType::kTagCorner) continue;
      const std::size_t colon = m.id.find(':');
      if (colon == std::string::npos) continue;
      const std::string tag = m.id.substr(0, colon);
      const int k = std::stoi(m.id.substr(colon + 1));
      if (k < 0 || k > 3) continue;
      corners[tag][std::size_t(k)] = m.pixel;
      ++seen[tag];
    }
    cv::extractChannel(rgb, green, 1);
    int used = 0;
    for (const auto& [tag, q] : corners) {
      if (seen[tag] != 4) continue;
      const std::size_t before = edges.size();
      AddTag(q, sightings);
      if (edges.size() > before) {
        ++used;
        ++sightings;
      }
    }
    if (used) ++frames;
    return used;
  }

  // Each edge fitted through `r`, from its line and blur in `start` and its levels read
  // through `r`; the summed cost.
  double Total(const std::vector<Edge>& used, const camera::Response& r,
               const std::vector<EdgeModel>& start) const {
    double total = 0;
    for (std::size_t i = 0; i < used.size(); ++i) {
      EdgeModel m = start[i];
      m.p[4] = std::max(1e-4, r.ToLinear(used[i].black / 255.0));
      m.p[5] = std::max(m.p[4] + 1e-3, r.ToLinear(used[i].white / 255.0));
      total += FitEdgeModel(used[i], r, &m);
    }
    return total;
  }

  ResponseEstimate Estimate() const {
    ResponseEstimate e;
    e.frames = frames;
    e.tags = sightings;
    char buf[320];
    // At most kMaxEdges, spread evenly over those collected (frames, tags, sides).
    std::vector<Edge> used;
    for (std::size_t k = 0; k < std::min(edges.size(), std::size_t(kMaxEdges)); ++k)
      used.push_back(edges[(k * edges.size()) / std::min(edges.size(), std::size_t(kMaxEdges))]);
    e.edges = int(used.size());
    std::set<int> groups;
    for (const Edge& edge : used) groups.insert(edge.group);
    if (used.size() < std::size_t(kMinEdges) || groups.size() < 3) {
      std::snprintf(buf, sizeof(buf),
                    "too few tag edges to tell (%zu edges of %d tags in %d frames; tags of at "
                    "least %.0f px a side are needed): keeping gamma 2.2",
                    used.size(), sightings, frames, 8 * kMinCellPx);
      e.summary = buf;
      return e;
    }
    // Each edge's line and blur, fitted through the default curve, start every other fit.
    std::vector<EdgeModel> start(used.size());
    std::size_t pixels = 0;
    for (std::size_t i = 0; i < used.size(); ++i) {
      EdgeModel& m = start[i];
      m.p = {0, 0, 0, std::log(0.3), 0, 1};
      m.nx = used[i].normal.x();
      m.ny = used[i].normal.y();
      const camera::Response def = Gamma(kDefaultGamma);
      m.p[4] = std::max(1e-4, def.ToLinear(used[i].black / 255.0));
      m.p[5] = std::max(m.p[4] + 1e-3, def.ToLinear(used[i].white / 255.0));
      FitEdgeModel(used[i], def, &m);
      pixels += used[i].px.size();
    }
    // The cost against the exponent on a grid, then a parabola through the least and its
    // neighbours.
    std::vector<double> gs, cost;
    for (double g = kGammaGridLo; g <= kGammaGridHi + 1e-9; g += kGammaGridStep) {
      gs.push_back(g);
      cost.push_back(Total(used, Gamma(g), start));
    }
    const std::size_t i = std::size_t(std::min_element(cost.begin(), cost.end()) - cost.begin());
    double root = gs[i];
    e.ok = true;
    e.gamma_sigma = NAN;
    if (i > 0 && i + 1 < gs.size()) {
      const double den = cost[i - 1] - 2 * cost[i] + cost[i + 1];
      root = gs[i] + 0.5 * kGammaGridStep * (cost[i - 1] - cost[i + 1]) / den;
      const double curvature = den / (kGammaGridStep * kGammaGridStep);  // d2 cost / d gamma2
      const double cost_min = std::min(cost[i], Total(used, Gamma(root), start));
      const double dof = double(pixels) - kParams * double(used.size());
      const double var = cost_min / std::max(1.0, dof);  // per pixel [DN^2]
      e.gamma_sigma = std::sqrt(2 * var / curvature);
    }
    e.gamma = root;
    e.pixels = int(pixels);
    const double tol = 3 * (std::isfinite(e.gamma_sigma) ? e.gamma_sigma : 0) + kToleranceGamma;
    std::string why;
    if (root <= 1 + tol) {  // nothing darkens mid-tones below linear: a linear sensor
      e.response.curve = camera::Response::Curve::kLinear;
      why = "linear";
    } else if (root >= kDefaultGamma - tol - kCustomGammaMargin) {
      // Gamma-encoded. Above ~2 the edges' cost is flat and the renderer's sub-pixel samples
      // alone move the fitted exponent by 0.1-0.6 (docs/camera-formats.md): they do not tell
      // sRGB from a plain gamma of 2.2-2.6. sRGB is what most cameras' pipelines encode, and on
      // the randomised worlds a gamma camera read as sRGB fared better than an sRGB one read
      // as gamma 2.2 (world 16: its knuckle-only front axle lost at 2.1-2.2, kept at 2.3-2.4
      // and sRGB).
      e.response.curve = camera::Response::Curve::kSrgb;
      why = "srgb (gamma-encoded; the edges do not tell sRGB from a gamma of 2.2-2.6)";
    } else {
      e.response = Gamma(std::round(root * 100) / 100);
      why = camera::ResponseName(e.response);
    }
    char fitted[64];
    if (std::isfinite(e.gamma_sigma))
      std::snprintf(fitted, sizeof(fitted), "gamma %.2f +- %.2f", root, e.gamma_sigma);
    else  // the least at an end of the grid
      std::snprintf(fitted, sizeof(fitted), "gamma %s %.2f", i == 0 ? "at most" : "at least",
                    i == 0 ? root + 0.5 * kGammaGridStep : root - 0.5 * kGammaGridStep);
    std::snprintf(buf, sizeof(buf), "%zu edges of %d tags in %d frames fit %s: using %s",
                  used.size(), sightings, frames, fitted, why.c_str());
    e.summary = buf;
    return e;
  }
};

ResponseEstimator::ResponseEstimator(const kinematics::RoverModel& rover,
                                     const camera::Camera& camera)
    : impl_(std::make_unique<Impl>(rover, camera)) {}

ResponseEstimator::~ResponseEstimator() = default;

int ResponseEstimator::Add(const Image& rgb) { return impl_->Add(rgb); }

bool ResponseEstimator::Enough() const {
  return impl_->edges.size() >= std::size_t(2 * kMaxEdges) && impl_->frames >= 4;
}

ResponseEstimate ResponseEstimator::Estimate() const { return impl_->Estimate(); }

}  // namespace optikin::measure
