/**
 * @file
 * @brief miqd::nn::Mlp and its non-owning views: a multi-layer perceptron whose weights
 * live in one flat buffer, with allocation-free forward passes and batched backward passes.
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/nn/activation.hpp>
#include <miqd/nn/detail/gemm.hpp>
#include <miqd/nn/layout.hpp>

namespace miqd::nn {

namespace detail {

// Applies the activation in place. Bias-add and activation are deliberately separate
// statements at every call site: Eigen 3.4 does not vectorise a fused `(z + b).tanh()`
// (13-15x slower on this project's shapes).
template <class D>
inline void activate(Activation a, Eigen::MatrixBase<D>& z) {
  using T = typename D::Scalar;
  switch (a) {
    case Activation::identity: break;
    case Activation::relu: z = z.cwiseMax(T(0)); break;
    case Activation::tanh: z = z.array().tanh(); break;
  }
}

// Multiplies the upstream gradient g by the activation's derivative, written in terms of
// the activation's output y (so that the pre-activations need not be stored).
template <class DY, class DG>
inline void activate_backward(Activation a, const Eigen::MatrixBase<DY>& y,
                              Eigen::MatrixBase<DG>& g) {
  using T = typename DG::Scalar;
  switch (a) {
    case Activation::identity: break;
    // A select vectorises; multiplying by y.sign() (the same mask) does not in Eigen 3.4
    // and was 15x slower on 256 x 256.
    case Activation::relu: g = (y.array() > T(0)).select(g, T(0)); break;
    case Activation::tanh: g.array() *= T(1) - y.array().square(); break;
  }
}

// Buffers reused across calls. The batch buffers grow to the largest batch seen and are
// then viewed through maps, so alternating batch sizes never reallocate.
template <class T>
struct MlpWorkspace {
  VectorX<T> ping, pong;            // single-sample hidden activations
  std::vector<VectorX<T>> acts;     // batch: layer l's output (layer 0 = the input copy)
  VectorX<T> delta_a, delta_b;      // batch: back-propagated gradients, ping-pong
  std::size_t capacity = 0;         // columns the batch buffers can hold
  std::size_t batch = 0;            // columns of the last forward_batch (0: none yet)
  // Packing buffers of each layer's three products: W A, G A^T and W^T G.
  std::vector<GemmPlan<T>> gemm_forward, gemm_weight, gemm_input;

  explicit MlpWorkspace(const MlpLayout& layout)
      : ping(static_cast<Eigen::Index>(layout.max_width())),
        pong(static_cast<Eigen::Index>(layout.max_width())),
        acts(layout.sizes().size()),
        gemm_forward(layout.num_layers()),
        gemm_weight(layout.num_layers()),
        gemm_input(layout.num_layers()) {}

  void reserve(const MlpLayout& layout, std::size_t columns) {
    if (columns <= capacity) return;
    for (std::size_t l = 0; l < acts.size(); ++l) {
      acts[l].resize(static_cast<Eigen::Index>(layout.sizes()[l] * columns));
    }
    const auto n = static_cast<Eigen::Index>(layout.max_width() * columns);
    delta_a.resize(n);
    delta_b.resize(n);
    capacity = columns;
  }
};

}  // namespace detail

/**
 * @brief The shared part of Mlp, MlpView and ConstMlpView: read access to the parameters
 * and the forward and backward passes.
 *
 * @tparam T scalar type: `float` for training and rollouts, `double` for gradient checks.
 *
 * Parameters are read through a pointer into a flat buffer laid out as MlpLayout describes;
 * the object owns a workspace (allocated at construction, and at the first batch of a
 * given size) so that forward() and backward() never allocate afterwards. Because of that
 * workspace, the passes are non-const and one object must not run passes from two threads
 * at once; give each thread its own view (views are cheap next to a network's lifetime).
 *
 * Every pass checks its argument sizes and throws DimensionError naming the expected and
 * the actual size.
 */
