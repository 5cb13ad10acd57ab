// Connected components of a small binary mask, for the measurer's marker searches. OpenCV's
// connectedComponentsWithStats costs ~17 us even on a 27 x 27 window (its setup, not the
// pixels); this costs about a tenth of that there, with the same components.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace optikin::measure {

struct Component {
  int area = 0;                                  // pixels
  int left = 0, top = 0, width = 0, height = 0;  // bounding box
  double cx = 0, cy = 0;                         // centroid (mean column, mean row)
};

// The 8-connected components of the non-zero pixels of a `width` x `height` mask whose rows
// start `stride` bytes apart. `labels` gets one int per pixel, row-major (0: background; k: the
// pixel belongs to (*components)[k - 1]); components are numbered in the raster order of their
// first pixel. Returns the number of components.
int LabelComponents(const std::uint8_t* mask, int width, int height, std::size_t stride,
                    std::vector<int>* labels, std::vector<Component>* components);

}  // namespace optikin::measure
