// docs/pages/algorithms.md against the code: the table of aliases names each alias's
// emitters in bundle order with the share of the batch each gets when the alias is built
// without emitters, and the intrinsic reward of each gradient emitter; the table of
// MIQD's ablations names the three parts of each ablation's gradient emitter. A change
// to an alias that the page does not follow fails here.
#include <doctest/doctest.h>

#include <cctype>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "algorithm/toy_algorithms.hpp"

#ifndef MIQD_SOURCE_DIR
#error "MIQD_SOURCE_DIR must name the source tree (tests/CMakeLists.txt defines it)"
#endif

namespace {

using namespace miqd;
using namespace miqd::algorithm;

/// How the page names a part.
template <class T>
std::string doc_name() {
  if constexpr (std::is_same_v<T, GaEmitter>) return "GaEmitter";
  else if constexpr (std::is_same_v<T, PgEmitter<>>) return "PgEmitter<>";
  else if constexpr (std::is_same_v<T, PgEmitter<intrinsic::Novelty<float>, RewardUse::replace>>) return "PgEmitter<intrinsic::Novelty<float>, RewardUse::replace>";
  else if constexpr (std::is_same_v<T, DcgEmitter>) return "DcgEmitter";
  else if constexpr (std::is_same_v<T, MiqdEmitter<>>) return "MiqdEmitter<>";
  else if constexpr (std::is_same_v<T, CemEmitter>) return "CemEmitter";
  else if constexpr (std::is_same_v<T, intrinsic::None<float>>) return "intrinsic::None<float>";
  else if constexpr (std::is_same_v<T, intrinsic::Novelty<float>>) return "intrinsic::Novelty<float>";
  else if constexpr (std::is_same_v<T, intrinsic::Mine<float>>) return "intrinsic::Mine<float>";
  else if constexpr (std::is_same_v<T, intrinsic::BdDistance<float>>) return "intrinsic::BdDistance<float>";
  else if constexpr (std::is_same_v<T, Unconditioned<>>) return "Unconditioned<>";
  else if constexpr (std::is_same_v<T, Unconditioned<descriptor::FragmentDescriptor>>) return "Unconditioned<descriptor::FragmentDescriptor>";
  else if constexpr (std::is_same_v<T, BatchTarget<descriptor::FragmentDescriptor>>) return "BatchTarget<descriptor::FragmentDescriptor>";
  else if constexpr (std::is_same_v<T, TransitionTarget>) return "TransitionTarget";
  else if constexpr (std::is_same_v<T, ActorTargets>) return "ActorTargets";
  else if constexpr (std::is_same_v<T, ArchiveTargets<NearestArchiveTeams>>) return "ArchiveTargets<NearestArchiveTeams>";
  else if constexpr (std::is_same_v<T, descriptor::FragmentDescriptor>) return "descriptor::FragmentDescriptor";
  else if constexpr (std::is_same_v<T, descriptor::EpisodeDescriptor>) return "descriptor::EpisodeDescriptor";
  else if constexpr (std::is_same_v<T, NearestArchiveTeams>) return "NearestArchiveTeams";
  else if constexpr (std::is_same_v<T, RandomArchiveTeams>) return "RandomArchiveTeams";
  else return "(a part this test does not know: add it to doc_name and to the page)";
}

std::string page() {
  std::ifstream in(MIQD_SOURCE_DIR "/docs/pages/algorithms.md");
  REQUIRE(in);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The cells of the row of the table whose header line starts with `header`, whose first
/// cell starts with "`name" followed by '<' or '`' (a markdown row; "\|" inside a cell is
/// not a separator).
std::vector<std::string> row(const std::string& text, const std::string& header, const std::string& name) {
  std::istringstream lines(text);
  std::vector<std::vector<std::string>> found;
  bool in_table = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(header, 0) == 0) in_table = true;
    else if (line.empty() || line[0] != '|') in_table = false;
    if (!in_table || line.rfind("| `" + name, 0) != 0) continue;
    const char next = line.size() > name.size() + 3 ? line[name.size() + 3] : '\0';
    if (next != '<' && next != '`') continue;
    std::vector<std::string> cells;
    std::string cell;
    for (std::size_t i = 1; i < line.size(); ++i) {
      if (line[i] == '|' && line[i - 1] != '\\') {
        cells.push_back(cell);
        cell.clear();
      } else {
        cell += line[i];
      }
    }
    found.push_back(cells);
  }
  INFO("rows of the table '" << header << "' for `" << name << "`");
  REQUIRE(found.size() == 1);
  return found.front();
}

