// Exact comparison of two archives: same cells occupied by the same elites, bit for bit.
#pragma once

#include <algorithm>

namespace miqd::test {

template <class Archive>
bool same_archive(const Archive& a, const Archive& b) {
  if (a.size() != b.size() || a.capacity() != b.capacity()) return false;
  for (auto c : a.occupied_cells()) {
    if (!b.occupied(c) || a.fitness(c) != b.fitness(c)) return false;
    const auto sa = a.solution(c), sb = b.solution(c);
    if (!std::equal(sa.begin(), sa.end(), sb.begin(), sb.end())) return false;
    const auto da = a.descriptor(c), db = b.descriptor(c);
    if (!std::equal(da.begin(), da.end(), db.begin(), db.end())) return false;
  }
  return true;
}

}  // namespace miqd::test
