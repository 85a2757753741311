/**
 * @file
 * @brief Short human-readable text for numbers and durations: plot labels, progress lines.
 *
 * These are for people, not for files: they round. Machine-readable output (CSV,
 * checkpoints) keeps full precision, see io/csv.hpp and io/binary.hpp.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace miqd::io {

/**
 * @brief Formats a number for a label: whole numbers below 10^7 in full ("812",
 * "20000"), others with at most `significant` significant digits and no trailing zeros,
 * in exponent notation only for large or small magnitudes ("0.31", "1.235e+07",
 * "-4.5e-05"); "nan", "inf" and "-inf" for non-finite values.
 * @param value the number. @param significant digits kept (1..17).
 * @return the label text.
 */
inline std::string format_number(double value, int significant = 4) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  if (value == 0.0) return "0";  // also turns -0 into "0"
  char buf[40];
  // Whole numbers below ten million read better in full than as "1e+04".
  if (std::abs(value) < 1e7 && value == std::round(value)) {
    std::snprintf(buf, sizeof buf, "%.0f", value);
    return buf;
  }
  std::snprintf(buf, sizeof buf, "%.*g", std::clamp(significant, 1, 17), value);
  return buf;
}

/**
 * @brief Formats a duration as "M:SS" under an hour and "H:MM:SS" above ("0:07", "12:34",
 * "1:02:03", "250:00:00"); "--:--" when unknown (negative, NaN or infinite).
 * @param seconds the duration; fractions are rounded to the nearest second.
 * @return the text.
 */
inline std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0 || seconds > 3.6e9) return "--:--";
  const long long total = std::llround(seconds);
  const long long h = total / 3600, m = (total / 60) % 60, s = total % 60;
  char buf[48];
  if (h > 0) std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", h, m, s);
  else std::snprintf(buf, sizeof buf, "%lld:%02lld", m, s);
  return buf;
}

}  // namespace miqd::io
