// EvaluationCache: the two-entry cache of a session model's evaluations (evaluation_cache.hpp).
#include "evaluation_cache.hpp"

#include <utility>

namespace magrec::detail {

const CachedEvaluation* EvaluationCache::find(const Eigen::Vector4d& q,
                                              const Eigen::Matrix<double, kNumScalarBlocks, 1>& x) const {
  for (int k : {newest_, 1 - newest_}) {
    const auto slot = static_cast<std::size_t>(k);
    if (valid_[slot] && entries_[slot].q == q && entries_[slot].x == x) return &entries_[slot];
  }
  return nullptr;
}

const CachedEvaluation* EvaluationCache::newest() const {
  const auto slot = static_cast<std::size_t>(newest_);
  return valid_[slot] ? &entries_[slot] : nullptr;
}

void EvaluationCache::store(CachedEvaluation entry) {
  const auto other = static_cast<std::size_t>(newest_);
  newest_ = 1 - newest_;
  const auto slot = static_cast<std::size_t>(newest_);
  if (entry.jacobian.size() > 0 && valid_[other] && entries_[other].jacobian.size() > 0) {
    valid_[other] = false;
    entries_[other] = CachedEvaluation{};
  }
  entries_[slot] = std::move(entry);
  valid_[slot] = true;
}

}  // namespace magrec::detail
