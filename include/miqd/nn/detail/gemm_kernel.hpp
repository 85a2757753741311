/**
 * @file
 * @brief A single-precision matrix product with an AVX-512 micro-kernel, for the
 * 256-wide layers of the critics (miqd::nn::detail::GemmPlan uses it where it applies).
 *
 * Eigen 3.4's kernel for AVX-512 floats computes 48 x 4 blocks of C (12 accumulator
 * registers of 16 floats) and reaches about 140 GFLOP/s per core on 256 x 256 x 256
 * products on the project's machine. This one computes 32 x 12 blocks (24 accumulators,
 * one pair of A loads and 12 broadcasts of B per k), which keeps both FMA pipes busy:
 * `bench_gemm` measures 1.4-1.8x Eigen's rate on the critics' products and on the actors'
 * 64-row ones (90-98 % of the FMA peak on the 256-deep ones).
 *
 * Layout: for each block of KC values of k and each block of MC rows of A, each
 * micro-kernel call multiplies one panel of MR rows of op(A) by NR columns of op(B), both
 * read where they are stored when they can be, as BLIS's kernels for small products do:
 * NR columns of a plain B are NR runs of consecutive k, those of a transposed B NR
 * consecutive floats per k, and a full panel of a plain A is MR consecutive floats per k,
 * a column of A apart. Only a transposed A (the weights of an input gradient) and a last
 * panel of fewer than MR rows are packed, k-major and zero-padded, through 16 x 16
 * in-register transposes. The layers here are small (at most 256 x 256 floats, which stay
 * in L2), so packing bought no locality and cost 10-11 % of a MIQD iteration under `perf`
 * (copies whose loads missed the cache, with no arithmetic to hide them) where the
 * micro-kernels' loads of the same floats overlap their FMAs. The sum over k runs in
 * ascending order within a block, and blocks are added to C in ascending order, so the
 * result depends on the shapes alone (not on threads, alignment or where an operand is
 * read from).
 *
 * A layer's bias and ReLU, and the ReLU's derivative on the way back, are applied as each
 * block is stored (Epilogue), which saves the passes over the output they took on their
 * own.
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

/**
 * What the product does with C besides the sum: a layer's bias and activation, so that
 * they are applied while each block of C is in registers instead of in passes of their own
 * over the whole output. Each is the same floating-point operation as the separate pass it
 * replaces, so the bits are those of the unfused sequence.
 */
template <class T>
struct Epilogue {
  /// m values, or nullptr: C = bias + op(A) op(B) (as if C had been set to the bias and
  /// the product accumulated onto it).
  const T* bias = nullptr;
  /// C = max(0, C) at the end (Eigen's cwiseMax(0) with its operand order, which keeps a
  /// NaN).
  bool relu = false;
  /// m x n with C's leading dimension, or nullptr: C = gate > 0 ? C : 0 at the end (the
  /// ReLU's derivative, read from the layer's output).
  const T* gate = nullptr;
};

#if MIQD_NN_GEMM_KERNEL

/// Whether an operand is read as stored (column-major) or transposed.
enum class KernelOp { plain, transposed };

class PackedGemm {
 public:
  static constexpr int mr = 32;   ///< rows of a micro-kernel block (2 AVX-512 registers)
  static constexpr int nr = 12;   ///< columns of a micro-kernel block
  static constexpr int kc = 256;  ///< depth of a block of k
  static constexpr int mc = 256;  ///< rows of a block of A

  /// Whether the kernel is worth it for an m x n product of depth k (narrow outputs, such
  /// as a critic's single Q row or an input gradient of 25 rows, stay with Eigen).
  static constexpr bool applies(Eigen::Index m, Eigen::Index n, Eigen::Index k) noexcept {
    return m >= mr && n >= 4 && k >= 16;
  }

  /// Sizes the packing buffer for products up to m rows of depth k.
  void reserve(Eigen::Index m, Eigen::Index k) {
    const std::size_t depth = static_cast<std::size_t>(std::min<Eigen::Index>(k, kc));
    const std::size_t rows = static_cast<std::size_t>((std::min<Eigen::Index>(m, mc) + mr - 1) / mr * mr);
    if (a_.size() < rows * depth) a_.resize(rows * depth);
  }

