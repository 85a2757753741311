// expect: would be computed for nothing
// RewardUse::none with a reward other than intrinsic::None: the reward would be built and
// never read. Refused by GradientEmitter, which names the uses to choose from.
#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/descriptor/fragment.hpp>
#include <miqd/intrinsic/novelty.hpp>

using Emitter = miqd::algorithm::GradientEmitter<
    miqd::algorithm::Unconditioned<miqd::descriptor::FragmentDescriptor>, miqd::intrinsic::Novelty<float>,
    miqd::algorithm::ActorTargets, miqd::algorithm::RewardUse::none>;

void build() { Emitter emitter; }
