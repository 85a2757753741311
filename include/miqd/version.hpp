/**
 * @file
 * @brief Version of the miqd headers.
 */
#pragma once

/// Major version of miqd.
#define MIQD_VERSION_MAJOR 0
/// Minor version of miqd.
#define MIQD_VERSION_MINOR 1
/// Patch version of miqd.
#define MIQD_VERSION_PATCH 0
/// Version as a string literal, "major.minor.patch".
#define MIQD_VERSION_STRING "0.1.0"
