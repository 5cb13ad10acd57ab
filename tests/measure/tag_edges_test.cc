// The tracked tags' edge fit (src/measure/tag_edges.h) on drawn images with known geometry: a
// straight anti-aliased edge is fitted to a hundredth of a pixel, lines cross where they
// should, and a drawn tag36h11 tag's corners are found from a prediction off by a third of a
// pixel, in libapriltag's corner order, with its contrast; a tag of another id, or a prediction
// a whole cell off, is refused.
#include "measure/tag_edges.h"

#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "measure/apriltag_families.h"
#include "optikin/kinematics/tag_family.h"
#include "optikin/measure/tag_cells.h"

namespace optikin::measure {
namespace {

// An n x n 8-bit image of `level(x, y)` (continuous coordinates, pixel centres at integers),
// each pixel the mean of 8 x 8 samples (a box filter, as a sensor's pixel area).
cv::Mat Draw(int n, const std::function<double(double, double)>& level) {
  cv::Mat im(n, n, CV_8U);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      double sum = 0;
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) sum += level(x - 0.5 + (i + 0.5) / 8, y - 0.5 + (j + 0.5) / 8);
      im.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(sum / 64);
    }
  return im;
}

TEST(TagEdges, AStraightEdgeIsFittedToAHundredthOfAPixel) {
  // Dark left of the line x = 20.3 + 0.05 (y - 20), bright right of it.
  const Vec2d normal = Vec2d(1, -0.05).normalized();
  const Vec2d on_line(20.3, 20);
  const cv::Mat im = Draw(
      40, [&](double x, double y) { return normal.dot(Vec2d(x, y) - on_line) > 0 ? 200.0 : 50.0; });
  EdgeLine line;
  ASSERT_TRUE(FitEdge(im, Vec2d(20, 5), Vec2d(21.5, 35), Vec2d(1, 0), 3, 8, 0.8, &line));
  EXPECT_NEAR(std::abs(line.normal.dot(normal)), 1, 1e-5);
  EXPECT_GT(line.normal.dot(normal), 0);  // towards the bright side
  EXPECT_LT(std::abs(normal.dot(line.point - on_line)), 0.01);
  // No edge within the search range: not found.
  EXPECT_FALSE(FitEdge(im, Vec2d(30, 5), Vec2d(31.5, 35), Vec2d(1, 0), 3, 8, 0.8, &line));
}

TEST(TagEdges, LinesCrossWhereTheyShouldAndNotWhenParallel) {
  EdgeLine a{Vec2d(0, 3), Vec2d(0, 1)}, b{Vec2d(5, 0), Vec2d(1, 0)};
  Vec2d x;
  ASSERT_TRUE(Intersect(a, b, &x));
  EXPECT_NEAR((x - Vec2d(5, 3)).norm(), 0, 1e-12);
  EdgeLine c{Vec2d(0, 7), Vec2d(0.05, 1).normalized()};  // 3 degrees from a
  EXPECT_FALSE(Intersect(a, c, &x));
}

// A tag36h11 tag `id` drawn with its black square's corners at `corner(k)` for tag coordinates
// (-1, 1), (1, 1), (1, -1), (-1, -1) (libapriltag's order), a similarity of `scale` px per tag
// unit turned by `angle`, on a mid-grey background beyond its white border.
struct DrawnTag {
  Vec2d centre{50.3, 49.8};
  double scale = 24, angle = DegToRad(7);
  Vec2d Corner(double tx, double ty) const {
    const double c = std::cos(angle), s = std::sin(angle);
    return centre + scale * Vec2d(c * tx - s * ty, s * tx + c * ty);
  }
  cv::Mat Image(int id) const {
    apriltag_family_t* fam = tag36h11_create();
    image_u8_t* bits = apriltag_to_image(fam, std::uint32_t(id));  // 10 x 10 with the white border
    const double c = std::cos(angle), s = std::sin(angle);
    const cv::Mat im = Draw(100, [&](double x, double y) {
      const Vec2d d = (Vec2d(x, y) - centre) / scale;
      const double tx = c * d.x() + s * d.y(), ty = -s * d.x() + c * d.y();
      const int X = int(std::floor((tx + 1) * 4)) + 1, Y = int(std::floor((ty + 1) * 4)) + 1;
      if (X < 0 || Y < 0 || X > 9 || Y > 9) return 120.0;
      return bits->buf[Y * bits->stride + X] > 127 ? 225.0 : 25.0;
    });
    image_u8_destroy(bits);
    tag36h11_destroy(fam);
    return im;
  }
  std::array<Vec2d, 4> Corners() const {
    return {Corner(-1, 1), Corner(1, 1), Corner(1, -1), Corner(-1, -1)};
  }
};

