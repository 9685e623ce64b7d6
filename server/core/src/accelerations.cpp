#include "drape/core/accelerations.hpp"

#include <algorithm>

#include "lattice_kernel.hpp"

namespace drape {

void accelerations(const ClothModel& model, const Field3& x, const Field3& v, Field3& out) {
  out.resize(x.rows(), 3);
  detail::KernelScratch scratch;
  scratch.resize(model.nx);
  const int nx = model.nx;
  detail::for_each_acceleration_row(model, detail::rows_of(x, nx), detail::rows_of(v, nx), 0, model.ny, scratch,
                                    [&](int j, const double* const* a) {
                                      for (int c = 0; c < 3; ++c)
                                        std::copy(a[c], a[c] + nx, out.col(c).data() + static_cast<long>(j) * nx);
                                    });
}

}  // namespace drape
