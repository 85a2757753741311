#include <doctest/doctest.h>

#include <miqd/nn/detail/gemm.hpp>

#include <Eigen/Core>

#include <cmath>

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
