// The pixel box of a model view in which a visible building is, or would be seen raised by up to
// max_dh: its visible pixels and the projections of its bounds' corners lifted by max_dh, in
// whole pixels, inside the view. Used for the model-guided RoIs and the comparison alike.
#pragma once

#include "skysweep/change/change.h"

namespace skysweep::change::internal {

struct PixelBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // [x0, x1) x [y0, y1)
};

PixelBox LiftedBox(const CityModel& model, const ModelView& view, const ModelView::Visible& v,
                   double max_dh);

}  // namespace skysweep::change::internal
