#pragma once
// The nearest-rank quantile the distributions of the suite report (validate --crops, demfem study).
#include <algorithm>
#include <cmath>
#include <vector>

namespace demfem {

/// The value of rank ceil(q n) (at least 1) of a non-empty sample: q = 0.5 the median, 0 the smallest, 1 the largest.
inline double nearest_rank_quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const std::size_t rank = std::size_t(std::ceil(q * double(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

}  // namespace demfem
