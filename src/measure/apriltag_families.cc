#include "apriltag_families.h"

#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>

#include <stdexcept>

#include "optikin/kinematics/tag_family.h"
#include "optikin/measure/tag_cells.h"

namespace optikin::measure {

namespace {
struct Entry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};
constexpr Entry kEntries[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag36h10", tag36h10_create, tag36h10_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
    {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
    {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
};
const Entry* Find(const std::string& name) {
  for (const Entry& e : kEntries)
    if (name == e.name) return &e;
  return nullptr;
}
}  // namespace

apriltag_family_t* CreateApriltagFamily(const std::string& name) {
  const Entry* e = Find(name);
  return e ? e->create() : nullptr;
}

void DestroyApriltagFamily(apriltag_family_t* family) {
  if (!family) return;
  const Entry* e = Find(family->name);
  if (e) e->destroy(family);
}

int TrackedDecodeBits(const apriltag_family_t& family) {
  const int bits = TrackedBitErrors(family);
  const double n = family.nbits;
  const double entries = double(family.ncodes) * (1 + n + n * (n - 1) / 2);
  return bits >= 2 && entries > 4e6 ? 1 : bits;
}

std::vector<std::uint8_t> TagCells(const std::string& family, int id, int* width) {
  apriltag_family_t* f = CreateApriltagFamily(family);
  if (!f) throw std::invalid_argument("unknown tag family '" + family + "'");
  if (id < 0 || std::uint32_t(id) >= f->ncodes) {
    const std::uint32_t n = f->ncodes;
    DestroyApriltagFamily(f);
    throw std::invalid_argument("tag id " + std::to_string(id) + " is not in " + family +
                                " (ids 0 to " + std::to_string(n - 1) + ")");
  }
  image_u8_t* im = apriltag_to_image(f, std::uint32_t(id));
  const int w = im->width;
  std::vector<std::uint8_t> cells(std::size_t(w * w));
  for (int y = 0; y < w; ++y)
    for (int x = 0; x < w; ++x)
      cells[std::size_t(y * w + x)] = im->buf[y * im->stride + x] > 127 ? 1 : 0;
  image_u8_destroy(im);
  DestroyApriltagFamily(f);
  *width = w;
  return cells;
}

}  // namespace optikin::measure
