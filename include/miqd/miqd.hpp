/**
 * @file
 * @brief Every part of miqd that needs only Eigen and the standard library, in one include.
 *
 * The algorithms (MAP-Elites (MA), PGA-MAP-Elites (MA), QD-PG (MA), DCG-MAP-Elites (MA),
 * MIQD and its ablations) and every part they are composed of: archives, descriptors,
 * intrinsic rewards, networks, critics, variation operators, the evaluator and the file
 * formats. The MaMuJoCo tasks need the MuJoCo engine and come with <miqd/mujoco.hpp>.
 *
 * Including one header of a part instead (e.g. <miqd/archive/grid.hpp>) compiles faster;
 * every public header compiles on its own.
 */
#pragma once

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/archive/basic_archive.hpp>
#include <miqd/archive/concepts.hpp>
#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/archive/insert_status.hpp>
#include <miqd/archive/metrics.hpp>
#include <miqd/descriptor/concepts.hpp>
#include <miqd/descriptor/episode.hpp>
#include <miqd/descriptor/fragment.hpp>
#include <miqd/env/concepts.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/mine.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/checkpoint.hpp>
#include <miqd/io/checksum.hpp>
#include <miqd/io/csv.hpp>
#include <miqd/io/file.hpp>
#include <miqd/io/npy.hpp>
#include <miqd/nn/activation.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/clip.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/layout.hpp>
#include <miqd/nn/mlp.hpp>
#include <miqd/nn/polyak.hpp>
#include <miqd/nn/serialize.hpp>
#include <miqd/nn/sgd.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/evaluator.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/conditioned_actor.hpp>
#include <miqd/rl/greedy_actor.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/target_values.hpp>
#include <miqd/rl/twin_critic.hpp>
#include <miqd/variation/concepts.hpp>
#include <miqd/variation/gaussian.hpp>
#include <miqd/variation/iso_line.hpp>
#include <miqd/variation/policy_gradient.hpp>
#include <miqd/variation/team_cem.hpp>
#include <miqd/variation/team_crossover.hpp>
#include <miqd/algorithm/apportion.hpp>
#include <miqd/algorithm/candidate_teams.hpp>
#include <miqd/algorithm/cem_emitter.hpp>
#include <miqd/algorithm/concepts.hpp>
#include <miqd/algorithm/context.hpp>
#include <miqd/algorithm/dcg_emitter.hpp>
#include <miqd/algorithm/dcg_map_elites.hpp>
#include <miqd/algorithm/ga_emitter.hpp>
#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/miqd.hpp>
#include <miqd/algorithm/miqd_emitter.hpp>
#include <miqd/algorithm/pg_emitter.hpp>
#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/algorithm/qd_pg.hpp>
#include <miqd/version.hpp>