template <class T = float>
class BasicMlp {
 public:
  /// Scalar type of parameters, inputs and outputs.
  using scalar_type = T;

  /// @brief The network's shape and parameter layout.
  [[nodiscard]] const MlpLayout& layout() const noexcept { return layout_; }
  /// @brief Number of parameters, `layout().num_parameters()`.
  [[nodiscard]] std::size_t num_parameters() const noexcept { return layout_.num_parameters(); }
  /// @brief Size of one input sample.
  [[nodiscard]] std::size_t input_size() const noexcept { return layout_.input_size(); }
  /// @brief Size of one output sample.
  [[nodiscard]] std::size_t output_size() const noexcept { return layout_.output_size(); }

  /// @brief Read-only zero-copy view of all parameters.
  [[nodiscard]] ConstVectorMap<T> parameters() const noexcept {
    return ConstVectorMap<T>(params_, static_cast<Eigen::Index>(num_parameters()));
  }
  /// @brief The parameters as a span (same memory as parameters()).
  [[nodiscard]] std::span<const T> parameter_span() const noexcept {
    return {params_, num_parameters()};
  }
  /// @brief Layer `l`'s weight matrix, out x in (no bounds check on `l`).
  /// @param l layer index, `l < layout().num_layers()`.
  [[nodiscard]] ConstMatrixMap<T> weight(std::size_t l) const noexcept {
    return ConstMatrixMap<T>(params_ + layout_.weight_offset(l),
                             static_cast<Eigen::Index>(layout_.fan_out(l)),
                             static_cast<Eigen::Index>(layout_.fan_in(l)));
  }
  /// @brief Layer `l`'s bias (no bounds check on `l`).
  /// @param l layer index, `l < layout().num_layers()`.
  [[nodiscard]] ConstVectorMap<T> bias(std::size_t l) const noexcept {
    return ConstVectorMap<T>(params_ + layout_.bias_offset(l),
                             static_cast<Eigen::Index>(layout_.fan_out(l)));
  }

  /**
   * @brief Output for one input sample; allocates nothing.
   * @param x input, `input_size()` entries.
   * @param y output, `output_size()` entries; must not alias `x`.
   * @throws DimensionError on a size mismatch.
   */
  void forward(const Eigen::Ref<const VectorX<T>>& x, Eigen::Ref<VectorX<T>> y) {
    miqd::detail::check_size("Mlp::forward: input", static_cast<std::size_t>(x.size()), input_size());
    miqd::detail::check_size("Mlp::forward: output", static_cast<std::size_t>(y.size()),
                       output_size());
    forward_unchecked(x.data(), y.data());
  }

  /**
   * @brief Output for one input sample, on spans (rollouts hold observations in spans).
   * @param x input, `input_size()` entries.
   * @param y output, `output_size()` entries; must not alias `x`.
   * @throws DimensionError on a size mismatch.
   */
  void forward(std::span<const T> x, std::span<T> y) {
    miqd::detail::check_size("Mlp::forward: input", x.size(), input_size());
    miqd::detail::check_size("Mlp::forward: output", y.size(), output_size());
    forward_unchecked(x.data(), y.data());
  }

  /**
   * @brief Outputs for a batch (one sample per column), kept for a following backward().
   * @param x inputs, `input_size()` x batch.
   * @return the outputs, `output_size()` x batch, a view into the workspace valid until
   *         the next batch pass.
   * @throws DimensionError when `x` has the wrong number of rows.
   */
  ConstMatrixMap<T> forward_batch(const Eigen::Ref<const MatrixX<T>>& x) {
    miqd::detail::check_size("Mlp::forward_batch: input rows", static_cast<std::size_t>(x.rows()),
                       input_size());
    const auto batch = static_cast<std::size_t>(x.cols());
    ws_.reserve(layout_, batch);
    ws_.batch = batch;
    act(0) = x;
    for (std::size_t l = 0; l < layout_.num_layers(); ++l) {
      auto out = act(l + 1);
      // Bias + W A, with a ReLU applied as the product stores each block (the packed
      // kernel; see detail::Epilogue), so the output is written once.
      const Activation activation = layout_.activation(l);
      detail::Epilogue<T> epilogue;
      epilogue.bias = params_ + layout_.bias_offset(l);
      epilogue.relu = activation == Activation::relu;
      ws_.gemm_forward[l].template run<detail::Op::plain, detail::Op::plain>(
          weight_data(l), out.rows(), act(l).rows(), ws_.acts[l].data(), act(l).rows(),
          out.cols(), out, false, epilogue);
      if (activation == Activation::tanh) detail::activate(activation, out);
    }
    return ConstMatrixMap<T>(ws_.acts.back().data(), static_cast<Eigen::Index>(output_size()),
                             x.cols());
  }

