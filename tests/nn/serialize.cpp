// Binary round trips of networks and Adam state; truncated, corrupted and mismatched
// streams are rejected with the right error and leave the destination untouched.
#include <doctest/doctest.h>

#include <sstream>
#include <string>

#include <miqd/core/rng.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>
#include <miqd/nn/serialize.hpp>

#include "support/seed.hpp"

using miqd::nn::Activation;
using miqd::nn::Mlp;

namespace {

Mlp<float> trained_net(miqd::nn::Adam<float>& adam) {
  Mlp<float> net({3, 8, 2}, {Activation::tanh, Activation::identity});
  miqd::Rng rng(miqd::test::seed());
  miqd::nn::init_uniform_fan_in(net, rng);
  Eigen::VectorXf grad(net.num_parameters());
  Eigen::MatrixXf x = Eigen::MatrixXf::Random(3, 4);
  for (int i = 0; i < 3; ++i) {
    net.forward_batch(x);
    net.backward(Eigen::MatrixXf::Ones(2, 4), grad);
    adam.step(net.parameter_span(), grad);
  }
  return net;
}

}  // namespace

TEST_CASE("serialise: network and Adam state round trip through one stream") {
  miqd::nn::Adam<float> adam(3 * 8 + 8 + 8 * 2 + 2, {.lr = 0.01, .beta1 = 0.8});
  Mlp<float> net = trained_net(adam);
  std::stringstream ss;
  miqd::nn::save(ss, net);
  miqd::nn::save(ss, adam);

  Mlp<float> back = miqd::nn::load_mlp<float>(ss);
  CHECK(back.layout() == net.layout());
  CHECK(back.parameters() == net.parameters());
  miqd::nn::Adam<float> adam_back(net.num_parameters());
  miqd::nn::load(ss, adam_back);
  CHECK(adam_back.steps() == 3);
  CHECK(adam_back.params().lr == 0.01);
  CHECK(adam_back.params().beta1 == 0.8);
  CHECK(adam_back.first_moment() == adam.first_moment());
  CHECK(adam_back.second_moment() == adam.second_moment());

  // The restored optimiser continues exactly as the original.
  Eigen::VectorXf g = Eigen::VectorXf::LinSpaced(static_cast<Eigen::Index>(net.num_parameters()), -1, 1);
  adam.step(net.parameter_span(), g);
  adam_back.step(back.parameter_span(), g);
  CHECK(back.parameters() == net.parameters());

  // Loading into an existing network of the same layout; double round trip too.
  std::stringstream s2;
  miqd::nn::save(s2, back);
  Mlp<float> into(back.layout());
  miqd::nn::load(s2, into);
  CHECK(into.parameters() == back.parameters());
  Mlp<double> d({2, 2}, {Activation::relu});
  d.parameters() << 0.1, -0.2, 1e-300, 3.5, -7.0, 1.0 / 3.0;
  std::stringstream s3;
  miqd::nn::save(s3, d);
  CHECK(miqd::nn::load_mlp<double>(s3).parameters() == d.parameters());
}

TEST_CASE("serialise: damaged streams raise FormatError; other shapes DimensionError") {
  miqd::nn::Adam<float> adam(50);
  Mlp<float> net = trained_net(adam);
  std::stringstream ss;
  miqd::nn::save(ss, net);
  const std::string bytes = ss.str();
  // The record frame (26 bytes + the name "nn.network"), then the payload: 1 scalar width +
  // 4 count + 3*8 sizes + 2 activations + 8 count + 50*4 parameters.
  CHECK(bytes.size() == 26 + 10 + 1 + 4 + 24 + 2 + 8 + 50 * 4);

  auto error_of = [](const std::string& data, auto&& load) -> std::string {
    std::istringstream is(data);
    try {
      load(is);
    } catch (const miqd::FormatError& e) {
      return std::string("format: ") + e.what();
    } catch (const miqd::DimensionError& e) {
      return std::string("dimension: ") + e.what();
    }
    return "no error";
  };
  auto load_fresh = [](std::istream& is) { (void)miqd::nn::load_mlp<float>(is); };

  // Truncated anywhere: in the header, in the payload, in the checksum.
  for (std::size_t cut : {std::size_t{0}, std::size_t{5}, std::size_t{30}, bytes.size() - 20,
                          bytes.size() - 3}) {
    CAPTURE(cut);
    const std::string e = error_of(bytes.substr(0, cut), load_fresh);
    CHECK(e.rfind("format: ", 0) == 0);
    CHECK(e.find("truncated") != std::string::npos);
  }
  // One flipped bit in the payload: checksum mismatch.
  std::string flipped = bytes;
  flipped[100] = static_cast<char>(flipped[100] ^ 0x10);
  CHECK(error_of(flipped, load_fresh).find("checksum mismatch") != std::string::npos);
  // Destination untouched by a failed load.
  Mlp<float> dest(net.layout());
  dest.parameters().setConstant(7.0f);
  CHECK(error_of(flipped, [&](std::istream& is) { miqd::nn::load(is, dest); }).rfind("format", 0) == 0);
  CHECK((dest.parameters().array() == 7.0f).all());
  // A corrupted layout field is caught too (by the checksum, or as implausible).
  std::string bad_size = bytes;
  bad_size[37] = static_cast<char>(bad_size[37] + 1);  // first layer size 3 -> 4 (after 32 + 1 + 4)
  CHECK(error_of(bad_size, load_fresh).rfind("format: ", 0) == 0);
  // Not our format at all.
  CHECK(error_of("hello, this is not a network file at all, really", load_fresh).find("bad magic") !=
        std::string::npos);
  // Wrong scalar type and wrong record kind.
  CHECK(error_of(bytes, [](std::istream& is) { (void)miqd::nn::load_mlp<double>(is); })
            .find("stored as float32") != std::string::npos);
  miqd::nn::Adam<float> a2(50);
  CHECK(error_of(bytes, [&](std::istream& is) { miqd::nn::load(is, a2); }).find("record 'nn.adam': found record 'nn.network' instead") !=
        std::string::npos);
  // Valid record, other layout.
  Mlp<float> other({3, 9, 2}, {Activation::tanh, Activation::identity});
  const std::string e = error_of(bytes, [&](std::istream& is) { miqd::nn::load(is, other); });
  CHECK(e.rfind("dimension: ", 0) == 0);
  CHECK(e.find("3-8(tanh)-2(identity)") != std::string::npos);
  CHECK(e.find("3-9(tanh)-2(identity)") != std::string::npos);

  // Adam: truncated, corrupted, wrong size.
  std::stringstream sa;
  miqd::nn::save(sa, adam);
  const std::string abytes = sa.str();
  miqd::nn::Adam<float> target(50);
  auto load_adam = [&](std::istream& is) { miqd::nn::load(is, target); };
  CHECK(error_of(abytes.substr(0, abytes.size() - 100), load_adam).find("truncated") !=
        std::string::npos);
  std::string aflip = abytes;
  aflip[abytes.size() - 30] = static_cast<char>(aflip[abytes.size() - 30] ^ 1);
  CHECK(error_of(aflip, load_adam).find("checksum mismatch") != std::string::npos);
  CHECK(target.steps() == 0);
  miqd::nn::Adam<float> small(49);
  CHECK(error_of(abytes, [&](std::istream& is) { miqd::nn::load(is, small); }).rfind("dimension", 0) == 0);
}
