#include "scanimate/core/error.h"
#include "scanimate/tracking/tracker.h"

namespace scanimate::tracking {

PerformerShape FitPerformerShape(const Calibration& calibration,
                                 const std::vector<TrackingFrame>& frames,
                                 const PerformerShape& initial) {
  (void)calibration;
  if (frames.empty()) throw InputError("shape fit: no frames");
  return initial;
}

}  // namespace scanimate::tracking
