// expect: TransitionTarget's are normalised
// MIQD's archive targets look up the elites nearest each target in the archive's space;
// DCG-ME's conditioning gives targets normalised to [-1, 1]. Refused, naming the fix.
#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/intrinsic/bd_distance.hpp>

using Emitter = miqd::algorithm::GradientEmitter<miqd::algorithm::TransitionTarget, miqd::intrinsic::BdDistance<float>,
                                                 miqd::algorithm::ArchiveTargets<>, miqd::algorithm::RewardUse::scale>;

void build() { Emitter emitter; }
