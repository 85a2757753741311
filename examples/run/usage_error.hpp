// The error miqd-run reports as a usage problem (exit code 2).
#pragma once

#include <stdexcept>

namespace run {

/// Raised for anything wrong on the command line or in the config file.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace run