/// Every "`Name` (share" of an emitters cell, in order; the share is "all", "p/q" or a
/// decimal. (Parsed by hand: GCC 12 warns inside std::regex under the sanitizers.)
std::vector<std::pair<std::string, double>> listed_emitters(const std::string& cell) {
  std::vector<std::pair<std::string, double>> out;
  for (std::size_t pos = cell.find('`'); pos != std::string::npos; pos = cell.find('`', pos)) {
    const std::size_t end = cell.find('`', pos + 1);
    if (end == std::string::npos) break;
    const std::string name = cell.substr(pos + 1, end - pos - 1);
    pos = end + 1;
    if (name.empty() || !std::isalpha(static_cast<unsigned char>(name[0])) || cell.compare(pos, 2, " (") != 0) continue;
    const std::size_t first = pos + 2;
    const std::string share = cell.substr(first, cell.find_first_not_of("0123456789./al", first) - first);
    double value = 1.0;
    if (const auto slash = share.find('/'); slash != std::string::npos) {
      value = std::stod(share.substr(0, slash)) / std::stod(share.substr(slash + 1));
    } else if (share != "all") {
      if (share.empty() || !std::isdigit(static_cast<unsigned char>(share[0]))) continue;
      value = std::stod(share);
    }
    out.emplace_back(name, value);
  }
  return out;
}

/// The parts of a gradient emitter, as the page names them: conditioning, intrinsic
/// reward, target values (nothing for other emitters).
struct PartNames {
  std::vector<std::string> conditioning, intrinsic, targets;
};
template <class E>
void part_names(const E&, PartNames& names) {
  if constexpr (requires { typename E::intrinsic_type; }) {
    names.conditioning.push_back(doc_name<typename E::conditioning_type>());
    names.intrinsic.push_back(doc_name<typename E::intrinsic_type>());
    names.targets.push_back(doc_name<typename E::targets_type>());
  }
}

/// Checks the page's row of `Algo` (built with its default emitters) against the code.
template <class Algo>
void check_alias(const std::string& text, const std::string& name) {
  CAPTURE(name);
  Algo algo(test::toy_loop(1), env::CoopPoint{}, test::toy_grid());
  std::vector<std::pair<std::string, double>> code;
  PartNames parts;
  double total = 0;
  std::apply([&](const auto&... e) { ((code.emplace_back(doc_name<std::decay_t<decltype(e)>>(), e.share()),
                                       total += e.share(), part_names(e, parts)), ...); },
             algo.emitters());
  const auto cells = row(text, "| alias | emitters", name);
  REQUIRE(cells.size() >= 5);
  const auto listed = listed_emitters(cells[1]);
  INFO("emitters cell: " << cells[1]);
  REQUIRE(listed.size() == code.size());
  for (std::size_t i = 0; i < code.size(); ++i) {
    CHECK(listed[i].first == code[i].first);
    // The page rounds to two decimals (QDax's 0.34 / 0.33 / 0.33).
    CHECK(std::abs(listed[i].second - code[i].second / total) <= 0.005);
  }
  INFO("conditioning cell: " << cells[2]);
  for (const auto& n : parts.conditioning) CHECK(cells[2].find("`" + n + "`") != std::string::npos);
  INFO("intrinsic reward cell: " << cells[3]);
  for (const auto& n : parts.intrinsic) CHECK(cells[3].find("`" + n + "`") != std::string::npos);
  INFO("target values cell: " << cells[4]);
  for (const auto& n : parts.targets) CHECK(cells[4].find("`" + n + "`") != std::string::npos);
}