  /**
   * @brief Outputs for a batch, copied into `y`; the activations are kept for backward().
   * @param x inputs, `input_size()` x batch.
   * @param y outputs, `output_size()` x batch.
   * @throws DimensionError on a size mismatch.
   */
  void forward_batch(const Eigen::Ref<const MatrixX<T>>& x, Eigen::Ref<MatrixX<T>> y) {
    miqd::detail::check_size("Mlp::forward_batch: output rows", static_cast<std::size_t>(y.rows()),
                       output_size());
    miqd::detail::check_size("Mlp::forward_batch: output columns",
                       static_cast<std::size_t>(y.cols()), static_cast<std::size_t>(x.cols()));
    y = forward_batch(x);
  }

  /// @brief Number of columns of the last forward_batch() (0 before the first).
  [[nodiscard]] std::size_t batch_size() const noexcept { return ws_.batch; }

  /**
   * @brief Back-propagates through the last forward_batch(): parameter and input gradients.
   *
   * For a loss L of the outputs Y of the last batch, given dL/dY, writes dL/dtheta into
   * `grad` (same layout as the parameters) and dL/dX into `dx`. The input gradient is what
   * an actor update needs from the critic: dQ/du (Fujimoto et al., 2018, "Addressing
   * Function Approximation Error in Actor-Critic Methods", ICML; the deterministic policy
   * gradient of Silver et al., 2014).
   *
   * @param dy dL/dY, `output_size()` x batch.
   * @param grad gradient buffer, `num_parameters()` entries.
   * @param dx dL/dX, `input_size()` x batch.
   * @param accumulate false: overwrite `grad`; true: add to it (for sums of losses).
   * @throws DimensionError on a size mismatch (including a batch that differs from the
   *         last forward_batch()).
   */
  void backward(const Eigen::Ref<const MatrixX<T>>& dy, std::span<T> grad,
                Eigen::Ref<MatrixX<T>> dx, bool accumulate = false) {
    check_backward(dy);
    miqd::detail::check_size("Mlp::backward: gradient buffer", grad.size(), num_parameters());
    miqd::detail::check_size("Mlp::backward: input gradient rows", static_cast<std::size_t>(dx.rows()),
                       input_size());
    miqd::detail::check_size("Mlp::backward: input gradient columns",
                       static_cast<std::size_t>(dx.cols()), ws_.batch);
    backward_unchecked(dy, grad.data(), &dx, accumulate);
  }

  /// @brief As backward(dy, grad, dx, accumulate) with an Eigen gradient vector.
  /// @param dy dL/dY. @param grad gradient, `num_parameters()` entries. @param dx dL/dX.
  /// @param accumulate add to `grad` instead of overwriting it.
  void backward(const Eigen::Ref<const MatrixX<T>>& dy, Eigen::Ref<VectorX<T>> grad,
                Eigen::Ref<MatrixX<T>> dx, bool accumulate = false) {
    backward(dy, std::span<T>(grad.data(), static_cast<std::size_t>(grad.size())), dx,
             accumulate);
  }

