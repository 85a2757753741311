/**
 * @file
 * @brief miqd with the Multi-Agent MuJoCo tasks: <miqd/miqd.hpp> plus env::mujoco.
 *
 * Needs the MuJoCo engine (Debian's libmujoco-dev); link the `miqd::mujoco` CMake target,
 * which defines MIQD_HAS_MUJOCO and brings MuJoCo's include path and library.
 */
#pragma once

#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/env/mujoco/model.hpp>
#include <miqd/env/mujoco/tasks.hpp>
#include <miqd/miqd.hpp>
