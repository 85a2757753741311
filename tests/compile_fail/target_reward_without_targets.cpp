// expect: the Conditioning part gives none \(Unconditioned\)
// A BD-distance reward compares each transition with a target descriptor; a plain critic's
// conditioning gives none. Refused, naming the conditionings that do.
#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/intrinsic/bd_distance.hpp>

using Emitter = miqd::algorithm::GradientEmitter<miqd::algorithm::Unconditioned<>, miqd::intrinsic::BdDistance<float>,
                                                 miqd::algorithm::ActorTargets, miqd::algorithm::RewardUse::add>;

void build() { Emitter emitter; }
