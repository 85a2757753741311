/**
 * @file
 * @brief Allocation-free matrix products for the batch passes of miqd::nn::Mlp.
 *
 * Eigen 3.4 allocates the packing buffers of a general matrix product on every call once
 * they exceed EIGEN_STACK_ALLOCATION_LIMIT (128 KiB), which a 256 x 256 x 256 float
 * product does. With glibc's default thresholds each of those allocations is an mmap and
 * the pages fault back in: on the project's machine that made a critic step about 3x
 * slower. A GemmPlan owns the packing buffers (sized once, for the largest shape a call
 * site sees) and calls Eigen's own blocked kernel with them, so the result is Eigen's
 * arithmetic without the allocations. The kernel is reached through Eigen's internal
 * interface, which is stable across the 3.4 series; other versions use plain products.
 *
 * Where the build targets AVX-512 (examples and benchmarks are built with -march=native),
 * single-precision products with at least 32 output rows go to PackedGemm instead
 * (gemm_kernel.hpp), about 1.4-1.8x Eigen's rate on the critics' and actors' layers
 * (`bench_gemm` measures both side by side). The two paths round differently, so a run's
 * numbers depend on the instruction set the program was built for; within one build they
 * depend on the shapes alone, never on threads.
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <memory>
#include <type_traits>

#include <Eigen/Core>

#include <miqd/nn/detail/gemm_kernel.hpp>

#if EIGEN_VERSION_AT_LEAST(3, 4, 0) && !EIGEN_VERSION_AT_LEAST(3, 4, 90)
#define MIQD_NN_GEMM_PLAN 1
#else
#define MIQD_NN_GEMM_PLAN 0
#endif

namespace miqd::nn::detail {

/// Storage order of an operand as seen by the product (a transposed column-major matrix
/// is a row-major one over the same memory).
enum class Op { plain, transposed };

/**
 * Matrix products of one call site with buffers that persist between calls.
 *
 * @tparam T scalar type.
 * @tparam UsePackedKernel whether single-precision products go to PackedGemm where it
 *         applies (the default; `false` keeps Eigen's kernel everywhere, the reference that
 *         `bench_gemm` and the tests compare against).
 */
template <class T, bool UsePackedKernel = true>
class GemmPlan {
 public:
  GemmPlan() = default;
  // The buffers belong to one workspace; a copied workspace plans its own on first use.
  GemmPlan(const GemmPlan&) {}
  GemmPlan& operator=(const GemmPlan&) {
    reset();
    return *this;
  }
  GemmPlan(GemmPlan&&) noexcept = default;
  GemmPlan& operator=(GemmPlan&&) noexcept = default;
  ~GemmPlan() = default;

  /// Sizes the buffers for products of up to m x n with inner dimension k.
  void reserve(Eigen::Index m, Eigen::Index n, Eigen::Index k) {
#if MIQD_NN_GEMM_PLAN
    if (blocking_ && m <= m_ && n <= n_ && k <= k_) return;
    m_ = std::max(m, m_);
    n_ = std::max(n, n_);
    k_ = std::max(k, k_);
    blocking_ = std::make_unique<Blocking>(m_, n_, k_, 1, true);
    blocking_->allocateAll();
#else
    (void)m, (void)n, (void)k;
#endif
  }

  void reset() noexcept {
#if MIQD_NN_GEMM_PLAN
    blocking_.reset();
    m_ = n_ = k_ = 0;
#endif
  }