TEST(TagEdges, ADrawnTagsCornersAreFoundFromAnInexactPrediction) {
  const DrawnTag tag;
  const cv::Mat im = tag.Image(5);
  apriltag_family_t* fam = tag36h11_create();
  std::array<Vec2d, 4> pred = tag.Corners();
  for (Vec2d& p : pred) p += Vec2d(0.3, -0.25);
  std::array<Vec2d, 4> q;
  double contrast = 0;
  ASSERT_TRUE(FitTag(im, *fam, 5, pred, &q, &contrast));
  for (int k = 0; k < 4; ++k)
    EXPECT_LT((q[std::size_t(k)] - tag.Corners()[std::size_t(k)]).norm(), 0.03) << "corner " << k;
  EXPECT_NEAR(contrast, (225.0 - 25.0) / 255.0, 0.03);
  // Another id's code, or a prediction a whole cell (6 px) off: refused.
  EXPECT_FALSE(FitTag(im, *fam, 6, pred, &q, &contrast));
  for (Vec2d& p : pred) p += Vec2d(6, 0);
  EXPECT_FALSE(FitTag(im, *fam, 5, pred, &q, &contrast));
  tag36h11_destroy(fam);
}

// A tag of any family drawn as DrawnTag draws tag36h11 (its border square at tag coordinates
// ±1), in linear grey, `shade(tx, ty)` scaling its light (a cast shadow).
cv::Mat DrawFamilyTag(const DrawnTag& tag, const std::string& family, int id,
                      const std::function<double(double, double)>& shade) {
  int w = 0;
  const std::vector<std::uint8_t> cells = TagCells(family, id, &w);
  const kinematics::TagFamilyLayout& l = *kinematics::FindTagFamily(family);
  const double c = std::cos(tag.angle), s = std::sin(tag.angle);
  return Draw(120, [&](double x, double y) {
    const Vec2d d = (Vec2d(x, y) - tag.centre) / tag.scale;
    const double tx = c * d.x() + s * d.y(), ty = -s * d.x() + c * d.y();
    // Cell (0, 0) top-left of the printed tag; tag y up is image y down here, as in DrawnTag.
    const double cell = 2.0 / l.width_at_border;
    const int X = int(std::floor(tx / cell + 0.5 * w)), Y = int(std::floor(ty / cell + 0.5 * w));
    const double light = 220 * shade(tx, ty);
    if (X < 0 || Y < 0 || X >= w || Y >= w) return light;  // a white plate
    return cells[std::size_t(Y * w + X)] ? light : 0.04 * light;
  });
}

// The outer data ring of a tagStandard41h12 half in a cast shadow (a quarter of the light):
// its white cells read between the border's levels' geometric and arithmetic means. Read
// against the arithmetic mean alone they were 3-4 errors, and the tag was lost for good in a
// randomised world (seed 15, both right knuckles); as erasures it is this tag. Another id is
// still refused, as is a tag whose every outer cell is in the dark.
TEST(TagEdges, ATagHalfInACastShadowIsReadWithErasures) {
  DrawnTag tag;
  tag.centre = Vec2d(60.3, 59.8);
  tag.scale = 22;
  auto shadow = [](double, double ty) { return ty < -1.2 ? 0.25 : 1.0; };
  const cv::Mat im = DrawFamilyTag(tag, "tagStandard41h12", 21, shadow);
  apriltag_family_t* fam = CreateApriltagFamily("tagStandard41h12");
  std::array<Vec2d, 4> pred = tag.Corners();
  for (Vec2d& p : pred) p += Vec2d(0.2, -0.3);
  std::array<Vec2d, 4> q;
  double contrast = 0;
  ASSERT_TRUE(FitTag(im, *fam, 21, pred, &q, &contrast));
  for (int k = 0; k < 4; ++k)
    EXPECT_LT((q[std::size_t(k)] - tag.Corners()[std::size_t(k)]).norm(), 0.05) << "corner " << k;
  EXPECT_FALSE(FitTag(im, *fam, 22, pred, &q, &contrast));
  const cv::Mat dark = DrawFamilyTag(tag, "tagStandard41h12", 21, [](double tx, double ty) {
    return std::max(std::abs(tx), std::abs(ty)) > 1.2 ? 0.02 : 1.0;
  });
  EXPECT_FALSE(FitTag(dark, *fam, 21, pred, &q, &contrast));
  DestroyApriltagFamily(fam);
}

TEST(TagEdges, BorderLevelsAreTheWhiteBorderAndTheBlackSquare) {
  double white = 0, black = 0;
  BorderLevels(
      [](double tx, double ty) { return std::max(std::abs(tx), std::abs(ty)) > 1 ? 200.0 : 10.0; },
      8, false, &white, &black);
  EXPECT_EQ(white, 200);
  EXPECT_EQ(black, 10);
  BorderLevels([](double, double) { return -1.0; }, 8, false, &white, &black);  // nothing seen
  EXPECT_EQ(white, -1);
  EXPECT_EQ(black, -1);
}

TEST(TagEdges, AReversedBordersWhiteIsInsideItsSquare) {
  // tagStandard41h12: a white square of 5 cells in a black ring one cell wide, data beyond it
  // (here white, which the levels must not read).
  auto sample = [](double tx, double ty) {
    const double r = std::max(std::abs(tx), std::abs(ty));
    return r < 1 ? 220.0 : r < 1.4 ? 15.0 : 230.0;
  };
  double white = 0, black = 0;
  BorderLevels(sample, 5, true, &white, &black);
  EXPECT_EQ(white, 220);
  EXPECT_EQ(black, 15);
}

}  // namespace
}  // namespace optikin::measure