  /**
   * @brief Parameter gradients only (skips the input gradient of the first layer).
   * @param dy dL/dY, `output_size()` x batch of the last forward_batch().
   * @param grad gradient buffer, `num_parameters()` entries.
   * @param accumulate false: overwrite `grad`; true: add to it.
   * @throws DimensionError on a size mismatch.
   */
  void backward(const Eigen::Ref<const MatrixX<T>>& dy, std::span<T> grad,
                bool accumulate = false) {
    check_backward(dy);
    miqd::detail::check_size("Mlp::backward: gradient buffer", grad.size(), num_parameters());
    backward_unchecked(dy, grad.data(), nullptr, accumulate);
  }

  /// @brief As backward(dy, grad, accumulate) with an Eigen gradient vector.
  /// @param dy dL/dY. @param grad gradient, `num_parameters()` entries.
  /// @param accumulate add to `grad` instead of overwriting it.
  void backward(const Eigen::Ref<const MatrixX<T>>& dy, Eigen::Ref<VectorX<T>> grad,
                bool accumulate = false) {
    backward(dy, std::span<T>(grad.data(), static_cast<std::size_t>(grad.size())),
             accumulate);
  }

  /**
   * @brief Input gradient only: dL/dX without the parameter gradients (about half the
   * work), e.g. dQ/du for an actor update where the critic is not trained.
   * @param dy dL/dY, `output_size()` x batch of the last forward_batch().
   * @param dx dL/dX, `input_size()` x batch.
   * @throws DimensionError on a size mismatch.
   */
  void backward_input(const Eigen::Ref<const MatrixX<T>>& dy, Eigen::Ref<MatrixX<T>> dx) {
    check_backward(dy);
    miqd::detail::check_size("Mlp::backward_input: input gradient rows",
                       static_cast<std::size_t>(dx.rows()), input_size());
    miqd::detail::check_size("Mlp::backward_input: input gradient columns",
                       static_cast<std::size_t>(dx.cols()), ws_.batch);
    backward_unchecked(dy, nullptr, &dx, false);
  }

 protected:
  /// @brief Binds to `params` (which must hold `layout.num_parameters()` values).
  /// @param layout the shape. @param params the first parameter.
  BasicMlp(MlpLayout layout, const T* params) : params_(params), layout_(std::move(layout)),
                                                 ws_(layout_) {}

  /// @brief Points the object at another buffer of the same layout.
  /// @param params the first parameter.
  void rebind_pointer(const T* params) noexcept { params_ = params; }

  /// @brief The first parameter, writable only for the classes whose buffer is mutable.
  [[nodiscard]] T* mutable_data() const noexcept { return const_cast<T*>(params_); }

 private:
  MatrixMap<T> act(std::size_t l) {
    return MatrixMap<T>(ws_.acts[l].data(), static_cast<Eigen::Index>(layout_.sizes()[l]),
                        static_cast<Eigen::Index>(ws_.batch));
  }

  const T* weight_data(std::size_t l) const noexcept { return params_ + layout_.weight_offset(l); }

  void forward_unchecked(const T* x, T* y) {
    const T* in = x;
    const std::size_t last = layout_.num_layers() - 1;
    for (std::size_t l = 0; l <= last; ++l) {
      T* out = l == last ? y : (l % 2 == 0 ? ws_.ping.data() : ws_.pong.data());
      VectorMap<T> z(out, static_cast<Eigen::Index>(layout_.fan_out(l)));
      z.noalias() = weight(l) * ConstVectorMap<T>(in, static_cast<Eigen::Index>(layout_.fan_in(l)));
      z += bias(l);
      detail::activate(layout_.activation(l), z);
      in = out;
    }
  }

  void check_backward(const Eigen::Ref<const MatrixX<T>>& dy) const {
    if (ws_.batch == 0) {
      throw DimensionError("Mlp::backward: no forward_batch() before backward()");
    }
    miqd::detail::check_size("Mlp::backward: output gradient rows", static_cast<std::size_t>(dy.rows()),
                       output_size());
    miqd::detail::check_size("Mlp::backward: output gradient columns (the last batch)",
                       static_cast<std::size_t>(dy.cols()), ws_.batch);
  }

