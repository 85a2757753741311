// expect: train the critic on a reward of 0
// RewardUse::replace with intrinsic::None would replace r by zeros.
#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/intrinsic/none.hpp>

using Emitter = miqd::algorithm::GradientEmitter<miqd::algorithm::Unconditioned<>, miqd::intrinsic::None<float>,
                                                 miqd::algorithm::ActorTargets, miqd::algorithm::RewardUse::replace>;

void build() { Emitter emitter; }
