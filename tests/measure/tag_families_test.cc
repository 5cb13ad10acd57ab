// The tag family table (kinematics/tag_family.h) is libapriltag's own, and a tag's printed cells
// are its bit image: the rover model, the renderer and the measurer agree on every family.
#include "optikin/kinematics/tag_family.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "measure/apriltag_families.h"
#include "optikin/measure/tag_cells.h"

namespace optikin::measure {
namespace {

const char* const kFamilies[] = {"tag36h11",      "tag36h10",         "tag25h9",
                                 "tag16h5",       "tagStandard41h12", "tagStandard52h13",
                                 "tagCircle21h7", "tagCircle49h12",   "tagCustom48h12"};

TEST(TagFamilies, TheTableIsLibapriltags) {
  for (const char* name : kFamilies) {
    const kinematics::TagFamilyLayout* layout = kinematics::FindTagFamily(name);
    ASSERT_NE(layout, nullptr) << name;
    apriltag_family_t* f = CreateApriltagFamily(name);
    ASSERT_NE(f, nullptr) << name;
    EXPECT_EQ(std::string(f->name), name);
    EXPECT_EQ(layout->width_at_border, f->width_at_border) << name;
    EXPECT_EQ(layout->total_width, f->total_width) << name;
    EXPECT_EQ(layout->reversed_border, f->reversed_border) << name;
    EXPECT_EQ(std::uint32_t(layout->num_codes), f->ncodes) << name;
    DestroyApriltagFamily(f);
    EXPECT_NE(kinematics::TagFamilyNames().find(name), std::string::npos);
  }
  EXPECT_EQ(kinematics::FindTagFamily("tag36h12"), nullptr);
  EXPECT_EQ(CreateApriltagFamily("tag36h12"), nullptr);
}

TEST(TagFamilies, PrintedCellsHaveTheBorderTheLayoutSays) {
  for (const char* name : kFamilies) {
    const kinematics::TagFamilyLayout& l = *kinematics::FindTagFamily(name);
    int w = 0;
    const std::vector<std::uint8_t> cells = TagCells(name, 1, &w);
    ASSERT_EQ(w, l.total_width) << name;
    ASSERT_EQ(cells.size(), std::size_t(w * w));
    // The ring just inside the border square and the ring just outside it, whole.
    const int b = (l.total_width - l.width_at_border) / 2;  // first cell of the square
    const std::uint8_t inside = l.reversed_border ? 1 : 0;
    for (int i = 0; i < l.width_at_border; ++i) {
      for (const auto& [x, y] : {std::pair{b + i, b}, std::pair{b + i, b + l.width_at_border - 1},
                                 std::pair{b, b + i}, std::pair{b + l.width_at_border - 1, b + i}})
        EXPECT_EQ(cells[std::size_t(y * w + x)], inside) << name << " cell " << x << ", " << y;
    }
    for (int i = -1; i <= l.width_at_border; ++i) {
      for (const auto& [x, y] : {std::pair{b + i, b - 1}, std::pair{b + i, b + l.width_at_border},
                                 std::pair{b - 1, b + i}, std::pair{b + l.width_at_border, b + i}})
        EXPECT_EQ(cells[std::size_t(y * w + x)], 1 - inside) << name << " cell " << x << ", " << y;
    }
    EXPECT_DOUBLE_EQ(kinematics::TagPrintedSize(l, 0.05), 0.05 * l.total_width / l.width_at_border);
  }
}

TEST(TagFamilies, AnUnknownFamilyOrIdIsRefused) {
  int w = 0;
  EXPECT_THROW(TagCells("tag37h11", 0, &w), std::invalid_argument);
  EXPECT_THROW(TagCells("tag16h5", 30, &w), std::invalid_argument);
  EXPECT_THROW(TagCells("tag16h5", -1, &w), std::invalid_argument);
  EXPECT_NO_THROW(TagCells("tag16h5", 29, &w));
}

}  // namespace
}  // namespace optikin::measure