/// Checks the ablation table's row of `Algo`: the parts of its gradient emitter.
template <class Algo>
void check_ablation(const std::string& text, const std::string& name) {
  CAPTURE(name);
  using Gradient = std::tuple_element_t<1, typename Algo::emitters_type>;
  const auto cells = row(text, "| alias | `Descriptor`", name);
  REQUIRE(cells.size() >= 4);
  auto starts_with = [](const std::string& cell, const std::string& part) {
    return cell.find_first_not_of(' ') == cell.find("`" + part + "`");
  };
  CHECK(starts_with(cells[1], doc_name<typename Gradient::descriptor_type>()));
  CHECK(starts_with(cells[2], doc_name<typename Gradient::intrinsic_type>()));
  CHECK(starts_with(cells[3], doc_name<typename Gradient::candidates_type>()));
}

}  // namespace

TEST_CASE("algorithms.md: each alias's emitters, shares and gradient-emitter parts are the code's") {
  const auto text = page();
  check_alias<test::ToyMe>(text, "MapElitesMA");
  check_alias<test::ToyPga>(text, "PgaMapElitesMA");
  check_alias<test::ToyQdPg>(text, "QdPgMA");
  check_alias<test::ToyDcg>(text, "DcgMapElitesMA");
  check_alias<test::ToyDcrl>(text, "DcrlMapElitesMA");
  check_alias<test::ToyMiqd>(text, "Miqd");
}

TEST_CASE("algorithms.md: each MIQD ablation's descriptor, intrinsic reward and candidate teams are the code's") {
  const auto text = page();
  check_ablation<test::ToyMiqd>(text, "Miqd");
  check_ablation<test::ToyMiqdEpisode>(text, "MiqdEpisodeDescriptor");
  check_ablation<test::ToyMiqdNoMi>(text, "MiqdNoMutualInformation");
  check_ablation<test::ToyMiqdRandom>(text, "MiqdRandomPolicies");
}

TEST_CASE("An alias built without emitters gets the published shares (default_emitters)") {
  // PGA-ME's halves: a default-constructed GaEmitter alone would claim the whole batch.
  test::ToyPga pga(test::toy_loop(1), env::CoopPoint{}, test::toy_grid());
  CHECK(pga.emitter_counts() == std::vector<std::size_t>{4, 4});
  test::ToyQdPg qd_pg(test::toy_loop(1), env::CoopPoint{}, test::toy_grid());
  CHECK(qd_pg.emitter_counts() == std::vector<std::size_t>{3, 3, 2});
  CHECK(std::get<0>(qd_pg.emitters()).params().inject_greedy_actor);
  CHECK(std::get<1>(qd_pg.emitters()).params().inject_greedy_actor);
  test::ToyMiqdNoMi ablation(test::toy_loop(1), env::CoopPoint{}, test::toy_grid());
  CHECK(ablation.emitter_counts() == std::vector<std::size_t>{2, 4, 2});
  test::ToyDcg dcg(test::toy_loop(1), env::CoopPoint{}, test::toy_grid());
  CHECK(dcg.emitter_counts() == std::vector<std::size_t>{4, 4});
  CHECK(std::get<1>(dcg.emitters()).params().injection_share == 0.0);  // DCG-ME injects no actor
  CHECK(std::get<1>(dcg.emitters()).params().critic_steps == 3000);
  test::ToyDcrl dcrl(test::toy_loop(1), env::CoopPoint{}, test::toy_grid());
  CHECK(dcrl.emitter_counts() == std::vector<std::size_t>{4, 4});
  CHECK(std::get<1>(dcrl.emitters()).params().injection_share == 0.5);  // DCRL-ME: 2 of its 4
}
