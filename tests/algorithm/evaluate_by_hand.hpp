// Evaluating a QdLoop's asked batch outside the loop, as an ask/tell user would.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>

namespace miqd::test {

// Evaluates a request serially with env::evaluate, team j with the request's stream j.
template <class Algo>
std::vector<env::EpisodeResult> evaluate_by_hand(const Algo& algo, const algorithm::EvaluationRequest& request) {
  std::vector<env::EpisodeResult> results;
  auto env = algo.environment();
  for (Eigen::Index j = 0; j < request.teams.cols(); ++j) {
    nn::TeamPolicy<float> policy(algo.layout(), std::span<const float>(request.teams.col(j).data(),
                                                                      static_cast<std::size_t>(request.teams.rows())));
    Rng rng = request.streams.split(static_cast<std::size_t>(j));
    results.push_back(env::evaluate(policy, env, rng, request.options));
  }
  return results;
}

}  // namespace miqd::test
