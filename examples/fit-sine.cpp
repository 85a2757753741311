// fit-sine: trains a small MLP on sin(x) over [-pi, pi] with Adam and shows the loss curve
// in the terminal. A tour of miqd::nn: Mlp, initialisers, batch forward/backward, Adam.
//
//   fit-sine                      # defaults: 400 epochs, seed 1, tanh (about a second)
//   fit-sine --epochs 2000 --seed 7 --activation relu
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>

namespace {

struct Options {
  int epochs = 400;
  std::uint64_t seed = 1;
  miqd::nn::Activation hidden = miqd::nn::Activation::tanh;
};

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: fit-sine [--epochs N] [--seed S] [--activation tanh|relu] [--help]\n"
               "Trains a 1-64-64-1 MLP on sin(x), x in [-pi, pi], with Adam (lr 1e-3,\n"
               "mini-batches of 64 from 1024 points) and prints the loss curve.\n"
               "  --epochs N        passes over the training set (default 400)\n"
               "  --seed S          seed of initialisation and shuffling (default 1)\n"
               "  --activation A    hidden activation, tanh or relu (default tanh)\n");
}

// Parses the command line; exits with a message on anything it does not know.
Options parse(int argc, char** argv) {
  Options o;
  auto value = [&](int& i) -> std::string {
    if (i + 1 >= argc) {
      std::fprintf(stderr, "fit-sine: %s needs a value\n", argv[i]);
      std::exit(2);
    }
    return argv[++i];
  };
  auto number = [](const std::string& flag, const std::string& s) -> long long {
    char* end = nullptr;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0' || v < 0) {
      std::fprintf(stderr, "fit-sine: %s expects a non-negative integer, got '%s'\n",
                   flag.c_str(), s.c_str());
      std::exit(2);
    }
    return v;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      usage(stdout);
      std::exit(0);
    } else if (arg == "--epochs") {
      o.epochs = static_cast<int>(std::clamp(number(arg, value(i)), 1LL, 1000000LL));
    } else if (arg == "--seed") {
      o.seed = static_cast<std::uint64_t>(number(arg, value(i)));
    } else if (arg == "--activation") {
      const std::string a = value(i);
      if (a == "tanh") {
        o.hidden = miqd::nn::Activation::tanh;
      } else if (a == "relu") {
        o.hidden = miqd::nn::Activation::relu;
      } else {
        std::fprintf(stderr, "fit-sine: --activation expects tanh or relu, got '%s'\n", a.c_str());
        std::exit(2);
      }
    } else {
      std::fprintf(stderr, "fit-sine: unknown argument '%s' (see --help)\n", arg.c_str());
      std::exit(2);
    }
  }
  return o;
}

