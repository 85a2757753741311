#include <doctest/doctest.h>

#include <miqd/nn/detail/gemm.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <type_traits>

namespace {

using miqd::nn::detail::GemmPlan;
using miqd::nn::detail::Op;
using Matf = Eigen::MatrixXf;
using Matd = Eigen::MatrixXd;

// op(A) op(B) through GemmPlan<float> against the same product in double, for C with two
// rows more than the product (an outer stride of m + 2) whose extra rows must not change.
template <Op OpA, Op OpB>
double worst_error(GemmPlan<float>& plan, int m, int n, int k, bool accumulate) {
  const Matf a = OpA == Op::plain ? Matf::Random(m, k) : Matf::Random(k, m);
  const Matf b = OpB == Op::plain ? Matf::Random(k, n) : Matf::Random(n, k);
  Matf c = Matf::Random(m + 2, n);
  const Matf before = c;
  auto block = c.topRows(m);
  plan.run<OpA, OpB>(a.data(), a.rows(), a.cols(), b.data(), b.rows(), b.cols(), block, accumulate);
  const Matd ad = OpA == Op::plain ? Matd(a.cast<double>()) : Matd(a.cast<double>().transpose());
  const Matd bd = OpB == Op::plain ? Matd(b.cast<double>()) : Matd(b.cast<double>().transpose());
  Matd expected = ad * bd;
  if (accumulate) expected += before.topRows(m).cast<double>();
  CHECK(c.bottomRows(2) == before.bottomRows(2));
  // Each entry sums k products of values in [-1, 1] in float: the rounding error grows
  // at most like k * 2^-24 of the sum of magnitudes; scaled by sqrt(k), a few 1e-7.
  return (c.topRows(m).cast<double>() - expected).cwiseAbs().maxCoeff() / std::sqrt(double(std::max(k, 1)));
}

template <Op OpA, Op OpB>
void check_shapes() {
  GemmPlan<float> plan;  // one plan across shapes, as a workspace reuses it
  for (int m : {1, 6, 25, 31, 32, 33, 64, 100, 256, 300}) {
    for (int n : {1, 4, 5, 12, 13, 25, 256}) {
      for (int k : {1, 15, 16, 25, 256, 257, 600}) {
        for (bool accumulate : {false, true}) {
          CAPTURE(m);
          CAPTURE(n);
          CAPTURE(k);
          CAPTURE(accumulate);
          CHECK(worst_error<OpA, OpB>(plan, m, n, k, accumulate) < 2e-6);
        }
      }
    }
  }
}

}  // namespace

TEST_CASE("GemmPlan<float>: C = A B and C += A B match double products on every shape class") {
  check_shapes<Op::plain, Op::plain>();
}

TEST_CASE("GemmPlan<float>: C = A^T B matches double products") { check_shapes<Op::transposed, Op::plain>(); }

TEST_CASE("GemmPlan<float>: C = A B^T matches double products") { check_shapes<Op::plain, Op::transposed>(); }

TEST_CASE("GemmPlan<float>: C = A^T B^T matches double products") { check_shapes<Op::transposed, Op::transposed>(); }

TEST_CASE("GemmPlan<float>: the same product twice gives the same bits") {
  GemmPlan<float> plan, other;
  const Matf a = Matf::Random(256, 256), b = Matf::Random(256, 256);
  Matf c1(256, 256), c2(256, 256);
  plan.run<Op::plain, Op::plain>(a.data(), 256, 256, b.data(), 256, 256, c1, false);
  other.run<Op::plain, Op::plain>(a.data(), 256, 256, b.data(), 256, 256, c2, false);
  CHECK(c1 == c2);
}

TEST_CASE("GemmPlan<float>: the packed kernel, where the build has it, agrees with Eigen's kernel") {
  // The default plan against the reference plan that keeps Eigen's kernel everywhere, on the
  // critic's shapes (the second hidden layer's forward, weight and input gradients).
  GemmPlan<float> plan;
  GemmPlan<float, false> eigen;
  const Matf a = Matf::Random(256, 256), b = Matf::Random(256, 256);
  Matf ours(256, 256), reference(256, 256);
  plan.run<Op::plain, Op::transposed>(a.data(), 256, 256, b.data(), 256, 256, ours, false);
  eigen.run<Op::plain, Op::transposed>(a.data(), 256, 256, b.data(), 256, 256, reference, false);
  // Both are float sums of 256 products in [-1, 1]: they differ by rounding only.
  CHECK((ours - reference).cwiseAbs().maxCoeff() < 256 * 4 * 6e-8);
#if MIQD_NN_GEMM_KERNEL
  // The two kernels add the products in different orders; equal bits everywhere would mean
  // the packed kernel was not called.
  MESSAGE("this build multiplies with the packed AVX-512 kernel");
  CHECK(ours != reference);
#else
  MESSAGE("this build has no AVX-512: GemmPlan<float> uses Eigen's kernel");
  CHECK(ours == reference);
#endif
}