  /**
   * C (m x n, column-major, leading dimension ldc) = op(A) op(B), or C += op(A) op(B) when
   * `accumulate`. A is stored column-major with leading dimension lda (m x k when plain,
   * k x m when transposed); likewise B (k x n or n x k).
   */
  template <KernelOp OpA, KernelOp OpB>
  void run(const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t ldb, float* c, std::ptrdiff_t ldc,
           int m, int n, int k, bool accumulate, const Epilogue<float>& epilogue = {}) {
    reserve(m, k);
    if (k == 0) {
      for (int j = 0; j < n; ++j) {
        float* cj = c + j * ldc;
        if (epilogue.bias != nullptr) {
          std::copy(epilogue.bias, epilogue.bias + m, cj);
        } else if (!accumulate) {
          std::fill(cj, cj + m, 0.0f);
        }
        for (int i = 0; i < m; ++i) {
          if (epilogue.relu) cj[i] = std::max(cj[i], 0.0f);
          if (epilogue.gate != nullptr && !(epilogue.gate[j * ldc + i] > 0.0f)) cj[i] = 0.0f;
        }
      }
      return;
    }
    const int panels_b = (n + nr - 1) / nr;
    // The micro-kernels read op(B) where it is stored: 12 columns of a plain B are 12
    // runs of consecutive k, and 12 columns of a transposed B are 12 consecutive floats per
    // k, both of which stay in L1 while the panels of A pass by.
    constexpr bool b_columns_apart = OpB == KernelOp::plain;
    for (int p0 = 0; p0 < k; p0 += kc) {
      const int depth = std::min(kc, k - p0);
      Store store;
      // A bias replaces C's old values, as not accumulating does.
      store.overwrite = p0 == 0 && (!accumulate || epilogue.bias != nullptr);
      const bool first = p0 == 0, last = p0 + depth == k;
      store.relu = last && epilogue.relu;
      for (int i0 = 0; i0 < m; i0 += mc) {
        const int rows = std::min(mc, m - i0);
        const int panels_a = (rows + mr - 1) / mr;
        // A plain A's full panels are read in place too (mr consecutive floats per k, one
        // column of A apart); a transposed A's panels, and a last panel of fewer than mr
        // rows (zero-padded), are packed first.
        auto in_place = [&](int row) { return OpA == KernelOp::plain && m - row >= mr; };
        for (int r = 0; r < panels_a; ++r) {
          const int row = i0 + r * mr;
          if (!in_place(row)) pack_a<OpA>(a, lda, p0, depth, row, std::min(mr, m - row), r);
        }
        for (int q = 0; q < panels_b; ++q) {
          const int j0 = q * nr, width = std::min(nr, n - j0);
          const float* bq = b_columns_apart ? b + j0 * ldb + p0 : b + p0 * ldb + j0;
          for (int r = 0; r < panels_a; ++r) {
            const int row = i0 + r * mr, height = std::min(mr, m - row);
            const float* pa = in_place(row) ? a + p0 * lda + row : a_.data() + static_cast<std::size_t>(r) * mr * depth;
            const std::ptrdiff_t a_stride = in_place(row) ? lda : mr;
            const __mmask16 low = rows_mask(height), high = rows_mask(height - 16);
            store.bias = first && epilogue.bias != nullptr ? epilogue.bias + row : nullptr;
            store.gate = last && epilogue.gate != nullptr ? epilogue.gate + j0 * ldc + row : nullptr;
            micro_kernels<b_columns_apart>()[static_cast<std::size_t>(width - 1)](
                depth, pa, a_stride, bq, ldb, c + j0 * ldc + row, ldc, low, high, store);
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
      const __mmask16 low = rows_mask(height), high = rows_mask(height - 16);
      for (int p = 0; p < depth; ++p) {
        const float* src = a + (p0 + p) * lda + row0;
        _mm512_store_ps(dst + p * mr, _mm512_maskz_loadu_ps(low, src));
        _mm512_store_ps(dst + p * mr + 16, _mm512_maskz_loadu_ps(high, src + 16));
      }
    } else {
      // The panel's rows are columns of the stored matrix: 16 x 16 tiles through registers.
      for (int half = 0; half < 2; ++half) {
        const int rows = std::clamp(height - 16 * half, 0, 16);
        if (rows == 0) {  // padding only
          for (int p = 0; p < depth; ++p) _mm512_store_ps(dst + p * mr + 16, _mm512_setzero_ps());
          continue;
        }
        for (int p = 0; p < depth; p += 16) {
          transpose_tile(a + (row0 + 16 * half) * lda + p0 + p, lda, rows, std::min(16, depth - p),
                         dst + p * mr + 16 * half, mr, 0xFFFF, true);
        }
      }
    }
  }

  // The first `count` (0 to 16) lanes set.
  static __mmask16 rows_mask(int count) noexcept {
    return count >= 16 ? __mmask16(0xFFFF) : count <= 0 ? __mmask16(0) : __mmask16((1u << count) - 1u);
  }

  // Writes the transpose of a `vectors` (1 to 16) x `length` tile (vector v: `length` <= 16
  // consecutive floats at src + v * ld; the vectors up to 16 read as zeros) as `length`
  // rows of the vectors' values, row p at dst + p * dst_stride under `lanes` (aligned
  // stores when `aligned`).
  [[gnu::always_inline]] static inline void transpose_tile(const float* src, std::ptrdiff_t ld, int vectors,
                                                          int length, float* dst, std::ptrdiff_t dst_stride,
                                                          __mmask16 lanes, bool aligned) {
    // Missing vectors are masked loads of nothing (from the last present vector's address,
    // so that every address is inside the operand): no branch per vector.
    const __mmask16 along = rows_mask(length);
    const float* last = src + (vectors - 1) * ld;
    __m512 r[16];
    for (int v = 0; v < 16; ++v) {
      const bool present = v < vectors;
      r[v] = _mm512_maskz_loadu_ps(present ? along : __mmask16(0), present ? src + v * ld : last);
    }
    transpose16(r);
    for (int p = 0; p < length; ++p) {
      if (aligned) {
        _mm512_store_ps(dst + p * dst_stride, r[p]);
      } else {
        _mm512_mask_storeu_ps(dst + p * dst_stride, lanes, r[p]);
      }
    }
  }

  // In-register transpose of 16 vectors of 16 floats: afterwards r[i][j] is the old r[j][i].
  // The zero-masked forms with every lane selected are the plain shuffles: GCC 12's plain
  // intrinsics merge into an undefined register and trip its -Wuninitialized.
  [[gnu::always_inline]] static inline void transpose16(__m512 (&r)[16]) {
    constexpr __mmask16 all = 0xFFFF;
    constexpr __mmask8 all_pd = 0xFF;
    __m512 t[16];
    for (int i = 0; i < 16; i += 2) {  // pairs of rows, interleaved within 128-bit lanes
      t[i] = _mm512_maskz_unpacklo_ps(all, r[i], r[i + 1]);
      t[i + 1] = _mm512_maskz_unpackhi_ps(all, r[i], r[i + 1]);
    }
    __m512 u[16];
    for (int i = 0; i < 16; i += 4) {  // u[i + e], lane L: rows i .. i+3 at column 4L + e
      const __m512d t0 = _mm512_castps_pd(t[i]), t1 = _mm512_castps_pd(t[i + 1]);
      const __m512d t2 = _mm512_castps_pd(t[i + 2]), t3 = _mm512_castps_pd(t[i + 3]);
      u[i] = _mm512_castpd_ps(_mm512_maskz_unpacklo_pd(all_pd, t0, t2));
      u[i + 1] = _mm512_castpd_ps(_mm512_maskz_unpackhi_pd(all_pd, t0, t2));
      u[i + 2] = _mm512_castpd_ps(_mm512_maskz_unpacklo_pd(all_pd, t1, t3));
      u[i + 3] = _mm512_castpd_ps(_mm512_maskz_unpackhi_pd(all_pd, t1, t3));
    }
    for (int e = 0; e < 4; ++e) {  // gather lane L of u[e], u[4 + e], u[8 + e], u[12 + e]
      const __m512 v0 = _mm512_maskz_shuffle_f32x4(all, u[e], u[4 + e], 0x88);
      const __m512 v1 = _mm512_maskz_shuffle_f32x4(all, u[e], u[4 + e], 0xdd);
      const __m512 v2 = _mm512_maskz_shuffle_f32x4(all, u[8 + e], u[12 + e], 0x88);
      const __m512 v3 = _mm512_maskz_shuffle_f32x4(all, u[8 + e], u[12 + e], 0xdd);
      r[e] = _mm512_maskz_shuffle_f32x4(all, v0, v2, 0x88);
      r[4 + e] = _mm512_maskz_shuffle_f32x4(all, v1, v3, 0x88);
      r[8 + e] = _mm512_maskz_shuffle_f32x4(all, v0, v2, 0xdd);
      r[12 + e] = _mm512_maskz_shuffle_f32x4(all, v1, v3, 0xdd);
    }
  }

  // How a micro-kernel stores its block: C = sum (overwrite, with the bias added first
  // when there is one) or C += sum, then the ReLU or the gate (pointers offset to the
  // block's first entry).
  struct Store {
    bool overwrite = false;
    const float* bias = nullptr;
    bool relu = false;
    const float* gate = nullptr;
  };

  // One mr x N block of C from an A panel (mr floats per k, `a_stride` apart) and N
  // columns of op(B): op(B)[k, j] at pb[j * b_stride + k] when the columns are apart (a
  // plain B), at pb[k * b_stride + j] otherwise (a transposed B).
  template <int N, bool ColumnsApart>
  static void micro_kernel(int depth, const float* __restrict pa, std::ptrdiff_t a_stride, const float* __restrict pb,
                           std::ptrdiff_t b_stride, float* c, std::ptrdiff_t ldc, __mmask16 low, __mmask16 high,
                           const Store& store) {
    // Every loop over the block's columns is unrolled in full, so that the accumulators
    // stay in registers (left as loops, GCC zeroes them in memory with two memset calls
    // per block).
    __m512 lo[N], hi[N];
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) {
      lo[j] = _mm512_setzero_ps();
      hi[j] = _mm512_setzero_ps();
    }
    for (int p = 0; p < depth; ++p) {
      const __m512 a0 = _mm512_loadu_ps(pa), a1 = _mm512_loadu_ps(pa + 16);
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        const __m512 bj = _mm512_set1_ps(ColumnsApart ? pb[j * b_stride] : pb[j]);
        lo[j] = _mm512_fmadd_ps(a0, bj, lo[j]);
        hi[j] = _mm512_fmadd_ps(a1, bj, hi[j]);
      }
      pa += a_stride;
      pb += ColumnsApart ? 1 : b_stride;
    }
    const __m512 zero = _mm512_setzero_ps();
    if (store.bias != nullptr) {
      const __m512 b0 = _mm512_maskz_loadu_ps(low, store.bias), b1 = _mm512_maskz_loadu_ps(high, store.bias + 16);
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        lo[j] = _mm512_add_ps(b0, lo[j]);
        hi[j] = _mm512_add_ps(b1, hi[j]);
      }
    }
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) {
      float* cj = c + j * ldc;
      if (!store.overwrite) {
        lo[j] = _mm512_add_ps(_mm512_maskz_loadu_ps(low, cj), lo[j]);
        hi[j] = _mm512_add_ps(_mm512_maskz_loadu_ps(high, cj + 16), hi[j]);
      }
      if (store.relu) {
        lo[j] = _mm512_max_ps(zero, lo[j]);
        hi[j] = _mm512_max_ps(zero, hi[j]);
      }
      if (store.gate != nullptr) {
        const float* gj = store.gate + j * ldc;
        lo[j] = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(zero, _mm512_maskz_loadu_ps(low, gj), _CMP_LT_OQ), lo[j]);
        hi[j] = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(zero, _mm512_maskz_loadu_ps(high, gj + 16), _CMP_LT_OQ), hi[j]);
      }
      _mm512_mask_storeu_ps(cj, low, lo[j]);
      _mm512_mask_storeu_ps(cj + 16, high, hi[j]);
    }
  }

  using MicroKernel = void (*)(int, const float*, std::ptrdiff_t, const float*, std::ptrdiff_t, float*,
                               std::ptrdiff_t, __mmask16, __mmask16, const Store&);
  template <bool ColumnsApart, int... I>
  static constexpr std::array<MicroKernel, sizeof...(I)> kernels(std::integer_sequence<int, I...>) {
    return {&micro_kernel<I + 1, ColumnsApart>...};
  }
  // One instance per panel width, 1 to nr (the last panel of B may be narrower).
  template <bool ColumnsApart>
  static const std::array<MicroKernel, nr>& micro_kernels() noexcept {
    static constexpr std::array<MicroKernel, nr> table = kernels<ColumnsApart>(std::make_integer_sequence<int, nr>{});
    return table;
  }

  std::vector<float, Eigen::aligned_allocator<float>> a_;  // packed panels of A
};

#endif  // MIQD_NN_GEMM_KERNEL

}  // namespace miqd::nn::detail
