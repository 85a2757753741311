// A relative tolerance for doctest comparisons.
//
// doctest's Approx(x).epsilon(e) accepts |a - x| < e * (scale + max(|a|, |x|)) with scale 1
// by default, so for |x| well below 1 the tolerance is about e in absolute terms, not e * |x|:
// Approx(1e-4).epsilon(0.02) accepts anything in (-0.02, 0.02), a flipped sign included.
// rel() sets the scale to 0, which leaves |a - x| < r * max(|a|, |x|): a relative tolerance
// whatever the magnitude, that fails for a sign flip (for r < 1) and for a zero result.
// Not for an expected value of exactly 0: nothing, 0 included, is then within the tolerance.
#pragma once

#include <doctest/doctest.h>

namespace miqd::test {

/// Matches values within a fraction `r` of `expected` (relative to the larger magnitude).
inline doctest::Approx rel(double expected, double r) {
  return doctest::Approx(expected).epsilon(r).scale(0.0);
}

}  // namespace miqd::test