  void backward_unchecked(const Eigen::Ref<const MatrixX<T>>& dy, T* grad,
                          Eigen::Ref<MatrixX<T>>* dx, bool accumulate) {
    const auto batch = static_cast<Eigen::Index>(ws_.batch);
    T* cur = ws_.delta_a.data();
    T* other = ws_.delta_b.data();
    const std::size_t top = layout_.num_layers() - 1;
    {
      MatrixMap<T> g(cur, static_cast<Eigen::Index>(output_size()), batch);
      g = dy;
      detail::activate_backward(layout_.activation(top), act(top + 1), g);
    }
    for (std::size_t l = top + 1; l-- > 0;) {
      const auto out = static_cast<Eigen::Index>(layout_.fan_out(l));
      const auto in = static_cast<Eigen::Index>(layout_.fan_in(l));
      MatrixMap<T> g(cur, out, batch);
      if (grad != nullptr) {
        MatrixMap<T> gw(grad + layout_.weight_offset(l), out, in);
        VectorMap<T> gb(grad + layout_.bias_offset(l), out);
        // dW = G A^T, db = G 1.
        ws_.gemm_weight[l].template run<detail::Op::plain, detail::Op::transposed>(
            cur, out, batch, ws_.acts[l].data(), in, batch, gw, accumulate);
        if (accumulate) {
          gb += g.rowwise().sum();
        } else {
          gb = g.rowwise().sum();
        }
      }
      // dL/dA = W^T G, then through the previous layer's activation.
      if (l > 0) {
        MatrixMap<T> gp(other, in, batch);
        // Through the ReLU's derivative as the product stores (see detail::Epilogue).
        const Activation below = layout_.activation(l - 1);
        detail::Epilogue<T> epilogue;
        if (below == Activation::relu) epilogue.gate = ws_.acts[l].data();
        ws_.gemm_input[l].template run<detail::Op::transposed, detail::Op::plain>(
            weight_data(l), out, in, cur, out, batch, gp, false, epilogue);
        if (below != Activation::relu) detail::activate_backward(below, act(l), gp);
        std::swap(cur, other);
      } else if (dx != nullptr) {
        ws_.gemm_input[0].template run<detail::Op::transposed, detail::Op::plain>(
            weight_data(0), out, in, cur, out, batch, *dx, false);
      }
    }
  }

  const T* params_;
  MlpLayout layout_;
  detail::MlpWorkspace<T> ws_;
};

/**
 * @brief A read-only, non-owning network over an external parameter span.
 *
 * @tparam T scalar type.
 *
 * @code{.cpp}
 * std::vector<float> team = ...;                        // all agents' parameters
 * miqd::nn::ConstMlpView<float> agent(layout, std::span(team).subspan(offset, n));
 * agent.forward(obs, action);                            // reads team's memory directly
 * @endcode
 *
 * The span must outlive the view and keep its size; rebind() moves the view to another
 * buffer of the same layout without allocating.
 */
template <class T = float>
class ConstMlpView : public BasicMlp<T> {
 public:
  /**
   * @brief Views `params` as a network of shape `layout`.
   * @param layout the shape.
   * @param params exactly `layout.num_parameters()` values.
   * @throws DimensionError when `params` has the wrong size.
   */
  ConstMlpView(MlpLayout layout, std::span<const T> params)
      : BasicMlp<T>(checked(std::move(layout), params.size()), params.data()) {}

  /// @brief A read-only view of the same parameters as `net`.
  /// @param net any Mlp, MlpView or ConstMlpView; its buffer must outlive this view.
  explicit ConstMlpView(const BasicMlp<T>& net)
      : BasicMlp<T>(net.layout(), net.parameter_span().data()) {}

