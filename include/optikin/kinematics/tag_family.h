// The AprilTag families libapriltag 3 decodes, as geometry: how many cells wide a tag's border
// square is (the square whose edge the detector finds, whose side a rover file's tag `size` is),
// how wide the whole printed tag is, and which way its border turns. No libapriltag here: the
// rover model, the renderer's extents and the occlusion test need only this table; a test checks
// it against libapriltag's own families (tests/measure/tag_families_test.cc).
//
// Layouts (docs/rover-model.md, "Tag families"):
// - classic (tag36h11, tag36h10, tag25h9, tag16h5): a black square of `width_at_border` cells,
//   its data inside, a white cell of border outside; the detected edge is black inside, white
//   outside; the printed tag is `total_width` = width_at_border + 2 cells.
// - standard and circle (tagStandard41h12, tagStandard52h13, tagCircle21h7, tagCircle49h12) and
//   tagCustom48h12: `reversed_border`: a white square of `width_at_border` cells inside a black
//   ring, data bits both inside the white square and outside the black ring; the detected edge
//   is white inside, black outside; the printed tag is `total_width` cells.
#pragma once

#include <string>
#include <string_view>

namespace optikin::kinematics {

struct TagFamilyLayout {
  const char* name;
  int width_at_border;   // cells across the detected border square (the tag's `size`)
  int total_width;       // cells across the whole printed tag
  bool reversed_border;  // the border square white inside a black ring (else black in white)
  int num_codes;         // valid ids: 0 .. num_codes - 1
};

// The layout of `family` (libapriltag's name, e.g. "tagStandard41h12"); null when unknown.
const TagFamilyLayout* FindTagFamily(std::string_view family);

// Every family, in libapriltag's order, for error messages ("tag36h11, tag36h10, ...").
std::string TagFamilyNames();

// The side of the whole printed tag [m] for a tag of `size` (its border square's side).
inline double TagPrintedSize(const TagFamilyLayout& f, double size) {
  return size * double(f.total_width) / double(f.width_at_border);
}
// The other way: the `size` (border square's side) [m] of a tag printed `printed` m wide.
inline double TagSizeForPrinted(const TagFamilyLayout& f, double printed) {
  return printed * double(f.width_at_border) / double(f.total_width);
}

}  // namespace optikin::kinematics
