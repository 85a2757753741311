// The MaMuJoCo adapter under the parts of MIQD and of DCG-ME (when miqd was installed with
// MuJoCo, which its miqd::mujoco target says).
#include "compose.hpp"

#ifdef MIQD_HAS_MUJOCO
#include <miqd/mujoco.hpp>
#endif

namespace consumer {

#ifdef MIQD_HAS_MUJOCO
namespace {
template <class Parts, class Emitters>
void run_task(const std::string& name, Emitters emitters) {
  using Env = miqd::env::mujoco::MaMuJoCo;
  miqd::env::mujoco::TaskOptions options;
  options.episode_length = 50;
  alg::QdLoop<Parts> algo(loop_params(51), Env("halfcheetah-2x3", options),
                          miqd::archive::Grid({.cells_per_dim = {8, 8}}), std::move(emitters));
  algo.initialise();
  for (int i = 0; i < 2; ++i) algo.step();
  if (std::get<1>(algo.emitters()).last_stats().critic_steps == 0) throw std::runtime_error(name + ": no training");
  std::printf("  ok  %-96s elites %zu\n", name.c_str(), algo.archive().size());
}
}  // namespace

void mujoco_row() {
  using Env = miqd::env::mujoco::MaMuJoCo;
  std::printf("MaMuJoCo halfcheetah-2x3 (50-step episodes)\n");
  run_task<alg::MiqdParts<Env>>("MiqdParts<MaMuJoCo> (MiqdEmitterParams::small())",
                                alg::miqd_emitters(alg::MiqdEmitter<>(alg::MiqdEmitterParams::small(), fragments())));
  run_task<alg::DcgMapElitesParts<Env>>("DcgMapElitesParts<MaMuJoCo> (DcgEmitterParams::small())",
                                        alg::dcg_me_emitters(alg::DcgEmitterParams::small()));
}
#else
void mujoco_row() { std::printf("MaMuJoCo: miqd was installed without MuJoCo, no row\n"); }
#endif

}  // namespace consumer
