/**
 * @file
 * @brief A packed single-precision matrix product with an AVX-512 micro-kernel, for the
 * 256-wide layers of the critics (miqd::nn::detail::GemmPlan uses it where it applies).
 *
 * Eigen 3.4's kernel for AVX-512 floats computes 48 x 4 blocks of C (12 accumulator
 * registers of 16 floats) and reaches about 140 GFLOP/s per core on 256 x 256 x 256
 * products on the project's machine. This one computes 32 x 12 blocks (24 accumulators,
 * one pair of A loads and 12 broadcasts of B per k), which keeps both FMA pipes busy:
 * `bench_gemm` measures 1.1-1.3x Eigen's rate on the critics' products, and about the same
 * rate as Eigen on the actors' 64-row ones.
 *
 * Layout (as BLIS arranges a product): for each block of KC values of k, op(B) is packed
 * into panels of NR columns, k-major; for each block of MC rows, op(A) is packed into
 * panels of MR rows, k-major and zero-padded; each micro-kernel call then multiplies one A
 * panel by one B panel, from L1 and L2. The sum over k runs in ascending order within a
 * block, and blocks are added to C in ascending order, so the result depends on the shapes
 * alone (not on threads or alignment).
 */
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <utility>
#include <vector>

#include <Eigen/Core>

#if defined(__AVX512F__)
#include <immintrin.h>
#define MIQD_NN_GEMM_KERNEL 1
#else
#define MIQD_NN_GEMM_KERNEL 0
#endif

namespace miqd::nn::detail {

#if MIQD_NN_GEMM_KERNEL

/// Whether an operand is read as stored (column-major) or transposed.
enum class KernelOp { plain, transposed };

class PackedGemm {
 public:
  static constexpr int mr = 32;   ///< rows of a micro-kernel block (2 AVX-512 registers)
  static constexpr int nr = 12;   ///< columns of a micro-kernel block
  static constexpr int kc = 256;  ///< depth of a packed block
  static constexpr int mc = 256;  ///< rows of a packed block of A

  /// Whether the kernel is worth it for an m x n product of depth k (narrow outputs, such
  /// as a critic's single Q row or an input gradient of 25 rows, stay with Eigen).
  static constexpr bool applies(Eigen::Index m, Eigen::Index n, Eigen::Index k) noexcept {
    return m >= mr && n >= 4 && k >= 16;
  }

  /// Sizes the packing buffers for products up to m x n of depth k.
  void reserve(Eigen::Index m, Eigen::Index n, Eigen::Index k) {
    const std::size_t depth = static_cast<std::size_t>(std::min<Eigen::Index>(k, kc));
    const std::size_t rows = static_cast<std::size_t>((std::min<Eigen::Index>(m, mc) + mr - 1) / mr * mr);
    const std::size_t cols = static_cast<std::size_t>((n + nr - 1) / nr * nr);
    if (a_.size() < rows * depth) a_.resize(rows * depth);
    if (b_.size() < cols * depth) b_.resize(cols * depth);
  }