namespace {

using miqd::nn::detail::Epilogue;

// A bias, then a ReLU or a gate, fused into the product, against the passes it replaces
// (C = bias; C += op(A) op(B); C = max(C, 0) or C = gate > 0 ? C : 0): the same bits.
template <bool Packed, Op OpA, Op OpB>
void check_epilogue_matches_passes() {
  GemmPlan<float, Packed> fused, passes;
  for (int m : {6, 31, 32, 33, 64, 256, 300}) {
    for (int n : {1, 5, 12, 13, 256}) {
      for (int k : {0, 1, 15, 25, 256, 257, 600}) {
        CAPTURE(m);
        CAPTURE(n);
        CAPTURE(k);
        const Matf a = OpA == Op::plain ? Matf::Random(m, k) : Matf::Random(k, m);
        const Matf b = OpB == Op::plain ? Matf::Random(k, n) : Matf::Random(n, k);
        const Eigen::VectorXf bias = Eigen::VectorXf::Random(m);
        Matf gate = Matf::Random(m, n);
        gate(0, 0) = 0.0f;  // a zero output is not "> 0": its gradient is cut
        Matf expected(m, n), ours = Matf::Random(m, n);
        // Bias and ReLU (a layer's forward).
        expected.colwise() = bias;
        passes.template run<OpA, OpB>(a.data(), a.rows(), a.cols(), b.data(), b.rows(), b.cols(), expected, true);
        expected = expected.cwiseMax(0.0f);
        Epilogue<float> forward;
        forward.bias = bias.data();
        forward.relu = true;
        fused.template run<OpA, OpB>(a.data(), a.rows(), a.cols(), b.data(), b.rows(), b.cols(), ours, false,
                                     forward);
        CHECK(ours == expected);
        if (m * n >= 30) CHECK((ours.array() == 0.0f).any());  // the ReLU did cut
        // Gate (a ReLU layer's input gradient).
        passes.template run<OpA, OpB>(a.data(), a.rows(), a.cols(), b.data(), b.rows(), b.cols(), expected, false);
        expected = (gate.array() > 0.0f).select(expected, 0.0f);
        Epilogue<float> backward;
        backward.gate = gate.data();
        ours.setRandom();
        fused.template run<OpA, OpB>(a.data(), a.rows(), a.cols(), b.data(), b.rows(), b.cols(), ours, false,
                                     backward);
        CHECK(ours == expected);
      }
    }
  }
}

}  // namespace

TEST_CASE("GemmPlan<float>: a fused bias, ReLU or gate gives the bits of the separate passes") {
  check_epilogue_matches_passes<true, Op::plain, Op::plain>();
  check_epilogue_matches_passes<true, Op::transposed, Op::plain>();
  check_epilogue_matches_passes<true, Op::plain, Op::transposed>();
  check_epilogue_matches_passes<false, Op::plain, Op::plain>();
  check_epilogue_matches_passes<false, Op::transposed, Op::plain>();
}

#if MIQD_NN_GEMM_KERNEL
TEST_CASE("PackedGemm: each entry is a chain of fused multiply-adds in ascending k, block by block") {
  // The kernel's arithmetic written out element by element: within each block of kc values
  // of k, acc = fma(a_ip, b_pj, acc) from acc = 0 in ascending p, and the blocks added to C
  // in ascending order. Any slip in the packing (a transposed tile, a padded row, a panel
  // narrower than nr) moves a value and fails the equality.
  using miqd::nn::detail::KernelOp;
  using miqd::nn::detail::PackedGemm;
  auto run_case = [](auto opa, auto opb, int m, int n, int k, int pad, bool accumulate) {
    constexpr KernelOp ka = decltype(opa)::value, kb = decltype(opb)::value;
    CAPTURE(m);
    CAPTURE(n);
    CAPTURE(k);
    CAPTURE(pad);
    // Leading dimensions larger than the operands (views into bigger buffers).
    const int lda = (ka == KernelOp::plain ? m : k) + pad, ldb = (kb == KernelOp::plain ? k : n) + pad;
    const Matf a = Matf::Random(lda, ka == KernelOp::plain ? k : m);
    const Matf b = Matf::Random(ldb, kb == KernelOp::plain ? n : k);
    auto at = [&](int i, int p) { return ka == KernelOp::plain ? a(i, p) : a(p, i); };
    auto bt = [&](int p, int j) { return kb == KernelOp::plain ? b(p, j) : b(j, p); };
    const Matf before = Matf::Random(m + pad, n);
    Matf ours = before, expected = before;
    PackedGemm gemm;
    gemm.run<ka, kb>(a.data(), lda, b.data(), ldb, ours.data(), ours.rows(), m, n, k, accumulate);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < m; ++i) {
        for (int p0 = 0; p0 < k; p0 += PackedGemm::kc) {
          float acc = 0.0f;
          for (int p = p0; p < std::min(k, p0 + PackedGemm::kc); ++p) acc = std::fma(at(i, p), bt(p, j), acc);
          expected(i, j) = p0 == 0 && !accumulate ? acc : expected(i, j) + acc;
        }
      }
    }
    CHECK(ours == expected);  // rows m .. m + pad untouched as well
  };
  using P = std::integral_constant<KernelOp, KernelOp::plain>;
  using T = std::integral_constant<KernelOp, KernelOp::transposed>;
  for (int m : {32, 33, 47, 64, 100}) {
    for (int n : {4, 12, 13, 30}) {
      for (int k : {16, 17, 31, 256, 300}) {
        for (int pad : {0, 3}) {
          run_case(P{}, P{}, m, n, k, pad, false);
          run_case(T{}, P{}, m, n, k, pad, pad > 0);
          run_case(P{}, T{}, m, n, k, pad, false);
          run_case(T{}, T{}, m, n, k, pad, pad == 0);
        }
      }
    }
  }
}
#endif