  /**
   * C = op(A) * op(B) (accumulate: C += ...), all column-major with unit inner stride.
   * A is `a_rows x a_cols` in memory (leading dimension a_rows), likewise B; C is m x n.
   * `epilogue` adds a bias first (C = bias + op(A) op(B), whatever `accumulate` says) and
   * applies a ReLU or a gate last; the packed kernel does it while storing each block, the
   * other paths in passes of their own, with the same operations.
   */
  template <Op OpA, Op OpB, class DC>
  void run(const T* a, Eigen::Index a_rows, Eigen::Index a_cols, const T* b, Eigen::Index b_rows,
           Eigen::Index b_cols, Eigen::MatrixBase<DC>& c, bool accumulate, const Epilogue<T>& epilogue = {}) {
    const Eigen::Index m = OpA == Op::plain ? a_rows : a_cols;
    const Eigen::Index k = OpA == Op::plain ? a_cols : a_rows;
    const Eigen::Index n = OpB == Op::plain ? b_cols : b_rows;
#if MIQD_NN_GEMM_KERNEL
    // Single precision on AVX-512, wide enough outputs: the packed kernel (gemm_kernel.hpp).
    if constexpr (UsePackedKernel && std::is_same_v<T, float>) {
      if (PackedGemm::applies(m, n, k) && c.derived().innerStride() == 1) {
        constexpr auto ka = OpA == Op::plain ? KernelOp::plain : KernelOp::transposed;
        constexpr auto kb = OpB == Op::plain ? KernelOp::plain : KernelOp::transposed;
        packed_.template run<ka, kb>(a, a_rows, b, b_rows, c.derived().data(), c.derived().outerStride(),
                                     static_cast<int>(m), static_cast<int>(n), static_cast<int>(k), accumulate,
                                     epilogue);
        return;
      }
    }
#endif
    if (epilogue.bias != nullptr) {
      c.colwise() = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, 1>>(epilogue.bias, m);
      accumulate = true;
    }
    product<OpA, OpB>(a, a_rows, a_cols, b, b_rows, b_cols, c, accumulate, m, n, k);
    if (epilogue.relu) c = c.cwiseMax(T(0));
    if (epilogue.gate != nullptr) {
      const Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>, 0, Eigen::OuterStride<>> gate(
          epilogue.gate, m, n, Eigen::OuterStride<>(c.derived().outerStride()));
      c = (gate.array() > T(0)).select(c, T(0));
    }
  }

 private:
  // C (+)= op(A) op(B) by Eigen's kernel, with this plan's buffers where Eigen allows.
  template <Op OpA, Op OpB, class DC>
  void product(const T* a, Eigen::Index a_rows, Eigen::Index a_cols, const T* b, Eigen::Index b_rows,
               Eigen::Index b_cols, Eigen::MatrixBase<DC>& c, bool accumulate, Eigen::Index m, Eigen::Index n,
               Eigen::Index k) {
    using ConstMap = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>>;
    ConstMap ma(a, a_rows, a_cols), mb(b, b_rows, b_cols);
#if MIQD_NN_GEMM_PLAN
    // Eigen's product turns into a matrix-vector or coefficient-wise product below these
    // sizes; there it allocates nothing, so the plain expression is used.
    const bool blocked = m > 1 && n > 1 && k > 0 && m + n + k >= EIGEN_GEMM_TO_COEFFBASED_THRESHOLD;
    if (blocked) {
      reserve(m, n, k);
      if (!accumulate) c.setZero();
      constexpr int lhs_order = OpA == Op::plain ? Eigen::ColMajor : Eigen::RowMajor;
      constexpr int rhs_order = OpB == Op::plain ? Eigen::ColMajor : Eigen::RowMajor;
      Eigen::internal::general_matrix_matrix_product<Eigen::Index, T, lhs_order, false, T,
                                                     rhs_order, false, Eigen::ColMajor, 1>::
          run(m, n, k, a, a_rows, b, b_rows, c.derived().data(), 1, c.derived().outerStride(),
              T(1), *blocking_, nullptr);
      return;
    }
#else
    (void)m, (void)n, (void)k;
#endif
    auto assign = [&](const auto& lhs, const auto& rhs) {
      if (accumulate) {
        c.noalias() += lhs * rhs;
      } else {
        c.noalias() = lhs * rhs;
      }
    };
    if constexpr (OpA == Op::plain && OpB == Op::plain) {
      assign(ma, mb);
    } else if constexpr (OpA == Op::plain) {
      assign(ma, mb.transpose());
    } else if constexpr (OpB == Op::plain) {
      assign(ma.transpose(), mb);
    } else {
      assign(ma.transpose(), mb.transpose());
    }
  }

#if MIQD_NN_GEMM_PLAN
  using Blocking = Eigen::internal::gemm_blocking_space<Eigen::ColMajor, T, T, Eigen::Dynamic,
                                                        Eigen::Dynamic, Eigen::Dynamic>;
  std::unique_ptr<Blocking> blocking_;
  Eigen::Index m_ = 0, n_ = 0, k_ = 0;
#endif
#if MIQD_NN_GEMM_KERNEL
  PackedGemm packed_;
#endif
};

}  // namespace miqd::nn::detail
