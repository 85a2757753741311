// Every combination of the shipped gradient parts, at compile time: which compose and which
// GradientEmitter refuses (algorithm::GradientComposition, the test of its static_asserts),
// against the count worked out by hand from the four rules.
#include "compose.hpp"

#include <array>
#include <string_view>

namespace consumer {

namespace {

template <class... T>
struct List {};

using Conditionings = List<alg::Unconditioned<>, alg::Unconditioned<Fragments>, alg::BatchTarget<Fragments>,
                           alg::BatchTarget<Episodes>, alg::TransitionTarget>;
constexpr std::array<std::string_view, 5> conditioning_names = {"Unconditioned<>", "Unconditioned<Fragments>",
                                                                "BatchTarget<Fragments>", "BatchTarget<Episodes>",
                                                                "TransitionTarget"};
using Rewards = List<miqd::intrinsic::None<float>, miqd::intrinsic::Novelty<float>, miqd::intrinsic::BdDistance<float>,
                     miqd::intrinsic::Mine<float>>;
constexpr std::array<std::string_view, 4> reward_names = {"None", "Novelty", "BdDistance", "Mine"};
using Targets = List<alg::ActorTargets, alg::ArchiveTargets<alg::NearestArchiveTeams>,
                     alg::ArchiveTargets<alg::RandomArchiveTeams>>;
constexpr std::array<alg::RewardUse, 4> uses = {alg::RewardUse::none, alg::RewardUse::add, alg::RewardUse::replace,
                                                alg::RewardUse::scale};

template <class C, class I, class V, std::size_t... U>
std::string cells(std::index_sequence<U...>, std::size_t& valid) {
  std::string line;
  ((line += alg::GradientComposition<C, I, V, uses[U]>::valid ? (++valid, " ok ") : "  - "), ...);
  return line;
}

template <class C, class I, class... V>
std::string row(List<V...>, std::size_t& valid) {
  std::string line;
  ((line += cells<C, I, V>(std::make_index_sequence<uses.size()>{}, valid) + " |"), ...);
  return line;
}

template <class C, std::size_t Ci, class... I, std::size_t... Ii>
void rows(List<I...>, std::index_sequence<Ii...>, std::size_t& valid) {
  ((std::printf("  %-24s %-10s |%s\n", std::string(conditioning_names[Ci]).c_str(),
                std::string(reward_names[Ii]).c_str(), row<C, I>(Targets{}, valid).c_str())),
   ...);
}

template <class... C, std::size_t... Ci>
std::size_t table(List<C...>, std::index_sequence<Ci...>) {
  std::size_t valid = 0;
  (rows<C, Ci>(Rewards{}, std::make_index_sequence<reward_names.size()>{}, valid), ...);
  return valid;
}

}  // namespace

void matrix_table() {
  std::printf("Conditioning x reward x (ActorTargets | ArchiveTargets<Nearest> | ArchiveTargets<Random>)\n"
              "  each cell: RewardUse none, add, replace, scale (ok: composes; -: refused at compile time)\n");
  const std::size_t valid = table(Conditionings{}, std::make_index_sequence<conditioning_names.size()>{});
  // By hand: none only with None, replace/scale never with None, BdDistance and Mine need
  // targets (not Unconditioned), ArchiveTargets needs descriptor targets (BatchTarget only).
  // Unconditioned (x2): None 2 uses + Novelty 3 uses, ActorTargets only = 5 each;
  // BatchTarget (x2): (2 + 3 + 3 + 3) uses x 3 target parts = 33 each;
  // TransitionTarget: (2 + 3 + 3 + 3) uses, ActorTargets only = 11. 10 + 66 + 11 = 87.
  if (valid != 87) throw std::runtime_error("composition table: " + std::to_string(valid) + " of 240 compose, expected 87");
  std::printf("  %zu of 240 combinations compose\n", valid);
}

}  // namespace consumer