  /**
   * C (m x n, column-major, leading dimension ldc) = op(A) op(B), or C += op(A) op(B) when
   * `accumulate`. A is stored column-major with leading dimension lda (m x k when plain,
   * k x m when transposed); likewise B (k x n or n x k).
   */
  template <KernelOp OpA, KernelOp OpB>
  void run(const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t ldb, float* c, std::ptrdiff_t ldc,
           int m, int n, int k, bool accumulate) {
    reserve(m, n, k);
    if (k == 0) {
      if (!accumulate) {
        for (int j = 0; j < n; ++j) std::fill(c + j * ldc, c + j * ldc + m, 0.0f);
      }
      return;
    }
    const int panels_b = (n + nr - 1) / nr;
    for (int p0 = 0; p0 < k; p0 += kc) {
      const int depth = std::min(kc, k - p0);
      for (int q = 0; q < panels_b; ++q) pack_b<OpB>(b, ldb, p0, depth, q * nr, std::min(nr, n - q * nr), q);
      const bool overwrite = p0 == 0 && !accumulate;
      for (int i0 = 0; i0 < m; i0 += mc) {
        const int rows = std::min(mc, m - i0);
        const int panels_a = (rows + mr - 1) / mr;
        for (int r = 0; r < panels_a; ++r) {
          pack_a<OpA>(a, lda, p0, depth, i0 + r * mr, std::min(mr, m - i0 - r * mr), r);
        }
        for (int q = 0; q < panels_b; ++q) {
          const int j0 = q * nr, width = std::min(nr, n - j0);
          const float* bq = b_.data() + static_cast<std::size_t>(q) * nr * depth;
          for (int r = 0; r < panels_a; ++r) {
            const int row = i0 + r * mr, height = std::min(mr, m - row);
            const __mmask16 low = height >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << height) - 1u);
            const __mmask16 high = height >= 32   ? __mmask16(0xFFFF)
                                   : height <= 16 ? __mmask16(0)
                                                  : __mmask16((1u << (height - 16)) - 1u);
            micro_kernels()[static_cast<std::size_t>(width - 1)](
                depth, a_.data() + static_cast<std::size_t>(r) * mr * depth, bq, c + j0 * ldc + row, ldc, low, high,
                overwrite);
          }
        }
      }
    }
  }

 private:
  // op(A)[row0 .. row0+height, p0 .. p0+depth] into panel r: for each k, mr values (zeros
  // below `height`).
  template <KernelOp OpA>
  void pack_a(const float* a, std::ptrdiff_t lda, int p0, int depth, int row0, int height, int r) {
    float* dst = a_.data() + static_cast<std::size_t>(r) * mr * depth;
    if constexpr (OpA == KernelOp::plain) {
      for (int p = 0; p < depth; ++p) {
        const float* src = a + (p0 + p) * lda + row0;
        float* out = dst + p * mr;
        std::copy(src, src + height, out);
        std::fill(out + height, out + mr, 0.0f);
      }
    } else {
      for (int i = 0; i < height; ++i) {
        const float* src = a + (row0 + i) * lda + p0;
        for (int p = 0; p < depth; ++p) dst[p * mr + i] = src[p];
      }
      for (int i = height; i < mr; ++i) {
        for (int p = 0; p < depth; ++p) dst[p * mr + i] = 0.0f;
      }
    }
  }

  // op(B)[p0 .. p0+depth, col0 .. col0+width] into panel q: for each k, `width` values.
  template <KernelOp OpB>
  void pack_b(const float* b, std::ptrdiff_t ldb, int p0, int depth, int col0, int width, int q) {
    float* dst = b_.data() + static_cast<std::size_t>(q) * nr * depth;
    if constexpr (OpB == KernelOp::plain) {
      for (int j = 0; j < width; ++j) {
        const float* src = b + (col0 + j) * ldb + p0;
        for (int p = 0; p < depth; ++p) dst[p * width + j] = src[p];
      }
    } else {
      for (int p = 0; p < depth; ++p) {
        const float* src = b + (p0 + p) * ldb + col0;
        std::copy(src, src + width, dst + p * width);
      }
    }
  }

  // One mr x N block of C from an A panel (mr per k) and a B panel (N per k).
  template <int N>
  static void micro_kernel(int depth, const float* __restrict pa, const float* __restrict pb, float* c,
                           std::ptrdiff_t ldc, __mmask16 low, __mmask16 high, bool overwrite) {
    __m512 lo[N], hi[N];
    for (int j = 0; j < N; ++j) {
      lo[j] = _mm512_setzero_ps();
      hi[j] = _mm512_setzero_ps();
    }
    for (int p = 0; p < depth; ++p) {
      const __m512 a0 = _mm512_load_ps(pa), a1 = _mm512_load_ps(pa + 16);
      for (int j = 0; j < N; ++j) {
        const __m512 bj = _mm512_set1_ps(pb[j]);
        lo[j] = _mm512_fmadd_ps(a0, bj, lo[j]);
        hi[j] = _mm512_fmadd_ps(a1, bj, hi[j]);
      }
      pa += mr;
      pb += N;
    }
    for (int j = 0; j < N; ++j) {
      float* cj = c + j * ldc;
      if (!overwrite) {
        lo[j] = _mm512_add_ps(_mm512_maskz_loadu_ps(low, cj), lo[j]);
        hi[j] = _mm512_add_ps(_mm512_maskz_loadu_ps(high, cj + 16), hi[j]);
      }
      _mm512_mask_storeu_ps(cj, low, lo[j]);
      _mm512_mask_storeu_ps(cj + 16, high, hi[j]);
    }
  }

  using MicroKernel = void (*)(int, const float*, const float*, float*, std::ptrdiff_t, __mmask16, __mmask16, bool);
  template <int... I>
  static constexpr std::array<MicroKernel, sizeof...(I)> kernels(std::integer_sequence<int, I...>) {
    return {&micro_kernel<I + 1>...};
  }
  // One instance per panel width, 1 to nr (the last panel of B may be narrower).
  static const std::array<MicroKernel, nr>& micro_kernels() noexcept {
    static constexpr std::array<MicroKernel, nr> table = kernels(std::make_integer_sequence<int, nr>{});
    return table;
  }

  std::vector<float, Eigen::aligned_allocator<float>> a_, b_;
};

#endif  // MIQD_NN_GEMM_KERNEL

}  // namespace miqd::nn::detail
