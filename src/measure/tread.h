// A wheel's tread as seen in one frame, unrolled onto a grid on its cylinder: row i is the angle
// phi0 + i dphi in the wheel's zero frame (its joint frame at angle 0), column j the position
// across the tread. A wheel rotation is a pure shift along the rows, so translational
// Lucas-Kanade is exact there (it is not in the image, where the curved tread foreshortens and
// turns a window as it rotates), and a correction marker is an upright rectangle of known size.
// The correction markers (correction_markers.h) and the wheel flow (wheel_flow.h) both read it.
#pragma once

#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "common.h"
#include "occlusion.h"
#include "optikin/measure/options.h"

namespace optikin::measure {

// A wheel of the rover: a link with a tread cylinder, turned by a revolute joint.
struct TreadWheel {
  int link = -1;    // the wheel link
  int joint = -1;   // its joint
  int state = -1;   // its state index
  int parent = -1;  // the knuckle link
  kinematics::WheelCylinder cyl;
  std::vector<kinematics::CorrectionMarker> markers;
};

struct Unrolled {
  cv::Mat lin;                   // CV_32F linear intensity of each cell
  cv::Mat img;                   // CV_8U, the lighting divided out (for the flow)
  cv::Mat seen;                  // CV_8U, 255 where the cell faces the camera inside the image
  cv::Mat inner;                 // seen eroded by the flow's window (its whole window seen)
  std::vector<cv::Mat> pyramid;  // of img, with derivatives, for Lucas-Kanade
  double phi0 = 0;
  int seen_r0 = 0, seen_r1 = -1;  // the rows that can have seen cells
  bool valid = false;
};

class Treads {
 public:
  // Throws UnsupportedError for a wheel joint that does not turn about the wheel's x axis.
  // `rover`, `cam` and `lin` must outlive it.
  Treads(const kinematics::RoverModel& rover, const camera::Camera& cam,
         const TreadOptions& options, const Linearizer& lin);

  const std::vector<TreadWheel>& wheels() const { return wheels_; }
  // Wheel wi's grid steps: dphi [rad] along the rows, dx [m] across; fixed per wheel (from the
  // nominal pose) so that frames share one scale, about one image pixel per cell.
  const std::pair<double, double>& Step(std::size_t wi) const { return step_[wi]; }

  // The unrolled treads of this frame, one per wheel, at the link poses (mount frame).
  std::vector<Unrolled> UnrollAll(const cv::Mat& rgb,
                                  const std::vector<kinematics::Rigid3d>& poses) const;

  // The wheel's frame at angle zero (its joint frame) in the camera frame.
  kinematics::Rigid3d CamFromWheelZero(const std::vector<kinematics::Rigid3d>& poses,
                                       const TreadWheel& w) const;
  // The tread's point at material angle phi (from +z towards +y) and x across, in the wheel's
  // zero frame.
  static Vec3d TreadPoint(const TreadWheel& w, double phi, double x) {
    return Vec3d(x, w.cyl.radius * std::sin(phi), w.cyl.radius * std::cos(phi));
  }
  // Cosine between the tread's normal at (phi, x) and the line of sight.
  static double Facing(const kinematics::Rigid3d& cam_from_zero, const TreadWheel& w, double phi,
                       double x);
  // The grid's angle at a row and position across at a column of wheel wi.
  double Phi(const Unrolled& u, double row, std::size_t wi) const {
    return u.phi0 + row * step_[wi].first;
  }
  double X(const Unrolled& u, double col, std::size_t wi) const {
    return (col - 0.5 * (u.lin.cols - 1)) * step_[wi].second;
  }
  // +1 when turning the wheel joint raises phi (a rotation about -x), -1 about +x.
  double PhiSign(const TreadWheel& w) const;

  // Per row: the `quantile` of its seen cells (their mean for a negative quantile), then over
  // rows i +- half the mean (`mean`) or the median of those (rows with no seen cell left out).
  static std::vector<float> RowLevels(const Unrolled& u, double quantile, int half, bool mean);

 private:
  // Cells of the unrolled tread behind another part of the rover (a tag or box of any other
  // link, occlusion.h) are not seen: the flow would track the part, which does not turn with
  // the wheel, and a correction marker's area would be cut. Only parts whose bounding sphere
  // can cover the wheel's, not all inside its cylinder, and that hide some of a sparse sample
  // of it are tested, on every other row and column (each for its 2 x 2 block).
  void HideOccluded(const std::vector<Occluder>& occluders,
                    const kinematics::Rigid3d& cam_from_zero, std::size_t wi, Unrolled* u) const;
  Unrolled Unroll(const cv::Mat& rgb, const kinematics::Rigid3d& cam_from_zero,
                  std::size_t wi) const;

  const kinematics::RoverModel& rover_;
  const camera::Camera& cam_;
  const TreadOptions opt_;
  const Linearizer& lin_;
  std::vector<TreadWheel> wheels_;
  std::vector<std::pair<double, double>> step_;  // per wheel: dphi [rad], dx [m]
  std::vector<int> rows_;                        // per wheel: rows of its grid
};

}  // namespace optikin::measure
