// expect: PgEmitter<intrinsic::Novelty<float>, RewardUse::replace> is QD-PG's diversity critic
// A PgEmitter over a reward whose use is not named: refused, naming QD-PG's spelling.
#include <miqd/algorithm/pg_emitter.hpp>
#include <miqd/intrinsic/novelty.hpp>

void build() { miqd::algorithm::PgEmitter<miqd::intrinsic::Novelty<float>> emitter; }