// A text plot of `values` on a log10 axis: each of `width` columns shows the mean of its
// share of the values.
void plot_log_curve(const std::vector<double>& values, int width, int height) {
  const auto w = static_cast<std::size_t>(std::min<std::size_t>(static_cast<std::size_t>(width), values.size()));
  std::vector<double> col(w, 0.0);
  for (std::size_t c = 0; c < w; ++c) {
    const std::size_t a = c * values.size() / w, b = (c + 1) * values.size() / w;
    for (std::size_t i = a; i < b; ++i) col[c] += values[i];
    col[c] = std::log10(std::max(col[c] / static_cast<double>(b - a), 1e-12));
  }
  const auto [lo_it, hi_it] = std::minmax_element(col.begin(), col.end());
  const double lo = *lo_it, span = std::max(*hi_it - *lo_it, 1e-9);
  std::vector<std::string> rows(static_cast<std::size_t>(height), std::string(w, ' '));
  for (std::size_t c = 0; c < w; ++c) {
    const auto r = static_cast<std::size_t>(height - 1 - std::lround((col[c] - lo) / span * (height - 1)));
    rows[r][c] = '*';
  }
  for (int r = 0; r < height; ++r) {
    const double label = std::pow(10.0, *hi_it - span * r / (height - 1));
    std::printf("  %8.1e |%s\n", label, rows[static_cast<std::size_t>(r)].c_str());
  }
  std::printf("  %8s +%s\n", "", std::string(w, '-').c_str());
  std::printf("  %8s  epoch 1%*zu\n", "", static_cast<int>(w) - 7, values.size());
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse(argc, argv);
  using miqd::nn::Activation;

  // The network: 1 -> 64 -> 64 -> 1, linear output; all 4353 weights in one flat buffer.
  miqd::nn::Mlp<float> net({1, 64, 64, 1}, {opt.hidden, opt.hidden, Activation::identity});
  miqd::Rng rng(opt.seed);
  // PyTorch's default nn.Linear initialisation, from our own seeded stream.
  miqd::nn::init_uniform_fan_in(net, rng);
  miqd::nn::Adam<float> adam(net.num_parameters(), {.lr = 1e-3});

  // Training set: 1024 evenly spaced points; test set: the midpoints between them.
  constexpr Eigen::Index n = 1024, batch = 64;
  Eigen::MatrixXf x(1, n), y(1, n), xt(1, n - 1), yt(1, n - 1);
  for (Eigen::Index j = 0; j < n; ++j) {
    x(0, j) = static_cast<float>(-std::numbers::pi + 2.0 * std::numbers::pi * static_cast<double>(j) / (n - 1));
    y(0, j) = std::sin(x(0, j));
  }
  for (Eigen::Index j = 0; j + 1 < n; ++j) {
    xt(0, j) = 0.5f * (x(0, j) + x(0, j + 1));
    yt(0, j) = std::sin(xt(0, j));
  }

  // Buffers reused every step: the training loop allocates nothing.
  std::vector<Eigen::Index> order(static_cast<std::size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j) order[static_cast<std::size_t>(j)] = j;
  Eigen::MatrixXf xb(1, batch), yb(1, batch), dy(1, batch);
  Eigen::VectorXf grad(net.num_parameters());
  std::vector<double> curve;
  auto test_mse = [&] { return (net.forward_batch(xt) - yt).squaredNorm() / static_cast<double>(n - 1); };

  std::printf("fit-sine: %s, %zu parameters, %d epochs of %lld mini-batches of %lld, seed %llu\n\n",
              net.layout().to_string().c_str(), net.num_parameters(), opt.epochs,
              static_cast<long long>(n / batch), static_cast<long long>(batch),
              static_cast<unsigned long long>(opt.seed));
  std::printf("  %8s %14s %14s\n", "epoch", "train MSE", "test MSE");
  const int report_every = std::max(1, opt.epochs / 10);
  for (int epoch = 1; epoch <= opt.epochs; ++epoch) {
    // Fisher-Yates shuffle with the explicit stream.
    for (std::size_t i = order.size() - 1; i > 0; --i) {
      std::swap(order[i], order[rng.uniform_int(i + 1)]);
    }
    double epoch_loss = 0;
    for (Eigen::Index start = 0; start < n; start += batch) {
      for (Eigen::Index k = 0; k < batch; ++k) {
        const Eigen::Index j = order[static_cast<std::size_t>(start + k)];
        xb(0, k) = x(0, j);
        yb(0, k) = y(0, j);
      }
      dy = net.forward_batch(xb) - yb;             // residuals
      epoch_loss += dy.squaredNorm() / batch;
      dy *= 2.0f / batch;                           // d(mean squared error) / d(output)
      net.backward(dy, grad);                       // d loss / d parameters
      adam.step(net.parameter_span(), grad);
    }
    curve.push_back(epoch_loss / static_cast<double>(n / batch));
    if (epoch % report_every == 0 || epoch == 1) {
      std::printf("  %8d %14.3e %14.3e\n", epoch, curve.back(), test_mse());
    }
  }

  std::printf("\ntraining loss (log scale):\n");
  plot_log_curve(curve, 60, 10);
  const double final_mse = test_mse();
  std::printf("\nfinal test MSE %.3e (%s)\n", final_mse,
              final_mse < 1e-3 ? "below 1e-3" : "above 1e-3: try more --epochs");
  return 0;
}