  /**
   * @brief Points the view at another parameter buffer of the same layout.
   * @param params exactly `num_parameters()` values.
   * @throws DimensionError when `params` has the wrong size.
   */
  void rebind(std::span<const T> params) {
    miqd::detail::check_size("ConstMlpView::rebind: parameters", params.size(),
                       this->num_parameters());
    this->rebind_pointer(params.data());
  }

 private:
  static MlpLayout checked(MlpLayout layout, std::size_t n) {
    miqd::detail::check_size("ConstMlpView: parameters", n, layout.num_parameters());
    return layout;
  }
};

/**
 * @brief A mutable, non-owning network over an external parameter span.
 *
 * @tparam T scalar type.
 *
 * @code{.cpp}
 * std::vector<float> theta(layout.num_parameters());
 * miqd::nn::MlpView<float> net(layout, theta);
 * miqd::nn::init_uniform_fan_in(net, rng);   // writes into theta
 * net.parameters() *= 0.5f;                   // so does this
 * @endcode
 *
 * Initialisers, optimisers and soft_update() take `MlpView&`, so they work on an owning
 * Mlp (which is an MlpView of its own buffer) and on a slice of a team vector alike.
 */
template <class T = float>
class MlpView : public BasicMlp<T> {
 public:
  /**
   * @brief Views `params` as a network of shape `layout`.
   * @param layout the shape.
   * @param params exactly `layout.num_parameters()` values.
   * @throws DimensionError when `params` has the wrong size.
   */
  MlpView(MlpLayout layout, std::span<T> params)
      : BasicMlp<T>(checked(std::move(layout), params.size()), params.data()) {}

  using BasicMlp<T>::parameters;
  using BasicMlp<T>::parameter_span;
  using BasicMlp<T>::weight;
  using BasicMlp<T>::bias;

  /// @brief Mutable zero-copy view of all parameters: writing through it changes the network.
  [[nodiscard]] VectorMap<T> parameters() noexcept {
    return VectorMap<T>(this->mutable_data(), static_cast<Eigen::Index>(this->num_parameters()));
  }
  /// @brief The parameters as a mutable span (same memory as parameters()).
  [[nodiscard]] std::span<T> parameter_span() noexcept {
    return {this->mutable_data(), this->num_parameters()};
  }
  /// @brief Layer `l`'s weight matrix, out x in, writable (no bounds check on `l`).
  /// @param l layer index, `l < layout().num_layers()`.
  [[nodiscard]] MatrixMap<T> weight(std::size_t l) noexcept {
    return MatrixMap<T>(this->mutable_data() + this->layout().weight_offset(l),
                        static_cast<Eigen::Index>(this->layout().fan_out(l)),
                        static_cast<Eigen::Index>(this->layout().fan_in(l)));
  }
  /// @brief Layer `l`'s bias, writable (no bounds check on `l`).
  /// @param l layer index, `l < layout().num_layers()`.
  [[nodiscard]] VectorMap<T> bias(std::size_t l) noexcept {
    return VectorMap<T>(this->mutable_data() + this->layout().bias_offset(l),
                        static_cast<Eigen::Index>(this->layout().fan_out(l)));
  }

  /**
   * @brief Copies `values` into the parameters.
   * @param values exactly `num_parameters()` values.
   * @throws DimensionError when `values` has the wrong size.
   */
  void set_parameters(std::span<const T> values) {
    miqd::detail::check_size("Mlp::set_parameters", values.size(), this->num_parameters());
    std::copy(values.begin(), values.end(), this->mutable_data());
  }
  /// @brief Copies an Eigen vector into the parameters.
  /// @param values exactly `num_parameters()` values.
  /// @throws DimensionError when `values` has the wrong size.
  void set_parameters(const Eigen::Ref<const VectorX<T>>& values) {
    set_parameters(std::span<const T>(values.data(), static_cast<std::size_t>(values.size())));
  }

