/**
 * @file
 * @brief miqd::archive::InsertStatus, what an archive did with one offered candidate.
 */
#pragma once

#include <cstdint>

namespace miqd::archive {

/**
 * @brief The outcome of offering one candidate to an archive (MAP-Elites update, paper eq. 4).
 *
 * Only the candidate that actually entered its cell is reported as added or improved: when
 * several candidates of one batch fall into the same cell, the others are `rejected` even if
 * they beat the previous occupant.
 */
enum class InsertStatus : std::uint8_t {
  rejected = 0,  ///< did not enter: the cell holds a fitness >= the candidate's, or a better candidate of the same batch took the cell
  added = 1,     ///< entered a cell that was empty
  improved = 2,  ///< replaced an occupant with strictly lower fitness
};

}  // namespace miqd::archive