  /**
   * @brief Points the view at another parameter buffer of the same layout.
   * @param params exactly `num_parameters()` values.
   * @throws DimensionError when `params` has the wrong size.
   */
  void rebind(std::span<T> params) {
    miqd::detail::check_size("MlpView::rebind: parameters", params.size(), this->num_parameters());
    this->rebind_pointer(params.data());
  }

 private:
  static MlpLayout checked(MlpLayout layout, std::size_t n) {
    miqd::detail::check_size("MlpView: parameters", n, layout.num_parameters());
    return layout;
  }
};

namespace detail {
// Base-from-member: the buffer must exist before the MlpView base is bound to it.
template <class T>
struct MlpStorage {
  VectorX<T> buffer_;
};
}  // namespace detail

/**
 * @brief A multi-layer perceptron that owns its contiguous parameter buffer.
 *
 * @tparam T scalar type: `float` (default) or `double`.
 *
 * @code{.cpp}
 * miqd::Rng rng(1);
 * miqd::nn::Mlp<float> critic({25, 256, 256, 1},
 *                             {Activation::relu, Activation::relu, Activation::identity});
 * miqd::nn::init_uniform_fan_in(critic, rng);
 * Eigen::VectorXf grad(critic.num_parameters());
 * Eigen::MatrixXf dx(25, 256);
 * auto q = critic.forward_batch(inputs);          // 1 x 256
 * critic.backward(dq, grad, dx);                  // dL/dtheta and dL/dinput
 * @endcode
 *
 * An Mlp is an MlpView of its own buffer, so everything that takes an MlpView (initialisers,
 * soft_update, serialisation) takes an Mlp. The parameters start at zero; call an
 * initialiser from miqd/nn/init.hpp. Copies own an independent buffer and workspace.
 */
template <class T = float>
class Mlp : private detail::MlpStorage<T>, public MlpView<T> {
  using Storage = detail::MlpStorage<T>;

 public:
  /**
   * @brief A zero-initialised network of the given shape.
   * @param sizes layer widths from input to output. @param activations one per layer.
   * @throws ConfigError on an invalid shape (see MlpLayout).
   */
  Mlp(std::vector<std::size_t> sizes, std::vector<Activation> activations)
      : Mlp(MlpLayout(std::move(sizes), std::move(activations))) {}

  /// @brief A zero-initialised network of shape `layout`.
  /// @param layout the shape.
  explicit Mlp(MlpLayout layout)
      : Storage{VectorX<T>::Zero(static_cast<Eigen::Index>(layout.num_parameters()))},
        MlpView<T>(std::move(layout), span_of(this->buffer_)) {}

  /// @brief Deep copy: same layout and parameters, own buffer and workspace.
  /// @param other the network to copy.
  Mlp(const Mlp& other) : Storage(other), MlpView<T>(other.layout(), span_of(this->buffer_)) {}

  /// @brief Takes over `other`'s buffer.
  /// @param other the network to move from; left empty.
  Mlp(Mlp&& other) noexcept : Storage(std::move(other)), MlpView<T>(std::move(other)) {
    this->rebind_pointer(this->buffer_.data());
  }

  /// @brief Deep copy assignment; no allocation when the layouts are equal.
  /// @param other the network to copy.
  Mlp& operator=(const Mlp& other) {
    if (this == &other) return *this;
    if (this->layout() == other.layout()) {
      this->buffer_ = other.buffer_;
    } else {
      *this = Mlp(other);
    }
    return *this;
  }

  /// @brief Move assignment.
  /// @param other the network to move from; left empty.
  Mlp& operator=(Mlp&& other) noexcept {
    Storage::operator=(std::move(other));
    MlpView<T>::operator=(std::move(other));
    this->rebind_pointer(this->buffer_.data());
    return *this;
  }

  ~Mlp() = default;

 private:
  // An owning network never points anywhere but its own buffer.
  using MlpView<T>::rebind;

  static std::span<T> span_of(VectorX<T>& v) {
    return {v.data(), static_cast<std::size_t>(v.size())};
  }
};

}  // namespace miqd::nn
